"""Which backend runs each stage of a render, decided once, here, from what the scene needs, with the reason.

The one reader of ``ADSREF_BACKEND``.  ``backend`` (``render(backend=...)``, else ``ADSREF_BACKEND``, else
``"auto"``, :func:`request`): ``"numpy"``, the reference; ``"drjit"``, the kernels (an error where the scene
needs what they lack); ``"auto"``, the kernels where drjit's LLVM backend works and the scene is supported,
else numpy (and numpy for a process's first small renders, while drjit's start-up would not pay:
:func:`one_shot_note`).

The decision is one frozen :class:`adsref.backends.base.Backend` record: :func:`decide` (before setup: the setup
stage, the shadow maps' drawing, the memory model) and :func:`stages` (after it: the span solver and the sample
shading, from the mode's inputs).  Stages with two implementations: triangle setup (:mod:`adsref.pipeline.raster`
or :mod:`adsref.backends.drjit_setup`), the span solver (numpy's inside
:func:`adsref.pipeline.raster.rasterize_spans`, or :class:`adsref.backends.drjit_raster.SpanKernel`), sample
shading (:class:`adsref.backends.numpy_shading.NumpyShading` over the mode's numpy shader, or the mode's kernel:
:class:`adsref.backends.drjit_phong.PhongKernel`, or :mod:`adsref.backends.drjit_modes` for Gouraud, flat and
unlit) and shadow-map drawing (:data:`adsref.shadows.maps.NUMPY_DEPTH` or
:class:`adsref.backends.drjit_depth.KernelDrawer`).
"""

from __future__ import annotations

import dataclasses
import os

from adsref.backends import drjit_phong, drjit_setup, runtime
from adsref.backends.base import Backend
from adsref.backends.drjit_depth import KernelDrawer
from adsref.backends.drjit_modes import FlatKernel, GouraudKernel, UnlitKernel
from adsref.backends.drjit_raster import SpanKernel
from adsref.backends.numpy_shading import NumpyShading
from adsref.pipeline import raster
from adsref.pipeline.raster import Triangles
from adsref.pipeline.schedule import thread_count
from adsref.shaders.context import ShadingContext
from adsref.shadows.maps import NUMPY_DEPTH


# A process's first kernel render pays drjit's start-up (import, LLVM, thread pool) and the kernel's compilation
# or its load from drjit's disk cache; the kernel then saves about this much numpy time per sample (per light in
# Phong shading), measured on 2 cores in child processes as comparisons/bench_backends.py runs them (2026-12-23,
# loaded: drjit's import 0.24-0.29 s and a first kernel render 0.03-0.24 s over a warm one; warm numpy against
# warm drjit 130-240 ns a sample at 512^2-1024^2 with one light, 20-50 ns more a light; comparisons/README.md)
STARTUP_S = 0.3
SAVED_S_PER_SAMPLE = 120e-9
SAVED_S_PER_SAMPLE_LIGHT = 30e-9
# triangle setup on the kernels (adsref.backends.drjit_setup) against numpy's: the 1.3M-triangle mesh of
# comparisons/bench_raster.py set up in 400-1000 ms by numpy and 100-250 ms by drjit, about 300-600 ns a face
SAVED_S_PER_TRIANGLE = 200e-9
# a shadow map of this many texels draws on the drjit kernel even in a process that has not started drjit: numpy's
# rasterizer takes ~100 ms a 1024^2 face of a 20k-triangle scene here, more than drjit's ~0.3 s start-up spread
# over a cube's faces
KERNEL_TEXELS = 1 << 20
_forgone = [0.0]   # the kernels' savings this process forwent by keeping first renders on numpy


def one_shot_note(scene, triangles: int = 0) -> str | None:
    """Why ``auto`` shades this render with numpy although the kernel could (None where the kernel pays): in a
    process that has not started drjit, an image whose kernel saving (with ``triangles``, the setup's saving
    too), added to the savings earlier renders of the process forwent, is still below drjit's start-up."""
    if runtime.started() or not runtime.llvm_found():   # paid already, or no LLVM: nothing to weigh
        return None
    saving = _saving(scene, triangles)
    if saving + _forgone[0] >= STARTUP_S:
        return None
    return (f"first renders of this process: numpy is faster here than starting drjit (the kernel would save "
            f"about {saving * 1e3:.0f} ms against about {STARTUP_S * 1e3:.0f} ms of start-up)")


def request(requested: str | None) -> str:
    """``auto``, ``numpy`` or ``drjit``: the argument, else ``ADSREF_BACKEND``, else ``auto``."""
    choice = requested or os.environ.get("ADSREF_BACKEND") or "auto"
    if choice not in ("auto", "numpy", "drjit"):
        raise ValueError(f"backend must be 'auto', 'numpy' or 'drjit', got {choice!r}")
    return choice


backend_choice = request   # the name the harness and older callers use


def first_render(requested: str | None, scene, triangles: int = 0) -> str | None:
    """``auto``'s one-shot decision for a render, made once (:func:`one_shot_note`) and recorded: a process that
    keeps rendering small images adds up the savings it forwent, and starts drjit once they pay its start-up."""
    if request(requested) != "auto":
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


class _AutoDepth:
    """Shadow maps drawn by the drjit kernel where its LLVM backend works and the process has started drjit
    already or the map is large enough to pay its start-up (:data:`KERNEL_TEXELS`), else by numpy (a
    :class:`adsref.backends.base.DepthDrawing`)."""

    _kernel: KernelDrawer | None = None

    def drawer(self, size: int):
        if not (runtime.started() or size * size >= KERNEL_TEXELS):
            return NUMPY_DEPTH
        dr = runtime.drjit_llvm()[0]
        if dr is None:
            return NUMPY_DEPTH
        if self._kernel is None:
            self._kernel = KernelDrawer(dr)
        return self._kernel


AUTO_DEPTH = _AutoDepth()


def depth_drawing(requested: str | None):
    """Who draws the shadow maps of a render on ``requested``: numpy's rasterizer for ``"numpy"``, else
    :class:`_AutoDepth`'s rule (:data:`AUTO_DEPTH`)."""
    return NUMPY_DEPTH if request(requested) == "numpy" else AUTO_DEPTH


def decide(requested: str | None, scene, triangles: int = 0) -> Backend:
    """The backend of a render of ``scene`` (``triangles``: its geometry's) as far as it is known before setup:
    the setup stage (:mod:`adsref.backends.drjit_setup` where drjit's LLVM backend works and ``backend`` is not
    ``"numpy"``, nor ``"auto"`` on a first render that :func:`one_shot_note` gives numpy; else the numpy
    reference :mod:`adsref.pipeline.raster`; both give the same numbers), the shadow maps' drawing and the
    memory model; :func:`stages` then adds the span solver and the shading."""
    choice = request(requested)
    deferred = first_render(choice, scene, triangles)   # auto: numpy while drjit's start-up would not pay
    kernels = choice != "numpy" and not (choice == "auto" and deferred)
    setup = drjit_setup if kernels and runtime.drjit_llvm()[0] is not None else raster
    return Backend(name="numpy", note=deferred or "", requested=choice,
                   memory="numpy" if choice == "numpy" else "drjit", setup=setup, depth=depth_drawing(choice))


def stages(plan: Backend, ctx: ShadingContext, shader, tris: Triangles, height: int) -> tuple[Backend, Triangles]:
    """``plan`` (:func:`decide`) with the sample shading and the span solver of the render, and the triangles the
    bands then read: ``shader`` is the numpy shader of the scene's shading mode, whose kernel inputs
    (:meth:`kernel_inputs`) build the kernel.  Where the drjit span solver rasterizes, it has its own copy of the
    edge functions, and the triangles come back with ``prep.without_edges()`` (``tris`` itself is unchanged:
    the caller drops it and gives the context the new record, and with that the last reference to the edge
    arrays goes)."""
    numpy = dataclasses.replace(plan, shading=NumpyShading(shader, thread_count()), name=NumpyShading.name)
    if plan.requested == "numpy" or (plan.requested == "auto" and plan.note):
        return numpy, tris
    dr, why = runtime.drjit_llvm()
    reason = drjit_phong.unsupported(ctx.scene, ctx) if dr is not None else why
    if reason is not None:
        if plan.requested == "drjit":
            raise ValueError(f"backend 'drjit' cannot shade this scene: {reason}")
        if dr is None:
            runtime.tell_fallback(why)
        return dataclasses.replace(numpy, note=reason), tris
    kernel = _kernel(dr, shader)
    solver = None
    if SpanKernel.fits(tris.prep, height, ctx.frame.width):   # with the kernels, drjit rasterizes too
        solver = SpanKernel(tris.prep, dr)     # its visibility() makes the bands' buffers
        tris = dataclasses.replace(tris, prep=tris.prep.without_edges())   # uploaded too
    return dataclasses.replace(plan, shading=kernel, span_solver=solver, name=kernel.name, note=""), tris


def _kernel(dr, shader):
    """The drjit kernel of the shader's mode, built from its typed inputs (Phong's handed over: the planes' table,
    uploaded by the kernel, is then held by neither)."""
    if shader.mode == "phong":
        return drjit_phong.PhongKernel(shader.hand_over(), shader.shadows)
    inputs = shader.kernel_inputs()
    return {"gouraud": GouraudKernel, "flat": FlatKernel, "none": UnlitKernel}[shader.mode](dr, inputs)
