"""The glTF lights study's renders: the bundled files under each reading, and Mitsuba's inverse square."""

from __future__ import annotations

import numpy as np

from adsref.studies.gltf_lights.theory import READINGS


def images(quick: bool, variant, say) -> tuple[dict, dict]:
    import dataclasses

    from adsref import load_scene, render
    from adsref.harness.mitsuba import render_mitsuba
    from adsref.scene import bundled

    out, rel = {}, {}
    for name in ("point_lights", "spot"):
        path = bundled.path(name)
        imgs = {}
        for reading in READINGS:
            scene = load_scene(path, lights=reading)
            if quick:
                scene = dataclasses.replace(scene, render=dataclasses.replace(scene.render, width=scene.render.width
                                                                              // 4, height=scene.render.height // 4))
            res = render(scene)
            imgs[reading] = res.rgb.astype(np.float64) * (683.0 if reading == "blender" else 1.0)
            if reading == "gltf":
                mask, base = res.mask, scene
        out[name] = imgs
        ref = imgs["gltf"]
        rel[name] = {r: float(np.sqrt(np.mean((imgs[r][mask] - ref[mask]) ** 2)) / np.sqrt(np.mean(ref[mask] ** 2)))
                     for r in READINGS}
        if name == "point_lights":
            say("Mitsuba: the point lights, inverse square, per light")
            mi = render_mitsuba(base, spp=4 if quick else 16, variant=variant, quiet=True).rgb.astype(np.float64)
            lit = mask & (ref.sum(-1) > 1e-3)
            rel["mitsuba"] = {r: float(np.median(np.abs(imgs[r] - mi).sum(-1)[lit] / mi.sum(-1)[lit]))
                              for r in READINGS}
            rel["mitsuba_power"] = {r: float(imgs[r][mask].sum() / mi[mask].sum()) for r in READINGS}
            out["mitsuba"] = mi
    return out, rel


