"""Triangle and vertex normals (the lecture's rules), through trimesh where it fits.

- Triangle normal: ``n = normalize((B - A) x (C - A))``; counter-clockwise is the
  front (lecture: "Wektor normalny trojkata ... iloczyn wektorowy, kolejnosc ma znaczenie").
- Vertex normal (default, ``mean``): the normalized *unweighted* mean of the
  adjacent triangle normals (lecture: "usrednione normalne wszystkich trojkatow").
  ``area``: weighted by triangle area; ``angle``: weighted by the corner angle.
Zero-area triangles have no normal (zero vector) and take no part in the means.
"""

from __future__ import annotations

import numpy as np
import trimesh


def safe_normalize(v: np.ndarray, axis: int = -1, eps: float = 0.0) -> np.ndarray:
    """``v / |v|`` with zero vectors (``|v| <= eps``) mapped to zero instead of NaN."""
    n = np.sqrt(np.sum(v * v, axis=axis, keepdims=True))
    scale = np.zeros_like(n)
    np.divide(1.0, n, out=scale, where=n > eps)
    return v * scale


def face_cross(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Unnormalized triangle normals ``(B - A) x (C - A)``; their length is twice the area."""
    # np.take gathers rows faster than fancy indexing; the edges are made in place (fewer fresh pages)
    a = np.take(vertices, faces[:, 0], axis=0)
    b = np.take(vertices, faces[:, 1], axis=0)
    b -= a
    c = np.take(vertices, faces[:, 2], axis=0)
    c -= a
    del a
    return np.cross(b, c)


def face_normals(vertices: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Unit triangle normals ``normalize((B - A) x (C - A))`` (zero for zero-area triangles)."""
    cr = face_cross(vertices, faces)
    scale = np.linalg.norm(vertices, axis=1).max(initial=0.0) if len(vertices) else 0.0
    # a triangle whose cross product is below float64 round-off of its coordinates has no direction
    return safe_normalize(cr, eps=(scale * 1e-15) ** 2)


def vertex_normals(vertices: np.ndarray, faces: np.ndarray, mode: str = "mean", fn: np.ndarray | None = None) -> np.ndarray:
    """Per-vertex normals by the lecture's unweighted mean (``mean``), or ``area`` / ``angle`` weighting; ``fn``:
    the faces' :func:`face_normals`, where the caller has them already."""
    nv = len(vertices)
    fn = face_normals(vertices, faces) if fn is None else fn
    if mode == "mean":
        # trimesh sums the unit face normals per vertex and unitizes (zero where they cancel exactly)
        return np.asarray(trimesh.geometry.mean_vertex_normals(nv, faces, fn), dtype=np.float64)
    if mode == "area":
        summed = _accumulate(nv, faces, face_cross(vertices, faces))
    elif mode == "angle":
        angles = trimesh.triangles.angles(vertices[faces])
        angles = np.nan_to_num(angles, nan=0.0)
        summed = np.zeros((nv, 3))
        for k in range(3):  # three corners, not a loop over triangles
            summed += _accumulate(nv, faces[:, k:k + 1], fn * angles[:, k:k + 1])
    else:
        raise ValueError(f"unknown vertex normal mode {mode!r}")
    return safe_normalize(summed, eps=1e-300)


def _accumulate(nv: int, faces: np.ndarray, values: np.ndarray) -> np.ndarray:
    """Sum per-face vectors onto each vertex of the face (``np.bincount`` per component)."""
    idx = faces.ravel()
    # one component at a time: contiguous weights, and a third of the temporary memory
    return np.stack([np.bincount(idx, weights=np.repeat(values[:, c], faces.shape[1]), minlength=nv)
                     for c in range(3)], axis=1)
