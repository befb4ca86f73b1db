"""The ADS lighting model (the lecture's "Model ADS"; docs/model.md), evaluated at surface points.

::

    colour = ka * A + sum_i f_i * ( kd * D_i * max(n.l_i, 0) + ks * S_i * spec_i )
    spec_i = max(r_i.v, 0)^p,  r_i = 2 (n.l_i) n - l_i      (model "phong")
           = max(n.h_i, 0)^p,  h_i = normalize(l_i + v)      (model "blinn")
           = (p+2)/2 max(r_i.v, 0)^p max(n.l_i, 0)           (model "phong_normalized", energy-conserving)
           = (p+8)/8 max(n.h_i, 0)^p max(n.l_i, 0)           (model "blinn_normalized")
    spec_i = 0 wherever n.l_i <= 0

Written once for both backends (:mod:`adsref.backends.arrays`): every function takes an ``ops`` (numpy by
default, or drjit while a kernel is recorded).  Vectors are indexable by component: (3, N) numpy arrays or
tuples of three component arrays; colours broadcast as (3, N), (3, 1) or a scalar.
``0^0 = 1``: with shininess 0 a lit point (n.l > 0) gets the full specular
colour whatever the view, the limit of ``x^p`` as ``p -> 0`` for ``x > 0``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from adsref.backends.arrays import NUMPY, dot, normalize
from adsref.lights.incident import in_frame
from adsref.lights.types import module_for
from adsref.scene.model import Light, specular_color

EXP2_MIN = -126.0   # exp2 below float32's normal range (2^-126): flushed to 0 (numpy takes a slow scalar path there)


def lambert(ndl, ops=NUMPY):
    """Lambert's cosine law ``max(n.l, 0)`` (lecture: "Model oswietlenia Lamberta")."""
    return ops.maximum(ndl, 0.0)


def shininess_power(x, p, lit=None, ops=NUMPY):
    """``x^p`` for ``x`` in [0, 1] and ``p >= 0`` as ``exp2(p log2 x)`` (twice as fast as ``pow`` in float32), with
    ``0^0 = 1`` and ``0^p = 0`` for ``p > 0``, as ``pow`` defines them; 0 where ``lit`` is False.

    Results below 2^-126 (float32's smallest normal number) are flushed to 0, inputs below it count as 2^-126,
    and ``log2`` never sees a zero (numpy's SIMD ``log2``/``exp2`` fall back to a scalar path on zeros and
    subnormal results, 7x slower).
    """
    if ops is NUMPY:
        p = np.asarray(p, dtype=x.dtype)
    y = ops.log2(ops.clip(x, 2.0 ** EXP2_MIN, 1.0)) * p    # x <= 1 by construction; rounding may exceed it
    dead = (y < EXP2_MIN) | ((x <= 0) & (p > 0))
    if lit is not None:
        dead = dead | ~lit
    return ops.select(dead, 0.0, ops.exp2(ops.maximum(y, EXP2_MIN)))


def phong_specular(n, l, v, p, ndl=None, ops=NUMPY):
    """Phong's specular term ``max(r.v, 0)^p`` with ``r = 2 (n.l) n - l``; 0 where ``n.l <= 0`` (lecture:
    "Odblaski").  ``r.v = 2 (n.l)(n.v) - l.v`` is evaluated without forming ``r``."""
    ndl = dot(n, l) if ndl is None else ndl
    rv = dot(n, v) * ndl * 2.0 - dot(l, v)
    return shininess_power(rv, p, ndl > 0, ops)


def blinn_specular(n, l, v, p, ndl=None, ops=NUMPY):
    """Blinn-Phong ``max(n.h, 0)^p`` with ``h = normalize(l + v)`` (OpenGL / D3D9 fixed function); 0 where
    ``n.l <= 0``.  ``l = -v`` leaves ``h`` undefined; it is taken as zero (no highlight)."""
    ndl = dot(n, l) if ndl is None else ndl
    h, _, _ = normalize(ops, tuple(a + b for a, b in zip(l, v)))
    return shininess_power(dot(n, h), p, ndl > 0, ops)


def phong_normalized_specular(n, l, v, p, ndl=None, ops=NUMPY):
    """Energy-conserving ("modified") Phong in ADS units: ``(p + 2)/2 max(r.v, 0)^p max(n.l, 0)``.

    The BRDF ``f = ks (p + 2)/(2 pi) (r.v)^p`` (Lafortune & Willems 1994, "Using the modified Phong
    reflectance model for physically based rendering"; Mitsuba 0.6 ``phong``) under a light of irradiance
    ``E = pi I`` (the ADS intensity ``I``; docs/model.md) gives ``f E cos = ks I (p + 2)/2 (r.v)^p (n.l)``.
    """
    ndl = dot(n, l) if ndl is None else ndl
    return phong_specular(n, l, v, p, ndl, ops) * ((p + 2.0) * 0.5 * ops.maximum(ndl, 0.0))


def blinn_normalized_specular(n, l, v, p, ndl=None, ops=NUMPY):
    """Normalized Blinn-Phong in ADS units: ``(p + 8)/8 max(n.h, 0)^p max(n.l, 0)``.

    The BRDF ``f = ks (p + 8)/(8 pi) (n.h)^p`` (Akenine-Moller, Haines & Hoffman, *Real-Time Rendering*,
    3rd ed., section 7.6, eq. 7.49) under ``E = pi I``.
    """
    ndl = dot(n, l) if ndl is None else ndl
    return blinn_specular(n, l, v, p, ndl, ops) * ((p + 8.0) * 0.125 * ops.maximum(ndl, 0.0))


SPECULAR = {"phong": phong_specular, "blinn": blinn_specular,
            "phong_normalized": phong_normalized_specular, "blinn_normalized": blinn_normalized_specular}


@dataclass
class Layers:
    """The three ADS parts at N points, each (3, N) (numpy) or a tuple of three components (drjit);
    ``total`` is their sum."""

    ambient: object
    diffuse: object
    specular: object

    @property
    def total(self):
        if isinstance(self.ambient, np.ndarray):
            return self.ambient + self.diffuse + self.specular
        return tuple(a + d + s for a, d, s in zip(self.ambient, self.diffuse, self.specular))


def _rgb(c):
    """A colour as three components: a scalar for all three, else its rows (or tuple items).  A list or tuple
    (drjit's components) is taken as it is: ``np.ndim`` would convert, i.e. evaluate, its arrays."""
    if isinstance(c, (tuple, list)):
        return c[0], c[1], c[2]
    return (c, c, c) if np.ndim(c) == 0 else (c[0], c[1], c[2])


def _light_terms(ops, light, P, n, v, p, model: str, with_specular: bool):
    """One light's ``(diffuse weight, specular weight)`` at the points: ``f max(n.l, 0)`` and ``f spec``.

    ``l`` and ``f`` come in ``P``'s precision (float64 where ``L - P`` would cancel in float32) and are rounded to
    the normals' precision; with float64 normals, ``n.l`` and the specular cut-off it gates are decided in
    float64 (a light 1e-9 above a plane: ``n.l = 1e-9 / r > 0`` exactly).
    """
    kind = module_for(light)
    to_n = ops.f64 if ops.is_float64(n[0]) else ops.f32
    exact_diffuse = getattr(kind, "diffuse", None)      # the rectangle's form factor replaces max(n.l, 0) f
    w = to_n(exact_diffuse(ops, light, P, n)) if exact_diffuse else None
    if w is not None and not with_specular:
        return w, None
    l, f = kind.incident(ops, light, P)
    l, f = tuple(to_n(c) for c in l), to_n(f)
    ndl = dot(n, l)
    if w is None:
        w = lambert(ndl, ops) * f
    s = SPECULAR[model](n, l, v, p, ndl, ops) * f if with_specular else None
    return w, s


def shade(P, n, v, ka, kd, ks, shininess, ambient, lights: tuple[Light, ...], model: str = "phong",
          with_specular: bool = True, origin=(0.0, 0.0, 0.0), ops=NUMPY, visibility=None) -> Layers:
    """Evaluate the ADS model at points ``P`` (relative to ``origin``) with unit normals ``n`` and view vectors ``v``.

    ``colour = ka A + sum_i ( kd D_i f_i max(n.l_i, 0) + ks S_i f_i spec_i )`` (the lecture's model; docs/model.md).
    ``ka``, ``kd``, ``ks`` broadcast against (3, N); ``shininess`` against (N,); ``ambient`` is the global ambient
    light ``A``.  ``with_specular=False`` skips the specular pass (every ``ks`` is zero).  Light vectors and
    distances are computed in ``P``'s precision, the rest in the normals' (float32 in the renderer).

    ``visibility`` (shadows, :mod:`adsref.shadows`): None, or per light None or ``V_i`` (N,) in [0, 1], multiplied
    into ``f_i`` (the rectangle light's form factor too): ``sum_i V_i f_i (...)``.
    """
    if any(origin):
        lights = tuple(in_frame(light, np.eye(3), origin) for light in lights)
    if ops is NUMPY:
        with np.errstate(over="ignore", divide="ignore", invalid="ignore"):   # beyond float32: inf, reported
            out = _shade(ops, P, n, v, ka, kd, ks, np.asarray(shininess, dtype=n.dtype), ambient, lights, model,
                         with_specular, visibility)
        return Layers(*(np.stack(np.broadcast_arrays(*part)).astype(n.dtype, copy=False) for part in out))
    return Layers(*_shade(ops, P, n, v, ka, kd, ks, shininess, ambient, lights, model, with_specular, visibility))


def _shade(ops, P, n, v, ka, kd, ks, p, ambient, lights, model, with_specular, visibility=None):
    """The sum of :func:`shade` as three colour tuples (ambient, diffuse, specular)."""
    zero = 0.0 * n[0]
    amb = tuple(a * ops.const(A, n[0]) + zero for a, A in zip(_rgb(ka), ambient))
    dif, spec = [zero] * 3, [zero] * 3
    for i, light in enumerate(lights):  # a loop over lights, each vectorized over the points (or one kernel)
        w, s = _light_terms(ops, light, P, n, v, p, model, with_specular)
        vis = None if visibility is None else visibility[i]   # shadows: the light's visibility V_i, or None
        if vis is not None:
            w = w * vis
            s = None if s is None else s * vis
        dif = [d + ops.const(c, n[0]) * w for d, c in zip(dif, light.color)]
        if s is not None:
            spec = [e + ops.const(c, n[0]) * s for e, c in zip(spec, specular_color(light))]
    dif = tuple(d * k for d, k in zip(dif, _rgb(kd)))
    spec = tuple(e * k for e, k in zip(spec, _rgb(ks)))
    return amb, dif, spec
