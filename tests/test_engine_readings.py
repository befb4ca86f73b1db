"""The engine readings' details: Filament's ``fast::cos`` cone (values by hand from google/filament
libs/math/include/math/fast.h and filament/src/components/LightManager.cpp ``setSpotLightCone``), and what an
engine reading does with ``extras.adsref`` (engines ignore extras; glTF has no ambient light)."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

import adsref
from adsref.lights.cones import fast_cos, filament_cone, filament_scale_offset
from adsref.scene import bundled
from adsref.scene.gltf import EXTRAS_READINGS, LIGHT_READINGS

F32 = 2.0 ** -23        # float32's relative step: fast::cos runs in float32 in setSpotLightCone


def _exact_cone(cd, inner, outer):
    """Filament's cone with the true cosine instead of fast::cos (the same clamps and 1/1024 guard), degrees."""
    i, o = (min(max(math.radians(a), math.radians(0.5)), math.pi / 2) for a in (inner, outer))
    ci, co = math.cos(min(i, o)), math.cos(o)
    scale = 1 / max(1 / 1024, ci - co)
    return np.clip(cd * scale - co * scale, 0.0, 1.0) ** 2


# --- fast::cos ---------------------------------------------------------------------------------------------------

@pytest.mark.parametrize("deg,expected", [
    # by hand from the polynomial: u = x/(2 pi) - 1/4 - floor(x/(2 pi) + 1/4), y = u (16|u| - 8),
    # y += 0.225 y (|y| - 1)
    (0.0, 1.0),                # u = -1/4: y = -1/4 (4 - 8) = 1, and 1 + 0.225 (0) = 1
    (90.0, 0.0),               # u = 0: y = 0
    (60.0, 0.5),               # u = -1/12: y = 5/9, 5/9 + 0.225 (5/9)(-4/9) = 5/9 - 1/18 = 1/2
    (30.0, 13 / 15),           # u = -1/6: y = 8/9, 8/9 - 0.225 (8/9)(1/9) = 8/9 - 1/45 = 13/15
    (45.0, 0.7078125),         # u = -1/8: y = 3/4, 3/4 - 0.225 (3/4)(1/4) = 0.7078125
])
def test_fast_cos_hand_values(deg, expected):
    # float32 throughout: the argument's rounding (2^-24 relative) moves y by at most a few float32 steps
    assert float(fast_cos(math.radians(deg))) == pytest.approx(expected, abs=4 * F32)


def test_fast_cos_error_is_filaments_1_1e_3():
    """fast.h's comment and the engine notes: error up to 1.1e-3 on [0, pi/2].  The measured maximum, 1.090e-3 near
    79 degrees, is the polynomial's (np.cos would give 1e-7: the lower bound proves this is the approximation)."""
    x = np.linspace(0.0, math.pi / 2, 100001)
    err = np.abs(fast_cos(x).astype(np.float64) - np.cos(x))
    assert 1.0e-3 < err.max() <= 1.1e-3
    assert 78.0 < math.degrees(x[err.argmax()]) < 80.0
    # in float64 the same polynomial: the float32 evaluation adds no more than float32 rounding
    assert np.max(np.abs(fast_cos(x, np.float64) - fast_cos(x))) < 1e-6


@pytest.mark.parametrize("outer,hand", [
    # the edge: cd = fast::cos(o), at the true angle acos(fast::cos(o)) = o - delta / sin(o) to first order,
    # delta = fast::cos(o) - cos(o): at 30 degrees (13/15 - sqrt(3)/2) / (1/2) = 1.2826e-3 rad = 0.0735 degrees;
    # at 45 (0.7078125 - sqrt(2)/2) / (sqrt(2)/2) = 9.98e-4 rad = 0.0572 degrees
    (30.0, math.degrees((13 / 15 - math.sqrt(3) / 2) / 0.5)),
    (45.0, math.degrees((0.7078125 - math.sqrt(0.5)) / math.sqrt(0.5))),
])
def test_cone_edge_moves_in_by_hand(outer, hand):
    shift = outer - math.degrees(math.acos(float(fast_cos(math.radians(outer)))))
    assert shift == pytest.approx(hand, rel=2e-3)          # first order: the second is delta^2 cot / 2, 1e-4 of it
    # the reading's curve is 0 just outside the moved edge and lit just inside it
    edge = math.radians(outer - shift)
    lit, dark = filament_cone(np.cos([edge - 1e-5, edge + 1e-5]), 0.0, outer)
    assert lit > 0 and dark == 0
    assert _exact_cone(math.cos(edge + 1e-5), 0.0, outer) > 0       # the exact cosine is still lit there


def test_cone_edge_shift_is_0_05_to_0_07_degrees_for_typical_cones():
    """The engine notes' 0.05-0.07 degrees: 0.049 (15) to 0.074 (30-35) over outer angles of 15-45 degrees."""
    shifts = [o - math.degrees(math.acos(float(fast_cos(math.radians(o))))) for o in range(15, 46)]
    assert 0.045 < min(shifts) < 0.055 and 0.07 < max(shifts) < 0.075


def test_cone_difference_10_35_is_2_6e_3():
    """First order in delta_i = fast::cos(10) - cos(10) and delta_o = fast::cos(35) - cos(35): with
    t = (cd - co) / (ci - co) the factor t^2 moves by g(t) = 2 t (delta_o + t (delta_i - delta_o)) / (ci - co),
    largest at t* = delta_o / (2 (delta_o - delta_i)); the cosines' errors (1.03e-4 and 7.32e-4) give
    g(t*) = delta_o^2 / (2 (delta_o - delta_i) (ci - co)) = 2.58e-3."""
    di = float(fast_cos(math.radians(10))) - math.cos(math.radians(10))
    do = float(fast_cos(math.radians(35))) - math.cos(math.radians(35))
    span = math.cos(math.radians(10)) - math.cos(math.radians(35))
    hand = do * do / (2 * (do - di) * span)
    assert hand == pytest.approx(2.6e-3, abs=5e-5)
    cd = np.cos(np.radians(np.linspace(0.0, 40.0, 400001)))
    diff = np.max(np.abs(filament_cone(cd, 10.0, 35.0) - _exact_cone(cd, 10.0, 35.0)))
    assert diff == pytest.approx(hand, rel=1e-2)


def test_cone_difference_29_95_30_is_0_88():
    """A 0.05 degree ramp: cos 29.95 - cos 30 = 4.4e-4 < 1/1024, so the guard sets scale = 1024 with either cosine;
    both cosines move up by nearly the same delta = 13/15 - sqrt(3)/2 = 6.41e-4 (fast::cos(30) = 13/15 by hand),
    so t = 1024 (cd - co) drops by 1024 delta = 0.657 where neither clamps: where the exact ramp is 1, Filament's is
    (1 - 0.657)^2 = 0.118, a difference of 1 - (1 - 1024 delta)^2 = 0.882."""
    delta = 13 / 15 - math.sqrt(3) / 2
    hand = 1 - (1 - 1024 * delta) ** 2
    assert hand == pytest.approx(0.88, abs=5e-3)
    cd = np.cos(np.radians(np.linspace(29.5, 30.5, 200001)))
    diff = np.max(np.abs(filament_cone(cd, 29.95, 30.0) - _exact_cone(cd, 29.95, 30.0)))
    # fast::cos(29.95) - cos(29.95) differs from delta by 1.6e-6 (its slope), t by 1024 times that: 2e-3 of 1
    assert diff == pytest.approx(hand, abs=3e-3)


def test_set_spot_light_cone_clamps():
    """setSpotLightCone: both angles clamped to [0.5, 90] degrees, inner lowered to outer where larger."""
    f = np.float32
    # inner > outer: inner = outer, so cosInner = cosOuter and the guard 1/1024 sets the scale
    scale, offset = filament_scale_offset(40.0, 30.0)
    assert scale == 1024.0 and offset == pytest.approx(-1024 * 13 / 15, rel=4 * F32)
    # outer below 0.5 degrees is 0.5 degrees: the same numbers as a 0.5 degree cone
    assert filament_scale_offset(0.0, 0.1) == filament_scale_offset(0.0, 0.5) == filament_scale_offset(0.5, 0.5)
    # beyond 90 degrees: 90 degrees, fast::cos = 0 -> offset 0
    assert filament_scale_offset(10.0, 120.0)[1] == 0.0
    # inner == outer == 60: cosines 1/2 (by hand), scale 1024; cd = 1/2 + 0.0005 gives t = 0.512.  In float32 the
    # cosine is within 4 steps of 1/2 (2.4e-7), t within 1024 times that (2.4e-4), t^2 within 2 t of it (2.5e-4)
    scale, offset = filament_scale_offset(60.0, 60.0)
    assert float(filament_cone(0.5005, 60.0, 60.0)) == pytest.approx(0.512 ** 2, abs=2.5e-4)
    assert scale == 1024.0 and f(offset) == pytest.approx(-512.0, abs=1e-3)


# --- extras.adsref: adsref's own reading keeps them, an engine reading leaves them out ------------------------------

def _showcase_export(tmp_path):
    from adsref.export.gltf import export_gltf

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return export_gltf(adsref.load_scene(bundled.path("showcase")), tmp_path / "showcase.glb")


@pytest.mark.parametrize("reading", LIGHT_READINGS)
def test_engine_readings_leave_out_ambient_and_extra_lights(tmp_path, reading):
    """showcase.toml has ambient light, an area light and a linear_angle spot: adsref export keeps the three in
    extras.adsref.  The gltf reading (adsref's own) applies them, as the source scene has them; an engine ignores
    extras and glTF has no ambient light, so an engine reading has no ambient term, no area light, and the spot
    as the engine reads its glTF cone."""
    src = adsref.load_scene(bundled.path("showcase"))
    path = _showcase_export(tmp_path)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        scene = adsref.load_scene(path, lights=reading)
    left_out = [str(w.message) for w in caught if "left out" in str(w.message)]
    spot = next(l for l in scene.lights if l.type == "spot")
    if reading in EXTRAS_READINGS:
        assert scene.ambient == src.ambient and any(src.ambient)
        assert [l.type for l in scene.lights] == [l.type for l in src.lights]
        assert spot.falloff == "linear_angle" and not left_out
    else:
        assert scene.ambient == (0.0, 0.0, 0.0)
        assert "area" not in [l.type for l in scene.lights]
        assert len(scene.lights) == len(src.lights) - 1
        assert spot.falloff != "linear_angle"                    # the engine's curve of the cone
        parts = ("extras.adsref.ambient", "extras.adsref.lights", "extras.adsref on lights")
        assert len(left_out) == 1 and all(p in left_out[0] for p in parts)


def test_bundled_gltf_files_have_no_extras_to_leave_out():
    # the bundled glTF files are plain glTF: every reading reads them without a warning about extras
    for name in ("directional", "point_lights", "spot"):
        for reading in LIGHT_READINGS:
            with warnings.catch_warnings():
                warnings.simplefilter("error")
                adsref.load_scene(bundled.path(name), lights=reading)

