"""The film: output images, coverage and object ids, and the resolve of samples into pixels.

``ssaa = k`` samples a k x k grid in each pixel and averages it with a box filter (as Mitsuba's
``box`` rfilter).  ``rgb`` averages background samples in; the layers average zeros there, so they sum to ``rgb``
on fully covered pixels.  With ``k = 1`` the shading backend writes straight into the output images; with
``k > 1`` a backend that keeps its samples (the drjit kernels) resolves them itself, with the same arithmetic
(:class:`adsref.backends.drjit_resolve.KernelResolve`; ``fused``: shading the samples inside its filter), else the
film box-filters numpy samples here.
"""

from __future__ import annotations

import functools
import warnings

import numpy as np

from adsref.scene.model import RenderSettings

LAYER_NAMES = ("ambient", "diffuse", "specular")


def box_filter(img: np.ndarray, k: int) -> np.ndarray:
    """Box filter: the mean of each k x k block of samples (Mitsuba's ``box`` rfilter)."""
    acc = img[0::k, 0::k].astype(np.float64)   # summed by strided slices: 7x faster than mean over (1, 3)
    for i in range(k):
        for j in range(k):
            if i or j:
                acc += img[i::k, j::k]
    acc /= k * k
    return acc.astype(np.float32)


class Film:
    """``images``: rgb then (with layers) ambient, diffuse, specular, each (h * w, 3) float32; ``coverage`` the
    fraction of samples covered; ``object_id`` the object seen (-1 background, -2 several under ssaa)."""

    def __init__(self, rs: RenderSettings, layers: bool, tri_object: np.ndarray, n_objects: int, shading):
        self.rs, self.k, self.layers = rs, rs.ssaa, layers
        self.W = rs.width * rs.ssaa
        n = rs.height * rs.width
        self.coverage = np.empty(n, dtype=np.float32)     # every band writes all its pixels of both
        self.object_id = np.empty(n, dtype=np.int16 if n_objects < 32767 else np.int32)
        self.single_object = n_objects == 1
        self.tri_object = tri_object
        n_out = 4 if layers else 1
        # k > 1: the backend's own resolve (its samples stay where it shaded them), or None: numpy's, here
        self.device = shading.resolver(rs, layers, tri_object) if self.k > 1 else None
        # the device resolve shades each pixel's samples inside its filter: no band of samples is ever stored
        self.fused = self.device is not None and self.device.fused
        # k = 1: the backend's own images (the kernel's are returned without a copy); else numpy, filtered into
        # (the device resolve's are its own, taken at collect)
        self.images = (shading.images(n, layers) if self.k == 1 else [] if self.device is not None else
                       [np.zeros((n, 3), np.float32) for _ in range(n_out)])
        # k = 1: coverage, object ids and mask made by the backend as it shades (the kernels), or None: here
        self.maps = (shading.film_maps(n, None if self.single_object else self.obj_of, self.object_id.dtype)
                     if self.k == 1 else None)
        self.mask: np.ndarray | None = None
        self.nonfinite = 0

    @functools.cached_property
    def obj_of(self) -> np.ndarray:
        """Each raster triangle's object, then -1: ``obj_of[vis]`` is a sample's object id (-1 for vis = -1)."""
        return np.append(self.tri_object, -1).astype(self.object_id.dtype)

    def shaded(self, shading, samples: list) -> list:
        """A supersampled band's ``samples``, shaded now: as numpy for the film's box filter, or run where they
        are for the backend's own resolve."""
        if self.device is not None:
            return self.device.shaded(samples)
        samples, bad = shading.finish(samples)
        self.nonfinite = max(self.nonfinite, bad)
        return samples

    def targets(self, shading, band: tuple[int, int]) -> list:
        """The images a band is shaded into: the output itself (k = 1), else the band's own samples."""
        return self.images if self.k == 1 else shading.images((band[1] - band[0]) * self.W, self.layers)

    def resolve(self, band: tuple[int, int], vis: np.ndarray, samples: list | None = None) -> None:
        """Coverage and object ids of the band; with ssaa, its shaded ``samples`` box-filtered into the images
        (:attr:`fused`: its samples shaded and filtered at once, from ``vis`` alone)."""
        if self.device is not None:
            self.device.resolve(band, vis, samples)
            return
        r0, r1 = band
        W, k = self.W, self.k
        if self.maps is not None:   # the backend's, at collect
            return
        if k == 1:
            np.greater_equal(vis, 0, out=self.coverage[r0 * W:r1 * W], casting="unsafe")
            if self.single_object:   # object 0 or background -1: min(vis, 0), 4x faster than the gather
                np.minimum(vis, 0, out=self.object_id[r0 * W:r1 * W], casting="unsafe")
            else:
                np.take(self.obj_of, vis, out=self.object_id[r0 * W:r1 * W])
            return
        o0, o1 = r0 // k * self.rs.width, r1 // k * self.rs.width
        self.coverage[o0:o1] = box_filter((vis >= 0).astype(np.float32).reshape(r1 - r0, W, 1), k).ravel()
        obj = np.take(self.obj_of, vis).reshape(r1 - r0, W)
        lo, hi = obj[0::k, 0::k].copy(), obj[0::k, 0::k].copy()   # per block by strided slices, as box_filter
        for i in range(k):
            for j in range(k):
                np.minimum(lo, obj[i::k, j::k], out=lo)
                np.maximum(hi, obj[i::k, j::k], out=hi)
        self.object_id[o0:o1] = np.where(lo == hi, lo, -2).ravel()   # -2: samples of several objects
        if any(self.rs.background):  # background fills the uncovered samples before filtering
            samples[0][vis < 0] = self.rs.background
        for img, band_img in zip(self.images, samples):
            img[o0:o1] = box_filter(band_img.reshape(r1 - r0, W, 3), k).reshape(-1, 3)

    def collect(self, shading) -> None:
        """Run what the backend still holds of the images (k = 1: the kernel's launches) and take them as numpy."""
        if self.k == 1:
            self.images, bad = shading.finish(self.images)
            self.nonfinite = max(self.nonfinite, bad)
            if self.maps is not None:
                self.coverage, self.object_id, self.mask = self.maps.collect()
        elif self.device is not None:
            self.images, coverage, object_id, bad = self.device.collect()
            self.coverage[:] = coverage
            self.object_id[:] = object_id
            self.nonfinite = max(self.nonfinite, bad)

    def finish(self, clamped_vertices: int = 0) -> int:
        """Clamp values beyond float32 (with a warning) and fill the background; returns how many pixels were
        clamped."""
        if clamped_vertices:
            warnings.warn(f"adsref: {clamped_vertices} vertex colours exceeded 1e37 (beyond float32 range once "
                          "interpolated) and were clamped", RuntimeWarning, stacklevel=3)
        overflow = 0
        if self.nonfinite:
            # a result beyond float32 (e.g. a 1e30 light 1e-9 from a surface): clamp to the largest float32, say so
            overflow = int(np.count_nonzero(~np.isfinite(self.images[0]).all(axis=-1)))
            for img in self.images:
                np.nan_to_num(img, copy=False, nan=0.0, posinf=np.finfo(np.float32).max, neginf=0.0)
            warnings.warn(f"adsref: {overflow} pixel values exceeded float32 and were clamped to its maximum "
                          f"({np.finfo(np.float32).max:.3g})", RuntimeWarning, stacklevel=3)
        if self.k == 1 and any(self.rs.background):
            self.images[0][self.coverage == 0] = self.rs.background
        return overflow

    def outputs(self) -> dict:
        """``rgb``, ``mask``, ``layers``, ``coverage``, ``object_id`` shaped (H, W[, 3])."""
        h, w = self.rs.height, self.rs.width
        cov = self.coverage.reshape(h, w)
        layers = {name: self.images[i + 1].reshape(h, w, 3) for i, name in enumerate(LAYER_NAMES)} if self.layers else {}
        mask = self.mask.reshape(h, w) if self.mask is not None else cov > 0
        return {"rgb": self.images[0].reshape(h, w, 3), "mask": mask, "layers": layers, "coverage": cov,
                "object_id": self.object_id.reshape(h, w)}
