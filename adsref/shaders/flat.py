"""Flat shading: the model once per triangle, at its centroid, with the triangle normal."""

from __future__ import annotations

import numpy as np

from adsref.pipeline.raster import Fragments
from adsref.shaders.ads import Layers, shade
from adsref.shaders.context import SampleInputs, ShadingContext
from adsref.shadows import world_visibility


class FlatShader:
    mode = "flat"

    def __init__(self, ctx: ShadingContext):
        self.ctx = ctx
        self.table = self._per_triangle()

    def kernel_inputs(self) -> SampleInputs:
        """Each raster triangle's layers, which a sample kernel looks up."""
        return SampleInputs(self.mode, None, self.table, self.ctx.materials, self.ctx.frame)

    def _per_triangle(self) -> np.ndarray:
        """The three layers (R, 9) of each raster triangle: its parent face lit at the centroid (and the
        centroid's texture colour), front or back side, in float64."""
        ctx, g = self.ctx, self.ctx.geo
        faces = np.unique(ctx.tris.parent)
        table = np.zeros((len(g.faces), 2 if ctx.two_sided else 1, 9), dtype=np.float32)
        if len(faces):
            P = g.vertices[g.faces[faces]].mean(axis=1).T
            third = np.full((len(faces), 3), 1.0 / 3.0)
            ka, kd, ks, shin = (ctx.materials.face_value(nm, third, faces) for nm in ("ka", "kd", "ks", "shininess"))
            tex = ctx.materials.textured[g.face_object[faces]]
            if np.any(tex):
                kd = np.broadcast_to(kd, (3, len(faces))).copy()
                uv = np.einsum("nk,nkc->cn", third[tex], g.uv[g.faces[faces[tex]]])
                kd[:, tex] = ctx.materials.texture_kd(g.face_object[faces][tex], uv)
            for side in range(table.shape[1]):
                n = (g.face_normals[faces] * (1 - 2 * side)).T
                L = shade(P, n, ctx.view_vectors_world(P), ka, kd, ks, shin, ctx.scene.ambient, ctx.scene.lights,
                          ctx.scene.render.specular_model, ctx.with_specular,
                          visibility=world_visibility(ctx.shadows, P, n))   # shadows at the centroids, or None
                table[faces, side] = np.concatenate([L.ambient, L.diffuse, L.specular]).T
        side = ctx.tris.back.astype(np.int64) if ctx.two_sided else np.zeros(len(ctx.tris), np.int64)
        return table[ctx.tris.parent, side]

    def shade(self, frag: Fragments) -> Layers:
        g = frag.per_sample(np.take(self.table, frag.tri, axis=0).T)
        return Layers(g[0:3], g[3:6], g[6:9])
