"""Written files get the mode any other program's would, through one atomic writer; ``adsref export`` checks its output.

A new file is ``0o666`` less the umask, a new directory ``0o777`` less the umask, an overwritten file keeps its
mode.  The umask is process-wide, so everything that depends on it runs in a subprocess started with
``subprocess.run(..., umask=U)``: every command that writes files (render .exr/.png/.npy, mitsuba, compare,
check --report, study, sweep, export .glb/.gltf) under several umasks, then once more over its own outputs.
"""

from __future__ import annotations

import ast
import errno
import json
import os
import stat
import subprocess
import sys
from pathlib import Path

import pytest

from adsref import cli
from adsref import files
from sweep_scenes import SCENE
from adsref.scene import bundled

ROOT = Path(__file__).resolve().parents[1]
UMASKS = (0o022, 0o027, 0o002)
OVERWRITE_UMASK = 0o077   # the second run over the 0o022 outputs: kept modes must not be narrowed to 0o600
KEPT = 0o640              # what the second run's targets are chmod-ed to first (neither 0o644 nor 0o600)

SWEEP = 'scene = "scene.toml"\n[harness]\nspp = 1\nvariant = "scalar_rgb"\n[[axes]]\nkey = "render.ssaa"\n' \
        'values = [1, 2]\n'
# command name -> (argv, what it writes: a file or a directory, relative to the run's directory)
COMMANDS = {
    "render-exr": (["render", "scene.toml", "-o", "render/img.exr", "--quiet", "--backend", "numpy"], "render/img.exr"),
    "render-png": (["render", "scene.toml", "-o", "render/img.png", "--quiet", "--backend", "numpy"], "render/img.png"),
    "render-npy": (["render", "scene.toml", "-o", "render/img.npy", "--quiet", "--backend", "numpy"], "render/img.npy"),
    "mitsuba": (["mitsuba", "scene.toml", "-o", "mitsuba/m.exr", "--spp", "1", "--variant", "scalar_rgb"],
                "mitsuba"),
    "compare": (["compare", "scene.toml", "--out", "compare", "--spp", "1", "--variant", "scalar_rgb",
                 "--no-curves"], "compare"),
    "check": (["check", "render/img.npy", "--scene", "scene.toml", "--report", "check"], "check"),
    # the cheapest study (about 2 s in process, spot's took 7): every study writes through adsref.studies.writeup
    "study": (["study", "gltf-lights", "--out", "study", "--quick", "--variant", "scalar_rgb"], "study"),
    "sweep": (["sweep", "sweep.toml", "--out", "sweep", "--workers", "1"], "sweep"),
    "export-glb": (["export", "scene.toml", "-o", "export/s.glb"], "export/s.glb"),
    "export-gltf": (["export", "scene.toml", "-o", "export/s.gltf"], "export/s.gltf"),
}
# a file each command rewrites on its second run (its inode changes: the overwrite really happened)
REWRITTEN = {"mitsuba": "mitsuba/m.exr", "compare": "compare/index.html", "check": "check/index.html",
             "study": "study/README.md", "sweep": "sweep/index.html"}

DRIVER = """
import json, sys
from adsref import cli
rcs = {}
for name, argv in json.loads(sys.argv[1]).items():
    rcs[name] = cli.main(argv)
print(json.dumps(rcs))
"""


def _drive(cwd: Path, umask: int) -> tuple[dict, str]:
    """Every command in one subprocess with ``umask``: their exit statuses, and stderr."""
    argvs = {name: argv for name, (argv, _) in COMMANDS.items()}
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(filter(None, [str(ROOT), os.environ.get("PYTHONPATH")]))}
    r = subprocess.run([sys.executable, "-c", DRIVER, json.dumps(argvs)], cwd=cwd, umask=umask, env=env,
                       capture_output=True, text=True, timeout=900)
    assert r.returncode == 0, r.stderr[-4000:]
    return json.loads(r.stdout.strip().splitlines()[-1]), r.stderr


def _succeeded(command: str, rcs: dict, stderr: str) -> None:
    ok = (0, 1) if command == "check" else (0,)   # check: 1 is an image outside its tolerance
    assert rcs[command] in ok, f"{command} exited {rcs[command]}: {stderr[-4000:]}"


def _entries(root: Path):
    """``root`` (a file) or everything under it (a directory), the directory itself included."""
    if root.is_file():
        return [root]
    return [root, *sorted(root.rglob("*"))]


def _mode(path: Path) -> int:
    return stat.S_IMODE(path.lstat().st_mode)


_RUNS: dict = {}


def _fresh(umask: int, tmp_path_factory) -> tuple[Path, dict, str]:
    """A directory where every command ran once under ``umask``, their exit statuses and stderr (cached per
    umask for this module)."""
    if umask not in _RUNS:
        cwd = tmp_path_factory.mktemp(f"umask{umask:03o}")
        (cwd / "scene.toml").write_text(SCENE)
        (cwd / "sweep.toml").write_text(SWEEP)
        _RUNS[umask] = (cwd, *_drive(cwd, umask))
    return _RUNS[umask]


@pytest.fixture(scope="module")
def overwritten(tmp_path_factory):
    """The 0o022 outputs, every file chmod-ed to KEPT, then every command again under OVERWRITE_UMASK.
    Returns the directory, the files there before, the inodes of REWRITTEN before, exit statuses and stderr."""
    cwd = _fresh(0o022, tmp_path_factory)[0]
    before = set()
    for _, target in COMMANDS.values():
        for p in _entries(cwd / target):
            if p.is_file():
                os.chmod(p, KEPT)
                before.add(p)
    inodes = {name: (cwd / rel).stat().st_ino for name, rel in REWRITTEN.items() if (cwd / rel).exists()}
    return (cwd, before, inodes, *_drive(cwd, OVERWRITE_UMASK))


@pytest.mark.parametrize("command", list(COMMANDS))
@pytest.mark.parametrize("umask", UMASKS, ids=lambda u: f"umask{u:03o}")
def test_new_outputs_get_the_umask_mode(tmp_path_factory, umask, command):
    cwd, rcs, stderr = _fresh(umask, tmp_path_factory)
    _succeeded(command, rcs, stderr)
    target = cwd / COMMANDS[command][1]
    entries = _entries(target)
    if target.is_file():
        entries.append(target.parent)   # the command created the output's directory too
    assert any(p.is_file() for p in entries), f"{command} wrote nothing at {target}"
    wrong = {str(p.relative_to(cwd)): oct(_mode(p)) for p in entries
             if _mode(p) != ((0o777 if p.is_dir() else 0o666) & ~umask)}
    assert not wrong, f"umask {umask:03o}: expected files {0o666 & ~umask:o}, directories {0o777 & ~umask:o}"
    # dot files are temporaries, but for the sweep's lock (DIR/.sweep.lock stays, emptied: see adsref.sweep.lock)
    leftovers = [p.name for p in entries if p.name.startswith(".") and p != cwd and p.name != ".sweep.lock"]
    assert not leftovers, f"temporary files left behind: {leftovers}"


@pytest.mark.parametrize("command", list(COMMANDS))
def test_overwritten_outputs_keep_their_mode(overwritten, command):
    cwd, before, inodes, rcs, stderr = overwritten
    _succeeded(command, rcs, stderr)
    if command in REWRITTEN:
        assert (cwd / REWRITTEN[command]).stat().st_ino != inodes[command], "the second run did not rewrite it"
    assert any(p in before for p in _entries(cwd / COMMANDS[command][1])), f"{command}: nothing to overwrite"
    for p in _entries(cwd / COMMANDS[command][1]):
        if p.is_file():
            expected = KEPT if p in before else 0o666 & ~OVERWRITE_UMASK
            assert _mode(p) == expected, f"{p.relative_to(cwd)}: {_mode(p):o}, expected {expected:o}"


# --- the helper itself ------------------------------------------------------------------------------------------

HELPER = """
import json, stat, sys
from pathlib import Path
from adsref.files import atomic_path, write_bytes, write_text
d = Path(sys.argv[1])
write_text(d / "new.txt", "new")
with atomic_path(d / "new.npy", fsync=True) as tmp:
    tmp.write_bytes(b"x")
for old in sorted(d.glob("old*.bin")):
    write_bytes(old, b"replaced")
print(json.dumps({p.name: stat.S_IMODE(p.stat().st_mode) for p in d.iterdir()}))
"""
OLD_MODES = (0o644, 0o600, 0o755, 0o666, 0o400)


@pytest.mark.parametrize("umask", (0o022, 0o027, 0o077, 0o002, 0o000), ids=lambda u: f"umask{u:03o}")
def test_atomic_path_modes(tmp_path, umask):
    """New files: 0o666 less the umask; overwritten ones (read-only included) keep their mode."""
    for mode in OLD_MODES:
        old = tmp_path / f"old{mode:03o}.bin"
        old.write_bytes(b"old")
        os.chmod(old, mode)
    r = subprocess.run([sys.executable, "-c", HELPER, str(tmp_path)], umask=umask, capture_output=True, text=True,
                       env={**os.environ, "PYTHONPATH": str(ROOT)}, timeout=120)
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout) == {"new.txt": 0o666 & ~umask, "new.npy": 0o666 & ~umask,
                                    **{f"old{m:03o}.bin": m for m in OLD_MODES}}
    assert (tmp_path / "new.npy").read_bytes() == b"x"
    assert all((tmp_path / f"old{m:03o}.bin").read_bytes() == b"replaced" for m in OLD_MODES)


def test_atomic_path_temporary_name_and_cleanup(tmp_path):
    target = tmp_path / ("long" * 60 + ".parquet")   # 244 characters: the temporary name must still fit
    with files.atomic_path(target) as tmp:
        assert tmp.parent == tmp_path and tmp.name.startswith(".") and tmp.name.endswith(".parquet")
        assert tmp.exists() and len(os.fsencode(tmp.name)) <= 255
        tmp.write_text("done")
    assert target.read_text() == "done" and os.listdir(tmp_path) == [target.name]
    with pytest.raises(RuntimeError):
        with files.atomic_path(tmp_path / "x.json") as tmp:
            tmp.write_text("partial")
            raise RuntimeError("the writer failed")
    assert os.listdir(tmp_path) == [target.name]
    with pytest.raises(KeyboardInterrupt):
        with files.atomic_path(target) as tmp:
            raise KeyboardInterrupt
    assert os.listdir(tmp_path) == [target.name] and target.read_text() == "done"


def test_parquet_dataset_never_lists_the_temporary_file(tmp_path):
    import pyarrow as pa
    import pyarrow.parquet as pq

    ds = tmp_path / "results.parquet"
    ds.mkdir()
    pq.write_table(pa.table({"point": ["a"]}), ds / "point-a.parquet")
    with files.atomic_path(ds / "point-b.parquet") as tmp:
        pq.write_table(pa.table({"point": ["b"]}), tmp)
        assert pq.read_table(ds).column("point").to_pylist() == ["a"]   # the complete temporary file is ignored
    assert sorted(pq.read_table(ds).column("point").to_pylist()) == ["a", "b"]


def test_one_atomic_writer_in_a_low_layer():
    """Only adsref/files.py renames or makes temporary files; it imports no adsref module but adsref.errors."""
    offenders = []
    for path in sorted((ROOT / "adsref").rglob("*.py")) + sorted((ROOT / "comparisons").rglob("*.py")):
        if path == ROOT / "adsref" / "files.py":
            continue
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Attribute) and node.attr in ("replace", "rename", "mkstemp") and \
                    isinstance(node.value, ast.Name) and node.value.id in ("os", "tempfile"):
                offenders.append(f"{path.relative_to(ROOT)}:{node.lineno}")
    assert not offenders, f"atomic writes outside adsref.files.atomic_path: {offenders}"
    tree = ast.parse((ROOT / "adsref" / "files.py").read_text())
    imported = {n.module for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)}
    imported |= {a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names}
    assert {m for m in imported if m and m.startswith("adsref")} == {"adsref.errors"}
    from adsref.report import files as report_files

    assert report_files.atomic_path is files.atomic_path and report_files.OutputError is files.OutputError


# --- adsref export: its output checked first, written atomically ------------------------------------------------

SHOWCASE = str(bundled.path("showcase"))


def _one_line(capsys) -> str:
    err = capsys.readouterr().err
    lines = [ln for ln in err.strip().splitlines() if not ln.startswith("warning:")]
    assert len(lines) == 1 and lines[0].startswith("adsref: error:") and "Traceback" not in err, err
    return lines[0]


@pytest.mark.parametrize("where", ["read-only file system", "a directory", "under a file"])
def test_export_to_an_unwritable_place_is_one_line_exit_2(tmp_path, capsys, where):
    if where == "read-only file system":
        out = Path("/proc/adsref-export.glb")
    elif where == "a directory":
        out = tmp_path / "taken.glb"
        out.mkdir()
    else:
        (tmp_path / "file.txt").write_text("")
        out = tmp_path / "file.txt" / "x.glb"
    assert cli.main(["export", SHOWCASE, "-o", str(out)]) == 2
    assert str(out) in _one_line(capsys)


def test_export_checks_its_output_before_reading_the_scene(tmp_path, capsys):
    assert cli.main(["export", str(tmp_path / "missing.toml"), "-o", "/proc/adsref-export.glb"]) == 2
    assert "/proc/adsref-export.glb" in _one_line(capsys)


def test_export_creates_a_missing_directory_as_render_does(tmp_path):
    out = tmp_path / "new" / "dir" / "scene.glb"
    assert cli.main(["export", SHOWCASE, "-o", str(out)]) == 0
    assert out.is_file() and os.listdir(out.parent) == ["scene.glb"]


def test_export_write_failure_keeps_the_old_file(tmp_path, capsys, monkeypatch):
    import pygltflib

    out = tmp_path / "scene.glb"
    out.write_bytes(b"old")

    def half_then_full(self, name):
        Path(name).write_bytes(b"glTF" + b"\0" * 100)
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(pygltflib.GLTF2, "save_binary", half_then_full)
    assert cli.main(["export", SHOWCASE, "-o", str(out)]) == 1
    assert "no space left on device" in _one_line(capsys).lower()
    assert out.read_bytes() == b"old" and os.listdir(tmp_path) == ["scene.glb"]
