"""One sweep at a time per results directory: an OS file lock on ``DIR/.sweep.lock``.

``fcntl.flock(LOCK_EX)`` on that file is held from before the results are read
until the report is written; the holder writes its pid into the file, so the
next sweep into ``DIR`` can name it.  The kernel drops the lock when its holder
exits, also on ``kill -9``, so a stale lock cannot outlive a crash.  The file
stays (it is empty once its sweep ends): removing it would let a sweep waiting
on the old file and a new one on a fresh file both hold "the" lock.  On NFS,
Linux emulates ``flock`` with byte-range locks, which the server arbitrates.
"""

from __future__ import annotations

import fcntl
import os
import sys
import time
from contextlib import contextmanager
from pathlib import Path

from adsref.errors import SceneError, SweepBusyError

LOCK = ".sweep.lock"


def holder(fd: int) -> int | None:
    """The pid written in the lock file (None if its holder has not written it yet, within 0.5 s)."""
    for _ in range(10):
        text = os.pread(fd, 64, 0).decode(errors="replace").strip()
        if text.isdigit():
            return int(text)
        time.sleep(0.05)
    return None


@contextmanager
def hold(out: str | Path, wait: bool = False, stream=None):
    """Hold ``out``'s sweep lock for the ``with`` block.  Held by another process: a :class:`SweepBusyError`
    naming its pid, or, with ``wait``, one line on ``stream`` (stderr) and a wait until it is released."""
    out = Path(out)
    writable = True
    try:
        try:
            fd = os.open(out / LOCK, os.O_RDWR | os.O_CREAT, 0o666)   # the umask applies, as to every output
        except PermissionError:   # another user's lock file in a shared folder: flock works on a read-only file
            fd, writable = os.open(out / LOCK, os.O_RDONLY), False
    except OSError as exc:
        raise SceneError(str(out), "--out",
                         f"cannot open the sweep's lock file {out / LOCK}: {exc.strerror}") from None
    held = False
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as exc:
            if not isinstance(exc, BlockingIOError):   # ENOLCK: a file system without locks
                raise SceneError(str(out), "--out", f"cannot lock {out / LOCK}: {exc.strerror} (one sweep per "
                                                    "directory needs a file system with flock)") from None
            pid = holder(fd)
            if not wait:
                raise SweepBusyError(str(out), pid) from None
            who = f"pid {pid}" if pid is not None else "its pid not written yet"
            print(f"adsref: waiting for the sweep running into {out} ({who}) to end", file=stream or sys.stderr,
                  flush=True)
            fcntl.flock(fd, fcntl.LOCK_EX)
        held = True
        if writable:              # (a read-only lock file cannot name its holder: the next sweep says so)
            os.ftruncate(fd, 0)
            os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        yield
    finally:
        try:
            if held and writable:
                os.ftruncate(fd, 0)   # no stale pid once this sweep ends
        finally:
            os.close(fd)              # closing the last descriptor releases the lock
