"""The spot study's measurements: Mitsuba's ``spot`` over a Lambertian plane, evaluated at exact points by
calling the ``direct`` integrator on rays of our own, and adsref's renders of the same plane."""

from __future__ import annotations

import math

import numpy as np

from adsref.harness.mitsuba import DIRECT_DELTA
from adsref.studies.spot.theory import HEIGHT, PI, SPAN, Profile, recover, sample_directions

def mitsuba_scene(mi, beam: float, cutoff: float, h: float = HEIGHT):
    """A ``spot`` (``intensity = pi``) at ``(0, h, 0)`` aiming down at a ``diffuse`` (reflectance 1) square on y = 0."""
    T = mi.ScalarTransform4f
    extent = 1.5 * h * math.tan(math.radians(min(SPAN * cutoff, 80.0)))
    return mi.load_dict({
        "type": "scene",
        "integrator": DIRECT_DELTA,
        "plane": {"type": "rectangle", "to_world": T().rotate([1, 0, 0], -90).scale([extent, extent, 1.0]),
                  "bsdf": {"type": "diffuse", "reflectance": {"type": "rgb", "value": [1.0, 1.0, 1.0]}}},
        "light": {"type": "spot", "to_world": T().look_at(origin=[0, h, 0], target=[0, 0, 0], up=[0, 0, 1]),
                  "intensity": {"type": "rgb", "value": [PI, PI, PI]},
                  "cutoff_angle": float(cutoff), "beam_width": float(beam)},
    })


def trace(mi, scene, x: np.ndarray, z: np.ndarray, h: float = HEIGHT) -> tuple[np.ndarray, np.ndarray]:
    """Radiance (mean of RGB) and hit points (N, 3) of vertical rays down onto the plane at ``(x, 0, z)``
    (:func:`adsref.mitsuba_bridge.radiance_along_rays`)."""
    from adsref.harness.mitsuba import radiance_along_rays

    origins = np.stack([x, np.full(len(x), 0.5 * h), z], axis=1)   # below the light; nothing else is in the scene
    L, P = radiance_along_rays(mi, scene, origins, (0.0, -1.0, 0.0))
    return L.mean(axis=1), P


def measure(mi, beam: float, cutoff: float, n: int) -> Profile:
    """Render Mitsuba's spot on the plane at ``n`` points uniform in solid angle plus probes at chosen angles."""
    scene = mitsuba_scene(mi, beam, cutoff)
    cos_t, phi, dcos = sample_directions(cutoff, n)
    probes = np.array([0.0, beam / 2, beam, beam + (cutoff - beam) / 4, (beam + cutoff) / 2,
                       beam + 3 * (cutoff - beam) / 4, cutoff - 0.5, cutoff, cutoff + 1.0])
    c_all = np.concatenate([cos_t, np.cos(np.radians(probes))])
    phi_all = np.concatenate([phi, np.linspace(0.3, 2 * PI, len(probes), endpoint=False)])
    r = HEIGHT * np.sqrt(np.maximum(0.0, 1.0 - c_all ** 2)) / c_all   # h tan theta
    L, P = trace(mi, scene, r * np.cos(phi_all), r * np.sin(phi_all))
    c_hit, f = recover(L, P)
    theta_hit = np.degrees(np.arccos(np.clip(c_hit[n:], -1, 1)))
    return Profile(beam, cutoff, c_hit[:n], f[:n], dcos, theta_hit, f[n:])


STRIP = (("linear_angle", {}), ("linear_cosine", {}), ("smoothstep", {}), ("d3d9", {"exponent": 2.0}))


def plane_images(mi, beam: float, cutoff: float, size: int):
    """adsref renders of the lit plane (top-down orthographic) with its four falloffs (same cone; d3d9 with
    exponent 2, the URP/UE4/Frostbite curve) and Mitsuba's radiance at the same pixel centres."""
    import adsref
    from adsref.pipeline.cameras import camera_frame, image_plane

    half = HEIGHT * math.tan(math.radians(SPAN * cutoff))
    base = {
        "render": {"width": size, "height": size, "shading": "phong"},
        "camera": {"type": "orthographic", "position": [0, 3 * HEIGHT, 0], "target": [0, 0, 0], "up": [0, 0, -1],
                   "height": 2 * half},
        "ambient": {"color": [0, 0, 0]},
        "objects": [{"mesh": "plane", "size": 4 * half,
                     "material": {"ambient": [0, 0, 0], "diffuse": [1, 1, 1], "specular": [0, 0, 0]}}],
    }
    images = {}
    for falloff, extra in STRIP:
        light = {"type": "spot", "position": [0, HEIGHT, 0], "direction": [0, -1, 0], "color": [1, 1, 1],
                 "inner": beam, "outer": cutoff, "falloff": falloff, **extra}
        scene = adsref.scene_from_dict(base | {"lights": [light]})
        images[falloff] = adsref.render(scene, layers=False).rgb.mean(axis=-1).astype(np.float64)
    frame = camera_frame(scene.camera, size, size)
    jj, ii = np.meshgrid(np.arange(size) + 0.5, np.arange(size) + 0.5)
    sx, sy = image_plane(frame, jj.ravel(), ii.ravel())
    pts = frame.eye[None, :] + sx[:, None] * frame.right[None, :] + sy[:, None] * frame.up[None, :]
    L, _ = trace(mi, mitsuba_scene(mi, beam, cutoff), pts[:, 0], pts[:, 2])
    # adsref colour 1 <-> Mitsuba intensity pi (mitsuba_bridge): radiance L is the ADS value
    return L.reshape(size, size), images


