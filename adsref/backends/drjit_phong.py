"""The per-sample Phong pass as one fused drjit kernel (LLVM JIT, on every core).

The reference shader is numpy (:mod:`adsref.shaders.ads`, driven by
:class:`adsref.pipeline.render._Shader`): some 80 array operations per chunk of
samples, each a pass over memory, and one core at a time because numpy takes
the GIL back between calls.  drjit, the array library under Mitsuba (a
dependency already), records the same arithmetic and compiles it with LLVM
into one vectorized kernel that runs on all cores.  A kernel is compiled once
per scene *structure* (light types, falloffs, specular model, camera type,
which attributes vary); every value (positions, colours, angles, coefficients)
is a kernel parameter, so new lights or materials reuse it (drjit caches
kernels in memory and on disk).

The equations are those of :mod:`adsref.shaders.ads` and :mod:`adsref.lights.incident`,
term by term, and the kernel takes its inputs from the numpy shader's planes
and tables, so both backends shade the same attribute planes
(tests/test_phong_kernel.py holds them to agreement on every supported
feature; the closed-form tests run on whichever backend ``auto`` picks).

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


def unsupported(scene, shader) -> str | None:
    """Why the kernel cannot shade this scene (None if it can)."""
    if shader.mode != "phong":
        return f"shading mode {shader.mode!r} (the kernel does Phong shading)"
    if shader.any_texture:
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
    """The Phong pass of one render: the numpy shader's planes and tables uploaded once, then
    :meth:`shade` per band of the visibility buffer."""

    def __init__(self, shader):
        dr, _ = drjit_llvm()
        if dr is None:
            raise RuntimeError("drjit's LLVM backend is not available")
        import drjit.llvm as L

        self.dr, self.L, self.sh = dr, L, shader
        self.ops = DrjitArrays(dr, L)
        tris = shader.tris
        # attribute planes interleaved per triangle, [k][a, b, c]: one triangle's gathers share a cache line or two
        table = shader.plane_table                               # (R, K + 1, 3 [a, b, c])
        self.k1 = table.shape[1]
        self.planes = L.Float(np.ascontiguousarray(table, dtype=np.float32).ravel())
        self.X0, self.Y0 = L.Float(shader.X0), L.Float(shader.Y0)
        # the triangle's own normal where opposite vertex normals cancel (as the numpy shader)
        fn = shader.geo.face_normals[tris.parent] @ shader.rotation.T
        if shader.two_sided:
            fn = fn * np.where(tris.back, -1.0, 1.0)[:, None]
        self.face_n = L.Float(np.ascontiguousarray(fn, dtype=np.float32).ravel())
        self.n_obj = len(shader.obj_shininess)
        if self.n_obj > 1:
            self.tri_object = L.UInt32(shader.tri_object.astype(np.uint32))
            self.obj = {nm: L.Float(np.ascontiguousarray(t, dtype=np.float32).ravel())
                        for nm, t in shader.obj_tables.items()}
            self.obj["shininess"] = L.Float(shader.obj_shininess.astype(np.float32))
        self.use64 = shader.precision != "float32"
        if self.use64:
            self.depth64 = L.Float64(np.ascontiguousarray(shader.depth64.T).ravel())   # (R, 3 [a, b, c])
            self.X0_64, self.Y0_64 = L.Float64(shader.X0_64), L.Float64(shader.Y0_64)
        fr = shader.frame
        self.maps = image_plane_maps(fr)                        # sx = ax x + bx, sy = ay y + by
        self._bad = dr.zeros(L.UInt32, 1)

    # -- helpers ----------------------------------------------------------------------------------
    def _f(self, v, t=None):
        """An opaque scalar: a kernel parameter, so another value reuses the compiled kernel."""
        return self.dr.opaque(t or self.L.Float, float(v))

    def _vec(self, v, t=None):
        return [self._f(x, t) for x in v]

    @staticmethod
    def _dot(a, b):
        return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]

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

    def shade(self, vis: np.ndarray, first: int, width: int, images: list, offset: int = 0) -> None:
        """Shade the samples ``first + i`` of the visibility buffer ``vis`` (n,) int32 (rows of ``width``
        samples; -1 is background, left untouched) into ``images`` at sample ``first + i - offset``.

        Only the covered samples are shaded (``dr.compress``); the writes are
        recorded, and run as one kernel at :meth:`finish` or at the next call.
        """
        dr, L, sh = self.dr, self.L, self.sh
        F = L.Float
        tri_all = L.Int32(np.ascontiguousarray(vis, dtype=np.int32).ravel())
        sel = dr.compress(tri_all >= 0)                          # the covered samples
        if dr.width(sel) == 0:
            return
        t = L.UInt32(dr.gather(L.Int32, tri_all, sel))
        idx = sel + dr.opaque(L.UInt32, first)
        row, col = self._row_col(idx, width)
        x, y = F(col) + 0.5, F(row) + 0.5

        # attribute planes a (x - X0) + b (y - Y0) + c at the sample (renderer._Shader._interpolate)
        dx = x - dr.gather(F, self.X0, t)
        dy = y - dr.gather(F, self.Y0, t)
        base = t * (3 * self.k1)

        def plane(k):
            g = [dr.gather(F, self.planes, base + (3 * k + j)) for j in range(3)]
            return g[0] * dx + g[1] * dy + g[2]

        slots = sh.slots
        den = plane(self.k1 - 1)
        inv_den = 1.0 / den if sh.perspective else None

        def attr(name):
            s = slots[name]
            vals = [plane(k) for k in range(s.start, s.stop)]
            return [v * inv_den for v in vals] if sh.perspective else vals

        nrm = [plane(k) for k in range(slots["normal"].start, slots["normal"].stop)]
        n, n2, _ = normalize(self.ops, nrm)
        degenerate = n2 <= dr.square(1e-6 * den) if sh.perspective else n2 <= 1e-12
        n = [dr.select(degenerate, dr.gather(F, self.face_n, t * 3 + j, degenerate), n[j]) for j in range(3)]

        (ax, bx), (ay, by) = self.maps
        sx = x * self._f(ax) + self._f(bx)
        sy = y * self._f(ay) + self._f(by)
        if sh.frame.perspective:
            inv = 1.0 / dr.sqrt(sx * sx + sy * sy + 1.0)     # v = -d / |d|, d = (sx, sy, -1)
            v = [-sx * inv, -sy * inv, inv]
        else:
            v = [F(0.0), F(0.0), F(1.0)]
        if self.use64:
            D = L.Float64
            x64, y64 = D(col) + 0.5, D(row) + 0.5
            g = [dr.gather(D, self.depth64, t * 3 + j) for j in range(3)]
            depth = (g[0] * (x64 - dr.gather(D, self.X0_64, t))
                     + g[1] * (y64 - dr.gather(D, self.Y0_64, t)) + g[2])
            sx64 = x64 * self._f(ax, D) + self._f(bx, D)
            sy64 = y64 * self._f(ay, D) + self._f(by, D)
            if sh.frame.perspective:
                w = 1.0 / depth
                P, T = [sx64 * w, sy64 * w, -w], D
            else:
                P, T = [sx64, sy64, -depth], D
        elif sh.frame.perspective:
            P, T = [sx * inv_den, sy * inv_den, -inv_den], F
        else:
            P, T = [sx, sy, -attr("depth")[0]], F

        obj = dr.gather(L.UInt32, self.tri_object, t) if self.n_obj > 1 else None   # each sample's object

        def material(name):
            if name in slots:
                return [dr.maximum(c, 0.0) for c in attr(name)]
            if obj is None:
                return self._vec(sh.obj_tables[name][0])
            return [dr.gather(F, self.obj[name], obj * 3 + j) for j in range(3)]

        ka, kd, ks = material("ka"), material("kd"), material("ks")
        p = self._f(sh.obj_shininess[0]) if obj is None else dr.gather(F, self.obj["shininess"], obj)

        scene = sh.scene   # the lighting equations of adsref.shaders.ads, recorded into the kernel
        out = shade(P, n, v, ka, kd, ks, p, scene.ambient, sh.lights, scene.render.specular_model,
                    sh.with_specular, ops=self.ops)
        amb, dif, spec = out.ambient, out.diffuse, out.specular
        total = out.total
        values = [total, amb, dif, spec]
        target = idx - dr.opaque(L.UInt32, offset)
        for buf, img in zip(images, values):   # one (r, g, b) scatter per image: pixel-interleaved, as ``out``
            dr.scatter(buf, L.Array3f(*img), target)
        finite = dr.isfinite(total[0]) & dr.isfinite(total[1]) & dr.isfinite(total[2])
        dr.scatter_reduce(dr.ReduceOp.Add, self._bad, 1, 0, ~finite)

    def finish(self, images: list) -> tuple[list[np.ndarray], int]:
        """Run what :meth:`shade` recorded: ``images`` as numpy (count, 3) float32 views of drjit's memory
        (no copy) and the number of samples whose colour is not finite so far."""
        self.dr.eval(images, self._bad)
        return [buf.numpy().reshape(-1, 3) for buf in images], int(self._bad.numpy()[0])


def backend_choice(requested: str | None) -> str:
    """``auto``, ``numpy`` or ``drjit``: the argument, else ``ADSREF_BACKEND``, else ``auto``."""
    choice = requested or os.environ.get("ADSREF_BACKEND") or "auto"
    if choice not in ("auto", "numpy", "drjit"):
        raise ValueError(f"backend must be 'auto', 'numpy' or 'drjit', got {choice!r}")
    return choice

