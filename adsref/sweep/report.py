"""The sweep report, ``DIR/index.html`` (static, opens from disk): the results table, error against run time
with the Pareto front marked, error against each axis (small multiples, log axes where the axis is log), and
images of the Pareto points and the worst points beside their Mitsuba references."""

from __future__ import annotations

import html
import json
import math
from pathlib import Path

import numpy as np

from adsref.files import atomic_path, write_text
from adsref.sweep.plan import Plan, reference_path
from adsref.sweep.store import METRICS

ERROR = "rmse"            # the error the plots show (covered pixels, as compare reports it)
TIME = "adsref_s"         # the run time they show: the rasterizer's
MAX_TABLE = 400           # rows in the HTML table; results.parquet has them all


def pareto_front(times: np.ndarray, errors: np.ndarray) -> np.ndarray:
    """Mask of the points no other point beats in both run time and error: sorted by time (then error), a
    point is on the front when its error is below every faster point's (the non-dominated set)."""
    on = np.zeros(len(times), dtype=bool)
    if len(times) == 0:
        return on
    order = np.lexsort((errors, times))
    e = errors[order]
    on[order] = e < np.r_[np.inf, np.minimum.accumulate(e)[:-1]]
    return on


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig, path: Path) -> None:
    try:
        with atomic_path(path) as tmp:
            fig.savefig(tmp, format="png")
    finally:
        _plt().close(fig)


def pareto_plot(ok, front: np.ndarray, path: Path, colour_by: str | None, labels: list[str], title: str = "") -> None:
    """Error against the rasterizer's run time, log-log, the Pareto front joined, marked and labelled."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6.4, 4.4), dpi=100)
    t, e = ok[TIME].to_numpy(float), np.maximum(ok[ERROR].to_numpy(float), 1e-12)
    if colour_by is not None:
        for value, sub in ok.groupby(ok[colour_by].astype(str), sort=False):
            ax.scatter(sub[TIME], np.maximum(sub[ERROR], 1e-12), s=18, label=f"{colour_by} = {short(value)}")
    else:
        ax.scatter(t, e, s=18, label="points")
    order = np.argsort(t[front])
    ax.plot(t[front][order], e[front][order], "k-", lw=1, drawstyle="steps-post")
    ax.scatter(t[front], e[front], s=70, facecolors="none", edgecolors="k", label="Pareto front")
    for (_, r), x, y in list(zip(ok[front].iterrows(), t[front], e[front]))[:10]:
        text = ", ".join(f"{k.split('.')[-1]}={short(r[k])}" for k in labels if k != colour_by)
        ax.annotate(text, (x, y), fontsize=6, xytext=(4, 4), textcoords="offset points")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.xaxis.set_minor_formatter(plt.NullFormatter())
    ax.set_xlabel("adsref run time [s]")
    ax.set_ylabel("RMSE against Mitsuba (covered pixels)")
    ax.set_title(title or "error against run time", fontsize=10)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    _save(fig, path)


def short(v) -> str:
    """A category's label: an engine model's name for ``{model = ...}`` tables (stored as JSON), else the value."""
    if isinstance(v, str) and v.startswith("{"):
        try:
            d = json.loads(v)
        except ValueError:
            return v[:18]
        return str(d.get("model", v))[:18]
    return str(v)[:18]


def axes_plot(ok, axes: list[dict], path: Path, colour_by: str | None) -> None:
    """Small multiples: the error against each axis (log where the axis is log; categories spaced evenly),
    coloured as the Pareto plot."""
    plt = _plt()
    n = len(axes)
    cols = min(n, 3)
    rows = math.ceil(n / cols)
    fig, grid = plt.subplots(rows, cols, figsize=(3.4 * cols, 2.8 * rows), dpi=100, squeeze=False)
    for ax_info, ax in zip(axes, grid.ravel()):
        key = ax_info["key"]
        numeric = ok[key].map(lambda v: isinstance(v, (int, float)) and not isinstance(v, bool)).all()
        cats = list(dict.fromkeys(ok[key].astype(str)))
        groups = ok.groupby(ok[colour_by].astype(str), sort=False) if colour_by else [("", ok)]
        for _, sub in groups:
            x = sub[key].to_numpy(float) if numeric else [cats.index(v) for v in sub[key].astype(str)]
            ax.scatter(x, np.maximum(sub[ERROR].to_numpy(float), 1e-12), s=12)
        if numeric and ax_info["log"]:
            ax.set_xscale("log")
        if not numeric:
            ax.set_xticks(range(len(cats)), [short(c) for c in cats], rotation=30, fontsize=6, ha="right")
        ax.xaxis.set_minor_formatter(_plt().NullFormatter())
        ax.set_yscale("log")
        ax.set_title(key, fontsize=8)
        ax.grid(True, which="both", alpha=0.3)
        ax.tick_params(labelsize=7)
    for ax in grid.ravel()[n:]:
        ax.axis("off")
    grid[0, 0].set_ylabel("RMSE", fontsize=8)
    fig.tight_layout()
    _save(fig, path)


def point_images(plan: Plan, out: Path, point_id: str, name: str) -> tuple[str, str] | None:
    """The point's adsref render (the compared layers) and its Mitsuba reference as PNGs, one exposure."""
    from PIL import Image

    from adsref.harness.comparison import comparable_image
    from adsref.harness.reference import load_reference
    from adsref.materials.colors import to_srgb8
    from adsref.pipeline.render import render
    from adsref.sweep.spec import point_scene

    point = next(p for p in plan.points if p.id == point_id)
    ref_file = reference_path(out, point.reference)
    if not ref_file.is_file():
        return None
    ref = load_reference(ref_file)
    img, _ = comparable_image(render(point_scene(plan.sweep, plan.scene_dict(point))), ref.includes_ambient,
                              ref.includes_specular)
    scale = 1.0 / max(float(np.percentile(np.concatenate([img.ravel(), ref.rgb.ravel()]), 99.5)), 1e-6)
    names = (f"{name}_adsref.png", f"{name}_mitsuba.png")
    for file, rgb in zip(names, (img, ref.rgb)):
        with atomic_path(out / "images" / file) as tmp:
            Image.fromarray(to_srgb8(rgb * scale)).save(tmp, format="png")
    return names


def _cell(v) -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return ""
    if isinstance(v, float):
        return f"{v:.4g}"
    if isinstance(v, (list, tuple, np.ndarray)):
        return html.escape(json.dumps([float(x) for x in v]))
    return html.escape(str(v))


def _table(df, columns: list[str]) -> str:
    head = "".join(f"<th>{html.escape(c)}</th>" for c in columns)
    body = "".join("<tr>" + "".join(f"<td>{_cell(r[c])}</td>" for c in columns) + "</tr>"
                   for _, r in df.iterrows())
    return f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"


_STYLE = ("body{font-family:sans-serif;margin:1.5em;max-width:1200px}table{border-collapse:collapse;font-size:12px}"
          "td,th{border:1px solid #ccc;padding:2px 6px;text-align:right}th{background:#eee}"
          "figure{display:inline-block;margin:6px;text-align:center;font-size:11px}img{image-rendering:pixelated}")


def _gallery(plan: Plan, out: Path, ok, ids: list[str], prefix: str) -> str:
    parts = []
    for n, pid in enumerate(ids):
        names = point_images(plan, out, pid, f"{prefix}{n}")
        if names is None:
            continue
        r = ok[ok["point"] == pid].iloc[0]
        caption = ", ".join(f"{html.escape(ax.key)} = {_cell(r[ax.key])}" for ax in plan.sweep.axes)
        parts.append(f"<figure><img src=\"images/{names[0]}\" width=\"240\" alt=\"adsref\">"
                     f"<img src=\"images/{names[1]}\" width=\"240\" alt=\"Mitsuba\"><figcaption>adsref | Mitsuba: "
                     f"{caption}; RMSE {_cell(float(r[ERROR]))}, adsref {_cell(float(r[TIME]) * 1e3)} ms</figcaption></figure>")
    return "".join(parts)


def write_report(plan: Plan, df, out: str | Path, images: int = 6, worst: int = 3) -> Path:
    """Write ``DIR/index.html`` and its PNGs (plots, and renders of ``images`` Pareto and ``worst`` points)."""
    out = Path(out)
    (out / "images").mkdir(parents=True, exist_ok=True)
    axes = [{"key": ax.key, "log": ax.log} for ax in plan.sweep.axes]
    ok = df[df["status"] == "ok"].dropna(subset=[ERROR, TIME]).reset_index(drop=True) if len(df) else df
    failed = int((df["status"] != "ok").sum()) if len(df) else 0
    sections = [f"<h1>Sweep: {html.escape(plan.sweep.title)}</h1>",
                f"<p>{len(plan.points)} points ({len(df)} with a row, {failed} failed), "
                f"{len(plan.references)} Mitsuba references. Sweep file: <code>{html.escape(plan.sweep.source)}</code>; "
                "all rows: <code>results.parquet</code> (<code>pandas.read_parquet</code>).</p>"]
    if len(ok):
        front = pareto_front(ok[TIME].to_numpy(float), ok[ERROR].to_numpy(float))
        colour = next((a["key"] for a in axes if ok[a["key"]].astype(str).nunique() <= 8), None)
        pareto_plot(ok, front, out / "pareto.png", colour, [a["key"] for a in axes], plan.sweep.title)
        axes_plot(ok, axes, out / "axes.png", colour)
        pareto_ids = list(ok[front].sort_values(TIME)["point"])
        step = max(1, math.ceil(len(pareto_ids) / images))
        worst_ids = list(ok.sort_values(ERROR, ascending=False)["point"][:worst])
        sections += ["<h2>Error against run time</h2><p>RMSE of adsref against Mitsuba on covered pixels against "
                     "adsref's render time; circled: the Pareto front (no other point is both faster and closer).</p>"
                     "<img src=\"pareto.png\" alt=\"error against run time\">",
                     "<h2>Error against each axis</h2><img src=\"axes.png\" alt=\"error against each axis\">",
                     "<h2>Pareto points beside their Mitsuba references</h2>"
                     + _gallery(plan, out, ok, pareto_ids[::step][:images], "pareto"),
                     "<h2>Worst points</h2>" + _gallery(plan, out, ok, worst_ids, "worst")]
    columns = ["point"] + [a["key"] for a in axes] + ["status", "error", *METRICS, "adsref_s", "mitsuba_s",
                                                      "mitsuba_cached"]
    shown = df.sort_values(ERROR, na_position="first") if len(df) else df
    note = f" (the {MAX_TABLE} with the largest errors first)" if len(df) > MAX_TABLE else ""
    if len(df) > MAX_TABLE:
        shown = shown.iloc[::-1][:MAX_TABLE]
    sections.append(f"<h2>Results{note}</h2>" + (_table(shown, columns) if len(df) else "<p>No rows yet.</p>"))
    page = ("<!DOCTYPE html><html><head><meta charset=\"utf-8\"><link rel=\"icon\" href=\"data:,\">"
            f"<title>adsref sweep: {html.escape(plan.sweep.title)}</title><style>{_STYLE}</style></head><body>"
            + "".join(sections) + "</body></html>")
    path = out / "index.html"
    write_text(path, page)
    return path
