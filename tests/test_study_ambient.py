"""The ambient study (``adsref study ambient``): its headline numbers against values derived here.

The expected values come from this file only: the strip form factor written out below (and checked by
quadrature), the scene parameters read from the TOML files with ``tomllib``, and camera rays from
``adsref/testing/analytic.py``; nothing is copied from the study's output.  Mitsuba noise sets the tolerances: the
quick study renders 48 x 36 pixels in scalar_rgb, at most 256 spp.

The strip form factor.  A floor point at distance x from an infinitely long wall of height h (floor y = 0,
receiver at the origin with normal +y, wall in the plane z = -x, 0 <= Y <= h).  The fraction of the
cosine-weighted hemisphere that the wall blocks is its form factor

    F = (1/pi) integral over the wall of cos(theta_r) cos(theta_w) / r^2 dA,
    cos(theta_r) = Y / r (receiver normal +y), cos(theta_w) = x / r (wall normal +z), r^2 = X^2 + Y^2 + x^2,

    F = (1/pi) int_0^h int_-inf^inf x Y / (X^2 + Y^2 + x^2)^2 dX dY
      = (1/pi) int_0^h x Y pi / (2 (Y^2 + x^2)^(3/2)) dY          [int dX / (X^2 + a^2)^2 = pi / (2 a^3)]
      = (x/2) [1/x - 1/sqrt(x^2 + h^2)]
      = (1/2) (1 - x / sqrt(x^2 + h^2)).

F = 1/2 at the crease (x = 0: the wall fills a quarter-sphere, half the cosine-weighted hemisphere).  The wall's
own points see the floor the same way: F_wall(y) = (1/2) (1 - y / sqrt(y^2 + D^2)) with D the floor's depth.
Mitsuba's constant emitter (direct illumination, diffuse BSDF) then gives kd A (1 - F); ADS gives ka A = kd A.
"""

from __future__ import annotations

import json
import math
import tomllib

import numpy as np
import pytest
from scipy import integrate

from adsref.testing.analytic import camera_rays
from adsref.scene import bundled

CONFIGS = bundled.data_dir()
W, H = 48, 36  # the quick study's image size


def strip_F(d, h):
    """The cosine-weighted fraction blocked by a perpendicular strip of height h at distance d (derived above)."""
    d = np.asarray(d, dtype=float)
    return 0.5 * (1.0 - d / np.sqrt(d * d + h * h))


def _toml(name):
    return tomllib.loads((CONFIGS / f"{name}.toml").read_text())


def _corner():
    """Floor depth D, wall height h, floor kd, wall kd, ambient A and camera of the bundled ambient_corner.toml."""
    t = _toml("ambient_corner")
    floor, wall = t["objects"]
    assert floor["mesh"] == wall["mesh"] == "plane" and wall["rotate"] == [90, 0, 0]
    D = floor["size"] * floor["scale"][2]
    h = wall["size"] * wall["scale"][2]
    width = floor["size"] * floor["scale"][0]
    # the layout the formulas assume: floor 0 <= z <= D at y = 0, wall 0 <= y <= h at z = 0, both as wide
    assert floor["translate"] == [0, 0, D / 2] and wall["translate"] == [0, h / 2, 0]
    assert wall["size"] * wall["scale"][0] == width
    for o in (floor, wall):
        assert o["material"]["ambient"] == o["material"]["diffuse"]  # ka = kd
    assert "lights" not in t
    return (D, h, width, np.array(floor["material"]["diffuse"]), np.array(wall["material"]["diffuse"]),
            np.array(t["ambient"]["color"]), t["camera"])


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    from adsref.studies import run_study

    out = tmp_path_factory.mktemp("ambient")
    return run_study("ambient", out, quick=True, variant="scalar_rgb"), out


# ---- the formula itself


@pytest.mark.parametrize("x,h", [(0.05, 1.0), (0.25, 1.0), (0.5, 1.0), (1.0, 1.0), (2.0, 1.0), (1.0, 0.3), (0.4, 50)])
def test_strip_form_factor_by_quadrature(x, h):
    """The closed form against a numerical area integral of cos cos / (pi r^2) over the wall (scipy dblquad)."""
    val, err = integrate.dblquad(lambda Y, X: x * Y / (X * X + Y * Y + x * x) ** 2 / math.pi,
                                 -np.inf, np.inf, 0.0, h, epsabs=1e-10, epsrel=1e-10)
    assert abs(val - strip_F(x, h)) < 1e-7
    assert abs(strip_F(0.0, h) - 0.5) < 1e-15


def test_strip_form_factor_by_monte_carlo():
    """The same fraction counted directly: cosine-weighted directions from the floor point, hits on the wall."""
    rng = np.random.default_rng(7)
    n = 400_000
    u1, u2 = rng.random(n), rng.random(n)
    r, phi = np.sqrt(u1), 2 * math.pi * u2
    dz, dy = r * np.sin(phi), np.sqrt(1 - u1)                      # pdf cos(theta) / pi about +y (x unused)
    for x, h in [(0.25, 1.0), (1.0, 1.0)]:
        toward = dz < 0                                               # the wall is the plane z = -x
        y_hit = np.where(toward, x * dy / np.where(toward, -dz, 1.0), np.inf)
        blocked = toward & (y_hit < h)
        sigma = math.sqrt(0.25 / n)
        assert abs(blocked.mean() - strip_F(x, h)) < 5 * sigma


def test_the_scene_planes_are_effectively_infinite():
    """The corner's planes are finite (100 wide): the integral over the finite rectangles, for the extreme points
    in view, is within 2e-3 of the strip formula, well inside the tolerances below."""
    D, h, width, *_ = _corner()
    half = width / 2
    for X0, x in [(0.0, 0.2), (2.0, 3.0)]:   # a floor point: lateral offset X0, distance x from the wall
        val, _ = integrate.dblquad(lambda Y, X: x * Y / ((X - X0) ** 2 + Y * Y + x * x) ** 2 / math.pi,
                                   -half, half, 0.0, h)
        assert abs(val - strip_F(x, h)) < 2e-3
    for X0, y in [(0.0, 0.1), (2.0, 1.0)]:   # a wall point at height y: the floor (depth D) blocks
        val, _ = integrate.dblquad(lambda Z, X: y * Z / ((X - X0) ** 2 + Z * Z + y * y) ** 2 / math.pi,
                                   -half, half, 0.0, D)
        assert abs(val - strip_F(y, D)) < 2e-3


# ---- the study's headline numbers


def test_files_written(study):
    st, out = study
    for f in ("README.md", "index.html", "results.json", "ambient_convex.png", "ambient_corner_gap.png",
              "ambient_corner_profile.png", "ambient_error_spp.png", "ambient_error_time.png"):
        assert (out / f).is_file() and (out / f).stat().st_size > 0, f
    readme = (out / "README.md").read_text()
    for png in ("ambient_corner_gap.png", "ambient_corner_profile.png", "ambient_error_spp.png",
                "ambient_error_time.png"):
        assert f"({png})" in readme
    res = json.loads((out / "results.json").read_text())
    assert set(res["headline"]) == set(st.headline) and all(isinstance(v, float) for v in st.headline.values())
    assert st.name == "ambient" and any("convex" in f and "exact" in f for f in st.findings)


def test_convex_mitsuba_converges_to_ka_A(study):
    """On the sphere Mitsuba's mean over interior pixels is kd A (from the TOML) up to noise.

    The mask is our own: pixels whose four corners all hit a slightly smaller sphere (the mesh is an
    icosphere).  Tolerances: per-pixel noise of the 256-spp render is ~1-2 %, averaged over ~500 pixels."""
    st, _ = study
    t = _toml("ambient_convex")
    obj = t["objects"][0]
    assert obj["mesh"] == "sphere" and obj.get("radius", 1) == 1 and "translate" not in obj and "scale" not in obj
    kdA = np.array(obj["material"]["diffuse"]) * np.array(t["ambient"]["color"])
    cam = t["camera"]
    o = np.asarray(cam["position"], float)         # the sphere is centred at the origin
    inside = np.ones((H, W), dtype=bool)
    for fx in (0.0, 1.0):
        for fy in (0.0, 1.0):
            d = _pixel_rays(cam, fx, fy)
            b = d @ o
            inside &= b * b - (o @ o - 0.97 ** 2) > 0
    assert inside.sum() > 400
    m = st.arrays["convex_mitsuba"]
    ratio = m[inside].sum(-1) / kdA.sum()
    assert abs(ratio.mean() - 1) < 2e-3                      # multijitter, 256 spp
    assert np.percentile(np.abs(ratio - 1), 99) < 0.02
    h = st.headline
    assert abs(h["convex_mean_ratio_256_independent"] - 1) < 0.01
    assert abs(h["convex_mean_ratio_top_multijitter"] - 1) < 2e-3
    assert h["convex_rmse_256_independent"] < 0.01 and h["convex_rmse_256_multijitter"] < 2e-3
    assert h["convex_mean_rel_err_256_independent"] < 0.03


def test_error_falls_as_one_over_sqrt_spp(study):
    """Plain Monte Carlo (independent sampler): slope -1/2.  Stratified multijitter converges faster on the smooth
    unoccluded integrand (~ -1) than with the corner's visibility edge (~ -3/4)."""
    h = study[0].headline
    assert abs(h["convex_slope_independent"] + 0.5) < 0.08
    assert abs(h["corner_vs_truth_slope_independent"] + 0.5) < 0.1
    assert h["convex_slope_multijitter"] < -0.8
    assert h["convex_slope_multijitter"] < h["corner_vs_truth_slope_multijitter"] < -0.6


def test_corner_gap_at_chosen_points(study):
    """The measured gap 1 - Mitsuba / adsref against the strip form factor at floor distances and wall heights."""
    D, h, *_ = _corner()
    hl = study[0].headline
    for x in (0.25, 0.5, 1.0, 2.0):
        assert abs(hl[f"corner_floor_gap_x{x:g}"] - strip_F(x, h)) < 0.005, x
    for y in (0.25, 0.5, 0.75):
        assert abs(hl[f"corner_wall_gap_y{y:g}"] - strip_F(y, D)) < 0.005, y
    # at the crease F = 1/2: ADS is twice the physical value; the nearest rows come within a few per cent
    assert hl["corner_crease_overestimate_analytic"] == pytest.approx(1.0)
    assert 0.9 < hl["corner_max_overestimate"] < 1.03
    assert abs(hl["corner_max_gap"] - 0.5) < 0.015
    # more samples do not remove it: the error against adsref stays at the gap
    assert hl["corner_rmse_vs_adsref_top"] > 0.1
    assert abs(hl["corner_rmse_vs_adsref_top"] - hl["corner_rmse_adsref_vs_truth"]) < 0.01
    assert hl["corner_rmse_vs_truth_top"] < 0.1 * hl["corner_rmse_vs_adsref_top"]


def _pixel_rays(cam, fx, fy):
    """Unit ray directions (H, W, 3) through the points (j + fx, i + fy) of every pixel (fx = fy = 0.5: centres,
    as adsref.testing.analytic.camera_rays: x_ndc = 2 x / W - 1, y_ndc = 1 - 2 y / H, fov vertical)."""
    eye = np.asarray(cam["position"], float)
    f = np.asarray(cam["target"], float) - eye
    f /= np.linalg.norm(f)
    s = np.cross(f, cam.get("up", [0, 1, 0]))
    s /= np.linalg.norm(s)
    u = np.cross(s, f)
    j, i = np.meshgrid(np.arange(W), np.arange(H))
    tn = math.tan(math.radians(cam["fov"]) / 2)
    x = (2 * (j + fx) / W - 1) * tn * W / H
    y = (1 - 2 * (i + fy) / H) * tn
    d = x[..., None] * s + y[..., None] * u + f
    return d / np.linalg.norm(d, axis=-1, keepdims=True)


def _corner_hits(cam, d, D, h, width):
    """Which plane a ray from the eye hits first (0 floor, 1 wall, -1 none), and the point."""
    o = np.asarray(cam["position"], float)
    with np.errstate(divide="ignore", invalid="ignore"):
        t_floor = -o[1] / d[..., 1]
        t_wall = -o[2] / d[..., 2]
    pf, pw = o + t_floor[..., None] * d, o + t_wall[..., None] * d
    on_floor = (t_floor > 0) & (pf[..., 2] >= 0) & (pf[..., 2] <= D) & (np.abs(pf[..., 0]) <= width / 2)
    on_wall = (t_wall > 0) & (pw[..., 1] >= 0) & (pw[..., 1] <= h) & (np.abs(pw[..., 0]) <= width / 2)
    on_floor &= ~(on_wall & (t_wall < t_floor))
    on_wall &= ~on_floor
    return np.where(on_floor, 0, np.where(on_wall, 1, -1)), np.where(on_floor[..., None], pf, pw)


def test_corner_profile_and_mean_gap(study):
    """Row by row: our own rays through the pixel centres, floor and wall hits, F from the strip formula, against
    the study's Mitsuba image divided by kd A (from the TOML; not adsref's image).  Pixels count where the rays
    through all four corners hit the same plane (each plane's visible part is convex in the image, so the whole
    footprint is on it)."""
    st, _ = study
    D, h, width, kd_floor, kd_wall, A, cam = _corner()
    o, d = camera_rays(cam["position"], cam["target"], cam.get("up", [0, 1, 0]), cam["fov"], W, H)
    np.testing.assert_allclose(_pixel_rays(cam, 0.5, 0.5), d, atol=1e-12)
    obj, P = _corner_hits(cam, d, D, h, width)
    region = obj >= 0
    for fx in (0.0, 1.0):
        for fy in (0.0, 1.0):
            region &= _corner_hits(cam, _pixel_rays(cam, fx, fy), D, h, width)[0] == obj
    on_floor = obj == 0
    F = np.where(on_floor, strip_F(P[..., 2], h), strip_F(P[..., 1], D))
    kdA = np.where(on_floor[..., None], kd_floor * A, kd_wall * A)
    m = st.arrays["corner_mitsuba"]
    assert (region & on_floor).sum() > 600 and (region & ~on_floor).sum() > 200
    gap = 1.0 - m.sum(-1) / kdA.sum(-1)
    rows = 0
    for i in range(H):
        sel = region[i]
        if sel.sum() >= 10:
            assert abs(gap[i][sel].mean() - F[i][sel].mean()) < 0.005, i
            rows += 1
    assert rows > 20
    # ADS is ka A everywhere (no gap), and the mean gap over the view matches the analytic mean
    np.testing.assert_allclose(st.arrays["corner_adsref"][region], kdA[region], rtol=1e-6)
    assert abs(gap[region].mean() - F[region].mean()) < 0.003
    hl = st.headline
    assert abs(hl["corner_mean_gap"] - F[region].mean()) < 0.003
    assert abs(hl["corner_mean_gap_analytic"] - F[region].mean()) < 0.003
    assert abs(hl["corner_mean_overestimate"] - np.mean(F[region] / (1 - F[region]))) < 0.01
    assert 0.1 < hl["corner_mean_gap"] < 0.4


def test_interreflections_lie_between_direct_and_ads(study):
    """Bounded by hand: bounced light only adds (path >= direct), and no surface can outshine the unoccluded
    ``kd A``: every incoming radiance is the sky A or a surface whose radiance is at most ``kd A <= A`` (by
    induction over bounces, kd <= 1), so ``path <= kd A``.  Hence 0 <= ADS/path - 1 <= ADS/direct - 1, and
    the bounce light here is real (kd 0.55-0.8), so the inequalities are strict."""
    h = study[0].headline
    assert 0.0 < h["corner_gi_mean_overestimate"] < h["corner_mean_overestimate"]
    assert h["corner_gi_over_direct"] > 0.02
