"""Classic shadow maps (``[render] shadows = "map"``), drawn with adsref's own rasterizer.

Per light a depth image seen from the light (Williams, "Casting curved shadows
on curved surfaces", SIGGRAPH 1978): orthographic and fitted to the scene's
extent across the light for directional lights (and the lecture's area light,
whose beam is directional), perspective over the cone for spot lights, a cube
map (six 90-degree faces, as OpenGL's ``GL_TEXTURE_CUBE_MAP``) for point
lights and, from its centre, for the rectangle light.  The rasterizer decides
which triangle covers each texel centre (every face, no culling); the texel's
depth is then exact, the distance along the texel's ray to that triangle's
plane (radial from the light for perspective maps, along the light's axis for
orthographic ones).

A shaded point ``P`` with depth ``d`` (the same measure) is lit where
``d <= D(texel) + b`` with the bias, in texels of the point's own texel
footprint ``tau`` (the world size of one texel at ``P``; scale-free):
``b = tau (bias + slope_bias tan theta)``, ``theta`` the angle between the
normal and the light (the slope-scaled bias of ``glPolygonOffset``).  With
``normal_offset``, ``P`` first moves ``normal_offset tau`` along its normal
(Holbert, "Normal offset shadows", 2011).  ``pcf = k`` averages the k x k
nearest texels' comparisons (percentage-closer filtering, Reeves, Salesin &
Cook, SIGGRAPH 1987); cube faces clamp at their edges.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from adsref.geometry.vectors import dot
from adsref.pipeline.cameras import CameraFrame, camera_frame, image_plane_maps
from adsref.pipeline.raster import prepare_raster, rasterize_spans, setup_triangles
from adsref.scene.model import AreaLight, Camera, DirectionalLight, Light, RectangleLight, ShadowMapSettings, SpotLight

BAND_TEXELS = 1 << 21          # texels rasterized at once
CUBE_AXES = ((1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, 1), (0, 0, -1))
CUBE_UPS = ((0, -1, 0), (0, -1, 0), (0, 0, 1), (0, 0, -1), (0, -1, 0), (0, -1, 0))   # OpenGL's cube-face bases


@dataclass
class DepthMap:
    """One depth image from a light: ``depth`` (size, size) float32 (``inf`` where nothing was drawn; float32's
    relative 6e-8 is far below the one-texel default bias)."""

    frame: CameraFrame
    depth: np.ndarray

    @property
    def size(self) -> int:
        return self.depth.shape[0]


def render_depth(vertices: np.ndarray, faces: np.ndarray, cam: Camera, size: int, bounds) -> DepthMap:
    """The depth map of triangles ``vertices[faces]`` (float64) seen by ``cam`` at ``size`` x ``size`` texels."""
    frame = camera_frame(cam, size, size, bounds)
    hom = np.concatenate([vertices, np.ones((len(vertices), 1))], axis=1)
    tris = setup_triangles(hom @ frame.view_proj.T, -(hom @ frame.view[2]), faces, size, size, cull_back=False,
                           perspective=frame.perspective)
    depth = np.full((size, size), np.inf, dtype=np.float32)
    if len(tris) == 0:
        return DepthMap(frame, depth)
    prepare_raster(tris, size, size)
    table = np.stack(_depth_coefficients(frame, vertices, faces), axis=1)[tris.parent]   # (R, 4) per raster tri
    (ax, bx), (ay, by) = image_plane_maps(frame)
    rows = max(1, BAND_TEXELS // size)
    for r0 in range(0, size, rows):
        r1 = min(size, r0 + rows)
        vis, _ = rasterize_spans(tris, size, size, (r0, r1), with_spans=False)
        hit = np.flatnonzero(vis >= 0)                        # only covered texels get a depth
        k, a, b, c = table[vis.ravel()[hit]].T
        sx = (hit % size + 0.5) * ax + bx
        sy = (hit // size + r0 + 0.5) * ay + by
        den = a * sx + b * sy + c
        with np.errstate(divide="ignore", invalid="ignore"):
            t = k / den * np.sqrt(sx * sx + sy * sy + 1.0) if frame.perspective else k + den   # radial: t |d|
        depth[r0:r1].ravel()[hit] = np.where(np.isfinite(t) & (t >= 0), t, np.inf)
    return DepthMap(frame, depth)


def _depth_coefficients(frame: CameraFrame, vertices: np.ndarray, faces: np.ndarray):
    """Per triangle, the depth of its plane along a texel's ray, as ``(k, a, b, c)`` (F,) each.

    The ray through image-plane point ``(sx, sy)`` meets the plane ``m.(x - p0) = 0`` at
    perspective: ``t = m.(p0 - eye) / m.(sx right + sy up + forward) = k / (a sx + b sy + c)``;
    orthographic (from ``eye + sx right + sy up`` along ``forward``): ``t = k + a sx + b sy`` with
    ``k = m.(p0 - eye) / m.f``, ``a = -m.right / m.f``, ``b = -m.up / m.f`` (``c = 0``).
    """
    V = vertices[faces]
    m = np.cross(V[:, 1] - V[:, 0], V[:, 2] - V[:, 0])               # (F, 3), unnormalized is enough
    mp = np.einsum("fc,fc->f", m, V[:, 0] - frame.eye)
    mr, mu, mf = m @ frame.right, m @ frame.up, m @ frame.forward
    if frame.perspective:
        return mp, mr, mu, mf
    with np.errstate(divide="ignore", invalid="ignore"):
        return mp / mf, -mr / mf, -mu / mf, np.zeros(len(faces))


def lookup(m: DepthMap, P: np.ndarray, n: np.ndarray, l: np.ndarray, settings: ShadowMapSettings) -> np.ndarray:
    """Visibility (N,) in [0, 1] of points ``P`` (3, N, float64) with normals ``n`` and unit light vectors ``l``."""
    fr = m.frame
    (ax, bx), (ay, by) = image_plane_maps(fr)
    texel = 2.0 * fr.half_h / m.size                       # perspective: per unit forward distance
    q = P - fr.eye[:, None]
    z = fr.forward @ q
    tau = texel * np.abs(z) if fr.perspective else np.full(P.shape[1], texel)
    if settings.normal_offset > 0:
        P = P + n * (settings.normal_offset * tau)
        q = P - fr.eye[:, None]
        z = fr.forward @ q
    cos = np.clip(dot(n, l), 1e-6, 1.0)
    bias = tau * (settings.bias + settings.slope_bias * np.sqrt(1 - cos * cos) / cos)
    x, y = fr.right @ q, fr.up @ q
    if fr.perspective:
        with np.errstate(divide="ignore", invalid="ignore"):
            x, y = x / z, y / z
        d = np.sqrt(dot(q, q))
    else:
        d = z
    X, Y = (x - bx) / ax, (y - by) / ay                    # pixel coordinates: texel j covers [j, j + 1)
    r = (settings.pcf - 1) // 2
    lit = np.zeros(P.shape[1])
    ok = np.isfinite(X) & np.isfinite(Y)
    Xc, Yc = np.where(ok, X, 0), np.where(ok, Y, 0)
    for di in range(-r, r + 1):                            # the k x k kernel: loop over offsets, not points
        for dj in range(-r, r + 1):
            j = np.clip(np.floor(Xc).astype(np.int64) + dj, 0, m.size - 1)
            i = np.clip(np.floor(Yc).astype(np.int64) + di, 0, m.size - 1)
            lit += d <= m.depth[i, j] + bias
    vis = lit / (2 * r + 1) ** 2
    inside = ok & (X >= 0) & (X < m.size) & (Y >= 0) & (Y < m.size)
    if fr.perspective:
        inside &= z > 0
    return np.where(inside, vis, 1.0)                       # outside the map: nothing was drawn, lit


class LightMaps:
    """The shadow map(s) of one light: one :class:`DepthMap`, or six cube faces (point and rectangle lights)."""

    def __init__(self, light: Light, vertices: np.ndarray, faces: np.ndarray, bounds, size: int):
        self.source = None                   # what the maps were drawn from (set by their cache)
        self.cube = not isinstance(light, (DirectionalLight, AreaLight, SpotLight)) or \
            (isinstance(light, SpotLight) and light.outer > 80)
        if self.cube:
            pos = np.asarray(light.center if isinstance(light, RectangleLight) else light.position, np.float64)
            self.position = pos
            self.maps = [render_depth(vertices, faces, Camera(position=tuple(pos), target=tuple(pos + a), up=u,
                                                              fov=90.0), size, bounds)
                         for a, u in zip(CUBE_AXES, CUBE_UPS)]
        elif isinstance(light, SpotLight):
            pos = np.asarray(light.position, np.float64)
            axis = np.asarray(light.direction, np.float64)
            cam = Camera(position=tuple(pos), target=tuple(pos + axis), up=_perpendicular(axis),
                         fov=min(2.0 * light.outer * 1.02 + 1.0, 170.0))
            self.maps = [render_depth(vertices, faces, cam, size, bounds)]
        else:
            self.maps = [render_depth(vertices, faces, _fitted_orthographic(light.direction, vertices), size,
                                      bounds)]

    def visibility(self, P: np.ndarray, n: np.ndarray, l: np.ndarray, settings: ShadowMapSettings) -> np.ndarray:
        """Visibility (N,) of points ``P`` (3, N) with normals ``n`` and unit light vectors ``l`` (3, N), looked up
        with ``settings``' bias, normal offset and PCF kernel."""
        if not self.cube:
            return lookup(self.maps[0], P, n, l, settings)
        q = P - self.position[:, None]
        axis = np.argmax(np.abs(q), axis=0)
        face = 2 * axis + (np.take_along_axis(q, axis[None], 0)[0] < 0)
        vis = np.ones(P.shape[1])
        for k in range(6):                                 # six faces: a loop over maps, not points
            sel = np.flatnonzero(face == k)
            if len(sel):
                vis[sel] = lookup(self.maps[k], P[:, sel], n[:, sel], l[:, sel], settings)
        return vis


def _perpendicular(axis: np.ndarray) -> tuple[float, float, float]:
    """An up vector not parallel to ``axis``."""
    a = axis / np.linalg.norm(axis)
    return (0.0, 1.0, 0.0) if abs(a[1]) < 0.9 else (1.0, 0.0, 0.0)


def _fitted_orthographic(direction, vertices: np.ndarray) -> Camera:
    """An orthographic view along ``direction`` whose square window holds every vertex (the receivers and
    occluders), from a plane in front of all of them."""
    d = np.asarray(direction, np.float64)
    d = d / np.linalg.norm(d)
    up = np.asarray(_perpendicular(d))
    s = np.cross(d, up)
    s /= np.linalg.norm(s)
    u = np.cross(s, d)
    lo, hi = vertices.min(axis=0), vertices.max(axis=0)
    c = (lo + hi) / 2
    x, y, z = (vertices - c) @ s, (vertices - c) @ u, (vertices - c) @ d
    cx, cy = (x.max() + x.min()) / 2, (y.max() + y.min()) / 2
    half = max(x.max() - x.min(), y.max() - y.min()) / 2 * 1.001 + 1e-300
    target = c + cx * s + cy * u
    back = -z.min() * 1.01 + half * 1e-3 + 1e-300      # in front of every vertex
    return Camera(position=tuple(target - back * d), target=tuple(target), up=tuple(u), type="orthographic",
                  height=2 * half, near=0.0, far=float(back + z.max() * 1.01 + half * 1e-3 + 1e-300))
