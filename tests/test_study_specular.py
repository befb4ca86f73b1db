"""The specular-energy study's headline numbers, re-derived independently of the study's code.

Bond albedo of a sphere (the fraction of the intercepted power it reflects), derived here from scratch.
A unit sphere under a directional light of ADS intensity I has irradiance E = pi I (SPEC section 7) and
intercepts E pi R^2.  The lit hemisphere has points at every angle of incidence theta in [0, pi/2]; the
ring between theta and theta + d theta has area dS = 2 pi R^2 sin(theta) d theta.  A point there sends
the ADS radiance L(v) = ks I S(v) towards every visible direction v (n.v > 0); the power it reflects per
unit area is the integral of L(v) (n.v) over that hemisphere, ks I J(theta) with

    J(theta) = integral_{n.v > 0} S(v) (n.v) dw_v.

Summing the rings, P = ks I 2 pi R^2 integral_0^{pi/2} J(theta) sin(theta) d theta, and

    A = P / (pi I pi R^2) = (2 / pi) ks integral_0^{pi/2} J(theta) sin(theta) d theta.              (1)

Check: Lambert, S = (kd/ks) cos(theta) (ADS kd I max(n.l, 0)): J = kd pi cos(theta), A = 2 kd int cos sin = kd.
By the sphere's symmetry the same A is (1/pi^2) integral_H integral_H S (n.v) dw_l dw_v with the normal n held
fixed and l, v over its hemisphere H.

ADS Phong: S = max(r.v, 0)^p with r the mirror direction of l, n.r = cos(theta).  Write v about r:
v = cos(psi) r + sin(psi) (cos(beta) t + sin(beta) b), t the unit vector in the plane of incidence
orthogonal to r with n.t = sin(theta), b the unit normal of the plane of incidence (n.b = r.b = t.b = 0);
dw = sin(psi) d psi d beta.
Then r.v = cos(psi) (the lobe lives on psi < pi/2) and n.v = a + c cos(beta) with a = cos(psi) cos(theta),
c = sin(psi) sin(theta).  The beta integral of max(a + c cos(beta), 0) is exact:

    G(a, c) = 2 pi max(a, 0)                                   if c <= |a|,
            = 2 (a arccos(-a/c) + sqrt(c^2 - a^2))             otherwise (the part cos(beta) > -a/c),

so J(theta) = integral_0^{pi/2} cos(psi)^p sin(psi) G dpsi, a 1-D integral with one kink (c = |a|, at
psi = pi/2 - theta), done here by Gauss-Legendre on each side of the kink.  Normalized Phong multiplies S
by (p + 2)/2 cos(theta) (adsref.shaders.ads.phong_normalized_specular), so J_norm = (p + 2)/2 cos(theta) J.
The directional albedo of a flat surface (what it reflects of what arrives at theta) is a = J / (pi cos theta).

Closed forms (derived by hand here; they are the expected values):

- Phong (sky-tilt / form-factor argument): in (1) integrate theta and beta first at fixed psi.  The integrand
  (a + c cos beta)+ is (n.v)+ for a normal n at polar angle theta, azimuth beta about a pole r and v at psi
  from the pole, so the (theta, beta) integral is integral_{n.r > 0} (n.v)+ dw_n = pi (1 + cos psi)/2 (the
  cosine-weighted solid angle of a hemispherical sky seen from a plane tilted by psi: the isotropic-sky tilt
  factor, Liu & Jordan 1963).  A_Phong = integral_0^{pi/2} cos^p psi sin psi (1 + cos psi) d psi
  = 1/(p+1) + 1/(p+2), 3/2 as p -> 0, and A = 1 where p^2 + p - 1 = 0: p = (sqrt(5) - 1)/2.
  Normalized Phong: the extra (p+2)/2 (n.r) makes the (theta, beta) integral integral_{n.r > 0} (n.r)(n.v)+ dw_n
  = (2/3)(sin psi + (pi - psi) cos psi) (the Lambert phase function's two-cosine integral, Russell 1916), and
  by parts with W(p + 2) = (p + 1)/(p + 2) W(p), A_norm = 2/3 + 2 W(p)/(3 pi (p + 2)), W(p) = integral_0^{pi/2}
  cos^p x dx = B(1/2, (p+1)/2)/2 (Wallis; DLMF 5.12.2).
- Blinn (half vector): at fixed l, dw_v = 4 (h.l) dw_h (Torrance & Sparrow 1967).  At fixed h, at angle t from
  n, project l onto the plane normal to h, q = (x, y) in the unit disc, (h.l) dw_l = dx dy, v = (h.l) h - q; with
  x along n's projection n.l = z cos t + x sin t, n.v = z cos t - x sin t, z = sqrt(1 - x^2 - y^2), both > 0
  iff |x| < X = sqrt(1 - y^2) cos t.  Normalized Blinn, (p+8)/8 (n.h)^p (n.l)(n.v): (n.l)(n.v) = X^2 - x^2,
  4 integral dy integral (X^2 - x^2) dx = 2 pi cos^3 t, so A_nBlinn = (p + 8)/(2 (p + 4)).  ADS Blinn,
  (n.h)^p (n.v): 4 integral dy integral z cos t dx = (16/3) cos t (pi/2 - t + sin t cos t), so A_Blinn =
  16/(3(p+2)) - 64 W(p+2)/(3 pi (p+2)(p+4)).
- Normalized Blinn at normal incidence: l = n, h = normalize(n + v) at nu/2 from n for v at polar angle nu, so
  a(0) = (p+8)/(8 pi) 2 pi integral_0^{pi/2} cos^p(nu/2) cos nu sin nu d nu = (p+8)(p + 2^(-p/2))/((p+2)(p+4))
  (substitute nu = 2t; Giesen 2009, "Normalized Blinn-Phong").  ADS Blinn's is 8/(p+8) of it.

Independent quadratures (second checks of the closed forms): the Phong integral above; for Blinn, (1) in the
half-vector frame, A = (2/pi) integral_0^{pi/2} cos^p t sin t K(t) dt with K(t) = integral 4 (h.l) (n.v) dw_l
over l about h (polar u, azimuth phi): n.l = a + c cos phi, n.v = a - c cos phi (a = cos u cos t, c = sin u
sin t); both are positive on |cos phi| < a/c, whose phi-measure is 2 pi - 4 arccos(min(1, a/c)) and on which
integral cos^2 phi = pi - 2 phi0 - sin(2 phi0) (phi0 = arccos(min(1, a/c))); Gauss-Legendre in u split at the
kink u = pi/2 - t.

Microfacet references (Mitsuba 3 roughconductor / principled at F = 1, roughplastic with the dielectric Fresnel
F(h.l)): f = F D G1(l) G1(v) / (4 (n.l)(n.v)) (Walter et al. 2007; G1 = Mitsuba's microfacet.h: Beckmann with
Walter et al.'s rational approximation (3.535 a + 2.181 a^2)/(1 + 2.276 a + 2.577 a^2), 1 for a >= 1.6,
a = 1/(alpha tan); GGX 2/(1 + sqrt(1 + alpha^2 tan^2))).  A = (1/pi) int int f (n.l)(n.v) dw_l dw_v
= (1/pi) int D(h) dw_h int F G1 G1 dx dy over the same disc region (the projection above), and D(h) dw_h =
dP / cos t with P the distribution's CDF of cos t-weighted normals (Beckmann tan^2 t = -alpha^2 ln(1 - P),
GGX tan^2 t = alpha^2 P/(1 - P)): Gauss-Legendre in P, in y = sin(eta) and in x = X s.  With F = G1 = 1 it gives
exactly 1 (the projected disc region has area pi cos t).

Tolerances reflect the quick run (observed errors in brackets where they set them): 9 phase angles
(Clenshaw-Curtis in cos alpha: about 0.5% at p = 100), 40 px sphere radius, ssaa 2, icosphere subdivisions 4;
Mitsuba scalar_rgb at 24 px and 8 spp.
"""

from __future__ import annotations

import json
import math
import re

import numpy as np
import pytest
from scipy.optimize import brentq, minimize_scalar

from adsref.studies import run_study
from adsref.studies.specular.theory import bond_albedo, directional_albedo

RHO = 0.8
IOR = 1.49
N_GL = 200
_x, _w = np.polynomial.legendre.leggauss(N_GL)
ADS = ("phong", "phong_normalized", "blinn", "blinn_normalized")


def _gl(lo, hi, x=_x, w=_w):
    """Gauss-Legendre nodes and weights on [lo, hi] (arrays broadcast: lo, hi of shape (T, 1))."""
    return (hi - lo) / 2 * x + (hi + lo) / 2, (hi - lo) / 2 * w


def beta_integral(a, c):
    """G(a, c) = integral_0^{2 pi} max(a + c cos(beta), 0) d beta (see the module docstring), c >= 0."""
    with np.errstate(divide="ignore", invalid="ignore"):
        part = 2 * (a * np.arccos(np.clip(-a / c, -1, 1)) + np.sqrt(np.maximum(c * c - a * a, 0)))
    return np.where(c <= np.abs(a), 2 * np.pi * np.maximum(a, 0), part)


def phong_J(theta, p):
    """J(theta) = integral over the visible hemisphere of max(r.v, 0)^p (n.v) dw (see the module docstring)."""
    th = np.atleast_1d(np.asarray(theta, dtype=np.float64))[:, None]
    kink = np.pi / 2 - th
    total = np.zeros(th.shape[0])
    for lo, hi in ((0.0 * th, kink), (kink, 0.0 * th + np.pi / 2)):
        psi, w = _gl(lo, hi)
        G = beta_integral(np.cos(psi) * np.cos(th), np.sin(psi) * np.sin(th))
        total += np.sum(w * np.cos(psi) ** p * np.sin(psi) * G, axis=1)
    return total


def sphere_albedo(p, normalized=False):
    """A = (2/pi) integral_0^{pi/2} J sin(theta) d theta, Gauss-Legendre in theta."""
    th, w = _gl(0.0, np.pi / 2)
    J = phong_J(th, p)
    if normalized:
        J = J * (p + 2) / 2 * np.cos(th)
    return float(2 / np.pi * np.sum(w * J * np.sin(th)))


def blinn_sphere_albedo(p, normalized=False):
    """A of the ADS / normalized Blinn sphere by quadrature in the half-vector frame (module docstring)."""
    t = _gl(0.0, np.pi / 2)[0][:, None]
    wt = _gl(0.0, np.pi / 2)[1]
    K = np.zeros(N_GL)
    for lo, hi in ((0.0 * t, np.pi / 2 - t), (np.pi / 2 - t, 0.0 * t + np.pi / 2)):
        u, wu = _gl(lo, hi)
        a, c = np.cos(u) * np.cos(t), np.sin(u) * np.sin(t)
        phi0 = np.arccos(np.clip(a / np.maximum(c, 1e-300), -1, 1))      # 0 where c <= a (no clipping)
        measure = 2 * np.pi - 4 * phi0
        cos2 = np.pi - 2 * phi0 - np.sin(2 * phi0)
        g = a * a * measure - c * c * cos2 if normalized else a * measure   # (n.l)(n.v) or n.v, over phi
        K += np.sum(wu * 4 * np.cos(u) * np.sin(u) * g, axis=1)
    A = 2 / np.pi * float(np.sum(wt * np.cos(t[:, 0]) ** p * np.sin(t[:, 0]) * K))
    return A * (p + 8) / 8 if normalized else A


def wallis(p):
    """W(p) = integral_0^{pi/2} cos^p x dx = B(1/2, (p+1)/2) / 2 (DLMF 5.12.2)."""
    return 0.5 * math.exp(math.lgamma(0.5) + math.lgamma((p + 1) / 2) - math.lgamma(p / 2 + 1))


CLOSED = {   # the sphere's Bond albedo, derived in the module docstring
    "phong": lambda p: 1 / (p + 1) + 1 / (p + 2),
    "phong_normalized": lambda p: 2 / 3 + 2 * wallis(p) / (3 * np.pi * (p + 2)),
    "blinn": lambda p: 16 / (3 * (p + 2)) - 64 * wallis(p + 2) / (3 * np.pi * (p + 2) * (p + 4)),
    "blinn_normalized": lambda p: (p + 8) / (2 * (p + 4)),
}


def giesen_a0(p):
    """Normalized Blinn at normal incidence: (p+8)(p + 2^(-p/2)) / ((p+2)(p+4)) (module docstring; Giesen 2009)."""
    return (p + 8) * (p + 2.0 ** (-p / 2)) / ((p + 2) * (p + 4))


def fresnel(cos_i, n):
    """Unpolarized Fresnel reflectance of a smooth dielectric (Born & Wolf): the mean of R_s and R_p."""
    sin_t = np.sqrt(1 - cos_i ** 2) / n
    cos_t = np.sqrt(1 - sin_t ** 2)
    rs = ((cos_i - n * cos_t) / (cos_i + n * cos_t)) ** 2
    rp = ((cos_t - n * cos_i) / (cos_t + n * cos_i)) ** 2
    return (rs + rp) / 2


def microfacet_albedo(p, dist, ior=None, no_masking=False, n=(96, 48, 48)):
    """Bond albedo of a single-scattering microfacet sphere at alpha = sqrt(2/(p+2)) (module docstring)."""
    alpha = math.sqrt(2 / (p + 2))
    P, wP = _gl(0.0, 1.0, *np.polynomial.legendre.leggauss(n[0]))
    tan_t = alpha * np.sqrt(-np.log1p(-P) if dist == "beckmann" else P / (1 - P))
    t = np.arctan(tan_t)[:, None, None]
    eta, we = _gl(0.0, np.pi / 2, *np.polynomial.legendre.leggauss(n[1]))     # y = sin(eta), y >= 0 (even)
    s, ws = _gl(0.0, 1.0, *np.polynomial.legendre.leggauss(n[2]))            # x = X s, x >= 0 (l <-> v)
    eta, s = eta[None, :, None], s[None, None, :]
    y, X = np.sin(eta), np.cos(eta) * np.cos(t)
    x = X * s
    z = np.sqrt(np.maximum(1 - x * x - y * y, 0))                            # h.l = h.v
    jac = np.cos(eta) * X                                                    # dx dy = X ds cos(eta) d eta

    def g1(cos_v):
        tan2 = (1 - cos_v ** 2) / cos_v ** 2
        if dist == "beckmann":
            a = 1 / (alpha * np.sqrt(tan2))
            return np.where(a >= 1.6, 1.0, (3.535 * a + 2.181 * a * a) / (1 + 2.276 * a + 2.577 * a * a))
        return 2 / (1 + np.sqrt(1 + alpha * alpha * tan2))

    g = np.ones_like(x) if no_masking else g1(z * np.cos(t) + x * np.sin(t)) * g1(z * np.cos(t) - x * np.sin(t))
    if ior is not None:
        g = g * fresnel(z, ior)
    Q = 4 * np.einsum("ies,e,s->i", g * jac, we, ws)
    return float(np.sum(wP * Q / np.cos(t[:, 0, 0])) / np.pi)


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    out = tmp_path_factory.mktemp("specular")
    return run_study("specular", out, quick=True, variant="scalar_rgb"), out


def test_quadrature_itself():
    """The test's own integrals reproduce what is known in closed form (derived in the module docstring)."""
    # p -> 0 with the lobe still cut at r.v = 0: J = integral over {r.v > 0, n.v > 0} of n.v, which at normal
    # incidence is pi (the whole hemisphere): a(0) = 1
    assert phong_J(0.0, 1e-12)[0] == pytest.approx(np.pi, rel=1e-9)
    # a lobe well inside the hemisphere: J = 2 pi cos(theta) / (p + 2) exactly (integral of (r.v)^p v about r)
    assert phong_J(0.3, 50.0)[0] == pytest.approx(2 * np.pi * np.cos(0.3) / 52, rel=1e-9)
    # modified Phong reflects exactly all of it at normal incidence (Lafortune & Willems 1994)
    assert (12 / 2) * phong_J(0.0, 10.0)[0] / np.pi == pytest.approx(1.0, rel=1e-9)
    # the sky-tilt factor: integral over the hemisphere n.r > 0 of (n.v)+ = pi (1 + cos psi) / 2
    th, w = _gl(0.0, np.pi / 2)
    for psi in (0.2, 0.9, 1.4):
        tilt = np.sum(w * np.sin(th) * beta_integral(np.cos(psi) * np.cos(th), np.sin(psi) * np.sin(th)))
        assert tilt == pytest.approx(np.pi * (1 + np.cos(psi)) / 2, rel=5e-7)           # [1.1e-7: a kink in theta]
    # the sphere against the closed forms [1.4e-8 at p = 0.5, below 1e-11 elsewhere]
    for p in (1e-9, 0.5, 1, 2, 10, 100, 1000):
        assert sphere_albedo(p) == pytest.approx(CLOSED["phong"](p), rel=5e-8)
        assert sphere_albedo(p, normalized=True) == pytest.approx(CLOSED["phong_normalized"](p), rel=5e-8)
    # the Blinn lobes, half-vector frame [ADS 1.4e-8 at p = 0.5; normalized 6.5e-13]
    for p in (0.5, 1, 2.79, 10, 100, 1000):
        assert blinn_sphere_albedo(p) == pytest.approx(CLOSED["blinn"](p), rel=5e-8)
        assert blinn_sphere_albedo(p, normalized=True) == pytest.approx(CLOSED["blinn_normalized"](p), rel=3e-12)
    assert CLOSED["phong"](1e-12) == pytest.approx(1.5)
    assert CLOSED["phong_normalized"](1e-12) == pytest.approx(5 / 6)
    # Giesen's a(0), by quadrature of a(0) = (p+8)/4 integral_0^{pi/2} cos^p(nu/2) cos(nu) sin(nu) d nu over v
    nu, wn = _gl(0.0, np.pi / 2)
    for p in (0.5, 1, 10, 100):
        a0 = (p + 8) / 4 * np.sum(wn * np.cos(nu / 2) ** p * np.cos(nu) * np.sin(nu))
        assert a0 == pytest.approx(giesen_a0(p), rel=3e-14)                             # [6e-15]
    # the microfacet quadrature without masking conserves energy exactly, and is converged with masking
    for dist in ("beckmann", "ggx"):
        assert microfacet_albedo(10, dist, no_masking=True) == pytest.approx(1.0, rel=1e-14)      # [4e-16]
        for p in (1, 100):
            assert microfacet_albedo(p, dist) == pytest.approx(microfacet_albedo(p, dist, n=(192, 96, 96)),
                                                               rel=2e-5)                # [3e-6]


def test_lambert_sphere_albedo_is_rho(study):
    """The method's check: a Lambert sphere reflects exactly rho (analytic), measured on both renderers' images."""
    h = study[0].headline
    assert h["lambert_albedo_adsref"] == pytest.approx(RHO, rel=5e-4)          # [1.7e-4]
    assert h["lambert_albedo_mitsuba"] == pytest.approx(RHO, rel=2e-4)         # [5.9e-5; llvm_ad_rgb 3.8e-5]
    # and its phase curve is the Lambert phase function, to the quick run's pixel size
    assert h["lambert_phase_max_rel_err_adsref"] < 5e-3                        # [1.6e-3]
    assert h["lambert_phase_max_rel_err_mitsuba"] < 5e-3                       # [1.4e-3; llvm_ad_rgb 4.1e-3]


@pytest.mark.parametrize("model,tol", [("phong", 5e-3), ("phong_normalized", 1e-2), ("blinn", 1e-2),
                                       ("blinn_normalized", 1e-2)])            # [1.6e-3, 5.1e-3, 4.9e-3, 4.6e-3]
def test_ads_albedo_against_closed_form(study, model, tol):
    """Measured on the images, and the study's own quadrature, against the closed forms (module docstring)."""
    h = study[0].headline
    for p in (1, 10, 100):
        assert h[f"albedo_{model}_p{p}"] == pytest.approx(CLOSED[model](p), rel=tol)
        assert h[f"quadrature_{model}_p{p}"] == pytest.approx(CLOSED[model](p), rel=2e-5)      # [5e-6]
        assert h[f"closed_form_{model}_p{p}"] == pytest.approx(CLOSED[model](p), rel=1e-12)
    assert h[f"quadrature_error_vs_closed_form_{model}"] < 2e-5


def test_directional_albedo_at_normal_incidence():
    """The study's quadrature of a(0): ADS Phong 2/(p+2) for every p > 0 (the lobe about r = n lies in the
    hemisphere), ADS Blinn 8 (p + 2^(-p/2)) / ((p+2)(p+4)) and normalized Blinn Giesen's a(0)."""
    for p in (0.5, 1, 10, 100):
        assert directional_albedo("phong", p, 0.0)[0] == pytest.approx(2 / (p + 2), rel=3e-11)    # [6e-12]
        assert directional_albedo("blinn", p, 0.0)[0] == pytest.approx(8 / (p + 8) * giesen_a0(p), rel=2e-4)
        assert directional_albedo("blinn_normalized", p, 0.0)[0] == pytest.approx(giesen_a0(p), rel=2e-4)  # [7e-5]
    # the Phong lobes' psi range ends at the r.v = 0 kink: a wide lobe integrates accurately (3e-4 before)
    assert bond_albedo("phong", 0.5, n_theta=48, n_psi=64, n_beta=32) == pytest.approx(CLOSED["phong"](0.5),
                                                                                       rel=1e-5)  # [2.4e-6]


def test_where_ads_phong_adds_energy(study):
    """Grazing angle at which a(theta) = J / (pi cos theta) exceeds 1, and the p below which the sphere does."""
    h = study[0].headline
    for p in (1, 10):
        theta_star = brentq(lambda t: phong_J(t, p)[0] / (np.pi * np.cos(t)) - 1, 0.01, np.pi / 2 - 1e-9)
        assert h[f"phong_grazing_deg_p{p}"] == pytest.approx(math.degrees(theta_star), abs=1e-3)   # [2.6e-4 deg]
    exact = (np.sqrt(5) - 1) / 2                                   # p^2 + p - 1 = 0 from the closed form
    assert brentq(lambda p: sphere_albedo(p) - 1, 0.01, 1.0) == pytest.approx(exact, rel=1e-7)
    assert h["phong_p_where_albedo_is_1_closed_form"] == pytest.approx(exact, rel=1e-12)
    assert h["phong_p_where_albedo_is_1"] == pytest.approx(exact, rel=2e-5)   # brentq on the quadrature [4.0e-6]
    assert h["phong_albedo_p_to_0"] == pytest.approx(CLOSED["phong"](1e-6), rel=3e-5)   # [9.3e-6]
    # ADS Blinn: the closed form's root, and the half-vector quadrature's
    p_blinn = brentq(lambda p: CLOSED["blinn"](p) - 1, 1.0, 10.0, xtol=1e-13)
    assert p_blinn == pytest.approx(2.78949, abs=1e-5)
    assert brentq(lambda p: blinn_sphere_albedo(p) - 1, 1.0, 10.0, xtol=1e-13) == pytest.approx(p_blinn,
                                                                                                rel=5e-8)  # [1.4e-8]
    assert h["blinn_p_where_albedo_is_1_closed_form"] == pytest.approx(p_blinn, rel=1e-10)
    # the study's root of its quick quadrature (scipy brentq): the quadrature's own error [1.4e-6]
    assert h["blinn_p_where_albedo_is_1"] == pytest.approx(p_blinn, abs=5e-6)


def test_normalized_blinn_creates_energy_at_normal_incidence(study):
    """Giesen's a(0) exceeds 1; the study's largest value over its p and over all p (closed form)."""
    h = study[0].headline
    p_max = h["blinn_normalized_albedo0_argmax_p"]
    assert p_max == 10.0                                            # of 1, 10, 100: Giesen gives 1.024, 1.0748, 1.018
    assert h["blinn_normalized_albedo0_max"] == pytest.approx(giesen_a0(10.0), rel=1e-4)          # [3e-5]
    best = minimize_scalar(lambda p: -giesen_a0(p), bounds=(1, 50), method="bounded", options={"xatol": 1e-9})
    # the study takes the largest of 40001 values on a geometric grid over [0.1, 1000] (relative step 2.3e-4)
    assert h["blinn_normalized_albedo0_max_closed_form"] == pytest.approx(-best.fun, rel=5e-11)     # [1.3e-11]
    assert h["blinn_normalized_albedo0_argmax_p_closed_form"] == pytest.approx(best.x, rel=1.2e-4)  # [2.4e-5]


@pytest.mark.parametrize("key,dist,ior,tols", [
    # observed |measured / quadrature - 1| at p = 1, 10, 100, scalar_rgb (llvm_ad_rgb): Monte Carlo noise of the
    # 8 spp images, and for roughplastic the phase rule on its steep Fresnel phase curve at p = 100
    ("roughconductor", "beckmann", None, (3e-3, 3e-3, 3e-3)),     # [6.8e-4, 3.4e-4, 1.0e-3 (3.5e-5, 1.4e-5, 7e-6)]
    ("principled", "ggx", None, (3e-3, 3e-3, 3e-3)),              # [7.5e-4, 6.1e-4, 1.0e-3 (2.8e-4, 2.9e-5, 1e-5)]
    ("roughplastic", "beckmann", IOR, (3e-3, 3e-3, 1.5e-2)),      # [1.3e-3, 8.1e-4, 4.1e-4 (1.5e-4, 3.2e-4, 6.4e-3)]
])
def test_microfacet_references(study, key, dist, ior, tols):
    """Mitsuba's microfacet spheres against the single-scattering microfacet quadrature (module docstring)."""
    h = study[0].headline
    F0 = ((IOR - 1) / (IOR + 1)) ** 2
    for p, tol in zip((1, 10, 100), tols):
        expected = microfacet_albedo(p, dist, ior)
        assert h[f"albedo_{key}_p{p}"] == pytest.approx(expected, rel=tol)
        if key == "roughplastic":
            assert h[f"albedo_roughplastic_over_f0_p{p}"] == pytest.approx(expected / F0, rel=tol)


def test_roughplastic_fresnel(study):
    """F0, the smooth-sphere limit 2 int F cos sin, and the phase curve: h.l = cos(alpha/2) at every pixel, so
    roughplastic's I(alpha) is roughconductor's times F(cos(alpha/2))."""
    h = study[0].headline
    F0 = ((IOR - 1) / (IOR + 1)) ** 2
    u, w = _gl(0.0, 1.0)                               # u = cos^2(theta): 2 cos sin d theta = du
    smooth = float(np.sum(w * fresnel(np.sqrt(u), IOR)))
    assert h["roughplastic_f0"] == pytest.approx(F0, rel=1e-12)
    assert h["roughplastic_smooth_limit"] == pytest.approx(smooth, rel=3e-6)          # [7.2e-7]
    alpha = math.radians(h["roughplastic_fresnel_alpha_deg"])
    assert h["roughplastic_fresnel_alpha_deg"] == 157.5               # the last rendered of 0, 22.5, ..., 180
    # [1.2e-6 and 1.3e-6: float32 images]
    assert h["roughplastic_fresnel_ratio_over_f0"] == pytest.approx(fresnel(math.cos(alpha / 2), IOR) / F0, rel=5e-6)
    assert h["roughplastic_over_roughconductor_vs_fresnel_max_rel_dev"] < 5e-6


def test_adsref_and_mitsuba_agree_on_the_same_lobe(study):
    h = study[0].headline
    assert h["crosscheck_phong_p10_mitsuba"] == pytest.approx(h["crosscheck_phong_p10_adsref"], rel=1.5e-2)  # [4.7e-3]
    assert h["crosscheck_phong_p10_adsref"] == pytest.approx(CLOSED["phong"](10), rel=7.5e-3)                 # [2.4e-3]
    assert h["adsphong_mitsuba_max_rel_diff"] < 3e-2                                                          # [1.4e-2]


def test_files_and_write_up(study):
    s, out = study
    for name in ("README.md", "index.html", "results.json", "specular_energy.png", "specular_phase.png",
                 "specular_directional_albedo.png", "specular_strip.png"):
        assert (out / name).stat().st_size > 500, name
    h = s.headline
    saved = json.loads((out / "results.json").read_text())["headline"]
    assert saved["lambert_rho"] == RHO
    for k, v in h.items():
        assert saved[k] == pytest.approx(v, rel=1e-12, nan_ok=True), k
    readme = (out / "README.md").read_text()
    # the findings quote the measured numbers: ADS Phong's series, "0.8334 at p = 1, ..." (4 significant digits)
    m = re.search(r"of the power it receives, (.*?); exactly A = 1/\(p\+1\) \+ 1/\(p\+2\)", readme)
    pairs = re.findall(r"([0-9.e+-]+) at p = (\d+)", m.group(1))
    assert [int(p) for _, p in pairs] == [1, 10, 100]
    for value, p in pairs:
        assert float(value) == pytest.approx(h[f"albedo_phong_p{p}"], rel=5e-4)
    # and the exact thresholds of the closed forms
    m = re.search(r"only for p < \(sqrt\(5\) - 1\)/2 = ([0-9.]+) .*?ADS Blinn for p < ([0-9.]+)", readme)
    assert float(m.group(1)) == pytest.approx((np.sqrt(5) - 1) / 2, abs=5e-5)
    assert float(m.group(2)) == pytest.approx(brentq(lambda p: CLOSED["blinn"](p) - 1, 1, 10), abs=5e-5)

