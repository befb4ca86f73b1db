"""Khronos' glTF Sample Viewer (npm ``@khronosgroup/gltf-viewer``, in headless Chromium) as the engine ``khronos``.

The viewer is the extension authors' own renderer, so adsref's reading for it is ``gltf`` (the extension's range
window and spot ramp).  What is checked, and where each expected value comes from:

- the bundled glTF scenes against the ``gltf`` reading, as ``adsref check --lights gltf --convention radiance
  --mask interior`` does (the issue's bar: median relative error at most 1e-2);
- the one difference the extension's text and the viewer's punctual.glsl have: the viewer's spot ramp
  ``(cd - cos_outer) / (cos_inner - cos_outer)`` has no ``max(0.001, ...)`` guard, so a cone whose edges are closer
  than 0.001 in cosine (29.95/30 degrees: 4.4e-4) has a harder edge than the extension's reference code gives.

One browser for the module; five renders of at most 96 x 96 pixels.  Skipped where Chromium, Playwright or the npm
packages are missing.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from adsref.engines import availability, render_engine, session
from adsref.report.check import check_image
from adsref.scene.load import load_scene
from engine_floor_scenes import spot_cone

REASON = availability("khronos")
pytestmark = pytest.mark.skipif(REASON is not None, reason=f"the glTF Sample Viewer cannot run here: {REASON}")
SIZES = {"point_lights": (96, 48), "spot": (96, 72), "directional": (96, 72)}


@pytest.fixture(scope="module")
def browser():
    with session() as s:
        yield s


@pytest.mark.parametrize("name", sorted(SIZES))
def test_bundled_scene_passes_check_against_the_gltf_reading(browser, name):
    """The viewer's image of a bundled scene passes ``check --lights gltf --convention radiance --mask interior``
    with a median relative error at most 1e-2; measured at 320 x 240 (480 x 240): 3.2e-4 (point_lights), 1.6e-5
    (spot), 6.6e-8 (directional).  The reference keeps the files' ``extras.adsref`` Phong highlights, which a
    diffuse-only engine does not draw: they stay above the median."""
    width, height = SIZES[name]
    r = render_engine("khronos", name, width=width, height=height, session=browser)
    assert r.encoding == "float" and r.version.startswith("1.1")
    scene = load_scene(name, lights="gltf")
    scene = dataclasses.replace(scene, render=dataclasses.replace(scene.render, width=width, height=height))
    res = check_image(r.rgb, scene, mask="interior", convention="radiance", median=1e-2)
    assert res.passed, res.worst
    assert res.quantiles["median"] <= 5e-3


def test_spot_ramp_has_no_guard(browser, tmp_path):
    """A 29.95/30 degree cone (cos_inner - cos_outer = 4.4e-4 < 0.001): the viewer's cone (tests/engine_floor_scenes.py
    ``spot_cone``) is ``saturate((cd - cos_outer) / (cos_inner - cos_outer))^2`` (measured max error 3.6e-4), and the
    extension's guarded ``saturate((cd - cos_outer) / max(0.001, cos_inner - cos_outer))^2`` misses it by up to 0.35
    (measured) over the edge's pixels."""
    cone, cos = spot_cone(browser, "khronos", tmp_path, 29.95, 30.0)
    ci, co = math.cos(math.radians(29.95)), math.cos(math.radians(30.0))
    bare = np.clip((cos - co) / (ci - co), 0.0, 1.0) ** 2
    guarded = np.clip((cos - co) / max(0.001, ci - co), 0.0, 1.0) ** 2
    assert np.abs(cone - bare).max() < 2e-3
    assert np.abs(cone - guarded).max() > 0.2
