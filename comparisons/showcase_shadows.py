"""The showcase against Mitsuba with and without exact shadows, and what the remaining difference is made of.

Run:  python comparisons/showcase_shadows.py [--spp 64] [--variant llvm_ad_rgb]

Prints the covered-pixel RMSE and PSNR of the whole showcase (adsref/data/showcase.toml) with
``shadows = "none"`` and ``"exact"``, then, with exact shadows, each part on its own: every light alone
(no ambient) and the ambient term alone (no lights), each against its own Mitsuba render.  The parts'
differences add up to the whole one (transport is linear), so the largest part names what remains.
"""

from __future__ import annotations

import argparse
import dataclasses

from adsref import load_scene
from adsref.harness.comparison import compare
from adsref.scene import bundled

SHOWCASE = bundled.path("showcase")


def covered(scene, spp, variant) -> tuple[float, float, list[str]]:
    comp = compare(scene, spp=spp, variant=variant)
    m = comp.metrics["covered"]
    return m["rmse"], m["psnr"], comp.notes


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--spp", type=int, default=64)
    ap.add_argument("--variant", default=None)
    args = ap.parse_args()
    base = load_scene(SHOWCASE)
    with_mode = lambda sc, mode: dataclasses.replace(sc, render=dataclasses.replace(sc.render, shadows=mode))  # noqa: E731
    print(f"showcase, covered pixels, Mitsuba {args.spp} spp per light")
    for mode in ("none", "exact"):
        rmse, psnr, notes = covered(with_mode(base, mode), args.spp, args.variant)
        print(f"  shadows = {mode!r:8}  RMSE {rmse:.4f}  PSNR {psnr:.1f} dB")
    print("with exact shadows, part by part:")
    exact = with_mode(base, "exact")
    for i, light in enumerate(exact.lights):
        part = dataclasses.replace(exact, lights=(light,), ambient=(0.0, 0.0, 0.0))
        rmse, psnr, notes = covered(part, args.spp, args.variant)
        print(f"  light {i} ({light.type:11}) RMSE {rmse:.4f}  PSNR {psnr:.1f} dB")
    rmse, psnr, notes = covered(dataclasses.replace(exact, lights=()), args.spp, args.variant)
    print(f"  ambient alone       RMSE {rmse:.4f}  PSNR {psnr:.1f} dB  (Mitsuba's constant emitter: ambient occlusion)")
    directs = tuple(light for light in exact.lights if light.type in ("point", "spot", "directional"))
    rmse, psnr, notes = covered(dataclasses.replace(exact, lights=directs, ambient=(0.0, 0.0, 0.0)), args.spp,
                                args.variant)
    print(f"  delta lights        RMSE {rmse:.4f}  PSNR {psnr:.1f} dB  (point + spot + directional, no ambient)")


if __name__ == "__main__":
    main()
