"""The attenuation study's headline numbers, re-derived independently.

Values come from the engines' published formulas written out here (Karis 2013 for UE4, the Ogre wiki's
table, three.js's legacy ``saturate(1 - d/distance)^decay``, Godot's ``get_omni_attenuation``) against the
exact inverse square, with the least-squares light scale in closed form ``s = sum q / sum q^2``
(``q = att d^2``), not the study's scipy fit; the UE4 cut-off by root finding.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy.optimize import brentq

from adsref.studies import run_study


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    out = tmp_path_factory.mktemp("attenuation")
    st = run_study("attenuation", out, quick=True)
    return st, out


def _closed_form_rms(q):
    s = q.sum() / (q * q).sum()
    e = s * q - 1
    return s, float(np.sqrt(np.mean(e * e)))


GRID = np.geomspace(0.01, 100.0, 61)          # the quick study's distances
MID = (GRID >= 0.5 * (1 - 1e-9)) & (GRID <= 5.0 * (1 + 1e-9))
NEAR = (GRID >= 0.05 * (1 - 1e-9)) & (GRID <= 0.5 * (1 + 1e-9))
FORMULAS = {
    "UE4 radius 10": lambda d: np.clip(1 - (d / 10) ** 4, 0, 1) ** 2 / (d * d + 1e-4),
    "Ogre table, range 20": lambda d: np.where(d > 20, 0, 1 / (1 + 0.22 * d + 0.20 * d * d)),
    "three.js legacy, distance 10": lambda d: np.clip(1 - d / 10, 0, 1),
    "Godot range 10, decay 1 (its default)": lambda d: np.maximum(1 - (d / 10) ** 4, 0) ** 2 / np.maximum(d, 1e-4),
    "three.js physical, distance 10": lambda d: np.clip(1 - (d / 10) ** 4, 0, 1) ** 2 / np.maximum(d * d, 0.01),
}


def test_mitsuba_probe_is_inverse_square(study):
    """Mitsuba's point light gives I/d^2 (src/emitters/point.cpp): float32 precision, ~1e-6."""
    assert study[0].headline["mitsuba_probe_max_rel_err"] < 1e-5


def test_free_polynomial_recovers_inverse_square(study):
    """1/d^2 is the lecture's polynomial with [0, 0, 1] exactly, so a free fit must find it."""
    h = study[0].headline
    assert abs(h["poly_free.a0"]) < 1e-6 and abs(h["poly_free.a1"]) < 1e-6


@pytest.mark.parametrize("label", sorted(FORMULAS))
@pytest.mark.parametrize("rng,sel", [("mid", MID), ("near", NEAR)])
def test_rms_per_range_matches_closed_form(study, label, rng, sel):
    q = FORMULAS[label](GRID[sel]) * GRID[sel] ** 2
    s, rms = _closed_form_rms(q)
    h = study[0].headline
    assert h[f"scale.{rng}.{label}"] == pytest.approx(s, rel=1e-4)
    assert h[f"rms.{rng}.{label}"] == pytest.approx(rms, rel=1e-3, abs=1e-6)


def test_ue4_cutoff_where_window_costs_ten_percent(study):
    """With its mid-range scale, UE4 radius 10 falls 10 % below physics where s (1-(d/10)^4)^2 d^2/(d^2+1e-4) = 0.9;
    near the light its 1 cm^2 bias gives 0.9 at d^2/(d^2 + 1e-4) = 0.9 / s, i.e. d ~ 3 cm."""
    label = "UE4 radius 10"
    s, _ = _closed_form_rms(FORMULAS[label](GRID[MID]) * GRID[MID] ** 2)
    hi = brentq(lambda x: s * FORMULAS[label](x) * x * x - 0.9, 1.0, 9.999)
    lo = brentq(lambda x: s * FORMULAS[label](x) * x * x - 0.9, 1e-3, 0.5)
    h = study[0].headline
    assert h[f"band_hi.{label}"] == pytest.approx(hi, rel=0.02)   # linear interpolation on a 16 % grid step
    assert h[f"band_lo.{label}"] == pytest.approx(lo, rel=0.03)


def test_a0_one_cannot_fit_the_near_field(study):
    """1/(1 + a1 d + a2 d^2) <= 1 while physics is 1/d^2, so for d < 1 the relative error is at most d^2 - 1 < 0
    whatever a1, a2 >= 0, and a1 = a2 = 0 attains that bound everywhere: over the near range (0.05-0.5 m) the
    best RMS is exactly sqrt(mean((1 - d^2)^2)).  Far away (5-50 m) the hand choice a1 = 0, a2 = 1 leaves
    e = -1/(1 + d^2); the fit must do at least as well."""
    h = study[0].headline
    dn = GRID[NEAR]
    assert h["poly_a0_1.near.rms"] == pytest.approx(float(np.sqrt(np.mean((1 - dn * dn) ** 2))), rel=1e-6)
    far = (GRID >= 5.0 * (1 - 1e-9)) & (GRID <= 50.0 * (1 + 1e-9))
    hand = float(np.sqrt(np.mean((1 / (1 + GRID[far] ** 2)) ** 2)))
    assert 0 < h["poly_a0_1.far.rms"] <= hand * (1 + 1e-9)


def test_writes_the_write_up(study):
    st, out = study
    for name in ("README.md", "index.html", "results.json", "attenuation_error.png", "attenuation_curves.png",
                 "attenuation_floor.png"):
        assert (out / name).stat().st_size > 500, name
    data = json.loads((out / "results.json").read_text())
    assert data["headline"]["mitsuba_probe_max_rel_err"] == st.headline["mitsuba_probe_max_rel_err"]
    assert "## Findings" in (out / "README.md").read_text()


def _direct_fit(d, ref, a0):
    """The lecture's 1/(a0 + a1 d + a2 d^2) fitted to the probed law directly, with scipy's least squares in
    relative error in float64 (no rendering): the independent path the study's adsref.fit must agree with."""
    from scipy.optimize import least_squares

    fn = lambda x: 1.0 / (a0 + x[0] * d + x[1] * d * d)  # noqa: E731
    res = least_squares(lambda x: fn(x) / ref - 1.0, [0.1, 1.0], bounds=([0.0, 0.0], [np.inf, np.inf]),
                        x_scale="jac", xtol=1e-15, ftol=1e-15, gtol=1e-15, max_nfev=20000)
    e = fn(res.x) / ref - 1.0
    return res.x, float(np.sqrt(np.mean(e * e)))


@pytest.mark.parametrize("rng,lo,hi", [("near", 0.05, 0.5), ("mid", 0.5, 5.0), ("far", 5.0, 50.0)])
def test_fits_from_adsref_fit_agree_with_direct_least_squares(study, rng, lo, hi):
    """The study's a0 = 1 polynomial fits are adsref.fit's on the probe scene; on the same probed values (its
    arrays.npz) scipy's direct float64 fit gives the same RMS and coefficients (float32 renders: 1e-4)."""
    _, out = study
    with np.load(out / "arrays.npz") as z:
        d, ref = z["distance_m"], z["mitsuba_inverse_square"]
    sel = (d >= lo * (1 - 1e-9)) & (d <= hi * (1 + 1e-9))
    (a1, a2), rms = _direct_fit(d[sel], ref[sel], 1.0)
    h = study[0].headline
    assert h[f"poly_a0_1.{rng}.rms"] == pytest.approx(rms, rel=1e-4)
    assert h[f"poly_a0_1.{rng}.a2"] == pytest.approx(a2, rel=1e-4, abs=1e-9)
    assert h[f"poly_a0_1.{rng}.a1"] == pytest.approx(a1, rel=1e-3, abs=1e-6)


def test_probe_scene_shades_each_tile_at_its_distance():
    """Each tile's pixel is shaded at the tile's centre: adsref's render of the probe scene with the exact
    inverse square is I cos_k / d_k^2 (cos_k = depth / d from the geometry, written out here), to float32."""
    from adsref import render
    from adsref.studies.attenuation import probe

    d = np.geomspace(0.01, 100.0, 61)
    scene, pixel, cos = probe.probe_scene(d, (0.0, 0.0, 1.0))
    g = int(np.ceil(np.sqrt(len(d))))
    k = np.arange(len(d))
    rho = np.hypot((k % g + 0.5 - g / 2) * probe.CELL, (k // g + 0.5 - g / 2) * probe.CELL)
    np.testing.assert_allclose(cos, np.sqrt(d * d - rho * rho) / d, rtol=1e-12)
    img = render(scene).rgb.reshape(-1, 3)[pixel]
    np.testing.assert_allclose(img, (probe.INTENSITY * cos / d ** 2)[:, None] * np.ones(3), rtol=1e-5)
