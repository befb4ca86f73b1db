"""Which light/point pairs need a shadow ray, and the visibility factor ``V`` the ADS equations multiply into ``f``.

With ``[render] shadows = "exact"`` the model becomes
``colour = ka A + sum_i V_i f_i (kd D_i max(n.l_i, 0) + ks S_i spec_i)`` with
``V_i`` in [0, 1] the light's visibility from the shaded point (Mitsuba's
``direct`` integrator traces the same rays: src/integrators/direct.cpp, the
emitter sample's ``scene->ray_test``).  A ray is traced only where the term can
be non-zero (``n.l > 0``, ``f > 0``: inside the spot cone, attenuation above 0,
inside the area light's beam), per light type:

- point and spot: to the light's position (the ray ends just before it);
- directional: along ``-direction``, unbounded;
- the lecture's area light: along ``-direction`` up to the window's plane;
- rectangle light: to ``shadow_samples`` stratified points of the rectangle;
  ``V = sum_j w_j v_j / sum_j w_j`` with the point-to-point form factor weights
  ``w_j = cos theta_r cos theta_e / r^2`` (the integrand of the form factor), so that ``V F`` converges to the visible form factor
  and is exact where the rectangle is all visible or all hidden.

Points, normals and lights are given in one frame (the renderer's camera frame,
eye at the origin); the BVH is built in it.
"""

from __future__ import annotations

import numpy as np

from adsref.geometry.vectors import dot, normalize
from adsref.backends.arrays import NUMPY
from adsref.lights.incident import in_frame
from adsref.lights.rectangle import rectangle_corners
from adsref.lights.point import SHADOW_EPSILON
from adsref.lights.types import module_for, sampled_shadows
from adsref.scene.model import Light, RectangleLight, Scene, ShadowMapSettings
from adsref.shadows.maps import LightMaps
from adsref.shadows.points import ShadedPoints
from adsref.shadows.rays import OcclusionScene, offset_origins

SAMPLE_SEED = 0x5AD0      # the rectangle's stratified jitter: a fixed seed, so renders are repeatable


def jitter(keys: np.ndarray, S: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Three (M, S) arrays of uniform numbers in [0, 1) on a grid of 2^-21, a function of each point's ``keys``
    (M,) (its sample's place in the image) and the sample ``j < S`` alone: the same point gets the same jitter
    however the image is cut into bands and threads.  One hash a sample, SplitMix64's output function (Steele,
    Lea and Flood, "Fast splittable pseudorandom number generators", OOPSLA 2014) of the counter ``key S + j``
    offset by :data:`SAMPLE_SEED`; its three 21-bit fields are the three numbers."""
    k = np.asarray(keys, dtype=np.uint64)
    with np.errstate(over="ignore"):
        x = (k * np.uint64(S) + np.uint64(SAMPLE_SEED))[:, None] + np.arange(S, dtype=np.uint64)
        x *= np.uint64(0x9E3779B97F4A7C15)
        x ^= x >> np.uint64(30)
        x *= np.uint64(0xBF58476D1CE4E5B9)
        x ^= x >> np.uint64(27)
        x *= np.uint64(0x94D049BB133111EB)
        x ^= x >> np.uint64(31)
    field = np.uint64((1 << 21) - 1)
    return tuple(((x >> np.uint64(shift)) & field).astype(np.float64) * 2.0 ** -21 for shift in (43, 22, 1))


def unit_to_light(light: Light, P: np.ndarray) -> np.ndarray:
    """Unit vectors (3, M) float64 from points ``P`` (3, M) float64 towards ``light``: the direction of its shadow
    segment (``shadow_segment`` of :mod:`adsref.lights.types`' module: ``l`` of a directional or the lecture's area
    light, else towards its position, a rectangle's centre)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        d, _ = module_for(light).shadow_segment(NUMPY, light, tuple(P))
    return _rows(d, P.shape[1], np.float64)


def _rows(v, M: int, dtype) -> np.ndarray:
    """A component tuple (arrays or floats) as a (3, M) array of ``dtype``."""
    return np.stack([np.broadcast_to(np.asarray(c, dtype), (M,)) for c in v])


class ShadowCaster:
    """Shadows for one render, in the frame ``x' = rotation (x - origin)`` (the scene's lights already in it:
    ``lights``): ``mode = "exact"`` traces rays in a BVH of ``vertices[faces]`` (world, float64); ``"map"`` looks up
    the lights' shadow maps (:mod:`adsref.shadows.maps`, ``settings``)."""

    def __init__(self, vertices: np.ndarray, faces: np.ndarray, scale: float, rotation: np.ndarray, origin,
                 lights: tuple[Light, ...], mode: str = "exact", settings: ShadowMapSettings | None = None,
                 face_object: np.ndarray | None = None, drawing=None):
        self.rotation = np.asarray(rotation, dtype=np.float64)
        self.origin = np.asarray(origin, dtype=np.float64)
        self.lights = lights
        self.mode = mode
        self.rays = 0              # rays traced (or map lookups made) so far (stats)
        self.maps: dict[int, LightMaps] = {}
        if mode == "exact":
            self.tracer = _occlusion_scene(vertices, faces, scale, self.rotation, self.origin, face_object)
        else:
            framed = (np.asarray(vertices, dtype=np.float64) - self.origin) @ self.rotation.T
            bounds = ((framed.min(axis=0) + framed.max(axis=0)) / 2, float(scale))
            self.settings = settings = settings or ShadowMapSettings()
            self.maps = {i: _light_maps(light, framed, faces, bounds, settings, (vertices, self.rotation, self.origin),
                                        drawing)
                         for i, light in enumerate(lights) if light.shadows}

    @staticmethod
    def wanted(scene: Scene) -> bool:
        """Whether ``scene`` asks for shadows: ``shadows`` not "none" and a light with ``shadows = true``."""
        return scene.render.shadows != "none" and any(light.shadows for light in scene.lights)

    def to_frame(self, P: np.ndarray, vectors: bool = False) -> np.ndarray:
        """World points (or, with ``vectors``, directions) (3, N) in the caster's frame, float64."""
        P = np.asarray(P, dtype=np.float64)
        return self.rotation @ (P if vectors else P - self.origin[:, None])

    def visibility(self, pts: ShadedPoints) -> tuple[np.ndarray | None, ...]:
        """Per light, ``V`` (N,) float32 at the points ``pts``; None for a light that casts no shadow."""
        out = []
        for i, light in enumerate(self.lights):
            if not light.shadows:
                out.append(None)
            elif sampled_shadows(light) and self.mode == "exact":
                out.append(self._rectangle(light, pts))
            else:
                out.append(self._delta(i, light, pts))
        return tuple(out)

    def _delta(self, index: int, light: Light, pts: ShadedPoints) -> np.ndarray:
        """``V`` of a point, spot, directional or the lecture's area light (and, with maps, a rectangle light from
        its centre): one ray or one map lookup per point that it lights, the ray the light's own ``toward`` (the
        side it leaves on) and ``shadow_segment`` (direction and length from the offset origin)."""
        kind = module_for(light)
        with np.errstate(over="ignore", divide="ignore", invalid="ignore"):
            l, f = kind.incident(NUMPY, light, pts.P)                  # as the shader computes them
        n = pts.n
        ndl = sum(n[j] * np.asarray(l[j], dtype=n.dtype) for j in range(3))
        vis = np.ones(len(pts), dtype=np.float32)
        need = np.flatnonzero((np.asarray(f) > 0) & (ndl > 0))
        if len(need) == 0:
            return vis
        g = pts.geometric_normals(need)
        Pn = pts.positions(need, g)
        self.rays += len(need)
        if self.mode == "map":
            vis[need] = self.maps[index].visibility(Pn, pts.n[:, need].astype(np.float64), unit_to_light(light, Pn),
                                                    self.settings)
            return vis
        towards = kind.toward(NUMPY, light, tuple(Pn))    # any length: only its side of the plane is used
        side = np.where(dot(g, towards) < 0, -1.0, 1.0)
        front = side > 0                                    # the origin moves off the front of its face ...
        g *= side                                           # the geometric normal on the ray's side
        O = offset_origins(Pn, g, self.tracer.scale)        # (M, 3) float32
        with np.errstate(divide="ignore", invalid="ignore"):
            d, tfar = kind.shadow_segment(NUMPY, light, tuple(np.ascontiguousarray(O.T, dtype=np.float64)))
        d = np.ascontiguousarray(_rows(d, len(need), np.float32).T)
        tfar = np.broadcast_to(np.asarray(tfar, np.float64), (len(need),))
        own = pts.objects_of(need)
        if own is not None:   # ... and the ray leaves through it: no hit on its own closed convex object
            front &= np.einsum("cm,mc->m", g, d) > 0
        hidden = self.tracer.occluded_culled(O, d, tfar, own=own, outward=front if own is not None else None)
        vis[need[hidden]] = 0
        return vis

    def _rectangle(self, light: RectangleLight, pts: ShadedPoints) -> np.ndarray:
        """``V`` of a rectangle light: stratified samples on the rectangle, weighted by the form-factor integrand."""
        P = pts.P.astype(np.float64)
        n64 = pts.n.astype(np.float64)
        corners = rectangle_corners(light)                                 # (4, 3)
        e1, e2 = np.asarray(light.edge1, np.float64), np.asarray(light.edge2, np.float64)
        m, _ = normalize(np.cross(e1, e2)[:, None])
        c = np.asarray(light.center, np.float64)
        heights = np.einsum("kc,cn->kn", corners, n64) - dot(n64, P)       # corners above the tangent plane
        front = dot(m, P - c[:, None]) > 0
        vis = np.ones(P.shape[1], dtype=np.float32)
        need = np.flatnonzero(front & (heights.max(axis=0) > 0))
        S = light.shadow_samples
        step = max(1, (1 << 20) // S)                                      # points per batch: <= 1M rays
        keys = pts.keys if pts.keys is not None else np.arange(len(pts))
        for s in range(0, len(need), step):
            idx = need[s:s + step]
            g = pts.geometric_normals(idx)
            vis[idx] = self._rectangle_batch(pts.positions(idx, g), n64[:, idx], g, c, e1, e2, m[:, 0], S,
                                             keys[idx])
        return vis

    def _rectangle_batch(self, P, n, ng, c, e1, e2, m, S: int, keys: np.ndarray) -> np.ndarray:
        """``sum w v / sum w`` over ``S`` samples for each of M points (3, M); Latin-hypercube strata in (u, v),
        jittered by :func:`jitter` of the points' ``keys``."""
        M = P.shape[1]
        ju, order, jv = jitter(keys, S)
        u = (np.arange(S)[None, :] + ju) / S
        v = (np.argsort(order, axis=1) + jv) / S                          # one stratum per row and column
        Y = c + (u - 0.5)[..., None] * e1 + (v - 0.5)[..., None] * e2     # (M, S, 3) sample points
        to_y = Y - P.T[:, None, :]
        r2 = np.einsum("msc,msc->ms", to_y, to_y)
        r = np.sqrt(r2)
        d = to_y / r[..., None]
        w = np.maximum(np.einsum("msc,cm->ms", d, n), 0) * np.maximum(-(d @ m), 0) / r2
        side = np.where(np.einsum("msc,cm->ms", d, ng) < 0, -1.0, 1.0)
        g = ng.T[:, None, :] * side[..., None]                            # (M, S, 3)
        Pr = np.broadcast_to(P.T[:, None, :], (M, S, 3)).reshape(-1, 3).T
        O = offset_origins(Pr, g.reshape(-1, 3).T, self.tracer.scale)
        d_o, r2_o = normalize((Y.reshape(-1, 3) - O.astype(np.float64)).T)
        live = w.ravel() > 0                                              # no ray for a sample below the horizon
        hidden = np.zeros(M * S, dtype=bool)
        hidden[live] = self.tracer.occluded_culled(O[live], np.ascontiguousarray(d_o.T[live], dtype=np.float32),
                                            np.sqrt(r2_o[live]) * (1.0 - SHADOW_EPSILON))
        self.rays += int(np.count_nonzero(live))
        wsum = w.sum(axis=1)
        seen = np.where(hidden.reshape(M, S), 0.0, w).sum(axis=1)
        return np.where(wsum > 0, seen / np.where(wsum > 0, wsum, 1), 1.0).astype(np.float32)


_BVH_CACHE: list[tuple[tuple, OcclusionScene]] = []
_BVH_CACHE_SIZE = 2


def _occlusion_scene(vertices, faces, scale, rotation, origin, face_object=None) -> OcclusionScene:
    """The BVH of the triangles in the frame ``rotation (x - origin)`` (and the objects' bounds, ``face_object``
    given), reused for the same vertex, face and object arrays (by identity, as
    :func:`adsref.geometry.world.cached_geometry` reuses them) and the same frame."""
    key = (id(vertices), id(faces), id(face_object), rotation.tobytes(), origin.tobytes(), float(scale))
    for k, occ in _BVH_CACHE:
        if k == key and occ.source[0] is vertices and occ.source[1] is faces and occ.source[2] is face_object:
            return occ
    framed = (np.asarray(vertices, dtype=np.float64) - origin) @ rotation.T
    occ = OcclusionScene(framed, faces, scale, face_object)
    occ.source = (vertices, faces, face_object)   # keeps the arrays alive, so their ids stay theirs while cached
    _BVH_CACHE.insert(0, (key, occ))
    del _BVH_CACHE[_BVH_CACHE_SIZE:]
    return occ


_MAP_CACHE: list[tuple[tuple, LightMaps]] = []
_MAP_CACHE_SIZE = 8


def forget_maps() -> None:
    """Drop the cached shadow maps, so that the next render draws its maps again (a timing of the technique's
    per-frame cost: :func:`adsref.harness.comparison.render_twice`)."""
    _MAP_CACHE.clear()


def _light_maps(light, framed, faces, bounds, settings: ShadowMapSettings, source, drawing=None) -> LightMaps:
    """A light's :class:`~adsref.shadows.maps.LightMaps`, reused while the geometry (``source``: the world vertex
    array, by identity, and the frame), the light and the map size stay the same (bias and PCF are lookup
    settings: a sweep over them draws each map once)."""
    vertices, rotation, origin = source
    key = (id(vertices), id(faces), rotation.tobytes(), origin.tobytes(), light, settings.size, drawing)
    for k, maps in _MAP_CACHE:
        if k == key and maps.source is vertices:
            return maps
    maps = LightMaps(light, framed, faces, bounds, settings.size, drawing)
    maps.source = vertices                # keeps the array alive, so its id stays its own while cached
    _MAP_CACHE.insert(0, (key, maps))
    del _MAP_CACHE[_MAP_CACHE_SIZE:]
    return maps


def caster_for_render(scene: Scene, geo, frame, drawing=None) -> ShadowCaster | None:
    """The :class:`ShadowCaster` of a render (None when the scene traces no shadow ray): every triangle of ``geo``
    and the lights in the camera's frame of ``frame`` (eye at the origin), where the Phong pass shades;
    ``drawing``: who draws its shadow maps (the render backend's :class:`adsref.backends.base.DepthDrawing`;
    default numpy's)."""
    if not ShadowCaster.wanted(scene) or geo.bounds is None:
        return None
    rotation = frame.view[:3, :3]
    lights = tuple(in_frame(light, rotation, frame.eye) for light in scene.lights)
    return ShadowCaster(geo.vertices, geo.faces, geo.bounds[1], rotation, frame.eye, lights, scene.render.shadows,
                        scene.render.shadow_map, geo.face_object, drawing)
