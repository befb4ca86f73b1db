"""``adsref check`` and ``adsref.testing.check_image``: exit 0 within tolerance, 1 outside, 2 on bad input."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

import adsref
from adsref import cli, testing
from adsref.report.check import write_check_report
from adsref.report.images import write_image
from adsref.scene import bundled

SCENE = bundled.path("directional")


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


def test_radiance_convention_divides_by_pi(tmp_path):
    # a physically based engine gives kd E / pi where ADS gives kd E (Lambert's BRDF is kd / pi); read as three.js,
    # directional.glb has no ambient (an engine reading leaves the scene's extras.adsref out) and, with its one
    # material's extras specular set to black here, its ADS render over pi is the radiance reference exactly
    import dataclasses

    scene = adsref.load_scene(SCENE, lights="threejs")
    scene = dataclasses.replace(scene, objects=tuple(
        dataclasses.replace(o, material=dataclasses.replace(o.material, specular=(0.0, 0.0, 0.0)))
        for o in scene.objects))
    ads = adsref.render(scene).rgb.astype(np.float64)
    res = testing.check_image(ads / math.pi, scene, convention="radiance", tol=1e-7)
    assert res.passed and res.value < 1e-7
    assert not testing.check_image(ads / math.pi, scene, convention="ads", tol=1e-3).passed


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


# ---- 8-bit images: the reference encoded the way the image was, tolerances widened by the quantization ----
SHOWCASE = bundled.path("showcase")


def _decode_srgb(codes):
    """IEC 61966-2-1's decoding written out here (not adsref's table): c/12.92 below 0.04045, else the power."""
    c = np.asarray(codes, dtype=np.float64) / 255.0
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


def _read_codes(path):
    from PIL import Image

    with Image.open(path) as im:
        return np.asarray(im.convert("RGB"))


@pytest.fixture(scope="module")
def showcase_png(tmp_path_factory):
    """adsref's own PNG of the showcase, written by ``adsref render`` (the CLI)."""
    path = tmp_path_factory.mktemp("png") / "show.png"
    assert cli.main(["render", str(SHOWCASE), "-o", str(path), "--quiet"]) == 0
    return path


@pytest.fixture(scope="module")
def covered():
    return adsref.render(adsref.load_scene(SHOWCASE)).mask


def _one_code_rmse(codes, mask):
    # every code one step up (down at 255), decoded by the formula above: the RMSE of that step over the mask
    codes = codes.astype(np.int64)
    moved = np.where(codes < 255, codes + 1, codes - 1)
    d = (_decode_srgb(moved) - _decode_srgb(codes))[mask]
    return math.sqrt(np.mean(d * d))


def test_own_png_roundtrip_matches_exactly_and_names_the_encoding(showcase_png, covered, capsys):
    # the reference clamped and 8-bit sRGB-encoded as the PNG writer does is the PNG itself: RMSE exactly 0
    # (before, the unclamped float reference gave 0.00999, at the edge of 0.01)
    assert cli.main(["check", str(showcase_png), "--scene", str(SHOWCASE)]) == 0
    out = capsys.readouterr().out
    assert "within tolerance: rmse = 0 " in out
    line = [x for x in out.splitlines() if x.startswith("reference: ")]
    assert len(line) == 1 and "encoded as the image (8-bit sRGB)" in line[0] and "clamped to [0, 1]" in line[0]
    # the default tolerance: 0.01 plus the RMSE of one code step of the reference (this image's codes), derived
    # here from the PNG's codes and the sRGB formula
    step = _one_code_rmse(_read_codes(showcase_png), covered)
    assert 0.003 < step < 0.0089          # below the largest linear step, 1 - decode(254/255) = 0.0089
    assert f"tolerance {0.01 + step:.6g};" in out


@pytest.mark.parametrize("metric", ["relmse", "psnr", "cie2000"])
def test_own_png_roundtrip_passes_every_metric(showcase_png, metric):
    res = testing.check_image(showcase_png, adsref.load_scene(SHOWCASE), metric=metric)
    assert res.passed and res.value == (math.inf if metric == "psnr" else 0.0)


def test_jpeg_q95_of_own_png_passes_at_defaults(tmp_path, showcase_png, covered, capsys):
    from PIL import Image

    jpg = tmp_path / "show.jpg"
    Image.open(showcase_png).save(jpg, format="JPEG", quality=95)   # before: RMSE 0.0121 > 0.01, exit 1
    assert cli.main(["check", str(jpg), "--scene", str(SHOWCASE)]) == 0
    out = capsys.readouterr().out
    assert "encoded as the image (8-bit sRGB JPEG)" in out
    # the JPEG allowance is the reference (= the PNG's codes) saved with the JPEG's own tables: with the same
    # encoder that is this JPEG, so its RMSE against the PNG is the allowance; tolerance 0.01 + step + that
    png, jp = _decode_srgb(_read_codes(showcase_png)), _decode_srgb(_read_codes(jpg))
    jpeg_rmse = math.sqrt(np.mean(((jp - png)[covered]) ** 2))
    assert f"rmse = {jpeg_rmse:.6g} " in out
    assert f"tolerance {0.01 + _one_code_rmse(_read_codes(showcase_png), covered) + jpeg_rmse:.6g};" in out


@pytest.mark.parametrize("change", [
    ("position = [1.5, 2.5, 1.5]", "position = [1.2, 2.5, 1.5]"),    # the point light moved 0.3 along x
    ("diffuse = [0.8, 0.3, 0.2]", "diffuse = [0.8, 0.3, 0.3]"),      # the ball's blue diffuse 0.2 -> 0.3
])
def test_png_of_a_different_render_still_fails(tmp_path, change):
    # the widened tolerance (0.0152 here) must not swallow real differences: RMSE 0.028 and 0.0186 (the second
    # would pass a worst-case widening by the largest code step, 0.01 + 0.0089)
    (tmp_path / "alt.toml").write_text(SHOWCASE.read_text().replace(*change))
    assert cli.main(["render", str(tmp_path / "alt.toml"), "-o", str(tmp_path / "alt.png"), "--quiet"]) == 0
    assert cli.main(["check", str(tmp_path / "alt.png"), "--scene", str(SHOWCASE)]) == 1


def test_uint8_codes_are_8bit_and_float_keeps_its_defaults(tmp_path, showcase_png, reference):
    codes = _read_codes(showcase_png)
    np.save(tmp_path / "codes.npy", codes)                 # an engine's framebuffer as uint8 sRGB codes
    res = testing.check_image(tmp_path / "codes.npy", adsref.load_scene(SHOWCASE))
    assert res.passed and res.value == 0.0 and res.encoding == "srgb8"
    res = testing.check_image(reference.astype(np.float32), adsref.load_scene(SCENE))   # float: as before
    assert res.tol == 0.01 and res.value == 0.0 and res.reference_note.startswith("reference: as rendered")


def test_worst_region_and_heat_map_use_the_largest_channel(tmp_path):
    # block A (rows 7-13, cols 7-13): +0.3 in red only (largest channel 0.3, sum 0.3); block B (rows 35-41, cols
    # 49-55): +0.12 in all three (largest 0.12, sum 0.36). By the largest channel, as max_abs, A is the worst;
    # summed over RGB it would be B
    (tmp_path / "small.toml").write_text(f'gltf = "{SCENE}"\n[render]\nwidth = 80\nheight = 60\n')
    scene = adsref.load_scene(tmp_path / "small.toml")
    img = adsref.render(scene).rgb.astype(np.float64)
    img[7:14, 7:14, 0] += 0.3
    img[35:42, 49:56] += 0.12
    res = testing.check_image(img, scene, mask="all")
    assert "worst region: rows 7-13, cols 7-13" in res.worst and res.worst_box == (7, 13, 7, 13)
    page = Path(write_check_report(res, tmp_path / "report", "engine.npy")).read_text()
    assert "largest of the three channels" in page and "sum over RGB" not in page


def test_report_page_captions_marks_the_worst_region_and_shares_the_style(tmp_path):
    from PIL import Image

    from adsref.report.html import REPORT_CSS

    (tmp_path / "small.toml").write_text(f'gltf = "{SCENE}"\n[render]\nwidth = 80\nheight = 60\n')
    img = adsref.render(adsref.load_scene(tmp_path / "small.toml")).rgb.copy()
    img[14:21, 28:35] += 0.5
    np.save(tmp_path / "engine.npy", img)
    assert cli.main(["check", str(tmp_path / "engine.npy"), "--scene", str(tmp_path / "small.toml"), "--mask", "all",
                     "--report", str(tmp_path / "report")]) == 1
    page = (tmp_path / "report" / "index.html").read_text()
    # captions say which picture is the image and which the reference, and where the worst region is
    assert "<b>The image</b> checked" in page and "<b>adsref's reference</b>" in page
    assert page.count("<figcaption>") == 4 and page.count("rows 14-20, cols 28-34") >= 3
    # the box over both images: 7 of 80 columns from column 28, 7 of 60 rows from row 14, in percent
    assert page.count('class="worst" style="left: 35.000%; top: 23.333%; width: 8.750%; height: 11.667%"') == 2
    assert REPORT_CSS in page and 'border="1"' not in page           # the comparison report's style sheet
    data = __import__("json").loads((tmp_path / "report" / "metrics.json").read_text())
    assert data["worst_box"] == {"rows": [14, 20], "cols": [28, 34]} and data["encoding"] == "float"
    assert data["schema_version"] == 1
    # the heat map carries the box: cyan pixels, a colour the inferno map does not have
    heat = np.asarray(Image.open(tmp_path / "report" / "diff.png").convert("RGB")).astype(int)
    assert np.count_nonzero((heat[..., 0] < 60) & (heat[..., 1] > 200) & (heat[..., 2] > 200)) > 20


def test_worst_region_text_does_not_follow_the_process_print_options():
    """The failure text is the same in any process: a library that sets numpy's print options must not change it, or a pytest plugin's message would differ from ``adsref check``'s
    for the same image; colour-science's import sets ``legacy="1.13"``, which prints a space for the sign).
    Expected: numpy's default formatting of the two pixels, written out here."""
    import numpy as np

    from adsref.report.check import worst_region

    img = np.zeros((8, 8, 3))
    ref = np.zeros((8, 8, 3))
    img[5, 6] = [1.20244, 0.71966, 0.62311]
    line = "image [1.20244 0.71966 0.62311], reference [0. 0. 0.]"
    mask = np.ones((8, 8), bool)
    old = np.get_printoptions()
    try:
        for options in ({"legacy": "1.13"}, {"sign": " ", "precision": 2}):
            np.set_printoptions(**options)
            assert line in worst_region(img, ref, mask)
    finally:
        np.set_printoptions(**old)
    assert line in worst_region(img, ref, mask)


def test_an_arrays_error_names_it_once():
    """An image given as an array is named ``IMAGE`` once in its error (before: ``IMAGE: IMAGE: expected ...``);
    a file's error names the file, then ``IMAGE``."""
    import numpy as np

    from adsref.errors import SceneError
    from adsref.report.check import as_engine_image

    with pytest.raises(SceneError) as exc:
        as_engine_image(np.zeros((4, 4)))
    assert str(exc.value) == "IMAGE: expected an (H, W, 3) image, got shape (4, 4)"
    with pytest.raises(SceneError) as exc:
        as_engine_image(np.zeros((4, 4)), source="shot.npy")
    assert str(exc.value).startswith("shot.npy: IMAGE: expected an (H, W, 3) image")


RADIANCE_TOML = """
[render]
width = 40
height = 30
ssaa = 1
[camera]
type = "orthographic"
position = [0, 0, 5]
target = [0, 0, 0]
height = 1.0
[ambient]
color = [0.2, 0.2, 0.2]
[[objects]]
mesh = "plane"
size = 4
rotate = [90, 0, 0]
[objects.material]
ambient = [1, 1, 1]
diffuse = [0.5, 0.4, 0.3]
specular = [0.8, 0.8, 0.8]
shininess = 8
[[lights]]
type = "directional"
direction = [0, -0.5, -1]
color = [2, 2, 2]
"""


def test_radiance_convention_is_the_engines_lambert_term_alone():
    """``convention="radiance"`` is what a physically based engine renders: ``kd/pi E`` with no ADS ambient and no
    ADS specular.  A plane facing the camera (normal +z) under a directional light of colour 2 from
    ``(0, 0.5, 1)/|.|``: ``E = 2 cos = 2 / sqrt(1.25)`` everywhere, so every pixel is ``kd 2 / sqrt(1.25) / pi``
    (by hand); the scene's ambient 0.2 and specular 0.8 would add ``0.2 / pi`` and a highlight."""
    import tomllib

    scene = adsref.scene_from_dict(tomllib.loads(RADIANCE_TOML))
    assert adsref.render(scene).mask.all()        # the plane fills the view
    lambert = np.array([0.5, 0.4, 0.3]) * 2.0 / math.sqrt(1.25) / math.pi
    image = np.broadcast_to(lambert, (30, 40, 3)).copy()
    res = testing.check_image(image, scene, convention="radiance", tol=1e-6, mask="all")
    assert res.passed, res.summary()
    # the old reading (the whole ADS render over pi) is off by the ambient alone: 0.2 * 1 / pi = 0.0637 per channel
    assert not testing.check_image(image + 0.2 / math.pi, scene, convention="radiance", tol=1e-3, mask="all").passed
