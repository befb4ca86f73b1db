"""Rasterization's span solver as a drjit kernel (LLVM JIT, on every core), next to the numpy one.

:func:`adsref.pipeline.raster._spans` solves, per (triangle, row) pair, the
exact column interval where all three integer edge functions pass the
top-left test; it is some forty numpy operations over the pairs, about half of
the numpy rasterizer's time.  :class:`SpanKernel` records the same integer
arithmetic as one drjit kernel; its spans are the numpy solver's, exactly (the
span buffer that follows is numpy's in both cases, and
tests/test_raster.py checks the visibility buffers are identical).

The one difference is the division: LLVM has no vector integer division, so
``floor(R / d)`` is taken from the float64 quotient and corrected by one step
with the exact int64 remainder.  Float64 holds ``R`` exactly below 2^53; the
kernel is used only where every ``|R|`` of the image stays below 2^52
(:meth:`SpanKernel.fits`), i.e. for any image up to a few hundred thousand
pixels on a side.
"""

from __future__ import annotations

import numpy as np

from adsref.pipeline.raster import HALF, SUBPIXEL, RasterPrep


def floor_divide(dr, num, den):
    """Exact ``floor(num / den)`` of drjit integer arrays (``den != 0``): LLVM has no vector integer division, so
    the float64 quotient (off by at most one where ``|num| < 2^52``), then one correction by the remainder."""
    import drjit.llvm as L

    q = type(num)(dr.floor(L.Float64(num) / L.Float64(den)))
    r = num - q * den                         # floor: 0 <= r < den (den > 0), den < r <= 0 (den < 0)
    pos = den > 0
    low = dr.select(pos, r < 0, r > 0)
    high = dr.select(pos, r >= den, r <= den)
    return dr.select(low, q - 1, dr.select(high, q + 1, q))


class SpanKernel:
    """The triangles' edge functions uploaded once; :meth:`spans` per band."""

    def __init__(self, prep: RasterPrep, dr):
        import drjit.llvm as L

        self.dr, self.L = dr, L
        self.R = len(prep.j0)
        self.j = (L.Int64(prep.j0), L.Int64(prep.j1))
        # per triangle the three edges' (A, B, C, T) side by side: one triangle's gathers share cache lines
        self.edges = L.Int64(np.ascontiguousarray(np.stack([prep.A, prep.B, prep.C, prep.T]).transpose(2, 1, 0))
                             .ravel())

    @staticmethod
    def fits(prep: RasterPrep, height: int) -> bool:
        """Whether every ``R = -(B py + C - T) - 128 A`` of the image is below 2^52 (exact in float64)."""
        if len(prep.j0) == 0:
            return True
        big = lambda x: float(np.max(np.abs(x)))  # noqa: E731
        bound = big(prep.B) * (height * SUBPIXEL + HALF) + big(prep.C) + 1 + HALF * big(prep.A)
        return bound < 2.0 ** 52

    def spans(self, tri: np.ndarray, counts: np.ndarray, first_row: np.ndarray, r0: int, width: int):
        """:func:`adsref.pipeline.raster._spans`: the non-empty spans ``(triangle, first pixel, length)`` of triangles
        ``tri`` over ``counts`` rows from ``first_row``, pixels indexed ``(row - r0) * width + column``."""
        dr, L = self.dr, self.L
        I64 = L.Int64
        rows = L.UInt32(counts.astype(np.uint32))
        local = dr.repeat(dr.arange(L.UInt32, len(tri)), rows)  # pair -> its triangle
        start = dr.prefix_sum(rows)                             # the triangle's first pair
        t = dr.gather(L.UInt32, L.UInt32(tri.astype(np.uint32)), local)
        row = dr.gather(I64, I64(first_row.astype(np.int64)), local) + I64(
            dr.arange(L.UInt32, dr.width(local)) - dr.gather(L.UInt32, start, local))
        py = row * SUBPIXEL + HALF
        lo = dr.gather(I64, self.j[0], t)
        hi = dr.gather(I64, self.j[1], t)
        empty = L.Bool(False)
        for e in range(3):
            a, b, c, bias = (dr.gather(I64, self.edges, t * 12 + (4 * e + m)) for m in range(4))
            K = b * py + c - bias
            R = -K - HALF * a                     # need a * 256 j >= R
            pos, neg = a > 0, a < 0
            den = dr.select(pos | neg, a * SUBPIXEL, 1)
            # a > 0: j >= ceil(R / den) = -floor(-R / den);  a < 0: j <= floor(R / den)
            q = floor_divide(dr, dr.select(pos, -R, R), den)
            lo = dr.select(pos, dr.maximum(lo, -q), lo)
            hi = dr.select(neg, dr.minimum(hi, q), hi)
            empty |= ~(pos | neg) & (K < 0)
        length = dr.select(empty, 0, dr.maximum(hi - lo + 1, 0))
        dr.eval(t, row, lo, length)               # one kernel computes them; the compaction below reads them
        keep = dr.compress(length > 0)
        if dr.width(keep) == 0:                   # every row's span empty (e.g. slivers between sample centres)
            return np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0, np.int64)
        out_t = dr.gather(L.UInt32, t, keep)
        out_b = (dr.gather(I64, row, keep) - r0) * width + dr.gather(I64, lo, keep)
        out_n = dr.gather(I64, length, keep)
        dr.eval(out_t, out_b, out_n)
        return out_t.numpy().astype(np.int64), out_b.numpy(), out_n.numpy()
