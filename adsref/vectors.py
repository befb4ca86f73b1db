"""Component-major (3, N) vector helpers: the shading and lighting code works on such arrays (one row per axis)."""

from __future__ import annotations

import numpy as np


def dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Per-column dot product of (3, N) vectors (either may be a broadcast (3, 1))."""
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Per-column cross product of (3, N) vectors."""
    return np.stack([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


def normalize(v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(v / |v|, |v|^2)``; zero vectors stay zero instead of becoming NaN."""
    n2 = dot(v, v)
    with np.errstate(divide="ignore"):
        inv = np.reciprocal(np.sqrt(n2))
    if not np.all(n2 > 0):
        inv[~(n2 > 0)] = 0
    return v * inv, n2
