"""The Khronos glTF Validator (npm ``gltf-validator``: KhronosGroup/glTF-Validator compiled to JavaScript) run through
node on a glTF file, its report as a :class:`ValidationReport`.

node is ``ADSREF_NODE`` if set, else ``node`` on ``PATH``; the package is looked for in the npm folder
(``ADSREF_NODE_MODULES`` if set, else ``node_modules`` at the repository root beside the package's source, else
``./node_modules``; ``npm ci`` installs it from the project's lock file).  Either missing is a
:class:`ValidatorUnavailable` naming what is missing and how to install it (one line from the CLI, exit 2).

The validator's severities (its ``validation.schema.json``): 0 error, 1 warning, 2 info, 3 hint.  ``adsref
export`` is meant to write files with no error and no warning (:attr:`ValidationReport.clean`); infos and hints
are advice (``IMAGE_NPOT_DIMENSIONS`` for a texture whose sides are not powers of two: adsref keeps the image as
it is rather than resample it).
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
from dataclasses import dataclass
from pathlib import Path

from adsref.errors import SceneError

PACKAGE = "gltf-validator"
SEVERITIES = ("error", "warning", "info", "hint")
TIMEOUT_S = 300.0

# node ES module: argv = [package folder, files...]; prints a JSON array of the reports (validateBytes, each file's
# resources read from beside it), or with no files the validator's version; a file the validator rejects outright
# (no glTF or GLB at all) exits 3 with the reason on stderr
_SCRIPT = r"""
import { createRequire } from 'node:module';
import { readFile } from 'node:fs/promises';
import path from 'node:path';
const [pkg, ...files] = process.argv.slice(1);
const validator = createRequire(path.join(pkg, 'package.json'))(pkg);
if (files.length === 0) {
  process.stdout.write(JSON.stringify({version: validator.version()}));
} else {
  const reports = [];
  for (const file of files) {
    const dir = path.dirname(file);
    try {
      reports.push(await validator.validateBytes(new Uint8Array(await readFile(file)), {
        uri: path.basename(file), maxIssues: 0,
        externalResourceFunction: (uri) => readFile(path.resolve(dir, decodeURIComponent(uri)))
          .then((b) => new Uint8Array(b)),
      }));
    } catch (err) {
      process.stderr.write(file + ': ' + String(err));
      process.exit(3);
    }
  }
  process.stdout.write(JSON.stringify(reports));
}
"""


class ValidatorUnavailable(SceneError):
    """node or the ``gltf-validator`` package is missing (or node fails to run it): ``message`` says which."""

    def __init__(self, message: str):
        super().__init__("glTF Validator", "", message)


@dataclass(frozen=True)
class Issue:
    """One message of the report: its ``code`` (``ACCESSOR_NON_UNIT``, ...), ``severity`` (a name of
    :data:`SEVERITIES`), JSON ``pointer`` into the file (may be empty) and ``message``."""

    code: str
    severity: str
    pointer: str
    message: str

    def line(self) -> str:
        return f"{self.severity} {self.code}{' at ' + self.pointer if self.pointer else ''}: {self.message}"


@dataclass(frozen=True)
class ValidationReport:
    """The validator's verdict on ``path``: its ``version``, the ``issues`` and the ``counts`` per severity."""

    path: str
    version: str
    issues: tuple[Issue, ...]
    counts: dict

    @property
    def errors(self) -> tuple[Issue, ...]:
        return tuple(i for i in self.issues if i.severity == "error")

    @property
    def warnings(self) -> tuple[Issue, ...]:
        return tuple(i for i in self.issues if i.severity == "warning")

    @property
    def clean(self) -> bool:
        """No error and no warning (infos and hints are advice)."""
        return self.counts["error"] == 0 and self.counts["warning"] == 0

    def summary(self) -> str:
        """``glTF Validator VERSION on PATH: N errors, ...`` and one line per issue."""
        head = f"glTF Validator {self.version} on {self.path}: " + ", ".join(
            f"{self.counts[s]} {s}{'' if self.counts[s] == 1 else 's'}" for s in SEVERITIES)
        return "\n".join([head] + [f"  {i.line()}" for i in self.issues])


def node_modules() -> Path | None:
    """The npm folder holding ``gltf-validator``: ``ADSREF_NODE_MODULES`` if set, else ``node_modules`` at the
    repository root (beside the ``adsref`` package's source), else ``./node_modules``; None where none has it."""
    import adsref

    env = os.environ.get("ADSREF_NODE_MODULES")
    candidates = [Path(env)] if env else [Path(adsref.__file__).resolve().parents[1] / "node_modules",
                                          Path.cwd() / "node_modules"]
    return next((p for p in candidates if (p / PACKAGE / "package.json").is_file()), None)


def _node() -> str:
    node = os.environ.get("ADSREF_NODE") or shutil.which("node")
    if not node:
        raise ValidatorUnavailable("node not found (set ADSREF_NODE or put node on PATH; Debian: apt install nodejs)")
    return node


def _run(*args: str) -> str:
    """The script's stdout with ``args``; a missing tool or a node failure is :class:`ValidatorUnavailable`."""
    node = _node()
    modules = node_modules()
    if modules is None:
        raise ValidatorUnavailable(f"npm package {PACKAGE} not found (run `npm ci` in the project, or set "
                                   "ADSREF_NODE_MODULES to the node_modules folder holding it)")
    try:
        proc = subprocess.run([node, "--input-type=module", "-e", _SCRIPT, "--", str(modules / PACKAGE), *args],
                              capture_output=True, text=True, timeout=TIMEOUT_S)
    except (OSError, subprocess.TimeoutExpired) as exc:
        raise ValidatorUnavailable(f"cannot run {node}: {type(exc).__name__}: {exc}") from None
    if proc.returncode == 3:
        where, _, why = proc.stderr.strip().partition(": ")
        raise SceneError(where, "", f"the glTF Validator cannot read it: {why[:300]}")
    if proc.returncode != 0:
        last = (proc.stderr.strip().splitlines() or ["no output"])[-1]
        raise ValidatorUnavailable(f"{node} failed to run {PACKAGE} (exit {proc.returncode}): {last[:300]}")
    return proc.stdout


def validator_version() -> str:
    """The validator's version (``2.0.0-dev.3.10``); raises :class:`ValidatorUnavailable` where it cannot run."""
    return json.loads(_run())["version"]


def validate_gltf(path: str | Path) -> ValidationReport:
    """The Khronos glTF Validator's report on the ``.glb``/``.gltf`` file ``path`` (its external resources are
    read from beside it)."""
    return validate_files([path])[0]


def validate_files(paths) -> list[ValidationReport]:
    """:func:`validate_gltf` of each of ``paths``, in one node process (node and the validator start once)."""
    paths = [Path(p) for p in paths]
    for p in paths:
        if not p.is_file():
            raise SceneError(str(p), "", "no such file")
    if not paths:
        return []
    return [_report(str(p), r) for p, r in zip(paths, json.loads(_run(*(str(p.resolve()) for p in paths))))]


def _report(path: str, report: dict) -> ValidationReport:
    issues = tuple(Issue(m.get("code", ""), SEVERITIES[int(m.get("severity", 0))], m.get("pointer", "") or "",
                         m.get("message", "")) for m in report["issues"]["messages"])
    counts = {s: int(report["issues"][f"num{s.capitalize()}s"]) for s in SEVERITIES}
    return ValidationReport(path, report.get("validatorVersion", ""), issues, counts)
