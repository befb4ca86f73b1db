"""Real engines in the loop: render a scene with three.js, Babylon.js, Filament, Khronos' glTF Sample Viewer
(headless Chromium) or Blender's Cycles and EEVEE (``bpy``), each through its own glTF loader.

>>> from adsref.engines import render_engine, session
>>> with session() as s:                       # one browser for every web render inside
...     r = render_engine("threejs", "spot", session=s)
>>> r.rgb.shape, r.engine, r.version           # linear radiance, row 0 at the top

Every engine renders a glTF 2.0 file (a TOML scene is first exported to a temporary GLB with
:func:`adsref.export.gltf.export_gltf`) and gives linear float radiance: no tone mapping, no output transform,
exposure 1, diffuse only unless ``specular``.  :data:`READINGS` names adsref's ``--lights`` reading of each
engine, so ``adsref check OUT.exr --scene SCENE --lights READINGS[name] --convention radiance`` compares an
engine with adsref's transcription of its formulas.

**Adding an engine.**  One line in :data:`_MODULES` (engine name -> module) and a module that exposes

- ``availability(name: str) -> str | None``: None if it can run here, else the reason and what to install (cheap:
  starts nothing);
- ``version(name: str) -> str``: the engine's version (e.g. the npm package's);
- ``render(job: RenderJob, session: EngineSession) -> EngineRender``: render ``job.glb`` at ``job.width x
  job.height``; ``job.engine`` is the name (one module may serve several, as Blender serves ``cycles`` and
  ``eevee``).  Web engines call :meth:`EngineSession.render_page` (:mod:`adsref.engines.browser` documents the
  page protocol); others ignore the session.  A web engine's module binds the three from one
  :class:`~adsref.engines.browser.WebEngine` (its page and npm packages).

A failure to render is an :class:`EngineError`; a missing tool an :class:`EngineUnavailable` (raised by
:func:`render_engine` from ``availability`` before any work).  A module that is not present in this build makes
its engine unavailable, not an import error.
"""

from __future__ import annotations

import importlib
import tempfile
import warnings
from contextlib import contextmanager
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING

from adsref.engines.errors import EngineError, EngineUnavailable
from adsref.engines.job import EngineRender, RenderJob
from adsref.errors import SceneError

if TYPE_CHECKING:
    from adsref.engines.browser import EngineSession

__all__ = ["ENGINE_NAMES", "READINGS", "EngineError", "EngineRender", "EngineUnavailable", "RenderJob",
           "availability", "render_engine", "session", "version"]

ENGINE_NAMES = ("threejs", "babylon", "filament", "khronos", "cycles", "eevee")
# adsref's --lights reading of each engine (the glTF Sample Viewer follows the extension's own formulas)
READINGS = {"threejs": "threejs", "babylon": "babylon", "filament": "filament", "khronos": "gltf",
            "cycles": "cycles", "eevee": "eevee"}
# who renders each engine: one line per engine (the module's interface: this package's docstring)
_MODULES = {
    "threejs": "adsref.engines.threejs",
    "babylon": "adsref.engines.babylon",
    "filament": "adsref.engines.filament",
    "khronos": "adsref.engines.khronos",
    "cycles": "adsref.engines.blender",
    "eevee": "adsref.engines.blender",
}


def _module(name: str):
    """The module rendering engine ``name``; a SceneError for an unknown name; None where it is not in this build."""
    if name not in _MODULES:
        raise SceneError(str(name), "engine", f"unknown engine {name!r}: expected one of {', '.join(ENGINE_NAMES)}")
    try:
        return importlib.import_module(_MODULES[name])
    except ModuleNotFoundError as exc:
        if exc.name != _MODULES[name]:
            raise
        return None


def availability(name: str) -> str | None:
    """None if engine ``name`` can run here, else the reason (what is missing and how to install it)."""
    mod = _module(name)
    if mod is None:
        return f"{_MODULES[name]} is not part of this build of adsref"
    return mod.availability(name)


def version(name: str) -> str:
    """Engine ``name``'s version (an :class:`EngineUnavailable` where it cannot run)."""
    reason = availability(name)
    if reason is not None:
        raise EngineUnavailable(name, reason)
    return _module(name).version(name)


@contextmanager
def session(timeout: float | None = None):
    """An :class:`~adsref.engines.browser.EngineSession`: one browser, started on the first web render and
    reused by every :func:`render_engine` given it, closed when the block ends.  ``timeout``: seconds a page
    may take (default 60)."""
    from adsref.engines.browser import PAGE_TIMEOUT_S, EngineSession

    s = EngineSession(PAGE_TIMEOUT_S if timeout is None else timeout)
    try:
        yield s
    finally:
        s.close()


MAX_SIZE = 16384    # pixels a side that the engine runners accept (a larger target than the engine allows fails in
                    # the engine, with its own message)


def check_size(width, height, source: str = "--width/--height") -> None:
    """A :class:`~adsref.errors.SceneError` unless ``width`` and ``height`` are integers from 1 to
    :data:`MAX_SIZE`; checked before any work (``adsref engines`` checks them before Mitsuba runs)."""
    for key, v in (("--width", width), ("--height", height)):
        if not (isinstance(v, int) and 1 <= v <= MAX_SIZE):
            raise SceneError(source, key, f"expected an integer from 1 to {MAX_SIZE}, got {v!r}")


def render_engine(name: str, scene, *, width: int | None = None, height: int | None = None, spp: int | None = None,
                  specular: bool = False, session: EngineSession | None = None) -> EngineRender:
    """Render ``scene`` (a glTF/GLB or TOML file, a bundled scene's name, or a loaded :class:`~adsref.Scene`)
    with engine ``name``.  ``width``/``height`` default to the scene's render size; ``spp`` is for the path
    tracers (the web engines take one sample per pixel).  Without a ``session`` one is opened and closed for this
    render.  :class:`EngineUnavailable` if the engine cannot run here, :class:`EngineError` if it fails."""
    mod = _module(name)
    reason = availability(name)
    if reason is not None:
        raise EngineUnavailable(name, reason)
    with tempfile.TemporaryDirectory(prefix="adsref-engine-") as tmp:
        glb, size, notes, source = _scene_file(scene, Path(tmp), need_size=width is None or height is None)
        w, h = (width or size[0]), (height or size[1])
        check_size(w, h, source)
        job = RenderJob(engine=name, glb=glb, width=w, height=h, spp=spp, specular=bool(specular), source=source,
                        notes=notes)
        if session is not None:
            result = mod.render(job, session)
        else:
            from adsref.engines.browser import EngineSession

            with EngineSession() as own:
                result = mod.render(job, own)
    return replace(result, notes=job.notes + tuple(result.notes))


def _scene_file(scene, tmp: Path, need_size: bool) -> tuple[Path, tuple[int, int] | None, tuple[str, ...], str]:
    """The glTF file an engine loads for ``scene`` (exported into ``tmp`` unless it is a glTF file already), its
    render size (when ``need_size``), the export's warnings and the scene's name for messages."""
    from adsref.scene.gltf import GLTF_SUFFIXES

    loaded = None
    if hasattr(scene, "render") and hasattr(scene, "objects"):   # a loaded Scene
        loaded, source = scene, str(getattr(scene, "source", "<scene>"))
        path = None
    else:
        from adsref.scene.bundled import resolve_scene
        from adsref.scene.load import path_problem

        path = resolve_scene(scene)
        source = str(scene)
        problem = path_problem(path)
        if problem:
            raise SceneError(str(path), "", f"scene {problem}")
    if path is not None and path.suffix.lower() in GLTF_SUFFIXES:
        size = None
        if need_size:
            from adsref.scene.load import load_scene

            rs = load_scene(path).render
            size = (rs.width, rs.height)
        return path, size, (), source
    if loaded is None:
        from adsref.scene.load import load_scene

        loaded = load_scene(path)
    return (*_export(loaded, tmp), source)


def _export(scene, tmp: Path) -> tuple[Path, tuple[int, int], tuple[str, ...]]:
    """``scene`` written as ``tmp/scene.glb`` by adsref's exporter; its size and the exporter's warnings."""
    from adsref.export.gltf import export_gltf

    out = tmp / "scene.glb"
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        export_gltf(scene, out)
    notes = tuple(f"export: {w.message}" for w in caught)
    return out, (scene.render.width, scene.render.height), notes
