"""Sweep results on disk: a crash-safe Parquet directory dataset, ``DIR/results.parquet/``.

One file per finished point (``point-ID.parquet``, one row group), written under
a temporary name starting with ``.`` (one Arrow's dataset discovery ignores) and
renamed into place (:func:`adsref.files.atomic_path`, atomic on POSIX): ``pandas.read_parquet(DIR/results.parquet)``
works at any moment, also right after ``kill -9``, and never sees a half-written
file (a ``ParquetWriter`` killed before ``close()`` leaves no footer: apache/arrow
issue 3203; one row group per file: apache/arrow issue 42729).  A retried point
rewrites its own file, so there is one row per point.  Compaction merges the ok
rows into one ``part-*.parquet`` for fast reading of 10^5 points; error rows
stay as files of their own, so a rerun replaces them in place.  Rows of points a
later sweep file no longer has move to ``DIR/retired/`` (kept, and reused if
those points come back).

A file pyarrow cannot read (truncated by a full disk or a copy cut short), or
one without the ``point`` and ``status`` columns, is damaged: a sweep moves it to
``DIR/damaged/`` with a one-line warning on stderr and computes its points
again; :func:`load_results` leaves it out with the same warning.
"""

from __future__ import annotations

import errno
import hashlib
import json
import sys
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq

from adsref.errors import SceneError
from adsref.files import atomic_path, move_aside
from adsref.schemas import SCHEMA_VERSIONS, TABLE_METADATA_KEY

METRICS = ("rmse", "relmse", "max_abs", "psnr", "cie2000_mean", "flip_mean")   # over covered pixels
PROVENANCE = (("reference", pa.string()), ("variant", pa.string()), ("spp", pa.int64()), ("mode", pa.string()),
              ("adsref_backend", pa.string()),
              ("adsref_version", pa.string()), ("mitsuba_version", pa.string()), ("host", pa.string()),
              ("finished", pa.timestamp("us", tz="UTC")))
RESULTS = "results.parquet"
DAMAGED = "damaged"
# the table's format version, in every file's Arrow schema metadata (the sweep-row schema of adsref.schemas)
METADATA = {TABLE_METADATA_KEY: str(SCHEMA_VERSIONS["sweep-row"])}


def read_rows(path: Path) -> pa.Table:
    """A results file's rows; raises :class:`DamagedFile` if pyarrow cannot read it or it has no ``point`` and
    ``status`` columns (a file that is gone raises FileNotFoundError)."""
    try:
        table = pq.read_table(path)
    except FileNotFoundError:
        raise
    except OSError as exc:
        if isinstance(exc, PermissionError) or exc.errno in (errno.EACCES, errno.EPERM):
            # unreadable, not damaged: the file stays where it is (moving it aside would recompute its points)
            raise SceneError(str(path), "", "cannot read this results file: permission denied") from None
        raise DamagedFile(path, " ".join(str(exc).split())[:200] or type(exc).__name__) from None
    except pa.ArrowException as exc:
        raise DamagedFile(path, " ".join(str(exc).split())[:200] or type(exc).__name__) from None
    missing = [c for c in ("point", "status") if c not in table.column_names]
    if missing:
        raise DamagedFile(path, f"no {' or '.join(missing)} column")
    return table


class DamagedFile(Exception):
    """A results file that cannot be read as sweep rows (``path``, ``why``)."""

    def __init__(self, path, why: str):
        self.path, self.why = Path(path), why
        super().__init__(f"{path}: {why}")

    def __reduce__(self):
        return DamagedFile, (self.path, self.why)


def warn(message: str) -> None:
    """One warning line on stderr."""
    print(f"adsref: warning: {message}", file=sys.stderr, flush=True)


def axis_type(values) -> pa.DataType:
    """The column type of an axis: bool, int64, float64, string, list<float64> of numbers, else JSON text."""
    vals = list(values)
    if all(isinstance(v, bool) for v in vals):
        return pa.bool_()
    if all(isinstance(v, int) and not isinstance(v, bool) for v in vals):
        return pa.int64()
    if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in vals):
        return pa.float64()
    if all(isinstance(v, str) for v in vals):
        return pa.string()
    if all(isinstance(v, list) and all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in v)
           for v in vals):
        return pa.list_(pa.float64())
    return pa.large_string()   # tables or mixed kinds: the value as JSON text


def encode(value, kind: pa.DataType):
    """An axis value as stored in a column of type ``kind``."""
    if kind == pa.large_string():
        return json.dumps(value, sort_keys=True)
    if kind == pa.float64():
        return float(value)
    if kind == pa.list_(pa.float64()):
        return [float(x) for x in value]
    return value


def schema(axes, extra=()) -> pa.Schema:
    """``point``, one column per axis (named by its key), ``status``, ``error``, the metrics, the times, the
    ``extra`` columns (``(name, type)``: a fit sweep's, :func:`adsref.sweep.fits.columns`), provenance; the
    metadata's ``schema_version`` is the table's format version (:data:`METADATA`)."""
    fields = [pa.field("point", pa.string())]
    fields += [pa.field(ax.key, axis_type(ax.values)) for ax in axes]
    fields += [pa.field("status", pa.string()), pa.field("error", pa.string())]
    fields += [pa.field(m, pa.float64()) for m in METRICS]
    fields += [pa.field("adsref_s", pa.float64()), pa.field("mitsuba_s", pa.float64()),
               pa.field("mitsuba_cached", pa.bool_()), pa.field("worker_s", pa.float64())]
    fields += [pa.field(n, t) for n, t in extra]
    fields += [pa.field(n, t) for n, t in PROVENANCE]
    return pa.schema(fields, metadata=METADATA)


def same_schema(a: pa.Schema, b: pa.Schema) -> bool:
    """The same columns and the same format version (files written before the version was kept have none)."""
    version = TABLE_METADATA_KEY.encode()
    return a.equals(b) and (a.metadata or {}).get(version) == (b.metadata or {}).get(version)


def _version(table_schema: pa.Schema) -> int | None:
    """A results file's format version (None for files written before it was kept, or unreadable)."""
    raw = (table_schema.metadata or {}).get(TABLE_METADATA_KEY.encode())
    try:
        return int(raw) if raw is not None else None
    except ValueError:
        return None


def _write_atomic(path: Path, table: pa.Table) -> None:
    """``pq.write_table`` through :func:`adsref.files.atomic_path` (a ``.``-name dataset discovery ignores)."""
    with atomic_path(path) as tmp:
        pq.write_table(table, tmp, row_group_size=max(1, table.num_rows))


class ResultStore:
    """The results directory of one sweep: rows written as points finish, reconciled with a new plan, compacted."""

    def __init__(self, out: str | Path, table_schema: pa.Schema):
        self.out = Path(out)
        self.dataset = self.out / RESULTS
        self.schema = table_schema
        self.dataset.mkdir(parents=True, exist_ok=True)

    def write(self, row: dict) -> None:
        """One finished point: its own file, atomically (a retried point replaces its earlier row)."""
        table = pa.Table.from_pylist([row], schema=self.schema)
        _write_atomic(self.dataset / f"point-{row['point']}.parquet", table)

    def _rows(self, path: Path) -> pa.Table | None:
        """``path``'s rows, or None once a damaged file is moved to ``DIR/damaged/`` (its points then have no row
        and are computed again); the move is one warning line naming the file."""
        try:
            return read_rows(path)
        except DamagedFile as exc:
            dest = move_aside(path, self.out / DAMAGED)   # an earlier damaged file of that name is kept too
            warn(f"{path} is damaged ({exc.why}); moved to {dest}, its points will be computed again")
            return None

    def _files(self) -> list[Path]:
        """Data files, compacted parts first (a point file duplicating a part is a crash mid-compaction)."""
        files = [p for p in self.dataset.glob("*.parquet") if not p.name.startswith((".", "_"))]
        return sorted(files, key=lambda p: (not p.name.startswith("part-"), p.name))

    def reconcile(self, plan, axis_columns) -> set[str]:
        """Make the dataset hold only rows of this plan's points, in this schema; return the ids with an ok row.

        Rows of the plan's points written under another schema (an edited sweep file, another format version) are
        rewritten with this plan's axis values; their error rows are dropped (those points run again); rows of
        points not in the plan move to ``DIR/retired/``, from where a later plan that has them again takes them
        back."""
        by_id = {p.id: p for p in plan.points}
        ok: set[str] = set()
        rewrite: dict[str, dict] = {}
        retire: list[pa.Table] = []
        stale: list[Path] = []
        for f in self._files():
            table = self._rows(f)
            if table is None:
                continue
            newer = _version(table.schema)
            if newer is not None and newer > SCHEMA_VERSIONS["sweep-row"]:   # never rewrite a newer format down
                raise SceneError(str(f), "schema_version",
                                 f"written by a newer adsref (results format {newer}; this adsref writes "
                                 f"{SCHEMA_VERSIONS['sweep-row']}): use that adsref, or another --out")
            ids, status = table.column("point").to_pylist(), table.column("status").to_pylist()
            if same_schema(table.schema, self.schema) and all(i in by_id and i not in ok for i in ids) and \
                    (f.name.startswith("point-") or all(s == "ok" for s in status)):
                ok.update(i for i, s in zip(ids, status) if s == "ok")
                continue
            stale.append(f)
            mine = [i in by_id for i in ids]
            for row, m in zip(table.to_pylist(), mine):
                if m and row["status"] == "ok" and row["point"] not in ok:
                    rewrite[row["point"]] = row
            if not all(mine):
                retire.append(table.filter(pa.array([not m for m in mine])))
        for table in self._retired():
            for row in table.to_pylist():
                if row["point"] in by_id and row["status"] == "ok" and row["point"] not in ok:
                    rewrite.setdefault(row["point"], row)
        written = None
        if rewrite:
            rows = [self._restate(row, by_id[i], axis_columns) for i, row in rewrite.items()]
            written = self.dataset / f"part-{_digest(list(rewrite) + [str(self.schema)])}.parquet"
            _write_atomic(written, pa.Table.from_pylist(rows, schema=self.schema))
            ok.update(rewrite)
        if retire:
            (self.out / "retired").mkdir(exist_ok=True)
            for table in retire:
                _write_atomic(self.out / "retired" / f"part-{_digest(table.column('point').to_pylist())}.parquet",
                              table)
        for f in stale:
            if f != written:  # the same ids under the same schema: the rewrite replaced that file in place
                f.unlink()
        return ok

    def _restate(self, row: dict, point, axis_columns) -> dict:
        """An old ok row under this plan's axis columns (the values the new sweep file gives the point)."""
        out = {name: row.get(name) for name in self.schema.names}
        for (name, kind), v in zip(axis_columns, point.values):
            out[name] = encode(v, kind)
        return out

    def _retired(self) -> list[pa.Table]:
        d = self.out / "retired"
        tables = [self._rows(p) for p in sorted(d.glob("*.parquet"))] if d.is_dir() else []
        return [t for t in tables if t is not None]

    def compact(self) -> int:
        """Merge every ok row into one ``part-*.parquet`` (written, then the old files removed); returns the
        number of files merged.  Error rows keep their own files (a rerun replaces them in place)."""
        files = self._files()
        merge, tables = [], []
        for f in files:
            table = self._rows(f)
            if table is None:
                continue
            status = table.column("status").to_pylist()
            if all(s == "ok" for s in status):
                merge.append(f)
                tables.append(table)
        if len(merge) < 2:
            return 0
        # the files' format version kept where they agree on it (a sweep's reconcile made them agree)
        versions = {(t.schema.metadata or {}).get(TABLE_METADATA_KEY.encode()) for t in tables}
        table = pa.concat_tables(tables).replace_schema_metadata(tables[0].schema.metadata if len(versions) == 1
                                                                 else None)
        name = f"part-{_digest(table.column('point').to_pylist())}.parquet"
        _write_atomic(self.dataset / name, table)
        for f in merge:
            if f.name != name:
                f.unlink()
        return len(merge)


def _digest(ids) -> str:
    return hashlib.sha256("\n".join(sorted(ids)).encode()).hexdigest()[:16]


def load_results(out: str | Path):
    """The results of the sweep in ``out`` as a pandas DataFrame, one row per point, in the plan's order.

    Reads ``DIR/results.parquet`` (``pandas.read_parquet`` reads it too); a point present twice (a crash in the
    middle of compaction) is kept once, its ok row first.  A damaged file is left out, with one warning line
    on stderr naming it (it is not moved: the next sweep into ``DIR`` does that, and computes its points)."""
    import pandas as pd

    out = Path(out)
    dataset = out / RESULTS
    files = [p for p in dataset.glob("*.parquet") if not p.name.startswith((".", "_"))] if dataset.is_dir() else []
    if not files:
        return pd.DataFrame()
    try:
        df = pd.read_parquet(dataset)
    except (pa.ArrowException, OSError):   # a damaged file among them (or files of two schemas): one by one
        frames = []
        for f in sorted(files):
            try:
                frames.append(read_rows(f).to_pandas())
            except FileNotFoundError:   # merged away by a compaction since the listing
                continue
            except DamagedFile as exc:
                warn(f"{f} is damaged ({exc.why}); left out of the results (the next adsref sweep into {out} "
                     f"moves it to {out / DAMAGED} and computes its points again)")
        if not frames:
            return pd.DataFrame()
        df = pd.concat(frames, ignore_index=True)
    df = df.sort_values(["point", "status", "finished"], ascending=[True, False, False], kind="stable")
    df = df.drop_duplicates("point", keep="first")
    order_file = out / "plan.json"
    if order_file.is_file():
        order = {pid: n for n, pid in enumerate(json.loads(order_file.read_text())["points"])}
        df = df.assign(_order=df["point"].map(order).fillna(len(order))).sort_values("_order", kind="stable")
        df = df.drop(columns="_order")
    return df.reset_index(drop=True)
