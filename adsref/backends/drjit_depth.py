"""Depth-only rasterization of shadow maps as a drjit kernel (LLVM JIT, on every core), next to the numpy one.

A shadow map (:mod:`adsref.shadows.maps`) needs, per texel, only which
triangle covers its centre (the texel's depth is then that triangle's plane
along the texel's ray, evaluated where a lookup asks for it).  numpy finds it
with :func:`adsref.pipeline.raster.rasterize_spans` (the span buffer, its
crowded clusters z-tested per fragment); here a band of texels is one pass
over its fragments, with no span buffer:

- the (triangle, row) spans of :meth:`adsref.backends.drjit_raster.SpanKernel._pairs`
  (the numpy solver's spans, exactly), expanded to fragments whose keys
  ``depth bits << 32 | triangle`` (the key of
  :func:`adsref.pipeline.raster._zbuffer_clusters`, the depth formed as there)
  reach the band's z-buffer by an atomic minimum.  A texel covered once gets
  its one triangle, as in the span buffer, and overlaps are decided by the
  same keys: the same visibility buffer as numpy's, as
  :meth:`SpanKernel.visibility` makes for images (without its fallback to
  numpy's span buffer for long spans: a depth map keeps no spans).

tests/test_shadow_depth.py checks the two give the same buffers.
"""

from __future__ import annotations

import numpy as np

from adsref.backends.drjit_raster import SpanKernel, _depth_bits, expand
from adsref.pipeline.raster import Triangles

BAND_TEXELS = 1 << 21     # texels per band: bounds the z-buffer (8 bytes a texel) and the fragment arrays
_EMPTY = np.iinfo(np.int64).max


def coverage(dr, tris: Triangles, size: int, rows: tuple[int, int] | None = None,
             kernel: SpanKernel | None = None) -> np.ndarray:
    """The visibility buffer (r1 - r0, size) int32 of rows ``rows = (r0, r1)`` (all by default; raster triangle,
    or -1 where no triangle covers the texel centre) of set-up triangles ``tris`` (with ``prep``; ``kernel``:
    their :class:`SpanKernel`, where the caller keeps one), band by band."""
    import drjit.llvm as L

    kernel = kernel if kernel is not None else SpanKernel(tris.prep, dr)
    r0, r1 = rows if rows is not None else (0, size)
    out = np.empty((r1 - r0, size), dtype=np.int32)
    step = max(1, BAND_TEXELS // size)
    for b0 in range(r0, r1, step):
        b1 = min(r1, b0 + step)
        out[b0 - r0:b1 - r0] = _band(dr, L, kernel, b0, b1, size, tris.perspective).reshape(b1 - b0, size)
    return out


def _band(dr, L, kernel: SpanKernel, r0: int, r1: int, size: int, perspective: bool) -> np.ndarray:
    """Rows ``r0..r1`` of the visibility buffer (flat int32 numpy)."""
    I64, F64, U64, U32 = L.Int64, L.Float64, L.UInt64, L.UInt32
    first = dr.maximum(kernel.i[0], dr.opaque(I64, r0))
    nrows = U32(dr.select(kernel.j[1] >= kernel.j[0],
                          dr.maximum(dr.minimum(kernel.i[1], dr.opaque(I64, r1 - 1)) - first + 1, 0), 0))
    zbuf = dr.full(U64, _EMPTY, (r1 - r0) * size)
    dr.eval(zbuf, nrows)
    if dr.any(nrows > 0)[0]:                                         # some triangle reaches the band
        t, row, lo, length = kernel._pairs(dr.arange(U32, kernel.R), nrows, first)
        # per span, as raster._zbuffer_clusters: the depth at its first sample centre, its step, its first texel
        a = dr.gather(F64, kernel.dplane, t)
        b, c = (dr.gather(F64, kernel.dplane, t + dr.opaque(U32, k * kernel.R)) for k in (1, 2))
        dstart = a * (F64(lo) + 0.5) + b * (F64(row) + 0.5) + c
        begin = U32((row - dr.opaque(I64, r0)) * dr.opaque(I64, size) + lo)
        n = U32(length)
        dr.eval(t, dstart, a, begin, n)
        span, start = expand(dr, L, n)                               # fragment -> its span, the span's first
        if dr.width(span):
            offs = dr.arange(U32, dr.width(span)) - dr.gather(U32, start, span)
            depth = dr.gather(F64, dstart, span) + dr.gather(F64, a, span) * F64(offs)
            key = U64(_depth_bits(dr, L, depth, perspective)) << 32 | U64(dr.gather(U32, t, span))
            dr.scatter_reduce(dr.ReduceOp.Min, zbuf, key, dr.gather(U32, begin, span) + offs)
    won = dr.select(zbuf == _EMPTY, -1, L.Int32(U32(zbuf)))         # the key's low 32 bits: the triangle
    dr.eval(won)
    return won.numpy()
