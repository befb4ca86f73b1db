"""Memory benchmark: the measured peak of renders (VmHWM) against :mod:`adsref.pipeline.budget`'s estimate.

Each case runs in a fresh process: the scene is built, drjit started where the
backend needs it, the process's peak RSS reset (``/proc/self/clear_refs`` 5),
the scene rendered, and the rise of ``VmHWM`` over the resident size before the
render printed beside the estimate and their ratio.  ``--fit`` also prints the
least-squares per-pixel, per-sample and per-triangle bytes that the budget's
constants came from (numpy's ``lstsq`` on these cases).

    python comparisons/bench_memory.py [--fit] [--backend numpy|drjit|both]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys

import numpy as np

# (label, width, height, ssaa, sphere subdivisions): image-dominated cases, then triangle-dominated ones
CASES = [
    ("image 512^2", 512, 512, 1, 1), ("image 1024^2", 1024, 1024, 1, 1), ("image 2048^2", 2048, 2048, 1, 1),
    ("image 3072^2", 3072, 3072, 1, 1), ("ssaa 2 1024^2", 1024, 1024, 2, 1), ("ssaa 4 1024^2", 1024, 1024, 4, 1),
    ("sphere 6 (82k tris)", 256, 256, 1, 6), ("sphere 7 (328k tris)", 256, 256, 1, 7),
    ("sphere 8 (1.3M tris)", 256, 256, 1, 8), ("sphere 8 at 1024^2", 1024, 1024, 1, 8),
]

CHILD = r"""
import json, sys
import adsref
from adsref.pipeline import budget
from adsref.backends.runtime import drjit_llvm
w, h, k, sub, backend = json.loads(sys.argv[1])
scene = adsref.scene_from_dict({"render": {"width": w, "height": h, "ssaa": k},
    "camera": {"position": [0, 0, 2.2], "fov": 60},
    "objects": [{"mesh": "sphere", "subdivisions": sub, "material": {"specular": 0.3}},
                {"mesh": "plane", "size": 40, "translate": [0, 0, -3], "rotate": [90, 0, 0]}],
    "lights": [{"type": "point", "position": [2, 2, 3], "color": 20}]})
if backend == "drjit":
    drjit_llvm()
def status(key):
    for line in open("/proc/self/status"):
        if line.startswith(key):
            return int(line.split()[1]) * 1024
adsref.render(scene.__class__(render=scene.render.__class__(width=8, height=8), camera=scene.camera,
              objects=(), lights=scene.lights), backend=backend)   # imports and kernel start-up, not measured
before = status("VmRSS")
open("/proc/self/clear_refs", "w").write("5")
adsref.render(scene, backend=backend)
print(json.dumps({"peak": status("VmHWM") - before, "estimate": budget.render_estimate(scene, backend=backend).total,
                  "pixels": w * h, "samples": w * h * k * k,
                  "triangles": 20 * 4 ** sub + 2}))
"""


def measure(case, backend: str) -> dict:
    _, w, h, k, sub = case
    out = subprocess.run([sys.executable, "-c", CHILD, json.dumps([w, h, k, sub, backend])], capture_output=True,
                         text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--backend", default="both", choices=["numpy", "drjit", "both"])
    ap.add_argument("--fit", action="store_true", help="print the least-squares bytes per pixel, sample, triangle")
    args = ap.parse_args()
    backends = ("numpy", "drjit") if args.backend == "both" else (args.backend,)
    for backend in backends:
        rows = []
        print(f"backend {backend}:  case, measured peak MiB, estimate MiB, estimate / measured")
        for case in CASES:
            r = measure(case, backend)
            rows.append(r)
            print(f"  {case[0]:<22} {r['peak'] / 2**20:9.1f} {r['estimate'] / 2**20:9.1f} "
                  f"{r['estimate'] / max(r['peak'], 1):7.2f}", flush=True)
        if args.fit:
            from adsref.pipeline.budget import band_samples

            from adsref.scene.model import RenderSettings

            A = []
            for (_, w, h, k, _), r in zip(CASES, rows):
                flight = band_samples(RenderSettings(width=w, height=h, ssaa=k), backend)
                A.append([1.0, r["pixels"], flight, flight * (k > 1), r["triangles"]])
            y = np.array([r["peak"] for r in rows], dtype=np.float64)
            coef = np.linalg.lstsq(np.array(A), y, rcond=None)[0]
            est = np.array(A) @ coef
            print(f"  fit: {coef[0] / 2**20:.1f} MiB + {coef[1]:.1f} B/pixel + {coef[2]:.1f} B/sample in flight + "
                  f"{coef[3]:.1f} B/ssaa sample in flight + {coef[4]:.1f} B/triangle; measured / fit "
                  f"{np.min(y / est):.2f} to {np.max(y / est):.2f}")


if __name__ == "__main__":
    main()
