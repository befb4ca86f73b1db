"""The surface point under a sample, in the camera's frame: its position, its shading normal and the view vector.

Written once over ``ops`` (:mod:`adsref.backends.arrays`), as the lighting is: the numpy shader
(:class:`adsref.shaders.phong.PhongShader`, :class:`adsref.pipeline.precision.Float64Samples`) runs these
functions on numpy arrays, the drjit Phong kernel (:mod:`adsref.backends.drjit_phong`) records them.  Each backend
evaluates the attribute planes at its samples its own way (numpy span by span, drjit per sample) and hands the
values here.

The eye is at the origin looking down -z; the ray through a sample at image-plane coordinates ``(sx, sy)``
(:func:`adsref.pipeline.cameras.image_plane`) is ``d = (sx, sy, -1)``, so

- the view vector is ``v = -d / |d|`` (orthographic: ``(0, 0, 1)``);
- the position is ``P = w d`` with ``w = 1 / (1/w)``, the reciprocal of the interpolated denominator plane
  (perspective; OpenGL's perspective-correct interpolation), or ``(sx, sy, -depth)`` (orthographic);
- the normal is the interpolated vertex normal renormalized, ``n = m / |m|`` (Phong 1975), and the triangle's
  own normal where ``m`` cancels (opposite vertex normals): ``|m| <= 1e-6 / w`` (``|m|`` of the planes'
  ``m / w``, perspective) or ``|m| <= 1e-6``; in float64, ``|m| <= 1e-9`` of the largest normal component at the
  triangle's plane origin.

Vectors come back as each backend keeps them (:meth:`~adsref.backends.arrays.NumpyArrays.vector`): (3, N) numpy
arrays, or drjit component lists.
"""

from __future__ import annotations

from adsref.backends.arrays import dot, normalize

CANCEL_FLOAT32 = 1e-6   # |m| below this (times 1/w with perspective): the vertex normals cancel, float32
CANCEL_FLOAT64 = 1e-9   # the same in float64, relative to the normals' size on the triangle


def view_vectors(ops, sx, sy, perspective: bool):
    """``v = -d / |d|`` on the primary rays ``d = (sx, sy, -1)``; ``(0, 0, 1)`` for an orthographic camera."""
    if not perspective:
        return ops.vector((0.0, 0.0, 1.0))
    inv = 1.0 / ops.sqrt(sx * sx + sy * sy + 1.0)
    return ops.vector((-sx * inv, -sy * inv, inv))


def positions(ops, sx, sy, depth, perspective: bool):
    """``P = w (sx, sy, -1)`` with ``w = 1 / depth`` (``depth``: the interpolated ``1/w``), or
    ``(sx, sy, -depth)`` (orthographic: ``depth`` the view depth)."""
    if perspective:
        w = 1.0 / depth
        return ops.vector((sx * w, sy * w, -w))
    return ops.vector((sx, sy, -depth))


def plane_value(plane, dx, dy):
    """A plane ``(a, b, c)`` at offsets ``(dx, dy)`` from its origin: ``a dx + b dy + c``."""
    a, b, c = plane
    return a * dx + b * dy + c


def normals(ops, m, den, perspective: bool, face_normal):
    """Unit shading normals from the interpolated planes ``m`` (three components; ``m / w`` with perspective)
    and the denominator ``den`` (``1/w``): ``m / |m|``, or ``face_normal(mask)`` (the triangle's own normal at
    the masked lanes) where ``|m|^2 <= (1e-6 den)^2`` (perspective) or ``<= 1e-12``.  ``face_normal`` None:
    no sample's normals can cancel (:func:`normals_can_cancel` said so), ``m / |m|`` everywhere."""
    n, n2, _ = normalize(ops, m)
    if face_normal is None:
        return ops.vector(n)
    if perspective:
        limit = CANCEL_FLOAT32 * den
        cancel = n2 <= limit * limit
    else:
        cancel = n2 <= 1e-12                    # CANCEL_FLOAT32 squared
    return ops.vector(ops.replace_lanes(cancel, n, face_normal))


def normals_can_cancel(ops, planes, den_plane, corners, origin):
    """Per triangle, whether :func:`normals` may take the face normal at one of its samples (float64 arithmetic).

    ``planes``: the three float32 normal planes ``(a, b, c)`` of :func:`normals`' ``m``; ``den_plane``: the
    denominator's (perspective), None orthographic; ``corners``: points ``(x, y)`` (image samples) whose convex
    hull holds the triangle's sample centres (its snapped vertices); ``origin``: the planes' ``(X0, Y0)``.  An
    array each.

    ``m`` is affine in the sample's position, so over that hull it takes the values of the hull of its values
    ``m_k`` at the corners, and for ``u = sum_k m_k`` every sample has ``|m| >= min_k u.m_k / |u|``.  A float32
    evaluation ``a dx + b dy + c`` is off by at most ``2^-20 (|a| |dx| + |b| |dy| + |c|)`` per component (four
    roundings, each 2^-24 of those terms, with room), and so is ``den``.  False (no fallback needed) where that
    bound stays above twice the cancel limit (``2e-6 |den|``, ``2e-6`` orthographic); True where it may not, and
    where anything is not finite.
    """
    X0, Y0 = origin
    offsets = [(x - X0, y - Y0) for x, y in corners]
    values = [tuple(plane_value(p, dx, dy) for p in planes) for dx, dy in offsets]
    u = values[0]
    for v in values[1:]:
        u = tuple(a + b for a, b in zip(u, v))
    length = ops.sqrt(dot(u, u))
    low = dot(u, values[0])
    for v in values[1:]:
        low = ops.minimum(low, dot(u, v))
    low = low / ops.select(length > 0, length, 1.0)
    reach_x, reach_y = ops.abs(offsets[0][0]), ops.abs(offsets[0][1])
    for dx, dy in offsets[1:]:
        reach_x, reach_y = ops.maximum(reach_x, ops.abs(dx)), ops.maximum(reach_y, ops.abs(dy))
    slack = lambda p: (ops.abs(p[0]) * reach_x + ops.abs(p[1]) * reach_y + ops.abs(p[2])) * 2.0 ** -20  # noqa: E731
    err = slack(planes[0]) + slack(planes[1]) + slack(planes[2])
    if den_plane is None:
        limit = 2.0 * CANCEL_FLOAT32
    else:
        den = ops.abs(plane_value(den_plane, *offsets[0]))      # |den| is largest at a corner
        for dx, dy in offsets[1:]:
            den = ops.maximum(den, ops.abs(plane_value(den_plane, dx, dy)))
        limit = 2.0 * CANCEL_FLOAT32 * (den + slack(den_plane))
    return ~((length > 0) & (low - err > limit))


def precise_normals(ops, planes, dx, dy, face_normal):
    """Unit float64 normals from the three component planes ``planes`` (each ``(a, b, c)``) at ``(dx, dy)``:
    ``m / |m|``, or ``face_normal(mask)`` where ``|m| <= 1e-9 max_k |c_k|`` (``c_k`` the planes' values at their
    origin, the normals' size on the triangle)."""
    m = tuple(plane_value(p, dx, dy) for p in planes)
    length = ops.sqrt(dot(m, m))
    scale = ops.maximum(ops.maximum(ops.abs(planes[0][2]), ops.abs(planes[1][2])), ops.abs(planes[2][2]))
    cancel = ~(length > CANCEL_FLOAT64 * ops.maximum(scale, 1e-300))
    unit = tuple(c / ops.select(cancel, 1.0, length) for c in m)
    return ops.vector(ops.replace_lanes(cancel, unit, face_normal))
