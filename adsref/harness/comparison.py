"""Comparisons: the ADS rasterizer against the matched physically based Mitsuba render, with error against run time.

:func:`compare` is one call (a sweep repeats it): render both, line up what is
comparable, compute :mod:`adsref.report.metrics`.  With ``curves=True`` it also
measures error against run time: Mitsuba at several spp (joint rendering, as
Mitsuba renders by itself) and adsref at several ``ssaa`` levels and shading
modes, each against a converged reference (per-light Mitsuba at ``ref_spp``).
"""

from __future__ import annotations

__all__ = ["Comparison", "comparable_image", "compare", "render_twice"]

import dataclasses
from dataclasses import dataclass, field
from time import perf_counter
from typing import Callable

import numpy as np

from adsref.report import metrics as M
from adsref.backends.runtime import drjit_llvm
from adsref.backends.select import request
from adsref.pipeline.render import RenderResult, render
from adsref.schemas import SCHEMA_VERSIONS
from adsref.scene.model import Scene


@dataclass
class Comparison:
    """Everything a report needs; ``metrics`` is :func:`adsref.report.metrics.compute` of adsref against Mitsuba."""

    scene: Scene
    adsref: RenderResult
    adsref_image: np.ndarray     # the comparable part of adsref's render
    mitsuba: object              # adsref.mitsuba_bridge.MitsubaRender
    metrics: dict
    timings: dict
    compared: str                # which adsref layers are compared
    notes: list[str] = field(default_factory=list)
    curves: list[dict] = field(default_factory=list)

    def summary(self) -> dict:
        """The ``metrics.json`` content (the ``compare-metrics`` schema of :mod:`adsref.schemas`); its ``covered``
        and ``all`` are ``metrics["covered"]`` and ``metrics["all"]`` (the same keys as :attr:`metrics`)."""
        return {
            "schema_version": SCHEMA_VERSIONS["compare-metrics"],
            "scene": self.scene.source,
            "covered": dict(self.metrics["covered"]),
            "all": dict(self.metrics["all"]),
            "timings": self.timings,
            "adsref": {"backend": self.adsref.stats["backend"], "backend_note": self.adsref.stats["backend_note"]},
            "mitsuba": {"variant": self.mitsuba.variant, "spp": self.mitsuba.spp, "mode": self.mitsuba.mode,
                        "passes": self.mitsuba.passes},
            "compared": self.compared,
            "notes": self.notes,
            "curves": self.curves,
        }


def comparable_image(result: RenderResult, include_ambient: bool, include_specular: bool) -> tuple[np.ndarray, str]:
    """The part of adsref's render Mitsuba reproduces: diffuse, plus ambient and specular when it renders them."""
    parts = ["diffuse"] + (["ambient"] if include_ambient else []) + (["specular"] if include_specular else [])
    img = sum(result.layers[p].astype(np.float64) for p in parts)
    return img.astype(np.float32), " + ".join(parts)


def compare(scene: Scene, spp: int = 64, variant: str | None = None, mode: str = "per-light",
            specular: bool = True, curves: bool = False, ref_spp: int | None = None,
            spp_levels=(1, 4, 16), ssaa_levels=(1, 2, 4), shading_modes=("flat", "gouraud", "phong"),
            progress: Callable[[str], None] | None = None, reference=None) -> Comparison:
    """Render ``scene`` with adsref and Mitsuba and measure their difference (and, optionally, error against time).

    ``reference``: a Mitsuba render of this scene's translation with the same settings, made earlier
    (:mod:`adsref.harness.reference`; a sweep shares one among points Mitsuba sees alike): used instead of
    rendering; ``timings["mitsuba_s"]`` is then its render time."""
    from adsref.harness.mitsuba import render_mitsuba

    say = progress or (lambda msg: None)
    if request(None) != "numpy":
        drjit_llvm()  # drjit's start-up (for the Phong kernel) is untimed, like Mitsuba's import and variant choice
    ads, t_ads, t_cold = render_twice(scene)
    say(f"adsref: {t_ads * 1e3:.0f} ms warm on {ads.stats['backend']} ({t_cold * 1e3:.0f} ms cold, the first render)")
    mit = reference if reference is not None else render_mitsuba(
        scene, spp=spp, variant=variant, mode=mode, specular=specular,
        progress=lambda k, n, label: say(f"mitsuba pass {k}/{n}: {label}"))
    ads_img, compared = comparable_image(ads, mit.includes_ambient, mit.includes_specular)
    met = M.compute(ads_img, mit.rgb, ads.mask, valid=mit.finite)
    timings = {"adsref_s": t_ads, "adsref_cold_s": t_cold, "mitsuba_s": mit.seconds}
    comp = Comparison(scene=scene, adsref=ads, adsref_image=ads_img, mitsuba=mit, metrics=met, timings=timings,
                      compared=compared, notes=list(mit.notes) + shading_notes(scene))
    if curves:
        comp.curves = error_curves(scene, comp, ref_spp or 4 * spp, variant, spp_levels, ssaa_levels,
                                   shading_modes, specular, say)
    return comp


def render_twice(scene: Scene) -> tuple[RenderResult, float, float]:
    """``(result, warm seconds, cold seconds)``: ``scene`` rendered twice by one backend, the second run timed as
    warm.

    The first render picks the backend as :func:`adsref.pipeline.render.render` does (``auto``: the drjit
    kernels where they shade the scene) and pays the one-off costs: geometry, the kernels' compilation (or
    their load from drjit's disk cache), the allocator's first pages.  The second is forced onto the backend
    the first ran, with the same outputs, so that "warm" is that backend's second run of the same work, never
    a first launch of another kernel.  Shadow maps are drawn again for it (they are the technique's per-frame
    cost); the geometry and the ray tracer's BVH stay cached, as a static scene's would.
    """
    from adsref.shadows.visibility import forget_maps

    t = perf_counter()
    first = render(scene)
    t_cold = perf_counter() - t
    backend = "drjit" if first.stats["backend"].startswith("drjit") else "numpy"
    forget_maps()
    t = perf_counter()
    warm = render(scene, backend=backend)
    return warm, perf_counter() - t, t_cold


def shading_notes(scene: Scene) -> list[str]:
    """What the Mitsuba scene does not share with adsref's shading mode: Mitsuba always gets the smooth vertex
    normals (:mod:`adsref.harness.mitsuba`) and evaluates its BSDF per sample."""
    mode = scene.render.shading
    if mode == "flat":
        return ["shading = \"flat\": Mitsuba is given the smooth vertex normals and shades per sample; adsref "
                "lights each triangle once at its centroid with the face normal, so the faceting is part of the "
                "measured difference"]
    if mode == "gouraud":
        return ["shading = \"gouraud\": Mitsuba shades per sample with interpolated normals; adsref interpolates "
                "vertex colours, so the difference includes Gouraud's interpolation error"]
    return []


def error_curves(scene: Scene, comp: Comparison, ref_spp: int, variant, spp_levels, ssaa_levels, shading_modes,
                 specular: bool, say) -> list[dict]:
    """Error (RMSE, FLIP on covered pixels) against run time for Mitsuba spp levels and adsref settings."""
    from adsref.harness.mitsuba import render_mitsuba

    say(f"converged reference: per-light Mitsuba at {ref_spp} spp")
    ref = render_mitsuba(scene, spp=ref_spp, variant=variant, mode="per-light", specular=specular, quiet=True)
    rows = []

    def add(kind, label, img, seconds, backend):
        m = M.compute(img, ref.rgb, comp.adsref.mask, valid=ref.finite)["covered"]
        rows.append({"renderer": kind, "setting": label, "seconds": seconds, "rmse": m["rmse"],
                     "flip_mean": m["flip_mean"], "cie2000_mean": m["cie2000_mean"], "backend": backend})

    for s in spp_levels:
        r = render_mitsuba(scene, spp=s, variant=variant, mode="joint", specular=specular, seed=1, quiet=True)
        add("mitsuba", f"joint {s} spp", r.rgb, r.seconds, r.variant)
        say(f"curve: mitsuba joint {s} spp")
    for shading in shading_modes:
        for k in ssaa_levels:
            sc = dataclasses.replace(scene, render=dataclasses.replace(scene.render, shading=shading, ssaa=k))
            res, seconds, _ = render_twice(sc)
            img, _ = comparable_image(res, ref.includes_ambient, ref.includes_specular)
            add("adsref", f"{shading} ssaa {k}", img, seconds, res.stats["backend"])
        say(f"curve: adsref {shading}")
    return rows
