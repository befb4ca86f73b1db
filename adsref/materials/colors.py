"""Colour encodings: the sRGB transfer function (IEC 61966-2-1) and 8-bit quantization."""

from __future__ import annotations

import numpy as np


def srgb_to_linear(c: np.ndarray) -> np.ndarray:
    """sRGB decoding (IEC 61966-2-1): ``c/12.92`` for ``c <= 0.04045``, else ``((c+0.055)/1.055)^2.4``."""
    c = np.asarray(c, dtype=np.float64)
    return np.where(c <= 0.04045, c / 12.92, ((np.maximum(c, 0.04045) + 0.055) / 1.055) ** 2.4)


def linear_to_srgb(c: np.ndarray) -> np.ndarray:
    """sRGB encoding (IEC 61966-2-1): ``12.92 c`` for ``c <= 0.0031308``, else ``1.055 c^(1/2.4) - 0.055``."""
    c = np.asarray(c)
    return np.where(c <= 0.0031308, 12.92 * c, 1.055 * np.maximum(c, 0.0031308) ** (1 / 2.4) - 0.055)


def to_srgb8(rgb: np.ndarray) -> np.ndarray:
    """Linear RGB -> 8-bit sRGB: clamp to [0, 1] (the only place clamping happens), encode, round."""
    c = np.clip(np.nan_to_num(rgb, nan=0.0, posinf=1.0, neginf=0.0), 0.0, 1.0)
    return np.round(linear_to_srgb(c) * 255.0).astype(np.uint8)


# every 8-bit code decoded once: a 256-entry table (an 8K texture is one gather, not 200M powers)
SRGB8_TO_LINEAR = srgb_to_linear(np.arange(256) / 255.0)
LINEAR8 = np.arange(256) / 255.0


def decode8(codes: np.ndarray, color_space: str = "srgb") -> np.ndarray:
    """8-bit colour codes to linear float64 through a 256-entry table: ``srgb_to_linear(c / 255)`` for sRGB
    (IEC 61966-2-1), ``c / 255`` for ``color_space = "linear"``."""
    table = SRGB8_TO_LINEAR if color_space == "srgb" else LINEAR8
    return table[np.asarray(codes, dtype=np.uint8)]
