"""Occlusion rays: an Embree BVH of every scene triangle, and ray origins that do not hit their own surface.

Embree (through the ``embreex`` wheel) builds the BVH and answers occlusion
queries ("is anything between t = 0 and t = tfar?") in float32.  The
triangles are given in the renderer's camera frame (eye at the origin), so a
scene far from the world origin keeps float32's precision.  Every triangle
occludes, front or back, culled or not (as in Mitsuba: shapes block shadow rays
from both sides).
"""

from __future__ import annotations

import numpy as np
from embreex import rtcore_scene
from embreex.mesh_construction import TriangleMesh

# Wachter & Binder, "A Fast and Robust Method for Avoiding Self-Intersection", Ray Tracing Gems (2019), ch. 6:
# the origin moves int_scale() = 256 float32 ulps along the geometric normal; near zero, where ulps vanish, by
# float_scale() = 1/65536 (below origin() = 1/32).  Those two are lengths for a scene of size ~1; here they are
# scaled by the scene's bounding radius, so a scene at 1e-6 scale gets the same relative offsets.
INT_SCALE = 256.0
FLOAT_SCALE = 1.0 / 65536.0
ORIGIN = 1.0 / 32.0
RAY_CHUNK = 1 << 20      # rays per Embree call (bounds the float32 ray buffers)


class OcclusionScene:
    """The BVH of triangles ``vertices[faces]`` (float64 (V, 3), (F, 3)), in the frame the rays are given in."""

    def __init__(self, vertices: np.ndarray, faces: np.ndarray, scale: float):
        self.scale = float(scale) if scale > 0 else 1.0   # the scene's bounding radius: the offsets' length unit
        self.empty = len(faces) == 0
        self.source: tuple = ()                            # what the BVH was built from (set by its cache)
        if not self.empty:
            self.scene = rtcore_scene.EmbreeScene()
            tri = np.ascontiguousarray(vertices[faces], dtype=np.float32)
            self.mesh = TriangleMesh(self.scene, tri)   # kept alive with the scene

    def occluded(self, origins: np.ndarray, directions: np.ndarray, tfar: np.ndarray) -> np.ndarray:
        """Bool (N,): True where a triangle lies on ``origin + t direction`` for ``0 < t < tfar``.

        ``origins``, ``directions`` (N, 3) float32, ``directions`` unit length, ``tfar`` (N,) (``inf``: no end).
        """
        n = len(origins)
        out = np.zeros(n, dtype=bool)
        if self.empty or n == 0:
            return out
        big = np.float32(np.finfo(np.float32).max)
        for s in range(0, n, RAY_CHUNK):
            e = min(n, s + RAY_CHUNK)
            dist = np.minimum(np.asarray(tfar[s:e], dtype=np.float64), big).astype(np.float32)
            hit = self.scene.run(np.ascontiguousarray(origins[s:e], dtype=np.float32),
                                 np.ascontiguousarray(directions[s:e], dtype=np.float32),
                                 dists=dist, query="OCCLUDED")
            out[s:e] = hit != -1
        return out


def offset_origins(P: np.ndarray, ng: np.ndarray, scale: float) -> np.ndarray:
    """Ray origins (N, 3) float32 off the surface at ``P`` (3, N) along ``ng`` (3, N), the unit geometric normal
    turned to the side the ray leaves on.

    Wachter & Binder (Ray Tracing Gems, ch. 6, ``offset_ray``): per component
    ``p_i = int_as_float(float_as_int(p) +- int(256 n))`` (the sign of ``p``),
    or ``p + n / 65536`` where ``|p| < 1/32``; lengths scaled by ``scale``
    (here the scene's radius).  ``P`` may be float64: it is rounded to float32
    (half an ulp) before the 256-ulp step, so the step dominates the rounding.
    """
    p = np.ascontiguousarray(P.T, dtype=np.float32)
    n = ng.T.astype(np.float32)
    of_i = (INT_SCALE * n).astype(np.int32)
    bits = p.view(np.int32)
    stepped = (bits + np.where(p < 0, -of_i, of_i)).view(np.float32)
    near_zero = np.abs(p) < np.float32(ORIGIN * scale)
    return np.where(near_zero, p + np.float32(FLOAT_SCALE * scale) * n, stepped)
