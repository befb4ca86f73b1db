"""Stiff and extreme cases (issue 4): every case of comparisons/stability_cases.py behaves as it says."""

import warnings

import numpy as np
import pytest

import adsref
from comparisons.stability_cases import build_scene, catalogue

CASES = catalogue()


def test_catalogue_has_25_cases_or_more():
    assert len(CASES) >= 25
    assert len({c.name for c in CASES}) == len(CASES)


@pytest.mark.parametrize("case", CASES, ids=[c.name for c in CASES])
def test_case(case, backend):
    if case.error is not None:
        with pytest.raises(adsref.SceneError, match=case.error.replace("+", r"\+").replace("(", r"\(")):
            build_scene(case)
        return
    scene = build_scene(case)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        res = adsref.render(scene, backend=backend)
    if case.warns:
        assert any(case.warns in str(w.message) for w in caught), [str(w.message) for w in caught]
    assert np.all(np.isfinite(res.rgb)), "non-finite pixels"
    assert res.rgb.min() >= 0
    for layer in res.layers.values():
        assert np.all(np.isfinite(layer))
    got, expected, err, ok = case.check(res)
    assert ok, f"{case.name}: got {got}, expected {expected} (error {err:.3g})"
