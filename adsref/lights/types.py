"""Which module implements each light type: ``incident(ops, light, P) -> (l, f)``, ``extent(light)``, the shadow
ray's ``toward(ops, light, P)`` (a vector towards the light: which side of a surface the ray leaves on) and
``shadow_segment(ops, light, O) -> (d, tfar)`` (its unit direction and length from the ray origins ``O``),
``map_projection(light)`` (its shadow maps' kind), and for
the rectangle light its exact ``diffuse`` weight.  The one place light types are told apart for shading and
shadows."""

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


def sampled_shadows(light) -> bool:
    """Whether this light type's exact shadows sample the light (a module's ``SAMPLED_SHADOWS``: the rectangle's
    stratified samples, :meth:`adsref.shadows.visibility.ShadowCaster._rectangle`) rather than trace its one
    ``shadow_segment`` per point."""
    return getattr(module_for(light), "SAMPLED_SHADOWS", False)
