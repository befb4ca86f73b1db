"""Phong shading: normals interpolated and renormalized, the ADS model evaluated per sample.

Shading runs in the camera's frame: eye at the origin, x right, y up, looking down -z, so the ray through a
sample is ``d = (sx, sy, -1)``, the position ``P = w d`` (perspective) or ``(sx, sy, -depth)`` (orthographic) and
the view vector ``v = -d / |d|``.  :class:`PhongInputs` is what either backend needs (the numpy
:class:`PhongShader` here, the drjit kernel :class:`adsref.backends.drjit_phong.PhongKernel`); both call the
same equations (:mod:`adsref.shaders.surface` for ``P``, ``n`` and ``v``, :func:`adsref.shaders.ads.shade`).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from adsref.backends.arrays import NUMPY
from adsref.lights.incident import in_frame
from adsref.pipeline.attributes import AttributePlanes, Rotated, build_planes, face_normals
from adsref.pipeline.cameras import image_plane
from adsref.pipeline.precision import Float64Samples, precise_triangles
from adsref.pipeline.raster import Fragments
from adsref.shaders.ads import Layers, shade
from adsref.shaders.surface import normals as shading_normals, positions as sample_positions, view_vectors
from adsref.shaders.context import ShadingContext
from adsref.shadows import SampleShadows


@dataclass
class PhongInputs:
    """Everything per-sample Phong shading reads, prepared once per render.

    ``planes`` hold the camera-frame normals (slot ``normal``), per-vertex ``ka``/``kd``/``ks`` where they vary,
    and the view depth (slot ``depth``, orthographic); ``face_normals`` (R, 3) are the fallback where
    interpolated normals cancel; ``precision`` is ``"float32"``, ``"float64"`` or ``"auto"`` with ``precise``
    the (R,) triangles shaded in float64, whose planes ``float64`` holds.
    """

    ctx: ShadingContext
    rotation: np.ndarray
    lights: tuple
    planes: AttributePlanes
    face_normals: np.ndarray
    precision: str
    precise: np.ndarray | None
    float64: Float64Samples | None


@dataclass
class SurfaceSamples:
    """The model's inputs at N samples, in the camera's frame: positions ``P``, unit normals ``n`` and view vectors
    ``v`` (3, N) (``v`` (3, 1) orthographic), ``ka``/``kd``/``ks`` (3, N) or (3, 1), ``shininess`` (N,) or a
    scalar, and the shadows' per-light visibility (None, or per light None or (N,))."""

    P: np.ndarray
    n: np.ndarray
    v: np.ndarray
    ka: np.ndarray
    kd: np.ndarray
    ks: np.ndarray
    shininess: np.ndarray
    visibility: tuple | None


def phong_inputs(ctx: ShadingContext) -> PhongInputs:
    """The planes, frame-rotated lights and precision of a Phong render."""
    frame, geo, tris = ctx.frame, ctx.geo, ctx.tris
    rotation = frame.view[:3, :3]
    normals = Rotated(geo.normals, rotation)                  # turned by the setup backend as it builds the planes
    attrs = [("normal", normals, Rotated(geo.normals, -rotation) if ctx.two_sided else None)]
    if not frame.perspective:
        attrs.append(("depth", None, None))
    attrs += [(name, getattr(geo, name), None) for name in ("ka", "kd", "ks") if ctx.materials.varying(name)]
    attrs += ctx.uv_attribute()
    planes = build_planes(tris, geo, attrs, frame.perspective, screen_space=False)
    precision, precise = ctx.scene.render.geometry_precision, None
    if precision == "auto":
        precise = precise_triangles(ctx.scene.lights, geo, frame, tris)
        if not np.any(precise):
            precision, precise = "float32", None
    build = tris.normal_builder or face_normals                # the setup's backend turns them (the same floats)
    fn = build(tris, geo, rotation, ctx.two_sided, np.float64 if precision != "float32" else np.float32)
    f64 = Float64Samples(tris, geo, frame, rotation, fn, ctx.two_sided, False) if precision != "float32" else None
    lights = tuple(in_frame(light, rotation, frame.eye) for light in ctx.scene.lights)
    return PhongInputs(ctx, rotation, lights, planes, fn.astype(np.float32, copy=False), precision, precise, f64)


class PhongShader:
    """The numpy reference: :meth:`shade` evaluates the model at one chunk of samples."""

    mode = "phong"

    def __init__(self, ctx: ShadingContext):
        self.ctx = ctx
        self.inputs = phong_inputs(ctx)
        self.shadows = SampleShadows.of(ctx, self.inputs)   # adsref.shadows at the samples, or None

    def kernel_inputs(self) -> PhongInputs:
        """What a Phong kernel reads (with :attr:`shadows`, the shadow tables)."""
        return self.inputs

    def hand_over(self) -> PhongInputs:
        """:meth:`kernel_inputs` for a kernel that shades this render's samples from here on: the shader's record is
        replaced by one without the planes' table (a new record; none is changed in place), so that once the
        kernel has uploaded it, nothing holds the numpy table and it is freed."""
        inputs = self.inputs
        self.inputs = dataclasses.replace(inputs, planes=inputs.planes.without_table())
        return inputs

    def surface(self, frag: Fragments) -> SurfaceSamples:
        """What the model is evaluated with at the samples (float32 positions and normals)."""
        ctx, inp = self.ctx, self.inputs
        num = inp.planes.interpolate(frag)
        n = self._normals(frag, num)
        v, P = self._view_and_positions(frag, num)
        kd = ctx.kd_at(inp.planes, num, frag)
        ka, ks = (ctx.material_at(inp.planes, num, frag, name) for name in ("ka", "ks"))
        shin = ctx.materials.object_value("shininess", frag)
        vis = self.shadows.visibility(frag, P, n) if self.shadows is not None else None   # shadows: per light V
        return SurfaceSamples(P, n, v, ka, kd, ks, shin, vis)

    def shade(self, frag: Fragments) -> Layers:
        inp = self.inputs
        sf = self.surface(frag)
        P, n, v, ka, kd, ks, shin, vis = sf.P, sf.n, sf.v, sf.ka, sf.kd, sf.ks, sf.shininess, sf.visibility
        sel, all64 = self._float64_samples(frag)
        if all64:
            return self._light(inp.float64.positions(frag), inp.float64.normals(frag), v, ka, kd, ks, shin, vis)
        out = self._light(P, n, v, ka, kd, ks, shin, vis)
        if sel is not None:  # the samples float32 cannot resolve, again with float64 positions and normals
            sub = lambda a: a[..., sel] if np.ndim(a) and np.shape(a)[-1] == len(frag) else a  # noqa: E731
            vis_sel = None if vis is None else tuple(None if x is None else x[sel] for x in vis)
            fix = self._light(inp.float64.positions(frag, sel), inp.float64.normals(frag, sel), sub(v), sub(ka),
                              sub(kd), sub(ks), sub(shin), vis_sel)
            for name in ("ambient", "diffuse", "specular"):
                getattr(out, name)[:, sel] = getattr(fix, name)
        return out

    def _light(self, P, n, v, ka, kd, ks, shin, visibility=None) -> Layers:
        scene = self.ctx.scene
        out = shade(P, n, v, ka, kd, ks, shin, scene.ambient, self.inputs.lights, scene.render.specular_model,
                    self.ctx.with_specular, visibility=visibility)
        return out if out.ambient.dtype == np.float32 else Layers(*(a.astype(np.float32) for a in
                                                                    (out.ambient, out.diffuse, out.specular)))

    def _normals(self, frag: Fragments, num: np.ndarray) -> np.ndarray:
        """Renormalized interpolated normals (3, N) float32; the triangle's own where they cancel
        (:func:`adsref.shaders.surface.normals`)."""
        inp = self.inputs
        face = lambda mask: inp.face_normals[frag.triangles()[mask]].T   # noqa: E731
        with np.errstate(divide="ignore"):      # 1 / |m| of cancelled normals: masked
            return shading_normals(NUMPY, num[inp.planes.slots["normal"]], num[-1], inp.planes.perspective, face)

    def _view_and_positions(self, frag: Fragments, num: np.ndarray):
        """``v = -d / |d|`` and ``P`` (3, N) float32 on the primary rays ``d = (sx, sy, -1)``
        (:mod:`adsref.shaders.surface`)."""
        fr = self.ctx.frame
        sx, sy = image_plane(fr, frag.x(), frag.y(), np.float32)
        depth = num[-1] if fr.perspective else num[self.inputs.planes.slots["depth"]][0]
        return view_vectors(NUMPY, sx, sy, fr.perspective), sample_positions(NUMPY, sx, sy, depth, fr.perspective)

    def _float64_samples(self, frag: Fragments) -> tuple[np.ndarray | None, bool]:
        """``(sel, all)``: the samples of float64 triangles (None if none), or all of them."""
        inp = self.inputs
        if inp.precision == "float64":
            return None, True
        if inp.precise is None:
            return None, False
        precise = np.take(inp.precise, frag.tri)
        if np.all(precise):
            return None, True
        return (np.flatnonzero(frag.per_sample(precise)) if np.any(precise) else None), False
