"""The pytest plugin (adsref.testing.plugin): the adsref_check fixture, baselines, --adsref-generate, the report.

Every test runs an inner pytest session (a subprocess) with pytest's own ``pytester`` in a temporary directory; the plugin
is loaded there with ``-p adsref.testing.plugin`` (this source tree is not pip-installed), unless the
installed distribution's entry point loads it already.  Expected numbers come from the definitions, not from
adsref's metric code: a constant offset c on every compared pixel has RMSE c; scaling by 1/pi moves every
value by (1 - 1/pi) of itself, so the RMSE is (1 - 1/pi) times the image's root mean square; PSNR is
20 log10(peak / RMSE); an error e on k of N pixels (all channels) has RMSE e sqrt(k / N).
"""

from __future__ import annotations

import importlib
import importlib.metadata
import io
import math
import re
import tomllib
from contextlib import redirect_stdout
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pytest

import adsref
from adsref import cli
from adsref.scene import bundled

pytest_plugins = ["pytester"]

ROOT = Path(__file__).resolve().parents[1]
PLUGIN = "adsref.testing.plugin"

# a sphere on black, 32 x 24, one directional light: background pixels for the mask tests, renders in milliseconds
SCENE_TOML = """\
[render]
width = 32
height = 24
ssaa = 1

[camera]
position = [0, 0, 4]
target = [0, 0, 0]
fov = 40

[[objects]]
name = "ball"
mesh = "sphere"
radius = 0.8
subdivisions = 3
[objects.material]
ambient = [0.1, 0.1, 0.1]
diffuse = [0.8, 0.3, 0.2]

[[lights]]
type = "directional"
direction = [0, 0, -1]
color = [1, 1, 1]
"""

# the inner sessions' shared helpers: the scene as a dict (tomllib's parse of the file above), its render, and
# image(): that render's rgb as this process rendered it (numpy backend) and stored beside the file, for the
# inner tests that check baselines, which need an image but not the renderer (importing the renderer costs an
# inner session about 2 s; the scene checks render in the inner session, as a user's test does)
CONFTEST = """
import tomllib
from pathlib import Path

import adsref
import numpy as np

HERE = Path(__file__).parent
SCENE_FILE = HERE / "scene.toml"
SCENE_DICT = tomllib.loads(SCENE_FILE.read_text())


def scene():
    return adsref.scene_from_dict(SCENE_DICT)


def render():
    return adsref.render(scene())


def image():
    return np.load(HERE / "image.npy")
"""


def _installed() -> importlib.metadata.EntryPoint | None:
    return next((ep for ep in importlib.metadata.entry_points(group="pytest11") if ep.name == "adsref"), None)


def _args(*args: str) -> list[str]:
    """The inner session's arguments: the plugin loaded by -p where no installed entry point loads it."""
    return (["-p", PLUGIN] if _installed() is None else []) + ["-p", "no:cacheprovider", "-p", "no:hypothesispytest",
                                                               *args]


@pytest.fixture(scope="module")
def image():
    """The scene's render (numpy backend), float32 rgb: what the inner conftest's image() loads."""
    return adsref.render(adsref.scene_from_dict(tomllib.loads(SCENE_TOML)), backend="numpy").rgb


@pytest.fixture
def inner(pytester, image):
    pytester.makefile(".toml", scene=SCENE_TOML)
    pytester.makeconftest(CONFTEST)
    np.save(pytester.path / "image.npy", image)
    return pytester


@pytest.fixture(scope="module")
def ref():
    """The scene's render, independently of the plugin: linear rgb and the mask of covered pixels."""
    scene = adsref.scene_from_dict(tomllib.loads(SCENE_TOML))
    res = adsref.render(scene)
    return res.rgb.astype(np.float64), res.mask


def _run(pytester, *args):
    """An inner session in a fresh interpreter, as a user's run is (in this process, pytester would remove the
    modules each session imported, and compiled extensions imported a second time can crash the interpreter)."""
    return pytester.runpytest_subprocess(*_args(*args), timeout=300)


SCENE_TESTS = """
    import math

    import adsref
    import numpy as np
    import pytest
    from conftest import SCENE_FILE, render, scene

    def test_own_render(adsref_check):
        res = adsref_check(render().rgb, scene=scene())
        assert res.passed and res.value == 0.0 and res.metric == "rmse" and res.tol == 0.01
        assert "within tolerance: rmse = 0 " in res.summary()

    def test_offset(adsref_check):
        img = render().rgb + 0.05
        img[8:11, 12:15] += 0.3 + 0.01 * np.arange(9).reshape(3, 3, 1)   # a 3 x 3 patch, brightest at its end
        np.save("offset.npy", img)
        adsref_check(img, scene=str(SCENE_FILE))

    @pytest.mark.parametrize("tol", [0.06, 0.04])
    def test_tol(adsref_check, tol):
        adsref_check(render().rgb + 0.05, scene=scene(), tol=tol)

    def test_psnr(adsref_check):
        adsref_check(render().rgb + 0.05, scene=scene(), metric="psnr", tol=60)

    @pytest.mark.parametrize("mask", ["covered", "all"])
    def test_background(adsref_check, mask):
        res = render()
        img = res.rgb.copy()
        img[~res.mask] += 0.5                 # only pixels the scene does not cover
        adsref_check(img, scene=scene(), mask=mask)

    def test_radiance(adsref_check):
        # in float64, as check divides its reference: the same numbers exactly
        res = adsref_check(render().rgb.astype(np.float64) / math.pi, scene=scene(), convention="radiance", tol=0)
        assert res.value == 0.0

    def test_ads(adsref_check):
        adsref_check(render().rgb.astype(np.float64) / math.pi, scene=scene())

    @pytest.mark.parametrize("lights", ["blender", None])
    def test_blender_image(adsref_check, lights):
        img = adsref.render(adsref.load_scene("small.toml", lights="blender")).rgb
        adsref_check(img, scene="small.toml", lights=lights)

    def test_neither(adsref_check):
        with pytest.raises(TypeError, match="exactly one of scene= .* and baseline="):
            adsref_check(render().rgb)

    def test_both(adsref_check):
        with pytest.raises(TypeError, match="exactly one"):
            adsref_check(render().rgb, scene=scene(), baseline="x")

    def test_lights_with_baseline(adsref_check):
        with pytest.raises(TypeError, match="lights="):
            adsref_check(render().rgb, baseline="x", lights="blender")
"""


def test_scene_checks(inner, ref, tmp_path):
    """One inner session of scene checks (a session costs seconds): each inner test is one case below."""
    rgb, mask = ref
    # the glTF file's point lights read as Blender's exporter writes them, or as glTF says: different images
    glb = bundled.path("point_lights")
    inner.makefile(".toml", small=f'gltf = "{glb}"\n[render]\nwidth = 32\nheight = 24\nssaa = 1\n')
    inner.makepyfile(SCENE_TESTS)
    result = _run(inner, "-v")
    out = result.stdout.str()
    outcome = dict(re.findall(r"::(test_\S+) (PASSED|FAILED)", out))
    assert outcome == {
        "test_own_render": "PASSED", "test_offset": "FAILED", "test_tol[0.06]": "PASSED", "test_tol[0.04]": "FAILED",
        "test_psnr": "FAILED", "test_background[covered]": "PASSED", "test_background[all]": "FAILED",
        "test_radiance": "PASSED", "test_ads": "FAILED", "test_blender_image[blender]": "PASSED",
        "test_blender_image[None]": "FAILED", "test_neither": "PASSED", "test_both": "PASSED",
        "test_lights_with_baseline": "PASSED"}, out

    # an offset of 0.05 on every pixel and 0.35 to 0.43 more on a covered 3 x 3 patch: the RMSE over the covered
    # pixels
    err = np.full(mask.shape, 0.05)
    err[8:11, 12:15] += 0.3 + 0.01 * np.arange(9).reshape(3, 3)
    assert mask[8:11, 12:15].all()
    rmse = math.sqrt(np.mean(err[mask] ** 2))
    assert f"AssertionError: OUTSIDE tolerance: rmse = {rmse:.6g} (tolerance 0.01; fails when > it)" in out
    # regions are 4 x 4 (max(4, 24 // 8)): the patch lies in the one at rows 8-11, cols 12-15, its largest error
    # at its last pixel
    assert "worst region: rows 8-11, cols 12-15" in out and "worst pixel there (row 10, col 14)" in out
    # the message is what `adsref check` prints for the same image and scene, line for line
    (tmp_path / "scene.toml").write_text(SCENE_TOML)
    buf = io.StringIO()
    with redirect_stdout(buf):
        code = cli.main(["check", str(inner.path / "offset.npy"), "--scene", str(tmp_path / "scene.toml")])
    assert code == 1
    printed = buf.getvalue().strip().splitlines()
    assert len(printed) == 3 and printed[-1].startswith("worst region: ")
    for line in printed:
        assert f"E       {line}" in out or f"AssertionError: {line}" in out
    assert "report:" not in out                      # no --adsref-report: no report line

    # tol: 0.06 passes (above 0.05, a constant offset's RMSE), 0.04 fails and is the tolerance printed
    assert "OUTSIDE tolerance: rmse = 0.05 (tolerance 0.04; fails when > it)" in out
    # psnr: 20 log10(peak / rmse) with peak the reference's largest value over the covered pixels
    psnr = 20 * math.log10(rgb[mask].max() / 0.05)
    assert f"OUTSIDE tolerance: psnr = {psnr:.6g} (tolerance 60; fails when < it)" in out
    # mask: 0.5 added on the k uncovered pixels of n; covered passes, all sees 0.5 sqrt(k / n)
    k, n = int((~mask).sum()), mask.size
    assert 0 < k < n
    assert f"rmse = {0.5 * math.sqrt(k / n):.6g} (tolerance 0.01" in out
    # convention: the render / pi is the radiance reference exactly; against ads it is off by (1 - 1/pi) of it
    expected = (1 - 1 / math.pi) * math.sqrt(np.mean(rgb[mask] ** 2))
    assert f"OUTSIDE tolerance: rmse = {expected:.6g} (tolerance 0.01" in out


BASELINE_TESTS = """
    import numpy as np
    from conftest import image

    OFFSET = {offset}

    def test_float(adsref_check):
        res = adsref_check(image() + OFFSET, baseline="ball")
        assert res.value == 0.0

    def test_8bit(adsref_check):
        from adsref.materials.colors import to_srgb8
        codes = to_srgb8(image())
        codes[3:7, 4:8] = 200 + OFFSET * 1000   # 16 pixels: code 200, or 250 after the change
        np.save("codes.npy", codes)
        adsref_check(codes, baseline="ball8")
"""


def test_baseline_generate_then_compare(inner):
    inner.makepyfile(BASELINE_TESTS.format(offset=0.0))
    # a missing baseline fails and says how to write it
    result = _run(inner)
    result.assert_outcomes(failed=2)
    out = result.stdout.str()
    assert f"no baseline image {inner.path / 'baseline' / 'ball.exr'}" in out
    assert "--adsref-generate" in out and "test_baseline_generate_then_compare.py::test_float" in out

    # --adsref-generate writes them (beside the test file, in baseline/) and reports the tests as skipped
    result = _run(inner, "-rs", "--adsref-generate")
    result.assert_outcomes(skipped=2)
    out = result.stdout.str()
    exr, png = inner.path / "baseline" / "ball.exr", inner.path / "baseline" / "ball8.png"
    assert f"baseline written (--adsref-generate): {exr}" in out and str(png) in out
    from PIL import Image

    with Image.open(png) as im:                   # the 8-bit baseline holds the codes exactly
        assert np.array_equal(np.asarray(im.convert("RGB")), np.load(inner.path / "codes.npy"))

    # compared: the same images pass, with an RMSE of exactly 0 (the test asserts it)
    _run(inner).assert_outcomes(passed=2)

    # a changed image fails against the stored one: 0.05 everywhere, and 16 8-bit pixels from code 200 to 250
    inner.makepyfile(BASELINE_TESTS.format(offset=0.05))
    result = _run(inner)
    result.assert_outcomes(failed=2)
    out = result.stdout.str()
    assert "OUTSIDE tolerance: rmse = 0.05 (tolerance 0.01; fails when > it)" in out
    assert "reference: the baseline ball.exr (linear float32, as stored)" in out
    from adsref.materials.colors import decode8

    d = decode8(np.array([250], np.uint8))[0] - decode8(np.array([200], np.uint8))[0]
    n = 32 * 24
    assert f"rmse = {d * math.sqrt(16 / n):.6g}" in out         # 16 pixels, all three channels, of n
    assert "reference: the baseline ball8.png (8-bit sRGB), decoded as the image was" in out


def test_baseline_dir_option(inner):
    inner.makepyfile(BASELINE_TESTS.format(offset=0.0))
    _run(inner, "--adsref-generate", "--adsref-baseline-dir", "stored/images").assert_outcomes(skipped=2)
    assert (inner.path / "stored" / "images" / "ball.exr").is_file()
    assert not (inner.path / "baseline").exists()
    _run(inner, "--adsref-baseline-dir", "stored/images").assert_outcomes(passed=2)


def test_two_checks_cannot_write_one_baseline_and_true_names_by_module_class_and_test(inner):
    """--adsref-generate: the second check that would write the same file in the run fails, naming the first
    (before: both reported skipped, the second's image kept, so the next run failed the first); baseline=True
    names the file by module, class and test, so two files' test_x in one folder are two baselines."""
    inner.makepyfile(test_shared="""
        import pytest
        from conftest import image

        @pytest.mark.parametrize("k", [1.0, 1.5])
        def test_shared(adsref_check, k):
            adsref_check(image() * k, baseline="shared")

        class TestBall:
            def test_x(self, adsref_check):
                adsref_check(image(), baseline=True)
    """, test_other="""
        from conftest import image

        def test_x(adsref_check):
            adsref_check(image() * 0.5, baseline=True)
    """)
    result = _run(inner, "--adsref-generate")
    result.assert_outcomes(skipped=3, failed=1)
    result.stdout.fnmatch_lines(["*baseline*shared.exr was already written in this run by "
                                 "test_shared.py::test_shared[[]1.0[]]*"])
    names = sorted(p.name for p in (inner.path / "baseline").iterdir())
    assert names == ["shared.exr", "test_other.test_x.exr", "test_shared.TestBall.test_x.exr"], names
    _run(inner).assert_outcomes(passed=3, failed=1)   # [1.5] against [1.0]'s image: the refusal's point


def test_generate_does_not_hide_a_failing_test(inner):
    inner.makepyfile("""
        from conftest import image

        def test_then_fails(adsref_check):
            adsref_check(image(), baseline="later")
            assert False, "the test's own assertion"
    """)
    result = _run(inner, "--adsref-generate")
    result.assert_outcomes(failed=1)
    assert "the test's own assertion" in result.stdout.str()
    assert (inner.path / "baseline" / "later.exr").is_file()


class _Page(HTMLParser):
    """The report's sections (id, class), image sources and text."""

    def __init__(self):
        super().__init__()
        self.sections, self.images, self.text = [], [], []

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag == "section":
            self.sections.append((a.get("id"), a.get("class")))
        if tag == "img":
            self.images.append(a["src"])

    def handle_data(self, data):
        self.text.append(data)


def test_report_page(inner):
    inner.makepyfile("""
        from conftest import render, scene

        def test_a_pass(adsref_check):
            adsref_check(render().rgb, scene=scene())

        def test_b_fail(adsref_check):
            adsref_check(render().rgb + 0.05, scene=scene())

        def test_c_two_checks(adsref_check):
            adsref_check(render().rgb, scene=scene())
            adsref_check(render().rgb * 1.5, scene=scene())

        def test_d_missing(adsref_check):
            adsref_check(render().rgb, baseline="none")
    """)
    result = _run(inner, "--adsref-report", "out/report")
    result.assert_outcomes(passed=1, failed=3)
    index = inner.path / "out" / "report" / "index.html"
    out = result.stdout.str()
    assert f"adsref report: {index} (5 checks, 3 failed)" in out
    page = _Page()
    page.feed(index.read_text())
    classes = [c for _, c in page.sections]
    assert classes == ["fail", "fail", "fail", "pass", "pass"]        # failures first, then in run order
    ids = [i for i, _ in page.sections]
    assert ids[0].startswith("test_b_fail-") and ids[1].startswith("test_c_two_checks-") and ids[1].endswith("-2")
    assert ids[2].startswith("test_d_missing-") and ids[3].startswith("test_a_pass-")
    assert ids[4].startswith("test_c_two_checks-") and ids[4].endswith("-1")
    # each failure message ends with its entry's address on the page
    for i in ids[:3]:
        assert f"report: {index}#{i}" in out
    # images: three per compared check (image, reference, heat map), one for the missing baseline
    assert len(page.images) == 4 * 3 + 1
    for src in page.images:
        assert (index.parent / src).is_file() and (index.parent / src).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    text = "".join(page.text)
    assert "5 checks: 3 failed, 2 passed" in text
    assert "OUTSIDE tolerance: rmse = 0.05 (tolerance 0.01; fails when > it)" in text
    assert "rmse = 0.05, tolerance 0.01" in text and "no baseline image" in text
    assert not list(index.parent.rglob(".*.tmp*"))                 # no temporary file left behind


def test_options_and_usage_errors(inner):
    out = _run(inner, "--help").stdout.str()
    for flag in ("--adsref-baseline-dir", "--adsref-generate", "--adsref-report"):
        assert flag in out
    inner.makefile(".txt", taken="x")
    inner.makepyfile("def test_x(adsref_check):\n    pass\n")
    result = _run(inner, "--adsref-report", "taken.txt")
    assert result.ret == pytest.ExitCode.USAGE_ERROR
    assert "taken.txt" in result.stderr.str() and "not a directory" in result.stderr.str()


def test_entry_point_is_declared():
    data = tomllib.loads((ROOT / "pyproject.toml").read_text())
    assert data["project"]["entry-points"]["pytest11"] == {"adsref": PLUGIN}
    module = importlib.import_module(PLUGIN)
    assert callable(module.pytest_addoption) and hasattr(module, "adsref_check")


def test_installed_entry_point_loads_the_plugin(request):
    ep = _installed()
    if ep is None:
        pytest.skip("adsref is not installed with its pytest11 entry point here (a source tree); "
                    "`pip install .` registers it")
    assert ep.value == PLUGIN
    module = ep.load()
    assert module is importlib.import_module(PLUGIN)
    assert request.config.pluginmanager.get_plugin("adsref") is module
    assert callable(request.getfixturevalue("adsref_check"))


def test_loading_the_plugin_does_not_import_the_renderer():
    """pytest loads the plugin in every run of a project that has adsref installed, so loading it must not pay for
    the renderer (trimesh, scipy, drjit's bindings: about 1.5 s before adsref's names were imported on first
    use); the fixture imports what it needs when a test calls it."""
    import subprocess
    import sys

    code = ("import sys, adsref.testing.plugin\n"
            "heavy = [m for m in ('trimesh', 'scipy', 'drjit', 'mitsuba', 'adsref.pipeline.render') if m in sys.modules]\n"
            "print(heavy)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.strip()
    assert out == "[]", out


def test_report_numbers_that_came_back_through_json():
    """A pytest-xdist worker's entries reach the controller through JSON, where an infinite PSNR (an identical
    image) is the string "inf": the page shows it instead of failing on format(.4g) (before: ValueError)."""
    from adsref.testing.plugin import _g

    assert _g(float("inf")) == "inf" and _g("inf") == "inf" and _g(None) == "undefined"
    assert _g(0.012345678) == "0.01235"      # .4g of the float
