"""Running sweeps: metrics equal to compare(), shared references, resume after kill -9, Dask (a real
``dask scheduler`` + ``dask worker`` pair, a LocalCluster), a worker killed mid-point, the report in Chromium."""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pandas as pd
import pyarrow.parquet as pq
import pytest

from adsref.comparison import compare
from adsref.sweep import load_results, run_sweep
from adsref.sweep.executors import POINTS_PER_TASK, guided_batch
from adsref.sweep.plan import make_plan
from adsref.sweep.run import execute
from adsref.sweep.spec import load_sweep, point_scene, resolve
from sweep_scenes import GRID, write

KEYS = ["point", "rmse", "relmse", "max_abs", "psnr", "cie2000_mean", "flip_mean", "reference", "mitsuba_cached"]
# 12 points at 64 x 48, for the runs that are killed part-way
LONG = GRID.replace("values = [1, 2]", "values = [1, 2, 3]")
N_LONG = 12


def _long(tmp: Path, name="long.toml") -> Path:
    path = write(tmp, LONG, name=name)
    (tmp / "scene.toml").write_text((tmp / "scene.toml").read_text().replace("width = 24", "width = 64")
                                    .replace("height = 18", "height = 48"))
    return path


@pytest.fixture(scope="module")
def baseline(tmp_path_factory):
    """The 8-point grid on the default process pool (2 workers)."""
    tmp = tmp_path_factory.mktemp("sweep")
    path = write(tmp, GRID)
    df, run = execute(path, tmp / "out", workers=2, progress=False)
    return path, tmp / "out", df, run


def _same_rows(a: pd.DataFrame, b: pd.DataFrame) -> None:
    a = a.sort_values("point").reset_index(drop=True)[KEYS]
    b = b.sort_values("point").reset_index(drop=True)[KEYS]
    pd.testing.assert_frame_equal(a, b, check_exact=True)


def test_point_metrics_equal_compare(baseline):
    path, out, df, _ = baseline
    plan = make_plan(load_sweep(path))
    for point in (plan.points[0], plan.points[-1]):
        scene = point_scene(plan.sweep, resolve(plan.sweep, point.values)[0])
        # what `adsref compare` computes for the point's scene with the sweep's settings (spp 2, scalar_rgb)
        m = compare(scene, spp=2, variant="scalar_rgb").metrics["covered"]
        row = df[df["point"] == point.id].iloc[0]
        for k in ("rmse", "relmse", "max_abs", "psnr", "cie2000_mean", "flip_mean"):
            assert row[k] == m[k], k
    # each row names the backend whose second (warm) render adsref_s timed: one of the two adsref has
    assert set(df["adsref_backend"]) <= {"numpy", "drjit-llvm"} and df["adsref_backend"].notna().all()


def test_shared_references_resume_and_edits(baseline, tmp_path):
    path, out, df, run = baseline
    # 8 points, 2 light positions: Mitsuba renders twice (ssaa and shading are adsref-only); one point per
    # render carries its cost (mitsuba_cached False), the other 3 share it
    assert run.rendered == 2 and len(list((out / "references").glob("*.npz"))) == 2
    assert len(df) == 8 and (df["status"] == "ok").all() and (~df["mitsuba_cached"]).sum() == 2
    assert df.groupby("reference")["mitsuba_s"].nunique().eq(1).all()
    assert [p.name.startswith("part-") for p in (out / "results.parquet").glob("*.parquet")] == [True]  # compacted
    # the same file again into the same DIR: nothing computed, nothing rendered, the same rows
    work = tmp_path / "out"
    shutil.copytree(out, work)
    df2, run2 = execute(path, work, workers=1, progress=False, report=False)
    assert run2.computed == 0 and run2.rendered == 0
    pd.testing.assert_frame_equal(df2, df)
    # a new axis that leaves every scene as it was (the base scene's width): the same 8 points under a new
    # schema, restated in place, nothing computed
    widened = write(path.parent, GRID + '[[axes]]\nkey = "render.width"\nvalues = [24]\n', name="widened.toml")
    dfw, runw = execute(widened, work, workers=1, progress=False, report=False)
    assert runw.computed == 0 and len(dfw) == 8 and (dfw["render.width"] == 24).all()
    assert set(dfw["point"]) == set(df["point"]) and len(pd.read_parquet(work / "results.parquet")) == 8
    # an edited file (ssaa 4 added, the light's second position dropped): only the 2 new points run, on the
    # cached reference; the dropped points' rows move to retired/
    edited = write(path.parent, GRID.replace("values = [1, 2]", "values = [1, 2, 4]")
                   .replace("values = [[1, 2.5, 2], [0.5, 3, 2]]", "values = [[1, 2.5, 2]]"), name="edited.toml")
    df3, run3 = execute(edited, work, workers=1, progress=False, report=False)
    assert run3.points == 6 and run3.computed == 2 and run3.rendered == 0
    assert len(df3) == 6 and df3["point"].is_unique and (df3["status"] == "ok").all()
    kept = df3[df3["point"].isin(df["point"])]
    assert len(kept) == 4 and (kept.set_index("point")["finished"] == df.set_index("point").loc[kept["point"],
                                                                                               "finished"]).all()
    assert len(pd.read_parquet(work / "retired")) == 4
    # and back to the original file: the retired rows return, nothing is computed
    df4, run4 = execute(path, work, workers=1, progress=False, report=False)
    assert run4.computed == 0 and len(df4) == 8 and df4["point"].is_unique


def _spawned(pids) -> list[int]:
    """Those of the pids that are live multiprocessing (spawn) workers."""
    out = []
    for w in pids:
        try:
            if b"spawn_main" in Path(f"/proc/{w}/cmdline").read_bytes():
                out.append(w)
        except OSError:
            pass
    return out


def test_kill_9_mid_sweep_then_resume_with_a_worker_killed(tmp_path):
    path = _long(tmp_path)
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-m", "adsref.cli", "sweep", str(path), "--out", str(out),
                             "--workers", "1"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)
    deadline = time.time() + 60
    while time.time() < deadline and len(list((out / "results.parquet").glob("point-*.parquet"))) < 3:
        time.sleep(0.02)
    workers = [int(x) for t in Path(f"/proc/{proc.pid}/task").iterdir() for x in (t / "children").read_text().split()]
    os.kill(proc.pid, signal.SIGKILL)   # kill -9 of the sweep: its pool workers notice and exit within ~1 s
    proc.wait()
    deadline = time.time() + 20
    while time.time() < deadline and _spawned(workers):
        time.sleep(0.1)
    assert not _spawned(workers)
    for w in workers:   # anything else left of the job (the resource tracker)
        if Path(f"/proc/{w}").exists():
            os.kill(w, signal.SIGKILL)
    files = list((out / "results.parquet").glob("point-*.parquet"))
    first = pd.read_parquet(out / "results.parquet")        # readable right after kill -9
    assert 3 <= len(first) < N_LONG and first["point"].is_unique and (first["status"] == "ok").all()
    assert all(pq.ParquetFile(f).num_row_groups == 1 for f in files)
    # resume, and SIGKILL one of the resumed sweep's pool workers mid-point: its points run again, none lost
    killed = []
    t = threading.Thread(target=_kill_a_pool_worker, args=(out, len(files), killed))
    t.start()
    df = run_sweep(path, out, workers=2, progress=False, report=False)
    t.join()
    assert killed and len(df) == N_LONG and df["point"].is_unique and (df["status"] == "ok").all()
    again = df.set_index("point").loc[first["point"], "finished"]
    assert (again.to_numpy() == first.set_index("point")["finished"].to_numpy()).all()   # not rendered again


def _dask_pair(tmp: Path, workers: int):
    """A real `dask scheduler` and `dask worker` (with its nanny) on 127.0.0.1, as subprocesses."""
    dask = str(Path(sys.executable).parent / "dask")
    info = tmp / "scheduler.json"
    env = dict(os.environ)
    sched = subprocess.Popen([dask, "scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
                              "--scheduler-file", str(info)], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                             start_new_session=True, env=env)
    deadline = time.time() + 60
    while not info.exists() and time.time() < deadline:
        time.sleep(0.1)
    worker = subprocess.Popen([dask, "worker", "--scheduler-file", str(info), "--nworkers", str(workers),
                               "--nthreads", "1", "--no-dashboard"], stdout=subprocess.DEVNULL,
                              stderr=subprocess.DEVNULL, start_new_session=True, env=env)
    from dask.distributed import Client

    client = Client(scheduler_file=str(info), timeout="60s")
    client.wait_for_workers(workers, timeout=60)
    return sched, worker, client


def test_dask_cluster_and_worker_killed_mid_point(baseline, tmp_path):
    path, _, df, _ = baseline
    sched, worker, client = _dask_pair(tmp_path, workers=2)
    try:
        address = client.scheduler.address
        # the same rows as the process pool
        _same_rows(run_sweep(path, tmp_path / "dask", scheduler=address, progress=False, report=False), df)
        # a worker process killed (SIGKILL) while points run: Dask reruns its task; nothing is lost
        long_path, out = _long(tmp_path), tmp_path / "killed"
        pids = client.run(os.getpid)
        killed = []

        def killer():
            deadline = time.time() + 60
            while time.time() < deadline and not list((out / "results.parquet").glob("point-*.parquet")):
                time.sleep(0.01)
            victim = next(iter(pids.values()))
            os.kill(victim, signal.SIGKILL)
            killed.append(victim)

        t = threading.Thread(target=killer)
        t.start()
        got = run_sweep(long_path, out, scheduler=address, progress=False, report=False)
        t.join()
        assert killed and len(got) == N_LONG and got["point"].is_unique
        assert (got["status"] == "ok").all(), got.loc[got["status"] != "ok", "error"].tolist()
        assert len(set(client.run(os.getpid).values()) & set(killed)) == 0   # the nanny started a fresh one
    finally:
        client.close()
        for p in (worker, sched):
            os.killpg(p.pid, signal.SIGKILL)
            p.wait()


def test_local_cluster_gives_the_pool_rows(baseline, tmp_path):
    path, _, df, _ = baseline
    _same_rows(run_sweep(path, tmp_path / "local", scheduler="local", workers=2, progress=False, report=False), df)


def test_dask_batches_shrink_to_single_points():
    # 100 points on 2 threads, ceil(left / 4) capped at 8, worked by hand: nine tasks of 8 (left 100 down to 36),
    # then left 28 -> 7, 21 -> 6, 15 -> 4, 11 -> 3, 8 -> 2, 6 -> 2, and 4, 3, 2, 1 -> 1 each
    sizes, left = [], 100
    while left:
        sizes.append(guided_batch(left, 2))
        left -= sizes[-1]
    assert sizes == [8] * 9 + [7, 6, 4, 3, 2, 2, 1, 1, 1, 1]
    assert guided_batch(5, 64) == 1 and guided_batch(10**6, 1) == POINTS_PER_TASK == 8


def _kill_a_pool_worker(out: Path, before: int, killed: list) -> None:
    """Once a new row lands in ``out``, SIGKILL one of this process's pool workers (it is mid-point: the pool
    always has the next point queued)."""
    deadline = time.time() + 60
    while time.time() < deadline and len(list((out / "results.parquet").glob("point-*.parquet"))) <= before:
        time.sleep(0.01)
    workers = _pool_workers()
    if workers:
        os.kill(workers[0], signal.SIGKILL)
        killed.append(workers[0])


def _pool_workers() -> list[int]:
    """This process's multiprocessing (spawn) children, from /proc."""
    me = os.getpid()
    kids = []
    for task in Path(f"/proc/{me}/task").iterdir():
        kids += [int(x) for x in (task / "children").read_text().split()]
    return _spawned(kids)


def test_failed_points_are_error_rows_then_rerun(tmp_path, capsys):
    from adsref.cli import main

    # one of the two cached Mitsuba references is unreadable: its 4 points fail in the workers (retried once),
    # become error rows with the message, and the sweep finishes the other 4
    path = write(tmp_path, GRID)
    plan = make_plan(load_sweep(path))
    bad_key = plan.points[0].reference
    (tmp_path / "out" / "references").mkdir(parents=True)
    (tmp_path / "out" / "references" / f"{bad_key}.npz").write_bytes(b"not an npz file")
    code = main(["sweep", str(path), "--out", str(tmp_path / "out"), "--workers", "1", "--retries", "1"])
    err = capsys.readouterr().err.strip().splitlines()
    last = err[-1]
    # not a terminal: one progress line per finished point
    assert sum(line.startswith("point ") and "/8 " in line for line in err) == 8
    df = load_results(tmp_path / "out")
    bad = df[df["status"] == "error"]
    assert code == 1 and last.endswith("; 4 failed") and len(df) == 8 and len(bad) == 4
    assert (bad["reference"] == bad_key).all() and bad["rmse"].isna().all()
    assert bad["error"].str.contains("after 2 attempts").all()
    # the file removed, a rerun computes the 4 failed points only and replaces their rows
    (tmp_path / "out" / "references" / f"{bad_key}.npz").unlink()
    df2, run = execute(path, tmp_path / "out", workers=1, progress=False, report=False)
    assert run.computed == 4 and run.rendered == 1 and len(df2) == 8 and (df2["status"] == "ok").all()
    assert df2["point"].is_unique


def test_report_opens_in_chromium_without_console_errors(baseline):
    sync_api = pytest.importorskip("playwright.sync_api", reason="playwright is not installed")
    if not Path("/usr/bin/chromium").exists():
        pytest.skip("no Chromium at /usr/bin/chromium")
    _, out, df, _ = baseline
    problems = []
    with sync_api.sync_playwright() as p:
        browser = p.chromium.launch(executable_path="/usr/bin/chromium", args=["--no-sandbox"])
        page = browser.new_page()
        page.on("console", lambda m: problems.append(m.text) if m.type == "error" else None)
        page.on("pageerror", lambda e: problems.append(str(e)))
        page.on("requestfailed", lambda r: problems.append(f"failed: {r.url}"))
        page.goto((out / "index.html").resolve().as_uri())
        page.wait_for_load_state("load")
        images = page.evaluate("Array.from(document.images).map(i => [i.getAttribute('src'), i.naturalWidth])")
        rows = page.evaluate("document.querySelectorAll('#results tbody tr').length")
        browser.close()
    assert problems == []
    srcs = [s for s, _ in images]
    assert "pareto.png" in srcs and "axes.png" in srcs and any(s.startswith("images/pareto0") for s in srcs)
    assert all(w > 0 for _, w in images) and rows == len(df) == 8


def test_deterministic_errors_are_rows_at_once_faults_are_retried(tmp_path):
    from adsref.sweep.executors import PoolExecutor
    from sweep_scenes import failing

    log = tmp_path / "calls.txt"
    ex = PoolExecutor(workers=1, retries=2)
    try:
        for kind in ("scene", "memory", "io"):
            ex.submit(("point", kind), failing, str(log), kind)
        got = {tag[1]: (ok, msg) for tag, ok, msg in ex.completed()}
    finally:
        ex.close()
    calls = log.read_text().split()
    # a scene error and a memory refusal run once, with their own message; the I/O fault 1 + 2 retries
    assert calls.count("scene") == 1 and calls.count("memory") == 1 and calls.count("io") == 3
    assert got["scene"] == (False, "SceneError: s.toml: render.ssaa: expected an integer")
    assert got["memory"] == (False, "MemoryBudgetError: s.toml: render: over the memory budget of 1 MiB")
    assert got["io"][0] is False and got["io"][1].endswith("Input/output error (after 3 attempts)")


def test_a_task_submitted_to_a_pool_a_dead_worker_broke_runs_on_a_fresh_pool():
    """A worker dies between two completions (kill -9, the out-of-memory killer): the pool is broken before
    ``completed`` has seen it, and the next ``submit`` must not raise.  The task runs on a fresh pool (one
    restart) and gives its result; ``abs(-3) = 3`` is the task's own answer."""
    from concurrent.futures.process import BrokenProcessPool

    from adsref.sweep.executors import PoolExecutor

    ex = PoolExecutor(workers=1, retries=2)
    try:
        dead = ex.pool.submit(os._exit, 1)          # outside the executor's books: its worker exits at once
        with pytest.raises(BrokenProcessPool):
            dead.result(timeout=60)
        ex.submit(("point", "after"), abs, -3)
        got = list(ex.completed())
    finally:
        ex.close()
    assert got == [(("point", "after"), True, 3)] and ex.restarts == 1


def test_a_point_over_its_memory_budget_is_an_error_row_and_spares_the_others(tmp_path):
    path = write(tmp_path, '[[axes]]\nkey = "render.max_memory"\nvalues = ["1 MiB", "1 GiB"]')
    df, run = execute(path, tmp_path / "out", workers=1, retries=2, progress=False, report=False)
    bad, good = df.iloc[0], df.iloc[1]
    assert run.failed == 1 and bad["status"] == "error" and good["status"] == "ok" and good["rmse"] > 0
    # the loader's own refusal, stated once (it is not retried: no attempt count)
    assert bad["error"].startswith("MemoryBudgetError: ") and "over the memory budget of 1 MiB" in bad["error"]
    assert "attempts" not in bad["error"] and "worker process died" not in bad["error"]


def _sweep_proc(path: Path, out: Path, *extra: str) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "adsref.cli", "sweep", str(path), "--out", str(out),
                             "--workers", "1", *extra], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            text=True, start_new_session=True)


def test_one_sweep_per_directory(tmp_path):
    import re

    from adsref.sweep.lock import hold

    path = write(tmp_path, GRID)
    out = tmp_path / "out"
    out.mkdir()
    with hold(out):   # this test process holds DIR, as a running sweep does
        # a second sweep: exit 2 at once, one line naming the holder's pid, nothing read or written
        r = subprocess.run([sys.executable, "-m", "adsref.cli", "sweep", str(path), "--out", str(out)],
                           capture_output=True, text=True, timeout=120)
        assert r.returncode == 2 and r.stderr.count("\n") == 1, r.stderr
        assert f"another adsref sweep (pid {os.getpid()}) is running into this directory" in r.stderr
        assert not (out / "results.parquet").exists()
        # two sweeps with --wait: each says it waits, then waits
        procs = [_sweep_proc(path, out, "--wait") for _ in range(2)]
        for p in procs:
            assert p.stderr.readline().startswith(f"adsref: waiting for the sweep running into {out} "
                                                  f"(pid {os.getpid()})")
        time.sleep(1.0)
        assert all(p.poll() is None for p in procs) and not (out / "results.parquet").exists()
    # released: one after the other they run; between them every point is computed once
    computed = []
    for p in procs:
        err = p.communicate(timeout=300)[1]
        assert p.returncode == 0, err
        computed.append(int(re.search(r"sweep: 8 points, (\d+) computed now", err).group(1)))
    assert sorted(computed) == [0, 8]
    df = pd.read_parquet(out / "results.parquet")
    assert len(df) == 8 and df["point"].is_unique and (df["status"] == "ok").all()


def test_a_damaged_result_file_is_set_aside_and_recomputed(baseline, tmp_path, capsys):
    from adsref.cli import main

    path, out, df, _ = baseline
    work = tmp_path / "out"
    shutil.copytree(out, work)
    (part,) = list((work / "results.parquet").glob("part-*.parquet"))   # the compacted 8 rows
    damaged = part.read_bytes()[: part.stat().st_size // 2]
    part.write_bytes(damaged)
    # load_results and --dry-run: one warning line naming the file; the file stays; its points are to do
    assert load_results(work).empty
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"adsref: warning: {part} is damaged")
    assert main(["sweep", str(path), "--out", str(work), "--dry-run"]) == 0
    cap = capsys.readouterr()
    lines = cap.out.strip().splitlines()
    assert sum(" todo " in line for line in lines) == 8 and part.is_file()
    assert len(cap.err.strip().splitlines()) == 1 and str(part) in cap.err
    # the sweep: the file moved to DIR/damaged/ (the same bytes), its 8 points computed again on the kept
    # references, with the rows they had
    df2, run = execute(path, work, workers=1, progress=False, report=False)
    err = capsys.readouterr().err.strip().splitlines()
    moved = work / "damaged" / part.name
    assert len(err) == 1 and err[0].startswith(f"adsref: warning: {part} is damaged") and str(moved) in err[0]
    assert moved.read_bytes() == damaged
    assert run.computed == 8 and run.rendered == 0 and (df2["status"] == "ok").all()
    _same_rows(df2.assign(mitsuba_cached=False), df.assign(mitsuba_cached=False))
    assert pq.read_table(part).num_rows == 8   # compacted again (the same 8 ids: the same name), readable


def test_compact_on_a_compacted_directory_says_so(baseline, tmp_path, capsys):
    from adsref.cli import main

    path, out, _, _ = baseline
    work = tmp_path / "out"
    shutil.copytree(out, work)
    before = sorted(p.name for p in (work / "results.parquet").iterdir())
    assert main(["sweep", str(path), "--out", str(work), "--compact"]) == 0
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0] == (f"{work / 'results.parquet'} is already compacted (its ok rows are in one "
                                        "file, an error row keeps a file of its own): nothing to do")
    assert sorted(p.name for p in (work / "results.parquet").iterdir()) == before


def test_ctrl_c_says_what_is_done_and_how_to_resume(tmp_path):
    import re
    import shlex

    from adsref.cli import main

    path = _long(tmp_path)
    out = tmp_path / "out"
    proc = _sweep_proc(path, out)
    deadline = time.time() + 120
    while time.time() < deadline and len(list((out / "results.parquet").glob("point-*.parquet"))) < 2:
        time.sleep(0.02)
    os.killpg(proc.pid, signal.SIGINT)   # Ctrl-C: a terminal signals the whole job, pool workers included
    err = proc.communicate(timeout=120)[1]
    assert proc.returncode == 130, err
    assert "Traceback" not in err
    m = re.fullmatch(r"adsref: interrupted: (\d+) of 12 points done \((\d+) in this run\); resume with: (.+)",
                     err.strip().splitlines()[-1])
    assert m, err
    ok = pd.read_parquet(out / "results.parquet")
    assert int(m.group(1)) == int(m.group(2)) == len(ok) == (ok["status"] == "ok").sum() >= 2
    command = shlex.split(m.group(3))
    assert command == ["adsref", "sweep", str(path), "--out", str(out), "--workers", "1"]
    # the command printed resumes: only the rest is computed
    assert main(command[1:]) == 0
    df = load_results(out)
    assert len(df) == N_LONG and df["point"].is_unique and (df["status"] == "ok").all()
    kept = df.set_index("point").loc[ok["point"], "finished"].to_numpy()
    assert (kept == ok["finished"].to_numpy()).all()


def test_the_sweep_lock_on_a_read_only_lock_file_and_on_a_file_system_without_locks(tmp_path, monkeypatch):
    """Another user's 0644 lock file in a shared folder: locked through a read-only descriptor (flock needs no
    write access), so the sweep runs; a file system whose flock fails (ENOLCK) is one line naming --out, not a
    traceback (before: both an internal error).  Simulated: os.open refuses O_RDWR, fcntl.flock raises ENOLCK."""
    import errno
    import os

    from adsref.errors import SceneError
    from adsref.sweep import lock

    real_open = os.open

    def no_write(path, flags, *mode):
        if flags & os.O_RDWR:
            raise PermissionError(errno.EACCES, "Permission denied", str(path))
        return real_open(path, flags, *mode)

    (tmp_path / lock.LOCK).write_text("")
    monkeypatch.setattr(lock.os, "open", no_write)
    with lock.hold(tmp_path):
        assert (tmp_path / lock.LOCK).read_text() == ""        # held, with no pid written
    monkeypatch.setattr(lock.os, "open", real_open)

    def no_locks(fd, op):
        raise OSError(errno.ENOLCK, "No locks available")

    monkeypatch.setattr(lock.fcntl, "flock", no_locks)
    with pytest.raises(SceneError, match=r"--out: cannot lock .*No locks available"):
        with lock.hold(tmp_path):
            pass


def test_an_unreadable_results_file_is_an_error_not_damage(tmp_path, monkeypatch):
    """A results file pyarrow may not open (permission denied: another user's) is one line naming it and stays
    where it is; only a file pyarrow cannot parse is damage, moved to DIR/damaged/ and recomputed (before:
    both were moved aside).  Simulated: pq.read_table raises PermissionError (root reads every file)."""
    from adsref.errors import SceneError
    from adsref.sweep import store

    f = tmp_path / "point-0.parquet"
    f.write_bytes(b"PAR1")

    def denied(path, *a, **k):
        raise PermissionError(13, "Permission denied", str(path))

    monkeypatch.setattr(store.pq, "read_table", denied)
    with pytest.raises(SceneError, match="cannot read this results file: permission denied"):
        store.read_rows(f)
    monkeypatch.undo()
    with pytest.raises(store.DamagedFile):      # four bytes are no Parquet file: damage
        store.read_rows(f)
    assert f.exists()
