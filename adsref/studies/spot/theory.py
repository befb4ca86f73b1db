"""The spot study's theory: the sampling of the cone, recovering ``f`` from radiance, the measured profile, and
the fits of every curve of :mod:`adsref.lights.spot_falloff` to it (least squares, uniform in solid angle)."""

from __future__ import annotations

import functools
import itertools
import math
from dataclasses import dataclass

import numpy as np

from adsref.lights import spot_falloff as sf

PI = math.pi
CONES = ((20.0, 30.0), (10.0, 45.0))  # (beam_width, cutoff_angle): half-angles in degrees
HEIGHT = 2.0                           # the light's height above the plane
SPAN = 1.1                             # profiles are sampled over theta in [0, SPAN * cutoff]
EDGE_RANGE = (0.5, 1.1)                # free-cone fits: the edge within these multiples of its naive value
AGREE_RMS = 0.005                      # "agrees with Mitsuba": RMS below half a percent of the peak
MODEL_NAMES = tuple(n for n in sf.MODELS if n != "mitsuba")
SHORT = {"linear_angle": "linear_angle", "linear_cosine": "linear_cosine", "smoothstep": "smoothstep",
         "d3d9": "d3d9", "opengl": "OpenGL", "direct3d9": "Direct3D 9", "threejs": "three.js",
         "squared_ramp": "URP/UE4/Frostbite", "godot": "Godot", "blender": "Blender"}


def cone_key(beam: float, cutoff: float) -> str:
    """Headline prefix of a cone: ``""`` for the first of :data:`CONES`, else ``"cone45_10."`` (cutoff_beam)."""
    return "" if (beam, cutoff) == CONES[0] else f"cone{cutoff:g}_{beam:g}."


def sample_directions(cutoff: float, n: int) -> tuple[np.ndarray, np.ndarray, float]:
    """``(cos_t, phi, dcos)``: ``n`` midpoints uniform in ``cos theta`` (uniform in solid angle) over
    ``theta in [0, SPAN cutoff]``, azimuths by the golden angle; ``dcos`` is each sample's width."""
    c_lo = math.cos(math.radians(SPAN * cutoff))
    dcos = (1.0 - c_lo) / n
    cos_t = 1.0 - (np.arange(n) + 0.5) * dcos
    phi = np.arange(n) * (PI * (3.0 - math.sqrt(5.0)))
    return cos_t, phi, dcos


def recover(L: np.ndarray, P: np.ndarray, h: float = HEIGHT, intensity: float = PI) -> tuple[np.ndarray, np.ndarray]:
    """``(cos_t, f)`` at hit points ``P``: ``f = pi L d^2 / (I cos_i)`` (Lambert, rho = 1; the plane's normal is +y)."""
    d = np.array([0.0, h, 0.0]) - P
    d2 = np.sum(d * d, axis=1)
    cos_i = d[:, 1] / np.sqrt(d2)          # normal (0, 1, 0); also cos theta (axis (0, -1, 0))
    return cos_i, PI * L * d2 / (intensity * cos_i)


@dataclass
class Profile:
    """Mitsuba's spot measured on one cone: samples (``cos_t``, ``f``) uniform in solid angle, and probes."""

    beam: float
    cutoff: float
    cos_t: np.ndarray
    f: np.ndarray
    dcos: float
    probe_deg: np.ndarray
    probe_f: np.ndarray

    @property
    def formula(self) -> np.ndarray:
        return sf.mitsuba(self.cos_t, self.beam, self.cutoff)

    @property
    def max_err(self) -> float:
        probes = sf.mitsuba(np.cos(np.radians(self.probe_deg)), self.beam, self.cutoff)
        return float(max(np.max(np.abs(self.f - self.formula)), np.max(np.abs(self.probe_f - probes))))

    @property
    def flux(self) -> float:
        """``int f dcos`` of the rendered samples (midpoint rule): Mitsuba's flux over ``2 pi I``."""
        return float(np.sum(self.f) * self.dcos)


@dataclass
class Result:
    """One model's parameters and its error against the measured profile."""

    params: dict
    rms: float
    max: float
    flux: float   # flux ratio model / Mitsuba (the whole sphere)
    mid: float    # the model's factor at mid-penumbra, where Mitsuba's is 0.5


@functools.lru_cache(maxsize=1)
def _flux_cos(m: int = 400_000) -> np.ndarray:
    return -1.0 + (np.arange(m) + 0.5) * (2.0 / m)


def flux_ratio(curve, beam: float, cutoff: float) -> float:
    """``int f dcos`` over the sphere (midpoint rule, 400k samples) over Mitsuba's closed form
    (:func:`adsref.lights.spot_falloff.mitsuba_flux`): the flux ratio, ``2 pi I`` cancelling."""
    c = _flux_cos()
    return float(np.sum(curve(c)) * (2.0 / len(c)) / sf.mitsuba_flux(beam, cutoff))


def evaluate(name: str, params: dict, prof: Profile) -> Result:
    m = sf.MODELS[name]
    err = m(prof.cos_t, **params) - prof.f
    mid = float(m(np.array([math.cos(math.radians((prof.beam + prof.cutoff) / 2))]), **params)[0])
    return Result(dict(params), float(np.sqrt(np.mean(err * err))), float(np.max(np.abs(err))),
                  flux_ratio(lambda c: m(c, **params), prof.beam, prof.cutoff), mid)


def _bounds(name: str, free: list[str], naive: dict) -> list[tuple[float, float]]:
    m = sf.MODELS[name]
    out = []
    for k in free:
        p = m.params[k]
        if p.role == "edge":
            out.append((max(p.lo, EDGE_RANGE[0] * naive[k]), min(p.hi, EDGE_RANGE[1] * naive[k])))
        else:
            out.append((p.lo, p.hi))
    return out


def _grid(p: sf.Param, lo: float, hi: float, n: int) -> np.ndarray:
    if p.log and lo > 0:
        return np.geomspace(lo, hi, n)
    return np.linspace(lo, hi, n)


class _Objective:
    """The sum of squared errors of model ``name`` against ``prof`` over the ``free`` parameters (the others at
    their ``naive`` values; an inner angle clamped inside the edge)."""

    def __init__(self, name: str, prof: Profile, free: list[str], naive: dict):
        self.m, self.prof, self.free, self.naive = sf.MODELS[name], prof, free, naive

    def params(self, x) -> dict:
        p = dict(self.naive) | dict(zip(self.free, (float(v) for v in x)))
        for k, q in self.m.params.items():   # an inner angle stays inside the edge
            if q.role == "inner":
                p[k] = min(p[k], p[self.m.edge])
        return p

    def sse(self, x) -> float:
        """``sum (f_model - f_mitsuba)^2`` over the samples."""
        r = self.m(self.prof.cos_t, **self.params(x)) - self.prof.f
        return float(np.dot(r, r))


def fit(name: str, prof: Profile, free_cone: bool = False) -> dict:
    """Parameters minimizing the RMS of ``f_model - f_mitsuba`` over the samples (uniform in solid angle).

    Free: the model's shape parameters and inner angle (bounded by the edge);
    the edge stays at its naive value unless ``free_cone`` (then within
    :data:`EDGE_RANGE` of it).  A coarse grid search, then
    ``scipy.optimize.minimize_scalar`` (bounded, one parameter) or Nelder-Mead
    with bounds (several) from the grid's best point.
    """
    from scipy.optimize import minimize, minimize_scalar

    m = sf.MODELS[name]
    naive = m.naive(prof.beam, prof.cutoff)
    free = [k for k, p in m.params.items() if p.free or free_cone]
    bounds = _bounds(name, free, naive)
    obj = _Objective(name, prof, free, naive)
    n = {1: 161, 2: 41, 3: 15}[len(free)]
    grids = [_grid(m.params[k], lo, hi, n) for k, (lo, hi) in zip(free, bounds)]
    best = min(itertools.product(*grids), key=obj.sse)
    if len(free) == 1:
        g = grids[0]
        i = int(np.searchsorted(g, best[0]))
        lo, hi = g[max(i - 1, 0)], g[min(i + 1, len(g) - 1)]
        res = minimize_scalar(lambda v: obj.sse([v]), bounds=(lo, hi), method="bounded",
                              options={"xatol": 1e-10 * max(1.0, abs(hi))})
        x = [res.x] if res.fun <= obj.sse(best) else list(best)
    else:
        steps = [(g[1] - g[0]) if not m.params[k].log else best[j] * (g[1] / g[0] - 1.0)
                 for j, (k, g) in enumerate(zip(free, grids))]
        simplex = [list(best)] + [[b + (steps[j] / 2 if j == i else 0.0) for j, b in enumerate(best)]
                                  for i in range(len(best))]
        simplex = [[min(max(v, lo), hi) for v, (lo, hi) in zip(pt, bounds)] for pt in simplex]
        res = minimize(obj.sse, list(best), method="Nelder-Mead", bounds=bounds,
                       options={"initial_simplex": simplex, "xatol": 1e-9, "fatol": 1e-16,
                                "maxiter": 4000 * len(free), "maxfev": 8000 * len(free)})
        x = list(res.x) if res.fun <= obj.sse(best) else list(best)
    return obj.params(x)


def fit_models(prof: Profile) -> dict[str, dict[str, Result]]:
    """Every model of :data:`MODEL_NAMES` on ``prof``: ``{"naive": the same cone, "fit": refitted with the same
    edge, "free": refitted with the edge free too}``."""
    results = {}
    for name in MODEL_NAMES:
        naive = sf.MODELS[name].naive(prof.beam, prof.cutoff)
        results[name] = {"naive": evaluate(name, naive, prof),
                         "fit": evaluate(name, fit(name, prof), prof),
                         "free": evaluate(name, fit(name, prof, free_cone=True), prof)}
    return results


#: (a, b, statement): curves that coincide under the naive mapping
IDENTITIES = (
    ("linear_cosine", "d3d9", "d3d9 exponent 1 is the linear cosine ramp"),
    ("d3d9", "direct3d9", "adsref d3d9 is Direct3D 9's spotlight model"),
    ("smoothstep", "threejs", "three.js with penumbra = 1 - inner/outer is adsref smoothstep"),
    ("smoothstep", "blender", "Blender with the exporter's blend is adsref smoothstep"),
)


def identities(beam: float, cutoff: float) -> tuple[dict[str, float], list[list]]:
    """Max abs differences between the catalogued curves that are one curve (sampled densely on the cone):
    ``(headline entries, table rows [statement, curves, difference])``."""
    cdense = np.cos(np.radians(np.linspace(0.0, SPAN * cutoff, 4001)))
    naive = {n: sf.MODELS[n](cdense, **sf.MODELS[n].naive(beam, cutoff)) for n in MODEL_NAMES}
    h, rows = {}, []
    g1 = sf.godot(cdense, cutoff, 1.0)
    h["identity.godot_a1.linear_cosine_inner0"] = float(np.max(np.abs(g1 - sf.linear_cosine(cdense, 0.0, cutoff))))
    for a, b, what in IDENTITIES:
        diff = float(np.max(np.abs(naive[a] - naive[b])))
        h[f"identity.{a}.{b}"] = diff
        rows.append([what, f"`{a}` vs `{b}`", diff])
    sq = sf.squared_ramp(cdense, beam, cutoff)
    d2 = sf.d3d9(cdense, beam, cutoff, 2.0)
    h["identity.squared_ramp.d3d9_exp2"] = float(np.max(np.abs(sq - d2)))
    rows.append(["URP/UE4/Frostbite is d3d9 with exponent 2", "`squared_ramp` vs `d3d9` (exponent 2)",
                 h["identity.squared_ramp.d3d9_exp2"]])
    rows.append(["Godot with attenuation 1 is the linear cosine ramp with inner 0 (up to its 1e-4 clamp)",
                 "`godot` vs `linear_cosine` (inner 0)", h["identity.godot_a1.linear_cosine_inner0"]])
    return h, rows
