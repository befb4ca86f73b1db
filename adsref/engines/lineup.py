"""``adsref engines``: one scene in every real engine, each against adsref's reading of it and against physics.

For a scene (a glTF file, or a TOML scene exported to one: :func:`adsref.engines.scenefile.engine_file`):

- **physics**: the file's lights as the extension defines them, rendered by Mitsuba 3
  (:mod:`adsref.engines.physics`: inverse square, no range window, each spot's own cone; radiance);
- per engine, **its reading**: adsref's render of the same file read with ``lights = READINGS[engine]``
  (:data:`adsref.engines.READINGS`), diffuse only, divided by pi: what the engine's formulas give, the
  reference of ``adsref check --convention radiance`` (:func:`adsref.report.check.check_image` does the
  comparison, with ``--mask interior --median 0.01``: it passes when the engine is its reading);
- per engine that runs here, **its image** (:func:`adsref.engines.render_engine`, one browser for all the web
  engines), against its reading and against physics (after :func:`adsref.engines.physics.unit_scale`, Blender's
  683 lm/W undone).  An engine that cannot start, or fails, is a row with its reason.

Every comparison is over the **interior, unshadowed** pixels where Mitsuba's value is finite: covered and away
from silhouettes (the engines' rasterizers and anti-aliasing differ from adsref's at edges, which is not
lighting), lit by every light and not beside a shadow (the engines draw no shadows here, Mitsuba always traces
them: :func:`adsref.harness.mitsuba.shadowed_pixels`).  The metrics are :mod:`adsref.report.metrics`' (as
``adsref compare``'s), with the per-pixel relative error's median and 99th percentile over the lit pixels
(:func:`adsref.report.metrics.relative_error`, :func:`measure`) and ``power_ratio``, the sum of the image over
the sum of the reference (the light each puts on the scene).  Each reading is compared with physics too
(``reading_vs_physics``, without FLIP, which takes seconds per image): what the engine's formulas predict,
known without the engine.

Cycles against Mitsuba is the cross-check of the reference: two physically based renderers, Cycles with its
lights at radius 0 and direct light only, which should agree to their noise where the lights are the same (no
spot: Blender's spot blend is not the extension's ramp).
"""

from __future__ import annotations

__all__ = ["CHECK_MEDIAN", "LIT", "EngineRow", "Lineup", "cross_check", "measure", "parse_engines", "run_lineup"]

import time
from contextlib import nullcontext
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

from adsref.errors import SceneError


def plural(n: int, one: str) -> str:
    """``1 light``, ``2 lights``."""
    return f"{n} {one}{'' if n == 1 else 's'}"

CHECK_MEDIAN = 0.01            # item 2's criterion: median relative error on interior pixels
LIT = 1e-3                     # a pixel counts in the relative-error quantiles above this fraction of the brightest


@dataclass
class EngineRow:
    """One engine: its ``reading`` (``--lights``), ``unit_scale`` (to the extension's units); for an engine that
    rendered, ``version``, ``seconds``, ``encoding``, ``image`` (float64 radiance, its own units), ``vs_reading``,
    ``vs_physics`` and ``check`` (the :class:`~adsref.report.check.CheckResult`); else ``error``.  Always:
    ``reading_image`` (radiance, the reading's units) and ``reading_vs_physics``."""

    engine: str
    reading: str
    unit_scale: float = 1.0
    version: str | None = None
    seconds: float | None = None
    encoding: str | None = None
    error: str | None = None
    notes: tuple = ()
    image: np.ndarray | None = None
    reading_image: np.ndarray | None = None
    vs_reading: dict | None = None
    vs_physics: dict | None = None
    reading_vs_physics: dict | None = None
    check: object = None


@dataclass
class Lineup:
    """A finished run: the ``file`` rendered (:class:`~adsref.engines.scenefile.EngineFile`), the size, ``spp``
    (Mitsuba's) and ``engine_spp`` (the path-tracing engines'; None: each engine's default),
    the ``physics`` (:class:`~adsref.engines.physics.Physics`) and the ``scene`` it rendered (the file read as
    the extension, diffuse only), the comparison ``mask``, one :class:`EngineRow` per engine asked for,
    ``seconds`` per stage and ``notes``."""

    file: object
    width: int
    height: int
    spp: int
    engine_spp: int | None
    physics: object
    scene: object
    mask: np.ndarray
    rows: list[EngineRow]
    seconds: dict = field(default_factory=dict)
    notes: list = field(default_factory=list)

    def row(self, engine: str) -> EngineRow | None:
        return next((r for r in self.rows if r.engine == engine), None)


def parse_engines(text: str | None) -> tuple[str, ...]:
    """``--engines a,b`` as names of :data:`adsref.engines.ENGINE_NAMES` (all of them for None), in the order
    given, each once; an unknown name is a :class:`SceneError` naming the known ones."""
    from adsref.engines import ENGINE_NAMES

    if text is None:
        return ENGINE_NAMES
    names = [n.strip() for n in text.split(",") if n.strip()]
    bad = [n for n in names if n not in ENGINE_NAMES]
    if bad or not names:
        what = f"unknown engine {bad[0]!r}" if bad else "no engine named"
        raise SceneError(text, "--engines", f"{what}; expected a comma-separated list of {', '.join(ENGINE_NAMES)}")
    return tuple(dict.fromkeys(names))


def measure(test: np.ndarray, ref: np.ndarray, region: np.ndarray, valid: np.ndarray | None = None,
            with_flip: bool = True) -> dict:
    """``test`` against ``ref`` over ``region``: compare's metrics (:func:`adsref.report.metrics.compute`, its
    ``covered`` entry: here the region; FLIP only ``with_flip``, it takes seconds), the per-pixel relative
    error's median and 99th percentile over the region's lit pixels (the reference above :data:`LIT` of its
    largest value there: a dark pixel's relative error is 0 against 0 and would only dilute them), and
    ``power_ratio`` (sum of test over sum of ref)."""
    from adsref.report import metrics as M

    region = region & (valid if valid is not None else True)
    out = M.compute(test, ref, region, with_flip=with_flip)["covered"]
    level = ref.sum(-1)
    lit = region & (level > LIT * (float(level[region].max()) if region.any() else 0.0))
    rel = M.relative_error(test, ref)[lit]
    out["median_rel_error"] = float(np.median(rel)) if rel.size else None
    out["p99_rel_error"] = float(np.percentile(rel, 99)) if rel.size else None
    total = float(np.sum(ref[region]))
    out["power_ratio"] = float(np.sum(test[region])) / total if total > 0 else None
    return out


def _reading(file_path: Path, reading: str, width: int, height: int):
    """The scene read as ``reading`` (diffuse only, at the size) and its render in radiance (float64)."""
    import math

    from adsref.engines.scenefile import diffuse_scene
    from adsref.pipeline.render import render
    from adsref.scene.load import load_scene

    scene = diffuse_scene(load_scene(file_path, lights=reading), width, height)
    return scene, render(scene, layers=False).rgb.astype(np.float64) / math.pi


def _engine_image(row: EngineRow, file_path: Path, width: int, height: int, spp: int | None, session) -> None:
    """Render ``row.engine`` into ``row`` (image, version, seconds, encoding, notes) or set ``row.error``."""
    from adsref import engines as registry

    try:
        r = registry.render_engine(row.engine, str(file_path), width=width, height=height, spp=spp,
                                   session=session)
    except registry.EngineUnavailable as exc:
        row.error = f"unavailable: {exc.reason}"
        return
    except registry.EngineError as exc:
        row.error = f"failed: {exc.message}"
        return
    except Exception as exc:     # a browser's or Blender's own error type: the engine's row, not the run's crash
        row.error = f"failed: {type(exc).__name__}: {exc}"
        return
    rgb = np.asarray(r.rgb, dtype=np.float64)
    if rgb.shape != (height, width, 3) or not np.all(np.isfinite(rgb)):
        row.error = (f"failed: the engine gave an image of shape {rgb.shape} with "
                     f"{int(np.count_nonzero(~np.isfinite(rgb)))} non-finite values (expected ({height}, {width}, 3))")
        return
    row.image, row.version, row.seconds, row.encoding = rgb, r.version, float(r.seconds), r.encoding
    row.notes = tuple(r.notes)


def _judge(row: EngineRow, scene, physics, mask: np.ndarray) -> None:
    """The engine's image against its reading (``adsref check``'s verdict and metrics) and physics."""
    from adsref.report.check import EngineImage, check_image

    res = check_image(EngineImage(rgb=row.image, encoding=row.encoding or "float"), scene, metric="rmse",
                      median=CHECK_MEDIAN, mask="interior", convention="radiance", source=row.engine)
    row.check = res
    row.vs_reading = measure(res.image, res.reference, mask, physics.finite)
    row.vs_reading |= {"passed": res.passed, "criterion": f"median relative error <= {CHECK_MEDIAN:g} and rmse <= "
                       f"{res.tol:g} on interior pixels (adsref check --lights {row.reading} --convention radiance "
                       f"--mask interior --median {CHECK_MEDIAN:g}, on the scene diffuse only)",
                       "reference_note": res.reference_note}
    row.vs_physics = measure(row.image * row.unit_scale, physics.rgb, mask, physics.finite)


def run_lineup(scene, out: str | Path, engines=None, *, width: int | None = None, height: int | None = None,
               spp: int = 64, engine_spp: int | None = None, variant: str | None = None,
               progress: Callable[[str], None] | None = None, session=None) -> Lineup:
    """Render ``scene`` in ``engines`` (names; default every one), their readings and physics; ``out`` is the
    report directory (checked first, :func:`adsref.files.check_output_dir`; the scene's file is written there
    when one is made).  ``spp``: Mitsuba's samples per pixel; ``engine_spp``: Cycles' and EEVEE's (None: their
    defaults, :mod:`adsref.engines`).  ``session``:
    an open :func:`adsref.engines.session` to render in (one browser for several line-ups), else one is opened
    for this run."""
    from adsref import engines as registry
    from adsref.engines.physics import physics_scene, render_physics, unit_scale
    from adsref.engines.scenefile import engine_file
    from adsref.files import check_output_dir
    from adsref.harness.mitsuba import shadowed_pixels
    from adsref.pipeline.render import render
    from adsref.report.metrics import interior_mask

    say = progress or (lambda msg: None)
    if isinstance(engines, str):                  # "threejs,babylon", as the command line gives it
        engines = engines.split(",")
    registry.check_size(width or 1, height or 1, str(scene))   # before Mitsuba and the readings run
    names = parse_engines(",".join(engines)) if engines is not None else registry.ENGINE_NAMES
    t0 = time.perf_counter()
    ef = engine_file(scene, check_output_dir(out))
    phys_scene = physics_scene(ef.path, width, height)
    w, h = phys_scene.render.width, phys_scene.render.height
    say(f"physics: Mitsuba, {plural(len(phys_scene.lights), 'light')} one per pass, {spp} spp")
    physics = render_physics(phys_scene, spp=spp, variant=variant)
    mask = interior_mask(render(phys_scene, layers=False))
    shadowed = shadowed_pixels(phys_scene)
    if shadowed is not None:      # and the pixels beside a shadow: Mitsuba's box filter reaches into it
        shadowed = _dilate(shadowed)
    notes = list(ef.notes) + list(physics.notes)
    if shadowed is None:
        notes.append("shadows: the scene was too large to find its shadowed pixels; they are compared too")
    elif shadowed.any():
        mask &= ~shadowed
        notes.append(f"shadows: the {int(shadowed.sum())} pixels in or beside a shadow are left out (the engines "
                     "draw no shadows here; Mitsuba traces them)")
    seconds = {"setup_and_physics": time.perf_counter() - t0}
    rows, readings = [], {}
    with (nullcontext(session) if session is not None else registry.session()) as sess:
        for k, name in enumerate(names, 1):
            reading = registry.READINGS[name]
            if reading not in readings:
                readings[reading] = _reading(ef.path, reading, w, h)
            rscene, rimg = readings[reading]
            row = EngineRow(engine=name, reading=reading, unit_scale=unit_scale(rscene, phys_scene))
            row.reading_image = rimg
            row.reading_vs_physics = measure(rimg * row.unit_scale, physics.rgb, mask, physics.finite,
                                             with_flip=False)
            _engine_image(row, ef.path, w, h, engine_spp, sess)
            if row.error is None:
                _judge(row, rscene, physics, mask)
            say(progress_line(row, k, len(names)))
            rows.append(row)
    seconds["total"] = time.perf_counter() - t0
    return Lineup(file=ef, width=w, height=h, spp=spp, engine_spp=engine_spp, physics=physics, scene=phys_scene, mask=mask, rows=rows,
                  seconds=seconds, notes=notes)


def _dilate(mask: np.ndarray) -> np.ndarray:
    """``mask`` grown by one pixel (its 8 neighbours)."""
    pad = np.pad(mask, 1)
    H, W = mask.shape
    return np.any([pad[1 + i:1 + i + H, 1 + j:1 + j + W] for i in (-1, 0, 1) for j in (-1, 0, 1)], axis=0)


def _g(v, fmt: str = ".3g") -> str:
    """A number as the progress lines print it; ``n/a`` for an undefined one (None: no lit pixel, black)."""
    return "n/a" if v is None else format(v, fmt)


def progress_line(row: EngineRow, k: int, n: int) -> str:
    """The line printed as engine ``k`` of ``n`` finishes."""
    head = f"engine {k}/{n} {row.engine}"
    pred = row.reading_vs_physics
    predicted = (f"its reading ({row.reading}) against physics: median relative error "
                 f"{_g(pred['median_rel_error'])}, light {_g(pred['power_ratio'], '.3f')} x physics" if pred else "")
    if row.error is not None:
        return f"{head}: {row.error}" + (f"; {predicted}" if predicted else "")
    vr, vp = row.vs_reading, row.vs_physics
    return (f"{head} {row.version}: {row.seconds:.2f} s; against its reading ({row.reading}): median relative "
            f"error {_g(vr['median_rel_error'])} ({'pass' if vr['passed'] else 'FAIL'}); against physics: median "
            f"{_g(vp['median_rel_error'])}, light {_g(vp['power_ratio'], '.3f')} x physics")


def cross_check(lineup: Lineup) -> dict:
    """Cycles against Mitsuba (the reference's cross-check): the figure and the line the report prints."""
    from adsref.lights.types import cone

    row = lineup.row("cycles")
    if row is None:
        return {"engine": "cycles", "median_rel_error": None, "line": "Cycles was not asked for: no cross-check "
                "of the reference by a second physically based renderer"}
    if row.error is not None:
        return {"engine": "cycles", "median_rel_error": None,
                "line": f"Cycles did not run ({row.error}): no cross-check of the reference"}
    spots = any(cone(light) for light in lineup.scene.lights)
    vp = row.vs_physics
    spp = "its default spp" if lineup.engine_spp is None else f"{lineup.engine_spp} spp"
    line = (f"Cross-check of the reference: Cycles ({row.version}, {spp}, direct light only) against "
            f"Mitsuba ({lineup.physics.variant}, one light per pass), two physically based renderers: median "
            f"relative error {_g(vp['median_rel_error'])} on interior, unshadowed pixels, light "
            f"{_g(vp['power_ratio'], '.4f')} x Mitsuba's")
    if spots:
        line += ("; the scene has spot lights, whose cones differ (Blender's blend is not the extension's ramp), "
                 "so the figure includes that difference")
    return {"engine": "cycles", "median_rel_error": vp["median_rel_error"], "power_ratio": vp["power_ratio"],
            "rmse": vp["rmse"], "spots": spots, "line": line}
