"""The ADS lighting model (SPEC section 2, the lecture's "Model ADS"), evaluated at surface points.

::

    colour = ka * A + sum_i f_i * ( kd * D_i * max(n.l_i, 0) + ks * S_i * spec_i )
    spec_i = max(r_i.v, 0)^p,  r_i = 2 (n.l_i) n - l_i      (model "phong")
           = max(n.h_i, 0)^p,  h_i = normalize(l_i + v)      (model "blinn")
    spec_i = 0 wherever n.l_i <= 0

Vectors are component-major (3, N) arrays; colours broadcast as (3, N) or (3, 1).
``0^0 = 1``: with shininess 0 a lit point (n.l > 0) gets the full specular
colour whatever the view, the limit of ``x^p`` as ``p -> 0`` for ``x > 0``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .lights import light_at
from .normals import safe_normalize
from .scene import Light, specular_color


def dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise dot product of component-major (3, N) vectors."""
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def lambert(n: np.ndarray, l: np.ndarray) -> np.ndarray:
    """Lambert's cosine law ``max(n.l, 0)`` (lecture: "Model oswietlenia Lamberta")."""
    return np.maximum(dot(n, l), 0.0)


def phong_specular(n: np.ndarray, l: np.ndarray, v: np.ndarray, p) -> np.ndarray:
    """Phong's specular term ``max(r.v, 0)^p`` with ``r = 2 (n.l) n - l``; 0 where ``n.l <= 0`` (lecture: "Odblaski")."""
    ndl = dot(n, l)
    r = 2.0 * ndl * n - l
    rv = np.maximum(dot(r, v), 0.0)
    return np.where(ndl > 0.0, np.power(rv, p), 0.0)


def blinn_specular(n: np.ndarray, l: np.ndarray, v: np.ndarray, p) -> np.ndarray:
    """Blinn-Phong ``max(n.h, 0)^p`` with ``h = normalize(l + v)`` (OpenGL / D3D9 fixed function); 0 where ``n.l <= 0``.

    ``l = -v`` leaves ``h`` undefined; it is taken as zero (no highlight).
    """
    ndl = dot(n, l)
    h = safe_normalize(l + v, axis=0)
    nh = np.maximum(dot(n, h), 0.0)
    return np.where(ndl > 0.0, np.power(nh, p), 0.0)


SPECULAR = {"phong": phong_specular, "blinn": blinn_specular}


@dataclass
class Layers:
    """The three ADS parts at N points, each (3, N) float64; ``total`` is their sum."""

    ambient: np.ndarray
    diffuse: np.ndarray
    specular: np.ndarray

    @property
    def total(self) -> np.ndarray:
        return self.ambient + self.diffuse + self.specular


def shade(P, n, v, ka, kd, ks, shininess, ambient, lights: tuple[Light, ...], model: str = "phong",
          with_specular: bool = True) -> Layers:
    """Evaluate the ADS model at points ``P`` with unit normals ``n`` and unit view vectors ``v``.

    ``ka``, ``kd``, ``ks`` broadcast against (3, N); ``shininess`` against (N,);
    ``ambient`` is the global ambient light ``A``.  ``with_specular=False``
    skips the specular pass (every ``ks`` is zero).
    """
    N = P.shape[1]
    amb = np.asarray(ka, dtype=np.float64) * np.asarray(ambient, dtype=np.float64)[:, None]
    amb = np.broadcast_to(amb, (3, N)).copy()
    dif = np.zeros((3, N))
    spec = np.zeros((3, N)) if with_specular else None
    spec_fn = SPECULAR[model]
    for light in lights:  # loop over lights, each fully vectorized over points
        l, f = light_at(light, P)
        lit = f * lambert(n, l)
        dif += np.asarray(light.color, dtype=np.float64)[:, None] * lit
        if with_specular:
            s = f * spec_fn(n, l, v, shininess)
            spec += np.asarray(specular_color(light), dtype=np.float64)[:, None] * s
    dif *= kd
    if with_specular:
        spec *= ks
    else:
        spec = np.zeros((3, N))
    return Layers(ambient=amb, diffuse=dif, specular=spec)
