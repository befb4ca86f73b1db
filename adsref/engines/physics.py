"""What "physics" is for an engine's image of a glTF file: the file's lights as KHR_lights_punctual defines them,
rendered by Mitsuba 3.

The extension gives a point or spot light's luminous intensity in candela and a directional light's
illuminance in lux, and its physical meaning: "the brightness of the light attenuates in a physically correct
manner as distance increases from the light's position (i.e. brightness goes like the inverse square of the
distance)" (KhronosGroup/glTF extensions/2.0/Khronos/KHR_lights_punctual/README.md, "Point").  Its ``range`` is
a cut-off for culling: "within the range of the light, attenuation should follow the inverse square law as
closely as possible" (README, "Range Property"; the recommended window ``1 - (d/range)^4`` is the engines'
device to reach zero at ``range``).  The reference is the light itself, without a window.  A spot's cone is
part of the light: the README's reference code (the squared ramp between the cosines of the two cone angles,
with its 0.001 guard) is the light's angular distribution, and Mitsuba renders that distribution
(:mod:`adsref.harness.spot_profile`: the profile as the emission texture of Mitsuba's ``spot``),
not Mitsuba's own linear-in-angle cone.  The reference is then:

    L = kd / pi * sum_lights I f_cone(theta) cos(theta_i) / d^2 * V   (points, spots; V: visibility)
      + kd / pi * E cos(theta_i) * V                                  (directional lights)

the scene read with ``lights = "gltf"`` (:func:`adsref.load_scene`), diffuse only, rendered by the harness
(:func:`adsref.harness.mitsuba.render_mitsuba`, direct illumination, one light per pass: noise-free apart from
the pixel filter; Mitsuba always traces shadows), in radiance units: the harness's image (ADS units, ``pi``
times radiance: its emitters carry the factor pi) divided by pi, as ``adsref check --convention radiance``
divides adsref's reference.

Units.  An engine whose reading scales the lights' intensities (Blender's importer turns candela into watts with
683 lm/W: ``--lights cycles`` carries intensity / 683) renders in its own units; :func:`unit_scale` is the factor
from that reading's light colours back to the extension's (683 for Blender's, 1 for the others), applied to the
engine's image before it is compared with physics.
"""

from __future__ import annotations

__all__ = ["PHYSICS", "Physics", "physics_scene", "render_physics", "unit_scale"]

import math
from dataclasses import dataclass

import numpy as np

PHYSICS = ("the file's lights as KHR_lights_punctual defines them: candela (lux for directional lights), inverse "
           "square, no range window, each spot's cone as the extension's squared ramp (Mitsuba's spot given that "
           "profile as its emission texture); Lambert, direct illumination with shadows, rendered by Mitsuba 3 "
           "one light per pass, in radiance (kd/pi E)")


@dataclass
class Physics:
    """The physical reference: ``rgb`` float64 (H, W, 3) radiance; ``finite`` where Mitsuba gave a finite value;
    Mitsuba's ``variant``, ``spp``, ``seconds`` and ``notes``."""

    rgb: np.ndarray
    finite: np.ndarray
    variant: str
    spp: int
    seconds: float
    notes: list


def physics_scene(path, width: int | None = None, height: int | None = None):
    """The scene of file ``path`` as the reference renders it: read as the extension (``lights = "gltf"``), diffuse
    only (:func:`adsref.engines.scenefile.diffuse_scene`)."""
    from adsref.engines.scenefile import diffuse_scene
    from adsref.scene.load import load_scene

    return diffuse_scene(load_scene(path, lights="gltf"), width, height)


def render_physics(scene, spp: int = 64, variant: str | None = None) -> Physics:
    """Mitsuba's render of ``scene`` (from :func:`physics_scene`) with each spot's own cone, in radiance."""
    from adsref.harness.mitsuba import render_mitsuba

    m = render_mitsuba(scene, spp=spp, variant=variant, mode="per-light", specular=False, quiet=True,
                       spot_profile="scene")
    # the range is left out on purpose; shadows are the line-up's (it leaves shadowed pixels out)
    notes = [n for n in m.notes if "is not inverse square" not in n and not n.startswith("shadows:")]
    return Physics(rgb=m.rgb.astype(np.float64) / math.pi, finite=m.finite, variant=m.variant, spp=m.spp,
                   seconds=m.seconds, notes=notes)


def unit_scale(reading_scene, physics_scene_) -> float:
    """The factor from a reading's light units to the extension's: the sum of the extension's light colours over
    the reading's (the same lights, in the same order); 1 when the reading has no light."""
    ours = sum(float(np.sum(l.color)) for l in reading_scene.lights)
    ext = sum(float(np.sum(l.color)) for l in physics_scene_.lights)
    return ext / ours if ours > 0 and ext > 0 else 1.0
