"""adsref: the classic ADS (ambient + diffuse + specular) lighting model as a vectorized software rasterizer.

>>> import adsref
>>> scene = adsref.load_scene("configs/showcase.toml")
>>> result = adsref.render(scene)
>>> result.rgb.shape, result.mask.dtype, sorted(result.layers)

Importing adsref never imports Mitsuba.
"""

from adsref.errors import SceneError
from adsref.pipeline.memory import tune_allocator
from adsref.pipeline.render import RenderResult, render
from adsref.scene.model import (AreaLight, Camera, DirectionalLight, Material, MeshData, PointLight, RectangleLight,
                                RenderSettings, Scene, SceneObject, SpotLight)
from adsref.scene.load import load_scene, scene_from_dict

__all__ = [
    "AreaLight", "Camera", "DirectionalLight", "Material", "MeshData", "PointLight", "RectangleLight", "RenderResult",
    "RenderSettings", "Scene", "SceneError", "SceneObject", "SpotLight", "load_scene", "render", "scene_from_dict", "tune_allocator",
]
__version__ = "0.1.0"
