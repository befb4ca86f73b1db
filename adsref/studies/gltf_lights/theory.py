"""The glTF lights study's closed forms: the range windows and the cone curves of each reading."""

from __future__ import annotations

import math

import numpy as np
from scipy.integrate import trapezoid

READINGS = ("gltf", "threejs", "filament", "babylon", "blender")
INNER, OUTER = 15.0, 30.0          # spot.glb's cone, degrees


def window_fraction(level: float, squared: bool) -> float:
    """``d / R`` where the range window falls to ``level``: ``1 - x^4 = level`` or ``(1 - x^4)^2 = level``."""
    return (1.0 - (math.sqrt(level) if squared else level)) ** 0.25


def cone_curves(theta: np.ndarray) -> dict[str, np.ndarray]:
    from adsref.lights.spot_falloff import gltf_cone, mitsuba

    c = np.cos(np.radians(theta))
    out = {name: gltf_cone(name, c, INNER, OUTER) for name in READINGS}
    out["mitsuba"] = mitsuba(c, beam_width=INNER, cutoff_angle=OUTER)   # the bridge's mapping of a spot
    return out


def flux(theta: np.ndarray, f: np.ndarray) -> float:
    """``int f(theta) sin theta dtheta`` over the cone (trapezoid on the grid): flux over ``2 pi I``."""
    return float(trapezoid(f * np.sin(np.radians(theta)), np.radians(theta)))


def curves() -> dict:
    """The window ``1 - (d/R)^4`` and its square over ``d/R`` in [0, 1.2], the cone of every reading on a 0.01
    degree grid and each cone's flux."""
    x = np.linspace(0.0, 1.2, 601)
    ext = np.clip(1 - x ** 4, 0, 1)
    theta = np.linspace(0.0, OUTER + 2.0, 3201)
    cones = cone_curves(theta)
    return {"x": x, "ext": ext, "sq": ext ** 2, "theta": theta, "cones": cones,
            "flux": {k: flux(theta, v) for k, v in cones.items()}}
