"""The ambient study's theory: the strip form factor, the corner's exact direct-only image (Lambert's polygon
formula per pixel footprint), the error measures, and the gap profiles read from the images."""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from adsref.geometry.world import cached_geometry
from adsref.lights.rectangle import rectangle_form_factor
from adsref.pipeline.cameras import camera_frame, image_plane
from adsref.scene.model import RectangleLight, Scene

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




@dataclasses.dataclass
class CornerTruth:
    """The corner's analytic truth (:func:`corner_truth`): the image, the pixels whose footprint lies on one
    quad (``pure``), and at pixel centres the exact F, the quad hit and the distance to the other quad's plane."""

    image: np.ndarray
    pure: np.ndarray
    F: np.ndarray
    obj: np.ndarray
    dist: np.ndarray


def corner_truth(scene: Scene, k: int = 8) -> CornerTruth:
    """The physically exact direct-only image of a scene of planes under a constant emitter:
    ``kd A (1 - F)`` averaged over a ``k x k`` grid per pixel (Mitsuba's box filter averages the footprint).

    ``pure``: the whole footprint lies on one quad, tested on a 5 x 5 grid that includes the pixel's corners
    and borders (each quad's visible part projects to a convex region in the corner's views, so its corners
    decide; an edge just inside a border, as the wall's top edge 1.5 % into a row at 160 x 120, escapes a
    midpoint grid but not the border rays)."""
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
    return CornerTruth(truth, pure, F_c, obj_c, dist)


# ---- error measures


def rmse(a, b, region) -> float:
    """``sqrt(mean((a - b)^2))`` over the pixels of ``region`` and the channels."""
    d = (np.asarray(a, dtype=np.float64) - b)[region]
    return float(np.sqrt(np.mean(d * d)))


def ratio(m, a, region) -> np.ndarray:
    """Per pixel of ``region``: ``sum_c m / sum_c a``."""
    return np.asarray(m, dtype=np.float64)[region].sum(-1) / np.asarray(a, dtype=np.float64)[region].sum(-1)


def slope(spp, err) -> tuple[float, float]:
    """Slope and its standard error of log err against log spp (``scipy.stats.linregress``)."""
    from scipy import stats

    r = stats.linregress(np.log(spp), np.log(err))
    return float(r.slope), float(r.stderr)


# ---- the gap, read from the images


def row_profile(gap, obj, dist, region, o):
    """Mean gap per image row over the pixels of object ``o`` in ``region`` (a row is a line of constant
    distance to the other plane when the camera looks straight at the wall); sorted by distance."""
    rows = []
    for i in range(gap.shape[0]):
        sel = region[i] & (obj[i] == o)
        if sel.sum() >= 3:
            rows.append((float(np.mean(dist[i][sel])), float(np.mean(gap[i][sel])), int(sel.sum())))
    rows.sort()
    return np.array(rows).reshape(-1, 3)


def profile_at(prof: np.ndarray, x: float) -> float:
    """The profile at ``x``: the parabola through the three rows nearest ``x`` (curvature-free to O(dx^3))."""
    if len(prof) < 3 or not prof[0, 0] <= x <= prof[-1, 0]:
        return float("nan")
    near = np.sort(np.argsort(np.abs(prof[:, 0] - x))[:3])
    c = np.polyfit(prof[near, 0], prof[near, 1], 2)
    return float(np.polyval(c, x))


@dataclasses.dataclass
class Gap:
    """The corner's gap ``1 - Mitsuba / adsref`` (and ``1 - truth / adsref``) as row profiles per plane, the
    corner's dimensions ``h`` (wall height) and ``D`` (floor depth), and the summary numbers."""

    prof_floor: np.ndarray
    prof_wall: np.ndarray
    true_floor: np.ndarray
    true_wall: np.ndarray
    h: float
    D: float
    mean_gap: float
    mean_gap_true: float
    over: np.ndarray        # ADS / Mitsuba - 1 per pixel
    over_true: np.ndarray   # ADS / truth - 1 per pixel
    rmse_gap: float         # adsref against the analytic truth: the AO gap
    inf_dev: float          # the infinite-strip formula against the exact F, in view
    prof_dev: float         # Mitsuba's profile against the truth's

    crease = 1.0 / (1.0 - 0.5) - 1.0    # F = 1/2 at the crease: ADS is twice physics


def _extent(q: Quad, axis: int) -> float:
    """The quad's extent along world ``axis``."""
    return float(np.ptp(np.array([q.corner, q.corner + q.e1, q.corner + q.e2])[:, axis]))


def gap(corner: Scene, a_co: np.ndarray, m_co: np.ndarray, truth: CornerTruth, reg_co: np.ndarray) -> Gap:
    """The gap of Mitsuba's corner render ``m_co`` (and of the truth) against adsref's ``a_co`` on ``reg_co``."""
    g = np.zeros(a_co.shape[:2])
    g[reg_co] = 1.0 - ratio(m_co, a_co, reg_co)
    g_true = np.zeros(a_co.shape[:2])
    g_true[reg_co] = 1.0 - ratio(truth.image, a_co, reg_co)
    quads = scene_quads(corner)
    floor_o = int(np.argmax([abs(q.n[1]) for q in quads]))   # the plane facing up; the other is the wall
    wall_o = 1 - floor_o
    profs = [row_profile(x, truth.obj, truth.dist, reg_co, o) for x in (g, g_true) for o in (floor_o, wall_o)]
    h, D = _extent(quads[wall_o], 1), _extent(quads[floor_o], 2)
    strip = np.where(truth.obj == floor_o, strip_form_factor(truth.dist, h), strip_form_factor(truth.dist, D))
    return Gap(*profs, h=h, D=D, mean_gap=float(np.mean(g[reg_co])), mean_gap_true=float(np.mean(g_true[reg_co])),
               over=a_co[reg_co].sum(-1) / m_co[reg_co].sum(-1) - 1.0,
               over_true=a_co[reg_co].sum(-1) / truth.image[reg_co].sum(-1) - 1.0,
               rmse_gap=rmse(truth.image, a_co, reg_co),
               inf_dev=float(np.nanmax(np.abs(strip - truth.F)[truth.obj >= 0])),
               prof_dev=float(max(np.max(np.abs(profs[0][:, 1] - profs[2][:, 1])),
                                  np.max(np.abs(profs[1][:, 1] - profs[3][:, 1])))))
