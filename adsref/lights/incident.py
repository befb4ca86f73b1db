"""Light arriving at surface points: the frame change and the extent every light type shares.

Each light type is a module with ``incident(ops, light, P) -> (l, f)`` (the unit vector ``l`` from the point to
the light and the ADS model's factor ``f``: attenuation x spot factor x area mask), written once for numpy
and drjit (:mod:`adsref.backends.arrays`): :mod:`adsref.lights.point`, :mod:`adsref.lights.spot`,
:mod:`adsref.lights.directional`, :mod:`adsref.lights.area` (the lecture's), :mod:`adsref.lights.rectangle` (a
physical Lambertian emitter, with an exact form factor); :func:`adsref.lights.types.module_for` picks one.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from adsref.lights.types import module_for
from adsref.scene.model import Light


def in_frame(light: Light, rotation: np.ndarray, origin) -> Light:
    """The same light in another orthonormal frame: positions ``rotation @ (p - origin)``, directions
    ``rotation @ d`` (float64).  Distances, angles and dot products do not change, so shading in the camera's
    frame (the renderer's, with the eye at the origin) gives the world-space result."""
    o = np.asarray(origin, dtype=np.float64)
    pos = lambda v: tuple((rotation @ (np.asarray(v, dtype=np.float64) - o)).tolist())  # noqa: E731
    vec = lambda v: tuple((rotation @ np.asarray(v, dtype=np.float64)).tolist())        # noqa: E731
    moved = {name: pos(getattr(light, name)) for name in ("position", "center") if hasattr(light, name)}
    moved.update({name: vec(getattr(light, name)) for name in ("direction", "edge1", "edge2") if hasattr(light, name)})
    return dataclasses.replace(light, **moved)


def extent(light: Light) -> tuple[np.ndarray, float] | None:
    """``(centre, radius)`` of a ball holding every point of a light the shading subtracts from surface points
    (the position of a point or spot light, an area or rectangle light's corners); None for directional lights."""
    return module_for(light).extent(light)
