"""The spot study's write-up: headline numbers, findings, set-up text, tables and figures."""

from __future__ import annotations

import math

import numpy as np

from adsref.lights import spot_falloff as sf
from adsref.studies.spot.theory import (AGREE_RMS, EDGE_RANGE, HEIGHT, MODEL_NAMES, SHORT, SPAN, Profile, _bounds,
                                        cone_key)
from adsref.studies.writeup import Figure, Section, Study, Table, pyplot


def _fmt_params(name: str, p: dict, beam: float, cutoff: float, free_cone: bool = False) -> str:
    """``inner 21.75°, outer 30°``; a fitted value on its bound is marked ``(bound)``."""
    m = sf.MODELS[name]
    naive = m.naive(beam, cutoff)
    free = [k for k, q in m.params.items() if q.free or free_cone]
    bounds = dict(zip(free, _bounds(name, free, naive)))
    parts = []
    for k in m.params:
        v = round(float(p[k]), 4) + 0.0  # no -0
        unit = "°" if m.params[k].role in ("edge", "inner") else ""
        lo, hi = bounds.get(k, (-np.inf, np.inf))
        at = " (bound)" if k in bounds and min(abs(v - lo), abs(v - hi)) <= 1e-6 * max(1.0, abs(v)) else ""
        parts.append(f"{k} {v:.4g}{unit}{at}")
    return ", ".join(parts)


def _groups(curves: dict[str, np.ndarray], tol: float = 1e-3) -> list[list[str]]:
    """Models whose sampled curves coincide (within ``tol``, the plot's resolution; fits of one curve through
    different parameters agree to the optimizer's tolerance), in order."""
    groups: list[list[str]] = []
    for n, c in curves.items():
        for g in groups:
            if np.max(np.abs(curves[g[0]] - c)) <= tol:
                g.append(n)
                break
        else:
            groups.append([n])
    return groups


def _profile_figure(prof: Profile, results: dict, title: str):
    plt = pyplot()
    fig, axes = plt.subplots(2, 3, figsize=(15, 9.0), sharex=True)
    th = np.linspace(0.0, SPAN * prof.cutoff, 1200)
    c = np.cos(np.radians(th))
    ref = sf.mitsuba(c, prof.beam, prof.cutoff)
    # one colour and one line style per model, the same in every panel, named once in the figure's legend
    colours = dict(zip(MODEL_NAMES, plt.get_cmap("tab10").colors))
    styles = dict(zip(MODEL_NAMES, ["-", "--", "-.", ":"] * 3))
    columns = (("naive", "naive mapping (same cone)"), ("fit", "best fit, same cone edge"),
               ("free", "best fit, cone edge free"))
    for j, (kind, heading) in enumerate(columns):
        curves = {n: sf.MODELS[n](c, **results[n][kind].params) for n in MODEL_NAMES}
        top, bottom = axes[0, j], axes[1, j]
        theta_s = np.degrees(np.arccos(prof.cos_t))
        every = max(1, len(theta_s) // 120)
        top.plot(theta_s[::every], prof.f[::every], "o", ms=3.5, color="black", mfc="none",
                 label="Mitsuba spot (rendered)", zorder=5)
        top.plot(th, ref, color="black", lw=2.4, alpha=0.35, label="Mitsuba formula")
        for n in MODEL_NAMES:
            top.plot(th, curves[n], styles[n], color=colours[n], lw=1.4, label=SHORT[n])
            bottom.plot(th, curves[n] - ref, styles[n], color=colours[n], lw=1.4, label=SHORT[n])
        same = [" = ".join(SHORT[n] for n in g) for g in _groups(curves) if len(g) > 1]
        if same:
            top.text(0.02, 0.03, "coincide here:\n" + "\n".join(same), transform=top.transAxes, fontsize=7,
                     va="bottom", ha="left", bbox={"facecolor": "white", "edgecolor": "0.8", "alpha": 0.9})
        for ax in (top, bottom):
            for a in (prof.beam, prof.cutoff):
                ax.axvline(a, color="grey", lw=0.6, ls=":")
            ax.grid(alpha=0.25)
        bottom.axhline(0.0, color="black", lw=0.8)
        top.set_title(heading, fontsize=10)
        top.set_ylim(-0.03, 1.05)
        bottom.set_xlabel("theta from the axis (degrees)")
    axes[0, 0].set_ylabel("spot factor f(theta)")
    axes[1, 0].set_ylabel("f_model - f_Mitsuba")
    fig.legend(*axes[0, 0].get_legend_handles_labels(), fontsize=8, loc="lower center", ncol=6, frameon=False)
    fig.suptitle(title, fontsize=11)
    fig.tight_layout(rect=(0, 0.07, 1, 1))
    return fig


def _check_figure(profiles: list[Profile]):
    plt = pyplot()
    fig, (a, b) = plt.subplots(1, 2, figsize=(12, 4))
    for prof, col in zip(profiles, ("tab:blue", "tab:orange")):
        th = np.degrees(np.arccos(prof.cos_t))
        lab = f"cutoff {prof.cutoff:g}°, beam {prof.beam:g}°"
        a.plot(th, prof.f, ".", ms=2, color=col, label=f"rendered, {lab}")
        tt = np.linspace(0, SPAN * prof.cutoff, 600)
        a.plot(tt, sf.mitsuba(np.cos(np.radians(tt)), prof.beam, prof.cutoff), "-", color="black", lw=0.8)
        b.plot(th, (prof.f - prof.formula) * 1e6, ".", ms=2, color=col, label=lab)
    a.set_xlabel("theta (degrees)")
    a.set_ylabel("f = pi L d^2 / (I cos_i)")
    a.set_title("Mitsuba's spot recovered from rendered radiance (black: its closed form)", fontsize=10)
    a.legend(fontsize=8)
    b.set_xlabel("theta (degrees)")
    b.set_ylabel("rendered - formula  (x 1e-6)")
    b.set_title("difference (float32 rendering)", fontsize=10)
    b.legend(fontsize=8)
    for ax in (a, b):
        ax.grid(alpha=0.25)
    fig.tight_layout()
    return fig


def _strip_figure(mits: np.ndarray, images: dict, beam: float, cutoff: float):
    plt = pyplot()
    n = len(images) + 1
    fig, axes = plt.subplots(2, n, figsize=(2.6 * n, 5.6))
    vmax = float(mits.max())
    axes[0, 0].imshow(mits, cmap="gray", vmin=0, vmax=vmax)
    axes[0, 0].set_title("Mitsuba spot", fontsize=9)
    diffs = {k: v - mits for k, v in images.items()}
    dmax = max(float(np.max(np.abs(d))) for d in diffs.values()) or 1.0
    for j, (k, img) in enumerate(images.items(), start=1):
        label = "d3d9, exponent 2\n(= URP/UE4/Frostbite)" if k == "d3d9" else f"adsref {k}"
        axes[0, j].imshow(img, cmap="gray", vmin=0, vmax=vmax)
        axes[0, j].set_title(label, fontsize=9)
        im = axes[1, j].imshow(diffs[k], cmap="RdBu_r", vmin=-dmax, vmax=dmax)
        axes[1, j].set_title(f"minus Mitsuba (max |.| {np.max(np.abs(diffs[k])):.2g})", fontsize=8)
    for ax in axes.ravel():
        ax.set_xticks([])
        ax.set_yticks([])
    axes[1, 0].axis("off")
    fig.colorbar(im, ax=axes[1, 0], location="left", fraction=0.5, label="adsref - Mitsuba (radiance)")
    fig.suptitle(f"plane lit by the spot (cutoff {cutoff:g}°, beam {beam:g}°), seen from above; "
                 "adsref renders vs Mitsuba at the same pixel centres", fontsize=10)
    return fig


def _pct(x: float) -> str:
    """``+9%``; ``0%`` below half a percent (no ``-0%``)."""
    return "0%" if abs(x) < 0.005 else f"{100 * x:+.0f}%"




def headline(profiles: list[Profile], all_results: dict, ident: dict, mits_img: np.ndarray,
             images: dict) -> dict[str, float]:
    """Per cone: the recovered profile's error and flux, every model's RMS, max, flux (naive, fit, free), its
    mid-penumbra factor and fitted parameters; the identities; the plane images' max differences."""
    h: dict[str, float] = {}
    for prof in profiles:
        key = cone_key(prof.beam, prof.cutoff)
        h[f"{key}mitsuba_profile_max_err"] = prof.max_err
        h[f"{key}mitsuba_flux_rel_err"] = prof.flux / sf.mitsuba_flux(prof.beam, prof.cutoff) - 1.0
        for name, r in all_results[(prof.beam, prof.cutoff)].items():
            for kind in ("naive", "fit", "free"):
                h[f"{key}rms_{kind}.{name}"] = r[kind].rms
                h[f"{key}max_{kind}.{name}"] = r[kind].max
                h[f"{key}flux_{kind}.{name}"] = r[kind].flux
            h[f"{key}mid_naive.{name}"] = r["naive"].mid
            for kind in ("fit", "free"):
                m = sf.MODELS[name]
                for k in (m.params if kind == "free" else m.free):
                    h[f"{key}{kind}.{name}.{k}"] = r[kind].params[k]
    h.update(ident)
    for k, img in images.items():
        h[f"image_max_err.{k}" + ("_exp2" if k == "d3d9" else "")] = float(np.max(np.abs(img - mits_img)))
    return h


def _agree(kind: str, res: dict) -> str:
    """The models within :data:`AGREE_RMS` of Mitsuba for fits of ``kind``."""
    return ", ".join(SHORT[n] for n in MODEL_NAMES if res[n][kind].rms < AGREE_RMS) or "none"


def _findings_same_cone(h: dict, n_rays: int, n_cones: int, beam0: float, cut0: float) -> list[str]:
    """Mitsuba's curve recovered; linear_angle is it; every other curve with the same cone, in shape and flux."""
    mid = (beam0 + cut0) / 2
    return [
        f"Mitsuba's `spot` is linear in the ANGLE between `beam_width` and `cutoff_angle` (half-angles): "
        f"recovered by rendering a Lambertian plane at {n_rays} points per cone, f = pi L d^2 / (I cos_i) matches "
        f"the closed form (cutoff - theta) / (cutoff - beam) to max error {h['mitsuba_profile_max_err']:.1e} "
        f"(float32), on {n_cones} cone{'s' if n_cones > 1 else ''}.",
        f"**adsref `linear_angle` matches Mitsuba's spot profile (it is the same curve)**: RMS "
        f"{h['rms_naive.linear_angle']:.1e}, max error {h['max_naive.linear_angle']:.1e} with the same cone; "
        f"the plane rendered by adsref matches Mitsuba's pixel-centre radiance to "
        f"{h['image_max_err.linear_angle']:.1e}.",
        f"**Every classic real-time curve disagrees with the same cone.** At mid-penumbra (theta = {mid:g}°, "
        f"Mitsuba 0.5): the linear cosine ramp (adsref `linear_cosine`, D3D9 Falloff 1) is "
        f"{_pct(h['mid_naive.linear_cosine'] / 0.5 - 1)}, smoothstep (adsref, three.js, Blender with the "
        f"exporter's blend) {_pct(h['mid_naive.smoothstep'] / 0.5 - 1)}, **the URP/UE4/Frostbite squared ramp "
        f"{_pct(h['mid_naive.squared_ramp'] / 0.5 - 1)} (too dark)**, Godot (attenuation 1) "
        f"{_pct(h['mid_naive.godot'] / 0.5 - 1)} (it has no inner angle and dims the whole cone); OpenGL "
        f"(exponent 0) is a hard-edged disc, RMS {h['rms_naive.opengl']:.3f}.",
        f"A mismatched falloff also changes the power: same-cone flux vs Mitsuba's is "
        f"{_pct(h['flux_naive.squared_ramp'] - 1)} for the squared ramp, {_pct(h['flux_naive.linear_cosine'] - 1)} "
        f"for the linear cosine ramp and for smoothstep (equal integrals), {_pct(h['flux_naive.godot'] - 1)} for "
        f"Godot, {_pct(h['flux_naive.opengl'] - 1)} for OpenGL's disc.",
    ]


def _findings_refitted(r0: dict, beam0: float, cut0: float) -> list[str]:
    """The best-matching parameters on the first cone, OpenGL's limits, and who agrees after each mapping."""
    fr = {n: r0[n]["fit"] for n in MODEL_NAMES}
    gl_fit, gl_free = r0["opengl"]["fit"], r0["opengl"]["free"]
    return [
        f"Best-matching parameters (same cone edge): only D3D9 / adsref `d3d9` (two shape parameters) gets close, "
        f"inner {fr['direct3d9'].params['inner']:.2f}° with Falloff {fr['direct3d9'].params['falloff']:.3f}, RMS "
        f"{fr['direct3d9'].rms:.4f}. The linear cosine ramp's best inner angle is "
        f"{fr['linear_cosine'].params['inner']:.2f}° (RMS {fr['linear_cosine'].rms:.4f}); smoothstep's "
        f"{fr['smoothstep'].params['inner']:.2f}° (three.js penumbra {fr['threejs'].params['penumbra']:.3f}, "
        f"Blender blend {fr['blender'].params['blend']:.3f}; RMS {fr['smoothstep'].rms:.4f}); "
        f"**URP/UE4/Frostbite's best inner angle is {fr['squared_ramp'].params['inner']:.2f}° (not {beam0:g}°), "
        f"still RMS {fr['squared_ramp'].rms:.3f}**: its penumbra is convex where Mitsuba's is straight; Godot's "
        f"best attenuation is {fr['godot'].params['attenuation']:.3f} (RMS {fr['godot'].rms:.3f}).",
        f"**OpenGL's cos^e cannot match** (a hard edge and no inner angle): with the same cutoff the best exponent "
        f"is {gl_fit.params['exponent']:.2f}, RMS {gl_fit.rms:.3f}, max error {gl_fit.max:.2f}; freeing the cutoff "
        f"too gives {gl_free.params['cutoff']:.2f}° and exponent {gl_free.params['exponent']:.2f}, still RMS "
        f"{gl_free.rms:.3f}.",
        f"Within RMS {AGREE_RMS} of Mitsuba (cutoff {cut0:g}°, beam {beam0:g}°): with the naive mapping "
        f"{_agree('naive', r0)}; refitted with the same edge {_agree('fit', r0)}; with the edge free too "
        f"{_agree('free', r0)}.",
    ]


def _finding_second_cone(h: dict, b1: float, c1: float, r1: dict) -> str:
    """The wide-penumbra cone: the same disagreements, and power curves that now beat the squared ramp."""
    k1 = cone_key(b1, c1)
    return (
        f"The second cone (cutoff {c1:g}°, beam {b1:g}°, a wide penumbra) shows it is not a one-cone "
        f"accident: recovered profile max error {h[k1 + 'mitsuba_profile_max_err']:.1e}; with the same cone "
        f"the linear cosine ramp is {_pct(h[k1 + 'mid_naive.linear_cosine'] / 0.5 - 1)} at mid-penumbra, "
        f"smoothstep {_pct(h[k1 + 'mid_naive.smoothstep'] / 0.5 - 1)}, the squared ramp "
        f"{_pct(h[k1 + 'mid_naive.squared_ramp'] / 0.5 - 1)} "
        f"(flux {_pct(h[k1 + 'flux_naive.squared_ramp'] - 1)}). "
        f"Over a wide penumbra a straight ramp in angle resembles a power of cos theta, so refitted "
        f"Godot (attenuation {r1['godot']['fit'].params['attenuation']:.3f}, "
        f"RMS {r1['godot']['fit'].rms:.3f}) and OpenGL (exponent {r1['opengl']['fit'].params['exponent']:.2f}, "
        f"RMS {r1['opengl']['fit'].rms:.3f}) "
        f"beat the squared ramp (best inner {r1['squared_ramp']['fit'].params['inner']:.2f}°, RMS "
        f"{r1['squared_ramp']['fit'].rms:.3f}); within RMS {AGREE_RMS} after refitting: {_agree('fit', r1)}.")


def findings(h: dict, cones, all_results: dict, id_rows: list, n_rays: int) -> list[str]:
    """The findings: the first cone, the ranking per cone, the second cone where there is one, the identities."""
    beam0, cut0 = cones[0]
    out = _findings_same_cone(h, n_rays, len(cones), beam0, cut0) + _findings_refitted(all_results[cones[0]],
                                                                                          beam0, cut0)
    for bc in cones:
        ranked = sorted(MODEL_NAMES, key=lambda n: all_results[bc][n]["fit"].rms)
        out.append(f"Ranking after refitting with the same edge (RMS), cutoff {bc[1]:g}°, beam {bc[0]:g}°: "
                   + ", ".join(f"{SHORT[n]} {all_results[bc][n]['fit'].rms:.3g}" for n in ranked) + ".")
    if len(cones) > 1:
        out.append(_finding_second_cone(h, *cones[1], all_results[cones[1]]))
    out.append(
        "Identities: adsref `d3d9` is Direct3D 9's model, URP/UE4/Frostbite is `d3d9` with exponent 2, three.js "
        "(penumbra = 1 - inner/outer) and Blender (the mitsuba-blender exporter's blend) are adsref `smoothstep` "
        f"(max differences {max(r[2] for r in id_rows[:-1]):.1e}); Godot with attenuation 1 is the linear "
        f"cosine ramp with inner angle 0 (to its 1e-4 clamp).")
    return out


def setup_text(mi_version: str, mi_variant: str, n_rays: int) -> str:
    """How Mitsuba's profile is measured, the error measure, the fits, the flux ratio and the naive mapping."""
    return (
        f"Mitsuba {mi_version} variant `{mi_variant}`. "
        f"A `spot` emitter (`intensity` = pi, `cutoff_angle` = outer, `beam_width` = inner, half-angles in "
        f"degrees) at height h = {HEIGHT:g} aims straight down at a `rectangle` with a `diffuse` BSDF "
        "(reflectance 1) under the `direct` integrator (emitter_samples 1, bsdf_samples 0). Exact points are "
        "evaluated by calling `integrator.sample(scene, sampler, ray)` on vertical rays (JIT variants: one "
        "batch; scalar variants: one call per ray), and the hit point is taken from Mitsuba's own "
        "`ray_intersect`. Lambert gives L = (1/pi) I f(theta) cos_i / d^2, so f = pi L d^2 / (I cos_i).\n\n"
        f"**Error measure**: theta in [0, {SPAN:g} x cutoff] sampled uniformly in cos theta, i.e. uniform in "
        f"solid angle ({n_rays} midpoints, golden-angle azimuths); RMS and max of f_model - f_Mitsuba over "
        "those samples (Mitsuba = the rendered values). **Fits** minimize that RMS (least squares): a coarse "
        "grid, then `scipy.optimize.minimize_scalar` (bounded) or Nelder-Mead with bounds. 'Same cone edge' "
        "frees the shape parameters (inner angle, exponent, penumbra, blend) and keeps the edge at Mitsuba's "
        f"cutoff; 'edge free' also frees the edge within [{EDGE_RANGE[0]:g}, {EDGE_RANGE[1]:g}] x cutoff. "
        "**Flux ratio**: int f dOmega of the model over the sphere (midpoint rule, 400k samples in cos theta) "
        "over Mitsuba's flux 2 pi I (1 - (sin tc - sin tb) / (tc - tb)) (the closed form integrated by parts). "
        "**Naive mapping**: the same cone; engines without an inner angle (OpenGL, Godot) keep their default "
        "shape parameter. Mitsuba is the ground truth for its own profile only: it is the physical renderer's "
        "emitter, not a measured lamp.")


def _probe_row(p: Profile, t: float, f: float) -> list:
    """``[theta, f rendered, formula, difference]`` of one probe."""
    formula = float(sf.mitsuba(math.cos(math.radians(t)), p.beam, p.cutoff))
    return [float(t), float(f), formula, float(f - formula)]


def mitsuba_section(profiles: list[Profile], h: dict) -> Section:
    """The recovered profile against Mitsuba's closed form: probes per cone, a summary, the check figure."""
    probes = [Table(f"Probes (cutoff {p.cutoff:g}°, beam {p.beam:g}°)",
                    ["theta (deg)", "f rendered", "formula", "difference"],
                    [_probe_row(p, t, f) for t, f in zip(p.probe_deg, p.probe_f)], fmt="{:.7g}") for p in profiles]
    summary = Table("Summary", ["cone (cutoff / beam)", "samples", "max abs(rendered - formula)",
                                "flux (rendered) / closed form - 1"],
                    [[f"{p.cutoff:g}° / {p.beam:g}°", len(p.f), h[cone_key(p.beam, p.cutoff) + "mitsuba_profile_max_err"],
                      h[cone_key(p.beam, p.cutoff) + "mitsuba_flux_rel_err"]] for p in profiles])
    return Section(
        "Mitsuba's spot, measured by rendering",
        "The recovered profile against the closed form of Mitsuba's spot (src/emitters/spot.cpp), at probe "
        "angles and over all samples. The residual "
        "is float32 rounding (radiance, intersection, Mitsuba's `acos`).",
        tables=probes + [summary],
        figures=[Figure("mitsuba_profile.png", "Mitsuba's spot recovered from rendered radiance against the "
                                               "formula (left) and the difference (right, x 1e-6).",
                        _check_figure(profiles))])


def cone_section(prof: Profile, res: dict) -> Section:
    """One cone: the naive mapping, the two refits, and the angular profiles figure."""
    beam, cutoff = prof.beam, prof.cutoff
    rows = [[SHORT[n], sf.MODELS[n].naive_note, res[n]["naive"].rms, res[n]["naive"].max,
             _pct(res[n]["naive"].mid / 0.5 - 1), res[n]["naive"].flux] for n in MODEL_NAMES]
    rows_fit, rows_free = ([[SHORT[n], _fmt_params(n, res[n][kind].params, beam, cutoff, kind == "free"),
                             res[n][kind].rms, res[n][kind].max, res[n][kind].flux] for n in MODEL_NAMES]
                           for kind in ("fit", "free"))
    return Section(
        f"Cone: cutoff {cutoff:g}°, beam {beam:g}°",
        "RMS and max over theta in [0, 1.1 cutoff], uniform in solid angle; 'mid-penumbra' is the model's "
        f"factor at theta = {(beam + cutoff) / 2:g}° relative to Mitsuba's 0.5; flux is relative to "
        "Mitsuba's. In the plots each model keeps one colour and line style in every panel; a box names the "
        "curves that coincide in that panel.",
        tables=[Table("Naive mapping (same cone)", ["model", "mapping", "RMS", "max", "mid-penumbra",
                                                     "flux ratio"], rows),
                Table("Best fit, same cone edge", ["model", "parameters", "RMS", "max", "flux ratio"], rows_fit),
                Table("Best fit, cone edge free", ["model", "parameters", "RMS", "max", "flux ratio"], rows_free)],
        figures=[Figure(f"profiles_{cutoff:g}_{beam:g}.png",
                        f"Angular profiles (top) and angular error profiles f_model - f_Mitsuba (bottom), "
                        f"cutoff {cutoff:g}°, beam {beam:g}° (dotted lines); circles: Mitsuba rendered.",
                        _profile_figure(prof, res, f"Spot falloff against Mitsuba's spot: cutoff {cutoff:g}°, "
                                                   f"beam {beam:g}°"))])


def plane_section(h: dict, mits_img: np.ndarray, images: dict, beam0: float, cut0: float) -> Section:
    """adsref's plane renders against Mitsuba's pixel-centre radiance."""
    size = mits_img.shape[0]
    return Section(
        "The plane as rendered",
        f"adsref renders ({size}x{size}, orthographic, from above, Phong shading, kd = 1) with its "
        "four falloffs on the same cone against Mitsuba's radiance traced through the same pixel centres. "
        "linear_angle differs only by float32 rounding; the others show their penumbra error as rings.",
        tables=[Table("Image difference (max abs(adsref - Mitsuba), radiance; peak ~ 1/h^2 = "
                      f"{1 / HEIGHT ** 2:g})", ["adsref falloff", "max abs difference"],
                      [[k if k != "d3d9" else "d3d9 (exponent 2)",
                        h[f"image_max_err.{k}" + ("_exp2" if k == "d3d9" else "")]] for k in images], fmt="{:.3g}")],
        figures=[Figure(f"plane_{cut0:g}_{beam0:g}.png", "Top: the lit plane; bottom: adsref minus Mitsuba.",
                        _strip_figure(mits_img, images, beam0, cut0))])


def notes_section(beam0: float, cut0: float) -> Section:
    """Angle conventions, and why the real-time curves are cosine ramps."""
    return Section(
        "Notes",
        "Angle conventions are the classic trap: D3D9 (`Theta`, `Phi`), Unity URP (`spotAngle`, "
        "`innerSpotAngle`) and Blender (`spot_size`) take FULL cone angles; OpenGL, three.js, Godot, UE4 and "
        "Mitsuba take half-angles (Mitsuba issue #1844 is this mistake). Passing a full angle where a "
        f"half-angle is expected doubles the cone: Mitsuba's flux at cutoff {2 * cut0:g}°, beam {2 * beam0:g}° "
        f"is {sf.mitsuba_flux(2 * beam0, 2 * cut0) / sf.mitsuba_flux(beam0, cut0):.2f} x that at "
        f"{cut0:g}°/{beam0:g}°.\n\n"
        "The real-time curves are cosine-space ramps because cos theta is a dot product in a shader; Mitsuba's "
        "ramp needs an `acos`. Linear-in-angle and linear-in-cosine differ most for wide penumbras (second "
        "cone). None of this says which is right for a real lamp: Mitsuba is the reference for Mitsuba's "
        "emitter.")


def study(mi, cones, profiles: list[Profile], all_results: dict, ident: tuple, mits_img: np.ndarray, images: dict,
          n_rays: int) -> Study:
    """The finished study (``mi``: the Mitsuba module, for its version and variant in the set-up)."""
    beam0, cut0 = cones[0]
    ident_h, id_rows = ident
    h = headline(profiles, all_results, ident_h, mits_img, images)
    sections = ([mitsuba_section(profiles, h)]
                + [cone_section(prof, all_results[(prof.beam, prof.cutoff)]) for prof in profiles]
                + [Section("Same curve, different names",
                           "Several engines share a curve under the naive mapping (max abs difference over the "
                           "first cone):",
                           tables=[Table("Identities", ["statement", "curves", "max abs difference"], id_rows,
                                         fmt="{:.2g}")]),
                   plane_section(h, mits_img, images, beam0, cut0), notes_section(beam0, cut0)])
    return Study(name="spot", title="Spot falloff: adsref's and the engines' curves against Mitsuba's spot",
                 setup=setup_text(mi.__version__ if hasattr(mi, "__version__") else "", mi.variant(), n_rays),
                 findings=findings(h, cones, all_results, id_rows, n_rays),
                 headline={k: float(v) for k, v in h.items()}, sections=sections)
