"""``adsref export`` for an engine reading: the file that reading (and so the engine it transcribes) reads back with
the same lights.  Round trips through every reading of :data:`adsref.scene.gltf.LIGHT_READINGS`, and the three
bugs of the issue, each derived by hand and shown gone."""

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
from adsref.lights.attenuation import AttenuationModel, factor
from adsref.scene import bundled
from adsref.scene.attenuation import MODEL_PARAMS
from adsref.scene.gltf import LIGHT_READINGS

_spec = importlib.util.spec_from_file_location("make_assets", bundled.data_dir() / "gltf" / "make_assets.py")
assets = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(assets)


def _tinted(path: Path) -> Path:
    """Lights whose colour is not white (the exporter renormalizes it), with and without range, and a black one:
    a point (colour 0.5, intensity 2, no range), a spot (no range, tinted), a spot with range, a black point and a
    tinted sun, over a plane."""
    b = assets.Builder()
    floor = b.node(mesh=b.mesh(assets.plane(4.0, 1), b.material([0.6, 0.6, 0.6], "floor"), "floor"), name="floor")
    b.lights([{"type": "point", "color": [0.5, 0.5, 0.5], "intensity": 2.0},
              {"type": "spot", "color": [0.2, 0.9, 0.4], "intensity": 5.0,
               "spot": {"innerConeAngle": 0.1, "outerConeAngle": 0.7}},
              {"type": "spot", "color": [1.0, 0.3, 0.6], "intensity": 1.5, "range": 2.5, "spot": {}},
              {"type": "point", "color": [0.3, 0.3, 0.3], "intensity": 0.0},
              {"type": "directional", "color": [0.9, 0.8, 0.1], "intensity": 0.4}])
    lamps = [b.node(extensions={"KHR_lights_punctual": {"light": i}}, name=f"l{i}", translation=[0.3 * i, 1.5, 0.1],
                    rotation=assets.look_at_rotation([0.3 * i, 1.5, 0.1], [0.0, 0.0, 0.0])) for i in range(5)]
    b.save(path, [floor, *lamps])
    return path


def _sources(tmp_path) -> dict[str, Path]:
    return {"spot": bundled.path("spot"), "point_lights": bundled.path("point_lights"),
            "directional": bundled.path("directional"), "tinted": _tinted(tmp_path / "tinted.glb")}


def _att(att) -> tuple:
    """An attenuation with its defaults filled in, independently of the exporter's comparison."""
    if isinstance(att, AttenuationModel):
        return att.model, {k: d for k, (d, _, _) in MODEL_PARAMS[att.model].items()} | dict(att.params)
    return "list", dict(enumerate(att))


def assert_same_lights(a, b) -> None:
    """The same lights to float precision: type, position, direction, colour x intensity, the attenuation model and
    its parameters, the cone and its curve (relative 1e-12; the quaternions' round trip moves unit directions 1e-16).
    Area lights (kept in extras.adsref) compare as their fields."""
    assert [l.type for l in a] == [l.type for l in b]
    for la, lb in zip(a, b):
        np.testing.assert_allclose(lb.color, la.color, rtol=1e-12, atol=0)
        for key in ("position", "direction"):
            if hasattr(la, key):
                u, v = np.asarray(getattr(la, key), float), np.asarray(getattr(lb, key), float)
                if key == "direction":          # glTF keeps the axis, not its length
                    u, v = u / np.linalg.norm(u), v / np.linalg.norm(v)
                np.testing.assert_allclose(v, u, rtol=0, atol=1e-12)
        if la.type in ("area", "rectangle"):
            assert la == lb
            continue
        if la.type == "directional":
            continue
        (ma, pa), (mb, pb) = _att(la.attenuation), _att(lb.attenuation)
        assert ma == mb and pa.keys() == pb.keys()
        assert all(math.isclose(pa[k], pb[k], rel_tol=1e-12) for k in pa), (pa, pb)
        if la.type == "spot":
            assert lb.falloff == la.falloff and lb.exponent == la.exponent
            assert lb.inner == pytest.approx(la.inner, rel=1e-12) and lb.outer == pytest.approx(la.outer, rel=1e-12)


@pytest.mark.parametrize("reading", LIGHT_READINGS)
@pytest.mark.parametrize("source", ["spot", "point_lights", "directional", "tinted"])
def test_round_trip_through_each_reading_is_exact(tmp_path, reading, source):
    """load with reading R -> export for R -> load with R: the same lights, and no warning (a glTF file read with R
    holds nothing R cannot write back); the file needs no extras.adsref on its lights, which engines ignore."""
    src = adsref.load_scene(_sources(tmp_path)[source], lights=reading)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        out = export_gltf(src, tmp_path / f"{source}.glb", lights=reading)
        back = adsref.load_scene(out, lights=reading)
    assert_same_lights(src.lights, back.lights)
    tree = json.loads(G.GLTF2().load(str(out)).to_json())
    assert all("extras" not in l for l in tree["extensions"]["KHR_lights_punctual"]["lights"])


def _strip_range(path: Path, out: Path) -> Path:
    """The file as the exporter wrote it before: the same lights without ``range``."""
    doc = G.GLTF2().load(str(path))
    for light in doc.extensions["KHR_lights_punctual"]["lights"]:
        light.pop("range", None)
    doc.save_binary(str(out))
    return out


def test_threejs_window_is_written_as_range(tmp_path):
    """spot.glb (range R = 6) read as three.js: attenuation 1/max(d^2, 0.01) times the squared window
    (1 - (d/R)^4)^2.  At d = 0.75 R: (1 - 0.75^4)^2 = (1 - 0.31640625)^2 = 0.4673, so a file without range (what
    three.js's GLTFLoader then reads as distance 0: no window) is 1 / 0.4673 = 2.14 times too bright there.  The
    export now writes range 6, which three.js reads as distance 6: the same attenuation."""
    src = adsref.load_scene(bundled.path("spot"), lights="threejs")
    out = export_gltf(src, tmp_path / "spot.glb", lights="threejs")
    light = G.GLTF2().load(str(out)).extensions["KHR_lights_punctual"]["lights"][0]
    assert light["range"] == 6.0
    d = np.array([0.75 * 6.0])
    before = adsref.load_scene(_strip_range(out, tmp_path / "old.glb"), lights="threejs").lights[0].attenuation
    now = adsref.load_scene(out, lights="threejs").lights[0].attenuation
    ratio_before = float(factor(before, d)[0] / factor(src.lights[0].attenuation, d)[0])
    assert ratio_before == pytest.approx(1 / (1 - 0.75 ** 4) ** 2, rel=1e-12) == pytest.approx(2.14, abs=5e-3)
    assert float(factor(now, d)[0]) == pytest.approx(float(factor(src.lights[0].attenuation, d)[0]), rel=1e-15)


def test_filament_radius_survives_colour_renormalization(tmp_path):
    """A point light of colour 0.5 and intensity 2 without range.  The export renormalizes the colour (intensity =
    max(colour x I) = 1, colour 1).  Under gltfio's intensity rule (I / 0.05)^(1/4) (gltfio after PR #10327) that
    alone would move the radius from 40^(1/4) = 2.515 to 20^(1/4) = 2.115: at d = 1.5 a window
    (1 - 1.5^4 / 20)^2 = 0.5578 instead of (1 - 1.5^4 / 40)^2 = 0.7629, 27 % darker.  The release adsref runs (npm
    filament 1.53.4) gives every range-less light 10 m, measured on its images, so the light read back keeps its
    radius: (1 - 1.5^4 / 10^4)^2 = 0.98990 at d = 1.5, before and after."""
    src = adsref.load_scene(_tinted(tmp_path / "tinted.glb"), lights="filament")
    assert src.lights[0].attenuation.get("range") == 10.0
    out = export_gltf(src, tmp_path / "out.glb", lights="filament")
    light = G.GLTF2().load(str(out)).extensions["KHR_lights_punctual"]["lights"][0]
    assert (light["intensity"], light["color"]) == (1.0, [1.0, 1.0, 1.0])
    assert light.get("range", 10.0) == 10.0           # none needed: the reading's radius is the engine's default
    d = np.array([1.5])
    back = adsref.load_scene(out, lights="filament").lights[0].attenuation
    window = (1 - 1.5 ** 4 / 10 ** 4) ** 2
    assert float(factor(back, d)[0]) == pytest.approx(window / 1.5 ** 2, rel=1e-12)
    assert float(factor(back, d)[0]) == pytest.approx(float(factor(src.lights[0].attenuation, d)[0]), rel=1e-15)


def test_blender_intensity_is_not_divided_twice(tmp_path):
    """Blender's importer (glTF-Blender-IO blender/imp/light.py, PBR_WATTS_TO_LUMENS = 683) gives a point or spot
    W = cd 4 pi / 683, radiated as W / (4 pi) per sr: the blender reading's colour is cd / 683.  Written as it is,
    that colour was read back as cd / 683^2.  The export now writes cd = colour x 683: spot.glb's intensity 3."""
    src = adsref.load_scene(bundled.path("spot"), lights="blender")
    assert max(src.lights[0].color) == pytest.approx(3.0 / 683, rel=1e-15)
    out = export_gltf(src, tmp_path / "out.glb", lights="blender")
    light = G.GLTF2().load(str(out)).extensions["KHR_lights_punctual"]["lights"][0]
    assert light["intensity"] == pytest.approx(3.0, rel=1e-15)
    watts = light["intensity"] * 4 * math.pi / 683                 # the importer's calc_energy_pointlike
    assert watts / (4 * math.pi) == pytest.approx(max(src.lights[0].color), rel=1e-15)
    back = adsref.load_scene(out, lights="blender")
    np.testing.assert_allclose(back.lights[0].color, src.lights[0].color, rtol=1e-15)


def test_what_a_reading_cannot_express_warns_and_stays_in_extras(tmp_path):
    """showcase.toml for three.js: its inverse-square point light has no three.js form (three.js clamps
    1/max(d^2, 0.01)), its linear_angle spot no three.js curve: one warning each, the adsref form in the light's
    extras.adsref, which the gltf reading applies and the threejs reading (like three.js) ignores."""
    src = adsref.load_scene(bundled.path("showcase"))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        out = export_gltf(src, tmp_path / "showcase.glb", lights="threejs")
    msgs = [str(w.message) for w in caught]
    assert sum("for the threejs reading" in m and "attenuation" in m for m in msgs) == sum(
        l.type in ("point", "spot") for l in src.lights)
    assert sum("spot falloff 'linear_angle' for the threejs reading" in m for m in msgs) == 1
    own = adsref.load_scene(out)
    assert_same_lights(src.lights, own.lights)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        engine = adsref.load_scene(out, lights="threejs")
    point = next(l for l in engine.lights if l.type == "point")
    assert point.attenuation == AttenuationModel("threejs", (("decay", 2.0), ("distance", 0.0)))


def test_cli_export_writes_for_its_reading(tmp_path, capsys):
    # adsref export --lights threejs: the reading loads the scene and the file is written for it (range 6)
    out = tmp_path / "spot.gltf"
    assert cli.main(["export", "spot", "--lights", "threejs", "-o", str(out), ]) == 0
    assert json.loads(out.read_text())["extensions"]["KHR_lights_punctual"]["lights"][0]["range"] == 6.0
