"""The per-sample Phong pass as one fused drjit kernel (LLVM JIT, on every core).

The reference is numpy (:class:`adsref.shaders.phong.PhongShader`): some 80
array operations per chunk of samples, each a pass over memory, and one core at
a time because numpy takes the GIL back between calls.  drjit, the array
library under Mitsuba (a dependency already), records the same arithmetic and
compiles it with LLVM into one vectorized kernel that runs on all cores.  A
kernel is compiled once per scene *structure* (light types, falloffs, specular
model, camera type, which attributes vary); every value (positions, colours,
angles, coefficients) is a kernel parameter, so new lights or materials reuse
it (drjit caches kernels in memory and on disk).

The lighting equations are not re-derived here: the kernel records
:func:`adsref.shaders.ads.shade` itself, with drjit's arrays
(:class:`adsref.backends.arrays.DrjitArrays`).  What this module writes is the
attribute stage on drjit (planes at the samples, positions, normals, material
lookups), from the same :class:`adsref.shaders.phong.PhongInputs` the numpy
shader reads, held to it by tests/test_phong_kernel.py.

Supported: Phong shading with point, spot (all four falloffs), directional and
the lecture's area lights, polynomial attenuation ``[a0, a1, a2]``, the four
specular models, per-object or per-vertex ka/kd/ks, perspective and
orthographic cameras, both cull modes, every ``geometry_precision``.  Scenes
with a texture, a rectangle light or an engine attenuation model, and images
of more than 2^30 samples, are shaded by numpy (:func:`unsupported` says why).

drjit's LLVM backend needs LLVM 16 or newer (:func:`adsref.harness.variant.find_llvm`);
without it the renderer uses numpy and says so once.
"""

from __future__ import annotations

import os
import sys

import numpy as np

from adsref.lights.attenuation import polynomial_coefficients
from adsref.pipeline.cameras import image_plane_maps
from adsref.harness.variant import find_llvm
from adsref.backends.drjit_raster import floor_divide
from adsref.backends.arrays import DrjitArrays, normalize
from adsref.lights.types import in_kernel
from adsref.shaders.ads import shade

MAX_SAMPLES = 1 << 30   # larger images are shaded by numpy
LAUNCH_SAMPLES = 1 << 22   # samples recorded into one launch (bounds its index and id buffers)
_state: tuple | None = None
_told = False


def drjit_llvm():
    """``(drjit module or None, why)``: drjit with a working LLVM backend, imported on first use only."""
    global _state
    if _state is None:
        path, why = find_llvm()
        if path is None:
            _state = (None, why)
        else:
            os.environ.setdefault("DRJIT_LIBLLVM_PATH", path)
            try:
                import drjit as dr
                ok = dr.has_backend(dr.JitBackend.LLVM)
            except Exception as exc:  # an import or LLVM initialisation failure: numpy shades instead
                _state = (None, f"drjit's LLVM backend failed ({exc})")
            else:
                _state = (dr, why) if ok else (None, f"drjit found no usable LLVM backend ({why})")
    return _state


def tell_fallback(why: str) -> None:
    """One line on stderr, once per process, when ``auto`` cannot use the kernel for want of LLVM."""
    global _told
    if not _told:
        print(f"adsref: Phong shading on numpy (one core): {why}", file=sys.stderr)
        _told = True


def unsupported(scene, ctx) -> str | None:
    """Why the kernel cannot shade this scene (None if it can); ``ctx`` its
    :class:`adsref.shaders.context.ShadingContext`."""
    if scene.render.shading != "phong":
        return f"shading mode {scene.render.shading!r} (the kernel does Phong shading)"
    if ctx.materials.any_texture:
        return "a texture"
    rs = scene.render
    if rs.width * rs.height * rs.ssaa ** 2 > MAX_SAMPLES:   # its sample indices (times 3 channels) are 32-bit
        return f"more than 2^30 samples ({rs.width} x {rs.height} at ssaa {rs.ssaa})"
    for i, light in enumerate(scene.lights):
        if not in_kernel(light):
            return f"lights[{i}] is a {type(light).__name__.removesuffix('Light').lower()} light"
        att = getattr(light, "attenuation", None)
        if att is not None and polynomial_coefficients(att) is None:
            return f"lights[{i}] has the {att.model!r} attenuation model"
    return None


class PhongKernel:
    """The Phong pass of one render on drjit: :class:`adsref.shaders.phong.PhongInputs` uploaded once, then
    :meth:`shade` per band of the visibility buffer (the sample-shading interface of
    :class:`adsref.backends.numpy_shading.NumpyShading`)."""

    name = "drjit-llvm"
    needs_spans = False     # reads the visibility buffer itself
    threaded = False        # recorded on the calling thread; the kernel runs on drjit's pool of every core

    def __init__(self, inputs):
        dr, _ = drjit_llvm()
        if dr is None:
            raise RuntimeError("drjit's LLVM backend is not available")
        import drjit.llvm as L

        self.dr, self.L, self.inp = dr, L, inputs
        self.ops = DrjitArrays(dr, L)
        ctx, mats = inputs.ctx, inputs.ctx.materials
        # attribute planes interleaved per triangle, [k][a, b, c]: one triangle's gathers share a cache line or two
        table = inputs.planes.table                              # (R, K + 1, 3 [a, b, c])
        self.k1 = table.shape[1]
        self.planes = L.Float(np.ascontiguousarray(table, dtype=np.float32).ravel())
        self.X0, self.Y0 = L.Float(inputs.planes.X0), L.Float(inputs.planes.Y0)
        self.face_n = L.Float(np.ascontiguousarray(inputs.face_normals, dtype=np.float32).ravel())
        self.n_obj = len(mats.shininess)
        if self.n_obj > 1:
            self.tri_object = L.UInt32(mats.tri_object.astype(np.uint32))
            self.obj = {nm: L.Float(np.ascontiguousarray(t, dtype=np.float32).ravel()) for nm, t in mats.tables.items()}
            self.obj["shininess"] = L.Float(mats.shininess)
        f64 = inputs.float64
        self.use64 = f64 is not None
        if self.use64:   # float64 positions and normals (adsref.pipeline.precision), for every sample
            self.depth64 = L.Float64(np.ascontiguousarray(f64.depth.T).ravel())     # (R, 3 [a, b, c])
            self.normal64 = L.Float64(np.ascontiguousarray(f64.normal_table).ravel())  # (R, 3, 3 [a, b, c])
            self.face_n64 = L.Float64(np.ascontiguousarray(f64.face_normals).ravel())
            self.X0_64, self.Y0_64 = L.Float64(f64.X0), L.Float64(f64.Y0)
        self.maps = image_plane_maps(ctx.frame)                  # sx = ax x + bx, sy = ay y + by
        self._bad = dr.zeros(L.UInt32, 1)
        self._pending: list = []    # bands recorded into one launch: (vis, first, width, images, offset)

    # -- helpers ----------------------------------------------------------------------------------
    def _f(self, v, t=None):
        """An opaque scalar: a kernel parameter, so another value reuses the compiled kernel."""
        return self.dr.opaque(t or self.L.Float, float(v))

    def _vec(self, v, t=None):
        return [self._f(x, t) for x in v]

    def _row_col(self, idx, width: int):
        """``(idx // width, idx % width)`` by :func:`adsref.backends.drjit_raster.floor_divide` (no vector integer
        division in LLVM)."""
        w = self.dr.opaque(self.L.Int32, width)
        i = self.L.Int32(idx)
        row = floor_divide(self.dr, i, w)
        return row, i - row * w

    # -- images ------------------------------------------------------------------------------------
    def images(self, count: int, layers: bool) -> list:
        """Zeroed pixel-interleaved (r, g, b) images of ``count`` samples for :meth:`shade`: rgb, then ambient,
        diffuse and specular with ``layers``."""
        return [self.dr.zeros(self.L.Float, 3 * count) for _ in range(4 if layers else 1)]

    def shade(self, vis: np.ndarray, spans, first: int, width: int, images: list, offset: int = 0) -> None:
        """Shade the samples ``first + i`` of the visibility buffer ``vis`` (n,) int32 (rows of ``width``
        samples; -1 is background, left untouched) into ``images`` at sample ``first + i - offset``.

        Consecutive bands into the same images are gathered into one launch of up to :data:`LAUNCH_SAMPLES`;
        what is left is recorded at :meth:`finish`.  ``spans`` is unused (the kernel reads ``vis``).
        """
        pend = self._pending
        if pend and (pend[-1][3] is not images or pend[-1][1] + len(pend[-1][0]) != first):
            self._flush()
        pend.append((vis, first, width, images, offset))
        if sum(len(p[0]) for p in pend) >= LAUNCH_SAMPLES:
            self._flush()

    def _flush(self) -> None:
        pend, self._pending = self._pending, []
        if pend:
            vis = pend[0][0] if len(pend) == 1 else np.concatenate([p[0] for p in pend])
            _, first, width, images, offset = pend[0]
            self._record(vis, first, width, images, offset)

    def finish(self, images: list) -> tuple[list[np.ndarray], int]:
        """Run what :meth:`shade` recorded: ``images`` as numpy (count, 3) float32 views of drjit's memory
        (no copy) and the number of samples whose colour is not finite so far."""
        self._flush()
        self.dr.eval(images, self._bad)
        return [buf.numpy().reshape(-1, 3) for buf in images], int(self._bad.numpy()[0])

    def _record(self, vis: np.ndarray, first: int, width: int, images: list, offset: int) -> None:
        """Record the shading of the covered samples of ``vis`` (``dr.compress``) and their scatter."""
        dr, L, inp = self.dr, self.L, self.inp
        tri_all = L.Int32(np.ascontiguousarray(vis, dtype=np.int32).ravel())
        sel = dr.compress(tri_all >= 0)                          # the covered samples
        if dr.width(sel) == 0:
            return
        t = L.UInt32(dr.gather(L.Int32, tri_all, sel))
        idx = sel + dr.opaque(L.UInt32, first)
        row, col = self._row_col(idx, width)
        s = _Samples(t, row, col, L.Float(col) + 0.5, L.Float(row) + 0.5)
        s.dx = s.x - dr.gather(L.Float, self.X0, t)
        s.dy = s.y - dr.gather(L.Float, self.Y0, t)
        s.den = self._plane(s, self.k1 - 1)
        v, P, n = self._view(s), self._positions(s), self._normals(s)
        ka, kd, ks, p = self._materials(s)
        scene = inp.ctx.scene   # the lighting equations of adsref.shaders.ads, recorded into the kernel
        out = shade(P, n, v, ka, kd, ks, p, scene.ambient, inp.lights, scene.render.specular_model,
                    inp.ctx.with_specular, ops=self.ops)
        values = [tuple(L.Float(c) for c in part) for part in (out.total, out.ambient, out.diffuse, out.specular)]
        target = idx - dr.opaque(L.UInt32, offset)
        for buf, img in zip(images, values):   # one (r, g, b) scatter per image: pixel-interleaved, as ``out``
            dr.scatter(buf, L.Array3f(*img), target)
        total = values[0]
        finite = dr.isfinite(total[0]) & dr.isfinite(total[1]) & dr.isfinite(total[2])
        dr.scatter_reduce(dr.ReduceOp.Add, self._bad, 1, 0, ~finite)

    # -- the attribute stage, as adsref.pipeline.attributes and adsref.shaders.phong do it in numpy ------------
    def _plane(self, s, k: int):
        """Plane ``k`` ``a (x - X0) + b (y - Y0) + c`` at the samples."""
        dr, F = self.dr, self.L.Float
        base = s.t * (3 * self.k1) + 3 * k
        g = [dr.gather(F, self.planes, base + j) for j in range(3)]
        return g[0] * s.dx + g[1] * s.dy + g[2]

    def _attribute(self, s, name: str) -> list:
        """Attribute ``name``: its planes, divided by the denominator with perspective."""
        vals = self._attribute_raw(s, name)
        return [v / s.den for v in vals] if self.inp.planes.perspective else vals

    def _normals(self, s):
        """Renormalized interpolated normals; the triangle's own where they cancel.  In float64 from float64
        planes where the precision policy asks (``n.l`` then decided in float64)."""
        dr, L = self.dr, self.L
        if self.use64:
            D = L.Float64
            x64, y64 = D(s.col) + 0.5, D(s.row) + 0.5
            dx, dy = x64 - dr.gather(D, self.X0_64, s.t), y64 - dr.gather(D, self.Y0_64, s.t)
            base = s.t * 9
            nrm = []
            for c in range(3):
                g = [dr.gather(D, self.normal64, base + 3 * c + j) for j in range(3)]
                nrm.append(g[0] * dx + g[1] * dy + g[2])
            n, n2, _ = normalize(self.ops, nrm)
            scale = dr.maximum(dr.maximum(dr.abs(nrm[0]), dr.abs(nrm[1])), dr.abs(nrm[2]))
            bad = ~(dr.sqrt(n2) > 1e-9 * scale) | (n2 == 0)
            return [dr.select(bad, dr.gather(D, self.face_n64, s.t * 3 + j, bad), n[j]) for j in range(3)]
        n, n2, _ = normalize(self.ops, self._attribute_raw(s, "normal"))
        degenerate = n2 <= dr.square(1e-6 * s.den) if self.inp.planes.perspective else n2 <= 1e-12
        return [dr.select(degenerate, dr.gather(L.Float, self.face_n, s.t * 3 + j, degenerate), n[j])
                for j in range(3)]

    def _attribute_raw(self, s, name: str) -> list:
        sl = self.inp.planes.slots[name]
        return [self._plane(s, k) for k in range(sl.start, sl.stop)]

    def _view(self, s):
        """``v = -d / |d|`` on the primary ray ``d = (sx, sy, -1)`` (orthographic: ``(0, 0, 1)``)."""
        dr, F = self.dr, self.L.Float
        (ax, bx), (ay, by) = self.maps
        s.sx, s.sy = s.x * self._f(ax) + self._f(bx), s.y * self._f(ay) + self._f(by)
        if not self.inp.ctx.frame.perspective:
            return [F(0.0), F(0.0), F(1.0)]
        inv = 1.0 / dr.sqrt(s.sx * s.sx + s.sy * s.sy + 1.0)
        return [-s.sx * inv, -s.sy * inv, inv]

    def _positions(self, s):
        """Camera-frame positions ``P = w d`` (perspective) or ``(sx, sy, -depth)``, float64 where asked."""
        dr, L = self.dr, self.L
        persp = self.inp.ctx.frame.perspective
        if not self.use64:
            if persp:
                w = 1.0 / s.den
                return [s.sx * w, s.sy * w, -w]
            return [s.sx, s.sy, -self._attribute(s, "depth")[0]]
        D = L.Float64
        (ax, bx), (ay, by) = self.maps
        x64, y64 = D(s.col) + 0.5, D(s.row) + 0.5
        g = [dr.gather(D, self.depth64, s.t * 3 + j) for j in range(3)]
        depth = g[0] * (x64 - dr.gather(D, self.X0_64, s.t)) + g[1] * (y64 - dr.gather(D, self.Y0_64, s.t)) + g[2]
        sx64, sy64 = x64 * self._f(ax, D) + self._f(bx, D), y64 * self._f(ay, D) + self._f(by, D)
        if persp:
            w = 1.0 / depth
            return [sx64 * w, sy64 * w, -w]
        return [sx64, sy64, -depth]

    def _materials(self, s):
        """``ka``, ``kd``, ``ks`` (interpolated where they vary, else the object's) and the shininess."""
        dr, F = self.dr, self.L.Float
        mats = self.inp.ctx.materials
        obj = dr.gather(self.L.UInt32, self.tri_object, s.t) if self.n_obj > 1 else None   # each sample's object
        out = []
        for name in ("ka", "kd", "ks"):
            if name in self.inp.planes.slots:
                out.append([dr.maximum(c, 0.0) for c in self._attribute(s, name)])
            elif obj is None:
                out.append(self._vec(mats.tables[name][0]))
            else:
                out.append([dr.gather(F, self.obj[name], obj * 3 + j) for j in range(3)])
        p = self._f(mats.shininess[0]) if obj is None else dr.gather(F, self.obj["shininess"], obj)
        return (*out, p)


class _Samples:
    """The covered samples of one launch: raster triangle, row, column, pixel centre; filled in as recorded."""

    def __init__(self, t, row, col, x, y):
        self.t, self.row, self.col, self.x, self.y = t, row, col, x, y
        self.dx = self.dy = self.den = self.sx = self.sy = None


def backend_choice(requested: str | None) -> str:
    """``auto``, ``numpy`` or ``drjit``: the argument, else ``ADSREF_BACKEND``, else ``auto``."""
    choice = requested or os.environ.get("ADSREF_BACKEND") or "auto"
    if choice not in ("auto", "numpy", "drjit"):
        raise ValueError(f"backend must be 'auto', 'numpy' or 'drjit', got {choice!r}")
    return choice

