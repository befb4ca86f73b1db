"""Rasterization: fill rule, near-plane clipping, culling, SSAA and the pixel-centre convention."""

from __future__ import annotations

import numpy as np
import pytest

import adsref
from adsref.pipeline.raster import rasterize, setup_triangles
from adsref.testing.analytic import ads_reference, camera_rays, hit_plane_y0


def masks_for(triangles_px, W, H):
    """Coverage of each triangle (pixel coordinates, y down) rasterized on its own, and of all together."""
    tri = np.asarray(triangles_px, dtype=np.float64)
    n = len(tri)
    X, Y = tri[..., 0].ravel(), tri[..., 1].ravel()
    clip = np.stack([2 * X / W - 1, 1 - 2 * Y / H, np.zeros_like(X), np.ones_like(X)], axis=1)
    faces = np.arange(3 * n).reshape(n, 3)
    alone = []
    for t in range(n):
        tris = setup_triangles(clip, np.ones(len(X)), faces[t:t + 1], W, H, cull_back=False, perspective=False)
        alone.append(rasterize(tris, W, H) >= 0)
    tris = setup_triangles(clip, np.ones(len(X)), faces, W, H, cull_back=False, perspective=False)
    return np.array(alone), rasterize(tris, W, H)


def test_shared_diagonal_rectangle_exact_count():
    """Rectangle with corners on pixel centres (2.5, 3.5)-(10.5, 9.5), split along a diagonal through centres.

    Top-left rule: left and top edges are in, right and bottom edges out, so
    columns 2..9 and rows 3..8 are covered: 8 x 6 = 48 pixels, each exactly once.
    """
    a, b, c, d = (2.5, 3.5), (10.5, 3.5), (10.5, 9.5), (2.5, 9.5)
    alone, _ = masks_for([[a, d, c], [a, c, b]], 16, 12)
    count = alone.sum(axis=0)
    expected = np.zeros((12, 16), int)
    expected[3:9, 2:10] = 1
    np.testing.assert_array_equal(count, expected)
    assert alone[0].sum() + alone[1].sum() == 48


def test_fan_around_pixel_centre_no_gaps_no_overlaps():
    """A convex 12-gon fanned around a vertex on a pixel centre: every centre inside is covered exactly once."""
    W = H = 40
    c = np.array([20.5, 19.5])
    ang = np.linspace(0, 2 * np.pi, 13)[:-1] + 0.1
    ring = c + 15 * np.stack([np.cos(ang), np.sin(ang)], 1)
    ring = np.round(ring * 2) / 2 + 0.5 * ((np.arange(12) % 2) == 0)[:, None]  # many vertices on centres
    tris = [[c, ring[k], ring[(k + 1) % 12]] for k in range(12)]
    alone, _ = masks_for(tris, W, H)
    count = alone.sum(axis=0)
    assert count.max() == 1
    j, i = np.meshgrid(np.arange(W) + 0.5, np.arange(H) + 0.5)
    p = np.stack([j, i], -1)
    inside = np.ones((H, W), bool)
    for k in range(12):  # strictly inside every edge half-plane of the (convex) ring, with a margin
        e0, e1 = ring[k], ring[(k + 1) % 12]
        cr = (e1[0] - e0[0]) * (p[..., 1] - e0[1]) - (e1[1] - e0[1]) * (p[..., 0] - e0[0])
        sgn = np.sign((e1[0] - e0[0]) * (c[1] - e0[1]) - (e1[1] - e0[1]) * (c[0] - e0[0]))
        inside &= cr * sgn > 1e-6
    assert np.all(count[inside] == 1)


def _edge_values(tri, p):
    """Float edge functions of a triangle at points p, oriented positive inside."""
    (ax, ay), (bx, by), (cx, cy) = tri
    area = (bx - ax) * (cy - ay) - (cx - ax) * (by - ay)
    out = []
    for (x0, y0), (x1, y1) in (((ax, ay), (bx, by)), ((bx, by), (cx, cy)), ((cx, cy), (ax, ay))):
        out.append(np.sign(area) * ((x1 - x0) * (p[..., 1] - y0) - (y1 - y0) * (p[..., 0] - x0)))
    return np.stack(out)


def test_random_shared_edges_watertight():
    """300 random triangle pairs sharing an edge, vertices on a quarter-pixel grid (many centres on edges).

    Centres strictly inside a triangle are covered by it, centres strictly
    outside are not, and centres on the shared edge belong to exactly one.
    """
    rng = np.random.default_rng(1)
    W = H = 24
    j, i = np.meshgrid(np.arange(W) + 0.5, np.arange(H) + 0.5)
    p = np.stack([j, i], -1)
    for _ in range(300):
        P, Q, R, S = np.round(rng.uniform(0, 24, (4, 2)) * 4) / 4
        side = lambda X: (Q[0] - P[0]) * (X[1] - P[1]) - (Q[1] - P[1]) * (X[0] - P[0])
        if side(R) == 0 or side(S) == 0:
            continue
        if np.sign(side(R)) == np.sign(side(S)):
            S = P + Q - S  # reflect through the edge midpoint: the other side
            if side(S) == 0:
                continue
        t1, t2 = [P, Q, R], [Q, P, S]
        alone, _ = masks_for([t1, t2], W, H)
        assert not np.any(alone[0] & alone[1])
        for k, tri in enumerate((t1, t2)):
            e = _edge_values(tri, p)
            assert np.all(alone[k][np.all(e > 1e-9, axis=0)])
            assert not np.any(alone[k][np.any(e < -1e-9, axis=0)])
        on_shared = np.abs(side(np.moveaxis(p, -1, 0))) < 1e-12
        inner = on_shared & np.all(_edge_values(t1, p)[1:] > 1e-9, axis=0) & np.all(_edge_values(t2, p)[1:] > 1e-9, axis=0)
        assert np.all(alone[0][inner] ^ alone[1][inner])


def _plane_scene(extra_objects=None, camera=None, cull="back", lights=None, ssaa=1, W=80, H=60):
    return adsref.scene_from_dict({
        "render": {"width": W, "height": H, "shading": "phong", "cull": cull, "ssaa": ssaa},
        "camera": camera or {"position": [0, 2, 4], "target": [0, 0, 0], "fov": 50},
        "objects": extra_objects or [{"mesh": "plane", "size": 4, "material": {"diffuse": [0.8, 0.6, 0.4]}}],
        "lights": lights or [{"type": "point", "position": [0.3, 1.5, 0.5], "color": [1, 1, 1]}],
    })


def test_near_plane_clipping_triangle_half_behind_camera():
    """A ground triangle with one vertex far behind the camera: clipped, and every pixel still exact."""
    verts = np.array([[-6.0, 0, -10.0], [0.0, 0, 30.0], [6.0, 0, -10.0]])  # CCW from +y; (0,0,30) is behind the eye
    mesh = adsref.MeshData(vertices=verts, faces=np.array([[0, 1, 2]]))
    cam = {"position": [0, 2, 4], "target": [0, 0, 0], "fov": 60}
    light = [{"type": "point", "position": [0.3, 1.5, 0.5], "color": [1, 1, 1]}]
    scene = adsref.Scene(
        render=adsref.RenderSettings(width=80, height=60),
        camera=adsref.Camera(position=(0, 2, 4), target=(0, 0, 0), fov=60),
        objects=(adsref.SceneObject(mesh=mesh, material=adsref.Material(diffuse=(0.8, 0.6, 0.4))),),
        lights=(adsref.PointLight(position=(0.3, 1.5, 0.5)),))
    res = adsref.render(scene)
    assert res.stats["clipped_pieces"] > 0
    o, d = camera_rays(cam["position"], cam["target"], [0, 1, 0], cam["fov"], 80, 60)
    P, t = hit_plane_y0(o, d)
    # inside the triangle (xz): left of both slanted edges and in front of z = -10
    x, z = P[..., 0], P[..., 2]
    e1 = (x + 6) * 40 - (z + 10) * 6      # edge (-6,-10) -> (0,30), >0 on the inside
    e2 = (6 - x) * 40 - (z + 10) * 6      # edge (6,-10) -> (0,30)
    inside = (t > 0) & (e1 > 0) & (e2 > 0) & (z > -10)
    margin = (t > 0) & (e1 > 2) & (e2 > 2) & (z > -9.9)
    assert not np.any(res.mask & ~inside), "pixels drawn outside the triangle"
    assert np.all(res.mask[margin]), "pixels missing inside the triangle"
    flat = P[margin]
    _, dif, _ = ads_reference(flat, np.tile([0, 1.0, 0], (len(flat), 1)), cam["position"], [1, 1, 1],
                              [0.8, 0.6, 0.4], [0, 0, 0], 1, [0, 0, 0], light)
    np.testing.assert_allclose(res.rgb[margin], dif, rtol=1e-4, atol=1e-7)


def test_triangle_wholly_behind_camera_draws_nothing():
    mesh = adsref.MeshData(vertices=np.array([[-1.0, 0, 6], [0, 0, 8], [1.0, 0, 6]]), faces=np.array([[0, 1, 2]]))
    scene = adsref.Scene(camera=adsref.Camera(position=(0, 2, 4), target=(0, 0, 0)),
                         objects=(adsref.SceneObject(mesh=mesh),), render=adsref.RenderSettings(cull="none"))
    res = adsref.render(scene)
    assert not res.mask.any() and np.all(np.isfinite(res.rgb))


def test_back_faces_culled_or_lit_two_sided():
    """A plane seen from below: culled by default; with cull = "none" lit with the flipped normal (0, -1, 0)."""
    cam = {"position": [0.2, -2, 3], "target": [0, 0, 0], "fov": 50}
    light = [{"type": "point", "position": [0.3, -1.0, 0.5], "color": [1, 1, 1]}]
    assert not adsref.render(_plane_scene(camera=cam, lights=light)).mask.any()
    res = adsref.render(_plane_scene(camera=cam, lights=light, cull="none"))
    o, d = camera_rays(cam["position"], cam["target"], [0, 1, 0], cam["fov"], 80, 60)
    P, t = hit_plane_y0(o, d)
    inside = (t > 0) & (np.abs(P[..., 0]) < 1.9) & (np.abs(P[..., 2]) < 1.9)
    flat = P[inside]
    _, dif, _ = ads_reference(flat, np.tile([0, -1.0, 0], (len(flat), 1)), cam["position"], [1, 1, 1],
                              [0.8, 0.6, 0.4], [0, 0, 0], 1, [0, 0, 0], light)
    assert inside.sum() > 500
    np.testing.assert_allclose(res.rgb[inside], dif, rtol=1e-4, atol=1e-7)


def test_ssaa_is_box_filter_of_supersampled_render():
    """ssaa = 3 equals the 3 x 3 block means of the same scene rendered at 3x the size (SPEC section 3)."""
    lo = adsref.render(_plane_scene(ssaa=3, W=40, H=30))
    hi = adsref.render(_plane_scene(ssaa=1, W=120, H=90))
    blocks = hi.rgb.astype(np.float64).reshape(30, 3, 40, 3, 3).mean(axis=(1, 3))
    np.testing.assert_allclose(lo.rgb, blocks, rtol=1e-5, atol=1e-7)


@pytest.mark.parametrize("k,expected", [(1, 1.0), (2, 0.5), (4, 0.5), (5, 0.6)])
def test_ssaa_sample_positions(k, expected):
    """A vertical left edge at pixel x = 1.5 (the middle of column 1), the quad to its right.

    Samples of column 1 sit at 1 + (s + 0.5)/k: k = 1 puts the one centre on
    the edge (a left edge is in: covered); k = 2 gives 1.25, 1.75 (one in);
    k = 4 gives 1.125, 1.375, 1.625, 1.875 (two in); k = 5 gives 1.1, 1.3, 1.5
    (on the edge: in), 1.7, 1.9 (three in).
    """
    # orthographic view of the plane y = 0 from above, 4 x 2 pixels spanning x in [-2, 2]
    quad = adsref.MeshData(vertices=np.array([[-0.5, 0, -5.0], [-0.5, 0, 5.0], [5.0, 0, -5.0], [5.0, 0, 5.0]]),
                           faces=np.array([[0, 1, 2], [2, 1, 3]]))
    scene = adsref.Scene(
        render=adsref.RenderSettings(width=4, height=2, ssaa=k, shading="none"),
        camera=adsref.Camera(type="orthographic", position=(0, 5, 0), target=(0, 0, 0), up=(0, 0, -1), height=2.0),
        objects=(adsref.SceneObject(mesh=quad),))
    res = adsref.render(scene)
    # x = -0.5 is pixel x = (x_ndc + 1) W / 2 with x_ndc = -0.5 / 2: X = 0.75 * 2 = 1.5 -> column 1 is split
    np.testing.assert_allclose(res.coverage[:, 1], expected)
    np.testing.assert_allclose(res.coverage[:, 0], 0.0)
    np.testing.assert_allclose(res.coverage[:, 2:], 1.0)


def test_mirroring_transform_keeps_front_faces():
    scene = _plane_scene(extra_objects=[{"mesh": "plane", "size": 4, "scale": [-1, 1, 1]}])
    assert adsref.render(scene).mask.sum() > 1000


def test_visible_spans_tile_the_visibility_buffer_exactly():
    """The span buffer's visible spans, decoded, are the visibility buffer itself (every covered pixel once, with
    its triangle), on a soup of 300 random, heavily overlapping triangles (two-sided, random depths), so most
    pixels go through the clusters' z-buffer; and the z-buffer agrees with a per-pixel brute-force depth test."""
    from adsref.pipeline.raster import rasterize_spans

    rng = np.random.default_rng(7)
    W, H, n = 96, 64, 300
    X = rng.uniform(-10, W + 10, 3 * n)
    Y = rng.uniform(-10, H + 10, 3 * n)
    tri_w = np.repeat(rng.uniform(1.0, 5.0, n), 3)            # one depth per triangle: flat in depth
    clip = np.stack([(2 * X / W - 1) * tri_w, (1 - 2 * Y / H) * tri_w, np.zeros_like(X), tri_w], axis=1)
    faces = np.arange(3 * n).reshape(n, 3)
    tris = setup_triangles(clip, tri_w, faces, W, H, cull_back=False, perspective=True)
    vis, spans = rasterize_spans(tris, W, H)
    decoded = np.full(W * H, -1)
    for t, b, ln in zip(spans.tri, spans.begin, spans.length):  # test-side loop: the reference, not the renderer
        assert (decoded[b:b + ln] == -1).all(), "spans overlap"
        decoded[b:b + ln] = t
    np.testing.assert_array_equal(decoded.reshape(H, W), vis)
    # brute force: each original triangle alone, nearest (largest 1/w) wins (depths are distinct: no ties)
    best = np.full((H, W), -1)
    best_q = np.zeros((H, W))
    for j in range(n):
        one = setup_triangles(clip, tri_w, faces[j:j + 1], W, H, cull_back=False, perspective=True)
        cov = rasterize(one, W, H) >= 0
        win = cov & (1.0 / tri_w[3 * j] > best_q)
        best[win], best_q[win] = j, 1.0 / tri_w[3 * j]
    np.testing.assert_array_equal(np.where(vis >= 0, tris.parent[vis], -1), best)


@pytest.mark.parametrize("case", ["soup", "quarter_grid", "far_vertices"])
def test_drjit_span_solver_gives_the_numpy_spans(case):
    """The drjit span solver (float64 quotient, one exact integer correction) against the numpy solver's exact
    integer floor division: identical spans and visibility buffers on overlapping random triangles, on vertices
    on a quarter-pixel grid (many pixel centres exactly on edges: zero remainders) and on vertices far outside
    the image (large edge coefficients)."""
    from adsref.backends.drjit_phong import drjit_llvm
    from adsref.backends.drjit_raster import SpanKernel
    from adsref.pipeline.raster import _spans, prepare_raster, rasterize_spans
    from conftest import require_drjit

    require_drjit()
    dr, _ = drjit_llvm()
    rng = np.random.default_rng({"soup": 11, "quarter_grid": 12, "far_vertices": 13}[case])
    W, H, n = 96, 64, 400
    spread = 3000.0 if case == "far_vertices" else 10.0
    X = rng.uniform(-spread, W + spread, 3 * n)
    Y = rng.uniform(-spread, H + spread, 3 * n)
    if case == "quarter_grid":
        X, Y = np.round(X * 4) / 4, np.round(Y * 4) / 4
    w = np.repeat(rng.uniform(1.0, 5.0, n), 3)
    clip = np.stack([(2 * X / W - 1) * w, (1 - 2 * Y / H) * w, np.zeros_like(X), w], axis=1)
    tris = setup_triangles(clip, w, np.arange(3 * n).reshape(n, 3), W, H, cull_back=False, perspective=True)
    p = prepare_raster(tris, W, H)
    assert SpanKernel.fits(p, H)
    kernel = SpanKernel(p, dr)
    live = np.flatnonzero(p.i1 >= p.i0)
    nr = (p.i1 - p.i0 + 1)[live]
    want = _spans(live, nr, p.i0[live], p, 0, W)
    got = kernel.spans(live, nr, p.i0[live], 0, W)
    assert len(want[0]) > 1000
    for a, b in zip(want, got):
        np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(rasterize_spans(tris, W, H, solver=kernel)[0], rasterize(tris, W, H))


def test_drjit_span_solver_with_no_span_at_all():
    """A thin sliver from (2, 5) to (14, 6) and (14, 6.02): its bounding box holds the centre row y = 5.5, where
    it spans x in [7.88, 8.0], between the centres 7.5 and 8.5.  One (triangle, row) pair, an empty span: both
    solvers give no span and an empty image."""
    from adsref.backends.drjit_phong import drjit_llvm
    from adsref.backends.drjit_raster import SpanKernel
    from adsref.pipeline.raster import _spans, prepare_raster, rasterize_spans
    from conftest import require_drjit

    require_drjit()
    W = H = 16
    X = np.array([2.0, 14.0, 14.0])
    Y = np.array([5.0, 6.0, 6.02])
    clip = np.stack([2 * X / W - 1, 1 - 2 * Y / H, np.zeros_like(X), np.ones_like(X)], axis=1)
    tris = setup_triangles(clip, np.ones(3), np.arange(3).reshape(1, 3), W, H, cull_back=False, perspective=False)
    p = prepare_raster(tris, W, H)
    assert p.i0[0] == p.i1[0] == 5                           # one row in the box
    kernel = SpanKernel(p, drjit_llvm()[0])
    for spans in (_spans(np.array([0]), np.array([1]), p.i0, p, 0, W), kernel.spans(np.array([0]), np.array([1]),
                                                                                       p.i0, 0, W)):
        assert all(len(a) == 0 for a in spans)
    vis, _ = rasterize_spans(tris, W, H, solver=kernel)
    assert (vis == -1).all() and (rasterize(tris, W, H) == -1).all()


@pytest.mark.parametrize("bound", [None, 1 << 24])
def test_drjit_floor_divide_is_numpy_floor_divide(bound):
    """``floor_divide`` (a floating-point quotient and one correction by the exact remainder) against numpy's integer
    ``//`` on every divisor 1..4096 (powers of two, 3, 7, image widths) and numerators across 0..2^24 - 1, the
    extremes and the exact multiples and their neighbours included (where a rounded quotient lands on the wrong
    side of an integer); ``bound = 2^24`` takes the float32 quotient, None the float64 one, the same integers."""
    from adsref.backends.drjit_phong import drjit_llvm
    from adsref.backends.drjit_raster import floor_divide
    from conftest import require_drjit

    require_drjit()
    dr, _ = drjit_llvm()
    import drjit.llvm as L

    rng = np.random.default_rng(5)
    den = np.repeat(np.arange(1, 4097), 64)
    num = rng.integers(0, 1 << 24, len(den))
    multiple = (num // den) * den
    num = np.concatenate([num, multiple, np.maximum(multiple - 1, 0), np.minimum(multiple + 1, (1 << 24) - 1),
                          np.full(4096, (1 << 24) - 1), np.zeros(4096, np.int64)])
    den = np.concatenate([den, den, den, den, np.arange(1, 4097), np.arange(1, 4097)])
    got = floor_divide(dr, L.Int32(num.astype(np.int32)), L.Int32(den.astype(np.int32)), bound)
    np.testing.assert_array_equal(got.numpy(), num // den)
