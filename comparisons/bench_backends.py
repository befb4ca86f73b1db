"""Which backend is faster for a one-shot render, and what ``backend = "auto"`` picks (issue 12 item 7).

Each case runs in fresh Python processes, as a CLI render does: the first render of the process with
``--backend numpy``, with ``drjit`` (paying drjit's start-up and the kernel's compile or disk-cache load), and
with ``auto``; then warm renders of the same scene give each backend's per-sample cost.  Printed: the times,
the ratio, auto's choice and whether it was the faster one, and the warm saving per sample and per light that
``adsref.backends.select`` assumes (``SAVED_S_PER_SAMPLE``, ``SAVED_S_PER_SAMPLE_LIGHT``, ``STARTUP_S``).

    python comparisons/bench_backends.py [--quick]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys

CHILD = r"""
import json, sys, time
import adsref
size, lights, backend, warm = int(sys.argv[1]), int(sys.argv[2]), sys.argv[3], int(sys.argv[4])
L = [{"type": "point", "position": [2 - i, 2, 3], "color": [3, 3, 3]} for i in range(lights)]
s = adsref.scene_from_dict({"render": {"width": size, "height": size}, "camera": {"position": [0, 0, 3.2], "fov": 40},
    "objects": [{"mesh": "sphere", "subdivisions": 5, "material": {"specular": [0.4] * 3}}], "lights": L})
t = time.perf_counter(); r = adsref.render(s, backend=backend); first = time.perf_counter() - t
times = []
for _ in range(warm):
    t = time.perf_counter(); adsref.render(s, backend=backend); times.append(time.perf_counter() - t)
print(json.dumps({"first": first, "warm": sorted(times)[len(times) // 2] if times else None,
                  "backend": r.stats["backend"], "covered": int(r.mask.sum())}))
"""


def child(size: int, lights: int, backend: str, warm: int) -> dict:
    out = subprocess.run([sys.executable, "-c", CHILD, str(size), str(lights), backend, str(warm)],
                         capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer sizes and repeats")
    args = ap.parse_args()
    sizes = [256, 1024] if args.quick else [256, 512, 1024, 2048]
    repeats = 1 if args.quick else 3
    print(f"{'size':>6} {'lights':>6} {'numpy 1st':>10} {'drjit 1st':>10} {'auto 1st':>9} {'auto ran':>10} "
          f"{'right?':>6} {'saved/sample':>13}")
    for size in sizes:
        for lights in (1, 3):
            runs = {b: [child(size, lights, b, 5) for _ in range(repeats)] for b in ("numpy", "drjit", "auto")}
            first = {b: min(r["first"] for r in v) for b, v in runs.items()}
            warm = {b: min(r["warm"] for r in v) for b, v in runs.items()}
            ran = runs["auto"][0]["backend"]
            faster = "numpy" if first["numpy"] <= first["drjit"] else "drjit-llvm"
            saved = (warm["numpy"] - warm["drjit"]) / (size * size)
            print(f"{size:>6} {lights:>6} {first['numpy'] * 1e3:>8.0f}ms {first['drjit'] * 1e3:>8.0f}ms "
                  f"{first['auto'] * 1e3:>7.0f}ms {ran:>10} {'yes' if ran == faster else 'no':>6} "
                  f"{saved * 1e9:>10.1f} ns")


if __name__ == "__main__":
    main()
