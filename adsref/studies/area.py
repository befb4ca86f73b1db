"""Study: the area light (``adsref study area``).

Three questions:

1. Is adsref's rectangular Lambertian emitter (``type = "rectangle"``: Lambert's polygon formula with
   horizon clipping, :func:`adsref.lights.incident.rectangle_form_factor`) exact?  Checked against anchors
   section 7's value and, on configs/area_lambert.toml, against Mitsuba's ``area`` emitter on a
   ``rectangle`` (direct illumination with MIS) as its samples per pixel grow: the error must fall like
   ``1/sqrt(spp)`` towards zero, with no bias left.
2. How far is the lecture's area light (directional rays through a rectangle) from a real one?  The same
   rectangle 1 m above a floor, the lecture's light pointing straight down with the colour that carries the
   same power (``c = L``: all of a rectangle's power lands on an infinite floor, ``int F dA = A``).
3. When may a rectangle be treated as a point light?  On its axis, the exact form factor against the point
   approximation ``F = A cos cos' / (pi d^2)`` as the distance grows (the "five times" rule of thumb).
"""

from __future__ import annotations

import numpy as np
from scipy.stats import linregress

from adsref.lights.incident import rectangle_form_factor
from adsref.scene.model import RectangleLight
from adsref.studies.writeup import Figure, Section, Study, Table, Timer, pyplot


def on_axis_point_error(ratios: np.ndarray, side: float = 1.0) -> np.ndarray:
    """Relative error of the point approximation ``A / (pi h^2)`` against the exact form factor of a square of
    side ``side`` seen on its axis from height ``h = ratio * side`` (facing it)."""
    h = np.asarray(ratios, dtype=np.float64) * side
    light = RectangleLight(center=(0.0, 0.0, 0.0), edge1=(side, 0.0, 0.0), edge2=(0.0, 0.0, side))  # emits -y
    P = np.zeros((3, len(h)))
    P[1] = -h
    n = np.zeros((3, len(h)))
    n[1] = 1.0
    exact = rectangle_form_factor(light, P, n)
    return side * side / (np.pi * h * h) / exact - 1.0


def _floor(light: RectangleLight, half: float, k: int):
    """The form factor on a k x k grid of floor points (y = 0, normal +y) over [-half, half]^2."""
    x = (np.arange(k) + 0.5) / k * 2 * half - half
    X, Z = np.meshgrid(x, x)
    P = np.stack([X.ravel(), np.zeros(X.size), Z.ravel()])
    n = np.zeros_like(P)
    n[1] = 1.0
    return x, rectangle_form_factor(light, P, n).reshape(k, k)


def run(quick: bool = False, variant: str | None = None, progress=None) -> Study:
    from adsref import load_scene, render
    from adsref.materials.colors import to_srgb8
    from adsref.harness.mitsuba import render_mitsuba
    from adsref.testing import interior_mask
    from adsref.studies import _configs

    say = progress or (lambda msg: None)
    timer = Timer()

    # 1. exactness --------------------------------------------------------------------------------------------
    anchor = RectangleLight(center=(0, 0, 1), edge1=(2, 0, 0), edge2=(0, -2, 0))
    E_anchor = float(rectangle_form_factor(anchor, np.zeros((3, 1)), np.array([[0.0], [0.0], [1.0]]))[0] * np.pi)

    scene = load_scene(_configs() / "area_lambert.toml")
    with timer("adsref render"):
        ads = render(scene)
    mask = interior_mask(ads) & (ads.coverage == 1)
    spps = (4, 16, 64) if quick else (4, 16, 64, 256, 1024)
    rows, rel_rmse, ratios, secs = [], [], [], []
    mits = {}
    for spp in spps:
        say(f"Mitsuba area emitter at {spp} spp")
        with timer(f"Mitsuba {spp} spp"):
            m = render_mitsuba(scene, spp=spp, variant=variant, quiet=True)
        mits[spp] = m.rgb
        diff = (m.rgb - ads.rgb)[mask]
        rr = float(np.sqrt(np.mean(diff ** 2)) / np.mean(ads.rgb[mask]))
        ratio = float(m.rgb[mask].mean() / ads.rgb[mask].mean())
        rel_rmse.append(rr)
        ratios.append(ratio)
        secs.append(m.seconds)
        rows.append([spp, m.seconds, rr * 100, (ratio - 1) * 100])
    fit = linregress(np.log(spps), np.log(rel_rmse))
    conv_table = Table("adsref's exact rectangle against Mitsuba's area emitter (configs/area_lambert.toml)",
                       ["Mitsuba spp", "Mitsuba seconds", "relative RMSE %", "mean bias %"], rows,
                       note=f"adsref: {ads.timings['total'] * 1e3:.1f} ms for the same image (noise-free). "
                            f"Relative RMSE = RMS pixel difference / mean pixel value, over covered interior "
                            f"pixels; mean bias = mean(Mitsuba) / mean(adsref) - 1. Mitsuba variant "
                            f"{m.variant}.")

    # 2. the lecture's area light -----------------------------------------------------------------------------
    k = 80 if quick else 200  # cell edges on the footprint boundary (|x| = 0.5)
    half = 2.0
    L = 1.0
    rect = RectangleLight(center=(0.0, 1.0, 0.0), edge1=(1.0, 0.0, 0.0), edge2=(0.0, 0.0, 1.0), color=(L, L, L))
    x, F = _floor(rect, half, k)
    inside = (np.abs(x)[None, :] <= 0.5) & (np.abs(x)[:, None] <= 0.5)
    cell = (2 * half / k) ** 2
    frac_inside = float(F[inside].sum() * cell / 1.0)          # / A (= 1 m^2): power inside the footprint
    frac_view = float(F.sum() * cell)
    lecture = np.where(inside, L, 0.0)                          # c = L: same power on the infinite floor
    centre = float(rectangle_form_factor(rect, np.zeros((3, 1)), np.array([[0.0], [1.0], [0.0]]))[0])
    rms_rel = float(np.sqrt(np.mean((lecture - F) ** 2)) / np.mean(F))
    edge = float(rectangle_form_factor(rect, np.array([[half], [0.0], [0.0]]), np.array([[0.0], [1.0], [0.0]]))[0])

    # 3. point approximation ----------------------------------------------------------------------------------
    rat = np.geomspace(0.25, 20, 60)
    perr = on_axis_point_error(rat)
    d1 = float(np.interp(0.01, perr[::-1], rat[::-1]))          # perr decreases with distance
    d10 = float(np.interp(0.10, perr[::-1], rat[::-1]))
    e5 = float(on_axis_point_error(np.array([5.0]))[0])

    headline = {"anchor_irradiance": E_anchor, "mitsuba_mean_bias": ratios[-1] - 1.0,
                "mitsuba_rel_rmse_max_spp": rel_rmse[-1], "mitsuba_rmse_slope": float(fit.slope),
                "lecture_power_inside_footprint": frac_inside, "lecture_centre_ratio": L / centre,
                "lecture_rms_rel": rms_rel, "point_err_at_5": e5, "point_1pct_ratio": d1, "point_10pct_ratio": d10,
                "adsref_ms": ads.timings["total"] * 1e3}
    findings = [
        f"adsref's rectangular emitter is exact: Lambert's formula gives E = {E_anchor:.6f} for anchors section 7's "
        f"unit square at height 1 (quadrature: 1.740840), and against Mitsuba's area emitter the error falls as "
        f"spp^{fit.slope:.2f} (Monte Carlo gives -0.5; Mitsuba's stratified multijitter sampler does better) to {rel_rmse[-1] * 100:.2g} % relative RMSE at {spps[-1]} spp "
        f"with a mean bias of {(ratios[-1] - 1) * 100:+.2g} %: what is left is Mitsuba's noise. adsref renders the "
        f"noise-free image in {ads.timings['total'] * 1e3:.0f} ms; Mitsuba took {secs[-1]:.2f} s for {spps[-1]} spp.",
        f"The lecture's area light (directional rays through the rectangle) is not an area light: for a 1 m square "
        f"1 m above the floor carrying the same power, it puts all of it inside the footprint, uniformly, while "
        f"physically only {frac_inside * 100:.0f} % lands there; it is {L / centre:.2f} x too bright under the "
        f"centre and 0 outside, where the real light still gives {edge / centre * 100:.0f} % of the centre "
        f"value at {half:g} m off-axis. RMS error relative to the mean: {rms_rel * 100:.0f} %.",
        f"A rectangle may be treated as a point light (I = L A, inverse square) beyond about {d1:.1f} x its size on "
        f"its axis for 1 % error ({d10:.2f} x for 10 %); at the rule-of-thumb 5 x the error is {e5 * 100:.2f} %.",
    ]

    # pictures ------------------------------------------------------------------------------------------------
    plt = pyplot()
    best = mits[spps[-1]]
    expo = 1.0 / max(float(np.percentile(ads.rgb, 99)), 1e-6)
    fig, axes = plt.subplots(1, 4, figsize=(13, 3.4))
    panels = [("adsref (exact)", ads.rgb), (f"Mitsuba {spps[0]} spp", mits[spps[0]]), (f"Mitsuba {spps[-1]} spp", best)]
    for ax, (label, img) in zip(axes, panels):
        ax.imshow(to_srgb8(img * expo))
        ax.set_title(label, fontsize=9)
        ax.axis("off")
    im = axes[3].imshow(np.abs(best - ads.rgb).mean(-1) * expo, cmap="magma")
    axes[3].set_title(f"|Mitsuba {spps[-1]} - adsref| (same exposure)", fontsize=9)
    axes[3].axis("off")
    fig.colorbar(im, ax=axes[3], fraction=0.046)
    fig.tight_layout()
    f_imgs = Figure("area_images.png", "configs/area_lambert.toml: the tilted rectangle dips below the floor, so "
                    "every pixel's horizon cuts it.", fig)

    fig, ax = plt.subplots(1, 2, figsize=(11, 3.8))
    ax[0].loglog(spps, np.array(rel_rmse) * 100, "o-", label="Mitsuba vs adsref")
    ax[0].loglog(spps, rel_rmse[0] * 100 * (np.array(spps) / spps[0]) ** -0.5, "k--", lw=0.8, label="spp^-1/2")
    ax[0].set_xlabel("Mitsuba samples per pixel")
    ax[0].set_ylabel("relative RMSE (%)")
    ax[0].legend(fontsize=8)
    ax[0].grid(alpha=0.3, which="both")
    ax[1].loglog(secs, np.array(rel_rmse) * 100, "o-", label="Mitsuba (error vs time)")
    ax[1].axvline(ads.timings["total"], color="C1", label=f"adsref: exact, {ads.timings['total'] * 1e3:.0f} ms")
    ax[1].set_xlabel("seconds")
    ax[1].legend(fontsize=8)
    ax[1].grid(alpha=0.3, which="both")
    fig.tight_layout()
    f_conv = Figure("area_convergence.png", "Mitsuba converges to adsref's closed form: error against spp and "
                    "against run time.", fig)

    fig, ax = plt.subplots(1, 2, figsize=(11, 3.8))
    ax[0].plot(x, F[k // 2], label="Lambertian rectangle (exact)")
    ax[0].plot(x, lecture[k // 2], label="lecture's area light, same power")
    ax[0].plot(x, 1.0 / (np.pi * (1 + x * x) ** 2), ":", label="point light I = L A (far-field)")
    ax[0].set_xlabel("floor position across the light (m)")
    ax[0].set_ylabel("kd-normalized radiance (L = 1)")
    ax[0].legend(fontsize=8)
    ax[0].grid(alpha=0.3)
    ax[1].loglog(rat, np.abs(perr) * 100)
    ax[1].axhline(1, color="k", lw=0.6)
    ax[1].axvline(5, color="k", lw=0.6, ls="--")
    ax[1].set_xlabel("distance / rectangle size (on axis)")
    ax[1].set_ylabel("point-light approximation error (%)")
    ax[1].grid(alpha=0.3, which="both")
    fig.tight_layout()
    f_prof = Figure("area_profiles.png", "Left: a 1 m square 1 m above the floor, profile through the centre. Right: "
                    "when the point-light approximation is good enough.", fig)

    lect_table = Table("The lecture's area light against a Lambertian rectangle (1 m square, 1 m up, same power)",
                       ["quantity", "value"],
                       [["physical power inside the footprint", f"{frac_inside * 100:.1f} %"],
                        [f"physical power within the {2 * half:g} m x {2 * half:g} m view", f"{frac_view * 100:.1f} %"],
                        ["lecture / physical under the centre", f"{L / centre:.3f}"],
                        ["RMS difference / mean (view)", f"{rms_rel * 100:.1f} %"]])
    pt_table = Table("Point-light approximation on the axis of a square", ["distance / size", "error %"],
                     [[float(r), float(e) * 100] for r, e in zip(rat[::6], perr[::6])])
    setup = (__doc__.split("\n\n", 1)[1].strip().replace("``", "`").replace(":func:", "") + "\n\n"
             f"Mitsuba: {m.variant}, `direct` integrator with one emitter and one BSDF sample (MIS), box filter; "
             f"spp {', '.join(map(str, spps))}. adsref: ssaa {scene.render.ssaa}, Phong shading.")
    return Study(name="area", title="The area light: an exact rectangular emitter, the lecture's model, and "
                 "the point-light limit", setup=setup, findings=findings, headline=headline, timings=timer.seconds,
                 sections=[Section("adsref's rectangle against Mitsuba", "", [conv_table], [f_imgs, f_conv]),
                           Section("The lecture's area light", "", [lect_table], [f_prof]),
                           Section("The point-light limit", "", [pt_table])])
