"""The glTF file a line-up of engines renders, and the same file as adsref reads it for them.

An engine reads a glTF file's meshes, materials, camera and KHR_lights_punctual lights; adsref also reads its
``extras.adsref`` (written by ``adsref export``: the lights glTF cannot express, the ambient light, a spot's
classic falloff).  For the readings to be what the engines see, the file they share carries none of those:
:func:`engine_file` exports a TOML scene (:func:`adsref.export.gltf.export_gltf`) and removes them, or keeps
a glTF file as it is when it has none (else writes a copy without them).  ``extras.adsref.render`` and
``camera`` (image size, anti-aliasing, near and far planes) stay: they are adsref's own settings for its render.

:func:`diffuse_scene` is a loaded scene as the comparison renders it: diffuse only (the engines' default: no
specular, no ambient; ``adsref check``'s radiance scene), Phong shading (per pixel, as the engines shade), no shadows (adsref's readings are the
engines' formulas, which the engines run without shadow maps here), and the requested size.
"""

from __future__ import annotations

__all__ = ["ADSREF_LIGHT_EXTRAS", "EngineFile", "diffuse_scene", "engine_file"]

import dataclasses
import tempfile
import warnings
from dataclasses import dataclass
from pathlib import Path

from adsref.errors import SceneError

# what of extras.adsref changes a file's lights for adsref but not for an engine
ADSREF_LIGHT_EXTRAS = ("lights", "ambient")


@dataclass(frozen=True)
class EngineFile:
    """``path``: the glTF file the engines render and adsref reads; ``source``: the scene as named;
    ``written``: whether ``path`` is a file made here (an export or a copy without adsref's extras);
    ``notes``: what was left out or changed."""

    path: Path
    source: str
    written: bool
    notes: tuple[str, ...] = ()


def _strip(doc) -> list[str]:
    """Remove from the pygltflib document what only adsref reads about lights; the names of what went."""
    gone = []
    extras = doc.extras if isinstance(doc.extras, dict) else {}
    ours = extras.get("adsref") if isinstance(extras.get("adsref"), dict) else {}
    for key in ADSREF_LIGHT_EXTRAS:
        if key in ours:
            del ours[key]
            gone.append(f"extras.adsref.{key}")
    ext = (doc.extensions or {}).get("KHR_lights_punctual", {})
    for i, light in enumerate(ext.get("lights", []) if isinstance(ext, dict) else []):
        lx = light.get("extras") if isinstance(light, dict) else None
        if isinstance(lx, dict) and "adsref" in lx:
            del lx["adsref"]
            gone.append(f"extensions.KHR_lights_punctual.lights[{i}].extras.adsref")
    return gone


def _note(gone: list[str]) -> str:
    return ("left out for the engines' comparison (only adsref reads them; the engines, and so the readings of "
            f"them, do not): {', '.join(gone)}")


def engine_file(scene: str | Path, out_dir: Path) -> EngineFile:
    """The file for ``scene`` (a glTF/GLB or TOML file, or a bundled scene's name): a glTF file without adsref's
    light extras as it is; otherwise ``out_dir/scene.glb`` (a TOML scene exported, or a copy of the glTF file
    without them), written atomically.  A bad scene is a :class:`~adsref.errors.SceneError`."""
    import pygltflib

    from adsref.files import atomic_path
    from adsref.scene.bundled import resolve_scene
    from adsref.scene.gltf import GLTF_SUFFIXES
    from adsref.scene.load import load_scene, path_problem

    path = resolve_scene(scene)
    problem = path_problem(path)
    if problem:
        raise SceneError(str(path), "", f"scene {problem}")
    notes = []
    if path.suffix.lower() in GLTF_SUFFIXES:
        load_scene(path)                   # a bad file is the loader's one-line error, before any engine runs
        doc = pygltflib.GLTF2().load(str(path))
        gone = _strip(doc)
        if not gone:
            return EngineFile(path=path, source=str(scene), written=False)
        doc.convert_buffers(pygltflib.BufferFormat.BINARYBLOB)
        doc.convert_images(pygltflib.ImageFormat.BUFFERVIEW)
    else:
        from adsref.export.gltf import export_gltf

        loaded = load_scene(path)
        with tempfile.TemporaryDirectory(prefix="adsref-engines-") as tmp, \
                warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            export_gltf(loaded, Path(tmp) / "scene.glb")
            doc = pygltflib.GLTF2().load(str(Path(tmp) / "scene.glb"))
        notes += [f"export: {w.message}" for w in caught]
        gone = _strip(doc)
    if gone:
        notes.append(_note(gone))
    out = Path(out_dir) / "scene.glb"
    with atomic_path(out) as tmp:
        doc.save_binary(str(tmp))
    return EngineFile(path=out, source=str(scene), written=True, notes=tuple(notes))


def diffuse_scene(scene, width: int | None = None, height: int | None = None):
    """``scene`` as the engines' comparison renders it: ``adsref check``'s radiance scene (no ambient, no specular:
    :func:`adsref.report.check.radiance_scene`), Phong shading, no shadows, at ``width`` x ``height`` when
    given."""
    from adsref.report.check import radiance_scene

    rs = dataclasses.replace(scene.render, shading="phong", shadows="none",
                             width=width or scene.render.width, height=height or scene.render.height)
    return dataclasses.replace(radiance_scene(scene), render=rs)
