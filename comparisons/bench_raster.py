"""Speed and memory benchmark of the adsref rasterizer against Mesa's llvmpipe (software OpenGL).

Run:  python comparisons/bench_raster.py [--quick] [--skip-memory] [--repeats N]

Run with ADSREF_THREADS=1 to measure one thread.

Cases (issue 2): an icosphere of 20480 triangles, one point light, Phong
shading with specular, at 512^2, 1024^2, 2048^2; a 1M-triangle mesh at 1024^2;
a full-screen quad at 2048^2.  Each case is rendered by adsref and by llvmpipe
(same camera, mesh, light and material) in the same run; the printed ratio is
adsref time / llvmpipe time (medians of the repeats, the two renderers' frames
alternating so both meet the same machine load; llvmpipe includes the read-back
of the float framebuffer, as adsref returns an array).  adsref's Phong pass runs
on the backend ``auto`` picks (the drjit kernel where LLVM 16+ is found; set
ADSREF_BACKEND=numpy for the numpy reference).  Peak memory
of a 4096^2 render of the 1M-triangle mesh is measured in a child process
(``VmHWM``, its own peak resident set).  Also prints the cost of float64 per-sample positions (``geometry_precision``).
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


def sphere_scene(size: int, subdivisions: int = 5, mesh: MeshData | None = None) -> Scene:
    obj = SceneObject(mesh=mesh if mesh is not None else "sphere", params={"radius": 1.0, "subdivisions": subdivisions},
                      material=Material(ambient=KD, diffuse=KD, specular=KS, shininess=SHININESS))
    return Scene(render=RenderSettings(width=size, height=size, shading="phong"),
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


def million_mesh() -> MeshData:
    """A 1,310,720-triangle icosphere (subdivision 8) with a bumpy radius, so it is not a trivial sphere."""
    import trimesh

    m = trimesh.creation.icosphere(subdivisions=8)
    v = np.asarray(m.vertices)
    r = 1.0 + 0.05 * np.sin(7 * v[:, 0]) * np.sin(5 * v[:, 1]) * np.sin(6 * v[:, 2])
    return MeshData(vertices=v * r[:, None], faces=np.asarray(m.faces))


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


def time_llvmpipe(scene: Scene, repeats: int, interleave=None):
    import llvmpipe_peer   # the sibling module: this file runs as a script

    ok, why = llvmpipe_peer.available()
    if not ok:
        return None, why
    geo = build_geometry(scene)
    rs = scene.render
    frame = camera_frame(scene.camera, rs.width, rs.height, geo.bounds)
    light = scene.lights[0]
    img, st = llvmpipe_peer.render_llvmpipe(
        geo.vertices.astype(np.float32), geo.normals.astype(np.float32), geo.faces.astype(np.int32),
        view=frame.view, proj=frame.proj, width=rs.width, height=rs.height, light_pos=light.position,
        light_color=light.color, ambient=scene.ambient, kd=KD, ks=KS, shininess=SHININESS, repeats=repeats,
        interleave=interleave)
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


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeats", type=int, default=15)
    ap.add_argument("--quick", action="store_true", help="only the 1024^2 sphere")
    ap.add_argument("--skip-memory", action="store_true")
    ap.add_argument("--memory-child", type=int, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.memory_child:
        memory_child(args.memory_child)
        return

    tuned = adsref.tune_allocator()
    print(f"machine: {os.cpu_count()} cores; numpy {np.__version__}; adsref {adsref.__version__}; "
          f"threads {os.environ.get('ADSREF_THREADS', 'all')}; malloc tuning {'on' if tuned else 'off'}; "
          f"Phong backend {adsref.render(sphere_scene(16), layers=False).stats['backend']}")
    print("rgb ms: median render without the layer images (what llvmpipe produces); +layers: with them; cold: the "
          "first render, building the geometry; ratio = rgb / llvmpipe; agree: median relative difference")
    cases = [("sphere 20480 tris", sphere_scene, 1024)]
    if not args.quick:
        big = million_mesh()
        cases = [("sphere 20480 tris", sphere_scene, 512), ("sphere 20480 tris", sphere_scene, 1024),
                 ("sphere 20480 tris", sphere_scene, 2048),
                 (f"mesh {len(big.faces)} tris", lambda s: sphere_scene(s, mesh=big), 1024),
                 ("full-screen quad", quad_scene, 2048)]
    header = (f"{'case':<24}{'size':>7}{'rgb ms':>9}{'+layers':>9}{'cold':>8}{'llvmpipe':>10}{'ratio':>7}"
              f"{'agree':>9}   adsref rgb-only stages (ms)")
    print(header)
    renderer = None
    for name, make, size in cases:
        scene = make(size)
        gc.collect()
        cold = cold_render(scene, layers=False)
        frames = AdsrefFrames(scene, layers=False)   # timed alternately with llvmpipe's frames
        peer, renderer = time_llvmpipe(scene, args.repeats, interleave=frames)
        if peer is None:
            for _ in range(args.repeats):
                frames()
        med, stages, res = frames.median(), frames.best_stages(), frames.last
        med_layers, _, _, _ = time_adsref(scene, max(3, args.repeats // 2), layers=True)
        if peer is None:
            lp, ratio, agree = float("nan"), float("nan"), float("nan")
        else:
            img, st = peer
            lp = st["median_s"]
            ratio = med / lp
            agree = agreement(res.rgb, img, res.mask)
        st_txt = " ".join(f"{k}={v * 1e3:.1f}" for k, v in stages.items() if k != "total")
        print(f"{name:<24}{size:>5}^2{med * 1e3:>9.1f}{med_layers * 1e3:>9.1f}{cold * 1e3:>8.0f}{lp * 1e3:>10.1f}"
              f"{ratio:>7.2f}{agree:>9.1e}   {st_txt}", flush=True)
    print(f"peer: {renderer}")
    # per-sample position precision: auto (the default: float64 only where float32 cannot resolve L - P) against
    # float64 and float32 everywhere
    base = sphere_scene(1024)
    times = {}
    for prec in ("auto", "float64", "float32"):
        sc = dataclasses.replace(base, render=dataclasses.replace(base.render, geometry_precision=prec))
        times[prec] = time_adsref(sc, args.repeats, layers=False)[0]
    print("geometry precision, sphere 1024^2 rgb: " + ", ".join(f"{k} {v * 1e3:.1f} ms" for k, v in times.items())
          + f" (float64 everywhere costs {100 * (times['float64'] / times['float32'] - 1):+.0f} %)")
    if not args.skip_memory and not args.quick:
        out = subprocess.run([sys.executable, __file__, "--memory-child", "4096"], capture_output=True, text=True)
        if out.returncode != 0:
            print("memory run failed:", out.stderr[-2000:])
        else:
            m = json.loads(out.stdout.strip().splitlines()[-1])
            print(f"4096^2, {len(million_mesh().faces)} triangles: peak RSS {m['peak_mib']:.0f} MiB "
                  f"(target < 2048 MiB), {m['seconds']:.2f} s")


if __name__ == "__main__":
    main()
