"""The plan of a sweep, made before any work: every point validated, named and tied to its Mitsuba reference.

A point's id is a content hash of its resolved scene, its harness settings and
the adsref version (stable across runs and edits of the sweep file, so a rerun
finds what is done).  Its reference key
(:func:`adsref.harness.reference.reference_key`) is the same for every point
Mitsuba sees alike, so those points share one render.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field
from pathlib import Path

import adsref
from adsref.harness.reference import reference_key
from adsref.harness.variant import choose_variant
from adsref.errors import SceneError
from adsref.sweep.fits import check_point
from adsref.sweep.spec import Sweep, blame, point_values, resolve, validate_point


@dataclass(frozen=True)
class PlannedPoint:
    """One point: its id, its axis values (in axis order), its harness settings and its reference's key."""

    id: str
    values: tuple
    harness: dict
    reference: str


@dataclass
class Plan:
    """All points of a sweep and the Mitsuba renders they need (``references``: key -> the points using it)."""

    sweep: Sweep
    points: list[PlannedPoint]
    references: dict[str, list[int]] = field(default_factory=dict)
    fit: dict[str, int] = field(default_factory=dict)   # a fit sweep's keys and their sizes (1 or 3 numbers)

    def scene_dict(self, point: PlannedPoint) -> dict:
        return resolve(self.sweep, point.values)[0]


def point_id(scene: dict, harness: dict) -> str:
    """SHA-256 (first 16 hex digits) of the resolved scene dict, the harness settings and adsref's version."""
    blob = json.dumps({"scene": scene, "harness": harness, "adsref": adsref.__version__}, sort_keys=True, default=str)
    return hashlib.sha256(blob.encode()).hexdigest()[:16]


def make_plan(sweep: Sweep, progress=None) -> Plan:
    """Validate every point (a SceneError on the first bad one) and group the points by Mitsuba reference.

    ``harness.variant`` left unset resolves here to what ``compare()`` would pick (llvm_ad_rgb where LLVM 16+
    is found), so the reference key names the variant that will render it.  Points with the same id (an axis
    that does not change the scene) are kept once.  In a fit sweep every point's scene must fit the keys
    (:func:`adsref.sweep.fits.check_point`), each key the same size on all of them."""
    auto_variant = None
    fit: dict[str, int] = {}
    points: list[PlannedPoint] = []
    seen: set[str] = set()
    refs: dict[str, list[int]] = {}
    values = point_values(sweep)
    for n, vals in enumerate(values):
        data, harness, scene = validate_point(sweep, vals)
        if "fit" in harness:
            sizes = check_point(sweep, vals, scene, harness)
            fit = fit or sizes
            if sizes != fit:
                key = next(k for k in fit if sizes[k] != fit[k])
                raise SceneError(sweep.source, f"harness.fit ({key})", f"{fit[key]} numbers at the first point, "
                                                                      f"{sizes[key]} at {vals!r}: one column each")
        if harness["variant"] is None:
            auto_variant = auto_variant or choose_variant(None)[0]
            harness["variant"] = auto_variant
        pid = point_id(data, harness)
        if pid in seen:
            continue
        seen.add(pid)
        def key_of(scene, h=harness):
            return reference_key(scene, h["spp"], h["mode"], h["variant"], h["specular"])

        try:  # builds the geometry (once per distinct set of objects): a mesh file the loader cannot read
            key = key_of(scene)
        except SceneError as exc:
            raise blame(sweep, vals, exc, step=key_of) from None
        refs.setdefault(key, []).append(len(points))
        points.append(PlannedPoint(id=pid, values=vals, harness=harness, reference=key))
        if progress is not None and (n + 1) % 1000 == 0:
            progress(n + 1, len(values))
    return Plan(sweep=sweep, points=points, references=refs, fit=fit)


def reference_path(out: Path, key: str) -> Path:
    """Where the Mitsuba reference ``key`` is kept: ``DIR/references/KEY.npz`` (reused by later sweeps)."""
    return Path(out) / "references" / f"{key}.npz"
