"""Which samples are shaded in float64, and their float64 positions and normals (``geometry_precision``).

Per-sample Phong shading runs in float32, except where float32 cannot resolve the light vector or the sign of
``n.l``.  With ``geometry_precision = "auto"`` (the default) a raster triangle is shaded in float64 when either
bound below says float32 may fail on it; ``"float64"`` shades every triangle so, ``"float32"`` none.

- Positions: the reconstructed ``P = w d`` carries a few ulp of ``|P|`` times the spread ``q_max / q_min`` of
  ``q = 1/w`` over the triangle, so ``L - P`` has a relative error ``~ eps kappa`` with
  ``kappa = (q_max / q_min) |P| / |L - P|``; float64 where ``kappa > KAPPA_FLOAT32``.
- Normals: float32 normals and light vectors give ``n.l`` an absolute error of a few 1e-7, so where a light lies
  nearly in a triangle's plane (``n.l = h / |L - P|`` below ``NDOTL_MIN`` somewhere on it; for a directional
  light ``|n.l|``) float32 cannot tell the lit side, and the specular cut-off it gates (``spec = 0`` where
  ``n.l <= 0``) flips: a point light 1e-9 above a plane lost its highlight on some pixels.  There the normal
  planes, ``n.l`` and the whole lighting run in float64, from the world-space normals rotated in float64.
"""

from __future__ import annotations

import numpy as np

from adsref.backends.arrays import NUMPY
from adsref.geometry.world import Geometry
from adsref.lights.incident import extent
from adsref.pipeline.attributes import Rotated, vertex_planes
from adsref.pipeline.cameras import CameraFrame, image_plane
from adsref.pipeline.raster import Fragments, Triangles, plane_origin
from adsref.lights import point, spot
from adsref.lights.types import module_for
from adsref.scene.model import Light
from adsref.shaders import surface

KAPPA_FLOAT32 = 32.0     # float64 positions where the float32 error bound on L - P exceeds 32 ulp
NDOTL_MIN = 2.0 ** -16   # float64 normals where |n.l| may fall below this: float32's error (~4e-7) is then < 3 %


def precise_triangles(lights: tuple[Light, ...], geo: Geometry, frame: CameraFrame, tris: Triangles) -> np.ndarray:
    """Raster triangles (R,) bool whose samples need float64 (the two bounds of the module docstring)."""
    flag = np.zeros(len(tris), dtype=bool)
    if len(tris) == 0 or not lights:
        return flag
    grazing = _grazing_faces(lights, geo)
    if grazing is not None:
        flag |= grazing[tris.parent]
    if not _positions_safe(lights, geo, frame, tris):
        flag |= _positions_unresolved(lights, geo, frame, tris)
    return flag


def _grazing_faces(lights, geo: Geometry) -> np.ndarray | None:
    """Faces (F,) where ``|n.l|`` may fall below :data:`NDOTL_MIN` for some light, or None if none may.

    Directional lights and the lecture's area light: ``|n_f . l|``.  Point and spot lights: ``n.l`` over a flat
    face is at least ``h / far``, ``h = |n_f . L - d_f|`` the light's distance to the face's plane and ``far``
    bounded by the scene's bounding ball (``|L - centre| + radius``).  The rectangle light's direction is its
    irradiance vector, which no plane through its receiver contains.

    Only flat faces count: where a face's vertex normals depart from its plane's normal by more than
    :data:`NDOTL_MIN`, the interpolated ``n.l`` sweeps through 0 across the face (a curved surface's terminator),
    the band where float32 could misjudge it is a thin line, and the truth itself changes sign there.
    """
    hit = None
    for light in lights:
        kind = module_for(light)
        if hasattr(kind, "unit_to_light"):          # directional and the lecture's area light
            key = ("grazing", "direction", tuple(float(c) for c in kind.unit_to_light(light)))
        elif kind in (point, spot):
            key = ("grazing", "position", tuple(float(c) for c in light.position))
        else:
            continue
        near = geo.derived(key, lambda: _grazing_light(geo, key[1], np.array(key[2])))   # per light, kept
        if near is not None:
            hit = near if hit is None else hit | near
    return hit if hit is not None and np.any(hit) else None


def _grazing_light(geo: Geometry, kind: str, value: np.ndarray) -> np.ndarray | None:
    """:func:`_grazing_faces` of one light: its unit direction ``value`` (``kind = "direction"``) or its position
    (``"position"``); None where no face grazes it."""
    fn = geo.face_normals
    if kind == "direction":
        near = np.abs(fn @ value) < NDOTL_MIN
    else:
        centre, radius = geo.bounds
        near = np.abs(fn @ value - geo.plane_offsets) < NDOTL_MIN * (np.linalg.norm(value - centre) + radius)
    return _flat(geo, near) if np.any(near) else None


def _flat(geo: Geometry, faces: np.ndarray) -> np.ndarray:
    """``faces`` (F,) bool, kept only where every vertex normal lies within :data:`NDOTL_MIN` of the face's
    normal."""
    idx = np.flatnonzero(faces)
    vn = geo.normals[geo.faces[idx]]                           # (n, 3 vertices, 3)
    fn = geo.face_normals[idx][:, None, :]
    spread = np.abs(vn - fn).max(axis=(1, 2))
    out = np.zeros_like(faces)
    out[idx[spread <= NDOTL_MIN]] = True
    return out


def _positions_safe(lights, geo: Geometry, frame: CameraFrame, tris: Triangles) -> bool:
    """The whole scene's bounding ball and the spread of ``1/w`` over all triangles: usually no triangle can come
    near the position bound (and directional lights use no position)."""
    balls = [b for b in (extent(light) for light in lights) if b is not None]
    if not balls:
        return True
    centre, radius = geo.bounds
    reach = np.linalg.norm(centre - frame.eye) + radius
    gap = min(np.linalg.norm(centre - lc) - radius - lr for lc, lr in balls)
    spread = 1.0
    if frame.perspective:
        qmin = float(np.min(tris.q))
        spread = float(np.max(tris.q)) / qmin if qmin > 0 else np.inf
    return gap > 0 and spread * reach / gap <= KAPPA_FLOAT32


def _positions_unresolved(lights, geo: Geometry, frame: CameraFrame, tris: Triangles) -> np.ndarray:
    """Triangles with ``kappa = (q_max / q_min) |P| / |L - P| > KAPPA_FLOAT32`` for some light (or a light touching
    them).  With a bounding ball of each triangle (centre ``c``, radius ``rho``) and of each light:
    ``|P| <= |c| + rho``, and ``|L - P|`` is at least the larger of ``|L - c| - rho`` and the light's distance to
    the triangle's plane, less the light's radius.  Directional lights do not use ``P``."""
    spread = 1.0
    if frame.perspective:
        qmin = np.min(tris.q, axis=1)
        with np.errstate(divide="ignore"):
            spread = np.where(qmin > 0, np.max(tris.q, axis=1) / qmin, np.inf)
    V = geo.vertices[geo.faces[tris.parent]] - frame.eye         # parent triangles (clipped pieces lie inside)
    c = (V[:, 0] + V[:, 1] + V[:, 2]) / 3
    rho = np.sqrt(np.max(np.sum((V - c[:, None]) ** 2, axis=2), axis=1))
    reach = np.sqrt(np.sum(c * c, axis=1)) + rho
    fn = geo.face_normals[tris.parent]
    gap = np.full(len(tris), np.inf)
    for lc, lr in (b for b in (extent(light) for light in lights) if b is not None):
        rel = lc - frame.eye
        ball = np.sqrt(np.sum((c - rel) ** 2, axis=1)) - rho
        plane = np.abs(np.sum(fn * (rel - V[:, 0]), axis=1))
        gap = np.minimum(gap, np.maximum(ball, plane) - lr)
    with np.errstate(divide="ignore", invalid="ignore"):
        kappa = np.where(gap > 0, spread * reach / gap, np.inf)
    return ~(kappa <= KAPPA_FLOAT32)


class Float64Samples:
    """Float64 depth and normal planes of every raster triangle, and the positions and normals they give."""

    def __init__(self, tris: Triangles, geo: Geometry, frame: CameraFrame, rotation: np.ndarray,
                 face_normals: np.ndarray, two_sided: bool, screen_space: bool):
        """``face_normals`` (R, 3) float64: each raster triangle's own normal in the camera's frame (flipped on
        the back faces of two-sided scenes), the fallback where interpolated normals cancel."""
        self.frame = frame
        build = tris.plane_builder or vertex_planes             # the setup's backend (numpy or drjit: the same floats)
        depth = [] if frame.perspective else [(None, None)]
        planes = build(tris, geo, depth, frame.perspective, screen_space, dtype=np.float64)
        self.depth = np.ascontiguousarray(planes[:, 0, :].T)   # (3, R): 1/w (the denominator) or the view depth
        self.X0, self.Y0 = plane_origin(tris)
        flip = Rotated(geo.normals, -rotation) if two_sided and np.any(tris.back) else None
        normals = [(Rotated(geo.normals, rotation), flip)]      # world-space vertex normals, rotated in float64
        self.normal_table = np.ascontiguousarray(build(tris, geo, normals, frame.perspective, screen_space,
                                                       dtype=np.float64)[:, :3, :])   # (R, 3, 3)
        self.face_normals = face_normals

    def _sample_xy(self, frag: Fragments, sel: np.ndarray | None):
        span, off = np.repeat(np.arange(len(frag.tri)), frag.length), frag.offset
        if sel is not None:
            span, off = span[sel], off[sel]
        off = off.astype(np.float64)       # after the selection: one pass over the selected samples only
        t = frag.tri[span]
        return t, frag.col[span] + 0.5 + off, frag.row[span] + 0.5

    def positions(self, frag: Fragments, sel: np.ndarray | None = None) -> np.ndarray:
        """Camera-frame positions (3, M) float64 of the samples ``sel`` (all by default)
        (:func:`adsref.shaders.surface.positions`)."""
        t, x, y = self._sample_xy(frag, sel)
        pl = np.take(self.depth, t, axis=1)                   # (3 [a, b, c], M)
        depth = surface.plane_value(pl, x - np.take(self.X0, t), y - np.take(self.Y0, t))
        sx, sy = image_plane(self.frame, x, y, np.float64)
        return surface.positions(NUMPY, sx, sy, depth, self.frame.perspective)

    def normals(self, frag: Fragments, sel: np.ndarray | None = None) -> np.ndarray:
        """Unit camera-frame normals (3, M) float64 of the samples ``sel``: the interpolated vertex normals
        renormalized, the triangle's own where they cancel (:func:`adsref.shaders.surface.precise_normals`)."""
        t, x, y = self._sample_xy(frag, sel)
        pl = self.normal_table[t]                             # (M, 3 [nx, ny, nz], 3 [a, b, c])
        planes = [[pl[:, k, j] for j in range(3)] for k in range(3)]
        face = lambda mask: self.face_normals[t[mask]].T      # noqa: E731
        return surface.precise_normals(NUMPY, planes, x - self.X0[t], y - self.Y0[t], face)
