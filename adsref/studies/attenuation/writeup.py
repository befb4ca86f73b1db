"""The attenuation study's write-up: headline numbers, findings, the two tables and three figures."""

from __future__ import annotations

import numpy as np

from adsref.studies.attenuation.theory import (EXACT_INVERSE_SQUARE, FULL, INVERSE_SQUARE, NOT_INVERSE_SQUARE, RANGES,
                                               WITHIN, Candidate, Fits, exact)
from adsref.studies.writeup import Figure, Section, Study, Table, docstring_setup, plural, pyplot


def headline(cands: list[Candidate], fits: Fits, probe_err: float) -> dict[str, float]:
    """The numbers the tests check: the probe's deviation from ``1/d^2``, the lecture's polynomial fits, and
    per model its scale and RMS per range and its 10 % band."""
    coef_full = fits.poly_full
    out = {"mitsuba_probe_max_rel_err": probe_err,
           "poly_free.a0": float(coef_full[0] / coef_full[2]), "poly_free.a1": float(coef_full[1] / coef_full[2]),
           "poly_free.a2_scale": float(coef_full[2])}
    for name in RANGES:
        coef, rms, coef1, rms1, mx1 = fits.poly[name]
        out[f"poly_a0_1.{name}.rms"] = rms1
        out[f"poly_a0_1.{name}.a1"] = float(coef1[1])
        out[f"poly_a0_1.{name}.a2"] = float(coef1[2])
    for c in cands:
        key = c.label
        for name in RANGES:
            out[f"rms.{name}.{key}"] = fits.per_range[key, name][1]
            out[f"scale.{name}.{key}"] = fits.per_range[key, name][0]
        out[f"band_lo.{key}"], out[f"band_hi.{key}"] = fits.bands[key]
    return out


def _findings_lecture(h: dict, fits: Fits, probe_err: float) -> list[str]:
    """Mitsuba's law is inverse square; the lecture's polynomial contains it, and with ``a0 = 1`` cannot."""
    return [
        f"Mitsuba's point light is inverse square to float32 precision: max relative deviation "
        f"{probe_err:.1e} over {FULL[0]:g}-{FULL[1]:g} m. It is the physics every model is measured against.",
        f"The lecture's model contains physics exactly: fitting 1/(a0 + a1 d + a2 d^2) freely recovers "
        f"a0/a2 = {h['poly_free.a0']:.1e}, a1/a2 = {h['poly_free.a1']:.1e} (i.e. [0, 0, 1]). "
        f"With a0 = 1 (full brightness at the light, OpenGL/Ogre style, the light's colour kept as its intensity) "
        f"the best a1, a2 leave RMS errors of "
        + ", ".join(f"{fits.poly[n][3] * 100:.3g} % ({n})" for n in RANGES) + ". Near the light no a1, a2 can help: "
        "the factor is at most 1 while physics is 1/d^2, so the error is at least 1 - d^2 for d < 1 m; far away "
        "the a0 = 1 bias fades like 1/d^2.",
    ]


def _finding_range(name: str, lo: float, hi: float, cands: list[Candidate], fits: Fits) -> str:
    """The ranking in one range among the models that reach well beyond it (twice its far end)."""
    rms = {c.label: fits.per_range[c.label, name][1] for c in cands}
    pool = sorted((c for c in cands if c.reach >= 2 * hi and not exact(c)), key=lambda c: rms[c.label])
    left_out = sum(1 for c in cands if c.reach < 2 * hi)
    good = [c.label for c in pool if rms[c.label] < WITHIN]
    non = [c for c in pool if c.family == NOT_INVERSE_SQUARE]
    reach = "that reaches" if len(pool) == 1 else "that reach"
    text = (f"{name} ({lo:g}-{hi:g} m): of the {plural(len(pool), 'model')} {reach} beyond {2 * hi:g} m, "
            f"{len(good)} {'is' if len(good) == 1 else 'are'} within {WITHIN * 100:g} % RMS of physics"
            + (f" ({', '.join(good)})" if good else ""))
    if non:
        text += f"; the best falloff that is not inverse square is {non[0].label} (RMS {rms[non[0].label] * 100:.3g} %)"
    text += f"; worst {pool[-1].label} (RMS {rms[pool[-1].label] * 100:.3g} %)."
    if left_out:
        text += (f" {left_out} setting{'s' if left_out > 1 else ''} with a radius or range under {2 * hi:g} m "
                 f"{'are' if left_out > 1 else 'is'} left out: they cut off in or near this range by design "
                 f"(the band columns show where).")
    return text


def _findings_windows(cands: list[Candidate], fits: Fits) -> list[str]:
    """Windowed inverse-square models, near-field clamps, and the falloffs that are not inverse square."""
    lo, hi = fits.bands["UE4 radius 10"]
    three_lo = fits.bands["three.js physical, distance 10"][0]
    return [
        f"Windowed inverse-square models (UE4, Frostbite, URP, Godot decay 2, three.js with a distance, EEVEE) are "
        f"physics up to their window: UE4 radius 10 stays within 10 % from {lo:.3g} m to {hi:.3g} m (the window "
        f"(1 - (d/r)^4)^2 is 0.9 at d = {(1 - np.sqrt(0.9)) ** 0.25:.3f} r) and is 0 beyond r. D3D9's Range is a "
        f"hard cut with no fade.",
        f"Near-field clamps bend the law close to the light: UE4's 1 cm^2 bias costs 10 % at {lo * 100:.2g} cm, "
        f"three.js's max(d^2, 0.01) flattens it below 10 cm (its 10 % band starts at {three_lo * 100:.2g} "
        f"cm), Frostbite's max(d^2, 1e-4) only below 1 cm.",
        "Falloffs that are not inverse square (Ogre's table, OpenGL (1, 0, 1), three.js legacy, Godot's default decay "
        "1) miss physics in the mid range (0.5-5 m) even with their best light scale: RMS " + ", ".join(
            f"{c.label} {fits.per_range[c.label, 'mid'][1] * 100:.0f} %" for c in cands
            if c.family == NOT_INVERSE_SQUARE)
        + ". OpenGL (1, 0, 1) = 1/(1 + d^2) becomes inverse square only where d^2 >> 1 (RMS "
        f"{fits.per_range[cands[1].label, 'far'][1] * 100:.2g} % over the far range).",
    ]


def findings(h: dict, cands: list[Candidate], fits: Fits, probe_err: float) -> list[str]:
    """The findings, in order: the reference, the lecture's polynomial, one ranking per range, the windows."""
    return (_findings_lecture(h, fits, probe_err)
            + [_finding_range(name, lo, hi, cands, fits) for name, (lo, hi) in RANGES.items()]
            + _findings_windows(cands, fits))


def fit_table(cands: list[Candidate], fits: Fits) -> Table:
    """Per model and range: the best light scale, RMS and max relative error; and the 10 % band."""
    rows = []
    for c in cands:
        row = [c.label, c.family]
        for name in RANGES:
            s, rms, mx = fits.per_range[c.label, name]
            row += [s, rms * 100, mx * 100]
        rows.append(row + list(fits.bands[c.label]))
    cols = ["model", "family"]
    for name in RANGES:
        cols += [f"{name} scale", f"{name} RMS %", f"{name} max %"]
    cols += ["10 % band from (m)", "to (m)"]
    return Table("Best light scale and relative error per range", cols, rows,
                 note="scale: the least-squares light scale for that range; RMS and max: relative error of the "
                      "shaded value against Mitsuba's inverse square after that scale; 10 % band: with the "
                      "mid-range scale, the distances around the best fit where the error stays within 10 %.")


def poly_table(fits: Fits) -> Table:
    """The lecture's ``[a0, a1, a2]`` per range: fitted freely and with ``a0 = 1``."""
    rows = []
    for name, (lo, hi) in RANGES.items():
        coef, rms, coef1, rms1, mx1 = fits.poly[name]
        rows.append([f"{name} ({lo:g}-{hi:g} m)", f"[{coef[0]:.2g}, {coef[1]:.2g}, {coef[2]:.6g}]", rms * 100,
                     f"[1, {coef1[1]:.4g}, {coef1[2]:.4g}]", rms1 * 100, mx1 * 100])
    return Table("The lecture's [a0, a1, a2] fitted to physics", ["range", "free fit", "RMS %",
                                                                    "fit with a0 = 1", "RMS %", "max %"],
                 rows, note="free fit: all three coefficients (a light scale folded in), which recovers "
                            "[0, 0, 1] up to the optimizer's tolerance; a0 = 1: a1 and a2 only, the light's "
                            "colour kept as its physical intensity.")


def error_figure(d, curves, cands) -> Figure:
    plt = pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.6), sharey=True)
    for ax, fams in zip(axes, ((EXACT_INVERSE_SQUARE, INVERSE_SQUARE), (NOT_INVERSE_SQUARE,))):
        for c in cands:
            if c.family in fams:
                ax.plot(d, np.clip(curves[c.label] * 100, -100, 300), label=c.label, lw=1.2)
        for name, (lo, hi) in RANGES.items():
            ax.axvspan(lo, hi, alpha=0.06 if name == "mid" else 0.0, color="k")
        ax.axhspan(-10, 10, color="green", alpha=0.08)
        ax.set_xscale("log")
        ax.set_xlabel("distance d (m)")
        ax.set_title("inverse square, exact or with a window or clamp" if len(fams) > 1 else fams[0], fontsize=10)
        ax.legend(fontsize=6.5, ncol=2, loc="upper left")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("relative error vs Mitsuba (%), mid-range scale")
    axes[0].set_ylim(-105, 300)
    fig.tight_layout()
    return Figure("attenuation_error.png", "Relative error of each model against Mitsuba's inverse square (green: "
                  "within 10 %; shaded: the mid range the scale was fitted on).", fig)


def curve_figure(d, ref, att, fits, cands) -> Figure:
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7.5, 4.6))
    ax.plot(d, ref, "k.", ms=3, label="Mitsuba point light (probe)")
    for c in cands:
        if c.label in ("UE4 radius 10",) or c.label.startswith(("Ogre table, range 100", "OpenGL", "three.js legacy, distance 10",
                               "Godot range 10, decay 1", "D3D9 1/d^2, range 10")):
            ax.plot(d, fits[c.label, "mid"][0] * att[c.label], lw=1.2, label=c.label)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_ylim(ref.min() / 10, ref.max() * 3)
    ax.set_xlabel("distance d (m)")
    ax.set_ylabel("attenuation x best mid-range scale")
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    return Figure("attenuation_curves.png", "The distance laws themselves (log-log): physics is the straight line of "
                  "slope -2.", fig)



def strip_figure(imgs: list[tuple[str, np.ndarray]], ue4_band: tuple[float, float]) -> Figure:
    """The floor strip (:func:`adsref.studies.attenuation.measure.floor_strip`), one exposure for all panels."""
    from adsref.materials.colors import to_srgb8

    plt = pyplot()
    fig, axes = plt.subplots(1, len(imgs), figsize=(3.0 * len(imgs), 2.3))
    for ax, (label, img) in zip(axes, imgs):
        ax.imshow(to_srgb8(img * 0.5))
        ax.set_title(label, fontsize=8)
        ax.axis("off")
    fig.tight_layout()
    return Figure("attenuation_floor.png", "A floor under a point light 0.5 m up (same exposure; the unitless models "
                  f"are scaled to match physics at 1.5 m). UE4 radius 10 is within 10 % of physics from "
                  f"{ue4_band[0]:.2g} m to {ue4_band[1]:.2g} m and fades to 0 at 10 m; the legacy tables are too "
                  "bright far away.", fig)


def study(doc: str, d: np.ndarray, ref: np.ndarray, att: dict, cands: list[Candidate], fits: Fits,
          strip: list, timings: dict) -> Study:
    """The finished study: ``doc`` is the study's docstring (its set-up text), the rest what ``run`` measured."""
    probe_err = float(np.max(np.abs(ref * d * d - 1.0)))
    h = headline(cands, fits, probe_err)
    figs = [error_figure(d, fits.curves, cands), curve_figure(d, ref, att, fits.per_range, cands),
            strip_figure(strip, fits.bands["UE4 radius 10"])]
    setup = (docstring_setup(doc) + "\n\n"
             f"Distances: {len(d)} values log-spaced over {FULL[0]:g}-{FULL[1]:g} m; ranges "
             + ", ".join(f"{k} {a:g}-{b:g} m" for k, (a, b) in RANGES.items())
             + ". Engine parameters are in metres (UE4's DistanceBiasSqr of 1 cm^2 becomes bias = 1e-4 m^2).")
    arrays = {"distance_m": d, "mitsuba_inverse_square": ref,
              **{f"residual_mid_scale: {c.label}": fits.curves[c.label] for c in cands}}
    return Study(name="attenuation", title="Distance attenuation: engine models against inverse-square physics",
                 setup=setup, findings=findings(h, cands, fits, probe_err), headline=h, timings=timings,
                 arrays=arrays,
                 sections=[Section("Fits per range", "Every model gets the light scale that suits it best in each "
                                   "range, so the table shows shape errors only, not unit conventions.",
                                   [fit_table(cands, fits)]),
                           Section("The lecture's polynomial", "", [poly_table(fits)]),
                           Section("Where each model breaks", "Relative error against Mitsuba over the whole "
                                   "distance span, each model at its mid-range scale: the cut-offs (windows and "
                                   "ranges) on the right, the near-field bias of a0 > 0 models on the left. "
                                   "The command also writes `arrays.npz`: the distances, Mitsuba's law and every "
                                   "model's residual per distance.",
                                   figures=figs)])
