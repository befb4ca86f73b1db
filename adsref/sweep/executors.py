"""Where a sweep's tasks run: a local process pool (the default) or a Dask cluster.

Both take tasks (a tag, a module function and its arguments) and yield each as
it finishes: ``(tag, True, result)`` or, once its retries are spent,
``(tag, False, message)``.  The sweep's driver (:mod:`adsref.sweep.run`) keeps
only a bounded window in flight, so memory does not grow with the sweep.

- :class:`PoolExecutor`: ``concurrent.futures.ProcessPoolExecutor`` with the
  ``spawn`` start method (forking a process that holds drjit's LLVM threads is
  unsafe).  A task that raises a fault runs again up to ``retries`` times.  A worker
  that dies breaks the pool (``BrokenProcessPool``): a fresh pool takes every
  task that was in flight, each charged one attempt (the pool cannot say which
  task its dead worker held; the window is ``workers + 1`` tasks).
- :class:`DaskExecutor`: ``dask.distributed`` futures on a ``LocalCluster``
  (``--scheduler local``) or a running cluster (``tcp://HOST:PORT``):
  ``Client.submit(..., retries=N)``, ``as_completed``; Dask itself reruns the
  task of a worker that died (``distributed.scheduler.allowed-failures``, 3 by
  default, then ``KilledWorker``).  Points go in batches that shrink as the
  sweep ends (guided self-scheduling), at most two tasks per worker thread in
  Dask, each new one to the worker that just finished one.  A reference rendered
  on a worker comes back to the client (which keeps it in ``DIR/references``)
  and is scattered to every worker; a point task takes that future, so any
  worker with adsref installed can take any point.

An error that is the same on every run (:func:`deterministic`: a
:class:`~adsref.errors.SceneError`, such as a scene the loader refuses or a
render over its memory budget) is not retried: the point's row gets its message
at once.  Retries are for faults: a worker that died, a file that could not be
read, anything else that raised.  Either way a task's exception is caught in the
worker and comes back as text (:func:`describe`), so an exception class that
cannot be unpickled in the sweep's process cannot break the pool.
"""

from __future__ import annotations

import os
import signal
import socket
import threading
import time
from collections import deque
from urllib.parse import urlsplit
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from multiprocessing import get_context

from adsref.errors import SceneError


# One thread per worker for the OpenMP and BLAS libraries inside (flip-evaluator's libgomp: on 2 busy cores its
# threads cost 0.4 s of a 1 ms FLIP on a small image): the workers are the parallelism.  Dask's nannies set the
# same variables (distributed.nanny.pre-spawn-environ).
WORKER_ENV = {"OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}


def _init_worker() -> None:
    """A pool worker's start: the thread limits above, before anything loads those libraries, and a watch on
    the sweep process: a pool's workers hold both ends of its task queue, so after ``kill -9`` of the sweep
    they would wait for work forever; they exit within a second of being orphaned instead.  Ctrl-C (SIGINT,
    sent by a terminal to every process of the job) is left to the sweep process, which ends its workers."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    os.environ.update(WORKER_ENV)
    threading.Thread(target=_exit_when_orphaned, args=(os.getppid(),), daemon=True).start()


def _exit_when_orphaned(parent: int) -> None:
    while os.getppid() == parent:
        time.sleep(1.0)
    os._exit(1)


DASK_PORT = 8786   # Dask's default scheduler port, for an address without one


def check_scheduler(address: str | None, timeout: float = 5.0) -> None:
    """Before anything is written: a TCP connection to a ``tcp://`` or ``tls://`` scheduler address (port 8786
    where it names none), closed at once; a SceneError naming ``--scheduler`` if nothing answers within
    ``timeout`` seconds.  ``None``, ``"local"`` and other protocols are left to Dask."""
    if address is None or address == "local":
        return
    parts = urlsplit(address)
    if parts.scheme not in ("tcp", "tls"):
        return
    try:
        host, port = parts.hostname, parts.port or DASK_PORT
    except ValueError as exc:
        raise SceneError(address, "--scheduler", f"not an address such as tcp://HOST:8786 ({exc})") from None
    if not host:
        raise SceneError(address, "--scheduler", "no host in the address; expected tcp://HOST:PORT")
    try:
        socket.create_connection((host, port), timeout=timeout).close()
    except OSError as exc:
        why = "no answer within {:g} s".format(timeout) if isinstance(exc, TimeoutError) else \
            (exc.strerror or str(exc))
        raise SceneError(address, "--scheduler", f"cannot reach the Dask scheduler at {host}:{port}: {why}; "
                                                 "nothing was written") from None


POINTS_PER_TASK = 8   # points in one Dask task at most (a point takes 0.1-1 s here; Dask's per-task cost is ms)
TASKS_PER_THREAD = 2  # Dask tasks of a sweep in Dask at once per worker thread: one running, the next queued


def guided_batch(left: int, threads: int) -> int:
    """Points in the next Dask task: ``size = ceil(left / (2 threads))`` clamped to ``[1, POINTS_PER_TASK]``,
    ``left`` the points not yet sent; guided self-scheduling (Polychronopoulos & Kuck, IEEE Trans. Computers
    36(12), 1987: ``ceil(left / P)`` per chunk) with factoring's share of half the work left per round of P
    chunks (Hummel, Schonberg & Flynn, CACM 35(8), 1992).  Tasks shrink as the sweep ends, so its last ones are
    single points and the workers finish within about one point of each other."""
    return max(1, min(POINTS_PER_TASK, -(-left // (2 * threads))))


def warm_worker() -> None:
    """Load what a point needs (adsref's compare, Mitsuba's bridge, drjit's kernels) on a Dask worker before
    its first point, as a pool worker's first task does, so no worker starts its first point a second late."""
    import importlib

    from adsref.backends.runtime import drjit_llvm
    from adsref.pipeline.memory import tune_allocator

    importlib.import_module("adsref.harness.comparison")
    tune_allocator()
    drjit_llvm()


def deterministic(exc: BaseException) -> bool:
    """Whether ``exc`` would happen again on a rerun: a SceneError (a bad scene or value, a memory budget
    refusal: :class:`~adsref.pipeline.budget.MemoryBudgetError` is one) is decided by the point's scene alone."""
    return isinstance(exc, SceneError)


def call_task(fn, args: tuple) -> tuple:
    """``fn(*args)`` in a worker: ``(True, result, False)``, or ``(False, message, retry)`` where ``retry`` is
    False for a :func:`deterministic` error.  The exception itself never leaves the worker."""
    try:
        return True, fn(*args), False
    except Exception as exc:   # the point's error becomes its row (after its retries, if any)
        return False, describe(exc), not deterministic(exc)


def run_batch(items: list) -> tuple[str, list]:
    """Run ``fn(*args)`` for each ``(fn, args)`` on this Dask worker: its address and, per item, what
    :func:`call_task` returns; the batch goes on past a point's error."""
    from distributed import get_worker

    return get_worker().address, [call_task(fn, args) for fn, args in items]


def describe(exc: BaseException) -> str:
    """An exception as one line for the ``error`` column."""
    text = " ".join(str(exc).split()) or "(no message)"
    return f"{type(exc).__name__}: {text}"[:500]


class PoolExecutor:
    """A local process pool; ``workers`` defaults to one per core."""

    def __init__(self, workers: int | None = None, retries: int = 2):
        self.workers = workers or os.cpu_count() or 1
        self.retries = retries
        self.capacity = self.workers + 1
        self.pool = self._new_pool()
        self.tasks: dict = {}   # future -> (tag, fn, args, attempts)
        self.restarts = 0

    def _new_pool(self) -> ProcessPoolExecutor:
        return ProcessPoolExecutor(self.workers, mp_context=get_context("spawn"), initializer=_init_worker)

    def describe(self) -> str:
        return f"process pool of {self.workers} workers"

    def expect(self, points: int) -> None:
        """The driver's count of points still to submit: unused (a pool's worker takes one point when free)."""

    def submit(self, tag, fn, *args, attempts: int = 0) -> None:
        """Queue a task.  A worker that died between two completions has broken the pool before
        :meth:`completed` saw it: the task then waits as a future holding that error, and :meth:`completed`
        gives it and the pool's other tasks to a fresh pool, as for any task the broken pool lost."""
        try:
            fut = self.pool.submit(call_task, fn, args)
        except BrokenProcessPool as exc:
            fut = Future()
            fut.set_exception(exc)
        self.tasks[fut] = (tag, fn, args, attempts)

    def reference_handle(self, key: str, result, path) -> str:
        """What a point task takes for its reference: the saved file (workers share this machine's disk)."""
        return str(path)

    def release(self, key: str) -> None:
        pass

    def completed(self):
        """Yield ``(tag, ok, result or message)`` as tasks finish, including tasks submitted meanwhile."""
        while self.tasks:
            done, _ = wait(list(self.tasks), return_when=FIRST_COMPLETED)
            finished = [(fut, self.tasks.pop(fut)) for fut in done]
            lost = [task for fut, task in finished if isinstance(fut.exception(), BrokenProcessPool)]
            if lost:  # every task still in the broken pool is lost too: a new pool takes them all
                lost += list(self.tasks.values())
                self.tasks = {}
                self.pool.shutdown(wait=False, cancel_futures=True)
                self.pool = self._new_pool()
                self.restarts += 1
            for fut, (tag, fn, args, attempts) in finished:
                exc = fut.exception()
                if exc is None:
                    ok, value, retry = fut.result()
                    if ok or not retry:
                        yield tag, ok, value
                    else:
                        yield from self._again(tag, fn, args, attempts, value)
                elif not isinstance(exc, BrokenProcessPool):   # the result could not come back (pickling)
                    yield from self._again(tag, fn, args, attempts, describe(exc))
            for tag, fn, args, attempts in lost:
                yield from self._again(tag, fn, args, attempts, "a worker process died (killed, or out of memory)")

    def _again(self, tag, fn, args, attempts: int, message: str):
        if attempts < self.retries:
            self.submit(tag, fn, *args, attempts=attempts + 1)
        else:
            yield tag, False, f"{message} (after {attempts + 1} attempts)"

    def close(self, interrupted: bool = False) -> None:
        """Shut the pool down; ``interrupted`` (Ctrl-C): the points running are abandoned, their workers
        terminated (SIGTERM) rather than waited for."""
        if interrupted:   # the pool's own map of its worker processes (pid -> Process)
            for proc in list((getattr(self.pool, "_processes", None) or {}).values()):
                if proc.is_alive():
                    proc.terminate()
        self.pool.shutdown(wait=True, cancel_futures=True)


class DaskExecutor:
    """``dask.distributed``: ``scheduler = "local"`` starts a LocalCluster of ``workers`` single-threaded worker
    processes; ``tcp://HOST:PORT`` connects to a running scheduler.

    Points go to Dask in batches (Dask's advice for tasks shorter than about a second: each task costs the
    scheduler and the client a round trip of milliseconds), sized by :func:`guided_batch`:
    ``ceil(points left / (2 x threads))``, clamped to ``[1, POINTS_PER_TASK]``, where the points left are those
    the driver has still to submit (:meth:`expect`) plus those waiting here; so the last tasks of a sweep are
    single points and no worker ends idle while another still has a batch.  The client holds the tasks and
    keeps at most ``TASKS_PER_THREAD`` of them per worker thread in Dask (one running, the next waiting on the
    worker, so a worker never waits for a round trip): the batch is formed when a slot frees, with the count
    left then, and goes to the worker whose task just finished (``workers=[it], allow_other_workers=True``:
    elsewhere only if that worker is gone).  That pin is needed because Dask sends a task to a worker that holds
    its dependencies, and its Active Memory Manager (``ReduceReplicas``, on by default) drops the broadcast
    copies of a reference from the workers with no task needing it: unpinned, every batch followed the one
    remaining copy and the other worker idled until work stealing (seconds, or never) moved one.  Dask's queuing
    of root-ish tasks (``distributed.scheduler.worker-saturation``) plays no part: a task with worker
    restrictions is never root-ish, and a sweep has at most ``TASKS_PER_THREAD x threads`` tasks in Dask, the
    size of group below which none is.  A batch returns one :func:`call_task` triple per point, and a point
    that raised a fault (not a :func:`deterministic` error) is submitted again (in a later batch), up to
    ``retries`` times.  A batch whose worker died is rerun by Dask (``retries``), then each of its points is an error.
    References are tasks of their own, sent before waiting points."""

    def __init__(self, scheduler: str, workers: int | None = None, retries: int = 2):
        from dask.distributed import Client, LocalCluster, as_completed

        self.retries = retries
        self.cluster = None
        if scheduler == "local":
            self.cluster = LocalCluster(n_workers=workers or os.cpu_count() or 1, threads_per_worker=1,
                                        processes=True, dashboard_address=None)
            self.client = Client(self.cluster)
        else:
            try:
                self.client = Client(scheduler, timeout="30s")
            except (OSError, TimeoutError) as exc:
                raise SceneError(scheduler, "--scheduler", f"cannot reach the Dask scheduler: {exc}") from None
        self.threads = sum(w["nthreads"] for w in self.client.scheduler_info()["workers"].values()) or 1
        self.client.run(warm_worker)
        self.capacity = 4 * self.threads * POINTS_PER_TASK
        self.scheduler = scheduler
        self.queue = as_completed([], with_results=False)
        self.tags: dict = {}
        self.refs: dict = {}
        self.waiting: deque = deque()   # reference submissions not yet sent: (tag, fn, args, attempts)
        self.batch: list = []      # point submissions not yet sent: (tag, fn, args, attempts)
        self.expected = 0          # first-attempt points the driver has still to submit (expect())
        self.freed: deque = deque()   # workers whose task just finished: the next tasks go there
        self.ref_of: dict = {}     # scattered reference's future key -> reference key
        self.sources: dict = {}    # reference key -> its file in DIR/references

    def describe(self) -> str:
        where = "a LocalCluster" if self.cluster is not None else f"the Dask cluster at {self.scheduler}"
        return f"{where} ({len(self.client.scheduler_info()['workers'])} workers)"

    def expect(self, points: int) -> None:
        """The driver's hint: ``points`` more points (first attempts) will be submitted; each such submission
        counts one down.  Only the batch sizes depend on it."""
        self.expected = points

    def submit(self, tag, fn, *args, attempts: int = 0) -> None:
        if tag[0] != "point":
            self.waiting.append((tag, fn, args, attempts))
        else:
            self.batch.append((tag, fn, args, attempts))
            if attempts == 0:
                self.expected = max(0, self.expected - 1)
        self._send_ready(final=False)

    def _send_ready(self, final: bool) -> None:
        """Send references, then batches, while Dask has fewer than ``TASKS_PER_THREAD x threads`` of ours.
        A short batch goes only when ``final`` (the driver is about to wait: no more points come until a
        result does)."""
        while len(self.tags) < TASKS_PER_THREAD * self.threads:
            if self.waiting:
                items = [self.waiting.popleft()]
            else:
                size = guided_batch(len(self.batch) + self.expected, self.threads)
                if not self.batch or (len(self.batch) < size and not final):
                    return
                items, self.batch = self.batch[:size], self.batch[size:]
            self._send(items, self.freed.popleft() if self.freed else None)

    def _send(self, items: list, worker: str | None) -> None:
        kind, name = items[0][0]
        batch = [(fn, tuple(self._current(a) for a in args)) for _, fn, args, _ in items]
        where = {} if worker is None else {"workers": [worker], "allow_other_workers": True}
        fut = self.client.submit(run_batch, batch, key=f"adsref-{kind}-{name}-{os.urandom(4).hex()}", pure=False,
                                 retries=self.retries, **where)
        self.tags[fut.key] = (items, fut)   # the client holds every future until it is consumed (Dask keeps and,
        self.queue.add(fut)                 # if its worker dies, recomputes only what a client holds)

    def reference_handle(self, key: str, result, path):
        """The reference as a future, scattered to every worker (``broadcast=True``), so a worker seldom waits to
        fetch it (Dask's Active Memory Manager may drop copies later; a worker given a point then fetches one)."""
        if key not in self.refs:
            self.sources[key] = path
            if result is None:
                from adsref.harness.reference import load_reference

                result = load_reference(path)
            fut = self.client.scatter(result, broadcast=True)
            self.refs[key], self.ref_of[fut.key] = fut, key
        return self.refs[key]

    def release(self, key: str) -> None:
        self.refs.pop(key, None)

    def _current(self, arg):
        """``arg``, or the live scatter of the reference it stood for (a scattered reference whose every copy
        died with its workers is scattered again from ``DIR/references``)."""
        key = self.ref_of.get(getattr(arg, "key", None))
        if key is None:
            return arg
        if key not in self.refs or self.refs[key].status != "finished":
            self.refs.pop(key, None)
            return self.reference_handle(key, None, self.sources[key])
        return self.refs[key]

    def completed(self):
        """Points and references as their tasks finish; ``result()`` waits out a rerun if the worker holding a
        result died before the client fetched it.  Tasks submitted meanwhile are sent before each wait."""
        self._send_ready(final=True)
        for fut in self.queue:
            items, _ = self.tags.pop(fut.key)
            try:   # a result lost with the worker that held it is recomputed: result() waits for it
                worker, results = fut.result()
            except Exception as exc:   # the task's error, KilledWorker once Dask's reruns are spent, or a
                for tag, fn, args, attempts in items:   # reference lost with every worker that held it
                    if attempts < self.retries and "KilledWorker" not in type(exc).__name__:
                        self.submit(tag, fn, *args, attempts=attempts + 1)
                    else:
                        yield tag, False, describe(exc) + ("" if "KilledWorker" in type(exc).__name__ else
                                                            f" (after {self.retries + 1} attempts)")
                self._send_ready(final=True)
                continue
            self.freed.append(worker)
            for (tag, fn, args, attempts), (ok, value, retry) in zip(items, results):
                if ok or not retry:
                    yield tag, ok, value
                elif attempts < self.retries:
                    self.submit(tag, fn, *args, attempts=attempts + 1)
                else:
                    yield tag, False, value + f" (after {self.retries + 1} attempts)"
            self._send_ready(final=True)

    def close(self, interrupted: bool = False) -> None:
        self.client.close()
        if self.cluster is not None:
            self.cluster.close()
