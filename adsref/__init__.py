"""adsref: the classic ADS (ambient + diffuse + specular) lighting model as a vectorized software rasterizer.

>>> import adsref
>>> scene = adsref.load_scene("showcase")   # a bundled scene, or a file path
>>> result = adsref.render(scene)
>>> result.rgb.shape, result.mask.dtype, sorted(result.layers)

Importing adsref never imports Mitsuba.
"""

import typing

# The names are imported on first use (PEP 562), so that importing a light submodule (the pytest plugin, which
# pytest loads in every run of a project with adsref installed, or adsref.errors) does not pay for the renderer's
# imports (trimesh, scipy, drjit's bindings: about 1.5 s).  The imports below are for type checkers and the API
# reference, which read them statically.
if typing.TYPE_CHECKING:
    from adsref.errors import SceneError
    from adsref.fitting import FitResult, fit
    from adsref.pipeline.memory import tune_allocator
    from adsref.pipeline.render import RenderResult, render
    from adsref.scene.load import load_scene, scene_from_dict
    from adsref.scene.model import (AreaLight, Camera, DirectionalLight, Material, MeshData, PointLight,
                                    RectangleLight, RenderSettings, Scene, SceneObject, SpotLight)

_HOME = {"SceneError": "adsref.errors", "fit": "adsref.fitting", "FitResult": "adsref.fitting", "tune_allocator": "adsref.pipeline.memory",
         "RenderResult": "adsref.pipeline.render", "render": "adsref.pipeline.render",
         "load_scene": "adsref.scene.load", "scene_from_dict": "adsref.scene.load",
         **{name: "adsref.scene.model" for name in ("AreaLight", "Camera", "DirectionalLight", "Material",
                                                    "MeshData", "PointLight", "RectangleLight", "RenderSettings",
                                                    "Scene", "SceneObject", "SpotLight")}}


def __getattr__(name: str):
    """``adsref.NAME`` for the names of ``__all__``, imported from their module on first use, and
    ``adsref.__version__``, read from the installed metadata on first use (importlib.metadata and the email
    package behind it cost a fresh process about 70 ms, most of ``import adsref``)."""
    if name == "__version__":
        globals()[name] = value = _version()
        return value
    if name not in _HOME:
        raise AttributeError(f"module 'adsref' has no attribute {name!r}")
    import importlib

    value = getattr(importlib.import_module(_HOME[name]), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_HOME) | {"__version__"})


__all__ = [
    "AreaLight", "Camera", "DirectionalLight", "FitResult", "Material", "MeshData", "PointLight", "RectangleLight", "RenderResult",
    "RenderSettings", "Scene", "SceneError", "SceneObject", "SpotLight", "fit", "load_scene", "render", "scene_from_dict", "tune_allocator",
]


def _version() -> str:
    """The installed distribution's version (its metadata: pyproject.toml's ``version``)."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("adsref")
    except PackageNotFoundError:   # imported from a source tree that was never installed
        return "0+unknown"
