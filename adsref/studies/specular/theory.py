"""The specular study's theory: the lobes, their closed forms for the sphere, the quadrature that gives the
expected values, and the roughness matching of the microfacet references.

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

"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from scipy.optimize import brentq

from adsref.shaders.ads import SPECULAR

RHO = 0.8                 # the Lambert sphere's albedo (the method's check)
IOR = 1.49                # roughplastic's int_ior (Mitsuba's default, polypropylene); ext_ior = 1
ADS_MODELS = ("phong", "blinn", "phong_normalized", "blinn_normalized")
MI_MODELS = ("roughconductor", "roughplastic", "principled")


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




def _root(f, lo: float, hi: float, *args) -> float:
    """The root of ``f(x, *args)`` in ``[lo, hi]`` (``scipy.optimize.brentq``; ``f(lo)`` and ``f(hi)`` differ in
    sign)."""
    return float(brentq(f, lo, hi, args=args, xtol=1e-13))


def _phong_excess(theta_i: float, p: float, qkw: dict) -> float:
    """``a(theta_i) - 1`` of ADS Phong (quadrature)."""
    return float(directional_albedo("phong", p, theta_i, **qkw)[0]) - 1.0


def _sphere_excess(p: float, model: str, n_theta: int, qkw: dict) -> float:
    """``A - 1``: the sphere's Bond albedo of lobe ``model`` by quadrature, less what it receives."""
    return bond_albedo(model, p, n_theta=n_theta, **qkw) - 1.0


def _closed_excess(p: float, model: str) -> float:
    """``A - 1`` from the closed form."""
    return bond_albedo_closed(model, p) - 1.0


@dataclasses.dataclass
class Quadrature:
    """The expected values, by quadrature of the ADS lobes and from the closed forms.

    ``bond[m]`` the sphere's Bond albedo per shininess of ``ps``, ``closed[m]`` its closed form; ``dir_alb[(m, p)]``
    the directional albedo on ``th_grid``; ``grazing[p]`` the angle of incidence (deg) beyond which ADS Phong
    reflects more than it receives, ``a_phong[p]`` its directional albedo at 0, 60, 85 and 89 deg; the
    shininess where the sphere reflects what it receives (``p_unit*``: quadrature, ``*_cf``: closed form);
    normalized Blinn's ``a(0)`` (quadrature per p; largest of the closed form over [0.1, 1000])."""

    ps: list
    qkw: dict
    bond: dict
    closed: dict
    F0: float
    A_smooth: float
    th_grid: np.ndarray
    dir_ps: list
    dir_alb: dict
    grazing: dict
    a_phong: dict
    p_unit: float
    p_unit_blinn: float
    p_unit_cf: float
    p_unit_blinn_cf: float
    A_phong_p0: float
    nb0: dict
    nb0_cf_max: float
    nb0_cf_argmax: float


def _grazing_angle(p: float, qkw: dict) -> float:
    """Where ADS Phong's directional albedo ``a(theta_i)`` crosses 1 (degrees; NaN if it stays below)."""
    hi = math.pi / 2 - 1e-9
    return math.degrees(_root(_phong_excess, 0.0, hi, p, qkw)) if _phong_excess(hi, p, qkw) > 0 else float("nan")


def quadrature(ps, quad: tuple, n_grid: int) -> Quadrature:
    """Every expected value of the study; ``quad = (n_theta, n_psi, n_beta)``, ``n_grid`` angles of incidence
    for the directional-albedo curves."""
    nt, npsi, nb = quad
    qkw = {"n_psi": npsi, "n_beta": nb}
    bond = {m: np.array([bond_albedo(m, p, n_theta=nt, **qkw) for p in ps]) for m in ADS_MODELS}
    th_grid = np.radians(np.linspace(0.0, 89.9, n_grid))
    dir_ps = [p for p in (1, 10, 100, 1000) if p in ps] or list(ps)
    dir_alb = {(m, p): directional_albedo(m, p, th_grid, **qkw) for m in ADS_MODELS for p in dir_ps}
    pg = np.geomspace(0.1, 1000.0, 40001)                    # normalized Blinn's a(0), Giesen's closed form
    a0g = np.array([blinn_normalized_albedo0(p) for p in pg])
    return Quadrature(
        list(ps), qkw, bond, closed={m: np.array([bond_albedo_closed(m, p) for p in ps]) for m in ADS_MODELS},
        F0=fresnel_f0(IOR), A_smooth=smooth_sphere_albedo(IOR), th_grid=th_grid, dir_ps=dir_ps, dir_alb=dir_alb,
        grazing={p: _grazing_angle(p, qkw) for p in ps},
        a_phong={p: [float(directional_albedo("phong", p, math.radians(t), **qkw)[0]) for t in (0, 60, 85, 89)]
                 for p in ps},
        p_unit=_root(_sphere_excess, 1e-3, 1.0, "phong", nt, qkw),
        p_unit_blinn=_root(_sphere_excess, 1.0, 10.0, "blinn", nt, qkw),
        p_unit_cf=(math.sqrt(5.0) - 1.0) / 2.0,                 # p^2 + p - 1 = 0
        p_unit_blinn_cf=_root(_closed_excess, 1.0, 10.0, "blinn"),
        A_phong_p0=bond_albedo("phong", 1e-6, n_theta=nt, **qkw),
        nb0={p: float(directional_albedo("blinn_normalized", p, 0.0, **qkw)[0]) for p in ps},
        nb0_cf_max=float(a0g.max()), nb0_cf_argmax=float(pg[a0g.argmax()]))
