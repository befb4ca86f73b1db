"""Closed-form plane scenes: every light type, falloff and shading mode against the analytic answer.

The reference for every pixel is computed independently (adsref/testing/analytic.py):
the ray through the pixel centre (SPEC section 3) hits the plane y = 0
analytically, and the ADS formula of SPEC section 2 is evaluated there (Phong),
at the triangle centroid (flat), or at the vertices and interpolated with
world-space (perspective) or screen-space barycentrics (Gouraud).  Agreement:
1e-4 relative on pixels away from edges and discontinuities.
"""

from __future__ import annotations

import numpy as np
import pytest

import adsref
from adsref.testing.analytic import ads_reference, camera_rays, hit_plane_y0, spot_reference, unit

W, H = 96, 72
CAM = dict(position=[0.3, 2.5, 4.0], target=[0.0, 0.0, 0.0], up=[0, 1, 0], fov=50)
KA, KD, KS, P_SHINE = [0.2, 0.3, 0.4], [0.8, 0.5, 0.3], [0.5, 0.6, 0.7], 12.0
AMBIENT = [0.05, 0.04, 0.03]

LIGHTS = {
    "directional": [dict(type="directional", direction=[0.4, -1.0, -0.3], color=[0.9, 0.8, 0.7])],
    "point": [dict(type="point", position=[0.5, 1.2, 0.4], color=[1.0, 0.9, 0.7])],
    "point_att": [dict(type="point", position=[-0.6, 0.9, 0.8], color=[2, 2, 2], attenuation=[0.5, 0.3, 0.7],
                       specular=[0.3, 0.2, 0.1])],
    "spot_linear_angle": [dict(type="spot", position=[0.2, 1.5, 0.1], direction=[0.1, -1, 0.05], color=[3, 3, 3],
                               inner=20, outer=35, falloff="linear_angle")],
    "spot_linear_cosine": [dict(type="spot", position=[0.2, 1.5, 0.1], direction=[0, -1, 0], color=[3, 3, 3],
                                inner=15, outer=40, falloff="linear_cosine")],
    "spot_smoothstep": [dict(type="spot", position=[0.2, 1.5, 0.1], direction=[0, -1, 0.2], color=[3, 3, 3],
                             inner=10, outer=30, falloff="smoothstep")],
    "spot_d3d9": [dict(type="spot", position=[0.2, 1.5, 0.1], direction=[0, -1, 0], color=[3, 3, 3],
                       inner=10, outer=30, falloff="d3d9", exponent=2.5)],
    "spot_hard": [dict(type="spot", position=[0.0, 1.5, 0.0], direction=[0, -1, 0], color=[3, 3, 3],
                       inner=25, outer=25)],
    "area": [dict(type="area", direction=[0.3, -1.0, 0.2], center=[0.0, 2.0, 0.0], edge1=[1.6, 0, 0],
                  edge2=[0, 0, 1.2], color=[0.8, 0.9, 1.0])],
    "rectangle": [dict(type="rectangle", center=[0.2, 1.0, -0.1], edge1=[1.6, 0, 0], edge2=[0, 0, 1.2],
                       color=[1.5, 1.4, 1.2])],
    "mixed": [dict(type="directional", direction=[0.4, -1.0, -0.3], color=[0.3, 0.3, 0.3]),
              dict(type="point", position=[0.5, 1.2, 0.4], color=[1.0, 0.9, 0.7]),
              dict(type="spot", position=[-0.4, 1.5, 0.1], direction=[0, -1, 0], color=[3, 3, 3],
                   inner=20, outer=30)],
}


def plane_dict(shading, lights, size=40.0, model="phong", interpolation="perspective", camera=None, subdivisions=1):
    return {
        "render": {"width": W, "height": H, "shading": shading, "specular_model": model,
                   "interpolation": interpolation},
        "camera": camera or CAM,
        "ambient": {"color": AMBIENT},
        "objects": [{"mesh": "plane", "size": size, "subdivisions": subdivisions,
                     "material": {"ambient": KA, "diffuse": KD, "specular": KS, "shininess": P_SHINE}}],
        "lights": lights,
    }


def interior(mask: np.ndarray) -> np.ndarray:
    """Pixels whose 8 neighbours are also in ``mask`` (away from edges)."""
    m = mask.copy()
    pad = np.pad(mask, 1)
    for di in (-1, 0, 1):
        for dj in (-1, 0, 1):
            m &= pad[1 + di:1 + di + mask.shape[0], 1 + dj:1 + dj + mask.shape[1]]
    return m


def reference_hits(camera=CAM, size=40.0):
    o, d = camera_rays(camera["position"], camera["target"], camera["up"], camera["fov"], W, H)
    P, t = hit_plane_y0(o, d)
    inside = (t > 0) & (np.abs(P[..., 0]) < size / 2) & (np.abs(P[..., 2]) < size / 2)
    return P, inside


def away_from_discontinuities(P, lights):
    """Exclude points within a small margin of a spot's hard edge or an area light's rectangle boundary."""
    ok = np.ones(P.shape[:-1], dtype=bool)
    for L in lights:
        if L["type"] == "spot" and L.get("inner") == L.get("outer"):
            to = P - np.asarray(L["position"])
            theta = np.degrees(np.arccos(np.clip(np.sum(unit(to) * unit(L["direction"]), -1), -1, 1)))
            ok &= np.abs(theta - L["inner"]) > 0.5
        if L["type"] == "area":
            l = -unit(L["direction"])
            c, e1, e2 = (np.asarray(L[k], float) for k in ("center", "edge1", "edge2"))
            nr = np.cross(e1, e2)
            t = ((c - P) @ nr) / (l @ nr)
            Q = P + t[..., None] * l - c
            a, b = Q @ e1 / (e1 @ e1), Q @ e2 / (e2 @ e2)
            ok &= (np.abs(np.abs(a) - 0.5) > 0.02) & (np.abs(np.abs(b) - 0.5) > 0.02)
    return ok


def assert_close(got, ref, where, rtol=1e-4, atol=1e-6):
    """1e-4 relative; the 1e-6 absolute floor covers values near zero (e.g. at a spot's outer cone), where the
    renderer's float32 shading arithmetic on O(1) quantities leaves ~1e-7 absolute error."""
    err = np.abs(got[where] - ref[where])
    bad = err > rtol * np.abs(ref[where]) + atol
    assert where.sum() > 200, "too few pixels compared"
    assert not bad.any(), f"{bad.any(axis=-1).sum()} of {where.sum()} pixels off; worst abs err {err.max():.3g}"


@pytest.mark.parametrize("light", sorted(LIGHTS))
@pytest.mark.parametrize("model", ["phong", "blinn", "phong_normalized", "blinn_normalized"])
def test_phong_shading_matches_closed_form(light, model, backend):
    lights = LIGHTS[light]
    res = adsref.render(adsref.scene_from_dict(plane_dict("phong", lights, model=model)), backend=backend)
    P, inside = reference_hits()
    flat = P.reshape(-1, 3)
    n = np.tile([0.0, 1.0, 0.0], (len(flat), 1))
    amb, dif, spe = ads_reference(flat, n, CAM["position"], KA, KD, KS, P_SHINE, AMBIENT, lights, model)
    ref = (amb + dif + spe).reshape(H, W, 3)
    where = interior(inside & res.mask) & away_from_discontinuities(P, lights)
    assert_close(res.rgb, ref, where)
    for name, part in (("ambient", amb), ("diffuse", dif), ("specular", spe)):
        assert_close(res.layers[name], part.reshape(H, W, 3), where)


def test_none_shading_shows_kd():
    """The lecture's "brak": no lighting, the pixel shows kd."""
    res = adsref.render(adsref.scene_from_dict(plane_dict("none", LIGHTS["point"])))
    _, inside = reference_hits()
    where = interior(inside & res.mask)
    assert_close(res.rgb, np.broadcast_to(np.asarray(KD), (H, W, 3)), where, rtol=1e-6)


@pytest.mark.parametrize("light", sorted(LIGHTS))
def test_flat_shading_uses_centroid_and_face_normal(light):
    lights = LIGHTS[light]
    size = 6.0
    res = adsref.render(adsref.scene_from_dict(plane_dict("flat", lights, size=size)))
    P, inside = reference_hits(size=size)
    # the plane's two triangles: x + z < 0 holds corner (-s/2, -s/2), centroid (-s/6, 0, -s/6); the other (s/6, 0, s/6)
    cents = np.array([[-size / 6, 0, -size / 6], [size / 6, 0, size / 6]])
    vals = sum(ads_reference(cents, np.array([[0, 1.0, 0]] * 2), CAM["position"], KA, KD, KS, P_SHINE, AMBIENT,
                             lights))
    which = (P[..., 0] + P[..., 2] >= 0).astype(int)
    ref = vals[which]
    where = interior(inside & res.mask) & (np.abs(P[..., 0] + P[..., 2]) > 0.1)
    assert_close(res.rgb, ref, where)


GOURAUD_CAM = dict(position=[0.4, 3.0, 3.2], target=[0.0, 0.0, 0.0], up=[0, 1, 0], fov=60)


def _plane_vertices(size):
    h = size / 2
    # adsref.geometry.meshes.plane_mesh order for subdivisions=1: (x0,z0) (x0,z1) (x1,z0) (x1,z1); faces (0,1,2), (2,1,3)
    V = np.array([[-h, 0, -h], [-h, 0, h], [h, 0, -h], [h, 0, h]])
    return V, np.array([[0, 1, 2], [2, 1, 3]])


def _bary2d(p, a, b, c):
    v0, v1, v2 = b - a, c - a, p - a
    den = v0[0] * v1[1] - v1[0] * v0[1]
    l1 = (v2[..., 0] * v1[1] - v1[0] * v2[..., 1]) / den
    l2 = (v0[0] * v2[..., 1] - v2[..., 0] * v0[1]) / den
    return np.stack([1 - l1 - l2, l1, l2], -1)


@pytest.mark.parametrize("interpolation", ["perspective", "screen"])
@pytest.mark.parametrize("light", sorted(LIGHTS))
def test_gouraud_interpolates_vertex_colours(interpolation, light):
    lights = LIGHTS[light]
    size = 3.0
    res = adsref.render(adsref.scene_from_dict(
        plane_dict("gouraud", lights, size=size, interpolation=interpolation, camera=GOURAUD_CAM)))
    assert res.stats["clipped_pieces"] == 0
    V, F = _plane_vertices(size)
    vcol = sum(ads_reference(V, np.array([[0, 1.0, 0]] * 4), GOURAUD_CAM["position"], KA, KD, KS, P_SHINE,
                             AMBIENT, lights))
    P, inside = reference_hits(GOURAUD_CAM, size)
    tri = (P[..., 0] + P[..., 2] >= 0).astype(int)
    ref = np.zeros((H, W, 3))
    if interpolation == "perspective":
        # perspective-correct = linear in the world-space barycentrics of the hit point (xz-plane)
        for t in range(2):
            a, b, c = (V[F[t, k]][[0, 2]] for k in range(3))
            bc = _bary2d(P[..., [0, 2]], a, b, c)
            ref = np.where((tri == t)[..., None], bc @ vcol[F[t]], ref)
    else:
        # screen-space barycentrics of the pixel centre in the projected triangle
        cam = GOURAUD_CAM
        eye = np.asarray(cam["position"], float)
        f = unit(np.asarray(cam["target"]) - eye)
        s = unit(np.cross(f, cam["up"]))
        u = np.cross(s, f)
        th = np.tan(np.radians(cam["fov"]) / 2)
        rel = V - eye
        xe, ye, ze = rel @ s, rel @ u, rel @ f
        X = (xe / (ze * th * W / H) + 1) * W / 2
        Y = (1 - ye / (ze * th)) * H / 2
        proj = np.stack([X, Y], -1)
        j, i = np.meshgrid(np.arange(W) + 0.5, np.arange(H) + 0.5)
        pix = np.stack([j, i], -1)
        for t in range(2):
            bc = _bary2d(pix, *(proj[F[t, k]] for k in range(3)))
            ref = np.where((tri == t)[..., None], bc @ vcol[F[t]], ref)
    where = interior(inside & res.mask) & (np.abs(P[..., 0] + P[..., 2]) > 0.05)
    assert_close(res.rgb, ref, where)


def test_orthographic_camera_pixel_centres(backend):
    """Orthographic view straight down: pixel (i, j) sees x = (2(j+0.5)/W - 1) h/2 aspect, z = -(1 - 2(i+0.5)/H) h/2."""
    cam = dict(type="orthographic", position=[0, 5, 0], target=[0, 0, 0], up=[0, 0, -1], height=2.0)
    lights = [dict(type="point", position=[0.3, 0.5, -0.2], color=[1, 1, 1])]
    d = plane_dict("phong", lights, size=10.0, camera=cam)
    res = adsref.render(adsref.scene_from_dict(d), backend=backend)
    assert res.mask.all()
    j, i = np.meshgrid(np.arange(W), np.arange(H))
    x = (2 * (j + 0.5) / W - 1) * 1.0 * W / H
    z = -(1 - 2 * (i + 0.5) / H) * 1.0
    P = np.stack([x, np.zeros_like(x), z], -1).reshape(-1, 3)
    amb, dif, spe = ads_reference(P, np.tile([0, 1.0, 0], (len(P), 1)), ("dir", [0, -1, 0]), KA, KD, KS, P_SHINE,
                                  AMBIENT, lights)
    assert_close(res.rgb, (amb + dif + spe).reshape(H, W, 3), np.ones((H, W), bool))


def test_layers_sum_to_rgb(backend):
    res = adsref.render(adsref.scene_from_dict(plane_dict("phong", LIGHTS["mixed"])), backend=backend)
    total = res.layers["ambient"] + res.layers["diffuse"] + res.layers["specular"]
    np.testing.assert_allclose(total[res.mask], res.rgb[res.mask], rtol=1e-6, atol=1e-7)
    assert np.all(res.rgb[~res.mask] == 0.0)


def test_spot_reference_itself():
    """Guard the test helper: the SPEC falloffs at hand-computed angles (inner 20, outer 30)."""
    th = np.array([0.0, 20.0, 25.0, 30.0, 31.0])
    np.testing.assert_allclose(spot_reference(th, 20, 30, "linear_angle"), [1, 1, 0.5, 0, 0])
    mid = (np.cos(np.radians(25)) - np.cos(np.radians(30))) / (np.cos(np.radians(20)) - np.cos(np.radians(30)))
    np.testing.assert_allclose(spot_reference(th, 20, 30, "linear_cosine")[2], mid)
