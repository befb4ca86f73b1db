"""The web engines (three.js, Babylon.js) in headless Chromium, checked against adsref's readings of them.

The expected images are adsref's own renders of the same glTF file under the engine's reading (``--lights
threejs`` / ``babylon``: the engines' light formulas transcribed from their sources), divided by pi (a physically
based engine's Lambert is ``kd / pi``), with the material's ADS specular term and the ambient light set to zero,
since the engines render diffuse only and glTF has no ambient.  Engine and reading are independent: one is the
engine's shader on the GPU (SwiftShader), the other adsref's numpy rasterizer.  They must agree to a median
relative error of 1e-2 on interior pixels, and the extension's own formulas (``--lights gltf``) must not: three.js
and Babylon square the range window (``saturate(1 - (d / range)^4)^2`` against the extension's
``saturate(1 - (d / range)^4)``), and three.js' cone is a smoothstep, not the squared linear ramp.

Skipped with the reason where Chromium, Playwright or the npm packages (``npm ci``) are missing.  One browser
session serves the whole module."""

from __future__ import annotations

import base64
import dataclasses
import math
import time

import numpy as np
import pytest

from adsref import load_scene
from adsref.engines import (READINGS, EngineError, EngineUnavailable, availability, browser, render_engine,
                            session, version)
from adsref.report.check import check_image

WEB = ("threejs", "babylon")
# bundled scene -> a small size with its aspect ratio (the engines take the glTF camera's yfov and the image's aspect)
SIZES = {"spot": (96, 72), "point_lights": (96, 48)}


def _missing() -> str | None:
    return next((f"{n}: {r}" for n in WEB if (r := availability(n)) is not None), None)


@pytest.fixture(scope="module")
def web():
    """One engine session for the module, and the renders made through it (engine, scene) -> EngineRender."""
    reason = _missing()
    if reason:
        pytest.skip(reason)
    with session(timeout=120) as s:
        yield s, {}


def _render(web, engine: str, scene: str):
    s, done = web
    if (engine, scene) not in done:
        w, h = SIZES[scene]
        done[engine, scene] = render_engine(engine, scene, width=w, height=h, session=s)
    return done[engine, scene]


def _diffuse_reading(scene: str, lights: str):
    """Bundled ``scene`` read with ``lights``' formulas at the test's size, with no specular term and no ambient
    (what a diffuse-only engine renders of a glTF file)."""
    sc = load_scene(scene, lights=lights)
    w, h = SIZES[scene]
    objects = [dataclasses.replace(o, material=dataclasses.replace(o.material, specular=(0.0, 0.0, 0.0)))
               for o in sc.objects]
    return dataclasses.replace(sc, objects=type(sc.objects)(objects), ambient=(0.0, 0.0, 0.0),
                               render=dataclasses.replace(sc.render, width=w, height=h))


def _check(image, scene: str, lights: str, **limits):
    return check_image(image, _diffuse_reading(scene, lights), metric="relmse", mask="interior",
                       convention="radiance", **limits)


@pytest.mark.parametrize("scene", list(SIZES))
@pytest.mark.parametrize("engine", WEB)
def test_engine_matches_its_reading(web, engine, scene):
    """The engine's own image passes check against adsref's reading of that engine: median relative error on
    interior pixels <= 1e-2, relMSE within check's default 1e-2."""
    r = _render(web, engine, scene)
    w, h = SIZES[scene]
    assert r.rgb.shape == (h, w, 3) and r.rgb.dtype == np.float32
    assert r.encoding == "float" and r.engine == engine and r.version.startswith(version(engine))
    res = _check(r.rgb, scene, READINGS[engine], median=1e-2)
    assert res.passed, res.summary()
    assert res.quantiles["median"] <= 1e-2


@pytest.mark.parametrize("engine, scene", [("threejs", "point_lights"), ("babylon", "point_lights"),
                                           ("threejs", "spot")])
def test_extension_formulas_do_not_match(web, engine, scene):
    """Where the engine's formula differs from the extension's (the squared range window on point_lights' four
    ranged lights, three.js' smoothstep cone on spot), ``--lights gltf`` misses the engine's image: the 99th
    percentile of the relative error is above 30 % (measured: 0.50 on point_lights, 1.8 on spot), while the
    engine's own reading keeps it under 10 % (measured 0.009 and 0.07: the pixels at the cone's edge, where the
    radiance tends to zero)."""
    r = _render(web, engine, scene)
    own = _check(r.rgb, scene, READINGS[engine], p99=0.1)
    other = _check(r.rgb, scene, "gltf", p99=0.1)
    assert own.passed, own.summary()
    assert not other.passed and other.quantiles["p99"] > 0.3, other.summary()


def test_one_browser_for_every_render(web):
    """Every render of the module went through one Chromium (launched once), the pages reused."""
    for engine in WEB:
        _render(web, engine, "spot")
    s, done = web
    assert s.launches == 1 and s.renders >= len(done) >= 2


def test_reused_page_is_faster_and_identical(web):
    """A second render of the same job through the kept page gives the same pixels (a fresh WebGL context each
    time: no state carried over) without reloading the page's scripts."""
    s, _ = web
    first = _render(web, "threejs", "spot")
    t0 = time.perf_counter()
    again = render_engine("threejs", "spot", width=96, height=72, session=s)
    assert time.perf_counter() - t0 < 30
    np.testing.assert_array_equal(again.rgb, first.rgb)
    assert any("page reused" in n for n in again.notes)


def test_toml_scene_is_exported_first(web, tmp_path):
    """A TOML scene (the bundled showcase) renders through the GLB that ``adsref export`` writes of it: the same
    pixels as the engine's render of that file exported by hand, the exporter's warnings (ambient, the area
    light) in the notes; a loaded Scene object takes the same path."""
    import warnings

    from adsref.export.gltf import export_gltf

    s, _ = web
    direct = render_engine("threejs", "showcase", width=64, height=48, session=s)
    assert any(n.startswith("export: ") and "ambient" in n for n in direct.notes)
    glb = tmp_path / "showcase.glb"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        export_gltf(load_scene("showcase"), glb)
    by_hand = render_engine("threejs", glb, width=64, height=48, session=s)
    from_scene = render_engine("threejs", load_scene("showcase"), width=64, height=48, session=s)
    assert direct.rgb.max() > 0
    np.testing.assert_array_equal(direct.rgb, by_hand.rgb)
    np.testing.assert_array_equal(direct.rgb, from_scene.rgb)


def test_page_error_is_an_engine_error(web, tmp_path):
    """A file the loader cannot parse ends in an EngineError naming the page's error, long before the time-out."""
    s, _ = web
    bad = tmp_path / "broken.glb"
    bad.write_bytes(b"glTF\x02\x00\x00\x00 this is not a binary glTF file")
    for engine in WEB:
        t0 = time.perf_counter()
        with pytest.raises(EngineError) as info:
            render_engine(engine, bad, width=16, height=16, session=s)
        assert time.perf_counter() - t0 < 60
        assert info.value.engine == engine and info.value.message
        assert f"engine {engine} failed" in str(info.value)


def test_missing_page_fails_at_once(web, tmp_path):
    """A page the server does not have is an HTTP 404, reported at once (not a wait for a result)."""
    s, _ = web
    with pytest.raises(EngineError, match="HTTP 404"):
        s.render_page("nothing", "no-such-page.html", tmp_path / "x.glb", 8, 8, False, timeout=30)


def test_unavailable_without_npm_packages(monkeypatch, tmp_path):
    """An npm folder without the packages makes the engine unavailable, the reason saying to run npm ci; the
    render is refused before any work."""
    monkeypatch.setenv("ADSREF_NODE_MODULES", str(tmp_path))
    reason = availability("threejs")
    assert reason is not None and "npm ci" in reason and "three" in reason
    with pytest.raises(EngineUnavailable) as info:
        render_engine("threejs", "spot")
    assert info.value.engine == "threejs" and info.value.reason == reason


def test_unavailable_without_chromium(monkeypatch, tmp_path):
    """No Chromium at ADSREF_CHROMIUM: the reason names where it was looked for."""
    monkeypatch.setenv("ADSREF_CHROMIUM", str(tmp_path / "no-chromium"))
    reason = availability("babylon")
    assert reason is not None and reason.startswith("Chromium not found at") and str(tmp_path) in reason


def test_unknown_engine_is_a_scene_error():
    from adsref.errors import SceneError

    with pytest.raises(SceneError, match="unknown engine 'povray'"):
        availability("povray")


def test_decode_float_and_srgb8_pixels():
    """The runner's decoding of a page's pixels, against values written by hand: float32 RGB rows as sent, and
    8-bit sRGB codes decoded with the IEC 61966-2-1 curve (code 255 -> 1, 0 -> 0, 188 -> about 0.5)."""
    values = np.arange(2 * 3 * 3, dtype="<f4").reshape(2, 3, 3) / 7
    got = browser.decode_pixels("x", {"width": 3, "height": 2, "encoding": "float",
                                      "pixels": base64.b64encode(values.tobytes()).decode()}, 3, 2)
    np.testing.assert_array_equal(got, values)
    codes = np.array([[[0, 188, 255]]], dtype=np.uint8)
    got = browser.decode_pixels("x", {"width": 1, "height": 1, "encoding": "srgb8",
                                      "pixels": base64.b64encode(codes.tobytes()).decode()}, 1, 1)
    assert got[0, 0, 0] == 0 and got[0, 0, 2] == 1 and math.isclose(got[0, 0, 1], 0.5029, abs_tol=1e-3)
    with pytest.raises(EngineError, match="rendered 3x2, not 4x2"):
        browser.decode_pixels("x", {"width": 3, "height": 2, "pixels": ""}, 4, 2)


def test_server_serves_only_inside_its_roots(tmp_path):
    """The HTTP server answers files under its roots, and nothing outside them (no ``..`` escape)."""
    server = browser._Server()
    try:
        (tmp_path / "a.glb").write_bytes(b"x")
        server.jobs["j0"] = tmp_path
        assert server.resolve("/scene/j0/a.glb") == (tmp_path / "a.glb").resolve()
        assert server.resolve("/pages/threejs.html") == (browser.WEB_DIR / "threejs.html").resolve()
        assert server.resolve("/pages/../browser.py") is None
        assert server.resolve("/scene/j0/../../etc/passwd") is None
        assert server.resolve("/scene/j1/a.glb") is None
    finally:
        server.server_close()


def test_cli_engine_writes_exr(web, tmp_path, capsys):
    """``adsref engine threejs spot -o OUT.exr`` writes the engine's linear float image, and prints one line
    naming the engine, its version, the time and the file."""
    from adsref.cli import main
    from adsref.images import read_image

    out = tmp_path / "three.exr"
    assert main(["engine", "threejs", "spot", "-o", str(out), "--width", "96", "--height", "72"]) == 0
    line = capsys.readouterr().out.strip()
    assert line.startswith("threejs 0.") and str(out) in line and " s: wrote " in line
    np.testing.assert_allclose(read_image(out)[..., :3], _render(web, "threejs", "spot").rgb, rtol=0, atol=0)


def test_cli_unavailable_engine_exits_3(monkeypatch, tmp_path, capsys):
    from adsref.cli import main

    monkeypatch.setenv("ADSREF_NODE_MODULES", str(tmp_path))
    assert main(["engine", "babylon", "spot", "-o", str(tmp_path / "b.exr")]) == 3
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "engine babylon is not available" in err[0] and "npm ci" in err[0]
    assert not (tmp_path / "b.exr").exists()


def test_cli_engine_keeps_the_file_it_rendered(web, tmp_path, capsys):
    """``adsref engine threejs showcase -o OUT.exr``: a TOML scene is exported for the engine without adsref's light
    extras (ambient, the area light, the classic attenuation and falloff, which no engine reads), and that file is
    kept as ``OUT.glb`` and named in a note, so that the check reads what the engine drew: against OUT.glb read as
    three.js the image passes, and OUT.glb (read as glTF, which applies adsref's extras) has neither the TOML's
    ambient nor its area light."""
    from adsref.cli import main
    from adsref.images import read_image

    out = tmp_path / "show.exr"
    assert main(["engine", "threejs", "showcase", "-o", str(out), "--width", "64", "--height", "48"]) == 0
    glb = tmp_path / "show.glb"
    assert glb.is_file() and f"--scene {glb} --lights threejs" in capsys.readouterr().err
    image = read_image(out)[..., :3]

    def sized(sc):
        return dataclasses.replace(sc, render=dataclasses.replace(sc.render, width=64, height=48))

    limits = dict(convention="radiance", mask="interior", metric="relmse", median=1e-2)
    assert check_image(image, sized(load_scene(glb, lights="threejs")), **limits).passed
    toml, kept = load_scene("showcase"), load_scene(glb)
    assert max(toml.ambient) > 0 and any(type(light).__name__ == "AreaLight" for light in toml.lights)
    assert max(kept.ambient) == 0 and not any(type(light).__name__ == "AreaLight" for light in kept.lights)
