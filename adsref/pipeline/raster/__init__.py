"""Rasterization: triangle setup, exact fixed-point coverage, z-buffer, visibility buffer, in two stages:
:mod:`adsref.pipeline.raster.triangles` (setup: :class:`Triangles`, :class:`RasterPrep`; its arithmetic
:mod:`adsref.pipeline.raster.equations`, over ``ops``, which the drjit setup runs too) and
:mod:`adsref.pipeline.raster.spans` (the span solver and z-buffer: :class:`Spans`, :class:`Fragments`); this
package holds their names (``transform`` and ``setup`` make it the numpy setup stage).

Coverage follows the Direct3D / OpenGL rules:

- vertices are snapped to 1/256 pixel (8 sub-pixel bits) and edge functions are
  evaluated exactly in 64-bit integers at pixel centres ``(j + 0.5, i + 0.5)``;
- a centre exactly on an edge belongs to the triangle only if that edge is a
  *top* or *left* edge (top-left fill rule), so triangles sharing an edge
  cover every pixel once: no gaps, no double draws;
- each (triangle, row) gives an exact span of columns, solved in integers,
  so fragments are generated without testing candidate pixels.

Hidden surfaces are removed per span (:func:`rasterize_spans`): a span that
overlaps no other span owns its pixels; only overlapping spans are
depth-tested, per pixel with ``np.minimum.at`` on a 64-bit key
``depth_bits << 32 | triangle``: perspective cameras compare ``1/w`` (affine in
screen space), orthographic ones the view depth, both as float32 bit patterns
(monotone for non-negative floats).  The result is a visibility buffer (the
winning triangle per pixel) and its visible spans; shading happens
afterwards, once per visible pixel, span by span (:class:`Fragments`).
Work is chunked so memory stays bounded for any image or mesh size.
"""

from adsref.pipeline.raster.spans import (EMPTY, FRAG_CHUNK, PAIR_CHUNK, Fragments, Spans,  # noqa: F401
                                          _argsort_pixels, _depth_key, _resolve_spans, _spans, _zbuffer_clusters,
                                          chunks, rasterize, rasterize_spans, span_fragments)
from adsref.pipeline.raster.triangles import (HALF, SUBPIXEL, RasterPrep, Triangles, _area2, _edges,  # noqa: F401
                                              _to_screen, attribute_planes, barycentric_planes, clip_pieces,
                                              depth_planes, outcodes, plane_origin, prepare_raster, setup,
                                              setup_triangles, snapped_where_sliver, transform)
