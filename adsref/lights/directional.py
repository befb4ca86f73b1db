"""Directional lights: ``l = -direction / |direction|`` everywhere, ``f = 1``."""

from __future__ import annotations

import numpy as np

from adsref.backends.arrays import const_vec
from adsref.lights.point import rgb


ATTENUATED = False   # parallel rays: no distance to fall off with (adsref.lights.types.attenuated)


def unit_to_light(light) -> np.ndarray:
    """``l = -d / |d|`` (float64), the reversed direction the light travels."""
    d = np.asarray(light.direction, dtype=np.float64)
    return -d / np.linalg.norm(d)


def incident(ops, light, P):
    """``(l, f)``: the constant unit vector to the light and ``f = 1``."""
    return const_vec(ops, unit_to_light(light), P[0]), 1.0


def toward(ops, light, P):
    """The vector towards the light from every point: ``l``."""
    return const_vec(ops, unit_to_light(light), P[0])


def shadow_segment(ops, light, O):
    """``(d, tfar)``: ``d = l`` from every ray origin ``O``, unbounded (``tfar = inf``; Mitsuba 3's
    ``directional`` emitter returns an infinite distance, src/emitters/directional.cpp)."""
    return const_vec(ops, unit_to_light(light), O[0]), ops.const(np.inf, O[0])


def map_projection(light) -> str:
    """A directional light's shadow map: orthographic along its direction."""
    return "orthographic"


def extent(light):
    """Directional lights subtract no surface point: no ball."""
    return None


def mitsuba_emitter(light, T) -> dict:
    """Mitsuba's ``directional`` with ``irradiance = pi c`` (ADS intensity ``c`` is an irradiance ``pi c``)."""
    return {"type": "directional", "direction": list(light.direction),
            "irradiance": rgb(np.pi * np.asarray(light.color))}
