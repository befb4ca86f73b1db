"""The span solver and hidden-surface removal, the numpy reference: a band's exact covered spans, per span
ownership where no other span overlaps, a z-buffer over the crowded clusters only; the visibility buffer and the
visible :class:`Spans`, which shading reads as :class:`Fragments`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from adsref.pipeline.raster.triangles import HALF, SUBPIXEL, RasterPrep, Triangles, prepare_raster

EMPTY = np.iinfo(np.int64).max
PAIR_CHUNK = 1 << 20    # (triangle, row) pairs per chunk
FRAG_CHUNK = 1 << 18    # fragments per chunk (keeps the temporaries in cache)
_F32_INF_BITS = 0x7F800000


def _depth_key(value: np.ndarray, perspective: bool) -> np.ndarray:
    """Monotone 31-bit integer key (int64) from a depth value, smaller = nearer.

    Non-negative float32 bit patterns order like the floats themselves.
    """
    bits = np.maximum(value, 0.0).astype(np.float32).view(np.int32).astype(np.int64)
    if perspective:  # larger 1/w is nearer
        np.subtract(_F32_INF_BITS, bits, out=bits)
        np.maximum(bits, 0, out=bits)
    return bits


@dataclass
class Spans:
    """Visible spans of an image band: ``length`` pixels from ``begin`` (band pixel index ``(row - r0) * width + col``)
    see triangle ``tri``.  Disjoint; together they are exactly the band's covered pixels."""

    tri: np.ndarray
    begin: np.ndarray
    length: np.ndarray

    @staticmethod
    def empty() -> "Spans":
        z = np.zeros(0, dtype=np.int64)
        return Spans(z.astype(np.int32), z, z)


def chunks(counts: np.ndarray, size: int) -> list[tuple[int, int]]:
    """Split items with ``counts`` sub-items (rows, samples) into consecutive ``(start, stop)`` ranges of about ``size``
    sub-items each (a range holds at least one item, so one larger than ``size`` gets its own)."""
    bounds = np.concatenate([[0], np.cumsum(counts)])
    cuts = np.searchsorted(bounds, np.arange(0, bounds[-1], size), side="right") - 1
    cuts = np.unique(np.append(cuts, len(counts)))
    return list(zip(cuts[:-1].tolist(), cuts[1:].tolist()))


class Fragments:
    """The samples of a run of visible spans, in span order, for shading.

    Per-span values (triangle, row, first column) expand to per-sample ones with
    :meth:`per_sample` (``np.repeat``, cheaper than a gather); ``offset`` is each
    sample's column offset within its span, so that an attribute plane is
    evaluated as ``value at the span's first sample + a * offset``.
    """

    def __init__(self, tri: np.ndarray, row: np.ndarray, col: np.ndarray, length: np.ndarray):
        self.tri, self.row, self.col, self.length = tri, row, col, length
        self.n = int(length.sum())
        self.first = np.cumsum(length) - length              # each span's first sample
        self.offset = (np.arange(self.n) - np.repeat(self.first, length)).astype(np.float32)

    def __len__(self) -> int:
        return self.n

    def per_sample(self, values: np.ndarray) -> np.ndarray:
        """Per-span ``values`` (..., S) repeated for each sample of its span: (..., N)."""
        return np.repeat(values, self.length, axis=-1)

    def x(self, dtype=np.float32) -> np.ndarray:
        """Sample centres' x in pixels: ``col + offset + 0.5``."""
        x = self.per_sample(self.col.astype(dtype) + dtype(0.5))
        x += self.offset
        return x

    def y(self, dtype=np.float32) -> np.ndarray:
        """Sample centres' y in pixels: ``row + 0.5``."""
        return self.per_sample(self.row.astype(dtype) + dtype(0.5))

    def triangles(self) -> np.ndarray:
        """The raster triangle of each sample."""
        return self.per_sample(self.tri)


def span_fragments(spans: Spans, r0: int, width: int, size: int):
    """The visible ``spans`` of a band whose first image row is ``r0``, as :class:`Fragments` of about ``size``
    samples each: yields ``(fragments, index)``, ``index`` each sample's position in the band (row-major, rows of
    ``width`` samples, from the band's first sample)."""
    for s, e in chunks(spans.length, size):
        begin = spans.begin[s:e]
        frag = Fragments(spans.tri[s:e], begin // width + r0, begin % width, spans.length[s:e])
        index = frag.per_sample(begin - frag.first)
        index += np.arange(len(frag))
        yield frag, index


def rasterize(tris: Triangles, width: int, height: int, rows: tuple[int, int] | None = None) -> np.ndarray:
    """Visibility buffer for image rows ``rows = (r0, r1)``: (r1 - r0, width) int32, triangle index or -1."""
    return rasterize_spans(tris, width, height, rows)[0]


def rasterize_spans(tris: Triangles, width: int, height: int, rows: tuple[int, int] | None = None,
                    with_spans: bool = True, solver=None) -> tuple[np.ndarray, Spans]:
    """Visibility buffer (r1 - r0, width) int32 of image rows ``rows = (r0, r1)`` and its visible :class:`Spans`
    (empty with ``with_spans=False``, for callers that need only the buffer).  ``solver`` (a
    :class:`adsref.backends.base.SpanSolver`, the drjit :class:`adsref.backends.drjit_raster.SpanKernel`)
    replaces the numpy span solver :func:`_spans` (its ``spans``: the same results), and with
    ``with_spans=False`` makes the whole buffer (its ``visibility``: the same one, by a per-pixel z-test).

    Hidden surfaces are removed per span (a span buffer, as in the classic
    software renderers): the spans of the band are sorted by their first
    pixel, and runs of spans that overlap one another form *clusters*.  A span
    that overlaps no other owns its pixels outright and is written as a run
    (one ``np.repeat`` decodes the whole band).  Only the fragments of clusters
    go through the z-buffer, on a compact buffer of the clusters' pixels.  The
    result is the per-pixel z-test's: a pixel covered once is that triangle's
    whatever the depth, and the top-left rule makes triangles that share an
    edge cover disjoint pixels, so a closed, back-face-culled mesh needs no
    depth test except where it overlaps itself.
    """
    r0, r1 = rows if rows is not None else (0, height)
    nrows = r1 - r0
    n_pix = nrows * width
    nothing = lambda: (np.full((nrows, width), -1, dtype=np.int32), Spans.empty())  # noqa: E731  (filled if needed)
    if len(tris) == 0:
        return nothing()
    p = tris.prep if tris.prep is not None else prepare_raster(tris, width, height)
    if solver is not None and not with_spans:
        return solver.visibility(r0, r1, width, tris.perspective).reshape(nrows, width), Spans.empty()
    first_row = np.maximum(p.i0, r0)
    nr = np.where(p.j1 >= p.j0, np.maximum(np.minimum(p.i1, r1 - 1) - first_row + 1, 0), 0)
    live = np.flatnonzero(nr)
    if len(live) == 0:
        return nothing()
    nr = nr[live]
    first_row = first_row[live]
    if solver is not None:
        parts = [solver.spans(live, nr, first_row, r0, width)]
    else:
        parts = [_spans(live[s:e], nr[s:e], first_row[s:e], p, r0, width) for s, e in chunks(nr, PAIR_CHUNK)]
    tri, begin, length = (np.concatenate(x) for x in zip(*parts)) if len(parts) > 1 else parts[0]
    if len(tri) == 0:
        return nothing()
    vis, spans = _resolve_spans(tri, begin, length, p, tris.perspective, r0, width, n_pix, with_spans)
    return vis.reshape(nrows, width), spans


def _spans(tri, counts, first_row, p: RasterPrep, r0: int, width: int):
    """Exact covered spans of triangles ``tri`` over ``counts`` rows from ``first_row``.

    Returns ``(triangle, first pixel, length)`` of the non-empty spans, pixels
    indexed ``(row - r0) * width + column`` within the band.  For each edge
    ``E(x, y) = a x + b y + c`` (1/256-pixel integers) the columns ``j`` with
    ``E(256 j + 128, py) - bias >= 0`` form a half-line, solved exactly in
    integers (``ceil`` for ``a > 0``, ``floor`` for ``a < 0``).
    """
    t = np.repeat(tri, counts)                               # triangle per (triangle, row) pair
    first = np.repeat(np.cumsum(counts) - counts, counts)
    row = np.repeat(first_row, counts) + (np.arange(len(t)) - first)   # image row per pair
    py = row * SUBPIXEL + HALF
    lo = np.take(p.j0, t)
    hi = np.take(p.j1, t)
    empty = np.zeros(len(t), dtype=bool)
    for e in range(3):  # three edges
        a, b, c, bias = np.take(p.A[e], t), np.take(p.B[e], t), np.take(p.C[e], t), np.take(p.T[e], t)
        K = b * py + c - bias
        R = -K - HALF * a                                    # need a * 256 j >= R
        den = np.where(a == 0, 1, a * SUBPIXEL)
        pos, neg = a > 0, a < 0
        lo = np.where(pos, np.maximum(lo, -((-R) // den)), lo)   # ceil(R / den) for a > 0
        hi = np.where(neg, np.minimum(hi, R // den), hi)         # floor(R / den) for a < 0
        empty |= ~(pos | neg) & (K < 0)
    length = np.where(empty, 0, np.maximum(hi - lo + 1, 0))
    keep = np.nonzero(length)[0]
    return t[keep], (row[keep] - r0) * width + lo[keep], length[keep]


def _resolve_spans(tri, begin, length, p: RasterPrep, perspective: bool, r0: int, width: int, n_pix: int,
                   with_spans: bool = True):
    """Visibility of a band (flat int32, ``n_pix`` pixels) from its spans: runs for lone spans, z-buffer in clusters.

    Sorted by first pixel, span ``k`` starts a new cluster when it begins at or
    after the furthest end of all earlier spans (spans never cross rows, so one
    running maximum serves the whole band).  A cluster's pixels are a
    contiguous interval, every one of them covered.
    """
    order = _argsort_pixels(begin, n_pix)
    tri, begin, length = tri[order], begin[order], length[order]
    end = begin + length                                      # one past the last pixel
    reach = np.maximum.accumulate(end)
    new = np.empty(len(tri), dtype=bool)
    new[0] = True
    np.greater_equal(begin[1:], reach[:-1], out=new[1:])
    heads = np.flatnonzero(new)                               # first span of each cluster
    c_begin = begin[heads]
    c_end = reach[np.append(heads[1:] - 1, len(tri) - 1)]
    c_spans = np.diff(np.append(heads, len(tri)))
    crowded = c_spans > 1
    values = np.where(crowded, -2, tri[heads]).astype(np.int32)
    # runs: the gap before each cluster (-1), the cluster; then the gap to the band's end
    runs = np.empty(2 * len(heads) + 1, dtype=np.int64)
    runs[0:-1:2] = c_begin - np.concatenate([[0], c_end[:-1]])
    runs[1::2] = c_end - c_begin
    runs[-1] = n_pix - c_end[-1]
    vals = np.full(len(runs), -1, dtype=np.int32)
    vals[1::2] = values
    vis = np.repeat(vals, runs)
    spans = Spans.empty()
    if with_spans:
        lone = np.flatnonzero(~crowded)
        spans = Spans(tri[heads[lone]].astype(np.int32), c_begin[lone], c_end[lone] - c_begin[lone])
    if np.any(crowded):
        won = _zbuffer_clusters(vis, tri, begin, length, new, crowded, c_begin, c_end, p, perspective, r0, width)
        if with_spans:
            spans = Spans(*(np.concatenate([a, b]) for a, b in zip((spans.tri, spans.begin, spans.length), won)))
    return vis, spans


def _argsort_pixels(index: np.ndarray, n_pix: int) -> np.ndarray:
    """Stable argsort of pixel indices in ``[0, n_pix)``: an LSD radix sort of two 16-bit digits (numpy sorts
    16-bit keys by radix, 3-4x faster than its merge sort of int64) where the indices fit in 32 bits."""
    if n_pix > 1 << 32:
        return np.argsort(index, kind="stable")
    low = np.argsort((index & 0xFFFF).astype(np.uint16), kind="stable")
    return low[np.argsort((index[low] >> 16).astype(np.uint16), kind="stable")]


def _zbuffer_clusters(vis, tri, begin, length, new, crowded, c_begin, c_end, p: RasterPrep, perspective, r0, width):
    """Depth-test the fragments of the spans in crowded clusters on a compact z-buffer of those clusters' pixels.

    The key is ``depth_bits << 32 | triangle`` (:func:`_depth_key`), so the
    nearest fragment wins and equal depths go to the lower triangle index.
    Writes the winners into ``vis`` and returns them as spans ``(tri, begin,
    length)``: the runs of one triangle within each cluster.
    """
    cid = np.cumsum(new) - 1                                  # cluster of each span
    sel = np.flatnonzero(crowded[cid])
    c_size = np.where(crowded, c_end - c_begin, 0)
    c_off = np.cumsum(c_size) - c_size                        # each crowded cluster's place in the compact buffer
    t, b, ln = tri[sel], begin[sel], length[sel]
    base = np.take(c_off, cid[sel]) + b - np.take(c_begin, cid[sel])   # compact index of each span's first pixel
    row = b // width + r0
    lo = b % width
    dstep = np.take(p.dplane[0], t)
    # depth at each span's first sample centre (lo + 0.5, row + 0.5)
    dstart = dstep * (lo + 0.5) + np.take(p.dplane[1], t) * (row + 0.5) + np.take(p.dplane[2], t)
    zbuf = np.full(int(c_size.sum()), EMPTY, dtype=np.int64)
    fb = np.concatenate([[0], np.cumsum(ln)])
    for s, e in chunks(ln, FRAG_CHUNK):
        span = np.repeat(np.arange(e - s), ln[s:e])           # span index per fragment
        offs = np.arange(len(span)) - np.take(fb[s:e] - fb[s], span)
        pix = np.take(base[s:e], span) + offs
        depth = np.take(dstart[s:e], span) + np.take(dstep[s:e], span) * offs
        key = _depth_key(depth, perspective)
        key <<= 32
        key |= np.take(t[s:e], span)
        np.minimum.at(zbuf, pix, key)
    # write the winners back at the clusters' pixels
    cb, cs = c_begin[crowded], c_size[crowded]
    first = np.repeat(np.cumsum(cs) - cs, cs)
    where = np.repeat(cb, cs) + (np.arange(len(zbuf)) - first)
    won = (zbuf & 0xFFFFFFFF).astype(np.int32)                # every pixel of a cluster is covered
    vis[where] = won
    cut = np.ones(len(won), dtype=bool)                       # a run starts at a cluster's first pixel or a new triangle
    cut[1:] = won[1:] != won[:-1]
    cut[np.cumsum(cs) - cs] = True
    heads = np.flatnonzero(cut)
    return won[heads], where[heads], np.diff(np.append(heads, len(won)))
