"""The scene: typed dataclasses (:mod:`adsref.scene.model`), and loading with all validation, the boundary
(:mod:`adsref.scene.load`: TOML files and dicts).  ``Light`` is the union of the light types."""

from adsref.scene.model import (AreaLight, Camera, DirectionalLight, Light, Material, MeshData, PointLight,
                                RectangleLight, RenderSettings, Scene, SceneObject, SpotLight, specular_color)

__all__ = ["AreaLight", "Camera", "DirectionalLight", "Light", "Material", "MeshData", "PointLight", "RectangleLight",
           "RenderSettings", "Scene", "SceneObject", "SpotLight", "specular_color"]
