"""Reports: a static HTML page (opens from disk) plus ``metrics.json`` and the PNGs it shows.

Pictures: both renders side by side (sRGB, same exposure), the absolute
difference as a heat map with a colour bar, the FLIP error map, the
error-against-run-time plot; tables: metrics over covered and all pixels,
run times, and notes on what is not comparable.
"""

from __future__ import annotations

import html
import json
import math
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from adsref.materials.colors import to_srgb8
from adsref.files import atomic_path, check_output_dir, write_text
from adsref.report.images import save_png, write_image
from adsref.report.metrics import METRIC_NAMES, flip_map

if TYPE_CHECKING:   # a type only: the harness is the layer above the reports
    from adsref.harness.comparison import Comparison


# the reports' style sheet (the comparison page and check's page)
REPORT_CSS = """body { font-family: system-ui, sans-serif; margin: 2em; max-width: 1200px; color: #222; }
img { image-rendering: pixelated; max-width: 100%; border: 1px solid #ccc; }
.row { display: flex; gap: 1.5em; flex-wrap: wrap; align-items: flex-start; }
figure { margin: 0; } figcaption { font-size: 0.85em; color: #555; }
table { border-collapse: collapse; margin: 0.5em 0 1.5em; } td, th { border: 1px solid #ccc; padding: 0.25em 0.6em; text-align: right; }
th { background: #f3f3f3; } td:first-child { text-align: left; }
"""


def _json_safe(x):
    if isinstance(x, float) and not math.isfinite(x):
        return None if math.isnan(x) else ("inf" if x > 0 else "-inf")
    if isinstance(x, dict):
        return {k: _json_safe(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_json_safe(v) for v in x]
    if isinstance(x, (np.floating, np.integer)):
        return _json_safe(x.item())
    return x


def write_json(path: Path, data: dict) -> None:
    """``data`` as JSON (infinities as strings, NaN as null), written atomically."""
    write_text(path, json.dumps(_json_safe(data), indent=2, allow_nan=False))


def save_figure(fig, path: Path, **kw) -> None:
    """A matplotlib figure as PNG, written atomically."""
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", **kw)


def _heatmap(path: Path, values: np.ndarray, title: str, label: str, cmap: str, vmax: float | None = None,
             box: tuple | None = None):
    """A heat map with a colour bar; ``box`` ``(row0, row1, col0, col1)`` (inclusive) is outlined in cyan."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Rectangle

    h, w = values.shape
    fig, ax = plt.subplots(figsize=(max(3.0, w / 80 + 1.2), max(2.4, h / 80 + 0.6)), dpi=100)
    im = ax.imshow(values, cmap=cmap, vmin=0.0, vmax=vmax if vmax else max(float(np.max(values)), 1e-12),
                   interpolation="nearest")
    if box is not None:
        r0, r1, c0, c1 = box
        ax.add_patch(Rectangle((c0 - 0.5, r0 - 0.5), c1 - c0 + 1, r1 - r0 + 1, fill=False, edgecolor="cyan",
                               linewidth=1.5))
    ax.set_title(title, fontsize=9)
    ax.axis("off")
    cb = fig.colorbar(im, ax=ax, fraction=0.046, pad=0.04)
    cb.set_label(label, fontsize=8)
    cb.ax.tick_params(labelsize=7)
    fig.tight_layout()
    save_figure(fig, path)
    plt.close(fig)


def _curve_plot(path: Path, rows: list[dict]):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import matplotlib.ticker

    fig, ax = plt.subplots(figsize=(6.4, 4.2), dpi=100)
    groups = {}
    for r in rows:
        key = r["renderer"] if r["renderer"] == "mitsuba" else f"adsref {r['setting'].split()[0]}"
        groups.setdefault(key, []).append(r)
    for key, rs in groups.items():
        rs = [r for r in rs if r["rmse"] is not None]   # nothing covered: no error to plot
        if not rs:
            continue
        xs = [max(r["seconds"], 1e-4) for r in rs]
        ys = [max(r["rmse"], 1e-9) for r in rs]
        ax.loglog(xs, ys, "o-" if key == "mitsuba" else "s--", label=key)
        for r, x, y in zip(rs, xs, ys):
            # "16 spp" for Mitsuba, "ssaa 2" for adsref (the legend names the shading mode)
            label = r["setting"].replace("joint ", "") if key == "mitsuba" else r["setting"].split(" ", 1)[-1]
            ax.annotate(label, (x, y), fontsize=6, xytext=(3, 3), textcoords="offset points")
    ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
    ax.set_xlabel("run time [s]")
    ax.set_ylabel("RMSE vs converged reference (covered pixels)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_title("error against run time", fontsize=10)
    fig.tight_layout()
    separate_labels(fig, ax)
    save_figure(fig, path)
    plt.close(fig)
    return fig


def separate_labels(fig, ax, gap: float = 1.0, rounds: int = 50) -> None:
    """Move overlapping point labels apart: each label that overlaps an earlier one (in display pixels) is pushed
    up past it, until none overlap (a few labels: a loop over labels, not pixels)."""
    texts = [t for t in ax.texts]
    renderer = fig.canvas.get_renderer()
    for _ in range(rounds):
        moved = False
        boxes = [t.get_window_extent(renderer) for t in texts]
        for i in range(len(texts)):
            for j in range(i):
                if boxes[i].overlaps(boxes[j]):
                    x, y = texts[i].get_position()
                    texts[i].set_position((x, y + (boxes[j].y1 - boxes[i].y0 + gap) * 72.0 / fig.dpi))
                    boxes[i] = texts[i].get_window_extent(renderer)
                    moved = True
        if not moved:
            return


def _fmt(v) -> str:
    if v is None:
        return "n/a"
    if isinstance(v, float):
        if math.isinf(v):
            return "inf"
        return f"{v:.4g}"
    return str(v)


def difference_map(a: np.ndarray, m: np.ndarray) -> np.ndarray:
    """The heat map's value per pixel: ``max_c |a_c - m_c|``, the largest channel, so its maximum is the
    metrics' ``max_abs`` (:func:`adsref.report.metrics.compute`)."""
    return np.abs(a.astype(np.float64) - m).max(-1)


def write_report(comp: Comparison, out_dir: str | Path) -> Path:
    """Write ``index.html``, its PNGs and ``metrics.json`` into ``out_dir``; returns the HTML path."""
    out = check_output_dir(out_dir)
    a, m = comp.adsref_image, comp.mitsuba.rgb
    # one exposure for both, so that they can be compared by eye
    scale = 1.0 / max(float(np.percentile(np.concatenate([a.ravel(), m.ravel()]), 99.5)), 1e-6)
    save_png(out / "adsref.png", to_srgb8(a * scale))
    save_png(out / "mitsuba.png", to_srgb8(m * scale))
    full = comp.compared != "diffuse + ambient + specular"   # else adsref.png is already the full image
    if full:
        save_png(out / "adsref_full.png", to_srgb8(comp.adsref.rgb * scale))
    write_image(out / "adsref.exr", a)
    write_image(out / "mitsuba.exr", m)
    diff = difference_map(a, m)
    _heatmap(out / "diff.png", diff, "|adsref - Mitsuba|, largest channel (as max_abs)", "absolute difference",
             "inferno")
    fl = flip_map(a, m)
    if fl is not None:
        _heatmap(out / "flip.png", fl, "HDR-FLIP error map", "FLIP", "magma", vmax=1.0)
    if comp.curves:
        _curve_plot(out / "curve.png", comp.curves)
    summary = comp.summary()
    write_json(out / "metrics.json", summary)

    rows = "".join(
        f"<tr><td>{_metric_label(k, comp.metrics)}</td><td>{_fmt(comp.metrics['covered'][k])}</td>"
        f"<td>{_fmt(comp.metrics['all'][k])}</td></tr>" for k in METRIC_NAMES)
    notes = "".join(f"<li>{html.escape(n)}</li>" for n in comp.notes) or "<li>none: every term is comparable</li>"
    t = comp.timings
    curve_rows = "".join(
        f"<tr><td>{html.escape(r['renderer'])}</td><td>{html.escape(r['setting'])}</td>"
        f"<td>{html.escape(str(r.get('backend', '')))}</td><td>{r['seconds'] * 1e3:.1f}</td>"
        f"<td>{_fmt(r['rmse'])}</td><td>{_fmt(r['flip_mean'])}</td><td>{_fmt(r['cie2000_mean'])}</td></tr>"
        for r in comp.curves)
    rs = comp.scene.render
    page = f"""<!doctype html>
<html lang="en"><head><meta charset="utf-8"><title>adsref compare: {html.escape(comp.scene.source)}</title>
<style>
{REPORT_CSS}</style></head><body>
<h1>adsref against Mitsuba 3</h1>
<p>Scene <code>{html.escape(comp.scene.source)}</code>: {rs.width} x {rs.height}, shading <b>{rs.shading}</b>,
specular model {rs.specular_model}, ssaa {rs.ssaa}. Mitsuba {html.escape(comp.mitsuba.variant)}, {comp.mitsuba.spp} spp,
{html.escape(comp.mitsuba.mode)} ({html.escape(passes_text(comp.mitsuba.passes))}).
Compared: adsref <b>{html.escape(comp.compared)}</b> against Mitsuba's radiance (direct illumination; Mitsuba has shadows
and ambient occlusion; adsref {'traces shadows (' + html.escape(rs.shadows) + '), has no ambient occlusion' if rs.shadows != 'none' else 'has neither'}).</p>
<div class="row">
<figure><img src="adsref.png" alt="adsref"><figcaption>adsref ({html.escape(comp.compared)})</figcaption></figure>
<figure><img src="mitsuba.png" alt="Mitsuba"><figcaption>Mitsuba 3 (same exposure)</figcaption></figure>
{'<figure><img src="adsref_full.png" alt="adsref full"><figcaption>adsref, full A + D + S</figcaption></figure>' if full else ''}
</div>
<div class="row">
<figure><img src="diff.png" alt="difference"><figcaption>absolute difference, largest of the three channels
(its maximum is max_abs)</figcaption></figure>
{'<figure><img src="flip.png" alt="FLIP"><figcaption>FLIP error map</figcaption></figure>' if fl is not None else ''}
</div>
<h2>Metrics</h2>
<table><tr><th>metric</th><th>covered pixels ({comp.metrics['covered']['pixels']})</th><th>all pixels ({comp.metrics['all']['pixels']})</th></tr>{rows}</table>
<h2>Run time</h2>
<table><tr><th>renderer</th><th>seconds</th></tr>
<tr><td>adsref (rasterizer) on {html.escape(comp.adsref.stats['backend'])}, warm: the same backend's second render</td><td>{t['adsref_s']:.4f}</td></tr>
<tr><td>adsref, the first render (cold: geometry, kernel compilation)</td><td>{t['adsref_cold_s']:.4f}</td></tr>
<tr><td>Mitsuba 3</td><td>{t['mitsuba_s']:.4f}</td></tr></table>
<h2>Not comparable, or measured on purpose</h2><ul>{notes}</ul>
{'<h2>Error against run time</h2><img src="curve.png" alt="error against run time"><p>' + html.escape(CURVE_NOTE) + '</p><table><tr><th>renderer</th><th>setting</th><th>backend</th><th>ms</th><th>RMSE</th><th>FLIP</th><th>CIEDE2000</th></tr>' + curve_rows + '</table>' if comp.curves else ''}
<p><small>metrics.json holds these numbers; adsref.exr and mitsuba.exr the linear images.</small></p>
</body></html>
"""
    path = out / "index.html"
    write_text(path, page)
    return path


CURVE_NOTE = ("Times are warm: each adsref setting is rendered twice and the second run, on the backend the first "
              "ran (the table's backend column), is timed. Mitsuba's curve renders "
              "all emitters jointly (it then picks one emitter per sample) with its multijitter sampler, whose "
              "stratification depends on how the spp factors into its jitter grid, the emitter choice included: "
              "an spp that stratifies that choice poorly can give more error than a smaller one, so the joint "
              "curve need not fall monotonically from one spp to the next (seen at 1, 2, 3, 4 spp). The levels "
              "are powers of four, and the converged reference is per-light, free of that choice.")


def passes_text(passes: list[str]) -> str:
    """``1 pass: light 0`` / ``3 passes: ...``."""
    return f"{len(passes)} pass{'' if len(passes) == 1 else 'es'}: {', '.join(passes)}"


def _metric_label(name: str, metrics: dict) -> str:
    """A metric's row label; PSNR states its peak (the reference's maximum over the region)."""
    if name != "psnr":
        return name
    peaks = [metrics[r].get("psnr_peak") for r in ("covered", "all")]
    shown = ", ".join(_fmt(p) for p in peaks)
    return f"psnr [dB], peak = the reference's maximum ({shown})"
