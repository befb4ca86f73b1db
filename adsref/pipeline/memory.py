"""Allocator tuning for large numpy temporaries.

Rendering allocates many short-lived arrays of megabytes.  glibc serves
those with ``mmap`` and returns them to the system on ``free``, so every new
temporary pays one page fault per 4 KiB page, which on virtual machines costs
more than the arithmetic (measured here: a 10 MB temporary, 12 ms of faults
against 1 ms of work).  :func:`tune_allocator` raises glibc's mmap and trim
thresholds so freed memory is reused: the process keeps its peak heap instead
of returning it at once.  The CLI and the benchmarks call it; library users
may.  It does nothing where glibc is absent, or with ``ADSREF_TUNE_MALLOC=0``.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import os

_M_TRIM_THRESHOLD = -1
_M_TOP_PAD = -2
_M_MMAP_THRESHOLD = -3
_done = False


def tune_allocator() -> bool:
    """Raise glibc's ``M_MMAP_THRESHOLD`` (to its 32 MiB maximum) and ``M_TRIM_THRESHOLD`` (64 MiB kept); True if
    applied."""
    global _done
    if _done:
        return True
    if os.environ.get("ADSREF_TUNE_MALLOC", "1") == "0":
        return False
    try:
        mallopt = _libc().mallopt
    except (OSError, AttributeError):
        return False
    ok = (mallopt(_M_MMAP_THRESHOLD, 32 << 20) == 1) & (mallopt(_M_TRIM_THRESHOLD, 64 << 20) == 1) \
        & (mallopt(_M_TOP_PAD, 16 << 20) == 1)
    _done = bool(ok)
    return _done


def _libc() -> ctypes.CDLL:
    """glibc, by its soname first (already loaded: microseconds), else as ``ctypes.util.find_library`` finds the C
    library (it runs ``ldconfig -p``: about 3 ms, a CLI run's whole allocator tuning before)."""
    try:
        return ctypes.CDLL("libc.so.6")
    except OSError:
        return ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
