"""The rectangular Lambertian emitter (``type = "rectangle"``): Lambert's polygon formula with horizon clipping.

References: shared/anchors.md section 7's numerical check (a unit-radiance square [-1, 1]^2 at height 1 gives
E = 1.740840, from an 800^2 midpoint quadrature), the form factor's defining integral by quadrature
(adsref/testing/analytic.py ``rectangle_quadrature``), and Mitsuba 3's ``area`` emitter on a ``rectangle``.
"""

from __future__ import annotations


import numpy as np
import pytest

import adsref
from adsref import testing
from adsref.lights.rectangle import rectangle_form_factor
from adsref.scene.model import RectangleLight
from adsref.testing.analytic import rectangle_quadrature, unit
from adsref.scene import bundled

CONFIGS = bundled.data_dir()


def _cols(*rows):
    return np.asarray(rows, dtype=np.float64).T


def test_anchor_value_unit_square_at_height_one():
    """E = (L/2) sum Theta_i (N . Gamma_i) = 1.740840 for L = 1 (anchors section 7), i.e. F = E / pi."""
    light = RectangleLight(center=(0, 0, 1), edge1=(2, 0, 0), edge2=(0, -2, 0))  # emits towards -z
    F = rectangle_form_factor(light, _cols((0, 0, 0)), _cols((0, 0, 1)))
    assert F[0] * np.pi == pytest.approx(1.740840, abs=2e-6)


def test_horizon_clipping_matches_quadrature():
    """Receivers whose tangent plane cuts the rectangle: the clipped formula equals the defining integral
    ``int max(cos t, 0) cos t' / (pi r^2) dA`` (a 1000^2 midpoint rule; its error is ~1e-6 here)."""
    rng = np.random.default_rng(7)
    light = RectangleLight(center=(0.1, 1.0, -0.2), edge1=(1.4, 0.0, 0.3), edge2=(0.2, -0.5, 1.1))
    nrm = np.cross(light.edge1, light.edge2)
    corners = np.array([np.asarray(light.center) + a * np.asarray(light.edge1) / 2 + b * np.asarray(light.edge2) / 2
                        for a in (-1, 1) for b in (-1, 1)])
    P, n, count = [], [], {1: 0, 2: 0, 3: 0, 4: 0}
    while min(count.values()) < 4:               # receivers whose horizon leaves 1, 2, 3 or 4 corners above
        p = rng.uniform([-1.5, -0.8, -1.5], [1.5, 0.3, 1.5])
        if np.dot(nrm, p - np.asarray(light.center)) <= 0.3:   # on the emitting side, not too close
            continue
        v = unit(corners[rng.integers(4)] - p) + rng.normal(size=3) * 1.2
        v /= np.linalg.norm(v)
        k = int(((corners - p) @ v > 0).sum())
        if k == 0 or count[k] >= 6:
            continue
        count[k] += 1
        P.append(p)
        n.append(v)
    P, n = np.array(P), np.array(n)
    F = rectangle_form_factor(light, P.T.copy(), n.T.copy())
    Fq, _ = rectangle_quadrature(P, n, light.center, light.edge1, light.edge2, nodes=1000, rule="midpoint")
    heights = np.einsum("kc,nc->nk", corners, n) - np.sum(P * n, -1)[:, None]
    clipped = (heights.min(1) < 0) & (heights.max(1) > 0)
    assert clipped.sum() >= 8, "the sample must exercise the horizon clipping"
    above = (heights > 0).sum(1)[Fq > 1e-5]
    assert {1, 2, 3, 4} <= set(above.tolist()), "clipped to a triangle, a quad, a pentagon, and unclipped"
    assert (Fq > 1e-3).sum() >= 12
    np.testing.assert_allclose(F, Fq, rtol=2e-4, atol=2e-6)


def test_one_sided_and_below_horizon():
    """Behind the emitting side, or with the whole rectangle below the horizon, F = 0 (Mitsuba's ``area``
    emits on one side only, src/emitters/area.cpp)."""
    light = RectangleLight(center=(0, 1, 0), edge1=(1, 0, 0), edge2=(0, 0, 1))     # emits towards -y
    P = _cols((0, 0, 0), (0, 2, 0), (0, 0, 0))
    n = _cols((0, 1, 0), (0, -1, 0), (0, -1, 0))
    F = rectangle_form_factor(light, P, n)
    assert F[0] > 0.1 and F[1] == 0.0 and F[2] == 0.0


def test_scene_file_rectangle_and_errors(tmp_path):
    scene = adsref.load_scene(CONFIGS / "area_lambert.toml")
    assert isinstance(scene.lights[0], RectangleLight)
    bad = tmp_path / "bad.toml"
    bad.write_text('[[objects]]\nmesh = "plane"\n[[lights]]\ntype = "rectangle"\ncenter = [0, 1, 0]\n'
                   'edge1 = [1, 0, 0]\nedge2 = [2, 0, 0]\n')
    with pytest.raises(adsref.SceneError, match=r"lights\[0\]\.edge2: must not be parallel"):
        adsref.load_scene(bad)
    bad.write_text('[[objects]]\nmesh = "plane"\n[[lights]]\ntype = "rectangle"\ncenter = [0, 1, 0]\nedge1 = [1, 0, 0]\n')
    with pytest.raises(adsref.SceneError, match=r"lights\[0\]\.edge2: missing"):
        adsref.load_scene(bad)


def test_against_mitsuba_area_emitter():
    """The bundled area_lambert.toml (a tilted rectangle dipping below the floor: every pixel's horizon cuts it)
    against Mitsuba's ``area`` emitter on a ``rectangle`` with MIS direct illumination (scalar_rgb, 64 spp):
    the mean over the view agrees to 1 %, and the median pixel to 2 % (Mitsuba's noise at 64 spp)."""
    from adsref.harness.mitsuba import render_mitsuba

    scene = adsref.load_scene(CONFIGS / "area_lambert.toml")
    ads = adsref.render(scene)
    mit = render_mitsuba(scene, spp=64, variant="scalar_rgb")
    assert mit.passes == ["rectangle light 0 (direct, MIS)"] and not mit.notes
    mask = testing.interior_mask(ads) & (ads.coverage == 1)
    assert mask.sum() > 2000
    assert mit.rgb[mask].mean() / ads.rgb[mask].mean() == pytest.approx(1.0, abs=0.01)
    testing.assert_relative_error(mit.rgb, ads.rgb, median=0.02, p99=0.15, mask=mask)
