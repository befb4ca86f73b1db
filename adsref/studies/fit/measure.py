"""The fit study's measurements: each bundled scene's Mitsuba render, its classic fit, and the fit again with
adsref's exact shadows where they change its render."""

from __future__ import annotations

import dataclasses

import numpy as np

from adsref.studies.fit.theory import QUICK_EVALUATIONS, QUICK_WIDTH, SPP, parameters


def scene_at(name: str, quick: bool):
    """The bundled scene ``name``; in a quick run at :data:`QUICK_WIDTH` pixels wide (its aspect kept)."""
    from adsref import load_scene

    scene = load_scene(name)
    r = scene.render
    if quick and r.width > QUICK_WIDTH:
        h = max(1, round(r.height * QUICK_WIDTH / r.width))
        scene = dataclasses.replace(scene, render=dataclasses.replace(r, width=QUICK_WIDTH, height=h))
    return scene


def with_exact_shadows(scene):
    return dataclasses.replace(scene, render=dataclasses.replace(scene.render, shadows="exact"))


def shadows_matter(scene) -> bool:
    """Whether adsref's exact shadows change its render of ``scene`` (an occluder between a light and a
    surface)."""
    from adsref import render

    if not scene.lights:
        return False
    return not np.array_equal(render(scene).rgb, render(with_exact_shadows(scene)).rgb)


def _fit(scene, keys, target, quick):
    from adsref.fitting.run import fit

    return fit(scene, keys, target, metric="rmse", mask="covered",
               max_evaluations=QUICK_EVALUATIONS if quick else None)


def fit_scene(name: str, quick: bool, variant, say) -> dict:
    """One scene's row: its keys, the fit (initial and final RMSE, values, iterations, stop reason, times) and,
    where shadows matter, the final RMSE of the fit with exact shadows."""
    from adsref.fitting.targets import mitsuba_target

    scene = scene_at(name, quick)
    keys = parameters(scene)
    target = mitsuba_target(scene, spp=SPP[quick], variant=variant)
    res = _fit(scene, keys, target, quick)
    row = {"name": name, "scene": scene, "keys": keys, "initial": res.initial["rmse"], "final": res.final["rmse"],
           "initial_params": res.initial_params, "params": res.params, "iterations": res.iterations,
           "stop_reason": res.stop_reason, "seconds": res.seconds["fit"], "mitsuba_s": target.seconds,
           "shadowed": None, "mean_target": float(np.mean(target.rgb[res.mask])),
           "images": {"mitsuba": target.rgb.astype(np.float32), "fitted": res.images["final"].astype(np.float32),
                      "mask": res.mask}}
    if shadows_matter(scene):
        say(f"{name}: again with exact shadows")
        row["shadowed"] = _fit(with_exact_shadows(scene), keys, target, quick).final["rmse"]
    return row
