"""A catalogue of hostile inputs (issue 12): each with its exit status and a fragment of its one-line message.

Every case runs ``adsref.cli.main`` in this process on a scene written into a
temporary directory (no subprocess: the catalogue stays fast).  The expected
status is the README's contract (0 success, 2 bad scene or argument, 1 internal
or device failure); the fragments are the loader's, the budget's and the output
checks' messages.  No case may print a traceback, and none may leave an output
file behind when it fails.
"""

from __future__ import annotations

import dataclasses
import errno
import os
import subprocess
from pathlib import Path

import numpy as np
import pytest

import adsref
from adsref import cli
from adsref.errors import SceneError
from adsref.report import files

SPHERE = '[[objects]]\nmesh = "sphere"\nsubdivisions = 1\n'
SMALL = '[render]\nwidth = 16\nheight = 12\n'
OBJ = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"


def _fifo(d: Path) -> None:
    os.mkfifo(d / "pipe.obj")


def _loop(d: Path) -> None:
    os.symlink("b.obj", d / "a.obj")
    os.symlink("a.obj", d / "b.obj")


def _files(**contents):
    """A setup that writes text (str) or bytes files into the case's directory."""
    def setup(d: Path) -> None:
        for name, data in contents.items():
            path = d / name.replace("__", ".")
            path.write_bytes(data if isinstance(data, bytes) else data.encode())
    return setup


# (id, scene text or None, setup(dir) or None, argv after the command (SCENE and DIR substituted), status, fragment)
CASES = [
    # resources: sizes the loader accepts, refused before anything is allocated (the cases)
    ("30000^2 image", "[render]\nwidth = 30000\nheight = 30000\n" + SPHERE, None, "render SCENE -o DIR/o.png", 2,
     "over the memory budget"),
    ("65536^2 image", "[render]\nwidth = 65536\nheight = 65536\n" + SPHERE, None, "render SCENE -o DIR/o.png", 2,
     "over the memory budget"),
    ("ssaa 65", "[render]\nssaa = 65\n" + SPHERE, None, "render SCENE -o DIR/o.png", 2, "render.ssaa: must be <= 64"),
    ("sphere subdivisions 12", SMALL + '[[objects]]\nmesh = "sphere"\nsubdivisions = 12\n', None,
     "render SCENE -o DIR/o.png", 2, "objects[0].subdivisions: must be <= 10"),
    ("torus sections 1e9", SMALL + '[[objects]]\nmesh = "torus"\nmajor_sections = 1000000000\n', None,
     "render SCENE -o DIR/o.png", 2, "major_sections: must be <= 4096"),
    ("torus sections as float", SMALL + '[[objects]]\nmesh = "torus"\nmajor_sections = 1e9\n', None,
     "render SCENE -o DIR/o.png", 2, "expected an integer"),
    ("plane subdivisions 100000", SMALL + '[[objects]]\nmesh = "plane"\nsubdivisions = 100000\n', None,
     "render SCENE -o DIR/o.png", 2, "subdivisions: must be <= 4096"),
    ("max_memory 1 MiB", '[render]\nwidth = 64\nheight = 48\nmax_memory = "1 MiB"\n' + SPHERE, None,
     "render SCENE -o DIR/o.png", 2, "memory budget of 1 MiB (render.max_memory)"),
    ("max_memory not a size", '[render]\nmax_memory = "lots"\n' + SPHERE, None, "render SCENE -o DIR/o.png", 2,
     "render.max_memory: expected a byte count"),
    ("max_memory negative", '[render]\nmax_memory = -5\n' + SPHERE, None, "render SCENE -o DIR/o.png", 2,
     "render.max_memory: expected a byte count between"),
    ("sphere 10 under a small budget",   # 20 * 4^10 triangles, refused before the sphere is made
     '[render]\nwidth = 16\nheight = 12\nmax_memory = "200 MiB"\n[[objects]]\nmesh = "sphere"\nsubdivisions = 10\n',
     None, "render SCENE -o DIR/o.png", 2, "with 20971520 triangles needs about"),
    # outputs: checked before any work
    ("-o a directory", SMALL + SPHERE, lambda d: (d / "out.png").mkdir(), "render SCENE -o DIR/out.png", 2,
     "is a directory"),
    ("-o /proc", SMALL + SPHERE, None, "render SCENE -o /proc/adsref-x.png", 2, "cannot write in /proc"),
    ("-o unknown suffix", SMALL + SPHERE, None, "render SCENE -o DIR/o.txt", 2, "expected an output ending in"),
    ("-o under a file", SMALL + SPHERE, _files(f="x"), "render SCENE -o DIR/f/o.png", 2, "is not a directory"),
    ("mitsuba -o a directory", SMALL + SPHERE, lambda d: (d / "m.exr").mkdir(), "mitsuba SCENE -o DIR/m.exr", 2,
     "is a directory"),
    ("compare --out a file", SMALL + SPHERE, _files(report="x"), "compare SCENE --out DIR/report", 2,
     "exists and is not a directory"),
    ("compare --out under /proc", SMALL + SPHERE, None, "compare SCENE --out /proc/adsref-report", 2,
     "cannot write in"),
    ("study --out a file", None, _files(st="x"), "study spot --out DIR/st --quick", 2, "exists and is not a directory"),
    ("--spp 0", SMALL + SPHERE, None, "mitsuba SCENE -o DIR/m.exr --spp 0", 2, "positive integer"),
    ("unknown backend", SMALL + SPHERE, None, "render SCENE -o DIR/o.png --backend cuda", 2, "invalid choice"),
    # validation: the scene file
    ("objects without mesh", SMALL + "[[objects]]\nradius = 1\n", None, "render SCENE -o DIR/o.png", 2,
     "objects[0].mesh: missing"),
    ("opengl attenuation all 0", SMALL + SPHERE + '[[lights]]\ntype = "point"\nposition = [0, 2, 2]\n'
     'attenuation = {model = "opengl", constant = 0, linear = 0, quadratic = 0}\n', None,
     "render SCENE -o DIR/o.png", 2, "must not all be 0 (the factor 1/0 is infinite)"),
    ("d3d9 attenuation all 0", SMALL + SPHERE + '[[lights]]\ntype = "point"\nposition = [0, 2, 2]\n'
     'attenuation = {model = "d3d9", att0 = 0, att1 = 0, att2 = 0}\n', None, "render SCENE -o DIR/o.png", 2,
     "must not all be 0"),
    ("opengl coefficient 1e-40", SMALL + SPHERE + '[[lights]]\ntype = "point"\nposition = [0, 2, 2]\n'
     'attenuation = {model = "opengl", constant = 1e-40}\n', None, "render SCENE -o DIR/o.png", 2,
     "attenuation.constant: non-zero coefficients must lie in [1e-30, 1e30]"),
    ("godot decay 100", SMALL + SPHERE + '[[lights]]\ntype = "point"\nposition = [0, 2, 2]\n'
     'attenuation = {model = "godot", decay = 100}\n', None, "render SCENE -o DIR/o.png", 2,
     "attenuation.decay: must be <= 75"),
    ("polynomial [0, 0, 0]", SMALL + SPHERE + '[[lights]]\ntype = "point"\nposition = [0, 2, 2]\n'
     'attenuation = [0, 0, 0]\n', None, "render SCENE -o DIR/o.png", 2, "must not all be 0"),
    ("translate 1e300", SMALL + SPHERE + "translate = [1e300, 0, 0]\n", None, "render SCENE -o DIR/o.png", 2,
     "objects[0].translate: components must lie in [-1e+18, 1e+18]"),
    ("camera at 1e300", SMALL + "[camera]\nposition = [0, 0, 1e300]\n" + SPHERE, None, "render SCENE -o DIR/o.png",
     2, "camera.position: components must lie in"),
    ("scale x radius overflows the range", SMALL + '[[objects]]\nmesh = "sphere"\nradius = 1e10\nscale = 1e10\n',
     None, "render SCENE -o DIR/o.png", 2, "world coordinates (mesh x scale, rotate, translate) must lie within"),
    ("OBJ at 1e38", SMALL + '[[objects]]\nmesh = "far.obj"\n', _files(far__obj=OBJ.replace("v 1 0 0", "v 1e38 0 0")),
     "render SCENE -o DIR/o.png", 2, "world coordinates"),
    ("mesh path a directory", SMALL + '[[objects]]\nmesh = "dir.obj"\n', lambda d: (d / "dir.obj").mkdir(),
     "render SCENE -o DIR/o.png", 2, "path is a directory, not a file"),
    ("mesh path a FIFO", SMALL + '[[objects]]\nmesh = "pipe.obj"\n', _fifo, "render SCENE -o DIR/o.png", 2,
     "path is a FIFO (named pipe)"),
    ("mesh path a symlink loop", SMALL + '[[objects]]\nmesh = "a.obj"\n', _loop, "render SCENE -o DIR/o.png", 2,
     "path is a symbolic-link loop"),
    ("mesh file missing", SMALL + '[[objects]]\nmesh = "gone.obj"\n', None, "render SCENE -o DIR/o.png", 2,
     "file not found"),
    ("texture path a directory", SMALL + '[[objects]]\nmesh = "plane"\n[objects.material]\ntexture = "t.png"\n',
     lambda d: (d / "t.png").mkdir(), "render SCENE -o DIR/o.png", 2, "texture: path is a directory"),
    ("texture not an image", SMALL + '[[objects]]\nmesh = "plane"\n[objects.material]\ntexture = "t.png"\n',
     _files(t__png=b"not a png"), "render SCENE -o DIR/o.png", 2, "cannot read texture"),
    ("OBJ without faces", SMALL + '[[objects]]\nmesh = "e.obj"\n', _files(e__obj="v 0 0 0\n"),
     "render SCENE -o DIR/o.png", 2, "holds no triangles"),
    ("OBJ with a Latin-1 comment loads", SMALL + '[[objects]]\nmesh = "l.obj"\n',
     _files(l__obj=b"# caf\xe9 na\xefve\n" + OBJ.encode()), "render SCENE -o DIR/o.png", 0, "wrote"),
    ("scene file a directory", None, lambda d: (d / "s.toml").mkdir(), "render DIR/s.toml -o DIR/o.png", 2,
     "scene path is a directory"),
    ("scene file a FIFO", None, lambda d: os.mkfifo(d / "s.toml"), "render DIR/s.toml -o DIR/o.png", 2,
     "scene path is a FIFO"),
    ("scene file missing", None, None, "render DIR/none.toml -o DIR/o.png", 2, "scene file not found"),
    ("scene not UTF-8", None, _files(s__toml=b"[render]\nwidth = 1\n# \xff\xfe\n"), "render DIR/s.toml -o DIR/o.png",
     2, "not UTF-8"),
    ("invalid TOML", "[render\nwidth = 3\n", None, "render SCENE -o DIR/o.png", 2, "invalid TOML"),
    ("unknown key", SMALL + SPHERE + "colour = [1, 0, 0]\n", None, "render SCENE -o DIR/o.png", 2, "unknown key"),
    ("width nan", "[render]\nwidth = nan\n" + SPHERE, None, "render SCENE -o DIR/o.png", 2, "expected an integer"),
    ("fov inf", SMALL + "[camera]\nfov = inf\n" + SPHERE, None, "render SCENE -o DIR/o.png", 2,
     "expected a finite number"),
    ("fov 180", SMALL + "[camera]\nfov = 180\n" + SPHERE, None, "render SCENE -o DIR/o.png", 2, "must be < 180"),
    ("spot inner > outer", SMALL + SPHERE + '[[lights]]\ntype = "spot"\nposition = [0, 2, 0]\n'
     'direction = [0, -1, 0]\ninner = 40\nouter = 10\n', None, "render SCENE -o DIR/o.png", 2, "must be >= inner"),
    ("rectangle with parallel edges", SMALL + SPHERE + '[[lights]]\ntype = "rectangle"\ncenter = [0, 2, 0]\n'
     'edge1 = [1, 0, 0]\nedge2 = [2, 0, 0]\n', None, "render SCENE -o DIR/o.png", 2, "must not be parallel"),
    ("ogre range off the table", SMALL + SPHERE + '[[lights]]\ntype = "point"\nposition = [0, 2, 2]\n'
     'attenuation = {model = "ogre", range = 99}\n', None, "render SCENE -o DIR/o.png", 2, "Ogre table"),
    ("colour 1e31", SMALL + SPHERE + '[[lights]]\ntype = "directional"\ndirection = [0, -1, 0]\ncolor = 1e31\n',
     None, "render SCENE -o DIR/o.png", 2, "must be <= 1e+30"),
    ("camera up along the view", SMALL + "[camera]\nposition = [0, 4, 0]\ntarget = [0, 0, 0]\n" + SPHERE, None,
     "render SCENE -o DIR/o.png", 2, "must not be parallel to the view direction"),
]


@pytest.mark.parametrize("case", CASES, ids=[c[0] for c in CASES])
def test_hostile_input(case, tmp_path, capsys, monkeypatch):
    _, text, setup, argv, status, fragment = case
    monkeypatch.delenv("ADSREF_MAX_MEMORY", raising=False)
    scene = tmp_path / "scene.toml"
    if text is not None:
        scene.write_text(text)
    if setup is not None:
        setup(tmp_path)
    before = set(os.listdir(tmp_path))
    args = [a.replace("SCENE", str(scene)).replace("DIR", str(tmp_path)) for a in argv.split()]
    try:
        rc = cli.main(args)
    except SystemExit as exc:    # argparse's own errors exit 2 from inside
        rc = exc.code
    err = capsys.readouterr().err
    assert rc == status, err
    assert fragment in err, err
    assert "Traceback" not in err
    if status != 0:   # a refused command leaves nothing behind: no output, no temporary file
        assert set(os.listdir(tmp_path)) == before
        assert not Path("/proc/adsref-x.png").exists()
    if status == 2:   # the one line the README promises (argparse adds its usage line above it)
        assert len([line for line in err.splitlines() if line.startswith("adsref: error:")]) == 1


def test_catalogue_has_forty_cases():
    assert len(CASES) >= 40


def _scene(**kw):
    return adsref.Scene(render=adsref.RenderSettings(width=16, height=12), **kw)


TRI = adsref.MeshData(vertices=np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0]]), faces=np.array([[0, 1, 2]]))

# scenes built from the dataclasses: the loader's checks and messages (exit 2 through the CLI's SceneError)
API_CASES = [
    ("width 0", lambda: adsref.Scene(render=adsref.RenderSettings(width=0)), "render.width: must be >= 1, got 0"),
    ("fov nan", lambda: _scene(camera=adsref.Camera(fov=float("nan"))), "camera.fov: expected a finite number"),
    ("nan vertices", lambda: _scene(objects=(adsref.SceneObject(mesh=adsref.MeshData(
        vertices=np.array([[0.0, 0, 0], [np.nan, 0, 0], [0, 1, 0]]), faces=np.array([[0, 1, 2]]))),)),
     "objects[0].mesh.vertices: expected finite values"),
    ("faces out of range", lambda: _scene(objects=(adsref.SceneObject(mesh=adsref.MeshData(
        vertices=TRI.vertices, faces=np.array([[0, 1, 3]]))),)), "objects[0].mesh.faces: indices must lie in [0, 2]"),
    ("vertices (V, 2)", lambda: _scene(objects=(adsref.SceneObject(mesh=adsref.MeshData(
        vertices=np.zeros((3, 2)), faces=np.array([[0, 1, 2]]))),)), "expected a (V, 3) array, got shape (3, 2)"),
    ("negative vertex colours", lambda: _scene(objects=(adsref.SceneObject(mesh=adsref.MeshData(
        vertices=TRI.vertices, faces=TRI.faces, kd=-np.ones((3, 3)))),)), "mesh.kd: colours must be >= 0"),
    ("spot inner > outer", lambda: _scene(lights=(adsref.SpotLight(inner=40, outer=10),)),
     "lights[0].outer: must be >= inner (40), got 10"),
    ("attenuation (0, 0, 0)", lambda: _scene(lights=(adsref.PointLight(attenuation=(0.0, 0.0, 0.0)),)),
     "lights[0].attenuation: coefficients must not all be 0"),
    ("shininess -1", lambda: _scene(objects=(adsref.SceneObject(mesh="sphere",
                                                               material=adsref.Material(shininess=-1)),)),
     "objects[0].material.shininess: must be >= 0"),
    ("unknown built-in", lambda: _scene(objects=(adsref.SceneObject(mesh="teapot"),)), "expected a built-in mesh"),
    ("ssaa 0", lambda: adsref.Scene(render=adsref.RenderSettings(ssaa=0)), "render.ssaa: must be >= 1"),
    ("shading typo", lambda: adsref.Scene(render=adsref.RenderSettings(shading="phnog")), "render.shading"),
]


@pytest.mark.parametrize("case", API_CASES, ids=[c[0] for c in API_CASES])
def test_dataclass_scenes_get_the_loaders_checks(case):
    _, build, fragment = case
    with pytest.raises(SceneError) as info:
        adsref.render(build())
    assert fragment in str(info.value)
    assert "\n" not in str(info.value)


def test_a_valid_dataclass_scene_renders_after_validation():
    # a triangle filling part of the view, lit head-on: covered pixels exist (validation lets it through)
    scene = _scene(camera=adsref.Camera(position=(0.3, 0.3, 3), target=(0.3, 0.3, 0)),
                   objects=(adsref.SceneObject(mesh=TRI),), lights=(adsref.DirectionalLight(direction=(0, 0, -1)),))
    assert adsref.render(scene, backend="numpy").mask.any()


def test_loaded_scenes_are_not_checked_twice(monkeypatch):
    """A scene the loader built was checked as it was built: rendering it does not write it back into a dict and
    check it again (scene_to_dict raises here if called), while a scene derived from it with dataclasses.replace,
    and one built from the dataclasses, still get the loader's checks."""
    from adsref.scene import validate

    scene = adsref.scene_from_dict({"render": {"width": 8, "height": 6}})
    monkeypatch.setattr(validate, "scene_to_dict", lambda s: (_ for _ in ()).throw(AssertionError("re-checked")))
    validate.validate(scene)
    with pytest.raises(AssertionError, match="re-checked"):
        validate.validate(dataclasses.replace(scene, render=dataclasses.replace(scene.render, width=9)))
    monkeypatch.undo()
    with pytest.raises(SceneError, match="render.width: must be >= 1, got 0"):
        adsref.render(dataclasses.replace(scene, render=dataclasses.replace(scene.render, width=0)))


def _tmpfs(path: Path) -> bool:
    """Mount a 64 KiB tmpfs on ``path`` where this process may (root in a container that allows it)."""
    if os.geteuid() != 0:
        return False
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=64k", "tmpfs", str(path)], capture_output=True)
    return r.returncode == 0


def test_full_disk_leaves_no_partial_file(tmp_path, capsys, monkeypatch):
    """A render whose image does not fit: exit 1, one line, and nothing left in the directory (a 64 KiB tmpfs
    where it can be mounted; else the write fails with ENOSPC half-way, as a full disk makes it)."""
    small = tmp_path / "small"
    small.mkdir()
    scene = tmp_path / "s.toml"
    scene.write_text("[render]\nwidth = 256\nheight = 256\n" + SPHERE)   # 256 x 256 x 12 bytes = 768 KiB as .npy
    mounted = _tmpfs(small)
    try:
        if not mounted:
            real_save = np.save

            def half_then_full(fh, arr, *a, **k):   # a partial write, then the device is full
                fh.write(b"\x93NUMPY" + b"\0" * 1000)
                raise OSError(errno.ENOSPC, "No space left on device")

            monkeypatch.setattr(np, "save", half_then_full)
        rc = cli.main(["render", str(scene), "-o", str(small / "out.npy"), "--quiet"])
        err = capsys.readouterr().err
        assert rc == 1, err
        assert "no space left on device" in err.lower() and "Traceback" not in err and len(err.strip().splitlines()) == 1
        assert os.listdir(small) == []      # neither out.npy nor a temporary file
        if not mounted:
            monkeypatch.setattr(np, "save", real_save)
    finally:
        if mounted:
            subprocess.run(["umount", str(small)], check=False)


def test_atomic_write_keeps_the_old_file_when_a_write_fails(tmp_path):
    target = tmp_path / "report.json"
    target.write_text("old")
    with pytest.raises(files.OutputWriteError):
        with files.atomic_path(target) as tmp:
            tmp.write_text("partial")
            raise OSError(errno.ENOSPC, "No space left on device")
    assert target.read_text() == "old" and os.listdir(tmp_path) == ["report.json"]
    files.write_text(target, "new")
    assert target.read_text() == "new" and os.listdir(tmp_path) == ["report.json"]


def test_mitsuba_bridge_validates_dataclass_scenes_too():
    # the same check as render's, before Mitsuba is imported or a scene built
    from adsref.harness.mitsuba import render_mitsuba

    with pytest.raises(SceneError, match="render.width: must be >= 1, got 0"):
        render_mitsuba(adsref.Scene(render=adsref.RenderSettings(width=0)), spp=1, variant="scalar_rgb")
