"""A sweep's fit mode: ``[harness] fit = [KEY, ...]`` makes each point an :func:`adsref.fit` against its Mitsuba
reference instead of a comparison at the point's own values.

The settings: ``fit`` (the key paths fitted at every point, as ``adsref fit --param`` takes them: fixed for the
sweep, since they name its columns), ``fit_metric`` (``"rmse"`` or ``"relmse"``) and ``fit_mask``
(``"covered"`` or ``"interior"``), the last two sweepable as ``harness.fit_metric`` / ``harness.fit_mask`` axes.
The Mitsuba reference is the one :mod:`adsref.sweep.plan` shares among points Mitsuba sees alike (the fitted
values start from the point's own, so an axis over a fitted key sweeps the fit's starting point).

A fit point's row has the usual columns with the fit's meaning: ``rmse`` ... ``flip_mean`` are the fitted scene's
metrics over the fit's mask (:attr:`adsref.fitting.run.FitResult.final`), ``adsref_s`` the whole fit's wall time
(the reference given), and after them :func:`columns`: the starting scene's metrics (``initial_*``), the fit's
settings, iterations, stopping reason and solver time, and per key ``fitted.KEY`` and ``stderr.KEY``.
"""

from __future__ import annotations

import socket
import time
from pathlib import Path
from time import perf_counter

import pyarrow as pa

from adsref.errors import SceneError
from adsref.scene.load import describe_value
from adsref.scene.model import Scene

FIT_SETTINGS = {"fit": None, "fit_metric": "rmse", "fit_mask": "covered"}   # (harness.fit has no default)
FIT_METRICS = ("rmse", "relmse")
FIT_MASKS = ("covered", "interior")
FITTED, STDERR, INITIAL = "fitted.", "stderr.", "initial_"


def check_setting(name: str, value, source: str, where: str):
    """``fit``: a non-empty array of distinct key-path strings (resolved against each point's scene by
    :func:`check_point`); ``fit_metric``, ``fit_mask``: one of their options."""
    from adsref.scene.keys import parse_key

    if name == "fit":
        if not isinstance(value, list) or not value or not all(isinstance(k, str) for k in value):
            raise SceneError(source, where, "expected a non-empty array of key paths to fit, such as "
                                            f"[\"lights[0].attenuation\"], got {describe_value(value)}")
        for key in value:
            if parse_key(key) is None:
                raise SceneError(source, where, f"not a key path (name.name[index]...), got \"{key}\"")
        if len(set(value)) < len(value):
            raise SceneError(source, where, "a key is named twice")
        return list(value)
    options = FIT_METRICS if name == "fit_metric" else FIT_MASKS
    if value not in options:
        raise SceneError(source, where, f"expected one of {', '.join(map(repr, options))}, got "
                                        f"{describe_value(value)}")
    return value


def check_point(sweep, values: tuple, scene: Scene, harness: dict) -> dict[str, int]:
    """Resolve the fitted keys against one point's scene (:func:`adsref.fitting.params.resolve_all`); a key the
    scene cannot fit is a SceneError naming the sweep file, ``harness.fit`` and the key, with the point's axes
    where the base scene would fit it.  Returns each key's size (1 or 3 numbers)."""
    from adsref.fitting.params import resolve_all

    keys = harness["fit"]
    try:
        if scene.render.shading == "none":
            raise SceneError("--param", "render.shading", "an unlit scene (shading = \"none\") has nothing to fit")
        params = resolve_all(scene, keys)
    except SceneError as exc:
        where = f"harness.fit ({exc.keypath})"
        axes = [f"axes[{a.index}] ({a.key} = {v!r})" for a, v in zip(sweep.axes, values) if not a.harness]
        if axes and _base_fits(sweep, keys):
            where += " at " + ", ".join(axes)
        raise SceneError(sweep.source, where, exc.message) from None
    return {p.key: p.size for p in params}


def _base_fits(sweep, keys) -> bool:
    import copy

    from adsref.fitting.params import resolve_all
    from adsref.scene.load import scene_from_dict

    try:   # the base scene as adsref.sweep.spec.point_scene builds a point's
        resolve_all(scene_from_dict(copy.deepcopy(sweep.scene), base_dir=sweep.scene_dir, source=sweep.scene_source),
                    keys)
    except SceneError:
        return False
    return True


def columns(sizes: dict[str, int]) -> list[tuple[str, pa.DataType]]:
    """A fit sweep's extra columns (after the metrics): ``initial_*`` per metric, ``fit_metric``, ``fit_mask``,
    ``fit_iterations``, ``fit_stop_reason``, ``fit_gradient``, ``fit_s``, then ``fitted.KEY`` and ``stderr.KEY``
    per key (float64, or list<float64> for a colour or the attenuation's three coefficients)."""
    from adsref.sweep.store import METRICS

    out = [(INITIAL + m, pa.float64()) for m in METRICS]
    out += [("fit_metric", pa.string()), ("fit_mask", pa.string()), ("fit_iterations", pa.int64()),
            ("fit_stop_reason", pa.string()), ("fit_gradient", pa.string()), ("fit_s", pa.float64())]
    for prefix in (FITTED, STDERR):
        out += [(prefix + k, pa.float64() if n == 1 else pa.list_(pa.float64())) for k, n in sizes.items()]
    return out


def _number(v):
    return None if v is None else float(v)


def fit_point(task, reference) -> dict:
    """:func:`adsref.fit` of the task's scene (``harness.fit`` keys, metric and mask) against ``reference`` (a
    MitsubaRender, or the path of a saved one): the row's values (the module docstring's columns)."""
    from adsref.fitting.run import fit
    from adsref.fitting.targets import rendered_target
    from adsref.harness.reference import load_reference
    from adsref.pipeline.memory import tune_allocator
    from adsref.sweep.store import METRICS

    t0 = perf_counter()
    tune_allocator()
    if isinstance(reference, (str, Path)):
        reference = load_reference(Path(reference))
    h = task.harness
    scene = task.load()
    res = fit(scene, h["fit"], rendered_target(reference), metric=h["fit_metric"], mask=h["fit_mask"])
    return {**{m: _number(res.final.get(m)) for m in METRICS},
            **{INITIAL + m: _number(res.initial.get(m)) for m in METRICS},
            "fit_metric": res.metric, "fit_mask": res.mask_name, "fit_iterations": int(res.iterations),
            "fit_stop_reason": res.stop_reason, "fit_gradient": res.gradient, "fit_s": float(res.seconds["fit"]),
            **{FITTED + k: v for k, v in res.params.items()}, **{STDERR + k: v for k, v in res.stderr.items()},
            "adsref_s": float(res.seconds["total"]), "mitsuba_s": float(reference.seconds), "adsref_backend": None,
            "variant": reference.variant, "host": socket.gethostname(), "worker_s": perf_counter() - t0,
            "finished": time.time()}


def fitted_scene(scene: Scene, keys, row) -> Scene:
    """``scene`` with a fit row's ``fitted.KEY`` values put in (the report's render of a fitted point)."""
    from adsref.fitting.params import resolve_all, with_values

    params = resolve_all(scene, keys)
    values = [row[FITTED + p.key] for p in params]
    return with_values(scene, params, [float(v) if p.size == 1 else tuple(float(c) for c in v)
                                       for p, v in zip(params, values)])
