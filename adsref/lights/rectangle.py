"""Rectangle lights (``type = "rectangle"``): a one-sided Lambertian emitter of radiance ``color``.

Diffuse is ``kd * color * F`` with ``F`` the exact point-to-polygon form factor (Lambert's formula, the rectangle
clipped to the surface's horizon).  Specular uses the irradiance vector as the light direction and its length as
the factor (a representative-direction approximation).  numpy only: the drjit kernel leaves these lights to numpy.
Points are (3, N) arrays here; :func:`incident` and :func:`diffuse` take the shading equations' component tuples.
"""

from __future__ import annotations

import numpy as np

from adsref.geometry.vectors import cross, dot, normalize
from adsref.lights.point import rgb
from adsref.scene.model import RectangleLight

KERNEL = False   # the Phong kernel does not shade rectangle lights


def incident(ops, light, P):
    """``(l, f)`` for the specular term: the unit irradiance vector and its length (numpy only)."""
    g = rectangle_irradiance_vector(light, np.stack(P))
    l, g2 = normalize(g)
    return tuple(l), np.sqrt(g2)


def diffuse(ops, light, P, n):
    """The diffuse weight ``F`` (N,) replacing ``max(n.l, 0) f``: :func:`rectangle_form_factor` (numpy only)."""
    Pa = np.stack(P)
    return rectangle_form_factor(light, Pa, np.stack(n).astype(Pa.dtype))


def extent(light):
    """The ball holding the rectangle: its centre and half its longer diagonal."""
    e1, e2 = np.asarray(light.edge1, dtype=np.float64), np.asarray(light.edge2, dtype=np.float64)
    return np.asarray(light.center, dtype=np.float64), 0.5 * max(np.linalg.norm(e1 + e2), np.linalg.norm(e1 - e2))


def rectangle_corners(light: RectangleLight, origin=(0.0, 0.0, 0.0)) -> np.ndarray:
    """The four corners (4, 3), counter-clockwise about the emitting normal ``edge1 x edge2``, relative to ``origin``."""
    c = np.asarray(light.center, dtype=np.float64) - np.asarray(origin, dtype=np.float64)
    e1 = np.asarray(light.edge1, dtype=np.float64) / 2
    e2 = np.asarray(light.edge2, dtype=np.float64) / 2
    return np.array([c - e1 - e2, c + e1 - e2, c + e1 + e2, c - e1 + e2])


def _edge_sum(a: np.ndarray, b: np.ndarray, weight: np.ndarray | None) -> np.ndarray:
    """One edge of Lambert's formula: ``Theta (a^ x b^) / |a^ x b^|`` (3, N), ``Theta`` the angle between ``a`` and ``b``.

    ``Theta = atan2(|a x b|, a.b)`` keeps full precision for short edges; a
    zero-length cross product (a repeated vertex) contributes 0.
    """
    c = cross(a, b)
    s = np.sqrt(dot(c, c))
    theta = np.arctan2(s, dot(a, b))
    k = np.divide(theta, s, out=np.zeros_like(s), where=s > 0)
    if weight is not None:
        k = k * weight
    return c * k


def rectangle_irradiance_vector(light: RectangleLight, P: np.ndarray, origin=(0.0, 0.0, 0.0)) -> np.ndarray:
    """The form-factor vector ``g = -(1 / 2 pi) sum_i Theta_i Gamma_i`` (3, N) of the whole rectangle.

    Lambert's formula (Lambert 1760, as in Arvo, "Applications of Irradiance Tensors", SIGGRAPH 1995):
    for a polygon entirely above a receiver's tangent plane the form factor is
    ``F = n.g``.  The sign: corners counter-clockwise about the emitting normal, seen from the lit side, give
    a negative sum.  Points behind the emitting side get ``g = 0`` (one-sided, as Mitsuba's ``area``).
    """
    corners = rectangle_corners(light, origin).astype(P.dtype)
    u = [corners[i][:, None] - P for i in range(4)]
    g = sum(_edge_sum(u[i], u[(i + 1) % 4], None) for i in range(4)) * (-0.5 / np.pi)
    front = _front(light, P, origin)
    return g * front


def _front(light: RectangleLight, P: np.ndarray, origin) -> np.ndarray:
    """1 where ``P`` lies on the emitting side of the rectangle's plane, else 0."""
    e1 = np.asarray(light.edge1, dtype=np.float64)
    e2 = np.asarray(light.edge2, dtype=np.float64)
    nrm = np.cross(e1, e2)
    c = np.asarray(light.center, dtype=np.float64) - np.asarray(origin, dtype=np.float64)
    return (dot(nrm.astype(P.dtype)[:, None], P - c.astype(P.dtype)[:, None]) > 0).astype(P.dtype)


def rectangle_form_factor(light: RectangleLight, P: np.ndarray, n: np.ndarray, origin=(0.0, 0.0, 0.0)) -> np.ndarray:
    """Exact point-to-rectangle form factor ``F`` (N,) for receivers at ``P`` with unit normals ``n``.

    ``F = (1 / 2 pi) sum_i Theta_i (n . Gamma_i)`` over the rectangle clipped to the receiver's upper
    half-space ``n.(x - P) >= 0`` (Lambert's formula; clipping as ``ClipQuadToHorizon`` in
    Heitz et al. 2016, selfshadow/ltc_code).  A Lambertian receiver of albedo ``kd`` under radiance ``L``
    then reflects ``kd L F`` (``= (kd / pi) E``).  Clipping is Sutherland-Hodgman with fixed slots: edge
    ``i`` keeps corner ``i`` if above and adds the crossing point if the edge crosses the horizon (at most
    5 vertices), then the slots are compacted per point.  No occlusion (ADS has no shadows); 0 behind the
    emitting side.
    """
    dt = P.dtype
    corners = rectangle_corners(light, origin).astype(dt)
    u = np.stack([corners[i][:, None] - P for i in range(4)])            # (4, 3, N)
    h = np.einsum("kcn,cn->kn", u, n)                                    # heights above the tangent plane
    up = h >= 0
    slots, valid = [], []
    for i in range(4):
        j = (i + 1) % 4
        slots.append(u[i])
        valid.append(up[i])
        with np.errstate(divide="ignore", invalid="ignore"):
            t = np.where(up[i] != up[j], h[i] / (h[i] - h[j]), 0)
        slots.append(u[i] + t * (u[j] - u[i]))
        valid.append(up[i] != up[j])
    slots = np.stack(slots)                                              # (8, 3, N)
    valid = np.stack(valid)                                              # (8, N)
    order = np.argsort(~valid, axis=0, kind="stable")                    # valid slots first, in order
    poly = np.take_along_axis(slots, order[:, None, :], axis=0)
    k = valid.sum(axis=0)
    cols = np.arange(P.shape[1])
    total = np.zeros(P.shape[1], dtype=dt)
    for e in range(5):                                                   # a clipped quad has at most 5 edges
        nxt = np.where(k > 0, (e + 1) % np.maximum(k, 1), 0)
        b = poly[nxt, :, cols].T
        total += dot(n, _edge_sum(poly[e], b, (e < k).astype(dt)))
    return np.maximum(-total / (2 * np.pi), 0) * _front(light, P, origin)


def mitsuba_emitter(light, T) -> dict:
    """A Lambertian ``area`` emitter on a ``rectangle`` (Mitsuba's is [-1, 1]^2 in xy, normal +z,
    src/shapes/rectangle.cpp): ``to_world`` columns ``edge1/2, edge2/2, unit normal, center``, so that +z
    maps to ``edge1 x edge2``, the emitting side (``area`` is one-sided, src/emitters/area.cpp)."""
    e1 = np.asarray(light.edge1, dtype=np.float64)
    e2 = np.asarray(light.edge2, dtype=np.float64)
    nrm = np.cross(e1, e2)
    M = np.eye(4)
    M[:3, 0], M[:3, 1], M[:3, 2], M[:3, 3] = e1 / 2, e2 / 2, nrm / np.linalg.norm(nrm), light.center
    return {"type": "rectangle", "to_world": T(M.tolist()),
            "emitter": {"type": "area", "radiance": rgb(light.color)}}
