"""The attenuation study's theory: the engine models compared, the least-squares fits and the 10 % bands.

Error measure (the study's docstring): ``e(d) = s att(d) / ref(d) - 1`` over distances log-spaced within
each range, ``s`` the best light scale; the fits are :func:`adsref.fit`'s on the probe scene
(:mod:`adsref.studies.attenuation.probe`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from adsref.lights.attenuation import AttenuationModel

#: metres; "near" is a hand-held light, "mid" a room, "far" a street
RANGES = {"near": (0.05, 0.5), "mid": (0.5, 5.0), "far": (5.0, 50.0)}
FULL = (0.01, 100.0)
TOLERANCE = 0.10  # the band in which a model counts as "within 10 % of physics"


@dataclass(frozen=True)
class Candidate:
    label: str
    attenuation: object  # (a0, a1, a2) or AttenuationModel
    family: str          # EXACT_INVERSE_SQUARE | INVERSE_SQUARE | NOT_INVERSE_SQUARE: family(attenuation)
    reach: float = float("inf")  # the radius or range where the model cuts off (m)


EXACT_INVERSE_SQUARE = "inverse square (exact)"
INVERSE_SQUARE = "inverse square with a window or clamp"
NOT_INVERSE_SQUARE = "not inverse square (unitless falloff)"
WITHIN = 0.02  # "close to physics": RMS relative error under 2 % in a range

# the models whose law is 1/d^2 times a window and/or with a near-field clamp (adsref.lights.attenuation)
_WINDOWED = {"ue4", "frostbite", "unity_urp", "eevee", "filament", "babylon"}


def family(att) -> str:
    """Which law ``att`` follows, from its parameters: :data:`EXACT_INVERSE_SQUARE` for ``1/d^2`` itself (the
    lecture's ``[0, 0, a2]``, OpenGL's ``(0, 0, q)``, D3D9's ``1/d^2`` without a range), :data:`INVERSE_SQUARE`
    for ``1/d^2`` with a window or a near-field clamp (UE4, Frostbite, URP, EEVEE, Filament, Babylon; glTF and
    D3D9 with a range; Godot and three.js with ``decay = 2``), else :data:`NOT_INVERSE_SQUARE`."""
    if not isinstance(att, AttenuationModel):
        a0, a1, a2 = (float(a) for a in att)
        return EXACT_INVERSE_SQUARE if a0 == 0 and a1 == 0 and a2 > 0 else NOT_INVERSE_SQUARE
    p = dict(att.params)
    if att.model == "opengl":
        return family((p.get("constant", 1.0), p.get("linear", 0.0), p.get("quadratic", 0.0)))
    if att.model == "d3d9":
        poly = family((p.get("att0", 0.0), p.get("att1", 0.0), p.get("att2", 1.0)))
        if poly == EXACT_INVERSE_SQUARE and np.isfinite(p.get("range", np.inf)):
            return INVERSE_SQUARE
        return poly
    if att.model == "gltf":   # 1/d^2 exactly, times the range window when there is a range
        return INVERSE_SQUARE if np.isfinite(p.get("range", np.inf)) else EXACT_INVERSE_SQUARE
    if att.model in ("godot", "threejs"):   # 1/d^decay: a window (range, distance) and a clamp near the light
        return INVERSE_SQUARE if p.get("decay", 1.0 if att.model == "godot" else 2.0) == 2.0 else NOT_INVERSE_SQUARE
    return INVERSE_SQUARE if att.model in _WINDOWED else NOT_INVERSE_SQUARE


def _m(model: str, **params) -> AttenuationModel:
    return AttenuationModel(model, tuple(sorted((k, float(v)) for k, v in params.items())))


def _c(label: str, att, reach: float = float("inf")) -> Candidate:
    return Candidate(label, att, family(att), reach)


def candidates(quick: bool = False) -> list[Candidate]:
    """The engine models and parameter sets compared (scene units = metres)."""
    radii = (10.0,) if quick else (10.0, 50.0, 200.0)
    out = [_c("lecture [0, 0, 1] (inverse square)", (0.0, 0.0, 1.0)),
           _c("OpenGL (1, 0, 1)", _m("opengl", constant=1, linear=0, quadratic=1)),
           _c("three.js physical, distance 0", _m("threejs", distance=0, decay=2))]
    for r in radii:
        out += [_c(f"D3D9 1/d^2, range {r:g}", _m("d3d9", att0=0, att1=0, att2=1, range=r), r),
                _c(f"UE4 radius {r:g}", _m("ue4", radius=r, bias=1e-4), r),
                _c(f"Frostbite radius {r:g}", _m("frostbite", radius=r), r),
                _c(f"Unity URP range {r:g}", _m("unity_urp", range=r), r),
                _c(f"Godot range {r:g}, decay 2", _m("godot", range=r, decay=2), r),
                _c(f"Godot range {r:g}, decay 1 (its default)", _m("godot", range=r, decay=1), r),
                _c(f"three.js physical, distance {r:g}", _m("threejs", distance=r, decay=2), r),
                _c(f"three.js legacy, distance {r:g}", _m("threejs_legacy", distance=r, decay=1), r),
                _c(f"EEVEE radius {r:g}", _m("eevee", radius=r), r)]
    for rng in ((7, 20, 100) if quick else (7, 13, 20, 32, 50, 65, 100, 200)):
        out.append(_c(f"Ogre table, range {rng}", _m("ogre", range=rng), float(rng)))
    return out


def band(d: np.ndarray, e: np.ndarray, tol: float = TOLERANCE) -> tuple[float, float]:
    """The run of distances around the best-fitting one where ``|e| <= tol`` (``nan`` if none); the ends are
    interpolated linearly in ``log d`` between the last sample inside and the first outside."""
    a = np.abs(e)
    ok = a <= tol
    if not ok.any():
        return float("nan"), float("nan")
    i = int(np.argmin(a))
    lo = i
    while lo > 0 and ok[lo - 1]:
        lo -= 1
    hi = i
    while hi < len(d) - 1 and ok[hi + 1]:
        hi += 1
    return (_crossing(d, a, tol, lo, lo - 1) if lo > 0 else float(d[0]),
            _crossing(d, a, tol, hi, hi + 1) if hi < len(d) - 1 else float(d[-1]))


def _crossing(d: np.ndarray, a: np.ndarray, tol: float, j: int, k: int) -> float:
    """Where ``|e|`` reaches ``tol`` between sample ``j`` (inside) and ``k`` (outside), linear in ``log d``:
    ``log d = log d_j + t (log d_k - log d_j)``, ``t = (tol - a_j) / (a_k - a_j)``."""
    if not np.isfinite(a[k]):
        return float(d[j])
    t = (tol - a[j]) / (a[k] - a[j])
    return float(np.exp(np.log(d[j]) + t * (np.log(d[k]) - np.log(d[j]))))


def exact(c: Candidate) -> bool:
    """The pure inverse square itself (left out of the rankings: it is physics by construction)."""
    return c.label.startswith(("lecture [0, 0, 1]", "three.js physical, distance 0"))



@dataclass
class Fits:
    """Every fit of the study: ``per_range[(label, range)] = (scale, rms, max)``; the whole-range residual
    ``curves[label]`` at the mid-range scale and its 10 % ``bands[label]``; the lecture polynomial per range
    ``poly[range] = (free coefficients, rms, coefficients with a0 = 1, rms, max)`` and over all distances
    ``poly_full``."""

    per_range: dict
    curves: dict
    bands: dict
    poly: dict
    poly_full: np.ndarray


def range_masks(d: np.ndarray) -> dict[str, np.ndarray]:
    """The distances of each of :data:`RANGES` (ends included, to 1e-9 relative)."""
    return {name: (d >= lo * (1 - 1e-9)) & (d <= hi * (1 + 1e-9)) for name, (lo, hi) in RANGES.items()}


def fit_all(cands: list[Candidate], d: np.ndarray, att: dict, ref: np.ndarray) -> Fits:
    """Each model's best scale per range, its residual over all distances at the mid-range scale and where that
    stays within :data:`TOLERANCE`, and the lecture's polynomial fitted per range and over everything: every
    fit an :func:`adsref.fit` of the probe scene (:mod:`adsref.studies.attenuation.probe`)."""
    from adsref.studies.attenuation.probe import fit_polynomial, fit_scale

    sel = range_masks(d)
    per_range = {}
    for c in cands:
        for name, m in sel.items():
            s, e = fit_scale(d[m], ref[m], c.attenuation, att[c.label][m])
            per_range[c.label, name] = (s, float(np.sqrt(np.mean(e * e))), float(np.max(np.abs(e))))
    curves, bands = {}, {}
    for c in cands:
        e = per_range[c.label, "mid"][0] * att[c.label] / ref - 1.0
        curves[c.label] = e
        bands[c.label] = band(d, e)
    poly = {}
    for name, m in sel.items():
        coef, e = fit_polynomial(d[m], ref[m])
        coef1, e1 = fit_polynomial(d[m], ref[m], a0=1.0)
        poly[name] = (coef, float(np.sqrt(np.mean(e * e))), coef1, float(np.sqrt(np.mean(e1 * e1))),
                      float(np.max(np.abs(e1))))
    coef_full, _ = fit_polynomial(d, ref)
    return Fits(per_range, curves, bands, poly, coef_full)
