"""Exact shadows (``[render] shadows = "exact"``) against closed forms and Mitsuba.

The closed form: a square occluder held over a plane casts, from a point or spot
light at ``L``, the shadow of its central projection (a plane point ``P`` is dark
where ``P + (h / L_y)(L - P)`` lies in the square at height ``h``); from a
directional light or the lecture's area light, its parallel projection along
the light's direction.  Outside the shadow the plane gets the unoccluded ADS
value ``kd c f max(n.l, 0)``.  The expected images are built in plain numpy from
those equations (adsref.testing.analytic's conventions), sharing no code with the renderer.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

import adsref
from adsref.scene.model import MeshData
from conftest import require_drjit

HALF = 3.0         # the receiver spans [-3, 3]^2 at y = 0, and so does the orthographic view
CELLS = 24         # grid cells per side of the receiver (cell 0.25)
PIX = 96           # image size: pixel 1/16
SQ, H_OCC = 0.55, 1.0   # the occluder: [-0.55, 0.55]^2 at height 1, facing down (culled, still occluding)
KD = 0.7

LIGHTS = {
    "point": {"type": "point", "position": [0.3, 3.0, 0.2], "color": [9.0, 9.0, 9.0]},
    "spot": {"type": "spot", "position": [-0.2, 3.0, 0.1], "direction": [0, -1, 0], "inner": 50, "outer": 60,
             "color": [9.0, 9.0, 9.0]},
    "directional": {"type": "directional", "direction": [0.3, -1.0, 0.2], "color": [1.0, 1.0, 1.0]},
    "area": {"type": "area", "direction": [0.0, -1.0, 0.0], "center": [0.0, 3.0, 0.0], "edge1": [5.0, 0, 0],
             "edge2": [0, 0, 5.0], "color": [1.0, 1.0, 1.0]},
}


def grid_plane():
    """The receiver: a CELLS x CELLS grid on y = 0; cell (i along x, j along z) split into
    (v00, v01, v11) and (v00, v11, v10), counter-clockwise seen from +y."""
    t = np.linspace(-HALF, HALF, CELLS + 1)
    X, Z = np.meshgrid(t, t, indexing="ij")
    V = np.stack([X.ravel(), np.zeros(X.size), Z.ravel()], axis=1)
    idx = lambda i, j: i * (CELLS + 1) + j  # noqa: E731
    i, j = np.meshgrid(np.arange(CELLS), np.arange(CELLS), indexing="ij")
    i, j = i.ravel(), j.ravel()
    F = np.concatenate([np.stack([idx(i, j), idx(i, j + 1), idx(i + 1, j + 1)], 1),
                        np.stack([idx(i, j), idx(i + 1, j + 1), idx(i + 1, j)], 1)])
    return MeshData(vertices=V, faces=F)


def occluder():
    V = np.array([[-SQ, H_OCC, -SQ], [SQ, H_OCC, -SQ], [SQ, H_OCC, SQ], [-SQ, H_OCC, SQ]], float)
    return MeshData(vertices=V, faces=np.array([[0, 1, 2], [0, 2, 3]]))   # normal -y: faces the receiver


def with_meshes(sc):
    """The scene's two objects given as the receiver grid and the occluder (the loader takes file or built-in names)."""
    objs = (dataclasses.replace(sc.objects[0], mesh=grid_plane()), dataclasses.replace(sc.objects[1], mesh=occluder()))
    return dataclasses.replace(sc, objects=objs)


def scene_dict(lights, shading="phong", shadows="exact", **render):
    return {"render": {"width": PIX, "height": PIX, "shading": shading, "shadows": shadows, **render},
            "camera": {"type": "orthographic", "position": [0, 5, 0], "target": [0, 0, 0], "up": [0, 0, -1],
                       "height": 2 * HALF},
            "objects": [{"mesh": "plane", "material": {"diffuse": [KD] * 3}},
                        {"mesh": "plane", "material": {"diffuse": [0.5] * 3}}],
            "lights": lights}


def scene(light: str, shading: str, mode: str = "exact", **light_keys):
    return with_meshes(adsref.scene_from_dict(scene_dict([{**LIGHTS[light], **light_keys}], shading, mode)))


def closed_form(light: str, P: np.ndarray):
    """(value (N,), shadowed (N,), distance of the projection to the square's edge (N,)) at plane points P (N, 3)."""
    spec = LIGHTS[light]
    c = spec["color"][0]
    if light in ("point", "spot"):
        L = np.asarray(spec["position"], float)
        d = L - P
        r = np.linalg.norm(d, axis=1)
        cos = d[:, 1] / r
        value = KD * c * cos / r ** 2
        if light == "spot":  # inside the inner cone only (the tests keep to it): factor 1
            theta = np.degrees(np.arccos(np.clip(-(-d[:, 1]) / r, -1, 1)))
            value = np.where(theta <= spec["inner"], value, np.nan)
        X = P + (H_OCC / d[:, 1])[:, None] * d
    else:
        w = -np.asarray(spec["direction"], float)
        w /= np.linalg.norm(w)
        value = np.full(len(P), KD * c * w[1])
        X = P + (H_OCC / w[1]) * w
    edge = SQ - np.max(np.abs(X[:, [0, 2]]), axis=1)            # > 0 inside the square's projection
    dist = np.abs(edge)
    if light == "area":                                            # the lecture's beam: f = 0 outside the window
        beam = spec["edge1"][0] / 2 - np.max(np.abs(P[:, [0, 2]]), axis=1)
        value = np.where(beam > 0, value, 0.0)
        dist = np.minimum(dist, np.abs(beam))
    return value, edge > 0, dist


def pixel_points():
    t = -HALF + (np.arange(PIX) + 0.5) * (2 * HALF / PIX)
    Z, X = np.meshgrid(t, t, indexing="ij")                        # row i: z, column j: x (up = -z)
    return np.stack([X.ravel(), np.zeros(X.size), Z.ravel()], axis=1)


def expected(light: str, shading: str):
    """The expected image (PIX * PIX,) and the pixels it is sure about (away from shadow edges)."""
    P = pixel_points()
    cell = 2 * HALF / CELLS
    u = (P[:, [0, 2]] + HALF) / cell
    ij = np.floor(u).astype(int)
    dx, dz = (u - ij).T
    lower = dz >= dx                                               # triangle (v00, v01, v11)
    corner = lambda a, b: np.stack([-HALF + (ij[:, 0] + a) * cell, np.zeros(len(P)),  # noqa: E731
                                    -HALF + (ij[:, 1] + b) * cell], axis=1)
    v00, v01, v11, v10 = corner(0, 0), corner(0, 1), corner(1, 1), corner(1, 0)
    third = np.where(lower[:, None], v01, v10)
    if shading == "phong":
        val, dark, dist = closed_form(light, P)
        return np.where(dark, 0.0, val), dist > 0.1                  # 0.1: 1.6 pixels of the projection
    if shading == "flat":
        val, dark, dist = closed_form(light, (v00 + v11 + third) / 3)
        return np.where(dark, 0.0, val), (dist > 1e-3) & (np.abs(dx - dz) > 1e-9)
    w = [np.where(lower, 1 - dz, 1 - dx), np.where(lower, dx, dz), np.where(lower, dz - dx, dx - dz)]
    total, sure = np.zeros(len(P)), np.ones(len(P), bool)
    for wi, V in zip(w, (v00, v11, third)):
        val, dark, dist = closed_form(light, V)
        total += wi * np.where(dark, 0.0, val)
        sure &= dist > 1e-3
    return total, sure


@pytest.mark.parametrize("shading", ["phong", "gouraud", "flat"])
@pytest.mark.parametrize("light", list(LIGHTS))
def test_square_shadow_is_its_projection(light, shading, backend):
    """Every delta light type and shading mode: within 1e-3 relative of the closed form away from shadow edges
    (Phong: per sample; Gouraud: the vertices' visibility interpolated; flat: the centroid's).  The drjit
    kernels of Gouraud and flat shading take the host's vertex and triangle tables, shadows included; the Phong
    kernel generates the shadow rays itself (adsref.backends.drjit_shadows) and Embree traces them."""
    res = adsref.render(scene(light, shading), backend=backend)
    got = res.rgb[..., 0].astype(np.float64).ravel()
    want, sure = expected(light, shading)
    sure &= np.isfinite(want)
    assert sure.sum() > 0.5 * PIX * PIX
    lit = sure & (want > 0)
    dark = sure & (want == 0) & (np.max(np.abs(pixel_points()[:, [0, 2]]), axis=1) < 2)   # the shadow, not the dark rim
    assert dark.sum() > 100 and lit.sum() > 1000          # both a shadow and lit plane are tested
    assert np.max(np.abs(got[dark])) == 0.0
    assert np.max(np.abs(got[lit] / want[lit] - 1)) < 1e-3
    assert res.stats["backend"] == ("numpy" if backend == "numpy" else "drjit-llvm")


def test_no_shadows_without_the_key_or_with_light_shadows_false():
    """shadows = "none" (default) and a light with shadows = false: the lecture's unoccluded model, no rays."""
    P = pixel_points()
    val, dark, _ = closed_form("point", P)
    for sc in (scene("point", "phong", mode="none"), scene("point", "phong", "exact", shadows=False)):
        res = adsref.render(sc)
        assert res.stats["shadow_rays"] == 0
        got = res.rgb[..., 0].astype(np.float64).ravel()
        assert np.max(np.abs(got[dark] / val[dark] - 1)) < 1e-4


def test_rays_only_where_the_term_needs_one():
    """No ray for n.l <= 0 or outside a spot's cone: a spot of half-angle 10 degrees at height 3 lights a disc of
    radius 3 tan 10 = 0.529 on the plane, about pi 0.529^2 / (1/16)^2 = 56 x 16 = 900 samples."""
    res = adsref.render(scene("spot", "phong", inner=10, outer=10))
    r = 3 * math.tan(math.radians(10))
    P = pixel_points()
    inside = np.hypot(P[:, 0] + 0.2, P[:, 2] - 0.1) <= r
    assert res.stats["shadow_rays"] == int(inside.sum())


def test_drjit_phong_kernel_shades_exact_shadows_and_maps():
    """Exact shadows and shadow maps both run on the Phong kernel (``auto`` picks it): the kernel generates the
    rays' origins or the maps' lookup points itself (adsref.backends.drjit_shadows)."""
    require_drjit()
    assert adsref.render(scene("point", "phong"), backend="auto").stats["backend"] == "drjit-llvm"
    assert adsref.render(map_scene("point"), backend="auto").stats["backend"] == "drjit-llvm"


def visible_form_factor(P, center, half, height):
    """Form factor of the part of a downward-facing square light (centre, half-size ``half``, at ``height``) that
    the occluder leaves visible from plane point ``P``: F(light) - F(light and the occluder's central projection),
    both axis-aligned rectangles in the light's plane, each by Gauss quadrature of the defining integral."""
    from adsref.testing.analytic import rectangle_quadrature

    n = np.array([[0.0, 1.0, 0.0]])
    F_all, _ = rectangle_quadrature(P[None], n, center, [2 * half, 0, 0], [0, 0, 2 * half], nodes=48)
    k = height / H_OCC
    lo = np.maximum(P[[0, 2]] + k * (-SQ - P[[0, 2]]), np.asarray(center)[[0, 2]] - half)
    hi = np.minimum(P[[0, 2]] + k * (SQ - P[[0, 2]]), np.asarray(center)[[0, 2]] + half)
    if np.any(hi <= lo):
        return F_all[0], F_all[0]
    mid = (lo + hi) / 2
    F_hid, _ = rectangle_quadrature(P[None], n, [mid[0], height, mid[1]], [hi[0] - lo[0], 0, 0],
                                    [0, 0, hi[1] - lo[1]], nodes=48)
    return F_all[0] - F_hid[0], F_all[0]


def test_rectangle_light_visible_share_converges():
    """A square rectangle light over the occluder: plane points in its penumbra see part of it.  adsref's
    ``V F`` (stratified samples, form-factor weights) against the visible form factor by quadrature, over the
    362 penumbra pixels of a 17 x 48 block: the RMS error of the visible share ``V`` (the colour's error over the
    unshadowed colour ``kd c F``) falls with ``shadow_samples`` faster than 1/sqrt(samples), as stratification
    promises: under 5 % at 16 samples, under 1 % at 256, more than 4 times less (measured 4.0 % and 0.58 %; with
    another jitter 3.8 % and 0.68 %).  The share's error, not the colour's relative error: that one is dominated
    by the few pixels nearly in full shadow (14-17 % at 16 samples for the same two jitters)."""
    light = {"type": "rectangle", "center": [0.0, 3.0, 0.0], "edge1": [2.0, 0, 0], "edge2": [0, 0, 2.0],
             "color": [1.0, 1.0, 1.0]}
    rows, cols = np.arange(45, 62), np.arange(40, 88)   # pixel centres -3 + (k + 0.5) / 16
    want, unshadowed = np.zeros((len(rows), len(cols))), np.zeros((len(rows), len(cols)))
    for a, i in enumerate(rows):
        for b, j in enumerate(cols):
            P = np.array([-HALF + (j + 0.5) / 16, 0.0, -HALF + (i + 0.5) / 16])
            vis, full = visible_form_factor(P, light["center"], 1.0, 3.0)
            want[a, b], unshadowed[a, b] = KD * vis, KD * full
    share = want / unshadowed
    pen = (share > 0.05) & (share < 0.95)
    assert pen.sum() >= 300                             # a real penumbra
    errors = {}
    for samples in (16, 256):
        sc = with_meshes(adsref.scene_from_dict(scene_dict([{**light, "shadow_samples": samples}])))
        got = adsref.render(sc).rgb[np.ix_(rows, cols)][..., 0].astype(np.float64)
        errors[samples] = float(np.sqrt(np.mean(((got[pen] - want[pen]) / unshadowed[pen]) ** 2)))
    assert errors[16] < 0.05 and errors[256] < 0.01 and errors[256] < errors[16] / 4, errors


# -- shadow maps (shadows = "map") ----------------------------------------------------------------------------

def map_scene(light: str, shading: str = "phong", **shadow_map):
    sc = scene(light, shading, "map")
    sm = dataclasses.replace(sc.render.shadow_map, **{"size": 512, **shadow_map})
    return dataclasses.replace(sc, render=dataclasses.replace(sc.render, shadow_map=sm))


@pytest.mark.parametrize("shading", ["phong", "gouraud", "flat"])
@pytest.mark.parametrize("light", list(LIGHTS))
def test_shadow_map_square_shadow_is_its_projection(light, shading, backend):
    """Shadow maps (cube map for the point light, perspective for the spot, fitted orthographic for the
    directional and area lights), 512^2, default bias, in every shading mode, on both backends: the same closed
    form as the exact rays away from the shadow's edges (1.6 pixels = 4 texels of the map here; Gouraud and
    flat: the vertices' and centroids' visibility)."""
    res = adsref.render(map_scene(light, shading), backend=backend)
    assert res.stats["backend"] == ("numpy" if backend == "numpy" else "drjit-llvm")
    got = res.rgb[..., 0].astype(np.float64).ravel()
    want, sure = expected(light, shading)
    sure &= np.isfinite(want)
    dark = sure & (want == 0) & (np.max(np.abs(pixel_points()[:, [0, 2]]), axis=1) < 2)
    lit = sure & (want > 0)
    assert dark.sum() > 100 and lit.sum() > 1000
    assert np.max(got[dark]) == 0.0
    assert np.max(np.abs(got[lit] / want[lit] - 1)) < 1e-3


def grazing_plane(**shadow_map):
    """The receiver alone under a directional light 60 degrees from its normal: nothing can shadow it, so every
    shadowed pixel is acne."""
    d = scene_dict([{"type": "directional", "direction": [math.sin(math.radians(60)), -0.5, 0.0],
                     "color": [1, 1, 1]}], shadows="map")
    d["objects"] = d["objects"][:1]
    sc = adsref.scene_from_dict(d)
    sc = dataclasses.replace(sc, objects=(dataclasses.replace(sc.objects[0], mesh=grid_plane()),))
    sm = dataclasses.replace(sc.render.shadow_map, **{"size": 256, **shadow_map})
    return dataclasses.replace(sc, render=dataclasses.replace(sc.render, shadow_map=sm))


def test_shadow_map_acne_without_bias():
    """With no bias the receiver's depth at a shaded point is compared with its own depth at the texel centre:
    points on the far half of each texel's slope shadow themselves (acne; about half of them on a plane at 60
    degrees).  One texel of constant and one of slope-scaled bias (the defaults) remove it; exact rays have none."""
    want = KD * 0.5                                        # kd c cos 60
    acne = {}
    for name, sm in (("none", {"bias": 0.0, "slope_bias": 0.0}), ("default", {})):
        res = adsref.render(grazing_plane(**sm))
        acne[name] = float(np.mean(res.rgb[..., 0][res.mask] < want * 0.999))
    exact = adsref.render(dataclasses.replace(grazing_plane(), render=dataclasses.replace(
        grazing_plane().render, shadows="exact")))
    assert 0.2 < acne["none"] < 0.8 and acne["default"] == 0.0
    assert np.all(np.abs(exact.rgb[..., 0][exact.mask] / want - 1) < 1e-5)


def test_shadow_map_peter_panning_with_a_large_bias():
    """Peter-panning: a bias larger than the occluder's depth gap lets light through its shadow.  Along the
    directional light (0.3, -1, 0.2) the square at height 1 lies 1 / cos = 1.044 depth units before the plane
    it shadows; the map's texels are ~6 / 512 = 0.0117 world units (the fitted window, a little wider than
    the 6-unit receiver), so a bias of 40 texels (0.47) keeps the shadow and one of 100 (1.17) loses all of it."""
    want, sure = expected("directional", "phong")
    dark = sure & (want == 0)
    lost = {}
    for bias in (1.0, 40.0, 100.0):
        got = adsref.render(map_scene("directional", bias=bias)).rgb[..., 0].ravel()
        lost[bias] = float(np.mean(got[dark] > 0))
    assert lost[1.0] == 0.0 and lost[100.0] == 1.0 and lost[40.0] == 0.0   # 0.47 < 1: still held at 40
    assert lost[100.0] > lost[40.0]


def test_pcf_softens_the_edge_in_steps_of_its_kernel():
    """pcf = 1: visibility is 0 or 1; pcf = 3 and 5: the k x k mean, multiples of 1/9 and 1/25 at the edge."""
    want, sure = expected("directional", "phong")
    val = KD * 1.0 / np.linalg.norm([0.3, -1.0, 0.2])
    for k in (1, 3, 5):
        got = adsref.render(map_scene("directional", pcf=k)).rgb[..., 0].ravel() / val
        frac = got[(got > 1e-6) & (got < 1 - 1e-6)]
        if k == 1:
            assert len(frac) == 0
        else:
            assert len(frac) > 20
            np.testing.assert_allclose(frac * k * k, np.round(frac * k * k), atol=1e-3)


def test_convex_sphere_never_shadows_its_lit_side():
    """A sphere's lit side cannot be occluded (it is convex and the floor lies below it): no sample with
    n.l > 0.3 may be dark.  A rasterized sample lies on the plane of its *snapped* triangle, up to ~1e-4 of the
    scene off the true one at this 96 x 72 size; without projecting the ray origin back onto the true plane,
    Wachter & Binder's 256-ulp offset fell short and 15 lit pixels went black."""
    from adsref.studies.shadows.measure import scene as sphere_scene, with_shadows

    sc = sphere_scene(96, 72)
    exact = adsref.render(sc)
    none = adsref.render(with_shadows(sc, "none"))
    sphere = exact.object_id == 1
    lit = sphere & (none.rgb.sum(-1) > 0.3 * none.rgb.sum(-1)[sphere].max())
    assert lit.sum() > 200
    np.testing.assert_allclose(exact.rgb.sum(-1)[lit], none.rgb.sum(-1)[lit], rtol=1e-5)   # numpy vs the kernel


def test_occlusion_rays_must_come_in_matching_shapes():
    """Embree reads N origins, directions and tfar: a (1, 3) direction for N rays would read past its end, so
    ``occluded`` refuses it (a ray generator that forgot to broadcast a directional light's one direction)."""
    from adsref.shadows.rays import OcclusionScene

    occ = OcclusionScene(np.array([[0.0, 1, 0], [1, 1, 0], [0, 1, 1]]), np.array([[0, 1, 2]]), 1.0)
    O = np.array([[0.2, 0.0, 0.2], [5.0, 0.0, 5.0]], np.float32)
    up = np.array([[0.0, 1, 0], [0, 1, 0]], np.float32)
    np.testing.assert_array_equal(occ.occluded(O, up, np.array([2.0, 2.0]), threads=2), [True, False])
    with pytest.raises(ValueError, match="directions"):
        occ.occluded(O, up[:1], np.array([2.0, 2.0]))


def test_bounds_cull_only_rays_that_hit_nothing():
    """Rays answered by the objects' bounds (adsref.shadows.bounds) get Embree's own answer: 200k rays from a
    floor (flat: its own rays are culled by its plane) and from random points, towards random points, many of
    them grazing the ball's bounding sphere or the floor, against Embree asked about every ray; and most rays that
    miss everything are culled."""
    from adsref.shadows.rays import OcclusionScene
    import trimesh

    ball = trimesh.creation.icosphere(subdivisions=3, radius=0.5)
    floor_v = np.array([[-2.0, 0, -2], [2, 0, -2], [2, 0, 2], [-2, 0, 2]])
    V = np.concatenate([floor_v, np.asarray(ball.vertices) + [0.3, 0.8, -0.1]])
    F = np.concatenate([[[0, 2, 1], [0, 3, 2]], np.asarray(ball.faces) + 4])
    obj = np.r_[0, 0, np.ones(len(ball.faces), int)]
    occ = OcclusionScene(V, F, 3.0, obj)
    assert occ.bounds is not None and occ.bounds.objects[0][3] is not None     # the floor is flat
    assert occ.bounds.convex == [1]                                              # the ball is closed and convex
    rng = np.random.default_rng(7)
    n = 200_000
    start = np.where(rng.random((n, 1)) < 0.5,
                     np.c_[rng.uniform(-2, 2, n), np.full(n, 2e-5), rng.uniform(-2, 2, n)],   # just above the floor
                     rng.uniform(-2.5, 2.5, (n, 3)))
    c = np.array([0.3, 0.8, -0.1])
    aim = c + rng.normal(size=(n, 3)) * rng.choice([0.3, 0.5, 0.52, 2.0], (n, 1))   # near the bound's rim too
    d = aim - start
    L = np.linalg.norm(d, axis=1)
    d /= L[:, None]
    tfar = np.where(rng.random(n) < 0.2, np.inf, L * rng.uniform(0.5, 2.0, n))
    O, D = start.astype(np.float32), d.astype(np.float32)
    full = occ.occluded(O, D, tfar)
    culled = occ.occluded_culled(O, D, tfar)
    np.testing.assert_array_equal(culled, full)
    from adsref.backends.arrays import NUMPY

    with np.errstate(invalid="ignore", over="ignore"):
        may = occ.bounds.may_hit(O.T.astype(np.float64), D.T.astype(np.float64), tfar, NUMPY)
    assert 0.3 < full.mean() < 0.7 and (~may).sum() > 0.5 * (~full).sum()      # both kinds, and culling pays
    with np.errstate(invalid="ignore", over="ignore"):
        must = occ.bounds.must_hit(O.T.astype(np.float64), D.T.astype(np.float64), tfar, NUMPY)
    assert full[must].all() and must.sum() > 0.1 * n                            # certain hits, Embree agrees
    # rays from the ball's own surface (its faces' centroids, offset as the renderer offsets them), towards random
    # points above it (clear of the floor): those leaving through the front of their face are culled by
    # convexity, and still get Embree's answer; those entering the ball hit it
    from adsref.shadows.rays import offset_origins

    Vb = V[F[2:]]
    face = rng.integers(0, len(Vb), n)
    P = Vb[face].mean(axis=1)
    ng = np.cross(Vb[face, 1] - Vb[face, 0], Vb[face, 2] - Vb[face, 0])
    ng /= np.linalg.norm(ng, axis=1)[:, None]
    aim = rng.uniform([-2.5, 1.5, -2.5], [2.5, 3.0, 2.5], (n, 3))
    side = np.where(np.einsum("nc,nc->n", ng, aim - P) < 0, -1.0, 1.0)
    O = offset_origins(P.T, (ng * side[:, None]).T, 3.0)
    d = aim - O
    d /= np.linalg.norm(d, axis=1)[:, None]
    D, tfar = d.astype(np.float32), np.full(n, np.inf)
    outward = (side > 0) & (np.einsum("nc,nc->n", ng, D.astype(np.float64)) > 0)
    with np.errstate(invalid="ignore", over="ignore"):
        may = occ.bounds.may_hit(O.T.astype(np.float64), D.T.astype(np.float64), tfar, NUMPY, np.ones(n, int), outward)
        plain = occ.bounds.may_hit(O.T.astype(np.float64), D.T.astype(np.float64), tfar, NUMPY)
    full = occ.occluded(O, D, tfar)
    assert not full[~may].any()                                                  # every culled ray is unoccluded
    assert (~may).sum() > (~plain).sum() + 0.3 * n and full.mean() > 0.2       # convexity culls; inward rays hit
    np.testing.assert_array_equal(occ.occluded_culled(O, D, tfar, own=np.ones(n, int), outward=outward), full)
    # rays through the ball's inscribed ball that end outside its bounding sphere cross its surface: Embree
    # finds every one occluded, so they are answered without it; those are most of the inward rays here, and
    # most of the first set's rays aimed at the ball from outside it
    with np.errstate(invalid="ignore", over="ignore"):
        must = occ.bounds.must_hit(O.T.astype(np.float64), D.T.astype(np.float64), tfar, NUMPY)
    assert full[must].all() and must.sum() > 0.8 * full.sum()
    assert occ.bounds.inner[0][1] > 0.99 * 0.5 * np.cos(np.pi / 20)                # the icosphere's inradius


def test_numpy_shadow_rays_from_a_convex_ball_skip_embree_with_the_same_image(monkeypatch):
    """The numpy shader's rays carry their object and whether they leave through the front of their face, as the
    kernel's do, so rays leaving a closed convex ball are culled for it (adsref.shadows.bounds).  The ball's lit
    side then needs no Embree call: against the same render with the objects withheld (no convex culling), the
    image is identical and fewer rays reach Embree (at least half the ball's lit samples: some 800 at this size)."""
    from adsref.shadows import points, rays
    from adsref.studies.shadows.measure import scene as sphere_scene

    sc = sphere_scene(96, 72)
    traced = []
    occluded = rays.OcclusionScene.occluded

    def counting(self, origins, *args, **kw):
        traced.append(len(origins))
        return occluded(self, origins, *args, **kw)

    monkeypatch.setattr(rays.OcclusionScene, "occluded", counting)
    culled = adsref.render(sc, backend="numpy")
    with_convex = sum(traced)
    traced.clear()
    init = points.SampleShadows.__init__

    def no_objects(self, *args):
        init(self, *args)
        self.objects = None

    monkeypatch.setattr(points.SampleShadows, "__init__", no_objects)
    plain = adsref.render(sc, backend="numpy")
    np.testing.assert_array_equal(culled.rgb, plain.rgb)
    ball_lit = int(((plain.object_id == 1) & (plain.rgb.sum(-1) > 0)).sum())
    assert ball_lit > 500 and with_convex < sum(traced) - ball_lit // 2


@pytest.mark.parametrize("offset", [0.0, 3e4, 1e6])
def test_inscribed_ball_of_a_far_icosphere(offset):
    """``must_hit``'s inscribed ball of a unit icosphere centred at ``offset`` (as a scene far from the origin
    puts it in the camera frame): its centre is the icosphere's centre and its radius the distance from there to
    the nearest face plane, taken from trimesh's own face normals about the known centre.  Summed about the
    origin, the centre of mass lost its precision by 3e4 (off by 1.8) and the ball was dropped."""
    import trimesh
    from adsref.shadows.bounds import _inscribed_ball

    m = trimesh.creation.icosphere(subdivisions=3, radius=1.0)
    centre = np.full(3, offset)
    want = float(np.min(np.einsum("fc,fc->f", m.face_normals, np.asarray(m.vertices)[m.faces[:, 0]])))
    got = _inscribed_ball((np.asarray(m.vertices) + centre)[m.faces])
    assert got is not None
    np.testing.assert_allclose(got[0], centre, rtol=0, atol=1e-9 * max(1.0, offset))
    np.testing.assert_allclose(got[1], want, rtol=1e-9 * max(1.0, offset))


# Wachter & Binder's offset (Ray Tracing Gems ch. 6) by hand, scale 1 unless given: (p, n, scale, want) with want
# from the float32 layout (an ulp in [2^e, 2^(e+1)) is 2^(e-23)) and the paper's rules: 256 n truncated to an
# int of ulps, taken towards larger |p| along n (down in magnitude where p < 0 and n > 0), or p + scale n / 65536
# where |p| < scale / 32.
OFFSET_CASES = [
    (1.0, 1.0, 1.0, 1.0 + 256 * 2.0 ** -23),                 # 0x3F800000 + 256: 1 + 2^-15
    (-2.0, 1.0, 1.0, -(2.0 - 256 * 2.0 ** -23)),             # 0xC0000000 - 256 = 0xBFFFFF00: into [1, 2)
    (3.0, -0.7, 1.0, 3.0 - 179 * 2.0 ** -22),                # int(-179.2) = -179 (not -180), ulps of [2, 4)
    (-0.0, 0.5, 1.0, 0.5 * 2.0 ** -16),                      # -0 is near zero: 0 + 0.5 / 65536
    (0.01, -1.0, 1.0, float(np.float32(np.float32(0.01) - np.float32(2.0 ** -16)))),   # |p| < 1/32
    (0.1, 1.0, 4.0, float(np.float32(np.float32(0.1) + np.float32(2.0 ** -14)))),      # |p| < 4/32: + 4/65536
    (0.2, 1.0, 4.0, float(np.float32(0.2)) + 256 * 2.0 ** -26),   # 0.2 >= 4/32: 256 ulps of [1/8, 1/4)
]


@pytest.mark.parametrize("p, n, scale, want", OFFSET_CASES)
def test_origin_offset_by_hand_on_numpy_and_drjit(p, n, scale, want):
    """adsref.shadows.rays.offset_ray, written once over ops: the hand-derived float32 of OFFSET_CASES from
    numpy (and from offset_origins' (N, 3) layout), and drjit's recorded kernel equal to numpy's bit for bit."""
    from adsref.backends.arrays import NUMPY, DrjitArrays
    from adsref.shadows.rays import offset_origins, offset_ray

    got = offset_ray(NUMPY, np.array([p], np.float32), np.array([n], np.float32), scale)
    assert got.dtype == np.float32 and float(got[0]) == want
    P = np.array([[p], [-p], [0.5]], np.float64)                      # (3, 1): the layout the shader passes
    O = offset_origins(P, np.array([[n], [-n], [0.0]]), scale)
    assert O.shape == (1, 3) and O[0, 0] == want and O[0, 1] == -want and O[0, 2] == np.float32(0.5)
    require_drjit()
    from adsref.backends.runtime import drjit_llvm

    dr, _ = drjit_llvm()
    L = dr.llvm
    recorded = offset_ray(DrjitArrays(dr, L), L.Float([p]), L.Float([n]), scale).numpy()
    np.testing.assert_array_equal(recorded.view(np.uint32), got.view(np.uint32))


def test_rectangle_shadows_do_not_depend_on_threads_or_bands(monkeypatch):
    """The rectangle light's stratified shadow samples are jittered by each sample's place in the image, not by the
    order a band's points come in: one, two and three threads, and bands of a quarter the rows, render the same
    image, bit for bit (before, 1555 of these 9216 pixels differed between one thread and two)."""
    from adsref.pipeline import schedule

    light = {"type": "rectangle", "center": [0.0, 3.0, 0.0], "edge1": [2.0, 0, 0], "edge2": [0, 0, 2.0],
             "color": [1.0, 1.0, 1.0], "shadow_samples": 16}
    sc = with_meshes(adsref.scene_from_dict(scene_dict([light])))
    images = []
    for threads, band_samples in (("1", None), ("2", None), ("3", None), ("2", 96 * 24)):
        monkeypatch.setenv("ADSREF_THREADS", threads)
        if band_samples is not None:
            monkeypatch.setattr(schedule, "BAND_SAMPLES", band_samples)
        images.append(adsref.render(sc).rgb)
    penumbra = (images[0][..., 0] > 0) & (images[0][..., 0] < 0.99 * images[0][..., 0].max())
    assert penumbra.sum() > 100
    for img in images[1:]:
        np.testing.assert_array_equal(img, images[0])


def test_jitter_is_uniform_and_a_function_of_key_and_sample():
    """``jitter``: the same keys give the same numbers in any order or grouping; its three fields and its samples
    differ; the numbers are uniform on [0, 1) (Kolmogorov-Smirnov against the uniform law on 200,000 values of each
    field: p > 0.01), and the strata they jitter, with their column permutation, keep one sample per row and
    column."""
    from scipy import stats

    from adsref.shadows.visibility import jitter

    keys = np.arange(12_500, dtype=np.int64) * 7919 + 12
    fields = jitter(keys, 16)
    for got, want in zip(jitter(keys[::-1], 16), fields):
        np.testing.assert_array_equal(got[::-1], want)
    for got, want in zip((np.concatenate(p) for p in zip(jitter(keys[:3], 16), jitter(keys[3:], 16))), fields):
        np.testing.assert_array_equal(got, want)
    a, b, c = fields
    assert not np.array_equal(a, b) and not np.array_equal(b, c) and not np.array_equal(a[:, 0], a[:, 1])
    for f in fields:
        assert f.min() >= 0.0 and f.max() < 1.0
        assert stats.kstest(f.ravel(), "uniform").pvalue > 0.01
    perm = np.argsort(b, axis=1)
    np.testing.assert_array_equal(np.sort(perm, axis=1), np.broadcast_to(np.arange(16), perm.shape))
