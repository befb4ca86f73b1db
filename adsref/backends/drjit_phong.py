"""The per-sample Phong pass as one fused drjit kernel (LLVM JIT, on every core).

The reference is numpy (:class:`adsref.shaders.phong.PhongShader`): some 80
array operations per chunk of samples, each a pass over memory, and one core at
a time because numpy takes the GIL back between calls.  drjit, the array
library under Mitsuba (a dependency already), records the same arithmetic and
compiles it with LLVM into one vectorized kernel that runs on all cores.  A
kernel is compiled once per scene *structure* (light types, falloffs, attenuation
models and their exponents, specular model, camera type, which attributes vary); every value (positions, colours,
angles, coefficients) is a kernel parameter, so new lights or materials reuse
it (drjit caches kernels in memory and on disk).

The lighting equations are not re-derived here: the kernel records
:func:`adsref.shaders.ads.shade` itself, with drjit's arrays
(:class:`adsref.backends.arrays.DrjitArrays`), and the camera-frame positions,
normals and view vectors are :mod:`adsref.shaders.surface`'s, recorded the same
way.  What this module writes is the attribute stage's data flow on drjit (the
planes gathered at the samples, material lookups), from the same
:class:`adsref.shaders.phong.PhongInputs` the numpy shader reads, held to it by
tests/test_phong_kernel.py.

Supported: Phong shading with every light type (point, spot, directional, the
lecture's area light and the rectangle light's exact form factor), every spot
falloff (adsref's four and the glTF cones: :mod:`adsref.lights.cones`), every
attenuation model (the polynomial and the engines': :mod:`adsref.lights.attenuation`),
all written once over ``ops`` and recorded here, the four specular models,
per-object or per-vertex ka/kd/ks, perspective and orthographic cameras, both
cull modes, every ``geometry_precision``, exact shadows (the shadow rays
generated on drjit, traced by Embree) and shadow maps (the samples' positions
generated on drjit, the maps looked up by :mod:`adsref.shadows.maps`):
:mod:`adsref.backends.drjit_shadows`.  Scenes with a texture, a rectangle light
casting exact shadows (its stratified shadow samples are numpy's:
:mod:`adsref.lights.rectangle`), and images of more than 2^30 samples, are
shaded by numpy (:func:`unsupported` says why).

drjit's LLVM backend needs LLVM 16 or newer (:mod:`adsref.backends.runtime`);
without it the renderer uses numpy and says so once.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from adsref.backends.drjit_samples import SampleKernel, precise_offsets, precise_positions
from adsref.backends.runtime import drjit_llvm, started, tell_fallback  # noqa: F401  (re-exported)
from adsref.lights.types import kernel_exact_shadows
from adsref.pipeline.cameras import image_plane
from adsref.pipeline.raster import SUBPIXEL
from adsref.shaders import surface
from adsref.shaders.ads import shade

MAX_SAMPLES = 1 << 30   # larger images are shaded by numpy


def unsupported(scene, ctx) -> str | None:
    """Why the kernel cannot shade this scene (None if it can); ``ctx`` its
    :class:`adsref.shaders.context.ShadingContext`."""
    if ctx.materials.any_texture:
        return "a texture"
    rs = scene.render
    if rs.width * rs.height * rs.ssaa ** 2 > MAX_SAMPLES:   # its sample indices (times 3 channels) are 32-bit
        return f"more than 2^30 samples ({rs.width} x {rs.height} at ssaa {rs.ssaa})"
    if rs.shading != "phong":    # lit on the host (per vertex, per triangle): any light and attenuation
        return None
    for i, light in enumerate(scene.lights):
        if rs.shadows == "exact" and light.shadows and not kernel_exact_shadows(light):
            return (f"lights[{i}], a {light.type} light, casts exact shadows (its stratified shadow samples are "
                    f"drawn by numpy)")
    return None


class PhongKernel(SampleKernel):
    """The Phong pass of one render on drjit: :class:`adsref.shaders.phong.PhongInputs` uploaded once, then
    :meth:`shade` per band of the visibility buffer (the sample-shading interface of
    :class:`adsref.backends.numpy_shading.NumpyShading`)."""

    def __init__(self, inputs, shadows=None):
        """``shadows``: the numpy shader's :class:`adsref.shadows.SampleShadows` (exact shadows), or None."""
        dr, _ = drjit_llvm()
        if dr is None:
            raise RuntimeError("drjit's LLVM backend is not available")
        super().__init__(dr, inputs.planes, inputs.ctx.materials, inputs.ctx.frame)
        L = self.L
        self.inp = dataclasses.replace(inputs, planes=inputs.planes.without_table())   # uploaded: kept without it
        self.face_n = L.Float(np.ascontiguousarray(inputs.face_normals, dtype=np.float32).ravel())
        f64 = inputs.float64
        self.use64 = f64 is not None
        if self.use64:   # float64 positions and normals (adsref.pipeline.precision), for every sample
            self.depth64 = L.Float64(np.ascontiguousarray(f64.depth.T).ravel())     # (R, 3 [a, b, c])
            self.normal64 = L.Float64(np.ascontiguousarray(f64.normal_table).ravel())  # (R, 3, 3 [a, b, c])
            self.face_n64 = L.Float64(np.ascontiguousarray(f64.face_normals).ravel())
            self.X0_64, self.Y0_64 = L.Float64(f64.X0), L.Float64(f64.Y0)
        self._cancel = self._normals_can_cancel(inputs)   # launched now, read when the kernel is recorded
        self.shadows = None
        if shadows is not None:   # shadow rays generated here, traced by Embree (adsref.backends.drjit_shadows)
            from adsref.backends.drjit_shadows import KernelShadows
            from adsref.pipeline.schedule import thread_count
            self.shadows = KernelShadows(self, shadows, thread_count())

    @property
    def shades_anywhere(self) -> bool:
        """Not with shadows: their rays are traced and their maps looked up on the host."""
        return self.shadows is None

    def layers(self, s):
        """The lighting equations of :func:`adsref.shaders.ads.shade`, recorded into the kernel."""
        v, P, n = self._view(s), self._positions(s), self._normals(s)
        vis = None
        if self.shadows is not None:   # decided on float32 positions and normals, as the numpy shader does
            P32, n32 = (self._positions(s, False), self._normals(s, False)) if self.use64 else (P, n)
            vis = self.shadows.visibility(s, P32, n32, like=n[0])
        ka, kd, ks = (self.material(s, name) for name in ("ka", "kd", "ks"))
        scene = self.inp.ctx.scene
        out = shade(P, n, v, ka, kd, ks, self.shininess(s), scene.ambient, self.inp.lights,
                    scene.render.specular_model, self.inp.ctx.with_specular, ops=self.ops, visibility=vis)
        return out.ambient, out.diffuse, out.specular

    def _normals(self, s, use64=None):
        """Renormalized interpolated normals; the triangle's own where they cancel
        (:func:`adsref.shaders.surface.normals`).  In float64 from float64 planes where the precision policy asks
        (``n.l`` then decided in float64; ``use64`` False: float32): :func:`adsref.shaders.surface.precise_normals`."""
        dr, L = self.dr, self.L
        if self.use64 if use64 is None else use64:
            D = L.Float64
            dx, dy = precise_offsets(self, s.t, s.row, s.col, self.X0_64, self.Y0_64)
            planes = [[dr.gather(D, self.normal64, s.t * 9 + (3 * c + j)) for j in range(3)] for c in range(3)]
            face = lambda mask: [dr.gather(D, self.face_n64, s.t * 3 + j, mask) for j in range(3)]  # noqa: E731
            return surface.precise_normals(self.ops, planes, dx, dy, face)
        face = None
        if self.normals_cancel:
            face = lambda mask: [dr.gather(L.Float, self.face_n, s.t * 3 + j, mask) for j in range(3)]  # noqa: E731
        return surface.normals(self.ops, self._attribute_raw(s, "normal"), s.den, self.inp.planes.perspective, face)

    def _normals_can_cancel(self, inputs):
        """Whether the float32 normals of some triangle may cancel at one of its samples
        (:func:`adsref.shaders.surface.normals_can_cancel` over the triangles' snapped vertices, on drjit): only
        then is the face-normal fallback recorded (its gathers cost about a tenth of the kernel on a smooth mesh).
        Taken as True without the bound where there are more than one triangle per 16 samples (the bound would
        cost more than the fallback) or the snapped vertices are gone.  A bool, or the count of such triangles
        as a drjit UInt32 of one element (launched, not waited for: :attr:`normals_cancel` reads it)."""
        dr, L = self.dr, self.L
        planes, frame, tris = inputs.planes, inputs.ctx.frame, inputs.ctx.tris
        R = len(planes.X0)
        if R == 0:
            return False
        if 16 * R > frame.width * frame.height or getattr(tris, "Xf", None) is None or len(tris.Xf) != R:
            return True
        D, r = L.Float64, dr.arange(L.UInt32, R)
        row = [D(v) for v in self._gather_row(self.planes, self.row_width, r)]
        plane = lambda k: tuple(row[3 * k + j] for j in range(3))  # noqa: E731
        snapped = [D(L.Int64(np.ascontiguousarray(a, dtype=np.int64).ravel())) * (1.0 / SUBPIXEL)
                   for a in (tris.Xf, tris.Yf)]
        corners = [(dr.gather(D, snapped[0], 3 * r + k), dr.gather(D, snapped[1], 3 * r + k)) for k in range(3)]
        sl = self.slots["normal"]
        may = surface.normals_can_cancel(self.ops, [plane(k) for k in range(sl.start, sl.stop)],
                                         plane(self.k1 - 1) if self.perspective else None, corners,
                                         (row[3 * self.k1], row[3 * self.k1 + 1]))
        count = dr.zeros(L.UInt32, 1)    # counted in the bound's kernel (drjit's any() would wait for it)
        dr.scatter_reduce(dr.ReduceOp.Add, count, 1, 0, may)
        dr.eval(count)   # runs while the bands rasterize; :attr:`normals_cancel` reads it
        return count

    @property
    def normals_cancel(self) -> bool:
        """Whether the kernel records the face-normal fallback (:meth:`_normals_can_cancel`)."""
        if not isinstance(self._cancel, bool):
            self._cancel = int(self._cancel[0]) > 0
        return self._cancel

    def _view(self, s):
        """``v = -d / |d|`` on the primary ray ``d = (sx, sy, -1)`` (:func:`adsref.shaders.surface.view_vectors`)."""
        s.sx, s.sy = image_plane(self.frame, s.x, s.y, ops=self.ops)
        return surface.view_vectors(self.ops, s.sx, s.sy, self.frame.perspective)

    def _positions(self, s, use64=None):
        """Camera-frame positions ``P = w d`` (perspective) or ``(sx, sy, -depth)``, float64 where asked
        (:func:`adsref.shaders.surface.positions`, :func:`adsref.backends.drjit_samples.precise_positions`)."""
        if self.use64 if use64 is None else use64:
            return precise_positions(self, s.t, s.row, s.col, self.depth64, self.X0_64, self.Y0_64)
        depth = s.den if self.frame.perspective else self._attribute(s, "depth")[0]
        return surface.positions(self.ops, s.sx, s.sy, depth, self.frame.perspective)
