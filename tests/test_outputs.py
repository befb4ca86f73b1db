"""Outputs and the command line: formats, exit codes, ``import adsref`` without Mitsuba, skipped terms."""

import subprocess
import sys

import numpy as np
import pytest

import adsref
from adsref.lights import spot
from adsref.shaders import ads
from adsref.materials.colors import linear_to_srgb, srgb_to_linear
from adsref.report.images import read_image
from adsref.scene import bundled

SCENE = {
    "render": {"width": 40, "height": 30},
    "camera": {"position": [0, 2, 3], "target": [0, 0, 0]},
    "ambient": {"color": [0.1, 0.1, 0.1]},
    "objects": [{"mesh": "plane", "size": 4, "material": {"diffuse": [0.8, 0.6, 0.4], "ambient": [0.8, 0.6, 0.4]}}],
    "lights": [{"type": "point", "position": [0, 1, 0], "color": [3, 3, 3]}],
}


def test_srgb_transfer_known_values():
    """IEC 61966-2-1: linear 0.5 encodes to 0.7353569830524495; 0.0031308 is the linear segment's end (12.92x)."""
    np.testing.assert_allclose(linear_to_srgb(np.array([0.0, 0.0031308, 0.5, 1.0])),
                               [0.0, 0.0031308 * 12.92, 0.7353569830524495, 1.0], rtol=1e-6)
    np.testing.assert_allclose(srgb_to_linear(linear_to_srgb(np.linspace(0, 1, 11))), np.linspace(0, 1, 11), atol=1e-12)


@pytest.mark.parametrize("suffix", [".exr", ".png", ".npy"])
def test_cli_render_writes_each_format(tmp_path, suffix):
    scene = tmp_path / "s.toml"
    scene.write_text(bundled.path("showcase").read_text())
    out = tmp_path / f"img{suffix}"
    r = subprocess.run([sys.executable, "-m", "adsref.cli", "render", str(scene), "-o", str(out), "--backend",
                        "numpy"], capture_output=True, text=True)   # one backend on both sides: files compared exactly
    assert r.returncode == 0, r.stderr
    ref = adsref.render(adsref.load_scene(scene), backend="numpy").rgb
    img = read_image(out)
    assert img.shape == ref.shape
    if suffix == ".png":
        np.testing.assert_allclose(img, np.round(linear_to_srgb(np.clip(ref, 0, 1)) * 255) / 255, atol=1e-9)
    else:
        np.testing.assert_array_equal(img, ref.astype(np.float64))  # HDR kept exactly, values above 1 included
        if suffix == ".exr":
            assert ref.max() > 1.0


def test_cli_exit_codes(tmp_path, capsys):
    """The status ``adsref.cli.main`` returns for a bad suffix and a missing scene, with its message; the
    process's own exit status through ``python -m adsref.cli`` once, for a usage error (argparse's exit)."""
    from adsref import cli

    assert cli.main(["render", str(bundled.path("showcase")), "-o", str(tmp_path / "x.jpg")]) == 2
    assert "expected an output ending in" in capsys.readouterr().err
    assert cli.main(["render", str(tmp_path / "none.toml"), "-o", str(tmp_path / "x.png")]) == 2
    assert "scene file not found" in capsys.readouterr().err
    usage = subprocess.run([sys.executable, "-m", "adsref.cli", "render"], capture_output=True, text=True)
    assert usage.returncode == 2


def test_import_does_not_import_mitsuba():
    """Issue 2: ``import adsref`` imports neither Mitsuba nor drjit; rendering never imports Mitsuba, and the
    numpy backend not drjit either (the Phong kernel imports drjit on first use)."""
    code = ("import sys, adsref; m = lambda: ('mitsuba' in sys.modules, 'drjit' in sys.modules); a = m(); "
            "adsref.render(adsref.Scene(), backend='numpy'); b = m(); adsref.render(adsref.Scene()); "
            "print(a, b, 'mitsuba' in sys.modules)")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert r.stdout.strip() == "(False, False) (False, False) False"


def test_import_reads_the_version_on_first_use():
    """``import adsref`` does not read the installed metadata (importlib.metadata and the email package behind it:
    about 70 ms of a fresh process); ``adsref.__version__`` reads it when asked, the installed version."""
    code = ("import sys; before = 'importlib.metadata' in sys.modules; import adsref\n"
            "after = 'importlib.metadata' in sys.modules; from importlib.metadata import version\n"
            "print(before, after, adsref.__version__ == version('adsref'), '__version__' in dir(adsref))")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    if r.stdout.startswith("True"):
        pytest.skip("this interpreter imports importlib.metadata at start-up (a .pth file)")
    assert r.stdout.strip() == "False False True True", r.stdout + r.stderr


# where a term is computed: the lighting equations are written once (adsref.shaders.ads, adsref.lights.spot) and
# run eagerly on numpy or are recorded into the drjit kernel, so one hook serves both backends
SPECULAR_HOOK = lambda mp, f: mp.setitem(ads.SPECULAR, "phong", f)  # noqa: E731
SPOT_HOOK = lambda mp, f: mp.setattr(spot, "factor", f)  # noqa: E731


def test_no_specular_work_when_every_ks_is_zero(monkeypatch, backend):
    """Every ks is zero: the specular term must not be computed (its function raises if called)."""

    def boom(*a, **k):
        raise AssertionError("specular evaluated")

    SPECULAR_HOOK(monkeypatch, boom)
    res = adsref.render(adsref.scene_from_dict(SCENE), backend=backend)
    assert res.stats["specular_pass"] is False and res.mask.any() and res.stats["backend"].startswith(backend)
    with_ks = {**SCENE, "objects": [{**SCENE["objects"][0], "material": {"specular": [0.5, 0.5, 0.5]}}]}
    with pytest.raises(AssertionError, match="specular evaluated"):
        adsref.render(adsref.scene_from_dict(with_ks), backend=backend)


def test_no_spot_maths_without_spots(monkeypatch, backend):

    def boom(*a, **k):
        raise AssertionError("spot evaluated")

    SPOT_HOOK(monkeypatch, boom)
    adsref.render(adsref.scene_from_dict(SCENE), backend=backend)
    spot = {**SCENE, "lights": [{"type": "spot", "position": [0, 1, 0], "direction": [0, -1, 0]}]}
    with pytest.raises(AssertionError, match="spot evaluated"):
        adsref.render(adsref.scene_from_dict(spot), backend=backend)


def test_timings_and_layers_present():
    res = adsref.render(adsref.scene_from_dict(SCENE))
    assert set(res.layers) == {"ambient", "diffuse", "specular"}
    assert all(v.dtype == np.float32 and v.shape == (30, 40, 3) for v in res.layers.values())
    assert res.mask.dtype == bool and res.rgb.dtype == np.float32
    assert {"geometry", "setup", "raster", "shade", "resolve", "total"} <= set(res.timings)
