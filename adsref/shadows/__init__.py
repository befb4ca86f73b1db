"""Shadows: which light/point pairs need a shadow ray or map lookup, and the answers.

:mod:`adsref.shadows.rays` holds the BVH (Embree) and the robust ray origins; :mod:`adsref.shadows.maps` the
classic shadow maps drawn with adsref's rasterizer; :mod:`adsref.shadows.visibility` decides per light which
points need a ray and returns the visibility factor the ADS equations multiply into ``f``;
:mod:`adsref.shadows.points` describes the shaded points (Phong samples, Gouraud vertices, flat centroids).
"""

from adsref.shadows.points import SampleShadows, ShadedPoints, world_visibility
from adsref.shadows.visibility import ShadowCaster, caster_for_render

__all__ = ["SampleShadows", "ShadedPoints", "ShadowCaster", "caster_for_render", "world_visibility"]
