"""Triangle setup: the drjit kernels (adsref.backends.drjit_setup) give the numpy reference's numbers exactly.

Every integer (snapped coordinates, edge functions, top-left biases, bounding
boxes) and every float (screen coordinates, 1/w, depth planes, attribute
planes) is compared bit for bit: the kernels perform the reference's
operations in its order, so nothing but equality is right.  The cases are
those that stress setup: overlapping random soups of both windings,
vertices on a quarter-pixel grid (rint ties, edges through sample centres),
vertices far outside the image (large coefficients), and triangles crossing
the near plane and the guard band (clipped pieces).
"""

from __future__ import annotations

import numpy as np
import pytest

from adsref.pipeline import raster
from conftest import require_drjit

W, H = 96, 64


def _soup(case: str, n: int = 500):
    rng = np.random.default_rng({"soup": 21, "quarter_grid": 22, "far_vertices": 23, "clipped": 24}[case])
    spread = 3000.0 if case == "far_vertices" else 10.0
    X = rng.uniform(-spread, W + spread, 3 * n)
    Y = rng.uniform(-spread, H + spread, 3 * n)
    if case == "quarter_grid":
        X, Y = np.round(X * 4) / 4, np.round(Y * 4) / 4
    w = rng.uniform(1.0, 5.0, 3 * n)
    clip = np.stack([(2 * X / W - 1) * w, (1 - 2 * Y / H) * w, rng.uniform(-0.9, 0.9, 3 * n) * w, w], axis=1)
    if case == "clipped":  # a third of the vertices behind the near plane, some beyond the guard band
        behind = rng.random(3 * n) < 0.3
        clip[behind, 2] = -1.5 * clip[behind, 3]
        clip[rng.random(3 * n) < 0.1, 0] *= 40.0
    return clip, w, np.arange(3 * n).reshape(n, 3)


def _both(case, cull_back, perspective):
    from adsref.backends import drjit_setup

    require_drjit()
    clip, depth, faces = _soup(case)
    return (raster.setup(clip, depth, faces, W, H, cull_back, perspective),
            drjit_setup.setup(clip, depth, faces, W, H, cull_back, perspective), faces)


@pytest.mark.parametrize("case", ["soup", "quarter_grid", "far_vertices", "clipped"])
@pytest.mark.parametrize("cull_back", [False, True])
def test_drjit_setup_is_the_numpy_setup(case, cull_back):
    """Same triangles in the same order, with identical integers and floats (array_equal: bit for bit)."""
    want, got, _ = _both(case, cull_back, perspective=True)
    assert len(want) > 100 and len(got) == len(want)
    assert got.n_direct == want.n_direct
    if case == "clipped":
        assert len(want) - want.n_direct > 50                 # the clipper's pieces are part of the comparison
    for name in ("parent", "back", "X", "Y", "Xf", "Yf", "q", "z", "piece_bary", "piece_w"):
        np.testing.assert_array_equal(getattr(got, name), getattr(want, name), err_msg=name)
    for name in ("i0", "i1", "j0", "j1", "A", "B", "C", "T", "dplane"):
        np.testing.assert_array_equal(getattr(got.prep, name), getattr(want.prep, name), err_msg=name)
    np.testing.assert_array_equal(got.prep.edge_table(), want.prep.edge_table())
    for a, b in zip(raster.plane_origin(got), raster.plane_origin(want)):   # the kernel's own, numpy's from X, Y
        np.testing.assert_array_equal(a, b)


@pytest.mark.parametrize("case", ["soup", "clipped"])
@pytest.mark.parametrize("perspective,screen_space", [(True, False), (False, True), (False, False)])
def test_drjit_attribute_planes_are_the_numpy_planes(case, perspective, screen_space):
    """The attribute planes of per-vertex values, with back faces taking their own values and clipped pieces their
    parents', perspective-correct and in screen space, and the view depth: identical float32 planes."""
    from types import SimpleNamespace

    from adsref.backends import drjit_setup
    from adsref.pipeline import attributes

    want, got, faces = _both(case, cull_back=False, perspective=True)
    geo = SimpleNamespace(faces=faces)
    rng = np.random.default_rng(5)
    V = faces.max() + 1
    normals = rng.normal(size=(V, 3))
    colour = rng.uniform(0, 1, (V, 2))
    turn = np.linalg.qr(rng.normal(size=(3, 3)))[0]           # normals into a camera frame, turned by the backend
    blocks = [(normals, -normals), (None, None), (colour, None),
              (attributes.Rotated(normals, turn), attributes.Rotated(normals, -turn))]
    assert want.back.any() and not want.back.all()
    a = attributes.vertex_planes(want, geo, blocks, perspective, screen_space)
    b = drjit_setup.vertex_planes(got, geo, blocks, perspective, screen_space)
    assert a.shape == (len(want), 3 + 1 + 2 + 3 + 1, 3) and b.dtype == np.float32
    np.testing.assert_array_equal(b, a)
    for dtype in (np.float64,):   # the float64 planes of the precise samples (pipeline/precision.py)
        a = attributes.vertex_planes(want, geo, blocks, perspective, screen_space, dtype)
        b = drjit_setup.vertex_planes(got, geo, blocks, perspective, screen_space, dtype)
        assert b.dtype == np.float64
        np.testing.assert_array_equal(b, a)


@pytest.mark.parametrize("case", ["soup", "clipped"])
@pytest.mark.parametrize("two_sided", [False, True])
def test_drjit_face_normals_are_the_numpy_face_normals(case, two_sided):
    """Each raster triangle's own normal in the camera's frame (its parent face's, turned in float64, negated on back
    faces of a two-sided scene), in float64 and rounded to float32: identical floats."""
    from types import SimpleNamespace

    from adsref.backends import drjit_setup
    from adsref.pipeline import attributes

    want, got, faces = _both(case, cull_back=False, perspective=True)
    rng = np.random.default_rng(6)
    fn = rng.normal(size=(len(faces), 3))
    geo = SimpleNamespace(faces=faces, face_normals=fn / np.linalg.norm(fn, axis=1, keepdims=True))
    turn = np.linalg.qr(rng.normal(size=(3, 3)))[0]
    assert want.back.any() and got.normal_builder is drjit_setup.face_normals
    for dtype in (np.float64, np.float32):
        a = attributes.face_normals(want, geo, turn, two_sided, dtype)
        b = drjit_setup.face_normals(got, geo, turn, two_sided, dtype)
        assert a.shape == (len(want), 3) and a.dtype == b.dtype == dtype
        np.testing.assert_array_equal(b, a)
    flipped = attributes.face_normals(want, geo, turn, True)[want.back]   # by hand: M n, negated on back faces
    np.testing.assert_allclose(flipped, -(geo.face_normals[want.parent[want.back]] @ turn.T), rtol=1e-12)


def test_rasterized_images_agree():
    """The visibility buffers of both setups, through the same rasterizer, are identical (the spans' integers
    come only from the setup's)."""
    want, got, _ = _both("soup", cull_back=False, perspective=True)
    np.testing.assert_array_equal(raster.rasterize(got, W, H), raster.rasterize(want, W, H))
    assert (raster.rasterize(want, W, H) >= 0).mean() > 0.5


def test_empty_and_all_culled():
    """No triangles, and triangles all outside the view: empty results from both, of the same shapes."""
    from adsref.backends import drjit_setup

    require_drjit()
    # beyond the guard band (x <= 16 w): rejected without clipping
    clip = np.array([[0.0, 0.0, 0.0, 1.0], [0.5, 0.0, 0.0, 1.0], [0.0, 0.5, 0.0, 1.0]]) + [40.0, 0, 0, 0]
    faces = np.array([[0, 1, 2]])
    for f in (faces, faces[:0]):
        a = raster.setup(clip, np.ones(3), f, W, H, False, True)
        b = drjit_setup.setup(clip, np.ones(3), f, W, H, False, True)
        assert len(a) == len(b) == 0
        assert b.prep.edge_table().shape == (0, 3, 4)
        assert (raster.rasterize(b, W, H) == -1).all()
    clip, depth = drjit_setup.transform(np.zeros((0, 3)), None)   # no vertices: no kernel at all
    assert clip.shape == (0, 4) and depth.shape == (0,)


def test_drjit_transform_is_the_numpy_transform():
    """World vertices to clip coordinates and view depths: identical floats from both backends, and equal to the
    matrix product ``proj view (x, y, z, 1)`` to rounding (the definition, cameras.py)."""
    from adsref.backends import drjit_setup
    from adsref.pipeline.cameras import camera_frame
    from adsref.scene.model import Camera

    require_drjit()
    rng = np.random.default_rng(3)
    vertices = rng.normal(size=(5000, 3)) * 3
    frame = camera_frame(Camera(position=(1.0, 2.0, 9.0), target=(0.2, -0.1, 0.0), up=(0.0, 1.0, 0.0), fov=50.0),
                         W, H, (np.zeros(3), 6.0))
    clip, depth = raster.transform(vertices, frame)
    clip_d, depth_d = drjit_setup.transform(vertices, frame)
    np.testing.assert_array_equal(clip_d, clip)
    np.testing.assert_array_equal(depth_d, depth)
    hom = np.c_[vertices, np.ones(len(vertices))]
    np.testing.assert_allclose(clip, hom @ frame.view_proj.T, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(depth, -(hom @ frame.view[2]), rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("case", ["soup", "quarter_grid", "far_vertices", "clipped"])
@pytest.mark.parametrize("perspective", [True, False])
def test_drjit_visibility_buffer_is_the_span_buffer(case, perspective, monkeypatch):
    """The drjit rasterizer (spans, fragments, atomic z-test) against the numpy span buffer: identical visibility
    buffers over the whole image and in bands, on overlapping soups of random depths (many contested pixels)."""
    from adsref.backends.drjit_phong import drjit_llvm
    from adsref.backends.drjit_raster import SpanKernel

    from adsref.backends import drjit_raster

    want, got, _ = _both(case, cull_back=False, perspective=perspective)
    kernel = SpanKernel(got.prep, drjit_llvm()[0])
    full = raster.rasterize(want, W, H)
    assert (full >= 0).mean() > 0.3
    assert all(full[r1 - 1, -1] >= 0 for r1 in (17, 40, H))   # a span ends at each band's last pixel (no end mark)
    # per-pixel z-test; long spans as runs (SpanKernel._runs) with 32-bit sums (16-bit halves), and with the 64-bit
    # sums of more than PACKED_TRIANGLES triangles
    for run_length, packed in ((1 << 30, None), (0, None), (0, 0)):
        monkeypatch.setattr(drjit_raster, "RUN_LENGTH", run_length)
        if packed is not None:
            monkeypatch.setattr(drjit_raster, "PACKED_TRIANGLES", packed)
        np.testing.assert_array_equal(raster.rasterize_spans(got, W, H, with_spans=False, solver=kernel)[0], full)
        for rows in ((0, 17), (17, 40), (40, H)):
            np.testing.assert_array_equal(kernel.visibility(*rows, W, perspective).reshape(-1, W),
                                          full[rows[0]:rows[1]])


def test_auto_first_render_of_a_large_mesh_starts_the_kernels():
    """In a fresh process, ``auto`` weighs drjit's start-up (0.3 s) against what the kernels save: a 64 x 48
    image of a 20-triangle mesh saves far less (numpy setup and shading), but 2M triangles save
    2M x 200 ns = 0.4 s of setup (the constant measured by comparisons/bench_raster.py), so the setup and the
    shading both go to drjit even for a small image."""
    import subprocess
    import sys

    require_drjit()
    code = ("import adsref\nfrom adsref.backends.select import decide, one_shot_note\n"
            "s = adsref.scene_from_dict({'render': {'width': 64, 'height': 48}, 'objects': [{'mesh': 'sphere'}]})\n"
            "small, large = one_shot_note(s, 20), one_shot_note(s, 2_000_000)\n"
            "print(small is None, large is None)\n"
            "print(decide(None, s, 20).setup.__name__, decide(None, s, 2_000_000).setup.__name__)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.splitlines()
    assert out == ["False True", "adsref.pipeline.raster adsref.backends.drjit_setup"]


def _small_scene():
    """A sphere, a box and a floor that runs behind the camera (so the near plane clips some of it)."""
    import adsref

    return adsref.scene_from_dict({
        "render": {"width": 40, "height": 30, "cull": "none"},
        "camera": {"position": [0, 0.5, 4], "target": [0, 0, 0]},
        "objects": [{"mesh": "sphere", "radius": 0.8, "translate": [-0.7, 0, 0]},
                    {"mesh": "box", "size": 1.0, "translate": [0.8, 0, 0]},
                    {"mesh": "plane", "size": 40, "translate": [0, -1, 0]}],
        "lights": [{"type": "point", "position": [1, 2, 3], "color": [5, 5, 5]}]})


def test_triangles_are_frozen_and_both_setups_build_the_same_record():
    """``Triangles`` is a frozen record: assigning a field raises ``FrozenInstanceError`` (each stage returns a new
    record, e.g. :meth:`without_vertices`, leaving the one it was given as it was).  The render's setup of one small
    scene on numpy (:mod:`adsref.pipeline.raster`) and on drjit (:mod:`adsref.backends.drjit_setup`) gives records
    with equal arrays; the expected values are the numpy reference's own, computed independently of drjit."""
    import dataclasses

    from adsref.backends import drjit_setup
    from adsref.geometry.world import cached_geometry
    from adsref.pipeline.render import setup

    scene = _small_scene()
    geo = cached_geometry(scene)
    _, want = setup(scene, geo, raster)
    assert len(want) > 100 and len(want) > want.n_direct        # clipped pieces are part of the record
    with pytest.raises(dataclasses.FrozenInstanceError):
        want.prep = None
    with pytest.raises(dataclasses.FrozenInstanceError):
        want.n_direct = 0
    bare = want.without_vertices()
    assert bare.X is None and bare.lam is None and bare.prep is want.prep
    assert want.X is not None and want.lam is not None          # the setup's record is unchanged
    require_drjit()
    _, got = setup(scene, geo, drjit_setup)
    assert got.n_direct == want.n_direct and got.plane_builder is drjit_setup.vertex_planes
    for name in ("parent", "back", "X", "Y", "Xf", "Yf", "q", "z", "piece_bary", "piece_w"):
        np.testing.assert_array_equal(getattr(got, name), getattr(want, name), err_msg=name)
    for name in ("i0", "i1", "j0", "j1", "A", "B", "C", "T", "dplane"):
        np.testing.assert_array_equal(getattr(got.prep, name), getattr(want.prep, name), err_msg=name)


def test_stages_hands_back_triangles_without_edges_and_frees_them():
    """``RasterPrep`` is frozen (assigning a field raises ``FrozenInstanceError``).  Where the drjit span kernel
    rasterizes, :func:`adsref.backends.select.stages` hands back the triangles with ``prep.without_edges()``
    and leaves the record it was given unchanged; once the caller drops that record, the edge functions are
    freed: a weak reference to the setup's edge table (Python's own bookkeeping, no adsref code) dies, so
    neither the kernel nor the backend record keeps them (the context, which the kernel's inputs hold, takes
    the new record, as in :func:`adsref.pipeline.render.render`)."""
    import dataclasses
    import gc
    import weakref

    from adsref.backends import select
    from adsref.geometry.world import cached_geometry
    from adsref.pipeline.render import setup
    from adsref.shaders.context import ShadingContext
    from adsref.shaders.modes import shader_for

    scene = _small_scene()
    geo = cached_geometry(scene)
    _, tris = setup(scene, geo, raster)
    with pytest.raises(dataclasses.FrozenInstanceError):
        tris.prep.A = None
    require_drjit()
    plan = select.decide("drjit", scene, len(geo.faces))
    frame, tris = setup(scene, geo, plan.setup)
    ctx = ShadingContext.of(scene, geo, frame, tris, plan.depth)
    given = tris.prep
    edges = weakref.ref(given.table if given.table is not None else given.A)
    chosen, bands = select.stages(plan, ctx, shader_for(ctx), tris, scene.render.height * scene.render.ssaa)
    assert chosen.span_solver is not None and bands is not tris
    assert bands.prep.A is None and bands.prep.table is None and bands.prep.i0 is given.i0
    assert given.A is not None and tris.prep is given                # the record handed in is unchanged
    ctx.tris = bands           # as render() does: the context (which the kernel's inputs hold) takes the new record
    del tris, given
    gc.collect()
    assert edges() is None
