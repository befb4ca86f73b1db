"""``adsref.fit``: the classic parameters of a scene that bring adsref's render closest to a target image.

A fit holds the visibility buffer fixed (:mod:`adsref.fitting.gbuffer`), evaluates the ADS model on it as a
function of the named parameters (:mod:`adsref.fitting.shading`, gradients by drjit's automatic
differentiation), and solves the bounded least-squares problem of the chosen metric (:mod:`adsref.fitting.solve`).
The answer is checked by rendering: the ``initial`` and ``final`` metrics are those of adsref's own renders of the
scene before and after, against the target, over the fit's mask.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from time import perf_counter
from typing import Callable

import numpy as np

from adsref.errors import SceneError
from adsref.fitting.gbuffer import capture
from adsref.fitting.params import MATERIAL_COLOURS, Param, resolve_all, split, with_values
from adsref.fitting.shading import ImageModel, RenderedImageModel
from adsref.fitting.solve import METRICS, Solution, solve
from adsref.fitting.targets import Target, check_fittable, for_target, image_target, mitsuba_target
from adsref.pipeline.render import RenderResult, render
from adsref.report import metrics as M
from adsref.scene.model import Scene

FIT_MASKS = ("covered", "interior")


@dataclass
class FitResult:
    """A fit's outcome: ``scene`` with the fitted values, ``params`` (key: value, a float or a list of 3),
    ``initial`` and ``final`` metrics (:func:`adsref.report.metrics.compute` over the mask, adsref's renders
    against the target), ``iterations`` (evaluations of the image), ``stop_reason``, ``stderr`` and
    ``correlation`` (per number: ``labels``), ``history`` (loss and values per evaluation), ``gradient`` (how the
    Jacobian was taken), the ``images`` (target, initial, final; linear (H, W, 3)) and ``mask``, ``seconds``
    (``reference``: the target's render, ``fit``: the solver, ``total``) and ``notes``."""

    scene: Scene
    params: dict
    initial: dict
    final: dict
    iterations: int
    stop_reason: str
    stderr: dict
    correlation: np.ndarray
    labels: list[str]
    history: list
    gradient: str
    metric: str
    mask_name: str
    target_label: str
    images: dict = field(default_factory=dict)
    mask: np.ndarray | None = None
    seconds: dict = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)
    keys: list[str] = field(default_factory=list)
    initial_params: dict = field(default_factory=dict)
    jacobians: int = 0


def fit(scene: Scene, params, target="mitsuba", *, metric: str = "rmse", mask: str = "covered", spp: int = 64,
        convention: str = "ads", variant: str | None = None, mode: str = "per-light",
        progress: Callable[[int, float], None] | None = None, say: Callable[[str], None] | None = None,
        max_evaluations: int | None = None, use_ad: bool | None = None, tolerance: float = 1e-8) -> FitResult:
    """Fit ``params`` (a key path or a list of them, as in sweeps: ``"lights[0].attenuation"``) of ``scene`` so that
    adsref's render matches ``target``: ``"mitsuba"`` (Mitsuba 3 renders the scene once, ``spp``, ``variant``,
    ``mode``), an image (a path or an (H, W, 3) array, read as ``adsref check`` reads it, in ``convention``), or a
    :class:`~adsref.fitting.targets.Target`.  ``metric``: ``"rmse"`` or ``"relmse"`` over ``mask`` (``"covered"``
    or ``"interior"``).  ``progress(evaluation, loss)`` follows the solver; it stops at ``max_evaluations`` or on
    ``tolerance`` (scipy's ``ftol``, ``xtol`` and ``gtol``).  An unknown or unfittable key is a
    :class:`~adsref.errors.SceneError`."""
    tell = say or (lambda msg: None)
    t_start = perf_counter()
    keys = [params] if isinstance(params, str) else list(params)
    if metric not in METRICS:
        raise SceneError(scene.source, "--metric", f"expected one of {', '.join(METRICS)}, got {metric!r}")
    if mask not in FIT_MASKS:
        raise SceneError(scene.source, "--mask", f"expected one of {', '.join(FIT_MASKS)}, got {mask!r}")
    ps = resolve_all(scene, keys)
    if scene.render.shading == "none":
        raise SceneError(scene.source, "render.shading", "an unlit scene (shading = \"none\") has nothing to fit")
    if isinstance(target, Target):
        tgt = target
    elif isinstance(target, str) and target == "mitsuba":
        tell("rendering the target: Mitsuba 3")
        tgt = mitsuba_target(scene, spp=spp, variant=variant, mode=mode, progress=tell)
    else:
        tgt = image_target(target, scene, convention)
    check_fittable(tgt, ps)
    model_scene = for_target(scene, tgt)
    first = render(model_scene)
    region = _region(first, tgt, mask)
    model, notes = _model(model_scene, ps, tgt, region, use_ad)
    want = tgt.rgb.reshape(-1, 3)[region]
    x0 = np.concatenate([np.asarray(p.initial, dtype=np.float64) for p in ps])
    tell(f"fitting {len(x0)} numbers on {len(region)} pixels ({model.gradient})")
    sol = solve(model, want, x0, ps, metric, max_evaluations, progress, tolerance)
    return _result(scene, tgt, ps, keys, sol, first, region, mask, metric, model, notes,
                   {"reference": tgt.seconds, "fit": sol.seconds, "total": perf_counter() - t_start})


def _region(first: RenderResult, tgt: Target, mask: str) -> np.ndarray:
    """The flat pixel indices the fit compares: covered (or interior) and valid in the target."""
    m = first.mask if mask == "covered" else M.interior_mask(first)
    return np.flatnonzero((m & tgt.valid).ravel())


def _model(scene: Scene, ps: tuple[Param, ...], tgt: Target, region: np.ndarray, use_ad):
    """The image model of the fit: on the visibility buffer (Phong), else by whole renders."""
    notes = list(tgt.notes)
    if scene.render.shading != "phong":
        notes.append(f"shading = {scene.render.shading!r} lights per triangle or per vertex: gradients by finite "
                     "differences of whole renders")
        return RenderedImageModel(scene, ps, tgt.parts, tgt.scale, region), notes
    gbuf = capture(scene)
    for p in ps:
        name = MATERIAL_COLOURS.get(p.field)
        if p.kind == "material" and (p.index, name) in gbuf.vertex_colours:
            raise SceneError(scene.source, p.key, "not fittable: the object's colour varies across its vertices "
                                                  "(vertex colours)")
    model = ImageModel(scene, gbuf, ps, tgt.parts, tgt.scale, region, use_ad)
    if not model.use_ad:
        notes.append("drjit's LLVM backend is not available: gradients by finite differences on numpy")
    return model, notes


def _result(scene, tgt, ps, keys, sol: Solution, first, region, mask, metric, model, notes, seconds) -> FitResult:
    values = split(ps, sol.x)
    fitted = with_values(scene, ps, values)
    final = render(for_target(fitted, tgt))
    region_mask = np.zeros(first.mask.size, dtype=bool)
    region_mask[region] = True
    region_mask = region_mask.reshape(first.mask.shape)
    images = {"target": tgt.rgb, "initial": _comparable(first, tgt), "final": _comparable(final, tgt)}
    initial_m = M.compute(images["initial"], tgt.rgb, region_mask)["covered"]
    final_m = M.compute(images["final"], tgt.rgb, region_mask)["covered"]
    labels = [lab for p in ps for lab in p.labels()]
    se = split(ps, sol.stderr)
    return FitResult(fitted, {p.key: _plain(v) for p, v in zip(ps, values)}, initial_m, final_m, sol.iterations,
                     sol.stop_reason, {p.key: _plain(v) for p, v in zip(ps, se)}, sol.correlation, labels,
                     sol.history, model.gradient, metric, mask, tgt.label, images, region_mask, seconds, notes,
                     keys, {p.key: _plain(p.initial if p.size == 3 else p.initial[0]) for p in ps}, sol.jacobians)


def _comparable(res: RenderResult, tgt: Target) -> np.ndarray:
    return sum(res.layers[p].astype(np.float64) for p in tgt.parts) * tgt.scale


def _plain(v):
    return [float(c) for c in v] if isinstance(v, (tuple, list)) else float(v)
