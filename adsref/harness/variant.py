"""Choosing the Mitsuba 3 variant: ``llvm_ad_rgb`` where a working LLVM (16 or newer) is found, else ``scalar_rgb``.

drjit's LLVM backend needs LLVM 16+ at run time; Debian's default LLVM 15 makes
it crash ("Cannot select fminimum"), so LLVM is only used when a library of
version 16 or newer is found (``DRJIT_LIBLLVM_PATH`` if set, else the usual
system locations: :func:`adsref.backends.runtime.find_llvm`).  Debian's ``libllvm19`` works
(``apt-get install -y libllvm19``).
This module never imports Mitsuba unless :func:`load_mitsuba` is called.
"""

from __future__ import annotations

import os
import sys

from adsref.backends.runtime import find_llvm  # noqa: F401  (the one LLVM search, re-exported)

VARIANTS = ("scalar_rgb", "llvm_ad_rgb")
_chosen: tuple[str, str] | None = None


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
