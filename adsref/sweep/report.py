"""The sweep report, ``DIR/index.html`` (static, opens from disk): the results table, error against run time
with the Pareto front numbered and keyed, error against each axis (small multiples, log axes where the axis is
log, one colour legend), and images of the Pareto points and the worst points beside their Mitsuba references
(one exposure per row of images)."""

from __future__ import annotations

import html
import json
import math
from pathlib import Path

import numpy as np

from adsref.files import atomic_path, write_text
from adsref.sweep.fits import FITTED, INITIAL, fitted_scene
from adsref.sweep.plan import Plan, reference_path
from adsref.sweep.store import METRICS

ERROR = "rmse"            # the error the plots show (covered pixels, as compare reports it)
TIME = "adsref_s"         # the run time they show: the rasterizer's
MAX_TABLE = 400           # rows in the HTML table; results.parquet has them all
MAX_TICKS = 12            # an axis with at most this many values gets a labelled tick at each of them
MAX_KEY = 16              # Pareto points numbered and keyed in the plot; the page's table has them all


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


def _number(v) -> bool:
    return isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, (bool, np.bool_))


def _distinct(column) -> list:
    """A column's distinct values in order of appearance (lists and arrays compared by their text)."""
    seen: dict[str, object] = {}
    for v in column:
        seen.setdefault(str(v), v)
    return list(seen.values())


def significant_digits(values, tol: float = 1e-6, most: int = 6) -> int:
    """The fewest significant digits (1 to ``most``) that write every value to ``tol`` relative, so a linspace's
    ``0.49999999999999`` is written ``0.5``; values that need more get ``most`` (or as many as keep them apart)."""
    xs = sorted({float(v) for v in values if math.isfinite(float(v))})
    for d in range(1, most + 1):
        if all(abs(float(f"{x:.{d}g}") - x) <= tol * abs(x) for x in xs):
            return d
    d = most
    while d < 17 and len({f"{x:.{d}g}" for x in xs}) < len(xs):
        d += 1
    return d


def value_format(values):
    """A function writing one axis's values by that axis's precision: integers as integers, other numbers to
    :func:`significant_digits` of the axis, anything else as :func:`short` writes it."""
    nums = [v for v in values if _number(v)]
    if len(nums) != len(values) or not nums:
        return short
    if all(float(v).is_integer() and abs(float(v)) < 1e15 for v in nums):
        return lambda v: str(int(float(v))) if _number(v) else short(v)
    d = significant_digits(nums)
    return lambda v: f"{float(v):.{d}g}" if _number(v) else short(v)


def _nice_steps(lo: float, hi: float) -> np.ndarray:
    """Ticks at round values between ``lo`` and ``hi`` (matplotlib's MaxNLocator, 3 to 6 of them)."""
    from matplotlib.ticker import MaxNLocator

    ticks = MaxNLocator(nbins=5, steps=[1, 2, 2.5, 5, 10]).tick_values(lo, hi)
    return ticks[(ticks >= lo) & (ticks <= hi)]


def log_ticks(lo: float, hi: float) -> np.ndarray:
    """Labelled ticks for a log axis from ``lo`` to ``hi``: decades where they span more than two, else
    1-2-5 per decade, else every digit, else round values between the ends (a span of a few digits' steps),
    the first of these with at least three labels."""
    lo, hi = min(lo, hi), max(lo, hi)
    span = math.log10(hi / lo)
    decades = range(math.floor(math.log10(lo)) - 1, math.ceil(math.log10(hi)) + 1)
    for mantissas in ((1,), (1, 2, 5), (1, 2, 5, 3, 4, 6, 7, 8, 9)):
        kept: list[float] = []
        # by priority (decades, then 2 and 5, then the other digits), none closer than a twelfth of the span
        for m in mantissas:
            for e in decades:
                t = m * 10.0 ** e
                if lo * (1 - 1e-9) <= t <= hi * (1 + 1e-9) and all(
                        abs(math.log10(t / k)) >= span / 12 for k in kept):
                    kept.append(t)
        if len(kept) >= 3:
            return np.array(sorted(kept))
    return _nice_steps(lo, hi)


def _fixed_ticks(axis, ticks, labels) -> None:
    from matplotlib.ticker import FixedFormatter, FixedLocator, NullLocator

    axis.set_major_locator(FixedLocator(list(ticks)))
    axis.set_major_formatter(FixedFormatter(list(labels)))
    axis.set_minor_locator(NullLocator())


def label_log_axis(ax, which: str) -> None:
    """Label a continuous log axis (time, error) by :func:`log_ticks` of its current limits, each tick written
    to the precision the ticks need."""
    lim = ax.get_xlim() if which == "x" else ax.get_ylim()
    ticks = log_ticks(*lim)
    fmt = value_format([float(t) for t in ticks])
    _fixed_ticks(ax.xaxis if which == "x" else ax.yaxis, ticks, [fmt(float(t)) for t in ticks])


def _label_values(ax, values, log: bool) -> None:
    """A numeric sweep axis: a labelled tick at each of its values when there are few, else round values
    (integer ones on an integer axis); its values written by :func:`value_format`."""
    from matplotlib.ticker import FuncFormatter, MaxNLocator, NullLocator

    fmt = value_format(list(values))
    xs = sorted({float(v) for v in values})
    if len(xs) <= MAX_TICKS:
        labelled = {fmt(x): x for x in reversed(xs)}          # one tick per label
        _fixed_ticks(ax.xaxis, sorted(labelled.values()), sorted(labelled, key=labelled.get))
        return
    integer = all(float(v).is_integer() for v in values)
    if log:
        ticks = [t for t in log_ticks(xs[0], xs[-1]) if not integer or float(t).is_integer()]
        _fixed_ticks(ax.xaxis, ticks, [value_format(ticks)(t) for t in ticks])
        return
    ax.xaxis.set_major_locator(MaxNLocator(nbins=6, integer=integer))
    ax.xaxis.set_minor_locator(NullLocator())
    ax.xaxis.set_major_formatter(FuncFormatter(lambda x, _: fmt(int(round(x)) if integer else x)))


def colours(ok, colour_by: str | None) -> dict[str, str]:
    """The colour of each value of the ``colour_by`` axis (by first appearance), shared by both plots."""
    if colour_by is None:
        return {}
    return {v: f"C{i % 10}" for i, v in enumerate(dict.fromkeys(ok[colour_by].astype(str)))}


def _colour_label(ok, colour_by: str, value: str) -> str:
    fmt = value_format(_distinct(ok[colour_by]))
    raw = next(v for v in ok[colour_by] if str(v) == value)
    return f"{colour_by} = {fmt(raw)}"


def _point_text(r, keys: list[str], formats: dict) -> str:
    return ", ".join(f"{k.split('.')[-1]}={formats[k](r[k])}" for k in keys)


_OFFSETS = ((5, 4), (5, -11), (-12, 4), (-12, -11), (5, 14), (5, -21), (-12, 14), (-12, -21), (14, -4), (-21, -4))


def _label_offset(ax, x: float, y: float, placed: list) -> tuple[int, int]:
    """The first offset (points) that puts a point's number at least 9 points from every number placed so far
    (appended to ``placed``, in points on the figure); the first offset when none does."""
    px, py = ax.transData.transform((x, y)) * 72.0 / ax.figure.dpi
    best = _OFFSETS[0]
    for dx, dy in _OFFSETS:
        if all(math.hypot(px + dx - qx, py + dy - qy) >= 9 for qx, qy in placed):
            best = (dx, dy)
            break
    placed.append((px + best[0], py + best[1]))
    return best


def pareto_plot(ok, front: np.ndarray, path: Path, colour_by: str | None, labels: list[str], title: str = "") -> None:
    """Error against the rasterizer's run time, log-log, the Pareto front joined and circled; its points are
    numbered by run time and keyed beside the plot (their axis values), the colours in the legend."""
    plt = _plt()
    keys = list(labels)
    formats = {k: value_format(_distinct(ok[k])) for k in labels}
    n_front = int(front.sum())
    keyed = min(n_front, MAX_KEY)
    fig = plt.figure(figsize=(6.4 + (3.6 if keyed else 0), 4.6), dpi=100)
    ax = fig.add_axes((0.1, 0.12, 0.86 * 6.4 / (6.4 + (3.6 if keyed else 0)), 0.8))
    t, e = ok[TIME].to_numpy(float), np.maximum(ok[ERROR].to_numpy(float), 1e-12)
    if colour_by is not None:
        for value, c in colours(ok, colour_by).items():
            sub = ok[ok[colour_by].astype(str) == value]
            ax.scatter(sub[TIME], np.maximum(sub[ERROR], 1e-12), s=18, color=c,
                       label=_colour_label(ok, colour_by, value))
    else:
        ax.scatter(t, e, s=18, label="points")
    order = np.argsort(t[front], kind="stable")
    ft, fe = t[front][order], e[front][order]
    ax.plot(ft, fe, "k-", lw=1, drawstyle="steps-post")
    ax.scatter(ft, fe, s=70, facecolors="none", edgecolors="k", label="Pareto front (numbered by run time)")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.autoscale_view()
    label_log_axis(ax, "x")
    label_log_axis(ax, "y")
    rows = ok[front].iloc[order]
    key_lines, placed = [], []
    for n, ((_, r), x, y) in enumerate(zip(rows.iterrows(), ft, fe)):
        if n >= keyed:
            break
        ax.annotate(str(n + 1), (x, y), fontsize=7, xytext=_label_offset(ax, x, y, placed),
                    textcoords="offset points")
        key_lines.append(f"{n + 1:>2}  {_point_text(r, keys, formats)}")
    if n_front > keyed:
        key_lines.append(f"... {n_front - keyed} more in the page's table")
    if key_lines:
        fig.text(0.1 + 0.86 * 6.4 / 10.0 + 0.02, 0.92, "Pareto front\n" + "\n".join(key_lines), fontsize=7,
                 va="top", ha="left", family="monospace")
    ax.set_xlabel("adsref run time [s]")
    ax.set_ylabel("RMSE against Mitsuba (covered pixels)")
    ax.set_title(title or "error against run time", fontsize=10)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)
    _save(fig, path)


def short(v) -> str:
    """A category's label: an engine model's name for ``{model = ...}`` tables (stored as JSON), a list's numbers
    (``[1, 0.5, 0]``), else the value."""
    if isinstance(v, (list, tuple, np.ndarray)):
        return ("[" + ", ".join(f"{float(x):.4g}" if _number(x) else str(x) for x in v) + "]")[:18]
    if isinstance(v, str) and v.startswith("{"):
        try:
            d = json.loads(v)
        except ValueError:
            return v[:18]
        return str(d.get("model", v))[:18]
    return str(v)[:18]


def axes_plot(ok, axes: list[dict], path: Path, colour_by: str | None) -> None:
    """Small multiples: the error against each axis (log where the axis is log; categories spaced evenly;
    numeric axes labelled at their values), coloured as the Pareto plot, with one colour legend."""
    plt = _plt()
    n = len(axes)
    cols = min(n, 3)
    rows = math.ceil(n / cols)
    legend = colour_by is not None
    fig, grid = plt.subplots(rows, cols, figsize=(3.4 * cols, 2.8 * rows + (0.5 if legend else 0)), dpi=100,
                             squeeze=False)
    palette = colours(ok, colour_by)
    for ax_info, ax in zip(axes, grid.ravel()):
        key = ax_info["key"]
        numeric = ok[key].map(_number).all()
        cats = list(dict.fromkeys(ok[key].astype(str)))
        groups = [(v, ok[ok[colour_by].astype(str) == v]) for v in palette] if colour_by else [("", ok)]
        for value, sub in groups:
            x = sub[key].to_numpy(float) if numeric else [cats.index(v) for v in sub[key].astype(str)]
            ax.scatter(x, np.maximum(sub[ERROR].to_numpy(float), 1e-12), s=12, color=palette.get(value, "C0"))
        if numeric and ax_info["log"]:
            ax.set_xscale("log")
        if numeric:
            _label_values(ax, list(ok[key]), ax_info["log"])
        else:
            fmt = value_format(_distinct(ok[key]))
            raw = {str(v): v for v in ok[key]}
            ax.set_xticks(range(len(cats)), [fmt(raw[c]) for c in cats], rotation=30, fontsize=6, ha="right")
            ax.set_xlim(-0.5, len(cats) - 0.5)
        ax.set_yscale("log")
        ax.autoscale_view()
        label_log_axis(ax, "y")
        ax.set_title(key, fontsize=8)
        ax.grid(True, which="both", alpha=0.3)
        ax.tick_params(labelsize=7)
    for ax in grid.ravel()[n:]:
        ax.axis("off")
    for r in range(rows):
        grid[r, 0].set_ylabel("RMSE", fontsize=8)
    if legend:
        handles = [plt.Line2D([], [], ls="", marker="o", ms=5, color=c) for c in palette.values()]
        fig.legend(handles, [_colour_label(ok, colour_by, v) for v in palette], loc="lower center",
                   ncol=min(len(palette), 5), fontsize=7, frameon=False)
        fig.tight_layout(rect=(0, 0.5 / (2.8 * rows + 0.5), 1, 1))
    else:
        fig.tight_layout()
    _save(fig, path)


def point_pair(plan: Plan, out: Path, point_id: str, row=None) -> tuple[np.ndarray, np.ndarray] | None:
    """The point's adsref render (the compared layers) and its Mitsuba reference, linear RGB; ``None`` without
    the reference file.  In a fit sweep, the render of the fitted scene (``row``'s ``fitted.KEY`` values)."""
    from adsref.harness.comparison import comparable_image
    from adsref.harness.reference import load_reference
    from adsref.pipeline.render import render
    from adsref.sweep.spec import point_scene

    point = next(p for p in plan.points if p.id == point_id)
    ref_file = reference_path(out, point.reference)
    if not ref_file.is_file():
        return None
    ref = load_reference(ref_file)
    scene = point_scene(plan.sweep, plan.scene_dict(point))
    if plan.fit and row is not None:
        scene = fitted_scene(scene, list(plan.fit), row)
    img, _ = comparable_image(render(scene), ref.includes_ambient, ref.includes_specular)
    return img, ref.rgb


def exposure(images) -> float:
    """One exposure for a row of images: the 99.5th percentile of all their pixels maps to white."""
    return 1.0 / max(float(np.percentile(np.concatenate([np.asarray(i).ravel() for i in images]), 99.5)), 1e-6)


def point_images(out: Path, name: str, img: np.ndarray, ref: np.ndarray, scale: float) -> tuple[str, str]:
    """``img`` and ``ref`` as ``images/NAME_adsref.png`` and ``images/NAME_mitsuba.png``, times ``scale``."""
    from PIL import Image

    from adsref.materials.colors import to_srgb8

    names = (f"{name}_adsref.png", f"{name}_mitsuba.png")
    for file, rgb in zip(names, (img, ref)):
        with atomic_path(out / "images" / file) as tmp:
            Image.fromarray(to_srgb8(rgb * scale)).save(tmp, format="png")
    return names


def _cell(v, fmt=None) -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return ""
    if fmt is not None:
        return html.escape(fmt(v))
    if isinstance(v, float):
        return f"{v:.4g}"
    if isinstance(v, (list, tuple, np.ndarray)):
        return html.escape(json.dumps([float(x) for x in v]))
    return html.escape(str(v))


def _table(df, columns: list[str], formats: dict | None = None, ident: str = "") -> str:
    formats = formats or {}
    head = "".join(f"<th>{html.escape(c)}</th>" for c in columns)
    body = "".join("<tr>" + "".join(f"<td>{_cell(r[c], formats.get(c))}</td>" for c in columns) + "</tr>"
                   for _, r in df.iterrows())
    attr = f" id=\"{ident}\"" if ident else ""
    return f"<table{attr}><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"


_STYLE = ("body{font-family:sans-serif;margin:1.5em;max-width:1200px}table{border-collapse:collapse;font-size:12px}"
          "td,th{border:1px solid #ccc;padding:2px 6px;text-align:right}th{background:#eee}"
          ".gallery{display:flex;flex-wrap:wrap;gap:18px 22px;margin:10px 0}"
          "figure{margin:0;text-align:center;font-size:11px;max-width:492px}"
          ".pair{display:flex;gap:12px}img{image-rendering:pixelated}p.caption{font-size:13px;color:#444}")


def _axis_formats(plan: Plan, df) -> dict:
    """:func:`value_format` of each numeric axis (the others keep :func:`_cell`'s form)."""
    return {ax.key: value_format(_distinct(df[ax.key])) for ax in plan.sweep.axes
            if ax.key in df and len(df) and df[ax.key].map(_number).all()}


def _gallery(plan: Plan, out: Path, ok, ids: list[str], prefix: str) -> str:
    """A row of points beside their Mitsuba references, every image at one exposure (:func:`exposure`)."""
    pairs = [(pid, point_pair(plan, out, pid, ok[ok["point"] == pid].iloc[0])) for pid in ids]
    pairs = [(pid, p) for pid, p in pairs if p is not None]
    if not pairs:
        return "<p>No Mitsuba references on disk for these points.</p>"
    scale = exposure([a for _, p in pairs for a in p])
    formats = _axis_formats(plan, ok)
    parts = []
    for n, (pid, (img, ref)) in enumerate(pairs):
        names = point_images(out, f"{prefix}{n}", img, ref, scale)
        r = ok[ok["point"] == pid].iloc[0]
        caption = ", ".join(f"{html.escape(ax.key)} = {_cell(r[ax.key], formats.get(ax.key))}"
                            for ax in plan.sweep.axes)
        parts.append(f"<figure><div class=\"pair\"><img src=\"images/{names[0]}\" width=\"240\" alt=\"adsref\">"
                     f"<img src=\"images/{names[1]}\" width=\"240\" alt=\"Mitsuba\"></div><figcaption>adsref | "
                     f"Mitsuba: {caption}; RMSE {_cell(float(r[ERROR]))}, adsref {_cell(float(r[TIME]) * 1e3)} ms"
                     "</figcaption></figure>")
    return ("<p class=\"caption\">Every image in this row has one exposure (the brightest 0.5 % of all its pixels "
            "white), so a dimmer point looks dimmer.</p><div class=\"gallery\">" + "".join(parts) + "</div>")


def colour_column(plan: Plan, ok):
    """The points' colours: the first axis with at most 8 values, where zipped axes count as one (their
    values joined, as ``shadows + size = map, 256``, a column added to a copy of ``ok``); ``None`` if none."""
    groups: dict = {}
    for ax in plan.sweep.axes:
        groups.setdefault(ax.zip or f"#{ax.index}", []).append(ax.key)
    for keys in groups.values():
        if len(keys) == 1:
            column = keys[0]
        else:
            column = " + ".join(k.split(".")[-1] for k in keys)
            formats = {k: value_format(_distinct(ok[k])) for k in keys}
            ok = ok.copy()
            ok[column] = [", ".join(formats[k](r[k]) for k in keys) for _, r in ok.iterrows()]
        if ok[column].astype(str).nunique() <= 8:
            return ok, column
    return ok, None


def _front_table(plan: Plan, ok, front: np.ndarray) -> str:
    rows = ok[front].sort_values(TIME, kind="stable").reset_index(drop=True)
    rows.insert(0, "#", [str(i + 1) for i in range(len(rows))])
    cols = ["#", "point"] + [ax.key for ax in plan.sweep.axes] + [ERROR, TIME]
    return _table(rows, cols, _axis_formats(plan, ok), "pareto-front")


def write_report(plan: Plan, df, out: str | Path, images: int = 6, worst: int = 3) -> Path:
    """Write ``DIR/index.html`` and its PNGs (plots, and renders of ``images`` Pareto and ``worst`` points)."""
    out = Path(out)
    (out / "images").mkdir(parents=True, exist_ok=True)
    axes = [{"key": ax.key, "log": ax.log} for ax in plan.sweep.axes]
    ok = df[df["status"] == "ok"].dropna(subset=[ERROR, TIME]).reset_index(drop=True) if len(df) else df
    failed = int((df["status"] != "ok").sum()) if len(df) else 0
    sections = [f"<h1>Sweep: {html.escape(plan.sweep.title)}</h1>",
                f"<p>{len(plan.points)} points ({len(df)} with a row, {failed} failed), "
                f"{len(plan.references)} Mitsuba reference{'' if len(plan.references) == 1 else 's'}. "
                f"Sweep file: <code>{html.escape(plan.sweep.source)}</code>; "
                "all rows: <code>results.parquet</code> (<code>pandas.read_parquet</code>).</p>"]
    if len(ok):
        front = pareto_front(ok[TIME].to_numpy(float), ok[ERROR].to_numpy(float))
        ok, colour = colour_column(plan, ok)
        pareto_plot(ok, front, out / "pareto.png", colour, [a["key"] for a in axes], plan.sweep.title)
        axes_plot(ok, axes, out / "axes.png", colour)
        pareto_ids = list(ok[front].sort_values(TIME)["point"])
        step = max(1, math.ceil(len(pareto_ids) / images))
        worst_ids = list(ok.sort_values(ERROR, ascending=False)["point"][:worst])
        what = ("RMSE of adsref against Mitsuba on covered pixels against adsref's render time" if not plan.fit else
                f"RMSE of the fitted scene against Mitsuba (fit: {', '.join(plan.fit)}) against the fit's time")
        sections += ["<h2>Error against run time</h2><p>" + html.escape(what) + "; circled and numbered by run "
                     "time: the Pareto front (no other point is both faster and closer), keyed beside the plot "
                     "and in the table below it.</p>"
                     "<img src=\"pareto.png\" alt=\"error against run time\">"
                     "<h3>The Pareto front</h3>" + _front_table(plan, ok, front),
                     "<h2>Error against each axis</h2><img src=\"axes.png\" alt=\"error against each axis\">",
                     "<h2>Pareto points beside their Mitsuba references</h2>"
                     + _gallery(plan, out, ok, pareto_ids[::step][:images], "pareto"),
                     "<h2>Worst points</h2>" + _gallery(plan, out, ok, worst_ids, "worst")]
    columns = ["point"] + [a["key"] for a in axes] + ["status", "error", *METRICS, "adsref_s", "mitsuba_s",
                                                      "mitsuba_cached"]
    if plan.fit:   # a fit sweep: the metrics are the fitted scene's; the starting point's and the values beside
        columns += [INITIAL + ERROR, "fit_iterations"] + [FITTED + k for k in plan.fit]
    shown = df.sort_values(ERROR, na_position="first") if len(df) else df
    note = f" (the {MAX_TABLE} with the largest errors first)" if len(df) > MAX_TABLE else ""
    if len(df) > MAX_TABLE:
        shown = shown.iloc[::-1][:MAX_TABLE]
    sections.append(f"<h2>Results{note}</h2>" + (_table(shown, columns, _axis_formats(plan, df), "results") if len(df)
                                                 else "<p>No rows yet.</p>"))
    page = ("<!DOCTYPE html><html><head><meta charset=\"utf-8\"><link rel=\"icon\" href=\"data:,\">"
            f"<title>adsref sweep: {html.escape(plan.sweep.title)}</title><style>{_STYLE}</style></head><body>"
            + "".join(sections) + "</body></html>")
    path = out / "index.html"
    write_text(path, page)
    return path
