"""Study: classic shadow maps against exact shadow rays and Mitsuba (``adsref study shadows``).

A sphere resting on a floor under one directional light 60 degrees from the vertical (a fitted orthographic
map; the grazing floor is where shadow maps struggle), rendered with ``shadows = "map"`` over map size x
bias x PCF kernel (a bias of b texels: ``bias = slope_bias = b``), against ``shadows = "exact"`` (Embree rays)
and against Mitsuba's ``direct`` integrator.  Per setting: the RMSE against exact shadows and against Mitsuba on
covered pixels; the share of covered pixels wrongly in or out of shadow (classified at half the unshadowed
value); **acne**, the share of the floor's lit pixels (4 pixels or more from an exact shadow) that the map
darkens (self-shadowing); **peter-panning**,
the share of the floor's exactly shadowed pixels that the map lights (the shadow lost near the contact); the
render time with the map drawn; and the Pareto front of error against time.  Covered pixels away from
silhouettes (one pixel) are measured.
"""

from __future__ import annotations

import dataclasses
import math
from time import perf_counter

import numpy as np
from scipy.ndimage import binary_dilation

from adsref.studies.writeup import Figure, Section, Study, Table, Timer, pyplot

LIGHT_TILT = 60.0   # degrees from the vertical
ACNE_MARGIN = 4     # pixels: lit pixels this close to an exact shadow are left out of the acne measure


def scene(width: int, height: int):
    """The sphere on the floor (the showcase's geometry) under one directional light, no ambient, matte."""
    from adsref import scene_from_dict

    t = math.radians(LIGHT_TILT)
    return scene_from_dict({
        "render": {"width": width, "height": height, "shading": "phong", "shadows": "exact"},
        "camera": {"position": [0, 1.6, 4.2], "target": [0, 0.5, 0], "fov": 45},
        "objects": [{"mesh": "plane", "size": 6, "subdivisions": 8, "material": {"diffuse": [0.7] * 3}},
                    {"mesh": "sphere", "radius": 0.8, "subdivisions": 5, "translate": [0, 0.8, 0],
                     "material": {"diffuse": [0.8, 0.3, 0.2]}}],
        "lights": [{"type": "directional", "direction": [math.sin(t) * 0.6, -math.cos(t), -math.sin(t) * 0.8],
                    "color": [1, 1, 1]}]})


def with_shadows(sc, mode: str, **shadow_map):
    sm = dataclasses.replace(sc.render.shadow_map, **shadow_map)
    return dataclasses.replace(sc, render=dataclasses.replace(sc.render, shadows=mode, shadow_map=sm))


def measures(img, exact, none, mit, mask, floor) -> dict:
    """The per-setting numbers (see the module docstring) of the luminance-free sums of channels."""
    a, e, u = img.sum(-1), exact.sum(-1), none.sum(-1)
    lit_u = u > 1e-9
    in_exact = (e < 0.5 * u) & lit_u
    in_map = (a < 0.5 * u) & lit_u
    near_shadow = binary_dilation(in_exact, iterations=ACNE_MARGIN)     # PCF softens real edges: not acne
    lit_exact = mask & lit_u & (np.abs(e - u) <= 1e-6 * u) & ~near_shadow
    rmse = lambda x, y: float(np.sqrt(np.mean((x[mask] - y[mask]) ** 2)))  # noqa: E731
    return {"rmse_exact": rmse(img, exact), "rmse_mitsuba": rmse(img, mit),
            "wrong": float(np.mean(in_exact[mask] != in_map[mask])),
            "acne": float(np.mean(a[lit_exact & floor] < (1 - 1e-4) * u[lit_exact & floor])),
            "peter_panning": float(np.mean(~in_map[mask & in_exact & floor]))}


def pareto(points: list[tuple[float, float]]) -> list[int]:
    """Indices of the settings no other setting beats in both error and time (the lower-left front)."""
    order = sorted(range(len(points)), key=lambda i: (points[i][1], points[i][0]))
    front, best = [], math.inf
    for i in order:
        if points[i][0] < best:
            front.append(i)
            best = points[i][0]
    return front


def sweep(base, refs, sizes, biases, kernels, say) -> list[dict]:
    """Every map setting rendered (its map drawn afresh: the cache is cleared) and measured against ``refs``
    (exact, unshadowed and Mitsuba images, the pixel mask, the floor)."""
    from adsref import render
    from adsref.shadows import visibility

    results = []
    for size in sizes:
        for bias in biases:
            for k in kernels:
                visibility._MAP_CACHE.clear()          # every setting pays for drawing its map
                sc = with_shadows(base, "map", size=size, bias=bias, slope_bias=bias, pcf=k)
                t = perf_counter()
                res = render(sc)
                seconds = perf_counter() - t
                results.append({"size": size, "bias": bias, "pcf": k, "seconds": seconds,
                                **measures(res.rgb, *refs)})
        say(f"maps of {size}^2 done")
    return results


def run(quick: bool = False, variant: str | None = None, progress=None) -> Study:
    from adsref import render
    from adsref.harness.mitsuba import render_mitsuba
    from adsref.testing import interior_mask

    say = progress or (lambda msg: None)
    timer = Timer()
    W, H = (96, 72) if quick else (320, 240)
    sizes = (256, 1024) if quick else (256, 512, 1024, 2048)
    biases = (0.0, 1.0, 64.0) if quick else (0.0, 0.5, 1.0, 4.0, 16.0, 64.0)
    kernels = (1, 3) if quick else (1, 3, 5)
    base = scene(W, H)
    with timer("exact"):
        t = perf_counter()
        exact = render(base)
        t_exact = perf_counter() - t
    none = render(with_shadows(base, "none"))
    say("Mitsuba reference")
    with timer("Mitsuba"):
        mit = render_mitsuba(base, spp=16 if quick else 64, variant=variant, quiet=True)
    mask = interior_mask(exact) & (exact.coverage == 1)
    floor = exact.object_id == 0
    ref = measures(exact.rgb, exact.rgb, none.rgb, mit.rgb, mask, floor)
    unshadowed = measures(none.rgb, exact.rgb, none.rgb, mit.rgb, mask, floor)
    results = sweep(base, (exact.rgb, none.rgb, mit.rgb, mask, floor), sizes, biases, kernels, say)
    rows = [[r["size"], r["bias"], r["pcf"], r["seconds"] * 1e3, r["rmse_exact"], r["rmse_mitsuba"],
             r["wrong"] * 100, r["acne"] * 100, r["peter_panning"] * 100] for r in results]
    front = pareto([(r["rmse_exact"], r["seconds"]) for r in results])
    by = {(r["size"], r["bias"], r["pcf"]): r for r in results}
    big, small = sizes[-1], sizes[0]
    headline = {
        "exact_rmse_mitsuba": ref["rmse_mitsuba"], "none_rmse_mitsuba": unshadowed["rmse_mitsuba"],
        "exact_ms": t_exact * 1e3,
        "acne_bias0": by[(big, 0.0, 1)]["acne"], "acne_bias1": by[(big, 1.0, 1)]["acne"],
        "wrong_small_bias1": by[(small, 1.0, 1)]["wrong"], "wrong_big_bias1": by[(big, 1.0, 1)]["wrong"],
        "peter_panning_bias1": by[(big, 1.0, 1)]["peter_panning"],
        "peter_panning_bias64": by[(big, 64.0, 1)]["peter_panning"],
        "acne_pcf3_bias1": by[(big, 1.0, 3)]["acne"], "acne_pcf3_bias64": by[(big, 64.0, 3)]["acne"],
        "best_rmse_exact": min(r["rmse_exact"] for r in results),
        "pareto": [[r["size"], r["bias"], r["pcf"]] for r in (results[i] for i in front)],
    }
    best = results[int(np.argmin([r["rmse_exact"] for r in results]))]
    findings = _findings(by, ref, unshadowed, t_exact, mit.spp, big, small, best)
    table = Table("Shadow maps against exact shadows and Mitsuba (bias b: constant and slope-scaled, in texels)",
                  ["size", "bias (texels)", "PCF", "ms", "RMSE vs exact", "RMSE vs Mitsuba", "wrong %", "acne %",
                   "peter-panning %"], rows,
                  note=f"Exact shadows: RMSE vs Mitsuba {ref['rmse_mitsuba']:.4g}, {t_exact * 1e3:.0f} ms. "
                       f"{W} x {H} pixels, Mitsuba {mit.variant} at {mit.spp} spp; times include drawing the map.")
    front_table = Table("Pareto front: no other setting is both faster and closer to exact shadows",
                        ["size", "bias", "PCF", "ms", "RMSE vs exact"],
                        [[results[i]["size"], results[i]["bias"], results[i]["pcf"], results[i]["seconds"] * 1e3,
                          results[i]["rmse_exact"]] for i in front])
    figures = [_pareto_figure(results, front, t_exact, ref), _images_figure(base, exact, mit, big, small)]
    setup = __doc__.split("\n\n", 1)[1].strip().replace("**", "")
    return Study(name="shadows", title="Shadow maps against exact shadows and physics", setup=setup,
                 findings=findings, headline=headline, timings=timer.seconds,
                 sections=[Section("Every setting", "", [table]), Section("Error against run time", "",
                                                                          [front_table], figures)])


def _findings(by, ref, unshadowed, t_exact, spp, big, small, best) -> list[str]:
    """The write-up's findings from the measures of the settings ``by[(size, bias, pcf)]``."""
    return [
        f"Exact shadow rays reproduce Mitsuba: RMSE {ref['rmse_mitsuba']:.4f} on covered pixels (the pixel filter "
        f"and Mitsuba's {spp} spp at shadow edges), against {unshadowed['rmse_mitsuba']:.4f} without shadows, "
        f"in {t_exact * 1e3:.0f} ms.",
        f"Without bias a shadow map shadows its own receiver: {by[(big, 0.0, 1)]['acne'] * 100:.0f} % of the lit "
        f"floor turns dark at {big}^2 (acne; half the points of each texel lie behind its centre's depth, so the "
        f"expectation is 50 %); one texel of constant and one of slope-scaled bias remove it "
        f"({by[(big, 1.0, 1)]['acne'] * 100:.2g} %).",
        f"Too much bias loses the shadow where the sphere meets the floor: "
        f"{by[(big, 64.0, 1)]['peter_panning'] * 100:.1f} % of the floor's exactly shadowed pixels are lit at "
        f"64 texels against "
        f"{by[(big, 1.0, 1)]['peter_panning'] * 100:.1f} % at 1 (peter-panning).",
        f"PCF compares the point with its neighbours' depths too, which on a sloped receiver lie up to r texels "
        f"of slope away (r the kernel's radius): with 1 texel of bias, PCF 3 darkens "
        f"{by[(big, 1.0, 3)]['acne'] * 100:.1f} % of the lit floor at {big}^2, a PCF kernel needs its radius in "
        f"extra slope bias (as receiver-plane depth bias provides in engines).",
        f"Resolution sets the aliasing: with bias 1 the share of pixels wrongly in or out of shadow falls from "
        f"{by[(small, 1.0, 1)]['wrong'] * 100:.2f} % at {small}^2 to {by[(big, 1.0, 1)]['wrong'] * 100:.2f} % at "
        f"{big}^2; the best setting ({best['size']}^2, bias {best['bias']:g}, PCF {best['pcf']}) is "
        f"RMSE {best['rmse_exact']:.4f} from exact shadows.",
    ]


def _pareto_figure(results, front, t_exact, ref) -> Figure:
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6.5, 4.2))
    for k, marker in ((1, "o"), (3, "s"), (5, "^")):
        pts = [r for r in results if r["pcf"] == k]
        if pts:
            ax.scatter([r["seconds"] for r in pts], [r["rmse_exact"] + 1e-6 for r in pts], marker=marker,
                       c=[np.log2(r["size"]) for r in pts], cmap="viridis", label=f"PCF {k}")
    f = sorted(front, key=lambda i: results[i]["seconds"])
    ax.plot([results[i]["seconds"] for i in f], [results[i]["rmse_exact"] + 1e-6 for i in f], "k-", lw=0.8,
            label="Pareto front")
    ax.axvline(t_exact, color="C3", ls="--", label="exact shadows (reference)")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("render seconds (map drawn)")
    ax.set_ylabel("RMSE against exact shadows")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3, which="both")
    fig.tight_layout()
    return Figure("shadows_pareto.png", "Error against run time over every setting (colour: log2 map size).", fig)


def _images_figure(base, exact, mit, big, small) -> Figure:
    from adsref import render
    from adsref.materials.colors import to_srgb8

    plt = pyplot()
    panels = [("exact (rays)", exact.rgb), ("Mitsuba", mit.rgb)]
    for size, bias, k in ((big, 0.0, 1), (small, 1.0, 1), (big, 64.0, 1), (small, 1.0, 3)):
        panels.append((f"map {size}^2, bias {bias:g}, PCF {k}",
                       render(with_shadows(base, "map", size=size, bias=bias, slope_bias=bias, pcf=k)).rgb))
    fig, axes = plt.subplots(2, 3, figsize=(12, 6))
    for ax, (label, img) in zip(axes.ravel(), panels):
        ax.imshow(to_srgb8(img))
        ax.set_title(label, fontsize=9)
        ax.axis("off")
    fig.tight_layout()
    return Figure("shadows_images.png", "Acne (bias 0), aliasing (small map), peter-panning (bias 64) and PCF "
                  "against exact shadows and Mitsuba.", fig)
