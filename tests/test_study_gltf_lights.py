"""``adsref study gltf-lights`` (quick run): headline numbers against values derived here by hand or by Mitsuba."""

from __future__ import annotations

import math

import pytest
from scipy.integrate import quad

from adsref.studies import run_study


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    return run_study("gltf-lights", tmp_path_factory.mktemp("gltf_lights"), quick=True, variant="scalar_rgb")


def test_range_windows(study):
    h = study.headline
    # 1 - x^4 = 0.9 -> x = 0.1^(1/4); (1 - x^4)^2 = 0.9 -> x = (1 - sqrt 0.9)^(1/4)
    assert h["window_90_extension"] == pytest.approx(0.1 ** 0.25, rel=1e-12)
    assert h["window_90_squared"] == pytest.approx((1 - math.sqrt(0.9)) ** 0.25, rel=1e-12)


def test_cone_against_hand_integrals(study):
    h = study.headline
    # smoothstep(t) - t^2 = 2 t^2 (1 - t), largest at t = 2/3: 8/27
    assert h["threejs_cone_max_diff"] == pytest.approx(8 / 27, abs=1e-4)
    ci, co = math.cos(math.radians(15)), math.cos(math.radians(30))

    def t(th):
        return min(max((math.cos(th) - co) / (ci - co), 0.0), 1.0)

    ramp = quad(lambda th: t(th) ** 2 * math.sin(th), 0, math.radians(30), points=[math.radians(15)])[0]
    smooth = quad(lambda th: t(th) ** 2 * (3 - 2 * t(th)) * math.sin(th), 0, math.radians(30),
                  points=[math.radians(15)])[0]
    assert h["threejs_flux_ratio"] == pytest.approx(smooth / ramp, rel=1e-3)
    # Filament's fast::cos moves both cosines up, by d_i at 15 and d_o = 13/15 - sqrt(3)/2 at 30 degrees (by hand
    # from the polynomial); to first order the squared ramp moves by 2 t (d_o + t (d_i - d_o)) / (ci - co), largest
    # at t = d_o / (2 (d_o - d_i)): d_o^2 / (2 (d_o - d_i) (ci - co)) = 4.9e-3
    from adsref.lights.cones import fast_cos

    d_i, d_o = float(fast_cos(math.radians(15))) - ci, 13 / 15 - co
    assert h["filament_cone_max_diff"] == pytest.approx(d_o ** 2 / (2 * (d_o - d_i) * (ci - co)), rel=2e-2)


def test_images_against_mitsuba(study):
    h = study.headline
    # Blender's reading is inverse square (range not imported): Mitsuba's point lights, to its pixel-filter noise
    assert h["blender_vs_mitsuba_median_rel"] < 1e-2
    assert 0.5 < h["gltf_vs_mitsuba_power"] < 1.0          # four of the eight lights are windowed: less light
    assert h["threejs_image_rel_rmse_spot"] > h["threejs_image_rel_rmse_point"] > 0
