"""Metrics against values computed by hand or by the libraries' own documented examples."""

import math

import numpy as np
import pytest

from adsref.report import metrics as M


def test_rmse_relmse_maxabs_psnr_by_hand():
    ref = np.zeros((2, 2, 3))
    ref[..., :] = [0.5, 0.5, 0.5]
    test = ref.copy()
    test[0, 0] = [0.6, 0.5, 0.5]          # one channel off by 0.1
    m = M.compute(test, ref, with_flip=False)["all"]
    mse = 0.01 / 12                        # 12 values, one squared error of 0.01
    assert m["rmse"] == pytest.approx(math.sqrt(mse))
    assert m["relmse"] == pytest.approx(0.01 / (0.25 + 0.01) / 12)
    assert m["max_abs"] == pytest.approx(0.1)
    assert m["psnr"] == pytest.approx(10 * math.log10(0.25 / mse))
    assert m["pixels"] == 4


def test_mask_selects_covered_pixels():
    ref = np.ones((2, 2, 3))
    test = ref.copy()
    test[1, 1] = 3.0
    mask = np.array([[True, True], [True, False]])
    m = M.compute(test, ref, mask, with_flip=False)
    assert m["covered"]["rmse"] == 0.0 and m["covered"]["pixels"] == 3
    assert m["all"]["max_abs"] == 2.0


def test_cie2000_reference_pair():
    """Sharma, Wu & Dalal (2005) test data, pair 1: Lab (50, 2.6772, -79.7751) vs (50, 0, -82.7485): dE00 = 2.0425."""
    import colour

    assert colour.delta_E([50, 2.6772, -79.7751], [50, 0, -82.7485], method="CIE 2000") == pytest.approx(2.0425,
                                                                                                       abs=1e-4)
    # and through the metrics path: identical colours give 0, white against black gives L* 100 -> dE00 100
    white = np.ones((1, 1, 3))
    black = np.zeros((1, 1, 3))
    assert M.cie2000(white, white)[0, 0] == pytest.approx(0.0, abs=1e-9)
    assert M.cie2000(white, black)[0, 0] == pytest.approx(100.0, abs=1e-6)


def test_flip_zero_for_identical_and_positive_for_different():
    rng = np.random.default_rng(0)
    ref = rng.random((32, 32, 3)).astype(np.float32)
    assert M.compute(ref, ref)["all"]["flip_mean"] == pytest.approx(0.0, abs=1e-7)
    worse = M.compute(ref * 1.5, ref)["all"]["flip_mean"]
    mild = M.compute(ref * 1.05, ref)["all"]["flip_mean"]
    assert 0 < mild < worse <= 1


def test_nonfinite_pixels_are_excluded_and_counted():
    ref = np.ones((2, 2, 3))
    test = ref.copy()
    test[0, 1] = np.nan
    m = M.compute(test, ref, with_flip=False)["all"]
    assert m["nonfinite"] == 1 and m["pixels"] == 3 and m["rmse"] == 0.0


def test_all_black_reference_has_no_flip_but_no_crash():
    z = np.zeros((4, 4, 3))
    assert M.compute(z, z)["all"]["flip_mean"] is None
