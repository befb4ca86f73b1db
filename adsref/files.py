"""Output files: checked before any work, written under a temporary name in the same directory, renamed into place.

This module imports nothing of adsref but :mod:`adsref.errors`, so any layer (scene export, the Mitsuba
harness, reports, sweeps, studies) may use it.  Every file adsref writes goes through :func:`atomic_path`.

Checks.  :func:`check_output_file` and :func:`check_output_dir` run before a render starts: a missing or
unwritable parent, a directory where a file should go (or a file where a directory should), an unknown
suffix are one-line :class:`OutputError` (exit 2).  The check creates missing parent directories (with the
mode ``mkdir`` gives any program: ``0o777`` less the umask) and probes the directory by creating and removing
a temporary file there, so read-only file systems (``/proc``, a read-only mount) are found too, also as root.

Atomic writes.  :func:`atomic_path` gives the writer a temporary name beside the target: it starts with
``.`` (dataset discovery, such as Arrow's, ignores such names, so a Parquet directory never lists a half-written
file) and ends in the target's suffix (writers that pick the format by suffix still work).  Only a complete
file is renamed onto the target (``os.replace``, atomic on POSIX), so a full disk or a kill leaves the old
file or none, never a truncated one; on any exception the temporary file is removed.  ``fsync=True`` also
flushes the file and its directory to the device before returning (for files that must outlive a power cut,
not only a killed process).

Modes.  A written file gets the mode any other program's would: a new file ``0o666`` less the umask (the
temporary file is created with ``os.open(..., 0o666)``, so the kernel applies the umask, or the directory's
default ACL; the umask is never read, which would not be thread-safe); an overwritten file keeps the mode it
had (copied onto the temporary file before the rename).

Errors.  A write that fails for lack of space (or an I/O error) is :class:`OutputWriteError` (exit 1: the path
was good, the machine failed); one refused by the path is ``OutputError`` (exit 2).
"""

from __future__ import annotations

import errno
import os
import secrets
import stat
from contextlib import contextmanager
from pathlib import Path

from adsref.errors import SceneError

_DEVICE_ERRORS = {errno.ENOSPC, errno.EDQUOT, errno.EFBIG, errno.EIO}
_NAME_MAX = 255   # bytes in one file name on Linux, macOS and the BSDs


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
    _writable_dir(_parent(out), out, flag)
    return out


def check_output_dir(path: str | Path, flag: str = "--out") -> Path:
    """The output directory ``path``, checked before any work: not an existing file, creatable and writable."""
    out = Path(path)
    if out.exists() and not out.is_dir():
        raise OutputError(out, "exists and is not a directory", flag)
    _writable_dir(out, out, flag)
    return out


def _parent(path: Path) -> Path:
    return path.parent if str(path.parent) else Path(".")


def _writable_dir(directory: Path, target: Path, flag: str) -> None:
    for parent in (directory, *directory.parents):   # a file where a directory should be
        if parent.exists() and not parent.is_dir():
            raise OutputError(target, f"{parent} is not a directory", flag)
        if parent.exists():
            break
    try:
        directory.mkdir(parents=True, exist_ok=True)
        probe = _create_temp(directory / ".adsref-probe")
        os.unlink(probe)
    except OSError as exc:
        raise OutputError(target, f"cannot write in {directory}: {exc.strerror or exc}", flag) from None


def _temp_name(path: Path) -> str:
    """``.STEM.RANDOM.tmpSUFFIX``, shortened to fit one file name."""
    suffix = path.suffix if len(os.fsencode(path.suffix)) <= 32 else ""
    stem = path.name[:len(path.name) - len(suffix)] if suffix else path.name
    token = secrets.token_hex(4)
    while True:
        name = f".{stem}.{token}.tmp{suffix}"
        if len(os.fsencode(name)) <= _NAME_MAX or not stem:
            return name
        stem = stem[:-1]


def _create_temp(path: Path) -> Path:
    """A new empty file beside ``path`` with a name of its own, mode ``0o666`` less the umask (the kernel's)."""
    flags = os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_CLOEXEC", 0)
    for _ in range(100):
        tmp = _parent(path) / _temp_name(path)
        try:
            os.close(os.open(tmp, flags, 0o666))
        except FileExistsError:
            continue
        return tmp
    raise FileExistsError(errno.EEXIST, "no free temporary name", str(path))


def _keep_mode(path: Path, tmp: Path) -> None:
    """An existing target's permission bits onto the temporary file (a new target keeps the kernel's mode)."""
    try:
        mode = stat.S_IMODE(os.stat(path).st_mode)
    except FileNotFoundError:
        return
    os.chmod(tmp, mode)


def _fsync(path: Path, directory: bool = False) -> None:
    fd = os.open(path, os.O_RDONLY | (getattr(os, "O_DIRECTORY", 0) if directory else 0))
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


@contextmanager
def atomic_path(path: str | Path, *, fsync: bool = False):
    """Yield a temporary path beside ``path`` (name starting with ``.``, same suffix, already created empty with
    the umask's mode) for the caller to write; on success give it the mode an overwritten ``path`` had and
    rename it onto ``path``, on any exception remove it.  ``fsync``: flush file and directory to the device.
    ``OSError`` becomes :class:`OutputWriteError` (no space, I/O) or :class:`OutputError` (the path refused)."""
    path = Path(path)
    tmp = None
    try:
        tmp = _create_temp(path)
        yield tmp
        _keep_mode(path, tmp)
        if fsync:
            _fsync(tmp)
        os.replace(tmp, path)
        tmp = None
        if fsync:
            _fsync(_parent(path), directory=True)
    except BaseException as exc:
        if tmp is not None:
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
        st = os.statvfs(_parent(path))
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


def write_text(path: str | Path, text: str, encoding: str = "utf-8", *, fsync: bool = False) -> None:
    """A text file (HTML, JSON, Markdown) written atomically."""
    with atomic_path(path, fsync=fsync) as tmp:
        tmp.write_text(text, encoding=encoding)


def write_bytes(path: str | Path, data: bytes, *, fsync: bool = False) -> None:
    """A binary file written atomically."""
    with atomic_path(path, fsync=fsync) as tmp:
        tmp.write_bytes(data)


def move_aside(path: str | Path, folder: str | Path) -> Path:
    """Move ``path`` into ``folder`` (made if missing) under a name no earlier file there has (``NAME``, then
    ``STEM.1.SUFFIX``, ...), by one rename on the same file system; returns where it went.  For files a program
    sets aside rather than deletes (a damaged results file, kept for a bug report)."""
    path, folder = Path(path), Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    dest, n = folder / path.name, 1
    while dest.exists():
        dest, n = folder / f"{path.stem}.{n}{path.suffix}", n + 1
    os.replace(path, dest)
    return dest
