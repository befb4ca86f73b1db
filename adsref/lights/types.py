"""Which module implements each light type: ``incident(ops, light, P) -> (l, f)``, ``extent(light)``, the shadow
ray's ``toward(ops, light, P)`` (a vector towards the light: which side of a surface the ray leaves on) and
``shadow_segment(ops, light, O) -> (d, tfar)`` (its unit direction and length from the ray origins ``O``),
``map_projection(light)`` (its shadow maps' kind), and for
the rectangle light its exact ``diffuse`` weight; what each type is (:func:`delta_light`, :func:`attenuated`,
:func:`cone`) for the exporters and the Mitsuba harness.  The one place light types are told apart for shading,
shadows and export."""

from __future__ import annotations

from adsref.lights import area, directional, point, rectangle, spot
from adsref.scene.model import AreaLight, DirectionalLight, PointLight, RectangleLight, SpotLight

MODULES = {PointLight: point, SpotLight: spot, DirectionalLight: directional, AreaLight: area,
           RectangleLight: rectangle}


def module_for(light):
    """The module of ``light``'s type (:mod:`adsref.lights.point`, ``spot``, ``directional``, ``area``,
    ``rectangle``)."""
    return MODULES[type(light)]


def kernel_exact_shadows(light) -> bool:
    """Whether the drjit Phong kernel traces this light type's exact shadows (a module's
    ``KERNEL_EXACT_SHADOWS``; every type but the rectangle, whose reason :mod:`adsref.lights.rectangle` gives).
    The kernel shades every type, and looks every type's shadow maps up."""
    return getattr(module_for(light), "KERNEL_EXACT_SHADOWS", True)


def delta_light(light) -> bool:
    """Whether the light is a delta light, lighting each point from one position or direction (a module's
    ``DELTA``: point, spot and directional lights; not the area and rectangle lights): glTF's
    ``KHR_lights_punctual`` lights and Mitsuba's delta emitters."""
    return getattr(module_for(light), "DELTA", True)


def attenuated(light) -> bool:
    """Whether the light's ``f`` falls off with distance by its ``attenuation`` (a module's ``ATTENUATED``:
    point and spot lights)."""
    return getattr(module_for(light), "ATTENUATED", True)


def cone(light) -> bool:
    """Whether the light has a spot cone (``inner``, ``outer``, ``falloff``; a module's ``CONE``: the spot)."""
    return getattr(module_for(light), "CONE", False)


def sampled_shadows(light) -> bool:
    """Whether this light type's exact shadows sample the light (a module's ``SAMPLED_SHADOWS``: the rectangle's
    stratified samples, :meth:`adsref.shadows.visibility.ShadowCaster._rectangle`) rather than trace its one
    ``shadow_segment`` per point."""
    return getattr(module_for(light), "SAMPLED_SHADOWS", False)
