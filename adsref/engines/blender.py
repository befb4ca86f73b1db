"""Blender's Cycles and EEVEE: the ``bpy`` wheel (Blender 4.5 LTS as a Python module, the ``[engines]`` extra),
run in a separate Python process so that adsref's own process never imports Blender.

That process runs :mod:`adsref.engines.blender_job` (its docstring says what it sets, and why): Blender's own glTF
importer reads the scene, lights of radius 0 without soft falloff, a black world, a Diffuse BSDF in place of each
Principled BSDF unless ``specular``, Cycles direct light only, and a 32-bit float EXR read back here.  The
interpreter is ``ADSREF_BLENDER_PYTHON`` if set (a Python with ``bpy`` installed, e.g. a separate virtual
environment), else this one.  Shadows follow the scene (``render.shadows``; glTF scenes have none unless their
``extras.adsref`` say so).  adsref's readings of the two engines are ``--lights cycles`` and ``--lights eevee``
(:data:`adsref.scene.gltf.ENGINE_LIGHTS`).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from adsref.engines.errors import EngineError
from adsref.engines.job import EngineRender

NAMES = ("cycles", "eevee")
# samples per pixel by default.  Cycles' only noise is which light a sample picks (a 0.01 px filter: every sample
# sees the pixel's centre): 64 keeps point_lights.glb's median relative error near 1e-3, and a scene with one
# light needs one sample (each gives the same value).  EEVEE's samples only antialias (nothing at a 0.01 px
# filter) and filter shadow maps: 16 where the scene has shadows, one where it has none
DEFAULT_SPP = {"cycles": 64, "eevee": 16}
SINGLE_LIGHT_SPP = {"cycles": 1, "eevee": 16}
UNSHADOWED_EEVEE_SPP = 1
JOB_TIMEOUT_S = 900.0       # EEVEE's first render compiles its shaders on the CPU (llvmpipe): about a minute
JOB_SCRIPT = Path(__file__).resolve().parent / "blender_job.py"
_INSTALL = "install it with pip install -e '.[engines]' (the bpy wheel, Blender 4.5 LTS, Python 3.11, about 350 MB)"


def python() -> str:
    """The interpreter that runs the job: ``ADSREF_BLENDER_PYTHON``, else this one."""
    return os.environ.get("ADSREF_BLENDER_PYTHON") or sys.executable


def _has_bpy(exe: str) -> bool:
    """Whether ``exe`` finds the ``bpy`` module (looked up, not imported: cheap)."""
    if exe == sys.executable:
        import importlib.util

        return importlib.util.find_spec("bpy") is not None
    probe = "import importlib.util, sys; sys.exit(importlib.util.find_spec('bpy') is None)"
    try:
        return subprocess.run([exe, "-c", probe], capture_output=True, timeout=60).returncode == 0
    except (OSError, subprocess.TimeoutExpired):
        return False


def availability(name: str) -> str | None:
    """None where ``bpy`` can be found by :func:`python`'s interpreter, else the reason and the install line."""
    exe = python()
    if exe != sys.executable and not Path(exe).is_file():
        return f"ADSREF_BLENDER_PYTHON={exe} is not a file"
    if not _has_bpy(exe):
        where = "this Python" if exe == sys.executable else f"ADSREF_BLENDER_PYTHON={exe}"
        return f"the bpy module (Blender as a Python module) is not installed in {where}: {_INSTALL}"
    return None


def version(name: str) -> str:
    """bpy's version as its package metadata gives it (the render reports Blender's own version string)."""
    if python() == sys.executable:
        from importlib.metadata import PackageNotFoundError, version as package_version

        try:
            return package_version("bpy")
        except PackageNotFoundError:
            return "unknown"
    probe = "import importlib.metadata as m; print(m.version('bpy'))"
    out = subprocess.run([python(), "-c", probe], capture_output=True, text=True, timeout=60)
    return out.stdout.strip() or "unknown"


def scene_facts(glb: Path) -> tuple[bool, dict | None, int]:
    """What the job needs from adsref's reading of ``glb``: whether adsref renders it with shadows (its
    ``render.shadows``, from ``extras.adsref``; none by default), the camera adsref fits when the file has
    none (``position``, ``target``, ``up``, ``fov``/``height``, ``type``, ``near``), else None: Blender then sees
    what adsref's reference does; and how many KHR_lights_punctual lights its nodes hold."""
    import pygltflib

    from adsref.scene.load import load_scene

    scene = load_scene(glb)
    doc = pygltflib.GLTF2().load(str(glb))
    camera = None
    if not any(n.camera is not None for n in doc.nodes):
        c = scene.camera
        camera = {"position": list(c.position), "target": list(c.target), "up": list(c.up), "fov": c.fov,
                  "type": c.type, "height": c.height, "near": c.near}
    lights = sum(1 for n in doc.nodes if "KHR_lights_punctual" in (n.extensions or {}))
    return scene.render.shadows != "none", camera, lights


def run_job(glb: Path, width: int, height: int, spp: int, specular: bool, engine: str, shadows: bool = False,
            camera: dict | None = None, timeout: float = JOB_TIMEOUT_S) -> tuple[np.ndarray, str, float, list[str]]:
    """Render ``glb`` with Blender's ``engine`` (``cycles`` or ``eevee``) in a separate process: the linear
    float32 image (H, W, 3, row 0 at the top), Blender's version string, the render's seconds (Blender's
    ``render.render`` alone) and the job's notes (the process's wall time among them).  ``shadows``: lights cast
    them; ``camera``: the camera to add where the file has none (:func:`scene_facts`)."""
    from adsref.images import read_image

    with tempfile.TemporaryDirectory(prefix="adsref-blender-") as tmp:
        tmp = Path(tmp)
        job = {"glb": str(Path(glb).resolve()), "exr": str(tmp / "render.exr"), "result": str(tmp / "result.json"),
               "width": width, "height": height, "spp": spp, "specular": specular, "engine": engine,
               "shadows": shadows, "camera": camera}
        (tmp / "job.json").write_text(json.dumps(job), encoding="utf-8")
        started = time.perf_counter()
        try:  # -P: the script's folder (this package's modules) stays off the job's sys.path
            proc = subprocess.run([python(), "-P", str(JOB_SCRIPT), str(tmp / "job.json")], capture_output=True,
                                  text=True, timeout=timeout, cwd=tmp)
        except subprocess.TimeoutExpired:
            raise EngineError(engine, f"Blender did not finish within {timeout:g} s") from None
        wall = time.perf_counter() - started
        result = _result(tmp / "result.json", proc, engine)
        if not (tmp / "render.exr").is_file():
            raise EngineError(engine, "Blender rendered but wrote no image")
        rgb = read_image(tmp / "render.exr").astype(np.float32)
    if rgb.shape != (height, width, 3):
        raise EngineError(engine, f"Blender wrote a {rgb.shape[1]}x{rgb.shape[0]} image, {width}x{height} asked")
    # the time is the whole job's, as a web engine's includes its page load (and the browser's start when it starts
    # one): Python's start, bpy's import and the glTF import are part of what an engine render costs here
    notes = list(result["notes"]) + [f"Blender process {wall:.2f} s wall, of which the render "
                                     f"{float(result['seconds']):.2f} s (Python start and bpy import included)"]
    return rgb, result["version"], wall, notes


def _result(path: Path, proc: subprocess.CompletedProcess, engine: str) -> dict:
    """The job's JSON result; an :class:`EngineError` with its reason (or the end of its output) on failure."""
    try:
        result = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        tail = (proc.stderr or proc.stdout or "").strip().splitlines()[-1:] or ["no output"]
        raise EngineError(engine, f"the Blender process exited with {proc.returncode}: {tail[0]}") from None
    if "error" in result:
        raise EngineError(engine, " ".join(str(result["error"]).split()))
    return result


def render(job, session=None) -> EngineRender:
    """The registry's entry (:mod:`adsref.engines`): ``job`` rendered by Cycles or EEVEE; the session is unused."""
    shadows, camera, lights = scene_facts(job.glb)
    spp = job.spp or (DEFAULT_SPP if lights > 1 else SINGLE_LIGHT_SPP)[job.engine]
    if job.spp is None and job.engine == "eevee" and not shadows:
        spp = UNSHADOWED_EEVEE_SPP
    rgb, ver, seconds, notes = run_job(job.glb, job.width, job.height, spp, job.specular, job.engine, shadows,
                                       camera)
    return EngineRender(rgb=rgb, engine=job.engine, version=f"Blender {ver}", seconds=seconds, encoding="float",
                        notes=tuple(notes))
