"""World-space scene geometry: all objects merged into one triangle list.

Shared by the rasterizer and (later) the Mitsuba bridge, so both see the same
triangles, vertex normals, per-vertex colours, UVs and textures.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field
from functools import cached_property
from time import perf_counter

import numpy as np
import trimesh

from adsref.errors import SceneError
from adsref.materials.textures import fit_texture, read_texture, texels_needed
from adsref.geometry import mesh_cache
from adsref.geometry.meshes import (BUILTIN_PARAMS, KEPT_ON_DISK, check_mesh_generation, normal_matrix, object_matrix,
                                    object_mesh)
from adsref.geometry.normals import face_normals, safe_normalize, vertex_normals
from adsref.scene.model import MeshData, Scene


@dataclass
class Geometry:
    """Merged world-space mesh.

    ``ka``/``kd``/``ks`` (V, 3) and ``shininess`` (V,) are per vertex;
    ``varying[name]`` says whether any object's value varies across its
    vertices (otherwise ``object_*`` tables, indexed by ``face_object``, are
    exact and cheaper).  ``textures[o]`` is object o's linear kd texture or None.
    """

    vertices: np.ndarray
    normals: np.ndarray
    faces: np.ndarray
    face_normals: np.ndarray
    face_object: np.ndarray
    ka: np.ndarray
    kd: np.ndarray
    ks: np.ndarray
    shininess: np.ndarray
    object_ka: np.ndarray
    object_kd: np.ndarray
    object_ks: np.ndarray
    object_shininess: np.ndarray
    varying: dict
    uv: np.ndarray | None
    textures: list
    vertex_ranges: list = None   # per object (first, end) into vertices; faces of object o index only these
    # results derived from the geometry and a few other values (precision's grazing faces per light position),
    # kept while the geometry is cached: :meth:`derived`
    _derived: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    def derived(self, key: tuple, compute, keep: int = 8):
        """``compute()``, remembered under ``key`` (the values it depends on besides this geometry), the ``keep``
        most recent: a geometry is never changed once built, so re-renders that keep it (and those values) skip
        the work."""
        memo = self._derived
        if key in memo:
            memo[key] = memo.pop(key)       # most recent last
        else:
            memo[key] = compute()
            while len(memo) > keep:
                memo.pop(next(iter(memo)))
        return memo[key]

    @cached_property
    def bounds(self) -> tuple[np.ndarray, float] | None:
        """Bounding sphere ``(centre, radius)`` of the axis-aligned box, or None when empty (computed once)."""
        if len(self.vertices) == 0:
            return None
        # per coordinate: numpy's min over axis 0 of a (V, 3) array is an order of magnitude slower
        lo = np.array([self.vertices[:, k].min() for k in range(3)])
        hi = np.array([self.vertices[:, k].max() for k in range(3)])
        return (lo + hi) / 2.0, float(np.linalg.norm(hi - lo) / 2.0)

    @cached_property
    def plane_offsets(self) -> np.ndarray:
        """Each face's plane ``n . x = d``: the offsets ``d`` (F,) (computed once)."""
        return np.einsum("ij,ij->i", self.face_normals, np.take(self.vertices, self.faces[:, 0], axis=0))

    @cached_property
    def any_specular(self) -> bool:
        """Whether any vertex has a specular colour (computed once)."""
        return bool(np.any(self.ks > 0))


_CACHE: list[tuple[tuple, tuple, Geometry]] = []   # (objects, (base_dir, texture key), geometry)
_CACHE_SIZE = 2


def cached_geometry(scene: Scene) -> Geometry:
    """:func:`build_geometry`, reusing the result for the same ``scene.objects`` tuple (by identity).

    Scenes are immutable, so a scene derived with ``dataclasses.replace`` that
    keeps its objects (a camera or light sweep) shares their geometry.
    """
    if not isinstance(scene.objects, tuple):  # a list could change in place: no caching
        return build_geometry(scene)
    key = (scene.base_dir, _texture_key(scene))
    for objects, base, geo in _CACHE:
        if objects is scene.objects and base == key:
            return geo
    geo = build_geometry(scene)
    _CACHE.insert(0, (scene.objects, key, geo))
    del _CACHE[_CACHE_SIZE:]
    return geo


def _texture_key(scene: Scene):
    """What the texture levels depend on (the image's samples), where an object has a texture; else None."""
    textured = any(o.material.texture is not None or getattr(o.mesh, "texture", None) is not None
                   or (isinstance(o.mesh, str) and o.mesh not in BUILTIN_PARAMS) for o in scene.objects)
    rs = scene.render
    return max(rs.width, rs.height) * rs.ssaa if textured else None


def _consistent_winding(vertices: np.ndarray, faces: np.ndarray, source: str, key: str) -> np.ndarray:
    """Faces whose winding disagrees with their neighbours are reversed (trimesh.repair.fix_normals), with a warning.

    Inconsistent winding makes vertex normals cancel or point inwards across the seam, and back-face culling
    drop half the surface; a closed mesh is also turned outwards.
    """
    tm = trimesh.Trimesh(vertices, faces, process=False)
    if tm.is_winding_consistent and (not tm.is_watertight or tm.volume >= 0):
        return faces
    trimesh.repair.fix_normals(tm, multibody=True)
    fixed = np.asarray(tm.faces, dtype=np.int64)
    flipped = int(np.count_nonzero(np.any(np.sort(fixed, axis=1) == np.sort(faces, axis=1), axis=1)
                                   & np.any(fixed != faces, axis=1)))
    warnings.warn(f"{source}: {key}.mesh: inconsistent winding: {flipped} of {len(faces)} faces reversed to agree "
                  "with their neighbours", RuntimeWarning, stacklevel=3)
    return fixed


def world_vertices(vertices: np.ndarray, M: np.ndarray, source: str, key: str) -> np.ndarray:
    """``v' = M v``, refused in one line where it overflows or leaves the range the renderer holds
    (:data:`adsref.scene.load.MAX_COORD`: float32 shading squares distances)."""
    with np.errstate(over="ignore", invalid="ignore"):
        v = vertices @ M[:3, :3].T + M[:3, 3]
    return _within_reach(v, source, key)


def _within_reach(v: np.ndarray, source: str, key: str) -> np.ndarray:
    """``v``, refused where a world coordinate is beyond :data:`adsref.scene.load.MAX_COORD` (or not finite)."""
    from adsref.scene.load import MAX_COORD

    with np.errstate(over="ignore", invalid="ignore"):
        reach = float(np.abs(v).max(initial=0.0))
    if not reach <= MAX_COORD:
        raise SceneError(source, key, f"world coordinates (mesh x scale, rotate, translate) must lie within "
                                      f"{MAX_COORD:g} of the origin, got {reach:.3g}")
    return v


def _object_colours(mesh, mat, nv: int) -> tuple[dict, dict]:
    """``ka``, ``kd``, ``ks`` per vertex (V, 3) float64 of one object, and whether each varies: the mesh's own per
    vertex, else its one vertex-colour set where ``vertex_colors`` sends it, else the material's constant."""
    colours = {}
    varying = {}
    for name, const, attr in (("ka", mat.ambient, mesh.ka), ("kd", mat.diffuse, mesh.kd), ("ks", mat.specular, mesh.ks)):
        target = {"ka": "ambient", "kd": "diffuse", "ks": "specular"}[name]
        per_vertex = attr
        if per_vertex is None and mesh.colors is not None and target in mat.vertex_colors:
            per_vertex = mesh.colors  # a file's single vertex-colour set goes where vertex_colors says
        if per_vertex is not None:
            colours[name] = np.asarray(per_vertex, dtype=np.float64)[:, :3]
            varying[name] = True
        else:
            colours[name] = np.broadcast_to(np.asarray(const, dtype=np.float64), (nv, 3))
            varying[name] = False
    return colours, varying


def _object_texture(scene: Scene, mesh, mat, key: str):
    """One object's kd texture (fitted to the texels the image can show), or None."""
    texture = None
    if mat.texture is not None:
        if mesh.uv is None:
            raise SceneError(scene.source, f"{key}.material.texture", "the mesh has no UV coordinates")
        if mat.texture == "mesh":
            if mesh.texture is None:
                raise SceneError(scene.source, f"{key}.material.texture",
                                 "\"mesh\" asks for the mesh file's texture, but it has none")
            texture = fit_texture(mesh.texture, texels_needed(scene.render, mesh.uv))
        else:
            texture = read_texture(mat.texture, mat.color_space, scene.source, f"{key}.material.texture",
                                   texels_needed(scene.render, mesh.uv))
    elif mesh.texture is not None and mesh.uv is not None and "diffuse" in mat.vertex_colors:
        texture = fit_texture(mesh.texture, texels_needed(scene.render, mesh.uv))
    return texture


def _object_shape(obj, source: str, key: str):
    """``(mesh, v, faces, n, fn)``: one object's mesh, world-space vertices, faces (front faces counter-clockwise),
    vertex normals and face normals (None with the mesh's own normals).  A built-in trimesh makes (with computed
    normals) is kept on disk between processes (:func:`adsref.geometry.mesh_cache.object_path`); ``mesh`` is then
    the read-back shape, which carries the UVs (built-ins have no colours or texture)."""
    kept = None
    if isinstance(obj.mesh, str) and obj.mesh in KEPT_ON_DISK and obj.normals != "mesh":
        check_mesh_generation(obj.mesh, obj.params, source, key)
        kept = mesh_cache.object_path(obj.mesh, obj.params, object_matrix(obj), obj.normals)
        shape = mesh_cache.load_object(kept)
        if shape is not None:
            mesh = MeshData(vertices=shape["vertices"], faces=shape["faces"], uv=shape.get("uv"))
            v = _within_reach(shape["vertices"], source, key)   # the renderer's range, as when it was made
            return mesh, v, shape["faces"], shape["normals"], shape["face_normals"]
    t = perf_counter()
    mesh = object_mesh(obj, source, key)
    M = object_matrix(obj)
    v = world_vertices(mesh.vertices, M, source, key)
    faces = np.asarray(mesh.faces, dtype=np.int64)
    if len(faces) and (faces.min() < 0 or faces.max() >= len(v)):
        raise SceneError(source, f"{key}.mesh", "face indices out of range")
    if not (isinstance(obj.mesh, str) and obj.mesh in BUILTIN_PARAMS) and len(faces):
        faces = _consistent_winding(mesh.vertices, faces, source, key)
    if np.linalg.det(M[:3, :3]) < 0:
        faces = faces[:, ::-1]  # a mirroring transform reverses winding; keep the front faces in front
    if obj.normals == "mesh":
        if mesh.normals is None:
            raise SceneError(source, f"{key}.normals", "\"mesh\" asks for stored normals, but this mesh has none")
        n, fn = safe_normalize(mesh.normals @ normal_matrix(M).T), None
    else:
        fn = face_normals(v, faces)
        n = vertex_normals(v, faces, obj.normals, fn=fn)
    if kept is not None:
        faces = np.ascontiguousarray(faces)
        mesh_cache.store_object(kept, {"vertices": v, "faces": faces, "normals": n, "face_normals": fn,
                                       "uv": mesh.uv}, perf_counter() - t)
    return mesh, v, faces, n, fn


def build_geometry(scene: Scene) -> Geometry:
    """Transform every object to world space and merge (normals by the object's ``normals`` mode)."""
    parts = []
    offset = 0
    for o, obj in enumerate(scene.objects):
        key = f"objects[{o}]"
        mesh, v, faces, n, fn = _object_shape(obj, scene.source, key)
        mat = obj.material
        nv = len(v)
        colours, varying = _object_colours(mesh, mat, nv)
        texture = _object_texture(scene, mesh, mat, key)
        parts.append(dict(v=v, n=n, f=faces + offset, nf=len(faces), colours=colours, varying=varying, fn=fn,
                          shin=np.full(nv, mat.shininess), uv=mesh.uv, texture=texture, mat=mat, nv=nv))
        offset += nv

    if not parts:
        empty3 = np.zeros((0, 3))
        return Geometry(empty3, empty3, np.zeros((0, 3), np.int64), empty3, np.zeros(0, np.int64), empty3, empty3,
                        empty3, np.zeros(0), np.zeros((0, 3)), np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0),
                        {"ka": False, "kd": False, "ks": False}, None, [], [])
    verts = _joined([p["v"] for p in parts])
    faces = _joined([p["f"] for p in parts])
    any_uv = any(p["uv"] is not None for p in parts)
    uv = np.concatenate([p["uv"] if p["uv"] is not None else np.zeros((p["nv"], 2)) for p in parts]) if any_uv else None
    return Geometry(
        vertices=verts,
        normals=_joined([p["n"] for p in parts]),
        faces=faces,
        # one object: its own face normals are the merged mesh's (same vertices, same zero-area threshold)
        face_normals=parts[0]["fn"] if len(parts) == 1 and parts[0]["fn"] is not None else face_normals(verts, faces),
        face_object=_joined([np.full(p["nf"], o, dtype=np.int64) for o, p in enumerate(parts)]),
        ka=np.concatenate([p["colours"]["ka"] for p in parts]),
        kd=np.concatenate([p["colours"]["kd"] for p in parts]),
        ks=np.concatenate([p["colours"]["ks"] for p in parts]),
        shininess=_joined([p["shin"] for p in parts]),
        object_ka=np.array([p["mat"].ambient for p in parts], dtype=np.float64),
        object_kd=np.array([p["mat"].diffuse for p in parts], dtype=np.float64),
        object_ks=np.array([p["mat"].specular for p in parts], dtype=np.float64),
        object_shininess=np.array([p["mat"].shininess for p in parts], dtype=np.float64),
        varying={k: any(p["varying"][k] for p in parts) for k in ("ka", "kd", "ks")},
        uv=uv,
        textures=[p["texture"] for p in parts],
        vertex_ranges=[(int(o), int(o + p["nv"])) for o, p in zip(np.cumsum([0] + [p["nv"] for p in parts]), parts)],
    )


def _joined(arrays: list[np.ndarray]) -> np.ndarray:
    """``np.concatenate(arrays)``; one array that owns its C-ordered, writable data (made for this geometry) is
    taken as it is, not copied (a one-object scene: about 1 MB less fresh memory on a first render)."""
    if len(arrays) == 1:
        a = arrays[0]
        if a.flags.owndata and a.flags.c_contiguous and a.flags.writeable:
            return a
    return np.concatenate(arrays)
