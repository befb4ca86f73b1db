"""Test scenes for the real engines whose images are known by hand: a Lambertian floor seen straight from above.

:func:`floor_scene` writes a glTF file (``.gltf`` with its buffer in a ``.bin`` beside it, or ``.glb``): a square
floor in the XZ plane (normal +Y, base colour ``kd``, metallic 0, roughness 1), one point or spot light at
``(0, light_height, 0)`` pointing straight down, and a perspective camera at ``(0, camera_height, 0)`` looking
straight down (its up vector -Z, so the image's top row looks towards -Z).

:func:`floor_geometry` is where each pixel's centre meets the floor, by hand: the ray through the pixel centre
``(col + 1/2, row + 1/2)`` is ``forward + x tan(yfov/2) aspect right + y tan(yfov/2) up`` with ``x = 2 (col + 1/2) /
W - 1`` and ``y = 1 - 2 (row + 1/2) / H`` (OpenGL's pixel centres), ``forward = -Y``, ``right = +X``, ``up = -Z``;
it reaches the floor after ``camera_height``.  From the light's height ``h`` and the distance ``d`` to that point,
the light's axis and the floor's normal make the same angle with the direction to the light: ``cos = h / d``, so a
diffuse floor's radiance is ``kd / pi * I * cos / d^2 * window(d) * cone(cos)`` (the engine's window and cone).
Both engines tried here (Filament, the glTF Sample Viewer, on SwiftShader) agree with that to about 1e-3; where a
test needs more, :func:`spot_cone` divides two images of the same engine instead, so that the placement of the
engine's samples cancels.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pygltflib as G

from adsref.engines import render_engine

DOWN = [-math.sqrt(0.5), 0.0, 0.0, math.sqrt(0.5)]   # -90 degrees about X: a node's -Z turned to -Y


def _plane(size: float, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    s = np.linspace(-size / 2, size / 2, n + 1)
    x, z = np.meshgrid(s, s)
    v = np.column_stack([x.ravel(), np.zeros(x.size), z.ravel()]).astype(np.float32)
    i = np.arange(n)[:, None] * (n + 1) + np.arange(n)[None, :]
    a, b, c, d = i, i + 1, i + n + 2, i + n + 1
    faces = np.concatenate([np.stack([a, d, c], -1).reshape(-1, 3), np.stack([a, c, b], -1).reshape(-1, 3)])
    normals = np.tile(np.float32([0.0, 1.0, 0.0]), (len(v), 1))
    return v, normals, faces.astype(np.uint32)


def floor_scene(path: Path, light: dict, *, kd: float = 0.5, light_height: float = 0.5, camera_height: float = 3.0,
                yfov_deg: float = 90.0, floor_size: float = 30.0, quads: int = 30) -> Path:
    """Write the scene to ``path`` (``.gltf`` with ``<stem>.bin`` beside it, or ``.glb``); ``light`` is the
    KHR_lights_punctual light (type, intensity, range, spot)."""
    v, nrm, faces = _plane(floor_size, quads)
    blob = v.tobytes() + nrm.tobytes() + faces.tobytes()
    doc = G.GLTF2(asset=G.Asset(version="2.0", generator="adsref tests/engine_floor_scenes.py"))
    doc.bufferViews = [G.BufferView(buffer=0, byteOffset=0, byteLength=v.nbytes, target=G.ARRAY_BUFFER),
                       G.BufferView(buffer=0, byteOffset=v.nbytes, byteLength=nrm.nbytes, target=G.ARRAY_BUFFER),
                       G.BufferView(buffer=0, byteOffset=v.nbytes + nrm.nbytes, byteLength=faces.nbytes,
                                    target=G.ELEMENT_ARRAY_BUFFER)]
    doc.accessors = [G.Accessor(bufferView=0, componentType=G.FLOAT, count=len(v), type=G.VEC3,
                                min=v.min(0).tolist(), max=v.max(0).tolist()),
                     G.Accessor(bufferView=1, componentType=G.FLOAT, count=len(v), type=G.VEC3),
                     G.Accessor(bufferView=2, componentType=G.UNSIGNED_INT, count=faces.size, type=G.SCALAR)]
    doc.materials = [G.Material(name="floor", pbrMetallicRoughness=G.PbrMetallicRoughness(
        baseColorFactor=[kd, kd, kd, 1.0], metallicFactor=0.0, roughnessFactor=1.0))]
    doc.meshes = [G.Mesh(name="floor", primitives=[G.Primitive(attributes=G.Attributes(POSITION=0, NORMAL=1),
                                                                 indices=2, material=0)])]
    doc.cameras = [G.Camera(type="perspective", perspective=G.Perspective(
        yfov=math.radians(yfov_deg), aspectRatio=1.0, znear=0.01, zfar=100.0))]
    doc.nodes = [G.Node(name="floor", mesh=0),
                 G.Node(name="light", translation=[0.0, light_height, 0.0], rotation=DOWN,
                        extensions={"KHR_lights_punctual": {"light": 0}}),
                 G.Node(name="camera", camera=0, translation=[0.0, camera_height, 0.0], rotation=DOWN)]
    doc.extensionsUsed = ["KHR_lights_punctual"]
    doc.extensions = {"KHR_lights_punctual": {"lights": [{"name": "light", "color": [1.0, 1.0, 1.0], **light}]}}
    doc.scenes = [G.Scene(nodes=[0, 1, 2])]
    doc.scene = 0
    path = Path(path)
    if path.suffix == ".glb":
        doc.buffers = [G.Buffer(byteLength=len(blob))]
        doc.set_binary_blob(blob)
        doc.save_binary(str(path))
    else:
        (path.parent / f"{path.stem}.bin").write_bytes(blob)
        doc.buffers = [G.Buffer(byteLength=len(blob), uri=f"{path.stem}.bin")]
        doc.save_json(str(path))
    return path


def floor_geometry(width: int, height: int, *, light_height: float = 0.5, camera_height: float = 3.0,
                   yfov_deg: float = 90.0) -> tuple[np.ndarray, np.ndarray]:
    """``(d, cos)`` per pixel (H, W): the distance from the light to the floor point the pixel centre sees, and
    ``light_height / d`` (the module's docstring)."""
    t = math.tan(math.radians(yfov_deg) / 2)
    x = (2 * (np.arange(width) + 0.5) / width - 1) * t * (width / height) * camera_height
    z = -(1 - 2 * (np.arange(height) + 0.5) / height) * t * camera_height
    d = np.sqrt(x[None, :] ** 2 + z[:, None] ** 2 + light_height ** 2)
    return d, light_height / d


def spot_cone(browser, engine: str, tmp_path: Path, inner_deg: float, outer_deg: float, size: int = 96):
    """The cone factor of ``engine``'s spot light, per pixel, and ``cos`` of the angle from its axis: a 4 cd spot
    2 m above the floor, range 100, divided by the same engine's image of a 4 cd point light in its place; ``cos =
    h / d`` with ``d`` from the point light's pixel ``kd / pi * I * h / d^3`` (the window at 100 m is 1 to 1e-6).
    Both images share the engine's rasterization, so its sub-pixel placement cancels."""
    common = {"intensity": 4.0, "range": 100.0}
    cone = {"innerConeAngle": math.radians(inner_deg), "outerConeAngle": math.radians(outer_deg)}
    kw = {"light_height": 2.0, "yfov_deg": 60.0}
    point = render_engine(engine, floor_scene(tmp_path / "point.glb", {"type": "point", **common}, **kw),
                          width=size, height=size, session=browser).rgb[..., 0].astype(np.float64)
    spot = render_engine(engine, floor_scene(tmp_path / "spot.glb", {"type": "spot", "spot": cone, **common}, **kw),
                         width=size, height=size, session=browser).rgb[..., 0].astype(np.float64)
    d = (0.5 / math.pi * 4.0 * 2.0 / point) ** (1.0 / 3.0)
    return spot / point, 2.0 / d
