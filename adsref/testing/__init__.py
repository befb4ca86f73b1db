"""Tolerance tests for users, in the style of ``numpy.testing``.

>>> from adsref import testing
>>> img = my_shader_output()                                  # (H, W, 3) linear float
>>> testing.assert_matches_golden(img, "showcase", metric="rmse", tol=1e-3)
>>> testing.assert_image_close(img, adsref.render(scene).rgb, metric="flip_mean", tol=0.05)
>>> testing.assert_relative_error(img, reference, median=1e-4, p99=1e-3, mask=testing.interior_mask(result))
>>> testing.assert_engine_image("engine.png", adsref.load_scene("scene.glb"), metric="flip", tol=0.05)

Every failure says which metric, by how much, over how many pixels, and where
the worst pixel is with both values.  Golden images of the bundled scenes
(adsref renders, linear EXR) ship in the package (:func:`adsref.scene.bundled.golden_dir`);
``python -m adsref.testing --update`` rewrites them.  :mod:`adsref.testing.analytic` holds independent
closed-form references (camera rays, intersections, the ADS formula) written from the equations alone.
``GOLDEN_SCENES`` names the bundled scenes with golden images.
"""

from __future__ import annotations

__all__ = ["GOLDEN_SCENES", "assert_engine_image", "assert_image_close", "assert_matches_golden",
           "assert_relative_error", "check_image", "golden_image", "interior_mask", "update_golden"]

from pathlib import Path

import numpy as np

from adsref.report import metrics as M
from adsref.report.metrics import interior_mask  # noqa: F401  (re-exported: adsref.testing.interior_mask)

from adsref.scene.bundled import data_dir, golden_dir

GOLDEN_DIR = golden_dir()      # the package's data folder's golden/ (a source checkout's or the installed wheel's)
CONFIG_DIR = data_dir()        # the bundled scenes: CONFIG_DIR / "NAME.toml"
GOLDEN_SCENES = ("showcase", "validation_lambert", "validation_phong", "ambient_convex", "area_plane")
_LOWER_IS_BETTER = {"rmse", "relmse", "max_abs", "cie2000_mean", "cie2000_p99", "flip_mean"}


def _worst(actual, desired, mask) -> str:
    err = np.where(mask[..., None], np.abs(actual - desired), -1.0).max(axis=-1)
    i, j = np.unravel_index(int(np.argmax(err)), err.shape)
    a = np.array2string(actual[i, j], precision=5, sign="-", floatmode="maxprec", legacy=False)   # not the global options
    d = np.array2string(desired[i, j], precision=5, sign="-", floatmode="maxprec", legacy=False)
    return f"largest error at pixel (row {i}, col {j}): actual {a}, desired {d}, |diff| {err[i, j]:.4g}"


def _prepare(actual, desired, mask):
    actual = np.asarray(actual, dtype=np.float64)[..., :3]
    desired = np.asarray(desired, dtype=np.float64)[..., :3]
    if actual.shape != desired.shape:
        raise AssertionError(f"image shapes differ: actual {actual.shape}, desired {desired.shape}")
    if mask is None:
        mask = np.ones(actual.shape[:2], dtype=bool)
    bad = ~np.all(np.isfinite(actual), axis=-1) & mask
    if bad.any():
        i, j = np.argwhere(bad)[0]
        raise AssertionError(f"actual image has {int(bad.sum())} non-finite pixels, first at (row {i}, col {j})")
    return actual, desired, mask


def assert_image_close(actual, desired, *, metric: str = "rmse", tol: float, mask=None, exposure: float = 1.0):
    """Assert ``metric(actual, desired) <= tol`` over ``mask`` (``psnr >= tol``); metrics of :mod:`adsref.report.metrics`."""
    if metric not in M.METRIC_NAMES:
        raise ValueError(f"unknown metric {metric!r}; expected one of {', '.join(M.METRIC_NAMES)}")
    actual, desired, mask = _prepare(actual, desired, mask)
    value = M.compute(actual, desired, mask, exposure=exposure, with_flip=metric == "flip_mean")["covered"][metric]
    if value is None:
        raise AssertionError(f"{metric} is undefined here (no pixels, or an all-black reference)")
    ok = value <= tol if metric in _LOWER_IS_BETTER else value >= tol
    if not ok:
        rel = ">" if metric in _LOWER_IS_BETTER else "<"
        raise AssertionError(f"images differ: {metric} = {value:.6g} {rel} tolerance {tol:g} over {int(mask.sum())} "
                             f"pixels; {_worst(actual, desired, mask)}")
    return value


def assert_relative_error(actual, desired, *, median: float | None = None, p99: float | None = None,
                          max: float | None = None, mask=None, floor: float = 1e-4):
    """Assert quantiles of the per-pixel relative error ``sum|x - y| / max(sum y, floor)`` over ``mask``."""
    actual, desired, mask = _prepare(actual, desired, mask)
    rel = M.relative_error(actual, desired, floor)[mask]
    if rel.size == 0:
        raise AssertionError("no pixels to compare")
    got = {"median": float(np.median(rel)), "p99": float(np.percentile(rel, 99)), "max": float(rel.max())}
    fails = [f"{k} {got[k]:.3g} > {lim:g}" for k, lim in (("median", median), ("p99", p99), ("max", max))
             if lim is not None and got[k] > lim]
    if fails:
        failed = [lim for k, lim in (("median", median), ("p99", p99), ("max", max)) if lim is not None and got[k] > lim]
        over = int(np.count_nonzero(rel > min(failed)))
        raise AssertionError(f"relative error too large: {', '.join(fails)} over {rel.size} pixels "
                             f"({over} above the limit); {_worst(actual, desired, mask)}")
    return got


def check_image(image, scene, **options):
    """``adsref check`` as a function: ``image`` (linear (H, W, 3), uint8 sRGB codes, or a path: EXR linear,
    PNG/JPEG 8-bit sRGB, NPY) against adsref's reference of ``scene`` (for an 8-bit image, the reference encoded
    the same way and the default tolerance widened by the quantization); options ``metric``, ``tol``,
    ``median``, ``p99``, ``mask``, ``convention`` (:func:`adsref.report.check.check_image`).  Returns the
    :class:`~adsref.report.check.CheckResult` (``passed``, ``value``, ``worst``, ``summary()``)."""
    from adsref.report.check import check_image as check

    return check(image, scene, **options)


def assert_engine_image(image, scene, **options):
    """Assert an engine's image of ``scene`` is within tolerance (:func:`check_image`); the message is check's."""
    res = check_image(image, scene, **options)
    if not res.passed:
        raise AssertionError(res.summary())
    return res


def golden_image(name: str) -> np.ndarray:
    """The golden adsref render (linear float32) of bundled scene ``name`` (``adsref scenes`` lists them)."""
    from adsref.report.images import read_image

    path = GOLDEN_DIR / f"{name}.exr"
    if not path.is_file():
        raise FileNotFoundError(f"no golden image {path}; bundled: {', '.join(GOLDEN_SCENES)}")
    return read_image(path).astype(np.float32)


def assert_matches_golden(actual, name: str, *, metric: str = "rmse", tol: float = 1e-4, mask=None):
    """Assert an image matches the golden render of bundled scene ``name`` under ``metric``."""
    return assert_image_close(actual, golden_image(name), metric=metric, tol=tol, mask=mask)


def update_golden(names=GOLDEN_SCENES) -> list[Path]:
    """Re-render the golden images (only when a change to the renderer is intended)."""
    from adsref.report.images import write_image
    from adsref.pipeline.render import render
    from adsref.scene.load import load_scene

    GOLDEN_DIR.mkdir(parents=True, exist_ok=True)
    out = []
    for name in names:
        path = GOLDEN_DIR / f"{name}.exr"
        write_image(path, render(load_scene(CONFIG_DIR / f"{name}.toml")).rgb)
        out.append(path)
    return out

