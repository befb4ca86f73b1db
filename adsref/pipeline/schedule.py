"""Band scheduling: the image is rendered in bands of rows (raster -> shade -> resolve), on a thread pool.

A band bounds the z-buffer and span buffers (:data:`BAND_SAMPLES`).  With a backend whose ``shade`` may run on
worker threads (numpy releases the GIL in its array loops) each band runs whole on a worker, a few bands per
worker so the threads share the work evenly; with the drjit kernel, bands are rasterized on workers and shaded
(recorded) on the calling thread in band order, the kernel itself running on drjit's pool of every core.
"""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from time import perf_counter
from typing import Callable

import numpy as np

from adsref.backends.runtime import KERNELS
from adsref.pipeline.film import Film
from adsref.pipeline.raster import Spans, Triangles, rasterize_spans

BAND_SAMPLES = 1 << 21   # samples rasterized at once (bounds the z-buffer and band buffers)
BANDS_PER_WORKER = 2


def thread_count() -> int:
    """Worker threads for bands: ``ADSREF_THREADS`` if set, else the CPUs this process may use."""
    env = os.environ.get("ADSREF_THREADS")
    if env:
        return max(1, int(env))
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


def plan_bands(W: int, H: int, k: int, workers: int, threaded: bool) -> tuple[list[tuple[int, int]], int]:
    """``(bands, workers)``: row ranges (multiples of ``k`` rows) and the threads to run them on."""
    band_rows = max(k, (BAND_SAMPLES // W) // k * k)
    if not threaded:   # threads only rasterize: worth it for several bands
        workers = min(workers, -(-H // band_rows))
    elif workers > 1:
        band_rows = max(k, min(band_rows, -(-H // (BANDS_PER_WORKER * workers * k)) * k))
    return [(r0, min(H, r0 + band_rows)) for r0 in range(0, H, band_rows)], workers


@dataclass
class Rastered:
    band: tuple[int, int]
    vis: object                # (rows * W,) int32 visible raster triangle per sample, -1 background: numpy, or
                               # the span solver's own array where the shading reads those (device_visibility)
    spans: Spans | None
    seconds: float


class BandWorker:
    """The three stages of one band, for :func:`run`."""

    def __init__(self, tris: Triangles, W: int, H: int, film: Film, shading, span_solver):
        self.tris, self.W, self.H, self.film = tris, W, H, film
        self.shading, self.span_solver = shading, span_solver

    def raster(self, band: tuple[int, int]) -> Rastered:
        t = perf_counter()
        if self.span_solver is not None and self.shading.device_visibility:   # kernel to kernel: no host copy
            vis, spans = self.span_solver.visibility(*band, self.W, self.tris.perspective, on_device=True), None
        else:
            vis, spans = rasterize_spans(self.tris, self.W, self.H, band, with_spans=self.shading.needs_spans,
                                         solver=self.span_solver)
            vis = vis.ravel()
        return Rastered(band, vis, spans, perf_counter() - t)

    def shade_and_resolve(self, r: Rastered) -> tuple[float, float, float]:
        """``(raster, shade, resolve)`` seconds of the band."""
        t = perf_counter()
        film, W = self.film, self.W
        if film.fused:   # the samples shaded inside the film's filter (drjit): one stage, counted as shading
            film.resolve(r.band, r.vis)
            return r.seconds, perf_counter() - t, 0.0
        targets = film.targets(self.shading, r.band)
        offset = 0 if film.k == 1 else r.band[0] * W
        self.shading.shade(r.vis, r.spans, r.band[0] * W, W, targets, offset)
        samples = film.shaded(self.shading, targets) if film.k > 1 else None   # the band's samples, for the filter
        t_shade = perf_counter() - t
        t = perf_counter()
        film.resolve(r.band, r.vis, samples)
        return r.seconds, t_shade, perf_counter() - t

    def shade_and_resolve_locked(self, r: Rastered) -> tuple[float, float, float]:
        """:meth:`shade_and_resolve` holding :data:`adsref.backends.runtime.KERNELS` (the kernel backends)."""
        with KERNELS:
            return self.shade_and_resolve(r)

    def whole(self, band: tuple[int, int]) -> tuple[float, float, float]:
        return self.shade_and_resolve(self.raster(band))


def run(worker: BandWorker, progress: Callable[[int, int], None] | None = None) -> tuple[dict[str, float], int]:
    """Every band through raster, shade and resolve: ``(times, threads)``, the stage times summed over the
    ``threads`` band threads (CPU-summed: with several threads they can add up to more than the wall-clock
    time, and the drjit kernel's own pool is not counted)."""
    k = worker.film.k
    bands, workers = plan_bands(worker.W, worker.H, k, thread_count(), worker.shading.threaded)
    totals = np.zeros(3)
    with ThreadPoolExecutor(max_workers=workers) as pool:
        if worker.shading.threaded:
            jobs = pool.map(worker.whole, bands) if workers > 1 and len(bands) > 1 else map(worker.whole, bands)
        else:   # shading recorded here, in band order; drjit's kernels from one thread at a time (KERNELS)
            rastered = pool.map(worker.raster, bands) if workers > 1 else map(worker.raster, bands)
            jobs = map(worker.shade_and_resolve_locked, rastered)
        for done, seconds in enumerate(jobs, start=1):
            totals += seconds
            if progress is not None:
                progress(done, len(bands))
    return dict(zip(("raster", "shade", "resolve"), totals.tolist())), workers
