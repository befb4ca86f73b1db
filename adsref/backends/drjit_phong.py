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

from adsref.lights.attenuation import AttenuationModel, is_inverse_square
from adsref.pipeline.cameras import image_plane_maps
from adsref.harness.variant import find_llvm
from adsref.backends.drjit_raster import floor_divide
from adsref.scene.model import AreaLight, DirectionalLight, RectangleLight, SpotLight, specular_color

_EXP2_MIN = -126.0      # as adsref.shaders.ads.shininess_power: powers below 2^-126 flush to 0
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
        if isinstance(light, RectangleLight):
            return f"lights[{i}] is a rectangle light"
        att = getattr(light, "attenuation", None)
        if isinstance(att, AttenuationModel) and att.model not in ("polynomial", "opengl"):
            return f"lights[{i}] has the {att.model!r} attenuation model"
    return None


def _polynomial(att) -> tuple[float, float, float]:
    """``(a0, a1, a2)`` of ``1 / (a0 + a1 r + a2 r^2)`` (the lecture's; OpenGL's constant, linear, quadratic)."""
    if isinstance(att, AttenuationModel):
        p = dict(att.params)
        if att.model == "opengl":
            return p.get("constant", 1.0), p.get("linear", 0.0), p.get("quadratic", 0.0)
        return p.get("a0", 0.0), p.get("a1", 0.0), p.get("a2", 1.0)
    return tuple(float(a) for a in att)


class PhongKernel:
    """The Phong pass of one render: the numpy shader's planes and tables uploaded once, then
    :meth:`shade` per band of the visibility buffer."""

    def __init__(self, shader):
        dr, _ = drjit_llvm()
        if dr is None:
            raise RuntimeError("drjit's LLVM backend is not available")
        import drjit.llvm as L

        self.dr, self.L, self.sh = dr, L, shader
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

    def _normalize(self, v):
        """``(v / |v|, |v|^2, 1 / |v|)`` with zero vectors kept zero (:func:`adsref.geometry.vectors.normalize_with_inverse`)."""
        dr = self.dr
        n2 = self._dot(v, v)
        inv = dr.select(n2 > 0, 1.0 / dr.sqrt(n2), 0.0)
        return [x * inv for x in v], n2, inv

    def _power(self, x, p, lit=None):
        """``x^p`` for x in [0, 1] as :func:`adsref.shaders.ads.shininess_power`: ``exp2(p log2 x)``, ``0^0 = 1``,
        ``0^p = 0`` for ``p > 0``, results below 2^-126 flushed to 0; 0 where ``lit`` is False."""
        dr = self.dr
        y = dr.log2(dr.clip(x, 2.0 ** _EXP2_MIN, 1.0)) * p
        dead = (y < _EXP2_MIN) | ((x <= 0) & (p > 0))
        if lit is not None:
            dead |= ~lit
        return dr.select(dead, 0.0, dr.exp2(dr.maximum(y, _EXP2_MIN)))

    # -- lights (adsref.lights.incident.light_at, in the positions' precision) ----------------------------
    def _light(self, light, P, T):
        """``(l, f)``: unit vector to the light and its factor, at camera-frame points ``P`` of float type ``T``."""
        dr = self.dr
        if isinstance(light, (DirectionalLight, AreaLight)):
            d = np.asarray(light.direction, dtype=np.float64)
            l = self._vec(-d / np.linalg.norm(d), T)
            if isinstance(light, DirectionalLight):
                return l, T(1.0)
            return l, self._area_mask(light, P, l, T)
        rel = [self._f(x, T) - p for x, p in zip(light.position, P)]
        l, r2, inv_r = self._normalize(rel)
        on_light = r2 <= 1e-300                    # an exact hit: no light there (l = 0, f = 0)
        l = [dr.select(on_light, 0.0, x) for x in l]
        if is_inverse_square(light.attenuation):
            f = dr.select(on_light, 0.0, inv_r * inv_r)
        else:
            a0, a1, a2 = self._vec(_polynomial(light.attenuation), T)
            r = r2 * inv_r
            f = dr.select(on_light, 0.0, 1.0 / (a0 + r * (a1 + r * a2)))
        if isinstance(light, SpotLight):
            f = f * self._spot(light, l, T)
        return l, f

    def _spot(self, light: SpotLight, l, T):
        """:func:`adsref.lights.incident.spot_factor`, theta = atan2(|axis x -l|, axis . -l).

        As there, the angles come in the vectors' precision and the ramp is
        taken in float64: ``cos theta - cos outer`` over ``cos inner - cos outer``
        cancels for narrow cones (1 - cos 5 deg = 0.0038), where the float32
        rounding of ``cos outer`` alone would cost 1e-4 of the factor.
        """
        dr, D = self.dr, self.L.Float64
        ax = np.asarray(light.direction, dtype=np.float64)
        axis = self._vec(ax / np.linalg.norm(ax), T)
        cos_t = -self._dot(axis, l)
        cx = [axis[1] * l[2] - axis[2] * l[1], axis[2] * l[0] - axis[0] * l[2], axis[0] * l[1] - axis[1] * l[0]]
        theta = D(dr.atan2(dr.sqrt(self._dot(cx, cx)), cos_t))
        inner, outer = np.radians(light.inner), np.radians(light.outer)
        inside = theta <= self._f(inner, D)
        if light.outer == light.inner:
            return dr.select(inside, T(1.0), T(0.0))
        outer_d = self._f(outer, D)
        if light.falloff == "linear_angle":
            t = (outer_d - theta) / self._f(outer - inner, D)
        else:
            ci, co = np.cos(inner), np.cos(outer)
            t = dr.clip((D(cos_t) - self._f(co, D)) / self._f(ci - co, D), 0.0, 1.0)
            if light.falloff == "smoothstep":
                t = t * t * (3.0 - 2.0 * t)
            elif light.falloff == "d3d9":
                t = self._power(t, self._f(light.exponent, D))
        return T(dr.select(inside, 1.0, dr.select(theta > outer_d, 0.0, dr.clip(t, 0.0, 1.0))))

    def _area_mask(self, light: AreaLight, P, l, T):
        """:func:`adsref.lights.incident.area_mask`: 1 where the ray ``P + t l`` (t > 0) crosses the parallelogram."""
        dr = self.dr
        e1 = np.asarray(light.edge1, dtype=np.float64)
        e2 = np.asarray(light.edge2, dtype=np.float64)
        nrm = np.cross(e1, e2)
        denom = float(np.dot(nrm, -np.asarray(light.direction, dtype=np.float64)
                             / np.linalg.norm(light.direction)))
        if denom == 0.0:
            return T(0.0)
        cp = [self._f(c, T) - p for c, p in zip(light.center, P)]
        t = self._dot(self._vec(nrm / denom, T), cp)
        Q = [t * li - ci for li, ci in zip(l, cp)]
        gi = np.linalg.inv(np.array([[e1 @ e1, e1 @ e2], [e1 @ e2, e2 @ e2]]))
        d1 = self._vec(gi[0, 0] * e1 + gi[0, 1] * e2, T)
        d2 = self._vec(gi[1, 0] * e1 + gi[1, 1] * e2, T)
        inside = (t > 0) & (dr.abs(self._dot(d1, Q)) <= 0.5) & (dr.abs(self._dot(d2, Q)) <= 0.5)
        return dr.select(inside, 1.0, 0.0)

    def _specular(self, model: str, n, l, v, p, ndl):
        """The specular term of :data:`adsref.shaders.ads.SPECULAR` ``model`` (0 where n.l <= 0)."""
        dr = self.dr
        if model in ("phong", "phong_normalized"):
            rv = self._dot(n, v) * ndl * 2.0 - self._dot(l, v)       # r.v = 2 (n.l)(n.v) - l.v
            s = self._power(rv, p, lit=ndl > 0)
            return s * ((p + 2.0) * 0.5 * dr.maximum(ndl, 0.0)) if model == "phong_normalized" else s
        h, _, _ = self._normalize([a + b for a, b in zip(l, v)])
        s = self._power(self._dot(n, h), p, lit=ndl > 0)
        return s * ((p + 8.0) * 0.125 * dr.maximum(ndl, 0.0)) if model == "blinn_normalized" else s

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
        n, n2, _ = self._normalize(nrm)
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

        scene = sh.scene
        amb = [ka[c] * self._f(scene.ambient[c]) for c in range(3)]
        dif = [F(0.0)] * 3
        spec = [F(0.0)] * 3
        for light in sh.lights:  # a loop over the lights while recording: one kernel for all of them
            l, f = self._light(light, P, T)
            if T is not F:
                l, f = [F(c) for c in l], F(f)
            ndl = self._dot(n, l)
            w = dr.maximum(ndl, 0.0) * f
            dif = [dif[c] + self._f(light.color[c]) * w for c in range(3)]
            if sh.with_specular:
                s = self._specular(scene.render.specular_model, n, l, v, p, ndl) * f
                sc = specular_color(light)
                spec = [spec[c] + self._f(sc[c]) * s for c in range(3)]
        dif = [dif[c] * kd[c] for c in range(3)]
        spec = [spec[c] * ks[c] for c in range(3)]
        total = [amb[c] + dif[c] + spec[c] for c in range(3)]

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

