"""Meshes: built-in primitives and mesh files (through trimesh), object transforms.

Built-ins (parameters in ``BUILTIN_PARAMS``):

- ``plane``: ``size`` x ``size`` square in the xz-plane centred at the origin,
  normal +y, ``subdivisions`` quads per side; UV (0, 0) at (-x, +z) and (1, 1) at (+x, -z),
  so a texture reads upright seen from above with -z up (from a camera on +z).
- ``sphere``: icosphere of ``radius`` with ``subdivisions`` (4 -> 5120 triangles);
  stored normals are the exact sphere normals.
- ``uv_sphere``: latitude/longitude sphere with ``rings`` x ``segments``.
- ``box``: cube of side ``size``, each face with its own four vertices (split at the creases), so
  vertex normals stay the face normals under every rule; ``cylinder``: ``radius``, ``height``,
  ``sections``, its caps split from the side the same way; ``torus``: ``major_radius``,
  ``minor_radius``, ``major_sections``, ``minor_sections``.

Every built-in carries exact stored normals (``normals = "mesh"``).  Parameters
have upper bounds (``BUILTIN_PARAMS``), and :func:`builtin_triangles` gives a
built-in's triangle count before it is made, for the memory budget.
"""

from __future__ import annotations

import functools
import math
from pathlib import Path
from time import perf_counter

import numpy as np
import trimesh

from adsref.materials.colors import decode8
from adsref.errors import SceneError
from adsref.geometry import mesh_cache
from adsref.scene.limits import (BUILTIN_DEFAULTS, BUILTIN_PARAMS, MESH_SUFFIXES,  # noqa: F401  (re-exported)
                                 builtin_triangles, check_mesh_generation)
from adsref.scene.model import MeshData, SceneObject

# name -> {param: (kind, minimum, maximum)}; float params must be > minimum, int params >= minimum; both <= maximum
# (the integer maxima keep one built-in under ~2^25 triangles: sphere 10 is 20 * 4^10 = 21M, plane 4096 is 2 * 4096^2)
def plane_mesh(size: float = 2.0, subdivisions: int = 1) -> MeshData:
    """A square grid in the xz-plane, counter-clockwise seen from +y (so its normal is +y)."""
    n = subdivisions
    t = np.linspace(-size / 2, size / 2, n + 1)
    x, z = np.meshgrid(t, t, indexing="ij")  # x[i, k], z[i, k]
    verts = np.stack([x.ravel(), np.zeros(x.size), z.ravel()], axis=1)
    idx = np.arange((n + 1) ** 2).reshape(n + 1, n + 1)
    a, b, c, d = idx[:-1, :-1], idx[:-1, 1:], idx[1:, :-1], idx[1:, 1:]  # (x0,z0) (x0,z1) (x1,z0) (x1,z1)
    faces = np.concatenate([np.stack([a, b, c], -1).reshape(-1, 3), np.stack([c, b, d], -1).reshape(-1, 3)])
    uv = np.stack([(x.ravel() + size / 2) / size, (size / 2 - z.ravel()) / size], axis=1)
    normals = np.tile([0.0, 1.0, 0.0], (len(verts), 1))
    return MeshData(vertices=verts, faces=faces, normals=normals, uv=uv)


KEPT_ON_DISK = ("sphere", "uv_sphere", "torus", "cylinder")   # trimesh's; numpy makes a plane or box faster


def builtin_mesh(name: str, params: dict) -> MeshData:
    """A built-in primitive (trimesh.creation) as :class:`MeshData`; cached, with read-only arrays."""
    return _builtin_cached(name, tuple(sorted(params.items())))


@functools.lru_cache(maxsize=64)
def _builtin_cached(name: str, items: tuple) -> MeshData:
    """In memory for the process, and on disk between processes (:mod:`adsref.geometry.mesh_cache`)."""
    kept = mesh_cache.path_for(name, dict(items)) if name in KEPT_ON_DISK else None
    mesh = mesh_cache.load(kept)
    if mesh is None:
        t = perf_counter()
        mesh = _make_builtin(name, dict(items))
        mesh_cache.store(kept, mesh, perf_counter() - t)
    for a in (mesh.vertices, mesh.faces, mesh.normals, mesh.uv):
        if a is not None:
            a.flags.writeable = False
    return mesh


def _make_builtin(name: str, p: dict) -> MeshData:
    if name == "plane":
        return plane_mesh(p.get("size", 2.0), p.get("subdivisions", 1))
    if name == "sphere":
        r = p.get("radius", 1.0)
        m = trimesh.creation.icosphere(subdivisions=p.get("subdivisions", 4), radius=r)
        v = np.asarray(m.vertices, dtype=np.float64)
        return MeshData(vertices=v, faces=np.asarray(m.faces), normals=v / np.linalg.norm(v, axis=1, keepdims=True))
    if name == "uv_sphere":
        r = p.get("radius", 1.0)
        m = trimesh.creation.uv_sphere(radius=r, count=[p.get("rings", 32), p.get("segments", 64)])
        m.merge_vertices()
        m.update_faces(m.nondegenerate_faces())
        v = np.asarray(m.vertices, dtype=np.float64)
        return MeshData(vertices=v, faces=np.asarray(m.faces), normals=v / np.linalg.norm(v, axis=1, keepdims=True))
    if name == "box":
        s = p.get("size", 1.0)
        return _box_mesh(trimesh.creation.box(extents=(s, s, s)))
    if name == "cylinder":
        m = trimesh.creation.cylinder(radius=p.get("radius", 0.5), height=p.get("height", 1.0),
                                      sections=p.get("sections", 32))
        return _cylinder_mesh(m)
    if name == "torus":
        R = p.get("major_radius", 1.0)
        m = trimesh.creation.torus(major_radius=R, minor_radius=p.get("minor_radius", 0.3),
                                   major_sections=p.get("major_sections", 48), minor_sections=p.get("minor_sections", 24))
        v = np.asarray(m.vertices, dtype=np.float64)
        return MeshData(vertices=v, faces=np.asarray(m.faces), normals=_torus_normals(v, R))
    raise KeyError(name)


def split_at_groups(vertices: np.ndarray, faces: np.ndarray, group: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Give each face group its own copies of its vertices (a crease: groups share no vertex), keeping face order.

    A vertex used by faces of ``g`` groups becomes ``g`` vertices: the key ``group * V + vertex`` is made unique.
    """
    keys = group[:, None].astype(np.int64) * len(vertices) + faces
    unique, inverse = np.unique(keys.ravel(), return_inverse=True)
    return vertices[unique % len(vertices)], inverse.reshape(faces.shape).astype(np.int64)


def _box_mesh(m: trimesh.Trimesh) -> MeshData:
    """The box with each of its six faces on its own vertices; stored normals: the face's normal."""
    fn = np.asarray(m.face_normals)
    axis = np.argmax(np.abs(fn), axis=1)
    group = 2 * axis + (fn[np.arange(len(fn)), axis] > 0)
    verts, faces = split_at_groups(np.asarray(m.vertices, dtype=np.float64), np.asarray(m.faces), group)
    normals = np.zeros_like(verts)
    normals[faces.ravel()] = np.repeat(np.round(fn), 3, axis=0)
    return MeshData(vertices=verts, faces=faces, normals=normals)


def _cylinder_mesh(m: trimesh.Trimesh) -> MeshData:
    """trimesh's cylinder (axis z) with the caps split from the side; stored normals: radial on the side
    ``(x, y, 0) / r``, ``(0, 0, +-1)`` on the caps."""
    fn = np.asarray(m.face_normals)
    group = np.where(fn[:, 2] > 0.5, 2, np.where(fn[:, 2] < -0.5, 1, 0))
    verts, faces = split_at_groups(np.asarray(m.vertices, dtype=np.float64), np.asarray(m.faces), group)
    vgroup = np.zeros(len(verts), dtype=np.int64)
    vgroup[faces.ravel()] = np.repeat(group, 3)
    radial = verts * [1.0, 1.0, 0.0]
    normals = np.where((vgroup == 0)[:, None], radial / np.linalg.norm(radial, axis=1, keepdims=True).clip(1e-300),
                       [0.0, 0.0, 1.0] * np.where(vgroup == 2, 1.0, -1.0)[:, None])
    return MeshData(vertices=verts, faces=faces, normals=normals)


def _torus_normals(v: np.ndarray, major_radius: float) -> np.ndarray:
    """Exact torus normals (trimesh's torus lies about the z axis): ``n = (p - R c) / |p - R c|`` with ``c`` the
    unit direction of ``(x, y, 0)``, the nearest point of the centre circle."""
    c = v * [1.0, 1.0, 0.0]
    c /= np.linalg.norm(c, axis=1, keepdims=True).clip(1e-300)
    d = v - major_radius * c
    return d / np.linalg.norm(d, axis=1, keepdims=True).clip(1e-300)


def load_mesh_file(path: str, source: str, keypath: str, color_space: str = "srgb") -> MeshData:
    """Load OBJ/PLY/STL/GLB/OFF through trimesh, keeping vertex order, stored normals, colours, UVs and texture."""
    try:
        # without force="mesh": that path drops the normals stored in OBJ/PLY files
        m = trimesh.load(path, process=False, maintain_order=True)
        if isinstance(m, trimesh.Scene):  # GLB/glTF: the scene's meshes, in world space, concatenated
            m = m.to_geometry() if hasattr(m, "to_geometry") else m.dump(concatenate=True)
    except Exception as exc:  # trimesh raises many types for corrupt files
        raise SceneError(source, keypath, f"cannot read mesh file {path}: {exc}") from None
    if not isinstance(m, trimesh.Trimesh) or len(m.faces) == 0:
        raise SceneError(source, keypath, f"mesh file {path} holds no triangles")
    verts = np.asarray(m.vertices, dtype=np.float64)
    faces = np.asarray(m.faces, dtype=np.int64)
    normals = None
    cached = m._cache.cache.get("vertex_normals") if hasattr(m, "_cache") else None
    if cached is not None and np.shape(cached) == verts.shape and np.all(np.isfinite(cached)):
        normals = np.asarray(cached, dtype=np.float64)
    colors = uv = texture = None
    visual = m.visual
    if visual is not None and visual.kind == "vertex":
        colors = decode8(np.asarray(visual.vertex_colors)[:, :3], color_space)
    elif visual is not None and visual.kind == "texture":
        if visual.uv is not None and len(visual.uv) == len(verts):
            uv = np.asarray(visual.uv, dtype=np.float64)
        mat = visual.material
        image = getattr(mat, "image", None) or getattr(mat, "baseColorTexture", None)
        if image is not None:
            texture = decode8(np.asarray(image.convert("RGB"), dtype=np.uint8), color_space)
    if not np.all(np.isfinite(verts)):
        raise SceneError(source, keypath, f"mesh file {path} has non-finite vertex coordinates")
    return MeshData(vertices=verts, faces=faces, normals=normals, uv=uv, colors=colors, texture=texture)


def object_matrix(obj: SceneObject) -> np.ndarray:
    """Model matrix ``M = T * Rz * Ry * Rx * S`` (rotations in degrees about the world axes)."""
    rx, ry, rz = (math.radians(a) for a in obj.rotate)
    cx, sx, cy, sy, cz, sz = math.cos(rx), math.sin(rx), math.cos(ry), math.sin(ry), math.cos(rz), math.sin(rz)
    Rx = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
    Ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    Rz = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
    M = np.eye(4)
    M[:3, :3] = Rz @ Ry @ Rx @ np.diag(obj.scale)
    M[:3, 3] = obj.translate
    return M


def normal_matrix(M: np.ndarray) -> np.ndarray:
    """Normals transform with the inverse transpose of the model matrix: ``N = (M^-1)^T`` (keeps non-uniform scale correct)."""
    return np.linalg.inv(M[:3, :3]).T


def object_mesh(obj: SceneObject, base_source: str, keypath: str) -> MeshData:
    """The object's mesh in its own (model) space."""
    if isinstance(obj.mesh, MeshData):
        return obj.mesh
    if obj.mesh in BUILTIN_PARAMS:
        check_mesh_generation(obj.mesh, obj.params, base_source, keypath)
        return builtin_mesh(obj.mesh, obj.params)
    return load_mesh_file(str(Path(obj.mesh)), base_source, f"{keypath}.mesh", obj.material.color_space)
