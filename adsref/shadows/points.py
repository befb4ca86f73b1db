"""The points a shadow query is about: the renderer's shaded points (Phong samples, Gouraud vertices, flat
centroids) with their normals, in the :class:`~adsref.shadows.visibility.ShadowCaster`'s frame."""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Callable

import numpy as np

from adsref.geometry.vectors import dot


@dataclass
class ShadedPoints:
    """The points a visibility query is about, in the caster's frame: positions ``P`` (3, N) (any float dtype; they
    decide which points need a ray), shading normals ``n`` (3, N), and, gathered only for the points that need a
    ray, their unit geometric normals ``ng_table[:, ng_index]`` (``ng_index`` None: ``ng_table`` is (3, N)) and,
    where ``precise`` is given, float64 positions ``precise(indices)`` for the ray origins.  ``keys`` name the
    points for the jitter of sampled lights (:func:`adsref.shadows.visibility.jitter`): a Phong sample's index in
    the image, so that its shadow samples do not depend on the bands and threads that render it (None: the
    points' order, for world points queried all at once)."""

    P: np.ndarray
    n: np.ndarray
    ng_table: np.ndarray
    ng_index: np.ndarray | None = None
    precise: Callable[[np.ndarray], np.ndarray] | None = None
    plane_d: np.ndarray | None = None     # per ng_table column: ng . V0 of the triangle (rasterized points only)
    objects: np.ndarray | None = None     # per ng_table column: the triangle's object (rasterized points only)
    keys: np.ndarray | None = None        # (N,) each point's sample index in the image (sampled lights' jitter)

    def __len__(self) -> int:
        return self.P.shape[1]

    def geometric_normals(self, idx: np.ndarray) -> np.ndarray:
        """(3, M) float64 unit geometric normals of the points ``idx``."""
        return np.take(self.ng_table, self._columns(idx), axis=1).astype(np.float64, copy=False)

    def _columns(self, idx: np.ndarray) -> np.ndarray:
        """The ``ng_table`` (and ``plane_d``) columns of the points ``idx`` (the last lookup is reused)."""
        if self.ng_index is None:
            return idx
        cached = getattr(self, "_cols", None)
        if cached is None or cached[0] is not idx:
            self._cols = cached = (idx, self.ng_index[idx])
        return cached[1]

    def objects_of(self, idx: np.ndarray) -> np.ndarray | None:
        """The objects the points ``idx`` lie on (None where not given)."""
        return None if self.objects is None else np.take(self.objects, self._columns(idx))

    def positions(self, idx: np.ndarray, ng: np.ndarray) -> np.ndarray:
        """(3, M) float64 positions of the points ``idx`` (the precise ones where given), moved along their
        geometric normals ``ng`` onto their triangle's exact plane where ``plane_d`` is given: a rasterized
        sample lies on the plane of the *snapped* triangle (vertices at 1/256 pixel), up to ~1e-3 pixel
        footprints off the true one, which the ray origin's offset must not have to cover."""
        P = self.precise(idx) if self.precise is not None else self.P[:, idx].astype(np.float64)
        if self.plane_d is not None:
            P -= ng * (dot(ng, P) - np.take(self.plane_d, self._columns(idx)))
        return P




def world_visibility(caster, P: np.ndarray, n: np.ndarray):
    """Shadows at world points ``P`` (3, N) with normals ``n`` (flat: centroids and face normals; Gouraud: vertices
    and vertex normals, which also orient the ray origins): per light ``V`` or None; None without shadows."""
    if caster is None:
        return None
    nf = caster.to_frame(n, vectors=True)
    return caster.visibility(ShadedPoints(caster.to_frame(P), nf, nf))


class SampleShadows:
    """Shadows at Phong samples (the camera's frame): each raster triangle's plane (geometric normal ``n_g`` and
    ``n_g . V0``) and the ray origins' positions in the shading's precision (``geometry_precision``,
    :mod:`adsref.pipeline.precision`): float64 where the Phong shader shades a triangle in float64, else the
    float32 ones.  Either is moved onto the triangle's exact plane in float64 (:meth:`ShadedPoints.positions`),
    so what float32 leaves is tangential, a few ulps of ``|P|`` times the spread ``kappa <= 32`` the policy
    allows, a sub-pixel shift of the sample, while the origin's distance from the plane is the 256-ulp offset
    alone."""

    def __init__(self, ctx, inputs):
        geo, tris, frame, rotation = ctx.geo, ctx.tris, ctx.frame, inputs.rotation
        self.caster = ctx.shadows
        self.ng = np.ascontiguousarray((geo.face_normals[tris.parent] @ rotation.T).T)          # (3, R)
        V0 = (geo.vertices[geo.faces[tris.parent, 0]] - frame.eye) @ rotation.T
        self.plane_d = np.einsum("cr,rc->r", self.ng, V0)
        self.objects = geo.face_object[tris.parent] if geo.face_object is not None else None   # (R,)
        self.float64 = inputs.float64            # the Phong shader's float64 planes (None: all float32)
        self.precise = inputs.precise if inputs.precision == "auto" else None   # (R,) triangles in float64
        self.width = frame.width                 # samples a row: a sample's index is row * width + column

    @classmethod
    def of(cls, ctx, inputs) -> "SampleShadows | None":
        """Shadows at the samples of a Phong render (``inputs``: its :class:`adsref.shaders.phong.PhongInputs`),
        or None without shadows."""
        return cls(ctx, inputs) if ctx.shadows is not None else None

    def visibility(self, frag, P: np.ndarray, n: np.ndarray):
        """Per light ``V`` (N,) or None at the samples of ``frag`` (positions ``P``, shading normals ``n``)."""
        tri = frag.triangles()
        precise = None
        if self.float64 is not None:
            precise = functools.partial(self.float64.positions, frag) if self.precise is None else \
                functools.partial(self._positions, frag, P, tri)
        keys = frag.per_sample(frag.row.astype(np.int64) * self.width + frag.col) + frag.offset.astype(np.int64)
        return self.caster.visibility(ShadedPoints(P, n, self.ng, tri, precise, self.plane_d, self.objects, keys))

    def _positions(self, frag, P: np.ndarray, tri: np.ndarray, idx: np.ndarray) -> np.ndarray:
        """(3, M) float64 positions of the samples ``idx``: float64 on the precise triangles, float32 elsewhere."""
        out = P[:, idx].astype(np.float64)
        sel = np.flatnonzero(np.take(self.precise, tri[idx]))
        if len(sel):
            out[:, sel] = self.float64.positions(frag, idx[sel])
        return out
