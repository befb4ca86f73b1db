"""The engines study's closed forms: each engine's distance and cone factor relative to physics, from adsref's
readings of the bundled files (no engine runs here).

Distance: a light of ``point_lights.glb`` (0.25 cd; one without ``range``, one with ``range = 1.5 m``) read as each
engine (``lights = READINGS[engine]``); its attenuation model (:func:`adsref.lights.attenuation.factor`) times
``d^2``, times the light's colour over the extension's (Blender's 683 lm/W undone: ``unit_scale``), is the
engine's light over physics' ``I / d^2`` at distance ``d``.  Cone: ``spot.glb``'s 15/30 degree spot read as
each engine, its spot factor (:func:`adsref.lights.spot.factor`) against the extension's squared ramp, the
physical reference's cone (:mod:`adsref.engines.physics`).
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from adsref.studies.gltf_lights.theory import flux  # noqa: F401  (a cone's flux over 2 pi I: the write-up)

LIGHTS_FILE, NO_RANGE, WITH_RANGE = "point_lights", 0, 4     # point_lights.glb: lights 0-3 range-less, 4-7 range 1.5
SPOT_FILE = "spot"


def engines() -> tuple[str, ...]:
    from adsref.engines import ENGINE_NAMES

    return ENGINE_NAMES


@lru_cache(maxsize=None)
def _lights(name: str, reading: str):
    from adsref import load_scene

    return load_scene(name, lights=reading).lights


def distance_ratio(engine: str, index: int, d: np.ndarray) -> np.ndarray:
    """Light ``index`` of ``point_lights.glb`` as ``engine`` reads it, over physics' ``I / d^2``, at ``d``: its
    attenuation times ``d^2`` (its colour differs from the extension's only by the reading's units, Blender's
    1/683, which the comparison undoes)."""
    from adsref.engines import READINGS
    from adsref.lights.attenuation import factor

    light = _lights(LIGHTS_FILE, READINGS[engine])[index]
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.asarray(factor(light.attenuation, d), dtype=np.float64) * d * d


def extension_ratio(index: int, d: np.ndarray) -> np.ndarray:
    """The extension's own reading of the light (its window ``1 - (d/range)^4``) over physics."""
    from adsref.lights.attenuation import factor

    light = _lights(LIGHTS_FILE, "gltf")[index]
    return np.asarray(factor(light.attenuation, d), dtype=np.float64) * d * d


def cutoff(engine: str, index: int, lo: float = 1e-4, hi: float = 100.0) -> float:
    """The distance where the engine's light ends (its ratio reaches 0 and stays there): bisection on
    ``ratio > 0``; ``inf`` where it never ends before ``hi``."""
    def lit(x):
        return float(distance_ratio(engine, index, np.array([x]))[0]) > 0

    if lit(hi):
        return math.inf
    for _ in range(80):
        mid = math.sqrt(lo * hi)
        lo, hi = (mid, hi) if lit(mid) else (lo, mid)
    return hi


def distance_curves(d: np.ndarray) -> dict:
    """``{"d", "no_range": {engine: ratio}, "with_range": {...}, "range"}`` over the distances ``d``; the
    extension's own window under the key ``extension`` (physics is 1)."""
    ranged = _lights(LIGHTS_FILE, "gltf")[WITH_RANGE].attenuation.get("range")
    out = {"d": d, "range": ranged, "intensity": float(_lights(LIGHTS_FILE, "gltf")[NO_RANGE].color[0])}
    for key, index in (("no_range", NO_RANGE), ("with_range", WITH_RANGE)):
        out[key] = {e: distance_ratio(e, index, d) for e in engines()}
        out[key]["extension"] = extension_ratio(index, d)
    return out


def cone_factor(reading: str, theta: np.ndarray) -> np.ndarray:
    """``spot.glb``'s spot factor as ``reading`` reads it at ``theta`` degrees from the axis."""
    from adsref.backends.arrays import NUMPY
    from adsref.lights.spot import factor

    light = _lights(SPOT_FILE, reading)[0]
    t = np.radians(theta)
    return np.asarray(factor(NUMPY, np.cos(t), np.sin(t), light), dtype=np.float64)


def cone_edge(reading: str, lo: float = 0.0, hi: float = 89.0) -> float:
    """The angle (degrees) where ``spot.glb``'s spot as ``reading`` reads it goes dark: bisection on
    ``factor > 0`` between ``lo`` (lit) and ``hi`` (dark)."""
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if cone_factor(reading, np.array([mid]))[0] > 0 else (lo, mid)
    return 0.5 * (lo + hi)


def cone_curves(theta: np.ndarray) -> dict:
    """``{"theta", "cone": (inner, outer), "physics": the extension's ramp, engine: factor}``."""
    from adsref.engines import READINGS

    spot = _lights(SPOT_FILE, "gltf")[0]
    out = {"theta": theta, "cone": (float(spot.inner), float(spot.outer)), "physics": cone_factor("gltf", theta)}
    out |= {e: cone_factor(READINGS[e], theta) for e in engines()}
    return out




def curves(quick: bool) -> dict:
    """Both families of curves: distances 1 mm to 20 m (log grid), angles 0 to 32 degrees on a 0.005 degree grid
    (0.02 in a quick run)."""
    d = np.geomspace(1e-3, 20.0, 600 if quick else 2400)
    theta = np.arange(0.0, 32.0 + 1e-9, 0.02 if quick else 0.005)
    return {"distance": distance_curves(d), "cone": cone_curves(theta)}


# what in each engine's formula moves its light away from physics (the readings' docstrings cite the sources)
CAUSES = {
    "threejs": ("the range window squared, saturate(1 - (d/R)^4)^2; the distance floor 1 / max(d^2, 0.01) "
                "(0.1 m); the cone as smoothstep(cos outer, cos inner, cos theta) instead of the squared ramp",
                "three.js lights_pars_begin.glsl.js getDistanceAttenuation, getSpotAttenuation; GLTFLoader.js"),
    "babylon": ("the range window squared (GLTF falloff mode); the extension's squared ramp for the cone (the "
                "loader doubles the angles, the light halves them back)",
                "Babylon.js pbrDirectLightingFalloffFunctions.fx, KHR_lights_punctual.ts"),
    "filament": ("the range window squared, with 1 / max(d^2, 1e-4) (1 cm); a range-less light gets a 10 m radius "
                 "from gltfio 1.53.4 (later releases: (I / 0.05)^(1/4)); the cone's cosines from fast::cos",
                 "Filament surface_light_punctual.fs, gltfio AssetLoader.cpp createLight, LightManager.cpp"),
    "khronos": ("the extension's own formulas: its window 1 - (d/R)^4 (not squared) where a range is given; "
                "no guard on cos inner - cos outer",
                "glTF-Sample-Renderer punctual.glsl"),
    "cycles": ("none in distance: range is not imported, lights of radius 0 are inverse square; the cone as "
               "Blender's spot blend (a smoothstep over spot_size = 2 outer, blend = 1 - inner/outer); intensity "
               "in watts through 683 lm/W (undone here)",
               "glTF-Blender-IO imp/light.py; Cycles kernel/light/spot.h"),
    "eevee": ("every light windowed by its influence radius R = sqrt(max(rgb) W / 100 / 0.01), "
              "saturate(1 - (d^2/R^2)^2)^2: 0.068 m for a 0.25 cd light; the cone as Blender's spot blend",
              "Blender eevee_light.cc, eevee_light_lib.glsl light_influence_attenuation"),
}
