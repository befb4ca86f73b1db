"""Triangle setup as drjit kernels (LLVM JIT, on every core), next to the numpy reference.

:func:`adsref.pipeline.raster.setup` (outcodes, culling, snapping, edge
functions, bounding boxes, depth planes) and
:func:`adsref.pipeline.attributes.vertex_planes` (the attribute planes) are some
two hundred numpy passes over (R, 3) float64 and int64 arrays; for a
million triangles most of their time is the first touch of those
temporaries' pages.  Here the same arithmetic is recorded with drjit and runs
as a few fused kernels: the temporaries are registers, only the outputs touch
memory (drjit's allocator reuses it from one render to the next), and the
outputs reach numpy as views of drjit's buffers (no copy).

The arithmetic is the numpy reference's own, :mod:`adsref.pipeline.raster.equations`
recorded over drjit's ``ops`` (no fused multiply-add: LLVM does not contract
drjit's separate products and sums), so the results are the same, bit for bit:
the snapped coordinates, edge functions, top-left biases and bounding boxes
(int64, exact), and the float64 screen coordinates, depth and attribute planes
(tests/test_setup.py).  What this module writes is the data flow: gathers from
the vertex pool, the culling pass's compaction, and the scatters of the outputs.  Clipping stays in
numpy (:func:`adsref.pipeline.raster.clip_pieces`): only triangles that cross
the near or far plane or the guard band are clipped, usually none or a few;
their pieces are appended to the vertex pool and set up by the same kernel.
Work runs in chunks of :data:`CHUNK` triangles, so that the index arrays of
the compaction stay bounded for any mesh size.
"""

from __future__ import annotations

import numpy as np

from adsref.backends.arrays import DrjitArrays
from adsref.backends.runtime import drjit_modules
from adsref.pipeline.attributes import Rotated, piece_weights
from adsref.pipeline.raster import SUBPIXEL, RasterPrep, Triangles, clip_pieces
import adsref.pipeline.raster.equations as eq

CHUNK = 1 << 22          # triangles per culling pass (bounds the compaction's index arrays)
_faces_cache: list = []  # (faces array, its uint32 drjit copy): a mesh's faces are uploaded once


def _faces_u32(dr, L, faces: np.ndarray):
    """``faces`` (F, 3) as a flat drjit UInt32 array, kept for the last mesh (faces are not changed in place: the
    README's rule for arrays handed to adsref)."""
    for f, up in _faces_cache:
        if f is faces:
            return up
    up = L.UInt32(np.ascontiguousarray(faces, dtype=np.uint32).ravel())
    _faces_cache[:] = [(faces, up)]
    return up


def transform(vertices: np.ndarray, frame) -> tuple[np.ndarray, np.ndarray]:
    """:func:`adsref.pipeline.raster.transform` as one kernel: clip coordinates (V, 4) and view depths (V,), the same
    sums of products (the matrices are kernel parameters: another camera reuses the kernel)."""
    dr, L = drjit_modules()
    F64 = L.Float64
    V = len(vertices)
    if V == 0:
        return np.zeros((0, 4)), np.zeros(0)
    ops = DrjitArrays(dr, L)
    flat = F64(np.ascontiguousarray(vertices, dtype=np.float64).ravel())
    i = dr.arange(L.UInt32, V)
    x, y, z = dr.gather(L.Array3f64, flat, i)             # packet gathers: a row per vertex
    clip = dr.empty(F64, 4 * V)
    dr.eval(clip)
    dr.scatter(clip, L.ArrayXf64([eq.homogeneous_row(ops, x, y, z, frame.view_proj[k]) for k in range(4)]), i)
    view_z = -eq.homogeneous_row(ops, x, y, z, frame.view[2])
    dr.eval(clip, view_z)
    return clip.numpy().reshape(V, 4), view_z.numpy()


def _screen(ops, x, y, w, width: int, height: int):
    """:func:`adsref.pipeline.raster.equations.screen` (``X``, ``Y``, ``q = 1/w``; the image sizes kernel
    parameters: one kernel for all) and the snapped ``rint(256 X)``, ``rint(256 Y)`` (int64)."""
    X, Y, q = eq.screen(ops, x, y, w, width, height)
    return X, Y, q, eq.snap(ops, X), eq.snap(ops, Y)


def setup(clip: np.ndarray, view_z: np.ndarray, faces: np.ndarray, width: int, height: int, cull_back: bool,
          perspective: bool) -> Triangles:
    """:func:`adsref.pipeline.raster.setup` on drjit: the same :class:`Triangles` (with ``prep``), the same numbers.

    Pass 1 (per face, in chunks): outcodes of the three vertices, the
    snapped area and the culling decision, compacted to the surviving
    unclipped faces and the faces to clip.  The faces to clip go through
    numpy's clipper.  Pass 2 (per surviving triangle): screen coordinates,
    snapping, slivers, edge functions, bounding boxes and the depth plane,
    scattered into the output arrays.
    """
    dr, L = drjit_modules()
    pool = L.Float64(np.ascontiguousarray(clip, dtype=np.float64).ravel())   # (V, 4) clip coordinates
    depth = L.Float64(np.ascontiguousarray(view_z, dtype=np.float64))
    fidx = _faces_u32(dr, L, faces)
    direct, cidx = [], []
    for s in range(0, len(faces), CHUNK):
        d, c = _cull(dr, L, pool, fidx, s, min(len(faces), s + CHUNK), width, height, cull_back)
        direct.append(d)
        cidx.append(c)
    direct = np.concatenate(direct) if len(direct) > 1 else (direct[0] if direct else np.zeros(0, np.int64))
    cidx = np.concatenate(cidx) if len(cidx) > 1 else (cidx[0] if cidx else np.zeros(0, np.int64))
    if len(cidx) or len(direct) == 0:
        vids = L.UInt32(np.ascontiguousarray(faces[direct], dtype=np.uint32).ravel())
    else:
        corner = dr.tile(dr.arange(L.UInt32, 3), len(direct))   # (triangle, vertex) -> its face's vertex id
        vids = dr.gather(L.UInt32, fidx, dr.repeat(L.UInt32(direct.astype(np.uint32)) * 3, 3) + corner)
    parent, piece_bary, piece_w = direct, np.zeros((0, 3, 3)), np.zeros((0, 3))
    if len(cidx):  # the pieces join the vertex pool: three vertices of their own each
        pc = clip_pieces(clip, view_z, faces, cidx, width, height, cull_back)
        pool = L.Float64(np.concatenate([clip.ravel(), pc.clip.ravel()]))
        depth = L.Float64(np.concatenate([view_z, pc.z.ravel()]))
        vids = L.UInt32(np.concatenate([vids.numpy(), len(clip) + np.arange(3 * len(pc), dtype=np.uint32)]))
        parent = np.concatenate([direct, pc.parent])
        piece_bary, piece_w = pc.piece_bary, pc.piece_w
    lineage = {"parent": parent, "n_direct": len(direct), "piece_bary": piece_bary, "piece_w": piece_w}
    return _triangles(dr, L, pool, depth, vids, lineage, width, height, perspective)


def _cull(dr, L, pool, fidx, start: int, stop: int, width: int, height: int, cull_back: bool):
    """Faces ``start..stop``: ``(unclipped faces that survive culling, faces to clip)``, int64 numpy index arrays,
    exactly as :func:`adsref.pipeline.raster.setup_triangles` decides them."""
    ops = DrjitArrays(dr, L)
    f = dr.arange(L.UInt32, start, stop)
    codes, Xf, Yf = [], [], []
    # the snapped area in float64 where it is exact: inside the guard band (|x| <= 16 w) snapped coordinates differ
    # by at most 16 W 256, so each product of the area is below 2^24 W H; else in int64 (emulated on AVX2)
    exact64 = 2 ** 24 * width * height < 2 ** 52
    corners = dr.gather(L.Array3u, fidx, f)              # packet gathers: a face's three vertex ids, a vertex's row
    for i in range(3):
        x, y, z, w = dr.gather(L.Array4f64, pool, corners[i])
        code = eq.outcode(ops, x, y, z, w)
        inside = code == 0                        # screen coordinates only where w > 0 is guaranteed, as numpy
        x, y, w = dr.select(inside, x, 0.0), dr.select(inside, y, 0.0), dr.select(inside, w, 1.0)
        X, Y, _ = eq.screen(ops, x, y, w, width, height)
        xf, yf = ((eq.snapped(ops, X), eq.snapped(ops, Y)) if exact64 else (eq.snap(ops, X), eq.snap(ops, Y)))
        codes.append(code)
        Xf.append(xf)
        Yf.append(yf)
    touched = (codes[0] | codes[1] | codes[2]) != 0
    rejected = (codes[0] & codes[1] & codes[2]) != 0
    area2 = eq.area2(Xf, Yf)
    keep = ~touched & (area2 != 0)
    if cull_back:
        keep &= area2 <= 0                        # back faces (clockwise on screen: area2 > 0) culled
    to_clip = touched & ~rejected
    dr.eval(keep, to_clip)
    out = []
    for mask in (keep, to_clip):
        idx = dr.compress(mask)
        out.append(idx.numpy().astype(np.int64) + start if dr.width(idx) else np.zeros(0, np.int64))
    return out


def _triangles(dr, L, pool, depth, vids, lineage: dict, width: int, height: int, perspective: bool) -> Triangles:
    """Pass 2: the raster triangles whose vertices are pool entries ``vids`` (3R,): screen data and raster prep,
    the arithmetic of :func:`adsref.pipeline.raster.setup_triangles` and
    :func:`adsref.pipeline.raster.prepare_raster`, in one record with ``lineage`` (``parent`` (R,),
    ``n_direct``, ``piece_bary``, ``piece_w``: which face each triangle comes from)."""
    F64, I64 = L.Float64, L.Int64
    R = len(lineage["parent"])
    if R == 0:
        e = np.zeros((0, 3))
        z0, table = np.zeros(0, np.int64), np.zeros((0, 3, 4), np.int64)
        prep = RasterPrep(z0, z0, z0, z0, *(table[:, :, m].T for m in range(4)), dplane=np.zeros((3, 0)),
                          table=table)
        return Triangles(X=e, Y=e, Xf=e.astype(np.int64), Yf=e.astype(np.int64), q=e, z=e, back=np.zeros(0, bool),
                         perspective=perspective, prep=prep, plane_builder=vertex_planes, normal_builder=face_normals,
                         **lineage)
    ops = DrjitArrays(dr, L)
    r = dr.arange(L.UInt32, R)
    X, Y, q, z, Xf, Yf = [], [], [], [], [], []
    corners = dr.gather(L.Array3u, vids, r)              # packet gathers: a triangle's vertex ids, a vertex's row
    for i in range(3):
        v = corners[i]
        x, y, _, w = dr.gather(L.Array4f64, pool, v)
        for lst, value in zip((X, Y, q, Xf, Yf), _screen(ops, x, y, w, width, height)):
            lst.append(value)
        z.append(dr.gather(F64, depth, v))
    # slivers interpolate on the snapped triangle (raster.snapped_where_sliver)
    Xs, Ys = [F64(a) / SUBPIXEL for a in Xf], [F64(a) / SUBPIXEL for a in Yf]
    sliver = eq.sliver(ops, X, Y, Xs, Ys)
    X = [dr.select(sliver, a, b) for a, b in zip(Xs, X)]
    Y = [dr.select(sliver, a, b) for a, b in zip(Ys, Y)]
    back = eq.area2(Xf, Yf) > 0
    out = {name: dr.empty(F64, 3 * R) for name in ("X", "Y", "q", "z", "dplane")}
    out.update({name: dr.empty(I64, 3 * R) for name in ("Xf", "Yf")})
    table = dr.empty(I64, 12 * R)
    dr.eval(table, *out.values())             # allocated first, and every write a permutation: one kernel
    _PERMUTE = dr.ReduceMode.Permute          # (without it drjit runs a kernel per repeated write to a target)
    for name, vals in (("X", X), ("Y", Y), ("q", q), ("z", z), ("Xf", Xf), ("Yf", Yf)):   # a row per triangle:
        dr.scatter(out[name], (L.ArrayXi64 if name in ("Xf", "Yf") else L.ArrayXf64)(vals), r)   # packet stores
    dr.scatter(table, L.ArrayXi64([value for coeffs in eq.edges(ops, Xf, Yf) for value in coeffs]), r)
    lam = eq.barycentric_planes(ops, X, Y)
    for c, value in enumerate(eq.depth_plane(lam, q if perspective else z)):
        dr.scatter(out["dplane"], value, r + c * dr.opaque(L.UInt32, R), mode=_PERMUTE)
    box = eq.bounding_box(ops, Xf, Yf, width, height)
    origin = [F64(L.Float(X[0])), F64(L.Float(Y[0]))]   # raster.plane_origin: the first vertex, rounded to float32
    dr.eval(back, *box, *origin, table, *out.values())
    n = {k: v.numpy() for k, v in out.items()}
    tab = table.numpy().reshape(R, 3, 4)
    prep = RasterPrep(*(b.numpy() for b in box), *(tab[:, :, m].T for m in range(4)), dplane=n["dplane"].reshape(3, R),
                      table=tab)
    return Triangles(X=n["X"].reshape(R, 3), Y=n["Y"].reshape(R, 3), Xf=n["Xf"].reshape(R, 3),
                     Yf=n["Yf"].reshape(R, 3), q=n["q"].reshape(R, 3), z=n["z"].reshape(R, 3), back=back.numpy(),
                     perspective=perspective, prep=prep, plane_builder=vertex_planes, normal_builder=face_normals,
                     origin=tuple(o.numpy() for o in origin), **lineage)


def vertex_planes(tris: Triangles, geo, blocks, perspective: bool, screen_space: bool,
                  dtype=np.float32) -> np.ndarray:
    """:func:`adsref.pipeline.attributes.vertex_planes` on drjit: (R, K + 1, 3) ``dtype`` attribute planes of the
    per-vertex ``blocks`` (``(front, back or None)``; ``(None, None)``: the view depth), the same floats.

    One kernel per block gathers the three vertices' values through the parent face (a clipped piece: the
    parent's three, weighted by :func:`adsref.pipeline.attributes.piece_weights`), weighs them by ``1/w`` and
    forms the planes ``(a, b, c)`` against the plane origin (:func:`adsref.pipeline.raster.plane_origin`).
    """
    dr, L = drjit_modules()
    F64, U32 = L.Float64, L.UInt32
    R = len(tris)
    K = sum(1 if front is None else front.shape[1] for front, _ in blocks)
    if R == 0:
        return np.zeros((0, K + 1, 3), dtype)
    T = L.Float64 if np.dtype(dtype) == np.float64 else L.Float
    out = dr.empty(T, R * (K + 1) * 3)
    dr.eval(out)                                  # allocated first, writes declared permutations: a kernel a block
    r = dr.arange(U32, R)
    X = list(dr.gather(L.Array3f64, F64(np.ascontiguousarray(tris.X).ravel()), r))   # packet gathers: a row each
    Y = list(dr.gather(L.Array3f64, F64(np.ascontiguousarray(tris.Y).ravel()), r))
    w = (list(dr.gather(L.Array3f64, F64(np.ascontiguousarray(tris.q).ravel()), r)) if perspective
         else [F64(1.0)] * 3)
    lam = eq.barycentric_planes(DrjitArrays(dr, L), X, Y)
    X0, Y0 = F64(L.Float(X[0])), F64(L.Float(Y[0]))      # the plane origin, rounded to float32
    weights = eq.plane_weights(lam, X0, Y0)
    gather = _VertexValues(dr, L, tris, geo.faces, screen_space)
    base = r * ((K + 1) * 3)
    col = 0
    for front, bk in blocks:
        width = 1 if front is None else front.shape[1]
        for k in range(width):
            v = gather.depth() if front is None else gather.values(front, bk, k)
            _store_plane(dr, T, out, base + 3 * (col + k), weights, [v[i] * w[i] for i in range(3)])
        col += width
        dr.eval(out)                              # one kernel per block: few registers per kernel
    _store_plane(dr, T, out, base + 3 * K, weights, w)
    dr.eval(out)
    return out.numpy().reshape(R, K + 1, 3)


def face_normals(tris: Triangles, geo, rotation: np.ndarray, two_sided: bool, dtype=np.float64) -> np.ndarray:
    """:func:`adsref.pipeline.attributes.face_normals` on drjit: (R, 3) ``dtype`` normals of the triangles' parent
    faces turned by ``rotation`` (the same sums of products, in float64), negated on back faces where
    ``two_sided``, the same floats."""
    dr, L = drjit_modules()
    F64 = L.Float64
    R = len(tris)
    if R == 0:
        return np.zeros((0, 3), dtype)
    ops = DrjitArrays(dr, L)
    parent = L.UInt32(L.Int64(np.ascontiguousarray(tris.parent, dtype=np.int64)))
    src = F64(np.ascontiguousarray(geo.face_normals, dtype=np.float64).ravel())
    n = list(dr.gather(L.Array3f64, src, parent))
    rows = [eq.linear_row(ops, *n, rotation[k]) for k in range(3)]
    if two_sided and np.any(tris.back):
        flip = dr.select(L.Bool(np.asarray(tris.back, dtype=bool)), -1.0, 1.0)
        rows = [c * flip for c in rows]
    T, Arr = (L.Float64, L.ArrayXf64) if np.dtype(dtype) == np.float64 else (L.Float, L.ArrayXf)
    out = dr.empty(T, 3 * R)
    dr.scatter(out, Arr([T(c) for c in rows]), dr.arange(L.UInt32, R))
    dr.eval(out)
    return out.numpy().reshape(R, 3)


def _store_plane(dr, T, out, at, weights, wv) -> None:
    """Scatter the plane ``(a, b, c)`` of :func:`adsref.pipeline.raster.equations.interpolated_plane` (in vertex
    order, as numpy), as type ``T``, at ``at + c``."""
    for c, value in enumerate(eq.interpolated_plane(weights, wv)):
        dr.scatter(out, T(value), at + c, mode=dr.ReduceMode.Permute)


class _VertexValues:
    """The values at a raster triangle's three vertices of per-vertex attributes, gathered in the kernel:
    :func:`adsref.pipeline.attributes.raster_values` (and the back-face choice of :func:`vertex_planes`)."""

    def __init__(self, dr, L, tris: Triangles, faces: np.ndarray, screen_space: bool):
        self.dr, self.L = dr, L
        R, nd = len(tris), tris.n_direct
        self.r = dr.arange(L.UInt32, R)
        fidx = _faces_u32(dr, L, faces)
        parent = L.UInt32(np.asarray(tris.parent, dtype=np.uint32))
        self.vid = list(dr.gather(L.Array3u, fidx, parent))
        self.back = L.Bool(np.asarray(tris.back, dtype=bool)) if np.any(tris.back) else None
        self.piece = None
        if nd < R:                                 # pieces: their barycentrics in the parent, (P, 3, 3)
            self.piece = self.r >= dr.opaque(L.UInt32, nd)
            self.bary = L.Float64(np.ascontiguousarray(piece_weights(tris, screen_space)).ravel())
            self.p = dr.select(self.piece, self.r - dr.opaque(L.UInt32, nd), 0)
        self.z = L.Float64(np.ascontiguousarray(tris.z).ravel())
        self.uploads: dict = {}

    def depth(self):
        return list(self.dr.gather(self.L.Array3f64, self.z, self.r))

    def values(self, front, bk, k: int):
        """Column ``k`` of a per-vertex attribute (an array or :class:`adsref.pipeline.attributes.Rotated`) at the three
        vertices (float64), back faces taking ``bk``'s."""
        dr, L = self.dr, self.L
        per_vertex = []
        for v in self.vid:
            val = self._column(front, k, v, None)
            if bk is not None and self.back is not None:
                val = dr.select(self.back, self._column(bk, k, v, self.back), val)
            per_vertex.append(val)
        if self.piece is None:
            return per_vertex
        F64 = L.Float64
        b = [[dr.gather(F64, self.bary, self.p * 9 + (3 * i + j), self.piece) for j in range(3)] for i in range(3)]
        return [dr.select(self.piece, v, per_vertex[i]) for i, v in enumerate(eq.interpolated_plane(b, per_vertex))]

    def _column(self, attr, k: int, v, active):
        """Column ``k`` of ``attr`` at vertices ``v`` (lanes ``active``); a :class:`Rotated` is turned here by
        :func:`adsref.pipeline.raster.equations.linear_row`, as :meth:`adsref.pipeline.attributes.Rotated.apply`."""
        dr, F64 = self.dr, self.L.Float64
        active = True if active is None else active
        if isinstance(attr, Rotated):
            src = self._upload(attr.values)
            c = [dr.gather(F64, src, v * 3 + j, active) for j in range(3)]
            return eq.linear_row(DrjitArrays(dr, self.L), *c, attr.matrix[k])
        return dr.gather(F64, self._upload(attr), v * attr.shape[1] + k, active)

    def _upload(self, values: np.ndarray):
        """A per-vertex array as a flat float64 drjit array, uploaded once per plane build."""
        key = id(values)
        if key not in self.uploads:
            self.uploads[key] = (values, self.L.Float64(np.ascontiguousarray(values, dtype=np.float64).ravel()))
        return self.uploads[key][1]

