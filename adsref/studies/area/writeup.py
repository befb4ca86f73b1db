"""The area study's write-up: headline numbers, findings, tables and the three figures."""

from __future__ import annotations

import numpy as np

from adsref.studies.area.measure import Convergence
from adsref.studies.area.theory import LectureLight, PointLimit
from adsref.studies.writeup import Figure, Section, Study, Table, docstring_setup, pyplot


def headline(E_anchor: float, cv: Convergence, lec: LectureLight, pt: PointLimit) -> dict[str, float]:
    """The numbers the tests check."""
    return {"anchor_irradiance": E_anchor, "mitsuba_mean_bias": cv.ratios[-1] - 1.0,
            "mitsuba_rel_rmse_max_spp": cv.rel_rmse[-1], "mitsuba_rmse_slope": cv.slope,
            "lecture_power_inside_footprint": lec.frac_inside, "lecture_centre_ratio": lec.L / lec.centre,
            "lecture_rms_rel": lec.rms_rel, "point_err_at_5": pt.e5, "point_1pct_ratio": pt.d1,
            "point_10pct_ratio": pt.d10, "adsref_ms": cv.ads.timings["total"] * 1e3}


def findings(E_anchor: float, cv: Convergence, lec: LectureLight, pt: PointLimit) -> list[str]:
    """One finding per question of the study's docstring."""
    ms = cv.ads.timings["total"] * 1e3
    return [
        f"adsref's rectangular emitter is exact: Lambert's formula gives E = {E_anchor:.6f} for a "
        f"2 x 2 square centred 1 above the point (quadrature of the same integral: 1.740840), and against "
        f"Mitsuba's area emitter the error falls as "
        f"spp^{cv.slope:.2f} (Monte Carlo gives -0.5; Mitsuba's stratified multijitter sampler does better) to "
        f"{cv.rel_rmse[-1] * 100:.2g} % relative RMSE at {cv.spps[-1]} spp "
        f"with a mean bias of {(cv.ratios[-1] - 1) * 100:+.2g} %: what is left is Mitsuba's noise. adsref renders the "
        f"noise-free image in {ms:.0f} ms; Mitsuba took {cv.seconds[-1]:.2f} s for {cv.spps[-1]} spp.",
        f"The lecture's area light (directional rays through the rectangle) is not an area light: for a 1 m square "
        f"1 m above the floor carrying the same power, it puts all of it inside the footprint, uniformly, while "
        f"physically only {lec.frac_inside * 100:.0f} % lands there; it is {lec.L / lec.centre:.2f} x too bright "
        f"under the centre and 0 outside, where the real light still gives {lec.edge / lec.centre * 100:.0f} % of "
        f"the centre value at {lec.half:g} m off-axis. RMS error relative to the mean: {lec.rms_rel * 100:.0f} %.",
        f"A rectangle may be treated as a point light (I = L A, inverse square) beyond about {pt.d1:.1f} x its size "
        f"on its axis for 1 % error ({pt.d10:.2f} x for 10 %); at the rule-of-thumb 5 x the error is "
        f"{pt.e5 * 100:.2f} %.",
    ]


def images_figure(cv: Convergence) -> Figure:
    """adsref, Mitsuba at the fewest and the most spp, and their difference, one exposure."""
    from adsref.materials.colors import to_srgb8

    plt = pyplot()
    ads, best = cv.ads.rgb, cv.images[cv.spps[-1]]
    expo = 1.0 / max(float(np.percentile(ads, 99)), 1e-6)
    fig, axes = plt.subplots(1, 4, figsize=(13, 3.4))
    panels = [("adsref (exact)", ads), (f"Mitsuba {cv.spps[0]} spp", cv.images[cv.spps[0]]),
              (f"Mitsuba {cv.spps[-1]} spp", best)]
    for ax, (label, img) in zip(axes, panels):
        ax.imshow(to_srgb8(img * expo))
        ax.set_title(label, fontsize=9)
        ax.axis("off")
    im = axes[3].imshow(np.abs(best - ads).mean(-1) * expo, cmap="magma")
    axes[3].set_title(f"|Mitsuba {cv.spps[-1]} - adsref| (same exposure)", fontsize=9)
    axes[3].axis("off")
    fig.colorbar(im, ax=axes[3], fraction=0.046)
    fig.tight_layout()
    return Figure("area_images.png", "area_lambert.toml: the tilted rectangle dips below the floor, so "
                  "every pixel's horizon cuts it.", fig)


def convergence_figure(cv: Convergence) -> Figure:
    """Mitsuba's relative RMSE against spp (with the ``spp^-1/2`` line) and against run time."""
    plt = pyplot()
    spps, rr, total = cv.spps, np.array(cv.rel_rmse) * 100, cv.ads.timings["total"]
    fig, ax = plt.subplots(1, 2, figsize=(11, 3.8))
    ax[0].loglog(spps, rr, "o-", label="Mitsuba vs adsref")
    ax[0].loglog(spps, rr[0] * (np.array(spps) / spps[0]) ** -0.5, "k--", lw=0.8, label="spp^-1/2")
    ax[0].set_xlabel("Mitsuba samples per pixel")
    ax[0].set_ylabel("relative RMSE (%)")
    ax[0].legend(fontsize=8)
    ax[0].grid(alpha=0.3, which="both")
    ax[1].loglog(cv.seconds, rr, "o-", label="Mitsuba (error vs time)")
    ax[1].axvline(total, color="C1", label=f"adsref: exact, {total * 1e3:.0f} ms")
    ax[1].set_xlabel("seconds")
    ax[1].legend(fontsize=8)
    ax[1].grid(alpha=0.3, which="both")
    fig.tight_layout()
    return Figure("area_convergence.png", "Mitsuba converges to adsref's closed form: error against spp and "
                  "against run time.", fig)


def profiles_figure(lec: LectureLight, pt: PointLimit) -> Figure:
    """The floor profile under the centre (exact, lecture, far field) and the point-light error by distance."""
    plt = pyplot()
    x, k = lec.x, len(lec.x)
    fig, ax = plt.subplots(1, 2, figsize=(11, 3.8))
    ax[0].plot(x, lec.F[k // 2], label="Lambertian rectangle (exact)")
    ax[0].plot(x, lec.lecture[k // 2], label="lecture's area light, same power")
    ax[0].plot(x, 1.0 / (np.pi * (1 + x * x) ** 2), ":", label="point light I = L A (far-field)")
    ax[0].set_xlabel("floor position across the light (m)")
    ax[0].set_ylabel("kd-normalized radiance (L = 1)")
    ax[0].legend(fontsize=8)
    ax[0].grid(alpha=0.3)
    ax[1].loglog(pt.ratios, np.abs(pt.err) * 100)
    ax[1].axhline(1, color="k", lw=0.6)
    ax[1].axvline(5, color="k", lw=0.6, ls="--")
    ax[1].set_xlabel("distance / rectangle size (on axis)")
    ax[1].set_ylabel("point-light approximation error (%)")
    ax[1].grid(alpha=0.3, which="both")
    fig.tight_layout()
    return Figure("area_profiles.png", "Left: a 1 m square 1 m above the floor, profile through the centre. Right: "
                  "when the point-light approximation is good enough.", fig)


def tables(cv: Convergence, lec: LectureLight, pt: PointLimit) -> tuple[Table, Table, Table]:
    """Mitsuba's convergence, the lecture's light in numbers, and the point-light error by distance."""
    conv = Table("adsref's exact rectangle against Mitsuba's area emitter (area_lambert.toml)",
                 ["Mitsuba spp", "Mitsuba seconds", "relative RMSE %", "mean bias %"],
                 [[spp, s, rr * 100, (ratio - 1) * 100]
                  for spp, s, rr, ratio in zip(cv.spps, cv.seconds, cv.rel_rmse, cv.ratios)],
                 note=f"adsref: {cv.ads.timings['total'] * 1e3:.1f} ms for the same image (noise-free). "
                      f"Relative RMSE = RMS pixel difference / mean pixel value, over covered interior "
                      f"pixels; mean bias = mean(Mitsuba) / mean(adsref) - 1. Mitsuba variant "
                      f"{cv.variant}.")
    lect = Table("The lecture's area light against a Lambertian rectangle (1 m square, 1 m up, same power)",
                 ["quantity", "value"],
                 [["physical power inside the footprint", f"{lec.frac_inside * 100:.1f} %"],
                  [f"physical power within the {2 * lec.half:g} m x {2 * lec.half:g} m view",
                   f"{lec.frac_view * 100:.1f} %"],
                  ["lecture / physical under the centre", f"{lec.L / lec.centre:.3f}"],
                  ["RMS difference / mean (view)", f"{lec.rms_rel * 100:.1f} %"]])
    point = Table("Point-light approximation on the axis of a square", ["distance / size", "error %"],
                  [[float(r), float(e) * 100] for r, e in zip(pt.ratios[::6], pt.err[::6])])
    return conv, lect, point


def study(doc: str, scene, E_anchor: float, cv: Convergence, lec: LectureLight, pt: PointLimit,
          timings: dict) -> Study:
    """The finished study; ``doc`` is the study's docstring (its set-up text)."""
    conv, lect, point = tables(cv, lec, pt)
    setup = (docstring_setup(doc) + "\n\n"
             f"Mitsuba: {cv.variant}, `direct` integrator with one emitter and one BSDF sample (MIS), box filter; "
             f"spp {', '.join(map(str, cv.spps))}. adsref: ssaa {scene.render.ssaa}, Phong shading.")
    return Study(name="area", title="The area light: an exact rectangular emitter, the lecture's model, and "
                 "the point-light limit", setup=setup, findings=findings(E_anchor, cv, lec, pt),
                 headline=headline(E_anchor, cv, lec, pt), timings=timings,
                 sections=[Section("adsref's rectangle against Mitsuba", "", [conv],
                                   [images_figure(cv), convergence_figure(cv)]),
                           Section("The lecture's area light", "", [lect], [profiles_figure(lec, pt)]),
                           Section("The point-light limit", "", [point])])
