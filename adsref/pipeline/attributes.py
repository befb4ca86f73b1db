"""Per-triangle attribute planes: vertex attributes interpolated across raster triangles in screen space.

With perspective, ``attr / w`` is affine in screen space: per raster triangle and attribute, a plane
``num(x, y) = a (x - X0) + b (y - Y0) + c`` holds ``attr / w`` and one more plane the denominator ``1 / w``, so
``attr = num / den`` is perspective-correct (OpenGL's rule); with ``interpolation = "screen"`` (the lecture's
scanline rule) or an orthographic camera the attributes themselves are affine and the denominator is 1.
Clipped pieces take their vertices' values from the parent triangle through their barycentrics.
"""

from __future__ import annotations

import dataclasses
import functools
from dataclasses import dataclass

import numpy as np

import adsref.pipeline.raster.equations as eq
from adsref.backends.arrays import NUMPY
from adsref.geometry.world import Geometry
from adsref.pipeline.raster import Fragments, Triangles, attribute_planes, plane_origin


@dataclass(frozen=True)
class Rotated:
    """Per-vertex vectors ``values`` (V, 3) turned by ``matrix`` (3, 3), ``matrix @ v`` (normals into the camera's
    frame), as a :func:`vertex_planes` block: the setup backend turns them as it builds the planes."""

    values: np.ndarray
    matrix: np.ndarray

    @property
    def shape(self) -> tuple[int, int]:
        return self.values.shape

    def apply(self) -> np.ndarray:
        """``M v`` per vertex, ``v_0 M_k0 + v_1 M_k1 + v_2 M_k2`` (no BLAS, see :func:`transform`;
        :func:`adsref.pipeline.raster.equations.linear_row`)."""
        v, M = np.asarray(self.values, dtype=np.float64), self.matrix   # float64, as the kernel turns them
        out = np.empty(v.shape)
        for k in range(3):
            out[:, k] = eq.linear_row(NUMPY, v[:, 0], v[:, 1], v[:, 2], M[k])
        return out


def face_normals(tris: Triangles, geo: Geometry, rotation: np.ndarray, two_sided: bool,
                 dtype=np.float64) -> np.ndarray:
    """Each raster triangle's own unit normal (R, 3) ``dtype`` in the camera's frame: its parent face's normal turned
    by ``rotation`` in float64 (``M n``, :class:`Rotated`), negated on back faces of two-sided scenes; the
    fallback where interpolated normals cancel.  :func:`adsref.backends.drjit_setup.face_normals` computes the
    same floats."""
    fn = Rotated(geo.face_normals[tris.parent], rotation).apply()   # no BLAS: see raster.transform
    if two_sided:
        fn = fn * np.where(tris.back, -1.0, 1.0)[:, None]
    return fn.astype(dtype, copy=False)


def piece_weights(tris: Triangles, screen_space: bool) -> np.ndarray:
    """The barycentrics (P, 3, 3) of clipped pieces' vertices in their parent by which attributes are carried over:
    clip-space ones, or for screen-space interpolation of a perspective image the screen-space ones
    ``b_i w_i / sum_j b_j w_j`` (a clip-space point with barycentrics ``b`` projects there)."""
    bary = tris.piece_bary
    if screen_space and len(bary) and np.all(tris.piece_w > 0):
        bw = bary * tris.piece_w[:, None, :]
        bary = bw / bw.sum(axis=2, keepdims=True)
    return bary


def raster_values(tris: Triangles, geo: Geometry, per_vertex, screen_space: bool) -> np.ndarray:
    """Per raster-triangle vertex values (R, 3, K) of a per-vertex attribute (V, K) (or :class:`Rotated`).

    Clipped pieces interpolate the parent's values at their barycentrics (:func:`piece_weights`),
    ``sum_j b_ij v_j`` summed in vertex order, as the drjit setup sums them.
    """
    if isinstance(per_vertex, Rotated):
        per_vertex = per_vertex.apply()
    vals = per_vertex[geo.faces[tris.parent]]
    nd = tris.n_direct
    if nd < len(tris):
        b = piece_weights(tris, screen_space)[:, :, :, None]
        v = vals[nd:]
        vals[nd:] = eq.interpolated_plane([[b[:, :, j] for j in range(3)]], [v[:, None, j] for j in range(3)])[0]
    return vals


def vertex_planes(tris: Triangles, geo: Geometry, blocks: list, perspective: bool, screen_space: bool,
                  dtype=np.float32) -> np.ndarray:
    """The numpy reference of the planes' table (R, K + 1, 3) ``dtype`` (:func:`adsref.pipeline.raster.attribute_planes`)
    of per-vertex ``blocks``: ``(front (V, K_b), back or None)``, back faces taking ``back``; ``(None, None)`` is the
    view depth ``tris.z``.  :func:`adsref.backends.drjit_setup.vertex_planes` computes the same floats."""
    parts = []
    for front, back in blocks:
        if front is None:
            parts.append(tris.z[:, :, None])
            continue
        vals = raster_values(tris, geo, front, screen_space)
        if back is not None:
            vals[tris.back] = raster_values(tris, geo, back, screen_space)[tris.back]
        parts.append(vals)
    values = np.concatenate(parts, axis=2) if parts else np.zeros((len(tris), 3, 0))
    return attribute_planes(tris, values, perspective, dtype)


@dataclass
class AttributePlanes:
    """The planes of one render: ``table`` (R, K + 1, 3 [a, b, c]) float32, the last plane the denominator;
    ``slots`` the plane range of each named attribute; ``X0``, ``Y0`` each triangle's reference point."""

    table: np.ndarray | None
    slots: dict[str, slice]
    perspective: bool
    X0: np.ndarray
    Y0: np.ndarray

    @functools.cached_property
    def abc(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``a``, ``b``, ``c``, each (K + 1, R): the layout :meth:`interpolate` gathers from."""
        return tuple(np.ascontiguousarray(self.table[:, :, c].T) for c in range(3))

    def interpolate(self, frag: Fragments) -> np.ndarray:
        """The planes at the samples: (K + 1, N) numerators, the last row the denominator.

        Per span, the plane is evaluated at the first sample; per sample, ``a * offset`` is added (exact column
        offsets), in float32.
        """
        a_all, b_all, c_all = self.abc
        t = frag.tri
        a = np.take(a_all, t, axis=1)                # (K + 1, S)
        v0 = np.take(b_all, t, axis=1)
        v0 *= frag.row.astype(np.float32) + np.float32(0.5) - np.take(self.Y0, t)
        v0 += np.take(c_all, t, axis=1)
        v0 += a * (frag.col.astype(np.float32) + np.float32(0.5) - np.take(self.X0, t))
        num = frag.per_sample(v0)
        num += frag.per_sample(a) * frag.offset
        return num

    def without_table(self) -> "AttributePlanes":
        """The record without its table (a new one; this one is unchanged), for holders of the planes once a
        kernel has uploaded the table: its layout (``slots``, origins) stays readable."""
        return dataclasses.replace(self, table=None)

    def attribute(self, num: np.ndarray, name: str) -> np.ndarray:
        """Attribute ``name`` (K, N) from interpolated planes ``num``: divided by the denominator with perspective."""
        vals = num[self.slots[name]]
        return vals / num[-1] if self.perspective else vals


def build_planes(tris: Triangles, geo: Geometry, attrs: list[tuple[str, np.ndarray, np.ndarray | None]],
                 perspective: bool, screen_space: bool) -> AttributePlanes:
    """Planes of the attributes ``attrs``: ``(name, front values (V, K), back values or None)`` per vertex, or
    ``("depth", None, None)`` for the view depth (orthographic); back faces of two-sided scenes take the back
    values (flipped normals, back-lit colours)."""
    blocks, slots, col = [], {}, 0
    for name, front, back in attrs:
        blocks.append((None, None) if name == "depth" else (front, back if back is not None and np.any(tris.back)
                                                            else None))
        width = 1 if name == "depth" else front.shape[1]
        slots[name] = slice(col, col + width)
        col += width
    build = tris.plane_builder or vertex_planes           # the setup's backend builds them (the same floats)
    X0, Y0 = (a.astype(np.float32) for a in plane_origin(tris))
    return AttributePlanes(build(tris, geo, blocks, perspective, screen_space), slots, perspective, X0, Y0)
