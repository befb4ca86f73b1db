"""The ADS lighting model (SPEC section 2, the lecture's "Model ADS"), evaluated at surface points.

::

    colour = ka * A + sum_i f_i * ( kd * D_i * max(n.l_i, 0) + ks * S_i * spec_i )
    spec_i = max(r_i.v, 0)^p,  r_i = 2 (n.l_i) n - l_i      (model "phong")
           = max(n.h_i, 0)^p,  h_i = normalize(l_i + v)      (model "blinn")
           = (p+2)/2 max(r_i.v, 0)^p max(n.l_i, 0)           (model "phong_normalized", energy-conserving)
           = (p+8)/8 max(n.h_i, 0)^p max(n.l_i, 0)           (model "blinn_normalized")
    spec_i = 0 wherever n.l_i <= 0

Vectors are component-major (3, N) arrays; colours broadcast as (3, N) or (3, 1).
``0^0 = 1``: with shininess 0 a lit point (n.l > 0) gets the full specular
colour whatever the view, the limit of ``x^p`` as ``p -> 0`` for ``x > 0``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from adsref.lights.incident import light_at, rectangle_form_factor
from adsref.scene.model import Light, RectangleLight, specular_color
from adsref.geometry.vectors import dot, normalize


def lambert(n: np.ndarray, l: np.ndarray, ndl=None) -> np.ndarray:
    """Lambert's cosine law ``max(n.l, 0)`` (lecture: "Model oswietlenia Lamberta")."""
    return np.maximum(dot(n, l) if ndl is None else ndl, 0)


_EXP2_MIN = -126.0   # exp2 below float32's normal range (2^-126) takes numpy's slow scalar path


def shininess_power(x: np.ndarray, p, lit: np.ndarray | None = None) -> np.ndarray:
    """``x^p`` for ``x`` in [0, 1] and ``p >= 0`` as ``exp2(p log2 x)`` (twice as fast as ``pow`` in float32), with
    ``0^0 = 1`` and ``0^p = 0`` for ``p > 0``, as ``pow`` defines them; 0 where ``lit`` is False.

    Results below 2^-126 (float32's smallest normal number) are flushed to 0,
    inputs below it count as 2^-126, and ``log2`` never sees a zero: numpy's SIMD ``log2`` and ``exp2`` fall back
    to a scalar path on zeros and on subnormal results (7x slower).
    """
    p = np.asarray(p, dtype=x.dtype)
    y = np.clip(x, 2.0 ** _EXP2_MIN, 1)            # x <= 1 by construction; rounding may exceed it
    np.log2(y, out=y)
    y *= p
    dead = y < _EXP2_MIN                           # below 2^-126: flushed to 0
    if np.any(p > 0):
        dead |= (x <= 0) & (p > 0)                 # 0^p = 0 (x was clipped to 2^-126 above)
    if lit is not None:
        dead |= ~lit
    np.maximum(y, _EXP2_MIN, out=y)
    np.exp2(y, out=y)
    y[dead] = 0
    return y


def phong_specular(n: np.ndarray, l: np.ndarray, v: np.ndarray, p, ndl=None) -> np.ndarray:
    """Phong's specular term ``max(r.v, 0)^p`` with ``r = 2 (n.l) n - l``; 0 where ``n.l <= 0`` (lecture: "Odblaski").

    ``r.v = 2 (n.l)(n.v) - l.v`` is evaluated without forming ``r``.
    """
    ndl = dot(n, l) if ndl is None else ndl
    rv = dot(n, v)
    rv *= ndl
    rv *= 2
    rv -= dot(l, v)
    return shininess_power(rv, p, lit=ndl > 0)


def blinn_specular(n: np.ndarray, l: np.ndarray, v: np.ndarray, p, ndl=None) -> np.ndarray:
    """Blinn-Phong ``max(n.h, 0)^p`` with ``h = normalize(l + v)`` (OpenGL / D3D9 fixed function); 0 where ``n.l <= 0``.

    ``l = -v`` leaves ``h`` undefined; it is taken as zero (no highlight).
    """
    ndl = dot(n, l) if ndl is None else ndl
    h, _ = normalize(l + v)
    return shininess_power(dot(n, h), p, lit=ndl > 0)


def phong_normalized_specular(n: np.ndarray, l: np.ndarray, v: np.ndarray, p, ndl=None) -> np.ndarray:
    """Energy-conserving ("modified") Phong in ADS units: ``(p + 2)/2 max(r.v, 0)^p max(n.l, 0)``.

    The BRDF ``f = ks (p + 2)/(2 pi) (r.v)^p`` (Lafortune & Willems 1994, "Using the modified Phong
    reflectance model for physically based rendering"; Mitsuba 0.6 ``phong``) under a light of irradiance
    ``E = pi I`` (the ADS intensity ``I``, SPEC section 7) gives ``f E cos = ks I (p + 2)/2 (r.v)^p (n.l)``.
    """
    ndl = dot(n, l) if ndl is None else ndl
    return phong_specular(n, l, v, p, ndl) * ((np.asarray(p) + 2) / 2 * np.maximum(ndl, 0)).astype(ndl.dtype)


def blinn_normalized_specular(n: np.ndarray, l: np.ndarray, v: np.ndarray, p, ndl=None) -> np.ndarray:
    """Normalized Blinn-Phong in ADS units: ``(p + 8)/8 max(n.h, 0)^p max(n.l, 0)``.

    The BRDF ``f = ks (p + 8)/(8 pi) (n.h)^p`` (Akenine-Moller, Haines & Hoffman, *Real-Time Rendering*,
    3rd ed., section 7.6, eq. 7.49) under ``E = pi I``.
    """
    ndl = dot(n, l) if ndl is None else ndl
    return blinn_specular(n, l, v, p, ndl) * ((np.asarray(p) + 8) / 8 * np.maximum(ndl, 0)).astype(ndl.dtype)


SPECULAR = {"phong": phong_specular, "blinn": blinn_specular,
            "phong_normalized": phong_normalized_specular, "blinn_normalized": blinn_normalized_specular}


@dataclass
class Layers:
    """The three ADS parts at N points, each (3, N); ``total`` is their sum."""

    ambient: np.ndarray
    diffuse: np.ndarray
    specular: np.ndarray

    @property
    def total(self) -> np.ndarray:
        return self.ambient + self.diffuse + self.specular


def shade(P, n, v, ka, kd, ks, shininess, ambient, lights: tuple[Light, ...], model: str = "phong",
          with_specular: bool = True, origin=(0.0, 0.0, 0.0)) -> Layers:
    """Evaluate the ADS model at points ``P`` (relative to ``origin``) with unit normals ``n`` and view vectors ``v``.

    ``ka``, ``kd``, ``ks`` broadcast against (3, N); ``shininess`` against (N,);
    ``ambient`` is the global ambient light ``A``.  ``with_specular=False``
    skips the specular pass (every ``ks`` is zero).  Light vectors and
    distances are computed in ``P``'s dtype (the renderer passes float64 where
    ``L - P`` would cancel in float32: a light close to a surface far from the
    camera), the rest in the normals' dtype (float32 in the renderer).
    """
    dt = n.dtype
    N = n.shape[1]
    col = lambda c: np.asarray(c, dtype=np.float64).astype(dt)[:, None]  # noqa: E731
    amb = np.empty((3, N), dtype=dt)
    np.multiply(np.asarray(ka, dtype=dt), col(ambient), out=amb)
    dif = np.zeros((3, N), dtype=dt)
    spec = np.zeros((3, N), dtype=dt)
    spec_fn = SPECULAR[model]
    p = np.asarray(shininess, dtype=dt)
    for light in lights:  # loop over lights, each fully vectorized over points
        if isinstance(light, RectangleLight):  # exact diffuse: kd L F (Lambert's polygon formula)
            dif += col(light.color) * rectangle_form_factor(light, P, n.astype(P.dtype), origin).astype(dt)
            if not with_specular:
                continue
        l, f = light_at(light, P, origin)
        with np.errstate(over="ignore"):  # a value beyond float32 becomes inf; the renderer reports it
            l, f = l.astype(dt, copy=False), f.astype(dt, copy=False)
        ndl = dot(n, l)
        if not isinstance(light, RectangleLight):
            w = lambert(n, l, ndl)
            w *= f
            dif += col(light.color) * w
        if with_specular:
            s = spec_fn(n, l, v, p, ndl)
            s *= f
            spec += col(specular_color(light)) * s
    dif *= np.asarray(kd, dtype=dt)
    spec *= np.asarray(ks, dtype=dt)
    return Layers(ambient=amb, diffuse=dif, specular=spec)
