"""The documentation: the MkDocs site builds with --strict, three of its pages render in headless Chromium with
their images, and the README is the short front page whose links resolve; no text points at material outside
the repository."""

from __future__ import annotations

import functools
import http.server
import importlib.util
import os
import re
import subprocess
import sys
import threading
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
CHROMIUM = Path("/usr/bin/chromium")
README_LIMIT = 15_000
FORBIDDEN = ("../shared", "shared/", "SPEC section", "SPEC.md", "anchors.md", "seed/")


def _mkdocs_missing() -> str | None:
    for mod in ("mkdocs", "material", "mkdocstrings", "mkdocstrings_handlers.python"):
        try:
            if importlib.util.find_spec(mod) is None:
                return f"{mod} is not installed (pip install -e '.[docs]')"
        except ModuleNotFoundError:
            return f"{mod} is not installed (pip install -e '.[docs]')"
    return None


@functools.cache
def _build(out: str) -> subprocess.CompletedProcess:
    env = dict(os.environ, NO_MKDOCS_2_WARNING="1")
    return subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "--site-dir", out],
                          cwd=ROOT, env=env, capture_output=True, text=True, timeout=600)


@pytest.fixture(scope="module")
def site(tmp_path_factory) -> Path:
    reason = _mkdocs_missing()
    if reason:
        pytest.skip(reason)
    out = tmp_path_factory.mktemp("site")
    proc = _build(str(out))
    assert proc.returncode == 0, f"mkdocs build --strict failed:\n{proc.stdout}\n{proc.stderr}"
    return out


def test_mkdocs_build_strict(site):
    for page in ("index.html", "model/index.html", "scenes/index.html", "comparisons/index.html",
                 "sweeps/index.html", "engines/index.html", "studies/index.html", "numerics/index.html",
                 "how-it-works/index.html", "api/index.html"):
        assert (site / page).is_file(), page
    api = (site / "api" / "index.html").read_text(encoding="utf-8")
    for name in ("load_scene", "render", "RenderResult", "assert_matches_golden", "run_sweep", "compare",
                 "check_image"):
        assert name in api, name
    # the top-level section is generated from adsref.__all__ (mkdocstrings lists a module's __all__): exactly it
    import re

    import adsref

    top = set(re.findall(r'id="adsref\.([A-Za-z_]\w*)"', api))
    assert top == set(adsref.__all__), top ^ set(adsref.__all__)
    model = (site / "model" / "index.html").read_text(encoding="utf-8")
    assert "(0.09, 0.27, 0.8)" in model and "(0.08, 0.23, 0.69)" in model


class _Quiet(http.server.SimpleHTTPRequestHandler):
    def log_message(self, *args):
        pass


def test_pages_render_in_chromium(site, tmp_path):
    if not CHROMIUM.exists():
        pytest.skip(f"{CHROMIUM} is missing (apt-get install chromium)")
    sync_api = pytest.importorskip("playwright.sync_api", reason="playwright is not installed")
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), functools.partial(_Quiet, directory=str(site)))
    threading.Thread(target=server.serve_forever, daemon=True).start()
    base = f"http://127.0.0.1:{server.server_address[1]}"
    shots = Path(os.environ.get("ADSREF_DOCS_SCREENSHOTS", tmp_path))
    try:
        with sync_api.sync_playwright() as p:
            browser = p.chromium.launch(executable_path=str(CHROMIUM), args=["--no-sandbox"])
            try:
                for page_path, want_images in (("", 1), ("model/", 2), ("sweeps/", 1)):
                    page = browser.new_page(viewport={"width": 1280, "height": 900})
                    errors = []
                    page.on("console", lambda m, e=errors: e.append(m.text) if m.type == "error" else None)
                    page.on("pageerror", lambda exc, e=errors: e.append(str(exc)))
                    page.goto(f"{base}/{page_path}", wait_until="networkidle")
                    images = page.eval_on_selector_all(
                        "article img", "els => els.map(e => [e.getAttribute('src'), e.complete, e.naturalWidth])")
                    assert len(images) >= want_images, (page_path, images)
                    for src, complete, width in images:
                        assert complete and width > 0, f"{page_path or 'index'}: image {src} did not load"
                    title = page.title()
                    assert "adsref" in title, title
                    name = (page_path.strip("/") or "index") + ".png"
                    page.screenshot(path=str(shots / name), full_page=False)
                    assert not errors, f"{page_path or 'index'}: console errors {errors}"
                    page.close()
            finally:
                browser.close()
    finally:
        server.shutdown()


def test_readme_is_the_front_page():
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    assert len(text) <= README_LIMIT, f"README.md has {len(text)} characters (limit {README_LIMIT})"
    assert "docs/showcase.png" in text
    links = re.findall(r"\]\(([^)\s]+)\)", text)
    assert links
    for link in links:
        if re.match(r"[a-z]+:", link) or link.startswith("#"):
            continue
        target = (ROOT / link.split("#")[0]).resolve()
        assert target.exists(), f"README.md links {link}, which does not exist"


def _texts():
    yield ROOT / "README.md"
    yield from sorted((ROOT / "docs").rglob("*.md"))
    yield from sorted((ROOT / "adsref").rglob("*.py"))
    yield from sorted((ROOT / "comparisons").glob("*.py"))
    yield from sorted((ROOT / "comparisons").glob("*.md"))


def test_no_pointers_outside_the_repository():
    found = []
    for path in _texts():
        for n, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
            for word in FORBIDDEN:
                if word in line:
                    found.append(f"{path.relative_to(ROOT)}:{n}: {word}")
    assert not found, "\n".join(found)


def test_the_set_up_commands_agree_everywhere():
    """The README's two set-up commands (the lines in its first ``sh`` block that start with ``(apt-get``) appear
    verbatim in the site's getting-started page, and the second, the test command, in ``.ci/run``: the three drifted
    apart once (the site kept an install without the engines)."""
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    block = readme.split("```sh", 1)[1].split("```", 1)[0]
    commands = [line for line in block.splitlines() if line.startswith("(apt-get")]
    assert len(commands) == 2, commands
    site = (ROOT / "docs" / "index.md").read_text(encoding="utf-8")
    for command in commands:
        assert command in site
    assert commands[1] in (ROOT / ".ci" / "run").read_text(encoding="utf-8")
