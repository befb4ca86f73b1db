"""adsref: the classic ADS (ambient + diffuse + specular) lighting model as a vectorized software rasterizer.

>>> import adsref
>>> scene = adsref.load_scene("showcase")   # a bundled scene, or a file path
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


def _version() -> str:
    """The installed distribution's version (its metadata: pyproject.toml's ``version``)."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("adsref")
    except PackageNotFoundError:   # imported from a source tree that was never installed
        return "0+unknown"


__version__ = _version()
