"""Meshes: built-ins, mesh files (OBJ, PLY, STL, GLB) through trimesh, per-vertex colours, UVs and textures."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh
from PIL import Image

import adsref
from adsref.materials.colors import srgb_to_linear
from adsref.geometry.world import build_geometry

# a unit quad on y = 0, counter-clockwise from +y: (x0,z0) (x0,z1) (x1,z0) (x1,z1)
QUAD_V = np.array([[-1.0, 0, -1.0], [-1.0, 0, 1.0], [1.0, 0, -1.0], [1.0, 0, 1.0]])
QUAD_F = np.array([[0, 1, 2], [2, 1, 3]])
TOP_DOWN = adsref.Camera(type="orthographic", position=(0, 5, 0), target=(0, 0, 0), up=(0, 0, -1), height=2.0)


def _scene(obj, shading="none", lights=(), W=4, H=4):
    return adsref.Scene(render=adsref.RenderSettings(width=W, height=H, shading=shading), camera=TOP_DOWN,
                        objects=(obj,), lights=lights)


def _pixel_world(W, H):
    """Top-down orthographic, height 2: pixel (i, j) centre sees x = 2 (j+0.5)/W - 1 (aspect 1), z = -(1 - 2 (i+0.5)/H)."""
    j, i = np.meshgrid(np.arange(W), np.arange(H))
    return 2 * (j + 0.5) / W - 1, -(1 - 2 * (i + 0.5) / H)


def _quad_bary(x, z):
    """Barycentrics of (x, z) in the quad's triangle (0,1,2) when x + z < 0, else in (2,1,3); (H, W, 4) vertex weights."""
    w = np.zeros(x.shape + (4,))
    lower = x + z < 0
    # triangle (0,1,2): p = V0 + a (V1 - V0) + b (V2 - V0) with V1 - V0 = (0, 2) in (x, z), V2 - V0 = (2, 0)
    a, b = (z + 1) / 2, (x + 1) / 2
    w[lower, 0], w[lower, 1], w[lower, 2] = (1 - a - b)[lower], a[lower], b[lower]
    # triangle (2,1,3): p = V3 + c (V1 - V3) + d (V2 - V3), V1 - V3 = (-2, 0), V2 - V3 = (0, -2)
    c, d = (1 - x) / 2, (1 - z) / 2
    up = ~lower
    w[up, 3], w[up, 1], w[up, 2] = (1 - c - d)[up], c[up], d[up]
    return w


def test_gouraud_quad_equals_hand_interpolated_vertex_colours():
    """Per-vertex kd, a light straight down (n.l = 1, colour 1): each vertex colour is its kd, and every pixel is
    the barycentric mix of its triangle's vertex colours (orthographic: screen = perspective interpolation)."""
    kd = np.array([[1.0, 0, 0], [0, 1.0, 0], [0, 0, 1.0], [1.0, 1.0, 1.0]])
    mesh = adsref.MeshData(vertices=QUAD_V, faces=QUAD_F, kd=kd)
    light = adsref.DirectionalLight(direction=(0, -1, 0))
    res = adsref.render(_scene(adsref.SceneObject(mesh=mesh), "gouraud", (light,), 8, 8))
    x, z = _pixel_world(8, 8)
    expected = _quad_bary(x, z) @ kd
    np.testing.assert_allclose(res.rgb, expected, rtol=1e-6, atol=1e-7)
    # pixel (0, 0): x = z = -0.875 in triangle (0,1,2): a = 0.0625, b = 0.0625 -> (0.875, 0.0625, 0.0625)
    np.testing.assert_allclose(res.rgb[0, 0], [0.875, 0.0625, 0.0625], rtol=1e-6)


def test_per_vertex_ka_kd_ks():
    """The lecture keeps A, D and S colours per vertex: each goes to its own layer."""
    ka = np.tile([0.2, 0.0, 0.0], (4, 1))
    kd = np.tile([0.0, 0.5, 0.0], (4, 1))
    ks = np.tile([0.0, 0.0, 0.7], (4, 1))
    mesh = adsref.MeshData(vertices=QUAD_V, faces=QUAD_F, ka=ka, kd=kd, ks=ks)
    scene = adsref.Scene(render=adsref.RenderSettings(width=4, height=4, shading="phong"), camera=TOP_DOWN,
                         ambient=(1, 1, 1), objects=(adsref.SceneObject(mesh=mesh, material=adsref.Material(shininess=0)),),
                         lights=(adsref.DirectionalLight(direction=(0, -1, 0)),))
    res = adsref.render(scene)
    # n.l = 1; shininess 0: spec = max(r.v, 0)^0 = 1 where lit
    np.testing.assert_allclose(res.layers["ambient"], np.broadcast_to([0.2, 0, 0], (4, 4, 3)), rtol=1e-6)
    np.testing.assert_allclose(res.layers["diffuse"], np.broadcast_to([0, 0.5, 0], (4, 4, 3)), rtol=1e-6)
    np.testing.assert_allclose(res.layers["specular"], np.broadcast_to([0, 0, 0.7], (4, 4, 3)), rtol=1e-6)


def test_ply_vertex_colours_are_srgb_decoded_into_kd(tmp_path):
    cols = np.array([[255, 0, 0, 255], [0, 128, 0, 255], [0, 0, 64, 255], [255, 255, 255, 255]], dtype=np.uint8)
    m = trimesh.Trimesh(QUAD_V, QUAD_F, vertex_colors=cols, process=False)
    path = tmp_path / "quad.ply"
    m.export(path)
    scene = adsref.scene_from_dict({"objects": [{"mesh": "quad.ply"}]}, base_dir=tmp_path)
    geo = build_geometry(scene)
    np.testing.assert_allclose(geo.kd, srgb_to_linear(cols[:, :3] / 255.0), rtol=1e-9)
    lin = adsref.scene_from_dict({"objects": [{"mesh": "quad.ply", "material": {"color_space": "linear",
                                                                                  "vertex_colors": ["ambient"]}}]},
                                 base_dir=tmp_path)
    g2 = build_geometry(lin)
    np.testing.assert_allclose(g2.ka, cols[:, :3] / 255.0)
    np.testing.assert_allclose(g2.kd, 1.0)  # the material's default white, not the vertex colours


def test_obj_with_uv_texture_bilinear(tmp_path):
    """A 2 x 2 texture on the quad: pixel (i, j) of a 4 x 4 top-down view samples uv = ((j+0.5)/4, 1 - (i+0.5)/4).

    Bilinear with repeat: texel x = u * 2 - 0.5; u = 0.125 gives x = -0.25: texels 1 (weight 0.25, wrapped) and
    0 (weight 0.75).  The hand values below follow that rule in both axes.
    """
    texels = np.array([[[255, 0, 0], [0, 255, 0]], [[0, 0, 255], [255, 255, 255]]], dtype=np.uint8)  # row 0 = top
    uv = np.array([[0.0, 1.0], [0.0, 0.0], [1.0, 1.0], [1.0, 0.0]])  # x -> u, -z -> v (v up)
    m = trimesh.Trimesh(QUAD_V, QUAD_F, process=False,
                        visual=trimesh.visual.TextureVisuals(uv=uv, image=Image.fromarray(texels)))
    path = tmp_path / "quad.obj"
    m.export(path)
    scene = adsref.scene_from_dict({
        "render": {"width": 4, "height": 4, "shading": "none"},
        "camera": {"type": "orthographic", "position": [0, 5, 0], "target": [0, 0, 0], "up": [0, 0, -1], "height": 2},
        "objects": [{"mesh": "quad.obj", "material": {"texture": "mesh", "color_space": "linear"}}]}, base_dir=tmp_path)
    res = adsref.render(scene)
    T = texels / 255.0
    wts = {0: ((1, 0.25), (0, 0.75)), 1: ((0, 0.75), (1, 0.25)), 2: ((0, 0.25), (1, 0.75)), 3: ((1, 0.75), (0, 0.25))}
    for i in range(4):
        for j in range(4):
            # column weights from u = (j+0.5)/4; row weights from y = (1 - v) * 2 - 0.5 with 1 - v = (i+0.5)/4
            exp = sum(wr * wc * T[r, c] for r, wr in wts[i] for c, wc in wts[j])
            np.testing.assert_allclose(res.rgb[i, j], exp, atol=1e-6, err_msg=f"pixel {i},{j}")


@pytest.mark.parametrize("suffix", [".stl", ".glb", ".obj", ".ply", ".off"])
def test_mesh_file_round_trip_renders_like_builtin(tmp_path, suffix):
    sphere = trimesh.creation.icosphere(subdivisions=2)
    sphere.export(tmp_path / f"s{suffix}")
    d = {"render": {"width": 48, "height": 48, "shading": "flat"},
         "camera": {"position": [0, 0, 3], "target": [0, 0, 0]},
         "lights": [{"type": "directional", "direction": [0, 0, -1]}]}
    from_file = adsref.render(adsref.scene_from_dict({**d, "objects": [{"mesh": f"s{suffix}"}]}, base_dir=tmp_path))
    builtin = adsref.render(adsref.scene_from_dict({**d, "objects": [{"mesh": "sphere", "subdivisions": 2}]}))
    np.testing.assert_array_equal(from_file.mask, builtin.mask)
    np.testing.assert_allclose(from_file.rgb, builtin.rgb, atol=2e-6)


def test_corrupt_mesh_file_is_a_scene_error(tmp_path):
    (tmp_path / "bad.ply").write_bytes(b"ply\nformat nonsense\n")
    scene = adsref.scene_from_dict({"objects": [{"mesh": "bad.ply"}]}, base_dir=tmp_path)
    with pytest.raises(adsref.SceneError, match=r"objects\[0\]\.mesh: cannot read mesh file"):
        adsref.render(scene)


@pytest.mark.parametrize("name,params,faces", [("plane", {"subdivisions": 3}, 18), ("sphere", {"subdivisions": 2}, 320),
                                               ("box", {}, 12), ("cylinder", {"sections": 16}, 64),
                                               ("torus", {"major_sections": 8, "minor_sections": 6}, 96),
                                               ("uv_sphere", {"rings": 8, "segments": 12}, None)])
def test_builtins_are_closed_or_flat_and_outward(name, params, faces):
    """Face counts by construction (plane 2 n^2, icosphere 20 * 4^s, box 12, cylinder 4 s, torus 2 M m); closed
    built-ins enclose a positive volume (outward, counter-clockwise faces)."""
    geo = build_geometry(adsref.Scene(objects=(adsref.SceneObject(mesh=name, params=params),)))
    if faces is not None:
        assert len(geo.faces) == faces
    if name != "plane":
        m = trimesh.Trimesh(geo.vertices, geo.faces, process=False)
        assert m.volume > 0


def test_stored_normals_from_obj_are_used(tmp_path):
    """normals = "mesh" takes the file's vn (here deliberately tilted, unlike the face normal +z)."""
    (tmp_path / "tri.obj").write_text("v -1 0 0\nv 1 0 0\nv 0 1 0\nvn 0.6 0 0.8\nvn 0.6 0 0.8\nvn 0.6 0 0.8\n"
                                      "f 1//1 2//2 3//3\n")
    scene = adsref.scene_from_dict({"objects": [{"mesh": "tri.obj", "normals": "mesh"}]}, base_dir=tmp_path)
    geo = build_geometry(scene)
    np.testing.assert_allclose(geo.normals, np.tile([0.6, 0, 0.8], (3, 1)), atol=1e-12)
    mean = build_geometry(adsref.scene_from_dict({"objects": [{"mesh": "tri.obj"}]}, base_dir=tmp_path))
    np.testing.assert_allclose(mean.normals, np.tile([0, 0, 1.0], (3, 1)), atol=1e-12)


BUILTINS = [("plane", {"subdivisions": 3}), ("sphere", {"subdivisions": 2}), ("uv_sphere", {"rings": 8, "segments": 12}),
            ("box", {}), ("cylinder", {"sections": 12}), ("torus", {"major_sections": 12, "minor_sections": 8})]


@pytest.mark.parametrize("name,params", BUILTINS)
def test_builtin_triangle_count_is_known_before_generation(name, params):
    from adsref.geometry.meshes import builtin_mesh, builtin_triangles

    # the formula of the budget against the generated mesh (uv_sphere: an upper bound, pole triangles dropped)
    assert len(builtin_mesh(name, params).faces) == builtin_triangles(name, params)


@pytest.mark.parametrize("name,params", BUILTINS)
def test_mesh_normals_work_on_every_builtin(name, params):
    """normals = "mesh" on each built-in: unit normals that point away from the solid (for the closed ones, the
    normal at a vertex has a positive dot product with every adjacent face's normal)."""
    geo = build_geometry(adsref.Scene(objects=(adsref.SceneObject(mesh=name, params=params, normals="mesh"),)))
    np.testing.assert_allclose(np.linalg.norm(geo.normals, axis=1), 1.0, atol=1e-12)
    dots = np.einsum("fk,fk->f", geo.normals[geo.faces[:, 0]], geo.face_normals)
    assert dots.min() > 0.5


@pytest.mark.parametrize("mode", ["mean", "area", "angle", "mesh"])
def test_box_has_face_normals_under_every_rule(mode):
    # a cube's faces are the six axis planes: every vertex normal must be the unit axis of its face (by hand)
    geo = build_geometry(adsref.Scene(objects=(adsref.SceneObject(mesh="box", normals=mode),)))
    per_corner = geo.normals[geo.faces]                      # (F, 3 corners, 3)
    np.testing.assert_allclose(per_corner, np.repeat(geo.face_normals[:, None, :], 3, axis=1), atol=1e-12)
    np.testing.assert_allclose(np.abs(geo.face_normals).max(axis=1), 1.0, atol=1e-12)


@pytest.mark.parametrize("shading", ["gouraud", "phong"])
def test_box_front_face_is_uniform_like_a_box(shading):
    """The box's +z face seen head-on and lit along -z: n.l = 1 everywhere on it, so every covered pixel is
    kd * 1 = 1 (with shared corner vertices the mean normals bent to (1,1,1)/sqrt(3): 0.577 at the corners)."""
    cam = adsref.Camera(type="orthographic", position=(0, 0, 5), target=(0, 0, 0), height=2.0)
    scene = adsref.Scene(render=adsref.RenderSettings(width=24, height=24, shading=shading), camera=cam,
                         objects=(adsref.SceneObject(mesh="box"),),
                         lights=(adsref.DirectionalLight(direction=(0, 0, -1)),))
    res = adsref.render(scene, backend="numpy")
    assert res.mask.sum() == 12 * 12      # the unit face covers half the 2-unit view: 12 x 12 pixels
    np.testing.assert_allclose(res.rgb[res.mask], 1.0, atol=1e-6)


@pytest.mark.parametrize("mode", ["mean", "mesh"])
def test_cylinder_caps_are_flat_and_the_side_radial(mode):
    """Split caps: cap normals exactly (0, 0, +-1) and side normals horizontal under any rule (no bend round the
    rim); the stored ("mesh") side normals are exactly radial, (x, y, 0) / r (trimesh's cylinder lies along z)."""
    geo = build_geometry(adsref.Scene(objects=(adsref.SceneObject(mesh="cylinder", params={"sections": 16},
                                                                  normals=mode),)))
    v, n = geo.vertices, geo.normals
    cap = np.abs(n[:, 2]) > 0.5
    np.testing.assert_allclose(np.abs(n[cap, 2]), 1.0, atol=1e-12)
    np.testing.assert_allclose(n[~cap, 2], 0.0, atol=1e-12)
    if mode == "mesh":
        radial = v[~cap] * [1, 1, 0]
        np.testing.assert_allclose(n[~cap], radial / np.linalg.norm(radial, axis=1, keepdims=True), atol=1e-12)


def test_torus_mesh_normals_match_the_fine_mesh_normals():
    """The exact torus normals against an independent estimate: trimesh's area-weighted vertex normals of a
    fine torus (96 x 48) agree to within 2e-3 (the discrete normals' error at that resolution)."""
    geo = build_geometry(adsref.Scene(objects=(adsref.SceneObject(
        mesh="torus", params={"major_sections": 96, "minor_sections": 48}, normals="mesh"),)))
    tm = trimesh.Trimesh(geo.vertices, geo.faces, process=False)
    assert np.abs(geo.normals - tm.vertex_normals).max() < 2e-3
