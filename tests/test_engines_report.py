"""``adsref engines SCENE --out DIR``: every engine against its reading and against physics, engines.json (the
``engines`` schema) and the page; engines that cannot start are rows with their reason.  The physical reference
(Mitsuba's spot with the extension's cone as its emission texture) against values derived by hand and against
adsref's render of the same light.  Small images (64 x 48); the engine part skips where three.js cannot run."""

from __future__ import annotations

import copy
import dataclasses
import json
import math

import jsonschema
import numpy as np
import pytest

from adsref import cli, schemas
from adsref.engines import availability
from adsref.engines.lineup import parse_engines, run_lineup
from adsref.engines.report import write_report
from adsref.errors import SceneError

W, H = 64, 48
ENGINES = ("threejs", "babylon", "khronos")


@pytest.fixture(scope="module")
def unavailable(tmp_path_factory):
    """A run where no web engine can start: ``ADSREF_NODE_MODULES`` names an empty folder (no npm packages)."""
    empty = tmp_path_factory.mktemp("no_node_modules")
    out = tmp_path_factory.mktemp("engines")
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("ADSREF_NODE_MODULES", str(empty))
        lineup = run_lineup("spot", out, ENGINES, width=W, height=H, spp=4, variant="scalar_rgb")
        write_report(lineup, out)
    return lineup, out


def test_unknown_engine_is_refused_before_any_work(tmp_path, capsys):
    with pytest.raises(SceneError, match="unknown engine 'nope'.*threejs, babylon"):
        parse_engines("threejs,nope")
    assert parse_engines("khronos, threejs,khronos") == ("khronos", "threejs")
    out = tmp_path / "report"
    assert cli.main(["engines", "spot", "--out", str(out), "--engines", "nope"]) == 2
    assert "unknown engine 'nope'" in capsys.readouterr().err and not out.exists()


def test_engines_that_cannot_start_are_rows_with_their_reason(unavailable):
    """Every engine asked for is a row, in order; one whose npm packages are missing says so, with the command
    that installs them; its reading is still measured against physics."""
    lineup, out = unavailable
    rows = {r.engine: r for r in lineup.rows}
    assert [r.engine for r in lineup.rows] == list(ENGINES)
    assert "npm packages not installed" in rows["threejs"].error and "npm ci" in rows["threejs"].error
    for r in lineup.rows:
        assert r.error.startswith("unavailable: ") and r.image is None and r.vs_reading is None
        assert r.reading_vs_physics["pixels"] > 0
    assert not (out / "threejs.exr").exists() and (out / "physics.exr").is_file()


def test_extension_reading_against_physics_is_the_range_window(unavailable):
    """spot.glb: a spot 2 m above the floor, range 6 m, cone 15/30 degrees.  The extension's reading (Khronos'
    viewer) differs from physics only by its window ``1 - (d/6)^4``: d runs from 2 m (straight below) to
    2 / cos 30 deg = 2.309 m (the cone's edge on the floor), so the light it puts on the floor is between
    ``1 - (2.309/6)^4 = 0.9781`` and ``1 - (2/6)^4 = 0.9877`` of physics (the pixel filter aside)."""
    lineup, _ = unavailable
    ratio = lineup.row("khronos").reading_vs_physics["power_ratio"]
    lo, hi = 1 - (2 / math.cos(math.radians(30)) / 6) ** 4, 1 - (2 / 6) ** 4
    assert lo - 2e-3 < ratio < hi + 2e-3


def _documented(schema, node, data, path=""):
    """Keys of ``data`` the schema does not describe."""
    while "$ref" in node:
        node = schema["$defs"][node["$ref"].rsplit("/", 1)[1]] | {k: v for k, v in node.items() if k != "$ref"}
    out = []
    if isinstance(data, dict):
        props = node.get("properties", {})
        for k, v in data.items():
            sub = props.get(k, node.get("additionalProperties"))
            out += [f"{path}/{k}"] if not isinstance(sub, dict) else _documented(schema, sub, v, f"{path}/{k}")
    elif isinstance(data, list) and isinstance(node.get("items"), dict):
        for i, v in enumerate(data):
            out += _documented(schema, node["items"], v, f"{path}/{i}")
    return out


def test_engines_json_validates_and_mutations_fail(unavailable):
    _, out = unavailable
    data = json.loads((out / "engines.json").read_text())
    schemas.validate("engines", data)
    assert data["schema_version"] == schemas.SCHEMA_VERSIONS["engines"]
    assert _documented(schemas.load("engines"), schemas.load("engines"), data) == []
    assert data["physics"]["variant"] == "scalar_rgb" and data["physics"]["seconds"] > 0
    assert [e["engine"] for e in data["engines"]] == list(ENGINES)
    for mutate in (lambda d: d.pop("engines"), lambda d: d["engines"][0].pop("error"),
                   lambda d: d["engines"][0].update(engine="unity"), lambda d: d.update(schema_version=2),
                   lambda d: d["engines"][0]["reading_vs_physics"].update(rmse="0.1"),
                   lambda d: d["physics"].pop("variant"), lambda d: d["engines"][0].update(seconds=-1)):
        bad = copy.deepcopy(data)
        mutate(bad)
        with pytest.raises(jsonschema.ValidationError):
            schemas.validate("engines", bad)


def test_page_names_every_engine_its_reason_and_the_cross_check(unavailable):
    lineup, out = unavailable
    page = (out / "index.html").read_text()
    for r in lineup.rows:
        assert r.engine in page and r.error.split(":")[0] in page
    assert "Cycles was not asked for" in page and "physics.png" in page
    for reading in ("threejs", "babylon", "gltf"):
        assert f"reading_{reading}.png" in page and (out / f"reading_{reading}.png").is_file()


def test_toml_scene_is_exported_without_adsref_light_extras(tmp_path):
    """showcase.toml's area light, ambient light and linear_angle spot falloff live in extras.adsref, which no
    engine reads: the shared file leaves them out, so every reading sees the engines' three KHR lights, the spot
    with the extension's cone."""
    from adsref import load_scene
    from adsref.engines.scenefile import engine_file

    ef = engine_file("showcase", tmp_path)
    assert ef.written and ef.path == tmp_path / "scene.glb"
    scene = load_scene(ef.path)
    assert [l.type for l in scene.lights] == ["point", "spot", "directional"]
    assert scene.lights[1].falloff == "gltf" and scene.ambient == (0.0, 0.0, 0.0)
    assert any("extras.adsref.lights" in n and "extras.adsref.ambient" in n for n in ef.notes)
    kept = engine_file("point_lights", tmp_path / "other")       # no adsref light extras: the file as it is
    assert not kept.written and kept.path.name == "point_lights.glb"
    import warnings

    from adsref.export.gltf import export_gltf

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")                           # the export's own notes on those extras
        export_gltf(load_scene("showcase"), tmp_path / "showcase.gltf")
    (tmp_path / "copy").mkdir()
    copy = engine_file(tmp_path / "showcase.gltf", tmp_path / "copy")  # an exported .gltf: a GLB copy without them
    assert copy.written and copy.path == tmp_path / "copy" / "scene.glb"
    assert [l.type for l in load_scene(copy.path).lights] == ["point", "spot", "directional"]


def test_spot_profile_texture_error_is_within_the_kink_bound():
    """At the inner cone edge the ramp f = t^2 has a kink; bilinear interpolation between texel centres errs
    by at most |f'| h / 4 there.  In the texture's plane x = tan(theta): d cos(theta)/dx = -sin(theta)
    cos^2(theta), so |f'| = 2 sin(i) cos^2(i) / (cos i - cos o) = 4.834 for spot.glb's 15/30 cone, with
    h = 2 tan(30 deg) / 1024 = 1.128e-3: at most 1.363e-3."""
    from adsref import load_scene
    from adsref.harness.spot_profile import profile_error

    light = load_scene("spot").lights[0]
    i, o = math.radians(15), math.radians(30)
    bound = 2 * math.sin(i) * math.cos(i) ** 2 / (math.cos(i) - math.cos(o)) * 2 * math.tan(o) / 1024 / 4
    assert 0 < profile_error(light) <= bound * 1.01


def test_mitsuba_with_the_profile_is_adsref_with_the_same_light():
    """Mitsuba's spot carrying the extension's cone and adsref's render of the same light without its range
    window (inverse square, the same ramp): two renderers, one light, agreeing to the pixel filter on the lit
    interior of the floor (median relative error below 2e-3: 1.1e-3 measured at 128 x 96 and 16 spp, Mitsuba's box
    filter against adsref's pixel centres)."""
    from adsref import load_scene, render
    from adsref.engines.physics import render_physics
    from adsref.engines.scenefile import diffuse_scene
    from adsref.report.metrics import interior_mask, relative_error

    scene = diffuse_scene(load_scene("spot"), W * 2, H * 2)
    light = dataclasses.replace(scene.lights[0], attenuation=(0.0, 0.0, 1.0))
    scene = dataclasses.replace(scene, lights=(light,))
    ads = render(scene)
    ref = ads.rgb.astype(np.float64) / math.pi
    lit = interior_mask(ads) & (ref.sum(-1) > 1e-3)
    phys = render_physics(scene, spp=16, variant="scalar_rgb")      # 16 spp: the pixel's box average to ~1e-3
    assert np.median(relative_error(phys.rgb, ref)[lit]) < 2e-3
    assert any("emission profile" in n for n in phys.notes)


@pytest.fixture(scope="module")
def threejs_run(tmp_path_factory):
    reason = availability("threejs")
    if reason is not None:
        pytest.skip(f"three.js cannot run here: {reason}")
    out = tmp_path_factory.mktemp("engines_threejs")
    lineup = run_lineup("spot", out, ("threejs",), width=W, height=H, spp=4, variant="scalar_rgb")
    write_report(lineup, out)
    return lineup, out


def test_threejs_is_its_reading_and_as_far_from_physics(threejs_run):
    """three.js renders spot.glb as its reading says (adsref check's criterion: median relative error <= 1e-2 on
    interior pixels); being its reading, it is as far from physics as the reading is (the power ratios agree to
    that 1e-2), and brighter than physics: its smoothstep cone carries 1.25 times the extension's flux (the
    glTF lights study) while its squared window takes at most 1 - 0.9781^2 = 4.3 % (the test above)."""
    lineup, out = threejs_run
    row = lineup.row("threejs")
    assert row.error is None and row.version.startswith("0.187")
    assert row.vs_reading["passed"] and row.vs_reading["median_rel_error"] <= 1e-2
    assert row.vs_physics["power_ratio"] == pytest.approx(row.reading_vs_physics["power_ratio"], rel=1e-2)
    assert row.vs_physics["power_ratio"] > 1.05
    data = json.loads((out / "engines.json").read_text())
    schemas.validate("engines", data)
    assert data["engines"][0]["version"] == row.version and (out / "threejs.exr").is_file()
    assert row.version in (out / "index.html").read_text()


def test_a_bad_size_is_refused_before_physics_runs(tmp_path, monkeypatch):
    """``adsref engines SCENE --width 20000``: the size is refused (one SceneError naming --width) before Mitsuba
    or any reading renders, not found by each engine after them."""
    from adsref.engines import lineup, physics
    from adsref.errors import SceneError

    def no_physics(*args, **kwargs):
        raise AssertionError("Mitsuba ran before the size was checked")

    monkeypatch.setattr(physics, "render_physics", no_physics)
    with pytest.raises(SceneError, match="--width"):
        lineup.run_lineup("spot", tmp_path / "out", ["threejs"], width=20000, height=100, spp=4)
