"""Material values where shading needs them: per object, per vertex (interpolated elsewhere), or from a texture.

The lecture keeps ``ka``, ``kd``, ``ks`` per vertex or per material; a texture replaces ``kd``
(:mod:`adsref.materials.textures`, bilinear).  This is the lookup every shading mode shares.
"""

from __future__ import annotations

import numpy as np

from adsref.geometry.world import Geometry
from adsref.materials.textures import sample_bilinear
from adsref.pipeline.raster import Fragments, Triangles

COLOURS = ("ka", "kd", "ks")


class Materials:
    """Per-object tables and the texture of each object, indexed by raster triangle."""

    def __init__(self, geo: Geometry, tris: Triangles):
        self.geo = geo
        self.textured = np.array([t is not None for t in geo.textures], dtype=bool)
        one = len(geo.object_shininess) == 1                    # one object: every triangle's is 0
        self.tri_object = (np.zeros(len(tris), np.int32) if one else
                           geo.face_object[tris.parent].astype(np.int32))
        self.tri_textured = (self.textured[self.tri_object] if np.any(self.textured) else
                             np.zeros(len(tris), bool))
        self.any_texture = bool(np.any(self.tri_textured))
        self.tables = {name: getattr(geo, f"object_{name}").astype(np.float32) for name in COLOURS}
        self.shininess = geo.object_shininess.astype(np.float32)

    def varying(self, name: str) -> bool:
        """Whether ``name`` (ka, kd, ks) varies per vertex (then it is an attribute plane)."""
        return bool(self.geo.varying[name])

    def object_value(self, name: str, frag: Fragments):
        """A per-object value at the samples: (3, N) or (3, 1) colours, (N,) or a scalar shininess."""
        table = self.shininess if name == "shininess" else self.tables[name]
        if len(table) == 1:
            return table[0] if name == "shininess" else table[0][:, None]
        vals = np.take(table, np.take(self.tri_object, frag.tri), axis=0)
        return frag.per_sample(vals if name == "shininess" else vals.T)

    def face_value(self, name: str, bary: np.ndarray, faces: np.ndarray):
        """The value (3, N) or (N,) at barycentrics ``bary`` (N, 3) of original triangles ``faces``."""
        g = self.geo
        if name == "shininess":
            return g.object_shininess[g.face_object[faces]]
        if g.varying[name]:
            return np.einsum("nk,nkc->cn", bary, getattr(g, name)[g.faces[faces]])
        return getattr(g, f"object_{name}")[g.face_object[faces]].T

    def texture_kd(self, objects: np.ndarray, uv: np.ndarray) -> np.ndarray:
        """kd (3, N) from each point's object texture at ``uv`` (2, N)."""
        out = np.empty((3, uv.shape[1]), dtype=uv.dtype)
        for o in np.unique(objects):  # a loop over textured objects, not pixels
            sel = objects == o
            out[:, sel] = sample_bilinear(self.geo.textures[o], uv[:, sel])
        return out

    def textured_samples(self, frag: Fragments) -> np.ndarray | None:
        """Which samples lie on a textured object (N,), or None when none can."""
        if not self.any_texture:
            return None
        tex = frag.per_sample(np.take(self.tri_textured, frag.tri))
        return tex if np.any(tex) else None

    def apply_texture(self, kd, frag: Fragments, tex: np.ndarray, uv: np.ndarray) -> np.ndarray:
        """``kd`` (3, N) with the textured samples ``tex`` replaced by their texture colour at ``uv`` (2, N)."""
        kd = np.broadcast_to(kd, (3, len(tex))).astype(np.float32, copy=True)
        objects = frag.per_sample(np.take(self.tri_object, frag.tri))
        kd[:, tex] = self.texture_kd(objects[tex], uv[:, tex])
        return kd
