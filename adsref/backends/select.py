"""Which backend runs each stage of a render, chosen once from what the scene needs, with the reason.

Stages with two implementations: triangle setup (:mod:`adsref.pipeline.raster` or
:mod:`adsref.backends.drjit_setup`, :func:`setup_backend`),
the span solver (:func:`adsref.pipeline.raster.rasterize_spans`'s numpy
``_spans`` or :class:`adsref.backends.drjit_raster.SpanKernel`) and sample shading
(:class:`adsref.backends.numpy_shading.NumpyShading` over the mode's numpy shader, or the mode's kernel:
:class:`adsref.backends.drjit_phong.PhongKernel`, or :mod:`adsref.backends.drjit_modes` for Gouraud, flat and
unlit).  ``backend`` (``render(backend=...)``, else
``ADSREF_BACKEND``, else ``"auto"``): ``"numpy"``, the reference; ``"drjit"``, the kernels (an error where the
scene needs what they lack); ``"auto"``, the kernels where drjit's LLVM backend works and the scene is
supported, else numpy.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Callable

from adsref.backends import drjit_phong
from adsref.backends.drjit_modes import FlatKernel, GouraudKernel, UnlitKernel
from adsref.backends import drjit_setup
from adsref.backends.drjit_raster import SpanKernel
from adsref.backends.numpy_shading import NumpyShading
from adsref.harness.variant import find_llvm
from adsref.pipeline import raster
from adsref.pipeline.raster import Triangles
from adsref.pipeline.schedule import thread_count
from adsref.shaders.context import ShadingContext


# A process's first kernel render pays drjit's start-up (import, LLVM, thread pool) and the kernel's compilation
# or its load from drjit's disk cache; the kernel then saves about this much numpy time per sample (per light in
# Phong shading), measured on 2 cores by comparisons/bench_backends.py.
STARTUP_S = 0.25
SAVED_S_PER_SAMPLE = 15e-9
SAVED_S_PER_SAMPLE_LIGHT = 10e-9
# triangle setup on the kernels (adsref.backends.drjit_setup) against numpy's: the 1.3M-triangle mesh of
# comparisons/bench_raster.py set up in 400-1000 ms by numpy and 100-250 ms by drjit, about 300-600 ns a face
SAVED_S_PER_TRIANGLE = 200e-9
_forgone = [0.0]   # the kernels' savings this process forwent by keeping first renders on numpy


def one_shot_note(scene, triangles: int = 0) -> str | None:
    """Why ``auto`` shades this render with numpy although the kernel could (None where the kernel pays): in a
    process that has not started drjit, an image whose kernel saving (with ``triangles``, the setup's saving
    too), added to the savings earlier renders of the process forwent, is still below drjit's start-up."""
    if drjit_phong.started() or not _llvm_found():   # paid already, or no LLVM: nothing to weigh
        return None
    saving = _saving(scene, triangles)
    if saving + _forgone[0] >= STARTUP_S:
        return None
    return (f"first renders of this process: numpy is faster here than starting drjit (the kernel would save "
            f"about {saving * 1e3:.0f} ms against about {STARTUP_S * 1e3:.0f} ms of start-up)")


@functools.cache
def _llvm_found() -> bool:
    """Whether an LLVM 16+ library is there (looked up once per process: the search reads the file system)."""
    return find_llvm()[0] is not None


def first_render(requested: str | None, scene, triangles: int = 0) -> str | None:
    """``auto``'s one-shot decision for a render, made once (:func:`one_shot_note`) and recorded: a process that
    keeps rendering small images adds up the savings it forwent, and starts drjit once they pay its start-up."""
    if drjit_phong.backend_choice(requested) != "auto":
        return None
    note = one_shot_note(scene, triangles)
    if note:
        _forgone[0] += _saving(scene, triangles)
    return note


def _saving(scene, triangles: int) -> float:
    """The kernels' estimated saving on a render, in seconds."""
    rs = scene.render
    samples = rs.width * rs.height * rs.ssaa ** 2
    lights = len(scene.lights) if rs.shading == "phong" else 0
    return samples * (SAVED_S_PER_SAMPLE + SAVED_S_PER_SAMPLE_LIGHT * lights) + triangles * SAVED_S_PER_TRIANGLE


@dataclass
class Backends:
    """``shading``: the sample-shading backend; ``span_solver``: the drjit span solver, or None for numpy's;
    ``name`` and ``note`` go to ``stats["backend"]`` and ``stats["backend_note"]`` (why not the kernel)."""

    shading: object
    span_solver: Callable | None
    name: str
    note: str


def select(requested: str | None, ctx: ShadingContext, shader, tris: Triangles, height: int,
           deferred: str | None = None) -> Backends:
    """The backends of one render: ``shader`` is the numpy shader of the scene's shading mode; ``deferred`` the
    note of :func:`first_render` where ``auto`` keeps this render on numpy."""
    choice = drjit_phong.backend_choice(requested)
    numpy = NumpyShading(shader, thread_count())
    if choice == "numpy":
        return Backends(numpy, None, numpy.name, "")
    if choice == "auto" and deferred:
        return Backends(numpy, None, numpy.name, deferred)
    dr, why = drjit_phong.drjit_llvm()
    reason = drjit_phong.unsupported(ctx.scene, ctx) if dr is not None else why
    if reason is not None:
        if choice == "drjit":
            raise ValueError(f"backend 'drjit' cannot shade this scene: {reason}")
        if dr is None:
            drjit_phong.tell_fallback(why)
        return Backends(numpy, None, numpy.name, reason)
    kernel = _kernel(dr, shader)
    solver = None
    if SpanKernel.fits(tris.prep, height, ctx.frame.width):   # with the kernels, drjit rasterizes too
        solver = SpanKernel(tris.prep, dr)     # its visibility() makes the bands' buffers
        tris.prep.A = tris.prep.B = tris.prep.C = tris.prep.T = tris.prep.table = None   # uploaded too
    return Backends(kernel, solver, kernel.name, "")


def setup_backend(requested: str | None, deferred: str | None = None):
    """The module that sets the triangles up (``transform`` and ``setup``): :mod:`adsref.backends.drjit_setup` where
    drjit's LLVM backend works and ``backend`` is not ``"numpy"`` (nor ``"auto"`` on a first render that
    :func:`one_shot_note` gives numpy), else the numpy reference :mod:`adsref.pipeline.raster`.  Both give the
    same numbers, whichever backend then shades."""
    choice = drjit_phong.backend_choice(requested)
    if choice == "numpy" or (choice == "auto" and deferred):
        return raster
    return drjit_setup if drjit_phong.drjit_llvm()[0] is not None else raster


def _kernel(dr, shader):
    """The drjit kernel of the shader's mode, given the numpy shader's planes and tables (then released)."""
    if shader.mode == "phong":
        kernel = drjit_phong.PhongKernel(shader.inputs, shader.shadows)
        shader.inputs.planes.table = None      # uploaded: the kernel has its own copy
        return kernel
    return {"gouraud": GouraudKernel, "flat": FlatKernel, "none": UnlitKernel}[shader.mode](dr, shader)
