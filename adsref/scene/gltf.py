"""glTF 2.0 scenes (``.gltf``/``.glb``) with KHR_lights_punctual lights, read into adsref's scene tables.

trimesh's glTF loader decodes the meshes (accessors, buffers, textures, UVs); pygltflib reads what trimesh does
not (the node hierarchy walked here, KHR_lights_punctual, cameras, materials' factors and ``extras``).  The result
is a :class:`GltfScene`: the meshes as world-space :class:`~adsref.scene.model.MeshData` objects and the rest as
scene-file tables, which :mod:`adsref.scene.load` validates like a TOML scene's.

Mapping (KhronosGroup/glTF extensions/2.0/Khronos/KHR_lights_punctual/README.md):

- a light's ADS colour is ``color x intensity``; its direction is the node's -Z; spot cones are the extension's
  half-angles (radians; defaults 0 and pi/4);
- ``lights="gltf"``: the extension's range window ``max(min(1 - (d/range)^4, 1), 0) / d^2`` (inverse square
  without ``range``) and spot ramp ``saturate(cd scale + offset)^2``; ``threejs``, ``filament``, ``babylon``,
  ``blender`` (an alias of ``cycles``), ``cycles``, ``eevee``: the same light as that engine's loader and shader
  read it (:data:`ENGINE_LIGHTS`);
- materials: ``kd = baseColorFactor`` (times ``baseColorTexture``, decoded from sRGB), ``ka = kd`` (the ambient
  term then matches a uniform sky, as Mitsuba's ``constant`` emitter); ``extras.adsref`` may give ``ambient``,
  ``specular``, ``shininess``;
- the scene's first camera (perspective ``yfov``/``znear``/``zfar``/``aspectRatio``, orthographic ``ymag``);
  without one, a camera looking at the scene's bounding sphere along -Z;
- the scene's ``extras.adsref`` (written by ``adsref export``): ``render`` and ``camera``; and, for the ``gltf``
  reading only (:data:`EXTRAS_READINGS`: adsref's own reading of its own files), ``ambient``, the lights glTF cannot
  express and each light's ``extras.adsref`` (attenuation, falloff, specular colour), as scene-file tables.  An
  engine reading renders what the engine renders: engines ignore ``extras``, and glTF has no ambient light, so
  every reading but ``gltf`` leaves these out (one warning naming what was left out);
- buffer and image ``uri``s are URI references (RFC 3986): a relative one is percent-decoded before it names a
  file beside the glTF file (``my%20data.bin`` is ``my data.bin``), as the glTF 2.0 specification says.

Skins, morph targets, animations, other extensions, emission, alpha modes, vertex colours (COLOR_0) and
lines/points give one warning each.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from urllib.parse import unquote

import numpy as np

from adsref.errors import SceneError
from adsref.materials.colors import srgb_to_linear
from adsref.scene.model import MeshData

GLTF_SUFFIXES = (".gltf", ".glb")
LIGHT_READINGS = ("gltf", "threejs", "filament", "babylon", "blender", "cycles", "eevee")
BLENDER_READINGS = ("blender", "cycles", "eevee")   # Blender's importer: cd -> W; ``blender`` is ``cycles``
BLENDER_LM_PER_W = 683.0        # glTF-Blender-IO addons/io_scene_gltf2/blender/com/conversion.py PBR_WATTS_TO_LUMENS
EEVEE_LIGHT_THRESHOLD = 0.01    # Blender's scene.eevee.light_threshold default (DNA_scene_defaults.h)
_TRIANGLE_MODES = (4, 5)        # TRIANGLES, TRIANGLE_STRIP (trimesh decodes both)
_TRIMESH_MODES = (0, 1, 4, 5)   # POINTS and LINES become non-mesh geometry in trimesh; other modes it skips
_LIGHTS_EXT = "KHR_lights_punctual"
# the readings that apply extras.adsref's lighting (ambient, extra lights, per-light overrides): adsref's own; an
# engine reading leaves them out, as the engine does
EXTRAS_READINGS = ("gltf",)


@dataclass
class GltfScene:
    """What a glTF file gives: ``objects`` (dicts with ``mesh``, ``name``, ``material`` table, ``keypath``) and
    scene-file tables ``render``, ``camera``, ``ambient`` and ``lights`` (each light with its ``keypath``)."""

    objects: list[dict] = field(default_factory=list)
    render: dict = field(default_factory=dict)
    camera: dict = field(default_factory=dict)
    ambient: dict = field(default_factory=dict)
    lights: list[tuple[str, dict]] = field(default_factory=list)


def read_gltf(path: str | Path, lights: str = "gltf") -> GltfScene:
    """Read a ``.gltf``/``.glb`` file; ``lights`` says whose formulas its KHR_lights_punctual lights follow."""
    path = Path(path)
    src = str(path)
    doc = _document(path)
    _warn_unsupported(doc, src)
    world = _world_matrices(doc, src)
    out = GltfScene()
    out.objects = _objects(doc, path, world)
    out.lights = _lights(doc, world, lights, src)
    extras = (doc.extras or {}).get("adsref", {}) if isinstance(doc.extras, dict) else {}
    out.render, out.camera = _camera(doc, world, out.objects, src)
    out.render.update(extras.get("render", {}))
    out.camera.update(extras.get("camera", {}))
    if lights in EXTRAS_READINGS:
        if "ambient" in extras:
            out.ambient = {"color": extras["ambient"]}
        out.lights += [(f"extras.adsref.lights[{i}]", t) for i, t in enumerate(extras.get("lights", []))]
    else:
        _warn_extras_left_out(src, lights, [what for what, present in (
            ("ambient", "ambient" in extras), ("lights", bool(extras.get("lights"))),
            ("on lights", _lights_have_extras(doc, src))) if present])
    return out


def _lights_have_extras(doc, src: str) -> bool:
    """Whether a KHR_lights_punctual light of ``doc`` has an ``extras.adsref``."""
    return any(isinstance(d, dict) and isinstance(d.get("extras"), dict) and bool(d["extras"].get("adsref"))
               for d in _light_defs(doc, src))


def _warn_extras_left_out(src: str, reading: str, parts: list[str]) -> None:
    """One warning naming the ``extras.adsref`` lighting an engine reading leaves out (:data:`EXTRAS_READINGS`)."""
    if parts:
        names = ", ".join(f"extras.adsref {p}" if p == "on lights" else f"extras.adsref.{p}" for p in parts)
        warnings.warn(f"{src}: {names} left out: the {reading} reading renders what the engine renders (engines "
                      "ignore extras; glTF has no ambient light)", RuntimeWarning, stacklevel=4)


def _document(path: Path):
    import pygltflib

    try:
        doc = pygltflib.GLTF2().load(str(path))
    except Exception as exc:  # pygltflib raises many types for corrupt files
        raise SceneError(str(path), "", f"cannot read glTF: {type(exc).__name__}: {exc}") from None
    if doc is None:
        raise SceneError(str(path), "", "cannot read glTF: not a glTF 2.0 file")
    if not str(doc.asset.version).startswith("2."):
        raise SceneError(str(path), "asset.version", f"expected glTF 2.x, got {doc.asset.version!r}")
    return doc


def _warn_unsupported(doc, src: str) -> None:
    """One warning per kind of content adsref does not render (never an error)."""
    found = []
    if doc.skins:
        found.append("skins")
    if doc.animations:
        found.append("animations")
    if any(p.targets for m in doc.meshes for p in m.primitives):
        found.append("morph targets")
    used = set(doc.extensionsUsed or []) - {_LIGHTS_EXT}
    found += [f"extension {e}" for e in sorted(used)]
    if any(any(m.emissiveFactor or [0.0]) for m in doc.materials):
        found.append("emission (emissiveFactor)")
    if any(m.alphaMode not in (None, "OPAQUE") for m in doc.materials):
        found.append("alpha modes other than OPAQUE")
    if any(p.attributes.COLOR_0 is not None for m in doc.meshes for p in m.primitives):
        found.append("vertex colours (COLOR_0)")
    if any(p.mode not in _TRIANGLE_MODES and p.mode is not None for m in doc.meshes for p in m.primitives):
        found.append("primitives that are not triangles")
    for what in found:
        warnings.warn(f"{src}: glTF {what} not supported: ignored", RuntimeWarning, stacklevel=4)


# --- nodes ------------------------------------------------------------------------------------------------------

def _local_matrix(node) -> np.ndarray:
    """glTF 2.0 section 3.5.3: ``matrix`` (column-major), else ``T * R * S`` (rotation a unit quaternion x, y, z, w)."""
    if node.matrix is not None:
        return np.asarray(node.matrix, dtype=np.float64).reshape(4, 4).T
    x, y, z, w = node.rotation if node.rotation is not None else (0.0, 0.0, 0.0, 1.0)
    R = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                  [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                  [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
    M = np.eye(4)
    M[:3, :3] = R @ np.diag(node.scale if node.scale is not None else (1.0, 1.0, 1.0))
    M[:3, 3] = node.translation if node.translation is not None else (0.0, 0.0, 0.0)
    return M


def _world_matrices(doc, src: str) -> dict[int, np.ndarray]:
    """World matrix of every node reachable from the default scene (breadth first, each node once)."""
    scenes = doc.scenes or []
    index = doc.scene if doc.scene is not None else 0
    roots = scenes[index].nodes if scenes and index < len(scenes) else list(range(len(doc.nodes)))
    world: dict[int, np.ndarray] = {}
    queue = [(n, np.eye(4)) for n in roots or []]
    while queue:
        n, parent = queue.pop(0)
        if not isinstance(n, int) or not 0 <= n < len(doc.nodes):
            raise SceneError(src, "nodes", f"node index {n!r} out of range (0..{len(doc.nodes) - 1})")
        if n in world:
            continue
        M = parent @ _local_matrix(doc.nodes[n])
        if not np.all(np.isfinite(M)):
            raise SceneError(src, f"nodes[{n}]", "non-finite transform")
        world[n] = M
        queue += [(c, M) for c in doc.nodes[n].children or []]
    return world


# --- meshes and materials -----------------------------------------------------------------------------------------

def _uri_resolver(path: Path):
    """trimesh's resolver of the files beside ``path`` (never outside its folder), given the glTF ``uri``s
    percent-decoded (RFC 3986 section 2.1: ``%20`` is a space), which trimesh passes on as written."""
    import trimesh

    class UriResolver(trimesh.resolvers.FilePathResolver):
        def get(self, name: str):
            return super().get(unquote(name))

    return UriResolver(str(path))


def _trimesh_geometry(path: Path, doc) -> dict[tuple[int, int], dict]:
    """trimesh's decoded primitives by ``(mesh, primitive)``: its loader names them in that order."""
    import trimesh.exchange.gltf as tg

    try:
        with path.open("rb") as fh:
            load = tg.load_glb if path.suffix.lower() == ".glb" else tg.load_gltf
            kw = load(fh, resolver=_uri_resolver(path))
    except Exception as exc:  # truncated files, missing buffers, accessors past their buffer
        raise SceneError(str(path), "", f"cannot read glTF meshes: {type(exc).__name__}: {exc}") from None
    names = iter(kw["geometry"].items())
    out = {}
    for i, mesh in enumerate(doc.meshes):
        for j, prim in enumerate(mesh.primitives):
            mode = 4 if prim.mode is None else prim.mode
            if mode not in _TRIMESH_MODES:
                continue
            _, geom = next(names)
            if mode in _TRIANGLE_MODES:
                expected = doc.accessors[prim.attributes.POSITION].count
                if len(geom["vertices"]) != expected:   # trimesh's naming order changed: a bug, not the file's
                    raise RuntimeError(f"trimesh's primitive {i}.{j} has {len(geom['vertices'])} vertices, "
                                       f"its POSITION accessor {expected}")
                out[(i, j)] = geom
    return out


def _material_table(doc, index: int | None, geom: dict, src: str, keypath: str) -> tuple[dict, np.ndarray | None]:
    """The scene-file material table of glTF material ``index`` and the primitive's linear kd texture (or None)."""
    if index is None:
        return {"ambient": [1.0, 1.0, 1.0], "diffuse": [1.0, 1.0, 1.0]}, None
    if not 0 <= index < len(doc.materials):
        raise SceneError(src, f"{keypath}.material", f"material index {index} out of range")
    mat = doc.materials[index]
    pbr = mat.pbrMetallicRoughness
    factor = list(pbr.baseColorFactor if pbr and pbr.baseColorFactor else (1.0, 1.0, 1.0, 1.0))[:3]
    table = {"ambient": factor, "diffuse": factor}
    extras = mat.extras.get("adsref", {}) if isinstance(mat.extras, dict) else {}
    if not isinstance(extras, dict):
        raise SceneError(src, f"materials[{index}].extras.adsref", "expected an object")
    table.update({k: v for k, v in extras.items()})
    texture = None
    visual = geom.get("visual")
    image = getattr(getattr(visual, "material", None), "baseColorTexture", None) if visual is not None else None
    if pbr and pbr.baseColorTexture is not None and image is not None and getattr(visual, "uv", None) is not None:
        texture = srgb_to_linear(np.asarray(image.convert("RGB"), dtype=np.float64) / 255.0) * np.asarray(factor)
        table["texture"] = "mesh"
    return table, texture


def _objects(doc, path: Path, world: dict[int, np.ndarray]) -> list[dict]:
    """One object per (node, triangle primitive): vertices and normals in world space, winding kept front."""
    src = str(path)
    geoms = _trimesh_geometry(path, doc)
    out = []
    for n, M in world.items():
        node = doc.nodes[n]
        if node.mesh is None:
            continue
        if not 0 <= node.mesh < len(doc.meshes):
            raise SceneError(src, f"nodes[{n}].mesh", f"mesh index {node.mesh} out of range")
        for j, prim in enumerate(doc.meshes[node.mesh].primitives):
            key = f"meshes[{node.mesh}].primitives[{j}]"
            if (node.mesh, j) not in geoms:
                continue
            mesh = _world_mesh(geoms[(node.mesh, j)], M, src, key)
            table, texture = _material_table(doc, prim.material, geoms[(node.mesh, j)], src, key)
            if texture is not None:
                mesh = MeshData(mesh.vertices, mesh.faces, normals=mesh.normals, uv=mesh.uv, texture=texture)
            name = node.name or f"node{n}"
            out.append({"mesh": mesh, "name": name if len(doc.meshes[node.mesh].primitives) == 1 else f"{name}.{j}",
                        "material": table, "keypath": key})
    return out


def _world_mesh(geom: dict, M: np.ndarray, src: str, key: str) -> MeshData:
    """A primitive in world space; without stored normals, flat ones (glTF 2.0 section 3.7.2.1)."""
    v = np.asarray(geom["vertices"], dtype=np.float64)
    faces = np.asarray(geom["faces"], dtype=np.int64).reshape(-1, 3)
    if not np.all(np.isfinite(v)):
        raise SceneError(src, f"{key}.attributes.POSITION", "non-finite vertex positions")
    if len(faces) and (faces.min() < 0 or faces.max() >= len(v)):
        raise SceneError(src, f"{key}.indices", f"vertex index out of range (the primitive has {len(v)} vertices)")
    normals = geom.get("vertex_normals")
    visual = geom.get("visual")
    uv = getattr(visual, "uv", None) if visual is not None else None
    uv = None if uv is None else np.asarray(uv, dtype=np.float64)
    if normals is None:  # split the vertices and give each its face's normal
        v, faces = v[faces].reshape(-1, 3), np.arange(3 * len(faces)).reshape(-1, 3)
        uv = None if uv is None else uv[np.asarray(geom["faces"]).reshape(-1)]
        e = np.cross(v[faces[:, 1]] - v[faces[:, 0]], v[faces[:, 2]] - v[faces[:, 0]])
        normals = np.repeat(e, 3, axis=0)
    normals = np.asarray(normals, dtype=np.float64)
    if not np.all(np.isfinite(normals)):
        raise SceneError(src, f"{key}.attributes.NORMAL", "non-finite normals")
    world_v = v @ M[:3, :3].T + M[:3, 3]
    world_n = normals @ np.linalg.inv(M[:3, :3])          # (M^-1)^T applied to row vectors
    if np.linalg.det(M[:3, :3]) < 0:
        faces = faces[:, ::-1]      # glTF 2.0 section 3.7.4: a mirroring transform reverses the winding
    return MeshData(world_v, faces, normals=world_n, uv=uv)


# --- lights -----------------------------------------------------------------------------------------------------

def _light_defs(doc, src: str) -> list[dict]:
    ext = (doc.extensions or {}).get(_LIGHTS_EXT, {})
    defs = ext.get("lights", []) if isinstance(ext, dict) else None
    if not isinstance(defs, list):
        raise SceneError(src, f"extensions.{_LIGHTS_EXT}.lights", "expected an array of lights")
    return defs


def _number(value, src, key, default, minimum=0.0, exclusive=False) -> float:
    if value is None:
        return default
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) \
            or (value <= minimum if exclusive else value < minimum):
        raise SceneError(src, key, f"expected a finite number {'>' if exclusive else '>='} {minimum:g}, got {value!r}")
    return float(value)


def read_punctual(light: dict, reading: str = "gltf", src: str = "<light>") -> dict:
    """The scene-file table of the KHR_lights_punctual light ``light`` (a dict as in the file) on a node at the
    origin with no rotation, as ``reading`` reads it (without the light's ``extras``): what ``adsref export``
    checks its lights against."""
    return _light_table(light, np.eye(4), reading, src, "light")


def _light_table(light: dict, M: np.ndarray, reading: str, src: str, key: str) -> dict:
    """A KHR_lights_punctual light at world matrix ``M`` as a scene-file light table read as ``reading``."""
    if not isinstance(light, dict):
        raise SceneError(src, key, "expected an object")
    kind = light.get("type")
    if kind not in ("directional", "point", "spot"):
        raise SceneError(src, f"{key}.type", f"expected \"directional\", \"point\" or \"spot\", got {kind!r}")
    color = light.get("color", [1.0, 1.0, 1.0])
    if not isinstance(color, list) or len(color) != 3:
        raise SceneError(src, f"{key}.color", f"expected an array of 3 numbers, got {color!r}")
    color = [_number(c, src, f"{key}.color[{i}]", 1.0) for i, c in enumerate(color)]
    intensity = _number(light.get("intensity"), src, f"{key}.intensity", 1.0)
    # Blender's importer (glTF-Blender-IO addons/io_scene_gltf2/blender/imp/light.py, lighting mode SPEC, the
    # default): a point or spot gets W = cd * 4 pi / 683 (calc_energy_pointlike), which Blender radiates as
    # W / (4 pi) per sr, spots too ("as if they're points", blender/exp/lights.py); a sun W/m^2 = lux / 683
    # (calc_energy_directional): the ADS colour is intensity / 683 in each case
    scale = intensity / BLENDER_LM_PER_W if reading in BLENDER_READINGS else intensity
    axis = -M[:3, 2]
    if np.linalg.norm(axis) == 0:
        raise SceneError(src, key, "the light's node has a singular transform (no -Z axis)")
    table = {"type": kind, "color": [c * scale for c in color]}
    if kind == "directional":
        return table | {"direction": (axis / np.linalg.norm(axis)).tolist()}
    rng = _number(light.get("range"), src, f"{key}.range", math.inf, exclusive=True)
    table |= {"position": M[:3, 3].tolist(), "attenuation": _attenuation(reading, rng, intensity, color)}
    if kind == "point":
        return table
    spot = light.get("spot")
    if not isinstance(spot, dict):
        raise SceneError(src, f"{key}.spot", "a spot light needs a spot object")
    inner = _number(spot.get("innerConeAngle"), src, f"{key}.spot.innerConeAngle", 0.0)
    outer = _number(spot.get("outerConeAngle"), src, f"{key}.spot.outerConeAngle", math.pi / 4)
    if not inner < outer <= math.pi / 2:
        raise SceneError(src, f"{key}.spot", f"expected 0 <= innerConeAngle < outerConeAngle <= pi/2, "
                                              f"got {inner!r} and {outer!r}")
    return table | {"direction": (axis / np.linalg.norm(axis)).tolist(), "inner": math.degrees(inner),
                    "outer": math.degrees(outer), "falloff": ENGINE_LIGHTS[reading][1]}


def _gltf_att(rng: float, intensity: float):
    return [0.0, 0.0, 1.0] if math.isinf(rng) else {"model": "gltf", "range": rng}


def _threejs_att(rng: float, intensity: float):
    """three.js GLTFLoader ``_loadLight``: ``distance = range ?? 0``, ``decay = 2``."""
    return {"model": "threejs", "distance": 0.0 if math.isinf(rng) else rng, "decay": 2.0}


FILAMENT_GLTF_RADIUS = 10.0     # metres: gltfio's falloff radius for a light without range (npm filament 1.53.4)


def filament_gltf_falloff(intensity: float) -> float:
    """The falloff radius Filament's gltfio gives a point or spot light without ``range`` (google/filament
    libs/gltfio/src/AssetLoader.cpp ``createLight``), in the release adsref runs (npm ``filament`` 1.53.4): 10 m,
    whatever the intensity (measured on that release's images of a floor under one range-less point light:
    10.001 m at 0.25, 5 and 100 cd, with the squared window).  Later gltfio (PR #10327) derives the radius from the
    intensity, ``(I / 0.05)^(1/4)``, the distance where ``I`` falls to 0.05 cd with a fourth root for the square
    root; this reading follows the pinned release.  (The extension asks for an infinite range; Filament's clustered
    lights need one.)"""
    return FILAMENT_GLTF_RADIUS


def _filament_att(rng: float, intensity: float):
    """gltfio ``createLight``: the falloff radius is ``range``, or :func:`filament_gltf_falloff` without one."""
    radius = filament_gltf_falloff(intensity) if math.isinf(rng) else rng
    return [0.0, 0.0, 1.0] if radius <= 0 else {"model": "filament", "range": radius}


def _babylon_att(rng: float, intensity: float):
    return {"model": "babylon"} | ({} if math.isinf(rng) else {"range": rng})


def _blender_att(rng: float, intensity: float):
    """glTF-Blender-IO addons/io_scene_gltf2/blender/imp/light.py does not import ``range`` (a ``TODO range``
    there): Blender's lights are inverse square."""
    return [0.0, 0.0, 1.0]


def eevee_influence_radius(intensity: float, color=(1.0, 1.0, 1.0), threshold: float = EEVEE_LIGHT_THRESHOLD):
    """EEVEE's influence radius of a point or spot light imported from glTF: ``R = sqrt(max(rgb) W / 100 /
    threshold)`` with ``W = intensity 4 pi / 683`` (the importer's SPEC conversion) and ``rgb`` the light's
    colour: the distance where the brightest channel's inverse-square "power" ``max(rgb) W / 100 / d^2`` falls to
    ``threshold`` (blender/blender source/blender/draw/engines/eevee_next/eevee_light.cc ``Light::
    shape_parameters_set``, ``max_power = reduce_max(color) * |power / 100|``, and ``attenuation_radius_get``,
    ``sqrtf(light_power / light_threshold)``; diffuse and specular factors 1).  0.25 cd gives 0.068 m."""
    watts = intensity * 4.0 * math.pi / BLENDER_LM_PER_W
    return math.sqrt(max(color) * watts / 100.0 / threshold)


def _eevee_att(rng: float, intensity: float, color=(1.0, 1.0, 1.0)):
    """EEVEE: no ``range`` imported (as :func:`_blender_att`), and every light windowed by its influence radius
    (:func:`eevee_influence_radius`, the ``eevee`` model of :mod:`adsref.lights.attenuation`); a black light
    (radius 0) is culled, inverse square here."""
    radius = eevee_influence_radius(intensity, color)
    return [0.0, 0.0, 1.0] if radius <= 0 else {"model": "eevee", "radius": radius}


# reading -> (attenuation table from the light's range and intensity, spot falloff name); the formulas in
# adsref.lights.  ``cycles`` is ``blender`` (the name kept as an alias); ``eevee`` needs the colour too
# (:func:`_attenuation`); both read a cone as Blender's smoothstep (Cycles kernel/light/spot.h, EEVEE
# eevee_light_lib.glsl ``light_spot_attenuation``: the same ``smoothstep((cos - cos(s/2)) / ((1 - cos(s/2)) b))``)
ENGINE_LIGHTS = {"gltf": (_gltf_att, "gltf"), "threejs": (_threejs_att, "threejs"),
                 "filament": (_filament_att, "filament"), "babylon": (_babylon_att, "babylon"),
                 "blender": (_blender_att, "blender"), "cycles": (_blender_att, "blender"),
                 "eevee": (_eevee_att, "blender")}


def _attenuation(reading: str, rng: float, intensity: float, color: list[float]):
    """The attenuation table of a light read as ``reading``: :data:`ENGINE_LIGHTS`' function of its range and
    intensity; EEVEE's of its colour as well (its influence radius follows the brightest channel)."""
    if reading == "eevee":
        return _eevee_att(rng, intensity, color)
    return ENGINE_LIGHTS[reading][0](rng, intensity)


def _lights(doc, world: dict[int, np.ndarray], reading: str, src: str) -> list[tuple[str, dict]]:
    defs = _light_defs(doc, src)
    out = []
    for n, M in world.items():
        ext = (doc.nodes[n].extensions or {}).get(_LIGHTS_EXT)
        if ext is None:
            continue
        index = ext.get("light") if isinstance(ext, dict) else None
        if not isinstance(index, int) or not 0 <= index < len(defs):
            raise SceneError(src, f"nodes[{n}].extensions.{_LIGHTS_EXT}.light",
                             f"expected a light index in 0..{len(defs) - 1}, got {index!r}")
        key = f"extensions.{_LIGHTS_EXT}.lights[{index}]"
        table = _light_table(defs[index], M, reading, src, key)
        extras = defs[index].get("extras", {})
        if reading in EXTRAS_READINGS:                 # an engine ignores extras (read_gltf's warning)
            table.update(extras.get("adsref", {}) if isinstance(extras, dict) else {})
        out.append((key, table))
    return out


# --- camera ---------------------------------------------------------------------------------------------------

def _camera(doc, world: dict[int, np.ndarray], objects: list[dict], src: str) -> tuple[dict, dict]:
    """``[render]`` (the size from the aspect ratio) and ``[camera]`` tables from the scene's first camera."""
    for n, M in world.items():
        c = doc.nodes[n].camera
        if c is None:
            continue
        if not 0 <= c < len(doc.cameras):
            raise SceneError(src, f"nodes[{n}].camera", f"camera index {c} out of range")
        cam = doc.cameras[c]
        pos, fwd, up = M[:3, 3], -M[:3, 2], M[:3, 1]
        table = {"position": pos.tolist(), "target": (pos + fwd / np.linalg.norm(fwd)).tolist(),
                 "up": (up / np.linalg.norm(up)).tolist()}
        key = f"cameras[{c}]"
        if cam.type == "orthographic" and cam.orthographic is not None:
            o = cam.orthographic
            ymag = _number(o.ymag, src, f"{key}.orthographic.ymag", 1.0, exclusive=True)
            xmag = _number(o.xmag, src, f"{key}.orthographic.xmag", ymag, exclusive=True)
            table |= {"type": "orthographic", "height": 2.0 * ymag, "near": _number(o.znear, src, f"{key}.znear", 0.0),
                      "far": _number(o.zfar, src, f"{key}.zfar", 1e30, exclusive=True)}
            return _size(xmag / ymag), table
        p = cam.perspective
        if p is None:
            raise SceneError(src, key, "expected a perspective or orthographic camera")
        yfov = _number(p.yfov, src, f"{key}.perspective.yfov", math.radians(45.0), exclusive=True)
        table |= {"fov": math.degrees(yfov), "near": _number(p.znear, src, f"{key}.perspective.znear", 0.0,
                                                             exclusive=True)}
        if p.zfar is not None:
            table["far"] = _number(p.zfar, src, f"{key}.perspective.zfar", 0.0, exclusive=True)
        aspect = p.aspectRatio
        return (_size(_number(aspect, src, f"{key}.perspective.aspectRatio", 1.0, exclusive=True))
                if aspect is not None else {}), table
    return {}, _fit_camera(objects)


def _size(aspect: float) -> dict:
    """adsref's default 240 rows, and the columns the camera's aspect ratio asks for."""
    return {"height": 240, "width": max(1, int(round(240 * aspect)))}


def _fit_camera(objects: list[dict]) -> dict:
    """No camera in the file: look along -Z at the bounding sphere of the meshes, which fills the 45 degree view."""
    if not objects:
        return {}
    v = np.concatenate([o["mesh"].vertices for o in objects])
    lo, hi = v.min(axis=0), v.max(axis=0)
    centre, radius = (lo + hi) / 2, max(float(np.linalg.norm(hi - lo)) / 2, 1e-6)
    dist = radius / math.sin(math.radians(22.5))
    return {"position": (centre + [0.0, 0.0, dist]).tolist(), "target": centre.tolist(), "up": [0.0, 1.0, 0.0],
            "fov": 45.0}
