"""The package: its bundled data (adsref.scene.bundled), bare scene and sweep names, ``adsref scenes``, and the
wheel's contents (built here, then unpacked and imported away from the checkout)."""

from __future__ import annotations

import importlib.util
import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

import adsref
from adsref import cli, testing
from adsref.errors import SceneError
from adsref.scene import bundled
from adsref.sweep.spec import load_sweep

ROOT = Path(__file__).resolve().parents[1]


def test_bundled_lists_every_data_file_with_unique_names_and_descriptions():
    data = ROOT / "adsref" / "data"
    assert bundled.data_dir().resolve() == data.resolve()
    scenes, sweeps = bundled.scenes(), bundled.sweeps()
    assert {b.path.resolve() for b in scenes} == {p.resolve() for p in [*data.glob("*.toml"), *data.glob("gltf/*.glb")]}
    assert {b.path.resolve() for b in sweeps} == {p.resolve() for p in data.glob("sweeps/*.toml")}
    names = [b.name for b in scenes]
    assert len(set(names)) == len(names)
    assert {"showcase", "validation_phong", "point_lights", "spot", "directional"} <= set(names)
    assert {"showcase_time", "smoke"} <= {b.name for b in sweeps}
    assert {b.kind for b in scenes} == {"toml", "gltf"} and {b.kind for b in sweeps} == {"sweep"}
    for b in scenes + sweeps:
        assert b.description and "\n" not in b.description, b
    by_name = {b.name: b for b in scenes + sweeps}
    assert by_name["showcase"].description.startswith("Showcase: a sphere on a plane")
    assert by_name["point_lights"].description == "glTF 2.0: 1 mesh, 8 point lights, 1 camera"
    assert by_name["showcase_time"].description == "showcase: shadows x shading x SSAA against Mitsuba"
    assert bundled.goldens() == sorted(testing.GOLDEN_SCENES)
    assert testing.GOLDEN_DIR == bundled.golden_dir()


def test_every_bundled_scene_and_sweep_loads_by_its_bare_name():
    for b in bundled.scenes():
        scene = adsref.load_scene(b.name)
        assert Path(scene.source) == b.path
        assert adsref.load_scene(b.path.name).source == scene.source   # the file name works too
    for b in bundled.sweeps():
        assert load_sweep(b.name).source == str(b.path)
    # the sweep file's relative ``scene = "../showcase.toml"`` is found inside the package
    assert Path(load_sweep("showcase_time").scene_source).resolve() == bundled.path("showcase").resolve()
    with pytest.raises(KeyError, match="close matches: showcase"):
        bundled.path("showcse")


def test_a_file_wins_over_a_bundled_name_and_a_folder_does_not(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "showcase").write_text('[render]\nwidth = 8\nheight = 6\n[[objects]]\nmesh = "plane"\n')
    mine = adsref.load_scene("showcase")
    assert mine.render.width == 8 and Path(mine.source) == Path("showcase")
    (tmp_path / "showcase").unlink()
    (tmp_path / "showcase").mkdir()      # e.g. the --out folder of an earlier ``adsref compare showcase``
    assert Path(adsref.load_scene("showcase").source) == bundled.path("showcase")
    # a path (with a folder) is never a bundled name: the loader's own message
    with pytest.raises(SceneError, match="scene file not found"):
        adsref.load_scene("configs/showcase.toml")


def test_cli_renders_a_bare_name_as_the_bundled_file(tmp_path):
    assert cli.main(["render", "area_plane", "-o", str(tmp_path / "name.npy"), "--quiet"]) == 0
    assert cli.main(["render", str(bundled.path("area_plane")), "-o", str(tmp_path / "file.npy"), "--quiet"]) == 0
    by_name, by_file = np.load(tmp_path / "name.npy"), np.load(tmp_path / "file.npy")
    assert by_name.shape == (30, 40, 3) and by_name.max() > 0
    np.testing.assert_array_equal(by_name, by_file)


@pytest.mark.parametrize("argv, close", [
    (["render", "showcse", "-o", "OUT/x.exr"], "showcase"),
    (["check", "OUT/x.npy", "--scene", "point_light"], "point_lights"),
    (["export", "validation_phon", "-o", "OUT/x.glb"], "validation_phong"),
    (["sweep", "showcase_tim", "--out", "OUT/sw", "--dry-run"], "showcase_time"),
])
def test_an_unknown_name_is_one_line_with_close_matches(tmp_path, argv, close):
    np.save(tmp_path / "x.npy", np.zeros((6, 8, 3), np.float32))
    argv = [a.replace("OUT", str(tmp_path)) for a in argv]
    r = subprocess.run([sys.executable, "-m", "adsref.cli", *argv], capture_output=True, text=True, cwd=tmp_path)
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, r.stderr
    assert f"close matches: {close}" in lines[0] and "`adsref scenes`" in lines[0], lines[0]
    assert lines[0].startswith(f"adsref: error: {argv[1] if argv[0] != 'check' else argv[3]}: ")


def test_adsref_scenes_lists_names_kinds_descriptions_and_paths(capsys):
    assert cli.main(["scenes"]) == 0
    rows = [line.split(None, 2) for line in capsys.readouterr().out.splitlines()]
    expected = bundled.scenes() + bundled.sweeps()
    assert [(n, k, d) for n, k, d in rows] == [(b.name, b.kind, b.description) for b in expected]
    assert cli.main(["scenes", "--paths"]) == 0
    rows = [line.split(None, 2) for line in capsys.readouterr().out.splitlines()]
    assert [Path(p) for _, _, p in rows] == [b.path for b in expected]
    assert all(Path(p).is_file() for _, _, p in rows)


def test_the_bundled_smoke_sweep_plans_four_points_on_two_references(capsys):
    assert cli.main(["sweep", "smoke", "--out", "unused-out", "--dry-run"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert len(out) == 5 and out[-1].startswith("4 points") and "2 Mitsuba references" in out[-1]


def _build_wheel(dist: Path, tmp: Path) -> Path:
    """``pip wheel --no-deps`` of a copy of the package's sources (the checkout's own build/ is left alone);
    without build isolation where this environment's setuptools can build wheels, as the dev extra's can."""
    src = tmp / "src"
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc")
    shutil.copytree(ROOT / "adsref", src / "adsref", ignore=ignore)
    for name in ("pyproject.toml", "README.md"):
        shutil.copy2(ROOT / name, src / name)
    can_build = importlib.util.find_spec("wheel") is not None or \
        importlib.util.find_spec("setuptools.command.bdist_wheel") is not None
    cmd = [sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "-w", str(dist), str(src)]
    if can_build:
        cmd.insert(4, "--no-build-isolation")
    r = subprocess.run(cmd, capture_output=True, text=True, cwd=tmp)
    assert r.returncode == 0, r.stdout + r.stderr
    (wheel,) = dist.glob("adsref-*.whl")
    return wheel


@pytest.mark.wheel
def test_the_wheel_carries_the_bundled_data_and_runs_from_anywhere(tmp_path):
    wheel = _build_wheel(tmp_path / "dist", tmp_path)
    with zipfile.ZipFile(wheel) as z:
        names = set(z.namelist())
        entry_points = z.read(next(n for n in names if n.endswith(".dist-info/entry_points.txt"))).decode()
    data = ROOT / "adsref" / "data"
    shipped = {p.relative_to(ROOT).as_posix() for p in data.rglob("*")
               if p.is_file() and "__pycache__" not in p.parts}
    assert shipped <= names, sorted(shipped - names)
    for must in ("adsref/data/showcase.toml", "adsref/data/golden/showcase.exr", "adsref/data/gltf/point_lights.glb",
                 "adsref/data/gltf/make_assets.py", "adsref/data/sweeps/showcase_time.toml",
                 "adsref/scene/bundled.py"):
        assert must in names
    assert not any(n.startswith(("tests/", "comparisons/", "configs/", "docs/")) for n in names)
    assert "adsref = adsref.cli:main" in entry_points

    # unpacked (as pip installs it) and imported from an empty folder, with the checkout off the path
    site = tmp_path / "site"
    with zipfile.ZipFile(wheel) as z:
        z.extractall(site)
    work = tmp_path / "work"
    work.mkdir()
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"} | {"PYTHONPATH": str(site)}
    probe = ("import adsref, sys; from adsref import testing; from adsref.scene import bundled\n"
             "print(adsref.__file__); print(bundled.path('showcase')); print(testing.GOLDEN_DIR)\n"
             "s = adsref.load_scene('area_plane')\n"
             "testing.assert_matches_golden(adsref.render(s).rgb, 'area_plane')\n"
             "print(adsref.load_scene('spot').source)\n")
    r = subprocess.run([sys.executable, "-P", "-c", probe], capture_output=True, text=True, cwd=work, env=env)
    assert r.returncode == 0, r.stderr
    for line in r.stdout.splitlines():
        assert Path(line).resolve().is_relative_to(site.resolve()), line
