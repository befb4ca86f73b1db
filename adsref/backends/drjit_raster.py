"""Rasterization's span solver as a drjit kernel (LLVM JIT, on every core), next to the numpy one.

:func:`adsref.pipeline.raster._spans` solves, per (triangle, row) pair, the
exact column interval where all three integer edge functions pass the
top-left test; it is some forty numpy operations over the pairs, about half of
the numpy rasterizer's time.  :class:`SpanKernel` records the same integer
arithmetic as one drjit kernel; its spans are the numpy solver's, exactly, and
:meth:`SpanKernel.visibility` makes the numpy span buffer's visibility buffer
from them on drjit (tests/test_raster.py and tests/test_setup.py check the
spans and the buffers are identical).

The one difference is the division: LLVM has no vector integer division, so
``floor(R / d)`` is taken from the float64 quotient and corrected by one step
with the exact int64 remainder.  Float64 holds ``R`` exactly below 2^53; the
kernel is used only where every ``|R|`` of the image stays below 2^52
(:meth:`SpanKernel.fits`), i.e. for any image up to a few hundred thousand
pixels on a side.
"""

from __future__ import annotations

import numpy as np

from adsref.backends.runtime import KERNELS, filled

from adsref.pipeline.raster import HALF, SUBPIXEL, RasterPrep

RUN_LENGTH = 4   # mean span length above which a band's spans are written as runs, not depth-tested per pixel
PACKED_TRIANGLES = (1 << 15) - 1   # up to this many raster triangles, the runs' sums are 32-bit (SpanKernel._runs)


def floor_divide(dr, num, den, bound: int | None = None):
    """Exact ``floor(num / den)`` of drjit integer arrays (``den != 0``): LLVM has no vector integer division, so
    a floating-point quotient, off by at most one, then one correction by the remainder.  The quotient is float64's
    where ``|num| < 2^52``; given a ``bound`` with ``|num| < bound <= 2^24`` it is float32's ``num * (1 / den)``
    (half the vector width of float64's, and no division per lane): ``num`` and ``den`` are then exact in float32
    and the two roundings move the quotient by less than ``|num / den| 2^-23 < 2/3`` where ``den`` is not a power
    of two (``|den| >= 3``), by nothing where it is."""
    import drjit.llvm as L

    if bound is not None and bound <= 1 << 24:
        q = type(num)(dr.floor(L.Float(num) * (1.0 / L.Float(den))))
    else:
        q = type(num)(dr.floor(L.Float64(num) / L.Float64(den)))
    r = num - q * den                         # floor: 0 <= r < den (den > 0), den < r <= 0 (den < 0)
    pos = den > 0
    low = dr.select(pos, r < 0, r > 0)
    high = dr.select(pos, r >= den, r <= den)
    return dr.select(low, q - 1, dr.select(high, q + 1, q))


def expand(dr, L, counts):
    """``(owner, start)`` for items with ``counts`` (UInt32) sub-items: each sub-item's item (in order, item ``i``
    ``counts[i]`` times) and each item's first sub-item (the exclusive prefix sum).

    ``dr.repeat(arange, counts)`` does the same by a binary search per
    sub-item; here a 1 is written at each non-empty item's start, and the
    running sum of those marks numbers the sub-items by their item: linear
    work, four passes.
    """
    start = dr.prefix_sum(counts)
    n = dr.width(counts)
    total = int(start[n - 1]) + int(counts[n - 1]) if n else 0
    if total == 0:
        return L.UInt32(), start
    filled = dr.compress(counts > 0)                      # the items that have sub-items, in order
    marks = dr.zeros(L.UInt32, total)
    dr.scatter(marks, 1, dr.gather(L.UInt32, start, filled), mode=dr.ReduceMode.Permute)
    rank = dr.cumsum(marks) - 1                           # inclusive
    return dr.gather(L.UInt32, filled, rank), start


class SpanKernel:
    """The triangles' edge functions uploaded once; :meth:`spans` per band, or with :meth:`visibility` the band's
    whole visibility buffer (spans, fragments and z-test in drjit)."""

    def __init__(self, prep: RasterPrep, dr):
        import drjit.llvm as L

        self.dr, self.L = dr, L
        self.R = len(prep.j0)
        # bounding boxes as Int32 (image rows and columns): their conversions to float64 are native instructions,
        # where int64's are emulated on AVX2
        self.i = (L.Int32(L.Int64(prep.i0)), L.Int32(L.Int64(prep.i1)))
        self.j = (L.Int32(L.Int64(prep.j0)), L.Int32(L.Int64(prep.j1)))
        # per triangle the three edges' (A, B, C, T) side by side, read by one packet gather; the integers in
        # float64, which holds them exactly below 2^52 (fits), for the span solver's arithmetic (converted by drjit
        # on every core: the int64 table, often drjit's own memory already, is not copied on the host)
        self.edges_f64 = L.Float64(L.Int64(prep.edge_table().ravel()))
        self.dplane = L.Float64(np.ascontiguousarray(prep.dplane).ravel())   # (3 [a, b, c], R)

    @staticmethod
    def fits(prep: RasterPrep, height: int, width: int | None = None) -> bool:
        """Whether every ``R = -(B py + C - T) - 128 A`` of the image is below 2^52 (exact in float64).

        Given the ``width``, first from the guard band alone: clipping keeps
        every vertex within ``|X - W/2| <= 8 W`` (``|x| <= 16 w``), so
        ``|A| <= 17 H 256``, ``|B| <= 17 W 256``, ``|C| <= 2 (8.5 W 256)(8.5 H 256)``
        (doubled for rounding); only if that bound is too large are the coefficients read.
        """
        if len(prep.j0) == 0:
            return True
        if width is not None:
            gx, gy = 2 * 8.5 * width * SUBPIXEL, 2 * 8.5 * height * SUBPIXEL   # twice the guard band's extent
            if 2 * gx * (height * SUBPIXEL + HALF) + 2 * gx * gy + 1 + HALF * 2 * gy < 2.0 ** 52:
                return True
        big = lambda x: float(np.max(np.abs(x)))  # noqa: E731
        bound = big(prep.B) * (height * SUBPIXEL + HALF) + big(prep.C) + 1 + HALF * big(prep.A)
        return bound < 2.0 ** 52

    def spans(self, tri: np.ndarray, counts: np.ndarray, first_row: np.ndarray, r0: int, width: int):
        """:func:`adsref.pipeline.raster._spans`: the non-empty spans ``(triangle, first pixel, length)`` of triangles
        ``tri`` over ``counts`` rows from ``first_row``, pixels indexed ``(row - r0) * width + column``."""
        dr, L = self.dr, self.L
        I64, I32 = L.Int64, L.Int32
        none = np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0, np.int64)
        if int(np.sum(counts)) == 0:              # no (triangle, row) pair: drjit cannot mix empty and scalar arrays
            return none
        pairs = self._pairs(L.UInt32(tri.astype(np.uint32)), L.UInt32(counts.astype(np.uint32)),
                            I32(first_row.astype(np.int32)))
        if pairs is None:
            return none
        t, row, lo, length = pairs
        dr.eval(t, row, lo, length)               # one kernel computes them; the compaction below reads them
        keep = dr.compress(length > 0)
        if dr.width(keep) == 0:                   # every row's span empty (e.g. slivers between sample centres)
            return none
        out_t = dr.gather(L.UInt32, t, keep)
        out_b = (I64(dr.gather(I32, row, keep)) - r0) * width + I64(dr.gather(I32, lo, keep))
        out_n = I64(dr.gather(L.UInt32, length, keep))
        dr.eval(out_t, out_b, out_n)
        return out_t.numpy().astype(np.int64), out_b.numpy(), out_n.numpy()

    def _pairs(self, tri, rows, first_row):
        """Per (triangle, row) pair of triangles ``tri`` (UInt32) over ``rows`` (UInt32) rows from ``first_row``
        (Int32, per triangle): ``(triangle, row, first column, length)`` (UInt32, Int32, Int32, UInt32), the exact
        span (lazy drjit arrays); None where there is no pair.
        Without a pair it returns None before any operation: drjit refuses to combine a width-0 array with a
        literal (``incompatible sizes (0, 1)``), so every kernel here returns before its first operation on
        an empty input.

        The integers are carried in float64, which holds every one of them exactly: each product and partial
        sum of ``R = -(b py + c - T) - 128 a`` is below 2^52 (:meth:`fits`), the column bounds are image
        columns, and ``floor(R / den)`` is the float64 quotient corrected by the exact remainder
        (:func:`floor_divide`'s rule).  On AVX2 this saves the emulated 64-bit integer products and the
        int64/float64 conversions of every edge; the spans are the integer solver's, bit for bit."""
        dr, L = self.dr, self.L
        I32, F64 = L.Int32, L.Float64
        local, start = expand(dr, L, rows)                  # pair -> its triangle, the triangle's first pair
        if dr.width(local) == 0:
            return None
        t = dr.gather(L.UInt32, tri, local)
        row = dr.gather(I32, first_row, local) + I32(
            dr.arange(L.UInt32, dr.width(local)) - dr.gather(L.UInt32, start, local))
        py = F64(row) * SUBPIXEL + HALF
        lo = F64(dr.gather(I32, self.j[0], t))
        hi = F64(dr.gather(I32, self.j[1], t))
        empty = L.Bool(False)
        edges = dr.gather(L.ArrayXf64, self.edges_f64, t, shape=(12, dr.width(t)))   # packets of 8 and 4
        for e in range(3):
            a, b, c, bias = (edges[4 * e + m] for m in range(4))
            K = b * py + c - bias
            R = -K - HALF * a                     # need a * 256 j >= R
            pos, neg = a > 0, a < 0
            den = dr.select(pos | neg, a * SUBPIXEL, 1.0)
            # a > 0: j >= ceil(R / den) = -floor(-R / den);  a < 0: j <= floor(R / den)
            num = dr.select(pos, -R, R)
            q = dr.floor(num / den)
            r = num - q * den                     # floor: 0 <= r < den (den > 0), den < r <= 0 (den < 0)
            low = dr.select(den > 0, r < 0, r > 0)
            high = dr.select(den > 0, r >= den, r <= den)
            q = dr.select(low, q - 1.0, dr.select(high, q + 1.0, q))
            lo = dr.select(pos, dr.maximum(lo, -q), lo)
            hi = dr.select(neg, dr.minimum(hi, q), hi)
            empty |= ~(pos | neg) & (K < 0)
        length = dr.select(empty, 0, L.UInt32(I32(dr.maximum(hi - lo + 1.0, 0.0))))   # <= the image's width
        # lo >= 0; it is a column wherever the span is not empty, and may be anything above where it is: clamped so
        # that its conversion never leaves the int32 range
        return t, row, I32(dr.minimum(lo, 2147483647.0)), length

    def visibility(self, r0: int, r1: int, width: int, perspective: bool, on_device: bool = False):
        """The visibility buffer of image rows ``r0..r1`` (flat int32, triangle or -1): the numpy span buffer's
        (:func:`adsref.pipeline.raster.rasterize_spans`), the same integers.  As numpy, or with ``on_device``
        as the drjit Int32 itself (evaluated, and its kernels finished: drjit orders launches per thread, and
        the band is shaded on another), for the kernels that shade and filter the band: no copy to the host and
        back (4 MB at 1024^2).

        Every triangle's rows in the band give its spans (:meth:`_pairs`).
        Where the spans are short (a mean of at most :data:`RUN_LENGTH`
        pixels), every fragment is depth-tested (:meth:`_zbuffer`).  Where
        they are longer, the spans are written as runs (:meth:`_runs`) and
        only the pixels that several spans cover are depth-tested.  Either
        way a pixel covered once gets its one triangle, as in the span
        buffer, and overlaps are decided by the span buffer's keys, so the
        buffers are the same.  Band workers call it; its kernels hold :data:`adsref.backends.runtime.KERNELS`.
        """
        with KERNELS:
            vis = self._visibility(r0, r1, width, perspective)
            if vis is None:
                return self.dr.full(self.L.Int32, -1, (r1 - r0) * width) if on_device else \
                    np.full((r1 - r0) * width, -1, np.int32)
            self.dr.eval(vis)
            if on_device:
                self.dr.sync_thread()
                return vis
            return vis.numpy()

    def _visibility(self, r0: int, r1: int, width: int, perspective: bool):
        """The band's buffer (Int32, unevaluated), or None where nothing covers it."""
        dr, L = self.dr, self.L
        I32 = L.Int32
        n_pix = (r1 - r0) * width
        if self.R == 0:                           # nothing on screen (drjit cannot mix empty and scalar arrays)
            return None
        first = dr.maximum(self.i[0], dr.opaque(I32, r0))
        rows = dr.select(self.j[1] >= self.j[0],
                         dr.maximum(dr.minimum(self.i[1], dr.opaque(I32, r1 - 1)) - first + 1, 0), 0)
        pairs = self._pairs(dr.arange(L.UInt32, self.R), L.UInt32(rows), first)
        if pairs is None:                         # no triangle reaches the band (e.g. sky above a floor)
            return None
        t, row, lo, n = pairs
        dr.eval(t, row, lo, n)
        spans, fragments = dr.count(n > 0)[0], dr.sum(L.UInt64(n))[0]
        if spans == 0:                            # pairs, but every span empty (slivers between sample centres)
            return None
        if fragments > RUN_LENGTH * spans:        # long spans: runs, and a z-test only where spans overlap
            vis = self._runs(t, row, lo, n, r0, width, n_pix, perspective)
        else:
            zbuf = filled(dr, L.UInt64, np.iinfo(np.int64).max, n_pix)
            self._zbuffer(zbuf, t, row, lo, n, r0, width, perspective)
            vis = self._winners(zbuf)
        return vis

    def _winners(self, zbuf):
        """The triangle in each z-buffer key's low word, -1 where no fragment came."""
        dr, L = self.dr, self.L
        return dr.select(zbuf == np.iinfo(np.int64).max, -1, L.Int32(zbuf & 0xFFFFFFFF))

    def _zbuffer(self, zbuf, t, row, lo, n, r0: int, width: int, perspective: bool) -> None:
        """Depth-test every fragment of the spans ``(t, row, lo, n)`` into ``zbuf`` (UInt64 keys of the band's
        pixels): the key ``depth bits << 32 | triangle`` of :func:`adsref.pipeline.raster._zbuffer_clusters`,
        the depth formed as there (at the span's first sample, stepped by the plane's ``a``); the nearest key
        wins by an atomic minimum."""
        dr, L = self.dr, self.L
        I32, F64, U64 = L.Int32, L.Float64, L.UInt64
        span, first = expand(dr, L, n)                                # fragment -> its span, the span's first
        if dr.width(span) == 0:
            return
        offs = dr.arange(L.UInt32, dr.width(span)) - dr.gather(L.UInt32, first, span)
        tf, rf, lf = dr.gather(L.UInt32, t, span), dr.gather(I32, row, span), dr.gather(I32, lo, span)
        a, b, c = (dr.gather(F64, self.dplane, tf + dr.opaque(L.UInt32, k * self.R)) for k in range(3))
        start = a * (F64(lf) + 0.5) + b * (F64(rf) + 0.5) + c
        key = U64(_depth_bits(dr, L, start + a * F64(offs), perspective)) << 32 | U64(tf)
        pixel = L.UInt32((rf - dr.opaque(I32, r0)) * dr.opaque(I32, width) + lf) + offs   # < 2^31: a band
        dr.scatter_reduce(dr.ReduceOp.Min, zbuf, key, pixel, mode=dr.ReduceMode.Local)

    def _runs(self, t, row, lo, n, r0: int, width: int, n_pix: int, perspective: bool):
        """The band's visibility from long spans: each span written as a run, the pixels several spans cover
        depth-tested.

        Each span adds ``m = 2^s + (t + 1)`` at its first pixel and
        subtracts it one past its last (a difference array, modulo 2^(2s));
        the running sum at a pixel is then the sum of the ``m`` of the spans
        that cover it: high half 0 where none does, exactly 1 where one does
        (the low half is then its ``t + 1``), 2 or more where several do
        (their ``t + 1`` may carry into it, but only upwards).  With at most
        :data:`PACKED_TRIANGLES` raster triangles the halves are 16 bits
        (32-bit sums: half the memory traffic): ``k`` spans over a pixel
        (``k <= R``, one per triangle) then hold ``k`` plus a carry below ``k``
        in the high half, below 2^16.  Otherwise they are 32 bits.  Those
        pixels take the z-test of :meth:`_zbuffer` over the spans that reach
        any of them.  Two scatters of the spans and one scan of the pixels
        replace the span buffer's sort.  A span that ends at the band's last
        pixel subtracts nothing (no pixel follows), so every buffer holds
        exactly ``n_pix`` values: one more would double drjit's allocation
        (it rounds sizes up to powers of two) and, on a first render, touch
        one more fresh page of each buffer.
        """
        dr, L = self.dr, self.L
        I32, U32, U64 = L.Int32, L.UInt32, L.UInt64
        live = n > 0                              # the pairs' spans, empty ones masked (no compaction pass)
        begin = U32((row - dr.opaque(I32, r0)) * dr.opaque(I32, width) + lo)
        end = begin + n
        S, T = (16, U32) if self.R <= PACKED_TRIANGLES else (32, U64)
        mark = (T(1) << S) | T(t + 1)
        edges = filled(dr, T, 0, n_pix)
        direct = dr.ReduceMode.Direct             # an atomic add a lane: not drjit's per-thread copies
        dr.scatter_reduce(dr.ReduceOp.Add, edges, mark, begin, live, mode=direct)   # (runtime.filled)
        dr.scatter_reduce(dr.ReduceOp.Add, edges, T(0) - mark, end, live & (end < dr.opaque(U32, n_pix)),
                          mode=direct)
        cover = dr.cumsum(edges)                  # inclusive
        del edges                                 # its memory back to drjit's cache, for the next buffer
        count = U32(cover >> S)                   # covering spans (at least, where several)
        vis = dr.select(count == 0, -1, L.Int32(U32(cover & ((1 << S) - 1))) - 1)
        crowded = count > 1
        several = dr.zeros(U32, 1)                # pixels that several spans cover, counted in the same pass
        dr.scatter_reduce(dr.ReduceOp.Add, several, 1, 0, crowded)
        dr.eval(vis, several)
        if several[0] == 0:
            return vis
        upto = dr.cumsum(U32(crowded))   # crowded pixels up to each pixel, itself included
        last = end - 1                                          # a live span covers begin..end - 1
        sel = dr.compress(live & (dr.gather(U32, upto, last, live) - dr.gather(U32, upto, begin, live)
                                  + U32(U32(dr.gather(T, cover, begin, live) >> S) > 1) > 0))   # reaching a crowded pixel
        zbuf = filled(dr, U64, np.iinfo(np.int64).max, n_pix)
        self._zbuffer(zbuf, *(dr.gather(type(x), x, sel) for x in (t, row, lo, n)), r0, width, perspective)
        return dr.select(crowded, L.Int32(zbuf & 0xFFFFFFFF), vis)


def device_ints(dr, L, vis):
    """A band's visibility buffer as a drjit Int32: the span kernel's own array as it is
    (:meth:`SpanKernel.visibility` ``on_device``), a numpy one copied in.  The kernel's array may come from a band
    worker's thread: a new drjit scope here orders what this thread records next after it (drjit's rule for
    arrays handed between threads)."""
    if isinstance(vis, L.Int32):
        dr.detail.new_scope(dr.JitBackend.LLVM)
        return vis
    return L.Int32(np.ascontiguousarray(vis, dtype=np.int32).ravel())


def _depth_bits(dr, L, value, perspective: bool):
    """:func:`adsref.pipeline.raster._depth_key`: the float32 bit pattern of ``max(value, 0)`` (Int64), reversed
    for perspective (larger ``1/w`` is nearer): smaller is nearer."""
    bits = L.Int64(dr.reinterpret_array(L.Int32, L.Float(dr.maximum(value, 0.0))))
    if perspective:
        bits = dr.maximum(0x7F800000 - bits, 0)
    return bits
