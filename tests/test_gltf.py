"""glTF 2.0 + KHR_lights_punctual: import against closed forms, the engines' readings, the TOML wrapper,
the export round trip and the official schema, malformed files, unsupported parts (SPEC section 12)."""

from __future__ import annotations

import importlib.util
import json
import math
import warnings
from pathlib import Path

import numpy as np
import pygltflib as G
import pytest

import adsref
from adsref import cli
from adsref.export.gltf import export_gltf
from adsref.scene import bundled

SCHEMA = Path(__file__).resolve().parent / "gltf_schema"
_spec = importlib.util.spec_from_file_location("make_assets", bundled.data_dir() / "gltf" / "make_assets.py")
assets = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(assets)

KD = np.array([0.5, 0.6, 0.7])
COLOR = np.array([1.0, 0.8, 0.6])
N = 48          # image side
MAG = 1.5       # orthographic half-height: the image spans [-1.5, 1.5] in x and z
LIGHT_POS = np.array([0.2, 1.0, -0.1])


def _plane_scene(path: Path, light: dict, light_node: dict, extras_material=None, modify=None) -> Path:
    """A 4 x 4 plane (normal +y, kd = KD) seen from straight above by an orthographic camera, one light."""
    b = assets.Builder()
    mat = b.material(KD, "plane", extras_material)
    floor = b.node(mesh=b.mesh(assets.plane(4.0, 1), mat, "plane"), name="plane")
    b.lights([light])
    lamp = b.node(extensions={"KHR_lights_punctual": {"light": 0}}, name="light", **light_node)
    b.doc.cameras.append(G.Camera(type="orthographic", orthographic=G.Orthographic(xmag=MAG, ymag=MAG, znear=0.1,
                                                                                   zfar=10.0)))
    cam = b.node(camera=0, translation=[0.0, 5.0, 0.0], rotation=assets.look_at_rotation([0, 5, 0], [0, 0, 0]))
    if modify:
        modify(b)
    b.save(path, [floor, lamp, cam])
    return path


def _pixels_world() -> np.ndarray:
    """World points (N*N, 3) on the plane under each pixel centre: right = +x, image up = -z (the camera's +Y)."""
    c = (2 * (np.arange(N) + 0.5) / N - 1) * MAG
    x, z = np.meshgrid(c, c)                  # row i: z = -(1 - 2 (i + .5) / N) MAG = c[i]
    return np.stack([x.ravel(), np.zeros(N * N), z.ravel()], -1)


def _render(path, lights="gltf", **render):
    scene = adsref.load_scene(path, lights=lights)
    scene = scene.__class__(**{**scene.__dict__, "render": scene.render.__class__(
        **{**scene.render.__dict__, "width": N, "height": N, **render})})
    return scene, adsref.render(scene).rgb.reshape(-1, 3).astype(np.float64)


def _point_geometry():
    P = _pixels_world()
    v = LIGHT_POS - P
    d = np.linalg.norm(v, axis=1)
    return P, d, v[:, 1] / d                  # distance and cos(incidence) on the +y plane


def _sat(x):
    return np.clip(x, 0.0, 1.0)


# closed forms written from shared/anchors.md section 9, independently of adsref.lights
WINDOW = {  # reading -> attenuation(d, range)
    "gltf": lambda d, R: np.clip(1 - (d / R) ** 4, 0, 1) / d ** 2,                  # the extension's text
    "threejs": lambda d, R: _sat(1 - (d / R) ** 4) ** 2 / np.maximum(d ** 2, 0.01),  # window squared, 0.01 clamp
    "filament": lambda d, R: _sat(1 - d ** 4 / R ** 4) ** 2 / np.maximum(d ** 2, 1e-4),
    "babylon": lambda d, R: _sat(1 - (d ** 2 / R ** 2) ** 2) ** 2 / np.maximum(d ** 2, 1e-7),
    "blender": lambda d, R: 1 / d ** 2,                                              # range not imported
}


def _smooth(e0, e1, x):
    t = _sat((x - e0) / (e1 - e0))
    return t * t * (3 - 2 * t)


def _fast_cos(x):
    """Filament's fast::cos, transcribed from google/filament libs/math/include/math/fast.h in float32 (as
    setSpotLightCone calls it): x /= 2 pi; x -= 0.25 + floor(x + 0.25); x *= 16 |x| - 8; x += 0.225 x (|x| - 1)."""
    f = np.float32
    x = f(x) * f(1 / (2 * math.pi))
    x = x - (f(0.25) + np.floor(x + f(0.25)))
    x = x * (f(16) * abs(x) - f(8))
    return float(x + f(0.225) * x * (abs(x) - f(1)))


def _cone(reading, cd, inner, outer):
    ci, co = math.cos(inner), math.cos(outer)
    if reading in ("gltf", "babylon"):
        scale = 1 / max(0.001, ci - co)
        return _sat(cd * scale - co * scale) ** 2
    if reading == "filament":                 # fast::cos of the angles (here inside Filament's [0.5, 90] degrees)
        ci, co = _fast_cos(inner), _fast_cos(outer)
        scale = 1 / max(1 / 1024, ci - co)
        return _sat(cd * scale - co * scale) ** 2
    if reading == "threejs":
        return _smooth(co, ci, cd)
    blend = 1 - inner / outer                 # Blender's import: spot_size = 2 outer, blend = 1 - inner/outer
    return _smooth(0.0, 1.0, (cd - co) / ((1 - co) * blend))


def test_directional_light_is_kd_color_intensity_cos(tmp_path):
    # node -Z rotated to travel along d; E = kd * color * intensity * n.(-d) on the +y plane
    d = np.array([-1.0, -2.0, -0.5]) / np.linalg.norm([-1.0, -2.0, -0.5])
    path = _plane_scene(tmp_path / "dir.glb", {"type": "directional", "color": COLOR.tolist(), "intensity": 0.7},
                        {"rotation": assets.look_at_rotation([0, 0, 0], d)})
    _, img = _render(path)
    expected = KD * COLOR * 0.7 * -d[1]
    np.testing.assert_allclose(img, np.broadcast_to(expected, img.shape), rtol=2e-6)


@pytest.mark.parametrize("reading", ["gltf", "threejs", "filament", "babylon", "blender"])
def test_point_light_with_range_each_reading(tmp_path, reading):
    R = 1.6
    path = _plane_scene(tmp_path / "point.glb", {"type": "point", "color": COLOR.tolist(), "intensity": 0.9,
                                                 "range": R}, {"translation": LIGHT_POS.tolist()})
    _, img = _render(path, lights=reading)
    _, d, cos_i = _point_geometry()
    scale = 0.9 / 683 if reading == "blender" else 0.9   # Blender: cd -> W with 683 lm/W and 4 pi, I = W / 4 pi
    expected = (KD * COLOR * scale)[None, :] * (WINDOW[reading](d, R) * cos_i)[:, None]
    np.testing.assert_allclose(img, expected, rtol=2e-5, atol=1e-7)
    assert reading == "blender" or np.any(d > R) and np.all(img[d > R] == 0)   # nothing beyond the range


def test_point_light_without_range_is_inverse_square(tmp_path):
    path = _plane_scene(tmp_path / "p.glb", {"type": "point", "intensity": 2.0}, {"translation": LIGHT_POS.tolist()})
    _, img = _render(path)
    _, d, cos_i = _point_geometry()
    np.testing.assert_allclose(img, KD[None] * (2.0 * cos_i / d ** 2)[:, None], rtol=2e-5)


# A point light without range, intensity 0.8, by hand from each engine's loader and shader: three.js (GLTFLoader
# distance 0) 1 / max(d^2, 0.01); Babylon (range Number.MAX_VALUE, inverse square range 0) 1 / max(d^2, 1e-7);
# Filament's gltfio (npm filament 1.53.4) gives it the falloff radius 10 m (AssetLoader.cpp createLight; measured on
# that release's images), so (1 - (d/10)^4)^2 / max(d^2, 1e-4); Blender 1 / d^2 with intensity / 683
NO_RANGE = {
    "gltf": lambda d: 1 / d ** 2,
    "threejs": lambda d: 1 / np.maximum(d ** 2, 0.01),
    "filament": lambda d: _sat(1 - (d / 10.0) ** 4) ** 2 / np.maximum(d ** 2, 1e-4),
    "babylon": lambda d: 1 / np.maximum(d ** 2, 1e-7),
    "blender": lambda d: 1 / d ** 2,
}


@pytest.mark.parametrize("reading", ["gltf", "threejs", "filament", "babylon", "blender"])
def test_point_light_without_range_each_reading(tmp_path, reading):
    path = _plane_scene(tmp_path / "p.glb", {"type": "point", "color": COLOR.tolist(), "intensity": 0.8},
                        {"translation": LIGHT_POS.tolist()})
    _, img = _render(path, lights=reading)
    _, d, cos_i = _point_geometry()
    scale = 0.8 / 683 if reading == "blender" else 0.8
    expected = (KD * COLOR * scale)[None, :] * (NO_RANGE[reading](d) * cos_i)[:, None]
    np.testing.assert_allclose(img, expected, rtol=2e-5, atol=1e-7)
    if reading == "filament":                 # the window is felt in view: dimmer than inverse square by (1 - (d/10)^4)^2
        assert np.max(d) > 1.0 and np.all(img[d > 1.0] < (KD * COLOR * 0.8)[None] * (cos_i / d ** 2)[d > 1.0, None])


@pytest.mark.parametrize("reading", ["gltf", "threejs", "filament", "babylon", "blender"])
def test_spot_light_cone_each_reading(tmp_path, reading):
    inner, outer = math.radians(10.0), math.radians(35.0)
    path = _plane_scene(tmp_path / "spot.glb", {"type": "spot", "color": COLOR.tolist(), "intensity": 1.3,
                                                "spot": {"innerConeAngle": inner, "outerConeAngle": outer}},
                        {"translation": LIGHT_POS.tolist(),
                         "rotation": assets.look_at_rotation(LIGHT_POS, LIGHT_POS - [0, 1, 0])})
    _, img = _render(path, lights=reading)
    P, d, cos_i = _point_geometry()
    cd = -(P - LIGHT_POS)[:, 1] / d           # cosine between the axis (0, -1, 0) and light -> point
    scale = 1.3 / 683 if reading == "blender" else 1.3
    dist = 1 / d ** 2
    if reading == "filament":                 # no range: gltfio 1.53.4's radius of 10 m (measured on its images)
        dist = _sat(1 - (d / 10.0) ** 4) ** 2 / np.maximum(d ** 2, 1e-4)
    expected = (KD * COLOR * scale)[None] * (_cone(reading, cd, inner, outer) * cos_i * dist)[:, None]
    np.testing.assert_allclose(img, expected, rtol=2e-5, atol=1e-7)
    assert np.any(expected[:, 0] == 0) and np.any(expected[:, 0] > 0)    # the cone's edge is in view


def test_spot_defaults_are_0_and_quarter_pi(tmp_path):
    path = _plane_scene(tmp_path / "s.glb", {"type": "spot", "spot": {}}, {"translation": [0, 1, 0], "rotation":
                        assets.look_at_rotation([0, 1, 0], [0, 0, 0])})
    light = adsref.load_scene(path).lights[0]
    assert (light.inner, light.outer, light.falloff) == (0.0, 45.0, "gltf")


def test_material_extras_and_hierarchy(tmp_path):
    # the spot asset: a floor under a parent scaled 1.5 and turned 45 degrees; extras.adsref gives ks, shininess
    scene = adsref.load_scene(bundled.path("spot"))
    obj = scene.objects[0]
    assert obj.material.specular == (0.2, 0.2, 0.2) and obj.material.shininess == 16.0
    assert obj.material.diffuse == pytest.approx((0.7, 0.6, 0.5)) and obj.material.ambient == obj.material.diffuse
    v = obj.mesh.vertices
    # the 2 x 2 square scaled 1.5 and turned 45 degrees about y: corners at distance 1.5 sqrt 2 on the axes
    assert np.max(np.abs(v[:, 0])) == pytest.approx(1.5 * math.sqrt(2)) and np.allclose(v[:, 1], 0)
    cam = scene.camera
    assert cam.fov == pytest.approx(50.0) and cam.position == pytest.approx((0, 2.5, 3.0))
    assert (scene.render.width, scene.render.height) == (320, 240)     # aspect 4/3 at adsref's 240 rows


def test_toml_wrapper_overrides(tmp_path):
    (tmp_path / "scene.toml").write_text(
        'gltf = "../gltf/spot.glb"\n[render]\nwidth = 64\nheight = 40\nshading = "gouraud"\n'
        '[camera]\nfov = 30\n[ambient]\ncolor = [0.1, 0.2, 0.3]\n'
        '[[lights]]\ntype = "directional"\ndirection = [0, -1, 0]\n')
    (tmp_path.parent / "gltf").mkdir(exist_ok=True)
    (tmp_path.parent / "gltf" / "spot.glb").write_bytes(bundled.path("spot").read_bytes())
    scene = adsref.load_scene(tmp_path / "scene.toml")
    plain = adsref.load_scene(bundled.path("spot"))
    assert (scene.render.width, scene.render.height, scene.render.shading) == (64, 40, "gouraud")
    assert scene.camera.fov == 30 and scene.camera.position == plain.camera.position   # key by key
    assert scene.ambient == (0.1, 0.2, 0.3)
    assert [l.type for l in scene.lights] == ["spot", "directional"]
    assert len(scene.objects) == len(plain.objects)


def _validate_schema(tree: dict) -> None:
    """The official glTF 2.0 JSON schema (2020-12) and KHR_lights_punctual's (draft-04), vendored from Khronos."""
    import jsonschema
    from referencing import Registry, Resource
    from referencing.jsonschema import DRAFT4, DRAFT202012

    schemas = {p.name: json.loads(p.read_text()) for p in SCHEMA.glob("*.schema.json")}
    registry = Registry().with_resources(
        (name, Resource.from_contents(s, default_specification=DRAFT4 if "draft-04" in s.get("$schema", "")
                                      else DRAFT202012)) for name, s in schemas.items())
    jsonschema.Draft202012Validator(schemas["glTF.schema.json"], registry=registry).validate(tree)
    ext = tree["extensions"]["KHR_lights_punctual"]
    for light in ext["lights"]:
        jsonschema.Draft4Validator(schemas["light.schema.json"], registry=registry).validate(light)
    for node in tree["nodes"]:
        if "KHR_lights_punctual" in node.get("extensions", {}):
            jsonschema.Draft4Validator(schemas["node.KHR_lights_punctual.schema.json"], registry=registry).validate(
                node["extensions"]["KHR_lights_punctual"])


def _expressible_scene() -> adsref.Scene:
    """Everything glTF expresses: meshes, kd, the camera, directional / point (range window) / spot (its ramp)."""
    return adsref.scene_from_dict({
        "render": {"width": 96, "height": 72},
        "camera": {"position": [0.5, 2.0, 3.5], "target": [0, 0.2, 0], "fov": 40},
        "objects": [{"mesh": "plane", "size": 4, "material": {"diffuse": [0.7, 0.6, 0.5], "ambient": [0.7, 0.6, 0.5]}},
                    {"mesh": "box", "size": 0.8, "translate": [0, 0.4, 0], "rotate": [0, 30, 0],
                     "material": {"diffuse": [0.3, 0.5, 0.8], "specular": [0.4, 0.4, 0.4], "shininess": 24}}],
        "lights": [{"type": "directional", "direction": [-0.3, -1, -0.2], "color": [0.3, 0.3, 0.25]},
                   {"type": "point", "position": [1, 1.5, 1], "color": [2, 1.8, 1.5],
                    "attenuation": {"model": "gltf", "range": 4.0}},
                   {"type": "spot", "position": [-0.5, 2, 0.5], "direction": [0.2, -1, -0.1], "color": [3, 3, 3],
                    "inner": 12, "outer": 28, "falloff": "gltf"}]})


@pytest.mark.parametrize("suffix", [".glb", ".gltf"])
def test_export_round_trip_and_schema(tmp_path, suffix):
    scene = _expressible_scene()
    with warnings.catch_warnings():
        warnings.simplefilter("error")            # nothing here needs extras.adsref: no warning
        out = export_gltf(scene, tmp_path / f"scene{suffix}")
    back = adsref.load_scene(out)
    ra, rb = adsref.render(scene), adsref.render(back)
    a, b = ra.rgb, rb.rgb
    # the same image up to the float32 rounding of positions and normals in the file (the rotated box's corners):
    # the same coverage, RMSE and 99th-percentile relative error under 1e-6 (measured: 9e-8 and 5e-7)
    assert np.array_equal(ra.mask, rb.mask)
    assert float(np.sqrt(np.mean((a - b) ** 2))) < 1e-6
    rel = np.abs(a - b).sum(-1) / np.maximum(b.sum(-1), 1e-4)
    assert np.percentile(rel, 99) < 1e-6 and np.max(np.abs(a - b)) < 1e-5
    doc = G.GLTF2().load(str(out))
    tree = json.loads(doc.to_json())
    _validate_schema(tree)
    # no adsref extras needed on the lights: a plain glTF reader sees the same lights
    assert all("extras" not in l for l in tree["extensions"]["KHR_lights_punctual"]["lights"])


def test_export_keeps_the_rest_in_extras_with_one_warning_each(tmp_path):
    scene = adsref.load_scene(bundled.path("showcase"))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        out = export_gltf(scene, tmp_path / "showcase.glb")
    msgs = [str(w.message) for w in caught]
    # showcase: a linear_angle spot, an area light, ambient light: three things glTF lacks, one warning each
    assert len(msgs) == 3 and sum("spot falloff" in m for m in msgs) == 1 and sum("area light" in m for m in msgs) == 1
    _validate_schema(json.loads(G.GLTF2().load(str(out)).to_json()))
    a, b = adsref.render(scene).rgb, adsref.render(adsref.load_scene(out)).rgb
    # the icosphere's vertices are rounded to float32 in the file: RMSE and quantiles at 1e-6, a few pixels 1e-4
    assert float(np.sqrt(np.mean((a - b) ** 2))) < 1e-6
    rel = np.abs(a - b).sum(-1) / np.maximum(b.sum(-1), 1e-4)
    assert np.median(rel) < 1e-6 and np.percentile(rel, 99) < 1e-6


def test_export_refuses_bad_output_before_work(tmp_path, capsys):
    assert cli.main(["export", str(bundled.path("showcase")), "-o", str(tmp_path / "x.obj")]) == 2
    (tmp_path / "file").write_text("")   # a file where the output's directory should be
    assert cli.main(["export", str(bundled.path("showcase")), "-o", str(tmp_path / "file" / "x.glb")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and all(e.startswith("adsref: error:") for e in err)


# --- malformed files: exit 2, one line ---------------------------------------------------------------------------

def _good(tmp_path) -> Path:
    return _plane_scene(tmp_path / "good.glb", {"type": "point"}, {"translation": [0, 1, 0]})


def _truncated(tmp_path):
    p = tmp_path / "t.glb"
    p.write_bytes(_good(tmp_path).read_bytes()[:-200])
    return p


def _missing_buffer(tmp_path):
    doc = G.GLTF2().load(str(_good(tmp_path)))
    doc.buffers[0].uri = "missing.bin"
    doc._glb_data = None
    p = tmp_path / "m.gltf"
    p.write_text(doc.to_json())
    return p


def _accessor_out_of_range(tmp_path):
    def grow(b):
        b.doc.accessors[0].count = 1000       # the plane has 4 vertices
    return _plane_scene(tmp_path / "a.glb", {"type": "point"}, {"translation": [0, 1, 0]}, modify=grow)


def _nan_positions(tmp_path):
    def poison(b):
        b.blob[0:4] = np.float32(np.nan).tobytes()   # the first vertex's x
    return _plane_scene(tmp_path / "n.glb", {"type": "point"}, {"translation": [0, 1, 0]}, modify=poison)


def _unknown_light(tmp_path):
    return _plane_scene(tmp_path / "u.glb", {"type": "laser"}, {"translation": [0, 1, 0]})


def _not_gltf(tmp_path):
    p = tmp_path / "junk.glb"
    p.write_bytes(b"not a glb at all" * 8)
    return p


@pytest.mark.parametrize("make", [_truncated, _missing_buffer, _accessor_out_of_range, _nan_positions,
                                  _unknown_light, _not_gltf])
def test_malformed_files_exit_2_with_one_line(tmp_path, capsys, make):
    path = make(tmp_path)
    assert cli.main(["render", str(path), "-o", str(tmp_path / "out.exr"), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("adsref: error:") and str(path) in err[0]


def test_unsupported_parts_warn_once_each(tmp_path):
    def extras(b):
        b.doc.extensionsUsed = ["KHR_lights_punctual", "KHR_materials_clearcoat"]
        b.doc.materials[0].emissiveFactor = [0.5, 0.0, 0.0]
        b.doc.animations = [G.Animation(channels=[], samplers=[])]
    path = _plane_scene(tmp_path / "w.glb", {"type": "point"}, {"translation": [0, 1, 0]}, modify=extras)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        adsref.load_scene(path)
    msgs = sorted(str(w.message) for w in caught)
    assert len(msgs) == 3
    assert any("animations" in m for m in msgs) and any("KHR_materials_clearcoat" in m for m in msgs)
    assert any("emissiveFactor" in m for m in msgs)


def test_bundled_assets_render(tmp_path):
    # every bundled file renders through the CLI with each reading (eight point lights: the range ones are windowed)
    for name in ("directional", "point_lights", "spot"):
        for reading in ("gltf", "threejs"):
            assert cli.main(["render", str(bundled.path(name)), "-o",
                             str(tmp_path / f"{name}.npy"), "--quiet", "--lights", reading]) == 0
    pl = adsref.load_scene(bundled.path("point_lights"))
    assert len(pl.lights) == 8 and sum(isinstance(l.attenuation, tuple) for l in pl.lights) == 4


# --- the engines' formulas as named models, at hand-computed points ------------------------------------------------

@pytest.mark.parametrize("model,d,params,expected", [
    ("gltf", 1.0, {"range": 2.0}, 1 - 1 / 16),                # (1 - (1/2)^4) / 1^2, the window not squared
    ("gltf", 2.5, {"range": 2.0}, 0.0),                       # beyond the range
    ("gltf", 2.0, {}, 0.25),                                  # no range: inverse square
    ("filament", 1.0, {"range": 2.0}, (15 / 16) ** 2),        # the window squared
    # by hand from LightManager.cpp (the Builder's falloff 1 m) and surface_light_punctual.fs (window squared,
    # 1 / max(d^2, 1e-4)): at 0.005 the floor, 1e4, times (1 - 0.005^4)^2; at 0.5, (1 - 1/16)^2 / 0.25
    ("filament", 0.005, {}, (1 - 0.005 ** 4) ** 2 * 1e4),
    ("filament", 0.5, {}, (15 / 16) ** 2 * 4),
    ("filament", 1.5, {}, 0.0),                               # beyond the 1 m default radius
    ("filament", 3.0, {"range": math.inf}, 1 / 9),            # radius 0 in Filament (inf here): no window
    ("babylon", 1.0, {"range": 2.0}, (15 / 16) ** 2),
    ("babylon", 0.005, {}, 1 / 2.5e-5),                       # Babylon's floor is 1e-7: not reached
    ("threejs", 1.0, {"distance": 2.0, "decay": 2.0}, (15 / 16) ** 2),
    ("threejs", 0.05, {"distance": 0.0, "decay": 2.0}, 100.0),   # 1 / max(d^2, 0.01)
])
def test_engine_attenuation_closed_forms(model, d, params, expected):
    from adsref.lights.attenuation import AttenuationModel, factor

    att = AttenuationModel(model, tuple(sorted(params.items())))
    assert float(factor(att, np.array([d]))[0]) == pytest.approx(expected, rel=1e-12)


@pytest.mark.parametrize("falloff,inner,outer,theta,expected", [
    ("gltf", 0.0, 60.0, 30.0, (2 * math.cos(math.radians(30)) - 1) ** 2),    # scale 2, offset -1
    ("babylon", 0.0, 60.0, 30.0, (2 * math.cos(math.radians(30)) - 1) ** 2),
    ("threejs", 0.0, 60.0, 30.0, None),                                      # smoothstep(0.5, 1, cos 30)
    ("blender", 0.0, 60.0, 30.0, None),                                      # blend 1, size 120: the same
    ("gltf", 30.0, 30.0, None, 0.25),           # inner == outer: scale 1/0.001; cd = cos 30 + 0.0005 -> t = 0.5
    ("gltf", 10.0, 40.0, 41.0, 0.0),
])
def test_glTF_cone_falloffs_closed_forms(falloff, inner, outer, theta, expected):
    from adsref.backends.arrays import NUMPY
    from adsref.lights.spot import factor as spot_factor
    from adsref.scene.model import SpotLight

    cd = math.cos(math.radians(30)) + 0.0005 if theta is None else math.cos(math.radians(theta))
    if expected is None:
        t = (cd - 0.5) / 0.5
        expected = t * t * (3 - 2 * t)
    light = SpotLight(inner=inner, outer=outer, falloff=falloff)
    got = spot_factor(NUMPY, np.array([cd]), np.array([math.sqrt(1 - cd * cd)]), light)
    assert float(got[0]) == pytest.approx(expected, rel=1e-9, abs=1e-15)


def test_engine_models_in_toml_and_the_drjit_kernel_takes_them():
    from adsref.backends.drjit_phong import unsupported

    scene = adsref.scene_from_dict({"objects": [{"mesh": "plane"}], "lights": [
        {"type": "spot", "position": [0, 1, 0], "direction": [0, -1, 0], "falloff": "threejs",
         "attenuation": {"model": "filament", "range": 3.0}}]})
    assert scene.lights[0].falloff == "threejs" and scene.lights[0].attenuation.model == "filament"

    class Materials:
        any_texture = False

    class Context:
        materials = Materials()
    assert unsupported(scene, Context()) is None     # the cone and the model are written over ops: the kernel records them


def test_mirroring_node_matrix_keeps_front_faces(tmp_path):
    # a node `matrix` that mirrors x (determinant -1): glTF reverses the winding, so the plane still faces up and
    # the directional light's closed form holds (a kept winding would be culled: a black image)
    def mirror(b):
        b.doc.nodes[0].matrix = [-1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0.25, 0, 0, 1]   # column-major, x shifted
    path = _plane_scene(tmp_path / "m.glb", {"type": "directional"},
                        {"rotation": assets.look_at_rotation([0, 0, 0], [0, -1, 0])}, modify=mirror)
    scene, img = _render(path)
    assert np.min(scene.objects[0].mesh.vertices[:, 0]) == pytest.approx(-1.75)   # -x + 0.25 over [-2, 2]
    np.testing.assert_allclose(img, np.broadcast_to(KD, img.shape), rtol=2e-6)


def test_export_texture_and_orthographic_camera_round_trip(tmp_path):
    from PIL import Image

    rng = np.random.default_rng(3)
    Image.fromarray(rng.integers(0, 256, (6, 5, 3), dtype=np.uint8)).save(tmp_path / "tex.png")
    scene = adsref.scene_from_dict({
        "render": {"width": 64, "height": 48},
        "camera": {"type": "orthographic", "position": [0.3, 3, 0.2], "target": [0, 0, 0], "height": 2.5},
        "objects": [{"mesh": "plane", "size": 2, "material": {"texture": "tex.png", "ambient": [0.5, 0.5, 0.5]}}],
        "lights": [{"type": "directional", "direction": [-0.2, -1, 0.1]}]}, base_dir=tmp_path)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        out = export_gltf(scene, tmp_path / "tex.glb")
    _validate_schema(json.loads(G.GLTF2().load(str(out)).to_json()))
    back = adsref.load_scene(out)
    assert back.camera.type == "orthographic" and back.camera.height == pytest.approx(2.5)
    a, b = adsref.render(scene).rgb, adsref.render(back).rgb
    # the PNG's 8-bit sRGB texels survive exactly (decode, encode, decode); positions are exact in float32
    assert np.max(np.abs(a - b)) < 1e-6


def test_vertex_colours_warn(tmp_path):
    def colours(b):
        b.doc.meshes[0].primitives[0].attributes.COLOR_0 = b.accessor(np.ones((4, 3)) * 0.5)
    path = _plane_scene(tmp_path / "c.glb", {"type": "point"}, {"translation": [0, 1, 0]}, modify=colours)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        adsref.load_scene(path)
    assert [str(w.message).count("COLOR_0") for w in caught] == [1]


def test_percent_encoded_uris_name_files_with_spaces(tmp_path):
    """glTF ``uri``s are URI references (RFC 3986): ``my%20data.bin`` names the file ``my data.bin``, for buffers
    and for images.  The exported textured scene, its buffer and texture moved out to such files, renders as the
    embedded one does (before: "cannot read glTF meshes: FileNotFoundError: my%20data.bin")."""
    import base64

    from PIL import Image

    rng = np.random.default_rng(5)
    Image.fromarray(rng.integers(0, 256, (4, 7, 3), dtype=np.uint8)).save(tmp_path / "tex.png")
    scene = adsref.scene_from_dict({
        "render": {"width": 40, "height": 30},
        "camera": {"position": [0.3, 3, 0.2], "target": [0, 0, 0]},
        "objects": [{"mesh": "plane", "size": 2, "material": {"texture": "tex.png"}}],
        "lights": [{"type": "directional", "direction": [-0.2, -1, 0.1]}]}, base_dir=tmp_path)
    embedded = export_gltf(scene, tmp_path / "embedded.gltf")
    doc = G.GLTF2().load(str(embedded))
    blob = base64.b64decode(doc.buffers[0].uri.split("base64,", 1)[1])
    (tmp_path / "my data.bin").write_bytes(blob)
    doc.buffers[0].uri = "my%20data.bin"
    for image in doc.images:                  # the texture out of its buffer view, into a file of its own
        if image.bufferView is not None:
            view = doc.bufferViews[image.bufferView]
            start = view.byteOffset or 0
            (tmp_path / "my tex #1.png").write_bytes(blob[start:start + view.byteLength])
            image.bufferView, image.mimeType, image.uri = None, None, "my%20tex%20%231.png"
    assert doc.images, "the export put the texture in an image"
    doc.save(str(tmp_path / "spaced.gltf"))
    a = adsref.render(adsref.load_scene(embedded)).rgb
    b = adsref.render(adsref.load_scene(tmp_path / "spaced.gltf")).rgb
    np.testing.assert_array_equal(a, b)
    assert b.max() > 0.05                     # the texture was read (a missing one would fail the load or be flat)
