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


def in_kernel(light) -> bool:
    """Whether the drjit kernel shades this light type (the rectangle's form factor is numpy only)."""
    return getattr(module_for(light), "KERNEL", True)
