"""The attenuation study's measurements: Mitsuba's point light probed at exact points, adsref's shaded
distance law per model, and the floor strip rendered by both."""

from __future__ import annotations

import numpy as np

from adsref.harness.mitsuba import DIRECT_DELTA
from adsref.lights.attenuation import factor
from adsref.scene.model import PointLight
from adsref.shaders.ads import shade


def mitsuba_inverse_square(distances: np.ndarray, variant: str = "scalar_rgb") -> np.ndarray:
    """Mitsuba's distance law ``ref(d)`` (ADS intensity 1) at ``distances``, probed as the module docstring says.

    Each distance moves the light (``light.position``) and rescales the plane through ``mi.traverse``;
    half the probes sit under the light (cos 1), half at ``h/2`` off (cos 0.894), so the cosine
    bookkeeping is exercised too.
    """
    from adsref.harness.mitsuba import radiance_along_rays
    from adsref.harness.variant import load_mitsuba

    mi = load_mitsuba(variant, quiet=True)
    scene = mi.load_dict({
        "type": "scene", "integrator": DIRECT_DELTA,
        "plane": {"type": "rectangle", "bsdf": {"type": "diffuse", "reflectance": {"type": "rgb", "value": [1, 1, 1]}}},
        "light": {"type": "point", "position": [0, 0, 1], "intensity": {"type": "rgb", "value": [np.pi] * 3}}})
    params = mi.traverse(scene)
    out = np.empty(len(distances))
    for k, d in enumerate(np.asarray(distances, dtype=np.float64)):
        off = 0.0 if k % 2 == 0 else 0.5
        h = d / np.hypot(1.0, off)                 # |(off h, 0, h)| = d
        params["light.position"] = [0.0, 0.0, float(h)]
        params["plane.to_world"] = mi.ScalarTransform4f().scale([10 * h, 10 * h, 1])
        params.update()
        L, _ = radiance_along_rays(mi, scene, [off * h, 0.0, h / 2], (0.0, 0.0, -1.0))
        out[k] = L[0, 0] / (h / d)                 # divide out cos = h / d
    return out


def adsref_attenuation(att, distances: np.ndarray) -> np.ndarray:
    """adsref's shaded distance law for ``att``: :func:`adsref.shaders.ads.shade` (kd = 1) at the probe points, / cos."""
    d = np.asarray(distances, dtype=np.float64)
    P = np.zeros((3, len(d)))
    n = np.zeros((3, len(d)), dtype=np.float32)
    n[1] = 1.0
    light = PointLight(position=(0.0, 0.0, 0.0), attenuation=att)
    # the point sits at distance d below the light: direction (0, 1, 0), cos 1
    P[1] = -d
    lay = shade(P, n, n, 0.0, 1.0, 0.0, 0.0, (0.0, 0.0, 0.0), (light,), with_specular=False)
    return lay.diffuse[0].astype(np.float64)



def adsref_attenuations(cands, distances: np.ndarray) -> dict[str, np.ndarray]:
    """:func:`adsref_attenuation` of every candidate, by label."""
    return {c.label: adsref_attenuation(c.attenuation, distances) for c in cands}


#: the floor strip's panels: (label, attenuation); None is Mitsuba's inverse square
STRIP_MODELS = (("physics (Mitsuba)", None), ("adsref [0, 0, 1]", [0, 0, 1]),
                ("UE4 radius 10", {"model": "ue4", "radius": 10, "bias": 1e-4}),
                ("Ogre range 20", {"model": "ogre", "range": 20}), ("OpenGL (1, 0, 1)", [1, 0, 1]))


def floor_strip(quick: bool, variant: str | None) -> list[tuple[str, np.ndarray]]:
    """A floor lit by a point light 0.5 m up, rendered by adsref with four models and by Mitsuba; the unitless
    models (Ogre, OpenGL) are scaled to physics at 1.5 m: ``img 1.5^-2 / att(1.5)``."""
    from adsref import render
    from adsref.harness.mitsuba import render_mitsuba
    from adsref.scene.load import scene_from_dict

    w, h = (96, 64) if quick else (240, 160)
    base = {"render": {"width": w, "height": h, "shading": "phong", "ssaa": 1 if quick else 2},
            "camera": {"position": [0, 1.2, 0.5], "target": [0, 0, -8], "fov": 60},
            "objects": [{"mesh": "plane", "size": 40, "material": {"ambient": [0, 0, 0], "diffuse": [0.8, 0.8, 0.8]}}]}
    light = {"type": "point", "position": [0, 0.5, -1.0], "color": [1, 1, 1]}
    imgs = []
    for label, att in STRIP_MODELS:
        scene = scene_from_dict(dict(base, lights=[dict(light, attenuation=att if att is not None else [0, 0, 1])]))
        if att is None:
            img = render_mitsuba(scene, spp=4 if quick else 16, variant=variant, quiet=True).rgb
        else:
            img = render(scene).rgb
            if label.startswith(("Ogre", "OpenGL")):
                img = img * 1.5 ** -2 / float(factor(scene.lights[0].attenuation, np.array([1.5]))[0])
        imgs.append((label, img))
    return imgs
