"""Textures: bilinear sampling of a diffuse (kd) texture at UV coordinates.

UV (0, 0) is the bottom-left of the image and (1, 1) the top-right (OpenGL,
glTF-as-loaded-by-trimesh); wrapping is ``repeat``; texel centres sit at
``(k + 0.5) / size``, as in OpenGL's GL_LINEAR filtering.
"""

from __future__ import annotations

import numpy as np


def sample_bilinear(texture: np.ndarray, uv: np.ndarray) -> np.ndarray:
    """Bilinear lookup (GL_LINEAR, GL_REPEAT) of ``texture`` (h, w, 3) at ``uv`` (2, N); returns (3, N).

    ``x = u w - 0.5``, ``y = (1 - v) h - 0.5``; the four neighbouring texels are
    blended with weights ``(1-fx)(1-fy), fx(1-fy), (1-fx)fy, fx fy``.
    """
    h, w = texture.shape[:2]
    x = uv[0] * w - 0.5
    y = (1.0 - uv[1]) * h - 0.5
    x0 = np.floor(x)
    y0 = np.floor(y)
    fx = (x - x0)[:, None]
    fy = (y - y0)[:, None]
    x0 = x0.astype(np.int64) % w
    y0 = y0.astype(np.int64) % h
    x1 = (x0 + 1) % w
    y1 = (y0 + 1) % h
    t = texture
    out = (t[y0, x0] * (1 - fx) * (1 - fy) + t[y0, x1] * fx * (1 - fy)
           + t[y1, x0] * (1 - fx) * fy + t[y1, x1] * fx * fy)
    return out.T
