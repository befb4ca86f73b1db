"""The drjit Phong kernel against the numpy reference shader, and how ``backend`` chooses between them.

The closed-form tests (test_planes, test_sphere, test_precision, test_lecture)
run on both backends; here the two are held to each other on what those
scenes do not reach: several objects and materials, per-vertex colours, back
faces of two-sided meshes, degenerate vertex normals, supersampling, a
background colour, overflow, shininess 0.  The reference is the numpy shader
(itself checked in closed form); agreement is float32 rounding: a few ulp
(1e-5 relative), plus ``p`` times the base's ~5e-7 in ``x^p``.
"""

from __future__ import annotations

import dataclasses
import warnings
from types import SimpleNamespace
from typing import get_args, get_type_hints

import numpy as np
from PIL import Image
import pytest

import adsref
from adsref.backends.drjit_phong import unsupported
from adsref.scene.attenuation import MODEL_PARAMS
from adsref.scene.model import MeshData, SpotLight
from adsref.testing.analytic import camera_rays, hit_plane_y0
from conftest import require_drjit

BASE = {
    "render": {"width": 64, "height": 48},
    "camera": {"position": [0.4, 1.6, 3.2], "target": [0, 0, 0], "fov": 45},
    "ambient": {"color": [0.05, 0.04, 0.03]},
    "lights": [{"type": "point", "position": [1.0, 2.0, 1.5], "color": [3, 3, 3]},
               {"type": "spot", "position": [-1.0, 2.0, 0.5], "direction": [0.4, -1, -0.2], "color": [4, 3, 2],
                "inner": 15, "outer": 35, "falloff": "smoothstep", "attenuation": [0.5, 0.2, 0.3]},
               {"type": "directional", "direction": [0.3, -1, -0.6], "color": [0.2, 0.25, 0.3]}],
}
SPHERE = {"mesh": "sphere", "radius": 0.6, "subdivisions": 3, "translate": [-0.5, 0, 0],
          "material": {"ambient": [0.3, 0.2, 0.1], "diffuse": [0.8, 0.3, 0.2], "specular": [0.5, 0.5, 0.5],
                       "shininess": 24}}
BOX = {"mesh": "box", "size": 0.8, "translate": [0.6, 0, -0.2], "rotate": [20, 35, 0],
       "material": {"ambient": [0.1, 0.2, 0.3], "diffuse": [0.2, 0.5, 0.8], "specular": [0.9, 0.8, 0.7],
                    "shininess": 90}}


def _both(scene, **kw):
    require_drjit()
    ref = adsref.render(scene, backend="numpy", **kw)
    got = adsref.render(scene, backend="drjit", **kw)
    assert ref.stats["backend"] == "numpy" and got.stats["backend"] == "drjit-llvm"
    return ref, got


def _assert_agree(ref, got, shininess=100.0, atol=1e-6):
    """Equal coverage, ids and mask; colours and layers within ``rtol = 1e-5 + 5e-7 p`` and ``atol`` of the peak
    (1e-6 here; the property test's documented tolerance, docs/how-it-works.md, is ``atol = 1e-5``)."""
    rtol = 1e-5 + 5e-7 * shininess
    np.testing.assert_array_equal(got.mask, ref.mask)
    np.testing.assert_array_equal(got.object_id, ref.object_id)
    np.testing.assert_array_equal(got.coverage, ref.coverage)
    scale = max(float(ref.rgb.max()), 1e-6)
    np.testing.assert_allclose(got.rgb, ref.rgb, rtol=rtol, atol=atol * scale)
    for name in ref.layers:
        np.testing.assert_allclose(got.layers[name], ref.layers[name], rtol=rtol, atol=atol * scale)


NO_TEXTURE = SimpleNamespace(materials=SimpleNamespace(any_texture=False))   # what unsupported() reads of a context


def _kernel_takes(d: dict):
    """The scene of ``d``, after checking that the Phong kernel takes it (:func:`unsupported` gives no reason)."""
    scene = adsref.scene_from_dict(d)
    assert unsupported(scene, NO_TEXTURE) is None
    return scene


@pytest.mark.parametrize("model", ["phong", "blinn", "phong_normalized", "blinn_normalized"])
def test_two_objects_three_lights(model):
    d = {**BASE, "render": {**BASE["render"], "specular_model": model}, "objects": [SPHERE, BOX]}
    ref, got = _both(adsref.scene_from_dict(d))
    assert len(np.unique(ref.object_id)) == 3   # background and both objects in view
    _assert_agree(ref, got)


FALLOFFS = get_args(get_type_hints(SpotLight)["falloff"])    # adsref's four and the glTF cones


@pytest.mark.parametrize("hard", [False, True])
@pytest.mark.parametrize("falloff", FALLOFFS)
def test_every_spot_falloff_on_the_kernel(falloff, hard):
    """Every falloff a spot can name (adsref.lights.spot.factor, the glTF cones of adsref.lights.cones), soft and
    with a hard edge (``inner == outer``: the glTF ramp's guard, three.js' and Blender's smoothstep step), recorded
    by the kernel from the same functions numpy runs: the images agree to float32 rounding."""
    spot = {"type": "spot", "position": [0.0, 1.8, 0.3], "direction": [0, -1, -0.1], "color": [5, 5, 5],
            "inner": 25 if hard else 10, "outer": 25, "falloff": falloff, "exponent": 3.5,
            "attenuation": {"model": "opengl", "constant": 1, "quadratic": 0.4}}
    d = {**BASE, "lights": [spot], "objects": [{"mesh": "plane", "size": 4, "material": BOX["material"]}, SPHERE]}
    ref, got = _both(_kernel_takes(d))
    assert ref.layers["diffuse"].max() > 0 and (ref.layers["diffuse"][ref.mask] == 0).any()   # the cone's edge in view
    _assert_agree(ref, got, atol=1e-5)


# every attenuation model with parameters that put its range, window or cut on the floor (2 to 3.9 from the lights)
MODEL_CASES = {"polynomial": {"a0": 0.5, "a1": 0.2, "a2": 0.3}, "opengl": {"constant": 1, "quadratic": 0.4},
               "d3d9": {"att0": 0.2, "att2": 0.5, "range": 3.0}, "ogre": {"range": 7}, "ue4": {"radius": 3.0},
               "frostbite": {"radius": 3.0}, "unity_urp": {"range": 3.0}, "godot": {"range": 3.0, "decay": 1.5},
               "threejs": {"distance": 3.0, "decay": 2.0}, "threejs_legacy": {"distance": 3.0, "decay": 1.3},
               "eevee": {"radius": 3.0}, "gltf": {"range": 3.0}, "filament": {"range": 3.0}, "babylon": {"range": 3.0}}


@pytest.mark.parametrize("precision", ["float32", "float64"])
@pytest.mark.parametrize("model", sorted(MODEL_PARAMS))
def test_every_attenuation_model_on_the_kernel(model, precision):
    """Every attenuation model a scene can name (adsref.scene.attenuation.MODEL_PARAMS; adsref.lights.attenuation
    writes each once over ``ops``) on a point and a glTF spot light, with light vectors in float32 and float64:
    the kernel takes the scene and its image equals numpy's to float32 rounding."""
    att = {"model": model, **MODEL_CASES[model]}
    lights = [{"type": "point", "position": [0.3, 2.0, 0.5], "color": [3, 3, 3], "attenuation": att},
              {"type": "spot", "position": [-0.8, 2.0, 0.2], "direction": [0.3, -1, -0.2], "color": [4, 3, 2],
               "inner": 15, "outer": 40, "falloff": "gltf", "attenuation": att}]
    d = {**BASE, "render": {**BASE["render"], "geometry_precision": precision}, "lights": lights,
         "objects": [{"mesh": "plane", "size": 4, "material": BOX["material"]}, SPHERE]}
    ref, got = _both(_kernel_takes(d))
    assert ref.layers["diffuse"].max() > 0
    _assert_agree(ref, got, atol=1e-5)


# two rectangle lights facing down: the second dips below the floor (its corners at y = -0.1 and 0.7), so every
# floor point's horizon (y = 0) clips it and the form factor's clipped slots are taken
RECTS = [{"type": "rectangle", "center": [0.2, 1.5, 0.3], "edge1": [1.0, 0, 0], "edge2": [0, -0.3, 1.2],
          "color": [2, 2, 2]},
         {"type": "rectangle", "center": [0.0, 0.3, -0.9], "edge1": [1.5, 0, 0], "edge2": [0, 0.8, 0.6],
          "color": [2, 1.5, 1]}]


@pytest.mark.parametrize("precision", ["float32", "auto", "float64"])
@pytest.mark.parametrize("model", ["phong", "blinn_normalized"])
def test_rectangle_lights_on_the_kernel(model, precision):
    """Rectangle lights (adsref.lights.rectangle, over ``ops``): the exact form factor with horizon clipping for
    the diffuse term and the irradiance vector for the specular one, recorded by the kernel; the images equal
    numpy's to float32 rounding in every ``geometry_precision``."""
    d = {**BASE, "render": {**BASE["render"], "geometry_precision": precision, "specular_model": model},
         "lights": RECTS, "objects": [{"mesh": "plane", "size": 4, "material": SPHERE["material"]}, SPHERE]}
    ref, got = _both(_kernel_takes(d))
    assert ref.layers["diffuse"].max() > 0 and ref.layers["specular"].max() > 0
    _assert_agree(ref, got, atol=1e-5)


def test_area_light_and_orthographic_camera():
    d = {**BASE, "camera": {"type": "orthographic", "position": [0.5, 3, 2], "target": [0, 0, 0], "height": 3},
         "lights": [{"type": "area", "direction": [0.2, -1, 0.1], "center": [0, 1.5, 0], "edge1": [1.2, 0, 0],
                     "edge2": [0, 0, 0.9], "color": [1, 0.9, 0.8]}],
         "objects": [{"mesh": "plane", "size": 4, "material": SPHERE["material"]}, BOX]}
    ref, got = _both(adsref.scene_from_dict(d))
    assert ref.layers["diffuse"].max() > 0 and (ref.layers["diffuse"][ref.mask] == 0).any()   # mask edge in view
    _assert_agree(ref, got)


def test_per_vertex_colours_two_sided_and_supersampled():
    """A torus-like open shape is not needed: a two-sided open cylinder shows its inside (back faces, flipped
    normals); ka, kd, ks vary per vertex; ssaa = 2 box-filters the samples; a background colour fills the rest."""
    import trimesh

    m = trimesh.creation.cylinder(radius=0.7, height=1.2, sections=24)
    keep = np.abs(m.face_normals[:, 1]) < 0.5                 # drop the caps: an open tube
    v = np.asarray(m.vertices)
    f = np.asarray(m.faces)[keep]
    rng = np.random.default_rng(3)
    mesh = MeshData(vertices=v, faces=f, ka=rng.uniform(0, 0.3, v.shape), kd=rng.uniform(0, 1, v.shape),
                    ks=rng.uniform(0, 1, v.shape))
    scene = adsref.scene_from_dict({**BASE, "render": {"width": 48, "height": 40, "ssaa": 2, "cull": "none",
                                                       "background": [0.1, 0.2, 0.3]}, "objects": []})
    obj = adsref.SceneObject(mesh=mesh, rotate=(50.0, 0.0, 0.0), material=adsref.Material(shininess=16.0,
                             vertex_colors=("ambient", "diffuse", "specular")))
    scene = adsref.Scene(render=scene.render, camera=scene.camera, ambient=scene.ambient, objects=(obj,),
                         lights=scene.lights)
    ref, got = _both(scene)
    assert 0 < ref.coverage.mean() < 1 and ((ref.coverage > 0) & (ref.coverage < 1)).any()
    _assert_agree(ref, got)


def test_degenerate_vertex_normals_fall_back_to_the_face_normal():
    """Two vertices with opposite normals: their midpoint's interpolated normal vanishes, and both backends
    shade there with the triangle's own normal (``n2 <= (1e-6 den)^2``)."""
    verts = np.array([[-1.0, 0, -1], [1, 0, -1], [1, 0, 1], [-1, 0, 1]])
    normals = np.array([[0.0, 1, 0], [0, 1, 0], [0, -1, 0], [0, 1, 0]])
    mesh = MeshData(vertices=verts, faces=np.array([[0, 2, 1], [0, 3, 2]]), normals=normals)
    base = adsref.scene_from_dict({**BASE, "objects": []})
    obj = adsref.SceneObject(mesh=mesh, normals="mesh", material=adsref.Material(specular=(0.5, 0.5, 0.5)))
    scene = adsref.Scene(render=base.render, camera=base.camera, ambient=base.ambient, objects=(obj,),
                         lights=base.lights)
    ref, got = _both(scene)
    _assert_agree(ref, got)


def _kernel_fallbacks(monkeypatch, scene, forced: bool | None = None):
    """``(image, fallback)``: the drjit render of ``scene`` and whether its Phong kernel recorded the face-normal
    fallback (``forced``: that answer instead of the bound's)."""
    from adsref.backends.drjit_phong import PhongKernel

    seen = []
    bound = PhongKernel._normals_can_cancel

    def spy(self, inputs):
        answer = bound(self, inputs) if forced is None else forced
        seen.append(self)
        return answer

    monkeypatch.setattr(PhongKernel, "_normals_can_cancel", spy)
    res = adsref.render(scene, backend="drjit")
    return res, [k.normals_cancel for k in seen]


def test_the_kernel_leaves_out_the_fallback_only_where_normals_cannot_cancel(monkeypatch):
    """A smooth sphere (under one triangle per 16 samples, where the bound is taken): no triangle's normals can
    cancel (adsref.shaders.surface.normals_can_cancel), the kernel has no fallback, and its image is the one with
    the fallback recorded, bit for bit (no lane took it).  The triangles with opposite vertex normals of the test
    above: the fallback is recorded."""
    require_drjit()
    scene = adsref.scene_from_dict({**BASE, "render": {"width": 320, "height": 240}, "objects": [
        {**SPHERE, "subdivisions": 4}]})
    lean, used = _kernel_fallbacks(monkeypatch, scene)
    full, forced = _kernel_fallbacks(monkeypatch, scene, forced=True)
    assert used == [False] and forced == [True]
    for name in ("rgb", "coverage", "object_id"):
        np.testing.assert_array_equal(getattr(lean, name), getattr(full, name))
    for name in ("ambient", "diffuse", "specular"):
        np.testing.assert_array_equal(lean.layers[name], full.layers[name])
    verts = np.array([[-1.0, 0, -1], [1, 0, -1], [1, 0, 1], [-1, 0, 1]])
    normals = np.array([[0.0, 1, 0], [0, 1, 0], [0, -1, 0], [0, 1, 0]])
    mesh = MeshData(vertices=verts, faces=np.array([[0, 2, 1], [0, 3, 2]]), normals=normals)
    base = adsref.scene_from_dict({**BASE, "objects": []})
    obj = adsref.SceneObject(mesh=mesh, normals="mesh", material=adsref.Material(specular=(0.5, 0.5, 0.5)))
    _, used = _kernel_fallbacks(monkeypatch, adsref.Scene(render=base.render, camera=base.camera,
                                                          ambient=base.ambient, objects=(obj,), lights=base.lights))
    assert used == [True]


def test_shininess_zero_and_overflow_are_handled_alike():
    """``0^0 = 1`` (full specular where lit); a light of 1e30 at 1e-5 above a pixel's surface point overflows
    float32 there (1e30 / 1e-10) and both backends clamp and warn."""
    d = {**BASE, "objects": [{**SPHERE, "material": {**SPHERE["material"], "shininess": 0}}]}
    ref, got = _both(adsref.scene_from_dict(d))
    _assert_agree(ref, got)
    o, dirs = camera_rays([0, 3, 0], [0, 0, 0], [0, 0, -1], 40, 16, 16)
    P, _ = hit_plane_y0(o, dirs)                            # the surface point of pixel (5, 7), closed form
    hot = {"render": {"width": 16, "height": 16}, "camera": {"position": [0, 3, 0], "target": [0, 0, 0],
                                                             "up": [0, 0, -1], "fov": 40},
           "lights": [{"type": "point", "position": [P[5, 7, 0], 1e-5, P[5, 7, 2]], "color": [1e30] * 3}],
           "objects": [{"mesh": "plane", "size": 4}]}
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        ref, got = _both(adsref.scene_from_dict(hot))
    assert sum("exceeded float32" in str(w.message) for w in caught) == 2
    assert ref.stats["overflow_values"] > 0
    assert got.stats["overflow_values"] == ref.stats["overflow_values"]
    np.testing.assert_array_equal(np.isfinite(got.rgb), True)


FLOOR = {"mesh": "plane", "size": 4, "translate": [0, -0.62, 0], "material": {"diffuse": [0.7, 0.7, 0.7],
                                                                          "specular": [0.3, 0.3, 0.3]}}
AREA = {"type": "area", "direction": [0.2, -1, 0.1], "center": [0, 1.5, 0], "edge1": [1.6, 0, 0],
        "edge2": [0, 0, 1.4], "color": [0.4, 0.35, 0.3]}


def _camera(kind: str) -> dict:
    return BASE["camera"] if kind == "perspective" else {"type": "orthographic", "position": [0.5, 3, 2],
                                                         "target": [0, 0, 0], "height": 3.2}


def _assert_shadows_agree(d: dict) -> None:
    """The shadowed scene ``d`` on both backends: shadows in view (5 % of the pixels at least 10 % darker than
    unshadowed), the same rays traced or maps looked up (their count), the images equal to float32 rounding."""
    ref, got = _both(adsref.scene_from_dict(d))
    plain = adsref.render(adsref.scene_from_dict({**d, "render": {**d["render"], "shadows": "none"}}),
                          backend="numpy")
    assert (ref.rgb.sum(-1) < plain.rgb.sum(-1) * 0.9).mean() > 0.05
    assert got.stats["shadow_rays"] == ref.stats["shadow_rays"] > 0
    _assert_agree(ref, got)


@pytest.mark.parametrize("precision", ["float32", "auto", "float64"])
@pytest.mark.parametrize("camera,ssaa,cull", [("perspective", 1, "back"), ("orthographic", 2, "none")])
def test_exact_shadows_agree_with_numpy(precision, camera, ssaa, cull):
    """Exact shadows on the kernel (rays generated on drjit, adsref.backends.drjit_shadows) against the numpy
    shader's: the sphere and box shadow the floor and each other under a spot (smoothstep, attenuated),
    a directional and the lecture's area light (the point light without shadows); the same rays are traced (their
    count) and the images agree to float32 rounding, so no sample's visibility differs (a flipped ``V`` is a
    whole light's term, far above the tolerance)."""
    lights = [*BASE["lights"], AREA]
    lights[0] = {**lights[0], "shadows": False}
    cam = _camera(camera)
    d = {**BASE, "render": {**BASE["render"], "shadows": "exact", "geometry_precision": precision, "ssaa": ssaa,
                            "cull": cull}, "camera": cam, "lights": lights, "objects": [FLOOR, SPHERE, BOX]}
    _assert_shadows_agree(d)


@pytest.mark.parametrize("pcf,camera,ssaa", [(1, "perspective", 1), (3, "orthographic", 2), (5, "perspective", 1)])
def test_shadow_maps_agree_with_numpy(pcf, camera, ssaa):
    """Shadow maps on the kernel (the lookup points generated on drjit, the maps looked up on the host by
    adsref.shadows.maps, ``V`` uploaded) against the numpy shader's: the scene of the exact-shadow test, a cube
    map for the point light, perspective for the spot, orthographic for the directional and area lights, with
    PCF (fractional ``V``) and a slope bias; the same lookups are made (their count) and the images agree to
    float32 rounding."""
    lights = [*BASE["lights"], AREA]
    cam = _camera(camera)
    d = {**BASE, "render": {**BASE["render"], "shadows": "map", "ssaa": ssaa,
                            "shadow_map": {"size": 256, "pcf": pcf, "slope_bias": 1.5}},
         "camera": cam, "lights": lights, "objects": [FLOOR, SPHERE, BOX]}
    _assert_shadows_agree(d)


def test_exact_shadows_agree_with_numpy_where_auto_mixes_precisions():
    """A point light 1e-4 above the floor: ``geometry_precision = "auto"`` shades the floor's triangles in float64
    (``|n.l|`` below the precision module's 2^-16 there) and the sphere and box in float32, and the shadow rays'
    origins follow, triangle by triangle, on both backends."""
    lights = [{"type": "point", "position": [0.9, -0.62 + 1e-4, 0.4], "color": [0.3, 0.3, 0.3]}, *BASE["lights"][1:]]
    d = {**BASE, "render": {**BASE["render"], "shadows": "exact", "geometry_precision": "auto"}, "lights": lights,
         "objects": [FLOOR, SPHERE, BOX]}
    ref, got = _both(adsref.scene_from_dict(d))
    assert got.stats["shadow_rays"] == ref.stats["shadow_rays"] > 0
    _assert_agree(ref, got)


def test_rectangle_shadow_maps_on_the_kernel():
    """A rectangle light's shadow map (a cube map from its centre, as numpy looks it up) on the kernel: the sphere
    shadows the floor, the same lookups are made and the images agree to float32 rounding."""
    d = {**BASE, "render": {**BASE["render"], "shadows": "map", "shadow_map": {"size": 256, "pcf": 3}},
         "lights": [RECTS[0], *BASE["lights"][1:]], "objects": [FLOOR, SPHERE, BOX]}
    _kernel_takes(d)
    _assert_shadows_agree(d)


def test_auto_sends_what_the_kernel_lacks_to_numpy():
    """A rectangle light's exact shadows are numpy's (adsref.lights.rectangle says why): ``auto`` renders that
    scene on numpy with the reason, ``drjit`` refuses it by name; without the rectangle's own shadows the scene
    (the point light's exact shadows included) is the kernel's again."""
    require_drjit()
    d = {**BASE, "render": {**BASE["render"], "shadows": "exact"}, "objects": [FLOOR, SPHERE],
         "lights": [RECTS[0], BASE["lights"][0]]}
    why = "lights[0], a rectangle light, casts exact shadows"
    assert why in unsupported(adsref.scene_from_dict(d), NO_TEXTURE)
    res = adsref.render(adsref.scene_from_dict(d))
    assert res.stats["backend"] == "numpy" and why in res.stats["backend_note"]
    with pytest.raises(ValueError, match=r"lights\[0\], a rectangle light, casts exact shadows"):
        adsref.render(adsref.scene_from_dict(d), backend="drjit")
    unshadowed = {**d, "lights": [{**RECTS[0], "shadows": False}, BASE["lights"][0]]}
    ref, got = _both(_kernel_takes(unshadowed))
    assert got.stats["shadow_rays"] == ref.stats["shadow_rays"] > 0
    _assert_agree(ref, got, atol=1e-5)


@pytest.mark.parametrize("mode", ["gouraud", "flat", "none"])
@pytest.mark.parametrize("ssaa,cull", [(1, "back"), (2, "none")])
def test_other_shading_modes_on_the_kernel_agree_with_numpy(mode, ssaa, cull, tmp_path):
    """Gouraud, flat and unlit on the kernel path (lit on the host in float64, then interpolated or looked up
    per sample): the same images as the numpy shaders, to float32 rounding, with several objects, per-vertex
    colours, a rectangle light and an engine attenuation model (lit on the host), two-sided back faces and ssaa
    with a background colour."""
    V = np.array([[-1.5, -0.6, -1.0], [1.5, -0.6, -1.0], [0.0, 0.9, -1.4]])
    tri = MeshData(vertices=V, faces=np.array([[0, 1, 2]]), kd=np.array([[1, 0, 0], [0, 1, 0], [0, 0, 1.0]]))
    lights = BASE["lights"] + [{"type": "rectangle", "center": [0, 2, 0], "edge1": [1, 0, 0], "edge2": [0, 0, -1],
                                "color": [2, 2, 2]},
                               {"type": "point", "position": [1, 2, 1], "color": [3, 3, 3],
                                "attenuation": {"model": "ue4", "radius": 5}}]
    d = {**BASE, "render": {**BASE["render"], "shading": mode, "ssaa": ssaa, "cull": cull,
                            "background": [0.1, 0.2, 0.3]}, "objects": [SPHERE, BOX], "lights": lights}
    scene = adsref.scene_from_dict(d)
    scene = dataclasses.replace(scene, objects=tuple(scene.objects) + (adsref.SceneObject(mesh=tri),))
    ref, got = _both(scene)
    assert got.mask.any() and (got.object_id == 2).any()
    _assert_agree(ref, got)
    Image.fromarray(np.full((4, 4, 3), 200, np.uint8)).save(tmp_path / "t.png")
    textured = adsref.render(adsref.scene_from_dict({**d, "objects": [{"mesh": "plane", "material": {
        "texture": str(tmp_path / "t.png")}}]}))
    assert textured.stats["backend"] == "numpy" and textured.stats["backend_note"] == "a texture"


def test_backend_names_are_checked(monkeypatch):
    scene = adsref.scene_from_dict({**BASE, "objects": [SPHERE]})
    with pytest.raises(ValueError, match="backend must be"):
        adsref.render(scene, backend="cuda")
    monkeypatch.setenv("ADSREF_BACKEND", "numpy")
    assert adsref.render(scene).stats["backend"] == "numpy"


def test_without_llvm_auto_falls_back_to_numpy_with_one_line():
    """No LLVM 16+ (here: DRJIT_LIBLLVM_PATH names a missing file): ``auto`` shades with numpy, says so once on
    stderr for the whole process, and never imports drjit; ``drjit`` is refused with the reason."""
    import os
    import subprocess
    import sys

    code = ("import sys, adsref\n"
            "s = adsref.scene_from_dict({'objects': [{'mesh': 'sphere'}], 'lights': [{'type': 'point', 'position': [1, 2, 3]}]})\n"
            "a = adsref.render(s); b = adsref.render(s)\n"
            "print(a.stats['backend'], b.stats['backend'], 'drjit' in sys.modules)\n"
            "try:\n    adsref.render(s, backend='drjit')\nexcept ValueError as e:\n    print('refused:', e)\n")
    env = {**os.environ, "DRJIT_LIBLLVM_PATH": "/nonexistent/libLLVM-19.so"}
    env.pop("ADSREF_BACKEND", None)
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True)
    lines = [ln for ln in r.stderr.splitlines() if ln.startswith("adsref:")]
    assert lines == ["adsref: Phong shading on numpy (one core): DRJIT_LIBLLVM_PATH=/nonexistent/libLLVM-19.so "
                     "does not exist"]
    out = r.stdout.splitlines()
    assert out[0] == "numpy numpy False"
    assert out[1].startswith("refused: backend 'drjit' cannot shade this scene: DRJIT_LIBLLVM_PATH=")


def test_auto_amortizes_drjit_start_up_over_a_process():
    """A process that keeps rendering small images adds up the kernel savings it forwent: 64 x 48 with one light
    of a 2-triangle plane saves 3072 x (120 + 30) ns + 2 x 200 ns = 461.2 us a render (select.py's constants),
    so the renders stay on numpy until the savings forgone reach STARTUP_S (lowered here to 5 ms: the 11th
    render, 11 x 461.2 us >= 5 ms > 10 x 461.2 us, starts drjit)."""
    import subprocess
    import sys

    require_drjit()
    code = ("import adsref\nfrom adsref.backends import select\nselect.STARTUP_S = 5e-3\n"
            "s = adsref.scene_from_dict({'render': {'width': 64, 'height': 48}, 'objects': [{'mesh': 'plane'}],"
            " 'lights': [{'type': 'point', 'position': [1, 2, 3]}]})\n"
            "print(' '.join(adsref.render(s).stats['backend'] for _ in range(15)))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    assert out == ["numpy"] * 10 + ["drjit-llvm"] * 5


def test_auto_keeps_one_shot_renders_off_drjit_start_up():
    """Issue 12: a process's first small render is faster on numpy than drjit's start-up, so ``auto`` shades it
    with numpy and says why; once drjit has started (a compare, a sweep, a second large render) the kernel pays
    and ``auto`` takes it; a large image takes it even first (its saving exceeds the start-up)."""
    import subprocess
    import sys

    require_drjit()
    code = ("import adsref\nfrom adsref.backends.drjit_phong import drjit_llvm\n"
            "d = {'render': {'width': 64, 'height': 48}, 'objects': [{'mesh': 'sphere'}],"
            " 'lights': [{'type': 'point', 'position': [1, 2, 3]}]}\n"
            "big = {**d, 'render': {'width': 4096, 'height': 4096}}\n"
            "from adsref.backends.select import one_shot_note\n"
            "a = adsref.render(adsref.scene_from_dict(d))\n"
            "print(a.stats['backend'], '|', a.stats['backend_note'])\n"
            "print(one_shot_note(adsref.scene_from_dict(big)))\n"
            "drjit_llvm()\n"
            "print(adsref.render(adsref.scene_from_dict(d)).stats['backend'])\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.splitlines()
    assert out[0].startswith("numpy | first renders of this process: numpy is faster here than starting drjit")
    assert out[1] == "None"
    assert out[2] == "drjit-llvm"
