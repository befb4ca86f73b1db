"""Built-in meshes kept on disk (adsref.geometry.mesh_cache): what is read back is trimesh's construction bit for
bit, a damaged or foreign file is made again, and the cache never stands in the way (off, unwritable)."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from adsref.geometry import mesh_cache, meshes

SPHERE = {"radius": 1.5, "subdivisions": 5}


@pytest.fixture
def cache(tmp_path, monkeypatch):
    """An empty cache directory of the test's own, no mesh remembered in memory, and every trimesh built-in worth
    keeping however fast this machine makes it (the time rule has its own test)."""
    monkeypatch.setenv("ADSREF_CACHE_DIR", str(tmp_path))
    monkeypatch.setattr(mesh_cache, "MIN_BUILD_SECONDS", 0.0)
    meshes._builtin_cached.cache_clear()
    yield tmp_path / "meshes"
    meshes._builtin_cached.cache_clear()


def _fresh(name, params):
    meshes._builtin_cached.cache_clear()
    return meshes.builtin_mesh(name, params)


def test_a_kept_sphere_reads_back_as_trimesh_makes_it(cache, monkeypatch):
    """The icosphere of 20480 triangles is written once; a later process (the memory cache cleared) reads it,
    without calling trimesh, and gets trimesh.creation.icosphere's vertices and faces, bit for bit, with the exact
    normals v / |v|."""
    first = _fresh("sphere", SPHERE)
    files = list(cache.glob("sphere-*.npys"))
    assert len(files) == 1
    m = trimesh.creation.icosphere(subdivisions=5, radius=1.5)
    monkeypatch.setattr(trimesh.creation, "icosphere", lambda **kw: pytest.fail("made again, not read"))
    again = _fresh("sphere", SPHERE)
    np.testing.assert_array_equal(again.vertices, np.asarray(m.vertices))
    np.testing.assert_array_equal(again.faces, np.asarray(m.faces))
    v = np.asarray(m.vertices)
    np.testing.assert_array_equal(again.normals, v / np.linalg.norm(v, axis=1, keepdims=True))
    for a, b in ((again.vertices, first.vertices), (again.faces, first.faces), (again.normals, first.normals)):
        assert a.dtype == b.dtype and not a.flags.writeable
        np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("name, params", [("uv_sphere", {"rings": 64, "segments": 128}),
                                          ("torus", {"major_sections": 128, "minor_sections": 64})])
def test_other_trimesh_built_ins_read_back_equal(cache, name, params):
    """A UV sphere and a torus large enough to be worth keeping: read back, every array equals the one made."""
    made = _fresh(name, params)
    assert len(list(cache.glob(f"{name}-*.npys"))) == 1
    read = _fresh(name, params)
    for field in ("vertices", "faces", "normals", "uv"):
        a, b = getattr(read, field), getattr(made, field)
        assert (a is None) == (b is None)
        if a is not None:
            assert a.dtype == b.dtype
            np.testing.assert_array_equal(a, b)


def test_parameters_and_cheap_meshes(cache, monkeypatch):
    """Another radius is another file; a box and a plane (numpy makes them faster than a file is read) are never
    kept; a mesh made faster than MIN_BUILD_SECONDS is not kept."""
    _fresh("sphere", SPHERE)
    _fresh("sphere", {**SPHERE, "radius": 2.0})
    assert len(list(cache.glob("sphere-*.npys"))) == 2
    _fresh("box", {"size": 1.0})
    _fresh("plane", {"size": 2.0, "subdivisions": 64})
    monkeypatch.setattr(mesh_cache, "MIN_BUILD_SECONDS", 3600.0)
    _fresh("sphere", {"radius": 1.0, "subdivisions": 4})
    assert len(list(cache.glob("*.npys"))) == 2


@pytest.mark.parametrize("damage", ["truncated", "not_npy", "index_out_of_range", "wrong_dtype", "extra_array"])
def test_a_damaged_or_foreign_file_is_made_again_and_rewritten(cache, damage):
    """A file that is not what store() writes is ignored: the mesh is trimesh's again, and the file replaced by a
    good one."""
    good = _fresh("sphere", SPHERE)
    (path,) = cache.glob("sphere-*.npys")
    if damage == "truncated":
        path.write_bytes(path.read_bytes()[:1000])
    elif damage == "not_npy":
        path.write_text("hello")
    else:
        arrays = {"vertices": good.vertices, "faces": good.faces.copy(), "normals": good.normals}
        if damage == "index_out_of_range":
            arrays["faces"][7, 1] = len(good.vertices)
        elif damage == "wrong_dtype":
            arrays["faces"] = arrays["faces"].astype(np.int32)
        else:
            arrays["colors"] = good.vertices
        with open(path, "wb") as fh:
            mesh_cache.write_arrays(fh, arrays)
    assert mesh_cache.load(path) is None
    again = _fresh("sphere", SPHERE)
    np.testing.assert_array_equal(again.faces, good.faces)
    np.testing.assert_array_equal(again.vertices, good.vertices)
    reread = mesh_cache.load(path)
    assert reread is not None
    np.testing.assert_array_equal(reread.faces, good.faces)


def test_off_and_unwritable_caches_leave_the_mesh_made(tmp_path, monkeypatch):
    """ADSREF_CACHE_DIR=off writes nothing; a cache directory under a regular file (cannot be made) is skipped
    without an error; the mesh is the one trimesh makes either way."""
    want = trimesh.creation.icosphere(subdivisions=5, radius=1.5)
    monkeypatch.setattr(mesh_cache, "MIN_BUILD_SECONDS", 0.0)
    monkeypatch.setenv("ADSREF_CACHE_DIR", "off")
    assert mesh_cache.path_for("sphere", SPHERE) is None
    np.testing.assert_array_equal(_fresh("sphere", SPHERE).faces, np.asarray(want.faces))
    blocker = tmp_path / "file"
    blocker.write_text("a file, not a directory")
    monkeypatch.setenv("ADSREF_CACHE_DIR", str(blocker))
    np.testing.assert_array_equal(_fresh("sphere", SPHERE).vertices, np.asarray(want.vertices))
    assert blocker.read_text() == "a file, not a directory"
    assert list(tmp_path.iterdir()) == [blocker]
    meshes._builtin_cached.cache_clear()


def test_default_directory_follows_xdg(monkeypatch, tmp_path):
    """Without ADSREF_CACHE_DIR: $XDG_CACHE_HOME/adsref/meshes, else ~/.cache/adsref/meshes."""
    monkeypatch.delenv("ADSREF_CACHE_DIR", raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    assert mesh_cache.cache_dir() == tmp_path / "adsref" / "meshes"
    monkeypatch.delenv("XDG_CACHE_HOME")
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    assert mesh_cache.cache_dir() == tmp_path / "home" / ".cache" / "adsref" / "meshes"


def _objects_scene(**obj):
    import adsref

    return adsref.scene_from_dict({
        "render": {"width": 8, "height": 8},
        "camera": {"position": [0, 0, 5], "target": [0, 0, 0], "up": [0, 1, 0], "fov": 45},
        "objects": [{"mesh": "sphere", "radius": 1.5, "subdivisions": 4, "material": {"diffuse": [0.8, 0.8, 0.8]},
                     **obj}],
        "lights": [{"type": "point", "position": [0, 0, 4], "color": [1, 1, 1]}]})


@pytest.mark.parametrize("obj", [{}, {"scale": [1.0, -2.0, 0.5], "rotate": [10.0, 20.0, 30.0],
                                      "translate": [0.5, 0.0, -1.0]}, {"normals": "area"}])
def test_an_objects_world_shape_reads_back_as_made(cache, monkeypatch, obj):
    """An object's world-space vertices, faces, vertex normals and face normals are kept with its mesh: a later
    process (the memory caches cleared) reads them without trimesh or the normals code and gets the arrays the
    cache-off build makes, bit for bit, the mirroring transform's reversed winding included."""
    from adsref.geometry import world

    scene = _objects_scene(**obj)
    monkeypatch.setenv("ADSREF_CACHE_DIR", "off")
    want = world.build_geometry(scene)
    monkeypatch.setenv("ADSREF_CACHE_DIR", str(cache.parent))
    first = world.build_geometry(scene)
    assert len(list(cache.glob("sphere-object-*.npys"))) == 1
    meshes._builtin_cached.cache_clear()
    for mod, name in ((trimesh.creation, "icosphere"), (world, "face_normals"), (world, "vertex_normals")):
        monkeypatch.setattr(mod, name, lambda *a, **k: pytest.fail("made again, not read"))
    again = world.build_geometry(scene)
    for got in (first, again):
        for field in ("vertices", "faces", "normals", "face_normals"):
            a, b = getattr(got, field), getattr(want, field)
            assert a.dtype == b.dtype
            np.testing.assert_array_equal(a, b)


def test_object_shapes_are_named_by_transform_and_normals_and_checked(cache):
    """Another transform or normals mode is another file; the mesh's own normals ("mesh") are not kept; a damaged
    file (face normals of the wrong shape, or cut short) is made again and rewritten."""
    from adsref.geometry import world

    world.build_geometry(_objects_scene())
    world.build_geometry(_objects_scene(translate=[1.0, 0.0, 0.0]))
    world.build_geometry(_objects_scene(normals="angle"))
    world.build_geometry(_objects_scene(normals="mesh"))
    files = sorted(cache.glob("sphere-object-*.npys"))
    assert len(files) == 3
    good = world.build_geometry(_objects_scene())
    path = mesh_cache.object_path("sphere", {"radius": 1.5, "subdivisions": 4},
                                  meshes.object_matrix(_objects_scene().objects[0]), "mean")
    assert path in files
    for damage in ("face_normals", "truncated"):
        if damage == "truncated":
            path.write_bytes(path.read_bytes()[:2000])
        else:
            with open(path, "wb") as fh:
                mesh_cache.write_arrays(fh, {"vertices": good.vertices, "faces": good.faces, "normals": good.normals,
                                             "face_normals": good.face_normals[:-1]})
        assert mesh_cache.load_object(path) is None
        again = world.build_geometry(_objects_scene())
        np.testing.assert_array_equal(again.face_normals, good.face_normals)
        assert mesh_cache.load_object(path) is not None


def test_object_shapes_past_their_budget_go_least_recently_used_first(cache, monkeypatch):
    """A sweep of transforms leaves one shape per transform: past OBJECT_BYTES (here room for two) the least
    recently used are removed, a shape read back counting as used; the mesh itself stays."""
    import os
    import time

    from adsref.geometry import world

    def path(x):
        scene = _objects_scene(translate=[x, 0.0, 0.0])
        return scene, mesh_cache.object_path("sphere", {"radius": 1.5, "subdivisions": 4},
                                             meshes.object_matrix(scene.objects[0]), "mean")

    world.build_geometry(path(0.0)[0])
    size = path(0.0)[1].stat().st_size
    monkeypatch.setattr(mesh_cache, "OBJECT_BYTES", 2 * size + size // 2)
    stamp = time.time() - 100
    for i, x in enumerate((1.0, 2.0)):
        world.build_geometry(path(x)[0])
        os.utime(path(x)[1], (stamp + i, stamp + i))      # 1.0 older than 2.0, both older than 0.0
    assert not path(1.0)[1].exists() and path(2.0)[1].exists() and path(0.0)[1].exists()
    os.utime(path(0.0)[1], (stamp - 10, stamp - 10))      # 0.0 now the oldest, until it is read back
    meshes._builtin_cached.cache_clear()
    world.build_geometry(path(0.0)[0])                    # read: its time refreshed
    world.build_geometry(path(3.0)[0])
    assert path(0.0)[1].exists() and path(3.0)[1].exists() and not path(2.0)[1].exists()
    assert len(list(cache.glob("sphere-object-*.npys"))) == 2
    assert len([p for p in cache.glob("sphere-*.npys") if "-object-" not in p.name]) == 1


def test_meshes_past_their_budget_go_least_recently_used_first(cache, monkeypatch):
    """A sweep of a built-in's radius leaves one mesh per radius: past MESH_BYTES (here room for two) the least
    recently used are removed, a mesh read back counting as used; object shapes are not counted."""
    import os
    import time

    def path(r):
        return mesh_cache.path_for("sphere", {"radius": r, "subdivisions": 4})

    _fresh("sphere", {"radius": 1.0, "subdivisions": 4})
    size = path(1.0).stat().st_size
    monkeypatch.setattr(mesh_cache, "MESH_BYTES", 2 * size + size // 2)
    (cache / "sphere-object-0000.npys").write_bytes(b"\0" * (4 * size))   # another budget's file: kept
    stamp = time.time() - 100
    for i, r in enumerate((2.0, 3.0)):
        _fresh("sphere", {"radius": r, "subdivisions": 4})
        os.utime(path(r), (stamp + i, stamp + i))          # 2.0 older than 3.0, both older than 1.0
    assert not path(2.0).exists() and path(3.0).exists() and path(1.0).exists()
    os.utime(path(1.0), (stamp - 10, stamp - 10))          # 1.0 now the oldest, until it is read back
    _fresh("sphere", {"radius": 1.0, "subdivisions": 4})   # read: its time refreshed
    _fresh("sphere", {"radius": 4.0, "subdivisions": 4})
    assert path(1.0).exists() and path(4.0).exists() and not path(3.0).exists()
    assert len([p for p in cache.glob("sphere-*.npys") if "-object-" not in p.name]) == 2
    assert (cache / "sphere-object-0000.npys").exists()


def test_a_kept_shape_is_held_to_the_renderers_range_when_read(cache, monkeypatch):
    """A world-space shape read back is checked against the coordinate range as one made is: with the range
    lowered below the sphere's radius (1.5, translated by 0.5 in x: reach 2.0) the read is refused in one line."""
    from adsref.errors import SceneError
    from adsref.geometry import world
    import adsref.scene.load as load

    scene = _objects_scene(translate=[0.5, 0.0, 0.0])
    world.build_geometry(scene)
    assert len(list(cache.glob("sphere-object-*.npys"))) == 1
    monkeypatch.setattr(load, "MAX_COORD", 1.9)
    with pytest.raises(SceneError, match="must lie within 1.9 of the origin, got 2"):
        world.build_geometry(scene)
