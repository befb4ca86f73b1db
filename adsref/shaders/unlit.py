"""``shading = "none"`` (the lecture's "brak"): no lighting; the pixel shows ``kd`` (in the ``diffuse`` layer)."""

from __future__ import annotations

import numpy as np

from adsref.pipeline.attributes import build_planes
from adsref.pipeline.raster import Fragments
from adsref.shaders.ads import Layers
from adsref.shaders.context import SampleInputs, ShadingContext


class UnlitShader:
    mode = "none"

    def __init__(self, ctx: ShadingContext):
        self.ctx = ctx
        attrs = [("kd", ctx.geo.kd, None)] if ctx.materials.varying("kd") else []
        self.planes = build_planes(ctx.tris, ctx.geo, attrs + ctx.uv_attribute(), ctx.frame.perspective,
                                   screen_space=False)

    def shade(self, frag: Fragments) -> Layers:
        kd = self.ctx.kd_at(self.planes, self.planes.interpolate(frag), frag)
        z = np.zeros((3, len(frag)), dtype=np.float32)
        return Layers(z, np.broadcast_to(kd, z.shape).astype(np.float32, copy=True), z.copy())

    def kernel_inputs(self) -> SampleInputs:
        """The planes (None where ``kd`` does not vary) a sample kernel reads."""
        planes = self.planes if self.planes.slots else None
        return SampleInputs(self.mode, planes, None, self.ctx.materials, self.ctx.frame)
