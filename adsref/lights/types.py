"""Which module implements each light type: ``incident(ops, light, P) -> (l, f)`` and ``extent(light)``, and for
the rectangle light its exact ``diffuse`` weight.  The one place light types are told apart for shading."""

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
