"""The glTF lights study's write-up: headline numbers, findings, the figure and the tables."""

from __future__ import annotations

import numpy as np

from adsref.studies.gltf_lights.theory import READINGS, window_fraction
from adsref.studies.writeup import Figure, Section, Study, Table, pyplot


def sections(x, ext, sq, theta, cones, flux, rel) -> list[Section]:
    """The figure (the window, the cone) and the two tables."""
    plt = pyplot()
    fig, ax = plt.subplots(1, 2, figsize=(10, 3.6))
    ax[0].plot(x, ext, label="extension: 1 - (d/R)^4")
    ax[0].plot(x, sq, label="three.js / Filament / Babylon: squared")
    ax[0].axhline(1.0, color="k", lw=0.8, ls=":", label="Blender, Mitsuba: no window")
    ax[0].set_xlabel("d / range")
    ax[0].set_ylabel("window (times 1/d^2)")
    ax[0].legend(fontsize=7)
    for k in ("gltf", "threejs", "blender", "mitsuba"):
        ax[1].plot(theta, cones[k], label={"gltf": "extension / Filament / Babylon"}.get(k, k))
    ax[1].set_xlabel("angle from the axis (degrees)")
    ax[1].set_ylabel("spot factor")
    ax[1].legend(fontsize=7)
    fig.tight_layout()
    figure = Figure("gltf_lights_curves.png", "Left: the range window. Right: the 15/30 degree cone as each reads it.",
                    fig)
    img_table = Table("Relative RMSE of each reading's image against the extension's (covered pixels)",
                      ["reading", "point_lights.glb", "spot.glb", "point lights: median rel. diff. vs Mitsuba",
                       "point lights: light on the floor / Mitsuba's"],
                      [[r, rel["point_lights"][r], rel["spot"][r], rel["mitsuba"][r], rel["mitsuba_power"][r]]
                       for r in READINGS], note="Blender's images are multiplied by 683 (its lm/W conversion).")
    cone_table = Table("The 15/30 degree cone", ["reading", "flux / extension's", "max |f - extension's|"],
                       [[k, flux[k] / flux["gltf"], float(np.max(np.abs(cones[k] - cones["gltf"])))]
                        for k in (*READINGS, "mitsuba")])
    return [Section("Distance and cone", "", [cone_table], [figure]), Section("Images", "", [img_table])]


def study(c: dict, rel: dict, quick: bool, timings: dict) -> Study:
    """The study from the curves ``c`` (:func:`adsref.studies.gltf_lights.theory.curves`) and the images'
    relative differences ``rel``."""
    x, ext, sq, theta, cones, flux = c["x"], c["ext"], c["sq"], c["theta"], c["cones"], c["flux"]
    d10_ext, d10_sq = window_fraction(0.9, False), window_fraction(0.9, True)
    threejs_diff = float(np.max(np.abs(cones["threejs"] - cones["gltf"])))
    filament_diff = float(np.max(np.abs(cones["filament"] - cones["gltf"])))
    headline = {"window_90_extension": d10_ext, "window_90_squared": d10_sq,
                "window_ratio_at_half_range": float(1 - 0.5 ** 4),
                "threejs_cone_max_diff": threejs_diff, "filament_cone_max_diff": filament_diff,
                "threejs_flux_ratio": flux["threejs"] / flux["gltf"], "blender_flux_ratio": flux["blender"] / flux["gltf"],
                "mitsuba_flux_ratio": flux["mitsuba"] / flux["gltf"],
                "threejs_image_rel_rmse_point": rel["point_lights"]["threejs"],
                "threejs_image_rel_rmse_spot": rel["spot"]["threejs"],
                "blender_vs_mitsuba_median_rel": rel["mitsuba"]["blender"],
                "gltf_vs_mitsuba_power": rel["mitsuba_power"]["gltf"]}
    findings = [
        f"The extension's range window keeps 90 % of inverse square out to {d10_ext:.3f} R; three.js, Filament and "
        f"Babylon square it, so theirs falls to 90 % at {d10_sq:.3f} R and is 1 - (d/R)^4 of the extension's at "
        f"every distance (93.75 % at R/2, 0 at R).",
        f"The cone (15/30 degrees): Filament and Babylon use the extension's squared ramp (Filament's guard is "
        f"1/1024 instead of 0.001, and its cosines are fast::cos's polynomial, off by up to 1.1e-3: its curve "
        f"differs by up to {filament_diff:.4f}, the edge moves in by 0.07 degrees); three.js's smoothstep is up to {threejs_diff:.3f} brighter and carries "
        f"{flux['threejs'] / flux['gltf']:.3f} times the flux, Blender's blend {flux['blender'] / flux['gltf']:.3f}, "
        f"Mitsuba's linear-in-angle spot {flux['mitsuba'] / flux['gltf']:.3f}.",
        f"In images: point_lights.glb under three.js's reading differs from the extension's by "
        f"{100 * rel['point_lights']['threejs']:.1f} % relative RMSE, spot.glb by {100 * rel['spot']['threejs']:.1f} %.",
        f"Against Mitsuba's inverse-square point lights, Blender's reading (range ignored, times 683 to undo its "
        f"lm/W conversion) agrees to a median {rel['mitsuba']['blender']:.1e}; the extension's windows keep "
        f"{100 * rel['mitsuba_power']['gltf']:.1f} % of the light Mitsuba puts on the floor.",
    ]
    sections_ = sections(x, ext, sq, theta, cones, flux, rel)
    setup = ("Curves: the window over d/R in [0, 1.2]; the cone of spot.glb (inner 15, outer 30 degrees) on a "
             "0.01 degree grid, flux as the integral of f sin theta. Images: point_lights.glb and "
             "spot.glb rendered by adsref with --lights READING" + (" at a quarter of their size (quick run)"
                                                                     if quick else "") +
             "; Mitsuba 3 renders the point lights per light (inverse square, direct illumination).")
    return Study(name="gltf-lights", title="glTF lights as the extension and the engines read them", setup=setup,
                 findings=findings, headline=headline, timings=timings,
                 sections=sections_)
