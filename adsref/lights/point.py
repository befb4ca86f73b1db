"""Point lights: ``l`` the unit vector to the light's position, ``f = att(r)``."""

from __future__ import annotations

import numpy as np

from adsref.backends.arrays import normalize
from adsref.lights import attenuation

# Below this squared distance a point counts as lying on the light: the light vector is undefined there and the
# light contributes nothing.  Below float32's range: only an exact hit (r = 0) counts.
R2_MIN = 1e-300
# A shadow ray towards a point ends at (1 - SHADOW_EPSILON) of the way: the light is not geometry.
SHADOW_EPSILON = 1e-5


def to_position(ops, position, P):
    """``(l, r2, inv_r, on_light)``: the unit vector from points ``P`` to ``position``, ``r^2``, ``1 / r``, and
    where the point is on the light (``l = 0``, ``1 / r = 0`` there).  In ``P``'s precision."""
    l, r2, inv_r = normalize(ops, toward_point(ops, position, P))
    on_light = r2 <= R2_MIN
    return tuple(ops.select(on_light, 0.0, c) for c in l), r2, inv_r, on_light


def incident(ops, light, P):
    """``(l, f)`` at points ``P``: ``f = att(r)`` (:func:`adsref.lights.attenuation.evaluate`)."""
    l, r2, inv_r, on_light = to_position(ops, light.position, P)
    return l, attenuation.evaluate(ops, light.attenuation, r2, inv_r, on_light)


def toward(ops, light, P):
    """A vector from points ``P`` towards the light, of any length (the side of a surface a shadow ray leaves
    on): ``position - P``."""
    return toward_point(ops, light.position, P)


def shadow_segment(ops, light, O):
    """``(d, tfar)``: the unit direction from ray origins ``O`` to the light's position and the distance a
    shadow ray travels, ``(1 - SHADOW_EPSILON) |position - O|`` (:func:`segment_to`)."""
    return segment_to(ops, light.position, O)


def toward_point(ops, position, P):
    """``position - P`` (component tuple, in ``P``'s precision)."""
    return tuple(ops.const(c, P[0]) - p for c, p in zip(position, P))


def segment_to(ops, position, O):
    """``(v / |v|, (1 - SHADOW_EPSILON) |v|)`` with ``v = position - O``: a shadow ray that stops short of a point,
    as Mitsuba 3's emitter ``sample_direction`` returns the direction and distance to a point light
    (src/emitters/point.cpp) and ``ray_test`` shortens it (``spawn_ray_to``).  A zero ``v`` gives ``d = 0``."""
    v = toward_point(ops, position, O)
    d, r2, _ = normalize(ops, v)
    return d, ops.sqrt(r2) * (1.0 - SHADOW_EPSILON)


def map_projection(light) -> str:
    """A point light's shadow maps: a cube of six 90-degree faces about its position."""
    return "cube"


def extent(light):
    """The ball the shading subtracts surface points from: the position, radius 0."""
    return np.asarray(light.position, dtype=np.float64), 0.0


def mitsuba_emitter(light, T) -> dict:
    """Mitsuba's ``point`` with ``intensity = pi c``: Lambert in radiance units gives ``kd/pi E``."""
    return {"type": "point", "position": list(light.position), "intensity": rgb(np.pi * np.asarray(light.color))}


def rgb(value) -> dict:
    """A Mitsuba ``rgb`` spectrum."""
    return {"type": "rgb", "value": [float(x) for x in value]}
