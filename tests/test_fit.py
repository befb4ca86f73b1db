"""adsref fit: gradients against finite differences, identifiability, the fixed visibility buffer against the
renderer, the refusals, and the command's outputs.

Values are derived independently: the Jacobian by central differences of numpy's shading, the parameters a fit
must recover are those the target image was rendered with, and Mitsuba's light is the physical intensity whose
ADS value the scene gives (adsref's convention E = pi I; the unoccluded validation scene)."""

from __future__ import annotations

import dataclasses
import json
import math
import subprocess
import sys

import numpy as np
import pytest

import adsref
from adsref.errors import SceneError
from adsref.fitting.gbuffer import capture
from adsref.fitting.params import resolve_all, with_values
from adsref.fitting.shading import ImageModel
from adsref.backends.runtime import drjit_llvm
from adsref.scene.load import scene_from_dict

needs_llvm = pytest.mark.skipif(drjit_llvm()[0] is None, reason="drjit's LLVM backend (LLVM 16+) is not available")


def small_scene(**render) -> adsref.Scene:
    """A sphere on a plane under a point light (UE4 attenuation), a d3d9 spot and a directional light, 64 x 48."""
    return scene_from_dict({
        "render": {"width": 64, "height": 48, **render},
        "camera": {"position": [0, 1.5, 4], "target": [0, 0.3, 0]},
        "ambient": {"color": [0.05, 0.06, 0.07]},
        "objects": [{"mesh": "plane", "scale": [4, 1, 4], "material": {"diffuse": [0.8, 0.7, 0.6]}},
                    {"mesh": "sphere", "translate": [0, 0.6, 0], "scale": [0.6, 0.6, 0.6],
                     "material": {"diffuse": [0.3, 0.5, 0.9], "specular": [0.5, 0.5, 0.5], "shininess": 24}}],
        "lights": [{"type": "point", "position": [1.5, 2, 1], "color": [3, 2.5, 2],
                    "attenuation": {"model": "ue4", "radius": 6}},
                   {"type": "spot", "position": [-1, 2.5, 1], "direction": [0.3, -1, -0.2], "color": [2, 2, 2],
                    "inner": 12, "outer": 28, "falloff": "d3d9", "exponent": 1.5, "attenuation": [0.2, 0.1, 0.5]},
                   {"type": "directional", "direction": [-0.3, -1, -0.4], "color": [0.3, 0.3, 0.35]}]})


KEYS = ["lights[0].color", "lights[0].attenuation.radius", "lights[1].attenuation", "lights[1].outer",
        "lights[1].inner", "lights[1].exponent", "ambient.color", "objects[0].material.diffuse",
        "objects[1].material.specular", "objects[1].material.shininess", "lights[2].specular"]


def test_visibility_buffer_shades_as_the_renderer():
    """The model evaluated on the captured samples is the renderer's image (the same function on the same
    samples): every layer within float32 rounding of adsref.render's, at ssaa 2 (the box filter)."""
    sc = small_scene(ssaa=2)
    ps = resolve_all(sc, KEYS)
    x0 = np.concatenate([p.initial for p in ps])
    res = adsref.render(sc)
    for parts in (("ambient",), ("diffuse",), ("specular",)):
        m = ImageModel(sc, capture(sc), ps, parts, use_ad=False)
        want = sum(res.layers[p] for p in parts).reshape(-1, 3)[m.region]
        np.testing.assert_allclose(m.image(x0), want, atol=2e-6, rtol=1e-5)


@needs_llvm
def test_ad_jacobian_matches_finite_differences():
    """drjit's forward-mode derivatives against central differences of numpy's shading (step 1e-3 of each value):
    every column within 5 % in the L2 norm, and 99 % of its entries within 1e-3 of the column's largest (central
    differences straddle the kinks of the cone's edges and of max(n.l, 0) at a few pixels)."""
    sc = small_scene()
    ps = resolve_all(sc, KEYS)
    x0 = np.concatenate([p.initial for p in ps])
    g = capture(sc)
    _, J_ad = ImageModel(sc, g, ps, use_ad=True).jacobian(x0)
    _, J_fd = ImageModel(sc, g, ps, use_ad=False).jacobian(x0)
    labels = [lab for p in ps for lab in p.labels()]
    for j, label in enumerate(labels):
        scale = np.linalg.norm(J_fd[:, j])
        assert scale > 0, f"{label}: no effect on the image"
        diff = np.abs(J_ad[:, j] - J_fd[:, j])
        assert np.linalg.norm(diff) <= 0.05 * scale, label
        assert np.percentile(diff, 99) <= 1e-3 * np.abs(J_fd[:, j]).max(), label


@pytest.mark.parametrize("use_ad", [pytest.param(True, marks=needs_llvm), False])
def test_fit_recovers_known_parameters_from_far_away(use_ad):
    """From adsref's own image of known parameters, a fit started far away recovers them to 1e-3 relative
    (identifiability): a light's colour, an engine model's radius, a spot's outer angle, a shininess."""
    truth = small_scene()
    keys = ["lights[0].color", "lights[0].attenuation.radius", "lights[1].outer", "objects[1].material.shininess"]
    ps = resolve_all(truth, keys)
    target = adsref.render(truth).rgb.astype(np.float64)
    start = with_values(truth, ps, [(1.0, 1.0, 1.0), 12.0, 40.0, 6.0])
    r = adsref.fit(start, keys, target, use_ad=use_ad)
    for p in ps:
        got = np.atleast_1d(r.params[p.key])
        np.testing.assert_allclose(got, p.initial, rtol=1e-3, err_msg=p.key)
    assert r.final["rmse"] < 1e-4 < r.initial["rmse"]
    assert r.gradient == ("drjit AD" if use_ad else "finite differences")


def test_spot_angles_fitted_together_keep_inner_below_outer():
    """inner and outer of one spot, both fitted, are solved as outer and inner/outer in [0, 1]: the fit of a
    20/30 degree cone from 5/60 recovers both, and the scene stays valid (inner <= outer) throughout."""
    truth = small_scene()
    keys = ["lights[1].inner", "lights[1].outer"]
    truth = with_values(truth, resolve_all(truth, keys), [20.0, 30.0])
    start = with_values(truth, resolve_all(truth, keys), [5.0, 60.0])
    r = adsref.fit(start, keys, adsref.render(truth).rgb)
    assert all(x[0] <= x[1] + 1e-12 for x in (h["x"] for h in r.history))
    np.testing.assert_allclose([r.params[k] for k in keys], [20.0, 30.0], rtol=2e-3)


def test_gouraud_is_fitted_by_whole_renders():
    """Gouraud shading lights per vertex, so the fit takes finite differences of whole renders, and still
    recovers a light colour from adsref's own image."""
    truth = small_scene(shading="gouraud")
    keys = ["lights[0].color"]
    start = with_values(truth, resolve_all(truth, keys), [(1.0, 1.0, 1.0)])
    r = adsref.fit(start, keys, adsref.render(truth).rgb)
    assert "whole renders" in r.gradient
    np.testing.assert_allclose(r.params["lights[0].color"], [3, 2.5, 2], rtol=1e-3)


@pytest.mark.parametrize("key, words", [
    ("objects[0].mesh", "moves or changes the object's geometry"),
    ("objects[0].translate", "moves or changes"),
    ("lights[0].position", "moves the light"),
    ("camera.fov", "not fittable"),
    ("render.shading", "not fittable"),
    ("lights[2].outer", "not a fittable value of a directional light"),
    ("lights[0].attenuation", "fit one of its parameters"),
    ("lights[7].color", "out of range"),
    ("lights[0", "malformed"),
    ("foo.bar", "unknown key"),
])
def test_unknown_or_unfittable_keys_are_refused(key, words):
    with pytest.raises(SceneError, match=words.replace("(", r"\(").replace(")", r"\)")):
        resolve_all(small_scene(), [key])


def test_a_parameter_the_target_cannot_see_is_refused():
    """The radiance convention has no ADS ambient or specular term: fitting them against it is refused."""
    sc = small_scene()
    img = adsref.render(sc).rgb
    for key in ("ambient.color", "objects[1].material.shininess", "lights[0].specular"):
        with pytest.raises(SceneError, match="has no (ambient|specular) term"):
            adsref.fit(sc, [key], img, convention="radiance")


def test_fit_against_mitsuba_recovers_the_physical_light():
    """Against Mitsuba's render of the unoccluded Lambert scene, the point light's colour fitted from half its
    value comes back to the scene's own (adsref's point light is Mitsuba's at intensity pi I: the same image up
    to the pixel filter and the sampler), within 1 %."""
    sc = adsref.load_scene("validation_lambert")
    sc = dataclasses.replace(sc, render=dataclasses.replace(sc.render, width=80, height=60, ssaa=1))
    light = next(i for i, l in enumerate(sc.lights) if l.type == "point")
    key = f"lights[{light}].color"
    ps = resolve_all(sc, [key])
    start = with_values(sc, ps, [tuple(0.5 * c for c in ps[0].initial)])
    from adsref.fitting.targets import mitsuba_target

    r = adsref.fit(start, [key], mitsuba_target(sc, spp=16), mask="interior")
    np.testing.assert_allclose(r.params[key], ps[0].initial, rtol=0.01)
    assert r.final["rmse"] < r.initial["rmse"]


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "adsref.cli", *map(str, args)], capture_output=True, text=True,
                          timeout=600)


def test_cli_fit_writes_a_loadable_fitted_scene(tmp_path):
    """adsref fit against an EXR of the scene rendered with a shininess of 24 and a spot outer angle of 28,
    started from 80 and 45: fitted.toml loads and holds the fitted values, fit.json follows its schema, and
    index.html shows the pictures."""
    from adsref.report.images import write_image
    from adsref import schemas

    truth = small_scene()
    scene_file = tmp_path / "scene.toml"
    import tomli_w
    from adsref.scene.validate import scene_to_dict

    keys = ["objects[1].material.shininess", "lights[1].outer"]
    start = with_values(truth, resolve_all(truth, keys), [80.0, 45.0])
    scene_file.write_text(tomli_w.dumps(scene_to_dict(start)))
    write_image(tmp_path / "target.exr", adsref.render(truth).rgb)
    out = tmp_path / "fit"
    p = _cli("fit", scene_file, "--param", keys[0], "--param", keys[1], "--against", tmp_path / "target.exr",
             "--out", out, "-q")
    assert p.returncode == 0, p.stderr
    fitted = adsref.load_scene(out / "fitted.toml")
    assert fitted.objects[1].material.shininess == pytest.approx(24.0, rel=1e-3)
    assert fitted.lights[1].outer == pytest.approx(28.0, rel=1e-3)
    data = json.loads((out / "fit.json").read_text())
    schemas.validate("fit", data)
    assert data["params"][keys[0]] == pytest.approx(24.0, rel=1e-3)
    assert data["final"]["rmse"] < data["initial"]["rmse"]
    page = (out / "index.html").read_text()
    for name in ("target.png", "initial.png", "final.png", "diff_initial.png", "diff_final.png", "loss.png",
                 "paths.png"):
        assert name in page and (out / name).is_file()


def test_cli_fit_refuses_bad_keys_with_one_line(tmp_path):
    """An unfittable key exits 2 with one line, before anything is rendered or written."""
    p = _cli("fit", "showcase", "--param", "objects[0].mesh", "--against", "mitsuba", "--out", tmp_path / "o")
    assert p.returncode == 2
    assert p.stderr.strip().count("\n") == 0 and "objects[0].mesh" in p.stderr
    assert not (tmp_path / "o").exists()


def test_gltf_scene_fitted_toml_renders_the_fitted_scene(tmp_path):
    """A glTF scene's fitted.toml (its meshes written as PLY files) renders exactly as the fitted scene does.  At
    80 x 60 (the file's 320 x 240 adds nothing to what is checked: the colour is linear in the image at any
    size, the PLY round trip does not depend on it)."""
    from adsref.fitting.outputs import write_fit

    sc = adsref.load_scene("spot")
    sc = dataclasses.replace(sc, render=dataclasses.replace(sc.render, width=80, height=60))
    key = "lights[0].color"
    ps = resolve_all(sc, [key])
    target = adsref.render(with_values(sc, ps, [tuple(0.7 * c for c in ps[0].initial)])).rgb
    r = adsref.fit(sc, [key], target)
    np.testing.assert_allclose(r.params[key], [0.7 * c for c in ps[0].initial], rtol=1e-3)
    write_fit(r, tmp_path)
    again = adsref.render(adsref.load_scene(tmp_path / "fitted.toml")).rgb
    np.testing.assert_allclose(again, adsref.render(r.scene).rgb, rtol=1e-5, atol=1e-6)   # float32 rounding
    assert math.isfinite(r.final["rmse"])


def test_fit_against_an_engine_finds_its_effective_light():
    """three.js's render of spot.glb, fitted in the radiance convention with the threejs reading of the file's
    light, from half the spot's colour: the image is linear in the colour, so the least-squares answer is closed
    form, ``c_fit = c_start * sum(e m) / sum(m^2)`` per channel (``e`` the engine's pixels, ``m`` adsref's
    radiance at ``c_start``, over the mask); the fit finds it to 1e-4.  (three.js comes out 2.9 % brighter than
    the reading on the lit floor at 160 x 120: what the engine is effectively using.)"""
    import math

    from adsref.engines import availability, render_engine
    from adsref.report import metrics as M
    from adsref.report.check import radiance_scene
    from adsref.scene.bundled import resolve_scene

    reason = availability("threejs")
    if reason is not None:
        pytest.skip(f"three.js cannot run here: {reason}")
    sc = adsref.load_scene(resolve_scene("spot"), lights="threejs")
    sc = dataclasses.replace(sc, render=dataclasses.replace(sc.render, width=160, height=120))
    image = render_engine("threejs", sc).rgb.astype(np.float64)
    key = "lights[0].color"
    ps = resolve_all(sc, [key])
    start = with_values(sc, ps, [tuple(0.5 * c for c in ps[0].initial)])
    res = adsref.render(radiance_scene(start))
    m = res.layers["diffuse"].astype(np.float64) / math.pi
    region = M.interior_mask(res)
    want = [0.5 * ps[0].initial[c] * np.sum(image[..., c][region] * m[..., c][region]) /
            np.sum(m[..., c][region] ** 2) for c in range(3)]
    r = adsref.fit(start, [key], image, convention="radiance", mask="interior")
    np.testing.assert_allclose(r.params[key], want, rtol=1e-4)
