"""Gouraud shading: the model at the vertices with vertex normals, the colours interpolated,
perspective-correct (OpenGL) or in screen space (``interpolation = "screen"``, the lecture's scanline rule).
Under a texture the vertices are lit with ``kd = 1`` and the texture modulates per sample (GL_MODULATE)."""

from __future__ import annotations

import numpy as np

from adsref.pipeline.attributes import build_planes
from adsref.pipeline.raster import Fragments
from adsref.shaders.ads import Layers, shade
from adsref.shaders.context import SampleInputs, ShadingContext
from adsref.shadows import world_visibility

VERTEX_MAX = 1e37   # vertex values beyond this are clamped, keeping the float32 planes finite once interpolated


class GouraudShader:
    mode = "gouraud"

    def __init__(self, ctx: ShadingContext):
        self.ctx = ctx
        self.clamped_vertices = 0
        perspective = ctx.frame.perspective and ctx.scene.render.interpolation == "perspective"
        front = self._vertex_layers(False)
        back = self._vertex_layers(True) if ctx.two_sided and np.any(ctx.tris.back) else None
        self.planes = build_planes(ctx.tris, ctx.geo, [("layers", front, back)] + ctx.uv_attribute(), perspective,
                                   screen_space=ctx.frame.perspective and not perspective)

    def kernel_inputs(self) -> SampleInputs:
        """The vertex colours' planes, which a sample kernel interpolates."""
        return SampleInputs(self.mode, self.planes, None, self.ctx.materials, self.ctx.frame)

    def _vertex_layers(self, flip: bool) -> np.ndarray:
        """The model at every vertex with the vertex normal (kd = 1 under a texture); (V, 9) float64."""
        ctx, g = self.ctx, self.ctx.geo
        P = g.vertices.T
        n = (-g.normals if flip else g.normals).T
        kd = g.kd.T
        if ctx.materials.any_texture:
            textured_v = np.zeros(len(g.vertices), dtype=bool)
            textured_v[g.faces[ctx.materials.textured[g.face_object]].ravel()] = True
            kd = np.where(textured_v[None, :], 1.0, kd)
        L = shade(P, n, ctx.view_vectors_world(P), g.ka.T, kd, g.ks.T, g.shininess, ctx.scene.ambient,
                  ctx.scene.lights, ctx.scene.render.specular_model, ctx.with_specular,
                  visibility=world_visibility(ctx.shadows, P, n))   # shadows at the vertices, or None
        layers = np.concatenate([L.ambient, L.diffuse, L.specular]).T
        big = ~(layers <= VERTEX_MAX)
        self.clamped_vertices += int(np.count_nonzero(big.any(axis=1)))
        return np.where(big, VERTEX_MAX, layers)

    def shade(self, frag: Fragments) -> Layers:
        num = self.planes.interpolate(frag)
        # interpolated non-negative vertex colours; float32 plane rounding can dip below 0 by ~1e-7 of the range
        c = np.maximum(self.planes.attribute(num, "layers"), 0)
        dif = c[3:6]
        tex = self.ctx.materials.textured_samples(frag)
        if tex is not None:
            kd = self.ctx.materials.apply_texture(1.0, frag, tex, self.planes.attribute(num, "uv"))
            dif = dif * kd
        return Layers(c[0:3], dif, c[6:9])
