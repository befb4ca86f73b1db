"""The lecture's worked examples (shared/seed, "Barwa i natezenie swiatla" and "Model oswietlenia Lamberta")."""

import math

import numpy as np

import adsref
from adsref.shaders.ads import shade


def _plane(light=None, ambient=(0, 0, 0), ka=(0.1, 0.3, 1.0), kd=(0.1, 0.3, 1.0), backend=None):
    d = {
        "render": {"width": 16, "height": 12, "shading": "phong"},
        "camera": {"position": [0, 3, 0.01], "target": [0, 0, 0], "fov": 40},
        "ambient": {"color": list(ambient)},
        "objects": [{"mesh": "plane", "size": 10, "material": {"ambient": list(ka), "diffuse": list(kd)}}],
        "lights": [light] if light else [],
    }
    return adsref.render(adsref.scene_from_dict(d), backend=backend)


def test_ambient_example(backend):
    """Lecture: object colour (0.1, 0.3, 1.0) under ambient light (0.9, 0.9, 0.8) gives (0.09, 0.27, 0.8)."""
    res = _plane(ambient=(0.9, 0.9, 0.8), backend=backend)
    assert res.mask.all()
    np.testing.assert_allclose(res.rgb.reshape(-1, 3), np.tile([0.09, 0.27, 0.8], (16 * 12, 1)), rtol=1e-6)


def test_directional_example_at_30_degrees(backend):
    """Lecture: (0.1,0.3,1.0)*(0.9,0.9,0.8) = (0.09,0.27,0.8); at 30 deg, 0.866 * that = (0.08, 0.23, 0.69)."""
    tilt = math.radians(30)
    light = {"type": "directional", "direction": [math.sin(tilt), -math.cos(tilt), 0], "color": [0.9, 0.9, 0.8]}
    res = _plane(light=light, backend=backend)
    expected = math.cos(tilt) * np.array([0.09, 0.27, 0.8])
    np.testing.assert_allclose(res.rgb.reshape(-1, 3), np.tile(expected, (16 * 12, 1)), rtol=1e-6)
    # and to the lecture's two decimals
    np.testing.assert_allclose(np.round(res.rgb[0, 0].astype(np.float64), 2), [0.08, 0.23, 0.69])


def test_shade_function_direct():
    """The model at one point, by hand: n = +y, light from 30 deg, no specular."""
    P = np.zeros((3, 1))
    n = np.array([[0.0], [1.0], [0.0]])
    v = n.copy()
    light = adsref.DirectionalLight(direction=(math.sin(math.radians(30)), -math.cos(math.radians(30)), 0.0),
                                    color=(0.9, 0.9, 0.8))
    kd = np.array([[0.1], [0.3], [1.0]])
    out = shade(P, n, v, kd, kd, np.zeros((3, 1)), 1.0, (0.9, 0.9, 0.8), (light,))
    np.testing.assert_allclose(out.ambient[:, 0], [0.09, 0.27, 0.8])
    np.testing.assert_allclose(out.diffuse[:, 0], 0.8660254037844386 * np.array([0.09, 0.27, 0.8]))
