"""A spot light's own cone in Mitsuba 3: its falloff as the emission texture of Mitsuba's ``spot``.

Mitsuba's ``spot`` (src@v3.9.1 src/emitters/spot.cpp) emits ``I * texture(uv) * falloff(theta)``, its
``falloff_curve`` linear in the angle between ``beam_width`` and ``cutoff_angle``, and its texture projected over
the cone: ``uv = 1/2 + 1/2 (x, y) / (z tan(cutoff_angle))`` for a direction ``(x, y, z)`` in the light's frame.
With ``beam_width = cutoff_angle`` the linear ramp is gone (1 inside the cutoff, 0 beyond) and the texture alone
shapes the cone: here it holds the light's own spot factor (:func:`adsref.lights.spot.factor`, the scene's
falloff: the extension's squared ramp for a glTF spot read as ``gltf``) at each texel's direction, so Mitsuba
renders that profile, inverse square as always.  Where the profile matters more than Mitsuba's own curve (the
real engines' comparison: a glTF file's light as the extension defines it) this is the physical light.

The texture is ``PROFILE_SIZE``^2 texels of one channel, bilinear: between texel centres the interpolation
error is ``h^2 f'' / 8`` on smooth parts of the profile and ``h |f'| / 4`` at a kink (the inner cone edge of
a ramp without a smooth start), ``h = 2 tan(outer) / PROFILE_SIZE`` in the texture's tangent plane:
:func:`profile_error` measures it for a light.  A cone of 89 degrees or more has no finite projection worth
a texture (``tan(outer)`` grows without bound): :func:`profile_supported` is False and the harness keeps
Mitsuba's own spot there, with a note.
"""

from __future__ import annotations

__all__ = ["MAX_OUTER", "PROFILE_SIZE", "profile_emitter", "profile_error", "profile_supported", "profile_texture"]

import math

import numpy as np

from adsref.backends.arrays import NUMPY
from adsref.lights import spot

PROFILE_SIZE = 1024
MAX_OUTER = 89.0          # degrees: the widest cone given a texture


def profile_supported(light) -> bool:
    """Whether the spot's cone (``outer`` < :data:`MAX_OUTER` degrees) can carry its profile as a texture."""
    return float(light.outer) < MAX_OUTER


def _factor(light, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """The light's spot factor along the directions ``(x, y, 1)`` (its frame, z on the axis)."""
    rho = np.hypot(x, y)
    norm = np.sqrt(1.0 + rho * rho)
    return np.asarray(spot.factor(NUMPY, 1.0 / norm, rho / norm, light), dtype=np.float64)


def profile_texture(light, size: int = PROFILE_SIZE) -> np.ndarray:
    """``(size, size, 1)`` float32: the spot factor at each texel centre's direction, ``(x, y) = (2 uv - 1)
    tan(outer)`` on the plane ``z = 1`` (Mitsuba's projection of the texture)."""
    t = (2.0 * (np.arange(size) + 0.5) / size - 1.0) * math.tan(math.radians(light.outer))
    x, y = np.meshgrid(t, t)
    return _factor(light, x, y).astype(np.float32)[..., None]


def profile_emitter(light, mi, T, size: int = PROFILE_SIZE) -> dict:
    """The spot as Mitsuba's ``spot`` with its own profile: the harness's emitter
    (:func:`adsref.lights.spot.mitsuba_emitter`: position, axis, ``intensity = pi c``) with ``beam_width =
    cutoff_angle = outer`` and the profile texture."""
    d = spot.mitsuba_emitter(light, T)
    d["beam_width"] = d["cutoff_angle"]
    d["texture"] = {"type": "bitmap", "data": mi.TensorXf(profile_texture(light, size)), "raw": True,
                    "filter_type": "bilinear", "wrap_mode": "clamp"}
    return d


def profile_error(light, size: int = PROFILE_SIZE, samples: int = 4001) -> float:
    """The largest ``|bilinear(texture) - f|`` along a ray of directions through the cone (texture space
    ``u`` from the centre to the edge, ``v`` on a texel row: the interpolation in one axis, the other exact),
    against the exact factor: the texture's own error, before Mitsuba's sampling."""
    tex = profile_texture(light, size)[size // 2, :, 0].astype(np.float64)
    tan_o = math.tan(math.radians(light.outer))
    centres = (2.0 * (np.arange(size) + 0.5) / size - 1.0) * tan_o
    row_y = centres[size // 2]
    x = np.linspace(0.0, centres[-1], samples)
    interp = np.interp(x, centres, tex)
    return float(np.max(np.abs(interp - _factor(light, x, np.full_like(x, row_y)))))
