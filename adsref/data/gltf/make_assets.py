"""Build the bundled glTF 2.0 + KHR_lights_punctual scenes of ``adsref/data/gltf/`` with pygltflib.

An independent writer (pygltflib, geometry from trimesh.creation), so that adsref's importer is tested against
files it did not write.  Khronos' sample assets (DirectionalLight, PointLightIntensityTest) are not reachable from
here; these three play their parts:

- ``directional.glb``: a sphere on a plane under one directional light (DirectionalLight's role);
- ``point_lights.glb``: eight 0.25 cd point lights in a row above a plane, four with a ``range``
  (PointLightIntensityTest's role);
- ``spot.glb``: a spot light with an inner and outer cone on a plane, under a rotated and scaled parent node, a
  material with ``extras.adsref`` (specular, shininess) and a perspective camera.

Run ``python adsref/data/gltf/make_assets.py`` to rewrite them (deterministic output).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pygltflib as G
import trimesh

HERE = Path(__file__).resolve().parent


class Builder:
    """Accumulates one binary buffer, its views and accessors, meshes, materials and nodes."""

    def __init__(self):
        self.doc = G.GLTF2(asset=G.Asset(version="2.0", generator="adsref adsref/data/gltf/make_assets.py"))
        self.blob = bytearray()

    def _view(self, data: bytes, target: int) -> int:
        while len(self.blob) % 4:
            self.blob.append(0)
        self.doc.bufferViews.append(G.BufferView(buffer=0, byteOffset=len(self.blob), byteLength=len(data),
                                                 target=target))
        self.blob.extend(data)
        return len(self.doc.bufferViews) - 1

    def accessor(self, array: np.ndarray, indices: bool = False) -> int:
        if indices:
            arr = np.ascontiguousarray(array, dtype=np.uint32).reshape(-1)
            view = self._view(arr.tobytes(), G.ELEMENT_ARRAY_BUFFER)
            acc = G.Accessor(bufferView=view, componentType=G.UNSIGNED_INT, count=arr.size, type=G.SCALAR)
        else:
            arr = np.ascontiguousarray(array, dtype=np.float32)
            view = self._view(arr.tobytes(), G.ARRAY_BUFFER)
            acc = G.Accessor(bufferView=view, componentType=G.FLOAT, count=len(arr), type=G.VEC3,
                             min=arr.min(axis=0).tolist(), max=arr.max(axis=0).tolist())
        self.doc.accessors.append(acc)
        return len(self.doc.accessors) - 1

    def mesh(self, tm: trimesh.Trimesh, material: int, name: str) -> int:
        attrs = G.Attributes(POSITION=self.accessor(tm.vertices), NORMAL=self.accessor(tm.vertex_normals))
        prim = G.Primitive(attributes=attrs, indices=self.accessor(tm.faces, indices=True), material=material)
        self.doc.meshes.append(G.Mesh(primitives=[prim], name=name))
        return len(self.doc.meshes) - 1

    def material(self, rgb, name: str, extras: dict | None = None) -> int:
        pbr = G.PbrMetallicRoughness(baseColorFactor=[*map(float, rgb), 1.0], metallicFactor=0.0, roughnessFactor=1.0)
        self.doc.materials.append(G.Material(pbrMetallicRoughness=pbr, name=name, extras=extras or {}))
        return len(self.doc.materials) - 1

    def node(self, **kw) -> int:
        self.doc.nodes.append(G.Node(**kw))
        return len(self.doc.nodes) - 1

    def lights(self, lights: list[dict]) -> None:
        self.doc.extensionsUsed = ["KHR_lights_punctual"]
        self.doc.extensions = {"KHR_lights_punctual": {"lights": lights}}

    def camera(self, yfov_deg: float, aspect: float) -> int:
        self.doc.cameras.append(G.Camera(type="perspective", perspective=G.Perspective(
            yfov=math.radians(yfov_deg), aspectRatio=aspect, znear=0.01, zfar=100.0)))
        return len(self.doc.cameras) - 1

    def save(self, path: Path, roots: list[int]) -> None:
        self.doc.scenes = [G.Scene(nodes=roots)]
        self.doc.scene = 0
        self.doc.buffers = [G.Buffer(byteLength=len(self.blob))]
        self.doc.set_binary_blob(bytes(self.blob))
        self.doc.save_binary(str(path))


def look_at_rotation(eye, target) -> list[float]:
    """The unit quaternion (x, y, z, w) turning a node's -Z towards ``target`` with +Y up (glTF cameras and lights)."""
    f = np.asarray(target, float) - np.asarray(eye, float)
    f /= np.linalg.norm(f)
    up = np.array([0.0, 1.0, 0.0]) if abs(f[1]) < 0.999 else np.array([0.0, 0.0, -1.0])
    x = np.cross(f, up)
    x /= np.linalg.norm(x)
    y = np.cross(x, f)
    R = np.column_stack([x, y, -f])
    q = trimesh.transformations.quaternion_from_matrix(np.block([[R, np.zeros((3, 1))], [np.zeros((1, 3)), 1]]))
    return [float(q[1]), float(q[2]), float(q[3]), float(q[0])]


def plane(size: float, n: int) -> trimesh.Trimesh:
    """A square in the XZ plane (normal +Y), ``n`` x ``n`` quads, counter-clockwise seen from above."""
    s = np.linspace(-size / 2, size / 2, n + 1)
    x, z = np.meshgrid(s, s)
    v = np.column_stack([x.ravel(), np.zeros(x.size), z.ravel()])
    i = np.arange(n)[:, None] * (n + 1) + np.arange(n)[None, :]
    a, b, c, d = i, i + 1, i + n + 2, i + n + 1
    faces = np.concatenate([np.stack([a, d, c], -1).reshape(-1, 3), np.stack([a, c, b], -1).reshape(-1, 3)])
    tm = trimesh.Trimesh(v, faces, process=False)
    tm.vertex_normals = np.tile([0.0, 1.0, 0.0], (len(v), 1))
    return tm


def directional() -> None:
    b = Builder()
    grey = b.material([0.8, 0.8, 0.8], "grey")
    red = b.material([0.8, 0.2, 0.1], "red", {"adsref": {"specular": [0.5, 0.5, 0.5], "shininess": 40}})
    floor = b.node(mesh=b.mesh(plane(4.0, 8), grey, "floor"), name="floor")
    ball = b.node(mesh=b.mesh(trimesh.creation.icosphere(3, radius=0.6), red, "ball"), translation=[0, 0.6, 0],
                  name="ball")
    b.lights([{"type": "directional", "color": [1.0, 0.95, 0.9], "intensity": 1.1, "name": "sun"}])
    sun = b.node(rotation=look_at_rotation([0, 0, 0], [-1.0, -2.0, -0.5]),
                 extensions={"KHR_lights_punctual": {"light": 0}}, name="sun")
    cam = b.node(camera=b.camera(45.0, 4 / 3), translation=[0, 2.0, 4.5],
                 rotation=look_at_rotation([0, 2.0, 4.5], [0, 0.3, 0]), name="camera")
    b.save(HERE / "directional.glb", [floor, ball, sun, cam])


def point_lights() -> None:
    b = Builder()
    white = b.material([0.9, 0.9, 0.9], "white")
    floor = b.node(mesh=b.mesh(plane(8.0, 16), white, "floor"), name="floor")
    lights, nodes = [], []
    for k in range(8):
        light = {"type": "point", "color": [1.0, 1.0, 1.0], "intensity": 0.25, "name": f"point{k}"}
        if k >= 4:
            light["range"] = 1.5
        lights.append(light)
        nodes.append(b.node(translation=[-3.5 + k, 0.5, 0.0], extensions={"KHR_lights_punctual": {"light": k}},
                            name=f"point{k}"))
    b.lights(lights)
    cam = b.node(camera=b.camera(40.0, 2.0), translation=[0, 6.0, 4.0],
                 rotation=look_at_rotation([0, 6.0, 4.0], [0, 0, 0]), name="camera")
    b.save(HERE / "point_lights.glb", [floor, *nodes, cam])


def spot() -> None:
    b = Builder()
    tan = b.material([0.7, 0.6, 0.5], "tan", {"adsref": {"specular": [0.2, 0.2, 0.2], "shininess": 16}})
    floor = b.node(mesh=b.mesh(plane(2.0, 16), tan, "floor"), name="floor")
    # a parent rotated and scaled: the child floor is 3 x 3 world units, still horizontal
    parent = b.node(children=[floor], scale=[1.5, 1.5, 1.5], rotation=[0.0, math.sin(math.pi / 8), 0.0,
                                                                        math.cos(math.pi / 8)], name="stage")
    b.lights([{"type": "spot", "color": [1.0, 0.9, 0.8], "intensity": 3.0, "range": 6.0, "name": "spot",
               "spot": {"innerConeAngle": math.radians(15.0), "outerConeAngle": math.radians(30.0)}}])
    lamp = b.node(translation=[0.3, 2.0, 0.2], rotation=look_at_rotation([0.3, 2.0, 0.2], [0.3, 0.0, 0.2]),
                  extensions={"KHR_lights_punctual": {"light": 0}}, name="spot")
    cam = b.node(camera=b.camera(50.0, 4 / 3), translation=[0, 2.5, 3.0],
                 rotation=look_at_rotation([0, 2.5, 3.0], [0, 0, 0]), name="camera")
    b.save(HERE / "spot.glb", [parent, lamp, cam])


if __name__ == "__main__":
    directional()
    point_lights()
    spot()
    for p in sorted(HERE.glob("*.glb")):
        print(f"wrote {p} ({p.stat().st_size} bytes)")
