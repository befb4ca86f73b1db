"""The ambient study's write-up: headline numbers, findings, set-up, tables and the five figures."""

from __future__ import annotations

import numpy as np

from adsref.studies.ambient.measure import AdsRenders, Sweep
from adsref.studies.ambient.theory import FLOOR_POINTS, SAMPLERS, WALL_POINTS, Gap, profile_at, ratio, \
    strip_form_factor
from adsref.studies.writeup import Figure, Section, Study, Table, pyplot


def headline(ads: AdsRenders, sw: Sweep, gap: Gap, m_gi: np.ndarray, gi_spp: int, top: int) -> dict[str, float]:
    """The numbers the tests check: convergence on the convex sphere, the corner's gap against the analytic
    truth, run times, and the gap with interreflections."""
    rx = {r["spp"]: r for r in sw.convex if r["sampler"] == "independent"}
    rxm = {r["spp"]: r for r in sw.convex if r["sampler"] == "multijitter"}
    rom = {r["spp"]: r for r in sw.corner if r["sampler"] == "multijitter"}
    reg = ads.reg_co
    over_gi = ads.a_co[reg].sum(-1) / m_gi[reg].sum(-1) - 1.0
    both = np.r_[gap.prof_floor[:, 1], gap.prof_wall[:, 1]]
    h = {
        "convex_rmse_256_independent": rx[256]["rmse"], "convex_rmse_256_multijitter": rxm[256]["rmse"],
        "convex_mean_ratio_256_independent": rx[256]["ratio"], "convex_mean_ratio_top_multijitter": rxm[top]["ratio"],
        "convex_mean_rel_err_256_independent": rx[256]["rel"],
        "convex_slope_independent": sw.fits[("convex", "independent")][0],
        "convex_slope_independent_stderr": sw.fits[("convex", "independent")][1],
        "convex_slope_multijitter": sw.fits[("convex", "multijitter")][0],
        "corner_vs_truth_slope_independent": sw.fits[("corner_truth", "independent")][0],
        "corner_vs_truth_slope_multijitter": sw.fits[("corner_truth", "multijitter")][0],
        "corner_rmse_vs_adsref_top": rom[top]["rmse_ads"], "corner_rmse_vs_truth_top": rom[top]["rmse_truth"],
        "corner_rmse_adsref_vs_truth": gap.rmse_gap, "corner_mean_ratio_vs_truth_top": rom[top]["ratio_truth"],
        "corner_mean_gap": gap.mean_gap, "corner_mean_gap_analytic": gap.mean_gap_true,
        "corner_mean_overestimate": float(np.mean(gap.over)),
        "corner_mean_overestimate_analytic": float(np.mean(gap.over_true)),
        "corner_max_gap": float(both.max()), "corner_max_overestimate": float(np.max(1.0 / (1.0 - both) - 1.0)),
        "corner_crease_overestimate_analytic": gap.crease, "corner_profile_max_dev": gap.prof_dev,
        "corner_strip_formula_max_dev": gap.inf_dev, "corner_wall_height": gap.h, "corner_floor_depth": gap.D,
        "adsref_seconds_convex": ads.t_cx, "adsref_seconds_corner": ads.t_co,
        "mitsuba_seconds_256_convex": rxm[256]["seconds"], "mitsuba_seconds_256_corner": rom[256]["seconds"],
        "top_spp": float(top), "corner_gi_mean_overestimate": float(np.mean(over_gi)),
        "corner_gi_p99_overestimate": float(np.percentile(over_gi, 99)),
        "corner_gi_over_direct": float(m_gi[reg].sum() / sw.m_co[reg].sum() - 1.0), "corner_gi_spp": float(gi_spp),
    }
    for x in FLOOR_POINTS:
        h[f"corner_floor_gap_x{x:g}"] = profile_at(gap.prof_floor, x)
    for y in WALL_POINTS:
        h[f"corner_wall_gap_y{y:g}"] = profile_at(gap.prof_wall, y)
    return h


def _findings_convex_and_corner(s: dict, sw: Sweep, gap: Gap, top: int) -> list[str]:
    """Exact on the convex sphere; too bright in the corner, by the form factor; Mitsuba matches the truth."""
    fx, h, D = sw.fits[("convex", "independent")], gap.h, gap.D
    return [
        f"**On a convex object the ADS ambient term is exact**: Mitsuba's `constant` emitter converges to "
        f"`ka A` (ka = kd, A = L): RMSE {s['convex_rmse_256_independent']:.2g} at 256 spp with plain Monte Carlo "
        f"(`independent` sampler; mean ratio Mitsuba / adsref {s['convex_mean_ratio_256_independent']:.4f}, mean "
        f"relative error {s['convex_mean_rel_err_256_independent']:.2%}), falling with slope "
        f"{fx[0]:.3f} +- {fx[1]:.3f} in log RMSE against log spp (1/sqrt(spp): -0.5).  The harness's stratified "
        f"`multijitter` sampler converges faster, slope {s['convex_slope_multijitter']:.2f} (RMSE "
        f"{s['convex_rmse_256_multijitter']:.2g} at 256 spp, mean ratio {s['convex_mean_ratio_top_multijitter']:.5f} "
        f"at {top} spp).",
        f"**In a corner the ADS ambient is too bright**: direct sky light (Mitsuba's `direct` integrator, the light "
        f"the ADS model itself counts) gives `ka A (1 - F)`, F the blocked cosine-weighted fraction (ambient "
        f"occlusion), while ADS keeps `ka A`.  At the crease F = 1/2: **ADS overestimates by "
        f"{gap.crease:.0%}** (measured: up to {s['corner_max_overestimate']:.0%}, gap {s['corner_max_gap']:.3f}); on "
        f"the floor F = (1/2)(1 - x/sqrt(x^2 + h^2)) falls to {s['corner_floor_gap_x0.5']:.3f} at x = h/2, "
        f"{s['corner_floor_gap_x1']:.3f} at x = h and {s['corner_floor_gap_x2']:.3f} at x = 2h (measured; analytic "
        f"{float(strip_form_factor(0.5 * h, h)):.3f}, {float(strip_form_factor(h, h)):.3f}, "
        f"{float(strip_form_factor(2 * h, h)):.3f}); the wall, standing on a floor {D:g} deep, loses about half "
        f"everywhere (F = {s['corner_wall_gap_y0.5']:.3f} at y = h/2).  **Averaged over the view ADS overestimates "
        f"ambient by {s['corner_mean_overestimate']:.0%}** (analytic {s['corner_mean_overestimate_analytic']:.0%}; "
        f"mean gap {s['corner_mean_gap']:.1%} of the ADS value, analytic {s['corner_mean_gap_analytic']:.1%}).",
        f"Mitsuba matches the analytic form factor: the measured gap profile is within {gap.prof_dev:.1e} of it at "
        f"{top} spp, the mean ratio Mitsuba / analytic truth is {s['corner_mean_ratio_vs_truth_top']:.4f}, and its "
        f"error against that truth keeps falling (slope {s['corner_vs_truth_slope_independent']:.2f} independent, "
        f"{s['corner_vs_truth_slope_multijitter']:.2f} multijitter).",
    ]


def _findings_gap_and_cost(s: dict, ads: AdsRenders, gap: Gap, size: tuple, variant: str, top: int,
                           gi_spp: int) -> list[str]:
    """More samples do not close the gap; interreflections close part of it; the cost; the verdict."""
    W, H = size
    return [
        f"**More samples do not close the gap**: in the corner Mitsuba's RMSE against adsref levels off at "
        f"{s['corner_rmse_vs_adsref_top']:.3f} ({top} spp), the ambient-occlusion gap itself (adsref against the "
        f"analytic truth: {gap.rmse_gap:.3f}), while on the convex object it keeps falling.",
        f"**Interreflections close part of the gap, not all of it**: with every bounce (Mitsuba's path tracer, "
        f"{gi_spp} spp) the corner's surfaces light each other ({s['corner_gi_over_direct']:+.0%} over direct-only), "
        f"and ADS overestimates by {s['corner_gi_mean_overestimate']:.0%} on average "
        f"({s['corner_gi_p99_overestimate']:.0%} at the 99th percentile, near the crease) instead of "
        f"{s['corner_mean_overestimate']:.0%}.  Ambient occlusion is the upper bound of the error of a constant "
        f"ambient; bounced light makes the real error smaller, but only where the blockers are bright (here kd = ka).",
        f"Cost: adsref renders the ambient term in {ads.t_cx * 1e3:.0f} ms (convex) and {ads.t_co * 1e3:.0f} ms "
        f"(corner) at {W} x {H} pixels; Mitsuba ({variant}) needs {s['mitsuba_seconds_256_convex']:.2f} s and "
        f"{s['mitsuba_seconds_256_corner']:.2f} s at 256 spp.  adsref is exact on the convex object at that cost "
        f"and wrong by the AO gap in the corner at any cost.",
        "Which classic choices agree with physics: **`ka A` with `ka = kd` and A the sky radiance is the physical "
        "ambient of an unoccluded surface** (the π of Lambert cancels: E = π L, L_o = ρ L).  **A constant ambient "
        "that ignores visibility does not**: the error is geometric, not noise, largest in creases and on "
        "surfaces that face other surfaces (a factor 2 of direct sky light at a right-angled crease; less once the "
        "surfaces' bounced light is counted), and only occlusion-aware ambient removes it.  `ka != kd` has no "
        "physical counterpart at all (the constant emitter lights the surface through its albedo kd).",
    ]


def setup_text(ads: AdsRenders, gap: Gap, size: tuple, spps, variant: str, k_truth: int) -> str:
    """What was rendered, the analytic truth, the error measures and the samplers."""
    W, H = size
    return (
        f"Ambient light only: no lights, ambient A, `ka = kd`; Mitsuba's `constant` emitter of radiance A, "
        f"`direct` integrator (one emitter and one BSDF sample with MIS, `hide_emitters`), `diffuse` BSDFs, box "
        f"pixel filter, {variant}.  Images {W} x {H}; spp {', '.join(map(str, spps))}.  Convex: "
        f"`ambient_convex.toml` (a sphere, kd = (0.8, 0.3, 0.2), A = 0.5), errors on the sphere's interior "
        f"pixels ({int(ads.reg_cx.sum())}).  Concave: `ambient_corner.toml`, a floor (y = 0, depth "
        f"D = {gap.D:g}) meeting a wall (z = 0, height h = {gap.h:g}) at a right angle, both {100:g} wide, A = 1; "
        f"errors on pixels whose footprint lies on one plane ({int(ads.reg_co.sum())}; the crease row and the "
        f"wall's top edge are left out).  Analytic truth: `kd A (1 - F)` with the exact finite-rectangle F "
        f"(Lambert's polygon formula, `adsref.lights.incident.rectangle_form_factor`) averaged over a {k_truth} x "
        f"{k_truth} grid per pixel; the infinite-strip formula differs from it by at most {gap.inf_dev:.1e} in "
        "view.\n\n"
        "Error measures: RMSE over pixels and channels; mean relative error `sum_c |m - a| / sum_c a`; mean ratio "
        "`sum_c m / sum_c a` (Mitsuba over adsref); gap `1 - sum_c m / sum_c a` (the measured F).  Two samplers: "
        "`multijitter` (the harness's, stratified; `adsref compare` uses it) and `independent` (plain Monte Carlo); "
        "slopes are least-squares fits of log RMSE against log spp (scipy.stats.linregress, with standard error).")


def sweep_tables(ads: AdsRenders, sw: Sweep, gap: Gap) -> tuple[Table, Table, Table]:
    """Mitsuba against adsref per sampler and spp (convex; corner, also against the truth), and the slopes."""
    t_cx = Table("Convex (sphere): Mitsuba against adsref",
                 ["sampler", "spp", "seconds", "RMSE", "mean rel. error", "mean ratio M / adsref - 1"],
                 [[r["sampler"], r["spp"], r["seconds"], r["rmse"], r["rel"], r["ratio"] - 1] for r in sw.convex],
                 note=f"adsref: {ads.t_cx:.3f} s.  The truth is adsref itself (unoccluded: F = 0).")
    t_co = Table("Corner: Mitsuba against adsref and against the analytic truth",
                 ["sampler", "spp", "seconds", "RMSE vs adsref", "RMSE vs analytic", "mean ratio M / adsref",
                  "mean ratio M / analytic - 1"],
                 [[r["sampler"], r["spp"], r["seconds"], r["rmse_ads"], r["rmse_truth"], r["ratio_ads"],
                   r["ratio_truth"] - 1] for r in sw.corner],
                 note=f"adsref: {ads.t_co:.3f} s, RMSE against the analytic truth {gap.rmse_gap:.4f} (the AO gap).")
    t_fit = Table("Slope of log RMSE against log spp", ["scene, reference", "sampler", "slope", "std. error"],
                  [[("convex, vs adsref" if sc == "convex" else "corner, vs analytic truth"), sa, v[0], v[1]]
                   for (sc, sa), v in sw.fits.items()],
                  note="Plain Monte Carlo gives -0.5.  Stratification helps smooth integrands (the unoccluded "
                       "cosine lobe) more than ones with visibility edges (the corner).", fmt="{:.3f}")
    return t_cx, t_co, t_fit


def points_table(s: dict, gap: Gap, top: int) -> Table:
    """The gap F at the crease and at chosen points of the floor and the wall: strip formula, exact, Mitsuba."""
    h, D = gap.h, gap.D
    pts = [["floor", f"x = {x:g}", float(strip_form_factor(x, h)), profile_at(gap.true_floor, x),
            s[f"corner_floor_gap_x{x:g}"], float(1 / (1 - strip_form_factor(x, h)) - 1),
            float(1 / (1 - s[f"corner_floor_gap_x{x:g}"]) - 1)] for x in FLOOR_POINTS]
    pts += [["wall", f"y = {y:g}", float(strip_form_factor(y, D)), profile_at(gap.true_wall, y),
             s[f"corner_wall_gap_y{y:g}"], float(1 / (1 - strip_form_factor(y, D)) - 1),
             float(1 / (1 - s[f"corner_wall_gap_y{y:g}"]) - 1)] for y in WALL_POINTS]
    pts.insert(0, ["crease", "x = y = 0", 0.5, float("nan"), float("nan"), gap.crease, float("nan")])
    return Table("The gap F at chosen points", ["where", "at", "F, infinite strip", "F, exact (pixel rows)",
                                                "F, Mitsuba", "ADS overestimate, analytic",
                                                "ADS overestimate, Mitsuba"], pts,
                 note=f"Mitsuba: multijitter, {top} spp, the mean over each pixel row (a line of constant "
                      f"distance), interpolated by a parabola through the three nearest rows.  Overestimate = "
                      f"ADS / physics - 1 = F / (1 - F).", fmt="{:.4f}")


# ---- figures


def _srgb(img):
    """The sRGB transfer function on [0, 1]-clipped linear values (IEC 61966-2-1)."""
    x = np.clip(np.asarray(img, dtype=np.float64), 0.0, 1.0)
    return np.where(x <= 0.0031308, 12.92 * x, 1.055 * np.power(x, 1 / 2.4) - 0.055)


def _ratio_img(m, a, region) -> np.ndarray:
    """``sum_c m / sum_c a`` on ``region``, NaN (blank) elsewhere."""
    r = np.full(a.shape[:2], np.nan)
    r[region] = ratio(m, a, region)
    return r


def _pictures(n, size, a, m, region, mitsuba_title, cmap, vmin, vmax):
    """adsref, Mitsuba and their ratio in the first three of ``n`` panels (axes off); returns the figure, the
    axes and the ratio's image for the colour bar."""
    plt = pyplot()
    fig, ax = plt.subplots(1, n, figsize=size, constrained_layout=True)
    ax[0].imshow(_srgb(a))
    ax[0].set_title("adsref: ka A")
    ax[1].imshow(_srgb(m))
    ax[1].set_title(mitsuba_title)
    im = ax[2].imshow(_ratio_img(m, a, region), cmap=cmap, vmin=vmin, vmax=vmax)
    ax[2].set_title("ratio Mitsuba / adsref")
    for axis in ax:
        axis.set_axis_off()
    return fig, ax, im


def convex_figure(ads: AdsRenders, sw: Sweep, top: int) -> Figure:
    """The convex sphere: adsref, Mitsuba and their ratio (1 up to noise)."""
    fig, ax, im = _pictures(3, (9.6, 3.0), ads.a_cx, sw.m_cx, ads.reg_cx, f"Mitsuba constant emitter, {top} spp",
                            "coolwarm", 0.99, 1.01)
    fig.colorbar(im, ax=ax[2], shrink=0.85)
    return Figure("ambient_convex.png", f"Convex sphere: adsref, Mitsuba (multijitter, {top} spp) and "
                                        "their ratio on interior pixels (1 up to noise).", fig)


def gap_figure(ads: AdsRenders, sw: Sweep, truth_image: np.ndarray, top: int) -> Figure:
    """The corner: adsref, Mitsuba, their ratio and the analytic ``1 - F``."""
    fig, ax, im = _pictures(4, (13, 3.0), ads.a_co, sw.m_co, ads.reg_co, f"Mitsuba, {top} spp", "viridis", 0.4, 1.0)
    ax[3].imshow(_ratio_img(truth_image, ads.a_co, ads.reg_co), cmap="viridis", vmin=0.4, vmax=1.0)
    ax[3].set_title("analytic 1 - F")
    fig.colorbar(im, ax=list(ax[2:]), shrink=0.85, label="unoccluded fraction")
    return Figure("ambient_corner_gap.png", "The corner: adsref (constant ambient), Mitsuba (ambient "
                                            "occlusion included), their ratio and the analytic 1 - F "
                                            "(pixels off one plane left blank).", fig)


def profile_figure(gap: Gap, top: int) -> Figure:
    """The gap against distance from the crease on the floor and on the wall: analytic, exact, Mitsuba."""
    plt = pyplot()
    h, D = gap.h, gap.D
    fig, ax = plt.subplots(1, 2, figsize=(10, 3.8), constrained_layout=True)
    x = np.linspace(0, max(3.0 * h, gap.prof_floor[:, 0].max() * 1.05), 300)
    ax[0].plot(x, strip_form_factor(x, h), "k-", lw=1.2, label="analytic ½(1 − x/√(x²+h²))")
    ax[0].plot(gap.true_floor[:, 0], gap.true_floor[:, 1], "c.", ms=4, label="exact finite wall (pixel rows)")
    ax[0].plot(gap.prof_floor[:, 0], gap.prof_floor[:, 1], "o", mfc="none", color="C3", ms=5,
               label=f"Mitsuba {top} spp (row means)")
    ax[0].axhline(0, color="C0", ls="--", label="ADS: no gap")
    ax[0].set_xlabel("distance x from the wall (h = 1)")
    ax[0].set_ylabel("gap F = 1 − Mitsuba / adsref")
    ax[0].set_title("floor")
    ax[0].set_ylim(-0.03, 0.55)
    ax[0].legend(fontsize=8)
    y = np.linspace(0, h, 200)
    ax[1].plot(y, strip_form_factor(y, D), "k-", lw=1.2, label=f"analytic ½(1 − y/√(y²+D²)), D = {D:g}")
    ax[1].plot(gap.true_wall[:, 0], gap.true_wall[:, 1], "c.", ms=4, label="exact finite floor (pixel rows)")
    ax[1].plot(gap.prof_wall[:, 0], gap.prof_wall[:, 1], "o", mfc="none", color="C3", ms=5,
               label=f"Mitsuba {top} spp")
    ax[1].axhline(0, color="C0", ls="--", label="ADS: no gap")
    ax[1].set_xlabel("height y on the wall")
    ax[1].set_title("wall")
    ax[1].set_ylim(-0.03, 0.55)
    ax[1].legend(fontsize=8, loc="center right")
    return Figure("ambient_corner_profile.png", "The gap against distance from the crease: Mitsuba's "
                                                "row means against the analytic form factor; ADS has none.", fig)


_STYLE = {"multijitter": "-", "independent": "--"}
_MARK = {"multijitter": "o", "independent": "s"}


def spp_figure(sw: Sweep, gap: Gap, spps) -> Figure:
    """RMSE against spp: convex and corner against adsref, corner against the analytic truth."""
    plt = pyplot()
    s = np.array(spps, dtype=float)
    fig, ax = plt.subplots(figsize=(6.8, 4.6), constrained_layout=True)
    for sa in SAMPLERS:
        ax.loglog(s, sw.column(sw.convex, sa, "rmse"), _STYLE[sa], marker=_MARK[sa], color="C0",
                  label=f"convex vs adsref, {sa} (slope {sw.fits[('convex', sa)][0]:.2f})")
        ax.loglog(s, sw.column(sw.corner, sa, "rmse_ads"), _STYLE[sa], marker=_MARK[sa], color="C3",
                  label=f"corner vs adsref, {sa}")
        ax.loglog(s, sw.column(sw.corner, sa, "rmse_truth"), _STYLE[sa], marker=_MARK[sa], color="C2",
                  label=f"corner vs analytic AO, {sa} (slope {sw.fits[('corner_truth', sa)][0]:.2f})")
    ax.axhline(gap.rmse_gap, color="C3", ls=":", lw=1, label=f"AO gap (adsref vs analytic) {gap.rmse_gap:.3f}")
    e0 = sw.column(sw.convex, "independent", "rmse")[0]
    ax.loglog(s, e0 * s ** -0.5, color="gray", lw=0.8, ls="-.", label="∝ spp^-1/2")
    ax.set_xlabel("samples per pixel")
    ax.set_ylabel("RMSE")
    ax.set_title("Error against spp")
    ax.legend(fontsize=7)
    return Figure("ambient_error_spp.png", "RMSE against spp: the convex object and the corner against "
                                           "the analytic truth keep falling; the corner against adsref "
                                           "levels off at the ambient-occlusion gap.", fig)


def time_figure(ads: AdsRenders, sw: Sweep, gap: Gap) -> Figure:
    """Error against run time: Mitsuba's renders against the physical truth, adsref's as single points."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6.8, 4.6), constrained_layout=True)
    for sa in SAMPLERS:
        ax.loglog(sw.column(sw.convex, sa, "seconds"), sw.column(sw.convex, sa, "rmse"), _STYLE[sa],
                  marker=_MARK[sa], color="C0", label=f"Mitsuba convex, {sa}")
        ax.loglog(sw.column(sw.corner, sa, "seconds"), sw.column(sw.corner, sa, "rmse_truth"), _STYLE[sa],
                  marker=_MARK[sa], color="C2", label=f"Mitsuba corner vs analytic AO, {sa}")
    ax.loglog([ads.t_co], [gap.rmse_gap], "*", ms=14, color="C3",
              label=f"adsref corner ({ads.t_co * 1e3:.0f} ms): AO gap")
    lo = min(min(r["rmse"] for r in sw.convex), min(r["rmse_truth"] for r in sw.corner)) / 3
    ax.loglog([ads.t_cx], [lo], "v", ms=11, color="C0", clip_on=False,
              label=f"adsref convex ({ads.t_cx * 1e3:.0f} ms): exact (RMSE 0, drawn at the axis)")
    ax.set_ylim(bottom=lo / 2)
    ax.set_xlabel("run time (s)")
    ax.set_ylabel("RMSE against the physical truth")
    ax.set_title("Error against run time")
    ax.legend(fontsize=7, loc="lower left")
    return Figure("ambient_error_time.png", "Error against run time: Mitsuba renders against the physical "
                                            "truth; adsref's renders as single points.", fig)


def figures(ads: AdsRenders, sw: Sweep, truth_image: np.ndarray, gap: Gap, spps) -> dict[str, Figure]:
    """The five figures, by section role."""
    top = spps[-1]
    return {"convex": convex_figure(ads, sw, top), "gap": gap_figure(ads, sw, truth_image, top),
            "profile": profile_figure(gap, top), "spp": spp_figure(sw, gap, spps), "time": time_figure(ads, sw, gap)}


def study(ads: AdsRenders, sw: Sweep, truth_image: np.ndarray, gap: Gap, figs: dict, m_gi: np.ndarray,
          gi_spp: int, size: tuple, spps, variant: str, k_truth: int, timings: dict) -> Study:
    """The finished study; its final images go to ``study.arrays``."""
    top = spps[-1]
    s = headline(ads, sw, gap, m_gi, gi_spp, top)
    t_cx, t_co, t_fit = sweep_tables(ads, sw, gap)
    sections = [
        Section("Convex object: agreement",
                "With nothing else in view the constant emitter lights the whole hemisphere and Mitsuba returns "
                "`kd A`: the only difference is Monte-Carlo noise, which more samples remove.",
                [t_cx], [figs["convex"]]),
        Section("Corner: the ambient-occlusion gap",
                "ADS gives `ka A` everywhere; physics darkens the floor near the wall and the wall near the floor. "
                "The ratio Mitsuba / adsref is the unoccluded fraction 1 - F.",
                [points_table(s, gap, top)], [figs["gap"], figs["profile"]]),
        Section("Error against samples and run time",
                "The convex error and the corner's error against the analytic truth fall with spp; the corner's "
                "error against adsref stops at the gap.  Every Mitsuba render's time is its `load_dict` plus "
                "`render`.",
                [t_co, t_fit], [figs["spp"], figs["time"]]),
    ]
    findings = (_findings_convex_and_corner(s, sw, gap, top)
                + _findings_gap_and_cost(s, ads, gap, size, variant, top, gi_spp))
    return Study(name="ambient", title="Ambient: the ADS ambient term against Mitsuba's constant emitter",
                 setup=setup_text(ads, gap, size, spps, variant, k_truth), findings=findings, headline=s,
                 sections=sections, timings=timings,
                 arrays={"corner_adsref": ads.a_co, "corner_mitsuba": sw.m_co, "corner_truth": truth_image,
                         "corner_region": ads.reg_co, "convex_adsref": ads.a_cx, "convex_mitsuba": sw.m_cx,
                         "convex_region": ads.reg_cx})
