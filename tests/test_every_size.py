"""Every image size, every backend: the drjit kernels render what numpy renders, whatever the frame.

A property test (hypothesis) over image sizes of 1 to 4096 pixels a side
(extreme aspect ratios included), ssaa 1 to 64, every shading mode, shadows
none / exact / map, and the band height the schedule cuts the image into: a
band that no triangle reaches (the sky above a floor), a band whose triangles
all fall between sample centres, a frame with nothing on screen.  Each kernel
must take an empty input (drjit cannot combine a width-0 array with a scalar:
``incompatible sizes (0, 1)``), which is what crashed the default backend on
large renders.

The agreement asserted, drjit against the numpy reference (the tolerance the
README documents for the two backends):

- the same coverage, the same object ids and the same render mask: the
  rasterizers are integer arithmetic, so their visibility buffers are equal;
- colours equal to float32 rounding: ``rtol = 1e-5 + 5e-7 * shininess``
  (``x^p`` multiplies the base's rounding by ``p``) and ``atol = 1e-5`` of the
  image's peak (values that cross zero).

The scenes are smooth (no light in a triangle's plane, spot cones a few
degrees wide), so that no pixel sits on a step of the model that float32
rounding could put on either side.

Each example's samples (width x height x ssaa^2) are bounded by the profile's
budget, so that the test runs in seconds in CI: ``ADSREF_PROPERTY_PROFILE=slow``
runs more examples with up to 2^24 samples (4096 x 4096 at ssaa 1) each.
"""

from __future__ import annotations

import math
import os
from unittest import mock

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import adsref
from adsref.pipeline import schedule
from conftest import require_drjit

PROFILES = {  # examples, most samples in one example
    "ci": (30, 1 << 16),
    "slow": (300, 1 << 24),
}
EXAMPLES, SAMPLES = PROFILES[os.environ.get("ADSREF_PROPERTY_PROFILE", "ci")]
SHININESS = 32.0


@st.composite
def frames(draw, samples: int = SAMPLES):
    """``(width, height, ssaa)`` with ``width * height * ssaa^2 <= samples``: ssaa first (1-64), then a width and a
    height that fit, either side anywhere from 1 to 4096 (so 4096 x 1 and 1 x 4096 come up)."""
    k = draw(st.integers(1, min(64, math.isqrt(samples))))
    pixels = samples // (k * k)
    if draw(st.booleans()):
        w = draw(st.integers(1, min(4096, pixels)))
        h = draw(st.integers(1, min(4096, max(1, pixels // w))))
    else:
        h = draw(st.integers(1, min(4096, pixels)))
        w = draw(st.integers(1, min(4096, max(1, pixels // h))))
    return w, h, k


def scene_dict(w: int, h: int, k: int, shading: str, shadows: str, view: str) -> dict:
    """A ball on a floor lit by a point, a spot and a directional light, all well clear of the surfaces.

    ``view``: ``"floor"`` sees the floor in the lower part of the frame and sky above it (bands no triangle
    reaches); ``"away"`` looks up into the sky (no triangle on screen at all); ``"ball"`` a close view of the
    ball."""
    camera = {"floor": {"position": [0, 1.2, 4.5], "target": [0, 0.2, 0], "fov": 40},
              "away": {"position": [0, 1.0, 4.0], "target": [0, 6.0, 4.0], "up": [0, 0, -1], "fov": 30},
              "ball": {"position": [0, 0.7, 2.0], "target": [0, 0.5, 0], "fov": 35}}[view]
    render = {"width": w, "height": h, "ssaa": k, "shading": shading, "shadows": shadows}
    if shadows == "map":
        render["shadow_map"] = {"size": 256, "pcf": 3}
    return {
        "render": render,
        "camera": camera,
        "ambient": {"color": [0.05, 0.05, 0.05]},
        "objects": [
            {"name": "floor", "mesh": "plane", "size": 4, "subdivisions": 4,
             "material": {"ambient": [0.6, 0.6, 0.6], "diffuse": [0.6, 0.6, 0.6], "specular": [0.2, 0.2, 0.2],
                          "shininess": SHININESS}},
            {"name": "ball", "mesh": "sphere", "radius": 0.5, "subdivisions": 3, "translate": [0, 0.5, 0],
             "material": {"ambient": [0.8, 0.3, 0.2], "diffuse": [0.8, 0.3, 0.2], "specular": [0.5, 0.5, 0.5],
                          "shininess": SHININESS}},
        ],
        "lights": [
            {"type": "point", "position": [1.3, 2.6, 1.1], "color": [3, 2.8, 2.5], "attenuation": [1, 0, 0.3]},
            {"type": "spot", "position": [-1.5, 3.0, 0.8], "direction": [1.5, -3.0, -0.8], "color": [4, 4, 4.5],
             "inner": 12, "outer": 30, "falloff": "smoothstep"},
            {"type": "directional", "direction": [0.3, -1, -0.4], "color": [0.2, 0.2, 0.25]},
        ],
    }


def assert_backends_agree(d: dict, band_samples: int) -> None:
    """drjit against numpy on scene ``d`` with bands of about ``band_samples`` samples (see the module docstring
    for the tolerance and where it comes from)."""
    scene = adsref.scene_from_dict(d)
    with mock.patch.object(schedule, "BAND_SAMPLES", band_samples):
        a = adsref.render(scene, backend="numpy")
        b = adsref.render(scene, backend="drjit")
    assert b.stats["backend"] == "drjit-llvm"
    assert a.rgb.shape == b.rgb.shape == (d["render"]["height"], d["render"]["width"], 3)
    np.testing.assert_array_equal(a.coverage, b.coverage)
    np.testing.assert_array_equal(a.mask, b.mask)
    np.testing.assert_array_equal(a.object_id, b.object_id)
    scale = max(float(a.rgb.max()), 1e-6)
    np.testing.assert_allclose(b.rgb, a.rgb, rtol=1e-5 + 5e-7 * SHININESS, atol=1e-5 * scale)


@settings(max_examples=EXAMPLES, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(frame=frames(), shading=st.sampled_from(["none", "flat", "gouraud", "phong"]),
       shadows=st.sampled_from(["none", "exact", "map"]), view=st.sampled_from(["floor", "away", "ball"]),
       band=st.sampled_from([schedule.BAND_SAMPLES, 1 << 12, 1 << 8]))
def test_drjit_renders_what_numpy_renders_at_every_size(frame, shading, shadows, view, band):
    require_drjit()
    assert_backends_agree(scene_dict(*frame, shading, shadows, view), band)


@pytest.mark.parametrize("w, h, k, shading, shadows", [
    (1, 1, 1, "phong", "none"), (4096, 1, 1, "phong", "exact"), (1, 4096, 1, "gouraud", "map"),
    (1, 1, 64, "flat", "none"), (3, 2, 40, "phong", "map"), (2, 3, 14, "none", "exact"),
])
@pytest.mark.parametrize("view", ["floor", "away"])
def test_drjit_renders_what_numpy_renders_at_the_extremes(w, h, k, shading, shadows, view):
    """The corners of the space the property test draws from, each run every time (hypothesis may not reach
    them), with bands of a few rows so that some are empty."""
    require_drjit()
    assert_backends_agree(scene_dict(w, h, k, shading, shadows, view), 1 << 8)


def test_drjit_renders_a_frame_whose_top_band_is_empty_at_the_real_band_size():
    """The reported crash, at the schedule's own band size: 2048 x 2048 (two bands of 2^21 samples) with the floor
    in the lower half only, so the top band has no triangle (before: ``jit_var_mul ... incompatible sizes (0, 1)``
    in the span kernel)."""
    require_drjit()
    d = scene_dict(2048, 2048, 1, "phong", "none", "floor")
    d["camera"] = {"position": [0, 1.2, 6.0], "target": [0, 1.2, 0], "fov": 40}   # the horizon at the middle row, all below it
    scene = adsref.scene_from_dict(d)
    b = adsref.render(scene, backend="drjit")
    assert not b.mask[:1024].any() and b.mask[1024:].any()   # the premise: the top band sees nothing
    a = adsref.render(scene, backend="numpy")
    np.testing.assert_array_equal(a.object_id, b.object_id)
    np.testing.assert_allclose(b.rgb, a.rgb, rtol=1e-5 + 5e-7 * SHININESS, atol=1e-5 * float(a.rgb.max()))


def test_drjit_renders_are_the_same_from_render_to_render():
    """The slow profile's find: with bands rasterized on two worker threads while the calling thread shaded, one
    sample in a few hundred thousand came out with another triangle in about one drjit render in five (drjit's
    kernels evaluated from two Python threads at once).  Every kernel of a render now holds one lock
    (adsref.backends.runtime.KERNELS).  Forty renders of that frame must all be numpy's (before: 4 of 5 runs of
    16 renders had a differing one)."""
    require_drjit()
    scene = adsref.scene_from_dict(scene_dict(44, 18, 44, "gouraud", "none", "ball"))
    with mock.patch.object(schedule, "BAND_SAMPLES", 1 << 8), mock.patch.dict(os.environ, {"ADSREF_THREADS": "2"}):
        expected = adsref.render(scene, backend="numpy").object_id
        for _ in range(40):
            np.testing.assert_array_equal(adsref.render(scene, backend="drjit").object_id, expected)
