"""Rasterization: triangle setup, exact fixed-point coverage, z-buffer, visibility buffer.

Coverage follows the Direct3D / OpenGL rules:

- vertices are snapped to 1/256 pixel (8 sub-pixel bits) and edge functions are
  evaluated exactly in 64-bit integers at pixel centres ``(j + 0.5, i + 0.5)``;
- a centre exactly on an edge belongs to the triangle only if that edge is a
  *top* or *left* edge (top-left fill rule), so triangles sharing an edge
  cover every pixel once: no gaps, no double draws;
- each (triangle, row) gives an exact span of columns, solved in integers,
  so fragments are generated without testing candidate pixels.

Depth is resolved per pixel with ``np.minimum.at`` on a 64-bit key
``depth_bits << 32 | triangle``: perspective cameras compare ``1/w`` (affine in
screen space), orthographic ones the view depth, both as float32 bit patterns
(monotone for non-negative floats).  The winning triangle id per pixel is the
visibility buffer; shading happens afterwards, once per visible pixel.
Work is chunked so memory stays bounded for any image or mesh size.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .clipping import PLANES, clip_triangles

SUBPIXEL = 256          # 8 bits of sub-pixel precision
HALF = SUBPIXEL // 2
EMPTY = np.iinfo(np.int64).max
PAIR_CHUNK = 1 << 20    # (triangle, row) pairs per chunk
FRAG_CHUNK = 1 << 22    # fragments per chunk
_F32_INF_BITS = 0x7F800000


@dataclass
class Triangles:
    """Screen-space triangles ready to rasterize (after culling and clipping).

    ``X``, ``Y``: (R, 3) pixel coordinates (y down, unsnapped float64);
    ``Xf``, ``Yf``: the same snapped to 1/256 pixel (int64); ``q``: (R, 3)
    ``1/w``; ``z``: (R, 3) view depth; ``parent``: original triangle index;
    ``back``: back-facing (clockwise on screen); ``n_direct``: the first
    ``n_direct`` triangles are unclipped, the rest are clipped pieces whose
    vertices have barycentrics ``piece_bary`` (P, 3, 3) in their parent.
    """

    X: np.ndarray
    Y: np.ndarray
    Xf: np.ndarray
    Yf: np.ndarray
    q: np.ndarray
    z: np.ndarray
    parent: np.ndarray
    back: np.ndarray
    n_direct: int
    piece_bary: np.ndarray
    perspective: bool

    def __len__(self) -> int:
        return len(self.parent)


def _to_screen(clip: np.ndarray, width: int, height: int):
    """Clip -> pixel coordinates: ``X = (x/w + 1) W/2``, ``Y = (1 - y/w) H/2`` (row 0 at the top)."""
    w = clip[..., 3]
    inv_w = 1.0 / w
    X = (clip[..., 0] * inv_w + 1.0) * (0.5 * width)
    Y = (1.0 - clip[..., 1] * inv_w) * (0.5 * height)
    return X, Y, inv_w


def setup_triangles(clip: np.ndarray, view_z: np.ndarray, faces: np.ndarray, width: int, height: int,
                    cull_back: bool, perspective: bool) -> Triangles:
    """Cull, clip and snap triangles given vertex clip coordinates ``clip`` (V, 4) and view depths ``view_z`` (V,)."""
    d = clip @ PLANES.T                      # (V, 6) signed distances to the clip planes
    out = d < 0.0
    o0, o1, o2 = out[faces[:, 0]], out[faces[:, 1]], out[faces[:, 2]]
    rejected = np.any(o0 & o1 & o2, axis=1)  # wholly outside one plane
    needs_clip = ~rejected & np.any(o0 | o1 | o2, axis=1)
    direct = np.nonzero(~rejected & ~needs_clip)[0]

    Xv, Yv, qv = _to_screen(clip, width, height)  # only used for vertices of direct triangles
    fd = faces[direct]
    X, Y, q = Xv[fd], Yv[fd], qv[fd]
    z = view_z[fd]
    parent = direct

    cidx = np.nonzero(needs_clip)[0]
    piece_bary = np.zeros((0, 3, 3))
    if len(cidx):
        tri = clip[faces[cidx]]
        pieces, piece_bary, pp = clip_triangles(tri)
        Xp, Yp, qp = _to_screen(pieces, width, height)
        zp = np.einsum("pij,pj->pi", piece_bary, view_z[faces[cidx[pp]]])
        X, Y, q, z = (np.concatenate([a, b]) for a, b in ((X, Xp), (Y, Yp), (q, qp), (z, zp)))
        parent = np.concatenate([parent, cidx[pp]])
    n_direct = len(direct)

    Xf = np.rint(X * SUBPIXEL).astype(np.int64)
    Yf = np.rint(Y * SUBPIXEL).astype(np.int64)
    area2 = (Xf[:, 1] - Xf[:, 0]) * (Yf[:, 2] - Yf[:, 0]) - (Xf[:, 2] - Xf[:, 0]) * (Yf[:, 1] - Yf[:, 0])
    back = area2 > 0                          # counter-clockwise in NDC (y up) is negative here (y down)
    keep = (area2 != 0) & ~(back & cull_back)
    n_direct = int(np.count_nonzero(keep[:n_direct]))
    piece_bary = piece_bary[keep[len(direct):]]
    return Triangles(X=X[keep], Y=Y[keep], Xf=Xf[keep], Yf=Yf[keep], q=q[keep], z=z[keep], parent=parent[keep],
                     back=back[keep], n_direct=n_direct, piece_bary=piece_bary, perspective=perspective)


def _edges(Xf: np.ndarray, Yf: np.ndarray):
    """Integer edge functions ``E_i = A_i x + B_i y + C_i`` (i opposite vertex i), oriented positive inside.

    ``E_i(p) = (X_k - X_j)(p_y - Y_j) - (Y_k - Y_j)(p_x - X_j)`` for cyclic
    ``(i, j, k)``; ``E_i(V_i)`` is twice the signed area.  Also returns the
    top-left bias ``t_i`` (0 on top/left edges, 1 elsewhere): covered iff
    ``E_i - t_i >= 0`` for all three edges.
    """
    j = np.array([1, 2, 0])
    k = np.array([2, 0, 1])
    A = -(Yf[:, k] - Yf[:, j])
    B = Xf[:, k] - Xf[:, j]
    C = Xf[:, j] * Yf[:, k] - Xf[:, k] * Yf[:, j]
    area2 = A[:, 0] * Xf[:, 0] + B[:, 0] * Yf[:, 0] + C[:, 0]
    sgn = np.where(area2 > 0, 1, -1)[:, None]
    A, B, C = A * sgn, B * sgn, C * sgn
    # y grows downwards: a left edge has the inside to its right (A > 0); a top edge is horizontal with the inside below (B > 0)
    top_left = (A > 0) | ((A == 0) & (B > 0))
    return A, B, C, np.where(top_left, 0, 1)


def barycentric_planes(X: np.ndarray, Y: np.ndarray) -> np.ndarray:
    """Screen-space barycentrics as planes: ``lambda_i(x, y) = a_i x + b_i y + c_i``; (R, 3 [i], 3 [a, b, c]) float64."""
    j = np.array([1, 2, 0])
    k = np.array([2, 0, 1])
    a = -(Y[:, k] - Y[:, j])
    b = X[:, k] - X[:, j]
    c = X[:, j] * Y[:, k] - X[:, k] * Y[:, j]
    area2 = (X[:, 1] - X[:, 0]) * (Y[:, 2] - Y[:, 0]) - (X[:, 2] - X[:, 0]) * (Y[:, 1] - Y[:, 0])
    inv = np.divide(1.0, area2, out=np.zeros_like(area2), where=area2 != 0)[:, None]
    return np.stack([a * inv, b * inv, c * inv], axis=-1)


def _depth_key(value: np.ndarray, perspective: bool) -> np.ndarray:
    """Monotone 31-bit integer key from a depth value, smaller = nearer."""
    v = np.maximum(value, 0.0).astype(np.float32)
    bits = v.view(np.int32).astype(np.int64)
    if perspective:  # larger 1/w is nearer
        return np.maximum(_F32_INF_BITS - bits, 0)
    return bits


def rasterize(tris: Triangles, width: int, height: int, rows: tuple[int, int] | None = None) -> np.ndarray:
    """Visibility buffer for image rows ``rows = (r0, r1)``: (r1 - r0, width) int64, triangle index or -1."""
    r0, r1 = rows if rows is not None else (0, height)
    nrows = r1 - r0
    zbuf = np.full(nrows * width, EMPTY, dtype=np.int64)
    if len(tris) == 0:
        return np.full((nrows, width), -1, dtype=np.int64)
    # rows whose centre lies within the snapped vertical extent
    ymin, ymax = tris.Yf.min(axis=1), tris.Yf.max(axis=1)
    i0 = np.maximum(-((HALF - ymin) // SUBPIXEL), r0)        # ceil((ymin - 128) / 256)
    i1 = np.minimum((ymax - HALF) // SUBPIXEL, r1 - 1)        # floor((ymax - 128) / 256)
    xmin, xmax = tris.Xf.min(axis=1), tris.Xf.max(axis=1)
    j0 = np.maximum(-((HALF - xmin) // SUBPIXEL), 0)
    j1 = np.minimum((xmax - HALF) // SUBPIXEL, width - 1)
    nr = np.where(j1 >= j0, np.maximum(i1 - i0 + 1, 0), 0)
    live = np.nonzero(nr)[0]
    if len(live) == 0:
        return np.full((nrows, width), -1, dtype=np.int64)
    A, B, C, T = _edges(tris.Xf[live], tris.Yf[live])
    dplane = depth_planes_subset(tris, live)
    nr = nr[live]
    bounds = np.concatenate([[0], np.cumsum(nr)])
    starts = np.searchsorted(bounds, np.arange(0, bounds[-1], PAIR_CHUNK), side="right") - 1
    starts = np.unique(np.append(starts, len(live)))
    for s, e in zip(starts[:-1], starts[1:]):
        _raster_chunk(np.arange(s, e), live, nr, i0, j0, j1, A, B, C, T, dplane, tris.perspective, zbuf, r0, width)
    vis = np.where(zbuf == EMPTY, -1, zbuf & 0xFFFFFFFF)
    return vis.reshape(nrows, width)


def depth_planes_subset(tris: Triangles, idx: np.ndarray) -> np.ndarray:
    """Screen-space plane ``(a, b, c)`` of the z-buffer's depth value for triangles ``idx``.

    ``1/w`` for perspective (affine in screen space, larger is nearer) and the
    view depth for orthographic cameras (affine, smaller is nearer).
    """
    values = tris.q[idx] if tris.perspective else tris.z[idx]
    lam = barycentric_planes(tris.X[idx], tris.Y[idx])
    return np.einsum("rkc,rk->rc", lam, values)


def _raster_chunk(sel, live, nr, i0, j0, j1, A, B, C, T, dplane, perspective, zbuf, r0, width):
    """Spans and fragments for the (triangle, row) pairs of live triangles ``sel``; updates ``zbuf``."""
    counts = nr[sel]
    t = np.repeat(sel, counts)                               # local triangle per pair
    first = np.repeat(np.cumsum(counts) - counts, counts)
    row = i0[live][t] + (np.arange(len(t)) - first)          # image row per pair
    py = row * SUBPIXEL + HALF
    lo = j0[live][t]
    hi = j1[live][t]
    empty = np.zeros(len(t), dtype=bool)
    for e in range(3):  # three edges
        a, b, c, bias = A[t, e], B[t, e], C[t, e], T[t, e]
        K = b * py + c - bias
        R = -K - HALF * a                                    # need a * 256 j >= R
        den = np.where(a == 0, 1, a * SUBPIXEL)
        lower = -((-R) // den)                               # ceil(R / den) for a > 0
        upper = R // den                                     # floor(R / den) for a < 0
        lo = np.where(a > 0, np.maximum(lo, lower), lo)
        hi = np.where(a < 0, np.minimum(hi, upper), hi)
        empty |= (a == 0) & (K < 0)
    length = np.where(empty, 0, np.maximum(hi - lo + 1, 0))
    keep = np.nonzero(length)[0]
    if len(keep) == 0:
        return
    t, row, lo, length = t[keep], row[keep], lo[keep], length[keep]
    tri_id = live[t]
    yc = row + 0.5
    dstart = dplane[t, 0] * (lo + 0.5) + dplane[t, 1] * yc + dplane[t, 2]
    dstep = dplane[t, 0]
    pixbase = (row - r0) * width + lo
    fb = np.concatenate([[0], np.cumsum(length)])
    cuts = np.searchsorted(fb, np.arange(0, fb[-1], FRAG_CHUNK), side="right") - 1
    cuts = np.unique(np.append(cuts, len(length)))
    for s, e in zip(cuts[:-1], cuts[1:]):
        ln = length[s:e]
        offs = np.arange(int(ln.sum())) - np.repeat(fb[s:e] - fb[s], ln)
        pix = np.repeat(pixbase[s:e], ln) + offs
        depth = np.repeat(dstart[s:e], ln) + np.repeat(dstep[s:e], ln) * offs
        key = (_depth_key(depth, perspective) << 32) | np.repeat(tri_id[s:e], ln)
        np.minimum.at(zbuf, pix, key)
