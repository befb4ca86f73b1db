"""The shadow study's write-up: headline numbers, findings, the tables and the two figures."""

from __future__ import annotations

import numpy as np

from adsref.studies.shadows.measure import with_shadows
from adsref.studies.shadows.theory import pareto
from adsref.studies.writeup import Figure, Section, Study, Table, docstring_setup, pyplot


def headline(R: dict, results: list[dict], sizes) -> dict:
    """The numbers the tests check (``R``: :func:`~adsref.studies.shadows.measure.references`)."""
    by = {(r["size"], r["bias"], r["pcf"]): r for r in results}
    big, small = sizes[-1], sizes[0]
    front = pareto([(r["rmse_exact"], r["seconds"]) for r in results])
    return {
        "exact_rmse_mitsuba": R["ref"]["rmse_mitsuba"], "none_rmse_mitsuba": R["unshadowed"]["rmse_mitsuba"],
        "exact_ms": R["t_exact"] * 1e3,
        "acne_bias0": by[(big, 0.0, 1)]["acne"], "acne_bias1": by[(big, 1.0, 1)]["acne"],
        "wrong_small_bias1": by[(small, 1.0, 1)]["wrong"], "wrong_big_bias1": by[(big, 1.0, 1)]["wrong"],
        "peter_panning_bias1": by[(big, 1.0, 1)]["peter_panning"],
        "peter_panning_bias64": by[(big, 64.0, 1)]["peter_panning"],
        "acne_pcf3_bias1": by[(big, 1.0, 3)]["acne"], "acne_pcf3_bias64": by[(big, 64.0, 3)]["acne"],
        "best_rmse_exact": min(r["rmse_exact"] for r in results),
        "pareto": [[r["size"], r["bias"], r["pcf"]] for r in (results[i] for i in front)],
    }


def findings(R: dict, results: list[dict], sizes) -> list[str]:
    """One finding per measure: exact against Mitsuba, acne, peter-panning, PCF, aliasing."""
    by = {(r["size"], r["bias"], r["pcf"]): r for r in results}
    big, small = sizes[-1], sizes[0]
    ref, unshadowed, t_exact, spp = R["ref"], R["unshadowed"], R["t_exact"], R["mit"].spp
    best = results[int(np.argmin([r["rmse_exact"] for r in results]))]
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


def tables(R: dict, results: list[dict]) -> tuple[Table, Table]:
    """Every setting, and the Pareto front."""
    rows = [[r["size"], r["bias"], r["pcf"], r["seconds"] * 1e3, r["rmse_exact"], r["rmse_mitsuba"],
             r["wrong"] * 100, r["acne"] * 100, r["peter_panning"] * 100] for r in results]
    H, W = R["exact"].rgb.shape[:2]
    mit = R["mit"]
    table = Table("Shadow maps against exact shadows and Mitsuba (bias b: constant and slope-scaled, in texels)",
                  ["size", "bias (texels)", "PCF", "ms", "RMSE vs exact", "RMSE vs Mitsuba", "wrong %", "acne %",
                   "peter-panning %"], rows,
                  note=f"Exact shadows: RMSE vs Mitsuba {R['ref']['rmse_mitsuba']:.4g}, {R['t_exact'] * 1e3:.0f} ms. "
                       f"{W} x {H} pixels, Mitsuba {mit.variant} at {mit.spp} spp; times include drawing the map.")
    front = pareto([(r["rmse_exact"], r["seconds"]) for r in results])
    front_table = Table("Pareto front: no other setting is both faster and closer to exact shadows",
                        ["size", "bias", "PCF", "ms", "RMSE vs exact"],
                        [[results[i]["size"], results[i]["bias"], results[i]["pcf"], results[i]["seconds"] * 1e3,
                          results[i]["rmse_exact"]] for i in front])
    return table, front_table


def study(doc: str, R: dict, results: list[dict], sizes, timings: dict) -> Study:
    """The finished :class:`~adsref.studies.writeup.Study`."""
    table, front_table = tables(R, results)
    front = pareto([(r["rmse_exact"], r["seconds"]) for r in results])
    figures = [pareto_figure(results, front, R["t_exact"]),
               images_figure(R["base"], R["exact"], R["mit"], sizes[-1], sizes[0])]
    setup = docstring_setup(doc)
    return Study(name="shadows", title="Shadow maps against exact shadows and physics", setup=setup,
                 findings=findings(R, results, sizes), headline=headline(R, results, sizes), timings=timings,
                 sections=[Section("Every setting", "", [table]),
                           Section("Error against run time", "", [front_table], figures)])


def pareto_figure(results, front, t_exact) -> Figure:
    plt = pyplot()
    from matplotlib.lines import Line2D

    fig, ax = plt.subplots(figsize=(8.2, 4.2))
    sizes = sorted({r["size"] for r in results})
    colour = {size: plt.get_cmap("viridis")(i / max(len(sizes) - 1, 1)) for i, size in enumerate(sizes)}
    markers = {1: "o", 3: "s", 5: "^"}
    for k, marker in markers.items():
        pts = [r for r in results if r["pcf"] == k]
        if pts:
            ax.scatter([r["seconds"] for r in pts], [r["rmse_exact"] + 1e-6 for r in pts], marker=marker,
                       color=[colour[r["size"]] for r in pts])
    # the legend: colour is the map size, the marker the PCF kernel, one entry each
    handles = [Line2D([], [], ls="", marker="o", color=colour[s], label=f"map {s}^2") for s in sizes]
    handles += [Line2D([], [], ls="", marker=markers[k], color="0.45", mfc="none", label=f"PCF {k}")
                for k in markers if any(r["pcf"] == k for r in results)]
    f = sorted(front, key=lambda i: results[i]["seconds"])
    handles += ax.plot([results[i]["seconds"] for i in f], [results[i]["rmse_exact"] + 1e-6 for i in f], "k-",
                       lw=0.8, label="Pareto front")
    handles.append(ax.axvline(t_exact, color="C3", ls="--", label="exact shadows (reference)"))
    from adsref.sweep.report import label_log_axis

    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.autoscale_view()
    label_log_axis(ax, "x")
    label_log_axis(ax, "y")
    ax.set_xlabel("render seconds (map drawn)")
    ax.set_ylabel("RMSE against exact shadows")
    ax.legend(handles=handles, fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    ax.grid(alpha=0.3, which="both")
    fig.tight_layout()
    return Figure("shadows_pareto.png", "Error against run time over every setting (colour: the map size; "
                  "marker: the PCF kernel).", fig)


def images_figure(base, exact, mit, big, small) -> Figure:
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
