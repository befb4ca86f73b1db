"""Textures: bilinear sampling of a diffuse (kd) texture at UV coordinates, at the size the image can show.

UV (0, 0) is the bottom-left of the image and (1, 1) the top-right (OpenGL,
glTF-as-loaded-by-trimesh); wrapping is ``repeat``; texel centres sit at
``(k + 0.5) / size``, as in OpenGL's GL_LINEAR filtering.

A texture larger than the image can show is box-filtered down, in linear
colour, by a power of two (one mip level, chosen once per object): the level
keeps at least one texel per image sample along the texture's longer side over
the object's UV span (:func:`texture_level`).  Bilinear stays the filter.
8-bit files are decoded through a 256-entry table
(:func:`adsref.materials.colors.decode8`) in bands of rows, so an 8K texture on a
small image never exists as a full float array.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from adsref.errors import SceneError
from adsref.images import read_image
from adsref.materials.colors import decode8

DECODE_TEXELS = 1 << 22   # texels decoded and filtered at once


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


def texels_needed(render, uv: np.ndarray | None) -> int:
    """Texels the image can show along a texture side: ``max(W, H) * ssaa / span``, the image's longer side in
    samples over the UV span the object covers (a span under 1 magnifies part of the texture; over 1 repeats it)."""
    samples = max(render.width, render.height) * render.ssaa
    span = 1.0
    if uv is not None and len(uv):
        span = float(np.max(np.ptp(np.asarray(uv, dtype=np.float64), axis=0)))
    span = min(max(span, 1e-6), 1e6) if np.isfinite(span) else 1.0
    return max(1, int(np.ceil(samples / span)))


def texture_level(shape: tuple[int, int], needed: int) -> int:
    """The box-filter factor ``f = 2^k``, the largest with ``max(h, w) / f >= needed`` (1: full size)."""
    f = 1
    while max(shape) // (2 * f) >= needed and min(shape) // (2 * f) >= 1:
        f *= 2
    return f


def reduce_texture(texture: np.ndarray, f: int, color_space: str | None = None) -> np.ndarray:
    """Box-filter ``texture`` (h, w, 3) by ``f`` in linear colour: each output texel is the mean of an ``f x f``
    block (8-bit input is decoded by :func:`decode8` first, band by band).  ``h % f`` and ``w % f`` edge texels are
    dropped: with ``f`` from :func:`texture_level` that moves UVs by under one image sample."""
    h, w = (texture.shape[0] // f) * f, (texture.shape[1] // f) * f
    rows = max(f, (DECODE_TEXELS // max(w, 1)) // f * f)
    out = np.empty((h // f, w // f, 3), dtype=np.float64)
    for r0 in range(0, h, rows):   # bands of rows, not texels: bounds the float copy
        band = texture[r0:min(h, r0 + rows), :w, :3]
        lin = decode8(band, color_space) if texture.dtype == np.uint8 else np.asarray(band, dtype=np.float64)
        n = len(lin) // f   # rows of blocks summed first (whole rows: contiguous), then columns: 2x faster
        block = lin.reshape(n, f, w * 3).sum(axis=1).reshape(n, w // f, f, 3).sum(axis=2)
        out[r0 // f:r0 // f + n] = block / (f * f)
    return out


def read_texture(path: str, color_space: str, source: str, keypath: str, needed: int | None = None) -> np.ndarray:
    """A kd texture as linear float64 (h, w, 3) at the level :func:`texture_level` picks for ``needed`` texels;
    8-bit files are sRGB-decoded (a 256-entry table) unless ``color_space = "linear"``; EXR is linear."""
    try:
        if Path(path).suffix.lower() == ".exr":
            img = read_image(path)
        else:
            from PIL import Image

            with Image.open(path) as im:
                img = np.asarray(im.convert("RGB"), dtype=np.uint8)
    except Exception as exc:
        raise SceneError(source, keypath, f"cannot read texture {path}: {exc}") from None
    if img.dtype != np.uint8 and (not np.all(np.isfinite(img)) or img.min(initial=0.0) < 0):
        raise SceneError(source, keypath, f"texture {path} has negative or non-finite texels")
    f = texture_level(img.shape[:2], needed) if needed else 1
    return reduce_texture(img, f, color_space)


def fit_texture(texture: np.ndarray, needed: int) -> np.ndarray:
    """A linear texture already in memory (a mesh file's, or MeshData's) at the level the image can show."""
    f = texture_level(texture.shape[:2], needed)
    return texture if f == 1 else reduce_texture(texture, f)


def texture_bytes(obj, render) -> int:
    """Estimated peak bytes of an object's texture, before it is read (for :mod:`adsref.pipeline.budget`):
    the 8-bit file decoded (h w 3 bytes) plus the linear level kept (8 bytes per channel)."""
    tex = getattr(obj.material, "texture", None)
    if tex is None or tex == "mesh":
        arr = getattr(obj.mesh, "texture", None)
        return int(arr.nbytes) if isinstance(arr, np.ndarray) else 0
    try:
        from PIL import Image

        with Image.open(tex) as im:
            w, h = im.size
    except Exception:   # EXR or unreadable: the file's size, as float data, is the bound
        try:
            return 4 * Path(tex).stat().st_size
        except OSError:
            return 0
    f = texture_level((h, w), texels_needed(render, None))
    return 3 * w * h + 24 * (h // f) * (w // f) + 24 * DECODE_TEXELS
