"""The engines study's write-up: headline numbers, findings, the causes, tables and figures."""

from __future__ import annotations

import math

import numpy as np

from adsref.studies.engines.measure import SCENES
from adsref.studies.engines.theory import (CAUSES, NO_RANGE, WITH_RANGE, cone_edge, cutoff, distance_ratio,
                                            engines, extension_ratio, flux)
from adsref.studies.writeup import Figure, Section, Study, Table, pyplot

NAN = float("nan")
STYLE = {"threejs": "C0", "babylon": "C1", "filament": "C2", "khronos": "C3", "cycles": "C4", "eevee": "C5",
         "extension": "k"}


def _at(c: dict, key: str, engine: str, d: float) -> float:
    """The ratio at exactly ``d`` (the formula evaluated there, not interpolated on the plot's grid)."""
    index = NO_RANGE if key == "no_range" else WITH_RANGE
    f = extension_ratio if engine == "extension" else (lambda i, x: distance_ratio(engine, i, x))
    return float(f(index, np.array([d]))[0])


def theory_headline(curves: dict) -> dict:
    """The numbers of the formulas (no engine, no render)."""
    c, k = curves["distance"], curves["cone"]
    R = c["range"]
    th, phys = k["theta"], k["physics"]
    return {
        "range_m": R, "intensity_cd": c["intensity"],
        "squared_window_075R_vs_physics": _at(c, "with_range", "threejs", 0.75 * R),
        "extension_window_075R_vs_physics": _at(c, "with_range", "extension", 0.75 * R),
        "babylon_window_075R_vs_physics": _at(c, "with_range", "babylon", 0.75 * R),
        "filament_window_075R_vs_physics": _at(c, "with_range", "filament", 0.75 * R),
        "threejs_floor_ratio_5cm": _at(c, "no_range", "threejs", 0.05),
        "filament_floor_ratio_5mm": _at(c, "no_range", "filament", 0.005),
        "filament_rangeless_radius_m": cutoff("filament", NO_RANGE),
        "filament_rangeless_ratio_1m": _at(c, "no_range", "filament", 1.0),
        "eevee_influence_radius_m": cutoff("eevee", NO_RANGE),
        "eevee_ratio_5cm": _at(c, "no_range", "eevee", 0.05),
        "cycles_max_distance_deviation": float(np.max(np.abs(c["no_range"]["cycles"] - 1.0))),
        "threejs_cone_max_diff": float(np.max(np.abs(k["threejs"] - phys))),
        "threejs_cone_flux_ratio": flux(th, k["threejs"]) / flux(th, phys),
        "blender_cone_max_diff": float(np.max(np.abs(k["cycles"] - phys))),
        "blender_cone_flux_ratio": flux(th, k["cycles"]) / flux(th, phys),
        "filament_cone_max_diff": float(np.max(np.abs(k["filament"] - phys))),
        "filament_cone_edge_deg": cone_edge("filament"),
        "extension_cone_edge_deg": cone_edge("gltf"),
        "babylon_cone_max_diff": float(np.max(np.abs(k["babylon"] - phys))),
    }


def _value(row, part: str, key: str) -> float:
    m = getattr(row, part)
    v = None if m is None else m.get(key)
    return NAN if v is None else float(v)


def measured_headline(lineups: dict) -> dict:
    """The numbers of the renders: readings against physics (always), engines where they ran."""
    rendered = {r.engine for lu in lineups.values() for r in lu.rows if r.image is not None}
    out = {"engines_rendered": float(len(rendered))}
    for scene, lu in lineups.items():
        for r in lu.rows:
            out[f"{scene}_{r.engine}_reading_power"] = _value(r, "reading_vs_physics", "power_ratio")
            out[f"{scene}_{r.engine}_reading_median"] = _value(r, "reading_vs_physics", "median_rel_error")
            out[f"{scene}_{r.engine}_vs_physics_power"] = _value(r, "vs_physics", "power_ratio")
            out[f"{scene}_{r.engine}_vs_reading_median"] = _value(r, "vs_reading", "median_rel_error")
    from adsref.engines.lineup import cross_check

    cc = [cross_check(lu) for lu in lineups.values()]
    plain = [c["median_rel_error"] for c in cc if c["median_rel_error"] is not None and not c["spots"]]
    out["cycles_vs_mitsuba_median"] = float(max(plain)) if plain else NAN
    return out


def distance_figure(c: dict) -> Figure:
    plt = pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.0), sharey=True)
    for ax, key, title in ((axes[0], "no_range", "without range"),
                           (axes[1], "with_range", f"with range {c['range']:g} m")):
        for e, v in c[key].items():
            ls = "--" if e == "extension" else "-"
            ax.semilogx(c["d"], v, ls, color=STYLE[e], label="extension's window (Khronos)" if e == "extension" else e,
                        lw=2.2 if e == "extension" else 1.3)
        ax.axhline(1.0, color="0.6", lw=0.8, ls=":")
        ax.set_xlabel("distance d (m)")
        ax.set_title(f"a {c['intensity']:g} cd point light {title}", fontsize=9)
    axes[0].set_ylabel("engine's light / physics (I / d^2)")
    axes[1].legend(fontsize=7, loc="lower left")
    fig.tight_layout()
    return Figure("engines_distance.png", "Each engine's light over physics against distance, from adsref's readings "
                  "(point_lights.glb's lights; Blender's 683 lm/W undone). Physics is 1 (dotted); khronos is the "
                  "extension's window (dashed); babylon lies on three.js beyond three.js' 0.1 m floor, cycles on "
                  "physics.", fig)


def cone_figure(k: dict) -> Figure:
    plt = pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.0))
    th = k["theta"]
    axes[0].plot(th, k["physics"], "k--", lw=2.2, label="physics: the extension's ramp")
    for e in engines():
        axes[0].plot(th, k[e], color=STYLE[e], lw=1.2, label=e)
        axes[1].plot(th, k[e] - k["physics"], color=STYLE[e], lw=1.2, label=e)
    axes[0].set_ylabel("spot factor")
    axes[1].set_ylabel("engine - physics")
    for ax in axes:
        ax.set_xlabel("angle from the axis (degrees)")
        ax.axvline(k["cone"][0], color="0.7", lw=0.8, ls=":")
        ax.axvline(k["cone"][1], color="0.7", lw=0.8, ls=":")
    axes[0].legend(fontsize=7)
    fig.tight_layout()
    return Figure("engines_cone.png", f"spot.glb's cone ({k['cone'][0]:g}/{k['cone'][1]:g} degrees) as each engine "
                  "reads it (left) and its difference from the extension's ramp (right); babylon, filament and "
                  "khronos lie on the ramp, eevee on cycles (Blender's spot blend).", fig)


def _short(v) -> str:
    return "n/a" if v is None or (isinstance(v, float) and math.isnan(v)) else f"{v:.3g}"


def scene_table(name: str, lu) -> Table:
    rows = []
    for r in lu.rows:
        pr, vp, vr = r.reading_vs_physics or {}, r.vs_physics or {}, r.vs_reading or {}
        ran = r.error is None
        rows.append([r.engine, r.reading, _short(pr.get("median_rel_error")), _short(pr.get("power_ratio")),
                     _short(vp.get("median_rel_error")) if ran else "-", _short(vp.get("power_ratio")) if ran else "-",
                     (_short(vr.get("median_rel_error")) + (" pass" if vr.get("passed") else " FAIL")) if ran else "-",
                     r.version if ran else r.error])
    return Table(f"{name}: {lu.width} x {lu.height}, {int(lu.mask.sum())} interior pixels",
                 ["engine", "reading", "reading vs physics: median rel.", "light / physics", "engine vs physics: "
                  "median rel.", "light / physics", "engine vs reading: median rel.", "version, or why not run"],
                 rows, note="; ".join(lu.notes))


def images_figure(lineups: dict) -> Figure:
    """Rows: the scenes; columns: physics, then each engine (its image where it ran, else its reading)."""
    from adsref.materials.colors import to_srgb8

    plt = pyplot()
    n = 1 + max(len(lu.rows) for lu in lineups.values())
    fig, axes = plt.subplots(len(lineups), n, figsize=(2.0 * n, 1.7 * len(lineups)), squeeze=False)
    for i, (scene, lu) in enumerate(lineups.items()):
        scale = 1.0 / max(float(np.percentile(lu.physics.rgb, 99.5)), 1e-6)
        panels = [("physics (Mitsuba)", lu.physics.rgb)]
        for r in lu.rows:
            img = r.image if r.image is not None else r.reading_image
            panels.append((r.engine if r.image is not None else f"{r.engine}'s reading", img * r.unit_scale))
        for j, (label, img) in enumerate(panels):
            axes[i, j].imshow(to_srgb8(img * scale), interpolation="nearest")
            axes[i, j].set_title(label, fontsize=7)
            axes[i, j].axis("off")
        for j in range(len(panels), n):
            axes[i, j].axis("off")
        axes[i, 0].text(-0.05, 0.5, scene, transform=axes[i, 0].transAxes, rotation=90, ha="right", va="center",
                        fontsize=8)
    fig.tight_layout()
    return Figure("engines_images.png", "The bundled scenes (rows) rendered by physics and each engine, one "
                  "exposure per row; where an engine did not run here its reading (adsref with its formulas) is "
                  "shown, titled so.", fig)


def angle_figure(prof: dict, cone: tuple) -> Figure:
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6.6, 4.0))
    for e in (e for e in engines() if f"reading:{e}" in prof):
        ax.plot(prof["theta"], prof[f"reading:{e}"], color=STYLE[e], lw=1.2, label=f"{e}: its reading")
        if e in prof:
            ax.plot(prof["theta"], prof[e], "o", color=STYLE[e], ms=3.5, label=f"{e}: its image")
    for a in cone:
        ax.axvline(a, color="0.7", lw=0.8, ls=":")
    ax.axhline(1.0, color="0.6", lw=0.8, ls=":")
    ax.set_xlabel("angle from the spot's axis (degrees)")
    ax.set_ylabel("image / physics (median per bin)")
    ax.set_ylim(0.0, 3.0)
    ax.legend(fontsize=6, ncol=2)
    fig.tight_layout()
    return Figure("engines_angle.png", "spot.glb's floor, pixel by pixel: each reading's image and each engine's "
                  "(where it ran) over physics, against the angle from the axis (0.5 degree bins). Beyond the "
                  "inner cone the engines' cones part from the extension's ramp; the squared range window "
                  "(range 6 m, d from 2 to 2.3 m) takes 3 to 4 %.", fig)


def checks_finding(lineups: dict) -> str:
    """Which engines matched their readings (adsref check's criterion) on which scenes, which did not, and which
    did not render."""
    fails = [f"{r.engine} on {scene} (median relative error {_short(r.vs_reading['median_rel_error'])})"
             for scene, lu in lineups.items() for r in lu.rows
             if r.vs_reading is not None and not r.vs_reading["passed"]]
    missing = [f"{r.engine} on {scene} ({r.error})" for scene, lu in lineups.items() for r in lu.rows
               if r.error is not None]
    rendered = sum(r.vs_reading is not None for lu in lineups.values() for r in lu.rows)
    if not rendered:
        return ""
    out = (f"Against their readings (adsref check: median relative error at most 0.01 and rmse within its "
           f"default on interior pixels), "
           f"{rendered - len(fails)} of the {rendered} engine images pass")
    out += (": every one." if not fails else "; these do not: " + "; ".join(fails) + ".")
    return out + (" Not rendered: " + "; ".join(missing) + "." if missing else "")


def findings(h: dict, lineups: dict) -> list[str]:
    """The findings, from the headline numbers (NaN for a scene or engine not in this run)."""
    from collections import defaultdict

    from adsref.engines.lineup import cross_check

    h = defaultdict(lambda: NAN, h)

    ran = [r.engine for r in next(iter(lineups.values())).rows if r.image is not None]
    out = [
        f"three.js, Babylon.js and Filament square the extension's range window: at 0.75 R their light is "
        f"{h['squared_window_075R_vs_physics']:.3f} of physics, the square of the extension's 1 - 0.75^4 = "
        f"{h['extension_window_075R_vs_physics']:.3f}; without a range three.js and Babylon are inverse square "
        f"beyond three.js' 0.1 m floor ({h['threejs_floor_ratio_5cm']:.2f} of physics at 5 cm).",
        f"Filament (gltfio of npm filament 1.53.4) gives a range-less light the falloff radius "
        f"{h['filament_rangeless_radius_m']:.4g} m whatever its intensity, so its squared window keeps "
        f"{h['filament_rangeless_ratio_1m']:.4f} of physics at 1 m (later gltfio releases derive the radius from the "
        f"intensity, (I / 0.05)^(1/4): 1.495 m for 0.25 cd); its floor 1 / max(d^2, 1e-4) acts only within 1 cm "
        f"({h['filament_floor_ratio_5mm']:.2f} of physics at 5 mm).",
        f"EEVEE windows every light by its influence radius: {h['eevee_influence_radius_m']:.4f} m for "
        f"{h['intensity_cd']:g} cd, so point_lights.glb's floor, 0.5 m below its lights, is black in EEVEE "
        f"(its reading puts {h['point_lights_eevee_reading_power']:.3g} of physics' light there). Cycles is inverse "
        f"square (largest deviation {h['cycles_max_distance_deviation']:.1e} on 1 mm to 20 m).",
        f"Cones: three.js' smoothstep is up to {h['threejs_cone_max_diff']:.3f} above the extension's ramp "
        f"({h['threejs_cone_flux_ratio']:.3f} times its flux on the 15/30 degree cone), Blender's spot blend up to "
        f"{h['blender_cone_max_diff']:.3f} ({h['blender_cone_flux_ratio']:.3f} times); Babylon's ramp is the "
        f"extension's (largest difference {h['babylon_cone_max_diff']:.1e}); Filament's takes its cosines from "
        f"fast::cos (cos 30 deg = 13/15), so its cone ends at {h['filament_cone_edge_deg']:.3f} degrees instead of "
        f"{h['extension_cone_edge_deg']:.3f} and differs from the ramp by up to {h['filament_cone_max_diff']:.1e}.",
        f"The extension's own formulas (Khronos' viewer) put {h['spot_khronos_reading_power']:.4f} of physics' light "
        f"on spot.glb's floor (its window at d = 2 to 2.3 m of a 6 m range) and three.js' "
        f"{h['spot_threejs_reading_power']:.3f} (its smoothstep cone outweighs its squared window).",
        (f"Engines rendered here: {', '.join(ran)}." if ran else "No engine could run here: the engine columns are "
         "empty and every number above comes from the readings and Mitsuba.") + " "
        + (cross_check(lineups["point_lights"])["line"] + "." if "point_lights" in lineups else ""),
    ]
    return out + [f for f in (checks_finding(lineups),) if f]


def causes_table() -> Table:
    return Table("What in each engine's formulas moves its light from physics", ["engine", "cause", "source"],
                 [[e, *CAUSES[e]] for e in engines()])


def study(curves: dict, lineups: dict, profile: dict, quick: bool, timings: dict) -> Study:
    """The study from the closed-form ``curves`` (:func:`adsref.studies.engines.theory.curves`), the scenes'
    ``lineups`` and spot.glb's angle ``profile`` (:mod:`adsref.studies.engines.measure`)."""
    from adsref.engines.physics import PHYSICS

    headline = theory_headline(curves) | measured_headline(lineups)
    cone = curves["cone"]
    th, phys = cone["theta"], cone["physics"]
    cone_table = Table("spot.glb's cone as each engine reads it", ["engine", "max |f - physics|", "flux / physics"],
                       [[e, float(np.max(np.abs(cone[e] - phys))), flux(th, cone[e]) / flux(th, phys)]
                        for e in engines()])
    sections = [
        Section("Distance", "Each engine's light over physics at distance d, from adsref's reading of the engine "
                "(no engine runs for this): the squared windows, the floors, Filament's range-less radius and "
                "EEVEE's influence radius.", [causes_table()], [distance_figure(curves["distance"])]),
        Section("Cone", "", [cone_table], [cone_figure(cone)]),
        Section("Scenes", "Every bundled glTF scene and the showcase (exported to glTF, without adsref's extras) "
                "through `adsref engines`: each reading against physics always, each engine's image where the "
                "engine runs here. Median relative error and light over physics on the interior pixels.",
                [scene_table(n, lineups[n]) for n in SCENES], [images_figure(lineups)]),
        Section("spot.glb against the angle", "", [], [angle_figure(profile, cone["cone"])]),
    ]
    setup = (f"Physics: {PHYSICS}. Readings: adsref's render of the file with `--lights READING` for each engine "
             "(adsref.engines.READINGS), diffuse only, divided by pi. Engines: `adsref.engines.render_engine`, one "
             "browser session for the web engines; an engine missing here is reported with its reason. Curves: "
             "point_lights.glb's lights (0.25 cd, with and without a 1.5 m range) and spot.glb's 15/30 degree spot "
             "read as each engine." + (" Quick run: a quarter of each scene's size, Mitsuba at 4 spp." if quick else ""))
    return Study(name="engines", title="Real engines' punctual lights against physics", setup=setup,
                 findings=findings(headline, lineups), headline=headline, timings=timings, sections=sections)
