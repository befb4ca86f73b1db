"""Lights: light vectors, distance attenuation, spot falloff and the area-light mask.

All functions take points as (3, N) float64 arrays and return the unit vector
``l`` from the point to the light (3, N) and the factor ``f`` (N,) of SPEC
section 2: attenuation x spot factor x area mask.
"""

from __future__ import annotations

import numpy as np

from .scene import AreaLight, DirectionalLight, Light, PointLight, SpotLight

# Below this squared distance a point counts as lying on the light: the light
# vector is undefined there, and the light contributes nothing.
_R2_MIN = 1e-300


def attenuation(r: np.ndarray, coeffs) -> np.ndarray:
    """Distance attenuation ``att(r) = 1 / (a0 + a1 r + a2 r^2)`` (the lecture's model; default ``[0, 0, 1]``).

    Evaluated as a reciprocal of a non-negative polynomial; a zero denominator
    (the point on an inverse-square light) gives ``inf``, which callers mask.
    """
    a0, a1, a2 = (float(c) for c in coeffs)
    den = a0 + r * (a1 + r * a2)
    with np.errstate(divide="ignore"):
        return 1.0 / den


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


def area_mask(P: np.ndarray, l: np.ndarray, light: AreaLight) -> np.ndarray:
    """The lecture's area light: 1 where the ray ``P + t l`` (t > 0) crosses the parallelogram, else 0.

    With ``Q - c = a e1 + b e2`` on the rectangle's plane, the ray hits when
    ``|a| <= 1/2`` and ``|b| <= 1/2`` (corners ``c +- e1/2 +- e2/2``).
    """
    c = np.asarray(light.center, dtype=np.float64)[:, None]
    e1 = np.asarray(light.edge1, dtype=np.float64)
    e2 = np.asarray(light.edge2, dtype=np.float64)
    nrm = np.cross(e1, e2)
    denom = float(np.dot(nrm, l[:, 0]))  # l is the same for every point
    if denom == 0.0:
        return np.zeros(P.shape[1])
    t = np.einsum("i,in->n", nrm, c - P) / denom
    Q = P + t * l - c
    # dual basis of (e1, e2) within the plane: a = Q . d1, b = Q . d2
    g = np.array([[e1 @ e1, e1 @ e2], [e1 @ e2, e2 @ e2]])
    gi = np.linalg.inv(g)
    d1 = gi[0, 0] * e1 + gi[0, 1] * e2
    d2 = gi[1, 0] * e1 + gi[1, 1] * e2
    a = np.einsum("i,in->n", d1, Q)
    b = np.einsum("i,in->n", d2, Q)
    return ((t > 0) & (np.abs(a) <= 0.5) & (np.abs(b) <= 0.5)).astype(np.float64)


def light_at(light: Light, P: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(l, f)`` for a light at points ``P`` (3, N): unit vector to the light and the factor ``f``.

    Where a point coincides with a point or spot light (r = 0) the direction is
    undefined; ``l`` is zero and ``f`` is 0 there.
    """
    n = P.shape[1]
    if isinstance(light, (DirectionalLight, AreaLight)):
        d = np.asarray(light.direction, dtype=np.float64)
        l = np.broadcast_to((-d / np.linalg.norm(d))[:, None], (3, n))
        if isinstance(light, DirectionalLight):
            return l, np.ones(n)
        return l, area_mask(P, l, light)
    to_light = np.asarray(light.position, dtype=np.float64)[:, None] - P
    r2 = np.einsum("in,in->n", to_light, to_light)
    ok = r2 > _R2_MIN
    r = np.sqrt(r2)
    inv_r = np.divide(1.0, r, out=np.zeros_like(r), where=ok)
    l = to_light * inv_r
    f = np.where(ok, attenuation(r, light.attenuation), 0.0)
    if isinstance(light, SpotLight):
        axis = np.asarray(light.direction, dtype=np.float64)
        axis = axis / np.linalg.norm(axis)
        # direction light -> point is -l
        cos_t = -np.einsum("i,in->n", axis, l)
        sin_t = np.linalg.norm(np.cross(axis[:, None], -l, axis=0), axis=0)
        f = f * spot_factor(cos_t, sin_t, light)
    return l, f
