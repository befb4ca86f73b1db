"""The area study's theory: Lambert's polygon formula (:func:`adsref.lights.incident.rectangle_form_factor`)
at a point 1 below a 2 x 2 square, under the lecture's footprint, and against the point-light approximation."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from adsref.lights.rectangle import rectangle_form_factor
from adsref.scene.model import RectangleLight


def anchor_irradiance() -> float:
    """``E = pi F`` of a 2 x 2 square centred at height 1 above a point facing it (quadrature there:
    1.740840)."""
    anchor = RectangleLight(center=(0, 0, 1), edge1=(2, 0, 0), edge2=(0, -2, 0))
    return float(rectangle_form_factor(anchor, np.zeros((3, 1)), np.array([[0.0], [0.0], [1.0]]))[0] * np.pi)


def on_axis_point_error(ratios: np.ndarray, side: float = 1.0) -> np.ndarray:
    """Relative error of the point approximation ``A / (pi h^2)`` against the exact form factor of a square of
    side ``side`` seen on its axis from height ``h = ratio * side`` (facing it)."""
    h = np.asarray(ratios, dtype=np.float64) * side
    light = RectangleLight(center=(0.0, 0.0, 0.0), edge1=(side, 0.0, 0.0), edge2=(0.0, 0.0, side))  # emits -y
    P = np.zeros((3, len(h)))
    P[1] = -h
    n = np.zeros((3, len(h)))
    n[1] = 1.0
    exact = rectangle_form_factor(light, P, n)
    return side * side / (np.pi * h * h) / exact - 1.0


def floor_form_factor(light: RectangleLight, half: float, k: int):
    """The form factor on a k x k grid of floor points (y = 0, normal +y) over [-half, half]^2."""
    x = (np.arange(k) + 0.5) / k * 2 * half - half
    X, Z = np.meshgrid(x, x)
    P = np.stack([X.ravel(), np.zeros(X.size), Z.ravel()])
    n = np.zeros_like(P)
    n[1] = 1.0
    return x, rectangle_form_factor(light, P, n).reshape(k, k)


@dataclass
class LectureLight:
    """A 1 m square 1 m above the floor: the exact form factor ``F`` on the floor grid ``x`` against the
    lecture's beam of the same power (``c = L`` inside the footprint: all of a rectangle's power lands on an
    infinite floor, ``int F dA = A``)."""

    half: float
    L: float
    x: np.ndarray
    F: np.ndarray
    lecture: np.ndarray
    frac_inside: float   # physical power inside the footprint / A
    frac_view: float     # physical power within the view / A
    centre: float        # F under the centre
    edge: float          # F at ``half`` off the axis
    rms_rel: float       # RMS(lecture - F) / mean F


def lecture_light(k: int, half: float = 2.0, L: float = 1.0) -> LectureLight:
    """The lecture's area light against the Lambertian rectangle (``k`` cells across the ``2 half`` view; cell
    edges on the footprint's boundary |x| = 0.5)."""
    rect = RectangleLight(center=(0.0, 1.0, 0.0), edge1=(1.0, 0.0, 0.0), edge2=(0.0, 0.0, 1.0), color=(L, L, L))
    x, F = floor_form_factor(rect, half, k)
    inside = (np.abs(x)[None, :] <= 0.5) & (np.abs(x)[:, None] <= 0.5)
    cell = (2 * half / k) ** 2
    lecture = np.where(inside, L, 0.0)
    up = np.array([[0.0], [1.0], [0.0]])
    centre = float(rectangle_form_factor(rect, np.zeros((3, 1)), up)[0])
    edge = float(rectangle_form_factor(rect, np.array([[half], [0.0], [0.0]]), up)[0])
    return LectureLight(half, L, x, F, lecture, frac_inside=float(F[inside].sum() * cell / 1.0),
                        frac_view=float(F.sum() * cell), centre=centre, edge=edge,
                        rms_rel=float(np.sqrt(np.mean((lecture - F) ** 2)) / np.mean(F)))


@dataclass
class PointLimit:
    """The point approximation's error ``err`` on the axis at distance / size ``ratios``; where it is 1 % and
    10 %, and its value at the rule-of-thumb 5 x."""

    ratios: np.ndarray
    err: np.ndarray
    d1: float
    d10: float
    e5: float


def point_limit() -> PointLimit:
    """:func:`on_axis_point_error` from 0.25 to 20 sizes (the error decreases with distance)."""
    rat = np.geomspace(0.25, 20, 60)
    perr = on_axis_point_error(rat)
    return PointLimit(rat, perr, d1=float(np.interp(0.01, perr[::-1], rat[::-1])),
                      d10=float(np.interp(0.10, perr[::-1], rat[::-1])),
                      e5=float(on_axis_point_error(np.array([5.0]))[0]))
