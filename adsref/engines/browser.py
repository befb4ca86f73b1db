"""The browser runner: web engines (three.js, Babylon.js, Filament, the glTF Sample Viewer) in headless Chromium.

One :class:`EngineSession` owns one HTTP server thread (stdlib :mod:`http.server`, bound to 127.0.0.1 on a free
port) and one Chromium, both started on first use and reused for every web render of the session.  The server
answers three prefixes:

- ``/node_modules/...``: the npm folder (:func:`node_modules`: ``ADSREF_NODE_MODULES``, else ``node_modules/`` at
  the repository root beside the package source, else ``./node_modules``), installed with ``npm ci``;
- ``/pages/...``: the engine pages, ``adsref/engines/web/`` (package data);
- ``/scene/<job>/<file>``: the job's glTF file and the files beside it (a ``.gltf``'s buffers and images).

Chromium runs through Playwright's sync API (``/usr/bin/chromium`` or ``ADSREF_CHROMIUM``; Playwright's own
browser download is never used) with WebGL2 on SwiftShader (:data:`CHROMIUM_ARGS`), in one browser context
whose HTTP cache keeps the npm modules between renders.  No host name resolves (``--host-resolver-rules``), so
a page cannot reach or wait on the network.

**The page protocol** (all a page needs to know).  The runner opens
``/pages/<engine>.html?scene=/scene/<job>/<file>&width=W&height=H&specular=0|1`` in a new page of a ``W x H``
viewport.  The page loads the scene with its engine's own glTF loader, renders one frame
and sets ``window.adsrefResult`` to

- ``{ok: true, width, height, encoding: "float", pixels, version, notes}``: ``pixels`` the base64 of the
  little-endian float32 RGB values (3 per pixel, no alpha), rows from the top of the image down, linear radiance
  (no tone mapping, no output colour transform, exposure 1); ``encoding: "srgb8"`` with ``pixels`` uint8 sRGB
  codes (3 per pixel) for an engine that can only give 8 bits; ``version`` the engine's own version string,
  ``notes`` a list of strings (what the page changed or could not do);
- or ``{ok: false, error: "..."}``.

The runner waits for it (``timeout``, 60 s by default); an uncaught page error ends the wait at once.  A page
that also defines ``window.adsrefRender(query)`` (``query``: ``{scene, width, height, specular}``, ``specular`` a
boolean) is kept open after a successful render, and the session's next job for the same page calls it instead of
loading the page again (its scripts are parsed once per session); it must set ``window.adsrefResult`` the same way
and start each render from a fresh canvas and WebGL context.  Console
errors and uncaught exceptions are collected and named in the :class:`~adsref.engines.EngineError` of a failed
render.  ``web/adsref-page.js`` has the page side: ``params()``, ``floatResult()``, ``finish()``, ``fail()``,
``run()``.
"""

from __future__ import annotations

import base64
import http.server
import itertools
import json
import os
import shutil
import threading
import time
import urllib.parse
from dataclasses import dataclass
from pathlib import Path

import numpy as np

CHROMIUM = "/usr/bin/chromium"
CHROMIUM_ARGS = ("--headless=new", "--no-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
                 "--ignore-gpu-blocklist", "--disable-background-networking", "--disable-component-update",
                 "--disable-sync", "--no-first-run")
# no host name resolves but the runner's own address: a page cannot reach (or wait on) the network
_OFFLINE = "--host-resolver-rules=MAP * ~NOTFOUND, EXCLUDE 127.0.0.1"
PAGE_TIMEOUT_S = 60.0
# before any script of a page: uncaught errors, rejected promises and scripts that failed to load (an error event
# on a <script>, seen in the capture phase) end the runner's wait at once
_WATCH_ERRORS = """
window.__adsrefErrors = [];
window.addEventListener('error', (e) => {
  const t = e.target;
  window.__adsrefErrors.push(t && t !== window && t.src ? `could not load ${t.src}` : String(e.message || e));
}, true);
window.addEventListener('unhandledrejection', (e) => {
  window.__adsrefErrors.push(String(e.reason && e.reason.stack ? e.reason.stack.split('\\n')[0] : e.reason));
});
"""
WEB_DIR = Path(__file__).resolve().parent / "web"
_CONTENT_TYPES = {".js": "text/javascript", ".mjs": "text/javascript", ".html": "text/html; charset=utf-8",
                  ".json": "application/json", ".wasm": "application/wasm", ".glb": "model/gltf-binary",
                  ".gltf": "model/gltf+json", ".bin": "application/octet-stream", ".png": "image/png",
                  ".jpg": "image/jpeg", ".jpeg": "image/jpeg", ".ktx": "image/ktx", ".ktx2": "image/ktx2",
                  ".css": "text/css", ".map": "application/json", ".hdr": "application/octet-stream"}


def node_modules() -> Path | None:
    """The npm folder: ``ADSREF_NODE_MODULES`` if set, else ``node_modules`` at the repository root (beside the
    ``adsref`` package's source), else ``./node_modules``; None if none of them is a directory."""
    import adsref

    env = os.environ.get("ADSREF_NODE_MODULES")
    candidates = [Path(env)] if env else [Path(adsref.__file__).resolve().parents[1] / "node_modules",
                                          Path.cwd() / "node_modules"]
    return next((p for p in candidates if p.is_dir()), None)


def chromium() -> str | None:
    """The Chromium executable: ``ADSREF_CHROMIUM``, else /usr/bin/chromium, else ``chromium`` on PATH."""
    env = os.environ.get("ADSREF_CHROMIUM")
    if env:
        return env if os.access(env, os.X_OK) else None
    if os.access(CHROMIUM, os.X_OK):
        return CHROMIUM
    return shutil.which("chromium") or shutil.which("chromium-browser")


def package_version(package: str) -> str | None:
    """``version`` of ``node_modules/<package>/package.json``, or None where it is not installed."""
    root = node_modules()
    try:
        return json.loads((root / package / "package.json").read_text())["version"] if root else None
    except (OSError, ValueError, KeyError):
        return None


def availability(packages: tuple[str, ...]) -> str | None:
    """Why a web engine needing the npm ``packages`` cannot run here, or None: Chromium, Playwright and the
    packages must be present (nothing is started)."""
    if chromium() is None:
        where = os.environ.get("ADSREF_CHROMIUM") or CHROMIUM
        return f"Chromium not found at {where} (apt-get install chromium, or set ADSREF_CHROMIUM)"
    try:
        import playwright.sync_api  # noqa: F401
    except ImportError:
        return "Playwright is not installed: pip install playwright (its own browser download is not needed)"
    root = node_modules()
    repo = Path(__file__).resolve().parents[2]
    if root is None:
        if (repo / "package.json").is_file():      # a source checkout: its package.json pins the engines
            return f"npm packages not installed: run `npm ci` in {repo} (or set ADSREF_NODE_MODULES)"
        return ("npm packages not found: set ADSREF_NODE_MODULES to a node_modules folder made by `npm ci` with "
                "adsref's package.json and package-lock.json (in its source repository), or run adsref from such "
                "a folder's parent")
    missing = [p for p in packages if not (root / p / "package.json").is_file()]
    if missing:
        return f"npm packages not installed in {root}: {', '.join(missing)}: run `npm ci` in {root.parent}"
    return None


class _Handler(http.server.BaseHTTPRequestHandler):
    """GET of a file under one of the server's roots (``server.roots``: prefix -> directory); 404 otherwise."""

    def do_GET(self):  # noqa: N802 (http.server's name)
        path = urllib.parse.unquote(urllib.parse.urlsplit(self.path).path)
        file = self.server.resolve(path)
        if file is None:
            self.send_error(404, "not found")
            return
        data = file.read_bytes()
        self.send_response(200)
        self.send_header("Content-Type", _CONTENT_TYPES.get(file.suffix.lower(), "application/octet-stream"))
        self.send_header("Content-Length", str(len(data)))
        # the npm packages do not change during a session: the browser's cache (one context per session) keeps
        # them from one render to the next; pages and scenes are fetched anew
        cache = "max-age=86400, immutable" if path.startswith("/node_modules/") else "no-store"
        self.send_header("Cache-Control", cache)
        self.end_headers()
        self.wfile.write(data)

    def log_message(self, format, *args):  # noqa: A002 (http.server's name): quiet
        pass


class _Server(http.server.ThreadingHTTPServer):
    daemon_threads = True

    def __init__(self):
        super().__init__(("127.0.0.1", 0), _Handler)
        self.roots: dict[str, Path] = {"pages": WEB_DIR}
        self.jobs: dict[str, Path] = {}   # /scene/<job>/...: the folder of each job's scene file
        self.lock = threading.Lock()

    def resolve(self, path: str) -> Path | None:
        """The file that URL path ``/<root>/<rest>`` (or ``/scene/<job>/<rest>``) names, if it is a file inside
        that root."""
        head, _, rest = path.lstrip("/").partition("/")
        if head == "scene":
            head, _, rest = rest.partition("/")
            with self.lock:
                root = self.jobs.get(head)
        else:
            root = self.roots.get(head)
        if root is None or not rest:
            return None
        file = (root / rest).resolve()
        if not file.is_relative_to(root.resolve()) or not file.is_file():
            return None
        return file


# Playwright's sync driver: one per process (a second sync_playwright() in the same thread refuses to start while
# the first runs), shared by the sessions open at a time, stopped when the last one closes
_DRIVER: dict = {"playwright": None, "users": 0}


def _driver_acquire():
    from playwright.sync_api import sync_playwright

    if _DRIVER["playwright"] is None:
        _DRIVER["playwright"] = sync_playwright().start()
    _DRIVER["users"] += 1
    return _DRIVER["playwright"]


def _driver_release() -> None:
    _DRIVER["users"] -= 1
    if _DRIVER["users"] <= 0 and _DRIVER["playwright"] is not None:
        _DRIVER["playwright"].stop()
        _DRIVER["playwright"], _DRIVER["users"] = None, 0


class _Tab:
    """An open page and the console errors and uncaught exceptions it reported during the current job."""

    def __init__(self, page):
        self.page = page
        self.errors: list[str] = []
        page.on("console", lambda m: self.errors.append(m.text) if m.type == "error" else None)
        page.on("pageerror", lambda e: self.errors.append(str(e)))


class EngineSession:
    """One HTTP server and one lazily launched Chromium, reused by every web render until :meth:`close`.

    ``launches`` counts the browsers started (one per session); ``renders`` the renders done through it."""

    def __init__(self, timeout: float = PAGE_TIMEOUT_S):
        self.timeout = timeout
        self.launches = 0
        self.renders = 0
        self._server: _Server | None = None
        self._playwright = None
        self._browser = None
        self._context = None
        self._tabs: dict[str, _Tab] = {}   # page name -> its open page, kept for the next job (adsrefRender)
        self._jobs = itertools.count()

    def __enter__(self) -> EngineSession:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def _start(self) -> None:
        if self._server is None:
            self._server = _Server()
            root = node_modules()
            if root is not None:
                self._server.roots["node_modules"] = root
            threading.Thread(target=self._server.serve_forever, name="adsref-engines-http", daemon=True).start()
        if self._browser is None:
            self._playwright = _driver_acquire()
            try:
                self._browser = self._playwright.chromium.launch(executable_path=chromium(), headless=True,
                                                                 args=[*CHROMIUM_ARGS, _OFFLINE])
                # one context: its HTTP cache keeps the npm modules from one render to the next
                self._context = self._browser.new_context(device_scale_factor=1)
                self._context.add_init_script(_WATCH_ERRORS)
            except Exception:
                if self._browser is not None:
                    self._browser.close()
                self._browser = None
                self._playwright = None
                _driver_release()
                raise
            self.launches += 1

    @property
    def browser_version(self) -> str | None:
        """Chromium's version, once launched."""
        return self._browser.version if self._browser is not None else None

    def render_page(self, engine: str, page: str, glb: Path, width: int, height: int, specular: bool,
                    timeout: float | None = None) -> dict:
        """Open ``/pages/<page>`` on ``glb`` as the module docstring says and return its decoded result:
        ``{"rgb": (H, W, 3) float32, "encoding", "version", "notes", "seconds"}``; an
        :class:`~adsref.engines.EngineError` naming the page's error and its console errors otherwise."""
        from playwright.sync_api import Error as PlaywrightError

        from adsref.engines.errors import EngineError, EngineUnavailable

        try:
            self._start()
        except PlaywrightError as exc:
            first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
            raise EngineUnavailable(engine, f"Chromium ({chromium()}) did not start: {first}") from None
        job = f"j{next(self._jobs)}"
        with self._server.lock:
            self._server.jobs[job] = Path(glb).resolve().parent
        query = {"scene": f"/scene/{job}/{Path(glb).name}", "width": width, "height": height,
                 "specular": int(bool(specular))}
        url = f"http://127.0.0.1:{self._server.server_address[1]}/pages/{page}?{urllib.parse.urlencode(query)}"
        query["specular"] = bool(specular)
        t0 = time.perf_counter()
        try:
            result, errors = self._run(page, url, query, timeout)
        finally:
            with self._server.lock:
                self._server.jobs.pop(job, None)
        seconds = time.perf_counter() - t0
        self.renders += 1
        if result is None or not result.get("ok"):
            why = "no result within the time limit" if result is None else str(result.get("error", "failed"))
            tail = f"; console: {' | '.join(errors[:5])}" if errors else ""
            raise EngineError(engine, f"{why}{tail}")
        return {"rgb": decode_pixels(engine, result, width, height), "encoding": result.get("encoding", "float"),
                "version": str(result.get("version", "")), "notes": tuple(str(n) for n in result.get("notes", ())),
                "seconds": seconds}

    def _run(self, page_name: str, url: str, query: dict, timeout: float | None) -> tuple[dict | None, list[str]]:
        """Render one job: in the page already open for ``page_name`` through its ``window.adsrefRender`` if it
        has one, else by loading ``url`` in a new page; wait for ``window.adsrefResult`` (or an uncaught error).
        A page that rendered and has ``adsrefRender`` stays open for the next job; any other is closed."""
        from playwright.sync_api import Error as PlaywrightError

        timeout = self.timeout if timeout is None else timeout
        tab = self._tabs.pop(page_name, None)
        keep = False
        try:
            if tab is not None:
                tab.errors.clear()
                tab.page.evaluate("(q) => { window.adsrefResult = undefined; window.__adsrefErrors.length = 0;"
                                  " window.adsrefRender(q); }", query)
            else:
                tab = _Tab(self._context.new_page())
                tab.page.set_viewport_size({"width": query["width"], "height": query["height"]})
                response = tab.page.goto(url, wait_until="load", timeout=timeout * 1e3)
                if response is None or not response.ok:
                    status = "no response" if response is None else f"HTTP {response.status}"
                    return {"ok": False, "error": f"page {urllib.parse.urlsplit(url).path}: {status}"}, tab.errors
            wait = "() => window.adsrefResult !== undefined || window.__adsrefErrors.length > 0"
            try:
                tab.page.wait_for_function(wait, timeout=timeout * 1e3, polling=50)
            except PlaywrightError:
                return None, tab.errors
            found = tab.page.evaluate("() => [window.adsrefResult ?? null, [...window.__adsrefErrors],"
                                      " typeof window.adsrefRender === 'function']")
            result, crashed, reusable = found
            errors = [e for e in crashed if e not in tab.errors] + tab.errors
            if result is None:
                result = {"ok": False, "error": errors[0] if errors else "the page ended without a result"}
            keep = bool(result.get("ok")) and reusable
            return result, errors
        except PlaywrightError as exc:
            return {"ok": False, "error": str(exc).splitlines()[0]}, tab.errors if tab else []
        finally:
            if keep:
                self._tabs[page_name] = tab
            elif tab is not None:
                tab.page.close()

    def close(self) -> None:
        """Close the browser and stop the server (a later render starts them again)."""
        if self._browser is not None:
            try:
                self._browser.close()
            finally:
                self._browser = self._context = None
                self._tabs.clear()
                self._playwright = None
                _driver_release()
        if self._server is not None:
            self._server.shutdown()
            self._server.server_close()
            self._server = None


def decode_pixels(engine: str, result: dict, width: int, height: int) -> np.ndarray:
    """The (H, W, 3) float32 image of a page's result (``float``: little-endian float32 RGB; ``srgb8``: uint8
    sRGB codes, decoded to linear with the IEC 61966-2-1 curve); an EngineError if its size is not ``W x H``."""
    from adsref.engines.errors import EngineError
    from adsref.materials.colors import decode8

    if (result.get("width"), result.get("height")) != (width, height):
        raise EngineError(engine, f"the page rendered {result.get('width')}x{result.get('height')}, "
                                  f"not {width}x{height}")
    raw = base64.b64decode(result.get("pixels", ""))
    encoding = result.get("encoding", "float")
    dtype = {"float": "<f4", "srgb8": np.uint8}.get(encoding)
    if dtype is None:
        raise EngineError(engine, f"unknown pixel encoding {encoding!r} (expected float or srgb8)")
    values = np.frombuffer(raw, dtype=dtype)
    if values.size != width * height * 3:
        raise EngineError(engine, f"the page sent {values.size} values, not {width} x {height} x 3")
    values = values.reshape(height, width, 3)
    return (values.astype(np.float32) if encoding == "float" else decode8(values).astype(np.float32))


def render_web(job, session: EngineSession, page: str, package: str):
    """A :class:`~adsref.engines.RenderJob` rendered by the web page ``page`` of the engine whose npm package is
    ``package``: the :class:`~adsref.engines.EngineRender` of its result, its version ``<package.json version>
    (<the page's version>)``, Chromium's version in the notes."""
    from adsref.engines.job import EngineRender

    launched = session.launches
    t0 = time.perf_counter()
    out = session.render_page(job.engine, page, job.glb, job.width, job.height, job.specular)
    seconds = time.perf_counter() - t0
    npm = package_version(package) or "unknown"
    version = f"{npm} ({out['version']})" if out["version"] and out["version"] != npm else npm
    notes = [*out["notes"], f"Chromium {session.browser_version}, WebGL2 on SwiftShader"]
    if session.launches > launched:
        notes.append(f"browser started for this render ({seconds - out['seconds']:.2f} s of the time)")
    if job.spp not in (None, 1):
        notes.append(f"spp {job.spp} ignored: a web engine takes one sample per pixel")
    return EngineRender(rgb=out["rgb"], engine=job.engine, version=version, seconds=seconds,
                        encoding=out["encoding"], notes=tuple(notes))


@dataclass(frozen=True)
class WebEngine:
    """A web engine's entry in the registry (:mod:`adsref.engines`): its ``page`` under ``web/`` and its npm
    ``packages`` (the first one's version is the engine's).  The engine modules bind these methods as their
    ``availability``, ``version`` and ``render``."""

    page: str
    packages: tuple[str, ...]

    def availability(self, name: str = "") -> str | None:
        return availability(self.packages)

    def version(self, name: str = "") -> str:
        return package_version(self.packages[0]) or "unknown"

    def render(self, job, session):
        return render_web(job, session, self.page, self.packages[0])
