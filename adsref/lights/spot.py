"""Spot lights: a point light times ``spot(theta)``, ``theta`` the angle between the axis and the
direction from the light to the point."""

from __future__ import annotations

import numpy as np

from adsref.backends.arrays import const_vec, cross, dot
from adsref.lights import attenuation
from adsref.lights.cones import gltf_cone
from adsref.lights import point
from adsref.lights.point import rgb, to_position

CONE = True             # inner, outer, falloff (adsref.lights.types.cone)
extent = point.extent   # a spot's extent is its position's
toward = point.toward   # and its shadow rays a point light's
shadow_segment = point.shadow_segment


def factor(ops, cos_t, sin_t, light):
    """``spot(theta)`` from ``(cos theta, sin theta)``; ``theta = atan2(sin, cos)`` keeps full precision near the
    axis (``acos`` near 1 loses half the digits).  The ramp is taken in float64: ``cos theta - cos outer`` over
    ``cos inner - cos outer`` cancels for narrow cones.

    - ``linear_angle``: ``(outer - theta) / (outer - inner)`` (Mitsuba 3 ``spot``, src/emitters/spot.cpp
      ``falloff_curve``)
    - ``linear_cosine``: ``(cos theta - cos outer) / (cos inner - cos outer)``
    - ``smoothstep``: ``s^2 (3 - 2 s)`` of the cosine ratio above
    - ``d3d9``: cosine ratio ``^ exponent`` (Direct3D 9 "Attenuation and Spotlight Factor", ``Falloff``)

    Each is 1 for ``theta <= inner`` and 0 for ``theta > outer``; ``inner == outer`` is a hard edge.  A glTF
    cone (:data:`GLTF_FALLOFFS`) is the extension's or an engine's curve of ``cos theta``
    (:func:`adsref.lights.cones.gltf_cone`, float64, written over ``ops`` too).
    """
    if light.falloff in GLTF_FALLOFFS:
        return gltf_cone(light.falloff, cos_t, light.inner, light.outer, ops)
    theta = ops.f64(ops.atan2(sin_t, cos_t))
    inner, outer = ops.radians(light.inner), ops.radians(light.outer)
    inside = theta <= ops.const(inner, theta)
    if light.outer == light.inner:
        return ops.select(inside, 1.0, 0.0)
    outer_c = ops.const(outer, theta)
    if light.falloff == "linear_angle":
        t = (outer_c - theta) / ops.const(outer - inner, theta)
    else:
        ci, co = ops.cos(inner), ops.cos(outer)
        t = ops.clip((ops.f64(cos_t) - ops.const(co, theta)) / ops.const(ci - co, theta), 0.0, 1.0)
        if light.falloff == "smoothstep":
            t = t * t * (3.0 - 2.0 * t)
        elif light.falloff == "d3d9":
            t = ops.power(t, ops.const(light.exponent, theta))
    return ops.select(inside, 1.0, ops.select(theta > outer_c, 0.0, ops.clip(t, 0.0, 1.0)))


GLTF_FALLOFFS = ("gltf", "threejs", "filament", "babylon", "blender")   # the curves of adsref.lights.cones


def map_projection(light) -> str:
    """A spot's shadow map: one perspective map along the axis, a cube for cones wider than 80 degrees."""
    return "cube" if light.outer > 80 else "perspective"


def incident(ops, light, P):
    """``(l, f)`` at points ``P``: ``f = att(r) spot(theta)``, the axis against ``-l``."""
    l, r2, inv_r, on_light = to_position(ops, light.position, P)
    f = attenuation.evaluate(ops, light.attenuation, r2, inv_r, on_light)
    ax = np.asarray(light.direction, dtype=np.float64)
    axis = const_vec(ops, ax / np.linalg.norm(ax), P[0])
    c = cross(axis, l)
    s = factor(ops, -dot(axis, l), ops.sqrt(dot(c, c)), light)
    return l, f * (ops.f32(s) if not ops.is_float64(f) else s)


def mitsuba_emitter(light, T) -> dict:
    """Mitsuba's ``spot`` (src/emitters/spot.cpp): ``intensity = pi c``, ``beam_width = inner``,
    ``cutoff_angle = outer`` (its falloff is linear in angle: adsref's ``linear_angle``), looking along the axis."""
    d = np.asarray(light.direction, dtype=np.float64)
    pos = np.asarray(light.position, dtype=np.float64)
    up = [0.0, 1.0, 0.0] if abs(d[1]) < 0.9 * np.linalg.norm(d) else [1.0, 0.0, 0.0]   # any axis not along d
    return {"type": "spot", "to_world": T().look_at(origin=pos.tolist(), target=(pos + d).tolist(), up=up),
            "intensity": rgb(np.pi * np.asarray(light.color)), "beam_width": float(light.inner),
            "cutoff_angle": float(light.outer)}
