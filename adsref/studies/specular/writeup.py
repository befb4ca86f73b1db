"""The specular study's write-up: headline numbers, findings, set-up, tables and the four figures."""

from __future__ import annotations

import math

import numpy as np

from adsref.studies.specular.measure import CROSS_MAX_ALPHA, SPACING, STRIP_ALPHA, Column, Config, Measurements
from adsref.studies.specular.theory import (ADS_MODELS, IOR, MI_MODELS, RHO, Quadrature, beckmann_alpha,
                                            fresnel_dielectric, lambert_phase, principled_roughness)
from adsref.studies.writeup import Figure, Section, Study, Table, pyplot

LABELS = {"phong": "ADS Phong", "blinn": "ADS Blinn", "phong_normalized": "normalized Phong",
          "blinn_normalized": "normalized Blinn", "roughconductor": "roughconductor (F = 1)",
          "roughplastic": "roughplastic", "roughplastic_over_f0": "roughplastic / F0",
          "roughplastic_over_smooth": "roughplastic / smooth limit", "principled": "principled (metal)"}


def _headline_albedos(q: Quadrature, r: Measurements) -> dict[str, float]:
    """The Lambert check, every measured albedo with its quadrature, Mitsuba's albedos, the cross-check."""
    ps, alphas, theta = q.ps, r.phase.alphas, r.phase.theta
    I_lam_ads, I_lam_mi = r.I_ads["phong"][:, -1], r.I_mi["roughconductor"][:, -1]
    h: dict[str, float] = {"lambert_rho": RHO, "lambert_albedo_adsref": float(r.A_ads["phong"][-1]),
                           "lambert_albedo_mitsuba": float(r.A_mi["roughconductor"][-1])}
    inner = alphas < 150.0
    h["lambert_phase_max_rel_err_adsref"] = float(np.abs(I_lam_ads[inner] / lambert_phase(theta[inner]) - 1).max())
    h["lambert_phase_max_rel_err_mitsuba"] = float(np.abs(I_lam_mi[inner] / lambert_phase(theta[inner]) - 1).max())
    for m in ADS_MODELS:
        for i, p in enumerate(ps):
            h[f"albedo_{m}_p{p}"] = float(r.A_ads[m][i])
            h[f"quadrature_{m}_p{p}"] = float(q.bond[m][i])
        h[f"max_rel_err_vs_quadrature_{m}"] = float(np.abs(r.A_ads[m][:-1] / q.bond[m] - 1).max())
    for m in MI_MODELS + ("roughplastic_over_f0", "roughplastic_over_smooth"):
        for i, p in enumerate(ps):
            h[f"albedo_{m}_p{p}"] = float(r.A_mi[m][i])
    h["roughplastic_f0"] = float(q.F0)
    h["roughplastic_smooth_limit"] = float(q.A_smooth)
    h["adsphong_mitsuba_max_rel_diff"] = r.cross.err
    for name, (a1, a2) in r.cross.A.items():
        key = "lambert" if name == "Lambert" else f"phong_p{name.split('= ')[1]}"
        h[f"crosscheck_{key}_adsref"], h[f"crosscheck_{key}_mitsuba"] = a1, a2
    h["phase_rule_half_max_change"] = float(max(np.abs(r.A_half[m][:-1] / r.A_ads[m][:-1] - 1).max()
                                                for m in ADS_MODELS))
    return h


def _headline_theory(q: Quadrature, r: Measurements) -> dict[str, float]:
    """Where the ADS lobes add energy, the closed forms and the quadrature's error, roughplastic's Fresnel
    factor, the cross-check's terminator, the resolution study, normalized Blinn's a(0)."""
    ps, alphas, I_mi, F0 = q.ps, r.phase.alphas, r.I_mi, q.F0
    h: dict[str, float] = {f"phong_grazing_deg_p{p}": q.grazing[p] for p in ps}
    h["phong_p_where_albedo_is_1"] = float(q.p_unit)
    h["phong_p_where_albedo_is_1_closed_form"] = float(q.p_unit_cf)
    h["blinn_p_where_albedo_is_1"] = float(q.p_unit_blinn)
    h["blinn_p_where_albedo_is_1_closed_form"] = float(q.p_unit_blinn_cf)
    for m in ADS_MODELS:
        for i, p in enumerate(ps):
            h[f"closed_form_{m}_p{p}"] = float(q.closed[m][i])
        # quadrature error: the quadrature of the lobe against its closed form (the theory's docstring)
        h[f"quadrature_error_vs_closed_form_{m}"] = float(np.abs(q.bond[m] / q.closed[m] - 1).max())
    h["blinn_normalized_albedo0_max_closed_form"] = q.nb0_cf_max
    h["blinn_normalized_albedo0_argmax_p_closed_form"] = q.nb0_cf_argmax
    # roughplastic's phase curve over roughconductor's: F(h.l) / F0 with h.l = cos(alpha/2) at every pixel
    rendered = alphas < 180.0 - 1e-9
    fr_meas = I_mi["roughplastic"][rendered, :-1] / (F0 * I_mi["roughconductor"][rendered, :-1])
    fr_pred = (fresnel_dielectric(np.cos(np.radians(alphas[rendered] / 2)), IOR) / F0)[:, None]
    h["roughplastic_over_roughconductor_vs_fresnel_max_rel_dev"] = float(np.abs(fr_meas / fr_pred - 1).max())
    h["roughplastic_fresnel_alpha_deg"] = float(alphas[int(np.nonzero(rendered)[0][-1])])
    h["roughplastic_fresnel_ratio_over_f0"] = float(fr_meas[-1].mean())
    h["crosscheck_terminator_alpha_deg"], h["crosscheck_terminator_rel_diff"] = r.cross.terminator
    h["phong_albedo_p_to_0"] = float(q.A_phong_p0)
    if r.conv_rows:
        h["convergence_finest_rel_err"] = float(max(abs(x) for x in r.conv_rows[-1][2:-1:2]))
    p_nb = max(q.nb0, key=q.nb0.get)
    h["blinn_normalized_albedo0_max"] = q.nb0[p_nb]
    h["blinn_normalized_albedo0_argmax_p"] = float(p_nb)
    return h


def headline(q: Quadrature, r: Measurements) -> dict[str, float]:
    """The numbers the tests check."""
    return _headline_albedos(q, r) | _headline_theory(q, r)


class _Facts:
    """Shorthands the findings share: the shininess values shown, albedos by lobe and p, series and closed forms
    as text."""

    def __init__(self, h: dict, ps: list):
        self.h, self.ps = h, ps
        self.p1, self.pN = ps[0], ps[-1]
        self.mids = [p for p in (10, 100) if p in ps and p not in (self.p1, self.pN)]
        self.show = [self.p1] + self.mids + [self.pN]
        self.p_ref = 100 if 100 in ps else self.pN

    def A(self, m: str, p) -> float:
        return self.h[f"albedo_{m}_p{p}"]

    def series(self, m: str, fmt: str = "{:.3g}") -> str:
        return ", ".join(f"{fmt.format(self.A(m, p))} at p = {p}" for p in self.show)

    def exact(self, m: str, fmt: str = "{:.4g}") -> str:
        return ", ".join(fmt.format(self.h[f"closed_form_{m}_p{p}"]) for p in self.show)


def _findings_ads(f: _Facts, q: Quadrature, r: Measurements) -> list[str]:
    """The method's check on the Lambert sphere; ADS Phong's and ADS Blinn's energy against p."""
    h, ps, A, series, exact, pN, p_ref = f.h, f.ps, f.A, f.series, f.exact, f.pN, f.p_ref
    A_lam_ads, A_lam_mi, p_unit_blinn_cf = h["lambert_albedo_adsref"], h["lambert_albedo_mitsuba"], q.p_unit_blinn_cf
    worst = max(abs(A(m, p) / h[f"quadrature_{m}_p{p}"] - 1) for m in ADS_MODELS for p in ps)
    qerr = max(h[f"quadrature_error_vs_closed_form_{m}"] for m in ADS_MODELS)
    dark = A("roughconductor", p_ref) / A("phong", p_ref)
    return [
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
    ]


def _findings_conserving(f: _Facts, q: Quadrature) -> list[str]:
    """Normalized Phong and Blinn; Mitsuba's microfacet lobes at matched roughness."""
    h, ps, A, series, exact, p1, pN, p_ref = f.h, f.ps, f.A, f.series, f.exact, f.p1, f.pN, f.p_ref
    nb0, nb0_cf_max, nb0_cf_argmax, F0, A_smooth = q.nb0, q.nb0_cf_max, q.nb0_cf_argmax, q.F0, q.A_smooth
    p_nb = max(nb0, key=nb0.get)
    rc_loss, pr_loss = 1 - A("roughconductor", p_ref), 1 - A("principled", p_ref)
    rp_f0 = [A("roughplastic_over_f0", p) for p in ps]
    a_fr, r_fr = h["roughplastic_fresnel_alpha_deg"], h["roughplastic_fresnel_ratio_over_f0"]
    return [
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
    ]


def _findings_verdict(f: _Facts, q: Quadrature) -> list[str]:
    """Where the classic term adds energy, and which classic choices agree with physics."""
    h, ps, A, p1, pN, mids, p_ref = f.h, f.ps, f.A, f.p1, f.pN, f.mids, f.p_ref
    grazing, p_unit_cf, p_unit_blinn_cf, p_unit, p_unit_blinn = (q.grazing, q.p_unit_cf, q.p_unit_blinn_cf,
                                                                 q.p_unit, q.p_unit_blinn)
    dark = A("roughconductor", p_ref) / A("phong", p_ref)
    rc_loss, pr_loss = 1 - A("roughconductor", p_ref), 1 - A("principled", p_ref)
    rp_f0 = [A("roughplastic_over_f0", p) for p in ps]
    a_fr, r_fr = h["roughplastic_fresnel_alpha_deg"], h["roughplastic_fresnel_ratio_over_f0"]
    return [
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


def findings(h: dict, q: Quadrature, r: Measurements) -> list[str]:
    """The findings in order; the adsref / Mitsuba cross-check second, where it ran."""
    f = _Facts(h, q.ps)
    out = _findings_ads(f, q, r) + _findings_conserving(f, q) + _findings_verdict(f, q)
    cross_err, cross_terminator, cross_rows = r.cross.err, r.cross.terminator, r.cross.rows
    if cross_err == cross_err:   # not NaN
        out.insert(1, f"The same ADS Phong lobe rendered by Mitsuba (`adsphong`, adsref.mitsuba_bridge, same "
                           f"mesh) and by adsref gives the same I(alpha) within {cross_err:.2%} up to "
                           f"{CROSS_MAX_ALPHA:g} deg (beyond, the lit crescent lies on the polygonal sphere's shadow "
                           f"terminator, where Mitsuba's shadow rays hit its own facets: {cross_terminator[1]:+.1%} at "
                           f"{cross_terminator[0]:g} deg) and the same Bond albedo within "
                           f"{max(abs(row[3]) for row in cross_rows):.2%}.")
    return out



def energy_tables(h: dict, q: Quadrature) -> list[Table]:
    """The ADS lobes' albedos (measured and by quadrature), their ratio, the closed forms, Mitsuba's lobes."""
    ps, F0, A_smooth = q.ps, q.F0, q.A_smooth
    A = _Facts(h, ps).A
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
    return [t_ads, t_err, t_cf, t_mi]


def check_tables(h: dict, q: Quadrature, r: Measurements, cfg: Config) -> dict[str, Table]:
    """The method's checks: the Lambert sphere, ADS Phong near grazing, resolution, the half rule, adsphong."""
    ps, grazing, conv_rows, A_half, A_ads = q.ps, q.grazing, r.conv_rows, r.A_half, r.A_ads
    A_lam_ads, A_lam_mi = h["lambert_albedo_adsref"], h["lambert_albedo_mitsuba"]
    cross_rows, cross_note, cross_terminator = r.cross.rows, r.cross.note, r.cross.terminator
    t_lam = Table(f"Method check: the Lambert sphere (rho = {RHO})",
                  ["renderer", "Bond albedo", "A / rho - 1", "max abs(I / I_Lambert - 1), alpha < 150 deg"],
                  [["adsref (icosphere)", f"{A_lam_ads:.5f}", A_lam_ads / RHO - 1, h["lambert_phase_max_rel_err_adsref"]],
                   ["Mitsuba (analytic sphere)", f"{A_lam_mi:.5f}", A_lam_mi / RHO - 1,
                    h["lambert_phase_max_rel_err_mitsuba"]]],
                  fmt="{:+.2e}")
    t_graz = Table("Directional albedo of ADS Phong (quadrature): where it exceeds 1",
                   ["p", "a(0)", "a(60 deg)", "a(85 deg)", "a(89 deg)", "a > 1 beyond theta_i (deg)",
                    "that is, within ... deg of grazing"],
                   [[str(p)] + q.a_phong[p]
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
    return {"lam": t_lam, "graz": t_graz, "conv": t_conv, "half": t_half, "cross": t_cross}



_COLORS = {"phong": "C3", "blinn": "C1", "phong_normalized": "C0", "blinn_normalized": "C9",
           "roughconductor": "k", "principled": "C2", "roughplastic_over_f0": "C4", "roughplastic_over_smooth": "C5"}


def energy_figure(h: dict, q: Quadrature):
    """Bond albedo against shininess for every lobe (points: measured; lines: quadrature), log axes."""
    plt, colors, ps, quad = pyplot(), _COLORS, q.ps, q.bond
    A = _Facts(h, ps).A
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
    return fig1


def phase_figure(q: Quadrature, r: Measurements):
    """I(alpha) relative to a mirror sphere for p = 1, 10, 100, 1000 (those rendered)."""
    plt, colors, ps, F0 = pyplot(), _COLORS, q.ps, q.F0
    alphas, I_ads, I_mi = r.phase.alphas, r.I_ads, r.I_mi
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
    return fig2, cps_show


def directional_figure(q: Quadrature):
    """Directional albedo a(theta_i) of the ADS and normalized lobes (quadrature), log scale."""
    plt, dir_ps, th_grid, dir_alb = pyplot(), q.dir_ps, q.th_grid, q.dir_alb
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
    return fig3


def strip_figure(plt, strip: dict, col: Column, sps, h, F0):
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



def setup_text(cfg: Config, q: Quadrature, r: Measurements) -> str:
    """The scene, both renderers' settings, the albedo rule and the roughness matching."""
    ps, cs, variant, F0, A_smooth = q.ps, r.cs, r.variant, q.F0, q.A_smooth
    return (
        f"One directional light (ADS intensity 1; Mitsuba `directional`, irradiance pi), an orthographic camera "
        f"on +z, unit spheres in a column along y ({SPACING} radii apart, so that none shadows or hides another "
        f"for a light in the xz-plane), phase angles alpha = 0, {180 / cfg.n_alpha:g}, ..., 180 deg "
        f"(Clenshaw-Curtis in cos alpha, {cfg.n_alpha + 1} nodes; I(180) = 0 is not rendered).  "
        f"Shininess p = {', '.join(map(str, ps))}; ka = kd = 0, ks = 1 for the lobes, kd = {RHO} for the Lambert sphere.\n\n"
        f"adsref: Phong shading, icosphere subdivisions {cfg.subdivisions} ({20 * 4 ** cfg.subdivisions} triangles), "
        f"{cfg.radius_px} px sphere radius, ssaa {cfg.ssaa} (box filter); intercepted power E S/4 (S the mesh "
        f"area, {cs / math.pi:.6f} pi R^2).  Mitsuba {variant}: analytic `sphere` shapes, `direct` integrator "
        f"(emitter_samples 1, bsdf_samples 0), box rfilter, multijitter {cfg.mi_spp} spp, {cfg.mi_radius_px} px radius; "
        "RGB variant, grey inputs (so multiplying colours channel by channel, where an RGB renderer departs "
        "from a spectral one, changes nothing).\n\n"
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


def sections(h: dict, cfg: Config, q: Quadrature, r: Measurements) -> list[Section]:
    """The write-up's sections, each with its tables and figures."""
    p_unit_cf, p_unit_blinn_cf = q.p_unit_cf, q.p_unit_blinn_cf
    t = check_tables(h, q, r, cfg)
    fig1, fig3 = energy_figure(h, q), directional_figure(q)
    fig2, cps_show = phase_figure(q, r)
    fig4 = strip_figure(pyplot(), r.strip, r.strip_col, list(cfg.strip_ps), h, q.F0)
    return [
        Section("Method check: the Lambert sphere",
                "A Lambert sphere reflects rho of what it intercepts; its phase curve is the Lambert phase function. "
                "Both renderers reproduce both, which validates the images-to-energy pipeline (pixel area, phase "
                "rule, E = pi I).", [t['lam']]),
        Section("Energy against shininess",
                "Each point is a Bond albedo measured on the rendered images; the lines are quadrature of the same "
                "ADS lobe.  ADS Phong and Blinn fall like 1/p; the normalized lobes and the microfacet BSDFs stay "
                "near constant.", energy_tables(h, q), [Figure("specular_energy.png",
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
                "forms).", [t['graz']],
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
                [t['conv'], t['half'], t['cross']]),
    ]


def study(cfg: Config, q: Quadrature, r: Measurements, timings: dict) -> Study:
    """The finished study; the phase curves, shininess values and strip images go to ``arrays``."""
    h = headline(q, r)
    arrays = {f"I_{m}": r.I_ads[m] for m in ADS_MODELS}
    arrays.update({f"I_mitsuba_{m}": r.I_mi[m] for m in MI_MODELS})
    arrays["alpha_deg"] = r.phase.alphas
    arrays["shininess"] = np.asarray(q.ps, dtype=np.float64)
    arrays.update({f"strip_{m}": v.astype(np.float32) for m, v in r.strip.items()})
    return Study(name="specular", title="Specular energy: the ADS Phong and Blinn lobes against energy-conserving lobes",
                 setup=setup_text(cfg, q, r), findings=findings(h, q, r), headline=h, sections=sections(h, cfg, q, r),
                 timings=timings, arrays=arrays)
