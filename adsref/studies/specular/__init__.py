"""Specular energy: the ADS Phong and Blinn lobes against energy-conserving lobes (``adsref study specular``).

What is measured.  The *energy* of a lobe is the fraction of the power a surface receives that it reflects.
It is measured on rendered images of a sphere of radius ``R`` under one directional light of irradiance
``E`` (ADS intensity ``I``, ``E = pi I``, adsref's convention for ADS intensities), seen by an
orthographic camera from the phase angle ``alpha`` (the angle between the view direction and the direction
towards the light).  The sum over the image of pixel radiance times pixel area is the radiant intensity of
the sphere towards the camera,

    I(alpha) = sum_pixels L * (pixel side)^2                        [W/sr],

the sphere under a directional light is symmetric about the light's axis, so the reflected power is

    P = integral_{S^2} I dw = 2 pi integral_0^pi I(alpha) sin(alpha) d alpha = 2 pi integral_{-1}^{1} I d mu,

``mu = cos alpha``, and the sphere intercepts ``E pi R^2``.  The **Bond albedo** (planetary astronomy's name
for it) is

    A = P / (E pi R^2).

The mu integral is a Clenshaw-Curtis rule on phase angles spaced evenly from 0 to 180 degrees (Trefethen,
"Is Gauss quadrature better than Clenshaw-Curtis?", SIAM Review 50, 2008): its nodes are nested, so the
rule with every other angle is a free convergence check.  ``I(180 deg) = 0`` exactly (no lit point is
visible) and is not rendered.  adsref's icosphere intercepts ``E S / 4`` on average (Cauchy's formula:
the mean projected area of a convex body is a quarter of its surface area ``S``), which replaces
``pi R^2`` for it (a 1e-4 .. 1e-3 correction).

Checks of the method: a Lambert sphere (``kd = rho``) has ``A = rho`` and the Lambert phase function
``I(alpha) = (2 rho E R^2 / (3 pi)) (sin alpha + (pi - alpha) cos alpha)`` (Russell 1916; e.g. Lester,
McCall & Tatum 1979, JRASC 73, 233); the same lobe rendered by adsref and by Mitsuba's registered
``adsphong`` BSDF (adsref.mitsuba_bridge) must give the same ``I(alpha)``.

The lobes, their closed forms for the sphere and the microfacet references they are held against are
derived in :mod:`adsref.studies.specular.theory`.

Expected values for the ADS lobes are computed by quadrature of adsref's own lobe functions over the
hemisphere (:func:`~adsref.studies.specular.theory.directional_albedo`,
:func:`~adsref.studies.specular.theory.bond_albedo`), independently of any rendering, and checked against
the closed forms.
"""

from __future__ import annotations

from adsref.studies.specular import measure, theory, writeup
from adsref.studies.writeup import Study, Timer


def run(quick: bool = False, variant: str | None = None, progress=None) -> Study:
    """The expected values by quadrature; every ADS lobe rendered by adsref and the microfacet references by
    Mitsuba over the phase angles; the adsphong cross-check, the resolution study and the picture strip; the
    write-up.  ``quick``: 3 shininess values, 9 phase angles, small images."""
    from adsref.harness.variant import load_mitsuba

    cfg = measure.QUICK if quick else measure.FULL
    say = progress or (lambda msg: None)
    timer = Timer()
    phase = measure.phase_rule(cfg.n_alpha)
    with timer("Mitsuba start-up"):
        mi = load_mitsuba(variant, quiet=True)
        variant = mi.variant()
    say(f"Mitsuba variant {variant}; {len(cfg.ps)} shininess values, {cfg.n_alpha + 1} phase angles")
    with timer("quadrature"):
        q = theory.quadrature(cfg.ps, cfg.quad, 60 if quick else 150)
    say(f"quadrature: ADS Phong A = {q.bond['phong'][0]:.4f} (p = {cfg.ps[0]}) .. {q.bond['phong'][-1]:.5f} "
        f"(p = {cfg.ps[-1]})")
    I_ads, A_ads, A_half, cs = measure.ads_albedos(cfg, phase, timer, say)
    I_mi, A_mi = measure.mi_albedos(mi, cfg, phase, q.F0, q.A_smooth, timer, say)
    with timer("adsphong cross-check"):
        cross = measure.cross_check(cfg, phase, variant, say)
    say(f"adsphong cross-check: max |I_mitsuba / I_adsref - 1| = {cross.err:.3g}")
    with timer("resolution convergence"):
        conv_rows = measure.convergence(cfg, phase, q.bond["phong"])
    say("convergence: " + "; ".join(f"{r[0]}: " + ", ".join(f"{x:+.2%}" for x in r[2:-1:2]) for r in conv_rows))
    with timer("picture strip"):
        strip, strip_col = measure.picture_strip(mi, cfg, q.F0)
    r = measure.Measurements(variant, phase, I_ads, A_ads, A_half, cs, I_mi, A_mi, cross, conv_rows, strip,
                             strip_col)
    return writeup.study(cfg, q, r, timer.seconds)
