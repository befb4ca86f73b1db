"""Output files: checked before any work, written to a temporary name in the same directory and renamed into place.

:func:`check_output_file` and :func:`check_output_dir` run before a render
starts: a missing or unwritable parent, a directory where a file should go (or
a file where a directory should), an unknown suffix are one-line
:class:`OutputError` (exit 2).  The check creates missing parent directories
and probes the directory by creating and removing a temporary file there, so
read-only file systems (``/proc``, a read-only mount) are found too, also as root.

:func:`atomic_path` gives writers a temporary name beside the target (same
suffix, so writers that pick the format by suffix still work); only a complete
file is renamed onto the target (``os.replace``, atomic on POSIX), so a full
disk or a kill leaves the old file or none, never a truncated one.  A write that
fails for lack of space (or an I/O error) is :class:`OutputWriteError` (exit 1:
the path was good, the machine failed); one refused by the path is ``OutputError``.
"""

from __future__ import annotations

import errno
import os
import tempfile
from contextlib import contextmanager
from pathlib import Path

from adsref.errors import SceneError

_DEVICE_ERRORS = {errno.ENOSPC, errno.EDQUOT, errno.EFBIG, errno.EIO}


class OutputError(SceneError):
    """An output path that cannot be written (exit 2): names the path and why."""

    def __init__(self, path, message: str, flag: str = "-o"):
        super().__init__(str(path), flag, message)


class OutputWriteError(Exception):
    """A write that failed on a good path: disk full, quota, I/O error (exit 1, one line)."""


def check_output_file(path: str | Path, suffixes, flag: str = "-o") -> Path:
    """The output file ``path``, checked before any work: a known suffix, not a directory, its directory
    writable (created if missing)."""
    out = Path(path)
    if out.is_dir():
        raise OutputError(out, "is a directory; expected a file name", flag)
    if out.suffix.lower() not in suffixes:
        raise OutputError(out, f"expected an output ending in {', '.join(suffixes)}, got \"{out.name}\"", flag)
    _writable_dir(out.parent if str(out.parent) else Path("."), out, flag)
    return out


def check_output_dir(path: str | Path, flag: str = "--out") -> Path:
    """The output directory ``path``, checked before any work: not an existing file, creatable and writable."""
    out = Path(path)
    if out.exists() and not out.is_dir():
        raise OutputError(out, "exists and is not a directory", flag)
    _writable_dir(out, out, flag)
    return out


def _writable_dir(directory: Path, target: Path, flag: str) -> None:
    for parent in (directory, *directory.parents):   # a file where a directory should be
        if parent.exists() and not parent.is_dir():
            raise OutputError(target, f"{parent} is not a directory", flag)
        if parent.exists():
            break
    try:
        directory.mkdir(parents=True, exist_ok=True)
        fd, probe = tempfile.mkstemp(dir=directory, prefix=".adsref-probe-")
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise OutputError(target, f"cannot write in {directory}: {exc.strerror or exc}", flag) from None


@contextmanager
def atomic_path(path: str | Path):
    """Yield a temporary path beside ``path`` (same suffix); on success rename it onto ``path``, on any failure
    remove it.  ``OSError`` becomes :class:`OutputWriteError` (no space, I/O) or :class:`OutputError`."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent if str(path.parent) else ".", prefix=f".{path.stem}.",
                               suffix=f".tmp{path.suffix}")
    os.close(fd)
    try:
        yield Path(tmp)
        os.replace(tmp, path)
    except BaseException as exc:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        if isinstance(exc, OSError):
            raise write_error(path, exc) from None
        if isinstance(exc, Exception) and _disk_full(path):   # a library that reports ENOSPC as its own error
            raise OutputWriteError(f"{path}: writing failed: no space left on device ({exc}; nothing was left at "
                                   "that path)") from None
        raise


def _disk_full(path: Path) -> bool:
    try:
        st = os.statvfs(path.parent if str(path.parent) else ".")
    except OSError:
        return False
    return st.f_bavail * st.f_frsize < (1 << 20)


def write_error(path: Path, exc: OSError) -> Exception:
    """The one-line error for a failed write: device errors are exit 1, path errors exit 2."""
    reason = exc.strerror or str(exc)
    if exc.errno is None and _disk_full(path):   # numpy's short write: "N requested and M written"
        reason = f"no space left on device ({reason})"
    if exc.errno in _DEVICE_ERRORS or (exc.errno is None and _disk_full(path)):
        return OutputWriteError(f"{path}: writing failed: {reason} (nothing was left at that path)")
    return OutputError(path, f"cannot write: {reason}")


def write_text(path: str | Path, text: str) -> None:
    """A text file (HTML, JSON, Markdown) written atomically."""
    with atomic_path(path) as tmp:
        tmp.write_text(text)


def write_bytes(path: str | Path, data: bytes) -> None:
    """A binary file written atomically."""
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)
