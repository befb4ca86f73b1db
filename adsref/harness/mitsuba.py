"""The Mitsuba bridge: the same scene rendered physically (direct illumination, Lambertian BSDFs) in Mitsuba 3.

Translation.  Lambert in radiance units gives ``kd/pi * E``,
so every emitter carries a factor pi against the ADS colour:

==========================================  =================================================================
adsref                                      Mitsuba 3 (src@v3.9.1)
==========================================  =================================================================
point, colour c                             ``point``, ``intensity = pi c``  (src/emitters/point.cpp: I / d^2)
directional, colour c, direction d          ``directional``, ``irradiance = pi c``, ``direction = d``
spot, colour c, inner, outer (half-angles)  ``spot``, ``intensity = pi c``, ``beam_width = inner``,
                                            ``cutoff_angle = outer`` (linear in angle: src/emitters/spot.cpp)
ambient A with ka == kd                     ``constant``, ``radiance = A`` (``L_o = kd A`` unoccluded; adds AO)
area (directional through a rectangle)      ``directionalarea`` on a ``rectangle``, ``ptracer`` integrator
rectangle (Lambertian emitter), radiance c  ``area`` on a ``rectangle``, ``radiance = c`` (no pi: ``L_o = kd c F``)
==========================================  =================================================================

Camera: ``perspective`` with the same look-at, ``fov`` and ``fov_axis = "y"``
(``orthographic`` scaled to the view height), ``hdrfilm`` with a ``box``
rfilter, ``multijitter`` sampler (stratified, any sample count).  Meshes: the same world-space vertices,
faces and vertex normals; ``diffuse`` BSDFs with ``reflectance = kd`` (a
``mesh_attribute`` for per-vertex colours, a ``bitmap`` for textures), wrapped
in ``twosided`` when back faces are drawn.  The classic specular term has no
physical counterpart: :class:`ADSPhongBSDF` (registered from Python) reproduces
``(kd cos + ks spec) / pi`` for delta lights so that the whole A + D + S image can
be checked.  It is not a physical BRDF (it is not reciprocal-normalized and
does not conserve energy).

Mitsuba 3.9.1's ``direct`` integrator counts delta lights ``emitter_samples``
times (upstream issue 1861), so it is always built with ``emitter_samples = 1``.
With several emitters Mitsuba picks one at random per sample; the default
"per-light" mode renders each light alone and sums the images (transport is
linear), which leaves the pixel filter as the only difference from adsref.

Integrator settings (Mitsuba plugin dicts), for probes of one's own: ``DIRECT_DELTA`` (``direct`` with
``emitter_samples = 1`` and no BSDF samples: delta lights), ``DIRECT_MIS`` (the same plus one BSDF sample: area
and constant emitters) and ``PATH`` (the path tracer, every bounce).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from time import perf_counter
from typing import Callable

import numpy as np

from adsref.lights import area, rectangle
from adsref.lights.types import attenuated, cone, delta_light, module_for, sampled_shadows
from adsref.lights.attenuation import AttenuationModel, is_inverse_square
from adsref.pipeline.cameras import camera_frame
from adsref.geometry.world import Geometry, cached_geometry
from adsref.harness.spot_profile import (MAX_OUTER, PROFILE_SIZE, profile_emitter, profile_error,
                                         profile_supported)
from adsref.harness.variant import load_mitsuba
from adsref.scene.model import Scene, specular_color

__all__ = ["DIRECT_DELTA", "DIRECT_MIS", "PATH", "MitsubaRender", "ambient_comparable", "orthographic_to_world",
           "radiance_along_rays", "render_mitsuba", "shadowed_pixels"]

PI = math.pi
_registered: set[str] = set()


@dataclass
class MitsubaRender:
    """A Mitsuba render of an adsref scene: ``rgb`` float32 (H, W, 3) linear radiance (ADS units)."""

    rgb: np.ndarray
    seconds: float
    variant: str
    spp: int
    mode: str
    passes: list[str]
    notes: list[str] = field(default_factory=list)
    includes_ambient: bool = False
    includes_specular: bool = False
    finite: np.ndarray | None = None   # bool (H, W): False where Mitsuba gave NaN or inf (set to 0 in rgb)


def ambient_comparable(geo: Geometry) -> bool:
    """The constant emitter reproduces ``ka * A`` only where ``ka == kd`` (per vertex, and no kd texture)."""
    if any(t is not None for t in geo.textures):
        return False
    return bool(np.allclose(geo.ka, geo.kd, rtol=0, atol=1e-12))


def _register_bsdf(mi) -> None:
    """Register :class:`ADSPhongBSDF` as ``adsphong`` for the current variant."""
    if mi.variant() in _registered:
        return
    import drjit as dr

    class ADSPhongBSDF(mi.BSDF):
        """The ADS diffuse + specular lobe for delta lights: ``eval = (kd cos_l + ks spec(l, v)) / pi``.

        With Mitsuba's ``pi c`` emitters this gives ``kd c cos_l + ks c spec``,
        the ADS terms (``spec = max(r.v, 0)^p``, ``r = 2 (n.l) n - l``, or Blinn
        ``max(n.h, 0)^p``).  Sampling is cosine-weighted (for the constant emitter).
        Not a physical BRDF: the specular part is neither reciprocal nor normalized.
        """

        def __init__(self, props):
            mi.BSDF.__init__(self, props)
            self.kd = props["kd"]
            self.ks = props["ks"]
            self.p = float(props["shininess"])
            self.model = str(props["model"]) if "model" in props else "phong"
            self.blinn = self.model.startswith("blinn")
            # what the per-sample calls would otherwise redo each time (the scalar variants call them from
            # Python once per sample): constant colours made once, the normalization factor found once
            self._kd = None if hasattr(self.kd, "eval") else mi.Color3f(self.kd)
            self._ks = None if hasattr(self.ks, "eval") else mi.Color3f(self.ks)
            self._norm = None
            if self.model.endswith("_normalized"):  # (p+2)/2 or (p+8)/8 times n.l (adsref.shaders.ads)
                self._norm = (self.p + 2.0) / 2.0 if self.model == "phong_normalized" else (self.p + 8.0) / 8.0
            flags = mi.BSDFFlags.GlossyReflection | mi.BSDFFlags.DiffuseReflection | mi.BSDFFlags.FrontSide
            self.m_components = [flags]
            self.m_flags = flags

        def _colour(self, tex, const, si, active):
            return tex.eval(si, active) if const is None else const

        def _value(self, si, wo, active, ci, co):
            """``ci``: cos towards the viewer (v), ``co``: towards the light (l)."""
            if self.blinn:
                base = dr.maximum(dr.normalize(si.wi + wo).z, 0.0)
            else:  # r.v = 2 (n.l)(n.v) - l.v with n = +z
                base = dr.maximum(2.0 * co * ci - dr.dot(wo, si.wi), 0.0)
            spec = dr.power(base, self.p) if self.p != 0 else dr.full(mi.Float, 1.0, dr.width(base))
            if self._norm is not None:
                spec = spec * self._norm * co
            v = (self._colour(self.kd, self._kd, si, active) * co
                 + self._colour(self.ks, self._ks, si, active) * spec) * dr.inv_pi
            return dr.select(active & (ci > 0) & (co > 0), v, 0.0)

        def eval(self, ctx, si, wo, active=True):
            return self._value(si, wo, active, mi.Frame3f.cos_theta(si.wi), mi.Frame3f.cos_theta(wo))

        def pdf(self, ctx, si, wo, active=True):
            co = mi.Frame3f.cos_theta(wo)
            return dr.select(active & (mi.Frame3f.cos_theta(si.wi) > 0) & (co > 0), co * dr.inv_pi, 0.0)

        def eval_pdf(self, ctx, si, wo, active=True):
            ci, co = mi.Frame3f.cos_theta(si.wi), mi.Frame3f.cos_theta(wo)
            return (self._value(si, wo, active, ci, co),
                    dr.select(active & (ci > 0) & (co > 0), co * dr.inv_pi, 0.0))

        def sample(self, ctx, si, sample1, sample2, active=True):
            wo = mi.warp.square_to_cosine_hemisphere(sample2)
            pdf = mi.warp.square_to_cosine_hemisphere_pdf(wo)
            bs = mi.BSDFSample3f()
            bs.wo, bs.pdf, bs.eta = wo, pdf, 1.0
            bs.sampled_type = mi.UInt32(+mi.BSDFFlags.GlossyReflection)
            bs.sampled_component = 0
            ci, co = mi.Frame3f.cos_theta(si.wi), mi.Frame3f.cos_theta(wo)
            return bs, dr.select(pdf > 0, self._value(si, wo, active, ci, co) / pdf, 0.0)

        def to_string(self):
            return f"ADSPhongBSDF[p={self.p}, model={self.model}]"

    mi.register_bsdf("adsphong", lambda props: ADSPhongBSDF(props))
    _registered.add(mi.variant())


def _rgb(value) -> dict:
    return {"type": "rgb", "value": [float(x) for x in value]}


def orthographic_to_world(mi, origin, target, up, view_height: float, width: int, height: int):
    """``to_world`` of Mitsuba's ``orthographic`` sensor for a view ``view_height`` high: its camera space spans
    x in [-1, 1] and y in [-1/aspect, 1/aspect] (src/sensors/orthographic.cpp), so both are scaled by the
    view's half-width."""
    T = mi.ScalarTransform4f
    half_w = view_height / 2.0 * width / height
    return T().look_at(origin=list(origin), target=list(target), up=list(up)) @ T().scale([half_w, half_w, 1.0])


def radiance_along_rays(mi, scene, origins: np.ndarray, directions: np.ndarray, seed: int = 0):
    """Mitsuba's radiance (N, 3) and first hits (N, 3) along rays of our own: ``integrator.sample`` on the
    rays, no pixel filter (exact points: Mitsuba 3's ``sensor.h``/``film.h``, a sensor's rays without the film's reconstruction filter).  JIT variants trace the batch at once; scalar
    variants loop, since Mitsuba's scalar API takes one ray at a time."""
    origins = np.asarray(origins, dtype=np.float64).reshape(-1, 3)
    directions = np.broadcast_to(np.asarray(directions, dtype=np.float64), origins.shape)
    integrator = scene.integrator()
    sampler = mi.load_dict({"type": "independent"})
    n = len(origins)
    if mi.variant().startswith("scalar"):
        sampler.seed(seed, 1)
        L, P = np.empty((n, 3)), np.empty((n, 3))
        for k in range(n):
            ray = mi.Ray3f(mi.Point3f(*map(float, origins[k])), mi.Vector3f(*map(float, directions[k])))
            P[k] = np.array(scene.ray_intersect(ray).p, dtype=np.float64)
            L[k] = np.array(integrator.sample(scene, sampler, ray)[0], dtype=np.float64)
        return L, P
    sampler.seed(seed, n)
    F = mi.Float
    col = lambda a, i: F(np.ascontiguousarray(a[:, i], dtype=np.float32))  # noqa: E731
    ray = mi.Ray3f(mi.Point3f(col(origins, 0), col(origins, 1), col(origins, 2)),
                   mi.Vector3f(col(directions, 0), col(directions, 1), col(directions, 2)))
    P = np.array(scene.ray_intersect(ray).p, dtype=np.float64).T
    L = np.array(integrator.sample(scene, sampler, ray)[0], dtype=np.float64).T
    return L, P


class _Builder:
    """Builds Mitsuba scene dictionaries for one adsref scene (meshes and BSDFs are shared between passes)."""

    def __init__(self, mi, scene: Scene, geo: Geometry, spp: int, specular: bool, seed: int,
                 sampler: str = "multijitter", spot_profile: str = "mitsuba"):
        self.sampler = sampler
        self.spot_profile = spot_profile
        self.mi = mi
        self.scene = scene
        self.geo = geo
        self.spp = spp
        self.specular = specular
        self.seed = seed
        rs = scene.render
        self.frame = camera_frame(scene.camera, rs.width, rs.height, geo.bounds)
        if specular:
            _register_bsdf(mi)

    def sensor(self) -> dict:
        T = self.mi.ScalarTransform4f
        cam = self.scene.camera
        rs = self.scene.render
        f = self.frame
        to_world = T().look_at(origin=list(cam.position), target=list(cam.target), up=list(cam.up))
        film = {"type": "hdrfilm", "width": rs.width, "height": rs.height, "rfilter": {"type": "box"},
                "pixel_format": "rgb"}
        sampler = {"type": self.sampler, "sample_count": self.spp, "seed": self.seed}
        near = max(f.near, 1e-7 * f.far) if f.perspective else max(f.near, 1e-7 * f.far)
        common = {"film": film, "sampler": sampler, "near_clip": near, "far_clip": f.far * 1.001}
        if f.perspective:
            return {"type": "perspective", "fov": cam.fov, "fov_axis": "y", "to_world": to_world, **common}
        return {"type": "orthographic", **common,
                "to_world": orthographic_to_world(self.mi, cam.position, cam.target, cam.up, cam.height,
                                                  rs.width, rs.height)}

    def vertex_coloured(self, o: int) -> bool:
        """Object o's kd varies per vertex (and is not textured): carried as a ``vertex_color`` mesh attribute."""
        g = self.geo
        lo, hi = g.vertex_ranges[o]
        return g.textures[o] is None and g.varying["kd"] and hi > lo and not np.allclose(g.kd[lo:hi], g.kd[lo])

    def bsdf(self, o: int, ks_scale=None) -> dict:
        g = self.geo
        lo, hi = g.vertex_ranges[o]
        if g.textures[o] is not None:
            kd = {"type": "bitmap", "data": self.mi.TensorXf(np.ascontiguousarray(g.textures[o], dtype=np.float32)),
                  "raw": True, "filter_type": "bilinear", "wrap_mode": "repeat"}
        elif self.vertex_coloured(o):
            kd = {"type": "mesh_attribute", "name": "vertex_color"}
        else:
            kd = _rgb(g.kd[lo] if hi > lo else g.object_kd[o])
        ks = g.ks[lo] if hi > lo else g.object_ks[o]
        if self.specular and np.any(ks > 0):
            ks = np.asarray(ks) * (1.0 if ks_scale is None else ks_scale)
            kd_obj = self.mi.load_dict(kd) if kd.get("type") != "rgb" else [float(x) for x in kd["value"]]
            d = {"type": "adsphong", "kd": kd_obj, "ks": [float(x) for x in ks],
                 "shininess": float(g.shininess[lo] if hi > lo else g.object_shininess[o]),
                 "model": self.scene.render.specular_model}
        else:
            d = {"type": "diffuse", "reflectance": kd}
        if self.scene.render.cull == "none":
            d = {"type": "twosided", "bsdf": d}
        return d

    def mesh(self, o: int, bsdf: dict):
        mi = self.mi
        g = self.geo
        lo, hi = g.vertex_ranges[o]
        faces = g.faces[g.face_object == o] - lo
        has_uv = g.textures[o] is not None and g.uv is not None
        m = mi.Mesh(f"object{o}", hi - lo, len(faces), has_vertex_normals=True, has_vertex_texcoords=has_uv)
        p = mi.traverse(m)
        tf, tu = type(p["vertex_positions"]), type(p["faces"])
        p["vertex_positions"] = tf(np.ascontiguousarray(g.vertices[lo:hi], dtype=np.float32).ravel())
        p["faces"] = tu(np.ascontiguousarray(faces, dtype=np.uint32).ravel())
        p["vertex_normals"] = tf(np.ascontiguousarray(g.normals[lo:hi], dtype=np.float32).ravel())
        if has_uv:  # Mitsuba's texture v runs down the image; adsref's (OpenGL's) runs up
            uv = g.uv[lo:hi].copy()
            uv[:, 1] = 1.0 - uv[:, 1]
            p["vertex_texcoords"] = tf(np.ascontiguousarray(uv, dtype=np.float32).ravel())
        p.update()
        if self.vertex_coloured(o):
            m.add_attribute("vertex_color", 3, np.ascontiguousarray(g.kd[lo:hi], dtype=np.float32).ravel())
        m.set_bsdf(mi.load_dict(bsdf))
        return m

    def meshes(self, ks_scale=None) -> dict:
        return {f"object{o}": self.mesh(o, self.bsdf(o, ks_scale)) for o in range(len(self.geo.vertex_ranges))
                if self.geo.vertex_ranges[o][1] > self.geo.vertex_ranges[o][0]}

    def emitter(self, light) -> dict:
        """The light's Mitsuba twin (each light type's ``mitsuba_emitter``, :mod:`adsref.lights`); with
        ``spot_profile = "scene"`` a spot carries its own falloff (:mod:`adsref.harness.spot_profile`)."""
        if self.spot_profile == "scene" and cone(light) and profile_supported(light):
            return profile_emitter(light, self.mi, self.mi.ScalarTransform4f)
        return module_for(light).mitsuba_emitter(light, self.mi.ScalarTransform4f)

    def rectangle_visible(self, areas) -> bool:
        """Whether any area or rectangle light's parallelogram has a corner inside the view."""
        for light in areas:
            c, e1, e2 = (np.asarray(v, dtype=np.float64) for v in (light.center, light.edge1, light.edge2))
            corners = np.array([c + a * e1 / 2 + b * e2 / 2 for a in (-1, 1) for b in (-1, 1)])
            clip = np.c_[corners, np.ones(4)] @ self.frame.view_proj.T
            w = clip[:, 3]
            inside = (w > 0) & np.all(np.abs(clip[:, :3]) <= np.abs(w)[:, None], axis=1)
            if inside.any():
                return True
        return False

    def scene_dict(self, emitters: dict, integrator: dict, ks_scale=None) -> dict:
        sensor = self.sensor()
        if integrator["type"] == "ptracer":  # Mitsuba 3.9.1's ptracer hangs with multijitter unless spp = 4^k
            sensor["sampler"] = {"type": "independent", "sample_count": self.spp, "seed": self.seed}
        return {"type": "scene", "integrator": integrator, "sensor": sensor, **self.meshes(ks_scale), **emitters}


# The one place the direct integrator is spelled out; the renders here and the studies' probes use these.
# emitter_samples stays 1: Mitsuba 3.9.1 counts delta lights emitter_samples times (upstream issue 1861).
# hide_emitters: the constant (ambient) emitter must not show as background, where adsref has its own.
DIRECT_DELTA = {"type": "direct", "emitter_samples": 1, "bsdf_samples": 0, "hide_emitters": True}
DIRECT_MIS = {**DIRECT_DELTA, "bsdf_samples": 1}   # area and constant emitters: one BSDF sample too (MIS)
PATH = {"type": "path", "max_depth": -1, "hide_emitters": True}   # global illumination: every bounce


CONVEX_BUILTINS = ("plane", "sphere", "uv_sphere", "box", "cylinder")


def _can_occlude(scene: Scene) -> bool:
    """Whether the scene's geometry can shadow itself: several objects, or one that is not a convex built-in."""
    return len(scene.objects) > 1 or (len(scene.objects) == 1 and scene.objects[0].mesh not in CONVEX_BUILTINS)


_OCCLUDED: list = [None, None]   # the last scene counted (kept alive, so its identity stays its own) and its count


def occluded_pixels(scene: Scene) -> int | None:
    """The covered pixels where some light's shadow ray is blocked, as Mitsuba sees the scene (every light casts
    shadows there): adsref's render at ssaa 1 with exact shadows (Embree's rays) against the same render without
    them, counting the pixels the shadows darken.  These renders are the harness's, under the default memory
    budget (the scene's ``max_memory`` is for its own render); None where that budget refuses them.  The count
    of the last scene is kept: compare's curves render the same scene object in Mitsuba four more times."""
    if _OCCLUDED[0] is scene:
        return _OCCLUDED[1]
    count = _count_occluded(scene)
    _OCCLUDED[:] = [scene, count]
    return count


def shadowed_pixels(scene: Scene, ssaa: int = 1) -> np.ndarray | None:
    """Bool (H, W): the covered pixels where some light's shadow ray is blocked, as Mitsuba sees the scene (every
    light casts shadows there): adsref's render with exact shadows (Embree's rays) against the same render
    without them, the pixels the shadows darken; under the default memory budget (None where it refuses them)."""
    import dataclasses

    from adsref.pipeline.budget import MemoryBudgetError
    from adsref.pipeline.render import render

    lights = tuple(dataclasses.replace(light, shadows=True) for light in scene.lights)
    rs = dataclasses.replace(scene.render, ssaa=ssaa, max_memory=None)
    try:
        lit = render(dataclasses.replace(scene, lights=lights, render=dataclasses.replace(rs, shadows="none")),
                     layers=False)
        shadowed = render(dataclasses.replace(scene, lights=lights, render=dataclasses.replace(rs, shadows="exact")),
                          layers=False)
    except MemoryBudgetError:
        return None
    return np.any(shadowed.rgb < lit.rgb * (1 - 1e-4) - 1e-7, axis=-1) & lit.mask


def _count_occluded(scene: Scene) -> int | None:
    darker = shadowed_pixels(scene)
    return None if darker is None else int(np.count_nonzero(darker))


def shadow_notes(scene: Scene, ambient_compared: bool) -> list[str]:
    """What the report says about shadows: Mitsuba's ``direct`` integrator and particle tracer always trace
    them; adsref does with ``[render] shadows = "exact"``, so only then do they stop being a difference, and
    what remains is named.  The notes on shadows are given only where some pixel is in a shadow
    (:func:`occluded_pixels`); the ambient one wherever the geometry can occlude itself."""
    if not scene.lights or not _can_occlude(scene):
        return []
    ambient = ["ambient occlusion: Mitsuba's constant emitter is occluded, the ADS ambient term is not"] \
        if ambient_compared else []
    occluded = occluded_pixels(scene)   # None: not counted (too large to render twice), so the notes stay
    if occluded == 0:
        return ambient
    rs = scene.render
    if rs.shadows == "none":
        return [f"shadows: Mitsuba traces them, adsref has none (render.shadows = \"none\", the lecture's model): "
                f"{'the pixels' if occluded is None else f'the {occluded} pixels'} in a shadow are a measured "
                "difference"] + ambient
    if rs.shadows == "exact":
        notes = ["shadows: traced by both (render.shadows = \"exact\"); what remains is the pixel filter at shadow "
                 "edges"]
    else:
        sm = rs.shadow_map
        notes = [f"shadows: shadow maps in adsref ({sm.size}^2, bias {sm.bias:g}, slope bias {sm.slope_bias:g}, "
                 f"pcf {sm.pcf}), rays in Mitsuba: acne, peter-panning and aliasing are measured differences"]
    if rs.shading != "phong":
        notes.append(f"shadows in {rs.shading} shading are evaluated per "
                     f"{'vertex and interpolated' if rs.shading == 'gouraud' else 'triangle centroid'}: their edges "
                     "follow the mesh, not the occluder")
    off = [i for i, light in enumerate(scene.lights) if not light.shadows]
    if off:
        notes.append(f"lights {off} have shadows = false: Mitsuba shadows them anyway, so their shadows are a "
                     "measured difference")
    notes += ambient
    for i, light in enumerate(scene.lights):
        if sampled_shadows(light) and light.shadows:
            notes.append(f"light {i}: the rectangle's visible share is estimated from {light.shadow_samples} "
                         "stratified shadow rays per point (noise in penumbrae)")
    return notes


def render_mitsuba(scene: Scene, spp: int = 64, variant: str | None = None, mode: str = "per-light",
                   specular: bool = True, seed: int = 0,
                   progress: Callable[[int, int, str], None] | None = None, quiet: bool = False,
                   sampler: str = "multijitter", integrator: str = "direct",
                   spot_profile: str = "mitsuba") -> MitsubaRender:
    """Render ``scene`` physically with Mitsuba 3 (direct illumination).

    ``mode = "per-light"`` renders each light alone (noise-free for delta
    lights apart from the pixel filter) and sums; ``"joint"`` renders all
    delta lights together, as Mitsuba would by itself (it then picks one light
    per sample); in both modes the ambient constant emitter (with diffuse-only
    BSDFs) and each area light (particle tracer) are passes of their own.  ``specular`` uses :class:`ADSPhongBSDF` where ``ks > 0``
    (otherwise the specular term is left out).  ``progress(done, total, label)``
    is called per pass.  ``sampler``: ``"multijitter"`` (stratified: its error falls faster than
    ``spp^-1/2`` on smooth images) or ``"independent"`` (plain Monte Carlo, ``spp^-1/2``); the particle
    tracer always uses ``independent``.  ``integrator``: ``"direct"`` (direct illumination, what the ADS model
    counts) or ``"path"`` (Mitsuba's path tracer with every bounce: interreflections too, for measuring what
    direct lighting leaves out); area lights (particle tracer) stay direct.  ``spot_profile``: ``"mitsuba"``
    (Mitsuba's own spot, linear in angle from ``inner`` to ``outer``: the falloff is then a measured difference)
    or ``"scene"`` (each spot's own falloff as Mitsuba's emission texture, :mod:`adsref.harness.spot_profile`:
    the light as the scene defines it, inverse square).
    """
    from adsref.scene.validate import validate

    validate(scene)   # the loader's checks for scenes built in Python, as render() does
    _check_options(mode, sampler, integrator, spot_profile)
    mi = load_mitsuba(variant, quiet=quiet)
    geo = cached_geometry(scene)
    with_spec = specular and geo.any_specular
    b = _Builder(mi, scene, geo, spp, with_spec, seed, sampler, spot_profile)
    delta = [l for l in scene.lights if delta_light(l)]
    areas = [l for l in scene.lights if module_for(l) is area]
    rects = [l for l in scene.lights if module_for(l) is rectangle]
    want_amb = any(a > 0 for a in scene.ambient)
    with_amb = want_amb and ambient_comparable(geo)
    notes = _model_notes(scene, delta, with_spec, mode, want_amb and not with_amb, spot_profile)
    passes = _delta_passes(b, scene, delta, mode, integrator, with_spec, notes)
    passes += _other_passes(b, scene, areas, rects, integrator, with_spec, with_amb)
    notes += _scene_notes(scene, geo, b, areas, rects, with_spec, with_amb)
    total, seconds = _render_passes(mi, passes, spp, seed, progress, (scene.render.height, scene.render.width, 3))
    bad = ~np.isfinite(total)
    if bad.any():
        notes.append(f"Mitsuba produced {int(bad.any(axis=-1).sum())} non-finite pixels; they are set to 0 and "
                     "excluded from the metrics")
        total[bad] = 0.0
    return MitsubaRender(finite=~bad.any(axis=-1), rgb=total.astype(np.float32), seconds=seconds,
                         variant=mi.variant(), spp=spp, mode=mode, passes=[p[0] for p in passes], notes=notes,
                         includes_ambient=with_amb, includes_specular=with_spec)


def _check_options(mode: str, sampler: str, integrator: str, spot_profile: str = "mitsuba") -> None:
    if mode not in ("per-light", "joint"):
        raise ValueError(f"mode must be 'per-light' or 'joint', got {mode!r}")
    if sampler not in ("multijitter", "independent"):
        raise ValueError(f"sampler must be 'multijitter' or 'independent', got {sampler!r}")
    if integrator not in ("direct", "path"):
        raise ValueError(f"integrator must be 'direct' or 'path', got {integrator!r}")
    if spot_profile not in ("mitsuba", "scene"):
        raise ValueError(f"spot_profile must be 'mitsuba' or 'scene', got {spot_profile!r}")


def _model_notes(scene: Scene, delta: list, with_spec: bool, mode: str, ambient_left_out: bool,
                 spot_profile: str = "mitsuba") -> list[str]:
    """What of the classic model Mitsuba cannot reproduce: ambient with ``ka != kd``, attenuation other than
    inverse square, spot falloffs other than Mitsuba's, a specular colour in a joint render."""
    notes = []
    if ambient_left_out:
        notes.append("ambient not comparable: ka != kd (or kd is textured), so Mitsuba's constant emitter cannot "
                     "reproduce ka * A; the comparison leaves ambient out")
    for l in delta:
        if attenuated(l) and not is_inverse_square(l.attenuation):
            att = l.attenuation
            desc = list(att) if not isinstance(att, AttenuationModel) else f"{att.model} {dict(att.params)}"
            notes.append(f"attenuation {desc} is not inverse square: Mitsuba's 1/r^2 is the physics "
                         "the difference measures")
        if cone(l) and spot_profile == "scene" and profile_supported(l):
            notes.append(f"spot falloff {l.falloff!r} given to Mitsuba's spot as its emission profile (a "
                         f"{PROFILE_SIZE}^2 texture, bilinear: its largest error along a texel row "
                         f"{profile_error(l):.1e})")
        elif cone(l) and spot_profile == "scene":
            notes.append(f"spot cone of {l.outer:g} degrees is too wide for a profile texture (at most "
                         f"{MAX_OUTER:g}): Mitsuba's own linear_angle spot; the falloff {l.falloff!r} is measured")
        elif cone(l) and l.falloff != "linear_angle":
            notes.append(f"spot falloff {l.falloff!r} differs from Mitsuba's linear_angle: measured, not hidden")
    if with_spec and mode == "joint" and any(np.any(np.asarray(specular_color(l)) != np.asarray(l.color))
                                             for l in scene.lights):
        notes.append("a light's specular colour differs from its colour: the joint render uses the colour")
    return notes


def _delta_passes(b, scene: Scene, delta: list, mode: str, integrator: str, with_spec: bool,
                  notes: list) -> list[tuple[str, dict]]:
    """The delta lights' passes: one per light (``per-light``; the specular lobe scaled by the light's specular
    colour over its colour) or all together (``joint``)."""
    delta_int = DIRECT_DELTA if integrator == "direct" else PATH
    if mode != "per-light":
        em = {f"light{i}": b.emitter(l) for i, l in enumerate(delta)}
        return [("all lights", b.scene_dict(em, delta_int))] if em else []
    passes = []
    for l in delta:
        scale = None
        if with_spec:
            c = np.asarray(l.color, dtype=np.float64)
            sc = np.asarray(specular_color(l), dtype=np.float64)
            scale = np.divide(sc, c, out=np.zeros(3), where=c > 0)
            if np.any((c == 0) & (sc > 0)):
                notes.append(f"light {scene.lights.index(l)}: colour 0 with a specular colour: Mitsuba's emitter "
                             "carries the colour, so that specular light is missing there")
        passes.append((f"light {scene.lights.index(l)} ({l.type})",
                       b.scene_dict({"light": b.emitter(l)}, delta_int, scale)))
    return passes


def _other_passes(b, scene: Scene, areas: list, rects: list, integrator: str, with_spec: bool,
                  with_amb: bool) -> list[tuple[str, dict]]:
    """Passes of their own: the ambient constant emitter, each area light (particle tracer), each rectangle."""
    mis_int = DIRECT_MIS if integrator == "direct" else PATH
    diffuse_only = np.zeros(3) if with_spec else None   # these lights have no specular part in the ADS model
    passes = []
    if with_amb:
        passes.append(("ambient (constant emitter)",
                       b.scene_dict({"ambient": {"type": "constant", "radiance": _rgb(scene.ambient)}}, mis_int,
                                    diffuse_only)))
    for i, l in enumerate(areas):
        passes.append((f"area light {scene.lights.index(l)} (ptracer)",
                       b.scene_dict({f"area{i}": b.emitter(l)}, {"type": "ptracer", "max_depth": 2,
                                                                    "hide_emitters": True}, diffuse_only)))
    for i, l in enumerate(rects):
        how = "(direct, MIS)" if integrator == "direct" else "(path)"
        passes.append((f"rectangle light {scene.lights.index(l)} {how}",
                       b.scene_dict({f"rect{i}": b.emitter(l)}, mis_int, diffuse_only)))
    return passes


def _scene_notes(scene: Scene, geo, b, areas: list, rects: list, with_spec: bool, with_amb: bool) -> list[str]:
    """What else differs: area and rectangle lights' specular and visibility, shadows, unlit shading,
    per-vertex ks."""
    notes = []
    if rects and with_spec:
        notes.append("a rectangle light's specular term (adsref: along its irradiance vector) is not rendered by "
                     "Mitsuba: the difference includes it")
    if rects and b.rectangle_visible(rects):
        notes.append("a rectangle light is in view: in Mitsuba it is a surface that hides what lies behind it")
    if areas and with_spec:
        notes.append("the area light's specular term is not rendered by Mitsuba (its particle tracer swaps the "
                     "BSDF's roles): the difference includes it")
    if areas and b.rectangle_visible(areas):
        notes.append("an area light's rectangle is in view: in Mitsuba it is a surface that hides what lies behind it")
    notes.extend(shadow_notes(scene, with_amb))
    if scene.render.shading == "none":
        notes.append("shading = \"none\" shows unlit kd: it is compared with Mitsuba's light transport only for "
                     "reference")
    for o in range(len(geo.vertex_ranges)):
        lo, hi = geo.vertex_ranges[o]
        if with_spec and hi > lo and not np.allclose(geo.ks[lo:hi], geo.ks[lo]):
            notes.append(f"objects[{o}]: per-vertex ks is not carried over; Mitsuba uses its first vertex's ks")
    return notes


def _render_passes(mi, passes: list, spp: int, seed: int, progress, shape) -> tuple[np.ndarray, float]:
    """The sum of the passes' images (float64, ``shape``) and the seconds Mitsuba took."""
    total = np.zeros(shape, dtype=np.float64)
    t0 = perf_counter()
    for k, (label, d) in enumerate(passes):
        total += np.asarray(mi.render(mi.load_dict(d), spp=spp, seed=seed), dtype=np.float64)[..., :3]
        if progress is not None:
            progress(k + 1, len(passes), label)
    return total, perf_counter() - t0
