"""Homogeneous clipping of triangles (Sutherland-Hodgman), vectorized over triangles.

Triangles are clipped in clip space against the near and far planes and a
guard band at ``|x|, |y| <= GUARD * w`` (so screen coordinates stay small enough
for exact 64-bit fixed-point edge functions).  Only triangles that cross a
plane go through here; the loops run over the planes and the few polygon
vertex slots, never over triangles.
"""

from __future__ import annotations

import numpy as np

GUARD = 16.0

# inside  <=>  plane . (x, y, z, w) >= 0
PLANES = np.array([
    [0.0, 0.0, 1.0, 1.0],     # near:  z >= -w
    [0.0, 0.0, -1.0, 1.0],    # far:   z <=  w
    [-1.0, 0.0, 0.0, GUARD],  # x <=  G w
    [1.0, 0.0, 0.0, GUARD],   # x >= -G w
    [0.0, -1.0, 0.0, GUARD],  # y <=  G w
    [0.0, 1.0, 0.0, GUARD],   # y >= -G w
])


def clip_triangles(tri: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Clip triangles ``tri`` (T, 3, 4) against :data:`PLANES`; fan-triangulate the polygons.

    Returns ``(pieces (P, 3, 4), bary (P, 3, 3), parent (P,))``: the clip
    coordinates of each piece's vertices, their barycentric coordinates with
    respect to the parent triangle (clip space is where attributes are
    linear), and the parent's index.  Winding is preserved.
    """
    T = len(tri)
    K = 3 + len(PLANES)
    V = np.zeros((T, K, 4))
    B = np.zeros((T, K, 3))
    V[:, :3] = tri
    B[:, :3] = np.eye(3)
    n = np.full(T, 3)
    slots = np.arange(K)
    for plane in PLANES:
        d = V @ plane
        valid = slots[None, :] < n[:, None]
        nxt = np.where(slots[None, :] + 1 < n[:, None], slots[None, :] + 1, 0)
        d_next = np.take_along_axis(d, nxt, axis=1)
        inside = d >= 0.0
        inside_next = d_next >= 0.0
        emit_cur = valid & inside
        emit_cut = valid & (inside != inside_next)
        count = emit_cur.astype(np.int64) + emit_cut
        pos = np.cumsum(count, axis=1) - count
        NV = np.zeros_like(V)
        NB = np.zeros_like(B)
        r, c = np.nonzero(emit_cur)
        NV[r, pos[r, c]] = V[r, c]
        NB[r, pos[r, c]] = B[r, c]
        r, c = np.nonzero(emit_cut)
        cn = nxt[r, c]
        # interpolate from the inside end so both triangles sharing an edge get the same point
        cin = np.where(inside[r, c], c, cn)
        cout = np.where(inside[r, c], cn, c)
        din, dout = d[r, cin], d[r, cout]
        t = (din / (din - dout))[:, None]
        dst = pos[r, c] + emit_cur[r, c]
        NV[r, dst] = V[r, cin] + t * (V[r, cout] - V[r, cin])
        NB[r, dst] = B[r, cin] + t * (B[r, cout] - B[r, cin])
        V, B, n = NV, NB, count.sum(axis=1)
    pieces, bary, parent = [], [], []
    for k in range(1, K - 1):  # fan (0, k, k+1)
        sel = np.nonzero(n > k + 1)[0]
        if len(sel) == 0:
            break
        idx = np.array([0, k, k + 1])
        pieces.append(V[sel][:, idx])
        bary.append(B[sel][:, idx])
        parent.append(sel)
    if not pieces:
        return np.zeros((0, 3, 4)), np.zeros((0, 3, 3)), np.zeros(0, dtype=np.int64)
    return np.concatenate(pieces), np.concatenate(bary), np.concatenate(parent)
