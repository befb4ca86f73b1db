"""The resolve stage of a supersampled render (``ssaa = k > 1``) as a drjit kernel, next to the numpy one in
:class:`adsref.pipeline.film.Film`.

``ssaa = k`` samples a k x k grid in each pixel and averages it with a box filter (as Mitsuba's
``box`` rfilter): ``pixel = (1 / k^2) sum_{a, b < k} sample(k i + a, k j + b)``.  With the drjit sample kernels,
a band's shaded samples stay in drjit's memory; this kernel runs over the band's pixels, gathers each pixel's
k^2 samples (and their visibility-buffer entries) and writes the pixel's colour, coverage and object id, so the
samples are never copied to numpy and never filtered by numpy's strided passes.  Where the sample kernel's
shading has no step on the host (no shadows: :attr:`SampleKernel.shades_anywhere`), the resolve is *fused*: the
pixels that see anything are compressed, and the loop over each one's samples shades them (the same
``SampleKernel.values`` expressions) instead of reading them, so no band of samples is ever stored (at ssaa 4
that is 48 bytes a sample of images written, read and zeroed that are not).

The arithmetic is numpy's :func:`adsref.pipeline.film.box_filter` exactly: float32 samples summed in float64 in
the same order (rows of the block, then columns), divided by ``k^2`` in float64 (a division, as numpy's), rounded to float32.  The
background colour fills uncovered samples of the rgb image before the sum; the coverage is the covered share of
the samples; the object id is the object all samples see, -1 for none, -2 where they see several.
tests/test_ssaa_resolve.py holds the two to bit-equality on the same samples.
"""

from __future__ import annotations

import numpy as np

from adsref.backends.drjit_raster import device_ints, floor_divide

LAUNCH_SAMPLES = 1 << 22   # samples recorded into one launch (bounds its index and id buffers)


class KernelResolve:
    """The film's pixel images, coverage and object ids in drjit memory, written band by band from the shaded
    samples of a :class:`adsref.backends.drjit_samples.SampleKernel`."""

    def __init__(self, kernel, rs, layers: bool, tri_object: np.ndarray):
        dr, L = kernel.dr, kernel.L
        self.kernel, self.dr, self.L = kernel, dr, L
        self.k, self.width, self.height = rs.ssaa, rs.width, rs.height
        n = rs.width * rs.height
        self.background = tuple(float(c) for c in rs.background)
        # what a pixel that sees nothing holds (a fused resolve writes only the others): the background, no
        # layer, coverage 0, object -1
        self.images = kernel.images(n, layers)
        if any(self.background):
            self.images[0] = dr.tile(L.Float(self.background), n)
        self.coverage = dr.zeros(L.Float, n)
        self.object_id = dr.full(L.Int32, -1, n)
        # the object of each raster triangle, and -1 at index R for the background (as Film.obj_of)
        self.obj_of = L.Int32(np.append(tri_object, -1).astype(np.int32))
        self.R = len(tri_object)
        self.unevaluated = 0   # samples of the bands recorded since the last evaluation
        # whether the kernel's shading can run inside the filter (no host step: shadows' rays and maps)
        self.fused = kernel.shades_anywhere

    def shaded(self, samples: list) -> list:
        """The band's samples, their shading recorded (run with the filter, by :meth:`resolve`)."""
        self.kernel.flush()
        return samples

    def resolve(self, band: tuple[int, int], vis, samples: list | None = None) -> None:
        """Box-filter the band's sample rows ``band`` (multiples of k), their visibility buffer ``vis`` (numpy or
        the span kernel's drjit Int32) and shaded
        ``samples`` (the kernel's images of the band) into the film's pixels; with ``samples`` None (where
        :attr:`fused`), each sample is shaded here, inside the filter's loop, and never stored.  The bands
        recorded are evaluated together once they hold :data:`LAUNCH_SAMPLES` samples, which bounds the buffers
        alive at once.

        One kernel over the band's pixels, a loop (drjit's symbolic loop, so
        any k costs one trace) over each pixel's k x k samples in the box
        filter's order.
        """
        dr, L, k = self.dr, self.L, self.k
        r0, r1 = band
        w, W = self.width, self.width * k
        n_px = (r1 - r0) // k * w
        if n_px == 0:
            return
        tri = device_ints(dr, L, vis)
        I32, D = L.Int32, L.Float64
        fused = samples is None

        def block(p):   # pixel p's first sample in the band, and its image sample row and column
            prow = floor_divide(dr, p, dr.opaque(I32, w))
            pcol = p - prow * dr.opaque(I32, w)
            return prow * dr.opaque(I32, k * W) + pcol * k, prow * k + dr.opaque(I32, r0), pcol * k

        p = dr.arange(I32, n_px)
        if fused:   # only pixels that see something are shaded: the rest keep the background the film starts with
            p = dr.compress(self._seen(tri, *block(p)[:1], W))
            n_px = dr.width(p)
            if n_px == 0:
                return
            p = I32(p)
        first, row0, col0 = block(p)
        n_img = len(self.images)
        kernel, background, R = self.kernel, self.background, dr.opaque(I32, self.R)

        def step(a, b, count, lo, hi, sums):
            idx = first + a * dr.opaque(I32, W) + b
            t = dr.gather(I32, tri, idx)
            covered = t >= 0
            obj = dr.gather(I32, self.obj_of, dr.select(covered, t, R))
            if fused:   # shaded here: uncovered samples (shaded at triangle 0) count as the zeros numpy leaves
                values = kernel.values(kernel.samples(L.UInt32(dr.select(covered, t, 0)), row0 + a, col0 + b))
                kernel.count_nonfinite(values[0], covered)
                values = [[dr.select(covered, v, 0.0) for v in img] for img in values[:n_img]]
            else:
                values = [[dr.gather(L.Float, buf, L.UInt32(idx) * 3 + c) for c in range(3)] for buf in samples]
            sums = [[total + D(dr.select(covered, v, background[c]) if m == 0 and background[c] != 0.0 else v)
                     for c, (total, v) in enumerate(zip(sums[m], values[m]))] for m in range(n_img)]
            return count + dr.select(covered, 1.0, 0.0), dr.minimum(lo, obj), dr.maximum(hi, obj), sums

        zero64 = dr.zeros(D, n_px)
        count, lo, hi, sums = self._over_block(step, (zero64, dr.full(I32, np.iinfo(np.int32).max, n_px),
                                                      dr.full(I32, np.iinfo(np.int32).min, n_px),
                                                      [[zero64] * 3 for _ in range(n_img)]))
        blocks = dr.opaque(D, k * k)
        target = L.UInt32(p) + dr.opaque(L.UInt32, r0 // k * w)
        for img, s in zip(self.images, sums):
            dr.scatter(img, L.Array3f(*(L.Float(x / blocks) for x in s)), target)
        dr.scatter(self.coverage, L.Float(count / blocks), target)
        dr.scatter(self.object_id, dr.select(lo == hi, lo, -2), target)
        self.unevaluated += (r1 - r0) * W
        if self.unevaluated >= LAUNCH_SAMPLES:   # bounds the recorded bands' buffers held at once
            dr.eval(self.images, self.coverage, self.object_id)
            self.unevaluated = 0

    def _seen(self, tri, first, W: int):
        """Whether any of each pixel's k x k samples (from sample ``first``) sees a triangle."""
        dr, L = self.dr, self.L

        def step(a, b, seen):
            return (seen | (dr.gather(L.Int32, tri, first + a * dr.opaque(L.Int32, W) + b) >= 0),)

        return self._over_block(step, (dr.zeros(L.Bool, dr.width(first)),))[0]

    def _over_block(self, step, state: tuple) -> tuple:
        """``state`` (a tuple of per-pixel drjit values) after ``state = step(a, b, *state)`` for each sample
        ``(a, b)`` of the k x k block, row by row (the box filter's order), as one drjit symbolic loop: one trace
        of ``step`` for any k."""
        dr, k = self.dr, self.k

        def body(a, b, *rest):
            rest = step(a, b, *rest)
            b = b + 1
            wrap = b == k
            return (dr.select(wrap, a + 1, a), dr.select(wrap, 0, b), *rest)

        zero = dr.zeros(self.L.Int32, dr.width(state[0]))
        return dr.while_loop((zero, zero, *state), lambda a, *_: a < k, body)[2:]

    def collect(self) -> tuple[list[np.ndarray], np.ndarray, np.ndarray, int]:
        """``(images, coverage, object_id, non-finite samples)`` as numpy (views of drjit's memory)."""
        images, bad = self.kernel.finish(self.images)
        return images, self.coverage.numpy(), self.object_id.numpy(), bad
