"""Studies: how far each classic real-time choice is from the physically based render.

Each study is a folder ``adsref/studies/NAME/``: ``theory.py`` (closed forms, expected
values, fits), ``measure.py`` (adsref renders, Mitsuba probes), ``writeup.py``
(headline numbers, findings, tables, figures) and ``__init__.py`` with the question
and ``run(quick=False, variant=None, progress=None) -> Study``
(:mod:`adsref.studies.writeup`, the shared writer); ``adsref study NAME --out DIR``
runs one and writes its Markdown write-up, HTML page, figures and results.json;
``adsref study all --out DIR`` runs every one into ``DIR/NAME`` and writes ``DIR/index.html``
linking them (:func:`write_index`).

- ``attenuation``: engine distance-attenuation models fitted to inverse-square physics
- ``spot``: spot falloff curves against Mitsuba's ``spot``
- ``specular``: energy of the ADS Phong / Blinn lobes against energy-conserving lobes
- ``ambient``: the ambient term against Mitsuba's ``constant`` emitter (the occlusion gap)
- ``area``: the exact rectangular Lambertian emitter against Mitsuba's ``area`` on a ``rectangle``
- ``gltf-lights``: one glTF file's KHR_lights_punctual lights as the extension and each engine read them
- ``shadows``: shadow-map size x bias x PCF against exact shadow rays and Mitsuba
- ``engines``: the real engines' punctual lights (their readings, and their images where they run) against physics
- ``fit``: each bundled scene's best classic fit to Mitsuba (:func:`adsref.fit`) and the error floor that remains

``quick=True`` runs a smaller version (fewer pixels, samples and parameter
values) with the same headline numbers to looser precision; the tests use it.  ``STUDIES`` names them in
order; :func:`run_study` runs one.
"""

from __future__ import annotations

__all__ = ["STUDIES", "run_study", "write_index"]

import importlib
from pathlib import Path

STUDIES = ("attenuation", "spot", "specular", "ambient", "area", "gltf-lights", "shadows", "engines", "fit")


def run_study(name: str, out, quick: bool = False, variant: str | None = None, progress=None):
    """Run study ``name`` and write it to ``out``; returns the :class:`~adsref.studies.writeup.Study`."""
    if name not in STUDIES:
        raise ValueError(f"unknown study {name!r}; choose from {', '.join(STUDIES)}")
    from adsref.studies.writeup import write

    module = importlib.import_module(f"{__name__}.{name.replace('-', '_')}")
    study = module.run(quick=quick, variant=variant, progress=progress)
    study.command = f"adsref study {name} --out {out}" + (" --quick" if quick else "")
    write(study, Path(out))
    return study


def write_index(out, studies: dict) -> Path:
    """``out/index.html``: a page linking each study's page (``out/NAME/index.html``), with its title and
    findings; ``studies`` maps each name to its :class:`~adsref.studies.writeup.Study`.  Returns the path."""
    import html

    from adsref.report.files import write_text
    from adsref.studies.writeup import _CSS, _inline_html

    out = Path(out)
    items = []
    for name, study in studies.items():
        findings = "".join(f"<li>{_inline_html(f)}</li>" for f in study.findings)
        items.append(f"<section><h2><a href='{html.escape(name)}/index.html'>{_inline_html(study.title)}</a></h2>"
                     f"<p class='note'><code>{html.escape(study.command or 'adsref study ' + name)}</code>: "
                     f"<a href='{html.escape(name)}/index.html'>page</a>, "
                     f"<a href='{html.escape(name)}/README.md'>README.md</a>, "
                     f"<a href='{html.escape(name)}/results.json'>results.json</a></p>"
                     f"<details><summary>Findings</summary><ul>{findings}</ul></details></section>")
    page = ("<!doctype html><html lang='en'><head><meta charset='utf-8'><title>adsref studies</title>"
            f"<style>{_CSS}</style></head><body><h1>adsref studies: the classic choices against physics</h1>"
            f"<p>{len(studies)} studies, each against Mitsuba 3 or a closed form; every page has its findings, "
            "set-up, tables and figures.</p>" + "".join(items) + "</body></html>\n")
    path = out / "index.html"
    write_text(path, page)
    return path
