"""Distance attenuation: the lecture's polynomial and a catalogue of real engines' models.

In a scene file ``attenuation = [a0, a1, a2]`` (the lecture, ``1 / (a0 + a1 r + a2 r^2)``)
or a table naming a model, e.g. ``attenuation = {model = "ue4", radius = 10}``.
Every model is a function of the distance ``r`` (array) returning the factor;
sources are cited per function.  Each is written once over the ``ops`` array operations
(:mod:`adsref.backends.arrays`; numpy by default): the numpy shader runs it, the drjit Phong kernel records
the same function.  Scene values enter through ``ops.const`` (kernel parameters, so that other values reuse a
compiled kernel); exponents stay Python numbers, part of the kernel's structure.
"""

from __future__ import annotations

import numpy as np

from adsref.backends.arrays import NUMPY
from adsref.scene.attenuation import (FILAMENT_FALLOFF, MODEL_PARAMS, OGRE_TABLE,  # noqa: F401  (re-exported)
                                      AttenuationModel)


def _sat(x, ops=NUMPY):
    return ops.clip(x, 0.0, 1.0)


def _window(r, radius, ops):
    """The smooth window ``saturate(1 - (d^2/R^2)^2)^2`` (Frostbite's, which Unity URP, EEVEE, Filament and
    Babylon.js share), ``R^2`` taken on the host."""
    return _sat(1.0 - (r * r / ops.const(radius * radius, r)) ** 2, ops) ** 2


def polynomial(r, a0=0.0, a1=0.0, a2=1.0, ops=NUMPY):
    """The lecture's model: ``1 / (a0 + a1 r + a2 r^2)`` (OpenGL fixed function's ``GL_*_ATTENUATION`` too)."""
    a0, a1, a2 = (ops.const(a, r) for a in (a0, a1, a2))
    with np.errstate(divide="ignore"):
        return 1.0 / (a0 + r * (a1 + r * a2))


def opengl(r, constant=1.0, linear=0.0, quadratic=0.0, ops=NUMPY):
    """OpenGL fixed function (glLightf): ``1 / (k_c + k_l d + k_q d^2)``, defaults (1, 0, 0): no attenuation."""
    return polynomial(r, constant, linear, quadratic, ops)


def d3d9(r, att0=0.0, att1=0.0, att2=1.0, range=np.inf, ops=NUMPY):  # noqa: A002 (D3D9's name)
    """Direct3D 9 (D3DLIGHT9, "Attenuation and Spotlight Factor"): ``1 / (a0 + a1 d + a2 d^2)``, 0 beyond ``Range``."""
    return ops.select(r > ops.const(range, r), 0.0, polynomial(r, att0, att1, att2, ops))


def ogre(r, range=100.0, ops=NUMPY):  # noqa: A002
    """Ogre's recommended table (Ogre wiki "Point Light Attenuation"): the row for ``range`` (one of the table's
    ranges), ``1 / (c + l d + q d^2)`` up to ``range``, 0 beyond (a hard cut: the table is not 0 there)."""
    c, l, q = OGRE_TABLE[int(range)]
    return ops.select(r > ops.const(range, r), 0.0, polynomial(r, c, l, q, ops))


def ue4(r, radius=10.0, bias=1e-4, ops=NUMPY):
    """Unreal Engine 4 (Karis 2013; DeferredLightingCommon.ush): ``saturate(1 - (d/r)^4)^2 / (d^2 + bias)``.

    ``bias`` is the shader's ``DistanceBiasSqr``, 1 cm^2: ``1e-4`` for a scene in metres (the default, like the
    other models' metre-based clamps), ``1`` for a scene in UE's centimetres.
    """
    return _sat(1.0 - (r / ops.const(radius, r)) ** 4, ops) ** 2 / (r * r + ops.const(bias, r))


def frostbite(r, radius=10.0, ops=NUMPY):
    """Frostbite (Lagarde & de Rousiers 2014, eq. 26): ``saturate(1 - (d^2/r^2)^2)^2 / max(d^2, 0.01^2)``."""
    return _window(r, radius, ops) / ops.maximum(r * r, 1e-4)


def unity_urp(r, range=10.0, ops=NUMPY):  # noqa: A002
    """Unity URP (RealtimeLights.hlsl ``DistanceAttenuation``): ``(1/d^2) saturate(1 - (d^2/range^2)^2)^2``."""
    with np.errstate(divide="ignore"):
        return _window(r, range, ops) / (r * r)


def godot(r, range=5.0, decay=1.0, ops=NUMPY):  # noqa: A002
    """Godot 4 (scene_forward_lights_inc.glsl ``get_omni_attenuation``):
    ``max(1 - (d/range)^4, 0)^2 * max(d, 1e-4)^-decay``; decay 2 is inverse square."""
    return ops.maximum(1.0 - (r / ops.const(range, r)) ** 4, 0.0) ** 2 * ops.maximum(r, 1e-4) ** (-decay)


def threejs(r, distance=0.0, decay=2.0, ops=NUMPY):
    """three.js physical lights (mrdoob/three.js src/renderers/shaders/ShaderChunk/lights_pars_begin.glsl.js
    ``getDistanceAttenuation``): ``1 / max(d^decay, 0.01)``, times the window ``saturate(1 - (d/distance)^4)^2``
    (squared) when ``distance > 0``; GLTFLoader.js ``_loadLight`` sets ``distance = range`` (0 without one) and
    ``decay = 2``."""
    f = 1.0 / ops.maximum(r ** decay, 0.01)
    return f * _sat(1.0 - (r / ops.const(distance, r)) ** 4, ops) ** 2 if distance > 0 else f


def threejs_legacy(r, distance=0.0, decay=1.0, ops=NUMPY):
    """three.js legacy lights: ``saturate(1 - d/distance)^decay`` when ``distance > 0`` and ``decay > 0``, else 1."""
    if distance > 0 and decay > 0:
        return _sat(1.0 - r / ops.const(distance, r), ops) ** decay
    return ops.full_like(r, 1.0)


def eevee(r, radius=10.0, ops=NUMPY):
    """Blender EEVEE (source/blender/draw/engines/eevee_next/shaders/eevee_light_lib.glsl
    ``light_influence_attenuation``, Frostbite's window): inverse square times the influence window
    ``saturate(1 - (d^2/R^2)^2)^2``.  EEVEE gives every point and spot light a radius (eevee_light.cc
    ``attenuation_radius_get``): its custom distance, else where its brightest channel falls to the scene's light
    threshold, :func:`adsref.scene.gltf.eevee_influence_radius` (the ``eevee`` reading of a glTF light)."""
    with np.errstate(divide="ignore"):
        return _window(r, radius, ops) / (r * r)


# --- glTF 2.0 KHR_lights_punctual and the engines that read it -------------------

def gltf(r, range=np.inf, ops=NUMPY):  # noqa: A002 (the extension's name)
    """KHR_lights_punctual's recommended range window (KhronosGroup/glTF extensions/2.0/Khronos/
    KHR_lights_punctual/README.md, "Range Property"; glTF-Sample-Renderer source/Renderer/shaders/punctual.glsl
    ``getRangeAttenuation``): ``max(min(1 - (d/range)^4, 1), 0) / d^2``; without ``range`` (infinite) ``1/d^2``."""
    with np.errstate(divide="ignore"):
        inv2 = 1.0 / (r * r)
    if not np.isfinite(range):
        return inv2
    return _sat(1.0 - (r / ops.const(range, r)) ** 4, ops) * inv2


def filament(r, range=FILAMENT_FALLOFF, ops=NUMPY):  # noqa: A002
    """Filament (google/filament shaders/src/surface_light_punctual.fs ``getSquareFalloffAttenuation`` and
    ``getDistanceAttenuation``; filament/src/components/LightManager.cpp ``setFalloff``):
    ``saturate(1 - (d^2/range^2)^2)^2 / max(d^2, 1e-4)`` (the window SQUARED, the shader's 1 cm floor).

    ``range`` is the light's falloff radius: LightManager stores ``1 / range^2`` (0 for a radius of 0, which
    turns the window off: ``range = inf`` from Python) and its Builder defaults to 1 m, the default here.  A glTF light
    always gets a radius from gltfio (libs/gltfio/src/AssetLoader.cpp ``createLight``): its ``range``, or
    without one 10 m in the release adsref runs (:func:`adsref.scene.gltf.filament_gltf_falloff`).  The shader also
    fades lights with the distance to the camera (``lightFarAttenuationParams``, a view setting): not modelled.
    """
    f = 1.0 / ops.maximum(r * r, 1e-4)
    if not np.isfinite(range):
        return f
    return _window(r, range, ops) * f


def babylon(r, range=np.inf, ops=NUMPY):  # noqa: A002
    """Babylon.js ``FALLOFF_GLTF`` (BabylonJS/Babylon.js packages/dev/core/src/Shaders/ShadersInclude/
    pbrDirectLightingFalloffFunctions.fx ``computeDistanceLightFalloff_GLTF``):
    ``saturate(1 - (d^2/range^2)^2)^2 / max(d^2, 1e-7)``, the floor being ``maxEps``'s ``Epsilon = 1e-7``
    (helperFunctions.fx).  Lights/light.ts stores ``1 / range^2``; the glTF loader
    (packages/dev/loaders/src/glTF/2.0/Extensions/KHR_lights_punctual.ts) sets ``range`` or ``Number.MAX_VALUE``,
    whose inverse square is 0: no window without ``range``."""
    f = 1.0 / ops.maximum(r * r, 1e-7)
    if not np.isfinite(range):
        return f
    return _window(r, range, ops) * f


# name -> (function, {parameter: (default, minimum, exclusive)}): the functions here, the parameters the scene's
# vocabulary (adsref.scene.attenuation.MODEL_PARAMS)
_FUNCTIONS = {fn.__name__: fn for fn in (polynomial, opengl, d3d9, ogre, ue4, frostbite, unity_urp, godot, threejs,
                                         threejs_legacy, eevee, gltf, filament, babylon)}
MODELS = {name: (_FUNCTIONS[name], spec) for name, spec in MODEL_PARAMS.items()}


def is_inverse_square(att) -> bool:
    """True for the physical ``1/r^2`` (``[0, 0, 1]``), the one Mitsuba's point and spot lights have (never for
    coefficients :mod:`adsref.fitting` differentiates: they take the polynomial's path)."""
    if isinstance(att, AttenuationModel) or not all(isinstance(a, (int, float, np.number)) for a in att):
        return False
    return tuple(float(a) for a in att) == (0.0, 0.0, 1.0)


def _coefficient(a):
    """A coefficient as a float; a drjit array (a fitted parameter) as it is."""
    return float(a) if isinstance(a, (int, float, np.number)) else a


def _model(att: AttenuationModel):
    """``(function, keyword arguments)`` of a named model: its parameters over the defaults."""
    fn, spec = MODELS[att.model]
    return fn, {k: d for k, (d, _, _) in spec.items()} | dict(att.params)


def factor(att, r, ops=NUMPY):
    """The attenuation factor at distances ``r`` for ``[a0, a1, a2]`` or an :class:`AttenuationModel`."""
    if isinstance(att, AttenuationModel):
        fn, kw = _model(att)
        return fn(r, **kw, ops=ops)
    return polynomial(r, *(_coefficient(a) for a in att), ops=ops)


def polynomial_coefficients(att) -> tuple[float, float, float] | None:
    """``(a0, a1, a2)`` where ``att`` is ``1 / (a0 + a1 r + a2 r^2)``: the lecture's list, the ``polynomial`` model,
    OpenGL's ``(constant, linear, quadratic)``; None for the other engine models."""
    if not isinstance(att, AttenuationModel):
        return tuple(_coefficient(a) for a in att)
    if att.model not in ("polynomial", "opengl"):
        return None
    _, kw = _model(att)
    return tuple(_coefficient(kw[k]) for k in MODELS[att.model][1])


def evaluate(ops, att, r2, inv_r, on_light):
    """``att(r)`` at squared distances ``r2`` (with ``inv_r = 1 / r``), 0 on the light (``on_light``), in ``r``'s
    precision, for either array backend (:mod:`adsref.backends.arrays`): inverse square as ``(1 / r)^2``, the
    polynomial as ``1 / (a0 + r (a1 + r a2))``, an engine model by its function above (each written once over
    ``ops``: numpy runs it, the drjit kernel records it)."""
    if is_inverse_square(att):
        return ops.select(on_light, 0.0, inv_r * inv_r)
    r = r2 * inv_r
    poly = polynomial_coefficients(att)
    f = polynomial(r, *poly, ops=ops) if poly is not None else factor(att, r, ops)
    to_r = ops.f64 if ops.is_float64(r) else ops.f32
    return to_r(ops.select(on_light, 0.0, f))
