"""The numpy sample-shading backend: a shading mode's numpy shader over the visible spans of a band.

The sample-shading interface, which :class:`adsref.backends.drjit_phong.PhongKernel` implements too:

- ``images(count, layers)``: zeroed (count, 3) images to shade into (rgb, then ambient, diffuse, specular);
- ``shade(vis, spans, first, width, images, offset)``: the samples ``first + i`` of a band (its visibility
  buffer ``vis`` and span list ``spans``, rows of ``width`` samples) into ``images`` at ``first + i - offset``;
- ``finish(images)``: the images as numpy arrays and whether (how many) colours were not finite;
- ``film_maps(count, obj_of, dtype)``: at ``ssaa = 1``, the backend's own coverage, object-id and mask maps
  (:class:`adsref.backends.drjit_samples.FilmMaps`), or None for the film's numpy ones;
- ``resolver(rs, layers, tri_object)``: for ``ssaa > 1``, the backend's own resolve of a band's samples into the
  film (:class:`adsref.backends.drjit_resolve.KernelResolve`), or None for the film's numpy box filter.

``needs_spans`` says whether the rasterizer must produce span lists, ``threaded`` whether ``shade`` may run on
the band's worker thread (numpy releases the GIL in its array loops).
"""

from __future__ import annotations

import numpy as np

from adsref.pipeline.raster import Spans, span_fragments

SHADE_CHUNK = 1 << 16            # samples shaded at once by one thread (keeps temporaries in cache)
SHADE_CHUNK_THREADED = 1 << 17   # with several threads: fewer, longer numpy calls, fewer GIL hand-offs


class NumpyShading:
    name = "numpy"
    needs_spans = True
    threaded = True
    device_visibility = False

    def __init__(self, shader, threads: int = 1):
        self.shader = shader
        self.chunk = SHADE_CHUNK_THREADED if threads > 1 else SHADE_CHUNK
        self._nonfinite: list[bool] = []   # appended to by any band (thread) that produced a non-finite value

    def images(self, count: int, layers: bool) -> list[np.ndarray]:
        return [np.zeros((count, 3), dtype=np.float32) for _ in range(4 if layers else 1)]

    def shade(self, vis: np.ndarray, spans: Spans, first: int, width: int, images: list, offset: int = 0) -> None:
        for frag, dst in span_fragments(spans, first // width, width, self.chunk):
            part = self.shader.shade(frag)
            dst += first - offset
            total = part.total
            if not np.isfinite(total).all():
                self._nonfinite.append(True)
            parts = (total, part.ambient, part.diffuse, part.specular)
            for img, values in zip(images, parts):
                for c in range(3):  # per-channel scatter through a 1-D view: the fastest numpy form for AoS images
                    img[:, c][dst] = values[c]

    def finish(self, images: list) -> tuple[list[np.ndarray], int]:
        return images, len(self._nonfinite)

    def film_maps(self, count: int, obj_of: np.ndarray | None, dtype) -> None:
        return None   # the film makes the coverage, object ids and mask itself

    def resolver(self, rs, layers: bool, tri_object: np.ndarray) -> None:
        return None   # the film box-filters numpy samples itself
