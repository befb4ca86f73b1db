"""Specular energy: the ADS Phong and Blinn lobes against energy-conserving lobes (``adsref study specular``).

What is measured.  The *energy* of a lobe is the fraction of the power a surface receives that it reflects.
It is measured on rendered images of a sphere of radius ``R`` under one directional light of irradiance
``E`` (ADS intensity ``I``, ``E = pi I``: SPEC section 7, shared/anchors.md section 0.1), seen by an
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

The lobes (per unit ``ks``, adsref.shaders.ads; ``theta_i`` the angle of incidence):

- ADS ``phong`` ``max(r.v, 0)^p`` and ``blinn`` ``max(n.h, 0)^p``: as BRDFs ``f = spec / (pi cos theta_i)``.
  Where the lobe lies inside the hemisphere ``integral (r.v)^p (n.v) dw = 2 pi (n.r) / (p + 2)``, so ADS
  Phong's directional albedo is ``a(theta_i) = 2 / (p + 2)`` (exactly at ``theta_i = 0``, for every
  ``p > 0``) until the horizon clips the lobe, and grows as ``1 / cos theta_i`` at grazing incidence.
- ``phong_normalized``, the modified Phong BRDF ``(p + 2)/(2 pi) (r.v)^p`` (Lafortune & Willems 1994,
  "Using the modified Phong reflectance model for physically based rendering"): ``a(0) = 1`` and
  ``a(theta_i) <= 1`` (energy conserving), ``a ~ cos theta_i`` for a narrow lobe, so ``A -> 2/3``.
- ``blinn_normalized``, ``(p + 8)/(8 pi) (n.h)^p`` (Akenine-Moller, Haines & Hoffman, *Real-Time
  Rendering* 3rd ed., eq. 7.49), an approximate normalization.

Closed forms for the sphere (derived here; :func:`bond_albedo_closed`; the quadrature and the renders are
checked against them).  With ``J(theta) = integral S (n.v)+ dw_v`` (``S`` the lobe per unit ``ks`` and light
intensity) the sphere reflects

    A = (2 / pi) integral_0^{pi/2} J(theta) sin theta d theta                                    (1)

(rings of the lit hemisphere at angle of incidence ``theta``, received power ``pi I pi R^2``); equivalently,
holding the normal fixed and moving the light (the sphere's symmetry), ``A = (1 / pi^2) integral_H
integral_H S (n.v) dw_l dw_v``, the surface's hemispherical-hemispherical reflectance.

- Phong lobes: a sky-tilt (form-factor) argument.  Write ``v = cos psi r + sin psi (cos beta t + sin beta
  b)`` about the mirror direction ``r`` (``n.r = cos theta``, ``dw_v = sin psi d psi d beta``), so ``r.v =
  cos psi`` and ``n.v = cos psi cos theta + sin psi sin theta cos beta``.  In (1) do ``theta`` and ``beta``
  first, at fixed ``psi``: the integrand is the ``(n.v)+`` of a normal ``n`` at polar angle ``theta`` and
  azimuth ``beta`` about a pole ``r``, with ``v`` at ``psi`` from the pole, so the ``(theta, beta)``
  integral is that of ``(n.v)+`` over the hemisphere of normals ``n.r > 0``: the cosine-weighted solid angle
  of a hemispherical sky seen from a plane tilted by ``psi``, ``pi (1 + cos psi) / 2`` (the isotropic-sky
  tilt factor, e.g. Liu & Jordan 1963, Solar Energy 7, 53; Duffie & Beckman, *Solar Engineering of Thermal
  Processes*, the isotropic-sky model).  Hence

      A_Phong = integral_0^{pi/2} cos^p psi sin psi (1 + cos psi) d psi = 1/(p+1) + 1/(p+2)
              = (2p + 3) / ((p + 1)(p + 2)),

  ``3/2`` as ``p -> 0``; ``A = 1`` at ``p^2 + p - 1 = 0``, ``p = (sqrt(5) - 1)/2``.  Normalized Phong
  multiplies ``S`` by ``(p + 2)/2 (n.l)`` with ``n.l = n.r``; the ``(theta, beta)`` integral becomes
  ``integral_{n.r > 0} (n.r)(n.v)+ dw_n = (2/3)(sin psi + (pi - psi) cos psi)`` (the two-cosine integral of
  the Lambert phase function, Russell 1916), and by parts, with ``W(p + 2) = (p + 1)/(p + 2) W(p)``,

      A_norm = (2 (p + 2) / (3 pi)) integral_0^{pi/2} cos^p psi sin psi (sin psi + (pi - psi) cos psi) d psi
             = 2/3 + 2 W(p) / (3 pi (p + 2)),      W(p) = integral_0^{pi/2} cos^p x dx  (Wallis),

  ``5/6`` as ``p -> 0`` and ``2/3`` as ``p -> infinity``.
- Blinn lobes: the half-vector change of variables ``dw_v = 4 (h.l) dw_h`` at fixed ``l`` (Torrance &
  Sparrow 1967; Walter et al. 2007), so ``dw_l dw_v = 4 (h.l) dw_l dw_h``.  At fixed ``h`` (at
  angle ``t`` from ``n``) project ``l`` onto the plane normal to ``h``: ``q = l - (h.l) h = (x, y)`` in the
  unit disc, ``(h.l) dw_l = dx dy`` (Nusselt's projection), ``v = (h.l) h - q``.  With ``x`` along the
  projection of ``n``, ``n.l = z cos t + x sin t`` and ``n.v = z cos t - x sin t`` (``z = sqrt(1 - x^2 -
  y^2)``); both are positive iff ``|x| < X = sqrt(1 - y^2) cos t``.  Normalized Blinn has ``S (n.v) =
  (p+8)/8 (n.h)^p (n.l)(n.v)`` with ``(n.l)(n.v) = X^2 - x^2``: ``4 integral dy integral_{-X}^{X} (X^2 - x^2)
  dx = (16/3) cos^3 t integral_{-1}^{1} (1 - y^2)^{3/2} dy = 2 pi cos^3 t``, and

      A_normBlinn = (p+8)/8 (1/pi^2) integral_0^{pi/2} cos^p t 2 pi cos^3 t 2 pi sin t dt = (p + 8) / (2 (p + 4)).

  ADS Blinn has ``S (n.v) = (n.h)^p (n.v)``; the ``x sin t`` part is odd in ``x``, and ``integral_{-X}^{X}
  sqrt(1 - y^2 - x^2) dx = (1 - y^2)(pi/2 - t + sin t cos t)``, so the ``q`` integral is ``(16/3) cos t
  (pi/2 - t + sin t cos t)`` and

      A_Blinn = (32 / (3 pi)) integral_0^{pi/2} cos^{p+1} t sin t (pi/2 - t + sin t cos t) dt
              = 16 / (3 (p + 2)) - 64 W(p + 2) / (3 pi (p + 2)(p + 4)),

  the second term (``O(p^-5/2)``) being what the horizon takes.  The directional albedo of a narrow lobe is
  ``a(theta_i) = 8 cos theta_i / p + O(p^-2)``: ``dw_v = 4 (h.v) dw_h`` with ``h.v ~ n.v ~ cos theta_i``
  makes it ``4 cos theta_i`` times Phong's ``2/(p+2)``; ``4 cos theta_i`` averages to ``8/3``
  over the sphere (weight ``2 cos sin``), so at high ``p`` ADS Blinn keeps ``8/3`` of ADS Phong's energy,
  ``16/(3p)``.  Per ``dw_h`` ADS Blinn's albedo integrand is ``(n.h)^p / (pi n.l) (n.v) 4 (h.v) ~ (4/pi) cos
  theta_i (n.h)^p``; a microfacet BRDF ``D G / (4 (n.l)(n.v))`` carries the ``1/(4 n.v)`` that ADS Blinn's
  ``(n.h)^p / (pi n.l)`` lacks, which cancels the Jacobian's 4 and the ``n.v`` and keeps its albedo flat where
  ADS Blinn's falls as ``cos theta_i``.
- Normalized Blinn at normal incidence (``l = n``, ``v`` at ``2 t``, ``n.v = 2 cos^2 t - 1 > 0`` for ``t <
  pi/4``): ``a(0) = (p+8)/(8 pi) 2 pi integral_0^{pi/4} 4 cos^{p+1} t (2 cos^2 t - 1) sin t dt = (p + 8)
  (p + 2^(-p/2)) / ((p + 2)(p + 4))`` (Giesen 2009, "Normalized Blinn-Phong"): above 1 for every ``p > 0``
  (``2p + (p + 8) 2^(-p/2) - 8`` is convex, 0 at ``p = 0`` with a positive slope), largest (1.0752) near
  ``p = 8.8``.

The physical references are Mitsuba 3 microfacet BSDFs (Walter, Marschner, Li & Torrance 2007, "Microfacet
models for refraction through rough surfaces", EGSR) at the roughness Walter et al. match to a Phong
exponent (their eq. 33, ``alpha_b = sqrt(2 / (p + 2))``: equal peaks, the Beckmann ``D(0) = 1/(pi
alpha_b^2)`` against the Phong NDF's ``(p + 2)/(2 pi)``; the Phong NDF there is the half-vector lobe
``(n.h)^p``, so the match is to Blinn; a reflection-vector lobe ``(r.v)^p`` is about as narrow as
``(n.h)^(4p)`` near normal incidence):

- ``roughconductor``, ``material = "none"`` (Fresnel = 1: a perfect reflector), Beckmann ``alpha_b``;
  only shadowing-masking (Smith) removes energy, so it is the cleanest "physics" for ``ks = 1``;
- ``roughplastic``, Beckmann ``alpha_b``, ``diffuse_reflectance = 0``, ``int_ior = 1.49``,
  ``ext_ior = 1``: a dielectric coat with Fresnel ``F0 = ((n - 1)/(n + 1))^2 = 0.0387``, reported as is,
  divided by ``F0`` and divided by the smooth dielectric sphere's Bond albedo ``2 int F(theta) cos sin``
  (its ``p -> infinity`` limit).  Under a directional light and an orthographic camera every pixel has
  ``h.l = cos(alpha / 2)``, so its phase curve is ``roughconductor``'s times ``F(cos(alpha / 2))``;
- ``principled``, ``base_color = 1``, ``metallic = 1`` (Schlick with ``F0 = 1``: Fresnel 1), GGX
  ``alpha_g = sqrt(2 / (p + 2))`` by the same criterion (GGX's peak is also ``D(0) = 1/(pi alpha_g^2)``),
  ``roughness = sqrt(alpha_g)`` (src@v3.9.1 principledhelpers.h: ``alpha = max(0.001, roughness^2)``).

Expected values for the ADS lobes are computed by quadrature of adsref's own lobe functions over the
hemisphere (:func:`directional_albedo`, :func:`bond_albedo`), independently of any rendering, and checked
against the closed forms above.
"""

from __future__ import annotations

import dataclasses
import math
from time import perf_counter

import numpy as np

from adsref.pipeline.render import render
from adsref.scene.model import Scene
from adsref.scene.load import scene_from_dict
from adsref.shaders.ads import SPECULAR
from adsref.studies.writeup import Figure, Section, Study, Table, Timer, pyplot

RHO = 0.8                 # the Lambert sphere's albedo (the method's check)
IOR = 1.49                # roughplastic's int_ior (Mitsuba's default, polypropylene); ext_ior = 1
ADS_MODELS = ("phong", "blinn", "phong_normalized", "blinn_normalized")
MI_MODELS = ("roughconductor", "roughplastic", "principled")
LABELS = {"phong": "ADS Phong", "blinn": "ADS Blinn", "phong_normalized": "normalized Phong",
          "blinn_normalized": "normalized Blinn", "roughconductor": "roughconductor (F = 1)",
          "roughplastic": "roughplastic", "roughplastic_over_f0": "roughplastic / F0",
          "roughplastic_over_smooth": "roughplastic / smooth limit", "principled": "principled (metal)"}
SPACING = 2.25            # sphere centres along y, in radii (no sphere shadows or hides another)
STRIP_ALPHA = 45.0        # phase angle of the picture strip
CROSS_MAX_ALPHA = 135.0   # the adsref / Mitsuba cross-check compares I(alpha) up to here (then: shadow terminator)


@dataclasses.dataclass(frozen=True)
class Config:
    """One run's sizes.  ``n_alpha``: Clenshaw-Curtis intervals over [0, 180] deg; ``radius_px``: the sphere's
    radius in pixels; ``convergence``: (radius_px, ssaa, subdivisions) of the resolution study."""

    ps: tuple
    n_alpha: int
    radius_px: int
    ssaa: int
    subdivisions: int
    mi_radius_px: int
    mi_spp: int
    cross_ps: tuple
    cross_radius_px: int
    cross_spp: int
    cross_subdivisions: int
    convergence: tuple
    convergence_ps: tuple
    strip_ps: tuple
    strip_radius_px: int
    quad: tuple              # (n_theta, n_psi, n_beta) of the quadrature


FULL = Config(ps=(1, 2, 5, 10, 20, 50, 100, 200, 500, 1000), n_alpha=24, radius_px=128, ssaa=4, subdivisions=6,
              mi_radius_px=128, mi_spp=64, cross_ps=(10, 100), cross_radius_px=64, cross_spp=16,
              cross_subdivisions=6, convergence=((32, 2, 4), (64, 2, 5), (128, 4, 6), (256, 4, 6)),
              convergence_ps=(100, 1000), strip_ps=(10, 100, 1000), strip_radius_px=96, quad=(128, 160, 80))
QUICK = Config(ps=(1, 10, 100), n_alpha=8, radius_px=40, ssaa=2, subdivisions=4,
               mi_radius_px=24, mi_spp=8, cross_ps=(10,), cross_radius_px=16, cross_spp=4,
               cross_subdivisions=3, convergence=((20, 2, 3), (40, 2, 4)), convergence_ps=(100,),
               strip_ps=(10, 100), strip_radius_px=32, quad=(48, 64, 32))


# ---------------------------------------------------------------------------------------------------------
# matching and closed forms


def beckmann_alpha(p):
    """Walter et al. 2007 eq. 33: the Beckmann roughness of a Phong-NDF exponent ``p``, ``sqrt(2 / (p + 2))``."""
    return np.sqrt(2.0 / (np.asarray(p, dtype=np.float64) + 2.0))


def principled_roughness(p):
    """``roughness = sqrt(alpha_g)`` with GGX ``alpha_g = sqrt(2 / (p + 2))`` (Mitsuba squares it): GGX's peak
    ``D(0) = 1/(pi alpha_g^2)`` equals Beckmann's, so the Phong match of Walter et al. 2007 eq. 33 (equal peaks)
    gives the same alpha."""
    return np.sqrt(beckmann_alpha(p))


def fresnel_dielectric(cos_i, n):
    """Unpolarized Fresnel reflectance of a smooth dielectric of relative index ``n`` (from outside)."""
    c = np.asarray(cos_i, dtype=np.float64)
    s2t = (1.0 - c * c) / (n * n)
    ct = np.sqrt(np.maximum(1.0 - s2t, 0.0))
    rs = (c - n * ct) / (c + n * ct)
    rp = (n * c - ct) / (n * c + ct)
    return 0.5 * (rs * rs + rp * rp)


def fresnel_f0(n):
    """Normal-incidence reflectance ``((n - 1)/(n + 1))^2``."""
    return ((n - 1.0) / (n + 1.0)) ** 2


def smooth_sphere_albedo(n, k=400):
    """Bond albedo of a smooth dielectric sphere: ``2 int_0^{pi/2} F(theta) cos theta sin theta d theta``
    (Gauss-Legendre in ``cos^2 theta``)."""
    x, w = np.polynomial.legendre.leggauss(k)
    u = (x + 1) / 2                          # u = cos^2 theta in [0, 1]; 2 cos sin d theta = du
    return float(np.sum(w / 2 * fresnel_dielectric(np.sqrt(u), n)))


def lambert_phase(alpha, rho=RHO, E=math.pi, R=1.0):
    """Radiant intensity of a Lambert sphere at phase angle ``alpha`` (radians):
    ``(2 rho E R^2 / (3 pi)) (sin alpha + (pi - alpha) cos alpha)``."""
    a = np.asarray(alpha, dtype=np.float64)
    return 2 * rho * E * R * R / (3 * math.pi) * (np.sin(a) + (math.pi - a) * np.cos(a))


def wallis(p: float) -> float:
    """``W(p) = integral_0^{pi/2} cos^p x dx = (sqrt(pi)/2) Gamma((p+1)/2) / Gamma(p/2 + 1)`` (Wallis; the Beta
    function B(1/2, (p+1)/2) / 2, DLMF 5.12.2)."""
    return 0.5 * math.sqrt(math.pi) * math.exp(math.lgamma((p + 1) / 2) - math.lgamma(p / 2 + 1))


def bond_albedo_closed(model: str, p: float) -> float:
    """The sphere's Bond albedo of an ADS lobe in closed form (derived in the module docstring):

    - ``phong``: ``1/(p+1) + 1/(p+2)`` (sky-tilt factor ``pi (1 + cos psi)/2``);
    - ``phong_normalized``: ``2/3 + 2 W(p) / (3 pi (p+2))`` (two-cosine integral
      ``(2/3)(sin psi + (pi - psi) cos psi)``);
    - ``blinn``: ``16/(3(p+2)) - 64 W(p+2) / (3 pi (p+2)(p+4))`` (half vector, Nusselt projection);
    - ``blinn_normalized``: ``(p+8) / (2(p+4))`` (likewise).
    """
    p = float(p)
    if model == "phong":
        return 1.0 / (p + 1) + 1.0 / (p + 2)
    if model == "phong_normalized":
        return 2.0 / 3.0 + 2.0 * wallis(p) / (3.0 * math.pi * (p + 2))
    if model == "blinn":
        return 16.0 / (3.0 * (p + 2)) - 64.0 * wallis(p + 2) / (3.0 * math.pi * (p + 2) * (p + 4))
    if model == "blinn_normalized":
        return (p + 8) / (2.0 * (p + 4))
    raise ValueError(model)


def blinn_normalized_albedo0(p: float) -> float:
    """Directional albedo of normalized Blinn at normal incidence, ``a(0) = (p+8)(p + 2^(-p/2)) / ((p+2)(p+4))``
    (Giesen 2009, "Normalized Blinn-Phong"; derived in the module docstring)."""
    p = float(p)
    return (p + 8) * (p + 2.0 ** (-p / 2)) / ((p + 2) * (p + 4))


def clenshaw_curtis(N: int) -> tuple[np.ndarray, np.ndarray]:
    """Nodes ``theta_j = j pi / N`` (so ``mu_j = cos theta_j``) and weights of the Clenshaw-Curtis rule for
    ``integral_{-1}^{1} f(mu) d mu`` (Waldvogel 2006, BIT 46: ``w_j = c_j / N (1 - sum_k b_k cos(2 k theta_j)
    / (4 k^2 - 1))``, ``c_0 = c_N = 1``, else 2; ``b_k = 1`` for ``k = N/2``, else 2).  ``N`` even."""
    if N < 2 or N % 2:
        raise ValueError(f"N must be even and >= 2, got {N}")
    theta = np.pi * np.arange(N + 1) / N
    k = np.arange(1, N // 2 + 1)
    b = np.where(k == N // 2, 1.0, 2.0)
    w = 1.0 - np.sum(b[:, None] / (4.0 * k[:, None] ** 2 - 1.0) * np.cos(2.0 * k[:, None] * theta[None, :]), axis=0)
    c = np.full(N + 1, 2.0)
    c[0] = c[-1] = 1.0
    return theta, c * w / N


# ---------------------------------------------------------------------------------------------------------
# quadrature of the ADS lobes (the expected values)


def directional_albedo(model: str, p: float, theta_i, n_psi: int = 160, n_beta: int = 160) -> np.ndarray:
    """``a(theta_i) = 1 / (pi cos theta_i) integral_{n.v > 0} S(n, l, v) (n.v) dw_v`` for the ADS lobe ``S`` of
    adsref.shaders.ads (``ks = 1``, light of intensity 1: ``E = pi``): the fraction of the power arriving at
    ``theta_i`` that a flat surface reflects.

    The view direction is parametrized about the mirror direction ``r``, ``v = cos psi r + sin psi (cos beta
    e1 + sin beta e2)`` (``dw = sin psi d psi d beta``): Gauss-Legendre in ``psi`` on
    ``[0, min(pi, 24 / sqrt(p + 1))]`` (the lobe has fallen below 1e-8 beyond), split at ``psi = pi/2`` for
    the Phong lobes (``max(r.v, 0)^p`` has a kink there; for ``p > 0`` it is 0 beyond, and that part is
    skipped), midpoint in ``beta`` on ``[0, pi]`` (the lobes are even in beta; the horizon ``n.v = 0`` is a
    kink in beta).  Vectorized over ``theta_i``.
    """
    th = np.atleast_1d(np.asarray(theta_i, dtype=np.float64))
    psi_max = min(math.pi, 24.0 / math.sqrt(p + 1.0))
    pieces = [(0.0, psi_max)]
    if model.startswith("phong") and psi_max > math.pi / 2:
        pieces = [(0.0, math.pi / 2)] + ([(math.pi / 2, psi_max)] if p == 0 else [])
    x, wx = np.polynomial.legendre.leggauss(n_psi)
    psi = np.concatenate([(x + 1) / 2 * (hi - lo) + lo for lo, hi in pieces])
    w_psi = np.concatenate([wx / 2 * (hi - lo) for lo, hi in pieces]) * np.sin(psi)
    n_psi = len(psi)
    beta = (np.arange(n_beta) + 0.5) * (math.pi / n_beta)     # [0, pi]: the lobes are symmetric in beta
    w_beta = 2 * math.pi / n_beta
    cp, sp = np.cos(psi)[None, :, None], np.sin(psi)[None, :, None]
    cb, sb = np.cos(beta)[None, None, :], np.sin(beta)[None, None, :]
    out = np.empty_like(th)
    step = max(1, (1 << 20) // (n_psi * n_beta))     # angles of incidence per chunk (bounds the temporaries)
    for s in range(0, len(th), step):
        t = th[s:s + step]
        S, C = np.sin(t)[:, None, None], np.cos(t)[:, None, None]
        # frame: n = z, l = (sin, 0, cos), r = (-sin, 0, cos), e1 = (cos, 0, sin) in the plane, e2 = y
        shape = (len(t), n_psi, n_beta)
        v = np.stack([np.broadcast_to(c, shape) for c in (-cp * S + sp * cb * C, sp * sb, cp * C + sp * cb * S)])
        v = v.reshape(3, -1)
        l = np.stack([np.broadcast_to(c, shape) for c in (S, 0 * S, C)]).reshape(3, -1)
        n = np.zeros_like(v)
        n[2] = 1.0
        spec = SPECULAR[model](n, l, v, float(p)).reshape(shape)
        J = np.einsum("tpb,p->t", spec * np.maximum(v[2].reshape(shape), 0.0), w_psi) * w_beta
        out[s:s + step] = J / (math.pi * np.maximum(np.cos(t), 1e-300))
    return out


def bond_albedo(model: str, p: float, n_theta: int = 128, **kw) -> float:
    """``A = 2 integral_0^{pi/2} a(theta_i) cos theta_i sin theta_i d theta_i``: the sphere's Bond albedo of an
    ADS lobe (a sphere under a directional light sees every ``theta_i`` with the weight ``2 cos sin``).
    Gauss-Legendre in ``theta_i`` (``a cos theta_i`` stays finite at grazing incidence, ``a`` does not)."""
    x, w = np.polynomial.legendre.leggauss(n_theta)
    th = (x + 1) * math.pi / 4
    return float(np.sum(w * math.pi / 4 * 2 * np.cos(th) * np.sin(th) * directional_albedo(model, p, th, **kw)))


def _bisect(f, lo: float, hi: float, iters: int = 50) -> float:
    """A root of ``f`` in ``[lo, hi]`` by bisection; ``f(lo)`` and ``f(hi)`` must differ in sign."""
    flo, fhi = f(lo), f(hi)
    if (flo > 0) == (fhi > 0):
        raise ValueError(f"no sign change on [{lo}, {hi}]: f = {flo}, {fhi}")
    for _ in range(iters):
        mid = 0.5 * (lo + hi)
        fm = f(mid)
        if (fm > 0) == (flo > 0):
            lo, flo = mid, fm
        else:
            hi = mid
    return 0.5 * (lo + hi)


# ---------------------------------------------------------------------------------------------------------
# the sphere column: spheres along y, one per lobe, camera on +z, the light in the xz-plane


def towards_light(alpha_deg: float) -> np.ndarray:
    """The unit vector towards the light at phase angle ``alpha`` (the camera looks along -z)."""
    a = math.radians(alpha_deg)
    return np.array([math.sin(a), 0.0, math.cos(a)])


@dataclasses.dataclass(frozen=True)
class Column:
    """``n`` unit spheres along y (sphere ``k`` at ``y = ((n-1)/2 - k) SPACING``), each in its own band of
    ``band`` image rows (band ``k`` from the top); the image is ``band`` x ``n band`` pixels."""

    n: int
    radius_px: int

    @property
    def band(self) -> int:
        return int(round(SPACING * self.radius_px))

    @property
    def height(self) -> float:   # the orthographic view's world height
        return self.n * SPACING

    @property
    def pixel_area(self) -> float:
        return (SPACING / self.band) ** 2

    def y(self, k: int) -> float:
        return ((self.n - 1) / 2 - k) * SPACING

    def intensities(self, img: np.ndarray) -> np.ndarray:
        """Per sphere: sum of radiance x pixel area (channel 0; the scenes are grey)."""
        L = np.asarray(img, dtype=np.float64)[..., 0]
        return L.reshape(self.n, self.band, -1).sum(axis=(1, 2)) * self.pixel_area


def ads_column(lobes, model: str, radius_px: int, ssaa: int, subdivisions: int) -> tuple[Scene, Column]:
    """An adsref scene of the column: ``lobes`` lists shininess values (``ks = 1``, ``ka = kd = 0``) or None
    (the Lambert sphere, ``kd = RHO``); one directional light of colour 1 (set per phase angle)."""
    col = Column(len(lobes), radius_px)
    objs = []
    for k, p in enumerate(lobes):
        mat = ({"ambient": 0, "diffuse": RHO, "specular": 0} if p is None else
               {"ambient": 0, "diffuse": 0, "specular": 1, "shininess": float(p)})
        objs.append({"mesh": "sphere", "radius": 1.0, "subdivisions": subdivisions, "translate": [0, col.y(k), 0],
                     "material": mat})
    scene = scene_from_dict({
        "render": {"width": col.band, "height": col.n * col.band, "ssaa": ssaa, "specular_model": model},
        "camera": {"type": "orthographic", "position": [0, 0, 5], "target": [0, 0, 0], "up": [0, 1, 0],
                   "height": col.height},
        "objects": objs,
        "lights": [{"type": "directional", "direction": [0, 0, -1], "color": 1}],
    })
    return scene, col


def lit(scene: Scene, alpha_deg: float) -> Scene:
    """``scene`` with its directional light at phase angle ``alpha`` (the objects, hence the cached geometry,
    are kept)."""
    light = dataclasses.replace(scene.lights[0], direction=tuple(float(x) for x in -towards_light(alpha_deg)))
    return dataclasses.replace(scene, lights=(light,))


def icosphere_cross_section(subdivisions: int) -> float:
    """``S / 4`` of the unit icosphere (Cauchy: its mean projected area), for the intercepted power."""
    from adsref.geometry.meshes import builtin_mesh

    m = builtin_mesh("sphere", {"radius": 1.0, "subdivisions": subdivisions})
    v, f = np.asarray(m.vertices, dtype=np.float64), np.asarray(m.faces)
    area = 0.5 * np.linalg.norm(np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]]), axis=1).sum()
    return float(area / 4.0)


def albedo_from_intensities(I: np.ndarray, weights: np.ndarray, cross_section: float = math.pi,
                            E: float = math.pi) -> np.ndarray:
    """``A = 2 pi sum_j w_j I(alpha_j) / (E cross_section)`` for ``I`` of shape (n_alpha, ...)."""
    return 2 * math.pi * np.tensordot(weights, I, axes=(0, 0)) / (E * cross_section)


def render_ads(scene: Scene, col: Column, alphas_deg, say=None) -> np.ndarray:
    """``I[j, k]``: sphere ``k``'s radiant intensity at phase angle ``alphas_deg[j]`` (0 at 180 deg, not rendered)."""
    out = np.zeros((len(alphas_deg), col.n))
    for j, a in enumerate(alphas_deg):
        if a >= 180.0 - 1e-9:
            continue
        out[j] = col.intensities(render(lit(scene, a), layers=False).rgb)
    return out


# ---------------------------------------------------------------------------------------------------------
# Mitsuba


def mi_bsdf(kind: str, p: float | None, alpha_b: float | None = None) -> dict:
    """The Mitsuba BSDF dict of a reference lobe at matched roughness (``alpha_b`` overrides the match)."""
    if kind == "lambert":
        return {"type": "diffuse", "reflectance": {"type": "rgb", "value": [RHO] * 3}}
    a = float(beckmann_alpha(p) if alpha_b is None else alpha_b)
    if kind == "roughconductor":
        return {"type": "roughconductor", "material": "none", "distribution": "beckmann", "alpha": a}
    if kind == "roughplastic":
        return {"type": "roughplastic", "distribution": "beckmann", "alpha": a, "int_ior": IOR, "ext_ior": 1.0,
                "diffuse_reflectance": {"type": "rgb", "value": [0.0] * 3}}
    if kind == "principled":
        return {"type": "principled", "base_color": {"type": "rgb", "value": [1.0] * 3}, "metallic": 1.0,
                "roughness": float(math.sqrt(a))}
    raise ValueError(kind)


def mi_column_scene(mi, bsdfs: list[dict], radius_px: int, spp: int, seed: int = 0):
    """A Mitsuba scene of the column with analytic ``sphere`` shapes: orthographic sensor
    (adsref.mitsuba_bridge.orthographic_to_world), box filter, ``multijitter`` sampler, ``direct`` integrator
    with one emitter sample and no BSDF sample (the delta light; anchors section 3.5), a ``directional``
    emitter of irradiance pi (ADS intensity 1).  Returns (scene, params, column)."""
    from adsref.harness.mitsuba import orthographic_to_world

    T = mi.ScalarTransform4f
    col = Column(len(bsdfs), radius_px)
    W, H = col.band, col.n * col.band
    d = {"type": "scene",
         "integrator": {"type": "direct", "emitter_samples": 1, "bsdf_samples": 0, "hide_emitters": True},
         "sensor": {"type": "orthographic",
                    "to_world": orthographic_to_world(mi, [0, 0, 5], [0, 0, 0], [0, 1, 0], col.height, W, H),
                    "film": {"type": "hdrfilm", "width": W, "height": H, "rfilter": {"type": "box"},
                             "pixel_format": "rgb"},
                    "sampler": {"type": "multijitter", "sample_count": spp, "seed": seed}},
         "light": {"type": "directional", "irradiance": {"type": "rgb", "value": [math.pi] * 3},
                   "to_world": T().look_at(origin=[0, 0, 0], target=[0, 0, -1], up=[0, 1, 0])}}
    for k, b in enumerate(bsdfs):
        d[f"sphere{k}"] = {"type": "sphere", "center": [0.0, col.y(k), 0.0], "radius": 1.0, "bsdf": b}
    scene = mi.load_dict(d)
    return scene, mi.traverse(scene), col


def render_mi(mi, scene, params, col: Column, alphas_deg, spp: int, seed: int = 0, keep=None):
    """``I[j, k]`` from Mitsuba (the light turned by updating its ``to_world``); ``keep``: a phase angle whose
    image is returned too."""
    T = mi.ScalarTransform4f
    out = np.zeros((len(alphas_deg), col.n))
    kept = None
    for j, a in enumerate(alphas_deg):
        if a >= 180.0 - 1e-9:
            continue
        t = towards_light(a)
        params["light.to_world"] = T().look_at(origin=[0, 0, 0], target=(-t).tolist(), up=[0, 1, 0])
        params.update()
        img = np.asarray(mi.render(scene, spp=spp, seed=seed + j), dtype=np.float64)
        out[j] = col.intensities(img)
        if keep is not None and abs(a - keep) < 1e-9:
            kept = img[..., :3]
    return out, kept


# ---------------------------------------------------------------------------------------------------------
# the study


def run(quick: bool = False, variant: str | None = None, progress=None) -> Study:
    """The specular-energy study (see the module docstring).  ``quick``: 3 shininess values, 9 phase angles,
    small images."""
    from adsref.harness.mitsuba import render_mitsuba
    from adsref.harness.variant import load_mitsuba

    cfg = QUICK if quick else FULL
    say = progress or (lambda msg: None)
    timer = Timer()
    ps = list(cfg.ps)
    theta, w_cc = clenshaw_curtis(cfg.n_alpha)
    alphas = np.degrees(theta)
    _, w_cc2 = clenshaw_curtis(cfg.n_alpha // 2)          # the nested half rule (every other angle)

    with timer("Mitsuba start-up"):
        mi = load_mitsuba(variant, quiet=True)
        variant = mi.variant()
    say(f"Mitsuba variant {variant}; {len(ps)} shininess values, {cfg.n_alpha + 1} phase angles")

    # ---- expected values by quadrature
    with timer("quadrature"):
        nt, npsi, nb = cfg.quad
        qkw = {"n_psi": npsi, "n_beta": nb}
        quad = {m: np.array([bond_albedo(m, p, n_theta=nt, **qkw) for p in ps]) for m in ADS_MODELS}
        F0 = fresnel_f0(IOR)
        A_smooth = smooth_sphere_albedo(IOR)
        th_grid = np.radians(np.linspace(0.0, 89.9, 150 if not quick else 60))
        dir_ps = [p for p in (1, 10, 100, 1000) if p in ps] or ps
        dir_alb = {(m, p): directional_albedo(m, p, th_grid, **qkw) for m in ("phong", "blinn", "phong_normalized",
                                                                         "blinn_normalized") for p in dir_ps}
        grazing = {}
        for p in ps:   # the angle of incidence beyond which ADS Phong reflects more than it receives
            f = lambda t, p=p: float(directional_albedo("phong", p, t, **qkw)[0]) - 1.0   # noqa: E731
            hi = math.pi / 2 - 1e-9
            grazing[p] = math.degrees(_bisect(f, 0.0, hi)) if f(hi) > 0 else float("nan")
        # where the sphere reflects exactly what it receives: from the quadrature, and from the closed forms
        p_unit = _bisect(lambda p: bond_albedo("phong", p, n_theta=nt, **qkw) - 1.0, 1e-3, 1.0, iters=20)
        p_unit_blinn = _bisect(lambda p: bond_albedo("blinn", p, n_theta=nt, **qkw) - 1.0, 1.0, 10.0, iters=20)
        p_unit_cf = (math.sqrt(5.0) - 1.0) / 2.0                  # p^2 + p - 1 = 0
        p_unit_blinn_cf = _bisect(lambda p: bond_albedo_closed("blinn", p) - 1.0, 1.0, 10.0, iters=60)
        A_phong_p0 = bond_albedo("phong", 1e-6, n_theta=nt, **qkw)
        closed = {m: np.array([bond_albedo_closed(m, p) for p in ps]) for m in ADS_MODELS}
        pg = np.geomspace(0.1, 1000.0, 40001)                    # normalized Blinn's a(0), Giesen's closed form
        a0g = np.array([blinn_normalized_albedo0(p) for p in pg])
        nb0_cf_max, nb0_cf_argmax = float(a0g.max()), float(pg[a0g.argmax()])
    say(f"quadrature: ADS Phong A = {quad['phong'][0]:.4f} (p = {ps[0]}) .. {quad['phong'][-1]:.5f} (p = {ps[-1]})")

    # ---- adsref: every ADS lobe, plus the Lambert sphere
    lobes = ps + [None]
    cs = icosphere_cross_section(cfg.subdivisions)
    I_ads, A_ads = {}, {}
    for m in ADS_MODELS:
        with timer("adsref renders"):
            scene, col = ads_column(lobes, m, cfg.radius_px, cfg.ssaa, cfg.subdivisions)
            I_ads[m] = render_ads(scene, col, alphas)
        A_ads[m] = albedo_from_intensities(I_ads[m], w_cc, cs)
        say(f"adsref {m}: A = " + ", ".join(f"{a:.4g}" for a in A_ads[m][:-1]) + f"; Lambert {A_ads[m][-1]:.4f}")
    A_lam_ads = float(A_ads["phong"][-1])
    I_lam_ads = I_ads["phong"][:, -1]
    A_half = {m: albedo_from_intensities(I_ads[m][::2], w_cc2, cs) for m in ADS_MODELS}

    # ---- Mitsuba references (analytic spheres), plus its Lambert sphere
    I_mi, A_mi = {}, {}
    for m in MI_MODELS:
        with timer("Mitsuba renders"):
            scene_m, params, col_m = mi_column_scene(mi, [mi_bsdf(m, p) for p in ps] + [mi_bsdf("lambert", None)],
                                                     cfg.mi_radius_px, cfg.mi_spp)
            I_mi[m], _ = render_mi(mi, scene_m, params, col_m, alphas, cfg.mi_spp)
        A_mi[m] = albedo_from_intensities(I_mi[m], w_cc)
        say(f"Mitsuba {m}: A = " + ", ".join(f"{a:.4g}" for a in A_mi[m][:-1]) + f"; Lambert {A_mi[m][-1]:.4f}")
    A_lam_mi = float(A_mi["roughconductor"][-1])
    I_lam_mi = I_mi["roughconductor"][:, -1]
    A_mi["roughplastic_over_f0"] = A_mi["roughplastic"] / F0
    A_mi["roughplastic_over_smooth"] = A_mi["roughplastic"] / A_smooth

    # ---- the same ADS lobe in adsref and in Mitsuba (adsref.mitsuba_bridge's adsphong, same mesh)
    cross_rows, cross_A, cross_err, cross_note = [], {}, float("nan"), ""
    cross_terminator = (float("nan"), float("nan"))
    with timer("adsphong cross-check"):
        try:
            sc_x, col_x = ads_column(list(cfg.cross_ps) + [None], "phong", cfg.cross_radius_px, 1,
                                     cfg.cross_subdivisions)
            sc_x_aa = dataclasses.replace(sc_x, render=dataclasses.replace(sc_x.render, ssaa=4))
            Ix_ads = np.zeros((len(alphas), col_x.n))
            Ix_mi = np.zeros((len(alphas), col_x.n))
            for j, a in enumerate(alphas):
                if a >= 180.0 - 1e-9:
                    continue
                Ix_ads[j] = col_x.intensities(render(lit(sc_x_aa, a), layers=False).rgb)
                Ix_mi[j] = col_x.intensities(render_mitsuba(lit(sc_x, a), spp=cfg.cross_spp, variant=variant,
                                                            quiet=True, seed=j).rgb)
            cs_x = icosphere_cross_section(cfg.cross_subdivisions)
            Ax_ads, Ax_mi = albedo_from_intensities(Ix_ads, w_cc, cs_x), albedo_from_intensities(Ix_mi, w_cc, cs_x)
            # beyond 135 deg the lit crescent lies on the shadow terminator, where Mitsuba's shadow rays hit the
            # polygonal sphere's own facets (the interpolated normal faces the light, the facet does not)
            front = (alphas <= CROSS_MAX_ALPHA)[:, None] & (Ix_ads > 0)
            rel = np.where(front, Ix_mi / np.where(Ix_ads > 0, Ix_ads, 1.0) - 1.0, 0.0)
            cross_err = float(np.abs(rel).max())
            j_last = int(np.nonzero(alphas < 180.0 - 1e-9)[0][-1])
            cross_terminator = (float(alphas[j_last]), float((Ix_mi[j_last] / Ix_ads[j_last] - 1.0).min()))
            for k, p in enumerate(list(cfg.cross_ps) + [None]):
                name = "Lambert" if p is None else f"ADS Phong p = {p}"
                cross_A[name] = (float(Ax_ads[k]), float(Ax_mi[k]))
                cross_rows.append([name, float(Ax_ads[k]), float(Ax_mi[k]), float(Ax_mi[k] / Ax_ads[k] - 1.0),
                                   float(np.abs(rel[:, k]).max())])
        except Exception as exc:   # a Python BSDF may fail in scalar variants (Mitsuba issue 1093)
            cross_note = f"The cross-check could not run in {variant}: {type(exc).__name__}: {exc}"
            say(cross_note)
    say(f"adsphong cross-check: max |I_mitsuba / I_adsref - 1| = {cross_err:.3g}")

    # ---- resolution convergence (ADS Phong at the highest shininess values)
    conv_rows = []
    with timer("resolution convergence"):
        cps = [p for p in cfg.convergence_ps if p in ps]
        for rpx, ssaa, sub in cfg.convergence:
            sc_c, col_c = ads_column(cps, "phong", rpx, ssaa, sub)
            t0 = perf_counter()
            Ac = albedo_from_intensities(render_ads(sc_c, col_c, alphas), w_cc, icosphere_cross_section(sub))
            sec = perf_counter() - t0
            row = [f"{rpx} px, ssaa {ssaa}, subdivisions {sub}"]
            for k, p in enumerate(cps):
                q = quad["phong"][ps.index(p)]
                row += [float(Ac[k]), float(Ac[k] / q - 1.0)]
            conv_rows.append(row + [sec])
    say("convergence: " + "; ".join(f"{r[0]}: " + ", ".join(f"{x:+.2%}" for x in r[2:-1:2]) for r in conv_rows))

    # ---- the picture strip: ADS Phong, normalized Phong, roughplastic / F0 and roughconductor at p
    with timer("picture strip"):
        sps = list(cfg.strip_ps)
        strip = {}
        for m in ("phong", "phong_normalized"):
            sc_s, _ = ads_column(sps, m, cfg.strip_radius_px, 4, cfg.subdivisions)
            strip[m] = render(lit(sc_s, STRIP_ALPHA), layers=False).rgb.astype(np.float64)
        for m in ("roughplastic", "roughconductor"):
            sc_m, params, col_m = mi_column_scene(mi, [mi_bsdf(m, p) for p in sps],
                                                  cfg.strip_radius_px, max(cfg.mi_spp, 16))
            _, img = render_mi(mi, sc_m, params, col_m, [STRIP_ALPHA], max(cfg.mi_spp, 16), keep=STRIP_ALPHA)
            strip[m] = img / F0 if m == "roughplastic" else img
        strip_col = Column(len(sps), cfg.strip_radius_px)

    # ---- headline numbers
    h: dict[str, float] = {"lambert_rho": RHO, "lambert_albedo_adsref": A_lam_ads, "lambert_albedo_mitsuba": A_lam_mi}
    inner = alphas < 150.0
    h["lambert_phase_max_rel_err_adsref"] = float(np.abs(I_lam_ads[inner] / lambert_phase(theta[inner]) - 1).max())
    h["lambert_phase_max_rel_err_mitsuba"] = float(np.abs(I_lam_mi[inner] / lambert_phase(theta[inner]) - 1).max())
    for m in ADS_MODELS:
        for i, p in enumerate(ps):
            h[f"albedo_{m}_p{p}"] = float(A_ads[m][i])
            h[f"quadrature_{m}_p{p}"] = float(quad[m][i])
        h[f"max_rel_err_vs_quadrature_{m}"] = float(np.abs(A_ads[m][:-1] / quad[m] - 1).max())
    for m in MI_MODELS + ("roughplastic_over_f0", "roughplastic_over_smooth"):
        for i, p in enumerate(ps):
            h[f"albedo_{m}_p{p}"] = float(A_mi[m][i])
    h["roughplastic_f0"] = float(F0)
    h["roughplastic_smooth_limit"] = float(A_smooth)
    h["adsphong_mitsuba_max_rel_diff"] = cross_err
    for name, (a1, a2) in cross_A.items():
        key = "lambert" if name == "Lambert" else f"phong_p{name.split('= ')[1]}"
        h[f"crosscheck_{key}_adsref"], h[f"crosscheck_{key}_mitsuba"] = a1, a2
    h["phase_rule_half_max_change"] = float(max(np.abs(A_half[m][:-1] / A_ads[m][:-1] - 1).max() for m in ADS_MODELS))
    for p in ps:
        h[f"phong_grazing_deg_p{p}"] = grazing[p]
    h["phong_p_where_albedo_is_1"] = float(p_unit)
    h["phong_p_where_albedo_is_1_closed_form"] = float(p_unit_cf)
    h["blinn_p_where_albedo_is_1"] = float(p_unit_blinn)
    h["blinn_p_where_albedo_is_1_closed_form"] = float(p_unit_blinn_cf)
    for m in ADS_MODELS:
        for i, p in enumerate(ps):
            h[f"closed_form_{m}_p{p}"] = float(closed[m][i])
        # quadrature error: the quadrature of the lobe against its closed form (module docstring)
        h[f"quadrature_error_vs_closed_form_{m}"] = float(np.abs(quad[m] / closed[m] - 1).max())
    h["blinn_normalized_albedo0_max_closed_form"] = nb0_cf_max
    h["blinn_normalized_albedo0_argmax_p_closed_form"] = nb0_cf_argmax
    # roughplastic's phase curve over roughconductor's: F(h.l) / F0 with h.l = cos(alpha/2) at every pixel
    j_fr = int(np.nonzero(alphas < 180.0 - 1e-9)[0][-1])
    rendered_a = alphas < 180.0 - 1e-9
    fr_meas = I_mi["roughplastic"][rendered_a, :-1] / (F0 * I_mi["roughconductor"][rendered_a, :-1])
    fr_pred = (fresnel_dielectric(np.cos(np.radians(alphas[rendered_a] / 2)), IOR) / F0)[:, None]
    h["roughplastic_over_roughconductor_vs_fresnel_max_rel_dev"] = float(np.abs(fr_meas / fr_pred - 1).max())
    h["roughplastic_fresnel_alpha_deg"] = float(alphas[j_fr])
    h["roughplastic_fresnel_ratio_over_f0"] = float(fr_meas[-1].mean())
    h["crosscheck_terminator_alpha_deg"], h["crosscheck_terminator_rel_diff"] = cross_terminator
    h["phong_albedo_p_to_0"] = float(A_phong_p0)
    if conv_rows:
        h["convergence_finest_rel_err"] = float(max(abs(x) for x in conv_rows[-1][2:-1:2]))

    # ---- findings
    p1, pN = ps[0], ps[-1]
    mids = [p for p in (10, 100) if p in ps and p not in (p1, pN)]
    show = [p1] + mids + [pN]

    def A(m, p):
        return h[f"albedo_{m}_p{p}"]

    def series(m, fmt="{:.3g}"):
        return ", ".join(f"{fmt.format(A(m, p))} at p = {p}" for p in show)

    p_ref = 100 if 100 in ps else pN
    dark = A("roughconductor", p_ref) / A("phong", p_ref)
    worst = max(abs(A(m, p) / h[f"quadrature_{m}_p{p}"] - 1) for m in ADS_MODELS for p in ps)
    nb0 = {p: float(directional_albedo("blinn_normalized", p, 0.0, **qkw)[0]) for p in ps}
    p_nb = max(nb0, key=nb0.get)
    h["blinn_normalized_albedo0_max"] = nb0[p_nb]
    h["blinn_normalized_albedo0_argmax_p"] = float(p_nb)
    rc_loss = 1 - A("roughconductor", p_ref)
    pr_loss = 1 - A("principled", p_ref)
    qerr = max(h[f"quadrature_error_vs_closed_form_{m}"] for m in ADS_MODELS)
    rp_f0 = [A("roughplastic_over_f0", p) for p in ps]
    a_fr, r_fr = h["roughplastic_fresnel_alpha_deg"], h["roughplastic_fresnel_ratio_over_f0"]

    def exact(m, fmt="{:.4g}"):
        return ", ".join(fmt.format(h[f"closed_form_{m}_p{p}"]) for p in show)

    findings = [
        f"**The method is exact on a Lambert sphere**: its Bond albedo is rho = {RHO} analytically; measured on the "
        f"images {A_lam_ads:.4f} (adsref, icosphere) and {A_lam_mi:.4f} (Mitsuba, analytic sphere), and the phase "
        f"curve I(alpha) is within {h['lambert_phase_max_rel_err_adsref']:.1e} (adsref) and "
        f"{h['lambert_phase_max_rel_err_mitsuba']:.1e} (Mitsuba) of the Lambert phase function below 150 deg.  The "
        f"ADS lobes measured on the images are within {worst:.2%} of quadrature of the same lobes ({len(ps)} shininess "
        "values x 4 lobes; the largest differences at the highest p, whose highlight is smallest), and the quadrature "
        f"is within {qerr:.0e} of the closed forms derived in the module docstring (quadrature error).",
        f"**ADS Phong loses energy as p grows, as 2/(p+2)**: with ks = 1 the sphere reflects, of the power it "
        f"receives, {series('phong', '{:.4g}')}; exactly A = 1/(p+1) + 1/(p+2) = (2p+3)/((p+1)(p+2)) ("
        + exact("phong") + "; derived by integrating over the normals first: a hemisphere of normals seen from a "
        "direction psi off the mirror direction gives the sky-tilt factor pi (1 + cos psi)/2), "
        "that is 2/(p+2) plus 1/((p+1)(p+2)) from near-grazing incidence, where the horizon cuts the lobe and "
        "a(theta_i) rises above 2/(p+2).  To keep "
        f"its energy a classic highlight's ks would have to grow as (p+2)/2: at p = {pN} it carries "
        f"1/{A('phong_normalized', pN) / A('phong', pN):.0f} of the normalized lobe's energy; at p = {p_ref} it "
        f"reflects {dark:.0f}x less than a perfectly reflecting microfacet surface of matched roughness.",
        f"**ADS Blinn adds energy at low p and loses it at high p, as 16/(3(p+2))**: {series('blinn')}; exactly "
        "A = 16/(3(p+2)) - 64 W(p+2)/(3 pi (p+2)(p+4)) (W(p) = integral_0^{pi/2} cos^p x dx, the Wallis integral; the "
        f"second term is what the horizon takes): " + exact("blinn") + f".  It reflects exactly what it receives "
        f"at p = {p_unit_blinn_cf:.4f}.  It is a half-vector lobe: with dw_v = 4 (h.v) dw_h its directional albedo "
        "is, for a narrow lobe, 4 cos(theta_i) times ADS Phong's 2/(p+2), falling as cos(theta_i); 4 cos(theta_i) "
        f"averages to 8/3 over the sphere, so at p = {pN} it keeps {A('blinn', pN) / A('phong', pN):.2f}x ADS "
        "Phong's energy (8/3 = 2.67 as p -> infinity).  A microfacet BRDF, D G / (4 (n.l)(n.v)), carries the "
        "1/(4 n.v) that ADS Blinn's (n.h)^p / (pi n.l) lacks; it cancels the Jacobian's 4 and the n.v, which keeps "
        "its albedo flat.",
        "**Normalized (modified) Phong conserves energy but keeps only about 2/3 of it**: "
        f"{series('phong_normalized')}; "
        f"exactly 2/3 + 2 W(p)/(3 pi (p+2)) ({exact('phong_normalized')}; 5/6 as p -> 0).  "
        "Its directional albedo is exactly 1 at normal incidence and falls as cos(theta_i): the (p+2)/(2 pi) factor "
        "normalizes the lobe about r, then the cosine of the outgoing direction takes its share.  Its energy "
        f"hardly depends on p ({min(A('phong_normalized', p) for p in ps):.3f} .. "
        f"{max(A('phong_normalized', p) for p in ps):.3f}), which is what the normalization is for.  Normalized "
        f"Blinn ((p+8)/(8 pi)) gives {series('blinn_normalized')}; exactly (p+8)/(2(p+4)) "
        f"({exact('blinn_normalized')}; towards 1/2: its albedo falls as cos^2(theta_i)).  Its directional albedo "
        "at normal incidence, (p+8)(p + 2^(-p/2))/((p+2)(p+4)) (Giesen 2009), exceeds 1 for every p > 0, by up "
        f"to {nb0_cf_max - 1:.2%} (at p = {nb0_cf_argmax:.2f}; {nb0[p_nb] - 1:.2%} at p = {p_nb} by quadrature): "
        "(p+8)/(8 pi) is an approximate normalization.",
        f"**Physical lobes at matched roughness keep more of their energy as they narrow, not less**: Mitsuba's `roughconductor` "
        f"(Fresnel 1, Beckmann alpha = sqrt(2/(p+2))) reflects {series('roughconductor')}; what it lacks is Smith "
        f"shadowing-masking (single scattering), large only when rough ({1 - A('roughconductor', p1):.0%} at "
        f"alpha = {float(beckmann_alpha(p1)):.2f}, {rc_loss:.1%} at p = {p_ref}).  The metallic `principled` (GGX, "
        f"Fresnel 1, the same alpha) reflects {series('principled')} ({pr_loss:.1%} lost at p = {p_ref}).  "
        f"`roughplastic` (a dielectric coat, F0 = {F0:.4f}) reflects "
        f"{A('roughplastic', p1):.4f} .. {A('roughplastic', pN):.4f}: {min(rp_f0):.2f} .. {max(rp_f0):.2f} x F0 "
        f"(Fresnel rises towards grazing incidence), {A('roughplastic_over_smooth', p1):.3f} .. "
        f"{A('roughplastic_over_smooth', pN):.3f} of a smooth dielectric sphere ({A_smooth:.4f}).  Every pixel "
        "sees h.l = cos(alpha/2), so its phase curve is roughconductor's times F(cos(alpha/2)) (to "
        f"{h['roughplastic_over_roughconductor_vs_fresnel_max_rel_dev']:.0e}): {r_fr:.2f} x F0 at alpha = "
        f"{a_fr:g} deg.",
        f"**Where the classic term adds energy: at grazing incidence, and overall only at very low p.**  As a BRDF "
        "the ADS lobe is ks spec / (pi cos theta_i), so its directional albedo grows without bound as theta_i -> "
        f"90 deg: it exceeds 1 beyond theta_i = {grazing[p1]:.1f} deg at p = {p1}"
        + "".join(f", {grazing[p]:.2f} deg at p = {p}" for p in mids)
        + f" and {grazing[pN]:.3f} deg at p = {pN} (quadrature; ADS Blinn alike).  Over the whole sphere ADS Phong "
        f"reflects more than it receives only for p < (sqrt(5) - 1)/2 = {p_unit_cf:.4f} (where 1/(p+1) + 1/(p+2) = 1; "
        f"A = 3/2 as p -> 0), ADS Blinn for p < {p_unit_blinn_cf:.4f} ({A('blinn', p1):.2f} at p = {p1}); the "
        f"quadrature's roots are {p_unit:.4f} and {p_unit_blinn:.4f}.",
        "**Which classic choices agree with physics.**  Agree: a lobe whose width is set by p (the match of Walter "
        "et al. 2007 is Beckmann alpha = sqrt(2/(p+2)), equal peaks); the half-vector (Blinn) lobe shape, which is "
        "what a microfacet lobe is (a distribution of h: at oblique incidence it stretches away from the mirror "
        "direction, as Blinn's does); and the (p+2)/(2 pi) normalization (energy no longer depends on p and never "
        "exceeds what arrives).  Disagree: the r-centred (Phong) lobe shape, which stays round about the mirror "
        f"direction at every angle of incidence; a ks fixed as p changes (energy falls as 1/p: {dark:.0f}x too "
        f"little at p = {p_ref}); a ks constant over angle, where a dielectric's Fresnel reflectance rises towards "
        f"grazing (roughplastic reflects {min(rp_f0):.2f} .. {max(rp_f0):.2f} x F0 over the sphere, and its phase "
        f"curve is F = {r_fr:.1f} F0 times roughconductor's at alpha = {a_fr:g} deg); ADS Blinn below "
        f"p = {p_unit_blinn_cf:.1f} and both ADS lobes near "
        "grazing incidence (more out than in: the BRDF divides by a cosine the lobe never had); normalized Phong's "
        "cos(theta_i) fall-off (about a third of the energy missing, where a Fresnel-1 Beckmann microfacet surface, "
        f"roughconductor, loses {rc_loss:.1%} at p = {p_ref} and the GGX one, principled, {pr_loss:.1%}); and "
        "(p+8)/(8 pi) Blinn, which creates a little energy at normal incidence and keeps about half overall.",
    ]
    if cross_err == cross_err:   # not NaN
        findings.insert(1, f"The same ADS Phong lobe rendered by Mitsuba (`adsphong`, adsref.mitsuba_bridge, same "
                           f"mesh) and by adsref gives the same I(alpha) within {cross_err:.2%} up to "
                           f"{CROSS_MAX_ALPHA:g} deg (beyond, the lit crescent lies on the polygonal sphere's shadow "
                           f"terminator, where Mitsuba's shadow rays hit its own facets: {cross_terminator[1]:+.1%} at "
                           f"{cross_terminator[0]:g} deg) and the same Bond albedo within "
                           f"{max(abs(r[3]) for r in cross_rows):.2%}.")

    # ---- tables
    t_ads = Table("Bond albedo A / ks of the ADS lobes: measured on the images (quadrature of the lobe)",
                  ["p"] + [LABELS[m] for m in ADS_MODELS] + ["2/(p+2)"],
                  [[str(p)] + [f"{A(m, p):.4g} ({h[f'quadrature_{m}_p{p}']:.4g})" for m in ADS_MODELS]
                   + [2 / (p + 2)] for p in ps],
                  note="Measured: adsref renders of the sphere; in parentheses the quadrature of the same lobe over "
                       "the hemisphere and the sphere (`directional_albedo`, `bond_albedo`).")
    t_err = Table("Measured / quadrature - 1", ["p"] + [LABELS[m] for m in ADS_MODELS],
                  [[str(p)] + [A(m, p) / h[f"quadrature_{m}_p{p}"] - 1 for m in ADS_MODELS] for p in ps],
                  fmt="{:+.2e}")
    t_cf = Table("Closed forms of the sphere's Bond albedo (module docstring) and the quadrature error",
                 ["p"] + [LABELS[m] for m in ADS_MODELS]
                 + [f"{LABELS[m]}: quadrature / closed form - 1" for m in ADS_MODELS],
                 [[str(p)] + [h[f"closed_form_{m}_p{p}"] for m in ADS_MODELS]
                  + [f"{h[f'quadrature_{m}_p{p}'] / h[f'closed_form_{m}_p{p}'] - 1:+.1e}" for m in ADS_MODELS]
                  for p in ps],
                 note="ADS Phong 1/(p+1) + 1/(p+2); normalized Phong 2/3 + 2 W(p)/(3 pi (p+2)); ADS Blinn "
                      "16/(3(p+2)) - 64 W(p+2)/(3 pi (p+2)(p+4)); normalized Blinn (p+8)/(2(p+4)); W the Wallis "
                      "integral.")
    t_mi = Table("Bond albedo of Mitsuba's microfacet lobes at matched roughness",
                 ["p", "Beckmann alpha", "principled roughness", LABELS["roughconductor"], LABELS["principled"],
                  LABELS["roughplastic"], LABELS["roughplastic_over_f0"], LABELS["roughplastic_over_smooth"]],
                 [[str(p), float(beckmann_alpha(p)), float(principled_roughness(p)), A("roughconductor", p),
                   A("principled", p), A("roughplastic", p), A("roughplastic_over_f0", p),
                   A("roughplastic_over_smooth", p)] for p in ps],
                 note=f"roughplastic: int_ior {IOR}, ext_ior 1, F0 = {F0:.5f}; smooth dielectric sphere "
                      f"(p -> infinity) {A_smooth:.5f}.  GGX alpha = Beckmann alpha (both peak at "
                      "D(0) = 1/(pi alpha^2), "
                      "the criterion of the Phong-Beckmann match); principled roughness = sqrt(alpha).")
    t_lam = Table(f"Method check: the Lambert sphere (rho = {RHO})",
                  ["renderer", "Bond albedo", "A / rho - 1", "max abs(I / I_Lambert - 1), alpha < 150 deg"],
                  [["adsref (icosphere)", f"{A_lam_ads:.5f}", A_lam_ads / RHO - 1, h["lambert_phase_max_rel_err_adsref"]],
                   ["Mitsuba (analytic sphere)", f"{A_lam_mi:.5f}", A_lam_mi / RHO - 1,
                    h["lambert_phase_max_rel_err_mitsuba"]]],
                  fmt="{:+.2e}")
    t_graz = Table("Directional albedo of ADS Phong (quadrature): where it exceeds 1",
                   ["p", "a(0)", "a(60 deg)", "a(85 deg)", "a(89 deg)", "a > 1 beyond theta_i (deg)",
                    "that is, within ... deg of grazing"],
                   [[str(p)] + [float(directional_albedo("phong", p, math.radians(t), **qkw)[0]) for t in (0, 60, 85, 89)]
                    + [f"{grazing[p]:.4f}", 90.0 - grazing[p]] for p in ps],
                   note="a(0) = 2/(p+2) for every p > 0 (at normal incidence the lobe about r = n lies inside the "
                        "hemisphere); a = 1 is energy conservation.")
    conv_cols = ["resolution"]
    for p in [p for p in cfg.convergence_ps if p in ps]:
        conv_cols += [f"A, p = {p}", f"vs quadrature, p = {p}"]
    t_conv = Table("Resolution convergence: ADS Phong measured at several image sizes and meshes",
                   conv_cols + ["seconds"], conv_rows,
                   note=f"Every row uses the same {cfg.n_alpha + 1} phase angles.  The main run: {cfg.radius_px} px, "
                        f"ssaa {cfg.ssaa}, subdivisions {cfg.subdivisions}.")
    t_half = Table("Phase-angle rule: every other angle (nested Clenshaw-Curtis) against all",
                   ["lobe", f"max abs(A_{cfg.n_alpha // 2} / A_{cfg.n_alpha} - 1) over p"],
                   [[LABELS[m], float(np.abs(A_half[m][:-1] / A_ads[m][:-1] - 1).max())] for m in ADS_MODELS],
                   fmt="{:.2e}")
    t_cross = Table("The same ADS lobe in adsref and in Mitsuba (`adsphong`)",
                    ["sphere", "A adsref", "A Mitsuba", "A ratio - 1", "max abs(I ratio - 1) over alpha"], cross_rows,
                    note=cross_note or f"{cfg.cross_radius_px} px radius, icosphere subdivisions "
                                       f"{cfg.cross_subdivisions}, Mitsuba {cfg.cross_spp} spp (multijitter), adsref "
                                       f"ssaa 4; I ratios up to alpha = {CROSS_MAX_ALPHA:g} deg (beyond, Mitsuba's shadow "
                                       "rays meet the mesh's shadow terminator: "
                                       f"{cross_terminator[1]:+.1%} at {cross_terminator[0]:g} deg).")

    # ---- figures
    plt = pyplot()
    colors = {"phong": "C3", "blinn": "C1", "phong_normalized": "C0", "blinn_normalized": "C9",
              "roughconductor": "k", "principled": "C2", "roughplastic_over_f0": "C4", "roughplastic_over_smooth": "C5"}
    fig1, ax = plt.subplots(figsize=(7.5, 5.0))
    pf = np.geomspace(min(ps), max(ps), 200)
    for m in ADS_MODELS:
        ax.plot(ps, [A(m, p) for p in ps], "o", color=colors[m], label=f"{LABELS[m]} (adsref)")
        ax.plot(ps, quad[m], "-", color=colors[m], lw=0.8, alpha=0.7)
    for m in ("roughconductor", "principled", "roughplastic_over_f0", "roughplastic_over_smooth"):
        ax.plot(ps, [A(m, p) for p in ps], "s--", color=colors[m], ms=4, lw=0.8, label=f"{LABELS[m]} (Mitsuba)")
    ax.plot(pf, 2 / (pf + 2), ":", color="0.4", label="2/(p+2)")
    ax.plot(pf, 16 / (3 * (pf + 2)), "-.", color="0.6", lw=0.8, label="16/(3(p+2))")
    ax.axhline(1.0, color="0.6", lw=0.8)
    ax.axhline(2 / 3, color="0.8", lw=0.8, ls="--")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("shininess p (Mitsuba: roughness matched to p)")
    ax.set_ylabel("Bond albedo A / ks (reflected / received)")
    ax.set_title("Energy of the specular lobes (lines: quadrature of the ADS lobes)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7, loc="lower left", ncol=2)
    fig1.tight_layout()

    cps_show = [p for p in (1, 10, 100, 1000) if p in ps]
    fig2, axs = plt.subplots(1, len(cps_show), figsize=(3.4 * len(cps_show), 3.6), sharey=True, squeeze=False)
    mirror = math.pi / 4          # I of a perfect mirror sphere: E R^2 / 4
    rendered = alphas < 180.0 - 1e-9          # I(180) = 0 is not drawn on the log axis
    al = alphas[rendered]
    for a_, p in zip(axs[0], cps_show):
        i = ps.index(p)
        for m in ADS_MODELS:
            a_.plot(al, I_ads[m][rendered, i] / mirror, "o-", ms=2.5, lw=1, color=colors[m], label=LABELS[m])
        for m in ("roughconductor", "principled"):
            a_.plot(al, I_mi[m][rendered, i] / mirror, "s--", ms=2.5, lw=1, color=colors[m], label=LABELS[m])
        a_.plot(al, I_mi["roughplastic"][rendered, i] / mirror / F0, "^--", ms=2.5, lw=1,
                color=colors["roughplastic_over_f0"], label=LABELS["roughplastic_over_f0"])
        a_.set_yscale("log")
        a_.set_ylim(3e-4, 30)
        a_.set_xlim(0, 180)
        a_.set_title(f"p = {p}")
        a_.set_xlabel("phase angle alpha (deg)")
        a_.grid(True, which="both", alpha=0.3)
    axs[0][0].set_ylabel("I(alpha) / (E R^2 / 4)  (1: mirror sphere)")
    handles, labels = axs[0][0].get_legend_handles_labels()
    fig2.legend(handles, labels, fontsize=7, loc="lower center", ncol=len(labels))
    fig2.tight_layout(rect=(0, 0.08, 1, 1))

    fig3, axs3 = plt.subplots(1, 2, figsize=(10, 3.8))
    for j, m in enumerate(("phong", "phong_normalized")):
        for p in dir_ps:
            axs3[j].plot(np.degrees(th_grid), dir_alb[(m, p)], label=f"p = {p}")
            axs3[j].plot(np.degrees(th_grid), dir_alb[(m.replace("phong", "blinn"), p)], ":",
                         color=axs3[j].lines[-1].get_color(), lw=1)
        axs3[j].axhline(1.0, color="0.5", lw=0.8)
        axs3[j].set_yscale("log")
        axs3[j].set_xlabel("angle of incidence theta_i (deg)")
        axs3[j].set_title(f"{LABELS[m]} (solid), {LABELS[m.replace('phong', 'blinn')]} (dotted)")
        axs3[j].grid(True, which="both", alpha=0.3)
    axs3[0].set_ylim(1e-3, 30)
    axs3[1].set_ylim(0.05, 2)
    axs3[0].set_ylabel("directional albedo a(theta_i)")
    axs3[0].legend(fontsize=7)
    fig3.tight_layout()

    fig4 = _strip_figure(plt, strip, strip_col, sps, h, F0)

    # ---- write-up
    setup = (
        f"One directional light (ADS intensity 1; Mitsuba `directional`, irradiance pi), an orthographic camera "
        f"on +z, unit spheres in a column along y ({SPACING} radii apart, so that none shadows or hides another "
        f"for a light in the xz-plane), phase angles alpha = 0, {180 / cfg.n_alpha:g}, ..., 180 deg "
        f"(Clenshaw-Curtis in cos alpha, {cfg.n_alpha + 1} nodes; I(180) = 0 is not rendered).  "
        f"Shininess p = {', '.join(map(str, ps))}; ka = kd = 0, ks = 1 for the lobes, kd = {RHO} for the Lambert sphere.\n\n"
        f"adsref: Phong shading, icosphere subdivisions {cfg.subdivisions} ({20 * 4 ** cfg.subdivisions} triangles), "
        f"{cfg.radius_px} px sphere radius, ssaa {cfg.ssaa} (box filter); intercepted power E S/4 (S the mesh "
        f"area, {cs / math.pi:.6f} pi R^2).  Mitsuba {variant}: analytic `sphere` shapes, `direct` integrator "
        f"(emitter_samples 1, bsdf_samples 0), box rfilter, multijitter {cfg.mi_spp} spp, {cfg.mi_radius_px} px radius; "
        "RGB variant, grey inputs (the RGB-multiplication caveat of anchors section 3.7 does not arise).\n\n"
        "Bond albedo A = 2 pi sum_j w_j I(alpha_j) / (E pi R^2) with I = sum of pixel radiance x pixel area.  "
        "Roughness matching: Beckmann alpha = sqrt(2/(p+2)) (Walter et al. 2007, eq. 33, for the half-vector "
        "lobe (n.h)^p: equal peaks, D(0) = 1/(pi alpha^2) = (p+2)/(2 pi)); GGX alpha the same (GGX's peak is also "
        "1/(pi alpha^2)), principled roughness = sqrt(alpha).  roughplastic is a dielectric "
        f"coat (int_ior {IOR}, ext_ior 1, diffuse_reflectance 0): its energy is shown as is, over F0 = {F0:.4f} "
        f"and over its p -> infinity limit {A_smooth:.4f} (a smooth dielectric sphere).  The match is to the Blinn "
        "lobe: near normal incidence the reflection-vector lobe (r.v)^p is about as narrow as (n.h)^(4p), so at "
        "the same p the microfacet highlights are about twice as wide as ADS Phong's (the energies barely depend "
        "on it)."
    )
    sections = [
        Section("Method check: the Lambert sphere",
                "A Lambert sphere reflects rho of what it intercepts; its phase curve is the Lambert phase function. "
                "Both renderers reproduce both, which validates the images-to-energy pipeline (pixel area, phase "
                "rule, E = pi I).", [t_lam]),
        Section("Energy against shininess",
                "Each point is a Bond albedo measured on the rendered images; the lines are quadrature of the same "
                "ADS lobe.  ADS Phong and Blinn fall like 1/p; the normalized lobes and the microfacet BSDFs stay "
                "near constant.", [t_ads, t_err, t_cf, t_mi], [Figure("specular_energy.png",
                "Bond albedo (energy reflected / received) against shininess for every lobe, log axes.", fig1)]),
        Section("Phase curves",
                "I(alpha), the sphere's radiant intensity towards the camera, relative to a perfect mirror sphere "
                "(E R^2 / 4 at every alpha).  With a narrow lobe the highlight sits where the normal bisects light and "
                "view, at the angle of incidence theta_i = alpha / 2, so I(alpha) follows the directional albedo "
                "a(alpha / 2): flat for ADS Phong and for the Fresnel-1 microfacet lobes (a mirror ball, at a level "
                "set by the lobe's energy), falling as cos(alpha / 2) for ADS Blinn and normalized Phong and as "
                "cos^2(alpha / 2) for normalized Blinn, rising towards grazing for roughplastic (Fresnel: h.l = "
                "cos(alpha / 2) at every pixel, so its curve is roughconductor's times F(cos(alpha / 2))).", [],
                [Figure("specular_phase.png", "I(alpha) / (E R^2/4) for p = " + ", ".join(map(str, cps_show))
                        + " (adsref: ADS lobes; Mitsuba: microfacet lobes).", fig2)]),
        Section("Where the classic term adds energy",
                "As a BRDF the ADS specular term is ks spec / (pi cos theta_i): the cosine it leaves out makes the "
                "directional albedo grow without bound at grazing incidence.  Normalized Phong's albedo is 1 at "
                f"normal incidence and never above.  Over the sphere these grazing excesses are small: ADS Phong's "
                f"total exceeds 1 only for p < {p_unit_cf:.3f}, ADS Blinn's for p < {p_unit_blinn_cf:.3f} (closed "
                "forms).", [t_graz],
                [Figure("specular_directional_albedo.png", "Directional albedo a(theta_i) of the ADS and normalized "
                        "lobes (quadrature), log scale; 1 is energy conservation.", fig3)]),
        Section("Pictures",
                f"Spheres at alpha = {STRIP_ALPHA:g} deg, one exposure for all (linear radiance, sRGB-encoded, clipped "
                "at 1), and the same images blurred (as seen from far away, Gaussian sigma = R/2), where only the "
                "energy is left.", [],
                [Figure("specular_strip.png", "ADS Phong, normalized Phong, roughplastic / F0 and roughconductor "
                        "(F = 1) at matched roughness (Beckmann alpha = sqrt(2/(p+2))), same exposure, the sphere's "
                        "outline drawn in grey; A = the Bond albedo measured in this study.", fig4)]),
        Section("Convergence and cross-checks",
                "The image sums converge with resolution and mesh density (the highest p has the smallest highlight), "
                "and the phase-angle rule with half the angles changes the albedos by little.  The ADS lobe "
                "rendered by Mitsuba through adsref.mitsuba_bridge (`adsphong`) and by adsref agree.",
                [t_conv, t_half, t_cross]),
    ]
    arrays = {f"I_{m}": I_ads[m] for m in ADS_MODELS}
    arrays.update({f"I_mitsuba_{m}": I_mi[m] for m in MI_MODELS})
    arrays["alpha_deg"] = alphas
    arrays["shininess"] = np.asarray(ps, dtype=np.float64)
    arrays.update({f"strip_{m}": v.astype(np.float32) for m, v in strip.items()})
    return Study(name="specular", title="Specular energy: the ADS Phong and Blinn lobes against energy-conserving lobes",
                 setup=setup, findings=findings, headline=h, sections=sections, timings=timer.seconds, arrays=arrays)


def _strip_figure(plt, strip: dict, col: Column, sps, h, F0):
    """Rows: lobes; columns: p, each as the image and blurred ('from afar'), one exposure."""
    from matplotlib.patches import Circle
    from scipy.ndimage import gaussian_filter

    from adsref.materials.colors import linear_to_srgb

    rows = [("phong", "ADS Phong"), ("phong_normalized", "normalized Phong"),
            ("roughplastic", "roughplastic / F0"), ("roughconductor", "roughconductor (F = 1)")]
    b = col.band
    fig, axs = plt.subplots(len(rows), 2 * len(sps), figsize=(1.6 * 2 * len(sps), 1.75 * len(rows)), squeeze=False)
    for r, (m, label) in enumerate(rows):
        img = strip[m][..., 0]
        for c, p in enumerate(sps):
            cell = img[c * b:(c + 1) * b]
            far = gaussian_filter(cell, sigma=col.radius_px / 2, mode="constant")
            key = {"phong": "phong", "phong_normalized": "phong_normalized", "roughplastic": "roughplastic_over_f0",
                   "roughconductor": "roughconductor"}[m]
            A = h.get(f"albedo_{key}_p{p}", float("nan"))
            for j, (im, tag) in enumerate(((cell, f"p = {p}"), (far, "from afar"))):
                a_ = axs[r][2 * c + j]
                a_.imshow(linear_to_srgb(np.clip(im, 0, 1)), cmap="gray", vmin=0, vmax=1, interpolation="nearest")
                if j == 0:
                    a_.add_patch(Circle(((b - 1) / 2, (b - 1) / 2), col.radius_px, fill=False, ec="0.35", lw=0.6))
                a_.set_xticks([])
                a_.set_yticks([])
                if r == 0:
                    a_.set_title(tag, fontsize=8)
                if j == 0:
                    a_.set_xlabel(f"A = {A:.3g}", fontsize=7)
            if c == 0:
                axs[r][0].set_ylabel(label, fontsize=7)
    fig.tight_layout()
    return fig
