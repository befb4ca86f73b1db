"""Speed of exact shadows: the 20480-triangle sphere on a plane, one point (or spot) light, Phong shading, 1024^2.

Run:  python comparisons/bench_shadows.py [--size 1024] [--repeats 5]

Prints (issue 14, item 7) the median render time of the scene without shadows and with ``shadows = "exact"``,
each on the numpy backend and on the backend ``auto`` picks (the drjit kernel where LLVM 16+ is found: it
generates the shadow rays itself, adsref.backends.drjit_shadows), and with ``shadows = "map"`` (a 2048^2 cube
map: six faces; on the kernel the maps are drawn and looked up on drjit, adsref.backends.drjit_maps), their
frames alternating so all meet the same machine load, and the ratios exact / none on each backend (target <= 2x): the cold shadow-map render (the map cache
emptied before each of its frames: the maps drawn) and the warm one (maps reused from the cache, as in a
sweep over bias and PCF); the same scene under a spot light (at the point light's position, aimed at the
sphere, a 45-degree outer cone: the sphere and the floor around it lit), whose map is one 2048^2 image (the
issue's "a 2048^2 shadow map"; the point light's cube is six), none against map cold and warm in the same
alternation; the process's first map render (drjit's kernels compiled); then Embree's raw
occlusion-ray rate (1M rays against the same 20480 + 2 triangles, one call).

The peer (``llvmpipe_shadows.py``): the same scenes on Mesa's llvmpipe (GLSL through moderngl, headless EGL), the
point light's map a six-face depth cube and the spot's one depth map of the same size, drawn with adsref's map
cameras and looked up with its bias and PCF, its frames (unshadowed, maps drawn every frame = cold, maps kept =
warm; each finished and read back as float32) in the same alternation as adsref's; printed: its medians, its own
map / none ratios, adsref map / llvmpipe map, and its images' agreement with adsref's ``shadows = "map"`` ones
(the covered pixels' median relative difference and the share whose shadow state differs).  Where llvmpipe or
moderngl is missing, one line says so and the rest runs.
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import time

import numpy as np

import adsref
from adsref.geometry.world import build_geometry
from adsref.scene.model import (Camera, Material, PointLight, RenderSettings, Scene, SceneObject,
                                ShadowMapSettings, SpotLight)
from adsref.shadows.rays import OcclusionScene
from adsref.shadows.visibility import _MAP_CACHE


def sphere_on_plane(size: int, shadows: str, map_size: int = 2048) -> Scene:
    ball = SceneObject(mesh="sphere", params={"radius": 1.0, "subdivisions": 5}, translate=(0.0, 1.0, 0.0),
                       material=Material(ambient=(0.8, 0.3, 0.2), diffuse=(0.8, 0.3, 0.2), specular=(0.5,) * 3))
    floor = SceneObject(mesh="plane", params={"size": 8.0}, material=Material(diffuse=(0.7,) * 3))
    return Scene(render=RenderSettings(width=size, height=size, shading="phong", shadows=shadows,
                                       shadow_map=ShadowMapSettings(size=map_size)),
                 camera=Camera(position=(0.0, 2.5, 4.5), target=(0.0, 0.6, 0.0), fov=45.0),
                 ambient=(0.05, 0.05, 0.05), objects=(floor, ball),
                 lights=(PointLight(position=(-2.0, 4.0, 2.0), color=(20.0,) * 3),))


def spot_version(scene: Scene) -> Scene:
    """``scene`` lit by a spot light at its point light's position, aimed at the sphere's centre (0, 1, 0), outer
    half-angle 45 degrees (inner 35): the sphere and the floor around it in the cone, one map (not a cube)."""
    p = np.asarray(scene.lights[0].position)
    spot = SpotLight(position=tuple(p), direction=tuple(np.array([0.0, 1.0, 0.0]) - p), color=scene.lights[0].color,
                     inner=35.0, outer=45.0)
    return dataclasses.replace(scene, lights=(spot,))


def run(cases: dict, repeats: int, cold: tuple = ()) -> dict:
    """Median seconds per case, the cases' frames alternating; a first untimed render of each warms caches.  A case
    is ``(scene, backend)`` (an adsref render) or a callable (a peer's frame).  The cases named in ``cold`` render
    with the shadow-map cache emptied first (their maps drawn in the timed render)."""
    times = {name: [] for name in cases}
    last = {}

    def frame(case):
        return case() if callable(case) else adsref.render(case[0], backend=case[1], layers=False)

    for name, case in cases.items():
        last[name] = frame(case)
    for _ in range(repeats):
        for name, case in cases.items():
            if name in cold:
                _MAP_CACHE.clear()
            t = time.perf_counter()
            last[name] = frame(case)
            times[name].append(time.perf_counter() - t)
    return {name: (statistics.median(ts), last[name]) for name, ts in times.items()}


def llvmpipe_peers(scenes: dict) -> tuple[dict, str]:
    """``({name: ShadowPeer}, GL renderer)`` of ``scenes`` (shadow-mapped), or ``({}, why)`` where llvmpipe is
    missing."""
    try:
        import llvmpipe_peer   # the sibling modules: this file runs as a script
        ok, why = llvmpipe_peer.available()
        if not ok:
            return {}, why
        import llvmpipe_shadows
    except ImportError as exc:
        return {}, f"{type(exc).__name__}: {exc}"
    return {name: llvmpipe_shadows.ShadowPeer(scene) for name, scene in scenes.items()}, why


def peer_cases(peers: dict) -> dict:
    """The peers' timed frames: unshadowed, cold (maps drawn) and warm (maps kept), per peer."""
    return {f"llvmpipe {name} {mode}": (lambda p=p, m=mode: p.frame(m))
            for name, p in peers.items() for mode in ("none", "cold", "warm")}


def ray_rate(scene: Scene, n: int = 1 << 20) -> float:
    """Seconds for ``n`` occlusion rays (random points on the floor towards the light) in one Embree call."""
    geo = build_geometry(scene)
    occ = OcclusionScene(geo.vertices, geo.faces, geo.bounds[1])
    rng = np.random.default_rng(1)
    P = np.stack([rng.uniform(-4, 4, n), np.full(n, 1e-4), rng.uniform(-4, 4, n)], axis=1)
    d = np.asarray(scene.lights[0].position) - P
    dist = np.linalg.norm(d, axis=1)
    d = (d / dist[:, None]).astype(np.float32)
    P = P.astype(np.float32)
    occ.occluded(P[:1000], d[:1000], dist[:1000])
    t = time.perf_counter()
    hit = occ.occluded(P, d, dist)
    seconds = time.perf_counter() - t
    print(f"Embree: {n} occlusion rays against {len(geo.faces)} triangles in {seconds * 1e3:.1f} ms "
          f"({n / seconds / 1e6:.1f} M rays/s, {hit.mean() * 100:.1f} % occluded)")
    return seconds


def print_peer(peers: dict, gl: dict, res: dict, renderer: str, scenes: dict) -> None:
    """The llvmpipe peer's medians, its map / none ratios, adsref map / llvmpipe map, and its images' agreement
    with adsref's (rendered again, untimed: the timed frames' arrays are reused)."""
    import llvmpipe_shadows
    print(f"  llvmpipe peer ({renderer}), frames alternating with the above (read-back included):")
    for name, key in (("cube", "map"), ("spot", "spot map")):
        none, cold, warm = (gl[f"llvmpipe {name} {m}"] for m in ("none", "cold", "warm"))
        a_cold, a_warm = res[f"{key} (cold)"][0], res[f"{key} (warm)"][0]
        print(f"    {name}: none {none * 1e3:.1f} ms, cold (maps drawn) {cold * 1e3:.1f} ms = {cold / none:.2f}x, "
              f"warm (maps kept) {warm * 1e3:.1f} ms = {warm / none:.2f}x;  adsref auto / llvmpipe: none "
              f"{res[('spot ' if name == 'spot' else '') + 'none, auto'][0] / none:.2f}x, map cold "
              f"{a_cold / cold:.2f}x, map warm {a_warm / warm:.2f}x")
    for name, (plain, smap) in scenes.items():
        p = peers[name]
        g_none, g_map = p.frame("none").copy(), p.frame("warm").copy()
        a_none, a_map = (adsref.render(s, layers=False) for s in (plain, smap))
        rel, differ, covered, shaded = llvmpipe_shadows.shadow_agreement(a_map, a_none, g_map, g_none)
        print(f"    agreement with adsref's map image, {name}: covered-pixel median relative difference {rel:.1e}, "
              f"shadow state differs on {differ} of {covered} covered pixels ({differ / max(covered, 1) * 100:.3f} %; "
              f"{shaded * 100:.1f} % in shadow)")
        p.release()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", type=int, default=1024)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--map-size", type=int, default=2048)
    args = ap.parse_args()
    adsref.tune_allocator()
    plain = sphere_on_plane(args.size, "none", args.map_size)
    exact, smap = (dataclasses.replace(plain, render=dataclasses.replace(plain.render, shadows=mode))
                   for mode in ("exact", "map"))   # one objects tuple: one cached geometry, BVH and map set
    t = time.perf_counter()
    adsref.render(smap, layers=False)
    first = time.perf_counter() - t
    sp_plain = spot_version(plain)
    sp_map = dataclasses.replace(sp_plain, render=smap.render)
    peers, renderer = llvmpipe_peers({"cube": smap, "spot": sp_map})
    cases = {"none, numpy": (plain, "numpy"), "none, auto": (plain, "auto"), "exact, numpy": (exact, "numpy"),
             "exact, auto": (exact, "auto"), "map (cold)": (smap, "auto"), "map (warm)": (smap, "auto"),
             "spot none, numpy": (sp_plain, "numpy"), "spot none, auto": (sp_plain, "auto"),
             "spot map (cold)": (sp_map, "auto"), "spot map (warm)": (sp_map, "auto")}
    res = run({**cases, **peer_cases(peers)}, args.repeats, cold=("map (cold)", "spot map (cold)"))
    gl = {name: res.pop(name)[0] for name in list(res) if name.startswith("llvmpipe ")}
    base_np, base_auto = res["none, numpy"][0], res["none, auto"][0]
    print(f"sphere (20480 triangles) on a plane, one point light (spot: one spot light), Phong, {args.size}^2, "
          f"median of {args.repeats}")
    for name, (seconds, r) in res.items():
        extra = f"  {r.stats['shadow_rays']} shadow rays" if r.stats["shadow_rays"] else ""
        print(f"  shadows {name:17} {seconds * 1e3:7.1f} ms  backend {r.stats['backend']}{extra}")
    auto = res["exact, auto"][1].stats["backend"]
    print(f"  exact / none, auto ({auto}): {res['exact, auto'][0] / base_auto:.2f}x   "
          f"exact / none, numpy: {res['exact, numpy'][0] / base_np:.2f}x   (target <= 2x)")
    t_map, cold = res["map (warm)"][0], res["map (cold)"][0]
    print(f"  map {args.map_size}^2 cube: cold (maps drawn) {cold * 1e3:.0f} ms = {cold / base_np:.2f}x numpy, "
          f"{cold / base_auto:.2f}x auto; warm (maps cached) {t_map / base_np:.2f}x numpy, {t_map / base_auto:.2f}x auto"
          f"   (target <= 2x)")
    s_np, s_auto = res["spot none, numpy"][0], res["spot none, auto"][0]
    t_map, cold = res["spot map (warm)"][0], res["spot map (cold)"][0]
    print(f"  spot, one {args.map_size}^2 map: cold (map drawn) {cold / s_np:.2f}x numpy, {cold / s_auto:.2f}x auto; "
          f"warm (map cached) {t_map / s_np:.2f}x numpy, {t_map / s_auto:.2f}x auto   (target <= 2x)")
    print(f"  the process's first map render (maps drawn, drjit's kernels compiled or loaded): {first * 1e3:.0f} ms")
    if peers:
        print_peer(peers, gl, res, renderer, {"cube": (plain, smap), "spot": (sp_plain, sp_map)})
    else:
        print(f"  llvmpipe peer: unavailable ({renderer}); adsref's figures only")
    for name in ("numpy", "auto"):
        shade = res[f"exact, {name}"][1].timings["shade"] - res[f"none, {name}"][1].timings["shade"]
        print(f"  shadows' share of the shade stage, {name} (thread-summed): {shade * 1e3:.1f} ms")
    ray_rate(plain)


if __name__ == "__main__":
    main()
