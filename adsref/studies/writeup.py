"""Study write-ups: one structure, written as Markdown (README.md), HTML (index.html) and results.json.

A study builds a :class:`Study` (findings first, then sections with text,
tables and figures) and :func:`write` puts it in a directory::

    DIR/README.md      the write-up (plots linked as PNGs beside it)
    DIR/index.html     the same, as a page that opens from disk
    DIR/results.json   the headline numbers, tables and timings (the ``study-results`` schema, adsref.schemas)
    DIR/arrays.npz     the study's final images, where it keeps any (``Study.arrays``)
    DIR/*.png          the figures

Text is plain Markdown with two inline forms the HTML side understands:
```code``` in backticks (reST's double backticks too) and ``**bold**``.
"""

from __future__ import annotations

import html
import math
import re
import time
from dataclasses import dataclass, field
from pathlib import Path

from adsref.files import atomic_path, write_text
from adsref.report.html import save_figure, write_json
from adsref.schemas import SCHEMA_VERSIONS


@dataclass
class Table:
    """A table: ``columns`` headers and ``rows`` of cells (numbers are formatted with ``fmt``)."""

    title: str
    columns: list[str]
    rows: list[list]
    note: str = ""
    fmt: str = "{:.4g}"

    def cell(self, v) -> str:
        if isinstance(v, float):
            if math.isnan(v):
                return "n/a"
            return self.fmt.format(v)
        return str(v)


@dataclass
class Figure:
    """A matplotlib figure saved as ``filename`` (PNG) with a caption."""

    filename: str
    caption: str
    figure: object = None  # matplotlib.figure.Figure, closed after writing


@dataclass
class Section:
    heading: str
    text: str = ""
    tables: list[Table] = field(default_factory=list)
    figures: list[Figure] = field(default_factory=list)


@dataclass
class Study:
    """A finished study: ``findings`` (plain statements, one per bullet), ``headline`` numbers
    (checked by the tests), ``setup`` (what was rendered, how, with which error measure)."""

    name: str
    title: str
    setup: str
    findings: list[str]
    headline: dict[str, float]
    sections: list[Section] = field(default_factory=list)
    timings: dict[str, float] = field(default_factory=dict)
    command: str = ""
    arrays: dict = field(default_factory=dict)   # final images etc., written to arrays.npz beside results.json


def rst_to_markdown(text: str) -> str:
    """reST's inline markup as the write-up's Markdown: a role (``:func:`~a.b.f```, ``:class:`x```) to its
    target as code (``~`` keeps the last name), ````x```` to ```x```."""
    def role(m):
        target = m.group(1)
        return f"`{target.rsplit('.', 1)[-1] if target.startswith('~') else target}`"

    text = re.sub(r":[a-z]+:`([^`]+)`", role, text)
    return re.sub(r"``([^`]+)``", r"`\1`", text)


def docstring_setup(doc: str) -> str:
    """A study's docstring after its title line, as write-up text (:func:`rst_to_markdown`)."""
    return rst_to_markdown(doc.split("\n\n", 1)[1].strip())


def plural(n: int, one: str, many: str | None = None) -> str:
    """``1 model``, ``2 models``: ``n`` and the word that agrees with it (``many`` defaults to ``one + "s"``)."""
    return f"{n} {one if n == 1 else (many or one + 's')}"


def pyplot():
    """matplotlib's pyplot on the Agg backend (no display on these machines)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


class Timer:
    """``with timer("label"):`` adds the block's wall time (seconds) to ``timer.seconds[label]``."""

    def __init__(self):
        self.seconds: dict[str, float] = {}
        self._label = None

    def __call__(self, label: str):
        self._label = label
        return self

    def __enter__(self):
        self._t0 = time.perf_counter()
        return self

    def __exit__(self, *exc):
        self.seconds[self._label] = self.seconds.get(self._label, 0.0) + time.perf_counter() - self._t0
        return False


def _md_table(t: Table) -> str:
    head = "| " + " | ".join(t.columns) + " |\n|" + "|".join("---" for _ in t.columns) + "|\n"
    body = "".join("| " + " | ".join(t.cell(v) for v in row) + " |\n" for row in t.rows)
    note = f"\n{t.note}\n" if t.note else ""
    return f"**{t.title}**\n\n{head}{body}{note}"


def _inline_html(text: str) -> str:
    out = html.escape(text)
    out = re.sub(r"``([^`]+)``|`([^`]+)`", lambda m: f"<code>{m.group(1) or m.group(2)}</code>", out)
    return re.sub(r"\*\*([^*]+)\*\*", r"<b>\1</b>", out)


def _paragraphs_html(text: str) -> str:
    return "".join(f"<p>{_inline_html(p.strip())}</p>" for p in text.split("\n\n") if p.strip())


def _html_table(t: Table) -> str:
    head = "".join(f"<th>{_inline_html(c)}</th>" for c in t.columns)
    body = "".join("<tr>" + "".join(f"<td>{_inline_html(t.cell(v))}</td>" for v in row) + "</tr>" for row in t.rows)
    note = f"<p class='note'>{_inline_html(t.note)}</p>" if t.note else ""
    return f"<h3>{_inline_html(t.title)}</h3><table><tr>{head}</tr>{body}</table>{note}"


_CSS = """body { font-family: system-ui, sans-serif; margin: 2em; max-width: 1100px; color: #222; line-height: 1.4; }
img { max-width: 100%; border: 1px solid #ddd; } figure { margin: 1em 0; } figcaption { font-size: 0.85em; color: #555; }
table { border-collapse: collapse; margin: 0.5em 0 1em; font-size: 0.9em; }
td, th { border: 1px solid #ccc; padding: 0.2em 0.55em; text-align: right; } th { background: #f3f3f3; }
td:first-child { text-align: left; } .note { font-size: 0.85em; color: #555; } code { background: #f5f5f5; }"""


def write(study: Study, out: Path) -> Path:
    """Write README.md, index.html, results.json and the figures of ``study`` into ``out``; returns README.md."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    plt = pyplot()
    for s in study.sections:
        for f in s.figures:
            if f.figure is not None:
                save_figure(f.figure, out / f.filename, dpi=110)
                plt.close(f.figure)
                f.figure = None

    md = [f"# {study.title}\n", f"Command: `{study.command}`\n" if study.command else "", "## Findings\n"]
    md += [f"- {x}" for x in study.findings]
    md += ["", "## Set-up\n", study.setup, ""]
    for s in study.sections:
        md.append(f"## {s.heading}\n")
        if s.text:
            md.append(s.text + "\n")
        md += [_md_table(t) for t in s.tables]
        md += [f"![{f.caption}]({f.filename})\n\n*{f.caption}*\n" for f in s.figures]
    if study.timings:
        md.append("## Run time\n")
        md.append(_md_table(Table("Wall time per stage", ["stage", "seconds"],
                                  [[k, float(v)] for k, v in study.timings.items()], fmt="{:.2f}")))
    readme = out / "README.md"
    write_text(readme, "\n".join(md) + "\n")

    body = [f"<h1>{_inline_html(study.title)}</h1>"]
    if study.command:
        body.append(f"<p>Command: <code>{html.escape(study.command)}</code></p>")
    body.append("<h2>Findings</h2><ul>" + "".join(f"<li>{_inline_html(x)}</li>" for x in study.findings) + "</ul>")
    body.append("<h2>Set-up</h2>" + _paragraphs_html(study.setup))
    for s in study.sections:
        body.append(f"<h2>{_inline_html(s.heading)}</h2>" + _paragraphs_html(s.text))
        body += [_html_table(t) for t in s.tables]
        body += [f"<figure><img src='{html.escape(f.filename)}' alt='{html.escape(f.caption)}'>"
                 f"<figcaption>{_inline_html(f.caption)}</figcaption></figure>" for f in s.figures]
    if study.timings:
        body.append(_html_table(Table("Run time (seconds)", ["stage", "seconds"],
                                      [[k, float(v)] for k, v in study.timings.items()], fmt="{:.2f}")))
    write_text(out / "index.html",
        f"<!doctype html><html lang='en'><head><meta charset='utf-8'><title>{html.escape(study.title)}</title>"
        f"<style>{_CSS}</style></head><body>{''.join(body)}</body></html>\n")

    if study.arrays:
        import numpy as np

        with atomic_path(out / "arrays.npz") as tmp, open(tmp, "wb") as fh:
            np.savez_compressed(fh, **study.arrays)
    write_json(out / "results.json", {
        "schema_version": SCHEMA_VERSIONS["study-results"],
        "study": study.name, "title": study.title, "headline": study.headline, "timings": study.timings,
        "findings": study.findings,
        "tables": [{"section": s.heading, "title": t.title, "columns": t.columns, "rows": t.rows}
                   for s in study.sections for t in s.tables],
    })
    return readme
