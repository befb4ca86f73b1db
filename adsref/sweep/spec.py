"""Sweep files: the TOML format, its validation, and the points it describes.

A sweep file names a base scene, optional ``[harness]`` settings (``compare()``'s
``spp``, ``mode``, ``variant``, ``specular``) and ``[[axes]]``.  An axis has a
``key`` (a scene key path in the syntax of the loader's messages,
``objects[0].material.shininess``, or ``harness.NAME``) and ``values = [...]`` or
``range = {start, stop, num, log}``.  Points are the Cartesian product of the
axes; axes sharing ``zip = "label"`` step together; a top-level ``random = {n,
seed}`` draws ``n`` points instead (uniform, or log-uniform on log ranges; there
a range needs no ``num``, since its values are drawn, not listed).  ``[harness] fit = [KEY, ...]`` (with
``fit_metric``, ``fit_mask``) makes each point a fit of those keys instead (:mod:`adsref.sweep.fits`).

Everything is checked here, before anything renders: every point's scene goes
through the scene loader, and a problem is one :class:`~adsref.errors.SceneError`
naming the sweep file, ``axes[i]`` and the key path (with the loader's own
message where the scene is what is wrong).  A fault of the base scene itself (a
typo in an inline ``[scene]`` table, a mesh file it names that cannot be read)
is the base scene's error, naming its file and key path, not the axes'.
"""

from __future__ import annotations

import copy
import itertools
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from adsref.errors import SceneError
from adsref.scene.load import describe_value as _describe
from adsref.scene.load import load_scene, scene_from_dict
from adsref.scene.model import Scene
from adsref.scene.bundled import resolve_scene
from adsref.scene.keys import PathError as _PathError
from adsref.scene.keys import parse_key, set_key as _set  # noqa: F401  (parse_key re-exported)
from adsref.scene.gltf import GLTF_SUFFIXES
from adsref.sweep.fits import FIT_SETTINGS
from adsref.sweep.fits import check_setting as check_fit_setting

HARNESS_DEFAULTS = {"spp": 64, "mode": "per-light", "variant": None, "specular": True}   # compare()'s defaults
HARNESS_SETTINGS = (*HARNESS_DEFAULTS, *FIT_SETTINGS)
MODES = ("per-light", "joint")
VARIANTS = ("scalar_rgb", "llvm_ad_rgb")


@dataclass(frozen=True)
class Axis:
    """One ``[[axes]]`` entry: its key path (``tokens``: names and list indices) and its resolved values."""

    index: int
    key: str
    tokens: tuple
    values: tuple
    zip: str | None = None
    log: bool = False
    range: tuple | None = None    # (start, stop, integer) for random draws on a range axis
    # ``values`` of a range axis without ``num`` (a random sweep): its two ends, for the column's type

    @property
    def harness(self) -> bool:
        return self.tokens[0] == "harness"


@dataclass(frozen=True)
class Sweep:
    """A validated sweep file: the base scene as parsed TOML, the harness settings and the axes."""

    source: str
    scene: dict
    scene_dir: Path
    scene_source: str
    harness: dict
    axes: tuple[Axis, ...]
    random: tuple[int, int] | None = None
    title: str = ""


def load_sweep(path_or_dict: str | Path | dict, base_dir: str | Path | None = None) -> Sweep:
    """Read and validate a sweep file (or its parsed dict; ``scene`` is then relative to ``base_dir`` or the cwd).
    A bare name that is not a file is a bundled sweep (``load_sweep("showcase_time")``)."""
    if isinstance(path_or_dict, dict):
        data, source = path_or_dict, "<sweep>"
        here = Path(base_dir) if base_dir is not None else Path.cwd()
    else:
        from adsref.scene.bundled import resolve_sweep

        path = resolve_sweep(path_or_dict)
        source, here = str(path), path.parent
        if not path.is_file():
            raise SceneError(source, "", "sweep file not found")
        try:
            data = tomllib.loads(path.read_text(encoding="utf-8"))
        except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
            raise SceneError(source, "", f"invalid TOML: {exc}") from None
    return _parse(data, source, here)


def _parse(data: dict, source: str, here: Path) -> Sweep:
    def fail(key: str, msg: str):
        raise SceneError(source, key, msg)

    allowed = {"scene", "harness", "axes", "random", "title"}
    for key in data:
        if key not in allowed:
            fail(key, f"unknown key; expected one of: {', '.join(sorted(allowed))}")
    scene, scene_dir, scene_source = _base_scene(data.get("scene"), source, here)
    harness = dict(HARNESS_DEFAULTS)
    h = data.get("harness", {})
    if not isinstance(h, dict):
        fail("harness", f"expected a table, got {_describe(h)}")
    for key, value in h.items():
        harness[key] = check_harness(key, value, source, f"harness.{key}")
    if "fit" in harness:   # a fit sweep's settings (left out of every other sweep's harness, and so of its ids)
        harness = {**{k: v for k, v in FIT_SETTINGS.items() if k != "fit"}, **harness}
    elif any(k in FIT_SETTINGS for k in harness):
        k = next(k for k in harness if k in FIT_SETTINGS)
        fail(f"harness.{k}", "only with harness.fit (the key paths to fit at each point)")
    axes = data.get("axes")
    if not isinstance(axes, list) or not axes or not all(isinstance(a, dict) for a in axes):
        fail("axes", f"expected an array of tables ([[axes]]) with at least one axis, got {_describe(axes)}")
    rnd = data.get("random")
    parsed = tuple(_axis(a, i, source, random=rnd is not None) for i, a in enumerate(axes))
    seen: dict[str, int] = {}
    for ax in parsed:
        if ax.key in seen:
            fail(f"axes[{ax.index}].key", f"{ax.key} is already swept by axes[{seen[ax.key]}]")
        seen[ax.key] = ax.index
    for ax in parsed:
        if ax.harness and ax.tokens[1] in FIT_SETTINGS and "fit" not in harness:
            fail(f"axes[{ax.index}].key", f"{ax.key}: only with harness.fit (the key paths to fit at each point)")
    _check_zips(parsed, source, random=rnd is not None)
    if rnd is not None:
        rnd = _random(rnd, source)
    title = data.get("title", "")
    if not isinstance(title, str):
        fail("title", f"expected a string, got {_describe(title)}")
    return Sweep(source=source, scene=scene, scene_dir=scene_dir, scene_source=scene_source, harness=harness,
                 axes=parsed, random=rnd, title=title or Path(source).stem)


def _base_scene(value, source: str, here: Path) -> tuple[dict, Path, str]:
    """The base scene as a dict: ``scene = "file.toml"`` (relative to the sweep file) or an inline table."""
    if isinstance(value, dict):
        return value, here, f"{source} [scene]"
    if not isinstance(value, str):
        raise SceneError(source, "scene", f"expected a scene file name or a table, got {_describe(value)}")
    path = (here / value)
    if not path.is_file():
        try:   # a bundled scene's name ("showcase"), as every command takes one
            path = resolve_scene(value) if "/" not in value else path
        except SceneError:
            path = here / value
        if not path.is_file():
            raise SceneError(source, "scene", f"scene file not found: {here / value} (nor a bundled scene of that "
                                              "name: adsref scenes lists them)")
    load_scene(path)  # the base scene must be valid by itself: the loader's own message if not
    if path.suffix.lower() in GLTF_SUFFIXES:   # a glTF file: the TOML wrapper's form, whose keys the axes set
        return {"gltf": str(path.resolve())}, path.parent, str(path)
    with path.open("rb") as fh:
        return tomllib.load(fh), path.parent, str(path)


def check_harness(name: str, value, source: str, where: str):
    """A ``compare()`` setting: ``spp`` (integer >= 1), ``mode``, ``variant``, ``specular`` (boolean); or a fit
    sweep's ``fit``, ``fit_metric``, ``fit_mask`` (:func:`adsref.sweep.fits.check_setting`)."""
    if name in FIT_SETTINGS:
        return check_fit_setting(name, value, source, where)
    if name == "spp":
        if isinstance(value, bool) or not isinstance(value, int) or value < 1:
            raise SceneError(source, where, f"expected an integer >= 1, got {_describe(value)}")
        return value
    if name in ("mode", "variant"):
        options = MODES if name == "mode" else VARIANTS
        if value not in options:
            raise SceneError(source, where, f"expected one of {', '.join(map(repr, options))}, got {_describe(value)}")
        return value
    if name == "specular":
        if not isinstance(value, bool):
            raise SceneError(source, where, f"expected a boolean, got {_describe(value)}")
        return value
    raise SceneError(source, where, f"unknown harness setting; expected one of: {', '.join(HARNESS_SETTINGS)}")


def _axis(t: dict, i: int, source: str, random: bool = False) -> Axis:
    where = f"axes[{i}]"
    for key in t:
        if key not in {"key", "values", "range", "zip", "log"}:
            raise SceneError(source, f"{where}.{key}", "unknown key; expected one of: key, log, range, values, zip")
    key = t.get("key")
    if not isinstance(key, str):
        raise SceneError(source, f"{where}.key", f"expected a key path such as \"render.ssaa\", got {_describe(key)}")
    tokens = parse_key(key)
    if tokens is None:
        raise SceneError(source, f"{where}.key", f"not a key path (name.name[index]...), got \"{key}\"")
    if tokens[0] == "harness" and (len(tokens) != 2 or tokens[1] not in HARNESS_SETTINGS):
        raise SceneError(source, f"{where}.key", f"{key}: unknown harness setting; expected one of: "
                                                 f"{', '.join('harness.' + k for k in HARNESS_SETTINGS if k != 'fit')}")
    if tokens == ("harness", "fit"):
        raise SceneError(source, f"{where}.key", "harness.fit is one list for the whole sweep (its keys name the "
                                                 "results' columns): set it in [harness]")
    if ("values" in t) == ("range" in t):
        raise SceneError(source, where, "expected exactly one of 'values' or 'range'")
    log = t.get("log", False)
    if not isinstance(log, bool):
        raise SceneError(source, f"{where}.log", f"expected a boolean, got {_describe(log)}")
    rng = None
    if "values" in t:
        values = t["values"]
        if not isinstance(values, list) or not values:
            raise SceneError(source, f"{where}.values", f"expected a non-empty array, got {_describe(values)}")
        values = tuple(values)
    else:
        values, log, rng = _range(t["range"], f"{where}.range", source, random)
    z = t.get("zip")
    if z is not None and not isinstance(z, str):
        raise SceneError(source, f"{where}.zip", f"expected a label (a string), got {_describe(z)}")
    return Axis(index=i, key=key, tokens=tokens, values=values, zip=z, log=log, range=rng)


def _range(r, where: str, source: str, random: bool = False) -> tuple[tuple, bool, tuple]:
    """``{start, stop, num, log}``: ``num`` values from start to stop inclusive, evenly spaced (in log if ``log``).

    Integer ``start`` and ``stop`` give integers (rounded), for keys such as ``render.ssaa`` or ``harness.spp``.
    In a ``random`` sweep ``num`` may be left out: the points draw from ``[start, stop]`` (:func:`point_values`),
    and the values returned are the two ends (only their type is used: the results column's)."""
    if not isinstance(r, dict):
        raise SceneError(source, where, f"expected a table {{start, stop, num, log}}, got {_describe(r)}")
    for key in r:
        if key not in {"start", "stop", "num", "log"}:
            raise SceneError(source, f"{where}.{key}", "unknown key; expected one of: log, num, start, stop")
    for key in ("start", "stop"):
        v = r.get(key)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise SceneError(source, f"{where}.{key}", f"expected a finite number, got {_describe(v)}")
    num = r.get("num")
    if num is None and not random:
        raise SceneError(source, f"{where}.num", "missing: the number of values from start to stop (an integer "
                                                 ">= 1; only a random sweep draws without it)")
    if num is not None and (isinstance(num, bool) or not isinstance(num, int) or num < 1):
        raise SceneError(source, f"{where}.num", f"expected an integer >= 1, got {_describe(num)}")
    log = r.get("log", False)
    if not isinstance(log, bool):
        raise SceneError(source, f"{where}.log", f"expected a boolean, got {_describe(log)}")
    start, stop = r["start"], r["stop"]
    if log and (start <= 0 or stop <= 0):
        raise SceneError(source, where, f"a log range needs start and stop > 0, got {start} and {stop}")
    integer = isinstance(start, int) and isinstance(stop, int)
    if num is None:
        return (start, stop) if integer else (float(start), float(stop)), log, (start, stop, integer)
    vals = np.geomspace(start, stop, num) if log else np.linspace(start, stop, num)
    out = tuple(int(round(v)) for v in vals) if integer else tuple(float(v) for v in vals)
    if integer and len(set(out)) < len(out):
        raise SceneError(source, f"{where}.num", f"{num} integers from {start} to {stop} repeat after rounding: "
                                                 f"{list(out)}")
    return out, log, (start, stop, integer)


def _check_zips(axes: tuple[Axis, ...], source: str, random: bool = False) -> None:
    """Zipped axes have equal lengths; in a random sweep only ``values`` axes count (a range axis is drawn
    from its interval with its group's one draw, whatever its ``num``)."""
    first: dict[str, Axis] = {}
    for ax in axes:
        if ax.zip is None or (random and ax.range is not None):
            continue
        f = first.setdefault(ax.zip, ax)
        if len(ax.values) != len(f.values):
            raise SceneError(source, f"axes[{ax.index}].zip", f"zip \"{ax.zip}\": axes[{f.index}] ({f.key}) has "
                                                              f"{len(f.values)} values, axes[{ax.index}] ({ax.key}) "
                                                              f"has {len(ax.values)}")


def _random(r, source: str) -> tuple[int, int]:
    if not isinstance(r, dict):
        raise SceneError(source, "random", f"expected a table {{n, seed}}, got {_describe(r)}")
    for key in r:
        if key not in {"n", "seed"}:
            raise SceneError(source, f"random.{key}", "unknown key; expected one of: n, seed")
    n, seed = r.get("n"), r.get("seed", 0)
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise SceneError(source, "random.n", f"expected an integer >= 1, got {_describe(n)}")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise SceneError(source, "random.seed", f"expected an integer >= 0, got {_describe(seed)}")
    return n, seed


def _groups(sweep: Sweep) -> list[list[Axis]]:
    """Axes that step together: each unzipped axis alone, each zip label's axes as one group (in file order)."""
    groups: dict = {}
    for ax in sweep.axes:
        groups.setdefault(ax.zip if ax.zip is not None else ("axis", ax.index), []).append(ax)
    return list(groups.values())


def point_values(sweep: Sweep) -> list[tuple]:
    """The points: one tuple of values per point, in axis order.

    Grid: the product of the groups, the last axis fastest.  Random (``random = {n, seed}``): per group, one
    uniform draw ``u`` in [0, 1) per point (numpy ``default_rng(seed)``): a values axis takes value
    ``floor(u * len)``; a range axis ``start + u (stop - start)``, or ``start (stop/start)^u`` on a log range."""
    groups = _groups(sweep)
    if sweep.random is None:
        out = []
        for idx in itertools.product(*(range(len(g[0].values)) for g in groups)):
            vals = {}
            for g, k in zip(groups, idx):
                vals.update({ax.index: ax.values[k] for ax in g})
            out.append(tuple(vals[ax.index] for ax in sweep.axes))
        return out
    n, seed = sweep.random
    u = np.random.default_rng(seed).random((n, len(groups)))
    out = []
    for row in u:
        vals = {}
        for g, ug in zip(groups, row):
            vals.update({ax.index: _draw(ax, ug) for ax in g})
        out.append(tuple(vals[ax.index] for ax in sweep.axes))
    return out


def _draw(ax: Axis, u: float):
    if ax.range is None:
        return ax.values[min(int(u * len(ax.values)), len(ax.values) - 1)]
    start, stop, integer = ax.range
    v = start * (stop / start) ** u if ax.log else start + u * (stop - start)
    return int(round(v)) if integer else float(v)


def resolve(sweep: Sweep, values: tuple) -> tuple[dict, dict]:
    """A point's scene dict (the base scene with its axis values put in) and harness settings."""
    data = copy.deepcopy(sweep.scene)
    harness = dict(sweep.harness)
    for ax, v in zip(sweep.axes, values):
        if ax.harness:
            harness[ax.tokens[1]] = v
        else:
            _set(data, ax.tokens, v, sweep.scene_source)
    return data, harness


def point_scene(sweep: Sweep, data: dict) -> Scene:
    """The validated scene of a point's resolved dict (the scene loader, the boundary)."""
    return scene_from_dict(data, base_dir=sweep.scene_dir, source=sweep.scene_source)


def validate_point(sweep: Sweep, values: tuple) -> tuple[dict, dict, Scene]:
    """Resolve and validate one point; a problem is a SceneError naming the sweep file, ``axes[i]`` and the key."""
    for ax, v in zip(sweep.axes, values):
        if ax.harness:
            check_harness(ax.tokens[1], v, sweep.source, f"axes[{ax.index}] ({ax.key} = {_show(v)})")
    try:
        data, harness = resolve(sweep, values)
    except _PathError as exc:
        ax = next(a for a, v in zip(sweep.axes, values) if not a.harness and _fails(sweep, a, v))
        raise SceneError(sweep.source, f"axes[{ax.index}].key", f"{ax.key}: {exc}") from None
    try:
        scene = point_scene(sweep, data)
    except SceneError as exc:
        raise blame(sweep, values, exc) from None
    return data, harness, scene


def blame(sweep: Sweep, values: tuple, exc: SceneError, step=None) -> SceneError:
    """The scene loader's error for a point, prefixed with the sweep file and the axes (and values) to blame.

    The base scene is checked first: if it fails by itself with the same message (the scene loader, then
    ``step(scene)`` where given, the check that failed on the point), the fault is the base scene's, and its
    own error, naming its file and key path, is returned unchanged."""
    if _base_fails_alike(sweep, exc, step):
        return exc
    culprits = [(a, v) for a, v in zip(sweep.axes, values) if not a.harness and _blames(a, exc.keypath)]
    if not culprits:
        culprits = [(a, v) for a, v in zip(sweep.axes, values) if not a.harness]
    where = ", ".join(f"axes[{a.index}] ({a.key} = {_show(v)})" for a, v in culprits)
    return SceneError(sweep.source, where, str(exc))


def _base_fails_alike(sweep: Sweep, exc: SceneError, step) -> bool:
    try:
        scene = point_scene(sweep, copy.deepcopy(sweep.scene))
        if step is not None:
            step(scene)
    except SceneError as base:
        return str(base) == str(exc)
    return False


def _fails(sweep: Sweep, ax: Axis, v) -> bool:
    try:
        _set(copy.deepcopy(sweep.scene), ax.tokens, v, sweep.scene_source)
    except _PathError:
        return True
    return False


def _blames(ax: Axis, keypath: str) -> bool:
    """The loader's key path lies at or below the axis key (``lights[0].attenuation.radius`` blames
    ``lights[0].attenuation``), or the axis key below the loader's (a light's ``type`` changed)."""
    return keypath == ax.key or keypath.startswith(ax.key + ".") or keypath.startswith(ax.key + "[") or \
        ax.key.startswith(keypath + ".") or (keypath.rsplit(".", 1)[0] == ax.key.rsplit(".", 1)[0] and "." in keypath)


def _show(v) -> str:
    if isinstance(v, bool):
        return str(v).lower()
    if isinstance(v, str):
        return f'"{v}"'
    return repr(v)
