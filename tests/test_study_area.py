"""The area-light study's headline numbers, re-derived independently.

The independent reference is the classic closed form for a differential element below the corner of a
parallel rectangle (Howell, *A Catalog of Radiation Heat Transfer Configuration Factors*, case B-3;
Siegel & Howell): ``F = 1/(2 pi) [X/sqrt(1+X^2) atan(Y/sqrt(1+X^2)) + Y/sqrt(1+Y^2) atan(X/sqrt(1+Y^2))]``
with ``X = a/h``, ``Y = b/h``.  A point under the rectangle splits it into four corner rectangles.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import brentq

from adsref.studies import run_study


def corner_factor(a, b, h):
    X, Y = np.asarray(a) / h, np.asarray(b) / h
    return (X / np.sqrt(1 + X * X) * np.arctan(Y / np.sqrt(1 + X * X))
            + Y / np.sqrt(1 + Y * Y) * np.arctan(X / np.sqrt(1 + Y * Y))) / (2 * np.pi)


def under_square(x, z, side, h):
    """Form factor at (x, z) on the floor (|x|, |z| <= side/2) to a parallel square of ``side`` at height h."""
    s = side / 2
    return sum(corner_factor(abs(s + sx * x), abs(s + sz * z), h) for sx in (-1, 1) for sz in (-1, 1))


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    out = tmp_path_factory.mktemp("area")
    return run_study("area", out, quick=True, variant="scalar_rgb"), out


def test_anchor_and_mitsuba(study):
    h = study[0].headline
    assert h["anchor_irradiance"] == pytest.approx(1.740840, abs=2e-6)   # anchors section 7 (quadrature)
    assert abs(h["mitsuba_mean_bias"]) < 0.01                            # physics: no bias, only noise
    assert h["mitsuba_rmse_slope"] < -0.4                                # Monte Carlo or better


def test_point_light_limit(study):
    h = study[0].headline
    exact = lambda r: under_square(0.0, 0.0, 1.0, r)                    # noqa: E731
    err = lambda r: 1.0 / (np.pi * r * r) / exact(r) - 1.0               # noqa: E731  point: A/(pi h^2)
    assert h["point_err_at_5"] == pytest.approx(err(5.0), rel=1e-6)
    assert h["point_1pct_ratio"] == pytest.approx(brentq(lambda r: err(r) - 0.01, 1, 20), rel=0.01)
    assert h["point_10pct_ratio"] == pytest.approx(brentq(lambda r: err(r) - 0.10, 0.5, 20), rel=0.01)


def test_lecture_light_against_the_rectangle(study):
    h = study[0].headline
    assert h["lecture_centre_ratio"] == pytest.approx(1.0 / under_square(0.0, 0.0, 1.0, 1.0), rel=1e-6)
    # the fraction of the square's power landing inside its own footprint: a 400^2 midpoint rule of the
    # closed form over the footprint (the square's whole power on the infinite floor is its area, 1)
    x = (np.arange(400) + 0.5) / 400 - 0.5
    X, Z = np.meshgrid(x, x)
    frac = float(under_square(X, Z, 1.0, 1.0).mean())
    assert h["lecture_power_inside_footprint"] == pytest.approx(frac, rel=2e-3)


def test_files(study):
    out = study[1]
    for name in ("README.md", "index.html", "results.json", "area_images.png", "area_convergence.png",
                 "area_profiles.png"):
        assert (out / name).stat().st_size > 500, name


def test_cli_study_command(tmp_path, capsys):
    """`adsref study NAME --out DIR` exits 0 and writes the write-up; an unknown study is a usage error (exit 2)."""
    from adsref.cli import main

    assert main(["study", "area", "--out", str(tmp_path / "a"), "--quick", "--variant", "scalar_rgb"]) == 0
    assert (tmp_path / "a" / "README.md").read_text().startswith("# The area light")
    assert "write-up:" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exc:
        main(["study", "glare", "--out", str(tmp_path / "b")])
    assert exc.value.code == 2
