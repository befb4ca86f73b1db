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
