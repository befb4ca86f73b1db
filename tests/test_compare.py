"""`adsref compare` and `adsref mitsuba`: the report a person opens, metrics.json, exit codes; adsref.testing."""

import json
import subprocess
import sys

import numpy as np
import pytest

import adsref
from adsref import testing
from adsref.harness.comparison import compare
from adsref.scene import bundled

CONFIGS = bundled.data_dir()


def test_compare_cli_writes_report(tmp_path):
    out = tmp_path / "report"
    r = subprocess.run([sys.executable, "-m", "adsref.cli", "compare", str(CONFIGS / "validation_phong.toml"),
                        "--out", str(out), "--spp", "16", "--variant", "scalar_rgb", "--ref-spp", "32"],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert "mitsuba pass 1/3" in r.stderr and "report:" in r.stderr  # progress while Mitsuba renders
    data = json.loads((out / "metrics.json").read_text())
    assert data["schema_version"] == 1
    assert set(data["covered"]) >= {"rmse", "relmse", "max_abs", "psnr", "cie2000_mean", "flip_mean", "psnr_peak"}
    assert set(data["timings"]) == {"adsref_s", "adsref_cold_s", "mitsuba_s"}
    assert data["compared"] == "diffuse + specular"
    assert data["covered"]["rmse"] < 0.01          # the Phong validation scene agrees closely
    assert len(data["curves"]) == 3 + 9            # 3 Mitsuba spp levels, 3 shading modes x 3 ssaa levels
    page = (out / "index.html").read_text()
    for png in ("adsref.png", "mitsuba.png", "diff.png", "flip.png", "curve.png"):
        assert (out / png).is_file() and png in page
    assert "<table>" in page and "error against run time" in page


def test_mitsuba_cli_and_bad_arguments(tmp_path):
    out = tmp_path / "m.exr"
    r = subprocess.run([sys.executable, "-m", "adsref.cli", "mitsuba", str(CONFIGS / "validation_lambert.toml"),
                        "-o", str(out), "--spp", "4", "--variant", "scalar_rgb"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert "Mitsuba variant scalar_rgb" in r.stderr and out.is_file()
    bad = subprocess.run([sys.executable, "-m", "adsref.cli", "mitsuba", str(CONFIGS / "validation_lambert.toml"),
                          "-o", str(out), "--spp", "0"], capture_output=True, text=True)
    assert bad.returncode == 2 and "positive integer" in bad.stderr


def test_compare_is_one_call_with_metrics_and_timings():
    scene = adsref.load_scene(CONFIGS / "validation_lambert.toml")
    comp = compare(scene, spp=16, variant="scalar_rgb")
    assert comp.compared == "diffuse"
    assert comp.timings["adsref_s"] > 0 and comp.timings["mitsuba_s"] > 0 and comp.timings["adsref_cold_s"] > 0
    assert comp.summary()["covered"] == comp.metrics["covered"] and comp.summary()["all"] == comp.metrics["all"]
    assert comp.metrics["covered"]["psnr"] > 40
    assert comp.summary()["mitsuba"]["passes"] == ["light 0 (point)", "light 1 (spot)", "light 2 (directional)"]


@pytest.mark.parametrize("name", testing.GOLDEN_SCENES)
def test_golden_images_match_current_renders(name):
    """The bundled goldens are adsref renders; regenerate with `python -m adsref.testing --update` on purpose."""
    img = adsref.render(adsref.load_scene(CONFIGS / f"{name}.toml")).rgb
    testing.assert_matches_golden(img, name, metric="max_abs", tol=1e-5)


def test_testing_helpers_fail_with_where_and_how_much():
    ref = testing.golden_image("validation_lambert")
    bad = ref.copy()
    bad[10, 20] += 0.5
    with pytest.raises(AssertionError, match=r"max_abs = 0\.5 > tolerance 0\.01 .* pixel \(row 10, col 20\)"):
        testing.assert_image_close(bad, ref, metric="max_abs", tol=0.01)
    with pytest.raises(AssertionError, match=r"p99 .* > 0\.001"):
        testing.assert_relative_error(ref * 1.01, ref, p99=1e-3, mask=ref.sum(-1) > 0)
    with pytest.raises(AssertionError, match="psnr"):
        testing.assert_image_close(ref * 1.5, ref, metric="psnr", tol=60)
    with pytest.raises(AssertionError, match="non-finite"):
        nan = ref.copy()
        nan[0, 0] = np.nan
        testing.assert_image_close(nan, ref, tol=1)
    assert testing.assert_image_close(ref, ref, metric="rmse", tol=0.0) == 0.0


def test_warm_time_is_the_same_backends_second_run_of_the_same_work(monkeypatch):
    """compare()'s warm adsref time and each curve setting's time: the second of two renders with the same outputs,
    the second on the backend the first ran (before: the cold render made no layers, so the warm one paid the
    layered kernel's first launch, 540 ms against 28 ms on a fresh machine; and ``auto`` could differ between
    the two).  The report says which backend ran."""
    import adsref.harness.comparison as C

    calls = []

    def recording_render(scene, layers=True, progress=None, backend=None):
        res = adsref.render(scene, layers=layers, progress=progress, backend=backend)
        calls.append((scene.render.shading, scene.render.ssaa, layers, backend, res.stats["backend"]))
        return res

    monkeypatch.setattr(C, "render", recording_render)
    scene = adsref.load_scene(CONFIGS / "validation_lambert.toml")
    comp = compare(scene, spp=4, variant="scalar_rgb", curves=True, ref_spp=4, spp_levels=(1,), ssaa_levels=(1, 2),
                   shading_modes=("flat", "phong"))
    assert len(calls) == 2 + 2 * 4                 # the comparison and four curve settings, each rendered twice
    for cold, warm in zip(calls[::2], calls[1::2]):
        assert cold[:3] == warm[:3]                # the same shading, ssaa and outputs
        assert warm[2] is True                     # both make the layers the comparison reads
        assert warm[4] == cold[4]                  # the same backend ran both
        assert warm[3] == ("drjit" if cold[4].startswith("drjit") else "numpy")   # the second forced onto it
    assert comp.summary()["adsref"]["backend"] == calls[1][4]
    assert [r["backend"] for r in comp.curves if r["renderer"] == "adsref"] == [c[4] for c in calls[3::2]]


def test_warm_time_of_a_shadow_mapped_scene_draws_its_maps(monkeypatch):
    """The shadow maps are the technique's per-frame cost, so the warm render draws them again rather than reading
    the cold render's cached maps (before: a map point's warm time left the drawing out)."""
    import adsref.shadows.visibility as vis
    from adsref.harness.comparison import render_twice

    drawn = []

    class CountingMaps(vis.LightMaps):
        def __init__(self, *args, **kw):
            drawn.append(args[0])
            super().__init__(*args, **kw)

    monkeypatch.setattr(vis, "LightMaps", CountingMaps)
    scene = adsref.scene_from_dict({
        "render": {"width": 48, "height": 36, "shadows": "map", "shadow_map": {"size": 128}},
        "camera": {"position": [0, 2, 4], "target": [0, 0, 0]},
        "objects": [{"mesh": "plane", "size": 4}, {"mesh": "sphere", "radius": 0.5, "translate": [0, 0.6, 0]}],
        "lights": [{"type": "spot", "position": [0, 3, 0.5], "direction": [0, -1, -0.1], "inner": 20, "outer": 35}]})
    render_twice(scene)
    assert len(drawn) == 2                   # one spot light's map, drawn for each of the two renders
