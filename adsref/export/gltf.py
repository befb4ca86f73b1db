"""``adsref export``: a scene as glTF 2.0 (``.glb`` or ``.gltf`` with its buffer embedded) with KHR_lights_punctual.

Written with pygltflib.  Every object becomes one node (identity transform) whose mesh holds the world-space
vertices and the vertex normals adsref shades with (after the object's ``normals`` mode), so an engine sees the
same surface; materials carry ``baseColorFactor = kd`` and the ADS parameters glTF lacks in ``extras.adsref``
(``ambient``, ``specular``, ``shininess``); the camera and the lights become glTF cameras and lights
(the inverse of :mod:`adsref.scene.gltf`: a light's ``color x intensity`` is its ADS colour).

The lights are written for a reading (``lights``, :data:`adsref.scene.gltf.LIGHT_READINGS`; ``adsref export
--lights``, the reading the scene was loaded with): the file that reading reads back with the same lights, so that
the engine it transcribes renders what adsref's reading of the source did.  The intensity is ``max(colour)``
divided by what the reading makes of a unit intensity (Blender's importer: 1/683), the colour the rest; the
``range`` the one the reading turns into the light's attenuation (three.js's window ``distance``, Filament's falloff
radius, none where the engine's own default gives the same window: inverse square under ``gltf``, gltfio 1.53.4's
10 m radius under ``filament``).

What the reading cannot express goes into ``extras.adsref`` with one warning each: another attenuation, another
spot curve (and cones with ``inner == outer``), a light's separate specular colour, ambient light, area and
rectangle lights; engines ignore ``extras``, and so do the engine readings.  Per-vertex colours are not exported
(a warning).  Textures become embedded sRGB PNGs (``baseColorTexture``, ``TEXCOORD_0``).  The render
settings (size, shading, ...) are kept in the root's ``extras.adsref.render``, so ``adsref render`` of the file
gives the source scene's image.
"""

from __future__ import annotations

import base64
import math
import warnings
from dataclasses import asdict, fields
from pathlib import Path

import numpy as np

from adsref.files import atomic_path, check_output_file
from adsref.lights.attenuation import AttenuationModel
from adsref.lights.types import attenuated, cone, delta_light
from adsref.scene.attenuation import MODEL_PARAMS
from adsref.scene.model import RenderSettings, Scene

EXPORT_SUFFIXES = (".glb", ".gltf")


def check_output(path: str | Path) -> Path:
    """The output path, checked before any work as every command's is: a ``.glb`` or ``.gltf`` name, not a
    directory, its directory writable (created if missing); else a one-line :class:`~adsref.files.OutputError`."""
    return check_output_file(path, EXPORT_SUFFIXES)


def _warn(scene: Scene, what: str) -> None:
    warnings.warn(f"{scene.source}: glTF cannot express {what}: kept in extras.adsref", RuntimeWarning, stacklevel=3)


class _Writer:
    """One binary buffer with its views and accessors, and the document's lists."""

    def __init__(self):
        import pygltflib as G

        self.G = G
        self.doc = G.GLTF2(asset=G.Asset(version="2.0", generator="adsref export"))
        self.blob = bytearray()

    def accessor(self, array: np.ndarray, kind: str) -> int:
        G = self.G
        if kind == "indices":
            arr = np.ascontiguousarray(array, dtype=np.uint32).reshape(-1)
            acc = dict(componentType=G.UNSIGNED_INT, count=arr.size, type=G.SCALAR)
            target = G.ELEMENT_ARRAY_BUFFER
        else:
            arr = np.ascontiguousarray(array, dtype=np.float32)
            acc = dict(componentType=G.FLOAT, count=len(arr), type=G.VEC2 if arr.shape[1] == 2 else G.VEC3)
            if kind == "POSITION":  # required there by glTF 2.0 section 3.7.2.1
                acc |= dict(min=arr.min(axis=0).tolist(), max=arr.max(axis=0).tolist())
            target = G.ARRAY_BUFFER
        while len(self.blob) % 4:
            self.blob.append(0)
        self.doc.bufferViews.append(G.BufferView(buffer=0, byteOffset=len(self.blob), byteLength=arr.nbytes,
                                                 target=target))
        self.blob.extend(arr.tobytes())
        self.doc.accessors.append(G.Accessor(bufferView=len(self.doc.bufferViews) - 1, **acc))
        return len(self.doc.accessors) - 1

    def node(self, **kw) -> int:
        self.doc.nodes.append(self.G.Node(**kw))
        return len(self.doc.nodes) - 1


def _rotation(forward, up) -> list[float]:
    """Unit quaternion (x, y, z, w) of the frame whose -Z is ``forward`` and +Y the part of ``up`` orthogonal to it
    (glTF cameras and lights look down -Z); Shepperd's method on the rotation matrix."""
    f = np.asarray(forward, dtype=np.float64)
    f = f / np.linalg.norm(f)
    u = np.asarray(up, dtype=np.float64)
    x = np.cross(f, u)
    if np.linalg.norm(x) < 1e-12:                          # up parallel to forward: any perpendicular will do
        x = np.cross(f, [1.0, 0.0, 0.0] if abs(f[0]) < 0.9 else [0.0, 1.0, 0.0])
    x /= np.linalg.norm(x)
    y = np.cross(x, f)
    R = np.column_stack([x, y, -f])
    t = np.trace(R)
    if t > 0:
        s = 2.0 * math.sqrt(1.0 + t)
        q = [(R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s, s / 4]
    else:
        i = int(np.argmax(np.diag(R)))
        j, k = (i + 1) % 3, (i + 2) % 3
        s = 2.0 * math.sqrt(1.0 + R[i, i] - R[j, j] - R[k, k])
        q = [0.0, 0.0, 0.0, (R[k, j] - R[j, k]) / s]
        q[i], q[j], q[k] = s / 4, (R[j, i] + R[i, j]) / s, (R[k, i] + R[i, k]) / s
    return [float(c) for c in q]


def _meshes(w: _Writer, scene: Scene, geo) -> list[int]:
    """One node, mesh and material per object, from the merged world-space geometry."""
    G = w.G
    nodes = []
    for o, obj in enumerate(scene.objects):
        first, end = geo.vertex_ranges[o]
        faces = geo.faces[geo.face_object == o] - first
        v, n = geo.vertices[first:end], geo.normals[first:end]
        attrs = G.Attributes(POSITION=w.accessor(v, "POSITION"), NORMAL=w.accessor(n, "NORMAL"))
        if any(np.any(np.ptp(getattr(geo, k)[first:end], axis=0) > 0) for k in ("ka", "kd", "ks")):
            _warn(scene, f"objects[{o}]'s per-vertex colours (not exported; the material's colours are)")
        m = obj.material
        kd = [float(c) for c in m.diffuse]
        texture = None
        if geo.textures[o] is not None and geo.uv is not None:
            attrs.TEXCOORD_0 = w.accessor(geo.uv[first:end] * [1.0, -1.0] + [0.0, 1.0], "TEXCOORD_0")  # v down
            texture = G.TextureInfo(index=_texture(w, geo.textures[o]))
            kd = [1.0, 1.0, 1.0]    # the texture replaces kd (glTF multiplies the factor in)
        extras = {"ambient": list(m.ambient), "specular": list(m.specular), "shininess": m.shininess}
        if max(kd) > 1.0:
            _warn(scene, f"objects[{o}].material.diffuse above 1 (baseColorFactor is clamped; extras keep it)")
            extras["diffuse"] = kd
        pbr = G.PbrMetallicRoughness(baseColorFactor=[min(c, 1.0) for c in kd] + [1.0], metallicFactor=0.0,
                                     roughnessFactor=1.0, baseColorTexture=texture)
        w.doc.materials.append(G.Material(pbrMetallicRoughness=pbr, name=obj.name or f"object{o}",
                                          doubleSided=scene.render.cull == "none", extras={"adsref": extras}))
        prim = G.Primitive(attributes=attrs, indices=w.accessor(faces, "indices"), material=len(w.doc.materials) - 1)
        w.doc.meshes.append(G.Mesh(primitives=[prim], name=obj.name or f"object{o}"))
        nodes.append(w.node(mesh=len(w.doc.meshes) - 1, name=obj.name or f"object{o}"))
    return nodes


def _texture(w: _Writer, linear: np.ndarray) -> int:
    """A linear kd texture as an embedded 8-bit sRGB PNG (exact for a texture read from one), sampled with repeat
    wrapping and bilinear filtering as adsref samples it; returns the glTF texture index."""
    import io

    from PIL import Image

    from adsref.materials.colors import to_srgb8

    G = w.G
    png = io.BytesIO()
    Image.fromarray(to_srgb8(linear)).save(png, format="PNG")
    data = png.getvalue()
    while len(w.blob) % 4:
        w.blob.append(0)
    w.doc.bufferViews.append(G.BufferView(buffer=0, byteOffset=len(w.blob), byteLength=len(data)))
    w.blob.extend(data)
    w.doc.images.append(G.Image(bufferView=len(w.doc.bufferViews) - 1, mimeType="image/png"))
    if not w.doc.samplers:
        w.doc.samplers.append(G.Sampler(magFilter=G.LINEAR, minFilter=G.LINEAR, wrapS=G.REPEAT, wrapT=G.REPEAT))
    w.doc.textures.append(G.Texture(sampler=0, source=len(w.doc.images) - 1))
    return len(w.doc.textures) - 1


def _camera(w: _Writer, scene: Scene, geo) -> int:
    from adsref.pipeline.cameras import clip_range

    G = w.G
    cam, rs = scene.camera, scene.render
    eye = np.asarray(cam.position, dtype=np.float64)
    fwd = np.asarray(cam.target, dtype=np.float64) - eye
    near, far = clip_range(cam, eye, fwd / np.linalg.norm(fwd), geo.bounds)
    aspect = rs.width / rs.height
    if cam.type == "orthographic":
        c = G.Camera(type="orthographic", orthographic=G.Orthographic(xmag=cam.height / 2 * aspect,
                                                                      ymag=cam.height / 2, znear=near, zfar=far))
    else:
        c = G.Camera(type="perspective", perspective=G.Perspective(yfov=math.radians(cam.fov), aspectRatio=aspect,
                                                                   znear=near, zfar=far))
    w.doc.cameras.append(c)
    return w.node(camera=0, translation=eye.tolist(), rotation=_rotation(fwd, cam.up), name="camera")


def _punctual(scene: Scene, i: int, light, reading: str) -> tuple[dict, dict]:
    """A point, spot or directional light as a KHR_lights_punctual light that ``reading`` reads back as ``light``
    (:func:`_unit_color`, :func:`_range_for`), and its ``extras.adsref`` (what the reading cannot express)."""
    from adsref.scene.gltf import read_punctual

    c = [float(x) for x in light.color]
    peak = max(c)
    out = {"type": light.type, "color": [x / peak for x in c] if peak > 0 else [1.0, 1.0, 1.0],
           "intensity": peak / _unit_color(light.type, reading), "name": f"lights[{i}]"}
    extras = {}
    if light.specular is not None:
        _warn(scene, f"lights[{i}]'s separate specular colour")
        extras["specular"] = list(light.specular)
    if not attenuated(light):                   # a directional light: no range, no cone
        return out, extras
    if cone(light):
        out["spot"] = {"innerConeAngle": math.radians(light.inner), "outerConeAngle": math.radians(light.outer)}
        if light.inner >= light.outer:
            _warn(scene, f"lights[{i}]'s cone with inner == outer (glTF needs inner < outer)")
            out["spot"]["innerConeAngle"] = math.radians(light.outer) * (1 - 1e-6)
            extras |= {"inner": light.inner, "outer": light.outer}
    rng = _range_for(light, out, reading)
    if rng is None:
        _warn(scene, f"lights[{i}]'s attenuation for the {reading} reading")
        att = light.attenuation
        extras["attenuation"] = ({"model": att.model} | dict(att.params)) if isinstance(att, AttenuationModel) \
            else list(att)
    elif math.isfinite(rng):
        out["range"] = rng
    if cone(light) and read_punctual(out, reading)["falloff"] != light.falloff:
        _warn(scene, f"lights[{i}]'s spot falloff {light.falloff!r} for the {reading} reading (its curve of the "
                     "cone is another)")
        extras |= {"falloff": light.falloff, "exponent": light.exponent}
    return out, extras


def _unit_color(kind: str, reading: str) -> float:
    """The ADS colour ``reading`` gives a white light of glTF intensity 1 of type ``kind`` (1, or 1/683 for
    Blender's importer): the factor the exported intensity is divided by."""
    from adsref.scene.gltf import read_punctual

    light = {"type": kind, "intensity": 1.0} | ({"spot": {}} if kind == "spot" else {})
    return float(read_punctual(light, reading)["color"][0])


def _canonical(att) -> tuple:
    """``[a0, a1, a2]`` or a model with every parameter (defaults filled in): what two attenuations are compared by."""
    if isinstance(att, AttenuationModel):
        att = {"model": att.model} | dict(att.params)
    if isinstance(att, dict):
        defaults = {k: d for k, (d, _, _) in MODEL_PARAMS[att["model"]].items()}
        return att["model"], tuple(sorted((defaults | {k: v for k, v in att.items() if k != "model"}).items()))
    return "list", tuple(("a", float(a)) for a in att)


def _same(a: tuple, b: tuple) -> bool:
    return a[0] == b[0] and len(a[1]) == len(b[1]) and all(
        ka == kb and math.isclose(va, vb, rel_tol=1e-12, abs_tol=0.0) for (ka, va), (kb, vb) in zip(a[1], b[1]))


def _range_for(light, out: dict, reading: str) -> float | None:
    """The glTF ``range`` (``inf``: none) with which ``reading`` reads the light ``out`` back with ``light``'s
    attenuation, or None where no range does.  Tried: none, then each distance parameter of the attenuation (a
    window's radius: three.js's ``distance``, Filament's and Babylon's ``range``), so that an engine sees the window
    adsref's reading of it has: three.js's GLTFLoader sets ``distance = range``, Babylon's loader ``range``, and
    Filament's gltfio the falloff radius ``range``, or without one a fixed radius
    (:func:`adsref.scene.gltf.filament_gltf_falloff`)."""
    from adsref.scene.gltf import read_punctual

    want = _canonical(light.attenuation)
    tried = [math.inf] + sorted({v for k, v in want[1] if k in ("range", "distance", "radius")
                                 and math.isfinite(v) and v > 0})
    for rng in tried:
        table = read_punctual(out | ({"range": rng} if math.isfinite(rng) else {}), reading)
        if _same(_canonical(table["attenuation"]), want):
            return rng
    return None


def _toml_light(light) -> dict:
    """An area or rectangle light as its scene-file table."""
    return {k: (list(v) if isinstance(v, tuple) else v) for k, v in asdict(light).items() if v is not None}


def _lights(w: _Writer, scene: Scene, reading: str) -> tuple[list[int], list[dict]]:
    defs, nodes, other = [], [], []
    for i, light in enumerate(scene.lights):
        if not delta_light(light):                    # glTF's punctual lights are the delta lights
            _warn(scene, f"lights[{i}], {'an area' if light.type == 'area' else 'a rectangle'} light")
            other.append(_toml_light(light))
            continue
        out, extras = _punctual(scene, i, light, reading)
        if extras:
            out["extras"] = {"adsref": extras}
        defs.append(out)
        kw = {"extensions": {"KHR_lights_punctual": {"light": len(defs) - 1}}, "name": f"lights[{i}]"}
        if hasattr(light, "position"):
            kw["translation"] = [float(x) for x in light.position]
        if hasattr(light, "direction"):
            kw["rotation"] = _rotation(light.direction, [0.0, 1.0, 0.0])
        nodes.append(w.node(**kw))
    if defs:
        w.doc.extensionsUsed = ["KHR_lights_punctual"]
        w.doc.extensions = {"KHR_lights_punctual": {"lights": defs}}
    return nodes, other


def gltf_document(scene: Scene, lights: str = "gltf") -> tuple[object, bytes]:
    """The pygltflib document of ``scene``, its lights written for the ``lights`` reading, and its binary buffer."""
    from adsref.geometry.world import build_geometry

    geo = build_geometry(scene)
    w = _Writer()
    roots = _meshes(w, scene, geo) + [_camera(w, scene, geo)]
    light_nodes, other = _lights(w, scene, lights)
    roots += light_nodes
    rs = scene.render
    extras = {"render": {f.name: (list(getattr(rs, f.name)) if isinstance(getattr(rs, f.name), tuple)
                                  else getattr(rs, f.name)) for f in fields(RenderSettings)}}
    if any(scene.ambient):
        _warn(scene, "the ambient light")
        extras["ambient"] = list(scene.ambient)
    if other:
        extras["lights"] = other
    w.doc.extras = {"adsref": extras}
    w.doc.scenes = [w.G.Scene(nodes=roots)]
    w.doc.scene = 0
    w.doc.buffers = [w.G.Buffer(byteLength=len(w.blob))]
    return w.doc, bytes(w.blob)


def export_gltf(scene: Scene, path: str | Path, lights: str = "gltf") -> Path:
    """Write ``scene`` to ``path`` (``.glb``, or ``.gltf`` with the buffer as a data URI), atomically
    (:func:`adsref.files.atomic_path`: a temporary name beside it, renamed into place); its lights are written for
    reading ``lights`` (:data:`adsref.scene.gltf.LIGHT_READINGS`): that reading, and the engine it reads as, read
    the file back with the scene's lights."""
    out = check_output(path)
    doc, blob = gltf_document(scene, lights)
    with atomic_path(out) as tmp:
        if out.suffix.lower() == ".glb":
            doc.set_binary_blob(blob)
            doc.save_binary(str(tmp))
        else:
            doc.buffers[0].uri = "data:application/octet-stream;base64," + base64.b64encode(blob).decode("ascii")
            tmp.write_text(doc.to_json())
    return out
