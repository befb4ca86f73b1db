"""Filament (npm ``filament``, its web build in headless Chromium) as an engine in the loop.

What is checked, and where each expected value comes from:

- the bundled spot and directional scenes against adsref's ``filament`` reading (a transcription of Filament's
  sources), as ``adsref check --lights filament --convention radiance --mask interior`` does;
- a Lambertian floor under one point light without ``range``, by hand (tests/engine_floor_scenes.py): Filament's
  Lambert is ``kd / pi`` at exposure 1, and gltfio 1.53's falloff radius for a range-less light is 10 m
  (libs/gltfio/src/AssetLoader.cpp ``createLight`` before PR #10327: "Use 10.0f units as a reasonable default
  falloff"), with the squared window ``saturate(1 - (d / r)^4)^2`` of shaders/src/surface_light_punctual.fs;
- showcase.toml exported to GLB (a near plane at zfar * 1e-10) against the GLB's ``filament`` reading: its point and
  spot lights are drawn (the page raises a near plane below zfar * 1e-6);
- the same floor under a spot light: the cone edges are ``fast::cos`` of the half-angles
  (filament/src/components/LightManager.cpp ``setSpotLightCone``; libs/math/include/math/fast.h), not ``cos``.

One browser for the module; six renders of at most 96 x 96 pixels.  Skipped where Chromium, Playwright or the npm
packages are missing.
"""

from __future__ import annotations

import dataclasses
import math
import warnings

import numpy as np
import pytest

from adsref.engines import availability, render_engine, session
from adsref.report.check import check_image
from adsref.scene.load import load_scene
from engine_floor_scenes import floor_geometry, floor_scene, spot_cone

REASON = availability("filament")
pytestmark = pytest.mark.skipif(REASON is not None, reason=f"Filament cannot run here: {REASON}")


@pytest.fixture(scope="module")
def browser():
    with session() as s:
        yield s


def fast_cos(x: float) -> float:
    """Filament's ``fast::cos`` (libs/math/include/math/fast.h), in float32 as it runs: ``x /= 2 pi; x -= 1/4 +
    floor(x + 1/4); x *= 16 |x| - 8; x += 0.225 x (|x| - 1)``."""
    f = np.float32
    x = f(x) * f(1.0 / (2.0 * math.pi))
    x = x - (f(0.25) + np.floor(x + f(0.25)))
    x = x * (f(16.0) * np.abs(x) - f(8.0))
    return float(x + f(0.225) * x * (np.abs(x) - f(1.0)))


def ramp(cos_t: np.ndarray, cos_inner: float, cos_outer: float) -> np.ndarray:
    """Filament's ``getAngleAttenuation``: ``saturate(cd scale + offset)^2``, ``scale = 1 / max(1/1024, cos_inner -
    cos_outer)``, ``offset = -cos_outer scale``."""
    scale = 1.0 / max(1.0 / 1024.0, cos_inner - cos_outer)
    return np.clip(cos_t * scale - cos_outer * scale, 0.0, 1.0) ** 2


def sized(name: str, width: int, height: int):
    scene = load_scene(name, lights="filament")
    return dataclasses.replace(scene, render=dataclasses.replace(scene.render, width=width, height=height))


@pytest.mark.parametrize("name", ["spot", "directional"])
def test_bundled_scene_passes_check_against_the_filament_reading(browser, name):
    """Filament's image of a bundled scene passes ``check --lights filament --convention radiance --mask interior``
    with a median relative error at most 1e-2 (the issue's bar); measured 8e-5 (spot) and 1.4e-5 (directional) at
    320 x 240.  The reference (adsref's reading) keeps the files' ``extras.adsref`` Phong highlights, which a
    diffuse-only engine does not draw: they stay above the median."""
    r = render_engine("filament", name, width=96, height=72, session=browser)
    assert r.encoding == "float" and r.version.startswith("1.53")
    res = check_image(r.rgb, sized(name, 96, 72), mask="interior", convention="radiance", median=1e-2)
    assert res.passed, res.worst
    assert res.quantiles["median"] <= 5e-3


def test_exported_toml_scene_keeps_its_point_and_spot_lights(browser, tmp_path):
    """showcase.toml exported to GLB (its camera's fitted znear is zfar * 1e-10) passes ``check --lights filament
    --convention radiance --mask interior`` against the GLB's ``filament`` reading (point, spot and directional
    lights): with the file's near plane as it is, Filament 1.53.4 drew only the directional light (median relative
    error 0.75 at 320 x 240); with the page's near plane raised to zfar * 1e-6 the median is 1.1e-4."""
    from adsref.export.gltf import export_gltf

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        glb = export_gltf(load_scene("showcase"), tmp_path / "showcase.glb")
        scene = load_scene(glb, lights="filament")
    assert sorted(light.type for light in scene.lights) == ["directional", "point", "spot"]
    r = render_engine("filament", glb, width=96, height=72, session=browser)
    assert any("near plane" in note for note in r.notes), r.notes
    scene = dataclasses.replace(scene, render=dataclasses.replace(scene.render, width=96, height=72))
    res = check_image(r.rgb, scene, mask="interior", convention="radiance", median=1e-2)
    assert res.passed, res.worst
    assert res.quantiles["median"] <= 5e-3


def test_point_light_without_range_is_windowed_at_10_m(browser, tmp_path):
    """A 0.25 cd point light 0.5 m above a kd = 0.5 floor, no ``range``: Filament's pixel is ``kd / pi * I * cos /
    d^2 * saturate(1 - (d / 10)^4)^2`` (by hand, the module's docstring) to 1e-3 of the peak; the radius
    ``(I / 0.05)^(1/4) = 1.5 m`` of later gltfio releases would leave every pixel beyond 1.5 m black."""
    glb = floor_scene(tmp_path / "point.gltf", {"type": "point", "intensity": 0.25}, yfov_deg=120.0)
    r = render_engine("filament", glb, width=96, height=96, session=browser)
    d, cos = floor_geometry(96, 96, yfov_deg=120.0)
    bare = 0.5 / math.pi * 0.25 * cos / d**2
    expected = bare * np.clip(1 - (d / 10.0) ** 4, 0, 1) ** 2
    image = r.rgb[..., 0].astype(np.float64)
    assert np.abs(image - expected).max() <= 1e-3 * expected.max()
    far = d > 3.0
    assert far.sum() > 1000 and image[far].min() > 0                         # lit beyond 1.5 m
    assert np.abs(image[far] / bare[far] - np.clip(1 - (d[far] / 10.0) ** 4, 0, 1) ** 2).max() < 5e-3


def test_spot_cone_edges_are_fast_cos(browser, tmp_path):
    """Filament's cone (10/35 degrees, :func:`spot_cone`) is :func:`ramp` of ``fast::cos`` of the half-angles
    (measured max error 6e-5 at 240 x 240), not of ``cos``, which is off by up to 2.6e-3 here: fast::cos(35 deg) -
    cos(35 deg) = 7.3e-4 moves the outer edge in by 0.073 degrees."""
    cone, cos = spot_cone(browser, "filament", tmp_path, 10.0, 35.0)
    inner, outer = math.radians(10.0), math.radians(35.0)
    fast = ramp(cos, fast_cos(inner), fast_cos(outer))
    exact = ramp(cos, math.cos(inner), math.cos(outer))
    assert np.abs(cone - fast).max() < 5e-4
    assert np.abs(cone - exact).max() > 2e-3
