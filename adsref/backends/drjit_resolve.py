"""The resolve stage of a supersampled render (``ssaa = k > 1``) as a drjit kernel, next to the numpy one in
:class:`adsref.pipeline.film.Film`.

``ssaa = k`` samples a k x k grid in each pixel and averages it with a box filter (SPEC section 3, as Mitsuba's
``box`` rfilter): ``pixel = (1 / k^2) sum_{a, b < k} sample(k i + a, k j + b)``.  With the drjit sample kernels,
a band's shaded samples stay in drjit's memory; this kernel runs over the band's pixels, gathers each pixel's
k^2 samples (and their visibility-buffer entries) and writes the pixel's colour, coverage and object id, so the
samples are never copied to numpy and never filtered by numpy's strided passes.

The arithmetic is numpy's :func:`adsref.pipeline.film.box_filter` exactly: float32 samples summed in float64 in
the same order (rows of the block, then columns), divided by ``k^2`` in float64 (a division, as numpy's), rounded to float32.  The
background colour fills uncovered samples of the rgb image before the sum; the coverage is the covered share of
the samples; the object id is the object all samples see, -1 for none, -2 where they see several.
tests/test_ssaa_resolve.py holds the two to bit-equality on the same samples.
"""

from __future__ import annotations

import numpy as np

from adsref.backends.drjit_raster import floor_divide
from adsref.backends.drjit_samples import LAUNCH_SAMPLES


class KernelResolve:
    """The film's pixel images, coverage and object ids in drjit memory, written band by band from the shaded
    samples of a :class:`adsref.backends.drjit_samples.SampleKernel`."""

    def __init__(self, kernel, rs, layers: bool, tri_object: np.ndarray):
        dr, L = kernel.dr, kernel.L
        self.kernel, self.dr, self.L = kernel, dr, L
        self.k, self.width, self.height = rs.ssaa, rs.width, rs.height
        n = rs.width * rs.height
        self.images = kernel.images(n, layers)
        self.coverage = dr.zeros(L.Float, n)
        self.object_id = dr.zeros(L.Int32, n)
        self.background = tuple(float(c) for c in rs.background)
        # the object of each raster triangle, and -1 at index R for the background (as Film.obj_of)
        self.obj_of = L.Int32(np.append(tri_object, -1).astype(np.int32))
        self.R = len(tri_object)
        self.unevaluated = 0   # samples of the bands recorded since the last evaluation

    def shaded(self, samples: list) -> list:
        """The band's samples, their shading recorded (run with the filter, by :meth:`resolve`)."""
        self.kernel.flush()
        return samples

    def resolve(self, band: tuple[int, int], vis: np.ndarray, samples: list) -> None:
        """Box-filter the band's sample rows ``band`` (multiples of k), their visibility buffer ``vis`` and shaded
        ``samples`` (the kernel's images of the band) into the film's pixels; the bands recorded are evaluated
        together once they hold :data:`LAUNCH_SAMPLES` samples, which bounds the sample buffers alive at once."""
        dr, L, k = self.dr, self.L, self.k
        r0, r1 = band
        w, W = self.width, self.width * k
        n_px = (r1 - r0) // k * w
        if n_px == 0:
            return
        tri = L.Int32(np.ascontiguousarray(vis, dtype=np.int32).ravel())
        p = dr.arange(L.Int32, n_px)
        prow = floor_divide(dr, p, dr.opaque(L.Int32, w))
        first = prow * dr.opaque(L.Int32, k * W) + (p - prow * dr.opaque(L.Int32, w)) * k   # the block's first sample
        D = L.Float64
        sums = [[D(0.0)] * 3 for _ in samples]
        count = D(0.0)
        lo = hi = None
        for a in range(k):
            for b in range(k):
                idx = first + (a * W + b)
                t = dr.gather(L.Int32, tri, idx)
                covered = t >= 0
                count += dr.select(covered, 1.0, 0.0)
                obj = dr.gather(L.Int32, self.obj_of, dr.select(covered, t, self.R))
                lo = obj if lo is None else dr.minimum(lo, obj)
                hi = obj if hi is None else dr.maximum(hi, obj)
                for m, buf in enumerate(samples):
                    for c in range(3):
                        v = dr.gather(L.Float, buf, idx * 3 + c)
                        if m == 0 and self.background[c] != 0.0:   # the background fills uncovered samples
                            v = dr.select(covered, v, self.background[c])
                        sums[m][c] = sums[m][c] + D(v)
        blocks = dr.opaque(D, k * k)
        target = L.UInt32(p) + dr.opaque(L.UInt32, r0 // k * w)
        for img, s in zip(self.images, sums):
            dr.scatter(img, L.Array3f(*(L.Float(x / blocks) for x in s)), target)
        dr.scatter(self.coverage, L.Float(count / blocks), target)
        dr.scatter(self.object_id, dr.select(lo == hi, lo, -2), target)
        self.unevaluated += (r1 - r0) * W
        if self.unevaluated >= LAUNCH_SAMPLES:   # bounds the recorded bands' sample buffers held at once
            dr.eval(self.images, self.coverage, self.object_id)
            self.unevaluated = 0

    def collect(self) -> tuple[list[np.ndarray], np.ndarray, np.ndarray, int]:
        """``(images, coverage, object_id, non-finite samples)`` as numpy (views of drjit's memory)."""
        images, bad = self.kernel.finish(self.images)
        return images, self.coverage.numpy(), self.object_id.numpy(), bad
