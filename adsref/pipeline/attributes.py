"""Per-triangle attribute planes: vertex attributes interpolated across raster triangles in screen space.

With perspective, ``attr / w`` is affine in screen space: per raster triangle and attribute, a plane
``num(x, y) = a (x - X0) + b (y - Y0) + c`` holds ``attr / w`` and one more plane the denominator ``1 / w``, so
``attr = num / den`` is perspective-correct (OpenGL's rule); with ``interpolation = "screen"`` (the lecture's
scanline rule) or an orthographic camera the attributes themselves are affine and the denominator is 1.
Clipped pieces take their vertices' values from the parent triangle through their barycentrics.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from adsref.geometry.world import Geometry
from adsref.pipeline.raster import Fragments, Triangles, attribute_planes, plane_origin


def raster_values(tris: Triangles, geo: Geometry, per_vertex: np.ndarray, screen_space: bool) -> np.ndarray:
    """Per raster-triangle vertex values (R, 3, K) of a per-vertex attribute (V, K).

    Clipped pieces interpolate the parent's values at their barycentrics; for screen-space interpolation of a
    perspective image, a clip-space point with barycentrics ``b`` projects to screen barycentrics
    ``b_i w_i / sum_j b_j w_j``.
    """
    vals = per_vertex[geo.faces[tris.parent]]
    nd = tris.n_direct
    if nd < len(tris):
        bary = tris.piece_bary
        if screen_space and np.all(tris.piece_w > 0):
            bw = bary * tris.piece_w[:, None, :]
            bary = bw / bw.sum(axis=2, keepdims=True)
        vals[nd:] = np.einsum("pij,pjk->pik", bary, vals[nd:])
    return vals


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
        if name == "depth":
            vals = tris.z[:, :, None]
        else:
            vals = raster_values(tris, geo, front, screen_space)
            if back is not None and np.any(tris.back):
                vals[tris.back] = raster_values(tris, geo, back, screen_space)[tris.back]
        blocks.append(vals)
        slots[name] = slice(col, col + vals.shape[2])
        col += vals.shape[2]
    values = np.concatenate(blocks, axis=2) if blocks else np.zeros((len(tris), 3, 0))
    X0, Y0 = (a.astype(np.float32) for a in plane_origin(tris))
    return AttributePlanes(attribute_planes(tris, values, perspective), slots, perspective, X0, Y0)
