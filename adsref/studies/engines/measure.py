"""The engines study's renders: every bundled glTF scene and the showcase through ``adsref engines``' line-up
(:func:`adsref.engines.lineup.run_lineup`: physics by Mitsuba, each engine's reading, each engine that runs
here), in one browser session; and ``spot.glb``'s floor, pixel by pixel, against the angle from the spot's axis."""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np

SCENES = ("point_lights", "spot", "directional", "showcase")


def lineups(quick: bool, variant, say, engines=None) -> dict:
    """Scene name -> :class:`~adsref.engines.lineup.Lineup` of ``engines`` (default: every one), at a quarter of
    each scene's size in a quick run; Mitsuba at 4 spp quick, 64 otherwise; Cycles and EEVEE at their defaults."""
    from adsref import engines as registry
    from adsref import load_scene
    from adsref.engines.lineup import run_lineup

    out = {}
    with registry.session() as sess, tempfile.TemporaryDirectory(prefix="adsref-study-engines-") as tmp:
        for name in SCENES:
            rs = load_scene(name).render
            w, h = (rs.width // 4, rs.height // 4) if quick else (rs.width, rs.height)
            say(f"{name}: {w} x {h}, physics and every engine")
            out[name] = run_lineup(name, Path(tmp) / name, engines, width=w, height=h, spp=4 if quick else 64,
                                   variant=variant, progress=lambda m, n=name: say(f"{n}: {m}"), session=sess)
    return out


def floor_angles(lineup) -> np.ndarray:
    """Per pixel of ``spot.glb``'s line-up, the angle (degrees) between the spot's axis and the direction from the
    light to the floor (``y = 0``) point the pixel's centre sees: the camera ray (:func:`adsref.pipeline.cameras.
    image_plane`) met with the plane; NaN where the ray misses it."""
    from adsref.pipeline.cameras import camera_frame, image_plane

    scene = lineup.scene
    light = scene.lights[0]
    frame = camera_frame(scene.camera, lineup.width, lineup.height)
    jj, ii = np.meshgrid(np.arange(lineup.width) + 0.5, np.arange(lineup.height) + 0.5)
    sx, sy = image_plane(frame, jj, ii)
    ray = sx[..., None] * frame.right + sy[..., None] * frame.up + frame.forward
    with np.errstate(divide="ignore", invalid="ignore"):
        t = -frame.eye[1] / ray[..., 1]
    hit = frame.eye + np.where(t > 0, t, np.nan)[..., None] * ray
    to_p = hit - np.asarray(light.position)
    axis = np.asarray(light.direction) / np.linalg.norm(light.direction)
    cos_t = (to_p @ axis) / np.linalg.norm(to_p, axis=-1)
    return np.degrees(np.arccos(np.clip(cos_t, -1.0, 1.0)))


def angle_profiles(lineup, bins: np.ndarray) -> dict:
    """``spot.glb``: the median over each angle bin of (image / physics) on the compared pixels, for each reading
    (key ``reading:ENGINE``) and each engine's image (key ``ENGINE``); the bins' centres under ``theta``."""
    theta = floor_angles(lineup)
    phys = lineup.physics.rgb.sum(-1)
    ok = lineup.mask & lineup.physics.finite & (phys > 1e-3 * phys.max()) & np.isfinite(theta)
    which = np.digitize(theta, bins) - 1
    out = {"theta": 0.5 * (bins[1:] + bins[:-1])}

    def profile(img):
        ratio = img.sum(-1) / np.where(phys > 0, phys, np.nan)
        return np.array([np.median(ratio[ok & (which == k)]) if np.any(ok & (which == k)) else np.nan
                         for k in range(len(bins) - 1)])

    for r in lineup.rows:
        out[f"reading:{r.engine}"] = profile(r.reading_image * r.unit_scale)
        if r.image is not None:
            out[r.engine] = profile(r.image * r.unit_scale)
    return out
