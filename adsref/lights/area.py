"""The lecture's area light ("obszarowe"): a directional light whose rays pass through a
parallelogram (centre, edge vectors); ``f = 1`` where the ray from the point back towards the light crosses it."""

from __future__ import annotations

import numpy as np

from adsref.backends.arrays import const_vec, dot
from adsref.lights import directional
from adsref.lights.directional import unit_to_light
from adsref.lights.point import rgb, toward_point

toward = directional.toward   # the vector towards the light: the directional l
map_projection = directional.map_projection   # and its shadow map a directional light's


DELTA = False        # a parallelogram of parallel rays (adsref.lights.types.delta_light)
ATTENUATED = False   # no attenuation: f is 1 or 0 (adsref.lights.types.attenuated)


def incident(ops, light, P):
    """``(l, f)``: the directional ``l`` and the mask of :func:`mask`."""
    l = unit_to_light(light)
    return const_vec(ops, l, P[0]), mask(ops, light, P, l)


def mask(ops, light, P, l: np.ndarray):
    """1 where the ray ``P + t l`` (``t > 0``) crosses the parallelogram, else 0.

    With ``Q - c = a e1 + b e2`` on the rectangle's plane the ray hits when ``|a| <= 1/2`` and ``|b| <= 1/2``
    (corners ``c +- e1/2 +- e2/2``): ``t = nrm.(c - P) / nrm.l``, ``Q = t l - (c - P)``, and ``a``, ``b`` by the
    dual basis of ``(e1, e2)`` in the plane.
    """
    e1 = np.asarray(light.edge1, dtype=np.float64)
    e2 = np.asarray(light.edge2, dtype=np.float64)
    nrm = np.cross(e1, e2)
    denom = float(np.dot(nrm, l))
    if denom == 0.0:
        return 0.0 * P[0]
    cp = toward_point(ops, light.center, P)
    t = dot(const_vec(ops, nrm / denom, P[0]), cp)
    Q = tuple(t * ops.const(li, P[0]) - ci for li, ci in zip(l, cp))
    gi = np.linalg.inv(np.array([[e1 @ e1, e1 @ e2], [e1 @ e2, e2 @ e2]]))
    d1 = const_vec(ops, gi[0, 0] * e1 + gi[0, 1] * e2, P[0])
    d2 = const_vec(ops, gi[1, 0] * e1 + gi[1, 1] * e2, P[0])
    inside = (t > 0) & (ops.abs(dot(d1, Q)) <= 0.5) & (ops.abs(dot(d2, Q)) <= 0.5)
    return ops.select(inside, 1.0, 0.0)


def shadow_segment(ops, light, O):
    """``(d, tfar)``: ``d = l`` from ray origins ``O``, up to the window's plane, ``tfar = m.(c - O) / m.l`` with
    ``m = edge1 x edge2`` and ``c`` the centre (the ray ``O + t l`` meets the plane at ``t = tfar``)."""
    l = unit_to_light(light)
    nrm = np.cross(np.asarray(light.edge1, np.float64), np.asarray(light.edge2, np.float64))
    cp = toward_point(ops, light.center, O)
    tfar = dot(const_vec(ops, nrm, O[0]), cp) / ops.const(float(np.dot(nrm, l)), O[0])
    return const_vec(ops, l, O[0]), tfar


def extent(light):
    """The ball holding the parallelogram: its centre and half its longer diagonal."""
    e1, e2 = np.asarray(light.edge1, dtype=np.float64), np.asarray(light.edge2, dtype=np.float64)
    return np.asarray(light.center, dtype=np.float64), 0.5 * max(np.linalg.norm(e1 + e2), np.linalg.norm(e1 - e2))


def mitsuba_emitter(light, T) -> dict:
    """The light's beam as a ``directionalarea`` emitter on a ``rectangle``.

    Mitsuba's ``directionalarea`` emits along its shape's normal, so the
    rectangle is the beam's cross-section: the adsref parallelogram projected
    along ``direction`` onto the plane through ``center`` perpendicular to it
    (the same set of rays).  ``radiance = pi c`` gives irradiance ``pi c`` on
    a surface facing the beam (checked against the rasterizer in
    tests/test_mitsuba.py); its particle tracer is noisy (1/sqrt(spp)).
    """
    c = np.asarray(light.center, dtype=np.float64)
    d = np.asarray(light.direction, dtype=np.float64)
    d = d / np.linalg.norm(d)
    e1 = np.asarray(light.edge1, dtype=np.float64) / 2.0
    e2 = np.asarray(light.edge2, dtype=np.float64) / 2.0
    e1 = e1 - np.dot(e1, d) * d
    e2 = e2 - np.dot(e2, d) * d
    if np.dot(np.cross(e1, e2), d) < 0:  # the rectangle's normal (+z) must point along the rays
        e2 = -e2
    M = np.eye(4)
    M[:3, 0], M[:3, 1], M[:3, 2], M[:3, 3] = e1, e2, d, c
    return {"type": "rectangle", "to_world": T(M.tolist()),
            "emitter": {"type": "directionalarea",
                        "radiance": rgb(np.pi * np.asarray(light.color))}}
