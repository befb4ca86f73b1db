"""adsref's pytest plugin: tolerance tests of rendered images, with an HTML page of every check.

Installing adsref registers it (the ``pytest11`` entry point ``adsref``); from a source tree that is not
installed, load it with ``pytest -p adsref.testing.plugin``.  It adds one fixture and three options.

``adsref_check(image, scene=None, baseline=None, metric="rmse", tol=None, lights=None, convention="ads",
mask="covered")`` checks ``image`` (a linear float (H, W, 3) array, a uint8 array of 8-bit sRGB codes, or an
image file: EXR/NPY linear, PNG/JPEG 8-bit sRGB) against either

- ``scene``: adsref's own render of that scene (a :class:`adsref.Scene`, a scene dict, a scene file, or the
  name of a bundled scene, read by :func:`adsref.load_scene` with ``lights``), exactly as ``adsref check``
  does: no stored files at all; or
- ``baseline``: a stored image, ``NAME.exr`` (for a float image) or ``NAME.png`` (for an 8-bit one) in the
  baseline directory; a name with a suffix names the file itself; ``baseline=True`` takes the test's module, class and name.

``metric``, ``tol``, ``mask``, ``convention`` (and keyword-only ``median``, ``p99``) are ``adsref check``'s.
It returns the :class:`adsref.report.check.CheckResult` when the image is within tolerance; otherwise it
raises ``AssertionError`` whose text is what ``adsref check`` prints (then the report entry's address, when a
report is written).

Options: ``--adsref-baseline-dir DIR`` (relative to the directory pytest was started in; default: a
``baseline`` folder beside each test file), ``--adsref-generate`` (write each baseline from the image instead
of comparing; a test that then passes is reported as skipped, saying which files it wrote), ``--adsref-report
DIR`` (``DIR/index.html``: every check of the run, failures first, with the images, the difference heat map,
the worst region and the numbers; its pictures are PNG files under ``DIR/checks/``).
"""

from __future__ import annotations

import hashlib
import html
import json
import os
import re
import shutil
from pathlib import Path

import numpy as np
import pytest

_STATE = pytest.StashKey["_Session"]()
_ITEM_WRITTEN = pytest.StashKey[list]()
_PARTS = ".adsref-parts"          # where pytest-xdist workers leave their entries for the controller's page
BASELINE_FOLDER = "baseline"      # the default baseline directory: this folder beside the test file


def pytest_addoption(parser):
    group = parser.getgroup("adsref", "adsref image checks (the adsref_check fixture)")
    group.addoption("--adsref-baseline-dir", metavar="DIR", default=None,
                    help="directory of the baseline images of adsref_check(..., baseline=NAME), relative to the "
                         "directory pytest is started in (default: a 'baseline' folder beside each test file)")
    group.addoption("--adsref-generate", action="store_true", default=False,
                    help="write the baseline images from the images under test instead of comparing with them; "
                         "a test that writes one and passes is reported as skipped")
    group.addoption("--adsref-report", metavar="DIR", default=None,
                    help="write DIR/index.html: every adsref_check of the run, failures first, with the images, "
                         "difference heat maps, worst regions and numbers")


def pytest_configure(config):
    config.stash[_STATE] = _Session(config)


def pytest_sessionfinish(session):
    state = session.config.stash.get(_STATE, None)
    if state is not None:
        state.finish()


def pytest_terminal_summary(terminalreporter, config):
    state = config.stash.get(_STATE, None)
    if state is not None and state.index is not None and state.written:
        n, bad = state.written
        terminalreporter.write_line(f"adsref report: {state.index} ({n} check{'s' * (n != 1)}, {bad} failed)")


@pytest.hookimpl(wrapper=True)
def pytest_runtest_makereport(item, call):
    """A test that wrote baselines (``--adsref-generate``) and otherwise passed is reported as skipped, saying
    which files it wrote, as pytest-mpl does when it generates images."""
    rep = yield
    written = item.stash.get(_ITEM_WRITTEN, None)
    if call.when == "call" and written and rep.passed:
        line = item.location[1]
        rep.outcome = "skipped"
        rep.longrepr = (str(item.path), (line or 0) + 1,
                        f"Skipped: adsref: baseline written (--adsref-generate): {', '.join(written)}; "
                        "run without --adsref-generate to compare")
    return rep


@pytest.fixture
def adsref_check(request):
    """Check an image against adsref's reference render of a scene (``scene=``) or a stored baseline
    (``baseline=``): ``adsref_check(image, scene=None, baseline=None, metric="rmse", tol=None, lights=None,
    convention="ads", mask="covered", *, median=None, p99=None)``.  Returns the CheckResult when within
    tolerance; raises AssertionError with ``adsref check``'s text otherwise (the module's docstring)."""
    state = request.config.stash[_STATE]
    calls = []

    def adsref_check(image, scene=None, baseline=None, metric="rmse", tol=None, lights=None, convention="ads",
                     mask="covered", *, median=None, p99=None):
        __tracebackhide__ = True
        calls.append(None)
        return state.check(request.node, len(calls), image, scene=scene, baseline=baseline, metric=metric,
                           tol=tol, lights=lights, convention=convention, mask=mask, median=median, p99=p99)

    return adsref_check


class _Session:
    """One pytest run's options and the report entries of its checks."""

    def __init__(self, config):
        self.config = config
        opt = config.getoption
        start = Path(config.invocation_params.dir)
        self.baseline_dir = start / opt("adsref_baseline_dir") if opt("adsref_baseline_dir") else None
        self.generate = bool(opt("adsref_generate"))
        self.report = (start / opt("adsref_report")).resolve() if opt("adsref_report") else None
        self.index = self.report / "index.html" if self.report else None
        self.worker = getattr(config, "workerinput", {}).get("workerid")   # pytest-xdist: a worker's id
        self.entries: list[dict] = []
        self.written = None
        self.baselines_written: dict[Path, tuple[str, int]] = {}   # --adsref-generate: each file's writer
        if self.report is not None:
            from adsref.files import OutputError, check_output_dir

            try:
                check_output_dir(self.report, "--adsref-report")
            except OutputError as exc:
                raise pytest.UsageError(str(exc)) from None
            if self.worker is None:                      # the controller (or a plain run): old parts go
                shutil.rmtree(self.report / _PARTS, ignore_errors=True)

    # the check itself ---------------------------------------------------------------------------------------

    def check(self, node, nth: int, image, *, scene, baseline, metric, tol, lights, convention, mask, median,
              p99):
        __tracebackhide__ = True
        from adsref.report.check import as_engine_image, check_against_baseline, check_image

        if (scene is None) == (baseline is None or baseline is False):
            raise TypeError("adsref_check: give exactly one of scene= (adsref's render is the reference) and "
                            "baseline= (a stored image is)")
        entry = {"nodeid": node.nodeid, "nth": nth, "metric": metric, "tol": tol}
        if scene is not None:
            scene_obj, entry["against"] = _scene(scene, lights)
            entry["mode"] = "scene"
            res = check_image(image, scene_obj, metric=metric, tol=tol, median=median, p99=p99, mask=mask,
                              convention=convention, source=_source(image))
        else:
            if lights is not None:
                raise TypeError("adsref_check: lights= reads a scene's glTF lights; it has no meaning with "
                                "baseline=")
            if convention != "ads":
                raise TypeError("adsref_check: convention= scales adsref's render of a scene; with baseline= the "
                                "stored image is the reference as it is")
            engine, source = as_engine_image(image, _source(image))
            path = self._baseline_path(node, baseline, engine.encoding)
            entry.update(mode="baseline", against=str(path))
            if self.generate:
                writer = self.baselines_written.setdefault(path, (node.nodeid, nth))
                if writer != (node.nodeid, nth):
                    text = (f"baseline {path} was already written in this run by {writer[0]}"
                            f"{f' (check {writer[1]})' if writer[1] > 1 else ''}: give each check its own baseline "
                            "name, or the second would overwrite the first")
                    self._record(entry, "fail", None, text, image=engine.rgb)
                    raise AssertionError(text)
                self._write_baseline(path, engine, image)
                node.stash.setdefault(_ITEM_WRITTEN, []).append(str(path))
                res = check_against_baseline(engine, path, metric=metric, tol=tol, median=median, p99=p99,
                                             mask=mask, source=source)
                self._record(entry, "baseline written", res, f"baseline written: {path}\n{res.summary()}",
                             image=engine.rgb)
                return res
            if not path.is_file():
                text = (f"no baseline image {path}\nwrite it from this test's image with: pytest "
                        f"--adsref-generate{self._dir_flag()} \"{node.nodeid}\" (then look at it, and commit it)")
                where = self._record(entry, "fail", None, text, image=engine.rgb)
                raise AssertionError(text + where)
            res = check_against_baseline(engine, path, metric=metric, tol=tol, median=median, p99=p99, mask=mask,
                                         source=source)
        where = self._record(entry, "pass" if res.passed else "fail", res, res.summary())
        if not res.passed:
            raise AssertionError(res.summary() + where)
        return res

    def _dir_flag(self) -> str:
        if self.baseline_dir is None:
            return ""
        return f" --adsref-baseline-dir {self.config.getoption('adsref_baseline_dir')}"

    def _baseline_path(self, node, baseline, encoding: str) -> Path:
        """``NAME`` -> ``DIR/NAME.exr`` (float image) or ``DIR/NAME.png`` (8-bit); a name with one of check's
        suffixes is the file's own; ``True`` -> the test's module, class and name (``test_file.TestClass.test_name_param_``)."""
        from adsref.report.check import IMAGE_SUFFIXES

        if baseline is True:   # module, class and test: two files' test_x in one folder are two baselines
            parts = [Path(node.path).stem] + node.nodeid.split("::")[1:]
            name = re.sub(r"[^A-Za-z0-9_.-]+", "_", ".".join(parts)).strip("_.") or "baseline"
        elif isinstance(baseline, (str, os.PathLike)):
            name = os.fspath(baseline)
        else:
            raise TypeError(f"adsref_check: baseline= is a name (str), a file name or True, got {baseline!r}")
        if not Path(name).suffix.lower() in IMAGE_SUFFIXES:
            name += ".exr" if encoding == "float" else ".png"
        folder = self.baseline_dir if self.baseline_dir is not None else Path(node.path).parent / BASELINE_FOLDER
        return folder / name

    @staticmethod
    def _write_baseline(path: Path, engine, image) -> None:
        """The image as its baseline file: float as EXR (float32) or NPY, 8-bit as PNG/JPEG codes as given."""
        from adsref.files import check_output_file
        from adsref.materials.colors import to_srgb8
        from adsref.report.check import IMAGE_SUFFIXES
        from adsref.report.images import save_png, write_image

        check_output_file(path, IMAGE_SUFFIXES, "--adsref-baseline-dir")
        suffix = path.suffix.lower()
        if engine.encoding == "float":
            if suffix not in (".exr", ".npy"):
                raise TypeError(f"adsref_check: a float image's baseline is .exr or .npy, not {path.name}")
            write_image(path, engine.rgb)
            return
        if suffix != ".png":
            raise TypeError(f"adsref_check: an 8-bit image's baseline is .png (exact codes), not {path.name}")
        codes = np.asarray(image)[..., :3] if isinstance(image, np.ndarray) else to_srgb8(engine.rgb)
        save_png(path, np.ascontiguousarray(codes, dtype=np.uint8))

    # the report --------------------------------------------------------------------------------------------

    def _record(self, entry: dict, status: str, res, text: str, image=None) -> str:
        """Keep the check for the page (its pictures written now); returns the failure message's last line."""
        entry.update(status=status, text=text, anchor=_slug(entry["nodeid"], entry["nth"]))
        if res is not None:
            entry.update(value=res.value, tol=res.tol, passed=res.passed, encoding=res.encoding)
        if self.report is None:
            return ""
        entry.update(_pictures(self.report / "checks" / entry["anchor"], res, image))
        entry["seq"] = len(self.entries)
        self.entries.append(entry)
        return f"\nreport: {self.index}#{entry['anchor']}"

    def finish(self) -> None:
        """Write the page (a pytest-xdist worker leaves its entries for the controller instead)."""
        if self.report is None:
            return
        from adsref.files import write_text
        from adsref.report.html import _json_safe

        parts = self.report / _PARTS
        if self.worker is not None:
            parts.mkdir(parents=True, exist_ok=True)
            write_text(parts / f"{self.worker}.json", json.dumps(_json_safe(self.entries)))
            return
        entries = list(self.entries)
        for part in sorted(parts.glob("*.json")) if parts.is_dir() else ():
            entries += json.loads(part.read_text(encoding="utf-8"))
        shutil.rmtree(parts, ignore_errors=True)
        write_text(self.index, report_page(entries))
        self.written = (len(entries), sum(e["status"] == "fail" for e in entries))


def _g(value) -> str:
    """A number of the report, ``.4g``; None is "undefined", and a string is shown as it is (a pytest-xdist worker's
    entries come back through JSON, where an infinite PSNR is the string ``"inf"``)."""
    if value is None:
        return "undefined"
    return html.escape(value) if isinstance(value, str) else format(value, ".4g")


def _scene(scene, lights):
    """The scene object and how the report names it."""
    from adsref import Scene, load_scene, scene_from_dict

    if isinstance(scene, Scene):
        if lights is not None:
            raise TypeError("adsref_check: lights= applies when the scene is read (a file, a bundled name or a "
                            "dict); this Scene is already built")
        return scene, f"scene {scene.source}"
    if isinstance(scene, dict):
        return scene_from_dict(scene, lights=lights or "gltf"), "scene (a dict)"
    if isinstance(scene, (str, os.PathLike)):
        return load_scene(scene, lights=lights or "gltf"), f"scene {os.fspath(scene)}"
    raise TypeError(f"adsref_check: scene= is an adsref.Scene, a dict, a scene file or a bundled scene's name, "
                    f"got {type(scene).__name__}")


def _source(image) -> str:
    return os.fspath(image) if isinstance(image, (str, os.PathLike)) else "IMAGE"


def _slug(nodeid: str, nth: int) -> str:
    """A file and anchor name for the ``nth`` check of a test: readable, unique (a hash of the node id)."""
    digest = hashlib.sha1(nodeid.encode("utf-8")).hexdigest()[:8]
    readable = re.sub(r"[^A-Za-z0-9_.-]+", "_", nodeid.split("::", 1)[-1]).strip("_.")[:80]
    return f"{readable}-{digest}-{nth}"


def _pictures(folder: Path, res, image) -> dict:
    """The check's PNGs (image, reference, heat map of |image - reference|, the worst region boxed), written
    atomically; returns the entry's picture fields (paths relative to the page)."""
    from PIL import Image

    from adsref.files import atomic_path
    from adsref.materials.colors import to_srgb8
    from adsref.report import metrics as M
    from adsref.report.html import _heatmap, difference_map

    folder.mkdir(parents=True, exist_ok=True)
    img = res.image if res is not None else np.asarray(image, dtype=np.float64)
    shown = [img] + ([res.reference] if res is not None else [])
    scale = 1.0 / max(float(np.percentile(np.concatenate([a.ravel() for a in shown]), 99.5)), 1e-6)
    rel = folder.name
    out = {"exposure": scale, "size": [int(img.shape[1]), int(img.shape[0])], "pictures": {}}

    def png(name, array):
        with atomic_path(folder / name) as tmp:
            Image.fromarray(to_srgb8(array * scale)).save(tmp, format="PNG")
        out["pictures"][name.split(".")[0]] = f"checks/{rel}/{name}"

    png("image.png", img)
    if res is None:
        return out
    png("reference.png", res.reference)
    box = res.worst_box
    diff = np.where(res.mask, difference_map(res.image, res.reference), 0.0)
    with atomic_path(folder / "diff.png") as tmp:
        _heatmap(tmp, diff, "|image - reference|\nlargest channel", "absolute difference", "inferno", box=box)
    out["pictures"]["diff"] = f"checks/{rel}/diff.png"
    out["worst_box"] = list(box) if box is not None else None
    out["worst"] = res.worst
    out["pixels"] = int(res.mask.sum())
    out["metrics"] = M.compute(res.image, res.reference, res.mask, with_flip=res.metric == "flip")["covered"]
    return out


_ORDER = {"fail": 0, "baseline written": 1, "pass": 2}


_PAGE_CSS = (".badge { display: inline-block; padding: 0 0.4em; border-radius: 3px; font-size: 0.85em; "
            "color: #fff; }\n.badge.fail { background: #c0392b; } .badge.pass { background: #2e7d32; } "
            ".badge.gen { background: #6a5acd; }\nsection { border-top: 1px solid #ccc; padding-top: 0.5em; "
            "margin-top: 1.5em; } section.fail h2 { color: #c0392b; }\nh2 { font-size: 1.1em; }\n"
            ".frame { position: relative; display: inline-block; line-height: 0; }\n"
            ".worst { position: absolute; box-sizing: border-box; border: 2px solid cyan; outline: 1px solid #000; "
            "pointer-events: none; }\nfigcaption { max-width: 24em; margin-top: 0.3em; }\n"
            "tr.checked td { font-weight: bold; background: #fff8e0; }\n"
            "pre { background: #f6f6f6; padding: 0.6em; white-space: pre-wrap; }\n")


def _entry(e: dict, label: dict) -> tuple[str, str]:
    """One check's line of the list and its section of the page."""
    from adsref.report.check import CHECK_METRICS, ENCODINGS
    from adsref.report.html import _fmt
    from adsref.report.metrics import METRIC_NAMES

    esc = html.escape
    a = esc(e["anchor"])
    cls = {"fail": "fail", "pass": "pass"}.get(e["status"], "gen")
    value = e.get("value")
    numbers = ("" if "passed" not in e else
               f"{esc(e['metric'])} = {_g(value)} (tolerance {_g(e['tol'])})")
    toc = (f"<li><a href=\"#{a}\"><span class=\"badge {cls}\">{label[e['status']]}</span></a> "
           f"<code>{esc(e['nodeid'])}</code>{' #' + str(e['nth']) if e['nth'] > 1 else ''} "
           f"{esc(numbers)}</li>")
    pics = e.get("pictures", {})
    W, H = e.get("size", [1, 1])
    zoom = max(1, 240 // max(W, 1))
    mark = ""
    if e.get("worst_box"):
        r0, r1, c0, c1 = e["worst_box"]
        mark = (f"<span class=\"worst\" style=\"left: {100 * c0 / W:.3f}%; top: {100 * r0 / H:.3f}%; "
                f"width: {100 * (c1 - c0 + 1) / W:.3f}%; height: {100 * (r1 - r0 + 1) / H:.3f}%\"></span>")

    def picture(key, caption):
        if key not in pics:
            return ""
        return (f"<figure><span class=\"frame\"><img src=\"{esc(pics[key])}\" alt=\"{esc(caption)}\" "
                f"width=\"{W * zoom}\" height=\"{H * zoom}\">{mark}</span><figcaption>{caption}"
                f"</figcaption></figure>")

    ref_caption = ("adsref's reference render of the " + esc(e["against"]) if e["mode"] == "scene"
                   else "the baseline <code>" + esc(e["against"]) + "</code>")
    figs = [picture("image", "the image checked"), picture("reference", ref_caption)]
    if "diff" in pics:
        largest = (e.get("metrics") or {}).get("max_abs")
        figs.append(f"<figure><img src=\"{esc(pics['diff'])}\" alt=\"difference heat map\"><figcaption>"
                    f"|image - reference|, the largest channel, over the {e.get('pixels', 0)} pixels compared "
                    f"(largest {_fmt(largest)}{': the images are identical there' if largest == 0 else ''}); "
                    "cyan box: the worst region</figcaption></figure>")
    table = ""
    if e.get("metrics"):
        key = CHECK_METRICS[e["metric"]][0]
        checked = ' class="checked"'
        rows = "".join(f"<tr{checked if k == key else ''}><td>{esc(k)}</td>"
                       f"<td>{_fmt(e['metrics'].get(k))}</td></tr>" for k in METRIC_NAMES
                       if k != "flip_mean" or e["metric"] == "flip")
        table = (f"<table><tr><th>metric</th><th>value ({e.get('pixels', 0)} pixels compared)</th></tr>"
                 f"{rows}</table>")
    verdict = ""
    if "passed" in e:
        higher = CHECK_METRICS[e["metric"]][2]
        verdict = (f"<p class=\"verdict\"><b>{esc(e['metric'])} = {'undefined' if value is None else _fmt(value)}"
                   f"</b>, tolerance {_g(e['tol'])} ({'passes at or above' if higher else 'passes at or below'})"
                   f"; image {esc(ENCODINGS.get(e.get('encoding', 'float'), ''))}, shown at exposure "
                   f"x{e['exposure']:.3g}</p>")
    section = (
        f"<section id=\"{a}\" class=\"{cls}\"><h2><span class=\"badge {cls}\">{label[e['status']]}</span> "
        f"<code>{esc(e['nodeid'])}</code>{' (check ' + str(e['nth']) + ')' if e['nth'] > 1 else ''}</h2>"
        f"<p>against the {'' if e['mode'] == 'scene' else 'baseline '}{esc(e['against'])}</p>{verdict}"
        f"<pre>{esc(e['text'])}</pre><div class=\"row\">{''.join(figs)}</div>{table}</section>")
    return toc, section


def report_page(entries: list[dict]) -> str:
    """The run's page: a summary line, a list of the checks, then one section per check, failures first."""
    from adsref.report.html import REPORT_CSS

    esc = html.escape
    entries = sorted(entries, key=lambda e: (_ORDER.get(e["status"], 3), e.get("seq", 0)))
    counts = {s: sum(e["status"] == s for e in entries) for s in _ORDER}
    label = {"fail": "FAIL", "pass": "pass", "baseline written": "baseline written"}
    toc, sections = zip(*(_entry(e, label) for e in entries)) if entries else ((), ())
    css = _PAGE_CSS
    summary = (f"{len(entries)} check{'s' * (len(entries) != 1)}: {counts['fail']} failed, {counts['pass']} "
               f"passed" + (f", {counts['baseline written']} baselines written" if counts['baseline written'] else ""))
    return f"""<!doctype html>
<html lang="en"><head><meta charset="utf-8"><title>adsref checks: {esc(summary)}</title>
<style>
{REPORT_CSS}{css}</style></head><body>
<h1>adsref checks</h1>
<p class="summary">{esc(summary)}. Failures first. Each check compares the image a test made with its reference
(adsref's render of a scene, or a stored baseline); the text is what <code>adsref check</code> prints.</p>
<ol class="toc">{''.join(toc)}</ol>
{''.join(sections) if sections else '<p>No adsref_check ran.</p>'}
</body></html>
"""
