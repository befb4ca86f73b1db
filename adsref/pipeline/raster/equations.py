"""The triangle setup's arithmetic, written once over ``ops`` (:mod:`adsref.backends.arrays`) for the numpy setup
(:mod:`adsref.pipeline.raster.triangles`) and the drjit one (:mod:`adsref.backends.drjit_setup`).

Each function takes per-vertex values indexed by vertex (``P[0], P[1], P[2]``): numpy passes columns of its
(R, 3) arrays (or (3, R) rows), drjit its per-vertex component arrays, and both run the same operations in the
same order (no fused multiply-add: LLVM does not contract drjit's separate products and sums), so the snapped
coordinates, edge functions and bounding boxes (int64, exact) and the float64 screen coordinates and planes
are the same, bit for bit.  What stays each backend's own is the data flow around them: numpy's gathers and
compaction over whole arrays, drjit's fused per-triangle kernels and scatters.

Sources: the homogeneous clip test and the viewport transform of the OpenGL 4.6 specification (sections 13.5
and 13.8); the integer edge functions and the top-left fill rule of Pineda, "A Parallel Algorithm for Polygon
Rasterization" (SIGGRAPH 1988) and the Direct3D 11 rasterization rules.
"""

from __future__ import annotations

from adsref.pipeline.clipping import GUARD

SUBPIXEL = 256          # 8 bits of sub-pixel precision
HALF = SUBPIXEL // 2


def linear_row(ops, x, y, z, row):
    """``row[:3] . (x, y, z)``, a sum of products in column order (``row``'s entries the backend's constants): a
    component of vectors turned by a matrix (normals into the camera's frame)."""
    r = [ops.const(float(a), x) for a in row[:3]]
    return x * r[0] + y * r[1] + z * r[2]


def homogeneous_row(ops, x, y, z, row):
    """``row . (x, y, z, 1)`` of world-space vertices (``row``: one row of a 4 x 4 camera matrix): a clip
    coordinate of ``proj view``, or with the view matrix's third row minus the view depth."""
    return linear_row(ops, x, y, z, row) + ops.const(float(row[3]), x)


def plane_distances(x, y, z, w):
    """``plane . (x, y, z, w)`` for the six clip planes (near, far, the guard band's x and y pairs), the one
    addition each needs (``z + w``, ``w - z``, ``16 w -+ x``, ``16 w -+ y``; the products by 16 are exact)."""
    gw = w * GUARD
    return (z + w, w - z, gw - x, x + gw, gw - y, y + gw)


def outcode(ops, x, y, z, w):
    """Outcodes of clip-space vertices: bit k set where the vertex is outside plane k (:func:`plane_distances`
    below 0)."""
    return ops.bits(d < 0.0 for d in plane_distances(x, y, z, w))


def screen(ops, x, y, w, width: int, height: int):
    """Clip -> pixel coordinates: ``X = (x/w + 1) W/2``, ``Y = (1 - y/w) H/2`` (row 0 at the top), ``q = 1/w``."""
    q = 1.0 / w
    X = (x * q + 1.0) * ops.const(0.5 * width, x)
    Y = (1.0 - y * q) * ops.const(0.5 * height, x)
    return X, Y, q


def snapped(ops, X):
    """``rint(256 X)``, the 1/256-pixel grid (ties to even), as floats (integral values)."""
    return ops.rint(X * SUBPIXEL)


def snap(ops, X):
    """:func:`snapped` as int64."""
    return ops.int64(snapped(ops, X))


def area2(P, Q):
    """Twice the signed area ``(P1 - P0)(Q2 - Q0) - (P2 - P0)(Q1 - Q0)`` (exact on snapped integers); negative
    for counter-clockwise triangles in NDC (y up), as the image's y grows downwards."""
    return (P[1] - P[0]) * (Q[2] - Q[0]) - (P[2] - P[0]) * (Q[1] - Q[0])


def sliver(ops, X, Y, Xs, Ys):
    """Where snapping changed a triangle materially, ``|area - snapped area| > 1e-3 |snapped area|`` (or NaN):
    there interpolation uses the snapped vertices ``Xs``, ``Ys``."""
    a_snap = area2(Xs, Ys)
    return ~(ops.abs(area2(X, Y) - a_snap) <= 1e-3 * ops.abs(a_snap))


def edges(ops, Xf, Yf):
    """Integer edge functions ``E_i = A_i x + B_i y + C_i`` (edge i opposite vertex i), oriented positive inside,
    with their top-left bias ``T_i`` (0 on top and left edges, else 1): per edge ``(A, B, C, T)``.

    ``E_i(p) = (X_k - X_j)(p_y - Y_j) - (Y_k - Y_j)(p_x - X_j)`` for cyclic ``(i, j, k)``; ``E_0(V_0)`` is twice
    the signed area.  A sample is covered iff ``E_i - T_i >= 0`` for all three edges.  y grows downwards: a left
    edge has the inside to its right (``A > 0``), a top edge is horizontal with the inside below (``B > 0``).
    """
    raw = []
    for i in range(3):
        j, k = (i + 1) % 3, (i + 2) % 3
        raw.append((-(Yf[k] - Yf[j]), Xf[k] - Xf[j], Xf[j] * Yf[k] - Xf[k] * Yf[j]))
    A0, B0, C0 = raw[0]
    positive = A0 * Xf[0] + B0 * Yf[0] + C0 > 0
    out = []
    for A, B, C in raw:
        A, B, C = (ops.select(positive, e, -e) for e in (A, B, C))
        top_left = (A > 0) | ((A == 0) & (B > 0))
        out.append((A, B, C, ops.select(top_left, ops.int_const(0, A), ops.int_const(1, A))))
    return out


def bounding_box(ops, Xf, Yf, width: int, height: int):
    """Rows ``i0..i1`` and columns ``j0..j1`` whose sample centres lie in the snapped extent,
    ``ceil((min - 128)/256) .. floor((max - 128)/256)``, clipped to the image; ``>> 8`` is the floor division by
    256 of two's-complement integers."""
    ymin = ops.minimum(ops.minimum(Yf[0], Yf[1]), Yf[2])
    ymax = ops.maximum(ops.maximum(Yf[0], Yf[1]), Yf[2])
    xmin = ops.minimum(ops.minimum(Xf[0], Xf[1]), Xf[2])
    xmax = ops.maximum(ops.maximum(Xf[0], Xf[1]), Xf[2])
    i0 = ops.maximum(-((HALF - ymin) >> 8), 0)
    i1 = ops.minimum((ymax - HALF) >> 8, ops.int_const(height - 1, ymax))
    j0 = ops.maximum(-((HALF - xmin) >> 8), 0)
    j1 = ops.minimum((xmax - HALF) >> 8, ops.int_const(width - 1, xmax))
    return i0, i1, j0, j1


def barycentric_planes(ops, X, Y):
    """Screen-space barycentrics as planes ``lambda_i(x, y) = a_i x + b_i y + c_i``: ``[(a_i, b_i, c_i)]``, 0 for
    triangles of zero area (numpy: under ``np.errstate(divide="ignore")``)."""
    a2 = area2(X, Y)
    inv = ops.select(a2 != 0, 1.0 / a2, 0.0)
    lam = []
    for i in range(3):
        j, k = (i + 1) % 3, (i + 2) % 3
        lam.append((-(Y[k] - Y[j]) * inv, (X[k] - X[j]) * inv, (X[j] * Y[k] - X[k] * Y[j]) * inv))
    return lam


def interpolated_plane(weights, values):
    """The plane ``(a, b, c)`` of per-vertex ``values`` under per-vertex ``weights`` (``weights[c][i]``, the
    barycentric planes' coefficient ``c`` of vertex ``i``): ``sum_i weights[c][i] values_i``, in vertex order.
    With a clipped piece's barycentrics in its parent as ``weights`` (``weights[i][j]``), the values at its
    vertices."""
    return [w[0] * values[0] + w[1] * values[1] + w[2] * values[2] for w in weights]


def depth_plane(lam, v):
    """The screen-space plane ``(a, b, c) = sum_k lambda_k v_k`` of per-vertex ``v`` (``1/w`` or the view depth)."""
    return interpolated_plane([[lam[i][c] for i in range(3)] for c in range(3)], v)


def plane_weights(lam, X0, Y0):
    """The weights of :func:`interpolated_plane` for planes relative to the origin ``(X0, Y0)``
    (``num(x, y) = a (x - X0) + b (y - Y0) + c``): ``a_i``, ``b_i`` and ``lambda_i(X0, Y0)``."""
    return ([lam[i][0] for i in range(3)], [lam[i][1] for i in range(3)],
            [lam[i][0] * X0 + lam[i][1] * Y0 + lam[i][2] for i in range(3)])
