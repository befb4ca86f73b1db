"""Occlusion rays: an Embree BVH of every scene triangle, and ray origins that do not hit their own surface.

Embree (through the ``embreex`` wheel) builds the BVH and answers occlusion
queries ("is anything between t = 0 and t = tfar?") in float32.  The
triangles are given in the renderer's camera frame (eye at the origin), so a
scene far from the world origin keeps float32's precision.  Every triangle
occludes, front or back, culled or not (as in Mitsuba: shapes block shadow rays
from both sides).
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor

import numpy as np
from embreex import rtcore_scene
from embreex.mesh_construction import TriangleMesh

from adsref.backends.arrays import NUMPY
from adsref.shadows.bounds import ObjectBounds

# Wachter & Binder, "A Fast and Robust Method for Avoiding Self-Intersection", Ray Tracing Gems (2019), ch. 6:
# the origin moves int_scale() = 256 float32 ulps along the geometric normal; near zero, where ulps vanish, by
# float_scale() = 1/65536 (below origin() = 1/32).  Those two are lengths for a scene of size ~1; here they are
# scaled by the scene's bounding radius, so a scene at 1e-6 scale gets the same relative offsets.
INT_SCALE = 256.0
FLOAT_SCALE = 1.0 / 65536.0
ORIGIN = 1.0 / 32.0
RAY_CHUNK = 1 << 20      # rays per Embree call (bounds the float32 ray buffers)
PARALLEL_RAYS = 1 << 15  # fewer rays are traced in one call (a thread hand-off costs more than they do)


class OcclusionScene:
    """The BVH of triangles ``vertices[faces]`` (float64 (V, 3), (F, 3)), in the frame the rays are given in."""

    def __init__(self, vertices: np.ndarray, faces: np.ndarray, scale: float, face_object: np.ndarray | None = None):
        self.scale = float(scale) if scale > 0 else 1.0   # the scene's bounding radius: the offsets' length unit
        self.empty = len(faces) == 0
        self.source: tuple = ()                            # what the BVH was built from (set by its cache)
        # per-object bounds: rays that provably hit nothing are answered without Embree (adsref.shadows.bounds)
        self.bounds = ObjectBounds(np.asarray(vertices, np.float64), faces, face_object) \
            if face_object is not None and not self.empty else None
        if not self.empty:
            self.scene = rtcore_scene.EmbreeScene()
            tri = np.ascontiguousarray(vertices[faces], dtype=np.float32)
            self.mesh = TriangleMesh(self.scene, tri)   # kept alive with the scene

    def occluded(self, origins: np.ndarray, directions: np.ndarray, tfar: np.ndarray, threads: int = 1) -> np.ndarray:
        """Bool (N,): True where a triangle lies on ``origin + t direction`` for ``0 < t < tfar``.

        ``origins``, ``directions`` (N, 3) float32, ``directions`` unit length, ``tfar`` (N,) (``inf``: no end).
        ``threads > 1`` splits the rays into that many calls on as many threads (Embree's ``run`` releases the
        GIL); for callers on one thread (the drjit kernel), not for the numpy shader's band threads.
        """
        n = len(origins)
        if np.shape(directions) != (n, 3) or np.shape(origins) != (n, 3) or np.shape(tfar) != (n,):
            raise ValueError(f"rays: origins {np.shape(origins)}, directions {np.shape(directions)} and tfar "
                             f"{np.shape(tfar)} must be (N, 3), (N, 3) and (N,)")   # Embree reads N of each
        out = np.zeros(n, dtype=bool)
        if self.empty or n == 0:
            return out
        step = RAY_CHUNK if threads <= 1 or n < PARALLEL_RAYS else min(RAY_CHUNK, -(-n // threads))
        pieces = [(s, min(n, s + step)) for s in range(0, n, step)]
        trace = lambda se: self._trace(origins, directions, tfar, out, *se)  # noqa: E731
        if len(pieces) == 1:
            trace(pieces[0])
        else:
            list(thread_pool(threads).map(trace, pieces))
        return out

    def occluded_culled(self, origins: np.ndarray, directions: np.ndarray, tfar: np.ndarray,
                        threads: int = 1, own: np.ndarray | None = None,
                        outward: np.ndarray | None = None) -> np.ndarray:
        """:meth:`occluded`, Embree asked only about the rays that :attr:`bounds` says may hit something but need
        not (``own``, ``outward``: each ray's object and whether it leaves through the front of its own face, as
        :meth:`adsref.shadows.bounds.ObjectBounds.may_hit` reads them; ``must_hit``: certainly occluded)."""
        if self.bounds is None or not self.bounds.objects or self.empty or len(origins) == 0:
            return self.occluded(origins, directions, tfar, threads)
        with np.errstate(invalid="ignore", over="ignore"):
            rows = [np.ascontiguousarray(a.T, dtype=np.float64) for a in (origins, directions)]   # (3, N) rows
            far = np.asarray(tfar, np.float64)
            may = self.bounds.may_hit(*rows, far, NUMPY, own, outward)
            must = self.bounds.must_hit(*rows, far, NUMPY)
        out = np.zeros(len(origins), dtype=bool)
        if must is not None:   # through a convex object's inscribed ball: occluded, no need to ask Embree
            out[must] = True
            may &= ~must
        sel = np.flatnonzero(may)
        out[sel] = self.occluded(origins[sel], directions[sel], np.asarray(tfar)[sel], threads)
        return out

    def _trace(self, origins, directions, tfar, out, s: int, e: int) -> None:
        big = np.float32(np.finfo(np.float32).max)
        dist = tfar[s:e]
        if dist.dtype != np.float32 or not np.all(dist <= big):
            dist = np.minimum(np.asarray(dist, dtype=np.float64), big).astype(np.float32)
        hit = self.scene.run(np.ascontiguousarray(origins[s:e], dtype=np.float32),
                             np.ascontiguousarray(directions[s:e], dtype=np.float32),
                             dists=np.ascontiguousarray(dist), query="OCCLUDED")
        out[s:e] = hit != -1


_POOLS: dict[int, ThreadPoolExecutor] = {}


def thread_pool(threads: int) -> ThreadPoolExecutor:
    """One long-lived pool per thread count (starting threads per call would cost more than small traces)."""
    if threads not in _POOLS:
        _POOLS[threads] = ThreadPoolExecutor(threads, thread_name_prefix="adsref-rays")
    return _POOLS[threads]


def offset_origins(P: np.ndarray, ng: np.ndarray, scale: float) -> np.ndarray:
    """Ray origins (N, 3) float32 off the surface at ``P`` (3, N) along ``ng`` (3, N), the unit geometric normal
    turned to the side the ray leaves on: :func:`offset_ray` on numpy.

    ``P`` may be float64: it is rounded to float32 (half an ulp) before the
    256-ulp step, so the step dominates the rounding.
    """
    p = np.asarray(P, dtype=np.float32)               # (3, N): component rows, the fast layout for numpy
    n = np.asarray(ng, dtype=np.float32)
    return np.ascontiguousarray(offset_ray(NUMPY, p, n, scale).T)


def offset_ray(ops, p, n, scale: float):
    """Wachter & Binder's ``offset_ray`` (Ray Tracing Gems, ch. 6), per component of float32 ``p`` and the unit
    normal ``n`` (arrays of any shape, elementwise; ``ops``: :mod:`adsref.backends.arrays`):

    ``p' = int_as_float(float_as_int(p) + s int(256 n))``, ``s = -1`` where ``p``'s sign bit is set, else 1
    (the step goes towards larger ``|p|`` along ``n``); ``p' = p + n / 65536`` where ``|p| < 1/32`` (ulps
    vanish near zero; -0 lies there).  Lengths are times ``scale`` (the scene's radius).
    """
    bits = ops.float_as_int(p)
    step = ops.int32(n * INT_SCALE)                    # truncated towards zero, as the paper's (int) cast
    sign = bits >> 31                                  # arithmetic shift: -1 where the sign bit is set, else 0
    stepped = ops.int_as_float(((step ^ sign) - sign) + bits)   # (step ^ -1) + 1 = -step
    near = ops.abs(p) < ops.const(float(np.float32(ORIGIN * scale)), p)
    return ops.select(near, p + ops.const(float(np.float32(FLOAT_SCALE * scale)), p) * n, stepped)
