"""Validation for scenes built in Python: the scene loader's checks, with its one-line ``SceneError``.

A :class:`~adsref.scene.model.Scene` made from the dataclasses (not read from a
file) is written back into the dict form of a scene file and checked by the
loader's own validator (:func:`adsref.scene.load.scene_from_dict`), so both ways
in refuse the same things with the same messages (``<scene>: render.width: must
be >= 1, got 0``).  Arrays of a :class:`~adsref.scene.model.MeshData` are checked
here: shapes, finite values, face indices in range, non-negative colours.
:func:`validate` remembers the scenes it has passed (by identity, while they
live), so re-rendering one costs nothing, and passes the scenes the loader built
(:data:`adsref.scene.load.BUILT`) without checking them again.
"""

from __future__ import annotations

import dataclasses
import weakref
from pathlib import Path

import numpy as np

from adsref.errors import SceneError
from adsref.scene.attenuation import AttenuationModel
from adsref.scene import model as S

_PASSED: "weakref.WeakValueDictionary[int, S.Scene]" = weakref.WeakValueDictionary()


def validate(scene: S.Scene) -> None:
    """Raise the loader's :class:`SceneError` for anything a scene file could not say (the scene file's rules, docs/scenes.md)."""
    if _PASSED.get(id(scene)) is scene:
        return
    from adsref.scene.load import BUILT, scene_from_dict

    if BUILT.get(id(scene)) is scene:   # the loader's own, checked as it was built
        return

    if not isinstance(scene, S.Scene):
        raise SceneError("<scene>", "", f"expected an adsref.Scene, got {type(scene).__name__}")
    source = scene.source or "<scene>"
    base = scene.base_dir if scene.base_dir is not None else Path.cwd()
    for o, obj in enumerate(scene.objects):
        if not isinstance(obj, S.SceneObject):
            raise SceneError(source, f"objects[{o}]", f"expected a SceneObject, got {type(obj).__name__}")
        if isinstance(obj.mesh, S.MeshData):
            check_mesh_data(obj.mesh, source, f"objects[{o}].mesh")
    scene_from_dict(scene_to_dict(scene), base_dir=base, source=source)
    _PASSED[id(scene)] = scene


def scene_to_dict(scene: S.Scene) -> dict:
    """The scene as the dict a TOML file would parse to (a :class:`MeshData` stands in as a built-in ``plane``,
    checked separately by :func:`check_mesh_data`)."""
    out = {"render": _fields(scene.render), "camera": _fields(scene.camera),
           "ambient": {"color": _plain(scene.ambient)}, "objects": [], "lights": []}
    for obj in scene.objects:
        t = {k: v for k, v in _fields(obj).items() if k not in ("mesh", "params", "material")}
        t["mesh"] = "plane" if isinstance(obj.mesh, S.MeshData) else obj.mesh
        if not isinstance(obj.mesh, S.MeshData):
            t.update(_plain(obj.params) if isinstance(obj.params, dict) else {"params": obj.params})
        t["material"] = _fields(obj.material) if dataclasses.is_dataclass(obj.material) else obj.material
        out["objects"].append(t)
    for light in scene.lights:
        out["lights"].append(_fields(light) if dataclasses.is_dataclass(light) else light)
    return out


def _fields(obj) -> dict:
    """A dataclass's fields as TOML values (tuples as arrays; ``None``, the fitted or default value, left out)."""
    if not dataclasses.is_dataclass(obj):
        return obj   # the validator names what it got
    return {f.name: _plain(getattr(obj, f.name)) for f in dataclasses.fields(obj) if getattr(obj, f.name) is not None}


def _plain(value):
    if isinstance(value, AttenuationModel):
        return {"model": value.model, **dict(value.params)}
    if dataclasses.is_dataclass(value) and not isinstance(value, type):   # a nested table (render.shadow_map)
        return _fields(value)
    if isinstance(value, (tuple, list)):
        return [_plain(v) for v in value]
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, Path):
        return str(value)
    return value


_MESH_ARRAYS = (("normals", 3), ("uv", 2), ("ka", 3), ("kd", 3), ("ks", 3), ("colors", 3))


def check_mesh_data(mesh: S.MeshData, source: str, key: str) -> None:
    """``vertices`` (V, 3) finite, ``faces`` (F, 3) integers in [0, V), per-vertex arrays (V, k) finite (colours
    and the texture also >= 0)."""
    v = _array(mesh.vertices, source, f"{key}.vertices", 3, None)
    f = np.asarray(mesh.faces)
    if f.ndim != 2 or f.shape[1] != 3 or not (np.issubdtype(f.dtype, np.integer) or f.size == 0):
        raise SceneError(source, f"{key}.faces", f"expected an integer (F, 3) array, got {_shape(f)}")
    if f.size and (f.min() < 0 or f.max() >= len(v)):
        raise SceneError(source, f"{key}.faces", f"indices must lie in [0, {len(v) - 1}], got "
                                                 f"{int(f.min())} to {int(f.max())}")
    for name, width in _MESH_ARRAYS:
        a = getattr(mesh, name)
        if a is not None:
            arr = _array(a, source, f"{key}.{name}", width, len(v))
            if name in ("ka", "kd", "ks", "colors") and arr.size and arr.min() < 0:
                raise SceneError(source, f"{key}.{name}", "colours must be >= 0")
    if mesh.texture is not None:
        t = np.asarray(mesh.texture)
        if t.ndim != 3 or t.shape[2] < 3 or 0 in t.shape:
            raise SceneError(source, f"{key}.texture", f"expected an (h, w, 3) image, got {_shape(t)}")
        if not np.issubdtype(t.dtype, np.number) or not np.isfinite(t).all() or t.min() < 0:
            raise SceneError(source, f"{key}.texture", "texels must be finite and >= 0")


def _array(a, source: str, key: str, width: int, rows: int | None) -> np.ndarray:
    arr = np.asarray(a)
    if arr.ndim != 2 or arr.shape[1] != width or (rows is not None and len(arr) != rows):
        want = f"({'V' if rows is None else rows}, {width})"
        raise SceneError(source, key, f"expected a {want} array, got {_shape(arr)}")
    if not np.issubdtype(arr.dtype, np.number) or np.issubdtype(arr.dtype, np.complexfloating):
        raise SceneError(source, key, f"expected real numbers, got dtype {arr.dtype}")
    if not np.isfinite(arr).all():
        bad = int(np.count_nonzero(~np.isfinite(arr).all(axis=1)))
        raise SceneError(source, key, f"expected finite values, got NaN or infinity in {bad} of {len(arr)} rows")
    return arr


def _shape(a: np.ndarray) -> str:
    return f"shape {tuple(a.shape)} ({a.dtype})"
