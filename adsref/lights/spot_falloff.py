"""Spot-light angular falloff: adsref's four curves and real engines' spot models (a catalogue, no rendering).

Every curve is a vectorized function ``f(cos_t, **params)`` of ``cos_t``, the
cosine of the angle theta between the spot axis and the direction from the
light to the shaded point, returning the spot factor in [0, 1]; a spot light
then gives ``I f(theta) / d^2``.  **All angles are in degrees.**  Half-angles
(from the axis) unless a function says otherwise: Direct3D 9, Unity and
Blender take full cone angles in their own APIs; the functions below document
how their parameters map.  Sources are cited per function.

Families (several engines share one curve, see :data:`MODELS`):

- linear in theta: Mitsuba 3 ``spot``, adsref ``linear_angle``
- cosine ramp ``t = (cos theta - cos o) / (cos i - cos o)`` to a power: adsref ``linear_cosine`` (t),
  adsref ``d3d9`` and Direct3D 9 (t^p), Unity URP / UE4 / Frostbite (t^2)
- smoothstep of the cosine ramp: adsref ``smoothstep``, three.js, Blender EEVEE / Cycles
- ``cos^e theta`` with a hard cut: OpenGL fixed function
- ``1 - ((1 - cos theta) / (1 - cos a))^k``: Godot 4
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from adsref.backends.arrays import NUMPY
from adsref.lights.cones import (GLTF_CONES, _cos, _smoothstep, babylon_cone, blender, blender_cone,  # noqa: F401
                                 filament_cone, gltf_cone, gltf_ramp, threejs, threejs_cone)
from adsref.lights.spot import factor as spot_factor
from adsref.scene.model import SpotLight


# --- the reference -------------------------------------------------------------------------------------------

def mitsuba(cos_t, beam_width=15.0, cutoff_angle=20.0):
    """Mitsuba 3 ``spot`` (src@v3.9.1 src/emitters/spot.cpp ``falloff_curve``): ``1`` for
    ``cos theta >= cos(beam_width)``, ``(cutoff - theta) / (cutoff - beam_width)`` for ``cos theta > cos(cutoff)``,
    else 0; linear in the ANGLE, half-angles, defaults cutoff 20 and beam 0.75 cutoff."""
    c = _cos(cos_t)
    tb, tc = np.radians(beam_width), np.radians(cutoff_angle)
    with np.errstate(divide="ignore", invalid="ignore"):
        ramp = (tc - np.arccos(c)) / (tc - tb)
    return np.where(c >= np.cos(tb), 1.0, np.where(c > np.cos(tc), ramp, 0.0))


def mitsuba_flux(beam_width, cutoff_angle):
    """Mitsuba's spot flux over ``2 pi I``: ``int_0^pi f(theta) sin theta dtheta = 1 - (sin tc - sin tb)/(tc - tb)``.

    Integrating Mitsuba's spot flux by parts: ``int_tb^tc (tc - t) sin t dt = (tc - tb) cos tb - (sin tc - sin tb)``,
    plus ``1 - cos tb`` from the full-intensity core; the limit ``tb -> tc`` is ``1 - cos tc``.
    """
    tb, tc = np.radians(beam_width), np.radians(cutoff_angle)
    if tc == tb:
        return 1.0 - np.cos(tc)
    return 1.0 - (np.sin(tc) - np.sin(tb)) / (tc - tb)


# --- adsref's four (adsref.lights.spot.factor) ----------------------------------------------------------------

def _adsref(cos_t, inner, outer, falloff, exponent=1.0):
    c = _cos(cos_t)
    inner = min(float(inner), float(outer))  # an inner angle past the edge is a hard edge at ``outer``
    light = SpotLight(inner=inner, outer=float(outer), falloff=falloff, exponent=float(exponent))
    return spot_factor(NUMPY, c, np.sqrt(np.maximum(0.0, 1.0 - c * c)), light)


def linear_angle(cos_t, inner=20.0, outer=30.0):
    """adsref ``linear_angle`` (adsref.lights.spot.factor): ``(outer - theta) / (outer - inner)``, Mitsuba 3's curve."""
    return _adsref(cos_t, inner, outer, "linear_angle")


def linear_cosine(cos_t, inner=20.0, outer=30.0):
    """adsref ``linear_cosine`` (adsref.lights.spot.factor): ``(cos theta - cos o) / (cos i - cos o)`` clamped;
    Direct3D 9 with ``Falloff = 1``."""
    return _adsref(cos_t, inner, outer, "linear_cosine")


def smoothstep(cos_t, inner=20.0, outer=30.0):
    """adsref ``smoothstep`` (adsref.lights.spot.factor): ``s^2 (3 - 2 s)`` of the cosine ramp; three.js and
    Blender's curve."""
    return _adsref(cos_t, inner, outer, "smoothstep")


def d3d9(cos_t, inner=20.0, outer=30.0, exponent=1.0):
    """adsref ``d3d9`` (adsref.lights.spot.factor): the cosine ramp ``^ exponent`` (Direct3D 9 ``Falloff``)."""
    return _adsref(cos_t, inner, outer, "d3d9", exponent)


# --- engines -------------------------------------------------------------------------------------------------

def opengl(cos_t, cutoff=180.0, exponent=0.0):
    """OpenGL fixed function (glLightf ``GL_SPOT_CUTOFF``/``GL_SPOT_EXPONENT``; Blythe, SIGGRAPH'99 notes 23.2.2):
    ``max(cos theta, 0)^e`` for ``cos theta >= cos(cutoff)``, 0 outside (a hard edge); ``cutoff`` is the half-angle,
    180 (the default) means no spot, ``e`` in [0, 128] defaults to 0."""
    c = _cos(cos_t)
    base = np.maximum(c, 0.0) ** float(exponent)  # 0^0 = 1, as in GL
    if cutoff == 180.0:
        return base
    return np.where(c >= np.cos(np.radians(cutoff)), base, 0.0)


def direct3d9(cos_t, inner=20.0, outer=30.0, falloff=1.0):
    """Direct3D 9 fixed function ("Attenuation and Spotlight Factor (Direct3D 9)", D3DLIGHT9):
    1 for ``rho > cos(Theta/2)``, 0 for ``rho <= cos(Phi/2)``, else
    ``((rho - cos(Phi/2)) / (cos(Theta/2) - cos(Phi/2)))^Falloff``, ``rho = cos theta``.

    D3D9's ``Theta``/``Phi`` are the FULL inner/outer cone angles in radians,
    halved internally; here ``inner = Theta/2`` and ``outer = Phi/2`` are the
    half-angles in degrees (D3D9 requires ``Theta <= Phi``); ``falloff`` is
    ``Falloff`` ("most applications use 1.0").
    """
    c = _cos(cos_t)
    ci, co = np.cos(np.radians(min(inner, outer))), np.cos(np.radians(outer))
    with np.errstate(divide="ignore", invalid="ignore"):
        ramp = np.clip((c - co) / (ci - co), 0.0, 1.0) ** float(falloff)
    return np.where(c > ci, 1.0, np.where(c <= co, 0.0, ramp))


def squared_ramp(cos_t, inner=20.0, outer=30.0):
    """Unity URP (RealtimeLights.hlsl ``AngleAttenuation``, UniversalRenderPipeline.GetSpotAngleAttenuation),
    UE4 (DeferredLightingCommon.ush ``SpotAttenuation``) and Frostbite (Lagarde & de Rousiers 2014, ``getAngleAtt``):
    ``saturate((cos theta - cos o) scale)^2`` with ``scale = 1 / max(0.001, cos i - cos o)``.

    Half-angles here; URP's ``spotAngle``/``innerSpotAngle`` are FULL angles in
    degrees (``o = spotAngle / 2``, ``i = innerSpotAngle / 2``); UE4's cone
    angles and Frostbite's are half-angles.  The 0.001 guard is Frostbite's (and
    URP's C# side).
    """
    c = _cos(cos_t)
    ci, co = np.cos(np.radians(inner)), np.cos(np.radians(outer))
    scale = 1.0 / max(0.001, ci - co)
    t = np.clip((c - co) * scale, 0.0, 1.0)
    return t * t


def godot(cos_t, angle=45.0, attenuation=1.0):
    """Godot 4 (scene_forward_lights_inc.glsl ``light_process_spot``): with ``c = cos(angle)`` and
    ``s = max(cos theta, c)``, ``1 - max(1e-4, (1 - s) / (1 - c))^attenuation``; 0 at and beyond the edge.
    ``angle`` is ``spot_angle`` (half-angle, default 45), ``attenuation`` is ``spot_angle_attenuation`` (default 1)."""
    c = _cos(cos_t)
    ca = np.cos(np.radians(angle))
    s = np.maximum(c, ca)
    rim = np.maximum(1e-4, (1.0 - s) / (1.0 - ca))
    return 1.0 - rim ** float(attenuation)


def blender_blend(beam_width, cutoff_angle):
    """The ``spot_blend`` whose smoothstep reaches 1 at Mitsuba's ``beam_width``: ``(cos b - cos c) / (1 - cos c)``.

    The inverse of the official Blender->Mitsuba exporter's
    ``beam_width = acos(b + (1 - b) cos(spot_size / 2))`` (mitsuba-blender io/exporter/lights.py), with
    ``cutoff_angle = spot_size / 2``.
    """
    cb, cc = np.cos(np.radians(beam_width)), np.cos(np.radians(cutoff_angle))
    return float((cb - cc) / (1.0 - cc))


# --- registry -----------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class Param:
    """A curve parameter: ``default`` (the engine's), fitting bounds ``[lo, hi]`` and its ``role``.

    Roles: ``"edge"`` the cone's edge (pinned to Mitsuba's cutoff in a same-cone
    fit, free in a free-cone fit); ``"inner"`` an inner half-angle (bounded above
    by the edge); ``"shape"`` a power, penumbra or blend.  ``log``: a grid search
    spaces it logarithmically.
    """

    default: float
    lo: float
    hi: float
    role: str = "shape"
    log: bool = False

    @property
    def free(self) -> bool:
        """Free in a same-cone fit (the edge is pinned)."""
        return self.role != "edge"


@dataclass(frozen=True)
class SpotModel:
    """A catalogued curve: ``function(cos_t, **params)``, its parameters, and the naive mapping from Mitsuba's cone.

    ``naive(beam_width, cutoff_angle) -> params`` is the obvious translation of a
    Mitsuba spot (same cone; an engine without an inner angle keeps its
    default shape parameter); ``label`` names the engines, ``naive_note`` says
    what the mapping chose.
    """

    function: Callable
    params: dict[str, Param]
    naive: Callable[[float, float], dict]
    label: str
    naive_note: str = ""

    def __call__(self, cos_t, **params):
        kw = {k: p.default for k, p in self.params.items()} | params
        return self.function(cos_t, **kw)

    @property
    def free(self) -> tuple[str, ...]:
        return tuple(k for k, p in self.params.items() if p.free)

    @property
    def edge(self) -> str:
        return next(k for k, p in self.params.items() if p.role == "edge")


def _cone(inner_name="inner", outer_name="outer"):
    return lambda b, c: {inner_name: b, outer_name: c}


_ANGLE = dict(lo=0.0, hi=90.0)
_INNER = Param(20.0, role="inner", **_ANGLE)
_OUTER = Param(30.0, role="edge", **_ANGLE)

# name -> SpotModel (the curve, its parameters with bounds and roles, the naive mapping from Mitsuba's cone)
MODELS: dict[str, SpotModel] = {
    "mitsuba": SpotModel(mitsuba, {"beam_width": Param(15.0, role="inner", **_ANGLE),
                                   "cutoff_angle": Param(20.0, role="edge", **_ANGLE)},
                         _cone("beam_width", "cutoff_angle"), "Mitsuba 3 spot", "itself"),
    "linear_angle": SpotModel(linear_angle, {"inner": _INNER, "outer": _OUTER}, _cone(),
                              "adsref linear_angle", "inner = beam_width, outer = cutoff_angle"),
    "linear_cosine": SpotModel(linear_cosine, {"inner": _INNER, "outer": _OUTER}, _cone(),
                               "adsref linear_cosine", "inner = beam_width, outer = cutoff_angle"),
    "smoothstep": SpotModel(smoothstep, {"inner": _INNER, "outer": _OUTER}, _cone(),
                            "adsref smoothstep", "inner = beam_width, outer = cutoff_angle"),
    "d3d9": SpotModel(d3d9, {"inner": _INNER, "outer": _OUTER, "exponent": Param(1.0, 0.05, 20.0, log=True)},
                      lambda b, c: {"inner": b, "outer": c, "exponent": 1.0},
                      "adsref d3d9", "same cone, exponent 1 (D3D9's usual Falloff)"),
    "opengl": SpotModel(opengl, {"cutoff": Param(180.0, role="edge", lo=0.0, hi=90.0),
                                 "exponent": Param(0.0, 0.0, 128.0)},
                        lambda b, c: {"cutoff": c, "exponent": 0.0},
                        "OpenGL fixed function", "cutoff = cutoff_angle, exponent 0 (GL's default; no inner angle)"),
    "direct3d9": SpotModel(direct3d9, {"inner": _INNER, "outer": _OUTER, "falloff": Param(1.0, 0.05, 20.0, log=True)},
                           lambda b, c: {"inner": b, "outer": c, "falloff": 1.0},
                           "Direct3D 9 fixed function",
                           "Theta = 2 beam_width, Phi = 2 cutoff_angle, Falloff 1"),
    "threejs": SpotModel(threejs, {"angle": Param(60.0, role="edge", **_ANGLE), "penumbra": Param(0.0, 0.0, 1.0)},
                         lambda b, c: {"angle": c, "penumbra": 1.0 - b / c},
                         "three.js", "angle = cutoff_angle, penumbra = 1 - beam_width / cutoff_angle"),
    "squared_ramp": SpotModel(squared_ramp, {"inner": _INNER, "outer": _OUTER}, _cone(),
                              "Unity URP / UE4 / Frostbite",
                              "inner = beam_width, outer = cutoff_angle (URP: full angles 2x)"),
    "godot": SpotModel(godot, {"angle": Param(45.0, role="edge", **_ANGLE),
                               "attenuation": Param(1.0, 0.01, 64.0, log=True)},
                       lambda b, c: {"angle": c, "attenuation": 1.0},
                       "Godot 4", "spot_angle = cutoff_angle, spot_angle_attenuation 1 (default; no inner angle)"),
    "blender": SpotModel(blender, {"spot_size": Param(45.0, role="edge", lo=0.0, hi=180.0),
                                   "blend": Param(0.15, 0.0, 1.0)},
                         lambda b, c: {"spot_size": 2.0 * c, "blend": blender_blend(b, c)},
                         "Blender EEVEE / Cycles",
                         "spot_size = 2 cutoff_angle, blend from the mitsuba-blender exporter"),
}


def evaluate(name: str, cos_t, **params) -> np.ndarray:
    """Curve ``name`` of :data:`MODELS` at ``cos_t``; unspecified parameters take the engine's default."""
    return MODELS[name](cos_t, **params)


def naive_params(name: str, beam_width: float, cutoff_angle: float) -> dict:
    """The naive translation of a Mitsuba spot with ``beam_width``/``cutoff_angle`` into model ``name``'s parameters."""
    return MODELS[name].naive(beam_width, cutoff_angle)
