"""The drjit sample kernels' shared machinery: uploads, the band-batched ``images``/``shade``/``finish``
interface (:mod:`adsref.backends.numpy_shading`), and the attribute planes at the samples.

A subclass records what one shading mode computes at the covered samples of a launch (:meth:`SampleKernel.layers`:
ambient, diffuse and specular as (r, g, b) drjit arrays); this class compresses the visibility buffer to its
covered samples, finds their rows and columns, evaluates the planes there, and scatters the layers into the
images (pixel-interleaved (r, g, b), as numpy's).
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np

from adsref.backends.arrays import DrjitArrays
from adsref.backends.drjit_raster import device_ints, floor_divide
from adsref.backends.drjit_resolve import LAUNCH_SAMPLES, KernelResolve
from adsref.backends.runtime import filled
from adsref.pipeline.attributes import AttributePlanes
from adsref.pipeline.cameras import image_plane
from adsref.shaders import surface


class SampleKernel(ABC):
    """Base of the drjit shading kernels: ``planes`` uploaded once, then :meth:`shade` per band."""

    name = "drjit-llvm"
    needs_spans = False     # reads the visibility buffer itself
    threaded = False        # recorded on the calling thread; the kernel runs on drjit's pool of every core
    device_visibility = True   # takes the span kernel's own buffers (drjit_raster.SpanKernel.visibility)

    def __init__(self, dr, planes: AttributePlanes | None, materials, frame):
        import drjit.llvm as L

        self.dr, self.L, self.ops = dr, L, DrjitArrays(dr, L)
        self.slots, self.perspective, self.materials = {}, False, materials
        if planes is not None:
            self.k1 = planes.table.shape[1]
            R = len(planes.table)   # per raster triangle its planes [k][a, b, c], then the plane origin X0, Y0
            self.row_width, self.planes = _pack_rows([planes.table.reshape(R, 3 * self.k1), planes.X0, planes.Y0])
            self.slots, self.perspective = planes.slots, planes.perspective
        self.n_obj = len(materials.shininess)
        if self.n_obj > 1:   # per object one row: its colours' (r, g, b) in the order of materials.tables, shininess
            self.tri_object = L.UInt32(materials.tri_object.astype(np.uint32))
            self.obj_columns = {nm: 3 * i for i, nm in enumerate(materials.tables)}
            self.obj_columns["shininess"] = 3 * len(materials.tables)
            self.obj_width, self.obj = _pack_rows([*materials.tables.values(), materials.shininess])
        self.frame = frame
        self._bad = dr.zeros(L.UInt32, 1)
        self._pending: list = []    # bands recorded into one launch: (vis, first, width, images, offset)
        self._maps: FilmMaps | None = None

    @abstractmethod
    def layers(self, s) -> tuple:
        """``(ambient, diffuse, specular)``, each three drjit arrays, at the launch's samples ``s``."""

    def opaque(self, v, t=None):
        """An opaque scalar: a kernel parameter, so another value reuses the compiled kernel."""
        return self.dr.opaque(t or self.L.Float, float(v))

    def opaque_vec(self, v, t=None):
        return [self.opaque(x, t) for x in v]

    def _row_col(self, idx, width: int, bound: int | None = None):
        """``(idx // width, idx % width)`` by :func:`adsref.backends.drjit_raster.floor_divide` (no vector integer
        division in LLVM); ``bound``: every ``idx`` is below it (float32's quotient where it is at most 2^24)."""
        w = self.dr.opaque(self.L.Int32, width)
        i = self.L.Int32(idx)
        row = floor_divide(self.dr, i, w, bound)
        return row, i - row * w

    # -- images ------------------------------------------------------------------------------------
    def resolver(self, rs, layers: bool, tri_object: np.ndarray):
        """The film's resolve of supersampled bands on drjit (:class:`adsref.backends.drjit_resolve.KernelResolve`),
        for ``ssaa > 1``: the samples stay in drjit's memory."""
        return KernelResolve(self, rs, layers, tri_object)

    def images(self, count: int, layers: bool) -> list:
        """Zeroed pixel-interleaved (r, g, b) images of ``count`` samples for :meth:`shade`: rgb, then ambient,
        diffuse and specular with ``layers``."""
        return [filled(self.dr, self.L.Float, 0.0, 3 * count) for _ in range(4 if layers else 1)]

    def film_maps(self, count: int, obj_of: np.ndarray | None, dtype) -> "FilmMaps":
        """At ``ssaa = 1``: the film's coverage, object-id and mask maps of ``count`` pixels, made on drjit from the
        visibility buffers that :meth:`shade` reads (``obj_of``: each raster triangle's object, then -1 for the
        background; None: one object, whose id is then ``min(vis, 0)``; ``dtype`` the ids', int16 or int32)."""
        self._maps = FilmMaps(self.dr, self.L, count, obj_of, np.dtype(dtype))
        return self._maps

    def shade(self, vis, spans, first: int, width: int, images: list, offset: int = 0) -> None:
        """Shade the samples ``first + i`` of the visibility buffer ``vis`` (n,) int32, numpy or the span kernel's
        drjit Int32 (rows of ``width`` samples; -1 is background, left untouched) into ``images`` at sample
        ``first + i - offset``.

        Consecutive bands into the same images are gathered into one launch of up to :data:`LAUNCH_SAMPLES`;
        what is left is recorded at :meth:`finish`.  ``spans`` is unused (the kernel reads ``vis``).
        """
        pend = self._pending
        if pend and (pend[-1][3] is not images or pend[-1][1] + len(pend[-1][0]) != first):
            self.flush()
        pend.append((vis, first, width, images, offset))
        if sum(len(p[0]) for p in pend) >= LAUNCH_SAMPLES:
            self.flush()

    def flush(self) -> None:
        """Record the bands gathered for one launch (:meth:`shade`)."""
        pend, self._pending = self._pending, []
        if pend:
            vis = pend[0][0] if len(pend) == 1 else self.dr.concat([device_ints(self.dr, self.L, p[0]) for p in pend])
            _, first, width, images, offset = pend[0]
            self._record(vis, first, width, images, offset)

    def finish(self, images: list) -> tuple[list[np.ndarray], int]:
        """Run what :meth:`shade` recorded: ``images`` as numpy (count, 3) float32 views of drjit's memory
        (no copy) and the number of samples whose colour is not finite so far."""
        self.flush()
        maps = self._maps.record() if self._maps is not None else ()
        self.dr.eval(images, self._bad, *maps)
        return [buf.numpy().reshape(-1, 3) for buf in images], int(self._bad.numpy()[0])

    def _plane(self, s, k: int):
        """Plane ``k`` ``a (x - X0) + b (y - Y0) + c`` at the samples."""
        g = s.table_row[3 * k:3 * k + 3]
        return g[0] * s.dx + g[1] * s.dy + g[2]

    def _gather_row(self, table, width: int, index) -> list:
        """The float32 values of rows ``index`` of a table packed by :func:`_pack_rows` (``width`` floats a row, a
        power of two): one packet gather (drjit's ``PacketOps``: aligned vector loads and a transpose, no gather
        instruction), the values the table's exactly.  drjit drops the values no expression reads."""
        dr, L = self.dr, self.L
        row = dr.gather(L.ArrayXf, table, index, shape=(width, dr.width(index)))
        return [row[j] for j in range(width)]

    def _attribute(self, s, name: str) -> list:
        """Attribute ``name``: its planes, divided by the denominator with perspective."""
        vals = self._attribute_raw(s, name)
        return [v / s.den for v in vals] if self.perspective else vals

    def _attribute_raw(self, s, name: str) -> list:
        sl = self.slots[name]
        return [self._plane(s, k) for k in range(sl.start, sl.stop)]

    def _record(self, vis, first: int, width: int, images: list, offset: int) -> None:
        """Record the shading of the covered samples of ``vis`` (``dr.compress``) and their scatter."""
        dr, L = self.dr, self.L
        tri_all = device_ints(dr, L, vis)
        covered = self._maps.write(tri_all, first) if self._maps is not None else None
        sel = dr.compress(tri_all >= 0 if covered is None else covered)     # the covered samples
        if dr.width(sel) == 0:
            return
        t = L.UInt32(dr.gather(L.Int32, tri_all, sel))
        idx = sel + dr.opaque(L.UInt32, first)
        row, col = self._row_col(idx, width, first + dr.width(tri_all))
        values = self.values(self.samples(t, row, col))
        target = idx - dr.opaque(L.UInt32, offset)
        for buf, img in zip(images, values):   # one (r, g, b) scatter per image: pixel-interleaved, as ``out``
            dr.scatter(buf, L.Array3f(*img), target)
        self.count_nonfinite(values[0])

    def samples(self, t, row, col) -> "_Samples":
        """The samples at ``row``, ``col`` (Int32, image samples) of raster triangles ``t`` (UInt32): their centres
        and the plane offsets and perspective denominator the attribute stage reads."""
        dr, L = self.dr, self.L
        s = _Samples(t, row, col, L.Float(col) + 0.5, L.Float(row) + 0.5)
        if self.slots:   # the triangle's planes and plane origin: one row of the table
            s.table_row = self._gather_row(self.planes, self.row_width, t)
            s.dx = s.x - s.table_row[3 * self.k1]
            s.dy = s.y - s.table_row[3 * self.k1 + 1]
        s.den = self._plane(s, self.k1 - 1) if self.slots else None
        return s

    def values(self, s) -> list:
        """``[rgb, ambient, diffuse, specular]`` at the samples ``s``, each (r, g, b) float32, ``rgb`` their sum."""
        L = self.L
        amb, dif, spec = (tuple(L.Float(c) for c in part) for part in self.layers(s))
        return [tuple(a + d + e for a, d, e in zip(amb, dif, spec)), amb, dif, spec]

    def count_nonfinite(self, rgb, active=True) -> None:
        """Count the samples (where ``active``) whose colour ``rgb`` is not finite, for :meth:`finish`."""
        dr = self.dr
        finite = dr.isfinite(rgb[0]) & dr.isfinite(rgb[1]) & dr.isfinite(rgb[2])
        dr.scatter_reduce(dr.ReduceOp.Add, self._bad, 1, 0, active & ~finite)

    @property
    def shades_anywhere(self) -> bool:
        """Whether :meth:`values` can be recorded inside another kernel (:class:`KernelResolve`'s filter): no
        step of it goes back to the host."""
        return True

    # -- the attribute stage, as adsref.pipeline.attributes and adsref.shaders.phong do it in numpy ------------
    def material(self, s, name: str) -> list:
        """``ka``, ``kd`` or ``ks`` at the samples: interpolated where it varies, else the object's."""
        if name in self.slots:
            return [self.dr.maximum(c, 0.0) for c in self._attribute(s, name)]
        if self.n_obj == 1:
            return self.opaque_vec(self.materials.tables[name][0])
        at = self.obj_columns[name]
        return self._object(s)[at:at + 3]

    def shininess(self, s):
        """The object's shininess at the samples."""
        if self.n_obj == 1:
            return self.opaque(self.materials.shininess[0])
        return self._object(s)[self.obj_columns["shininess"]]

    def _object(self, s) -> list:
        """Each sample's object's row of material values (:attr:`obj_columns`), gathered once per launch."""
        if s.obj is None:
            s.obj = self._gather_row(self.obj, self.obj_width, self.dr.gather(self.L.UInt32, self.tri_object, s.t))
        return s.obj


def _pack_rows(columns: list[np.ndarray]):
    """``(width, table)``: ``columns`` ((R,) or (R, m) arrays) side by side as one row of float32 per item, zero-padded
    to a power of two (one item's values share cache lines and are read by one packet gather,
    :meth:`SampleKernel._gather_row`).  Packed by drjit on every core, from the columns as they are (the setup's
    planes are drjit's memory already): one packet store per row."""
    import drjit as dr
    import drjit.llvm as L

    cols = [np.asarray(c) for c in columns]
    cols = [c.reshape(len(c), int(np.prod(c.shape[1:]))) for c in cols]   # (R,) as (R, 1)
    R, used = len(cols[0]), sum(c.shape[1] for c in cols)
    width = 1 << max(1, (used - 1).bit_length())
    if R == 0:
        return width, L.Float()
    r = dr.arange(L.UInt32, R)
    values = []
    for c in cols:   # float64 columns (plane origins, colours) are rounded to float32 here, as numpy's astype
        src = (L.Float64 if c.dtype == np.float64 else L.Float)(np.ascontiguousarray(c).ravel())
        m = c.shape[1]
        values += [L.Float(src if m == 1 else dr.gather(type(src), src, r * m + j)) for j in range(m)]
    values += [dr.zeros(L.Float, R)] * (width - used)
    table = dr.empty(L.Float, R * width)
    dr.scatter(table, L.ArrayXf(values), r)
    return width, table


def precise_offsets(kernel, t, row, col, X0, Y0):
    """The float64 sample centres' offsets ``(x - X0, y - Y0)`` from the planes' origins ``X0``, ``Y0`` (float64
    drjit arrays, per raster triangle) of triangles ``t`` at ``row``, ``col`` (as
    :class:`adsref.pipeline.precision.Float64Samples`); ``kernel``: a sample kernel, or what has its ``dr``,
    ``L``, ``ops`` and ``frame``."""
    dr, D = kernel.dr, kernel.L.Float64
    return D(col) + 0.5 - dr.gather(D, X0, t), D(row) + 0.5 - dr.gather(D, Y0, t)


def precise_positions(kernel, t, row, col, depth, X0, Y0):
    """Float64 camera-frame positions of the samples at ``row``, ``col`` of triangles ``t`` from their float64 depth
    planes ``depth`` ((R, 3 [a, b, c]) flat) of origins ``X0``, ``Y0``: :func:`adsref.shaders.surface.positions`
    as :meth:`adsref.pipeline.precision.Float64Samples.positions` computes them, recorded on ``kernel``'s ops."""
    dr, D = kernel.dr, kernel.L.Float64
    plane = [dr.gather(D, depth, t * 3 + j) for j in range(3)]
    value = surface.plane_value(plane, *precise_offsets(kernel, t, row, col, X0, Y0))
    sx, sy = image_plane(kernel.frame, D(col) + 0.5, D(row) + 0.5, ops=kernel.ops)
    return surface.positions(kernel.ops, sx, sy, value, kernel.frame.perspective)


class FilmMaps:
    """The film's per-pixel maps at ``ssaa = 1`` made on drjit (:class:`adsref.backends.base.FilmMaps`): each launch's
    visibility buffer is copied into the image's (:meth:`write`; a launch of the whole image is taken as it is),
    and at the end one kernel on every core gives
    the coverage (1 or 0, float32), the object ids (``obj_of`` at the triangle, -1 background) and the mask,
    :class:`adsref.pipeline.film.Film`'s numpy resolve at ``ssaa = 1``, the same values.  int16 ids are formed
    two to a 32-bit lane (drjit has no 16-bit integers): the bytes of the film's int16 array."""

    def __init__(self, dr, L, count: int, obj_of: np.ndarray | None, dtype: np.dtype):
        self.dr, self.L, self.count, self.dtype = dr, L, count, dtype
        self.obj_of = None if obj_of is None else L.Int32(obj_of.astype(np.int32))
        self.vis = None             # the image's visibility buffer (Int32), made by the first write
        self.mask = self.coverage = None   # its covered pixels and coverage, where one launch wrote the whole image
        self._out: tuple = ()

    def write(self, tri, first: int):
        """A launch's visibility buffer ``tri`` (Int32) at pixels ``first ..``.  A launch of the whole image
        returns the film's mask (``tri >= 0``) and makes its coverage in the same pass (the launch compresses
        the mask; :meth:`record` takes both), else None."""
        dr, L = self.dr, self.L
        if self.vis is None and first == 0 and dr.width(tri) == self.count:   # the whole image at once
            self.vis = tri
            self.mask = tri >= 0
            self.coverage = dr.select(self.mask, L.Float(1.0), L.Float(0.0))
            dr.eval(self.mask, self.coverage)          # one pass over the buffer
            return self.mask
        if self.vis is None:
            self.vis = dr.empty(L.Int32, self.count)
            dr.eval(self.vis)
        dr.scatter(self.vis, tri, dr.arange(L.UInt32, dr.width(tri)) + dr.opaque(L.UInt32, first),
                   mode=dr.ReduceMode.Permute)

    def _object(self, vis):
        dr, L = self.dr, self.L
        if self.obj_of is None:
            return dr.minimum(vis, 0)
        last = dr.opaque(L.Int32, len(self.obj_of) - 1)
        return dr.gather(L.Int32, self.obj_of, L.UInt32(dr.select(vis < 0, last, vis)))

    def record(self) -> tuple:
        """The maps' expressions, for the caller's ``dr.eval`` (with the images): coverage and mask per pixel, int16
        ids two pixels a 32-bit lane (their visibility read by one packet gather where the count is even)."""
        dr, L = self.dr, self.L
        n = self.count
        if self.vis is None:        # no band was shaded: nothing is covered
            self.vis = dr.full(L.Int32, -1, n)
        if self.mask is None:
            covered = self.vis >= 0
            coverage = dr.select(covered, L.Float(1.0), L.Float(0.0))
        else:
            covered, coverage = self.mask, self.coverage
        if self.dtype == np.int16:   # pixels 2i and 2i + 1: low and high half
            i = dr.arange(L.UInt32, (n + 1) // 2)
            if n % 2 == 0:
                pair = dr.gather(L.Array2i, self.vis, i)
            else:                    # the last lane has one pixel
                pair = [dr.gather(L.Int32, self.vis, 2 * i), dr.gather(L.Int32, self.vis, 2 * i + 1,
                                                                       2 * i + 1 < dr.opaque(L.UInt32, n))]
            lo, hi = (self._object(v) for v in pair)
            ids = (L.UInt32(lo) & 0xFFFF) | (L.UInt32(hi) << 16)
        else:
            ids = self._object(self.vis)
        self._out = (coverage, ids, covered)
        return self._out

    def collect(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(coverage, object_id, mask)`` as flat numpy arrays (views of drjit's memory), after the images' eval."""
        coverage, ids, mask = self._out
        ids = ids.numpy().view(np.int16)[:self.count] if self.dtype == np.int16 else ids.numpy()
        return coverage.numpy(), ids, mask.numpy()


class _Samples:
    """The covered samples of one launch: raster triangle, row, column, pixel centre; filled in as recorded."""

    def __init__(self, t, row, col, x, y):
        self.t, self.row, self.col, self.x, self.y = t, row, col, x, y
        self.dx = self.dy = self.den = self.sx = self.sy = self.obj = None
        self.table_row: list = []   # the triangle's row of the plane table (SampleKernel._gather_row)


