"""The attenuation catalogue (adsref.lights.attenuation): each engine model at hand-computed distances, from the
formulas their sources give (shared/anchors.md section 1), and its use from scene files."""


import numpy as np
import pytest

import adsref
from adsref.lights import attenuation as A

R = np.array([0.5, 2.0, 9.0, 11.0])


def test_polynomial_is_the_lecture_model():
    # 1 / (a0 + a1 r + a2 r^2) with (1, 0.5, 0.25) at r = 2: 1 / (1 + 1 + 1) = 1/3
    assert A.polynomial(np.array([2.0]), 1.0, 0.5, 0.25)[0] == pytest.approx(1 / 3)


@pytest.mark.parametrize("name,params,expected", [
    # OpenGL defaults (1, 0, 0): no attenuation
    ("opengl", {}, [1.0, 1.0, 1.0, 1.0]),
    # D3D9 1/d^2 with Range 10: 0 beyond
    ("d3d9", {"att0": 0.0, "att1": 0.0, "att2": 1.0, "range": 10.0}, [4.0, 0.25, 1 / 81, 0.0]),
    # Ogre range 13 row: 1 / (1 + 0.35 d + 0.44 d^2), cut at 13
    ("ogre", {"range": 13}, [1 / (1 + 0.175 + 0.11), 1 / (1 + 0.7 + 1.76), 1 / (1 + 3.15 + 35.64),
                             1 / (1 + 3.85 + 53.24)]),
    # UE4 radius 10 in centimetres (bias 1): (1 - (d/10)^4)^2 / (d^2 + 1); 0 beyond the radius
    ("ue4", {"radius": 10.0, "bias": 1.0}, [(1 - 0.05 ** 4) ** 2 / 1.25, (1 - 0.2 ** 4) ** 2 / 5, (1 - 0.9 ** 4) ** 2 / 82, 0.0]),
    # UE4 in metres (the default): DistanceBiasSqr 1 cm^2 = 1e-4 m^2
    ("ue4", {"radius": 10.0}, [(1 - 0.05 ** 4) ** 2 / 0.2501, (1 - 0.2 ** 4) ** 2 / 4.0001,
                                             (1 - 0.9 ** 4) ** 2 / 81.0001, 0.0]),
    # Frostbite radius 10: (1 - (d^2/100)^2)^2 / max(d^2, 1e-4)
    ("frostbite", {"radius": 10.0}, [(1 - 0.0025 ** 2) ** 2 / 0.25, (1 - 0.04 ** 2) ** 2 / 4, (1 - 0.81 ** 2) ** 2 / 81,
                                     0.0]),
    # Unity URP range 10: same window as Frostbite, 1/d^2 without a floor
    ("unity_urp", {"range": 10.0}, [(1 - 0.0025 ** 2) ** 2 / 0.25, (1 - 0.04 ** 2) ** 2 / 4,
                                    (1 - 0.81 ** 2) ** 2 / 81, 0.0]),
    # Godot range 10, decay 2: (1 - (d/10)^4)^2 / d^2
    ("godot", {"range": 10.0, "decay": 2.0}, [(1 - 0.05 ** 4) ** 2 / 0.25, (1 - 0.2 ** 4) ** 2 / 4,
                                              (1 - 0.9 ** 4) ** 2 / 81, 0.0]),
    # three.js, distance 0: 1 / max(d^2, 0.01)
    ("threejs", {"decay": 2.0}, [4.0, 0.25, 1 / 81, 1 / 121]),
    # three.js legacy, distance 10, decay 1: saturate(1 - d/10)
    ("threejs_legacy", {"distance": 10.0, "decay": 1.0}, [0.95, 0.8, 0.1, 0.0]),
    # EEVEE radius 10: inverse square times the Frostbite window
    ("eevee", {"radius": 10.0}, [(1 - 0.0025 ** 2) ** 2 / 0.25, (1 - 0.04 ** 2) ** 2 / 4, (1 - 0.81 ** 2) ** 2 / 81,
                                 0.0]),
])
def test_engine_models(name, params, expected):
    m = A.AttenuationModel(name, tuple(sorted(params.items())))
    np.testing.assert_allclose(A.factor(m, R), expected, rtol=1e-12)


def test_model_from_scene_file_renders_its_factor():
    """A point light 2 above a plane with {model = "ue4", radius = 10}: the pixel under it gets kd c f(2),
    f(2) = (1 - 0.2^4)^2 / (2^2 + 1e-4) (Karis 2013 with the 1 cm^2 bias in metres)."""
    d = {"render": {"width": 8, "height": 8},
         "camera": {"type": "orthographic", "position": [0, 5, 0], "target": [0, 0, 0], "up": [0, 0, -1], "height": 2},
         "objects": [{"mesh": "plane", "size": 4, "material": {"diffuse": [0.5, 0.5, 0.5]}}],
         "lights": [{"type": "point", "position": [-0.875, 2, -0.875], "color": [1, 1, 1],
                     "attenuation": {"model": "ue4", "radius": 10}}]}
    res = adsref.render(adsref.scene_from_dict(d))
    np.testing.assert_allclose(res.rgb[0, 0], 0.5 * (1 - 0.2 ** 4) ** 2 / 4.0001, rtol=1e-5)


@pytest.mark.parametrize("att,words", [({"model": "quake"}, "expected one of"),
                                       ({"radius": 3}, "attenuation.model: missing"),
                                       ({"model": "ue4", "radius": -1}, "must be > 0"),
                                       ({"model": "ogre", "range": 42}, "Ogre table's ranges"),
                                       ({"model": "ue4", "range": 3}, "unknown key")])
def test_bad_models_are_one_clear_error(att, words):
    d = {"lights": [{"type": "point", "position": [0, 1, 0], "attenuation": att}]}
    with pytest.raises(adsref.SceneError, match=words):
        adsref.scene_from_dict(d)
