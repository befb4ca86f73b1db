"""Shadow maps' depth images: the drjit coverage kernel against numpy's rasterizer, the depths evaluated on demand
against closed forms, and the cube map's one-pass lookup against a lookup per face.

- Coverage: :func:`adsref.backends.drjit_depth.coverage` and :func:`adsref.shadows.maps.coverage` must give the
  same visibility buffer (raster triangle per texel), bit for bit, on overlapping random triangles and on an
  icosphere over a plane (front and back faces overlapping: every overlap z-tested; the plane's long spans written
  as runs, the sphere's short ones z-tested over them).
- Depth: a light at height ``h`` over the plane ``y = 0`` sees it, in the cube's -y face, at the radial distance
  ``h / cos(angle)`` along each texel centre's ray ``(sx, sy, 1)`` in the face's basis: ``h sqrt(sx^2 + sy^2 + 1)``;
  a directional light straight down, at the distance along its axis from the map's eye plane to ``y = 0``.
- Lookups: the depth cache (evaluated where a lookup asks, kept) must give the same visibility as the whole
  image evaluated first; the cube's lookup of all points at once (each point's face axes gathered) the same as
  :func:`adsref.shadows.maps.lookup` of each face's map on the points that fall in it (the per-face reference).
"""

from __future__ import annotations

import numpy as np
import pytest

from adsref.pipeline.cameras import image_plane_maps
from adsref.scene.model import Camera, DirectionalLight, PointLight, ShadowMapSettings, SpotLight
from adsref.backends import select as S
from adsref.shadows import maps as M


def sphere_over_plane(subdivisions: int = 3):
    """An icosphere of radius 1 at (0, 1.2, 0) over the two-triangle square [-4, 4]^2 at y = 0 (float64)."""
    import trimesh

    s = trimesh.creation.icosphere(subdivisions=subdivisions, radius=1.0)
    V = np.concatenate([np.array([[-4, 0, -4], [4, 0, -4], [4, 0, 4], [-4, 0, 4]], float),
                        np.asarray(s.vertices) + [0.0, 1.2, 0.0]])
    F = np.concatenate([np.array([[0, 2, 1], [0, 3, 2]]), np.asarray(s.faces) + 4])
    return V, F


def bounds_of(V):
    return (V.min(0) + V.max(0)) / 2, float(np.linalg.norm(V.max(0) - V.min(0)) / 2)


def drjit_or_skip():
    from conftest import require_drjit
    from adsref.backends.drjit_phong import drjit_llvm

    require_drjit()
    return drjit_llvm()[0]


@pytest.mark.parametrize("light", ["point", "spot", "directional"])
def test_drjit_coverage_is_numpy_coverage(light, monkeypatch):
    """Every face of a point light's cube (three hold geometry), a spot light's and a directional light's map of
    the sphere over the plane at 300 texels (not a power of two; two bands with BAND_TEXELS lowered): the drjit
    kernel's visibility buffer is numpy's."""
    from adsref.backends import drjit_depth
    from adsref.backends import drjit_setup
    from adsref.pipeline import raster
    from adsref.pipeline.cameras import camera_frame

    dr = drjit_or_skip()
    monkeypatch.setattr(drjit_depth, "BAND_TEXELS", 300 * 170)
    monkeypatch.setattr(M, "BAND_TEXELS", 300 * 130)
    V, F = sphere_over_plane()
    bounds = bounds_of(V)
    pos = np.array([-1.5, 3.5, 1.0])
    cams = {"point": [Camera(position=tuple(pos), target=tuple(pos + a), up=u, fov=90.0)
                      for a, u in zip(M.CUBE_AXES, M.CUBE_UPS)],
            "spot": [Camera(position=tuple(pos), target=(0.0, 0.0, 0.0), up=(0.0, 1.0, 0.0), fov=70.0)],
            "directional": [M._fitted_orthographic((0.3, -1.0, -0.2), V)]}[light]
    drawn = 0
    for cam in cams:
        frame = camera_frame(cam, 300, 300, bounds)
        clip, view_z = raster.transform(V, frame)
        tris = raster.setup(clip, view_z, F, 300, 300, cull_back=False, perspective=frame.perspective)
        if len(tris) == 0:
            continue
        want = M.coverage(tris, 300)
        d_clip, d_view_z = drjit_setup.transform(V, frame)
        np.testing.assert_array_equal(d_clip, clip)
        d_tris = drjit_setup.setup(d_clip, d_view_z, F, 300, 300, cull_back=False, perspective=frame.perspective)
        np.testing.assert_array_equal(d_tris.parent, tris.parent)
        got = drjit_depth.coverage(dr, d_tris, 300)
        np.testing.assert_array_equal(got, want)
        drawn += int((want >= 0).sum())
    assert drawn > 300 * 300 // 4


@pytest.mark.parametrize("n", [25, 400])
def test_drjit_coverage_of_overlapping_triangles(n, monkeypatch):
    """``n`` random triangles at random depths, overlapping many times over a 97 x 97 map: the same buffer.  With
    spans longer than 8 texels taken as long, 25 triangles give long spans that no other long span overlaps
    (written as runs, z-tested against the short spans' fragments over them) next to long spans that overlap
    (z-tested per fragment); 400 give only the latter."""
    from adsref.backends import drjit_depth
    from adsref.pipeline import raster

    dr = drjit_or_skip()
    monkeypatch.setattr(drjit_depth, "LONG_SPAN", 8)
    free = []
    spans = drjit_depth._free_long_spans
    monkeypatch.setattr(drjit_depth, "_free_long_spans",
                        lambda dr, L, begin, m: free.append((spans(dr, L, begin, m), m)) or free[-1][0])
    rng = np.random.default_rng(7)
    S = 97
    X, Y = rng.uniform(-10, S + 10, 3 * n), rng.uniform(-10, S + 10, 3 * n)
    w = np.repeat(rng.uniform(1.0, 5.0, n), 3)
    clip = np.stack([(2 * X / S - 1) * w, (1 - 2 * Y / S) * w, np.zeros_like(X), w], axis=1)
    tris = raster.setup(clip, w, np.arange(3 * n).reshape(n, 3), S, S, cull_back=False, perspective=True)
    want = M.coverage(tris, S)
    assert len(np.unique(want)) > n // 8                  # many triangles win somewhere: overlaps decided by depth
    np.testing.assert_array_equal(drjit_depth.coverage(dr, tris, S), want)
    runs, m = (np.concatenate([x.numpy() for x in c]) for c in zip(*free))
    long = m > 8
    assert runs.sum() > 0 if n == 25 else runs.sum() == 0
    assert (long & ~runs).sum() > 0 and (~long & (m > 0)).sum() > 0


@pytest.mark.parametrize("backend", ["numpy", "auto"])
def test_depth_of_a_plane_below_a_point_light(backend, monkeypatch):
    """(``auto``: drawn by the drjit kernel.)  A point light at height 2.5 over the plane y = 0 (no sphere): in the -y face, the radial depth of texel
    centre (sx, sy) of the image plane is 2.5 sqrt(sx^2 + sy^2 + 1); the other faces see nothing but their edge
    rows (the plane at 90 degrees), and +y nothing at all (inf)."""
    monkeypatch.setattr(S, "KERNEL_TEXELS", 0)
    V = np.array([[-40, 0, -40], [40, 0, -40], [40, 0, 40], [-40, 0, 40]], float)
    F = np.array([[0, 2, 1], [0, 3, 2]])
    lm = M.LightMaps(PointLight(position=(0.3, 2.5, -0.2), color=(1.0, 1.0, 1.0)), V, F, bounds_of(V), 64,
                     S.depth_drawing(backend))
    down = lm.maps[3]
    assert np.allclose(down.frame.forward, [0, -1, 0])
    (ax, bx), (ay, by) = image_plane_maps(down.frame)
    sx = (np.arange(64) + 0.5) * ax + bx
    sy = (np.arange(64) + 0.5) * ay + by
    want = 2.5 * np.sqrt(sx[None, :] ** 2 + sy[:, None] ** 2 + 1)
    np.testing.assert_allclose(down.depth, want, rtol=1e-6)
    assert np.isinf(lm.maps[2].depth).all()


def test_depth_of_a_plane_under_a_directional_light(monkeypatch):
    """A directional light straight down on the plane y = 0 with a 1 x 1 x 1 box corner at y = 1 in view: the
    fitted orthographic map's eye plane is at height e (its eye's y), so the plane's depth is e and the box
    top's e - 1 (along the axis)."""
    V = np.array([[-4, 0, -4], [4, 0, -4], [4, 0, 4], [-4, 0, 4], [0, 1, 0], [1, 1, 0], [1, 1, 1], [0, 1, 1]],
                 float)
    F = np.array([[0, 2, 1], [0, 3, 2], [4, 6, 5], [4, 7, 6]])
    lm = M.LightMaps(DirectionalLight(direction=(0.0, -1.0, 0.0), color=(1.0, 1.0, 1.0)), V, F, bounds_of(V), 80,
                     S.depth_drawing(None))
    m = lm.maps[0]
    e = m.frame.eye[1]
    d = m.depth
    assert np.isclose(d.max(), e, rtol=1e-6) and np.isclose(d.min(), e - 1, rtol=1e-6)
    assert 0.01 < np.mean(np.isclose(d, e - 1, rtol=1e-6)) < 0.03     # the box top: 1/64 of the 8 x 8 window


@pytest.mark.parametrize("pcf,normal_offset", [(1, 0.0), (3, 0.5), (5, 0.0)])
def test_cube_lookup_is_the_per_face_lookup(pcf, normal_offset):
    """Points on the plane and on the sphere around a point light: the cube's all-points lookup (a fresh cache,
    filled by the lookup) against each face's own ``lookup`` on the points whose largest light-vector component
    picks that face, after the whole images were evaluated (OpenGL's cube-face selection)."""
    V, F = sphere_over_plane()
    rng = np.random.default_rng(3)
    n = 20000
    P = np.stack([rng.uniform(-4, 4, n), np.zeros(n), rng.uniform(-4, 4, n)])
    nrm = np.zeros_like(P)
    nrm[1] = 1
    s = rng.normal(size=(3, n // 4))
    s /= np.linalg.norm(s, axis=0)
    P[:, :n // 4], nrm[:, :n // 4] = s + [[0.0], [1.2], [0.0]], s
    light = PointLight(position=(-1.5, 3.5, 1.0), color=(1.0, 1.0, 1.0))
    l = np.asarray(light.position)[:, None] - P
    l /= np.linalg.norm(l, axis=0)
    st = ShadowMapSettings(size=128, pcf=pcf, bias=0.7, slope_bias=0.7, normal_offset=normal_offset)
    fresh = M.LightMaps(light, V, F, bounds_of(V), 128, S.depth_drawing(None))
    got = fresh.visibility(P, nrm, l, st)
    ref = M.LightMaps(light, V, F, bounds_of(V), 128, S.depth_drawing(None))
    for m in ref.maps:
        m.depth                                            # every texel evaluated before the lookups
    q = P - np.asarray(light.position)[:, None]
    axis = np.argmax(np.abs(q), axis=0)
    face = 2 * axis + (q[axis, np.arange(n)] < 0)
    want = np.ones(n)
    for k in range(6):
        sel = face == k
        want[sel] = M.lookup(ref.maps[k], P[:, sel], nrm[:, sel], l[:, sel], st)
    np.testing.assert_array_equal(got, want)
    assert 0.05 < np.mean(got < 1) < 0.8                   # the sphere's own dark side, its shadow, PCF edges
    again = fresh.visibility(P, nrm, l, st)                # from the cache
    np.testing.assert_array_equal(again, got)


def test_cached_depths_are_the_evaluated_ones():
    """A spot light's map: depths read through the cache after a partial lookup equal a fresh evaluation of
    every texel."""
    V, F = sphere_over_plane()
    light = SpotLight(position=(-1.5, 3.5, 1.0), direction=(0.4, -1.0, -0.3), color=(1.0, 1.0, 1.0), inner=30,
                      outer=40)
    lm = M.LightMaps(light, V, F, bounds_of(V), 96, S.depth_drawing(None))
    m = lm.maps[0]
    some = np.arange(0, 96 * 96, 7)
    first = m.depths(some)
    whole = m.depth.ravel()
    np.testing.assert_array_equal(whole[some], first)
    np.testing.assert_array_equal(whole, m.evaluate(np.arange(96 * 96)))
    assert np.isfinite(whole).mean() > 0.5


@pytest.mark.parametrize("backend", ["numpy", "auto"])
def test_bands_are_drawn_where_lookups_need_them(backend, monkeypatch):
    """Points on a patch of the floor under a point light, bands of 64 rows: the -y face draws only the bands of
    rows their texels fall in (the rest, and the other faces, stay undrawn), and those bands' coverage is the
    whole face's; lookups from four threads at once (the shading threads) on a fresh map give the one-thread
    visibility."""
    from concurrent.futures import ThreadPoolExecutor

    from adsref.pipeline import raster
    from adsref.pipeline.cameras import camera_frame

    monkeypatch.setattr(M, "LAZY_BAND_TEXELS", 512 * 64)          # bands of 64 rows
    monkeypatch.setattr(S, "KERNEL_TEXELS", 0)                     # auto: the drjit kernel, drawing on the threads
    drawing = S.depth_drawing(backend)
    V, F = sphere_over_plane()
    light = PointLight(position=(-1.5, 3.5, 1.0), color=(1.0, 1.0, 1.0))
    rng = np.random.default_rng(5)
    n = 8000
    P = np.stack([rng.uniform(-1.4, -1.0, n), np.zeros(n), rng.uniform(0.2, 0.5, n)])    # right under the light
    nrm = np.zeros_like(P)
    nrm[1] = 1
    l = np.asarray(light.position)[:, None] - P
    l /= np.linalg.norm(l, axis=0)
    st = ShadowMapSettings(size=512, pcf=3)
    lm = M.LightMaps(light, V, F, bounds_of(V), 512, drawing)
    want = lm.visibility(P, nrm, l, st)
    down = lm.maps[3]
    assert 0 < down.drawn.sum() <= 2 and not any(m.drawn.any() for k, m in enumerate(lm.maps) if k != 3)
    frame = camera_frame(Camera(position=light.position, target=tuple(np.add(light.position, M.CUBE_AXES[3])),
                                up=M.CUBE_UPS[3], fov=90.0), 512, 512, bounds_of(V))
    clip, view_z = raster.transform(V, frame)
    full = M.coverage(raster.setup(clip, view_z, F, 512, 512, cull_back=False, perspective=True), 512)
    for b in np.flatnonzero(down.drawn):
        rows = slice(b * 64, (b + 1) * 64)
        np.testing.assert_array_equal(down.winner.reshape(512, 512)[rows], full[rows])
    fresh = M.LightMaps(light, V, F, bounds_of(V), 512, drawing)
    parts = np.array_split(np.arange(n), 4)
    with ThreadPoolExecutor(4) as pool:
        got = list(pool.map(lambda s: fresh.visibility(P[:, s], nrm[:, s], l[:, s], st), parts))
    np.testing.assert_array_equal(np.concatenate(got), want)


def test_numpy_backend_draws_its_maps_with_numpy():
    """``render(backend="numpy")`` of a shadow-mapped scene whose 1024^2 maps the drjit depth kernel would draw
    (large enough to pay drjit's start-up) stays on numpy: in a fresh process (this one's tests start drjit),
    drjit is never started.  Then the same scene on ``auto``, to show the check can fail: its maps start it."""
    import subprocess
    import sys
    import textwrap

    from conftest import require_drjit

    require_drjit()
    code = textwrap.dedent("""
        import sys, adsref
        from adsref.backends import drjit_phong
        d = {"render": {"width": 32, "height": 32, "shadows": "map", "shadow_map": {"size": 1024}},
             "camera": {"position": [0, 3, 3], "target": [0, 0, 0]},
             "objects": [{"mesh": "plane", "size": 4}, {"mesh": "box", "size": 0.5, "translate": [0, 0.5, 0]}],
             "lights": [{"type": "spot", "position": [0, 3, 0], "direction": [0, -1, 0], "outer": 40,
                         "color": [5, 5, 5]}]}
        res = adsref.render(adsref.scene_from_dict(d), backend=sys.argv[1])
        assert res.stats["shadow_rays"] > 0
        print(drjit_phong.started())
    """)
    runs = {b: subprocess.run([sys.executable, "-c", code, b], capture_output=True, text=True, check=True).stdout
            for b in ("numpy", "auto")}
    assert runs["numpy"].split()[-1] == "False"
    assert runs["auto"].split()[-1] == "True"


@pytest.mark.parametrize("light,band", [("point", 5000), ("point", 30000), ("spot", 5000), ("directional", 5000)])
def test_kernel_rectangles_are_the_whole_maps(light, band, monkeypatch):
    """The drjit kernel's lookups draw only a rectangle of each map (adsref.backends.drjit_maps), all the maps a
    render needs at once: the rectangles' visibility buffers (spans clipped to their columns; bands lowered, so
    that a band holds parts of several maps and a map spans several bands) are the same rows and columns of
    numpy's whole-map buffers (bands of 30000 texels: two faces' parts in a band), one map alone (:func:`drjit_depth.rectangle`) or all together
    (:func:`drjit_depth.rectangles`), and their depths evaluated on drjit are, bit for bit, the whole maps' depths
    evaluated by numpy (:attr:`DepthMap.depth`), inf where nothing was drawn."""
    from adsref.backends import drjit_depth, drjit_maps
    import drjit.llvm as L

    dr = drjit_or_skip()
    monkeypatch.setattr(S, "KERNEL_TEXELS", 0)
    monkeypatch.setattr(drjit_depth, "BAND_TEXELS", band)
    V, F = sphere_over_plane()
    size = 160
    lm = M.LightMaps({"point": PointLight(position=(-1.5, 3.5, 1.0), color=(1.0, 1.0, 1.0)),
                      "spot": SpotLight(position=(-1.5, 3.5, 1.0), direction=(0.4, -1.0, -0.3), color=(1.0,) * 3,
                                        inner=30, outer=40),
                      "directional": DirectionalLight(direction=(0.3, -1.0, -0.2), color=(1.0,) * 3)}[light],
                     V, F, bounds_of(V), size, S.depth_drawing("drjit"))
    rects = ((0, size, 0, size), (17, 121, 33, 150), (80, 81, 0, 7))
    wholes = [dm.depth for dm in lm.maps]                 # numpy: every texel evaluated
    checked = 0
    for r0, r1, c0, c1 in rects:
        parts = [(dm, (r0, r1), (c0, c1)) for dm in lm.maps]
        got = drjit_maps.draw_depths(dr, L, parts)
        together = drjit_depth.rectangles(dr, [(dm.setup.tris, (r0, r1), (c0, c1)) for dm in lm.maps
                                               if dm.setup is not None])
        drawn = [dm for dm in lm.maps if dm.setup is not None]
        for dm, whole, depth in zip(lm.maps, wholes, got):
            np.testing.assert_array_equal(depth.numpy().reshape(r1 - r0, c1 - c0), whole[r0:r1, c0:c1])
        for dm, won in zip(drawn, together):
            want = M.coverage(dm.setup.tris, size)[r0:r1, c0:c1]
            bands = [b.numpy()[:(b1 - b0) * (c1 - c0)].reshape(b1 - b0, c1 - c0)
                     for b0, b1, b in drjit_depth.rectangle(dr, dm.setup.tris, (r0, r1), (c0, c1), dm.setup.kernel.span)]
            np.testing.assert_array_equal(np.concatenate(bands), want)
            np.testing.assert_array_equal(won.numpy().reshape(r1 - r0, c1 - c0), want)
            checked += int((want >= 0).sum())
    assert checked > size * size // 4


def test_kernel_rectangles_drawn_by_numpy_where_the_kernel_cannot(monkeypatch):
    """A map whose edge functions would not be exact in the span kernel's float64 (``SpanKernel.fits`` False)
    is drawn by numpy's rasterizer for the kernel's lookups too: its rectangle's depths are still the whole
    map's, bit for bit."""
    from adsref.backends import drjit_maps
    import drjit.llvm as L

    dr = drjit_or_skip()
    from adsref.backends.drjit_raster import SpanKernel

    monkeypatch.setattr(S, "KERNEL_TEXELS", 0)
    monkeypatch.setattr(SpanKernel, "fits", staticmethod(lambda *a, **k: False))
    V, F = sphere_over_plane()
    lm = M.LightMaps(PointLight(position=(-1.5, 3.5, 1.0), color=(1.0, 1.0, 1.0)), V, F, bounds_of(V), 96,
                     S.depth_drawing("drjit"))
    got = drjit_maps.draw_depths(dr, L, [(dm, (10, 90), (5, 70)) for dm in lm.maps])
    assert all(dm.setup is None or dm.setup.dr is None for dm in lm.maps)
    assert sum(dm.setup is not None for dm in lm.maps) >= 3
    for dm, depth in zip(lm.maps, got):
        np.testing.assert_array_equal(depth.numpy().reshape(80, 65), dm.depth[10:90, 5:70])


@pytest.mark.parametrize("light", ["point", "spot", "directional"])
@pytest.mark.parametrize("pcf,normal_offset", [(1, 0.0), (3, 0.5)])
def test_kernel_lookup_is_numpys(light, pcf, normal_offset):
    """The drjit kernel's lookup (adsref.backends.drjit_maps.visibility: adsref.shadows.maps.look_up recorded, its
    depths from rectangles drawn and evaluated on drjit) against numpy's (LightMaps.visibility, the same
    function run eagerly, its depths from the host cache), bit for bit, on points on the plane and the sphere
    around the light: a cube map (point), a perspective map (spot) and an orthographic one (directional); points
    outside the map, in its shadow, on PCF edges."""
    from adsref.backends import drjit_maps
    from adsref.backends.arrays import DrjitArrays
    from adsref.shadows.visibility import unit_to_light
    import drjit.llvm as L

    dr = drjit_or_skip()
    V, F = sphere_over_plane()
    rng = np.random.default_rng(5)
    n = 20000
    P = np.stack([rng.uniform(-5, 5, n), np.zeros(n), rng.uniform(-5, 5, n)])   # some outside a spot's map
    nrm = np.zeros_like(P)
    nrm[1] = 1
    s = rng.normal(size=(3, n // 4))
    s /= np.linalg.norm(s, axis=0)
    P[:, :n // 4], nrm[:, :n // 4] = s + [[0.0], [1.2], [0.0]], s
    source = {"point": PointLight(position=(-1.5, 3.5, 1.0), color=(1.0,) * 3),
              "spot": SpotLight(position=(-1.5, 3.5, 1.0), direction=(0.4, -1.0, -0.3), color=(1.0,) * 3,
                                inner=30, outer=40),
              "directional": DirectionalLight(direction=(0.3, -1.0, -0.2), color=(1.0,) * 3)}[light]
    st = ShadowMapSettings(size=128, pcf=pcf, bias=0.7, slope_bias=0.7, normal_offset=normal_offset)
    want = M.LightMaps(source, V, F, bounds_of(V), 128, S.depth_drawing(None)).visibility(
        P, nrm, unit_to_light(source, P), st)
    kernel_maps = M.LightMaps(source, V, F, bounds_of(V), 128, S.depth_drawing("drjit"))
    got = drjit_maps.visibility(DrjitArrays(dr, L), kernel_maps, source, [L.Float64(c) for c in P],
                                [L.Float64(c) for c in nrm], st)
    np.testing.assert_array_equal(got.numpy(), want)
    assert 0.01 < np.mean(want < 1) < 0.8 and np.mean(want == 1) > 0.2
    assert np.any((want > 0) & (want < 1)) == (pcf > 1)      # PCF's fractions
