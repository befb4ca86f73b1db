"""Lights: light vectors, spot falloff and the area-light mask (distance attenuation: :mod:`adsref.attenuation`).

All functions take points as (3, N) arrays (their dtype sets the arithmetic) and return the unit vector
``l`` from the point to the light (3, N) and the factor ``f`` (N,) of SPEC
section 2: attenuation x spot factor x area mask.
"""

from __future__ import annotations

import numpy as np

from .attenuation import factor as attenuation_factor
from .attenuation import is_inverse_square
from .scene import AreaLight, DirectionalLight, Light, PointLight, SpotLight
from .vectors import cross, dot, normalize

# Below this squared distance a point counts as lying on the light: the light
# vector is undefined there, and the light contributes nothing.
_R2_MIN = 1e-300  # below float32's range: only an exact hit (r = 0) counts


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
    if isinstance(light, (DirectionalLight, AreaLight)):
        d = np.asarray(light.direction, dtype=np.float64)
        l = (-d / np.linalg.norm(d)).astype(dt)[:, None]
        if isinstance(light, DirectionalLight):
            return l, np.ones(n, dtype=dt)
        return l, area_mask(P, l, light, origin)
    rel = (np.asarray(light.position, dtype=np.float64) - origin).astype(dt)[:, None]
    to_light = rel - P
    l, r2 = normalize(to_light)
    ok = r2 > _R2_MIN
    if is_inverse_square(light.attenuation):
        with np.errstate(divide="ignore", over="ignore"):
            f = np.where(ok, 1.0 / r2, 0.0).astype(dt, copy=False)
    else:  # the lecture's polynomial or an engine model (adsref.attenuation)
        f = np.where(ok, attenuation_factor(light.attenuation, np.sqrt(r2)), 0.0).astype(dt, copy=False)
    if isinstance(light, SpotLight):
        axis = np.asarray(light.direction, dtype=np.float64)
        axis = (axis / np.linalg.norm(axis)).astype(dt)[:, None]
        # the direction from the light to the point is -l
        cos_t = -dot(axis, l)
        c = cross(axis, l)
        sin_t = np.sqrt(dot(c, c))
        f = f * spot_factor(cos_t, sin_t, light).astype(dt, copy=False)
    return l, f
