"""The specular-energy study's headline numbers, re-derived independently of the study's code.

Bond albedo of a sphere (the fraction of the intercepted power it reflects), derived here from scratch.
A unit sphere under a directional light of ADS intensity I has irradiance E = pi I (SPEC section 7) and
intercepts E pi R^2.  The lit hemisphere has points at every angle of incidence theta in [0, pi/2]; the
ring between theta and theta + d theta has area dS = 2 pi R^2 sin(theta) d theta.  A point there sends
the ADS radiance L(v) = ks I S(v) towards every visible direction v (n.v > 0); the power it reflects per
unit area is the integral of L(v) (n.v) over that hemisphere, ks I J(theta) with

    J(theta) = integral_{n.v > 0} S(v) (n.v) dw_v.

Summing the rings, P = ks I 2 pi R^2 integral_0^{pi/2} J(theta) sin(theta) d theta, and

    A = P / (pi I pi R^2) = (2 / pi) ks integral_0^{pi/2} J(theta) sin(theta) d theta.

Check: Lambert, S = (kd/ks) cos(theta) (ADS kd I max(n.l, 0)): J = kd pi cos(theta), A = 2 kd int cos sin = kd.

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
by (p + 2)/2 cos(theta) (adsref.shading.phong_normalized_specular), so J_norm = (p + 2)/2 cos(theta) J.
The directional albedo of a flat surface (what it reflects of what arrives at theta) is a = J / (pi cos theta).

Tolerances reflect the quick run: 9 phase angles (Clenshaw-Curtis in cos alpha: about 0.5% at p = 100),
40 px sphere radius, ssaa 2, icosphere subdivisions 4; Mitsuba scalar_rgb at 24 px and 8 spp.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from scipy.optimize import brentq

from adsref.studies import run_study

RHO = 0.8
N_GL = 200
_x, _w = np.polynomial.legendre.leggauss(N_GL)


def _gl(lo, hi):
    """Gauss-Legendre nodes and weights on [lo, hi] (arrays broadcast: lo, hi of shape (T, 1))."""
    return (hi - lo) / 2 * _x + (hi + lo) / 2, (hi - lo) / 2 * _w


def phong_J(theta, p):
    """J(theta) = integral over the visible hemisphere of max(r.v, 0)^p (n.v) dw (see the module docstring)."""
    th = np.atleast_1d(np.asarray(theta, dtype=np.float64))[:, None]
    kink = np.pi / 2 - th
    total = np.zeros(th.shape[0])
    for lo, hi in ((0.0 * th, kink), (kink, 0.0 * th + np.pi / 2)):
        psi, w = _gl(lo, hi)
        a = np.cos(psi) * np.cos(th)
        c = np.sin(psi) * np.sin(th)
        with np.errstate(divide="ignore", invalid="ignore"):
            part = 2 * (a * np.arccos(np.clip(-a / c, -1, 1)) + np.sqrt(np.maximum(c * c - a * a, 0)))
        G = np.where(c <= np.abs(a), 2 * np.pi * np.maximum(a, 0), part)
        total += np.sum(w * np.cos(psi) ** p * np.sin(psi) * G, axis=1)
    return total


def sphere_albedo(p, normalized=False):
    """A = (2/pi) integral_0^{pi/2} J sin(theta) d theta, Gauss-Legendre in theta."""
    th, w = _gl(0.0, np.pi / 2)
    J = phong_J(th, p)
    if normalized:
        J = J * (p + 2) / 2 * np.cos(th)
    return float(2 / np.pi * np.sum(w * J * np.sin(th)))


def fresnel(cos_i, n):
    """Unpolarized Fresnel reflectance of a smooth dielectric (Born & Wolf): the mean of R_s and R_p."""
    sin_t = np.sqrt(1 - cos_i ** 2) / n
    cos_t = np.sqrt(1 - sin_t ** 2)
    rs = ((cos_i - n * cos_t) / (cos_i + n * cos_t)) ** 2
    rp = ((cos_t - n * cos_i) / (cos_t + n * cos_i)) ** 2
    return (rs + rp) / 2


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    out = tmp_path_factory.mktemp("specular")
    return run_study("specular", out, quick=True, variant="scalar_rgb"), out


def test_quadrature_itself():
    """The test's own integral reproduces what is known in closed form: Lambert-like limits and 2/(p+2)."""
    # p -> 0 with the lobe still cut at r.v = 0: J = integral over {r.v > 0, n.v > 0} of n.v, which at normal
    # incidence is pi (the whole hemisphere): a(0) = 1
    assert phong_J(0.0, 1e-12)[0] == pytest.approx(np.pi, rel=1e-9)
    # a lobe well inside the hemisphere: J = 2 pi cos(theta) / (p + 2) exactly (integral of (r.v)^p v about r)
    assert phong_J(0.3, 50.0)[0] == pytest.approx(2 * np.pi * np.cos(0.3) / 52, rel=1e-9)
    # modified Phong reflects exactly all of it at normal incidence (Lafortune & Willems 1994)
    assert (12 / 2) * phong_J(0.0, 10.0)[0] / np.pi == pytest.approx(1.0, rel=1e-9)
    # the sphere: for every p the closed form (2p + 3) / ((p + 1)(p + 2)) that this quadrature was seen to follow
    # (found numerically, not derived; it gives 3/2 as p -> 0 and 2/(p+2) + O(p^-2) for large p)
    for p in (1e-9, 0.5, 1, 2, 10, 100):
        assert sphere_albedo(p) == pytest.approx((2 * p + 3) / ((p + 1) * (p + 2)), rel=1e-6)


def test_lambert_sphere_albedo_is_rho(study):
    """The method's check: a Lambert sphere reflects exactly rho (analytic), measured on both renderers' images."""
    h = study[0].headline
    assert h["lambert_albedo_adsref"] == pytest.approx(RHO, rel=5e-3)
    assert h["lambert_albedo_mitsuba"] == pytest.approx(RHO, rel=5e-3)
    # and its phase curve is the Lambert phase function, to the quick run's pixel size
    assert h["lambert_phase_max_rel_err_adsref"] < 0.01
    assert h["lambert_phase_max_rel_err_mitsuba"] < 0.01


@pytest.mark.parametrize("p", [1, 10, 100])
def test_ads_phong_albedo_against_quadrature(study, p):
    h = study[0].headline
    expected = sphere_albedo(p)
    assert h[f"albedo_phong_p{p}"] == pytest.approx(expected, rel=0.02)
    if p == 100:   # the 1/p law: within 1% of 2/(p+2) at p = 100 (the horizon clips the lobe only at grazing)
        assert expected == pytest.approx(2 / (p + 2), rel=0.01)


@pytest.mark.parametrize("p", [1, 10, 100])
def test_normalized_phong_albedo_against_quadrature(study, p):
    h = study[0].headline
    expected = sphere_albedo(p, normalized=True)
    assert h[f"albedo_phong_normalized_p{p}"] == pytest.approx(expected, rel=0.02)
    assert 2 / 3 < expected < 1   # energy-conserving, tending to 2/3 (a -> cos theta for a narrow lobe)


def test_where_ads_phong_adds_energy(study):
    """Grazing angle at which a(theta) = J / (pi cos theta) exceeds 1, and the p below which the sphere does."""
    h = study[0].headline
    for p in (1, 10):
        theta_star = brentq(lambda t: phong_J(t, p)[0] / (np.pi * np.cos(t)) - 1, 0.01, np.pi / 2 - 1e-9)
        assert h[f"phong_grazing_deg_p{p}"] == pytest.approx(math.degrees(theta_star), abs=0.05)
    p_star = brentq(lambda p: sphere_albedo(p) - 1, 0.01, 1.0)
    assert p_star == pytest.approx((np.sqrt(5) - 1) / 2, rel=1e-6)   # p^2 + p - 1 = 0 from the closed form
    assert h["phong_p_where_albedo_is_1"] == pytest.approx(p_star, rel=0.01)


def test_microfacet_references(study):
    """Fresnel 1 with Smith masking cannot create energy and loses little when smooth; the dielectric coat lies
    between its normal-incidence Fresnel F0 and the smooth dielectric sphere (2 int F cos sin)."""
    h = study[0].headline
    for p in (1, 10, 100):
        assert h[f"albedo_roughconductor_p{p}"] < 1.01
        assert h[f"albedo_principled_p{p}"] < 1.01
    assert h["albedo_roughconductor_p100"] > 0.95
    n = 1.49
    F0 = ((n - 1) / (n + 1)) ** 2
    u, w = _gl(0.0, 1.0)                               # u = cos^2(theta): 2 cos sin d theta = du
    smooth = float(np.sum(w * fresnel(np.sqrt(u), n)))
    assert h["roughplastic_f0"] == pytest.approx(F0, rel=1e-6)
    assert h["roughplastic_smooth_limit"] == pytest.approx(smooth, rel=1e-4)
    assert F0 < h["albedo_roughplastic_p100"] < smooth
    assert h["albedo_roughplastic_over_f0_p100"] == pytest.approx(h["albedo_roughplastic_p100"] / F0, rel=1e-9)


def test_adsref_and_mitsuba_agree_on_the_same_lobe(study):
    h = study[0].headline
    assert h["crosscheck_phong_p10_mitsuba"] == pytest.approx(h["crosscheck_phong_p10_adsref"], rel=0.03)
    assert h["crosscheck_phong_p10_adsref"] == pytest.approx(sphere_albedo(10), rel=0.02)
    assert h["adsphong_mitsuba_max_rel_diff"] < 0.05


def test_files_and_write_up(study):
    s, out = study
    for name in ("README.md", "index.html", "results.json", "specular_energy.png", "specular_phase.png",
                 "specular_directional_albedo.png", "specular_strip.png"):
        assert (out / name).stat().st_size > 500, name
    readme = (out / "README.md").read_text()
    assert f"{s.headline['albedo_phong_p1']:.3f}" in readme          # the findings quote the measured numbers
    assert json.loads((out / "results.json").read_text())["headline"]["lambert_rho"] == RHO
