"""Component-major (3, N) vector helpers: the shading and lighting code works on such arrays (one row per axis)."""

from __future__ import annotations

import numpy as np


def dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Per-column dot product of (3, N) vectors (either may be a broadcast (3, 1))."""
    out = a[0] * b[0]
    out += a[1] * b[1]
    out += a[2] * b[2]
    return out


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Per-column cross product of (3, N) vectors."""
    return np.stack([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


def normalize(v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(v / |v|, |v|^2)``; zero vectors stay zero instead of becoming NaN."""
    unit, n2, _ = normalize_with_inverse(v)
    return unit, n2


def normalize_with_inverse(v: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(v / |v|, |v|^2, 1 / |v|)``, with ``1 / |v|`` taken as 0 for zero vectors (which stay zero)."""
    n2 = dot(v, v)
    inv = np.sqrt(n2)
    with np.errstate(divide="ignore"):
        np.reciprocal(inv, out=inv)
    if not np.all(n2 > 0):
        inv[~(n2 > 0)] = 0
    return v * inv, n2, inv
