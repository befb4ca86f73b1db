"""Image metrics between a test image and a reference, over covered pixels and over all pixels.

- ``rmse``: sqrt(mean (x - y)^2) over pixels and channels.
- ``relmse``: mean (x - y)^2 / (y^2 + 0.01) (Monte-Carlo denoising convention,
  eps = 1e-2, without the extra 1/2 of Gharbi et al. 2019).
- ``max_abs``: max |x - y|.
- ``psnr``: 10 log10(peak^2 / MSE) with ``peak`` the reference's maximum over the region (``psnr_peak``).
- ``cie2000_mean`` / ``cie2000_p99``: CIEDE2000 (colour-science) between the two
  images as colours: linear sRGB times ``exposure`` (default 1), clipped to
  [0, 1], to XYZ (D65) and CIE Lab with white = (1, 1, 1).  The clip is the
  stated choice for HDR input (Lab is defined relative to a white).
- ``flip_mean``: mean HDR-FLIP (NVIDIA's flip-evaluator on linear input, its
  automatic exposure range), the error map averaged over the region.

Non-finite pixels in either image are left out of every metric and counted in ``nonfinite``.
"""

from __future__ import annotations

import math

import numpy as np

RELMSE_EPS = 1e-2
METRIC_NAMES = ("rmse", "relmse", "max_abs", "psnr", "cie2000_mean", "cie2000_p99", "flip_mean")


def _lab(rgb: np.ndarray, exposure: float) -> np.ndarray:
    import colour

    c = np.clip(np.nan_to_num(rgb * exposure, nan=0.0, posinf=1.0), 0.0, 1.0)
    xyz = colour.RGB_to_XYZ(c, "sRGB", illuminant=None, chromatic_adaptation_transform=None,
                            apply_cctf_decoding=False)
    return colour.XYZ_to_Lab(xyz)


def cie2000(test: np.ndarray, ref: np.ndarray, exposure: float = 1.0) -> np.ndarray:
    """Per-pixel CIEDE2000 (H, W) between two linear sRGB images (colour-science ``delta_E``, method "CIE 2000")."""
    import colour

    return np.asarray(colour.delta_E(_lab(test, exposure), _lab(ref, exposure), method="CIE 2000"))


def flip_map(test: np.ndarray, ref: np.ndarray) -> np.ndarray | None:
    """Per-pixel HDR-FLIP (H, W) from flip-evaluator, or None for an all-black reference (FLIP is undefined there)."""
    import flip_evaluator as flip

    ref = np.ascontiguousarray(np.nan_to_num(np.maximum(ref, 0.0), posinf=0.0), dtype=np.float32)
    test = np.ascontiguousarray(np.nan_to_num(np.maximum(test, 0.0), posinf=0.0), dtype=np.float32)
    if ref.ndim != 3 or ref.shape != test.shape or ref.shape[2] != 3 or not np.any(ref > 0):
        return None  # flip-evaluator calls sys.exit on bad input: validate first
    # FLIP's automatic exposure range breaks down (it aborts the process) for references far from unit scale
    # (1e-30 lights); HDR-FLIP's exposures follow the reference, so scaling both by 1 / max(ref) keeps the result
    scale = 1.0 / float(ref.max())
    ref = np.ascontiguousarray(ref * scale, dtype=np.float32)
    test = np.ascontiguousarray(np.minimum(test * scale, np.finfo(np.float32).max), dtype=np.float32)
    err, _, _ = flip.evaluate(ref, test, "HDR", inputsRGB=False, applyMagma=False, computeMeanError=False)
    return np.asarray(err, dtype=np.float64).reshape(ref.shape[:2])


def compute(test: np.ndarray, ref: np.ndarray, mask: np.ndarray | None = None, exposure: float = 1.0,
            with_flip: bool = True, valid: np.ndarray | None = None) -> dict:
    """All metrics over ``covered`` (``mask``, default: all) and ``all`` pixels: ``{"covered": {...}, "all": {...}}``.

    ``valid`` (H, W) marks pixels known to be invalid in either image (e.g. non-finite in a Mitsuba render,
    already replaced); they are excluded like non-finite ones and counted in ``nonfinite``."""
    test = np.asarray(test, dtype=np.float64)[..., :3]
    ref = np.asarray(ref, dtype=np.float64)[..., :3]
    if test.shape != ref.shape:
        raise ValueError(f"image shapes differ: {test.shape} vs {ref.shape}")
    finite = np.all(np.isfinite(test), axis=-1) & np.all(np.isfinite(ref), axis=-1)
    if valid is not None:
        finite &= valid
    if mask is None:
        mask = np.ones(test.shape[:2], dtype=bool)
    de = cie2000(test, ref, exposure)
    fl = flip_map(test, ref) if with_flip else None
    out = {}
    for name, region in (("covered", mask & finite), ("all", finite)):
        out[name] = _region_metrics(test, ref, region, de, fl)
        out[name]["nonfinite"] = int(np.count_nonzero(~finite & (mask if name == "covered" else True)))
    return out


def _region_metrics(test, ref, region, de, fl) -> dict:
    n = int(region.sum())
    if n == 0:
        return {k: None for k in METRIC_NAMES} | {"psnr_peak": None, "pixels": 0}
    x, y = test[region], ref[region]
    d = x - y
    mse = float(np.mean(d * d))
    peak = float(np.max(y))
    psnr = math.inf if mse == 0 else (10.0 * math.log10(peak * peak / mse) if peak > 0 else None)
    return {
        "rmse": math.sqrt(mse),
        "relmse": float(np.mean(d * d / (y * y + RELMSE_EPS))),
        "max_abs": float(np.max(np.abs(d))),
        "psnr": psnr,
        "cie2000_mean": float(np.mean(de[region])),
        "cie2000_p99": float(np.percentile(de[region], 99)),
        "flip_mean": float(np.mean(fl[region])) if fl is not None else None,
        "psnr_peak": peak,
        "pixels": n,
    }


def relative_error(test: np.ndarray, ref: np.ndarray, floor: float = 1e-4) -> np.ndarray:
    """Per-pixel relative error ``sum_c |x - y| / max(sum_c y, floor)`` (H, W)."""
    test = np.asarray(test, dtype=np.float64)[..., :3]
    ref = np.asarray(ref, dtype=np.float64)[..., :3]
    return np.abs(test - ref).sum(-1) / np.maximum(ref.sum(-1), floor)


def interior_mask(result, margin: int = 1) -> np.ndarray:
    """Pixels that see one object and whose neighbours within ``margin`` see the same one (away from silhouettes)."""
    ids = result.object_id
    ok = ids >= 0
    H, W = ids.shape
    pad = np.pad(ids, margin, constant_values=-1)
    for di in range(-margin, margin + 1):
        for dj in range(-margin, margin + 1):
            ok &= pad[margin + di:margin + di + H, margin + dj:margin + dj + W] == ids
    return ok
