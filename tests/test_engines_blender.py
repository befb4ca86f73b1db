"""Blender's Cycles and EEVEE (the ``bpy`` wheel, in a separate process) against closed forms written here from
Blender's sources, against adsref's readings ``cycles`` and ``eevee`` and against Mitsuba; the ``eevee`` reading's
influence radius and window by hand.  Renders skip with the reason where ``bpy`` is not installed."""

from __future__ import annotations

import dataclasses
import importlib.util
import math
from pathlib import Path

import numpy as np
import pygltflib as G
import pytest

import adsref
from adsref.engines import EngineError, EngineUnavailable, availability, render_engine
from adsref.engines import blender
from adsref.lights.attenuation import factor
from adsref.report.check import check_image
from adsref.report import metrics as M
from adsref.scene import bundled
from adsref.scene.attenuation import AttenuationModel
from adsref.scene.gltf import eevee_influence_radius

_spec = importlib.util.spec_from_file_location("make_assets", bundled.data_dir() / "gltf" / "make_assets.py")
assets = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(assets)

GLTF = bundled.data_dir() / "gltf"
needs_bpy = pytest.mark.skipif(availability("cycles") is not None,
                               reason=f"Blender is not available: {availability('cycles')}")

KD = np.array([0.6, 0.5, 0.4])
N = 48                  # image side
MAG = 1.5               # orthographic half-height: the image spans [-1.5, 1.5] in x and z
POINT = {"pos": np.array([-0.75, 0.5, 0.0]), "cd": 30.0, "color": np.array([1.0, 0.8, 0.6])}
SPOT = {"pos": np.array([0.75, 1.0, 0.0]), "cd": 200.0, "color": np.array([0.7, 0.8, 1.0]),
        "inner": math.radians(15.0), "outer": math.radians(30.0)}


def _sized(scene, width, height):
    return dataclasses.replace(scene, render=dataclasses.replace(scene.render, width=width, height=height))


def _two_lights(path: Path) -> Path:
    """A 3 x 3 plane (normal +y, kd = KD) seen from straight above by an orthographic camera; a point light and a
    spot pointing down, bright enough that EEVEE's influence radius falls inside the view."""
    b = assets.Builder()
    floor = b.node(mesh=b.mesh(assets.plane(2 * MAG, 1), b.material(KD, "plane"), "plane"), name="plane")
    b.lights([{"type": "point", "color": POINT["color"].tolist(), "intensity": POINT["cd"], "name": "point"},
              {"type": "spot", "color": SPOT["color"].tolist(), "intensity": SPOT["cd"], "name": "spot",
               "spot": {"innerConeAngle": SPOT["inner"], "outerConeAngle": SPOT["outer"]}}])
    point = b.node(extensions={"KHR_lights_punctual": {"light": 0}}, translation=POINT["pos"].tolist(), name="point")
    spot = b.node(extensions={"KHR_lights_punctual": {"light": 1}}, translation=SPOT["pos"].tolist(), name="spot",
                  rotation=assets.look_at_rotation(SPOT["pos"], SPOT["pos"] - [0.0, 1.0, 0.0]))
    b.doc.cameras.append(G.Camera(type="orthographic", orthographic=G.Orthographic(xmag=MAG, ymag=MAG, znear=0.1,
                                                                                   zfar=10.0)))
    cam = b.node(camera=0, translation=[0.0, 5.0, 0.0], rotation=assets.look_at_rotation([0, 5, 0], [0, 0, 0]))
    b.save(path, [floor, point, spot, cam])
    return path


def _closed_form(windowed: bool) -> np.ndarray:
    """Blender's pixels (N, N, 3) of :func:`_two_lights`, from its sources, independently of adsref.lights: the
    importer gives W = cd 4 pi / 683, radiated as W / (4 pi) per sr, so radiance ``kd / pi * color * cd / 683 *
    cos_i / d^2``, times the spot's ``smoothstep((cos - cos(outer)) / ((1 - cos(outer)) (1 - inner/outer)))``
    (spot_size = 2 outer, blend = 1 - inner/outer) and, in EEVEE (``windowed``), ``saturate(1 - (d^2/R^2)^2)^2``
    with ``R = sqrt(max(color) W / 100 / 0.01)`` (eevee_light.cc, eevee_light_lib.glsl)."""
    c = (2 * (np.arange(N) + 0.5) / N - 1) * MAG
    x, z = np.meshgrid(c, c)                  # the camera's +Y is -z: row i is z = c[i], column j x = c[j]
    P = np.stack([x, np.zeros_like(x), z], -1)
    out = np.zeros((N, N, 3))
    for light, cone in ((POINT, False), (SPOT, True)):
        v = light["pos"] - P
        d = np.linalg.norm(v, axis=-1)
        cos_i = v[..., 1] / d
        f = cos_i / d ** 2
        if cone:
            co, blend = math.cos(light["outer"]), 1 - light["inner"] / light["outer"]
            t = np.clip((cos_i - co) / ((1 - co) * blend), 0, 1)   # the spot points down: cos to its axis = cos_i
            f = f * t * t * (3 - 2 * t)
        if windowed:
            R = math.sqrt(max(light["color"]) * light["cd"] * 4 * math.pi / 683 / 100 / 0.01)
            f = f * np.clip(1 - (d ** 2 / R ** 2) ** 2, 0, 1) ** 2
        out += (KD / math.pi * light["color"] * light["cd"] / 683)[None, None] * f[..., None]
    return out


def _median_rel(image, ref, lit) -> float:
    return float(np.median(M.relative_error(image, ref)[lit]))


# --- the readings, by hand (no Blender needed) ------------------------------------------------------------------

def test_eevee_influence_radius_by_hand():
    """R = sqrt(max(rgb) W / 100 / threshold), W = cd 4 pi / 683: 0.25 cd -> W = 3.14159 / 683 = 0.0045997 W,
    R = sqrt(0.0045997 / 100 / 0.01) = 0.067821 m; 100 cd -> W = 1.83988 W, R = 1.35642 m; a colour's brightest
    channel scales W (0.5 -> R / sqrt 2)."""
    assert eevee_influence_radius(0.25) == pytest.approx(0.067821, abs=1e-6)
    assert eevee_influence_radius(100.0) == pytest.approx(1.35642, abs=1e-5)
    assert eevee_influence_radius(100.0, (0.5, 0.2, 0.1)) == pytest.approx(1.35642 / math.sqrt(2), abs=1e-5)
    lights = adsref.load_scene(GLTF / "point_lights.glb", lights="eevee").lights
    assert all(l.attenuation == AttenuationModel("eevee", (("radius", pytest.approx(0.067821, abs=1e-6)),))
               for l in lights)        # range (four of the lights have one) is not imported by Blender


def test_eevee_window_at_a_few_distances_by_hand():
    """``saturate(1 - (d^2/R^2)^2)^2 / d^2``: at d = R/2, (1 - 1/16)^2 / d^2 = 0.87890625 / d^2; at d = R/sqrt 2,
    (1 - 1/4)^2 = 0.5625; at R and beyond, 0; R = 2 here."""
    att = AttenuationModel("eevee", (("radius", 2.0),))
    d = np.array([1.0, math.sqrt(2.0), 2.0, 3.0])
    np.testing.assert_allclose(factor(att, d), [0.87890625, 0.5625 / 2.0, 0.0, 0.0], rtol=1e-12, atol=0)


def test_blender_is_an_alias_of_cycles():
    """``--lights blender`` and ``--lights cycles`` read every bundled glTF scene into the same lights and image."""
    for name in ("spot", "point_lights", "directional"):
        a, b = (adsref.load_scene(GLTF / f"{name}.glb", lights=r) for r in ("blender", "cycles"))
        assert a.lights == b.lights
    np.testing.assert_array_equal(adsref.render(a).rgb, adsref.render(b).rgb)


def test_eevee_reading_is_cycles_times_the_window(tmp_path):
    """adsref's two readings of :func:`_two_lights` against the closed forms written here: ``cycles`` without a
    window, ``eevee`` with it (both divided by pi with ``--convention radiance``)."""
    path = _two_lights(tmp_path / "two.glb")
    for reading, windowed in (("cycles", False), ("eevee", True)):
        img = adsref.render(_sized(adsref.load_scene(path, lights=reading), N, N)).rgb / math.pi
        np.testing.assert_allclose(img, _closed_form(windowed), rtol=2e-4, atol=1e-9)


def test_unavailable_interpreter_is_a_reason(monkeypatch):
    """An ADSREF_BLENDER_PYTHON that does not exist makes both engines unavailable with that reason, no
    traceback: :func:`render_engine` raises EngineUnavailable before any work."""
    monkeypatch.setenv("ADSREF_BLENDER_PYTHON", "/nonexistent/python3")
    reason = availability("eevee")
    assert reason is not None and "/nonexistent/python3" in reason
    with pytest.raises(EngineUnavailable, match="ADSREF_BLENDER_PYTHON"):
        render_engine("cycles", GLTF / "spot.glb", width=8, height=6)


# --- Cycles -----------------------------------------------------------------------------------------------------

@needs_bpy
def test_cycles_spot_passes_check_with_its_reading():
    """spot.glb through the registry at 96 x 72 (the default samples): Cycles against adsref's ``cycles`` reading (diffuse, divided by
    pi) within 1e-2 median relative error on interior pixels; against ``gltf`` (the range window, the squared
    ramp, no 683) it fails."""
    r = render_engine("cycles", GLTF / "spot.glb", width=96, height=72)      # one light: one sample
    assert r.engine == "cycles" and r.version.startswith("Blender 4.5") and r.rgb.shape == (72, 96, 3)
    assert r.rgb.dtype == np.float32 and r.encoding == "float"
    for reading, passes in (("cycles", True), ("gltf", False)):
        scene = _sized(adsref.load_scene(GLTF / "spot.glb", lights=reading), 96, 72)
        res = check_image(r.rgb, scene, mask="interior", convention="radiance", median=1e-2)
        assert res.passed is passes, (reading, res.summary())
    lit_rel = M.relative_error(res.image, res.reference)[res.mask & (res.reference.sum(-1) > 1e-3)]
    assert lit_rel.size > 100 and np.median(lit_rel) > 0.99    # gltf's reading: 683 times brighter where lit


@needs_bpy
def test_cycles_specular_keeps_the_principled_bsdf(tmp_path):
    """spot.glb with a glossy material (roughnessFactor 0.2): ``specular`` renders Blender's Principled BSDF, whose
    highlight the Diffuse BSDF of the default lacks (one light, one sample: both images exact, no noise)."""
    doc = G.GLTF2().load(str(GLTF / "spot.glb"))
    doc.materials[0].pbrMetallicRoughness.roughnessFactor = 0.2
    doc.save_binary(str(tmp_path / "glossy.glb"))
    diffuse = render_engine("cycles", tmp_path / "glossy.glb", width=64, height=48, spp=1)
    spec = render_engine("cycles", tmp_path / "glossy.glb", width=64, height=48, spp=1, specular=True)
    assert any("diffuse only" in n for n in diffuse.notes) and not any("diffuse only" in n for n in spec.notes)
    lit = diffuse.rgb.sum(-1) > 1e-3 * diffuse.rgb.sum(-1).max()
    ratio = spec.rgb.sum(-1)[lit] / diffuse.rgb.sum(-1)[lit]
    assert ratio.max() > 1.5                                  # the highlight (2.9 measured)


@needs_bpy
def test_cycles_point_lights_passes_check_and_agrees_with_mitsuba():
    """point_lights.glb (eight lights: Cycles' only noise is choosing one per sample) at 96 x 48, 64 spp:
    within 1e-2 of the ``cycles`` reading, and of Mitsuba's render of the same scene (per light, divided by pi:
    adsref's harness gives ``kd E``): two physically based renderers agree to Cycles' noise."""
    from adsref.harness.mitsuba import render_mitsuba

    rgb, version, seconds, notes = blender.run_job(GLTF / "point_lights.glb", 96, 48, 64, False, "cycles")
    scene = _sized(adsref.load_scene(GLTF / "point_lights.glb", lights="cycles"), 96, 48)
    res = check_image(rgb, scene, mask="interior", convention="radiance", median=1e-2)
    assert res.passed, res.summary()
    mit = render_mitsuba(scene, spp=16, specular=False, quiet=True).rgb / math.pi
    interior = M.interior_mask(adsref.render(scene))
    assert _median_rel(rgb, mit, interior) < 1e-2


@needs_bpy
def test_cycles_two_lights_closed_form(tmp_path):
    """:func:`_two_lights` in Cycles: the closed form without a window (median 1e-2 over lit pixels), far from
    the windowed one."""
    rgb, *_ = blender.run_job(_two_lights(tmp_path / "two.glb"), N, N, 64, False, "cycles")
    lit = _closed_form(False).sum(-1) > 1e-6
    assert _median_rel(rgb, _closed_form(False), lit) < 1e-2
    assert _median_rel(rgb, _closed_form(True), lit) > 0.1


@needs_bpy
def test_cycles_shadows_follow_the_scene(tmp_path):
    """directional.glb (a ball on a floor) with ``extras.adsref.render.shadows = "exact"``: Blender's lights cast
    shadows, so Cycles matches adsref's exact shadows and not its unshadowed image in the ball's shadow."""
    doc = G.GLTF2().load(str(GLTF / "directional.glb"))
    doc.extras = {"adsref": {"render": {"shadows": "exact"}}}
    doc.save_binary(str(tmp_path / "shadows.glb"))
    assert blender.scene_facts(tmp_path / "shadows.glb")[0] is True
    assert blender.scene_facts(GLTF / "directional.glb")[0] is False
    assert blender.scene_facts(GLTF / "point_lights.glb")[2] == 8
    r = render_engine("cycles", tmp_path / "shadows.glb", width=80, height=60, spp=1)
    shadowed = _sized(adsref.load_scene(tmp_path / "shadows.glb", lights="cycles"), 80, 60)
    res = check_image(r.rgb, shadowed, mask="interior", convention="radiance", median=1e-2, p99=1e-2)
    assert res.passed, res.summary()
    plain = dataclasses.replace(shadowed, render=dataclasses.replace(shadowed.render, shadows="none"))
    assert not check_image(r.rgb, plain, mask="interior", convention="radiance", p99=1e-2).passed


@needs_bpy
def test_cycles_file_without_camera_gets_adsrefs(tmp_path):
    """directional.glb without its camera: adsref fits one to the meshes, and Blender renders through the same
    one (given by the job), so the check passes."""
    doc = G.GLTF2().load(str(GLTF / "directional.glb"))
    for node in doc.nodes:
        node.camera = None
    doc.cameras = []
    doc.save_binary(str(tmp_path / "nocam.glb"))
    r = render_engine("cycles", tmp_path / "nocam.glb", width=64, height=48, spp=1)
    assert any("fitted camera" in n for n in r.notes)
    scene = _sized(adsref.load_scene(tmp_path / "nocam.glb", lights="cycles"), 64, 48)
    assert check_image(r.rgb, scene, mask="interior", convention="radiance", median=1e-2).passed


@needs_bpy
def test_blender_failure_is_one_line(tmp_path):
    """A file Blender's importer rejects is an EngineError naming the reason, not a traceback."""
    bad = tmp_path / "bad.glb"
    bad.write_bytes(b"glTF\x02\x00\x00\x00garbage")
    with pytest.raises(EngineError) as err:
        blender.run_job(bad, 8, 6, 1, False, "cycles")
    assert "\n" not in str(err.value) and "Traceback" not in str(err.value)


# --- EEVEE: one small render (its shaders compile on the CPU) ---------------------------------------------------

@needs_bpy
@pytest.mark.eevee
def test_eevee_two_lights_window_and_reading(tmp_path):
    """:func:`_two_lights` in EEVEE (headless, software GL): the closed form with the influence window (median
    1e-2 over lit pixels; zero beyond R), not the one without; ``check --lights eevee`` passes, ``cycles``
    fails."""
    path = _two_lights(tmp_path / "two.glb")
    r = render_engine("eevee", path, width=N, height=N, spp=1)
    assert r.engine == "eevee" and r.rgb.shape == (N, N, 3)
    lit = _closed_form(True).sum(-1) > 1e-6
    assert _median_rel(r.rgb, _closed_form(True), lit) < 1e-2
    assert _median_rel(r.rgb, _closed_form(False), lit) > 0.1
    beyond = (_closed_form(False).sum(-1) > 1e-4) & ~lit        # lit by inverse square, outside every window
    assert beyond.sum() > 50 and r.rgb[beyond].max() < 1e-6
    for reading, passes in (("eevee", True), ("cycles", False)):
        scene = _sized(adsref.load_scene(path, lights=reading), N, N)
        assert check_image(r.rgb, scene, mask="interior", convention="radiance", median=1e-2).passed is passes
