"""How long ``adsref fit`` takes, and what a gradient costs in renders (issue 24's speed targets).

A 3-parameter fit (a point light's colour scale as one number is not a key, so: a spot's outer angle, a
shininess and an engine model's radius) on a 320 x 240 scene, against adsref's own image of known values (no
reference to render: the time is the fit's alone), started far away.  Printed: the fit's wall-clock time, its
evaluations of the image and of the Jacobian, and the cost of one Jacobian against a warm render of the same
scene measured in the same run (the peer: ``adsref.render``), with the machine's load.

    python comparisons/bench_fit.py [--repeats N]
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

import adsref
from adsref.fitting.gbuffer import capture
from adsref.fitting.params import resolve_all, with_values
from adsref.fitting.shading import ImageModel
from adsref.scene.load import scene_from_dict

KEYS = ["lights[0].attenuation.radius", "lights[1].outer", "objects[1].material.shininess"]


def scene() -> adsref.Scene:
    """A sphere on a plane, a UE4-attenuated point light and a spot, 320 x 240, one sample per pixel."""
    return scene_from_dict({
        "render": {"width": 320, "height": 240},
        "camera": {"position": [0, 1.5, 4], "target": [0, 0.3, 0]},
        "objects": [{"mesh": "plane", "scale": [4, 1, 4]},
                    {"mesh": "sphere", "translate": [0, 0.6, 0], "scale": [0.6, 0.6, 0.6],
                     "material": {"specular": [0.5, 0.5, 0.5], "shininess": 24}}],
        "lights": [{"type": "point", "position": [1.5, 2, 1], "color": [3, 2.5, 2],
                    "attenuation": {"model": "ue4", "radius": 6}},
                   {"type": "spot", "position": [-1, 2.5, 1], "direction": [0.3, -1, -0.2], "color": [2, 2, 2],
                    "inner": 12, "outer": 28}]})


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    truth = scene()
    ps = resolve_all(truth, KEYS)
    target = adsref.render(truth).rgb
    start = with_values(truth, ps, [14.0, 45.0, 6.0])
    adsref.fit(start, KEYS, target)          # the first fit of the process: drjit's kernels compiled
    print(f"load {os.getloadavg()[0]:.2f}, {os.cpu_count()} CPUs")
    print("fit s   evaluations  jacobians  jacobian ms  render ms  jacobian/render  recovered (max rel. error)")
    for _ in range(args.repeats):
        t = time.perf_counter()
        r = adsref.fit(start, KEYS, target)
        seconds = time.perf_counter() - t
        model = ImageModel(start, capture(start), ps)
        x = np.concatenate([p.initial for p in resolve_all(start, KEYS)])
        model.jacobian(x)
        t = time.perf_counter()
        model.jacobian(x)
        jac = time.perf_counter() - t
        adsref.render(start)
        t = time.perf_counter()
        adsref.render(start)
        ren = time.perf_counter() - t
        err = max(abs(r.params[p.key] - p.initial[0]) / p.initial[0] for p in ps)
        print(f"{seconds:5.2f}   {r.iterations:11d}  {r.jacobians:9d}  {jac * 1e3:11.1f}  {ren * 1e3:9.1f}  "
              f"{jac / ren:15.2f}  {err:.2e}")


if __name__ == "__main__":
    main()
