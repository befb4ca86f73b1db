"""Each light type's shadow-ray contract (:mod:`adsref.lights.types`): ``toward`` (which side of a surface the ray
leaves on) and ``shadow_segment`` (the ray's unit direction and length), one definition over ``ops`` that the numpy
shadow rays (:mod:`adsref.shadows.visibility`) and the drjit kernel (:mod:`adsref.backends.drjit_shadows`,
``drjit_maps``) both run.

The expected values are worked by hand from the lights' definitions, with lengths chosen to be exact:

- point and spot at ``(1, 2, 2)`` from the origin: ``v = (1, 2, 2)``, ``|v| = 3``, ``d = (1/3, 2/3, 2/3)``, the ray
  stops ``SHADOW_EPSILON`` short of the light: ``tfar = 3 (1 - 1e-5)``; from the light itself ``d = 0``, ``tfar = 0``;
- directional travelling along ``(0, 0, -2)``: ``d = l = (0, 0, 1)`` everywhere, ``tfar = inf``;
- the lecture's area light travelling along ``(0, -1, 0)`` (``l = (0, 1, 0)``) through a window at ``y = 5``
  (centre ``(0, 5, 0)``): from ``(0.5, 1, 0)`` the ray meets the window's plane after ``5 - 1 = 4``;
- rectangle centred at ``(0, 0, 4)``: from ``(0, 3, 0)`` ``v = (0, -3, 4)``, ``|v| = 5``, ``d = (0, -0.6, 0.8)``,
  ``tfar = 5 (1 - 1e-5)`` (the segment of a lookup from its centre; its exact shadows sample it instead).
"""

from __future__ import annotations

import numpy as np
import pytest

from adsref.backends.arrays import NUMPY, DrjitArrays
from adsref.lights.point import SHADOW_EPSILON
from adsref.lights.types import module_for, sampled_shadows
from adsref.scene.model import AreaLight, DirectionalLight, PointLight, RectangleLight, SpotLight

from conftest import require_drjit

SHORT = 1.0 - SHADOW_EPSILON
CASES = [   # (light, ray origin, expected toward, expected d, expected tfar)
    (PointLight(position=(1.0, 2.0, 2.0)), (0.0, 0.0, 0.0), (1.0, 2.0, 2.0), (1 / 3, 2 / 3, 2 / 3), 3.0 * SHORT),
    (PointLight(position=(1.0, 2.0, 2.0)), (1.0, 2.0, 2.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 0.0),
    (SpotLight(position=(1.0, 2.0, 2.0), direction=(0.0, 0.0, -1.0)), (0.0, 0.0, 0.0), (1.0, 2.0, 2.0),
     (1 / 3, 2 / 3, 2 / 3), 3.0 * SHORT),
    (DirectionalLight(direction=(0.0, 0.0, -2.0)), (3.0, -1.0, 7.0), (0.0, 0.0, 1.0), (0.0, 0.0, 1.0), np.inf),
    (AreaLight(direction=(0.0, -1.0, 0.0), center=(0.0, 5.0, 0.0), edge1=(2.0, 0.0, 0.0), edge2=(0.0, 0.0, 2.0)),
     (0.5, 1.0, 0.0), (0.0, 1.0, 0.0), (0.0, 1.0, 0.0), 4.0),
    (RectangleLight(center=(0.0, 0.0, 4.0), edge1=(1.0, 0.0, 0.0), edge2=(0.0, 1.0, 0.0)), (0.0, 3.0, 0.0),
     (0.0, -3.0, 4.0), (0.0, -0.6, 0.8), 5.0 * SHORT),
]
IDS = ["point", "point-on-light", "spot", "directional", "area", "rectangle"]


def _evaluate(ops, wrap, light, origin):
    """``(toward, d, tfar)`` of ``light`` at ``origin`` (float64), as float64 numpy arrays."""
    kind = module_for(light)
    O = [wrap(c) for c in origin]
    with np.errstate(divide="ignore", invalid="ignore"):
        towards = kind.toward(ops, light, O)
        d, tfar = kind.shadow_segment(ops, light, O)
    value = lambda x: float(np.asarray(x.numpy() if hasattr(x, "numpy") else x).ravel()[0])   # noqa: E731
    return [value(c) for c in towards], [value(c) for c in d], value(tfar)


def _check(got, toward, d, tfar):
    g_toward, g_d, g_tfar = got
    np.testing.assert_allclose(g_toward, toward, rtol=0, atol=1e-15)
    np.testing.assert_allclose(g_d, d, rtol=1e-15, atol=1e-15)
    if np.isinf(tfar):
        assert g_tfar == np.inf
    else:
        assert g_tfar == pytest.approx(tfar, rel=1e-15, abs=1e-15)


@pytest.mark.parametrize("light, origin, toward, d, tfar", CASES, ids=IDS)
def test_segment_on_numpy(light, origin, toward, d, tfar):
    """numpy runs each light's segment as worked by hand (the module docstring)."""
    _check(_evaluate(NUMPY, lambda c: np.array([c], np.float64), light, origin), toward, d, tfar)


@pytest.mark.parametrize("light, origin, toward, d, tfar", CASES, ids=IDS)
def test_segment_on_drjit(light, origin, toward, d, tfar):
    """drjit records the same functions: the hand-worked values again, and numpy's bit for bit."""
    require_drjit()
    from adsref.backends.runtime import drjit_llvm

    dr, _ = drjit_llvm()
    L = dr.llvm
    ops = DrjitArrays(dr, L)
    got = _evaluate(ops, lambda c: L.Float64([c]), light, origin)
    _check(got, toward, d, tfar)
    assert got == _evaluate(NUMPY, lambda c: np.array([c], np.float64), light, origin)


def test_only_the_rectangle_samples_its_shadows():
    """The rectangle's exact shadows are its stratified samples (ShadowCaster._rectangle), the others one
    segment per point."""
    assert [sampled_shadows(light) for light, *_ in CASES] == [False] * 5 + [True]
