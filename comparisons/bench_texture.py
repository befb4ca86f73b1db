"""Texture benchmark: an 8000^2 texture on a 64 x 48 image, read at the level the image shows against the same
render with the full-size texture (the peer: ``texture_level`` forced to 1), in the same run, each case in a fresh
process: wall time of load + render and the peak RSS (VmHWM) it adds.

    python comparisons/bench_texture.py [--size 8000] [--repeat 2]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

CHILD = r"""
import json, sys, time
import adsref
from adsref.materials import textures
path, full = sys.argv[1], sys.argv[2] == "1"
if full:
    textures.texture_level = lambda shape, needed: 1
def status(key):
    for line in open("/proc/self/status"):
        if line.startswith(key):
            return int(line.split()[1]) * 1024
scene = adsref.scene_from_dict({"render": {"width": 64, "height": 48, "shading": "none"},
    "camera": {"type": "orthographic", "position": [0, 5, 0], "target": [0, 0, 0], "up": [0, 0, -1], "height": 2},
    "objects": [{"mesh": "plane", "material": {"texture": path}}]})
adsref.render(adsref.scene_from_dict({"render": {"width": 8, "height": 8}, "objects": [{"mesh": "plane"}]}),
              backend="numpy")
before = status("VmRSS")
open("/proc/self/clear_refs", "w").write("5")
t = time.perf_counter()
res = adsref.render(scene, backend="numpy")
seconds = time.perf_counter() - t
print(json.dumps({"seconds": seconds, "peak": status("VmHWM") - before, "mean": float(res.rgb.mean())}))
"""


def run(path: Path, full: bool) -> dict:
    out = subprocess.run([sys.executable, "-c", CHILD, str(path), "1" if full else "0"], capture_output=True,
                         text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--size", type=int, default=8000)
    ap.add_argument("--repeat", type=int, default=2)
    args = ap.parse_args()
    from PIL import Image

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "big.png"
        y, x = np.mgrid[0:args.size, 0:args.size]
        img = np.stack([(x * 255 // args.size), (y * 255 // args.size), ((x + y) % 256)], -1).astype(np.uint8)
        Image.fromarray(img).save(path, compress_level=1)
        del img, x, y
        rows = {"level": [], "full": []}
        for _ in range(args.repeat):   # alternate the two, so load on the machine hits both alike
            rows["level"].append(run(path, False))
            rows["full"].append(run(path, True))
    best = {k: min(v, key=lambda r: r["seconds"]) for k, v in rows.items()}
    for k, r in best.items():
        print(f"{args.size}^2 texture on 64x48, {k:>5}: {r['seconds']:.2f} s, peak +{r['peak'] / 2**20:.0f} MiB, "
              f"mean {r['mean']:.4f}")
    print(f"ratio full / level: time {best['full']['seconds'] / best['level']['seconds']:.1f}x, "
          f"memory {best['full']['peak'] / max(best['level']['peak'], 1):.1f}x")


if __name__ == "__main__":
    main()
