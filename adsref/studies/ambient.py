"""Ambient: the ADS ambient term ``ka A`` against Mitsuba's ``constant`` emitter (``adsref study ambient``).

Physics (shared/anchors.md section 3.4; Mitsuba src@v3.9.1 ``src/emitters/constant.cpp``): a ``constant``
emitter of radiance ``L`` surrounds the scene; a Lambertian surface of albedo ``rho`` that sees the fraction
``V`` of its cosine-weighted hemisphere unblocked reflects (direct illumination only)

    L_o = (rho / pi) integral_{H^2} L V(w) cos(theta) dw = rho L (1 - F),

``F`` the form factor of the blockers (the blocked, cosine-weighted fraction: ambient occlusion).  The ADS
ambient term is ``ka A``: with ``ka = kd = rho`` and ``A = L`` it is the ``F = 0`` case, exact on a convex,
isolated object, too bright wherever other geometry is in view.

Two scenes, ambient light only (no lights, ``ka = kd``):

1. convex: ``configs/ambient_convex.toml`` (a sphere).  Mitsuba must converge to adsref; the error is
   Monte-Carlo noise.  Rendered with the harness's ``multijitter`` sampler (stratified, what
   ``adsref compare`` uses) and with Mitsuba's ``independent`` sampler (plain Monte Carlo, whose RMSE falls
   as ``spp^-1/2``); the slope of log RMSE against log spp is fitted (``scipy.stats.linregress``).
2. concave: ``configs/ambient_corner.toml``, an L-shaped corner, a floor (y = 0, depth D = 50) meeting a
   wall (z = 0, height h = 1) at a right angle.  For a floor point at distance x from an infinitely long
   wall of height h (the form factor of a differential area to an infinite strip, or by integrating
   ``cos1 cos2 / (pi r^2)`` over the wall: see tests/test_study_ambient.py)

       F_floor(x) = (1/2) (1 - x / sqrt(x^2 + h^2)),

   and symmetrically for a wall point at height y above a floor of depth D,
   ``F_wall(y) = (1/2) (1 - y / sqrt(y^2 + D^2))``.  F = 1/2 at the crease.  The study's truth image uses
   the exact finite-rectangle form factor (Lambert's polygon formula with horizon clipping,
   :func:`adsref.lights.incident.rectangle_form_factor`) averaged over each pixel's footprint (Mitsuba's box filter);
   the infinite-strip formula is within 1.5e-3 of it in view (the planes are 100 wide).

Error measures, on pixels whose footprint lies inside one object (away from silhouettes and the crease):
RMSE over pixels and channels; mean relative error ``sum_c |m - a| / sum_c a``
(:func:`adsref.report.metrics.relative_error`); mean ratio ``sum_c m / sum_c a`` (Mitsuba over adsref); the gap
``1 - sum_c m / sum_c a`` (the measured F).

``run`` returns a :class:`~adsref.studies.writeup.Study`; the last images are also attached as
``study.arrays`` (a dict of numpy arrays: ``corner_adsref``, ``corner_mitsuba``, ``corner_truth``,
``convex_adsref``, ``convex_mitsuba``) for tests and notebooks.
"""

from __future__ import annotations

import dataclasses
import math
from time import perf_counter

import numpy as np

from adsref.report import metrics as M
from adsref.pipeline.cameras import camera_frame, image_plane
from adsref.geometry.world import cached_geometry
from adsref.lights.incident import rectangle_form_factor
from adsref.pipeline.render import render
from adsref.scene.model import RectangleLight, Scene
from adsref.scene.load import load_scene
from adsref.testing import interior_mask
from adsref.studies import _configs
from adsref.studies.writeup import Figure, Section, Study, Table, Timer, pyplot

CONFIGS = _configs()
SAMPLERS = ("multijitter", "independent")
FLOOR_POINTS = (0.25, 0.5, 1.0, 2.0)   # distances x from the wall (wall height h = 1) for the headline gaps
WALL_POINTS = (0.25, 0.5, 0.75)        # heights y on the wall


def strip_form_factor(d, h):
    """``F = (1/2) (1 - d / sqrt(d^2 + h^2))``: differential area to a perpendicular strip of height ``h``,
    infinitely long, whose near edge lies on the receiver's plane at distance ``d`` (Howell, "A Catalog of
    Radiation Heat Transfer Configuration Factors", the 2D strip factor (sin phi_2 - sin phi_1) / 2)."""
    d = np.asarray(d, dtype=np.float64)
    return 0.5 * (1.0 - d / np.hypot(d, h))


# ---------------------------------------------------------------------------------------------------------
# geometry of the corner: each object a parallelogram (a built-in plane); rays, form factors, truth image


@dataclasses.dataclass(frozen=True)
class Quad:
    """A planar parallelogram ``corner + a e1 + b e2`` (0 <= a, b <= 1) with unit normal ``n``."""

    corner: np.ndarray
    e1: np.ndarray
    e2: np.ndarray
    n: np.ndarray

    def as_emitter(self) -> RectangleLight:
        """The same rectangle as a :class:`RectangleLight` whose emitting side (``edge1 x edge2``) is ``n``."""
        e1, e2 = (self.e1, self.e2) if np.dot(np.cross(self.e1, self.e2), self.n) > 0 else (self.e2, self.e1)
        c = self.corner + 0.5 * (self.e1 + self.e2)
        return RectangleLight(center=tuple(c), edge1=tuple(e1), edge2=tuple(e2))


def scene_quads(scene: Scene) -> list[Quad]:
    """The objects of ``scene`` as parallelograms (built-in planes: (n+1)^2 grid vertices, corners 0, n, ...)."""
    geo = cached_geometry(scene)
    quads = []
    for o, (lo, hi) in enumerate(geo.vertex_ranges):
        V = np.asarray(geo.vertices[lo:hi], dtype=np.float64)
        k = int(round(math.sqrt(len(V)))) - 1
        if k < 1 or (k + 1) ** 2 != len(V):
            raise ValueError(f"objects[{o}]: the corner's analytic truth expects built-in planes")
        c0, c1, c2 = V[0], V[k], V[k * (k + 1)]
        n = np.asarray(geo.normals[lo], dtype=np.float64)
        n = n / np.linalg.norm(n)
        e1, e2 = c1 - c0, c2 - c0
        if np.max(np.abs((V - c0) @ n)) > 1e-9 * (np.linalg.norm(e1) + np.linalg.norm(e2)):
            raise ValueError(f"objects[{o}] is not planar")
        quads.append(Quad(c0, e1, e2, n))
    return quads


def cast(scene: Scene, quads: list[Quad], off=(0.5,)):
    """Rays through the grid ``off x off`` (fractions of a pixel, 0 = its left / top border) in every pixel,
    against the quads: ``off = (0.5,)`` the centres, ``(np.arange(k) + 0.5) / k`` a ``k x k`` midpoint grid.

    Perspective camera as adsref and Mitsuba (``fov`` vertical; :func:`adsref.pipeline.cameras.image_plane`).
    Returns ``(obj, P)``: ``obj`` int (H, W, k*k), the nearest quad hit (-1: none), ``P`` (H, W, k*k, 3)."""
    rs = scene.render
    frame = camera_frame(scene.camera, rs.width, rs.height, cached_geometry(scene).bounds)
    if not frame.perspective:
        raise ValueError("the corner study expects a perspective camera")
    off = np.asarray(off, dtype=np.float64)
    k = len(off)
    j = (np.arange(rs.width)[None, :, None, None] + off[None, None, None, :])
    i = (np.arange(rs.height)[:, None, None, None] + off[None, None, :, None])
    sx, sy = image_plane(frame, np.broadcast_to(j, (rs.height, rs.width, k, k)),
                         np.broadcast_to(i, (rs.height, rs.width, k, k)))
    d = (sx[..., None] * frame.right + sy[..., None] * frame.up + frame.forward).reshape(rs.height, rs.width, k * k, 3)
    eye = frame.eye
    best = np.full(d.shape[:3], np.inf)
    obj = np.full(d.shape[:3], -1, dtype=np.int64)
    for q_i, q in enumerate(quads):
        denom = d @ q.n
        with np.errstate(divide="ignore", invalid="ignore"):
            t = np.where(denom != 0, np.dot(q.corner - eye, q.n) / denom, np.inf)
        Q = eye + t[..., None] * d - q.corner
        g = np.linalg.inv(np.array([[q.e1 @ q.e1, q.e1 @ q.e2], [q.e1 @ q.e2, q.e2 @ q.e2]]))
        a = Q @ (g[0, 0] * q.e1 + g[0, 1] * q.e2)
        b = Q @ (g[1, 0] * q.e1 + g[1, 1] * q.e2)
        hit = (t > 0) & (t < best) & (a >= 0) & (a <= 1) & (b >= 0) & (b <= 1)
        best = np.where(hit, t, best)
        obj = np.where(hit, q_i, obj)
    P = eye + np.where(np.isfinite(best), best, 0.0)[..., None] * d
    return obj, P


def occlusion(quads: list[Quad], obj: np.ndarray, P: np.ndarray) -> np.ndarray:
    """The exact F at points ``P`` on quad ``obj``: the sum of the other quads' form factors (they do not overlap
    as seen from the point in an L-shaped corner), each by Lambert's polygon formula clipped to the horizon."""
    F = np.zeros(obj.shape)
    for q_i, q in enumerate(quads):
        on = obj == q_i
        if not on.any():
            continue
        pts = P[on].T
        nrm = np.broadcast_to(q.n[:, None], pts.shape).copy()
        for o_i, other in enumerate(quads):
            if o_i != q_i:
                F[on] += rectangle_form_factor(other.as_emitter(), pts, nrm)
    return F


def corner_truth(scene: Scene, k: int = 8):
    """The physically exact direct-only image of a scene of planes under a constant emitter:
    ``kd A (1 - F)`` averaged over a ``k x k`` grid per pixel (Mitsuba's box filter averages the footprint).

    Returns ``(truth (H, W, 3), pure (H, W) bool, F at pixel centres (H, W), obj at pixel centres (H, W),
    distance (H, W) of the centre's point from the other quad's plane)``.  ``pure``: the whole footprint lies on
    one quad, tested on a 5 x 5 grid that includes the pixel's corners and borders (each quad's visible part
    projects to a convex region in the corner's views, so its corners decide; an edge just inside a border,
    as the wall's top edge 1.5 % into a row at 160 x 120, escapes a midpoint grid but not the border rays)."""
    quads = scene_quads(scene)
    geo = cached_geometry(scene)
    kd = np.array([geo.kd[lo] for lo, _ in geo.vertex_ranges], dtype=np.float64)
    A = np.asarray(scene.ambient, dtype=np.float64)
    obj, P = cast(scene, quads, (np.arange(k) + 0.5) / k)
    F = occlusion(quads, obj, P)
    col = np.where((obj >= 0)[..., None], kd[np.maximum(obj, 0)] * A, 0.0) * (1.0 - F)[..., None]
    truth = col.mean(axis=2)
    obj_b, _ = cast(scene, quads, np.linspace(0.0, 1.0, 5))
    pure = np.all(obj_b == obj_b[..., :1], axis=2) & (obj_b[..., 0] >= 0)
    obj_c, P_c = cast(scene, quads)
    obj_c, P_c = obj_c[..., 0], P_c[..., 0, :]
    F_c = occlusion(quads, obj_c, P_c)
    dist = np.full(obj_c.shape, np.nan)
    for q_i, q in enumerate(quads):
        others = [o for o_i, o in enumerate(quads) if o_i != q_i]
        if others:
            on = obj_c == q_i
            dist[on] = np.abs((P_c[on] - others[0].corner) @ others[0].n)
    return truth, pure, F_c, obj_c, dist


# ---------------------------------------------------------------------------------------------------------
# Mitsuba renders


def mitsuba_ambient(scene: Scene, spp: int, variant, sampler: str = "multijitter", seed: int = 1):
    """Mitsuba's constant-emitter render of ``scene`` (the bridge's ambient pass): ``(rgb float64, seconds)``.

    Both go through :func:`adsref.mitsuba_bridge.render_mitsuba` (what ``adsref compare`` does), with its
    stratified ``multijitter`` sampler or Mitsuba's ``independent`` one (plain Monte Carlo)."""
    from adsref.harness.mitsuba import render_mitsuba

    r = render_mitsuba(scene, spp=spp, variant=variant, seed=seed, quiet=True, sampler=sampler)
    if r.passes != ["ambient (constant emitter)"]:
        raise RuntimeError(f"expected the ambient pass only, got {r.passes}")
    return np.asarray(r.rgb, dtype=np.float64), r.seconds


def _rmse(a, b, region) -> float:
    d = (np.asarray(a, dtype=np.float64) - b)[region]
    return float(np.sqrt(np.mean(d * d)))


def _ratio(m, a, region) -> np.ndarray:
    return np.asarray(m, dtype=np.float64)[region].sum(-1) / np.asarray(a, dtype=np.float64)[region].sum(-1)


def _fit(spp, err):
    """Slope and its standard error of log err against log spp (``scipy.stats.linregress``)."""
    from scipy import stats

    r = stats.linregress(np.log(spp), np.log(err))
    return float(r.slope), float(r.stderr)


def _row_profile(gap, obj, dist, region, o):
    """Mean gap per image row over the pixels of object ``o`` in ``region`` (a row is a line of constant
    distance to the other plane when the camera looks straight at the wall); sorted by distance."""
    rows = []
    for i in range(gap.shape[0]):
        sel = region[i] & (obj[i] == o)
        if sel.sum() >= 3:
            rows.append((float(np.mean(dist[i][sel])), float(np.mean(gap[i][sel])), int(sel.sum())))
    rows.sort()
    return np.array(rows).reshape(-1, 3)


def _srgb(img):
    x = np.clip(np.asarray(img, dtype=np.float64), 0.0, 1.0)
    return np.where(x <= 0.0031308, 12.92 * x, 1.055 * np.power(x, 1 / 2.4) - 0.055)


# ---------------------------------------------------------------------------------------------------------


def run(quick: bool = False, variant: str | None = None, progress=None) -> Study:
    """The ambient study (see the module docstring).  ``quick``: 48 x 36 pixels, spp 1 .. 256."""
    from adsref.harness.variant import load_mitsuba

    say = progress or (lambda msg: None)
    timer = Timer()
    W, H = (48, 36) if quick else (160, 120)
    spps = [1, 4, 16, 64, 256] if quick else [1, 4, 16, 64, 256, 1024, 4096]
    k_truth = 6 if quick else 8
    with timer("Mitsuba start-up"):
        mi = load_mitsuba(variant, quiet=True)
        variant = mi.variant()
    say(f"Mitsuba variant {variant}, {W} x {H} pixels, spp {spps[0]} .. {spps[-1]}")

    def sized(scene):
        return dataclasses.replace(scene, render=dataclasses.replace(scene.render, width=W, height=H))

    convex = sized(load_scene(CONFIGS / "ambient_convex.toml"))
    corner = sized(load_scene(CONFIGS / "ambient_corner.toml"))

    # ---- adsref (timed: its render time is a point on the error-vs-time plot)
    with timer("adsref renders"):
        t = perf_counter()
        ads_cx = render(convex)
        t_ads_cx = perf_counter() - t
        t = perf_counter()
        ads_co = render(corner)
        t_ads_co = perf_counter() - t
    say(f"adsref: convex {t_ads_cx * 1e3:.0f} ms, corner {t_ads_co * 1e3:.0f} ms")
    a_cx = ads_cx.rgb.astype(np.float64)
    a_co = ads_co.rgb.astype(np.float64)

    # ---- the corner's analytic truth
    with timer("analytic truth (corner)"):
        truth, pure, F_c, obj_c, dist = corner_truth(corner, k_truth)
    reg_cx = interior_mask(ads_cx) & (ads_cx.coverage == 1)
    reg_co = pure & (ads_co.coverage == 1) & (ads_co.object_id >= 0)   # footprints on one plane

    # ---- Mitsuba at every spp, both samplers, both scenes
    rows_cx, rows_co = [], []
    last = {}
    for sampler in SAMPLERS:
        for spp in spps:
            with timer(f"Mitsuba convex ({sampler})"):
                m, sec = mitsuba_ambient(convex, spp, variant, sampler)
            ratio = _ratio(m, a_cx, reg_cx)
            rows_cx.append({"sampler": sampler, "spp": spp, "seconds": sec, "rmse": _rmse(m, a_cx, reg_cx),
                            "rel": float(np.mean(M.relative_error(m, a_cx)[reg_cx])), "ratio": float(ratio.mean())})
            with timer(f"Mitsuba corner ({sampler})"):
                mc, sec_c = mitsuba_ambient(corner, spp, variant, sampler)
            rows_co.append({"sampler": sampler, "spp": spp, "seconds": sec_c, "rmse_ads": _rmse(mc, a_co, reg_co),
                            "rmse_truth": _rmse(mc, truth, reg_co), "ratio_ads": float(_ratio(mc, a_co, reg_co).mean()),
                            "ratio_truth": float(_ratio(mc, truth, reg_co).mean())})
            last[sampler] = (m, mc)
            say(f"{sampler} {spp} spp: convex RMSE {rows_cx[-1]['rmse']:.3g} ({sec:.2f} s), corner RMSE vs adsref "
                f"{rows_co[-1]['rmse_ads']:.3g}, vs analytic {rows_co[-1]['rmse_truth']:.3g} ({sec_c:.2f} s)")

    def col(rows, sampler, key):
        return np.array([r[key] for r in rows if r["sampler"] == sampler])

    fits = {}
    for sampler in SAMPLERS:
        fits[("convex", sampler)] = _fit(spps, col(rows_cx, sampler, "rmse"))
        fits[("corner_truth", sampler)] = _fit(spps, col(rows_co, sampler, "rmse_truth"))

    # ---- the gap, from the best render (multijitter at the largest spp)
    m_cx, m_co = last["multijitter"]
    top = spps[-1]
    gap = np.zeros(a_co.shape[:2])
    gap[reg_co] = 1.0 - _ratio(m_co, a_co, reg_co)
    gap_true = np.zeros(a_co.shape[:2])
    gap_true[reg_co] = 1.0 - _ratio(truth, a_co, reg_co)
    quads = scene_quads(corner)
    floor_o = int(np.argmax([abs(q.n[1]) for q in quads]))   # the plane facing up; the other is the wall
    wall_o = 1 - floor_o
    prof_floor = _row_profile(gap, obj_c, dist, reg_co, floor_o)
    prof_wall = _row_profile(gap, obj_c, dist, reg_co, wall_o)
    true_floor = _row_profile(gap_true, obj_c, dist, reg_co, floor_o)
    true_wall = _row_profile(gap_true, obj_c, dist, reg_co, wall_o)
    h = float(np.ptp(np.array([quads[wall_o].corner, quads[wall_o].corner + quads[wall_o].e1,
                               quads[wall_o].corner + quads[wall_o].e2])[:, 1]))
    D = float(np.ptp(np.array([quads[floor_o].corner, quads[floor_o].corner + quads[floor_o].e1,
                               quads[floor_o].corner + quads[floor_o].e2])[:, 2]))

    def interp(prof, x):
        """The profile at ``x``: the parabola through the three rows nearest ``x`` (curvature-free to O(dx^3))."""
        if len(prof) < 3 or not prof[0, 0] <= x <= prof[-1, 0]:
            return float("nan")
        near = np.sort(np.argsort(np.abs(prof[:, 0] - x))[:3])
        c = np.polyfit(prof[near, 0], prof[near, 1], 2)
        return float(np.polyval(c, x))

    mean_gap = float(np.mean(gap[reg_co]))
    mean_gap_true = float(np.mean(gap_true[reg_co]))
    over = a_co[reg_co].sum(-1) / m_co[reg_co].sum(-1) - 1.0       # ADS / Mitsuba - 1
    over_true = a_co[reg_co].sum(-1) / truth[reg_co].sum(-1) - 1.0
    crease = 1.0 / (1.0 - 0.5) - 1.0                              # F = 1/2 at the crease: ADS is twice physics
    rmse_gap = _rmse(truth, a_co, reg_co)                          # adsref against the analytic truth: the AO gap
    inf_dev = float(np.nanmax(np.abs(np.where(obj_c == floor_o, strip_form_factor(dist, h),
                                              strip_form_factor(dist, D)) - F_c)[obj_c >= 0]))
    prof_dev = float(max(np.max(np.abs(prof_floor[:, 1] - true_floor[:, 1])),
                         np.max(np.abs(prof_wall[:, 1] - true_wall[:, 1]))))

    # interreflections: the same corner with every bounce (Mitsuba's path tracer); the ADS constant ambient
    # stands for sky and bounced light together, so this is the gap a user of ambient actually sees
    gi_spp = 64 if quick else 1024
    say(f"corner with interreflections (path tracer, {gi_spp} spp)")
    with timer("Mitsuba corner (path tracer)"):
        from adsref.harness.mitsuba import render_mitsuba

        gi = render_mitsuba(corner, spp=gi_spp, variant=variant, quiet=True, integrator="path")
    m_gi = np.asarray(gi.rgb, dtype=np.float64)
    over_gi = a_co[reg_co].sum(-1) / m_gi[reg_co].sum(-1) - 1.0
    gi_vs_direct = float(m_gi[reg_co].sum() / m_co[reg_co].sum() - 1.0)

    rx = {r["spp"]: r for r in rows_cx if r["sampler"] == "independent"}
    rxm = {r["spp"]: r for r in rows_cx if r["sampler"] == "multijitter"}
    rom = {r["spp"]: r for r in rows_co if r["sampler"] == "multijitter"}
    headline = {
        "convex_rmse_256_independent": rx[256]["rmse"],
        "convex_rmse_256_multijitter": rxm[256]["rmse"],
        "convex_mean_ratio_256_independent": rx[256]["ratio"],
        "convex_mean_ratio_top_multijitter": rxm[top]["ratio"],
        "convex_mean_rel_err_256_independent": rx[256]["rel"],
        "convex_slope_independent": fits[("convex", "independent")][0],
        "convex_slope_independent_stderr": fits[("convex", "independent")][1],
        "convex_slope_multijitter": fits[("convex", "multijitter")][0],
        "corner_vs_truth_slope_independent": fits[("corner_truth", "independent")][0],
        "corner_vs_truth_slope_multijitter": fits[("corner_truth", "multijitter")][0],
        "corner_rmse_vs_adsref_top": rom[top]["rmse_ads"],
        "corner_rmse_vs_truth_top": rom[top]["rmse_truth"],
        "corner_rmse_adsref_vs_truth": rmse_gap,
        "corner_mean_ratio_vs_truth_top": rom[top]["ratio_truth"],
        "corner_mean_gap": mean_gap,
        "corner_mean_gap_analytic": mean_gap_true,
        "corner_mean_overestimate": float(np.mean(over)),
        "corner_mean_overestimate_analytic": float(np.mean(over_true)),
        "corner_max_gap": float(max(prof_floor[:, 1].max(), prof_wall[:, 1].max())),
        "corner_max_overestimate": float(np.max(1.0 / (1.0 - np.r_[prof_floor[:, 1], prof_wall[:, 1]]) - 1.0)),
        "corner_crease_overestimate_analytic": crease,
        "corner_profile_max_dev": prof_dev,
        "corner_strip_formula_max_dev": inf_dev,
        "corner_wall_height": h,
        "corner_floor_depth": D,
        "adsref_seconds_convex": t_ads_cx,
        "adsref_seconds_corner": t_ads_co,
        "mitsuba_seconds_256_convex": rxm[256]["seconds"],
        "mitsuba_seconds_256_corner": rom[256]["seconds"],
        "top_spp": float(top),
        "corner_gi_mean_overestimate": float(np.mean(over_gi)),
        "corner_gi_p99_overestimate": float(np.percentile(over_gi, 99)),
        "corner_gi_over_direct": gi_vs_direct,
        "corner_gi_spp": float(gi_spp),
    }
    for x in FLOOR_POINTS:
        headline[f"corner_floor_gap_x{x:g}"] = interp(prof_floor, x)
    for y in WALL_POINTS:
        headline[f"corner_wall_gap_y{y:g}"] = interp(prof_wall, y)

    say("figures")
    with timer("figures"):
        figs = _figures(spps, rows_cx, rows_co, fits, a_cx, m_cx, reg_cx, a_co, m_co, truth, reg_co, prof_floor,
                        prof_wall, true_floor, true_wall, h, D, t_ads_cx, t_ads_co, rmse_gap, top)

    s = headline
    fx = fits[("convex", "independent")]
    findings = [
        f"**On a convex object the ADS ambient term is exact**: Mitsuba's `constant` emitter converges to "
        f"`ka A` (ka = kd, A = L): RMSE {s['convex_rmse_256_independent']:.2g} at 256 spp with plain Monte Carlo "
        f"(`independent` sampler; mean ratio Mitsuba / adsref {s['convex_mean_ratio_256_independent']:.4f}, mean "
        f"relative error {s['convex_mean_rel_err_256_independent']:.2%}), falling with slope "
        f"{fx[0]:.3f} +- {fx[1]:.3f} in log RMSE against log spp (1/sqrt(spp): -0.5).  The harness's stratified "
        f"`multijitter` sampler converges faster, slope {s['convex_slope_multijitter']:.2f} (RMSE "
        f"{s['convex_rmse_256_multijitter']:.2g} at 256 spp, mean ratio {s['convex_mean_ratio_top_multijitter']:.5f} "
        f"at {top} spp).",
        f"**In a corner the ADS ambient is too bright**: direct sky light (Mitsuba's `direct` integrator, the light "
        f"the ADS model itself counts) gives `ka A (1 - F)`, F the blocked cosine-weighted fraction (ambient "
        f"occlusion), while ADS keeps `ka A`.  At the crease F = 1/2: **ADS overestimates by "
        f"{crease:.0%}** (measured: up to {s['corner_max_overestimate']:.0%}, gap {s['corner_max_gap']:.3f}); on the "
        f"floor F = (1/2)(1 - x/sqrt(x^2 + h^2)) falls to {s['corner_floor_gap_x0.5']:.3f} at x = h/2, "
        f"{s['corner_floor_gap_x1']:.3f} at x = h and {s['corner_floor_gap_x2']:.3f} at x = 2h (measured; analytic "
        f"{float(strip_form_factor(0.5 * h, h)):.3f}, {float(strip_form_factor(h, h)):.3f}, "
        f"{float(strip_form_factor(2 * h, h)):.3f}); the wall, standing on a floor {D:g} deep, loses about half "
        f"everywhere (F = {s['corner_wall_gap_y0.5']:.3f} at y = h/2).  **Averaged over the view ADS overestimates "
        f"ambient by {s['corner_mean_overestimate']:.0%}** (analytic {s['corner_mean_overestimate_analytic']:.0%}; "
        f"mean gap {s['corner_mean_gap']:.1%} of the ADS value, analytic {s['corner_mean_gap_analytic']:.1%}).",
        f"Mitsuba matches the analytic form factor: the measured gap profile is within {prof_dev:.1e} of it at "
        f"{top} spp, the mean ratio Mitsuba / analytic truth is {s['corner_mean_ratio_vs_truth_top']:.4f}, and its "
        f"error against that truth keeps falling (slope {s['corner_vs_truth_slope_independent']:.2f} independent, "
        f"{s['corner_vs_truth_slope_multijitter']:.2f} multijitter).",
        f"**More samples do not close the gap**: in the corner Mitsuba's RMSE against adsref levels off at "
        f"{s['corner_rmse_vs_adsref_top']:.3f} ({top} spp), the ambient-occlusion gap itself (adsref against the "
        f"analytic truth: {rmse_gap:.3f}), while on the convex object it keeps falling.",
        f"**Interreflections close part of the gap, not all of it**: with every bounce (Mitsuba's path tracer, "
        f"{gi_spp} spp) the corner's surfaces light each other ({s['corner_gi_over_direct']:+.0%} over direct-only), "
        f"and ADS overestimates by {s['corner_gi_mean_overestimate']:.0%} on average ({s['corner_gi_p99_overestimate']:.0%} "
        f"at the 99th percentile, near the crease) instead of {s['corner_mean_overestimate']:.0%}.  Ambient occlusion "
        f"is the upper bound of the error of a constant ambient; bounced light makes the real error smaller, "
        f"but only where the blockers are bright (here kd = ka).",
        f"Cost: adsref renders the ambient term in {t_ads_cx * 1e3:.0f} ms (convex) and {t_ads_co * 1e3:.0f} ms "
        f"(corner) at {W} x {H} pixels; Mitsuba ({variant}) needs {s['mitsuba_seconds_256_convex']:.2f} s and "
        f"{s['mitsuba_seconds_256_corner']:.2f} s at 256 spp.  adsref is exact on the convex object at that cost "
        f"and wrong by the AO gap in the corner at any cost.",
        "Which classic choices agree with physics: **`ka A` with `ka = kd` and A the sky radiance is the physical "
        "ambient of an unoccluded surface** (the π of Lambert cancels: E = π L, L_o = ρ L).  **A constant ambient "
        "that ignores visibility does not**: the error is geometric, not noise, largest in creases and on "
        "surfaces that face other surfaces (a factor 2 of direct sky light at a right-angled crease; less once the "
        "surfaces' bounced light is counted), and only occlusion-aware ambient removes it.  `ka != kd` has no physical counterpart at all (the constant emitter lights the surface "
        "through its albedo kd).",
    ]

    setup = (
        f"Ambient light only: no lights, ambient A, `ka = kd`; Mitsuba's `constant` emitter of radiance A, "
        f"`direct` integrator (one emitter and one BSDF sample with MIS, `hide_emitters`), `diffuse` BSDFs, box "
        f"pixel filter, {variant}.  Images {W} x {H}; spp {', '.join(map(str, spps))}.  Convex: "
        f"`configs/ambient_convex.toml` (a sphere, kd = (0.8, 0.3, 0.2), A = 0.5), errors on the sphere's interior "
        f"pixels ({int(reg_cx.sum())}).  Concave: `configs/ambient_corner.toml`, a floor (y = 0, depth D = {D:g}) "
        f"meeting a wall (z = 0, height h = {h:g}) at a right angle, both {100:g} wide, A = 1; errors on pixels whose "
        f"footprint lies on one plane ({int(reg_co.sum())}; the crease row and the wall's top edge are left out).  "
        f"Analytic truth: `kd A (1 - F)` with the exact finite-rectangle F (Lambert's polygon formula, "
        f"`adsref.lights.incident.rectangle_form_factor`) averaged over a {k_truth} x {k_truth} grid per pixel; the "
        f"infinite-strip formula differs from it by at most {inf_dev:.1e} in view.\n\n"
        "Error measures: RMSE over pixels and channels; mean relative error `sum_c |m - a| / sum_c a`; mean ratio "
        "`sum_c m / sum_c a` (Mitsuba over adsref); gap `1 - sum_c m / sum_c a` (the measured F).  Two samplers: "
        "`multijitter` (the harness's, stratified; `adsref compare` uses it) and `independent` (plain Monte Carlo); "
        "slopes are least-squares fits of log RMSE against log spp (scipy.stats.linregress, with standard error).")

    t_cx = Table("Convex (sphere): Mitsuba against adsref",
                 ["sampler", "spp", "seconds", "RMSE", "mean rel. error", "mean ratio M / adsref - 1"],
                 [[r["sampler"], r["spp"], r["seconds"], r["rmse"], r["rel"], r["ratio"] - 1] for r in rows_cx],
                 note=f"adsref: {t_ads_cx:.3f} s.  The truth is adsref itself (unoccluded: F = 0).")
    t_co = Table("Corner: Mitsuba against adsref and against the analytic truth",
                 ["sampler", "spp", "seconds", "RMSE vs adsref", "RMSE vs analytic", "mean ratio M / adsref",
                  "mean ratio M / analytic - 1"],
                 [[r["sampler"], r["spp"], r["seconds"], r["rmse_ads"], r["rmse_truth"], r["ratio_ads"],
                   r["ratio_truth"] - 1] for r in rows_co],
                 note=f"adsref: {t_ads_co:.3f} s, RMSE against the analytic truth {rmse_gap:.4f} (the AO gap).")
    t_fit = Table("Slope of log RMSE against log spp", ["scene, reference", "sampler", "slope", "std. error"],
                  [[("convex, vs adsref" if sc == "convex" else "corner, vs analytic truth"), sa, v[0], v[1]]
                   for (sc, sa), v in fits.items()],
                  note="Plain Monte Carlo gives -0.5.  Stratification helps smooth integrands (the unoccluded "
                       "cosine lobe) more than ones with visibility edges (the corner).", fmt="{:.3f}")
    pts = [["floor", f"x = {x:g}", float(strip_form_factor(x, h)), interp(true_floor, x),
            s[f"corner_floor_gap_x{x:g}"], float(1 / (1 - strip_form_factor(x, h)) - 1),
            float(1 / (1 - s[f"corner_floor_gap_x{x:g}"]) - 1)] for x in FLOOR_POINTS]
    pts += [["wall", f"y = {y:g}", float(strip_form_factor(y, D)), interp(true_wall, y), s[f"corner_wall_gap_y{y:g}"],
             float(1 / (1 - strip_form_factor(y, D)) - 1), float(1 / (1 - s[f"corner_wall_gap_y{y:g}"]) - 1)]
            for y in WALL_POINTS]
    pts.insert(0, ["crease", "x = y = 0", 0.5, float("nan"), float("nan"), crease, float("nan")])
    t_pts = Table("The gap F at chosen points", ["where", "at", "F, infinite strip", "F, exact (pixel rows)",
                                                 "F, Mitsuba", "ADS overestimate, analytic",
                                                 "ADS overestimate, Mitsuba"], pts,
                  note=f"Mitsuba: multijitter, {top} spp, the mean over each pixel row (a line of constant "
                       f"distance), interpolated by a parabola through the three nearest rows.  Overestimate = "
                       f"ADS / physics - 1 = F / (1 - F).", fmt="{:.4f}")
    sections = [
        Section("Convex object: agreement",
                "With nothing else in view the constant emitter lights the whole hemisphere and Mitsuba returns "
                "`kd A`: the only difference is Monte-Carlo noise, which more samples remove.",
                [t_cx], [figs["convex"]]),
        Section("Corner: the ambient-occlusion gap",
                "ADS gives `ka A` everywhere; physics darkens the floor near the wall and the wall near the floor. "
                "The ratio Mitsuba / adsref is the unoccluded fraction 1 - F.",
                [t_pts], [figs["gap"], figs["profile"]]),
        Section("Error against samples and run time",
                "The convex error and the corner's error against the analytic truth fall with spp; the corner's "
                "error against adsref stops at the gap.  Every Mitsuba render's time is its `load_dict` plus "
                "`render`.",
                [t_co, t_fit], [figs["spp"], figs["time"]]),
    ]
    study = Study(name="ambient", title="Ambient: the ADS ambient term against Mitsuba's constant emitter",
                  setup=setup, findings=findings, headline=headline, sections=sections, timings=timer.seconds)
    study.arrays = {"corner_adsref": a_co, "corner_mitsuba": m_co, "corner_truth": truth, "corner_region": reg_co,
                    "convex_adsref": a_cx, "convex_mitsuba": m_cx, "convex_region": reg_cx}
    return study


def _figures(spps, rows_cx, rows_co, fits, a_cx, m_cx, reg_cx, a_co, m_co, truth, reg_co, prof_floor, prof_wall,
             true_floor, true_wall, h, D, t_ads_cx, t_ads_co, rmse_gap, top) -> dict:
    plt = pyplot()
    figs = {}

    def ratio_img(m, a, region):
        r = np.full(a.shape[:2], np.nan)
        r[region] = _ratio(m, a, region)
        return r

    def pictures(n, size, a, m, region, mitsuba_title, cmap, vmin, vmax):
        """adsref, Mitsuba and their ratio in the first three of ``n`` panels (axes off); returns them and the
        ratio's image for the colour bar."""
        fig, ax = plt.subplots(1, n, figsize=size, constrained_layout=True)
        ax[0].imshow(_srgb(a))
        ax[0].set_title("adsref: ka A")
        ax[1].imshow(_srgb(m))
        ax[1].set_title(mitsuba_title)
        im = ax[2].imshow(ratio_img(m, a, region), cmap=cmap, vmin=vmin, vmax=vmax)
        ax[2].set_title("ratio Mitsuba / adsref")
        for axis in ax:
            axis.set_axis_off()
        return fig, ax, im

    # convex pictures
    fig, ax, im = pictures(3, (9.6, 3.0), a_cx, m_cx, reg_cx, f"Mitsuba constant emitter, {top} spp",
                           "coolwarm", 0.99, 1.01)
    fig.colorbar(im, ax=ax[2], shrink=0.85)
    figs["convex"] = Figure("ambient_convex.png", f"Convex sphere: adsref, Mitsuba (multijitter, {top} spp) and "
                                                  "their ratio on interior pixels (1 up to noise).", fig)

    # corner gap map
    fig, ax, im = pictures(4, (13, 3.0), a_co, m_co, reg_co, f"Mitsuba, {top} spp", "viridis", 0.4, 1.0)
    ax[3].imshow(ratio_img(truth, a_co, reg_co), cmap="viridis", vmin=0.4, vmax=1.0)
    ax[3].set_title("analytic 1 - F")
    fig.colorbar(im, ax=list(ax[2:]), shrink=0.85, label="unoccluded fraction")
    figs["gap"] = Figure("ambient_corner_gap.png", "The corner: adsref (constant ambient), Mitsuba (ambient "
                                                    "occlusion included), their ratio and the analytic 1 - F "
                                                    "(pixels off one plane left blank).", fig)

    # profile
    fig, ax = plt.subplots(1, 2, figsize=(10, 3.8), constrained_layout=True)
    x = np.linspace(0, max(3.0 * h, prof_floor[:, 0].max() * 1.05), 300)
    ax[0].plot(x, strip_form_factor(x, h), "k-", lw=1.2, label="analytic ½(1 − x/√(x²+h²))")
    ax[0].plot(true_floor[:, 0], true_floor[:, 1], "c.", ms=4, label="exact finite wall (pixel rows)")
    ax[0].plot(prof_floor[:, 0], prof_floor[:, 1], "o", mfc="none", color="C3", ms=5,
               label=f"Mitsuba {top} spp (row means)")
    ax[0].axhline(0, color="C0", ls="--", label="ADS: no gap")
    ax[0].set_xlabel("distance x from the wall (h = 1)")
    ax[0].set_ylabel("gap F = 1 − Mitsuba / adsref")
    ax[0].set_title("floor")
    ax[0].set_ylim(-0.03, 0.55)
    ax[0].legend(fontsize=8)
    y = np.linspace(0, h, 200)
    ax[1].plot(y, strip_form_factor(y, D), "k-", lw=1.2, label=f"analytic ½(1 − y/√(y²+D²)), D = {D:g}")
    ax[1].plot(true_wall[:, 0], true_wall[:, 1], "c.", ms=4, label="exact finite floor (pixel rows)")
    ax[1].plot(prof_wall[:, 0], prof_wall[:, 1], "o", mfc="none", color="C3", ms=5, label=f"Mitsuba {top} spp")
    ax[1].axhline(0, color="C0", ls="--", label="ADS: no gap")
    ax[1].set_xlabel("height y on the wall")
    ax[1].set_title("wall")
    ax[1].set_ylim(-0.03, 0.55)
    ax[1].legend(fontsize=8, loc="center right")
    figs["profile"] = Figure("ambient_corner_profile.png", "The gap against distance from the crease: Mitsuba's "
                                                           "row means against the analytic form factor; ADS has "
                                                           "none.", fig)

    def col(rows, sampler, key):
        return np.array([r[key] for r in rows if r["sampler"] == sampler])

    style = {"multijitter": "-", "independent": "--"}
    mark = {"multijitter": "o", "independent": "s"}
    s = np.array(spps, dtype=float)
    fig, ax = plt.subplots(figsize=(6.8, 4.6), constrained_layout=True)
    for sa in SAMPLERS:
        ax.loglog(s, col(rows_cx, sa, "rmse"), style[sa], marker=mark[sa], color="C0",
                  label=f"convex vs adsref, {sa} (slope {fits[('convex', sa)][0]:.2f})")
        ax.loglog(s, col(rows_co, sa, "rmse_ads"), style[sa], marker=mark[sa], color="C3",
                  label=f"corner vs adsref, {sa}")
        ax.loglog(s, col(rows_co, sa, "rmse_truth"), style[sa], marker=mark[sa], color="C2",
                  label=f"corner vs analytic AO, {sa} (slope {fits[('corner_truth', sa)][0]:.2f})")
    ax.axhline(rmse_gap, color="C3", ls=":", lw=1, label=f"AO gap (adsref vs analytic) {rmse_gap:.3f}")
    e0 = col(rows_cx, "independent", "rmse")[0]
    ax.loglog(s, e0 * s ** -0.5, color="gray", lw=0.8, ls="-.", label="∝ spp^-1/2")
    ax.set_xlabel("samples per pixel")
    ax.set_ylabel("RMSE")
    ax.set_title("Error against spp")
    ax.legend(fontsize=7)
    figs["spp"] = Figure("ambient_error_spp.png", "RMSE against spp: the convex object and the corner against "
                                                  "the analytic truth keep falling; the corner against adsref "
                                                  "levels off at the ambient-occlusion gap.", fig)

    fig, ax = plt.subplots(figsize=(6.8, 4.6), constrained_layout=True)
    for sa in SAMPLERS:
        ax.loglog(col(rows_cx, sa, "seconds"), col(rows_cx, sa, "rmse"), style[sa], marker=mark[sa], color="C0",
                  label=f"Mitsuba convex, {sa}")
        ax.loglog(col(rows_co, sa, "seconds"), col(rows_co, sa, "rmse_truth"), style[sa], marker=mark[sa],
                  color="C2", label=f"Mitsuba corner vs analytic AO, {sa}")
    ax.loglog([t_ads_co], [rmse_gap], "*", ms=14, color="C3", label=f"adsref corner ({t_ads_co * 1e3:.0f} ms): AO gap")
    lo = min(min(r["rmse"] for r in rows_cx), min(r["rmse_truth"] for r in rows_co)) / 3
    ax.loglog([t_ads_cx], [lo], "v", ms=11, color="C0", clip_on=False,
              label=f"adsref convex ({t_ads_cx * 1e3:.0f} ms): exact (RMSE 0, drawn at the axis)")
    ax.set_ylim(bottom=lo / 2)
    ax.set_xlabel("run time (s)")
    ax.set_ylabel("RMSE against the physical truth")
    ax.set_title("Error against run time")
    ax.legend(fontsize=7, loc="lower left")
    figs["time"] = Figure("ambient_error_time.png", "Error against run time: Mitsuba renders against the physical "
                                                    "truth; adsref's renders as single points.", fig)
    return figs
