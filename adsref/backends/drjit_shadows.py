"""Shadows on the drjit Phong kernel: the shadow rays (or shadow-map lookup points) generated on drjit, ``V`` uploaded.

The numpy reference is :meth:`adsref.shadows.visibility.ShadowCaster.visibility` at the samples
(:class:`adsref.shadows.points.SampleShadows`); this module computes the same rays from the same tables, in
one drjit pass per light over the launch's covered samples:

1. which samples need a ray: ``f > 0`` and ``n.l > 0`` from the float32 positions and shading normals (as the
   numpy shader decides it), compressed to their indices;
2. at those samples only: the position in the shading's precision (the float64 depth planes of
   :class:`adsref.pipeline.precision.Float64Samples` on the triangles shaded in float64, else the float32
   position), moved in float64 onto its triangle's exact plane ``P - n_g (n_g . P - n_g . V0)``, the geometric normal turned to the ray's side,
   Wachter & Binder's origin offset (:func:`adsref.shadows.rays.offset_ray`, numpy's function, recorded
   here: its bit reinterpretations are ``reinterpret_array``), the unit direction and ``tfar`` from the
   light's own ``toward`` and ``shadow_segment`` (:mod:`adsref.lights.types`), the functions numpy's rays are built with, recorded here;
3. in the same pass, which rays may hit anything at all (:mod:`adsref.shadows.bounds`: the objects'
   bounding spheres, flat objects' planes, and a closed convex object for the rays leaving it through their
   own face); only those are compressed again and come to the host, as (M, 3) float32 origins and directions, Embree traces them (on several threads: it releases the GIL), and
   ``V`` (1 lit, 0 hidden) goes back up, to be multiplied into the light's term by
   :func:`adsref.shaders.ads.shade` as the kernel records it.

:meth:`KernelShadows.visibility` is the kernel's one hook: per light a drjit ``V`` or None.  What a light's
visibility is computed from (the compressed samples, their float64 positions on the plane, normals) is shared;
:meth:`KernelShadows._exact` traces rays from them, :meth:`KernelShadows._map` (``shadows = "map"``) looks the
light's shadow map up on drjit (:mod:`adsref.backends.drjit_maps`: numpy's lookup,
:func:`adsref.shadows.maps.look_up`, recorded, its depths from the rectangles of the maps its points reach, drawn
and evaluated on drjit), and ``V`` (in [0, 1] with PCF) is scattered into the samples' the same way.
"""

from __future__ import annotations

import numpy as np

from adsref.backends.arrays import dot
from adsref.lights.types import module_for
from adsref.backends import drjit_maps
from adsref.backends.drjit_samples import precise_positions
from adsref.shadows.rays import offset_ray


class KernelShadows:
    """The exact shadows of one Phong kernel: the :class:`~adsref.shadows.points.SampleShadows` tables uploaded
    (geometric normals, plane offsets, the float64 depth planes), the caster's BVH used for the rays."""

    def __init__(self, kernel, shadows, threads: int = 1):
        """``kernel``: the :class:`adsref.backends.drjit_phong.PhongKernel` whose samples these are (its public
        drjit modules, camera frame, lights, objects and float64 planes are read here, once)."""
        L = kernel.L
        self.caster, self.threads = shadows.caster, threads
        self.dr, self.L, self.ops, self.frame, self.lights = kernel.dr, L, kernel.ops, kernel.frame, kernel.inp.lights
        self.tri_object = kernel.tri_object if kernel.n_obj > 1 else None
        self.ng = L.Float64(np.ascontiguousarray(shadows.ng.T).ravel())            # (R, 3)
        self.plane_d = L.Float64(np.asarray(shadows.plane_d, np.float64))
        f64 = shadows.float64
        self.float64 = f64 is not None
        if self.float64:
            if f64 is kernel.inp.float64 and kernel.use64:          # the kernel's own float64 planes
                self.depth64, self.X0_64, self.Y0_64 = kernel.depth64, kernel.X0_64, kernel.Y0_64
            else:
                self.depth64 = L.Float64(np.ascontiguousarray(f64.depth.T).ravel())
                self.X0_64, self.Y0_64 = L.Float64(f64.X0), L.Float64(f64.Y0)
        self.precise = None if shadows.precise is None else L.UInt32(np.asarray(shadows.precise, np.uint32))

    def visibility(self, s, P, n, like) -> tuple | None:
        """Per light of the kernel's scene, ``V`` at the launch's samples ``s`` (drjit, the type of ``like``) or None
        (no shadow, or nothing hidden); ``P``, ``n``: the float32 positions and shading normals."""
        out = [self._light(s, i, light, P, n, like) if light.shadows else None
               for i, light in enumerate(self.lights)]
        return tuple(out) if any(v is not None for v in out) else None

    def _light(self, s, index: int, light, P, n, like):
        """One light's ``V``: only where ``f > 0`` and ``n.l > 0`` (compressed), its rays traced or (``shadows =
        "map"``) its shadow map looked up; None if no sample is hidden."""
        dr, L = self.dr, self.L
        l, f = module_for(light).incident(self.ops, light, P)
        need = (f > 0) & (dot(n, [L.Float(c) for c in l]) > 0)
        mixed = not self.float64 or self.precise is not None     # the rays start from the float32 positions
        # one pass over the samples (rays gather from it; the map lookups gather the normals too)
        dr.eval(need, s.t, s.row, s.col, *(P if mixed else ()), *(n if self.caster.mode == "map" else ()))
        idx = dr.compress(need)
        m = dr.width(idx)
        if m == 0:
            return None
        self.caster.rays += m
        t = dr.gather(L.UInt32, s.t, idx)
        row, col = dr.gather(L.Int32, s.row, idx), dr.gather(L.Int32, s.col, idx)
        P32 = [dr.gather(L.Float, c, idx) for c in P] if mixed else None
        V = dr.full(type(like), 1.0, dr.width(s.t))
        if self.caster.mode == "map":
            ns = [dr.gather(type(c), c, idx) for c in n]
            seen = self._map(index, light, t, row, col, P32, ns)
            dr.eval(seen)
            if not dr.any(seen < 1)[0]:
                return None
            dr.scatter(V, type(like)(seen), idx)      # float32 V, as numpy's (N,) float32
            return V
        hidden = self._exact(light, t, row, col, m, P32)
        if not hidden.any():
            return None
        dr.scatter(V, type(like)(0.0), idx, L.Bool(hidden))
        return V

    def _map(self, index: int, light, t, row, col, P32, n):
        """Float64 ``V`` of the samples from the light's shadow map: the positions on their planes (as for the
        rays) and the shading normals ``n`` looked up on drjit (:func:`adsref.backends.drjit_maps.visibility`:
        the numpy lookup's texels, bias, slope bias and PCF, from depth images drawn on drjit)."""
        Pn, _ = self._positions(t, row, col, P32)
        return drjit_maps.visibility(self.ops, self.caster.maps[index], light, Pn,
                                     [self.L.Float64(c) for c in n], self.caster.settings)

    def _positions(self, t, row, col, P32):
        """Camera-frame positions of the samples in the shading's precision (float64 as
        :meth:`Float64Samples.positions` where the shader shades in float64, else the float32 ones ``P32``, as
        :class:`adsref.shadows.points.SampleShadows`), moved onto their triangle's exact plane in float64."""
        dr, L = self.dr, self.L
        D = L.Float64
        P = None
        if self.float64:
            P = precise_positions(self, t, row, col, self.depth64, self.X0_64, self.Y0_64)
        if P32 is not None:
            if P is None:
                P = [D(c) for c in P32]
            else:                                     # float64 on the precise triangles only
                fine = dr.gather(L.UInt32, self.precise, t) != 0
                P = [dr.select(fine, a, D(b)) for a, b in zip(P, P32)]
        ng = [dr.gather(D, self.ng, t * 3 + j) for j in range(3)]
        h = dot(ng, P) - dr.gather(D, self.plane_d, t)
        return [p - g * h for p, g in zip(P, ng)], ng

    def _exact(self, light, t, row, col, m: int, P32) -> np.ndarray:
        """Bool (m,): the samples' shadow rays (origins offset off the surface) that Embree finds blocked."""
        dr, L = self.dr, self.L
        D, F = L.Float64, L.Float
        Pn, ng = self._positions(t, row, col, P32)
        kind = module_for(light)
        towards = kind.toward(self.ops, light, Pn)     # any length: only its side of the plane is used
        side = dr.select(dot(ng, towards) < 0, -1.0, 1.0)
        scale = self.caster.tracer.scale
        O = [offset_ray(self.ops, F(p), F(g * side), scale) for p, g in zip(Pn, ng)]   # shadows.rays, recorded
        d, tfar = kind.shadow_segment(self.ops, light, [D(o) for o in O])   # the light's own segment, as numpy's
        d = [_wide(dr, F(c), m) for c in d]            # a constant (a parallel light's) for every ray
        tfar = _wide(dr, tfar, m)
        tfar = F(dr.minimum(tfar, float(np.finfo(np.float32).max)))
        tracer = self.caster.tracer
        bounds = tracer.bounds if tracer.bounds is not None and tracer.bounds.objects else None
        if bounds is None:
            dr.eval(O, d, tfar)                        # one kernel: every ray's seven floats
            return tracer.occluded(*self._host(O, d, tfar), threads=self.threads)
        own = dr.gather(L.UInt32, self.tri_object, t) if self.tri_object is not None else dr.zeros(L.UInt32, m)
        outward = (side > 0) & (dot(ng, [D(c) for c in d]) > 0)   # origin moved out of its face, ray leaving it
        O64, d64 = [D(c) for c in O], [D(c) for c in d]
        may = bounds.may_hit(O64, d64, D(tfar), self.ops, own, outward)   # shadows.bounds
        must = bounds.must_hit(O64, d64, D(tfar), self.ops)               # through a convex object's inner ball
        if must is not None:
            may &= ~must
        dr.eval(O, d, tfar, may, *(() if must is None else (must,)))   # one kernel: the rays, which to trace
        sel = dr.compress(may)
        hidden = np.zeros(m, dtype=bool) if must is None else must.numpy().copy()
        if dr.width(sel):
            rays = [dr.gather(F, c, sel) for c in (*O, *d, tfar)]
            dr.eval(rays)
            hidden[sel.numpy()] = tracer.occluded(*self._host(rays[:3], rays[3:6], rays[6]), threads=self.threads)
        return hidden

    @staticmethod
    def _host(O, d, tfar):
        """The rays as Embree takes them: (m, 3) float32 origins and directions, (m,) tfar."""
        return (*(np.stack([c.numpy() for c in v], axis=1) for v in (O, d)), tfar.numpy())


def _wide(dr, x, m: int):
    """``x`` at width ``m``: a constant (width 1) broadcast, ``x + 0``; an array of width ``m`` unchanged."""
    return x if dr.width(x) == m else x + dr.zeros(type(x), m)
