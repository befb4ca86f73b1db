"""Scale of sweeps (issue 13): points per minute, the share of time in Mitsuba, the scheduling overhead per
point, and a one-reference sweep against separate ``adsref compare`` runs.

Run:  python comparisons/bench_sweep.py [--separate 6] [--workers 2]

1. A 100-point sweep of the bundled ``validation_lambert.toml`` (64 x 48): 10 light positions x 5 SSAA levels x
   2 shading modes, so 10 Mitsuba renders, on the process pool and on a Dask LocalCluster (2 workers each),
   each from an empty directory.  Printed: points per minute (wall time including worker start-up and the
   report), the share of the workers' time spent on Mitsuba renders, and the scheduling overhead per point,
   from a second run with the references cached and the results removed:
   ``(workers x (last finish - first start) - sum of the workers' busy time) / points``, the time a worker
   slot stood idle per point between the first and the last point, as a share of a point's time (target
   under 5 %).
2. A 100-point adsref-only sweep on one scene (5 SSAA levels x 4 shading modes x 5 attenuation models: one
   shared Mitsuba render) against ``adsref compare`` run separately per point (each a fresh process, as a
   user's loop over the CLI would; ``--no-curves``, the cheapest compare), measured on ``--separate`` points
   (half before the sweep, half after, so both meet the same machine load) and scaled to 100.
3. The parent's own costs at scale: planning a 10^4-point sweep (per point), writing one row, reading the
   compacted table.

Needs ``pip install -e '.[bench]'`` (tomli-w writes the separate runs' scene files).
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from adsref.scene import bundled

SCENE = bundled.path("validation_lambert")
SHARED = """
scene = "{scene}"
[harness]
spp = 16
[[axes]]
key = "lights[0].position"
values = {positions}
[[axes]]
key = "render.ssaa"
values = [1, 2, 3, 4, 5]
[[axes]]
key = "render.shading"
values = ["gouraud", "phong"]
"""
ONE_REFERENCE = """
scene = "{scene}"
[harness]
spp = 16
[[axes]]
key = "render.ssaa"
values = [1, 2, 3, 4, 5]
[[axes]]
key = "render.shading"
values = ["flat", "gouraud", "phong", "none"]
[[axes]]
key = "lights[0].attenuation"
values = [[0, 0, 1], {{model = "ue4", radius = 10}}, {{model = "frostbite", radius = 10}},
          {{model = "unity_urp", range = 10}}, {{model = "opengl", constant = 1, linear = 0, quadratic = 1}}]
"""


def _sweep_file(tmp: Path, text: str, name: str) -> Path:
    path = tmp / name
    path.write_text(text)
    return path


def overhead(df, workers: int) -> tuple[float, float]:
    """Idle worker-slot time per point between the first point's start and the last point's finish,
    ``(workers x span - sum of worker_s) / points``, and the mean busy time of a point (``worker_s``).  Measured
    on a rerun whose Mitsuba references are all cached, so that only points occupy the slots."""
    fin = (df["finished"] - df["finished"].min()).dt.total_seconds().to_numpy()
    busy = df["worker_s"].to_numpy(float)
    start = float((fin - busy).min())
    idle = workers * (float(fin.max()) - start) - busy.sum()
    return idle / len(df), float(busy.mean())


def run_one(path: Path, out: Path, workers: int, scheduler: str | None) -> dict:
    """The sweep from an empty directory (points per minute, Mitsuba's share), then again with its results
    removed and its references kept (the scheduling overhead)."""
    import shutil

    from adsref.sweep import run_sweep

    t = time.perf_counter()
    df = run_sweep(path, out, workers=workers, scheduler=scheduler, progress=False)
    wall = time.perf_counter() - t
    assert (df["status"] == "ok").all(), df[df["status"] != "ok"]["error"].tolist()
    mitsuba = float(df.loc[~df["mitsuba_cached"], "mitsuba_s"].sum())
    shutil.rmtree(out / "results.parquet")
    again = run_sweep(path, out, workers=workers, scheduler=scheduler, progress=False, report=False)
    per_point_idle, busy = overhead(again, workers)
    return {"points": len(df), "wall": wall, "ppm": 60 * len(df) / wall,
            "mitsuba_share": mitsuba / (mitsuba + float(df["worker_s"].sum())),
            "idle": per_point_idle, "busy": busy, "refs": int((~df["mitsuba_cached"]).sum())}


def separate_compares(path: Path, tmp: Path, n: int, offset: int) -> list[float]:
    """``adsref compare`` of n of the one-reference sweep's points, each in a fresh process."""
    import tomli_w

    from adsref.sweep.plan import make_plan
    from adsref.sweep.spec import load_sweep, resolve

    plan = make_plan(load_sweep(path))
    times = []
    for k in range(n):
        point = plan.points[(offset + k) * 7 % len(plan.points)]
        scene = tmp / f"point{offset + k}.toml"
        scene.write_text(tomli_w.dumps(resolve(plan.sweep, point.values)[0]))
        t = time.perf_counter()
        subprocess.run([sys.executable, "-m", "adsref.cli", "compare", str(scene), "--out", str(tmp / f"cmp{k}"),
                        "--spp", str(point.harness["spp"]), "--variant", point.harness["variant"], "--no-curves"],
                       check=True, capture_output=True)
        times.append(time.perf_counter() - t)
    return times


def planning_and_writing(tmp: Path, n_side: int = 100) -> tuple[float, float, float]:
    """Seconds per point to plan (validate, id, reference key) a n_side^2-point sweep, to write a row, and
    to read the compacted table back."""
    from adsref.sweep.plan import make_plan
    from adsref.sweep.run import make_row
    from adsref.sweep.spec import load_sweep
    from adsref.sweep.store import ResultStore, axis_type, load_results, schema

    text = (f'scene = "{SCENE}"\n[[axes]]\nkey = "camera.fov"\nrange = {{start = 20.0, stop = 60.0, num = {n_side}}}\n'
            f'[[axes]]\nkey = "lights[0].color"\nrange = {{start = 1.0, stop = 40.0, num = {n_side}}}\n')
    sweep = load_sweep(_sweep_file(tmp, text, "plan.toml"))
    t = time.perf_counter()
    plan = make_plan(sweep)
    t_plan = (time.perf_counter() - t) / len(plan.points)
    store = ResultStore(tmp / "rows", schema(sweep.axes))
    columns = [(ax.key, axis_type(ax.values)) for ax in sweep.axes]
    result = {"rmse": 0.1, "relmse": 0.1, "max_abs": 0.1, "psnr": 30.0, "cie2000_mean": 1.0, "flip_mean": 0.1,
              "adsref_s": 0.01, "mitsuba_s": 1.0, "worker_s": 0.02}
    k = min(2000, len(plan.points))
    t = time.perf_counter()
    for point in plan.points[:k]:
        store.write(make_row(point, columns, result, None, cached=True))
    t_write = (time.perf_counter() - t) / k
    store.compact()
    t = time.perf_counter()
    assert len(load_results(tmp / "rows")) == k
    return t_plan, t_write, time.perf_counter() - t


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--separate", type=int, default=6, help="separate compare runs measured (scaled to 100)")
    args = ap.parse_args()
    from adsref.harness.variant import choose_variant

    print(f"Mitsuba variant: {choose_variant(None)[0]}; {args.workers} workers")
    with tempfile.TemporaryDirectory(prefix="bench_sweep_") as d:
        tmp = Path(d)
        positions = [[0.4 * i - 1.8, 2, 5] for i in range(10)]
        shared = _sweep_file(tmp, SHARED.format(scene=SCENE, positions=positions), "shared.toml")
        for label, scheduler in (("process pool", None), ("LocalCluster", "local")):
            r = run_one(shared, tmp / label.replace(" ", "_"), args.workers, scheduler)
            print(f"{label}: {r['points']} points, {r['refs']} Mitsuba renders in {r['wall']:.1f} s = "
                  f"{r['ppm']:.0f} points/min; Mitsuba {100 * r['mitsuba_share']:.0f} % of the workers' time; "
                  f"idle slot time {r['idle'] * 1e3:.1f} ms per point = {100 * r['idle'] / r['busy']:.1f} % of a "
                  f"point's {r['busy'] * 1e3:.0f} ms")
        t_plan, t_write, t_read = planning_and_writing(tmp)
        print(f"planning: {t_plan * 1e6:.0f} us per point (10^4 points validated, named, keyed); writing a row: "
              f"{t_write * 1e3:.2f} ms; reading 2000 compacted rows: {t_read * 1e3:.0f} ms")
        one = _sweep_file(tmp, ONE_REFERENCE.format(scene=SCENE), "one_reference.toml")
        half = max(1, args.separate // 2)
        before = separate_compares(one, tmp, half, 0)
        r = run_one(one, tmp / "one", args.workers, None)
        after = separate_compares(one, tmp, args.separate - half, half)
        per = statistics.median(before + after)
        print(f"one-reference sweep: {r['points']} points in {r['wall']:.1f} s ({r['refs']} Mitsuba render); "
              f"separate `adsref compare --no-curves`: median {per:.2f} s each, x {r['points']} = "
              f"{per * r['points']:.0f} s; sweep {per * r['points'] / r['wall']:.1f}x faster")


if __name__ == "__main__":
    main()
