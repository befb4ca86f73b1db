"""``adsref check`` and ``adsref.testing.check_image``: exit 0 within tolerance, 1 outside, 2 on bad input."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

import adsref
from adsref import cli, testing
from adsref.report.images import write_image

ROOT = Path(__file__).resolve().parents[1]
SCENE = ROOT / "configs" / "gltf" / "directional.glb"


@pytest.fixture(scope="module")
def reference():
    return adsref.render(adsref.load_scene(SCENE)).rgb


def test_exit_0_for_the_reference_itself(tmp_path, reference, capsys):
    write_image(tmp_path / "engine.exr", reference)
    assert cli.main(["check", str(tmp_path / "engine.exr"), "--scene", str(SCENE), "--tol", "1e-7"]) == 0
    assert "within tolerance: rmse = 0" in capsys.readouterr().out


def test_exit_1_outside_names_metric_tolerance_and_worst_region(tmp_path, capsys):
    # a small wrapper of the same file (80 x 60: the report's FLIP map stays fast)
    (tmp_path / "small.toml").write_text(f'gltf = "{SCENE}"\n[render]\nwidth = 80\nheight = 60\n')
    img = adsref.render(adsref.load_scene(tmp_path / "small.toml")).rgb.copy()
    img[14:21, 28:35] += 0.5                   # one bright 7 x 7 patch
    np.save(tmp_path / "engine.npy", img)
    assert cli.main(["check", str(tmp_path / "engine.npy"), "--scene", str(tmp_path / "small.toml"), "--mask", "all",
                     "--tol", "0.01", "--report", str(tmp_path / "report")]) == 1
    out = capsys.readouterr().out
    # RMSE over all pixels: 0.5 on 49 of 80 x 60 pixels -> 0.5 sqrt(49 / 4800)
    assert f"rmse = {0.5 * math.sqrt(49 / 4800):.6g}" in out and "tolerance 0.01" in out
    # regions are 7 x 7 (60 / 8): the patch is exactly the one at rows 14-20, cols 28-34
    assert "worst region: rows 14-20, cols 28-34" in out
    assert (tmp_path / "report" / "index.html").is_file() and (tmp_path / "report" / "flip.png").is_file()


def test_png_is_decoded_from_srgb(tmp_path, reference):
    # an 8-bit sRGB PNG differs from the linear image by at most half a code step after decoding: the sRGB decode's
    # steepest slope is 2.4 / 1.055 at 1, so |error| <= 0.5 / 255 * 2.4 / 1.055 = 0.00446
    clipped = np.clip(reference, 0.0, 1.0)
    write_image(tmp_path / "engine.png", clipped)
    res = testing.check_image(tmp_path / "engine.png", adsref.load_scene(SCENE), tol=1.0)
    assert np.max(np.abs(res.image - clipped)) <= 0.5 / 255 * 2.4 / 1.055
    assert np.max(np.abs(res.image - clipped)) > 1e-5      # and it was 8-bit: not read back as linear floats


def test_radiance_convention_divides_by_pi(tmp_path, reference):
    # a physically based engine gives kd E / pi where ADS gives kd E (Lambert's BRDF is kd / pi)
    scene = adsref.load_scene(SCENE)
    res = testing.check_image(reference / math.pi, scene, convention="radiance", tol=1e-7)
    assert res.passed and res.value < 1e-7
    assert not testing.check_image(reference / math.pi, scene, convention="ads", tol=1e-3).passed


def test_quantile_limits(reference):
    scene = adsref.load_scene(SCENE)
    img = reference * 1.02                     # 2 % brighter everywhere: relative error 0.02 on every lit pixel
    res = testing.check_image(img, scene, tol=1.0, median=0.01)
    assert not res.passed and res.quantiles["median"] == pytest.approx(0.02, rel=1e-3)
    assert testing.check_image(img, scene, tol=1.0, median=0.03, p99=0.03).passed


@pytest.mark.parametrize("make", ["size", "unreadable", "missing"])
def test_exit_2_on_bad_input(tmp_path, capsys, make):
    path = tmp_path / "engine.exr"
    if make == "size":
        write_image(path, np.zeros((10, 12, 3), np.float32))
    elif make == "unreadable":
        path.write_bytes(b"no exr here")
    assert cli.main(["check", str(path), "--scene", str(SCENE)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("adsref: error:")
    if make == "size":
        assert "12x10" in err[0] and "320x240" in err[0]     # both sizes named
