"""drjit's LLVM runtime, found and started once per process: where LLVM 16+ is, drjit imported on first use, and the
one line said when the renderer falls back to numpy for want of it.

drjit's LLVM backend needs LLVM 16+ at run time; Debian's default LLVM 15 makes
it crash ("Cannot select fminimum"), so LLVM is only used when a library of
version 16 or newer is found (``DRJIT_LIBLLVM_PATH`` if set, else the usual
system locations).  Debian's ``libllvm19`` works (``apt-get install -y libllvm19``).
The Mitsuba harness reads the same search (:mod:`adsref.harness.variant`).

A leaf: nothing of adsref is imported here, and drjit only by :func:`drjit_llvm`.
"""

from __future__ import annotations

import functools
import glob
import os
import re
import sys
import threading

_SEARCH = ("/usr/lib/x86_64-linux-gnu", "/usr/lib/aarch64-linux-gnu", "/usr/lib64", "/usr/lib", "/usr/local/lib")
_state: tuple | None = None
_told = False

# Held by every thread while it records or evaluates drjit kernels of a render (the span kernel on the band
# workers, the shading and resolve on the calling thread), so that one thread's kernels run at a time, each on
# drjit's pool of every core.  Evaluated from two Python threads at once, one sample in a few hundred thousand
# of the span kernel's visibility came out with another triangle, in about one render in five (a band of a
# ball at ssaa 44: tests/test_every_size.py's slow profile); with the lock, none in 80.
KERNELS = threading.RLock()


def _llvm_version(path: str) -> int | None:
    m = re.search(r"LLVM-?(\d+)", os.path.basename(path))
    return int(m.group(1)) if m else None


def find_llvm() -> tuple[str | None, str]:
    """``(path, why)``: an LLVM 16+ shared library for drjit, or None and the reason."""
    env = os.environ.get("DRJIT_LIBLLVM_PATH")
    if env:
        if not os.path.isfile(env):
            return None, f"DRJIT_LIBLLVM_PATH={env} does not exist"
        version = _llvm_version(env)
        if version is not None and version < 16:
            return None, f"DRJIT_LIBLLVM_PATH={env} is LLVM {version} (drjit needs 16 or newer)"
        return env, f"DRJIT_LIBLLVM_PATH={env}"
    found = []
    for d in _SEARCH:
        for path in glob.glob(os.path.join(d, "libLLVM-*.so*")) + glob.glob(os.path.join(d, "llvm-*/lib/libLLVM*.so*")):
            v = _llvm_version(path)
            if v is not None:
                found.append((v, path))
    good = sorted((v, p) for v, p in found if v >= 16)
    if good:
        v, p = good[-1]
        return p, f"LLVM {v} at {p}"
    old = sorted({v for v, _ in found})
    have = f" (found LLVM {', '.join(map(str, old))} only)" if old else ""
    return None, f"no LLVM 16 or newer{have}; apt-get install -y libllvm19 enables llvm_ad_rgb"


@functools.cache
def llvm_found() -> bool:
    """Whether an LLVM 16+ library is there (looked up once per process: the search reads the file system)."""
    return find_llvm()[0] is not None


def drjit_llvm():
    """``(drjit module or None, why)``: drjit with a working LLVM backend, imported on first use only."""
    global _state
    if _state is None:
        path, why = find_llvm()
        if path is None:
            _state = (None, why)
        else:
            os.environ.setdefault("DRJIT_LIBLLVM_PATH", path)
            try:
                import drjit as dr
                ok = dr.has_backend(dr.JitBackend.LLVM)
            except Exception as exc:  # an import or LLVM initialisation failure: numpy shades instead
                _state = (None, f"drjit's LLVM backend failed ({exc})")
            else:
                _state = (dr, why) if ok else (None, f"drjit found no usable LLVM backend ({why})")
    return _state


def drjit_modules():
    """``(dr, drjit.llvm)``, or RuntimeError where drjit's LLVM backend is not available."""
    dr, why = drjit_llvm()
    if dr is None:
        raise RuntimeError(f"drjit's LLVM backend is not available: {why}")
    import drjit.llvm as L
    return dr, L


def filled(dr, T, value, n: int):
    """An evaluated drjit array of ``n`` copies of ``value`` (type ``T``), written by a kernel on every core: a
    scatter target.  (``dr.zeros``/``dr.full`` are literals that drjit fills with a memset on one thread when a
    scatter first writes into them: about three times slower for an image.)

    Scatter-reductions into such per-pixel or per-texel targets pass ``mode=dr.ReduceMode.Local`` (atomics,
    merged within a SIMD packet) or, where lanes seldom meet (the runs' span ends), ``Direct`` (an atomic a lane,
    no merging loop): drjit's ``Auto`` mode *expands* any target of at most 2^20 entries into one copy
    per thread (a memset of threads x size, then a reduction and a copy back), which suits a counter but, for a
    1024^2 band, costs about 3 ms and 8 MB of fresh memory against the few conflicts spans have."""
    out = dr.full(T, value, n) + dr.opaque(T, 0)
    dr.eval(out)
    return out


def started() -> bool:
    """Whether this process has already started drjit (or found it missing): its start-up is paid."""
    return _state is not None


def tell_fallback(why: str) -> None:
    """One line on stderr, once per process, when ``auto`` cannot use the kernel for want of LLVM."""
    global _told
    if not _told:
        print(f"adsref: Phong shading on numpy (one core): {why}", file=sys.stderr)
        _told = True
