"""Running a sweep: the plan, then the work (Mitsuba references first, each shared by its points), rows on disk
as points finish, compaction and the report at the end.  ``run_sweep`` is the Python entry point;
``adsref sweep`` (:mod:`adsref.cli`) calls it.

Order, so that a refused sweep leaves nothing behind: the sweep file and every point are validated and a
``tcp://`` scheduler is reached (a TCP connection) before ``DIR`` is created; then ``DIR``'s lock
(:mod:`adsref.sweep.lock`) is taken, and held while the results are read, computed and reported."""

from __future__ import annotations

import json
import socket
from collections import deque
from dataclasses import dataclass
from datetime import datetime, timezone
from importlib import metadata
from pathlib import Path

import adsref
from adsref.errors import SceneError, SweepInterrupted
from adsref.files import check_output_dir, write_text
from adsref.harness.reference import save_reference
from adsref.schemas import SCHEMA_VERSIONS
from adsref.sweep.executors import DaskExecutor, PoolExecutor, check_scheduler
from adsref.sweep.fits import columns as fit_columns
from adsref.sweep.fits import fit_point
from adsref.sweep.lock import hold
from adsref.sweep.plan import Plan, PlannedPoint, make_plan, reference_path
from adsref.sweep.progress import Progress
from adsref.sweep.spec import load_sweep, resolve
from adsref.sweep.store import METRICS, ResultStore, axis_type, encode, load_results, schema
from adsref.sweep.tasks import PointTask, render_reference, run_point


@dataclass
class SweepRun:
    """What a run did: points in the plan, computed now, already done, failed; renders made and reused."""

    points: int
    computed: int
    reused: int
    failed: int
    rendered: int
    references: int


def _write_json(path: Path, data) -> None:
    write_text(path, json.dumps(data, indent=1, default=str))


def point_task(plan: Plan, point: PlannedPoint) -> PointTask:
    sw = plan.sweep
    return PointTask(id=point.id, scene=resolve(sw, point.values)[0], scene_dir=str(sw.scene_dir),
                     scene_source=sw.scene_source, harness=point.harness, reference=point.reference)


def label(plan: Plan, point: PlannedPoint) -> str:
    """``render.ssaa=2, harness.spp=16``: a point's axis values, for progress lines and the report."""
    return ", ".join(f"{ax.key}={json.dumps(v)}" for ax, v in zip(plan.sweep.axes, point.values))


def _mitsuba_version() -> str:
    try:
        return metadata.version("mitsuba")
    except metadata.PackageNotFoundError:
        return ""


class _Driver:
    """Feeds the executor a bounded window of tasks and writes each point's row as it finishes."""

    def __init__(self, plan: Plan, out: Path, store: ResultStore, executor, progress: Progress, todo: list[int]):
        self.plan, self.out, self.store, self.ex, self.progress = plan, out, store, executor, progress
        self.columns = [(f.name, f.type) for f in store.schema][1:1 + len(plan.sweep.axes)]
        self.extra = [name for name, _ in fit_columns(plan.fit)] if plan.fit else []
        self.task_fn = fit_point if plan.fit else run_point
        self.pending: dict[str, deque] = {}
        for i in todo:
            self.pending.setdefault(plan.points[i].reference, deque()).append(i)
        self.left = {k: len(v) for k, v in self.pending.items()}
        self.to_render = deque(k for k in self.pending if not reference_path(out, k).is_file())
        self.ready = deque(k for k in self.pending if k not in self.to_render)
        self.handles = {k: executor.reference_handle(k, None, reference_path(out, k)) for k in self.ready}
        self.first: dict[str, int] = {}
        self.unsent = len(todo)   # points not yet submitted (the executor's expect() hint: its batch sizes)
        self.inflight = 0
        self.failed = 0
        self.ok = 0   # ok rows written

    def feed(self) -> None:
        self.ex.expect(self.unsent)
        while self.inflight < self.ex.capacity and (self.ready or self.to_render):
            if self.ready:
                key = self.ready[0]
                i = self.pending[key].popleft()
                if not self.pending[key]:
                    self.ready.popleft()
                self.unsent -= 1
                self.ex.submit(("point", i), self.task_fn, point_task(self.plan, self.plan.points[i]),
                               self.handles[key])
            else:
                key = self.to_render.popleft()
                self.ex.submit(("ref", key), render_reference, point_task(self.plan, self.plan.points[self.pending[key][0]]))
            self.inflight += 1

    def run(self) -> int:
        self.feed()
        for (kind, name), ok, value in self.ex.completed():
            self.inflight -= 1
            if kind == "ref":
                self.on_reference(name, ok, value)
            else:
                self.on_point(name, ok, value)
            self.feed()
        return self.failed

    def on_reference(self, key: str, ok: bool, value) -> None:
        self.progress.reference(ok)
        if not ok:
            while self.pending[key]:
                self.unsent -= 1
                self.on_point(self.pending[key].popleft(), False, f"the Mitsuba reference failed: {value}")
            return
        path = reference_path(self.out, key)
        save_reference(path, value)
        self.handles[key] = self.ex.reference_handle(key, value, path)
        self.first[key] = self.pending[key][0]
        self.ready.append(key)

    def on_point(self, i: int, ok: bool, value) -> None:
        point = self.plan.points[i]
        row = make_row(point, self.columns, value if ok else {}, None if ok else value,
                       cached=self.first.get(point.reference) != i, extra=self.extra)
        self.store.write(row)
        self.failed += not ok
        self.ok += ok
        self.progress.point(row, label(self.plan, point))
        self.left[point.reference] -= 1
        if not self.left[point.reference]:
            self.ex.release(point.reference)


def make_row(point: PlannedPoint, columns, result: dict, error: str | None, cached: bool, extra=()) -> dict:
    """A point's row (the results columns, the ``extra`` ones of a fit sweep, then provenance)."""
    h = point.harness
    return {"point": point.id, **{name: encode(v, kind) for (name, kind), v in zip(columns, point.values)},
            "status": "error" if error else "ok", "error": error,
            **{m: result.get(m) for m in METRICS}, "adsref_s": result.get("adsref_s"),
            "mitsuba_s": result.get("mitsuba_s"), "mitsuba_cached": bool(cached) if not error else None,
            "worker_s": result.get("worker_s"), **{name: result.get(name) for name in extra},
            "reference": point.reference, "variant": result.get("variant", h["variant"]), "spp": h["spp"],
            "mode": h["mode"], "adsref_backend": result.get("adsref_backend"), "adsref_version": adsref.__version__, "mitsuba_version": _mitsuba_version(),
            "host": result.get("host", socket.gethostname()),
            "finished": datetime.fromtimestamp(result["finished"], timezone.utc) if "finished" in result else
            datetime.now(timezone.utc)}   # on the worker (rows of a batch land together), else now


def make_executor(workers: int | None, scheduler: str | None, retries: int):
    """``scheduler`` None: the process pool; ``"local"``: a LocalCluster; ``tcp://...``: that Dask cluster."""
    if scheduler is None:
        return PoolExecutor(workers, retries)
    return DaskExecutor(scheduler, workers, retries)


def prepare(plan: Plan, out: Path) -> tuple[ResultStore, set[str]]:
    """Reconcile what ``out`` (checked, and locked by the caller) already holds with the plan; write plan.json."""
    store = ResultStore(out, schema(plan.sweep.axes, fit_columns(plan.fit) if plan.fit else ()))
    columns = [(ax.key, axis_type(ax.values)) for ax in plan.sweep.axes]
    done = store.reconcile(plan, columns)
    _write_json(out / "plan.json", {"schema_version": SCHEMA_VERSIONS["sweep-plan"],
                                    "sweep": plan.sweep.source, "title": plan.sweep.title,
                                    "axes": [{"key": ax.key, "log": ax.log} for ax in plan.sweep.axes],
                                    "points": [p.id for p in plan.points]})
    return store, done


def run_sweep(path_or_dict, out, workers: int | None = None, scheduler: str | None = None, retries: int = 2,
              progress: bool = True, report: bool = True, stream=None, wait: bool = False):
    """Run a sweep (a sweep file's path, or its dict) into ``out``; return its results as a pandas DataFrame.

    Points with an ok row in ``out`` are not computed again; Mitsuba references in ``out/references`` are
    reused.  Failed points are rows with ``status = "error"``.  ``scheduler``: None (a process pool of
    ``workers``), ``"local"`` (a Dask LocalCluster) or a Dask scheduler address.  One sweep at a time runs
    into ``out``: while another holds it, :class:`~adsref.errors.SweepBusyError` (naming its pid), or with
    ``wait`` a wait for it to end.  Ctrl-C raises :class:`~adsref.errors.SweepInterrupted` (a
    KeyboardInterrupt) with the count of points done."""
    df, _ = execute(path_or_dict, out, workers, scheduler, retries, progress, report, stream, wait)
    return df


def execute(path_or_dict, out, workers=None, scheduler=None, retries=2, progress=True, report=True, stream=None,
            wait=False):
    """:func:`run_sweep`, also returning the :class:`SweepRun` counts (for the CLI's last line)."""
    plan = make_plan(load_sweep(path_or_dict))
    check_scheduler(scheduler)
    out = check_output_dir(out)
    with hold(out, wait, stream):
        return _execute(plan, out, workers, scheduler, retries, progress, report, stream)


def _execute(plan: Plan, out: Path, workers, scheduler, retries, progress, report, stream):
    store, done = prepare(plan, out)
    todo = [i for i, p in enumerate(plan.points) if p.id not in done]
    to_render = {plan.points[i].reference for i in todo if not reference_path(out, plan.points[i].reference).is_file()}
    failed = 0
    driver = None
    try:
        if todo:
            bar = Progress(len(todo), len(to_render), stream=stream, enabled=progress)
            executor = make_executor(workers, scheduler, retries)
            interrupted = False
            try:
                driver = _Driver(plan, out, store, executor, bar, todo)
                failed = driver.run()
            except KeyboardInterrupt:
                interrupted = True
                raise
            finally:
                bar.close()
                executor.close(interrupted=interrupted)
        if failed == 0:
            store.compact()
        df = load_results(out)
        if report:
            from adsref.sweep.report import write_report

            write_report(plan, df, out)
    except KeyboardInterrupt:
        now = driver.ok if driver is not None else 0
        raise SweepInterrupted(str(out), len(done) + now, len(plan.points), now) from None
    run = SweepRun(points=len(plan.points), computed=len(todo), reused=len(plan.points) - len(todo), failed=failed,
                   rendered=len(to_render), references=len(plan.references))
    return df, run


def dry_run(path_or_dict, out, stream) -> None:
    """Print the points (id, reference, axis values) and how many Mitsuba renders they need; renders nothing."""
    plan = make_plan(load_sweep(path_or_dict))
    out = Path(out)
    done = set()
    if (out / "results.parquet").is_dir():
        df = load_results(out)
        done = set(df.loc[df["status"] == "ok", "point"]) if len(df) else set()
    for p in plan.points:
        state = "done" if p.id in done else "todo"
        print(f"{p.id}  ref {p.reference[:12]}  {state}  {label(plan, p)}", file=stream)
    todo = [p for p in plan.points if p.id not in done]
    need = {p.reference for p in todo}
    cached = sum(reference_path(out, k).is_file() for k in need)
    print(f"{len(plan.points)} points ({len(plan.points) - len(todo)} already done in {out}); "
          f"{len(plan.references)} Mitsuba reference{'' if len(plan.references) == 1 else 's'}, "
          f"{len(need) - cached} to render "
          f"({cached} of those needed already in {out / 'references'})", file=stream)


def compact(out, wait: bool = False) -> int:
    """Merge the finished rows in ``out/results.parquet`` into one file (``adsref sweep --compact``), holding
    ``out``'s lock; the number of files merged (0: nothing to merge, it was compacted already)."""
    out = Path(out)
    if not (out / "results.parquet").is_dir():
        raise SceneError(str(out), "--out", "no results.parquet here to compact")
    with hold(out, wait):
        return ResultStore(out, None).compact()
