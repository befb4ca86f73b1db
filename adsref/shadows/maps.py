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

Drawing a map keeps, per texel, only the covering triangle (on drjit's kernel
where it works, :mod:`adsref.backends.drjit_depth`, else numpy's
rasterizer; the same texels), and happens where a lookup first needs it (a
cube face no point projects to is never drawn); a texel's depth is evaluated,
by the same float64 formula, where a lookup first asks for it and kept as
float32, so a render pays for the texels its points project to, and a sweep
over bias and PCF reads them back.  A cube map's lookup takes every point at
once, each with its face's axes (the faces share eye, window and projection).

The lookup (:func:`look_up`: projection, bias and PCF) and the depth formula (:func:`plane_depth`) are written
once over the ``ops`` arrays of :mod:`adsref.backends.arrays`, as the lighting is: numpy runs them here, the drjit
Phong kernel records them (:mod:`adsref.backends.drjit_maps`), so both give the same numbers by construction.
What differs is where the depths come from: numpy reads them through this host cache; the kernel draws, per
map, the rectangle of texels its points reach and evaluates those depths at once, kept on the map
(:attr:`DepthMap.kernel_depths`).
"""

from __future__ import annotations

import threading
from dataclasses import dataclass

import numpy as np

from adsref.backends.arrays import NUMPY, choose, const_vec, dot
from adsref.lights.types import module_for
from adsref.pipeline.cameras import CameraFrame, camera_frame, image_plane_maps
from adsref.pipeline import raster
from adsref.pipeline.raster import Triangles, rasterize_spans
from adsref.scene.model import Camera, Light, ShadowMapSettings

BAND_TEXELS = 1 << 21          # texels rasterized at once
# texels of a map drawn at once where a lookup first needs them: 512 rows of a 2048^2 map.  Bands of 64 rows
# drew a third of the rows for comparisons/bench_shadows.py's view, but each drjit call's fixed cost (its syncs,
# ~4 ms on 2 loaded cores) ate the saving: the cold render took 740 ms with them, 618 ms with whole faces (none:
# 131 ms).  With the cheaper drawing of drjit_depth's runs the three faces its points fall in need rows 0-515,
# 0-601 and 0-827 of 2048: cold medians (7 each, alternating, loaded) 289-318 ms with 512 rows against
# 326-342 ms with whole faces, 323-341 with 256 rows, 328-356 with 128 (the spot light's map: 254-268 against
# 271-278)
LAZY_BAND_TEXELS = 1 << 20
CUBE_AXES = ((1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, 1), (0, 0, -1))
CUBE_UPS = ((0, -1, 0), (0, -1, 0), (0, 0, 1), (0, 0, -1), (0, -1, 0), (0, -1, 0))   # OpenGL's cube-face bases


class DepthMap:
    """One depth image from a light, ``size`` x ``size`` texels, drawn band by band where lookups need it.

    ``winner`` (size * size,) int32: the raster triangle that covers each texel centre (-1: none), valid in the
    bands of ``band_rows`` rows (:data:`LAZY_BAND_TEXELS`) already drawn (``draw(r0, r1, out)`` draws rows
    ``r0..r1`` into ``out``, a view of ``winner``), so that a map no point projects to is never drawn (nor its
    triangles set up: ``prepare``); ``table`` (R, 4) float64, each raster triangle's depth coefficients
    ``(k, a, b, c)`` (:func:`_depth_coefficients`).  A texel's depth is evaluated where a lookup first asks for it
    and kept, as float32 (``inf`` where nothing was drawn; float32's relative 6e-8 is far below the one-texel
    default bias): a render pays for the bands and texels its points project to."""

    def __init__(self, frame: CameraFrame, size: int, known: np.ndarray | None = None, prepare=None):
        self.frame, self.size, self.table, self.draw = frame, size, None, None
        # ``prepare()``: the map's :class:`MapSetup` or None (no triangle in view), called where the map is first
        # drawn (:meth:`prepared`), so that a map no point projects to sets up no triangles either
        self.prepare = prepare
        self.setup: MapSetup | None = None    # what ``prepare`` made (None: not yet, or nothing in view)
        self.winner = np.empty(size * size, dtype=np.int32) if prepare is not None else None
        self.band_rows = max(1, LAZY_BAND_TEXELS // size)
        self.drawn = np.zeros(-(-size // self.band_rows), dtype=bool)
        self._lock = threading.RLock()        # lookups run on the shading threads: one draws a band, once
        # the evaluated depths as float32 bit patterns + 1 (uint32; 0: not yet evaluated, so that a fresh cache
        # is calloc's untouched zero pages); ``known`` a (size * size,) view of a larger cache, or None
        self.known = known if known is not None else np.zeros(size * size, dtype=np.uint32)
        self.kernel_depths = None             # the drjit kernel's drawn rectangle (adsref.backends.drjit_maps)

    def prepared(self) -> MapSetup | None:
        """The map's set-up triangles, made on the first call (None: no triangle in view)."""
        if self.prepare is not None:
            with self._lock:
                if self.prepare is not None:
                    self.setup = made = self.prepare()
                    if made is None:
                        self.table = np.zeros((0, 4))
                    else:
                        self.table, self.draw = made.table, made.draw
                    self.prepare = None            # last: other threads read it without the lock
        return self.setup

    @property
    def depth(self) -> np.ndarray:
        """The whole depth image (size, size) float32 (every texel evaluated)."""
        return self.depths(np.arange(self.size * self.size)).reshape(self.size, self.size)

    def depths(self, texels: np.ndarray) -> np.ndarray:
        """Depths (float32) of flat texel indices ``texels`` (``row * size + column``)."""
        return known_depths(self.known, texels, self.evaluate)

    def evaluate(self, texels: np.ndarray) -> np.ndarray:
        """The depths (float32) at texel centres ``texels``, evaluated: :meth:`_evaluate`, ``inf`` in an empty map."""
        if self.winner is None:
            return np.full(len(texels), np.inf, dtype=np.float32)
        self._draw_bands(np.flatnonzero(np.bincount(texels // (self.size * self.band_rows),
                                                    minlength=len(self.drawn))))
        return self._evaluate(texels)

    def _draw_bands(self, bands: np.ndarray) -> None:
        """Draw the bands ``bands`` (sorted band indices) not drawn yet, runs of consecutive ones at once."""
        if self.drawn[bands].all():
            return
        with self._lock:
            todo = bands[~self.drawn[bands]]
            if len(todo) == 0:
                return
            if self.prepared() is None:                    # nothing in view: every texel -1 (depth inf)
                self.winner.fill(-1)
                self.drawn[:] = True                       # last: other threads read drawn without the lock
                return
            cut = np.flatnonzero(np.diff(todo) != 1) + 1
            for run in np.split(todo, cut):                # the coverage functions band it by BAND_TEXELS
                r0, r1 = int(run[0]) * self.band_rows, min(self.size, (int(run[-1]) + 1) * self.band_rows)
                self.draw(r0, r1, self.winner[r0 * self.size:r1 * self.size].reshape(r1 - r0, self.size))
            self.drawn[todo] = True

    def _evaluate(self, texels: np.ndarray) -> np.ndarray:
        """The depth at texel centres ``texels`` (their bands drawn) along their rays to their triangles' planes
        (:func:`plane_depth`; float32, ``inf`` where no triangle)."""
        w = np.take(self.winner, texels)
        hit = np.flatnonzero(w >= 0)
        out = np.full(len(texels), np.inf, dtype=np.float32)
        row, col = np.divmod(np.take(texels, hit), self.size)
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            out[hit] = plane_depth(NUMPY, self.frame, np.take(self.table, np.take(w, hit), axis=0).T, row, col)
        return out

    @property
    def view(self) -> "MapView":
        """What a lookup needs of this map alone (:class:`MapView`)."""
        return MapView(self.frame, self.size)


def plane_depth(ops, frame: CameraFrame, coefficients, row, col):
    """The depth (float64) at texel centres ``(row, col)`` along their rays to planes of depth coefficients
    ``(k, a, b, c)`` (:func:`_depth_coefficients`): ``t = k / (a sx + b sy + c) |(sx, sy, 1)|`` (perspective:
    radial) or ``k + a sx + b sy`` (orthographic), ``(sx, sy)`` the centre's image-plane point
    (:func:`adsref.pipeline.cameras.image_plane_maps`); ``inf`` where not ahead (``t < 0``, NaN, ``-inf``).
    Written over ``ops`` (:mod:`adsref.backends.arrays`): numpy's maps and the drjit kernel's
    (:mod:`adsref.backends.drjit_maps`) evaluate the same numbers."""
    k, a, b, c = coefficients
    (ax, bx), (ay, by) = image_plane_maps(frame)
    # each operation in the formula's order; augmented ones on fresh arrays (numpy: in place, a temporary less)
    sx = ops.f64(col) + 0.5
    sx *= ops.const(ax, k)
    sx += ops.const(bx, k)
    sy = ops.f64(row) + 0.5
    sy *= ops.const(ay, k)
    sy += ops.const(by, k)
    den = a * sx
    if frame.perspective:                              # radial: t |(sx, sy, 1)|
        norm = sx * sx
        norm += sy * sy
        norm += 1.0
        sy *= b
        den += sy
        den += c
        t = k / den
        t *= ops.sqrt(norm)
    else:
        sy *= b
        den += sy
        den += c
        t = k + den
    return ops.select(t >= 0, t, np.inf)               # NaN and -inf too; +inf stays inf


def known_depths(known: np.ndarray, texels: np.ndarray, evaluate) -> np.ndarray:
    """The depths (float32) at flat indices ``texels`` of the cache ``known`` (float32 bits + 1, 0: unknown), the
    unknown ones computed by ``evaluate`` and kept (threads racing on a texel write the same value)."""
    v = np.take(known, texels)
    miss = np.flatnonzero(v == 0)
    if len(miss):
        at = texels[miss]
        v[miss] = known[at] = evaluate(at).view(np.uint32) + np.uint32(1)
    v -= np.uint32(1)
    return v.view(np.float32)


def render_depth(vertices: np.ndarray, faces: np.ndarray, cam: Camera, size: int, bounds, planes=None,
                 known: np.ndarray | None = None, drawing=None) -> DepthMap:
    """The depth map of triangles ``vertices[faces]`` (float64) seen by ``cam`` at ``size`` x ``size`` texels
    (``planes``: their :func:`face_planes`, where the caller has them; ``known``: its depth cache, a view of a
    larger one, else its own): set up and its coverage drawn by ``drawing``'s drawer for the map
    (:class:`adsref.backends.base.DepthDrawing`, the render backend's; by default :data:`NUMPY_DEPTH`, numpy's
    rasterizer; the drjit kernel, :mod:`adsref.backends.drjit_depth`, draws the same texels)."""
    frame = camera_frame(cam, size, size, bounds)
    drawer = (drawing or NUMPY_DEPTH).drawer(size)

    def prepare():
        """The triangles set up for the map (:class:`MapSetup`), or None where none lies in its view."""
        stage = drawer.setup_stage
        clip, view_z = stage.transform(vertices, frame)
        tris = stage.setup(clip, view_z, faces, size, size, cull_back=False, perspective=frame.perspective)
        if len(tris) == 0:
            return None
        p0, m = planes if planes is not None else face_planes(vertices, faces)
        table = np.stack(_depth_coefficients(frame, p0, m), axis=1)[tris.parent]   # (R, 4) per raster triangle
        return MapSetup(table, tris, size, drawer.kernel_for(tris, size))

    return DepthMap(frame, size, known=known, prepare=prepare)


class MapSetup:
    """A map's set-up triangles ``tris`` and their depth coefficients ``table`` (R, 4); drawn by ``kernel`` (a
    :class:`adsref.backends.base.MapKernel`) where given, else by numpy."""

    def __init__(self, table: np.ndarray, tris: Triangles, size: int, kernel=None):
        self.table, self.tris, self.size, self.kernel = table, tris, size, kernel

    @property
    def dr(self):
        """The drjit module where the kernel draws the map, else None."""
        return self.kernel.dr if self.kernel is not None else None

    def draw(self, r0: int, r1: int, out: np.ndarray) -> None:
        """Rows ``r0..r1`` of the visibility buffer into ``out`` ((r1 - r0, size) int32)."""
        if self.kernel is not None:
            self.kernel.draw(r0, r1, out)
        else:
            coverage(self.tris, self.size, (r0, r1), out)


class _NumpyDrawer:
    """Shadow maps set up and drawn by numpy's rasterizer (:mod:`adsref.pipeline.raster`)."""

    setup_stage = raster

    def drawer(self, size: int) -> "_NumpyDrawer":
        return self

    @staticmethod
    def kernel_for(tris: Triangles, size: int) -> None:
        return None


NUMPY_DEPTH = _NumpyDrawer()   # the numpy reference's depth drawing (:class:`adsref.backends.base.DepthDrawing`)


def coverage(tris: Triangles, size: int, rows: tuple[int, int] | None = None,
             out: np.ndarray | None = None) -> np.ndarray:
    """The numpy reference of :func:`adsref.backends.drjit_depth.coverage`: the visibility buffer (r1 - r0, size)
    int32 of rows ``rows = (r0, r1)`` (all by default) of set-up triangles ``tris`` (raster triangle or -1), band
    by band (:func:`rasterize_spans`); written into ``out`` where given."""
    r0, r1 = rows if rows is not None else (0, size)
    out = out if out is not None else np.empty((r1 - r0, size), dtype=np.int32)
    step = max(1, BAND_TEXELS // size)
    for b0 in range(r0, r1, step):
        b1 = min(r1, b0 + step)
        out[b0 - r0:b1 - r0] = rasterize_spans(tris, size, size, (b0, b1), with_spans=False)[0]
    return out


def face_planes(vertices: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Each triangle's plane ``m.(x - p0) = 0``: its first vertex ``p0`` (F, 3) and ``m = (v1 - v0) x (v2 - v0)``
    (F, 3; unnormalized is enough), the same for every map of a light."""
    V = vertices[faces]
    return V[:, 0], np.cross(V[:, 1] - V[:, 0], V[:, 2] - V[:, 0])


def _depth_coefficients(frame: CameraFrame, p0: np.ndarray, m: np.ndarray):
    """Per triangle, the depth of its plane ``m.(x - p0) = 0`` along a texel's ray, as ``(k, a, b, c)`` (F,) each.

    The ray through image-plane point ``(sx, sy)`` meets the plane at
    perspective: ``t = m.(p0 - eye) / m.(sx right + sy up + forward) = k / (a sx + b sy + c)``;
    orthographic (from ``eye + sx right + sy up`` along ``forward``): ``t = k + a sx + b sy`` with
    ``k = m.(p0 - eye) / m.f``, ``a = -m.right / m.f``, ``b = -m.up / m.f`` (``c = 0``).
    """
    mp = np.einsum("fc,fc->f", m, p0 - frame.eye)
    mr, mu, mf = m @ frame.right, m @ frame.up, m @ frame.forward
    if frame.perspective:
        return mp, mr, mu, mf
    with np.errstate(divide="ignore", invalid="ignore"):
        return mp / mf, -mr / mf, -mu / mf, np.zeros(len(m))


@dataclass(frozen=True)
class MapView:
    """What a lookup needs of a light's map(s): ``frame`` (eye, axes, window and projection), ``size`` texels a
    side and, for a cube map, ``centre`` (its faces' shared eye) and ``components`` ``(c, s)`` (3 axes, 6 faces):
    face ``f``'s right, up and forward axes are ``s[a, f] e_{c[a, f]}`` (signed unit vectors), the faces sharing
    ``frame``'s eye, window and projection."""

    frame: CameraFrame
    size: int
    centre: np.ndarray | None = None
    components: tuple[np.ndarray, np.ndarray] | None = None

    def faces(self, ops, P):
        """``(face, coordinates)`` of points ``P``: each point's map (a cube face, OpenGL's selection: the largest
        ``|q|`` component of ``q = P - centre``, the first on ties, as ``np.argmax``, its sign; None for one map)
        and ``coordinates(q)``, the components of ``q = P - eye`` along that map's right, up and forward axes
        (``v . q`` as sums of products; a cube face's ``s q_c`` exactly: its other products are zeros)."""
        if self.centre is None:
            axes = (self.frame.right, self.frame.up, self.frame.forward)
            return None, lambda q: tuple(dot(const_vec(ops, v, q[0]), q) for v in axes)
        q = tuple(p - ops.const(c, p) for p, c in zip(P, self.centre))
        mag = tuple(ops.abs(c) for c in q)
        first = (mag[0] >= mag[1]) & (mag[0] >= mag[2])
        second = ~first & (mag[1] >= mag[2])
        along = ops.select(first, q[0], ops.select(second, q[1], q[2]))
        face = ops.select(first, 0, ops.select(second, 2, 4)) + ops.select(along < 0, 1, 0)   # 2 axis + (q_axis < 0)
        comp, sign = self.components
        picks = [ops.gather(comp[a], face) for a in range(3)]
        signs = [ops.gather(sign[a], face) for a in range(3)]

        def coordinates(q):
            return tuple(signs[a] * choose(ops, picks[a], q) for a in range(3))
        return face, coordinates


def lookup(m: DepthMap, P: np.ndarray, n: np.ndarray, l: np.ndarray, settings: ShadowMapSettings) -> np.ndarray:
    """Visibility (N,) in [0, 1] of points ``P`` (3, N, float64) with normals ``n`` and unit light vectors ``l``."""
    def texels(I, J, face, active):
        return lambda i, j: m.depths(i * m.size + j)
    with np.errstate(divide="ignore", invalid="ignore"):
        return look_up(NUMPY, m.view, P, n, l, settings, texels)


def look_up(ops, view: MapView, P, n, l, settings: ShadowMapSettings, texels):
    """Visibility (float64, in [0, 1]) of points ``P`` with normals ``n`` and unit light vectors ``l`` (component
    tuples or (3, N) rows) in the map(s) ``view``, written once over ``ops`` (:mod:`adsref.backends.arrays`):
    numpy's lookups (:func:`lookup`, :meth:`LightMaps.visibility`) and the drjit kernel's
    (:mod:`adsref.backends.drjit_maps`) run this function.

    Each point's map and its coordinates ``(x, y, z)`` along the map's axes (:meth:`MapView.faces`); its
    texel footprint ``tau`` (the world size of one texel at the point: ``texel |z|`` in perspective, ``texel``
    orthographic); with ``normal_offset`` the point first moved ``normal_offset tau`` along ``n`` (Holbert,
    "Normal offset shadows", 2011); its pixel coordinates ``X = (x / z - bx) / ax`` (``x`` orthographic; texel
    ``j`` covers ``[j, j + 1)``), ``Y`` alike; outside the map (or behind a perspective eye) it is lit; inside,
    its depth ``d`` (``|q|`` radial in perspective, ``z`` orthographic), the slope-scaled bias
    ``b = tau (bias + slope_bias sqrt(1 - cos^2) / cos)``, ``cos = clip(n . l, 1e-6, 1)`` (``glPolygonOffset``'s
    slope term), and :func:`percentage_closer` over its texel ``(floor Y, floor X)``.  ``texels(I, J, face,
    active)`` (the backend's: where the depths come from) returns ``depths(i, j)``, the float32 depths of texels
    ``(i, j)`` of the points' maps."""
    fr, size = view.frame, view.size
    face, coordinates = view.faces(ops, P)
    eye = const_vec(ops, fr.eye, P[0])
    q = tuple(p - e for p, e in zip(P, eye))
    x, y, z = coordinates(q)
    texel = 2.0 * fr.half_h / size                         # perspective: per unit forward distance
    tau = ops.const(texel, z) * ops.abs(z) if fr.perspective else ops.full_like(z, texel)
    if settings.normal_offset > 0:
        off = ops.const(settings.normal_offset, tau) * tau
        q = tuple((p + c * off) - e for p, c, e in zip(P, n, eye))
        x, y, z = coordinates(q)
    (ax, bx), (ay, by) = image_plane_maps(fr)
    X, Y = (x / z, y / z) if fr.perspective else (x, y)
    X = (X - ops.const(bx, X)) / ops.const(ax, X)          # pixel coordinates
    Y = (Y - ops.const(by, Y)) / ops.const(ay, Y)
    inside = (X >= 0) & (X < size) & (Y >= 0) & (Y < size)   # False for NaN
    if fr.perspective:
        inside &= z > 0
    d = dot(q, q) if fr.perspective else z                 # |q|^2 (radial) or z
    active, (X, Y, cos, tau, d, face) = ops.restrict(inside, (X, Y, dot(n, l), tau, d, face))
    cos = ops.clip(cos, 1e-6, 1.0)
    bias = (ops.sqrt(1.0 - cos * cos) * ops.const(settings.slope_bias, cos) / cos
            + ops.const(settings.bias, cos)) * tau
    d = ops.sqrt(d) if fr.perspective else d
    I, J = ops.index(ops.floor(Y)), ops.index(ops.floor(X))
    lit = percentage_closer(ops, d, bias, I, J, size, settings.pcf, texels(I, J, face, active))
    return ops.extend(active, lit, P[0], 1.0)


def percentage_closer(ops, d, bias, I, J, size: int, pcf: int, depths):
    """The share of the ``pcf`` x ``pcf`` texels around texel ``(I, J)`` (clamped at the map's edges) whose depth
    ``D`` (float32 ``depths(i, j)``) lights a point of depth ``d``: ``d <= D + bias`` (percentage-closer
    filtering, Reeves, Salesin & Cook, SIGGRAPH 1987), over ``ops``."""
    r = (pcf - 1) // 2
    lit = ops.full_like(d, 0.0)
    for di in range(-r, r + 1):                            # the k x k kernel: loop over offsets, not points
        i = ops.clip(I + di, 0, size - 1) if di else I
        for dj in range(-r, r + 1):
            j = ops.clip(J + dj, 0, size - 1) if dj else J
            lit += d <= depths(i, j) + bias                # float32 + float64: float64; a true comparison adds 1
    return lit / ops.const((2 * r + 1) ** 2, lit)         # opaque on drjit: divided, not times 1/k^2


class LightMaps:
    """The shadow map(s) of one light: one :class:`DepthMap`, or six cube faces (point and rectangle lights)."""

    def __init__(self, light: Light, vertices: np.ndarray, faces: np.ndarray, bounds, size: int,
                 drawing=None):
        """``drawing``: who draws the maps (:class:`adsref.backends.base.DepthDrawing`; default numpy's)."""
        self.source = None                   # what the maps were drawn from (set by their cache)
        kind = module_for(light)
        projection = kind.map_projection(light)        # "cube", "perspective" (a spot) or "orthographic"
        self.cube = projection == "cube"
        if self.cube:
            pos = kind.extent(light)[0]                 # the position (a rectangle's centre)
            planes = face_planes(vertices, faces)
            self.known = np.zeros(6 * size * size, dtype=np.uint32)    # the six faces' depth caches, end to end
            # (each face's cache a view of the six: a face's own zeros would be a 16 MiB memset at 2048^2, the
            # allocator keeping arrays under 32 MiB on its heap)
            self.maps = [render_depth(vertices, faces, Camera(position=tuple(pos), target=tuple(pos + a), up=u,
                                                              fov=90.0), size, bounds, planes,
                                      self.known[k * size * size:(k + 1) * size * size], drawing)
                         for k, (a, u) in enumerate(zip(CUBE_AXES, CUBE_UPS))]
            axes = np.stack([np.stack([m.frame.right, m.frame.up, m.frame.forward]) for m in self.maps])
            assert np.array_equal(np.abs(axes).sum(axis=2), np.ones((6, 3)))     # signed unit axis vectors
            # a face axis v = s e_c: v.q = v0 q0 + v1 q1 + v2 q2 = s q_c exactly (the other products are zeros)
            c = np.argmax(np.abs(axes), axis=2)                                 # (6 faces, 3 axes)
            components = (c.T, np.take_along_axis(axes, c[..., None], 2)[..., 0].T)   # c and s: (3, 6)
            # the faces share eye, window and projection
            self.view = MapView(self.maps[0].frame, size, pos, components)
        elif projection == "perspective":
            pos = np.asarray(light.position, np.float64)
            axis = np.asarray(light.direction, np.float64)
            cam = Camera(position=tuple(pos), target=tuple(pos + axis), up=_perpendicular(axis),
                         fov=min(2.0 * light.outer * 1.02 + 1.0, 170.0))
            self.maps = [render_depth(vertices, faces, cam, size, bounds, drawing=drawing)]
        else:
            self.maps = [render_depth(vertices, faces, _fitted_orthographic(light.direction, vertices), size,
                                      bounds, drawing=drawing)]
        if not self.cube:
            self.view = self.maps[0].view      # what a lookup needs of the maps (:class:`MapView`)

    def visibility(self, P: np.ndarray, n: np.ndarray, l: np.ndarray, settings: ShadowMapSettings) -> np.ndarray:
        """Visibility (N,) of points ``P`` (3, N) with normals ``n`` and unit light vectors ``l`` (3, N), looked up
        with ``settings``' bias, normal offset and PCF kernel (:func:`look_up` on numpy)."""
        with np.errstate(divide="ignore", invalid="ignore"):
            return look_up(NUMPY, self.view, P, n, l, settings, self._host_texels)

    def _host_texels(self, I, J, face, active):
        """numpy's depths of texels ``(i, j)`` of the points' maps (``face``: each point's cube face), read
        through the depth caches (:func:`known_depths`)."""
        size = self.view.size
        if not self.cube:
            return lambda i, j: self.maps[0].depths(i * size + j)
        base = face * (size * size)
        return lambda i, j: known_depths(self.known, base + i * size + j, self._evaluate)

    def _evaluate(self, texels: np.ndarray) -> np.ndarray:
        """Depths (float32) at indices ``texels`` of the six faces end to end (face ``texel // size^2``)."""
        per = self.maps[0].size ** 2
        face, at = np.divmod(texels, per)
        out = np.empty(len(texels), dtype=np.float32)
        for k in np.flatnonzero(np.bincount(face, minlength=6)):   # the faces: a loop over maps, not points
            sel = np.flatnonzero(face == k)
            out[sel] = self.maps[k].evaluate(at[sel])
        return out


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
