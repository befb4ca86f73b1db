"""``adsref check``: any renderer's image of a scene against adsref's reference render of it.

The image is read as linear RGB: EXR as stored, PNG/JPEG as 8-bit sRGB (decoded), NPY as the array.  The
reference is ``adsref.render(scene).rgb``; with ``convention = "radiance"`` it is divided by pi, since a
physically based engine's Lambert BRDF is ``kd / pi`` and so its pixel is the radiance ``kd E / pi`` where ADS
gives ``kd E`` for the same light (three.js ``BRDF_Lambert``, Filament ``Fd_Lambert``, glTF-Sample-Renderer
``BRDF_lambertian``; shared/anchors.md sections 0 and 9).  Metrics are :mod:`adsref.report.metrics`' over the
mask (``covered``: pixels adsref covers; ``interior``: away from silhouettes; ``all``); per-pixel relative-error
quantiles (``median``, ``p99``) are :func:`adsref.report.metrics.relative_error`'s.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from adsref.errors import SceneError
from adsref.files import atomic_path
from adsref.report import metrics as M

IMAGE_SUFFIXES = (".exr", ".png", ".jpg", ".jpeg", ".npy")
# check's metric names -> adsref.report.metrics keys, their default tolerances, and whether higher is better
CHECK_METRICS = {"rmse": ("rmse", 0.01, False), "relmse": ("relmse", 0.01, False), "psnr": ("psnr", 30.0, True),
                 "flip": ("flip_mean", 0.05, False), "cie2000": ("cie2000_mean", 1.0, False)}
MASKS = ("covered", "interior", "all")
CONVENTIONS = ("ads", "radiance")


@dataclass
class CheckResult:
    """The outcome: ``passed``, the metric's ``value`` against ``tol``, the relative-error quantiles asked for,
    the worst region, and the images compared (linear, float64)."""

    passed: bool
    metric: str
    value: float | None
    tol: float
    quantiles: dict = field(default_factory=dict)
    limits: dict = field(default_factory=dict)
    worst: str = ""
    image: np.ndarray | None = None
    reference: np.ndarray | None = None
    mask: np.ndarray | None = None
    metrics: dict = field(default_factory=dict)

    def summary(self) -> str:
        """One line per criterion, then where the worst region is."""
        rel = "<" if CHECK_METRICS[self.metric][2] else ">"
        ok = "within" if self.passed else "OUTSIDE"
        value = "undefined" if self.value is None else f"{self.value:.6g}"
        lines = [f"{ok} tolerance: {self.metric} = {value} (tolerance {self.tol:g}; fails when {rel} it)"]
        for k, v in self.quantiles.items():
            lines.append(f"relative error {k} = {v:.4g} (limit {self.limits[k]:g})")
        lines.append(self.worst)
        return "\n".join(lines)


def read_engine_image(path: str | Path) -> np.ndarray:
    """An engine's image as linear float64 (H, W, 3); a bad file is a :class:`SceneError` (exit 2)."""
    from adsref.materials.colors import srgb_to_linear
    from adsref.report.images import read_image

    path = Path(path)
    if path.suffix.lower() not in IMAGE_SUFFIXES:
        raise SceneError(str(path), "IMAGE", f"expected an image ending in {', '.join(IMAGE_SUFFIXES)}")
    if not path.is_file():
        raise SceneError(str(path), "IMAGE", "image file not found")
    try:
        img = read_image(path)
    except Exception as exc:  # PIL, OpenEXR and numpy raise many types for unreadable files
        raise SceneError(str(path), "IMAGE", f"cannot read image: {type(exc).__name__}: {exc}") from None
    if img.ndim != 3 or img.shape[2] < 3:
        raise SceneError(str(path), "IMAGE", f"expected an (H, W, 3) image, got shape {img.shape}")
    img = img[..., :3]
    if path.suffix.lower() in (".png", ".jpg", ".jpeg"):
        img = srgb_to_linear(img)
    return img


def worst_region(image: np.ndarray, reference: np.ndarray, mask: np.ndarray) -> str:
    """The block (1/8 of the smaller side, at least 4 pixels) with the largest mean ``sum_c |x - y|`` over the
    mask, and its worst pixel with both values."""
    H, W = mask.shape
    b = max(4, min(H, W) // 8)
    err = np.where(mask, np.abs(image - reference).sum(-1), 0.0)
    ph, pw = -H % b, -W % b
    e = np.pad(err, ((0, ph), (0, pw)))
    n = np.pad(mask, ((0, ph), (0, pw))).reshape(e.shape[0] // b, b, e.shape[1] // b, b).sum((1, 3))
    mean = e.reshape(n.shape[0], b, n.shape[1], b).sum((1, 3)) / np.maximum(n, 1)
    bi, bj = np.unravel_index(int(np.argmax(mean)), mean.shape)
    r0, c0 = bi * b, bj * b
    block = err[r0:r0 + b, c0:c0 + b]
    i, j = np.unravel_index(int(np.argmax(block)), block.shape)
    i, j = i + r0, j + c0
    fmt = lambda v: np.array2string(v, precision=5)  # noqa: E731
    return (f"worst region: rows {r0}-{min(r0 + b, H) - 1}, cols {c0}-{min(c0 + b, W) - 1} (mean |diff| "
            f"{mean[bi, bj]:.4g}); worst pixel there (row {i}, col {j}): image {fmt(image[i, j])}, "
            f"reference {fmt(reference[i, j])}")


def _metric(metric: str, image: np.ndarray, ref: np.ndarray, region: np.ndarray) -> float | None:
    """Only the metric asked for (FLIP takes seconds), with :mod:`adsref.report.metrics`' definitions."""
    if not region.any():
        return None
    if metric == "flip":
        fl = M.flip_map(image, ref)
        return None if fl is None else float(np.mean(fl[region]))
    if metric == "cie2000":
        return float(np.mean(M.cie2000(image, ref)[region]))
    d = image[region] - ref[region]
    mse = float(np.mean(d * d))
    if metric == "rmse":
        return math.sqrt(mse)
    if metric == "relmse":
        return float(np.mean(d * d / (ref[region] ** 2 + M.RELMSE_EPS)))
    peak = float(np.max(ref[region]))          # psnr: 10 log10(peak^2 / MSE), the reference's peak
    return math.inf if mse == 0 else (10.0 * math.log10(peak * peak / mse) if peak > 0 else None)


def check_image(image, scene, *, metric: str = "rmse", tol: float | None = None, median: float | None = None,
                p99: float | None = None, mask: str = "covered", convention: str = "ads",
                source: str = "IMAGE") -> CheckResult:
    """Compare ``image`` (linear (H, W, 3), or a path) with adsref's reference of ``scene``."""
    from adsref.pipeline.render import render
    from adsref.testing import interior_mask

    if metric not in CHECK_METRICS:
        raise SceneError(source, "--metric", f"expected one of {', '.join(CHECK_METRICS)}, got {metric!r}")
    if mask not in MASKS or convention not in CONVENTIONS:
        raise SceneError(source, "--mask" if mask not in MASKS else "--convention",
                         f"expected one of {', '.join(MASKS if mask not in MASKS else CONVENTIONS)}")
    if isinstance(image, (str, Path)):
        source, image = str(image), read_engine_image(image)
    image = np.asarray(image, dtype=np.float64)[..., :3]
    rs = scene.render
    if image.shape[:2] != (rs.height, rs.width):
        raise SceneError(source, "IMAGE", f"size mismatch: the image is {image.shape[1]}x{image.shape[0]}, "
                                          f"the scene renders {rs.width}x{rs.height}")
    if not np.all(np.isfinite(image)):
        raise SceneError(source, "IMAGE", f"{int(np.count_nonzero(~np.isfinite(image)))} non-finite values")
    result = render(scene)
    ref = result.rgb.astype(np.float64) / (math.pi if convention == "radiance" else 1.0)
    region = {"covered": result.mask, "interior": interior_mask(result),
              "all": np.ones(result.mask.shape, dtype=bool)}[mask]
    _, default_tol, higher = CHECK_METRICS[metric]
    tol = default_tol if tol is None else float(tol)
    value = _metric(metric, image, ref, region)
    passed = value is not None and (value >= tol if higher else value <= tol)
    limits = {k: v for k, v in (("median", median), ("p99", p99)) if v is not None}
    rel = M.relative_error(image, ref)[region]
    quantiles = {}
    if limits and rel.size:
        quantiles = {"median": float(np.median(rel)), "p99": float(np.percentile(rel, 99))}
        quantiles = {k: quantiles[k] for k in limits}
        passed &= all(quantiles[k] <= limits[k] for k in limits)
    return CheckResult(passed=bool(passed), metric=metric, value=value, tol=tol, quantiles=quantiles, limits=limits,
                       worst=worst_region(image, ref, region), image=image, reference=ref, mask=region)


def _replace_into(path: Path, write) -> None:
    """``write(tmp)`` through :func:`adsref.files.atomic_path` (a temporary name with the suffix, renamed in)."""
    with atomic_path(path) as tmp:
        write(tmp)


def write_check_report(res: CheckResult, out_dir: str | Path, title: str) -> Path:
    """The compare-style page: both images (one exposure), the difference heat map, the FLIP map, the metrics."""
    import html

    from PIL import Image

    from adsref.materials.colors import to_srgb8
    from adsref.report.html import _fmt, _heatmap, _json_safe

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    scale = 1.0 / max(float(np.percentile(np.concatenate([res.image.ravel(), res.reference.ravel()]), 99.5)), 1e-6)
    for name, img in (("image.png", res.image), ("reference.png", res.reference)):
        _replace_into(out / name, lambda p, im=img: Image.fromarray(to_srgb8(im * scale)).save(p, format="PNG"))
    diff = np.where(res.mask, np.abs(res.image - res.reference).sum(-1), 0.0)
    _replace_into(out / "diff.png", lambda p: _heatmap(p, diff, "|image - reference| (sum over RGB)",
                                                       "absolute difference", "inferno"))
    fl = M.flip_map(res.image, res.reference)
    if fl is not None:
        _replace_into(out / "flip.png", lambda p: _heatmap(p, fl, "HDR-FLIP error map", "FLIP", "magma", vmax=1.0))
    res.metrics = M.compute(res.image, res.reference, res.mask, with_flip=False)["covered"]
    if fl is not None and res.mask.any():          # the map above, not a second FLIP run
        res.metrics["flip_mean"] = float(np.mean(fl[res.mask]))
    data = {"passed": res.passed, "metric": res.metric, "value": res.value, "tol": res.tol,
            "quantiles": res.quantiles, "limits": res.limits, "worst": res.worst, "metrics": res.metrics}
    _replace_into(out / "metrics.json", lambda p: p.write_text(json.dumps(_json_safe(data), indent=2)))
    rows = "".join(f"<tr><td>{k}</td><td>{_fmt(v)}</td></tr>" for k, v in res.metrics.items())
    page = (f"<!doctype html><html lang=\"en\"><head><meta charset=\"utf-8\"><title>adsref check: "
            f"{html.escape(title)}</title></head><body style=\"font-family: system-ui, sans-serif\">"
            f"<h1>adsref check: {'pass' if res.passed else 'FAIL'}</h1><pre>{html.escape(res.summary())}</pre>"
            "<p><img src=\"image.png\" alt=\"image\"> <img src=\"reference.png\" alt=\"reference\"></p>"
            "<p><img src=\"diff.png\" alt=\"difference\">"
            + (" <img src=\"flip.png\" alt=\"FLIP\">" if fl is not None else "")
            + f"</p><h2>Metrics</h2><table border=\"1\">{rows}</table></body></html>")
    _replace_into(out / "index.html", lambda p: p.write_text(page))
    return out / "index.html"
