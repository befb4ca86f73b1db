"""Rectangle lights (``type = "rectangle"``): a one-sided Lambertian emitter of radiance ``color``.

Diffuse is ``kd * color * F`` with ``F`` the exact point-to-polygon form factor (Lambert's formula, the rectangle
clipped to the surface's horizon).  Specular uses the irradiance vector as the light direction and its length as
the factor (a representative-direction approximation).  Written once over the ``ops`` array operations
(:mod:`adsref.backends.arrays`) on component tuples: the numpy shader runs it, the drjit Phong kernel records it.
:func:`rectangle_form_factor` and :func:`rectangle_irradiance_vector` are the numpy forms on (3, N) arrays.

Exact shadows (``shadows = "exact"``) of a rectangle light stay on numpy (:data:`KERNEL_EXACT_SHADOWS`):
:meth:`adsref.shadows.visibility.ShadowCaster._rectangle` draws each point's stratified samples from one
sequential generator over the points that need rays, in the numpy shader's chunks, so a point's samples depend
on every earlier point's decision (and on the chunk size, which the thread count sets); the kernel's float32
positions equal numpy's only to rounding, and one decision taken the other way would move every later point's
samples (a different estimate of ``V``, not a rounding difference).  Shadow maps of a rectangle light (a lookup
from its centre) run on the kernel.
"""

from __future__ import annotations

import numpy as np

from adsref.backends.arrays import NUMPY, const_vec, cross, dot, normalize
from adsref.lights.point import rgb, segment_to, toward_point
from adsref.scene.model import RectangleLight

DELTA = False                 # an emitting rectangle (adsref.lights.types.delta_light)
ATTENUATED = False            # its form factor holds its fall-off, no attenuation (adsref.lights.types.attenuated)
KERNEL_EXACT_SHADOWS = False   # see the module docstring: the stratified shadow samples are numpy's
SAMPLED_SHADOWS = True         # exact shadows sample the rectangle (ShadowCaster._rectangle), not one segment


def incident(ops, light, P):
    """``(l, f)`` for the specular term: the unit irradiance vector and its length."""
    l, g2, _ = normalize(ops, irradiance_vector(ops, light, P))
    return l, ops.sqrt(g2)


def diffuse(ops, light, P, n):
    """The diffuse weight ``F`` replacing ``max(n.l, 0) f``: :func:`form_factor`, in ``P``'s precision."""
    to_p = ops.f64 if ops.is_float64(P[0]) else ops.f32
    return form_factor(ops, light, P, tuple(to_p(c) for c in n))


def toward(ops, light, P):
    """A vector from points ``P`` towards the rectangle: ``center - P``."""
    return toward_point(ops, light.center, P)


def shadow_segment(ops, light, O):
    """``(d, tfar)`` to the rectangle's centre (:func:`adsref.lights.point.segment_to`): the one segment of a
    shadow-map lookup, whose maps are drawn from the centre; exact shadows sample the rectangle instead
    (:data:`SAMPLED_SHADOWS`)."""
    return segment_to(ops, light.center, O)


def map_projection(light) -> str:
    """A rectangle light's shadow maps: a cube about its centre (one lookup from the centre)."""
    return "cube"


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


def _edge_sum(ops, a, b):
    """One edge of Lambert's formula: ``Theta (a^ x b^) / |a^ x b^|``, ``Theta`` the angle between ``a`` and ``b``.

    ``Theta = atan2(|a x b|, a.b)`` keeps full precision for short edges; a
    zero-length cross product (a repeated vertex) contributes 0.
    """
    c = cross(a, b)
    s = ops.sqrt(dot(c, c))
    k = ops.select(s > 0, ops.atan2(s, dot(a, b)) / s, 0.0)
    return tuple(ci * k for ci in c)


def _to_corners(ops, light: RectangleLight, P, origin):
    """``corner_i - P`` for the four corners (:func:`rectangle_corners`), in ``P``'s precision."""
    return [tuple(ops.const(c, P[0]) - p for c, p in zip(corner, P)) for corner in rectangle_corners(light, origin)]


def _front(ops, light: RectangleLight, P, origin):
    """Where ``P`` lies on the emitting side of the rectangle's plane: ``(edge1 x edge2) . (P - c) > 0``."""
    nrm = np.cross(np.asarray(light.edge1, dtype=np.float64), np.asarray(light.edge2, dtype=np.float64))
    c = np.asarray(light.center, dtype=np.float64) - np.asarray(origin, dtype=np.float64)
    return dot(const_vec(ops, nrm, P[0]), tuple(p - ops.const(ci, P[0]) for p, ci in zip(P, c))) > 0


def _only_front(ops, front, x):
    """``x`` where ``front``, else ``0 x`` (``x`` times the 0/1 mask, in ``x``'s type)."""
    return ops.select(front, x, x * 0.0)


def irradiance_vector(ops, light: RectangleLight, P, origin=(0.0, 0.0, 0.0)):
    """The form-factor vector ``g = -(1 / 2 pi) sum_i Theta_i Gamma_i`` (a component tuple) of the whole rectangle.

    Lambert's formula (Lambert 1760, as in Arvo, "Applications of Irradiance Tensors", SIGGRAPH 1995):
    for a polygon entirely above a receiver's tangent plane the form factor is
    ``F = n.g``.  The sign: corners counter-clockwise about the emitting normal, seen from the lit side, give
    a negative sum.  Points behind the emitting side get ``g = 0`` (one-sided, as Mitsuba's ``area``).
    """
    u = _to_corners(ops, light, P, origin)
    terms = [_edge_sum(ops, u[i], u[(i + 1) % 4]) for i in range(4)]
    front = _front(ops, light, P, origin)
    return tuple(_only_front(ops, front, sum(t[c] for t in terms) * (-0.5 / np.pi)) for c in range(3))


def form_factor(ops, light: RectangleLight, P, n, origin=(0.0, 0.0, 0.0)):
    """Exact point-to-rectangle form factor ``F`` at receivers ``P`` with unit normals ``n`` (component tuples).

    ``F = (1 / 2 pi) sum_i Theta_i (n . Gamma_i)`` over the rectangle clipped to the receiver's upper
    half-space ``n.(x - P) >= 0`` (Lambert's formula; clipping as ``ClipQuadToHorizon`` in
    Heitz et al. 2016, selfshadow/ltc_code).  A Lambertian receiver of albedo ``kd`` under radiance ``L``
    then reflects ``kd L F`` (``= (kd / pi) E``).  Clipping is Sutherland-Hodgman with fixed slots: edge
    ``i`` keeps corner ``i`` if above and the crossing point if the edge crosses the horizon (at most 5
    vertices); each kept slot starts one edge of the clipped polygon, to the next kept slot (found by selects:
    a corner goes to its edge's crossing or the next corner, a crossing to the next corner if that is above,
    else along the horizon to the next crossing), summed in slot order.  No occlusion (ADS has no shadows);
    0 behind the emitting side.
    """
    u = _to_corners(ops, light, P, origin)
    h = [dot(ui, n) for ui in u]                                         # heights above the tangent plane
    up = [hi >= 0 for hi in h]
    crosses = [up[i] ^ up[(i + 1) % 4] for i in range(4)]
    x = []                                                               # each edge's crossing point
    for i in range(4):
        j = (i + 1) % 4
        t = ops.select(crosses[i], h[i] / (h[i] - h[j]), 0.0)
        x.append(tuple(a + t * (b - a) for a, b in zip(u[i], u[j])))
    pick = lambda m, a, b: tuple(ops.select(m, p, q) for p, q in zip(a, b))   # noqa: E731
    total = ops.full_like(h[0], 0.0)
    for i in range(4):
        j = (i + 1) % 4
        onward = x[i]                                                    # the next crossing after edge i
        for k in (3, 2, 1):
            onward = pick(crosses[(i + k) % 4], x[(i + k) % 4], onward)
        for kept, a, b in ((up[i], u[i], pick(crosses[i], x[i], u[j])), (crosses[i], x[i], pick(up[j], u[j], onward))):
            total = ops.select(kept, total + dot(n, _edge_sum(ops, a, b)), total)
    F = ops.maximum(-total / (2 * np.pi), 0.0)
    return _only_front(ops, _front(ops, light, P, origin), F)


def rectangle_irradiance_vector(light: RectangleLight, P: np.ndarray, origin=(0.0, 0.0, 0.0)) -> np.ndarray:
    """:func:`irradiance_vector` on numpy: (3, N) from points ``P`` (3, N)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.stack(irradiance_vector(NUMPY, light, tuple(P), origin))


def rectangle_form_factor(light: RectangleLight, P: np.ndarray, n: np.ndarray, origin=(0.0, 0.0, 0.0)) -> np.ndarray:
    """:func:`form_factor` on numpy: ``F`` (N,) for receivers at ``P`` (3, N) with unit normals ``n`` (3, N)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        return form_factor(NUMPY, light, tuple(P), tuple(n), origin)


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
