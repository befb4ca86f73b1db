"""Depth-only rasterization of shadow maps as a drjit kernel (LLVM JIT, on every core), next to the numpy one.

A shadow map (:mod:`adsref.shadows.maps`) needs, per texel, only which
triangle covers its centre (the texel's depth is then that triangle's plane
along the texel's ray, evaluated where a lookup asks for it).  numpy finds it
with :func:`adsref.pipeline.raster.rasterize_spans` (the span buffer, its
crowded clusters z-tested per fragment); here a band of texels is drawn with
no span buffer:

- the (triangle, row) spans of :meth:`adsref.backends.drjit_raster.SpanKernel._pairs`
  (the numpy solver's spans, exactly), with the z-buffer key
  ``depth bits << 32 | triangle`` of :func:`adsref.pipeline.raster._zbuffer_clusters`
  (the depth formed as there) at each texel they cover;
- long spans (over :data:`LONG_SPAN` texels: a floor's two triangles give spans
  the width of the map) that no other long span overlaps are *free*: found by
  sorting the long spans (a few per row) in numpy, as the span buffer's
  clusters, and written as runs, a running sum over the band of ``span + 1``
  added at each one's first texel and taken off past its last naming the one
  free span over each texel;
- the other spans' fragments reach the band's z-buffer by an atomic minimum of
  their keys, each with the key of the free span under it where there is one.
  A texel no fragment reached is its free span's triangle (or -1).

A texel covered once gets its one triangle, as in the span buffer, and
overlaps are decided by the same keys: the same visibility buffer as numpy's,
as :meth:`SpanKernel.visibility` makes for images.  Measured on
comparisons/bench_shadows.py's cube faces (5 faces of 2048^2, 4.45M fragments,
3.3M of them in free spans; 2 loaded cores, drjit on one thread, medians):
an atomic minimum per fragment 120-123 ms of CPU, free spans as runs
97-105 ms; SpanKernel.visibility's route for long spans as it then was (numpy's
span buffer) 250-310 ms of wall against 180-250 (its clusters are whole floor rows
under the sphere, z-tested per fragment in numpy); the short spans sorted by row
first (atomics on nearby texels: 8x cheaper than on random ones in a
micro-benchmark) no gain.

The drjit Phong kernel's lookups (:mod:`adsref.backends.drjit_maps`) draw only a rectangle of each map,
the texels their points reach (:func:`rectangle`; :func:`rectangles` for several maps at once, a cube's faces:
their triangles one kernel, as many maps' rows as a band holds in one pass): each span clipped to the
rectangle's columns keeps the depth formed from its unclipped first texel, so every texel gets the key, and
the triangle, it gets in the whole map.

tests/test_shadow_depth.py checks they all give numpy's buffers.
"""

from __future__ import annotations

import numpy as np

from adsref.backends import drjit_setup
from adsref.backends.drjit_raster import SpanKernel, _depth_bits, expand
from adsref.pipeline.raster import RasterPrep, Triangles

BAND_TEXELS = 1 << 21     # texels per band: bounds the z-buffer (8 bytes a texel) and the fragment arrays
_EMPTY = np.iinfo(np.int64).max


def coverage(dr, tris: Triangles, size: int, rows: tuple[int, int] | None = None,
             kernel: SpanKernel | None = None, out: np.ndarray | None = None) -> np.ndarray:
    """The visibility buffer (r1 - r0, size) int32 of rows ``rows = (r0, r1)`` (all by default; raster triangle,
    or -1 where no triangle covers the texel centre) of set-up triangles ``tris`` (with ``prep``; ``kernel``:
    their :class:`SpanKernel`, where the caller keeps one), band by band; written into ``out`` where given (a
    (r1 - r0, size) int32 array, e.g. a view of the map's buffer: no copy)."""
    r0, r1 = rows if rows is not None else (0, size)
    out = out if out is not None else np.empty((r1 - r0, size), dtype=np.int32)
    for b0, b1, won in rectangle(dr, tris, (r0, r1), (0, size), kernel):
        dr.eval(won)
        out[b0 - r0:b1 - r0].reshape(-1)[:] = won.numpy()
    return out


def rectangle(dr, tris: Triangles, rows: tuple[int, int], cols: tuple[int, int],
              kernel: SpanKernel | None = None):
    """The visibility buffer of the texels in rows ``r0..r1`` and columns ``c0..c1`` (``rows``, ``cols``) of set-up
    triangles ``tris`` as drjit arrays, band by band: yields ``(b0, b1, won)``, ``won`` the Int32 buffer of rows
    ``b0..b1`` (row-major, ``c1 - c0`` a row; lazy), each texel's the same as in the whole
    map's buffer (:func:`coverage`; the spans clipped to the columns keep their depths as formed from their
    unclipped first texel)."""
    import drjit.llvm as L

    kernel = kernel if kernel is not None else SpanKernel(tris.prep, dr)
    r0, r1 = rows
    step = max(1, BAND_TEXELS // max(1, cols[1] - cols[0]))
    part = dr.zeros(L.UInt32, kernel.R)
    for b0 in range(r0, r1, step):
        b1 = min(r1, b0 + step)
        yield b0, b1, _band(dr, L, kernel, part, [(b0, b1, *cols)], tris.perspective)


def rectangles(dr, parts: list) -> list:
    """:func:`rectangle` of several maps at once (a cube's faces): ``parts`` a list of ``(tris, (r0, r1), (c0,
    c1))``, all perspective or all not; returns each part's whole visibility buffer (Int32, row-major, ``c1 - c0``
    a row).  Their triangles form one kernel (each keeps its order, so ties go as in its own map) and as many
    parts' rows as a band holds are drawn in one pass (fewer, larger kernels than a pass per map)."""
    import drjit.llvm as L

    preps = [p[0].prep for p in parts]
    kernel = SpanKernel(RasterPrep(*(np.concatenate([getattr(q, f) for q in preps]) for f in ("i0", "i1", "j0", "j1")),
                                   *(np.concatenate([getattr(q, f) for q in preps], axis=1) for f in "ABCT"),
                                   dplane=np.concatenate([q.dplane for q in preps], axis=1),
                                   table=np.concatenate([q.edge_table() for q in preps])), dr)
    counts = [len(q.i0) for q in preps]
    part = L.UInt32(np.repeat(np.arange(len(parts), dtype=np.uint32), counts))
    offsets = np.concatenate([[0], np.cumsum(counts)[:-1]])     # each part's first triangle in the kernel
    out = [dr.empty(L.Int32, (r1 - r0) * (c1 - c0)) for _, (r0, r1), (c0, c1) in parts]
    # the pieces (part, rows) of at most BAND_TEXELS texels, packed into bands of at most BAND_TEXELS, a part once
    pieces = []
    for k, (_, (r0, r1), (c0, c1)) in enumerate(parts):
        step = max(1, BAND_TEXELS // max(1, c1 - c0))
        pieces += [(k, b0, min(r1, b0 + step)) for b0 in range(r0, r1, step)]
    while pieces:
        band, total, rest = {}, 0, []
        for k, b0, b1 in pieces:
            n = (b1 - b0) * (parts[k][2][1] - parts[k][2][0])
            if k in band or (band and total + n > BAND_TEXELS):
                rest.append((k, b0, b1))
            else:
                band[k] = (b0, b1, total)
                total += n
        rects = [(band[k][0], band[k][1], *parts[k][2]) if k in band else (0, 0, 0, 0) for k in range(len(parts))]
        won = _band(dr, L, kernel, part, rects, parts[0][0].perspective)
        dr.eval(won)
        for k, (b0, b1, base) in band.items():                   # the parts: a loop over maps
            r0, (c0, c1) = parts[k][1][0], parts[k][2]
            n = (b1 - b0) * (c1 - c0)
            at = dr.arange(L.UInt32, n)
            w = dr.gather(L.Int32, won, at + base)
            w = dr.select(w >= 0, w - int(offsets[k]), w)          # the part's own raster triangle
            dr.scatter(out[k], w, at + (b0 - r0) * (c1 - c0))
        dr.eval(out)
        pieces = rest
    return out


LONG_SPAN = 32            # spans longer than this that no other long span overlaps are written as runs


def _band(dr, L, kernel: SpanKernel, part, rects: list, perspective: bool):
    """The visibility buffer of ``rects``, per part (``part``: each triangle's, UInt32) its rows ``r0..r1`` and
    columns ``c0..c1`` (``(r0, r1, c0, c1)``; empty: the part not drawn), their texels end to end in the parts'
    order (row-major in each): Int32 (drjit, lazy: read from the evaluated z-buffer and runs by the caller's
    kernel), the spans clipped to the columns (those of triangles wholly outside them never formed)."""
    I64, F64, U64, U32 = L.Int64, L.Float64, L.UInt64, L.UInt32
    sizes = [(r1 - r0) * (c1 - c0) for r0, r1, c0, c1 in rects]
    N = int(sum(sizes))
    bases = np.concatenate([[0], np.cumsum(sizes)[:-1]]).astype(np.int64)
    R0, R1, C0, C1 = (I64(np.array([r[m] for r in rects], np.int64)) for m in range(4))
    BASE = I64(bases)
    pr0, pr1, pc0, pc1 = (dr.gather(I64, v, part) for v in (R0, R1, C0, C1))
    i0, i1, j0, j1 = (I64(v) for v in (*kernel.i, *kernel.j))      # the kernel's Int32 boxes, in this module's int64
    first = dr.maximum(i0, pr0)
    across = (j1 >= j0) & (j1 >= pc0) & (j0 < pc1) & (pc1 > pc0)
    nrows = U32(dr.select(across, dr.maximum(dr.minimum(i1, pr1 - 1) - first + 1, 0), 0))
    pairs = kernel._pairs(dr.arange(U32, kernel.R), nrows, L.Int32(first))   # rows < 2^31
    if pairs is None:                                                # no triangle reaches the band
        return dr.full(L.Int32, -1, N)
    t, row, lo0, length = pairs
    row, lo0, length = I64(row), I64(lo0), I64(length)
    pt = dr.gather(U32, part, t)
    r0, c0, c1 = (dr.gather(I64, v, pt) for v in (R0, C0, C1))
    lo = dr.maximum(lo0, c0)                                         # clipped to the columns
    length = dr.maximum(dr.minimum(lo0 + length, c1) - lo, 0)
    # per span, as raster._zbuffer_clusters: the depth at its first sample centre, its step, its first texel
    a = dr.gather(F64, kernel.dplane, t)
    b, c = (dr.gather(F64, kernel.dplane, t + dr.opaque(U32, k * kernel.R)) for k in (1, 2))
    dstart = a * (F64(lo0) + 0.5) + b * (F64(row) + 0.5) + c        # at the unclipped first texel, as numpy
    begin = U32(dr.gather(I64, BASE, pt) + (row - r0) * (c1 - c0) + lo - c0)
    skip = U32(lo - lo0)                                            # texels clipped off the span's start
    n = U32(length)
    dr.eval(t, dstart, a, begin, skip, n)
    free = _free_long_spans(dr, L, begin, n)

    def key_at(span, texel, active=True):
        """The z-buffer key ``depth bits << 32 | triangle`` of ``span`` at ``texel`` (the depth formed as there)."""
        depth = dr.gather(F64, dstart, span, active) + dr.gather(F64, a, span, active) * \
            F64(texel - dr.gather(U32, begin, span, active) + dr.gather(U32, skip, span, active))
        return U64(_depth_bits(dr, L, depth, perspective)) << 32 | U64(dr.gather(U32, t, span, active))

    # free spans as runs: a running sum of ``span + 1`` added at each one's first texel and taken off one past its
    # last names, per texel, the one free span over it (0: none); texel N: past the band, never covered
    mark = dr.arange(U32, dr.width(n)) + 1
    diff = dr.zeros(U32, N + 1)
    dr.scatter_reduce(dr.ReduceOp.Add, diff, mark, begin, active=free, mode=dr.ReduceMode.Local)
    dr.scatter_reduce(dr.ReduceOp.Add, diff, U32(0) - mark, begin + n, active=free, mode=dr.ReduceMode.Local)
    run = dr.cumsum(diff)
    zbuf = dr.full(U64, _EMPTY, N + 1)
    dr.eval(run, zbuf)
    # the other spans' fragments: an atomic minimum of their keys and, where a free span lies under one, its key
    span, start = expand(dr, L, dr.select(free, 0, n))              # fragment -> its span, the span's first
    if dr.width(span):
        texel = dr.gather(U32, begin, span) + dr.arange(U32, dr.width(span)) - dr.gather(U32, start, span)
        under = dr.gather(U32, run, texel)
        shared = under > 0
        key = dr.select(shared, dr.minimum(key_at(span, texel), key_at(under - 1, texel, shared)), key_at(span, texel))
        dr.scatter_reduce(dr.ReduceOp.Min, zbuf, key, texel, mode=dr.ReduceMode.Local)
    dr.eval(zbuf)
    at = dr.arange(U32, N)                    # lazy: the caller's next kernel reads the winners from zbuf and run
    z, over = dr.gather(U64, zbuf, at), dr.gather(U32, run, at)
    alone = (over > 0) & (z == _EMPTY)                                # a free span's texel no fragment reached
    return dr.select(alone, L.Int32(dr.gather(U32, t, over - 1, alone)),
                     dr.select(z == _EMPTY, -1, L.Int32(U32(z))))       # the key's low 32 bits: the triangle


def _free_long_spans(dr, L, begin, n):
    """Bool per span: longer than :data:`LONG_SPAN` and overlapping no other long span (the long spans, a few
    per row, sorted by first texel in numpy: a span is free where it starts at or after the furthest end of
    the earlier ones and the next starts at or after its end, as the clusters of
    :func:`adsref.pipeline.raster._resolve_spans`)."""
    idx = dr.compress(n > LONG_SPAN)
    free = dr.zeros(L.Bool, dr.width(n))
    if dr.width(idx) == 0:
        return free
    b, m = dr.gather(L.UInt32, begin, idx).numpy().astype(np.int64), dr.gather(L.UInt32, n, idx).numpy()
    order = np.argsort(b, kind="stable")
    b, e = b[order], b[order] + m[order]
    reach = np.maximum.accumulate(e)
    new = np.ones(len(b) + 1, dtype=bool)                            # span k starts a cluster (and k = len)
    np.greater_equal(b[1:], reach[:-1], out=new[1:-1])
    lone = order[new[:-1] & new[1:]]
    if len(lone) == 0:
        return free
    dr.scatter(free, True, dr.gather(L.UInt32, idx, L.UInt32(lone.astype(np.uint32))))
    return free


class MapKernel:
    """One shadow map's set-up triangles drawn by :func:`coverage` (a :class:`adsref.backends.base.MapKernel`),
    their :class:`SpanKernel` uploaded where a band is first drawn alone."""

    def __init__(self, dr, tris: Triangles, size: int):
        self.dr, self.tris, self.size = dr, tris, size
        self._span: SpanKernel | None = None

    @property
    def span(self) -> SpanKernel:
        """The triangles' :class:`SpanKernel`, made on first use."""
        if self._span is None:
            self._span = SpanKernel(self.tris.prep, self.dr)
        return self._span

    def draw(self, r0: int, r1: int, out: np.ndarray) -> None:
        """Rows ``r0..r1`` of the map's visibility buffer into ``out`` ((r1 - r0, size) int32)."""
        coverage(self.dr, self.tris, self.size, (r0, r1), self.span, out)


class KernelDrawer:
    """Shadow maps set up by :mod:`adsref.backends.drjit_setup` and drawn here (a
    :class:`adsref.backends.base.MapDrawer`); a map whose edge functions are not exact in the span kernel's
    float64 (:meth:`SpanKernel.fits`) is drawn by numpy's rasterizer."""

    def __init__(self, dr):
        self.dr, self.setup_stage = dr, drjit_setup

    def kernel_for(self, tris: Triangles, size: int) -> MapKernel | None:
        return MapKernel(self.dr, tris, size) if SpanKernel.fits(tris.prep, size, size) else None
