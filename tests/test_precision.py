"""Per-sample precision: ``x^p`` against ``pow``, and ``geometry_precision = "auto"`` on a stiff scene."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import adsref
from adsref.shaders.ads import shininess_power
from adsref.testing.analytic import ads_reference, camera_rays, hit_plane_y0


@pytest.mark.parametrize("p", [0.0, 0.3, 1.0, 32.0, 1000.0])
def test_shininess_power_is_pow(p):
    """Against numpy's float64 ``pow`` (0^0 = 1, 0^p = 0) for 0 and normal float32 ``x``.  Error bound: ``log2``
    and the product ``y = p log2 x`` are each rounded (about 1 ulp), and ``exp2`` turns an absolute error
    ``dy`` into a relative one ``ln2 dy``, so ``|rel| <= 1e-7 (4 + |y|)`` (1.3e-5 at the 2^-126 end).  Powers
    below 2^-126 are flushed to 0 (at most 1.2e-38 off)."""
    x = np.concatenate([[0.0, 1e-37, 1e-20, 1e-6, 0.5, 0.999999, 1.0], np.linspace(0, 1, 1001)]).astype(np.float32)
    got = shininess_power(x, p).astype(np.float64)
    want = np.power(x.astype(np.float64), p)
    normal = want >= 2.0 ** -126
    y = np.abs(np.log2(want[normal]))
    assert np.all(np.abs(got[normal] - want[normal]) <= 1e-7 * (4 + y) * want[normal])
    assert np.all(np.abs(got[~normal] - want[~normal]) <= 2.0 ** -126)
    if p > 0:
        assert got[0] == 0.0
    else:
        assert np.all(got == 1.0)
    lit = np.arange(len(x)) % 2 == 0
    np.testing.assert_array_equal(shininess_power(x, p, lit=lit)[~lit], 0.0)


def _stiff_scene(precision: str):
    """A plane y = 0 seen from 1000 up through a 0.05 degree lens, lit by a point 1e-3 above one pixel's
    surface point: ``|P| / |L - P|`` is 1e6 there, so float32 positions (1e-7 x 1000 = 1e-4 of error against a
    1e-3 distance) cannot resolve the light vector."""
    W = 8
    o, d = camera_rays([0, 1000, 0], [0, 0, 0], [0, 0, -1], 0.05, W, W)
    P, _ = hit_plane_y0(o, d)
    light = {"type": "point", "position": [P[3, 4, 0], 1e-3, P[3, 4, 2]], "color": [1, 1, 1]}
    scene = adsref.scene_from_dict({
        "render": {"width": W, "height": W, "geometry_precision": precision},
        "camera": {"position": [0, 1000, 0], "target": [0, 0, 0], "up": [0, 0, -1], "fov": 0.05},
        "objects": [{"mesh": "plane", "size": 4.0, "material": {"ambient": [0.8, 0.6, 0.4],
                                                               "diffuse": [0.8, 0.6, 0.4]}}],
        "lights": [light]})
    amb, dif, spe = ads_reference(P.reshape(-1, 3), np.tile([0.0, 1.0, 0.0], (W * W, 1)), [0, 1000, 0],
                                  [0.8, 0.6, 0.4], [0.8, 0.6, 0.4], [0, 0, 0], 32.0, [0, 0, 0], [light])
    return scene, (amb + dif + spe).reshape(W, W, 3)


def test_auto_precision_resolves_a_light_next_to_a_far_surface(backend):
    """Closed form (adsref/testing/analytic.py): under the light n.l = 1 and r = 1e-3, so the pixel is kd / h^2 = 8e5;
    ``auto`` matches every pixel to 1e-5 like ``float64`` and sends the triangles near the light to float64,
    while ``float32`` is off by more than 1 % (the case the refinement exists for)."""
    scene, want = _stiff_scene("auto")
    res = adsref.render(scene, backend=backend)
    assert res.rgb[3, 4, 0] == pytest.approx(0.8e6, rel=1e-5)
    np.testing.assert_allclose(res.rgb, want, rtol=1e-5)
    assert 0 < res.stats["float64_triangles"] <= res.stats["raster_triangles"]
    np.testing.assert_allclose(adsref.render(_stiff_scene("float64")[0], backend=backend).rgb, want, rtol=1e-5)
    f32 = adsref.render(_stiff_scene("float32")[0], backend=backend).rgb
    assert np.max(np.abs(f32 - want) / want) > 1e-2


def test_auto_precision_stays_float32_when_no_light_is_near(backend):
    """The benchmark's kind of scene (a unit sphere 3 from the camera, a light 3.5 from it): the bound
    (q_max / q_min) |P| / |L - P| stays near 2, so no triangle needs float64, and the image equals the float32
    one bit for bit."""
    scene = adsref.scene_from_dict({
        "render": {"width": 64, "height": 64},
        "camera": {"position": [0, 0, 3], "target": [0, 0, 0], "fov": 45},
        "objects": [{"mesh": "sphere", "material": {"diffuse": [0.8, 0.3, 0.2], "specular": [0.5, 0.5, 0.5]}}],
        "lights": [{"type": "point", "position": [-2, 2, 2], "color": [6, 6, 6]}]})
    res = adsref.render(scene, backend=backend)
    assert res.stats["float64_triangles"] == 0
    f32 = dataclasses.replace(scene, render=dataclasses.replace(scene.render, geometry_precision="float32"))
    np.testing.assert_array_equal(res.rgb, adsref.render(f32, backend=backend).rgb)


def _grazing_directional(precision: str, deg: float):
    """An oblique view of the plane y = 0 lit by a directional light ``deg`` from the normal, with specular."""
    t = np.radians(deg)
    light = {"type": "directional", "direction": [np.sin(t), -np.cos(t), 0.0], "color": [1, 1, 1]}
    d = {"render": {"width": 24, "height": 24, "geometry_precision": precision},
         "camera": {"position": [2.4, 0.9, 0.5], "target": [0, 0, 0], "up": [0, 1, 0], "fov": 40},
         "objects": [{"mesh": "plane", "size": 4, "material": {"diffuse": [0.8, 0.6, 0.4],
                                                             "specular": [0.5, 0.5, 0.5], "shininess": 4}}],
         "lights": [light]}
    return adsref.scene_from_dict(d), light, d["camera"]


@pytest.mark.parametrize("deg", [90 - 1e-7, 90 + 1e-7])
def test_grazing_light_decides_n_dot_l_in_float64(deg, backend):
    """Issue 11: a light within 1e-7 degrees of a plane's horizon (|n.l| = 1.7e-9, below float32's error on n.l)
    is lit exactly on the side it is on: the "auto" bound flags the plane's triangles (NDOTL_MIN = 2^-16), and
    the specular term ks max(r.v, 0)^4, which n.l > 0 gates, matches the closed form (tests/analytic.py) on every
    covered pixel above the horizon and is 0 below it."""
    scene, light, cam = _grazing_directional("auto", deg)
    res = adsref.render(scene, backend=backend)
    assert res.stats["float64_triangles"] == res.stats["raster_triangles"] == 2
    o, dirs = camera_rays(cam["position"], cam["target"], cam["up"], cam["fov"], 24, 24)
    P, t = hit_plane_y0(o, dirs)
    m = res.mask & (t > 0) & (np.abs(P[..., 0]) < 1.99) & (np.abs(P[..., 2]) < 1.99)
    amb, dif, spe = ads_reference(P[m], np.tile([0.0, 1.0, 0.0], (int(m.sum()), 1)), cam["position"], [1] * 3,
                                  [0.8, 0.6, 0.4], [0.5] * 3, 4.0, [0, 0, 0], [light])
    want = amb + dif + spe
    assert m.sum() > 300
    if deg < 90:
        assert want.max() > 0.01     # a visible highlight of a grazing light
        np.testing.assert_allclose(res.rgb[m], want, rtol=1e-5, atol=1e-9)
    else:
        assert np.all(want == 0) and np.all(res.rgb[m] == 0)


def test_curved_terminators_stay_float32():
    """The n.l bound flags flat faces only: on a finely tessellated sphere some triangle planes pass within
    2^-16 of the light (the terminator), but their vertex normals sweep n.l through 0 across them, so float32
    shades them (no float64 planes for a plain lit sphere); a plane with a light 1e-9 above it is flagged."""
    sphere = {"render": {"width": 64, "height": 64}, "camera": {"position": [0, 0, 3.2], "fov": 40},
              "objects": [{"mesh": "sphere", "subdivisions": 6, "material": {"specular": [0.4] * 3}}],
              "lights": [{"type": "point", "position": [2, 2, 3], "color": [3, 3, 3]},
                         {"type": "directional", "direction": [-1, -0.3, 0.2]}]}
    assert adsref.render(adsref.scene_from_dict(sphere)).stats["float64_triangles"] == 0
    low = {**sphere, "objects": [{"mesh": "plane", "size": 2}], "camera": {"position": [0.9, 1.1, 2.3]},
           "lights": [{"type": "point", "position": [0.3, 1e-9, -0.2]}]}
    assert adsref.render(adsref.scene_from_dict(low)).stats["float64_triangles"] == 2
