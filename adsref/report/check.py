"""``adsref check``: any renderer's image of a scene against adsref's reference render of it.

The image is read as linear RGB: EXR as stored, PNG/JPEG as 8-bit sRGB (decoded), NPY as the array (a uint8
array as 8-bit sRGB codes).  The reference is ``adsref.render(scene).rgb``.  With ``convention = "radiance"`` it is
what a physically based engine renders of the scene's lights with its Lambert BRDF (:func:`radiance_scene`): the
scene without the ADS ambient term (glTF and the engines' punctual lights have none) and without the ADS specular
term (an engine's own specular model is another lobe), rendered and divided by pi, since the Lambert BRDF is
``kd / pi`` and so the engine's pixel is the radiance ``kd E / pi`` where ADS gives ``kd E`` for the same light (three.js ``BRDF_Lambert``, Filament ``Fd_Lambert``,
glTF-Sample-Renderer ``BRDF_lambertian``, Babylon.js ``computeDiffuseLighting``, Blender's Diffuse BSDF).  The
engines' other constant factors are in their readings of the scene's lights (``--lights``,
:mod:`adsref.scene.gltf`): Blender's importer turns candela into watts (``4 pi / 683``) that Blender radiates as
``W / (4 pi)`` per steradian, so the ``blender`` reading's colour is ``cd / 683``; the other engines take candela
and lux as they are.  Metrics are :mod:`adsref.report.metrics`' over the mask
(``covered``: pixels adsref covers; ``interior``: away from silhouettes; ``all``); per-pixel relative-error
quantiles (``median``, ``p99``) are :func:`adsref.report.metrics.relative_error`'s.

An 8-bit image (PNG, JPEG, a uint8 array) is compared with the reference encoded the way the image was:
clamped to [0, 1], sRGB-encoded and rounded to 8 bits exactly as adsref's PNG writer does
(:func:`adsref.materials.colors.to_srgb8`), then decoded as the image was (:func:`~adsref.materials.colors.decode8`).
adsref's own PNG of the scene then matches it exactly.  Another renderer rounds its own float image, which
differs from adsref's by ``a - b``; two roundings to nearest of ``a`` and ``b`` differ by at most one code more
than ``a`` and ``b`` do (``|round(x) - round(y)| <= |x - y| + 1`` in code units), so, to first order, by one
code step of the reference at each pixel and channel.  The default tolerances of an 8-bit image are therefore the
float ones widened by what that step costs: the reference's codes each moved one step (up, and down at 255,
where the linear step is largest: ``1 - decode(254/255) = 0.0089`` at the top of the curve, ``1 / (255 * 12.92)
= 0.0003`` in the linear toe), measured with the check's own metric over the check's mask and combined by the
triangle inequality of each metric's norm:

- ``rmse``: ``tol + rmse(step)``; ``psnr``: the same bound on the RMSE, ``20 log10(peak / (peak 10^(-tol/20)
  + rmse(step)))`` with ``peak`` the encoded reference's maximum;
- ``relmse``: ``(sqrt(tol) + sqrt(relmse(step)))^2`` (its square root is a weighted RMS norm);
- ``cie2000``, ``flip``: ``tol + metric(step)`` (neither is a norm; an allowance to first order).

A JPEG adds its own coding error.  Its allowance is measured the same way: the encoded reference saved as JPEG
with the image's own quantization tables and chroma subsampling (so the quality setting need not be guessed),
decoded, and compared with the encoded reference; it is added like the step.  Float images (EXR, NPY) are
compared with the reference as rendered, with the float defaults.  An explicit ``tol`` is used as given.

``CHECK_METRICS`` maps each metric name to its key in :mod:`adsref.report.metrics`, its default tolerance
(float images) and whether higher is better; ``MASKS`` and ``CONVENTIONS`` are the ``mask`` and ``convention``
choices.  :func:`write_check_report`'s ``metrics.json`` follows the ``check-metrics`` schema
(:mod:`adsref.schemas`).
"""

from __future__ import annotations

__all__ = ["CHECK_METRICS", "CONVENTIONS", "MASKS", "CheckResult", "EngineImage", "check_image", "encode_like",
           "load_engine_image", "radiance_scene", "read_engine_image", "worst_box", "worst_region", "write_check_report"]

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from adsref.errors import SceneError
from adsref.files import atomic_path
from adsref.report import metrics as M

IMAGE_SUFFIXES = (".exr", ".png", ".jpg", ".jpeg", ".npy")
# check's metric names -> adsref.report.metrics keys, their default tolerances (float images), and whether higher is
# better; an 8-bit image's defaults are these widened by its quantization (the module's docstring)
CHECK_METRICS = {"rmse": ("rmse", 0.01, False), "relmse": ("relmse", 0.01, False), "psnr": ("psnr", 30.0, True),
                 "flip": ("flip_mean", 0.05, False), "cie2000": ("cie2000_mean", 1.0, False)}
MASKS = ("covered", "interior", "all")
CONVENTIONS = ("ads", "radiance")
# how the image was stored (the key of EngineImage.encoding) -> its name in check's output
ENCODINGS = {"float": "linear float", "srgb8": "8-bit sRGB", "jpeg": "8-bit sRGB JPEG"}
_ENCODED = ("clamped to [0, 1], sRGB-encoded (IEC 61966-2-1) and rounded to 8 bits as adsref's PNG writer does, "
            "decoded as the image was")


@dataclass
class EngineImage:
    """An image as read: linear float64 ``rgb`` (H, W, 3), its ``encoding`` (a key of :data:`ENCODINGS`) and, for a
    JPEG, the file's ``quantization`` tables and chroma ``subsampling`` (PIL's codes), to encode the reference
    the same way for the JPEG allowance."""

    rgb: np.ndarray
    encoding: str = "float"
    quantization: dict | None = None
    subsampling: int = -1


@dataclass
class CheckResult:
    """The outcome: ``passed``, the metric's ``value`` against ``tol``, the relative-error quantiles asked for,
    the worst region (``worst`` as text, ``worst_box`` as ``(row0, row1, col0, col1)``, inclusive), the images
    compared (linear, float64; ``reference`` encoded as the image was) and ``reference_note``, the line saying how."""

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
    encoding: str = "float"
    reference_note: str = ""
    worst_box: tuple | None = None

    def summary(self) -> str:
        """One line per criterion, then how the reference was encoded, then where the worst region is."""
        rel = "<" if CHECK_METRICS[self.metric][2] else ">"
        ok = "within" if self.passed else "OUTSIDE"
        value = "undefined" if self.value is None else f"{self.value:.6g}"
        lines = [f"{ok} tolerance: {self.metric} = {value} (tolerance {self.tol:.6g}; fails when {rel} it)"]
        for k, v in self.quantiles.items():
            lines.append(f"relative error {k} = {v:.4g} (limit {self.limits[k]:g})")
        if self.reference_note:
            lines.append(self.reference_note)
        lines.append(self.worst)
        return "\n".join(lines)


def load_engine_image(path: str | Path) -> EngineImage:
    """An engine's image file as an :class:`EngineImage`; a bad file is a :class:`SceneError` (exit 2)."""
    from adsref.materials.colors import decode8

    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in IMAGE_SUFFIXES:
        raise SceneError(str(path), "IMAGE", f"expected an image ending in {', '.join(IMAGE_SUFFIXES)}")
    if not path.is_file():
        raise SceneError(str(path), "IMAGE", "image file not found")
    quant, sampling = None, -1
    try:
        if suffix in (".png", ".jpg", ".jpeg"):
            from PIL import Image, JpegImagePlugin

            with Image.open(path) as im:
                if im.format == "JPEG":
                    quant, sampling = dict(im.quantization or {}), JpegImagePlugin.get_sampling(im)
                codes = np.asarray(im.convert("RGB"))
            encoding = "jpeg" if quant else "srgb8"
        else:
            from adsref.report.images import read_image

            codes = np.load(path) if suffix == ".npy" else read_image(path)
            encoding = "srgb8" if codes.dtype == np.uint8 else "float"
    except Exception as exc:  # PIL, OpenEXR and numpy raise many types for unreadable files
        raise SceneError(str(path), "IMAGE", f"cannot read image: {type(exc).__name__}: {exc}") from None
    if codes.ndim != 3 or codes.shape[2] < 3:
        raise SceneError(str(path), "IMAGE", f"expected an (H, W, 3) image, got shape {codes.shape}")
    if encoding == "float" and not np.issubdtype(codes.dtype, np.floating):
        raise SceneError(str(path), "IMAGE", f"expected float or uint8 values, got {codes.dtype}")
    codes = codes[..., :3]
    rgb = decode8(codes) if encoding != "float" else codes.astype(np.float64)
    return EngineImage(rgb=rgb, encoding=encoding, quantization=quant, subsampling=sampling)


def read_engine_image(path: str | Path) -> np.ndarray:
    """An engine's image as linear float64 (H, W, 3) (:func:`load_engine_image`'s ``rgb``)."""
    return load_engine_image(path).rgb


def encode_like(reference: np.ndarray, encoding: str) -> np.ndarray:
    """The reference as an image stored with ``encoding`` would be read back: as is for ``float``; for ``srgb8``
    and ``jpeg`` clamped, sRGB-encoded, rounded to 8 bits and decoded.  The encoding is adsref's PNG writer's
    (:func:`adsref.report.images.write_image`), float32 arithmetic included: in float64 a value within float32's
    rounding of a code boundary can round to the other code."""
    from adsref.materials.colors import decode8, to_srgb8

    return reference if encoding == "float" else decode8(to_srgb8(np.asarray(reference, dtype=np.float32)))


def _one_code_step(reference8: np.ndarray) -> np.ndarray:
    """The 8-bit reference with every code moved one step: up, and down at 255 (where the step is largest)."""
    from adsref.materials.colors import decode8, to_srgb8

    codes = to_srgb8(reference8).astype(np.int16)
    return decode8(np.where(codes < 255, codes + 1, codes - 1))


def _jpeg_like(reference8: np.ndarray, engine: EngineImage) -> np.ndarray:
    """The 8-bit reference saved as JPEG with the image's quantization tables and subsampling, decoded."""
    import io

    from PIL import Image

    from adsref.materials.colors import decode8, to_srgb8

    buf = io.BytesIO()
    extra = {"subsampling": engine.subsampling} if engine.subsampling >= 0 else {}
    Image.fromarray(to_srgb8(reference8)).save(buf, format="JPEG", qtables=engine.quantization, **extra)
    buf.seek(0)
    with Image.open(buf) as im:
        return decode8(np.asarray(im.convert("RGB")))


def _widen(metric: str, tol: float, extra: list[float], ref: np.ndarray, region: np.ndarray) -> float:
    """The float tolerance ``tol`` widened by the allowances ``extra`` (each the metric of one encoding error
    against the encoded reference), by the triangle inequality of the metric's norm (the module's docstring)."""
    if metric == "relmse":
        return (math.sqrt(tol) + sum(math.sqrt(e) for e in extra)) ** 2
    if metric == "psnr":
        peak = float(np.max(ref[region]))
        if peak <= 0:                           # psnr is undefined on a black reference: nothing to widen
            return tol
        return 20.0 * math.log10(peak / (peak * 10.0 ** (-tol / 20.0) + sum(extra)))
    return tol + sum(extra)


def _allowance(metric: str, encoded: np.ndarray, ref: np.ndarray, region: np.ndarray) -> float:
    """What the encoding error ``encoded - ref`` costs under ``metric`` (for psnr: its RMSE)."""
    value = _metric("rmse" if metric == "psnr" else metric, encoded, ref, region)
    return 0.0 if value is None else value


def worst_box(image: np.ndarray, reference: np.ndarray, mask: np.ndarray):
    """The block (1/8 of the smaller side, at least 4 pixels) with the largest mean ``max_c |x_c - y_c|`` (the
    largest channel, as the heat map and ``max_abs``) over the mask: ``((row0, row1, col0, col1), mean, (i, j))``,
    rows and columns inclusive, ``(i, j)`` the block's worst pixel."""
    H, W = mask.shape
    b = max(4, min(H, W) // 8)
    err = np.where(mask, np.abs(image - reference).max(-1), 0.0)
    ph, pw = -H % b, -W % b
    e = np.pad(err, ((0, ph), (0, pw)))
    n = np.pad(mask, ((0, ph), (0, pw))).reshape(e.shape[0] // b, b, e.shape[1] // b, b).sum((1, 3))
    mean = e.reshape(n.shape[0], b, n.shape[1], b).sum((1, 3)) / np.maximum(n, 1)
    bi, bj = np.unravel_index(int(np.argmax(mean)), mean.shape)
    r0, c0 = bi * b, bj * b
    block = err[r0:r0 + b, c0:c0 + b]
    i, j = np.unravel_index(int(np.argmax(block)), block.shape)
    return (r0, min(r0 + b, H) - 1, c0, min(c0 + b, W) - 1), float(mean[bi, bj]), (int(i + r0), int(j + c0))


def worst_region(image: np.ndarray, reference: np.ndarray, mask: np.ndarray) -> str:
    """:func:`worst_box` as one line, with the worst pixel's values in both images."""
    (r0, r1, c0, c1), mean, (i, j) = worst_box(image, reference, mask)
    # the options given, not the process-wide ones (importing colour-science sets legacy="1.13": a sign space)
    fmt = lambda v: np.array2string(v, precision=5, sign="-", floatmode="maxprec", legacy=False)  # noqa: E731
    return (f"worst region: rows {r0}-{r1}, cols {c0}-{c1} (mean |diff|, largest channel, {mean:.4g}); worst "
            f"pixel there (row {i}, col {j}): image {fmt(image[i, j])}, reference {fmt(reference[i, j])}")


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


def radiance_scene(scene):
    """``scene`` as a physically based engine's diffuse-only render sees it: ambient ``(0, 0, 0)``, every material's
    specular colour ``(0, 0, 0)`` and no vertex colours standing for it; the lights, cameras and ``kd`` as they are.
    Its ADS render divided by pi is the engine's radiance ``L = kd/pi E`` (three.js ``BRDF_Lambert``, Filament
    ``Fd_Lambert``, glTF-Sample-Renderer ``BRDF_lambertian``)."""
    import dataclasses

    def matte(obj):
        m = obj.material
        kept = tuple(v for v in m.vertex_colors if v != "specular")
        return dataclasses.replace(obj, material=dataclasses.replace(m, specular=(0.0, 0.0, 0.0), vertex_colors=kept))

    return dataclasses.replace(scene, ambient=(0.0, 0.0, 0.0), objects=tuple(matte(o) for o in scene.objects))


def check_image(image, scene, *, metric: str = "rmse", tol: float | None = None, median: float | None = None,
                p99: float | None = None, mask: str = "covered", convention: str = "ads",
                source: str = "IMAGE") -> CheckResult:
    """Compare ``image`` with adsref's reference of ``scene``: a path, an :class:`EngineImage`, a linear float
    (H, W, 3) array or a uint8 one (8-bit sRGB codes).  An 8-bit image is compared with the reference encoded
    the same way, and a default tolerance is widened by its quantization (and JPEG coding): the module's
    docstring."""
    from adsref.pipeline.render import render

    if metric not in CHECK_METRICS:
        raise SceneError(source, "--metric", f"expected one of {', '.join(CHECK_METRICS)}, got {metric!r}")
    if mask not in MASKS or convention not in CONVENTIONS:
        raise SceneError(source, "--mask" if mask not in MASKS else "--convention",
                         f"expected one of {', '.join(MASKS if mask not in MASKS else CONVENTIONS)}")
    engine, source = as_engine_image(image, source)
    image = np.asarray(engine.rgb, dtype=np.float64)[..., :3]
    rs = scene.render
    if image.shape[:2] != (rs.height, rs.width):
        raise SceneError(source, _key(source), f"size mismatch: the image is {image.shape[1]}x{image.shape[0]}, "
                                          f"the scene renders {rs.width}x{rs.height}")
    if not np.all(np.isfinite(image)):
        raise SceneError(source, _key(source), f"{int(np.count_nonzero(~np.isfinite(image)))} non-finite values")
    result = render(radiance_scene(scene) if convention == "radiance" else scene)
    ref = encode_like(result.rgb.astype(np.float64) / (math.pi if convention == "radiance" else 1.0),
                      engine.encoding)
    region = {"covered": result.mask, "interior": M.interior_mask(result),
              "all": np.ones(result.mask.shape, dtype=bool)}[mask]
    note = ("reference: as rendered, linear float (the image is float: not clamped, not quantized)"
            if engine.encoding == "float" else f"reference: encoded as the image ({ENCODINGS[engine.encoding]}): "
            f"{_ENCODED}")
    return judge(engine, image, ref, region, metric=metric, tol=tol, median=median, p99=p99, note=note)


def judge(engine: EngineImage, image: np.ndarray, ref: np.ndarray, region: np.ndarray, *, metric: str,
          tol: float | None, median: float | None, p99: float | None, note: str) -> CheckResult:
    """The verdict on ``image`` (linear float64, read as ``engine`` says) against the reference ``ref`` (already
    encoded as the image was) over ``region``: the metric, the tolerance (a default one widened for an 8-bit
    image, the module's docstring), the quantiles and the worst region; ``note`` says what the reference is."""
    _, default_tol, higher = CHECK_METRICS[metric]
    if tol is not None:
        tol = float(tol)
        note += "; tolerance as given"
    elif engine.encoding == "float" or not region.any():
        tol = default_tol
    else:
        extra = [_allowance(metric, _one_code_step(ref), ref, region)]
        why = f"one 8-bit code step ({'rmse ' if metric == 'psnr' else ''}{extra[0]:.3g})"
        if engine.encoding == "jpeg":
            try:
                extra.append(_allowance(metric, _jpeg_like(ref, engine), ref, region))
                why += f" and JPEG coding with the image's own tables ({extra[1]:.3g})"
            except Exception as exc:  # tables PIL cannot write back: no JPEG allowance, said so
                why += f"; no JPEG allowance (its tables could not be reused: {type(exc).__name__})"
        tol = _widen(metric, default_tol, extra, ref, region)
        note += f"; default tolerance {default_tol:g} widened to {tol:.4g} by {why}"
    value = _metric(metric, image, ref, region)
    passed = value is not None and (value >= tol if higher else value <= tol)
    limits = {k: v for k, v in (("median", median), ("p99", p99)) if v is not None}
    rel = M.relative_error(image, ref)[region]
    quantiles = {}
    if limits and rel.size:
        quantiles = {"median": float(np.median(rel)), "p99": float(np.percentile(rel, 99))}
        quantiles = {k: quantiles[k] for k in limits}
        passed &= all(quantiles[k] <= limits[k] for k in limits)
    box = worst_box(image, ref, region)[0]
    return CheckResult(passed=bool(passed), metric=metric, value=value, tol=tol, quantiles=quantiles, limits=limits,
                       worst=worst_region(image, ref, region), image=image, reference=ref, mask=region,
                       encoding=engine.encoding, reference_note=note, worst_box=box)


def _key(source: str) -> str:
    """The key path of an image's error: ``IMAGE`` after a file's name; nothing after ``IMAGE`` itself (an array:
    ``IMAGE: expected ...``, not ``IMAGE: IMAGE: expected ...``)."""
    return "" if source == "IMAGE" else "IMAGE"


def as_engine_image(image, source: str = "IMAGE") -> tuple[EngineImage, str]:
    """``image`` (a path, an :class:`EngineImage`, a linear float (H, W, 3) array or a uint8 one of 8-bit sRGB
    codes) as an :class:`EngineImage`, with the name its errors use (the path, else ``source``)."""
    if isinstance(image, (str, Path)):
        return load_engine_image(image), str(image)
    if isinstance(image, EngineImage):
        return image, source
    from adsref.materials.colors import decode8

    arr = np.asarray(image)
    if arr.ndim != 3 or arr.shape[2] < 3:
        raise SceneError(source, _key(source), f"expected an (H, W, 3) image, got shape {arr.shape}")
    arr = arr[..., :3]
    if arr.dtype == np.uint8:
        return EngineImage(decode8(arr), "srgb8"), source
    return EngineImage(arr.astype(np.float64), "float"), source


def check_against_baseline(image, baseline: str | Path, *, metric: str = "rmse", tol: float | None = None,
                           median: float | None = None, p99: float | None = None, mask: str = "all",
                           source: str = "IMAGE") -> CheckResult:
    """Compare ``image`` (as :func:`check_image` takes it) with a stored image, the file ``baseline`` (EXR or NPY
    linear float, PNG or JPEG 8-bit sRGB), with check's metrics, tolerances and messages.  A stored image has no
    coverage, so every pixel counts: ``mask`` is ``all`` (``covered`` means the same here; ``interior`` needs a
    scene's object ids and is refused).  A float image is compared with an EXR baseline after rounding to float32,
    as the EXR stores it (so a baseline written from the same image matches exactly); an 8-bit image with a float
    baseline compares with the baseline encoded as the image was, and with an 8-bit one code for code (both
    decoded), a default tolerance widened by the quantization as in :func:`check_image`.  A float image against an
    8-bit baseline is refused: the image would have to be quantized to match."""
    if metric not in CHECK_METRICS:
        raise SceneError(source, "metric", f"expected one of {', '.join(CHECK_METRICS)}, got {metric!r}")
    if mask not in ("all", "covered"):
        raise SceneError(source, "mask", f"a baseline is an image without coverage: every pixel is compared "
                                         f"(mask 'all' or 'covered'), got {mask!r}")
    engine, source = as_engine_image(image, source)
    base = load_engine_image(baseline)
    name = Path(baseline).name
    img = np.asarray(engine.rgb, dtype=np.float64)
    if img.shape != base.rgb.shape:
        raise SceneError(source, _key(source), f"size mismatch: the image is {img.shape[1]}x{img.shape[0]}, the "
                                          f"baseline {name} is {base.rgb.shape[1]}x{base.rgb.shape[0]}")
    if not np.all(np.isfinite(img)):
        raise SceneError(source, _key(source), f"{int(np.count_nonzero(~np.isfinite(img)))} non-finite values")
    if engine.encoding == "float" and base.encoding != "float":
        raise SceneError(source, _key(source), f"the image is linear float but the baseline {name} is "
                                          f"{ENCODINGS[base.encoding]}; store a float baseline (EXR) for it")
    if engine.encoding == "float":
        if Path(baseline).suffix.lower() == ".exr":
            img = img.astype(np.float32).astype(np.float64)
            note = (f"reference: the baseline {name} (linear float32, as stored); the image rounded to float32 "
                    "as the baseline stores it")
        else:
            note = f"reference: the baseline {name} (linear float, as stored)"
        ref = base.rgb
    elif base.encoding == "float":
        ref = encode_like(base.rgb, engine.encoding)
        note = f"reference: the baseline {name} encoded as the image ({ENCODINGS[engine.encoding]}): {_ENCODED}"
    else:
        ref = base.rgb
        note = f"reference: the baseline {name} ({ENCODINGS[base.encoding]}), decoded as the image was"
    region = np.ones(img.shape[:2], dtype=bool)
    note += "; every pixel compared (a baseline has no coverage)"
    return judge(engine, img, ref, region, metric=metric, tol=tol, median=median, p99=p99, note=note)


def _replace_into(path: Path, write) -> None:
    """``write(tmp)`` through :func:`adsref.files.atomic_path` (a temporary name with the suffix, renamed in)."""
    with atomic_path(path) as tmp:
        write(tmp)


def write_check_report(res: CheckResult, out_dir: str | Path, title: str) -> Path:
    """The compare-style page: both images (one exposure, captioned), the difference heat map (the largest
    channel, as ``max_abs`` and the worst region), the FLIP map, the worst region boxed on all four with its
    coordinates stated, and the metrics table (the comparison report's style); ``metrics.json`` follows the
    ``check-metrics`` schema of :mod:`adsref.schemas`."""
    import html

    from PIL import Image

    from adsref.materials.colors import to_srgb8
    from adsref.report.html import REPORT_CSS, _fmt, _heatmap, _json_safe, difference_map
    from adsref.schemas import SCHEMA_VERSIONS

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    scale = 1.0 / max(float(np.percentile(np.concatenate([res.image.ravel(), res.reference.ravel()]), 99.5)), 1e-6)
    for name, img in (("image.png", res.image), ("reference.png", res.reference)):
        _replace_into(out / name, lambda p, im=img: Image.fromarray(to_srgb8(im * scale)).save(p, format="PNG"))
    box = res.worst_box or worst_box(res.image, res.reference, res.mask)[0]
    r0, r1, c0, c1 = box
    diff = np.where(res.mask, difference_map(res.image, res.reference), 0.0)
    _replace_into(out / "diff.png", lambda p: _heatmap(p, diff, "|image - reference|\nlargest channel",
                                                       "absolute difference", "inferno", box=box))
    fl = M.flip_map(res.image, res.reference)
    if fl is not None:
        _replace_into(out / "flip.png", lambda p: _heatmap(p, fl, "HDR-FLIP error map", "FLIP", "magma", vmax=1.0,
                                                           box=box))
    res.metrics = M.compute(res.image, res.reference, res.mask, with_flip=False)["covered"]
    if fl is not None and res.mask.any():          # the map above, not a second FLIP run
        res.metrics["flip_mean"] = float(np.mean(fl[res.mask]))
    data = {"schema_version": SCHEMA_VERSIONS["check-metrics"],
            "passed": res.passed, "metric": res.metric, "value": res.value, "tol": res.tol,
            "quantiles": res.quantiles, "limits": res.limits, "worst": res.worst, "metrics": res.metrics,
            "encoding": res.encoding, "reference_note": res.reference_note,
            "worst_box": {"rows": [r0, r1], "cols": [c0, c1]}}
    _replace_into(out / "metrics.json", lambda p: p.write_text(json.dumps(_json_safe(data), indent=2)))
    page = _check_page(res, title, scale, box, fl is not None, REPORT_CSS, _fmt, html.escape)
    _replace_into(out / "index.html", lambda p: p.write_text(page))
    return out / "index.html"


def _check_page(res: CheckResult, title: str, scale: float, box: tuple, flip: bool, css: str, fmt, esc) -> str:
    """check's HTML page (the text; :func:`write_check_report` writes it and its images)."""
    H, W = res.mask.shape
    r0, r1, c0, c1 = box
    zoom = max(1, 360 // W)                        # small images shown at an integer zoom, pixels kept sharp
    where = f"rows {r0}-{r1}, cols {c0}-{c1}"
    # the worst region outlined over an image: a box positioned in percent of the picture
    mark = (f"<span class=\"worst\" style=\"left: {100 * c0 / W:.3f}%; top: {100 * r0 / H:.3f}%; "
            f"width: {100 * (c1 - c0 + 1) / W:.3f}%; height: {100 * (r1 - r0 + 1) / H:.3f}%\"></span>")

    def picture(src, alt):
        return (f"<span class=\"frame\"><img src=\"{src}\" alt=\"{alt}\" width=\"{W * zoom}\" "
                f"height=\"{H * zoom}\">{mark}</span>")

    key = CHECK_METRICS[res.metric][0]
    higher = CHECK_METRICS[res.metric][2]
    rows = []
    for k in (*M.METRIC_NAMES, "nonfinite"):
        label = f"psnr [dB], peak = the reference's maximum ({fmt(res.metrics.get('psnr_peak'))})" if k == "psnr" else k
        checked = ""
        if k == key:
            checked = (f"{'pass' if res.passed else 'FAIL'}: tolerance {res.tol:.4g} "
                       f"({'at or above' if higher else 'at or below'})")
        cls = ' class="checked"' if k == key else ""
        rows.append(f"<tr{cls}><td>{esc(label)}</td>"
                    f"<td>{fmt(res.metrics.get(k))}</td><td>{checked}</td></tr>")
    mask_name = f"{int(res.mask.sum())} pixels of the check's mask"
    extra_css = (".frame { position: relative; display: inline-block; line-height: 0; }\n"
                 ".worst { position: absolute; box-sizing: border-box; border: 2px solid cyan; "
                 "outline: 1px solid #000; pointer-events: none; }\n"
                 "figure { max-width: 100%; } figcaption { max-width: 40em; margin-top: 0.3em; }\n"
                 ".row { margin-bottom: 1.5em; } tr.checked td { font-weight: bold; background: #fff8e0; }\n"
                 "pre { background: #f6f6f6; padding: 0.6em; white-space: pre-wrap; } th:first-child { text-align: left; }\n")
    return f"""<!doctype html>
<html lang="en"><head><meta charset="utf-8"><title>adsref check: {esc(title)}</title>
<style>
{css}{extra_css}</style></head><body>
<h1>adsref check: {'pass' if res.passed else 'FAIL'}</h1>
<p>Image <code>{esc(title)}</code> ({W} x {H}) against adsref's reference render of the scene.</p>
<pre>{esc(res.summary())}</pre>
<div class="row">
<figure>{picture("image.png", "the image checked")}<figcaption><b>The image</b> checked
(<code>{esc(title)}</code>, {esc(ENCODINGS[res.encoding])}, decoded to linear), shown as sRGB at exposure
x{scale:.3g}.</figcaption></figure>
<figure>{picture("reference.png", "adsref's reference")}<figcaption><b>adsref's reference</b> of the scene,
{'as rendered (linear float)' if res.encoding == 'float' else 'encoded as the image was (' + esc(ENCODINGS[res.encoding]) + ')'},
the same exposure.</figcaption></figure>
</div>
<p>The cyan box on each picture is the worst region: {where} (row 0 at the top, column 0 at the left), the block
with the largest mean difference in its largest channel.</p>
<div class="row">
<figure><img src="diff.png" alt="difference heat map"><figcaption>|image - reference| per pixel, the
<b>largest of the three channels</b> (as max_abs in the table and the worst region), over the check's mask;
box: the worst region, {where}.</figcaption></figure>
{'<figure><img src="flip.png" alt="FLIP error map"><figcaption>HDR-FLIP error map (0 to 1); box: the worst region, ' + where + '.</figcaption></figure>' if flip else ''}
</div>
<h2>Metrics</h2>
<table><tr><th>metric</th><th>value ({mask_name})</th><th>checked</th></tr>{''.join(rows)}</table>
<p><small>metrics.json holds these numbers.</small></p>
</body></html>
"""
