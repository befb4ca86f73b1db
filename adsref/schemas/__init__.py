"""JSON Schemas (draft 2020-12) of adsref's output files, shipped with the package.

- ``compare-metrics``: ``DIR/metrics.json`` of ``adsref compare`` (:meth:`adsref.comparison.Comparison.summary`);
- ``check-metrics``: ``DIR/metrics.json`` of ``adsref check IMAGE --scene SCENE --report DIR``;
- ``sweep-row``: one row of ``DIR/results.parquet`` of ``adsref sweep`` (its columns, with the table's version);
- ``sweep-plan``: ``DIR/plan.json`` of ``adsref sweep`` (the points in the plan's order);
- ``study-results``: ``DIR/results.json`` of ``adsref study NAME --out DIR``;
- ``engines``: ``DIR/engines.json`` of ``adsref engines SCENE --out DIR`` (:mod:`adsref.engines.report`);
- ``fit``: ``DIR/fit.json`` of ``adsref fit SCENE --param KEY --against TARGET --out DIR``
  (:mod:`adsref.fitting.outputs`).

Every file carries ``schema_version`` (an integer; the results table keeps it in its Arrow schema's metadata
under the key ``schema_version``).  It is raised when a file changes incompatibly (a key removed, renamed or
retyped, a value's meaning or unit changed); a key added is compatible and keeps the version.  The schemas
accept keys they do not describe, so a reader written against version N reads any later file of version N.

>>> import json
>>> from adsref import schemas
>>> schemas.SCHEMA_VERSIONS["compare-metrics"]
1
>>> schemas.validate("compare-metrics", json.load(open("out/metrics.json")))   # raises ValidationError if not
>>> schemas.validate_table("out/sweep")                     # every row of a sweep's results.parquet

:data:`NAMES` lists the schemas (each ships as ``adsref/schemas/NAME.schema.json``), :data:`SCHEMA_VERSIONS`
maps each to the version this adsref writes, and :data:`TABLE_METADATA_KEY` is the results table's metadata
key.  :func:`validate` needs the ``jsonschema`` package (``pip install jsonschema``); :func:`load` does not.
"""

from __future__ import annotations

__all__ = ["NAMES", "SCHEMA_VERSIONS", "TABLE_METADATA_KEY", "load", "row_as_json", "validate", "validate_table"]

import datetime
import json
import math
from functools import lru_cache
from importlib import resources

NAMES = ("compare-metrics", "check-metrics", "sweep-row", "sweep-plan", "study-results", "engines", "fit")
# the schema_version each writer puts in its file; each schema's "schema_version" property is this constant
SCHEMA_VERSIONS = {"compare-metrics": 1, "check-metrics": 1, "sweep-row": 1, "sweep-plan": 1, "study-results": 1,
                   "engines": 1, "fit": 1}
TABLE_METADATA_KEY = "schema_version"


@lru_cache(maxsize=None)
def _text(name: str) -> str:
    if name not in NAMES:
        raise ValueError(f"unknown schema {name!r}; the schemas: {', '.join(NAMES)}")
    return resources.files(__name__).joinpath(f"{name}.schema.json").read_text(encoding="utf-8")


def load(name: str) -> dict:
    """The JSON Schema ``name`` (one of :data:`NAMES`) as a dict (a fresh copy each call)."""
    return json.loads(_text(name))


def validate(name: str, data) -> None:
    """Validate ``data`` (a parsed JSON file, or one row of the results table: :func:`row_as_json`) against schema
    ``name``; raises ``jsonschema.ValidationError`` naming the first fault and its path, else returns None."""
    try:
        import jsonschema
    except ImportError:
        raise ImportError("adsref.schemas.validate needs the jsonschema package: pip install jsonschema") from None
    schema = load(name)
    jsonschema.Draft202012Validator(schema, format_checker=jsonschema.FormatChecker()).validate(data)


def _json_value(v):
    """A results-table cell as the JSON files write values: infinities as ``"inf"``/``"-inf"``, NaN as null, a
    timestamp as ISO 8601 text."""
    if isinstance(v, float) and not math.isfinite(v):
        return None if math.isnan(v) else ("inf" if v > 0 else "-inf")
    if isinstance(v, datetime.datetime):
        return v.isoformat()
    if isinstance(v, list):
        return [_json_value(x) for x in v]
    return v


def row_as_json(row: dict) -> dict:
    """One results-table row (``pyarrow.Table.to_pylist()``'s dict) in the JSON form the ``sweep-row`` schema
    describes (:func:`_json_value` per cell)."""
    return {k: _json_value(v) for k, v in row.items()}


def validate_table(path) -> int:
    """Validate a sweep's results table: ``path`` is the sweep's ``DIR``, its ``DIR/results.parquet`` or one
    Parquet file of it.  Every file's Arrow metadata must carry this version's ``schema_version``, its fixed
    columns the Arrow types the ``sweep-row`` schema names (``x-arrow-type``), and every row must validate.
    Returns the number of rows; raises ``jsonschema.ValidationError`` or ValueError on the first fault."""
    from pathlib import Path

    import pyarrow.parquet as pq

    path = Path(path)
    if path.is_dir() and (path / "results.parquet").is_dir():
        path = path / "results.parquet"
    files = sorted(p for p in path.glob("*.parquet") if not p.name.startswith((".", "_"))) if path.is_dir() \
        else [path]
    if not files:
        raise ValueError(f"{path}: no Parquet files")
    schema = load("sweep-row")
    want = str(SCHEMA_VERSIONS["sweep-row"]).encode()
    rows = 0
    for f in files:
        table = pq.read_table(f)
        meta = table.schema.metadata or {}
        got = meta.get(TABLE_METADATA_KEY.encode())
        if got != want:
            raise ValueError(f"{f}: Arrow metadata {TABLE_METADATA_KEY} is {got!r}, expected {want!r}")
        for field in table.schema:
            prop = schema["properties"].get(field.name)
            if prop is not None and prop["x-arrow-type"] != str(field.type):
                raise ValueError(f"{f}: column {field.name} is {field.type}, expected {prop['x-arrow-type']}")
        for row in table.to_pylist():
            validate("sweep-row", row_as_json({TABLE_METADATA_KEY: int(want)} | row))
            rows += 1
    return rows
