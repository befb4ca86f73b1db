"""Speed and memory benchmark of the adsref rasterizer against Mesa's llvmpipe (software OpenGL).

Run:  python comparisons/bench_raster.py [--quick] [--ssaa] [--targets] [--skip-memory] [--repeats N]

Run with ADSREF_THREADS=1 to measure one thread.

Cases (issues 2 and 11): an icosphere of 20480 triangles, one point light, Phong
shading with specular, at 512^2, 1024^2, 2048^2, and supersampled at 1024^2
(``ssaa = k`` is a k x k grid): ssaa 2 against llvmpipe at 2048^2
(the same 4.2M samples), ssaa 4 against llvmpipe at 2048^2 (issue 11's target:
16.8M samples against 4.2M) and at 4096^2 (the same 16.8M); bumpy icospheres of 1.3M and
5.2M triangles at 1024^2; a full-screen quad at 2048^2.  Then the scaling
sweep: icospheres of 5120 to 5.2M triangles at 1024^2 and the 20480- and
1.3M-triangle meshes at 512^2 to 4096^2, with adsref's and llvmpipe's cost per
triangle and per pixel.  ``--quick``: the 1024^2 sphere and the 1.3M mesh only; ``--ssaa``: the
supersampled cases and the 2048^2 sphere only; ``--targets``: issue 23's figures only (:func:`targets`).
Each case is rendered by adsref and by llvmpipe
(same camera, mesh, light and material) in the same run; the printed ratio is
adsref time / llvmpipe time (medians of the repeats, the two renderers' frames
alternating so both meet the same machine load; llvmpipe includes the read-back
of the float framebuffer, as adsref returns an array); ``--targets`` also prints ``paired``, the median of
the ratios of each adsref frame to the llvmpipe frame right after it (:func:`paired_ratio`).  adsref's Phong pass runs
on the backend ``auto`` picks (the drjit kernel where LLVM 16+ is found; set
ADSREF_BACKEND=numpy for the numpy reference).  Peak memory
of a 4096^2 render of the 1M-triangle mesh is measured in a child process
(``VmHWM``, its own peak resident set).  Also prints the cost of float64 per-sample positions (``geometry_precision``),
the first render of the process (drjit's start-up and the loading of its cached kernels), and the shading modes
(flat, Gouraud, none against Phong).
"""

from __future__ import annotations

import argparse
import dataclasses
import gc
import json
import os
import resource
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

import adsref
from adsref.pipeline.cameras import camera_frame
from adsref.geometry.world import build_geometry
from adsref.scene.model import Camera, Material, MeshData, PointLight, RenderSettings, Scene, SceneObject

KD = (0.8, 0.3, 0.2)
KS = (0.5, 0.5, 0.5)
SHININESS = 32.0
AMBIENT = (0.05, 0.05, 0.05)
LIGHT = PointLight(position=(-2.0, 2.0, 2.0), color=(6.0, 6.0, 6.0))


def sphere_scene(size: int, subdivisions: int = 5, mesh: MeshData | None = None, ssaa: int = 1,
                 shading: str = "phong") -> Scene:
    obj = SceneObject(mesh=mesh if mesh is not None else "sphere", params={"radius": 1.0, "subdivisions": subdivisions},
                      material=Material(ambient=KD, diffuse=KD, specular=KS, shininess=SHININESS))
    return Scene(render=RenderSettings(width=size, height=size, shading=shading, ssaa=ssaa),
                 camera=Camera(position=(0.0, 0.0, 3.0), target=(0.0, 0.0, 0.0), up=(0.0, 1.0, 0.0), fov=45.0,
                               near=0.1, far=20.0),  # explicit: OpenGL's depth buffer needs a sane near/far ratio
                 ambient=AMBIENT, objects=(obj,), lights=(LIGHT,))


def quad_scene(size: int) -> Scene:
    """A quad filling the whole view: a plane facing the camera, larger than the frustum."""
    obj = SceneObject(mesh="plane", params={"size": 4.0}, rotate=(90.0, 0.0, 0.0),
                      material=Material(ambient=KD, diffuse=KD, specular=KS, shininess=SHININESS))
    return Scene(render=RenderSettings(width=size, height=size, shading="phong"),
                 camera=Camera(position=(0.0, 0.0, 1.5), target=(0.0, 0.0, 0.0), up=(0.0, 1.0, 0.0), fov=90.0,
                               near=0.1, far=20.0),
                 ambient=AMBIENT, objects=(obj,), lights=(PointLight(position=(0.3, 0.4, 1.0), color=(1, 1, 1)),))


_MESHES: dict = {}
SSAA_CASES = [("ssaa 2 (peer 2048^2, =samples)", sphere_scene(1024, ssaa=2), 2048),
              ("ssaa 4 (peer 2048^2, target)", sphere_scene(1024, ssaa=4), 2048),
              ("ssaa 4 (peer 4096^2, =samples)", sphere_scene(1024, ssaa=4), 4096)]


def million_mesh(subdivisions: int = 8) -> MeshData:
    """A 1,310,720-triangle icosphere (subdivision 8; 9: 5,242,880) with a bumpy radius, so it is not a trivial
    sphere (built once per process)."""
    import trimesh

    if subdivisions in _MESHES:
        return _MESHES[subdivisions]
    m = trimesh.creation.icosphere(subdivisions=subdivisions)
    v = np.asarray(m.vertices)
    r = 1.0 + 0.05 * np.sin(7 * v[:, 0]) * np.sin(5 * v[:, 1]) * np.sin(6 * v[:, 2])
    _MESHES[subdivisions] = MeshData(vertices=v * r[:, None], faces=np.asarray(m.faces))
    return _MESHES[subdivisions]


def time_adsref(scene: Scene, repeats: int, layers: bool):
    """(median s, best-run stage timings, last result, first-render s): the first render also builds and caches the
    world-space geometry (like llvmpipe's untimed upload); the repeats reuse it."""
    cold = cold_render(scene, layers)
    frames = AdsrefFrames(scene, layers)
    for _ in range(repeats):
        frames()
    return frames.median(), frames.best_stages(), frames.last, cold


def cold_render(scene: Scene, layers: bool) -> float:
    """Seconds of the first render of ``scene``, which also builds and caches its world-space geometry."""
    t = time.perf_counter()
    adsref.render(scene, layers=layers)
    return time.perf_counter() - t


class AdsrefFrames:
    """Timed adsref renders of one scene, one per call (to interleave with the peer's frames)."""

    def __init__(self, scene: Scene, layers: bool):
        self.scene, self.layers = scene, layers
        self.times: list[float] = []
        self.stages: list[dict] = []
        self.last = None

    def __call__(self) -> None:
        t = time.perf_counter()
        self.last = adsref.render(self.scene, layers=self.layers)
        self.times.append(time.perf_counter() - t)
        self.stages.append(self.last.timings)

    def median(self) -> float:
        return statistics.median(self.times)

    def best_stages(self) -> dict:
        return self.stages[int(np.argmin(self.times))]


def time_llvmpipe(scene: Scene, repeats: int, interleave=None, size: int | None = None, resolve: int = 1):
    """llvmpipe's frames of ``scene`` (at ``size`` x ``size`` if given: the ssaa case's samples; ``resolve = k``:
    box-filtered by k x k on llvmpipe and read back at ``size / k``), alternating with ``interleave()``:
    ``((image, stats), renderer)``, or ``(None, why)`` where llvmpipe is missing."""
    import llvmpipe_peer   # the sibling module: this file runs as a script

    ok, why = llvmpipe_peer.available()
    if not ok:
        return None, why
    geo = build_geometry(scene)
    rs = scene.render
    if size is not None:
        rs = dataclasses.replace(rs, width=size, height=size)
    frame = camera_frame(scene.camera, rs.width, rs.height, geo.bounds)
    light = scene.lights[0]
    img, st = llvmpipe_peer.render_llvmpipe(
        geo.vertices.astype(np.float32), geo.normals.astype(np.float32), geo.faces.astype(np.int32),
        view=frame.view, proj=frame.proj, width=rs.width, height=rs.height, light_pos=light.position,
        light_color=light.color, ambient=scene.ambient, kd=KD, ks=KS, shininess=SHININESS, repeats=repeats,
        interleave=interleave, resolve=resolve)
    return (img, st), st["renderer"]


def agreement(a: np.ndarray, b: np.ndarray, mask: np.ndarray) -> float:
    """Median relative difference over pixels both cover (sanity check that both render the same thing)."""
    m = mask & (b.sum(-1) > 1e-3)
    return float(np.median(np.abs(a[m] - b[m]).sum(-1) / b[m].sum(-1))) if m.any() else float("nan")


def memory_child(size: int) -> None:
    adsref.tune_allocator()
    scene = sphere_scene(size, mesh=million_mesh())
    t = time.perf_counter()
    res = adsref.render(scene)
    dt = time.perf_counter() - t
    print(json.dumps({"peak_mib": peak_rss_mib(), "seconds": dt, "covered": int(res.mask.sum())}))


def peak_rss_mib() -> float:
    """Peak resident memory of this process's own address space: ``VmHWM`` (Linux; it starts afresh at exec),
    else ``ru_maxrss``, which Linux carries over from the forking parent, so a large parent inflates it."""
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) / 1024.0
    except OSError:
        pass
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def run_case(scene: Scene, repeats: int, peer_size: int | None = None, layers_too: bool = True) -> dict:
    """One case: adsref's cold render, then its frames alternating with llvmpipe's; medians in seconds."""
    gc.collect()
    cold = cold_render(scene, layers=False)
    frames = AdsrefFrames(scene, layers=False)   # timed alternately with llvmpipe's frames
    peer, renderer = time_llvmpipe(scene, repeats, interleave=frames, size=peer_size)
    if peer is None:
        for _ in range(repeats):
            frames()
    row = {"cold": cold, "adsref": frames.median(), "stages": frames.best_stages(), "renderer": renderer,
           "llvmpipe": float("nan"), "agree": float("nan"), "layers": float("nan")}
    if layers_too:
        row["layers"] = time_adsref(scene, max(3, repeats // 2), layers=True)[0]
    if peer is not None:
        img, st = peer
        row["llvmpipe"] = st["median_s"]
        if peer_size is None:
            row["agree"] = agreement(frames.last.rgb, img, frames.last.mask)
    row["ratio"] = row["adsref"] / row["llvmpipe"]
    row["paired"] = paired_ratio(frames.times, peer[1]["times_s"]) if peer is not None else float("nan")
    return row


def paired_ratio(ours: list[float], peers: list[float]) -> float:
    """The median of the ratios of adsref's frame to the llvmpipe frame drawn right after it: the frames alternate,
    so each pair ran at nearly the same moment, and a drift in this machine's speed during the run (which moves
    both medians, not always together) cancels within each pair."""
    return statistics.median(a / b for a, b in zip(ours, peers, strict=True))


def print_cases(cases, repeats: int) -> str:
    print(f"{'case':<32}{'size':>7}{'rgb ms':>9}{'+layers':>9}{'cold':>8}{'llvmpipe':>10}{'ratio':>7}"
          f"{'agree':>9}   adsref rgb-only stages (ms)")
    renderer = None
    for name, scene, peer_size in cases:
        row = run_case(scene, repeats, peer_size)
        renderer = row["renderer"]
        st_txt = " ".join(f"{k}={v * 1e3:.1f}" for k, v in row["stages"].items() if k != "total")
        size = scene.render.width
        print(f"{name:<32}{size:>5}^2{row['adsref'] * 1e3:>9.1f}{row['layers'] * 1e3:>9.1f}{row['cold'] * 1e3:>8.0f}"
              f"{row['llvmpipe'] * 1e3:>10.1f}{row['ratio']:>7.2f}{row['agree']:>9.1e}   {st_txt}", flush=True)
    return renderer


def scaling(repeats: int) -> None:
    """Time against triangles (1024^2) and against pixels (20480 and 1.3M triangles): each renderer's cost per
    triangle and per pixel, and the slope between neighbouring rows (the marginal cost)."""
    print("scaling: ns/tri = time / triangles, ns/px = time / pixels; marginal = the slope from the row above")
    print(f"{'triangles':>10}{'size':>7}{'adsref ms':>11}{'llvmpipe ms':>13}{'ratio':>7}{'adsref ns/tri':>15}"
          f"{'marginal':>10}{'llvmpipe ns/tri':>17}{'marginal':>10}{'adsref ns/px':>14}{'llvmpipe ns/px':>16}")
    series = [[(4, 1024), (5, 1024), (6, 1024), (7, 1024), (8, 1024), (9, 1024)],
              [(5, 512), (5, 1024), (5, 2048), (5, 4096)], [(8, 512), (8, 1024), (8, 2048), (8, 4096)]]
    for rows in series:
        prev = None
        for sub, size in rows:
            mesh = million_mesh(sub) if sub >= 8 else None
            scene = sphere_scene(size, subdivisions=sub, mesh=mesh)
            row = run_case(scene, repeats, layers_too=False)
            n = 20 * 4 ** sub
            px = size * size
            marg = ["", ""]
            if prev is not None and prev[0] != n:
                marg = [f"{(row[k] - prev[2][k]) / (n - prev[0]) * 1e9:.1f}" for k in ("adsref", "llvmpipe")]
            print(f"{n:>10}{size:>5}^2{row['adsref'] * 1e3:>11.1f}{row['llvmpipe'] * 1e3:>13.1f}{row['ratio']:>7.2f}"
                  f"{row['adsref'] / n * 1e9:>15.1f}{marg[0]:>10}{row['llvmpipe'] / n * 1e9:>17.1f}{marg[1]:>10}"
                  f"{row['adsref'] / px * 1e9:>14.2f}{row['llvmpipe'] / px * 1e9:>16.2f}", flush=True)
            prev = (n, px, row)
        print()


def shading_modes(repeats: int) -> None:
    """adsref alone on the 1024^2 sphere and the 1.3M mesh in each shading mode (medians, ms, with stages)."""
    for label, mesh in (("sphere 20480 tris", None), ("mesh 1310720 tris", million_mesh())):
        parts = []
        for mode in ("phong", "gouraud", "flat", "none"):
            scene = sphere_scene(1024, mesh=mesh, shading=mode)
            med, stages, res, _ = time_adsref(scene, repeats, layers=False)
            parts.append(f"{mode} {med * 1e3:.1f} (setup {stages['setup'] * 1e3:.1f}, {res.stats['backend']})")
        print(f"shading modes, {label} 1024^2: " + "; ".join(parts))


FIRST_CHILD = r"""
import json, sys, time
t0 = time.perf_counter()
import adsref
from adsref.backends import runtime
t1 = time.perf_counter()
size = int(sys.argv[2])   # sphere_scene(size), as a user's scene file gives it
scene = adsref.scene_from_dict({
    "render": {"width": size, "height": size, "shading": "phong"}, "ambient": {"color": [0.05, 0.05, 0.05]},
    "camera": {"position": [0, 0, 3], "target": [0, 0, 0], "up": [0, 1, 0], "fov": 45, "near": 0.1, "far": 20},
    "objects": [{"mesh": "sphere", "radius": 1.0, "subdivisions": 5, "material": {"ambient": [0.8, 0.3, 0.2],
                 "diffuse": [0.8, 0.3, 0.2], "specular": [0.5, 0.5, 0.5], "shininess": 32}}],
    "lights": [{"type": "point", "position": [-2, 2, 2], "color": [6, 6, 6]}]})
t2 = time.perf_counter()
if sys.argv[3] == "started":        # the parts before the render paid first: drjit, the render modules
    runtime.drjit_llvm()
    from adsref.pipeline import render as _
t3 = time.perf_counter()
first = adsref.render(scene, layers=False)
t4 = time.perf_counter()
times = []
for _ in range(int(sys.argv[4])):
    t = time.perf_counter(); r = adsref.render(scene, layers=False); times.append(time.perf_counter() - t)
print(json.dumps({"import_s": t1 - t0, "started_s": t3 - t2, "first_s": t4 - t3, "warm_s": sorted(times)[len(times) // 2],
                  "backend": first.stats["backend"], "warm_backend": r.stats["backend"],
                  "geometry_s": first.timings["geometry"], "setup_s": first.timings["setup"]}))
"""


def first_render(size: int, mode: str, warm: int = 7, mesh_cache: bool = True) -> dict:
    """A fresh process's first render of the ``size``^2 sphere with the default backend (``auto``), against the
    median of ``warm`` renders after it; ``mode="started"``: drjit and the render modules imported first;
    ``mesh_cache=False``: the built-in sphere made by trimesh, not read from adsref's mesh cache on disk."""
    env = dict(os.environ) if mesh_cache else {**os.environ, "ADSREF_CACHE_DIR": "off"}
    out = subprocess.run([sys.executable, "-c", FIRST_CHILD, "", str(size), mode, str(warm)],
                         capture_output=True, text=True, check=True, env=env)
    return json.loads(out.stdout.strip().splitlines()[-1])


def targets(repeats: int, sphere_only: bool = False) -> None:
    """Issue 23's figures, adsref's default backend against llvmpipe in the same run: the 20480-triangle sphere at
    1024^2 (steady state), 5.2M triangles at 1024^2, ssaa 2 and 4 at 1024^2 against llvmpipe at the same samples
    ((kN)^2), box-filtered to 1024^2 on llvmpipe and read back at 1024^2 ("fair") and read back at (kN)^2
    unresolved, and the first render of a process against a warm one."""
    # the default backend's steady state: "auto" shades a process's first small renders with numpy until the
    # savings forgone pay drjit's start-up; starting drjit first skips that detour (measured below on its own)
    adsref.render(sphere_scene(16), layers=False, backend=os.environ.get("ADSREF_BACKEND") or "drjit")
    print(f"{'case':<56}{'adsref ms':>10}{'llvmpipe ms':>12}{'ratio':>7}{'paired':>8}  target")
    rows = [("sphere 20480 tris 1024^2, steady", sphere_scene(1024), None, "<= 0.8"),
            (f"mesh {len(million_mesh(9).faces)} tris 1024^2", sphere_scene(1024, mesh=million_mesh(9)), None,
             "<= 1.3")]
    for name, scene, _, goal in rows[:1] if sphere_only else rows:
        row = run_case(scene, repeats, layers_too=False)
        print(f"{name:<56}{row['adsref'] * 1e3:>10.1f}{row['llvmpipe'] * 1e3:>12.1f}{row['ratio']:>7.2f}"
              f"{row['paired']:>8.2f}  {goal}",
              flush=True)
    if sphere_only:   # the first row alone, with its stages (one render's): a short run for before/after checks
        print("stages " + " ".join(f"{k}={v * 1e3:.1f}" for k, v in row["stages"].items() if k != "total"))
        return
    for k in (2, 4):
        scene = sphere_scene(1024, ssaa=k)
        cold_render(scene, layers=False)
        frames = AdsrefFrames(scene, layers=False)
        peers = {}
        for label, resolve in (("fair: resolved on llvmpipe, 1024^2 read", k), ("read-back of the large image", 1)):
            ours = len(frames.times)        # adsref's frames from here on alternate with this peer's
            peer, _ = time_llvmpipe(scene, repeats, interleave=frames, size=1024 * k, resolve=resolve)
            peers[label] = ((peer[1]["median_s"], paired_ratio(frames.times[ours:], peer[1]["times_s"]))
                            if peer is not None else (float("nan"), float("nan")))
        for label, (peer_s, paired) in peers.items():
            name = f"ssaa {k} vs {1024 * k}^2, {label}"
            print(f"{name:<56}{frames.median() * 1e3:>10.1f}{peer_s * 1e3:>12.1f}{frames.median() / peer_s:>7.2f}"
                  f"{paired:>8.2f}  <= 1.0", flush=True)
    first_render(1024, "started")   # the mesh cache on disk holds the sphere (as after any earlier run)
    for mode, label, kept in (("cold", "a fresh process", True),
                              ("started", "drjit and the render modules imported first", True),
                              ("started", "the same, the sphere made by trimesh (no mesh cache)", False)):
        runs = [first_render(1024, mode, mesh_cache=kept) for _ in range(5)]
        f = statistics.median(r["first_s"] for r in runs)
        w = statistics.median(r["warm_s"] for r in runs)
        extra = f"; before it: import adsref {statistics.median(r['import_s'] for r in runs) * 1e3:.0f} ms"
        if mode == "started":
            extra = f"; those imports {statistics.median(r['started_s'] for r in runs) * 1e3:.0f} ms"
        print(f"first render 1024^2 ({label}): {f * 1e3:.0f} ms against warm {w * 1e3:.1f} ms = {f / w:.2f}x "
              f"(target <= 2); first on {runs[0]['backend']}, warm on {runs[0]['warm_backend']}; geometry "
              f"{statistics.median(r['geometry_s'] for r in runs) * 1e3:.0f} ms{extra}", flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeats", type=int, default=15)
    ap.add_argument("--quick", action="store_true", help="only the 1024^2 sphere and the 1.3M-triangle mesh")
    ap.add_argument("--ssaa", action="store_true", help="only the supersampled cases and the 2048^2 sphere")
    ap.add_argument("--targets", action="store_true", help="only issue 23's figures (targets())")
    ap.add_argument("--sphere", action="store_true", help="with --targets: only its first row, the 1024^2 sphere")
    ap.add_argument("--skip-memory", action="store_true")
    ap.add_argument("--skip-scaling", action="store_true")
    ap.add_argument("--memory-child", type=int, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.memory_child:
        memory_child(args.memory_child)
        return

    tuned = adsref.tune_allocator()
    if args.targets:   # first the fresh processes' first renders, then this process's cases
        print(f"machine: {os.cpu_count()} cores; load {os.getloadavg()[0]:.2f}; adsref {adsref.__version__}")
        targets(min(args.repeats, 9), sphere_only=args.sphere)
        print(f"load after: {os.getloadavg()[0]:.2f}")
        return
    tiny = sphere_scene(16)
    t = time.perf_counter()   # the first render starts the kernels ("auto" would keep numpy for small images)
    try:
        first = adsref.render(tiny, layers=False, backend=os.environ.get("ADSREF_BACKEND") or "drjit")
    except ValueError:        # no kernels here: "auto" says why
        first = adsref.render(tiny, layers=False)
    first_s = time.perf_counter() - t
    t = time.perf_counter()
    adsref.render(tiny, layers=False)
    print(f"machine: {os.cpu_count()} cores; numpy {np.__version__}; adsref {adsref.__version__}; "
          f"threads {os.environ.get('ADSREF_THREADS', 'all')}; malloc tuning {'on' if tuned else 'off'}; "
          f"Phong backend {first.stats['backend']}")
    print(f"first render of the process (16^2 sphere: drjit start-up, cached kernels loaded, the geometry built): "
          f"{first_s * 1e3:.0f} ms; the same again: {(time.perf_counter() - t) * 1e3:.1f} ms")
    print("rgb ms: median render without the layer images (what llvmpipe produces); +layers: with them; cold: the "
          "first render of the case, building the geometry; ratio = rgb / llvmpipe; agree: median relative difference")
    big = million_mesh()
    cases = [("sphere 20480 tris", sphere_scene(1024), None),
             (f"mesh {len(big.faces)} tris", sphere_scene(1024, mesh=big), None)]
    if not args.quick:
        huge = million_mesh(9)
        cases = [("sphere 20480 tris", sphere_scene(512), None), cases[0],
                 ("sphere 20480 tris", sphere_scene(2048), None),
                 *SSAA_CASES, cases[1],
                 (f"mesh {len(huge.faces)} tris", sphere_scene(1024, mesh=huge), None),
                 ("full-screen quad", quad_scene(2048), None)]
    if args.ssaa:
        cases = [("sphere 20480 tris", sphere_scene(2048), None), *SSAA_CASES]
    renderer = print_cases(cases, args.repeats if not args.quick else min(args.repeats, 9))
    if args.ssaa:
        return
    print(f"peer: {renderer}")
    if args.quick:
        return
    if not args.skip_scaling:
        scaling(max(3, args.repeats // 3))
    shading_modes(max(3, args.repeats // 3))
    # per-sample position precision: auto (the default: float64 only where float32 cannot resolve L - P) against
    # float64 and float32 everywhere
    base = sphere_scene(1024)
    times = {}
    for prec in ("auto", "float64", "float32"):
        sc = dataclasses.replace(base, render=dataclasses.replace(base.render, geometry_precision=prec))
        times[prec] = time_adsref(sc, args.repeats, layers=False)[0]
    print("geometry precision, sphere 1024^2 rgb: " + ", ".join(f"{k} {v * 1e3:.1f} ms" for k, v in times.items())
          + f" (float64 everywhere costs {100 * (times['float64'] / times['float32'] - 1):+.0f} %)")
    if not args.skip_memory:
        out = subprocess.run([sys.executable, __file__, "--memory-child", "4096"], capture_output=True, text=True)
        if out.returncode != 0:
            print("memory run failed:", out.stderr[-2000:])
        else:
            m = json.loads(out.stdout.strip().splitlines()[-1])
            print(f"4096^2, {len(million_mesh().faces)} triangles: peak RSS {m['peak_mib']:.0f} MiB "
                  f"(target < 2048 MiB), {m['seconds']:.2f} s")


if __name__ == "__main__":
    main()
