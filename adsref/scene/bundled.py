"""The bundled data shipped inside the package: scenes (TOML and glTF), their golden renders and the sweeps.

This module is the only one that knows where they live (``adsref/data/``, found through
:func:`importlib.resources.files`, so it works the same from a source checkout and from an installed wheel):

- ``data/NAME.toml``: TOML scenes; ``data/gltf/NAME.glb``: glTF 2.0 scenes (``data/gltf/make_assets.py`` writes them);
- ``data/golden/NAME.exr``: golden adsref renders of some of the TOML scenes (:mod:`adsref.testing`);
- ``data/sweeps/NAME.toml``: sweep files (their ``scene = "../NAME.toml"`` is relative to the sweep file).

A scene argument that is not a file but a bundled name (``showcase``, ``point_lights``, or with its suffix,
``showcase.toml``) resolves to the bundled file (:func:`resolve_scene`, used by :func:`adsref.load_scene`);
``adsref scenes`` lists them (:func:`scenes`, :func:`sweeps`).
"""

from __future__ import annotations

import difflib
import json
import struct
import tomllib
from dataclasses import dataclass
from importlib.resources import files
from pathlib import Path

from adsref.errors import SceneError

KINDS = ("toml", "gltf", "sweep")


__all__ = ["Bundled", "data_dir", "golden_dir", "goldens", "path", "resolve_scene", "resolve_sweep", "scenes",
           "sweeps"]


@dataclass(frozen=True)
class Bundled:
    """One bundled file: ``name`` (what a command takes), ``kind`` (``toml``, ``gltf`` or ``sweep``), its
    ``path`` and a one-line ``description``."""

    name: str
    kind: str
    path: Path
    description: str


def data_dir() -> Path:
    """The package's data folder (a real directory: the package is installed unzipped)."""
    return Path(str(files("adsref") / "data"))


def golden_dir() -> Path:
    """Where the golden images are (``NAME.exr``, the adsref render of bundled scene ``NAME``)."""
    return data_dir() / "golden"


def scenes() -> list[Bundled]:
    """The bundled scenes, TOML ones first, each group sorted by name."""
    d = data_dir()
    toml = [Bundled(p.stem, "toml", p, _toml_description(p)) for p in sorted(d.glob("*.toml"))]
    gltf = [Bundled(p.stem, "gltf", p, _gltf_description(p))
            for p in sorted([*d.glob("gltf/*.glb"), *d.glob("gltf/*.gltf")])]
    return toml + gltf


def sweeps() -> list[Bundled]:
    """The bundled sweep files, sorted by name."""
    return [Bundled(p.stem, "sweep", p, _toml_description(p)) for p in sorted((data_dir() / "sweeps").glob("*.toml"))]


def goldens() -> list[str]:
    """The names of the bundled scenes that have a golden image."""
    return sorted(p.stem for p in golden_dir().glob("*.exr"))


def path(name: str, kind: str = "scene") -> Path:
    """The file of bundled scene (``kind="scene"``) or sweep (``kind="sweep"``) ``name``; a ``KeyError``
    naming the close matches if there is none."""
    found = _lookup(name, kind)
    if found is None:
        raise KeyError(f"no bundled {kind} {name!r}{_close(name, kind)}")
    return found.path


def resolve_scene(arg: str | Path) -> Path:
    """``arg`` itself if it is a file or not a bare name; else the bundled scene of that name.  A bare name
    (no folder) that is neither a file nor bundled is a :class:`SceneError` naming the close matches."""
    return _resolve(arg, "scene")


def resolve_sweep(arg: str | Path) -> Path:
    """As :func:`resolve_scene`, for sweep files (``showcase_time``)."""
    return _resolve(arg, "sweep")


def _resolve(arg, kind: str) -> Path:
    p = Path(arg)
    if p.is_file() or not _bare(arg):
        return p
    found = _lookup(str(arg), kind)
    if found is not None:
        return found.path
    if p.exists():   # a folder or a FIFO of that name: the loader's own message says what it is
        return p
    raise SceneError(str(arg), "", f"neither a {kind} file nor a bundled {kind}{_close(str(arg), kind)}; "
                                   f"`adsref scenes` lists the bundled scenes and sweeps")


def _bare(arg) -> bool:
    text = str(arg)
    return bool(text) and "/" not in text and "\\" not in text and text not in (".", "..")


def _entries(kind: str) -> list[Bundled]:
    return sweeps() if kind == "sweep" else scenes()


def _lookup(name: str, kind: str) -> Bundled | None:
    for b in _entries(kind):
        if name in (b.name, b.path.name):
            return b
    return None


def _close(name: str, kind: str) -> str:
    names = [b.name for b in _entries(kind)]
    stem = Path(name).stem
    close = difflib.get_close_matches(stem, names, n=3, cutoff=0.5)
    return f" (close matches: {', '.join(close)})" if close else ""


def _toml_description(p: Path) -> str:
    """A sweep's ``title``, else the first sentence of the file's leading comment block."""
    text = p.read_text(encoding="utf-8")
    if p.parent.name == "sweeps":
        try:
            title = tomllib.loads(text).get("title")
        except tomllib.TOMLDecodeError:
            title = None
        if isinstance(title, str) and title:
            return title
    lines = []
    for line in text.splitlines():
        if not line.startswith("#"):
            break
        body = line.lstrip("#").strip()
        if not body or body.startswith("adsref "):
            break
        lines.append(body)
    words = " ".join(lines)
    end = words.find(". ")
    return words[:end + 1] if end >= 0 else words


def _gltf_description(p: Path) -> str:
    """A summary of a glTF file's contents: its meshes, KHR_lights_punctual lights by type and cameras."""
    doc = _gltf_json(p)
    meshes = len(doc.get("meshes", []))
    parts = [f"{meshes} mesh{'es' if meshes != 1 else ''}"]
    lights = doc.get("extensions", {}).get("KHR_lights_punctual", {}).get("lights", [])
    counts: dict[str, int] = {}
    for light in lights:
        counts[light.get("type", "?")] = counts.get(light.get("type", "?"), 0) + 1
    parts += [f"{n} {t} light{'s' if n > 1 else ''}" for t, n in sorted(counts.items())]
    if doc.get("cameras"):
        parts.append(f"{len(doc['cameras'])} camera{'s' if len(doc['cameras']) > 1 else ''}")
    return "glTF 2.0: " + ", ".join(parts)


def _gltf_json(p: Path) -> dict:
    data = p.read_bytes()
    if p.suffix.lower() == ".gltf":
        return json.loads(data)
    length, kind = struct.unpack_from("<II", data, 12)   # the first chunk of a GLB is its JSON
    if kind != 0x4E4F534A:
        return {}
    return json.loads(data[20:20 + length])
