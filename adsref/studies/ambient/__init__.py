"""Ambient: the ADS ambient term ``ka A`` against Mitsuba's ``constant`` emitter (``adsref study ambient``).

Physics (Mitsuba src@v3.9.1 ``src/emitters/constant.cpp``): a ``constant``
emitter of radiance ``L`` surrounds the scene; a Lambertian surface of albedo ``rho`` that sees the fraction
``V`` of its cosine-weighted hemisphere unblocked reflects (direct illumination only)

    L_o = (rho / pi) integral_{H^2} L V(w) cos(theta) dw = rho L (1 - F),

``F`` the form factor of the blockers (the blocked, cosine-weighted fraction: ambient occlusion).  The ADS
ambient term is ``ka A``: with ``ka = kd = rho`` and ``A = L`` it is the ``F = 0`` case, exact on a convex,
isolated object, too bright wherever other geometry is in view.

Two scenes, ambient light only (no lights, ``ka = kd``):

1. convex: ``ambient_convex.toml`` (a sphere).  Mitsuba must converge to adsref; the error is
   Monte-Carlo noise.  Rendered with the harness's ``multijitter`` sampler (stratified, what
   ``adsref compare`` uses) and with Mitsuba's ``independent`` sampler (plain Monte Carlo, whose RMSE falls
   as ``spp^-1/2``); the slope of log RMSE against log spp is fitted (``scipy.stats.linregress``).
2. concave: ``ambient_corner.toml``, an L-shaped corner, a floor (y = 0, depth D = 50) meeting a
   wall (z = 0, height h = 1) at a right angle.  For a floor point at distance x from an infinitely long
   wall of height h (the form factor of a differential area to an infinite strip, or by integrating
   ``cos1 cos2 / (pi r^2)`` over the wall: see tests/test_study_ambient.py)

       F_floor(x) = (1/2) (1 - x / sqrt(x^2 + h^2)),

   and symmetrically for a wall point at height y above a floor of depth D,
   ``F_wall(y) = (1/2) (1 - y / sqrt(y^2 + D^2))``.  F = 1/2 at the crease.  The study's truth image uses
   the exact finite-rectangle form factor (Lambert's polygon formula with horizon clipping,
   :func:`adsref.lights.incident.rectangle_form_factor`) averaged over each pixel's footprint (Mitsuba's box filter);
   the infinite-strip formula is within 1.5e-3 of it in view (the planes are 100 wide).

Error measures, on pixels whose footprint lies inside one object (away from silhouettes and the crease):
RMSE over pixels and channels; mean relative error ``sum_c |m - a| / sum_c a``
(:func:`adsref.report.metrics.relative_error`); mean ratio ``sum_c m / sum_c a`` (Mitsuba over adsref); the gap
``1 - sum_c m / sum_c a`` (the measured F).

``run`` returns a :class:`~adsref.studies.writeup.Study`; the last images are also attached as
``study.arrays`` (a dict of numpy arrays: ``corner_adsref``, ``corner_mitsuba``, ``corner_truth``,
``convex_adsref``, ``convex_mitsuba``) for tests and notebooks.
"""

from __future__ import annotations

from adsref.studies.ambient import measure, theory, writeup
from adsref.studies.writeup import Study, Timer


def run(quick: bool = False, variant: str | None = None, progress=None) -> Study:
    """The ambient study (see the package docstring): render both scenes with adsref, compute the corner's
    analytic truth, render both with Mitsuba's constant emitter at every spp and both samplers, read the gap
    off the images, render the corner with every bounce, and write it up.  ``quick``: 48 x 36 pixels, spp
    1 .. 256."""
    from adsref.harness.variant import load_mitsuba

    say = progress or (lambda msg: None)
    timer = Timer()
    size = (48, 36) if quick else (160, 120)
    spps = [1, 4, 16, 64, 256] if quick else [1, 4, 16, 64, 256, 1024, 4096]
    with timer("Mitsuba start-up"):
        variant = load_mitsuba(variant, quiet=True).variant()
    say(f"Mitsuba variant {variant}, {size[0]} x {size[1]} pixels, spp {spps[0]} .. {spps[-1]}")
    convex, corner = measure.scenes(*size)
    with timer("adsref renders"):
        ads_cx, t_cx, ads_co, t_co = measure.adsref_renders(convex, corner)
    say(f"adsref: convex {t_cx * 1e3:.0f} ms, corner {t_co * 1e3:.0f} ms")
    k_truth = 6 if quick else 8
    with timer("analytic truth (corner)"):
        truth = theory.corner_truth(corner, k_truth)
    ads = measure.regions(ads_cx, t_cx, ads_co, t_co, truth)
    sweep = measure.sweep(convex, corner, ads, truth, spps, variant, timer, say)
    gap = theory.gap(corner, ads.a_co, sweep.m_co, truth, ads.reg_co)
    gi_spp = 64 if quick else 1024
    say(f"corner with interreflections (path tracer, {gi_spp} spp)")
    with timer("Mitsuba corner (path tracer)"):
        m_gi = measure.path_traced(corner, gi_spp, variant)
    say("figures")
    with timer("figures"):
        figs = writeup.figures(ads, sweep, truth.image, gap, spps)
    return writeup.study(ads, sweep, truth.image, gap, figs, m_gi, gi_spp, size, spps, variant, k_truth,
                         timer.seconds)
