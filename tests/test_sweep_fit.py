"""Sweeps in fit mode (``[harness] fit = [KEY, ...]``: one :func:`adsref.fit` per point against its Mitsuba
reference).

The known value: Mitsuba's ``point`` emitter is inverse square (``I / d^2``, src/emitters/point.cpp) and adsref's
convention is ``E = pi I`` with the light's colour as ``I``, so over an unoccluded Lambertian floor the lecture's
attenuation that matches Mitsuba is ``[0, 0, 1]``: a fit of ``attenuation[2]`` started at 0.5 or at 3 must find 1
(to the few-per-mille noise of 4 spp over interior pixels).  The row's numbers are checked against
:func:`adsref.fit` called directly on the same scene and the saved reference.
"""

from __future__ import annotations

import copy

import numpy as np
import pytest

from adsref.cli import main
from adsref.errors import SceneError
from adsref.sweep.plan import make_plan
from adsref.sweep.spec import load_sweep

FLOOR = {
    "render": {"width": 32, "height": 24, "shading": "phong"},
    "camera": {"position": [0, 4, 4], "target": [0, 0, 0], "fov": 50},
    "objects": [{"mesh": "plane", "size": 4, "material": {"diffuse": [0.7, 0.5, 0.3], "specular": [0, 0, 0]}}],
    "lights": [{"type": "point", "position": [0, 1, 0], "color": [2, 2, 2]}],
}


def _sweep(fit=("lights[0].attenuation[2]",), axes=None, **harness) -> dict:
    axes = axes if axes is not None else [{"key": "lights[0].attenuation", "values": [[0, 0, 0.5], [0, 0, 3]]}]
    return {"title": "fit", "scene": copy.deepcopy(FLOOR), "axes": axes,
            "harness": {"spp": 4, "variant": "scalar_rgb", "fit": list(fit), "fit_mask": "interior", **harness}}


@pytest.fixture(scope="module")
def fitted(tmp_path_factory):
    from adsref.sweep.run import execute

    out = tmp_path_factory.mktemp("fit") / "out"
    df, run = execute(_sweep(), out, workers=1, retries=0, progress=False, report=True)
    return df, run, out


def test_each_point_recovers_inverse_square(fitted):
    """Both starting points reach Mitsuba's 1/d^2 (attenuation[2] = 1) from below and above."""
    df, run, _ = fitted
    assert list(df["status"]) == ["ok", "ok"]
    for _, row in df.iterrows():
        assert row["fitted.lights[0].attenuation[2]"] == pytest.approx(1.0, abs=0.02)
        assert 0 < row["stderr.lights[0].attenuation[2]"] < 0.01
        assert row["rmse"] < row["initial_rmse"] / 5       # the fit explains most of the start's error
        assert row["fit_metric"] == "rmse" and row["fit_mask"] == "interior" and row["fit_iterations"] >= 2
        assert row["adsref_s"] >= row["fit_s"] > 0
    # the attenuation is adsref-only: Mitsuba renders both points' scene once
    assert run.rendered == 1 and sorted(df["mitsuba_cached"]) == [False, True]
    # both fits end at the same optimum, so at the same error
    assert df["rmse"].iloc[0] == pytest.approx(df["rmse"].iloc[1], rel=1e-3)


def test_row_is_adsref_fit_against_the_shared_reference(fitted):
    """The row's numbers are adsref.fit's on the point's scene and the saved Mitsuba render (no other path)."""
    import adsref
    from adsref.harness.reference import load_reference
    from adsref.fitting.targets import rendered_target

    df, _, out = fitted
    row = df.iloc[1]
    scene = adsref.scene_from_dict({**copy.deepcopy(FLOOR), "lights": [dict(FLOOR["lights"][0],
                                                                             attenuation=[0, 0, 3])]})
    ref = load_reference(out / "references" / f"{row['reference']}.npz")
    res = adsref.fit(scene, ["lights[0].attenuation[2]"], rendered_target(ref), mask="interior")
    assert row["fitted.lights[0].attenuation[2]"] == pytest.approx(res.params["lights[0].attenuation[2]"], rel=1e-9)
    assert row["rmse"] == pytest.approx(res.final["rmse"], rel=1e-9)
    assert row["initial_rmse"] == pytest.approx(res.initial["rmse"], rel=1e-9)


def test_table_validates_and_report_shows_the_fit(fitted):
    from adsref import schemas

    _, _, out = fitted
    assert schemas.validate_table(out) == 2
    page = (out / "index.html").read_text()
    assert "fitted.lights[0].attenuation[2]" in page and "initial_rmse" in page
    assert (out / "images" / "pareto0_adsref.png").is_file()


def test_vector_keys_are_list_columns(tmp_path):
    """A colour's fitted value is a list of 3.  With attenuation [0, 0, 0.5] (adsref-only: Mitsuba still sees
    colour 2 at 1/d^2) the colour that matches is c / (0.5 d^2) = 2 / d^2, so c = 1 in every channel."""
    from adsref.sweep.run import execute

    sw = _sweep(fit=["lights[0].color"], axes=[{"key": "lights[0].attenuation", "values": [[0, 0, 0.5]]}])
    df, _ = execute(sw, tmp_path / "out", workers=1, retries=0, progress=False, report=False)
    np.testing.assert_allclose(np.asarray(df["fitted.lights[0].color"].iloc[0]), [1.0, 1.0, 1.0], rtol=0.02)
    assert len(df["stderr.lights[0].color"].iloc[0]) == 3


def test_compare_sweeps_keep_their_settings_and_columns():
    """Without harness.fit nothing changes: no fit settings in the harness (so the same point ids), no columns."""
    from adsref.sweep.store import schema

    sw = _sweep()
    del sw["harness"]["fit"], sw["harness"]["fit_mask"]
    plan = make_plan(load_sweep(sw))
    assert not plan.fit and all(set(p.harness) == {"spp", "mode", "variant", "specular"} for p in plan.points)
    assert not any(n.startswith(("fitted.", "initial_", "fit_")) for n in schema(plan.sweep.axes).names)


BAD = [
    (dict(fit="lights[0].color"), ["harness.fit", "non-empty array of key paths"]),
    (dict(fit=["lights[0]..color"]), ["harness.fit", "not a key path"]),
    (dict(fit=["camera.fov"]), ["harness.fit (camera.fov)", "not fittable"]),
    (dict(fit=["lights[0].position"]), ["harness.fit (lights[0].position)", "moves the light"]),
    (dict(fit=["lights[3].color"]), ["harness.fit (lights[3].color)", "out of range"]),
    (dict(fit_metric="psnr"), ["harness.fit_metric", "'rmse', 'relmse'"]),
    (dict(fit_mask="all"), ["harness.fit_mask", "'covered', 'interior'"]),
]


@pytest.mark.parametrize("harness,fragments", BAD, ids=[f"bad{i}" for i in range(len(BAD))])
def test_bad_fit_settings_name_the_file_and_key(tmp_path, harness, fragments):
    sw = _sweep()
    sw["harness"].update(harness)
    with pytest.raises(SceneError) as exc:
        make_plan(load_sweep(sw))
    text = str(exc.value)
    assert text.startswith("<sweep>: ") and "\n" not in text
    for f in fragments:
        assert f in text, (f, text)


def test_a_point_that_cannot_fit_names_its_axis():
    """A key the base scene fits but a point's scene does not (the light turned directional: no attenuation)."""
    sun = {"type": "directional", "direction": [0, -1, 0]}
    sw = _sweep(axes=[{"key": "lights[0]", "values": [FLOOR["lights"][0], sun]}])
    with pytest.raises(SceneError, match=r"^<sweep>: harness\.fit \(lights\[0\]\.attenuation\[2\]\) at axes\[0\] "
                                         r"\(lights\[0\] = \{'type': 'directional'.*not a fittable value of a "
                                         r"directional light"):
        make_plan(load_sweep(sw))


def test_fit_settings_need_harness_fit():
    sw = _sweep()
    del sw["harness"]["fit"]
    with pytest.raises(SceneError, match=r"harness\.fit_mask: only with harness\.fit"):
        load_sweep(sw)
    sw = _sweep(axes=[{"key": "harness.fit", "values": [["lights[0].color"]]}])
    with pytest.raises(SceneError, match=r"axes\[0\]\.key: harness\.fit is one list"):
        load_sweep(sw)


def test_metric_axis_and_the_command_line(tmp_path, capsys):
    """``harness.fit_metric`` is sweepable; a bad fit key through ``adsref sweep`` exits 2 with one line."""
    sw = _sweep(axes=[{"key": "harness.fit_metric", "values": ["rmse", "relmse"]}])
    plan = make_plan(load_sweep(sw))
    assert [p.harness["fit_metric"] for p in plan.points] == ["rmse", "relmse"]
    path = tmp_path / "sweep.toml"
    path.write_text('[harness]\nfit = ["render.ssaa"]\n[scene]\n[[scene.objects]]\nmesh = "plane"\n'
                    '[[scene.lights]]\ntype = "point"\nposition = [0, 1, 0]\n[[axes]]\nkey = "camera.fov"\n'
                    'values = [40]\n')
    code = main(["sweep", str(path), "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1
    assert err.startswith(f"adsref: error: {path}: harness.fit (render.ssaa)")
    assert not (tmp_path / "out").exists()
