"""``adsref engines``' report: ``DIR/engines.json`` (the ``engines`` schema, :mod:`adsref.schemas`) and
``DIR/index.html`` with its pictures.

The page shows, per engine, its image, its reading (adsref's render with ``--lights READINGS[engine]``) and
physics (Mitsuba) side by side at one exposure, and two heat maps: ``|engine - physics|`` and
``|engine - reading|`` (the largest channel, as ``max_abs``; :func:`adsref.report.html.difference_map`), over the
compared (interior, unshadowed) pixels; then a table of every engine's numbers, its version and time, and the
cross-check line (Cycles against Mitsuba).  Images are in radiance at physics' units: an engine whose units differ
(Blender's 683 lm/W) is shown times its ``unit_scale``, said in its caption.  ``DIR/ENGINE.exr`` holds each
engine's image as it rendered it (its own units), for ``adsref check``; ``DIR/physics.exr`` the reference.
Every file is written atomically (:mod:`adsref.files`).
"""

from __future__ import annotations

__all__ = ["summary", "write_report"]

import html
from pathlib import Path

import numpy as np

from adsref.engines.lineup import CHECK_MEDIAN, LIT, EngineRow, Lineup, cross_check
from adsref.engines.physics import PHYSICS

# the keys of a comparison in engines.json (the schema's "comparison"); the check's verdict only against the reading
_METRIC_KEYS = ("rmse", "relmse", "max_abs", "psnr", "cie2000_mean", "flip_mean", "median_rel_error",
                "p99_rel_error", "power_ratio", "pixels", "passed", "criterion", "reference_note")


def _metrics(m: dict | None) -> dict | None:
    return None if m is None else {k: m[k] for k in _METRIC_KEYS if k in m}


def _row_json(row: EngineRow) -> dict:
    return {"engine": row.engine, "version": row.version, "seconds": row.seconds, "reading": row.reading,
            "encoding": row.encoding, "unit_scale": row.unit_scale, "error": row.error,
            "image": None if row.image is None else f"{row.engine}.exr", "notes": list(row.notes),
            "vs_reading": _metrics(row.vs_reading), "vs_physics": _metrics(row.vs_physics),
            "reading_vs_physics": _metrics(row.reading_vs_physics)}


def summary(lineup: Lineup) -> dict:
    """The ``engines.json`` content."""
    from adsref import __version__
    from adsref.schemas import SCHEMA_VERSIONS

    p = lineup.physics
    return {"schema_version": SCHEMA_VERSIONS["engines"], "adsref_version": __version__,
            "scene": lineup.file.source, "file": str(lineup.file.path), "width": lineup.width,
            "height": lineup.height, "spp": lineup.spp, "engine_spp": lineup.engine_spp,
            "mask": "interior, unshadowed",
            "physics": {"renderer": "mitsuba", "variant": p.variant, "spp": p.spp, "seconds": p.seconds,
                        "definition": PHYSICS, "notes": list(p.notes)},
            "cross_check": cross_check(lineup), "notes": list(lineup.notes), "timings": lineup.seconds,
            "engines": [_row_json(r) for r in lineup.rows]}


def _pictures(lineup: Lineup, out: Path, scale: float) -> None:
    """Each engine's image, reading and heat maps, and physics, as PNGs; the engines' images and physics as EXR."""
    from adsref.materials.colors import to_srgb8
    from adsref.report.html import _heatmap, difference_map
    from adsref.report.images import save_png, write_image

    save_png(out / "physics.png", to_srgb8(lineup.physics.rgb * scale))
    write_image(out / "physics.exr", lineup.physics.rgb)
    m = lineup.mask
    done = set()
    for r in lineup.rows:
        if r.reading not in done:
            save_png(out / f"reading_{r.reading}.png", to_srgb8(r.reading_image * r.unit_scale * scale))
            done.add(r.reading)
        if r.image is None:
            continue
        write_image(out / f"{r.engine}.exr", r.image)
        img = r.image * r.unit_scale
        save_png(out / f"{r.engine}.png", to_srgb8(img * scale))
        vs_p = np.where(m, difference_map(img, lineup.physics.rgb), 0.0)
        vs_r = np.where(m, difference_map(img, r.reading_image * r.unit_scale), 0.0)
        _heatmap(out / f"{r.engine}_vs_physics.png", vs_p, f"|{r.engine} - physics|, largest channel",
                 "absolute difference", "inferno")
        _heatmap(out / f"{r.engine}_vs_reading.png", vs_r, f"|{r.engine} - its reading ({r.reading})|",
                 "absolute difference", "inferno")


def _cell(v) -> str:
    from adsref.report.html import _fmt

    return html.escape(_fmt(v))


def _table(lineup: Lineup) -> str:
    head = ("<tr><th>engine</th><th>version</th><th>seconds</th><th>reading</th>"
            "<th>vs reading: median rel.</th><th>p99 rel.</th><th>rmse</th><th>check</th>"
            "<th>vs physics: median rel.</th><th>light / physics</th><th>rmse</th><th>FLIP</th><th>CIEDE2000</th>"
            "<th>reading vs physics: median rel.</th><th>light / physics</th></tr>")
    rows = []
    for r in lineup.rows:
        vr, vp, pr = r.vs_reading or {}, r.vs_physics or {}, r.reading_vs_physics or {}
        check = "" if not vr else ("pass" if vr.get("passed") else "FAIL")
        first = (f"<td>{html.escape(r.engine)}</td><td>{html.escape(r.version or '')}</td>"
                 f"<td>{_cell(r.seconds)}</td><td>{html.escape(r.reading)}</td>")
        if r.error is not None:
            body = f"<td colspan='9' class='err'>{html.escape(r.error)}</td>"
        else:
            body = "".join(f"<td>{_cell(v)}</td>" for v in (vr.get("median_rel_error"), vr.get("p99_rel_error"),
                                                           vr.get("rmse"))) + f"<td>{check}</td>"
            body += "".join(f"<td>{_cell(v)}</td>" for v in (vp.get("median_rel_error"), vp.get("power_ratio"),
                                                            vp.get("rmse"), vp.get("flip_mean"),
                                                            vp.get("cie2000_mean")))
        body += f"<td>{_cell(pr.get('median_rel_error'))}</td><td>{_cell(pr.get('power_ratio'))}</td>"
        rows.append(f"<tr>{first}{body}</tr>")
    return f"<table>{head}{''.join(rows)}</table>"


def _figure(src: str, caption: str) -> str:
    return (f"<figure><img src='{html.escape(src)}' alt='{html.escape(caption)}'>"
            f"<figcaption>{caption}</figcaption></figure>")


def _engine_section(r: EngineRow) -> str:
    units = f" x {r.unit_scale:.6g} (to the extension's units)" if r.unit_scale != 1 else ""
    reading = _figure(f"reading_{r.reading}.png", f"its reading: adsref <code>--lights {html.escape(r.reading)}"
                                                  f"</code> / pi{units}")
    phys = _figure("physics.png", "physics: Mitsuba 3")
    if r.image is None:
        return (f"<h3>{html.escape(r.engine)}: did not render</h3><p class='err'>{html.escape(r.error)}</p>"
                f"<div class='row'>{reading}{phys}</div>")
    notes = "".join(f"<li>{html.escape(n)}</li>" for n in r.notes)
    engine = _figure(f"{r.engine}.png", f"{html.escape(r.engine)} {html.escape(r.version or '')}{units}"
                                        f" ({html.escape(r.encoding or 'float')} pixels)")
    return (f"<h3>{html.escape(r.engine)} {html.escape(r.version or '')} ({r.seconds:.2f} s)</h3>"
            f"<div class='row'>{engine}{reading}{phys}</div><div class='row'>"
            f"{_figure(f'{r.engine}_vs_physics.png', 'against physics')}"
            f"{_figure(f'{r.engine}_vs_reading.png', 'against its reading')}</div>"
            + (f"<ul>{notes}</ul>" if notes else ""))


def write_report(lineup: Lineup, out_dir: str | Path) -> Path:
    """Write ``engines.json``, ``index.html`` and their pictures into ``out_dir`` (checked before the run);
    returns the page's path."""
    from adsref.files import write_text
    from adsref.report.html import REPORT_CSS, write_json

    out = Path(out_dir)
    data = summary(lineup)
    values = [lineup.physics.rgb.ravel()] + [(r.image * r.unit_scale).ravel() for r in lineup.rows
                                            if r.image is not None]
    scale = 1.0 / max(float(np.percentile(np.concatenate(values), 99.5)), 1e-6)
    _pictures(lineup, out, scale)
    write_json(out / "engines.json", data)
    p = lineup.physics
    notes = "".join(f"<li>{html.escape(n)}</li>" for n in lineup.notes) or "<li>none</li>"
    sections = "".join(_engine_section(r) for r in lineup.rows)
    page = f"""<!doctype html>
<html lang="en"><head><meta charset="utf-8"><title>adsref engines: {html.escape(lineup.file.source)}</title>
<style>
{REPORT_CSS}.err {{ color: #a00; text-align: left; }}
.row {{ flex-wrap: nowrap; }} .row figure {{ flex: 1 1 0; min-width: 0; }} .row img {{ width: 100%; height: auto; }}
table {{ font-size: 0.85em; }}</style></head><body>
<h1>Real engines against their readings and physics</h1>
<p>Scene <code>{html.escape(lineup.file.source)}</code> (the engines render
<code>{html.escape(str(lineup.file.path))}</code>),
{lineup.width} x {lineup.height}. Physics: {html.escape(PHYSICS)}; Mitsuba {html.escape(p.variant)}, {p.spp} spp,
{p.seconds:.2f} s. Each engine's reading is adsref's render of the same file with that engine's formulas
(<code>--lights</code>), divided by pi (<code>--convention radiance</code>). Compared: the {int(lineup.mask.sum())}
interior, unshadowed pixels (covered, away from silhouettes, lit by every light: the engines draw no shadows
here). Pictures at one exposure (x{scale:.3g}), sRGB.</p>
<p><b>{html.escape(data['cross_check']['line'])}</b></p>
<h2>Numbers</h2>
{_table(lineup)}
<p><small>median rel.: the median of sum_c |x - y| / sum_c y over the compared pixels the reference lights (above
{LIT:g} of its brightest); light / physics: the sum of
the image over the sum of physics; check: <code>adsref check</code>'s verdict against the reading (median relative
error at most {CHECK_MEDIAN:g} and rmse within its default). engines.json holds every number.</small></p>
<h2>Images</h2>
{sections}
<h2>Notes</h2><ul>{notes}</ul>
</body></html>
"""
    path = out / "index.html"
    write_text(path, page)
    return path
