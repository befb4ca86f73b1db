"""The area study's measurements: adsref's noise-free render of area_lambert.toml and Mitsuba's
``area`` emitter on the same scene as its samples per pixel grow."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.stats import linregress


@dataclass
class Convergence:
    """Mitsuba against adsref per spp: relative RMSE and mean ratio over ``mask`` (covered interior pixels),
    seconds, images; ``slope`` of log RMSE against log spp (``scipy.stats.linregress``)."""

    ads: object          # adsref's RenderResult
    mask: np.ndarray
    spps: tuple
    rel_rmse: list
    ratios: list
    seconds: list
    images: dict
    variant: str
    slope: float


def convergence(scene, spps, variant: str | None, say, timer) -> Convergence:
    """Render ``scene`` with adsref and with Mitsuba at every ``spp`` (each timed by ``timer``); relative RMSE =
    RMS pixel difference / mean adsref pixel, mean ratio = mean(Mitsuba) / mean(adsref), both on covered
    interior pixels."""
    from adsref import render
    from adsref.harness.mitsuba import render_mitsuba
    from adsref.testing import interior_mask

    with timer("adsref render"):
        ads = render(scene)
    mask = interior_mask(ads) & (ads.coverage == 1)
    rel_rmse, ratios, secs, images, variant_used = [], [], [], {}, None
    for spp in spps:
        say(f"Mitsuba area emitter at {spp} spp")
        with timer(f"Mitsuba {spp} spp"):
            m = render_mitsuba(scene, spp=spp, variant=variant, quiet=True)
        images[spp] = m.rgb
        diff = (m.rgb - ads.rgb)[mask]
        rel_rmse.append(float(np.sqrt(np.mean(diff ** 2)) / np.mean(ads.rgb[mask])))
        ratios.append(float(m.rgb[mask].mean() / ads.rgb[mask].mean()))
        secs.append(m.seconds)
        variant_used = m.variant
    fit = linregress(np.log(spps), np.log(rel_rmse))
    return Convergence(ads, mask, tuple(spps), rel_rmse, ratios, secs, images, variant_used, float(fit.slope))
