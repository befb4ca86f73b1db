"""Lights: light vectors, spot falloff and the area-light mask (distance attenuation: :mod:`adsref.lights.attenuation`).

All functions take points as (3, N) arrays (their dtype sets the arithmetic) and return the unit vector
``l`` from the point to the light (3, N) and the factor ``f`` (N,) of SPEC
section 2: attenuation x spot factor x area mask.  The rectangular Lambertian
emitter has an exact diffuse form factor instead (:func:`rectangle_form_factor`).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from adsref.lights.attenuation import factor as attenuation_factor
from adsref.lights.attenuation import is_inverse_square
from adsref.scene.model import AreaLight, DirectionalLight, Light, PointLight, RectangleLight, SpotLight
from adsref.geometry.vectors import cross, dot, normalize, normalize_with_inverse

# Below this squared distance a point counts as lying on the light: the light
# vector is undefined there, and the light contributes nothing.
_R2_MIN = 1e-300  # below float32's range: only an exact hit (r = 0) counts


def in_frame(light: Light, rotation: np.ndarray, origin) -> Light:
    """The same light in another orthonormal frame: positions ``rotation @ (p - origin)``, directions
    ``rotation @ d`` (float64).  Distances, angles and dot products do not change, so shading in the camera's
    frame (the renderer's, with the eye at the origin) gives the world-space result."""
    o = np.asarray(origin, dtype=np.float64)
    pos = lambda v: tuple((rotation @ (np.asarray(v, dtype=np.float64) - o)).tolist())  # noqa: E731
    vec = lambda v: tuple((rotation @ np.asarray(v, dtype=np.float64)).tolist())        # noqa: E731
    moved = {name: pos(getattr(light, name)) for name in ("position", "center") if hasattr(light, name)}
    moved.update({name: vec(getattr(light, name)) for name in ("direction", "edge1", "edge2") if hasattr(light, name)})
    return dataclasses.replace(light, **moved)


def extent(light: Light) -> tuple[np.ndarray, float] | None:
    """``(centre, radius)`` of a ball holding every point of a light the shading subtracts from surface points
    (the position of a point or spot light, an area or rectangle light's corners); None for directional lights."""
    if isinstance(light, (PointLight, SpotLight)):
        return np.asarray(light.position, dtype=np.float64), 0.0
    if isinstance(light, (AreaLight, RectangleLight)):
        e1, e2 = np.asarray(light.edge1, dtype=np.float64), np.asarray(light.edge2, dtype=np.float64)
        return np.asarray(light.center, dtype=np.float64), 0.5 * max(np.linalg.norm(e1 + e2), np.linalg.norm(e1 - e2))
    return None


def spot_factor(cos_t: np.ndarray, sin_t: np.ndarray, light: SpotLight) -> np.ndarray:
    """Spot factor ``spot(theta)``; ``theta`` the angle between the axis and the light->point direction.

    Angles come as ``(cos theta, sin theta)`` so that ``theta = atan2(sin, cos)``
    keeps full precision near the axis (``acos`` near 1 loses half the digits).

    - ``linear_angle``: ``(outer - theta) / (outer - inner)`` (Mitsuba 3 ``spot``, src/emitters/spot.cpp ``falloff_curve``)
    - ``linear_cosine``: ``(cos theta - cos outer) / (cos inner - cos outer)``
    - ``smoothstep``: ``s^2 (3 - 2 s)`` of the cosine ratio above
    - ``d3d9``: cosine ratio ``^ exponent`` (Direct3D 9 "Attenuation and Spotlight Factor", ``Falloff``)

    Each is 1 for ``theta <= inner`` and 0 for ``theta > outer``; ``inner == outer``
    is a hard edge (1 inside or on the cone, 0 outside).
    """
    inner, outer = np.radians(light.inner), np.radians(light.outer)
    theta = np.arctan2(sin_t, cos_t)
    inside = theta <= inner
    beyond = theta > outer
    if light.outer == light.inner:
        return inside.astype(np.float64)
    if light.falloff == "linear_angle":
        t = (outer - theta) / (outer - inner)
    else:
        ci, co = np.cos(inner), np.cos(outer)
        t = np.clip((cos_t - co) / (ci - co), 0.0, 1.0)
        if light.falloff == "smoothstep":
            t = t * t * (3.0 - 2.0 * t)
        elif light.falloff == "d3d9":
            t = t ** light.exponent
    return np.where(inside, 1.0, np.where(beyond, 0.0, np.clip(t, 0.0, 1.0)))


def area_mask(P: np.ndarray, l: np.ndarray, light: AreaLight, origin: np.ndarray) -> np.ndarray:
    """The lecture's area light: 1 where the ray ``P + t l`` (t > 0) crosses the parallelogram, else 0.

    With ``Q - c = a e1 + b e2`` on the rectangle's plane, the ray hits when
    ``|a| <= 1/2`` and ``|b| <= 1/2`` (corners ``c +- e1/2 +- e2/2``).  ``P`` is
    relative to ``origin``.
    """
    dt = P.dtype
    c = (np.asarray(light.center, dtype=np.float64) - origin).astype(dt)[:, None]
    e1 = np.asarray(light.edge1, dtype=np.float64)
    e2 = np.asarray(light.edge2, dtype=np.float64)
    nrm = np.cross(e1, e2)
    denom = float(np.dot(nrm, l[:, 0]))  # l is the same for every point
    if denom == 0.0:
        return np.zeros(P.shape[1], dtype=dt)
    cp = c - P
    t = dot(nrm.astype(dt)[:, None], cp) / dt.type(denom)
    Q = t * l - cp                       # P + t l - c
    # dual basis of (e1, e2) within the plane: a = Q . d1, b = Q . d2
    gi = np.linalg.inv(np.array([[e1 @ e1, e1 @ e2], [e1 @ e2, e2 @ e2]]))
    d1 = (gi[0, 0] * e1 + gi[0, 1] * e2).astype(dt)[:, None]
    d2 = (gi[1, 0] * e1 + gi[1, 1] * e2).astype(dt)[:, None]
    inside = (t > 0) & (np.abs(dot(d1, Q)) <= 0.5) & (np.abs(dot(d2, Q)) <= 0.5)
    return inside.astype(dt)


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

    Lambert's formula (Lambert 1760, as in Arvo, "Applications of Irradiance Tensors", SIGGRAPH 1995;
    shared/anchors.md section 7): for a polygon entirely above a receiver's tangent plane the form factor is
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
    half-space ``n.(x - P) >= 0`` (Lambert's formula, anchors section 7; clipping as ``ClipQuadToHorizon`` in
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


def light_at(light: Light, P: np.ndarray, origin=(0.0, 0.0, 0.0)) -> tuple[np.ndarray, np.ndarray]:
    """``(l, f)`` for a light at points ``P`` (3, N): unit vector to the light and the factor ``f``.

    ``P`` is given relative to ``origin`` (the renderer passes camera-relative
    float32 points; light positions are subtracted from the origin in float64
    first, so large world coordinates do not cancel in float32).  Where a point
    coincides with a point or spot light (r = 0) the direction is undefined;
    ``l`` is zero and ``f`` is 0 there.  Directional lights return ``l`` as (3, 1).
    """
    dt = P.dtype
    origin = np.asarray(origin, dtype=np.float64)
    n = P.shape[1]
    if isinstance(light, RectangleLight):  # along the irradiance vector, with its length as the factor
        g = rectangle_irradiance_vector(light, P, origin)
        l, g2 = normalize(g)
        return l, np.sqrt(g2)
    if isinstance(light, (DirectionalLight, AreaLight)):
        d = np.asarray(light.direction, dtype=np.float64)
        l = (-d / np.linalg.norm(d)).astype(dt)[:, None]
        if isinstance(light, DirectionalLight):
            return l, np.ones(n, dtype=dt)
        return l, area_mask(P, l, light, origin)
    rel = (np.asarray(light.position, dtype=np.float64) - origin).astype(dt)[:, None]
    l, r2, inv_r = normalize_with_inverse(rel - P)             # inv_r = 0 where r = 0: no light there
    on_light = r2 <= _R2_MIN
    if np.any(on_light):                                        # (float64 subnormal distances count as r = 0)
        inv_r[on_light] = 0
        l[:, on_light] = 0
    if is_inverse_square(light.attenuation):
        with np.errstate(over="ignore"):
            f = np.square(inv_r, out=inv_r)                     # 1 / r^2
    else:  # the lecture's polynomial or an engine model (adsref.lights.attenuation)
        f = np.where(on_light, 0.0, attenuation_factor(light.attenuation, r2 * inv_r)).astype(dt, copy=False)
    if isinstance(light, SpotLight):
        axis = np.asarray(light.direction, dtype=np.float64)
        axis = (axis / np.linalg.norm(axis)).astype(dt)[:, None]
        # the direction from the light to the point is -l
        cos_t = -dot(axis, l)
        c = cross(axis, l)
        sin_t = np.sqrt(dot(c, c))
        f = f * spot_factor(cos_t, sin_t, light).astype(dt, copy=False)
    return l, f
