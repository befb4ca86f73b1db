"""Study: engine distance-attenuation models fitted to inverse-square physics (``adsref study attenuation``).

Reference: Mitsuba 3's ``point`` emitter (``I / d^2``, src/emitters/point.cpp) over a Lambertian plane
(reflectance 1), probed at exact points with the ``direct`` integrator on rays of our own (scalar_rgb: a
few hundred rays).  The light hangs at height ``h`` over the plane, the plane is scaled with ``h`` (so
float32 offsets stay relative), and the probe point is ``0`` or ``h/2`` off the foot, so the distance is
``d`` and ``cos`` is known; with ``intensity = pi`` (ADS intensity 1, SPEC section 7) the radiance is
``cos / d^2``, so ``ref(d) = L / cos`` is Mitsuba's distance law.

adsref side: :func:`adsref.shaders.ads.shade` (the function the renderer calls per sample) at the same points,
with each model as the light's ``attenuation``; ``att(d) = diffuse / cos``.

Error measure: the relative error of the shaded value, ``e(d) = s att(d) / ref(d) - 1``, least squares
over distances spaced uniformly in ``log d`` (every octave weighs the same) within each range; ``s`` is
the best light scale (engine intensity units differ), fitted per range with scipy's ``least_squares``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

from adsref.lights.attenuation import AttenuationModel, factor
from adsref.scene.model import PointLight
from adsref.shaders.ads import shade
from adsref.studies.writeup import Figure, Section, Study, Table, Timer, pyplot

#: metres; "near" is a hand-held light, "mid" a room, "far" a street
RANGES = {"near": (0.05, 0.5), "mid": (0.5, 5.0), "far": (5.0, 50.0)}
FULL = (0.01, 100.0)
TOLERANCE = 0.10  # the band in which a model counts as "within 10 % of physics"


@dataclass(frozen=True)
class Candidate:
    label: str
    attenuation: object  # (a0, a1, a2) or AttenuationModel
    family: str          # INVERSE_SQUARE | NOT_INVERSE_SQUARE
    reach: float = float("inf")  # the radius or range where the model cuts off (m)


INVERSE_SQUARE = "inverse square with a window or clamp"
NOT_INVERSE_SQUARE = "not inverse square (unitless falloff)"
WITHIN = 0.02  # "close to physics": RMS relative error under 2 % in a range


def _m(model: str, **params) -> AttenuationModel:
    return AttenuationModel(model, tuple(sorted((k, float(v)) for k, v in params.items())))


def candidates(quick: bool = False) -> list[Candidate]:
    """The engine models and parameter sets compared (scene units = metres)."""
    radii = (10.0,) if quick else (10.0, 50.0, 200.0)
    inv, non = INVERSE_SQUARE, NOT_INVERSE_SQUARE
    out = [Candidate("lecture [0, 0, 1] (inverse square)", (0.0, 0.0, 1.0), inv),
           Candidate("OpenGL (1, 0, 1)", _m("opengl", constant=1, linear=0, quadratic=1), non),
           Candidate("three.js physical, distance 0", _m("threejs", distance=0, decay=2), inv)]
    for r in radii:
        out += [Candidate(f"D3D9 1/d^2, range {r:g}", _m("d3d9", att0=0, att1=0, att2=1, range=r), inv, r),
                Candidate(f"UE4 radius {r:g}", _m("ue4", radius=r, bias=1e-4), inv, r),
                Candidate(f"Frostbite radius {r:g}", _m("frostbite", radius=r), inv, r),
                Candidate(f"Unity URP range {r:g}", _m("unity_urp", range=r), inv, r),
                Candidate(f"Godot range {r:g}, decay 2", _m("godot", range=r, decay=2), inv, r),
                Candidate(f"Godot range {r:g}, decay 1 (its default)", _m("godot", range=r, decay=1), non, r),
                Candidate(f"three.js physical, distance {r:g}", _m("threejs", distance=r, decay=2), inv, r),
                Candidate(f"three.js legacy, distance {r:g}", _m("threejs_legacy", distance=r, decay=1), non, r),
                Candidate(f"EEVEE radius {r:g}", _m("eevee", radius=r), inv, r)]
    for rng in ((7, 20, 100) if quick else (7, 13, 20, 32, 50, 65, 100, 200)):
        out.append(Candidate(f"Ogre table, range {rng}", _m("ogre", range=rng), non, float(rng)))
    return out


def mitsuba_inverse_square(distances: np.ndarray, variant: str = "scalar_rgb") -> np.ndarray:
    """Mitsuba's distance law ``ref(d)`` (ADS intensity 1) at ``distances``, probed as the module docstring says.

    Each distance moves the light (``light.position``) and rescales the plane through ``mi.traverse``;
    half the probes sit under the light (cos 1), half at ``h/2`` off (cos 0.894), so the cosine
    bookkeeping is exercised too.
    """
    from adsref.harness.mitsuba import radiance_along_rays
    from adsref.harness.variant import load_mitsuba

    mi = load_mitsuba(variant, quiet=True)
    scene = mi.load_dict({
        "type": "scene", "integrator": {"type": "direct", "emitter_samples": 1, "bsdf_samples": 0},
        "plane": {"type": "rectangle", "bsdf": {"type": "diffuse", "reflectance": {"type": "rgb", "value": [1, 1, 1]}}},
        "light": {"type": "point", "position": [0, 0, 1], "intensity": {"type": "rgb", "value": [np.pi] * 3}}})
    params = mi.traverse(scene)
    out = np.empty(len(distances))
    for k, d in enumerate(np.asarray(distances, dtype=np.float64)):
        off = 0.0 if k % 2 == 0 else 0.5
        h = d / np.hypot(1.0, off)                 # |(off h, 0, h)| = d
        params["light.position"] = [0.0, 0.0, float(h)]
        params["plane.to_world"] = mi.ScalarTransform4f().scale([10 * h, 10 * h, 1])
        params.update()
        L, _ = radiance_along_rays(mi, scene, [off * h, 0.0, h / 2], (0.0, 0.0, -1.0))
        out[k] = L[0, 0] / (h / d)                 # divide out cos = h / d
    return out


def adsref_attenuation(att, distances: np.ndarray) -> np.ndarray:
    """adsref's shaded distance law for ``att``: :func:`adsref.shaders.ads.shade` (kd = 1) at the probe points, / cos."""
    d = np.asarray(distances, dtype=np.float64)
    P = np.zeros((3, len(d)))
    n = np.zeros((3, len(d)), dtype=np.float32)
    n[1] = 1.0
    light = PointLight(position=(0.0, 0.0, 0.0), attenuation=att)
    # the point sits at distance d below the light: direction (0, 1, 0), cos 1
    P[1] = -d
    lay = shade(P, n, n, 0.0, 1.0, 0.0, 0.0, (0.0, 0.0, 0.0), (light,), with_specular=False)
    return lay.diffuse[0].astype(np.float64)


def fit_scale(a: np.ndarray, ref: np.ndarray) -> tuple[float, np.ndarray]:
    """Best light scale ``s`` for ``min sum (s a / ref - 1)^2`` (scipy ``least_squares``); returns ``(s, e)``."""
    q = a / ref
    if not np.any(q > 0):
        return float("nan"), np.full_like(q, -1.0)
    s0 = float(np.sum(q) / np.sum(q * q))
    res = least_squares(lambda s: s[0] * q - 1.0, [s0], bounds=([0.0], [np.inf]), x_scale=[s0], xtol=1e-15, ftol=1e-15)
    s = float(res.x[0])
    return s, s * q - 1.0


def fit_polynomial(d: np.ndarray, ref: np.ndarray, a0: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The lecture's ``1 / (a0 + a1 d + a2 d^2)`` fitted to ``ref`` by least squares in relative error, coefficients >= 0.

    ``a0 = None`` fits all three (a light scale is then folded into them).  A number fixes ``a0`` and the
    light's intensity (no scale): ``a0 = 1`` is the OpenGL / Ogre convention "full brightness at the light"
    for a light whose colour is its physical intensity.  Returns ``(coefficients, relative error per distance)``.
    """
    if a0 is None:
        fn = lambda x: 1.0 / (x[0] + x[1] * d + x[2] * d * d)  # noqa: E731
        x0 = [0.1, 0.1, 1.0]
    else:
        fn = lambda x: 1.0 / (a0 + x[0] * d + x[1] * d * d)  # noqa: E731
        x0 = [0.1, 1.0]
    res = least_squares(lambda x: fn(x) / ref - 1.0, x0, bounds=([0.0] * len(x0), [np.inf] * len(x0)),
                        x_scale="jac", xtol=1e-15, ftol=1e-15, gtol=1e-15, max_nfev=20000)
    coef = res.x.copy() if a0 is None else np.array([a0, *res.x])
    return coef, fn(res.x) / ref - 1.0


def band(d: np.ndarray, e: np.ndarray, tol: float = TOLERANCE) -> tuple[float, float]:
    """The run of distances around the best-fitting one where ``|e| <= tol`` (``nan`` if none); the ends are
    interpolated linearly in ``log d`` between the last sample inside and the first outside."""
    a = np.abs(e)
    ok = a <= tol
    if not ok.any():
        return float("nan"), float("nan")
    i = int(np.argmin(a))
    lo = i
    while lo > 0 and ok[lo - 1]:
        lo -= 1
    hi = i
    while hi < len(d) - 1 and ok[hi + 1]:
        hi += 1

    def cross(j, k):  # j inside, k outside
        if not np.isfinite(a[k]):
            return float(d[j])
        t = (tol - a[j]) / (a[k] - a[j])
        return float(np.exp(np.log(d[j]) + t * (np.log(d[k]) - np.log(d[j]))))

    return (cross(lo, lo - 1) if lo > 0 else float(d[0])), (cross(hi, hi + 1) if hi < len(d) - 1 else float(d[-1]))


def run(quick: bool = False, variant: str | None = None, progress=None) -> Study:
    say = progress or (lambda msg: None)
    timer = Timer()
    n = 61 if quick else 241
    d = np.geomspace(*FULL, n)
    with timer("Mitsuba inverse-square probe"):
        say(f"probing Mitsuba's point light at {n} distances ({FULL[0]:g}-{FULL[1]:g} m)")
        ref = mitsuba_inverse_square(d)            # always scalar_rgb: a few hundred rays
    probe_err = float(np.max(np.abs(ref * d * d - 1.0)))

    cands = candidates(quick)
    with timer("adsref models and fits"):
        att = {c.label: adsref_attenuation(c.attenuation, d) for c in cands}
        sel = {name: (d >= lo * (1 - 1e-9)) & (d <= hi * (1 + 1e-9)) for name, (lo, hi) in RANGES.items()}
        fits = {}  # (label, range) -> (scale, rms, max)
        for c in cands:
            for name, m in sel.items():
                s, e = fit_scale(att[c.label][m], ref[m])
                fits[c.label, name] = (s, float(np.sqrt(np.mean(e * e))), float(np.max(np.abs(e))))
        # whole-range curves with the mid-range scale: where each one breaks
        curves, bands = {}, {}
        for c in cands:
            s = fits[c.label, "mid"][0]
            e = s * att[c.label] / ref - 1.0
            curves[c.label] = e
            bands[c.label] = band(d, e)
        poly = {}
        for name, m in sel.items():
            coef, e = fit_polynomial(d[m], ref[m])
            coef1, e1 = fit_polynomial(d[m], ref[m], a0=1.0)
            poly[name] = (coef, float(np.sqrt(np.mean(e * e))), coef1, float(np.sqrt(np.mean(e1 * e1))),
                          float(np.max(np.abs(e1))))
        coef_full, _ = fit_polynomial(d, ref)

    with timer("pictures"):
        say("rendering the floor strip")
        strip = _strip_figure(quick, variant, bands["UE4 radius 10"])

    headline = {"mitsuba_probe_max_rel_err": probe_err,
                "poly_free.a0": float(coef_full[0] / coef_full[2]), "poly_free.a1": float(coef_full[1] / coef_full[2]),
                "poly_free.a2_scale": float(coef_full[2])}
    for name in RANGES:
        coef, rms, coef1, rms1, mx1 = poly[name]
        headline[f"poly_a0_1.{name}.rms"] = rms1
        headline[f"poly_a0_1.{name}.a1"] = float(coef1[1])
        headline[f"poly_a0_1.{name}.a2"] = float(coef1[2])
    for c in cands:
        key = c.label
        for name in RANGES:
            headline[f"rms.{name}.{key}"] = fits[key, name][1]
            headline[f"scale.{name}.{key}"] = fits[key, name][0]
        headline[f"band_lo.{key}"], headline[f"band_hi.{key}"] = bands[key]

    # ------------------------------------------------------------------ write-up
    ue4 = next(c for c in cands if c.label == "UE4 radius 10")
    three = next(c for c in cands if c.label == "three.js physical, distance 10")
    findings = [
        f"Mitsuba's point light is inverse square to float32 precision: max relative deviation "
        f"{probe_err:.1e} over {FULL[0]:g}-{FULL[1]:g} m. It is the physics every model is measured against.",
        f"The lecture's model contains physics exactly: fitting 1/(a0 + a1 d + a2 d^2) freely recovers "
        f"a0/a2 = {headline['poly_free.a0']:.1e}, a1/a2 = {headline['poly_free.a1']:.1e} (i.e. [0, 0, 1]). "
        f"With a0 = 1 (full brightness at the light, OpenGL/Ogre style, the light's colour kept as its intensity) "
        f"the best a1, a2 leave RMS errors of "
        + ", ".join(f"{poly[n][3] * 100:.3g} % ({n})" for n in RANGES) + ". Near the light no a1, a2 can help: "
        "the factor is at most 1 while physics is 1/d^2, so the error is at least 1 - d^2 for d < 1 m; far away "
        "the a0 = 1 bias fades like 1/d^2.",
    ]
    for name, (lo, hi) in RANGES.items():
        pool = [c for c in cands if c.reach >= 2 * hi and not _exact(c)]
        left_out = sum(1 for c in cands if c.reach < 2 * hi)
        pool.sort(key=lambda c: fits[c.label, name][1])
        good = [c.label for c in pool if fits[c.label, name][1] < WITHIN]
        non = [c for c in pool if c.family == NOT_INVERSE_SQUARE]
        text = (f"{name} ({lo:g}-{hi:g} m): of the {len(pool)} models that reach beyond {2 * hi:g} m, {len(good)} are "
                f"within {WITHIN * 100:g} % RMS of physics" + (f" ({', '.join(good)})" if good else ""))
        if non:
            text += (f"; the best falloff that is not inverse square is {non[0].label} (RMS "
                     f"{fits[non[0].label, name][1] * 100:.3g} %)")
        text += f"; worst {pool[-1].label} (RMS {fits[pool[-1].label, name][1] * 100:.3g} %)."
        if left_out:
            text += (f" {left_out} setting{'s' if left_out > 1 else ''} with a radius or range under {2 * hi:g} m "
                     f"{'are' if left_out > 1 else 'is'} left out: they cut off in or near this range by design "
                     f"(the band columns show where).")
        findings.append(text)
    lo, hi = bands[ue4.label]
    findings += [
        f"Windowed inverse-square models (UE4, Frostbite, URP, Godot decay 2, three.js with a distance, EEVEE) are "
        f"physics up to their window: UE4 radius 10 stays within 10 % from {lo:.3g} m to {hi:.3g} m (the window "
        f"(1 - (d/r)^4)^2 is 0.9 at d = {(1 - np.sqrt(0.9)) ** 0.25:.3f} r) and is 0 beyond r. D3D9's Range is a "
        f"hard cut with no fade.",
        f"Near-field clamps bend the law close to the light: UE4's 1 cm^2 bias costs 10 % at {lo * 100:.2g} cm, "
        f"three.js's max(d^2, 0.01) flattens it below 10 cm (its 10 % band starts at {bands[three.label][0] * 100:.2g} "
        f"cm), Frostbite's max(d^2, 1e-4) only below 1 cm.",
        "Falloffs that are not inverse square (Ogre's table, OpenGL (1, 0, 1), three.js legacy, Godot's default decay "
        "1) miss physics in the mid range (0.5-5 m) even with their best light scale: RMS " + ", ".join(
            f"{c.label} {fits[c.label, 'mid'][1] * 100:.0f} %" for c in cands if c.family == NOT_INVERSE_SQUARE)
        + ". OpenGL (1, 0, 1) = 1/(1 + d^2) becomes inverse square only where d^2 >> 1 (RMS "
        f"{fits[cands[1].label, 'far'][1] * 100:.2g} % over the far range).",
    ]

    range_rows = []
    for c in cands:
        row = [c.label, c.family]
        for name in RANGES:
            s, rms, mx = fits[c.label, name]
            row += [s, rms * 100, mx * 100]
        b = bands[c.label]
        row += [b[0], b[1]]
        range_rows.append(row)
    cols = ["model", "family"]
    for name, (lo_, hi_) in RANGES.items():
        cols += [f"{name} scale", f"{name} RMS %", f"{name} max %"]
    cols += ["10 % band from (m)", "to (m)"]
    fit_table = Table("Best light scale and relative error per range", cols, range_rows,
                      note="scale: the least-squares light scale for that range; RMS and max: relative error of the "
                           "shaded value against Mitsuba's inverse square after that scale; 10 % band: with the "
                           "mid-range scale, the distances around the best fit where the error stays within 10 %.")
    poly_rows = []
    for name, (lo_, hi_) in RANGES.items():
        coef, rms, coef1, rms1, mx1 = poly[name]
        poly_rows.append([f"{name} ({lo_:g}-{hi_:g} m)", f"[{coef[0]:.2g}, {coef[1]:.2g}, {coef[2]:.6g}]", rms * 100,
                          f"[1, {coef1[1]:.4g}, {coef1[2]:.4g}]", rms1 * 100, mx1 * 100])
    poly_table = Table("The lecture's [a0, a1, a2] fitted to physics", ["range", "free fit", "RMS %",
                                                                          "fit with a0 = 1", "RMS %", "max %"],
                       poly_rows, note="free fit: all three coefficients (a light scale folded in), which recovers "
                                       "[0, 0, 1] up to the optimizer's tolerance; a0 = 1: a1 and a2 only, the light's "
                                       "colour kept as its physical intensity.")

    figs = [_error_figure(d, curves, cands), _curve_figure(d, ref, att, fits, cands)]
    if strip is not None:
        figs.append(strip)
    setup = (__doc__.split("\n\n", 1)[1].strip().replace("``", "`").replace(":func:", "") + "\n\n"
             f"Distances: {n} values log-spaced over {FULL[0]:g}-{FULL[1]:g} m; ranges "
             + ", ".join(f"{k} {a:g}-{b:g} m" for k, (a, b) in RANGES.items())
             + ". Engine parameters are in metres (UE4's DistanceBiasSqr of 1 cm^2 becomes bias = 1e-4 m^2).")
    arrays = {"distance_m": d, "mitsuba_inverse_square": ref,
              **{f"residual_mid_scale: {c.label}": curves[c.label] for c in cands}}
    return Study(name="attenuation", title="Distance attenuation: engine models against inverse-square physics",
                 setup=setup, findings=findings, headline=headline, timings=timer.seconds, arrays=arrays,
                 sections=[Section("Fits per range", "Every model gets the light scale that suits it best in each "
                                   "range, so the table shows shape errors only, not unit conventions.",
                                   [fit_table]),
                           Section("The lecture's polynomial", "", [poly_table]),
                           Section("Where each model breaks", "Relative error against Mitsuba over the whole "
                                   "distance span, each model at its mid-range scale: the cut-offs (windows and "
                                   "ranges) on the right, the near-field bias of a0 > 0 models on the left. "
                                   "The command also writes `arrays.npz`: the distances, Mitsuba's law and every "
                                   "model's residual per distance.",
                                   figures=figs)])


def _exact(c: Candidate) -> bool:
    """The pure inverse square itself (left out of the rankings: it is physics by construction)."""
    return c.label.startswith(("lecture [0, 0, 1]", "three.js physical, distance 0"))


def _error_figure(d, curves, cands) -> Figure:
    plt = pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.6), sharey=True)
    for ax, fam in zip(axes, (INVERSE_SQUARE, NOT_INVERSE_SQUARE)):
        for c in cands:
            if c.family == fam:
                ax.plot(d, np.clip(curves[c.label] * 100, -100, 300), label=c.label, lw=1.2)
        for name, (lo, hi) in RANGES.items():
            ax.axvspan(lo, hi, alpha=0.06 if name == "mid" else 0.0, color="k")
        ax.axhspan(-10, 10, color="green", alpha=0.08)
        ax.set_xscale("log")
        ax.set_xlabel("distance d (m)")
        ax.set_title(fam, fontsize=10)
        ax.legend(fontsize=6.5, ncol=2, loc="upper left")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("relative error vs Mitsuba (%), mid-range scale")
    axes[0].set_ylim(-105, 300)
    fig.tight_layout()
    return Figure("attenuation_error.png", "Relative error of each model against Mitsuba's inverse square (green: "
                  "within 10 %; shaded: the mid range the scale was fitted on).", fig)


def _curve_figure(d, ref, att, fits, cands) -> Figure:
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


def _strip_figure(quick: bool, variant: str | None, ue4_band: tuple[float, float]) -> Figure | None:
    """A floor lit by a point light 0.5 m up, rendered by adsref with four models and by Mitsuba."""
    from adsref import render
    from adsref.materials.colors import to_srgb8
    from adsref.harness.mitsuba import render_mitsuba
    from adsref.scene.load import scene_from_dict

    w, h = (96, 64) if quick else (240, 160)
    base = {"render": {"width": w, "height": h, "shading": "phong", "ssaa": 1 if quick else 2},
            "camera": {"position": [0, 1.2, 0.5], "target": [0, 0, -8], "fov": 60},
            "objects": [{"mesh": "plane", "size": 40, "material": {"ambient": [0, 0, 0], "diffuse": [0.8, 0.8, 0.8]}}]}
    light = {"type": "point", "position": [0, 0.5, -1.0], "color": [1, 1, 1]}
    models = [("physics (Mitsuba)", None), ("adsref [0, 0, 1]", [0, 0, 1]),
              ("UE4 radius 10", {"model": "ue4", "radius": 10, "bias": 1e-4}),
              ("Ogre range 20", {"model": "ogre", "range": 20}), ("OpenGL (1, 0, 1)", [1, 0, 1])]
    imgs = []
    for label, att in models:
        dct = dict(base, lights=[dict(light, attenuation=att if att is not None else [0, 0, 1])])
        scene = scene_from_dict(dct)
        if att is None:
            img = render_mitsuba(scene, spp=4 if quick else 16, variant=variant, quiet=True).rgb
        else:
            img = render(scene).rgb
            if label.startswith(("Ogre", "OpenGL")):  # unitless: scaled to physics at 1.5 m
                img = img * 1.5 ** -2 / float(factor(scene.lights[0].attenuation, np.array([1.5]))[0])
        imgs.append((label, img))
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
