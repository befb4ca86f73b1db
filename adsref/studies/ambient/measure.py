"""The ambient study's measurements: adsref's renders (timed), Mitsuba's constant emitter at every spp with
both samplers on both scenes, and the corner with every bounce (Mitsuba's path tracer)."""

from __future__ import annotations

import dataclasses
from time import perf_counter

import numpy as np

from adsref.pipeline.render import render
from adsref.report import metrics as M
from adsref.scene.load import load_scene
from adsref.scene.model import Scene
from adsref.studies.ambient.theory import SAMPLERS, CornerTruth, ratio, rmse, slope


def mitsuba_ambient(scene: Scene, spp: int, variant, sampler: str = "multijitter", seed: int = 1):
    """Mitsuba's constant-emitter render of ``scene`` (the bridge's ambient pass): ``(rgb float64, seconds)``.

    Both go through :func:`adsref.mitsuba_bridge.render_mitsuba` (what ``adsref compare`` does), with its
    stratified ``multijitter`` sampler or Mitsuba's ``independent`` one (plain Monte Carlo)."""
    from adsref.harness.mitsuba import render_mitsuba

    r = render_mitsuba(scene, spp=spp, variant=variant, seed=seed, quiet=True, sampler=sampler)
    if r.passes != ["ambient (constant emitter)"]:
        raise RuntimeError(f"expected the ambient pass only, got {r.passes}")
    return np.asarray(r.rgb, dtype=np.float64), r.seconds



def _sized(scene: Scene, width: int, height: int) -> Scene:
    return dataclasses.replace(scene, render=dataclasses.replace(scene.render, width=width, height=height))


def scenes(width: int, height: int) -> tuple[Scene, Scene]:
    """The bundled scenes ``ambient_convex`` and ``ambient_corner`` at ``width x height`` pixels."""
    from adsref.scene import bundled

    return (_sized(load_scene(bundled.path("ambient_convex")), width, height),
            _sized(load_scene(bundled.path("ambient_corner")), width, height))


@dataclasses.dataclass
class AdsRenders:
    """adsref's renders of both scenes (float64 rgb), their wall times (a point each on the error-against-time
    plot) and the pixels the errors are taken on: the sphere's interior, and the corner's pixels whose
    footprint lies on one plane (``pure`` from the analytic truth)."""

    a_cx: np.ndarray
    a_co: np.ndarray
    t_cx: float
    t_co: float
    reg_cx: np.ndarray
    reg_co: np.ndarray


def adsref_renders(convex: Scene, corner: Scene) -> tuple:
    """``(convex result, its seconds, corner result, its seconds)``."""
    t = perf_counter()
    ads_cx = render(convex)
    t_cx = perf_counter() - t
    t = perf_counter()
    ads_co = render(corner)
    return ads_cx, t_cx, ads_co, perf_counter() - t


def regions(ads_cx, t_cx: float, ads_co, t_co: float, truth: CornerTruth) -> AdsRenders:
    """The renders with their error regions: covered interior pixels of the sphere; corner pixels on one plane."""
    from adsref.testing import interior_mask

    return AdsRenders(ads_cx.rgb.astype(np.float64), ads_co.rgb.astype(np.float64), t_cx, t_co,
                      reg_cx=interior_mask(ads_cx) & (ads_cx.coverage == 1),
                      reg_co=truth.pure & (ads_co.coverage == 1) & (ads_co.object_id >= 0))


@dataclasses.dataclass
class Sweep:
    """Mitsuba against adsref (and the corner's truth) per sampler and spp: one dict per render in ``convex``
    and ``corner``; the multijitter images at the largest spp; the slopes of log RMSE against log spp."""

    convex: list
    corner: list
    m_cx: np.ndarray
    m_co: np.ndarray
    fits: dict

    def column(self, rows: list, sampler: str, key: str) -> np.ndarray:
        return np.array([r[key] for r in rows if r["sampler"] == sampler])


def sweep(convex: Scene, corner: Scene, ads: AdsRenders, truth: CornerTruth, spps, variant, timer, say) -> Sweep:
    """Mitsuba's constant emitter at every ``spp`` with both samplers, on both scenes (each timed by ``timer``):
    RMSE, mean relative error (:func:`adsref.report.metrics.relative_error`) and mean ratio against adsref, and
    for the corner against the analytic truth."""
    a_cx, a_co, reg_cx, reg_co = ads.a_cx, ads.a_co, ads.reg_cx, ads.reg_co
    rows_cx, rows_co, last = [], [], {}
    for sampler in SAMPLERS:
        for spp in spps:
            with timer(f"Mitsuba convex ({sampler})"):
                m, sec = mitsuba_ambient(convex, spp, variant, sampler)
            rows_cx.append({"sampler": sampler, "spp": spp, "seconds": sec, "rmse": rmse(m, a_cx, reg_cx),
                            "rel": float(np.mean(M.relative_error(m, a_cx)[reg_cx])),
                            "ratio": float(ratio(m, a_cx, reg_cx).mean())})
            with timer(f"Mitsuba corner ({sampler})"):
                mc, sec_c = mitsuba_ambient(corner, spp, variant, sampler)
            rows_co.append({"sampler": sampler, "spp": spp, "seconds": sec_c, "rmse_ads": rmse(mc, a_co, reg_co),
                            "rmse_truth": rmse(mc, truth.image, reg_co),
                            "ratio_ads": float(ratio(mc, a_co, reg_co).mean()),
                            "ratio_truth": float(ratio(mc, truth.image, reg_co).mean())})
            last[sampler] = (m, mc)
            say(f"{sampler} {spp} spp: convex RMSE {rows_cx[-1]['rmse']:.3g} ({sec:.2f} s), corner RMSE vs adsref "
                f"{rows_co[-1]['rmse_ads']:.3g}, vs analytic {rows_co[-1]['rmse_truth']:.3g} ({sec_c:.2f} s)")
    out = Sweep(rows_cx, rows_co, *last["multijitter"], fits={})
    for sampler in SAMPLERS:
        out.fits[("convex", sampler)] = slope(spps, out.column(rows_cx, sampler, "rmse"))
        out.fits[("corner_truth", sampler)] = slope(spps, out.column(rows_co, sampler, "rmse_truth"))
    return out


def path_traced(corner: Scene, spp: int, variant) -> np.ndarray:
    """The corner with interreflections (Mitsuba's path tracer, every bounce): the ADS constant ambient stands
    for sky and bounced light together, so this is the gap a user of ambient actually sees."""
    from adsref.harness.mitsuba import render_mitsuba

    gi = render_mitsuba(corner, spp=spp, variant=variant, quiet=True, integrator="path")
    return np.asarray(gi.rgb, dtype=np.float64)
