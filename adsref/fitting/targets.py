"""What a fit matches: Mitsuba's physical render of the scene, or any image ``adsref check`` accepts.

A target says which of adsref's layers are comparable with it and by what factor (``parts``, ``scale``), as the
comparison and the check do: against Mitsuba the diffuse layer plus ambient and specular where Mitsuba renders
them (:func:`adsref.harness.comparison.comparable_image`); against an image in the ``ads`` convention the whole
render, in the ``radiance`` convention the scene's diffuse layer without the ADS ambient and specular terms
divided by pi (:func:`adsref.report.check.radiance_scene`: an engine's Lambert ``kd / pi``).  An 8-bit image is
fitted in linear light, as decoded (the fit does not model the image's quantization).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from adsref.errors import SceneError
from adsref.report.check import CONVENTIONS, as_engine_image, radiance_scene
from adsref.scene.model import Scene


@dataclass
class Target:
    """``rgb`` linear float64 (H, W, 3); ``valid`` (H, W) where it may be compared; the comparable ``parts`` of
    adsref's layers times ``scale``; ``radiance``: adsref renders the fitted scene as :func:`for_target` says (the
    radiance convention's scene); ``label`` and ``seconds`` (its render time, 0 for a file)."""

    rgb: np.ndarray
    valid: np.ndarray
    parts: tuple[str, ...]
    scale: float
    radiance: bool
    label: str
    seconds: float = 0.0
    notes: tuple[str, ...] = ()


def mitsuba_target(scene: Scene, spp: int = 64, variant: str | None = None, mode: str = "per-light",
                   progress=None) -> Target:
    """Mitsuba's render of ``scene`` (direct illumination, rendered once: per light in ``"per-light"`` mode)."""
    from adsref.harness.mitsuba import render_mitsuba

    mit = render_mitsuba(scene, spp=spp, variant=variant, mode=mode,
                         progress=(lambda k, n, label: progress(f"mitsuba pass {k}/{n}: {label}")) if progress else None)
    return rendered_target(mit)


def rendered_target(mit) -> Target:
    """The :class:`Target` of a Mitsuba render already made (:class:`adsref.harness.mitsuba.MitsubaRender`, e.g. a
    sweep's shared reference): its diffuse, plus ambient and specular where it renders them; its render time."""
    parts = ("diffuse",) + (("ambient",) if mit.includes_ambient else ()) + (("specular",) if mit.includes_specular
                                                                            else ())
    valid = mit.finite if mit.finite is not None else np.ones(mit.rgb.shape[:2], dtype=bool)
    return Target(np.asarray(mit.rgb, dtype=np.float64), valid, parts, 1.0, False,
                  f"Mitsuba 3 ({mit.variant}, {mit.spp} spp, {mit.mode})", float(mit.seconds), tuple(mit.notes))


def image_target(image, scene: Scene, convention: str = "ads", source: str = "IMAGE") -> Target:
    """An image (a path or an array, as ``adsref check`` reads it) of ``scene`` in ``convention``."""
    if convention not in CONVENTIONS:
        raise SceneError(source, "--convention", f"expected one of {', '.join(CONVENTIONS)}, got {convention!r}")
    engine, source = as_engine_image(image, source)
    rgb = np.asarray(engine.rgb, dtype=np.float64)[..., :3]
    rs = scene.render
    if rgb.shape[:2] != (rs.height, rs.width):
        raise SceneError(source, "IMAGE", f"size mismatch: the image is {rgb.shape[1]}x{rgb.shape[0]}, the scene "
                                          f"renders {rs.width}x{rs.height}")
    valid = np.all(np.isfinite(rgb), axis=-1)
    rgb = np.where(valid[..., None], rgb, 0.0)
    notes = () if engine.encoding == "float" else (
        "the image is 8-bit: fitted in linear light as decoded (its quantization is not modelled)",)
    if convention == "radiance":
        return Target(rgb, valid, ("diffuse",), 1.0 / math.pi, True, f"{source} (radiance)", 0.0,
                      notes + ("radiance convention: adsref's diffuse layer / pi, without the ADS ambient and "
                               "specular terms",))
    return Target(rgb, valid, ("ambient", "diffuse", "specular"), 1.0, False, source, 0.0, notes)


def for_target(scene: Scene, target: Target) -> Scene:
    """The scene adsref renders to compare with ``target``: the radiance convention's without the ADS ambient and
    specular terms, else ``scene``."""
    return radiance_scene(scene) if target.radiance else scene


def check_fittable(target: Target, params, source: str = "--param") -> None:
    """A parameter the target cannot see (an ambient or specular value where it has no such term) is refused."""
    for p in params:
        part = ("ambient" if p.kind == "ambient" or (p.kind == "material" and p.field == "ambient") else
                "specular" if p.field in ("specular", "shininess") else None)
        if part is not None and part not in target.parts:
            raise SceneError(source, p.key, f"not fittable against {target.label}: it has no {part} term")
