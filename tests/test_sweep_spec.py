"""Sweep files (SPEC section 10): point counts of product / zip / random, ids and reference keys, and malformed
files, each refused with exit 2 and one line naming the sweep file, axes[i] and the key path."""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest

from adsref.cli import main
from adsref.sweep.plan import make_plan
from adsref.sweep.spec import load_sweep, parse_key, point_values
from sweep_scenes import GRID, SCENE, write


def test_product_zip_and_random_point_counts(tmp_path):
    # product: 2 x 2 x 2 = 8 points (by hand), the last axis fastest
    sw = load_sweep(write(tmp_path, GRID))
    pts = point_values(sw)
    assert len(pts) == 8
    assert pts[0] == (1, "flat", [1, 2.5, 2]) and pts[1] == (1, "flat", [0.5, 3, 2])
    # zip: ssaa and shading step together (2 points) times the light's 2 positions: 4
    zipped = GRID.replace('key = "render.ssaa"', 'key = "render.ssaa"\nzip = "z"').replace(
        'key = "render.shading"', 'key = "render.shading"\nzip = "z"')
    pts = point_values(load_sweep(write(tmp_path, zipped)))
    assert len(pts) == 4 and {(p[0], p[1]) for p in pts} == {(1, "flat"), (2, "phong")}
    # random: n points, reproducible by seed, log-uniform inside a log range
    rnd = write(tmp_path, '[[axes]]\nkey = "objects[1].material.shininess"\n'
                          'range = {start = 1, stop = 1000.0, num = 4, log = true}\n'
                          '[[axes]]\nkey = "render.shading"\nvalues = ["flat", "gouraud", "phong"]',
                extra="random = {n = 40, seed = 3}")
    a, b = point_values(load_sweep(rnd)), point_values(load_sweep(rnd))
    assert len(a) == 40 and a == b
    p = np.array([x[0] for x in a])
    assert p.min() >= 1 and p.max() <= 1000
    # log-uniform: log10(p) is uniform on [0, 3]: its mean is 1.5 within 4 standard errors (sd 3/sqrt(12))
    assert abs(np.log10(p).mean() - 1.5) < 4 * (3 / math.sqrt(12)) / math.sqrt(40)
    assert {x[1] for x in a} == {"flat", "gouraud", "phong"}


def test_ranges_and_key_paths():
    sw = load_sweep({"scene": {"objects": [{"mesh": "sphere"}]}, "axes": [
        {"key": "objects[0].material.shininess", "range": {"start": 1, "stop": 1000, "num": 4, "log": True}},
        {"key": "camera.fov", "range": {"start": 30.0, "stop": 60.0, "num": 3}}]})
    # integer ends give integers: 1, 10, 100, 1000 (geomspace by hand); float ends give floats: 30, 45, 60
    assert sw.axes[0].values == (1, 10, 100, 1000) and sw.axes[0].log
    assert sw.axes[1].values == (30.0, 45.0, 60.0)
    assert parse_key("objects[0].material.shininess") == ("objects", 0, "material", "shininess")
    assert parse_key("lights[1].attenuation") == ("lights", 1, "attenuation")
    assert parse_key("render..ssaa") is None and parse_key("[0].x") is None


def test_ids_and_shared_references(tmp_path):
    axes = GRID + '[[axes]]\nkey = "lights[1].falloff"\nvalues = ["linear_angle", "smoothstep"]\n' \
                  '[[axes]]\nkey = "harness.spp"\nvalues = [2, 4]\n' \
                  '[[axes]]\nkey = "render.shadows"\nvalues = ["none", "exact"]\n'
    plan = make_plan(load_sweep(write(tmp_path, axes)))
    assert len(plan.points) == 64 and len({p.id for p in plan.points}) == 64
    # Mitsuba sees the light position and spp, not ssaa, shading, the spot's falloff curve or adsref's
    # shadow setting (it always traces shadows): 2 x 2 references of 16 points each
    assert len(plan.references) == 4 and all(len(v) == 16 for v in plan.references.values())
    # the same point in an edited sweep file keeps its id (it is the resolved scene's content)
    again = make_plan(load_sweep(write(tmp_path, GRID, name="other.toml")))
    first = {(p.values[0], p.values[1], tuple(p.values[2])): p.id for p in plan.points
             if p.values[3] == "linear_angle" and p.values[4] == 2 and p.values[5] == "none"}
    # axes 3 to 5 absent from GRID: the base scene's falloff is linear_angle (the default), spp 2 is the harness's;
    # an explicit default value is a different scene dict, hence a different id
    assert set(first.values()).isdisjoint({p.id for p in again.points})
    assert len({p.id for p in again.points}) == 8


BAD = [
    # (axes or top-level text, expected fragments of the one line)
    ('[[axes]]\nkey = "render.ssa"\nvalues = [1, 2]', ["axes[0]", "render.ssa", "unknown key (did you mean 'ssaa'?)"]),
    ('[[axes]]\nkey = "render.ssaa"\nvalues = ["two"]', ["axes[0]", "render.ssaa", "expected an integer"]),
    ('[[axes]]\nkey = "objects[5].material.shininess"\nvalues = [1]', ["axes[0].key", "index 5 out of range"]),
    ('[[axes]]\nkey = "render.ssaa"\nvalues = [1, 2]\nzip = "a"\n[[axes]]\nkey = "camera.fov"\n'
     'values = [30, 40, 50]\nzip = "a"', ["axes[1].zip", "zip \"a\"", "has 2 values", "has 3"]),
    ('[[axes]]\nkey = "harness.foo"\nvalues = [1]', ["axes[0].key", "harness.foo", "unknown harness setting"]),
    ('[[axes]]\nkey = "harness.spp"\nvalues = [0]', ["axes[0]", "harness.spp", "expected an integer >= 1"]),
    ('[[axes]]\nkey = "render..ssaa"\nvalues = [1]', ["axes[0].key", "not a key path"]),
    ('[[axes]]\nkey = "render.ssaa"\nvalues = [1]\nrange = {start = 1, stop = 2, num = 2}', ["axes[0]", "exactly one"]),
    ('[[axes]]\nkey = "camera.fov"\nrange = {start = 10, stop = 20, num = 0}', ["axes[0].range.num", ">= 1"]),
    ('[[axes]]\nkey = "camera.fov"\nrange = {start = 0, stop = 20, num = 3, log = true}', ["axes[0].range", "> 0"]),
    ('[[axes]]\nkey = "lights[1].inner"\nvalues = [10, 40]', ["axes[0]", "lights[1].inner = 40", "lights[1].outer",
                                                            "must be >= inner (40)"]),
    ('[[axes]]\nkey = "lights[0].position"\nvalues = [[1, 2]]', ["axes[0]", "lights[0].position",
                                                                "expected an array of 3 numbers"]),
    ('[[axes]]\nkey = "render.ssaa"\nvalues = [1]\n[[axes]]\nkey = "render.ssaa"\nvalues = [2]',
     ["axes[1].key", "already swept by axes[0]"]),
    ('[[axes]]\nkey = "render.ssaa"\nvalues = []', ["axes[0].values", "non-empty array"]),
    ('[[axes]]\nkey = "render.width.x"\nvalues = [1]', ["axes[0].key", "render.width is 24", "not a table"]),
    ('colour = 1\n[[axes]]\nkey = "render.ssaa"\nvalues = [1]', ["colour", "unknown key"]),
    ('[[axes]]\nkey = "render.ssaa"\nvalues = [1, 2', ["invalid TOML"]),
]


@pytest.mark.parametrize("text,fragments", BAD, ids=[f"bad{i}" for i in range(len(BAD))])
def test_malformed_sweep_files_exit_2_with_one_line(tmp_path, capsys, text, fragments):
    top = text.startswith("colour")
    path = write(tmp_path, "" if top else text, extra=text if top else "")
    code = main(["sweep", str(path), "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err.strip()
    assert code == 2
    assert len(err.splitlines()) == 1 and "Traceback" not in err
    assert err.startswith(f"adsref: error: {path}")
    for f in fragments:
        assert f in err, (f, err)
    assert not (tmp_path / "out" / "results.parquet").exists()   # nothing ran


def test_bad_scene_and_out_through_the_real_command(tmp_path):
    path = write(tmp_path, '[[axes]]\nkey = "render.ssaa"\nvalues = [1]')
    (tmp_path / "scene.toml").write_text('[render]\nshading = "glossy"\n')
    r = subprocess.run([sys.executable, "-m", "adsref.cli", "sweep", str(path), "--out", str(tmp_path / "o")],
                       capture_output=True, text=True)
    # the scene loader's own message about the base scene
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "scene.toml: render.shading: expected one of" in r.stderr
    (tmp_path / "afile").write_text("")
    write(tmp_path, '[[axes]]\nkey = "render.ssaa"\nvalues = [1]')
    assert main(["sweep", str(path), "--out", str(tmp_path / "afile")]) == 2


def test_dry_run_prints_points_and_renders(tmp_path, capsys):
    path = write(tmp_path, GRID)
    assert main(["sweep", str(path), "--out", str(tmp_path / "out"), "--dry-run"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    # 8 points (2 x 2 x 2), 2 Mitsuba renders (the 2 light positions); nothing written
    assert len(lines) == 9 and all(" todo " in line for line in lines[:8])
    assert lines[-1].startswith("8 points (0 already done") and "2 Mitsuba references, 2 to render" in lines[-1]
    assert not (tmp_path / "out").exists()


def test_a_fault_of_the_base_scene_is_blamed_on_the_scene(tmp_path, capsys):
    # a typo in an inline [scene] table: the sweep file's scene table and the key path, not the axes
    inline = tmp_path / "inline.toml"
    scene = SCENE.replace("[render]", "[scene.render]").replace("[camera]", "[scene.camera]") \
        .replace("[[objects]]", "[[scene.objects]]").replace("[objects.material]", "[scene.objects.material]") \
        .replace("[[lights]]", "[[scene.lights]]").replace("shading = ", "shadin = ")
    inline.write_text(scene + '\n[harness]\nspp = 2\n[[axes]]\nkey = "render.ssaa"\nvalues = [1, 2]\n'
                              '[[axes]]\nkey = "lights[0].position"\nvalues = [[1, 2, 2]]\n')
    assert main(["sweep", str(inline), "--out", str(tmp_path / "o1"), "--dry-run"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "axes[" not in err
    assert err.startswith(f"adsref: error: {inline} [scene]: render.shadin: unknown key (did you mean 'shading'?)")
    # a mesh file of the base scene that cannot be read: the scene file, objects[1].mesh
    (tmp_path / "ball.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 x\n")
    path = write(tmp_path, GRID)
    (tmp_path / "scene.toml").write_text(SCENE.replace('mesh = "sphere"\nradius = 0.5\nsubdivisions = 2',
                                                       'mesh = "ball.obj"'))
    assert main(["sweep", str(path), "--out", str(tmp_path / "o2"), "--dry-run"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "axes[" not in err
    assert err.startswith(f"adsref: error: {tmp_path / 'scene.toml'}: objects[1].mesh: cannot read mesh file")
    # an axis value that is wrong is still the axis's fault (the base scene alone is fine)
    path = write(tmp_path, '[[axes]]\nkey = "render.shading"\nvalues = ["phong", "glossy"]')
    assert main(["sweep", str(path), "--out", str(tmp_path / "o3"), "--dry-run"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"adsref: error: {path}: axes[0] (render.shading = \"glossy\"): ")


def test_a_random_sweep_needs_no_num(tmp_path, capsys):
    axes = ('[[axes]]\nkey = "camera.fov"\nrange = {start = 30.0, stop = 60.0}\n'
            '[[axes]]\nkey = "render.ssaa"\nrange = {start = 1, stop = 4}\nzip = "z"\n'
            '[[axes]]\nkey = "render.shading"\nvalues = ["flat", "phong"]\nzip = "z"\n'
            '[[axes]]\nkey = "objects[1].material.shininess"\nrange = {start = 1, stop = 1000.0, log = true}\n')
    sw = load_sweep(write(tmp_path, axes, extra="random = {n = 30, seed = 7}"))
    pts = point_values(sw)
    # the draws, worked independently: one uniform u per group (fov; ssaa with shading; shininess), in order
    u = np.random.default_rng(7).random((30, 3))
    assert [p[0] for p in pts] == [30.0 + x * 30.0 for x in u[:, 0]]
    assert [p[1] for p in pts] == [int(round(1 + x * 3)) for x in u[:, 1]]
    assert [p[2] for p in pts] == [["flat", "phong"][int(x * 2)] for x in u[:, 1]]
    assert [p[3] for p in pts] == [1000.0 ** x for x in u[:, 2]]
    assert all(isinstance(p[1], int) for p in pts) and all(isinstance(p[0], float) for p in pts)
    assert len(make_plan(sw).points) == 30   # every point validates
    # a grid sweep still needs num: one line naming the axis
    path = write(tmp_path, '[[axes]]\nkey = "camera.fov"\nrange = {start = 30.0, stop = 60.0}')
    assert main(["sweep", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and f"{path}: axes[0].range.num: missing" in err


def test_unreachable_scheduler_leaves_nothing_behind(tmp_path):
    import socket

    with socket.socket() as s:   # a port nothing listens on: bound, then closed
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    path = write(tmp_path, GRID)
    out = tmp_path / "out"
    r = subprocess.run([sys.executable, "-m", "adsref.cli", "sweep", str(path), "--out", str(out),
                        "--scheduler", f"tcp://127.0.0.1:{port}"], capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and r.stderr.count("\n") == 1, r.stderr
    assert r.stderr.startswith(f"adsref: error: tcp://127.0.0.1:{port}: --scheduler: cannot reach the Dask scheduler")
    assert not out.exists()


def test_a_sweeps_base_scene_may_be_a_bundled_name_or_a_gltf_file(tmp_path, capsys):
    """``scene = "showcase"`` is the bundled scene, as every command takes it (before: "scene file not found");
    ``scene = "spot.glb"`` sweeps a glTF file through the TOML wrapper's form, ``gltf = ...`` (before: a
    UnicodeDecodeError traceback, TOML-parsing the binary file); a name that is neither is one line naming both."""
    import shutil

    from adsref.scene import bundled

    (tmp_path / "named.toml").write_text('scene = "showcase"\n[[axes]]\nkey = "render.ssaa"\nvalues = [1, 2]\n')
    sweep = load_sweep(tmp_path / "named.toml")
    assert sweep.scene_source == str(bundled.path("showcase")) and len(make_plan(sweep).points) == 2
    shutil.copy(bundled.path("spot"), tmp_path / "spot.glb")
    (tmp_path / "g.toml").write_text('scene = "spot.glb"\n[[axes]]\nkey = "render.width"\nvalues = [16, 24]\n')
    plan = make_plan(load_sweep(tmp_path / "g.toml"))
    assert [p.values for p in plan.points] == [(16,), (24,)]
    assert load_sweep(tmp_path / "g.toml").scene == {"gltf": str((tmp_path / "spot.glb").resolve())}
    (tmp_path / "bad.toml").write_text('scene = "nosuch"\n[[axes]]\nkey = "render.ssaa"\nvalues = [1, 2]\n')
    assert main(["sweep", str(tmp_path / "bad.toml"), "--out", str(tmp_path / "o"), "--dry-run"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "scene file not found" in err[0] and "bundled scene" in err[0]
