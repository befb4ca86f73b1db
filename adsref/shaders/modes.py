"""The shading modes (``[render] shading``): one small unit each, with ``shade(Fragments) -> Layers`` (numpy)."""

from __future__ import annotations

from adsref.shaders.context import ShadingContext
from adsref.shaders.flat import FlatShader
from adsref.shaders.gouraud import GouraudShader
from adsref.shaders.phong import PhongShader
from adsref.shaders.unlit import UnlitShader

SHADERS = {"none": UnlitShader, "flat": FlatShader, "gouraud": GouraudShader, "phong": PhongShader}


def shader_for(ctx: ShadingContext):
    """The numpy shader of the scene's shading mode."""
    return SHADERS[ctx.scene.render.shading](ctx)
