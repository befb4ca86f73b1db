"""``adsref study engines`` (quick run): the formulas' headline numbers against values derived here by hand, the
readings against Mitsuba where the answer is known in advance, the write-up; with an engine where one runs.

The study runs once with every engine switched off (the part that must work with no engine installed: a test
double of :func:`adsref.engines.render_engine` raising :class:`~adsref.engines.EngineUnavailable`); the engine
part renders ``spot.glb`` with three.js where three.js runs, else skips with the reason."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy.integrate import quad

from adsref import engines as registry
from adsref import schemas
from adsref.studies import run_study

I_CD, RANGE = 0.25, 1.5            # point_lights.glb's lights; four of them have range 1.5 m
W_PER_CD = 4 * math.pi / 683       # Blender's importer: W = cd 4 pi / 683


@pytest.fixture(scope="module")
def formulas_only(tmp_path_factory):
    out = tmp_path_factory.mktemp("study_engines")

    def off(name, *a, **k):
        raise registry.EngineUnavailable(name, "switched off for this test (the formulas and Mitsuba part)")

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(registry, "render_engine", off)
        study = run_study("engines", out, quick=True, variant="scalar_rgb")
    return study, out


def test_range_windows_and_floors_by_hand(formulas_only):
    """At d = 0.75 R the extension's window is 1 - 0.75^4 = 0.68359375 of inverse square; three.js, Babylon and
    Filament square it: 0.68359375^2 = 0.46730042.  Without a range three.js divides by max(d^2, 0.01): at
    5 cm 0.0025 / 0.01 = 0.25 of physics; Filament by max(d^2, 1e-4): at 5 mm 0.25 again, times its range-less
    window, negligible there; gltfio 1.53.4 gives a range-less light R_f = 10 m, so at 1 m that window is
    (1 - (1/10)^4)^2 = 0.99980001."""
    h = formulas_only[0].headline
    assert h["extension_window_075R_vs_physics"] == pytest.approx(1 - 0.75 ** 4, rel=1e-12)
    for e in ("squared_window", "babylon_window", "filament_window"):
        assert h[f"{e}_075R_vs_physics"] == pytest.approx((1 - 0.75 ** 4) ** 2, rel=1e-12)
    assert h["threejs_floor_ratio_5cm"] == pytest.approx(0.25, rel=1e-12)
    assert h["filament_floor_ratio_5mm"] == pytest.approx(0.25, rel=1e-8)
    assert h["filament_rangeless_radius_m"] == pytest.approx(10.0, rel=1e-9)
    assert h["filament_rangeless_ratio_1m"] == pytest.approx((1 - 1e-4) ** 2, rel=1e-12)


def test_eevee_influence_radius_by_hand(formulas_only):
    """EEVEE: R^2 = max(rgb) W / 100 / 0.01 = W for a white light, W = 0.25 cd 4 pi / 683 = pi / 683 W, so
    R = sqrt(pi / 683) = 0.067821 m; at 5 cm its window is (1 - (0.0025 / R^2)^2)^2 = 0.49645.  Cycles imports
    no range and has no window: exactly inverse square."""
    h = formulas_only[0].headline
    r2 = I_CD * W_PER_CD / 100 / 0.01
    assert h["eevee_influence_radius_m"] == pytest.approx(math.sqrt(r2), rel=1e-9)
    assert h["eevee_ratio_5cm"] == pytest.approx((1 - (0.05 ** 2 / r2) ** 2) ** 2, rel=1e-12)
    assert h["cycles_max_distance_deviation"] < 1e-12


def _ramp(th, i=15.0, o=30.0):
    ci, co = math.cos(math.radians(i)), math.cos(math.radians(o))
    return min(max((math.cos(th) - co) / (ci - co), 0.0), 1.0) ** 2


def _blend(th, i=15.0, o=30.0):
    """Blender's spot (Cycles kernel/light/spot.h): smoothstep((cos - cos(s/2)) / ((1 - cos(s/2)) b)), with
    the importer's s/2 = outer and b = 1 - inner / outer."""
    co, b = math.cos(math.radians(o)), 1 - i / o
    t = min(max((math.cos(th) - co) / ((1 - co) * b), 0.0), 1.0)
    return t * t * (3 - 2 * t)


def test_cones_against_hand_formulas(formulas_only):
    """spot.glb's 15/30 degree cone.  three.js' smoothstep of the ramp's t against t^2: the difference
    2 t^2 (1 - t) peaks at t = 2/3, 8/27.  Blender's blend and both flux ratios from the formulas written out
    here (scipy quadrature of f sin theta), independent of adsref's readings.  Babylon's ramp is the
    extension's."""
    h = formulas_only[0].headline
    assert h["threejs_cone_max_diff"] == pytest.approx(8 / 27, abs=1e-5)
    grid = np.radians(np.linspace(0, 30, 30001))
    assert h["blender_cone_max_diff"] == pytest.approx(max(_blend(t) - _ramp(t) for t in grid), abs=1e-4)
    edge = [math.radians(15), math.radians(21.13)]
    ramp = quad(lambda t: _ramp(t) * math.sin(t), 0, math.radians(30), points=edge)[0]
    smooth = quad(lambda t: (lambda x: x * x * (3 - 2 * x))(math.sqrt(_ramp(t))) * math.sin(t), 0,
                  math.radians(30), points=edge)[0]
    blend = quad(lambda t: _blend(t) * math.sin(t), 0, math.radians(30), points=edge)[0]
    assert h["threejs_cone_flux_ratio"] == pytest.approx(smooth / ramp, rel=2e-3)
    assert h["blender_cone_flux_ratio"] == pytest.approx(blend / ramp, rel=2e-3)
    assert h["babylon_cone_max_diff"] < 1e-12


def _fast_cos(x):
    """Filament's fast::cos (libs/math/include/math/fast.h), written out again here, in float64."""
    u = x / (2 * math.pi)
    u -= 0.25 + math.floor(u + 0.25)
    y = u * (16 * abs(u) - 8)
    return y + 0.225 * y * (abs(y) - 1)


def test_filament_fast_cos_by_hand(formulas_only):
    """fast::cos(30 deg): u = 1/12 - 1/4 = -1/6, y = -1/6 (16/6 - 8) = 8/9, y + 0.225 y (y - 1) = 8/9 (1 - 0.025)
    = 13/15 = 0.866667 (cos 30 deg = 0.866025): Filament's cone ends where cos theta = 13/15, at acos(13/15) =
    29.9264 degrees; its ramp over fast::cos(15 deg) = 35/36 (1 - 0.225/36) = 0.966146 against the extension's,
    largest difference on a 1e-4 degree grid (float32 in Filament and in the reading: to 1e-5)."""
    h = formulas_only[0].headline
    assert _fast_cos(math.radians(30)) == pytest.approx(13 / 15, rel=1e-12)
    assert h["filament_cone_edge_deg"] == pytest.approx(math.degrees(math.acos(13 / 15)), abs=2e-4)
    assert h["extension_cone_edge_deg"] == pytest.approx(30.0, abs=1e-6)
    co, ci = 13 / 15, 35 / 36 * (1 - 0.225 / 36)
    th = np.radians(np.linspace(0, 30, 300001))
    ours = np.clip((np.cos(th) - co) / (ci - co), 0, 1) ** 2
    ext = np.clip((np.cos(th) - math.cos(math.radians(30))) / (math.cos(math.radians(15)) - math.cos(math.radians(30))),
                  0, 1) ** 2
    assert h["filament_cone_max_diff"] == pytest.approx(float(np.max(np.abs(ours - ext))), abs=1e-4)


def test_readings_against_mitsuba_where_the_answer_is_known(formulas_only):
    """directional.glb: a directional light has no distance law and no cone, so every reading is physics (Blender's
    683 undone) on the unshadowed interior, to float rounding.  point_lights.glb: Cycles' reading is inverse
    square, physics to the pixel filter; EEVEE's radius (0.068 m) is far short of the floor 0.5 m below the
    lights: exactly no light.  spot.glb: the extension's window 1 - (d/6)^4 for d from 2 m to 2 / cos 30 deg
    = 2.309 m keeps between 0.9781 and 0.9877 of physics' light."""
    h = formulas_only[0].headline
    for e in registry.ENGINE_NAMES:
        assert h[f"directional_{e}_reading_median"] < 1e-5
        assert h[f"directional_{e}_reading_power"] == pytest.approx(1.0, abs=1e-4)
    assert h["point_lights_cycles_reading_median"] < 1e-2
    assert h["point_lights_eevee_reading_power"] == 0.0
    lo, hi = 1 - (2 / math.cos(math.radians(30)) / 6) ** 4, 1 - (2 / 6) ** 4
    assert lo - 2e-3 < h["spot_khronos_reading_power"] < hi + 2e-3
    assert h["engines_rendered"] == 0 and math.isnan(h["cycles_vs_mitsuba_median"])


def test_write_up(formulas_only):
    study, out = formulas_only
    for f in ("README.md", "index.html", "results.json", "engines_distance.png", "engines_cone.png",
              "engines_images.png", "engines_angle.png"):
        assert (out / f).is_file(), f
    data = json.loads((out / "results.json").read_text())
    schemas.validate("study-results", data)
    readme = (out / "README.md").read_text()
    assert "0.467" in readme and "No engine could run here" in readme
    assert "switched off for this test" in readme          # each engine's reason, in the scenes' tables


@pytest.fixture(scope="module")
def spot_with_threejs(tmp_path_factory):
    reason = registry.availability("threejs")
    if reason is not None:
        pytest.skip(f"three.js cannot run here: {reason}")
    from adsref.engines.lineup import run_lineup

    return run_lineup("spot", tmp_path_factory.mktemp("spot"), ("threejs",), width=80, height=60, spp=4,
                      variant="scalar_rgb")


def test_engine_images_enter_the_study_where_the_engine_runs(spot_with_threejs):
    """three.js' image of spot.glb against the angle from the axis follows its reading's profile (three.js is its
    reading: adsref check's 1e-2 holds per pixel, so the bins' medians agree to it; 0.9 % at most measured, in the
    bins near the cone's edge, which hold few pixels of an 80 x 60 image) and the image panel shows the engine,
    not its reading."""
    from adsref.studies.engines import measure, writeup

    prof = measure.angle_profiles(spot_with_threejs, np.arange(0.0, 32.5, 0.5))
    inside = prof["theta"] < 28          # the last bins before the edge hold a few pixels each
    both = inside & np.isfinite(prof["threejs"]) & np.isfinite(prof["reading:threejs"])
    assert both.sum() > 30
    rel = np.abs(prof["threejs"][both] / prof["reading:threejs"][both] - 1)
    assert np.median(rel) < 1e-3 and np.max(rel) < 2e-2
    assert writeup.checks_finding({"spot": spot_with_threejs}).endswith("1 of the 1 engine images pass: every one.")
    fig = writeup.images_figure({"spot": spot_with_threejs}).figure
    assert [a.get_title() for a in fig.axes[:2]] == ["physics (Mitsuba)", "threejs"]
