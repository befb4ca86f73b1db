"""The shadow-map study's headline numbers against values derived independently of adsref.

- Acne without bias: a shaded point's offset from its texel's centre is uniform over the texel, and the
  receiver's depth is linear across it, so the point lies behind the depth stored at the centre with
  probability 1/2: half the lit floor self-shadows.
- With one texel of constant and one of slope-scaled bias, none: within half a texel the planar receiver's
  depth departs from the centre's by at most ``tau tan(theta) (|cos phi| + |sin phi|) / 2 <= tau tan(theta) / sqrt 2``,
  less than ``tau (1 + tan theta)``.
- Aliasing: the band of wrongly classified pixels along a shadow edge is as wide as a texel's footprint, so a
  map with 4x the resolution has at most half the wrong share (a quarter, less a pixel's own quantisation).
- Exact rays against Mitsuba: Mitsuba traces the same shadows, so the difference is the shadow edges' pixel
  filter, a fraction of the unshadowed render's difference (whose bulk is the missing shadow).
"""

from __future__ import annotations

import json

import pytest

from adsref.studies import run_study
from adsref.studies.shadows.theory import acne_without_bias, pareto, pcf_slope_excess


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    out = tmp_path_factory.mktemp("shadows")
    return run_study("shadows", out, quick=True, variant="scalar_rgb"), out


def test_acne(study):
    h = study[0].headline
    assert h["acne_bias0"] == pytest.approx(acne_without_bias(), abs=0.05)
    assert h["acne_bias1"] == 0.0


def test_pcf_needs_more_bias(study):
    """PCF 3 reads texels one step away, whose receiver depth lies up to tau tan(theta) (|cos phi| + |sin phi|)
    >= tau tan(theta) further along the light (the floor at 60 degrees: tan = 1.73), more than the one-texel
    bias's excess tau (1 + tan theta) - tau tan(theta) / 2 leaves on part of the floor; 64 texels cover it."""
    h = study[0].headline
    tan = 3 ** 0.5                                         # the floor at 60 degrees from the light
    assert pcf_slope_excess(60.0, 1) > 1 + tan > pcf_slope_excess(60.0, 0)   # radius 1 exceeds one texel's bias
    assert pcf_slope_excess(60.0, 1) < 64 * (1 + tan)
    assert h["acne_pcf3_bias1"] > 0.01 and h["acne_pcf3_bias64"] == 0.0


def test_aliasing_falls_with_resolution_and_peter_panning_grows_with_bias(study):
    h = study[0].headline
    assert h["wrong_big_bias1"] < h["wrong_small_bias1"] / 2
    assert h["peter_panning_bias64"] > h["peter_panning_bias1"]


def test_exact_shadows_match_mitsuba(study):
    h = study[0].headline
    assert h["exact_rmse_mitsuba"] < h["none_rmse_mitsuba"] / 3


def test_pareto_front_is_not_dominated(study):
    """Recomputed from results.json's table: no setting is both faster and closer to exact than a front member."""
    res = json.loads((study[1] / "results.json").read_text())
    table = next(t for t in res["tables"] if t["title"].startswith("Shadow maps against"))
    rows = table["rows"]
    front = {tuple(r) for r in study[0].headline["pareto"]}
    for r in rows:
        if (r[0], r[1], r[2]) in front:
            assert not any(o[3] < r[3] and o[4] < r[4] for o in rows)
    assert pareto([(2.0, 1.0), (1.0, 2.0), (3.0, 3.0)]) == [0, 1]


def test_files(study):
    out = study[1]
    for name in ("README.md", "index.html", "results.json", "shadows_pareto.png", "shadows_images.png"):
        assert (out / name).stat().st_size > 500, name
