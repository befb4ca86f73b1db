"""Choosing the Mitsuba 3 variant: ``llvm_ad_rgb`` where a working LLVM (16 or newer) is found, else ``scalar_rgb``.

drjit's LLVM backend needs LLVM 16+ at run time; Debian's default LLVM 15 makes
it crash ("Cannot select fminimum"), so LLVM is only used when a library of
version 16 or newer is found (``DRJIT_LIBLLVM_PATH`` if set, else the usual
system locations).  Debian's ``libllvm19`` works (``apt-get install -y libllvm19``).
This module never imports Mitsuba unless :func:`load_mitsuba` is called.
"""

from __future__ import annotations

import glob
import os
import re
import sys

VARIANTS = ("scalar_rgb", "llvm_ad_rgb")
_SEARCH = ("/usr/lib/x86_64-linux-gnu", "/usr/lib/aarch64-linux-gnu", "/usr/lib64", "/usr/lib", "/usr/local/lib")
_chosen: tuple[str, str] | None = None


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


def variant_line(variant: str, why: str) -> str:
    """The one wording of the variant line, whichever way the variant was chosen: ``Mitsuba variant V: why``."""
    return f"Mitsuba variant {variant}: {why}"


def choose_variant(requested: str | None = None) -> tuple[str, str]:
    """``(variant, message)``; ``requested`` forces a variant (``--variant``)."""
    if requested is not None:
        if requested.startswith("llvm"):
            path, why = find_llvm()
            if path is not None:
                os.environ["DRJIT_LIBLLVM_PATH"] = path
            else:
                return requested, variant_line(requested, f"requested (warning: {why}; drjit may crash)")
        return requested, variant_line(requested, "requested")
    path, why = find_llvm()
    if path is None:
        return "scalar_rgb", variant_line("scalar_rgb", why)
    os.environ["DRJIT_LIBLLVM_PATH"] = path
    return "llvm_ad_rgb", variant_line("llvm_ad_rgb", why)


def load_mitsuba(requested: str | None = None, quiet: bool = False):
    """Import Mitsuba with the chosen variant set; prints the one line saying which (to stderr) once."""
    global _chosen
    variant, message = choose_variant(requested)
    try:
        import mitsuba as mi
    except ImportError as exc:  # the optional dependency is missing
        raise RuntimeError("Mitsuba is not installed; it is one of adsref's dependencies: "
                           "pip install 'mitsuba==3.9.1' (or reinstall adsref: pip install -e .)") from exc
    if variant not in mi.variants():
        raise ValueError(f"Mitsuba variant {variant!r} is not available; this build has {', '.join(mi.variants())}")
    mi.set_variant(variant)
    if _chosen != (variant, message) and not quiet:
        print(f"adsref: {message}", file=sys.stderr)
    _chosen = (variant, message)
    return mi
