"""The glTF spot cone (KHR_lights_punctual's inner and outer half-angles) as the extension and each engine reads
it, with the engine curves those readings use (three.js, Blender): the falloffs a spot light's ``falloff`` can
name beyond adsref's own four (:data:`GLTF_CONES`).  Each curve is written once over the ``ops`` array operations
(:mod:`adsref.backends.arrays`; numpy by default), in float64: the numpy shader runs it, the drjit Phong kernel
records it.  The cone's constants (cosines, scales, offsets) are taken on the host.  The catalogue of every
engine curve is :mod:`adsref.lights.spot_falloff`, which re-exports these."""

from __future__ import annotations

from typing import Callable

import numpy as np

from adsref.backends.arrays import NUMPY


def _cos(cos_t, ops=NUMPY):
    """``cos theta`` in float64, clamped to [-1, 1] (any array-like for numpy)."""
    c = np.asarray(cos_t, dtype=np.float64) if ops is NUMPY else ops.f64(cos_t)
    return ops.clip(c, -1.0, 1.0)


def _smoothstep(e0: float, e1: float, x, ops=NUMPY):
    """GLSL ``smoothstep(e0, e1, x)``: ``t^2 (3 - 2t)``, ``t = clamp((x - e0)/(e1 - e0), 0, 1)``; a step at ``e0``
    where ``e1 == e0`` (undefined in GLSL; GPUs give the step)."""
    if e1 == e0:
        return ops.f64(ops.select(x >= ops.const(e0, x), 1.0, 0.0))
    t = ops.clip((x - ops.const(e0, x)) / ops.const(e1 - e0, x), 0.0, 1.0)
    return t * t * (3.0 - 2.0 * t)


def threejs(cos_t, angle=60.0, penumbra=0.0, ops=NUMPY):
    """three.js ``SpotLight`` (mrdoob/three.js src/renderers/webgl/WebGLLights.js: ``coneCos = cos(angle)``,
    ``penumbraCos = cos(angle (1 - penumbra))``; src/renderers/shaders/ShaderChunk/lights_pars_begin.glsl.js
    ``getSpotAttenuation``): ``smoothstep(cos(angle), cos(angle (1 - penumbra)), cos theta)``; ``angle`` is the
    half-angle (three.js takes radians, default pi/3 = 60 degrees; here degrees), ``penumbra`` in [0, 1] (default 0:
    a hard edge)."""
    c = _cos(cos_t, ops)
    a = np.radians(angle)
    return _smoothstep(float(np.cos(a)), float(np.cos(a * (1.0 - penumbra))), c, ops)


def blender(cos_t, spot_size=45.0, blend=0.15, ops=NUMPY):
    """Blender EEVEE / Cycles 3.x+ (eevee_light_lib.glsl, kernel/light/spot.h):
    ``smoothstep(0, 1, (cos theta - cos(s/2)) / ((1 - cos(s/2)) b))``.

    ``spot_size`` s is the FULL cone angle (default 45 degrees), ``blend`` b in
    [0, 1] (default 0.15; 0 is a hard edge).  Old Cycles multiplied by an extra
    ``cos theta``; not modelled.
    """
    c = _cos(cos_t, ops)
    cs = float(np.cos(np.radians(spot_size) / 2.0))
    return _smoothstep(cs, cs + (1.0 - cs) * float(blend), c, ops)


# --- a glTF cone (KHR_lights_punctual inner/outer half-angles) as the extension and each engine read it --------

def _squared_ramp(c, scale: float, offset: float, ops):
    """``saturate(cd scale + offset)^2``, the shape the glTF ramp, Filament and Babylon.js share."""
    t = ops.clip(c * ops.const(scale, c) + ops.const(offset, c), 0.0, 1.0)
    return t * t


def gltf_ramp(cos_t, inner=0.0, outer=45.0, guard=0.001, ops=NUMPY):
    """KHR_lights_punctual (KhronosGroup/glTF extensions/2.0/Khronos/KHR_lights_punctual/README.md, "Inner and
    Outer Cone Angles"; glTF-Sample-Renderer punctual.glsl ``getSpotAttenuation``):
    ``saturate(cd scale + offset)^2``, ``scale = 1 / max(guard, cos i - cos o)``, ``offset = -cos o scale``;
    half-angles in degrees here (radians in the file), defaults 0 and 45 (pi/4)."""
    c = _cos(cos_t, ops)
    ci, co = float(np.cos(np.radians(inner))), float(np.cos(np.radians(outer)))
    scale = 1.0 / max(guard, ci - co)
    return _squared_ramp(c, scale, -co * scale, ops)     # cd scale + (-(co scale)) is cd scale - co scale exactly


def fast_cos(x, dtype=np.float32) -> np.ndarray:
    """Filament's ``fast::cos`` (google/filament libs/math/include/math/fast.h), step by step in ``dtype`` (float32:
    the type ``setSpotLightCone`` calls it with).  The range reduction ``u = x / (2 pi)``,
    ``u -= 1/4 + floor(u + 1/4)`` puts ``u`` in [-1/2, 1/2) with ``cos x = -sin(2 pi u)``; the parabola
    ``y = u (16 |u| - 8)`` matches it at ``u = 0, +-1/4, +-1/2``; one correction ``y += 0.225 y (|y| - 1)`` leaves an
    error up to 1.1e-3 (at 79 degrees).  In exact arithmetic 1, 1/2 and 0 at 0, 60 and 90 degrees, 13/15 at 30,
    0.7078125 at 45: above the cosine below 60 degrees, below it beyond."""
    t = np.dtype(dtype).type
    u = np.asarray(x, dtype=dtype) * t(1.0 / (2.0 * np.pi))
    u = u - (t(0.25) + np.floor(u + t(0.25)))
    y = u * (t(16.0) * np.abs(u) - t(8.0))
    return y + t(0.225) * y * (np.abs(y) - t(1.0))


FILAMENT_CONE_LIMITS = (0.5, 90.0)   # degrees: setSpotLightCone clamps both half-angles to these


def filament_scale_offset(inner: float, outer: float) -> tuple[float, float]:
    """Filament's spot ``(scale, offset)`` for half-angles ``inner``/``outer`` in degrees (google/filament
    filament/src/components/LightManager.cpp ``setSpotLightCone``, in float32 as there): both clamped to
    [0.5, 90] degrees, ``inner`` lowered to ``outer`` where larger, ``cosOuter = fast::cos(outer)`` and
    ``cosInner = fast::cos(inner)`` (:func:`fast_cos`), ``scale = 1 / max(1/1024, cosInner - cosOuter)``,
    ``offset = -cosOuter scale``."""
    f = np.float32
    lo, hi = f(FILAMENT_CONE_LIMITS[0]) * f(np.pi / 180.0), f(np.pi / 2.0)   # 0.5f * DEG_TO_RAD, PI_2
    o = min(max(f(np.radians(outer)), lo), hi)
    i = min(min(max(f(np.radians(inner)), lo), hi), o)
    co, ci = fast_cos(o), fast_cos(i)
    scale = f(1.0) / max(f(1.0 / 1024.0), f(ci - co))
    return float(scale), float(-co * scale)


def filament_cone(cos_t, inner=0.0, outer=45.0, ops=NUMPY):
    """Filament (google/filament shaders/src/surface_light_punctual.fs ``getAngleAttenuation``: the square of
    ``saturate(cd scale + offset)``; libs/gltfio/src/AssetLoader.cpp passes glTF's half-angles as they are) with
    the ``scale`` and ``offset`` of :func:`filament_scale_offset`: the glTF ramp, with a 1/1024 guard, of
    ``fast::cos``'s cosines (the edge moves in by 0.05-0.07 degrees for cones of 15-45 degrees, out beyond 60)
    and angles clamped to [0.5, 90] degrees."""
    scale, offset = filament_scale_offset(inner, outer)
    return _squared_ramp(_cos(cos_t, ops), scale, offset, ops)


def babylon_cone(cos_t, inner=0.0, outer=45.0, ops=NUMPY):
    """Babylon.js (BabylonJS/Babylon.js packages/dev/loaders/src/glTF/2.0/Extensions/KHR_lights_punctual.ts:
    ``angle = 2 outer``, ``innerAngle = 2 inner``, full cone angles, and ``falloffType = FALLOFF_GLTF``;
    packages/dev/core/src/Lights/spotLight.ts ``_computeAngleValues`` halves them again:
    ``lightAngleScale = 1 / max(0.001, cos(innerAngle/2) - cos(angle/2))``, ``lightAngleOffset = -cos(angle/2)
    lightAngleScale``; packages/dev/core/src/Shaders/ShadersInclude/pbrDirectLightingFalloffFunctions.fx
    ``computeDirectionalLightFalloff_GLTF`` squares ``saturate(cd scale + offset)``): the glTF ramp of the same
    cone."""
    angle, inner_angle = 2.0 * outer, 2.0 * inner       # what the loader stores
    return gltf_ramp(cos_t, inner_angle / 2.0, angle / 2.0, guard=0.001, ops=ops)


def threejs_cone(cos_t, inner=0.0, outer=45.0, ops=NUMPY):
    """three.js GLTFLoader (mrdoob/three.js examples/jsm/loaders/GLTFLoader.js ``_loadLight``: ``angle = outer``,
    ``penumbra = 1 - inner/outer``), then its shader's ``smoothstep(cos angle, cos(angle (1 - penumbra)), cd)``
    (:func:`threejs`): ``smoothstep(cos outer, cos inner, cd)``."""
    return threejs(cos_t, angle=outer, penumbra=1.0 - inner / outer, ops=ops)


def blender_cone(cos_t, inner=0.0, outer=45.0, ops=NUMPY):
    """Blender's glTF importer (KhronosGroup/glTF-Blender-IO addons/io_scene_gltf2/blender/imp/light.py
    ``calc_spot_cone_outer``: ``spot_size = 2 outer``; ``calc_spot_cone_inner``: ``spot_blend = 1 - inner/outer``),
    then EEVEE / Cycles' smoothstep mask (:func:`blender`)."""
    return blender(cos_t, spot_size=2.0 * outer, blend=1.0 - inner / outer, ops=ops)


# adsref falloff name (a spot light's ``falloff``) -> the curve of a glTF cone, f(cos_t, inner, outer) in degrees
GLTF_CONES: dict[str, Callable] = {"gltf": gltf_ramp, "filament": filament_cone, "babylon": babylon_cone,
                                   "threejs": threejs_cone, "blender": blender_cone}


def gltf_cone(name: str, cos_t, inner: float, outer: float, ops=NUMPY):
    """The spot factor of falloff ``name`` (:data:`GLTF_CONES`) for a cone of half-angles ``inner``/``outer``
    (degrees), in float64."""
    return GLTF_CONES[name](cos_t, inner, outer, ops=ops)
