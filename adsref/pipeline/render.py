"""The ADS rasterizer: geometry -> clip -> setup -> raster (visibility / span buffer) -> shade -> resolve.

Each stage hands the next a typed record: :class:`adsref.geometry.world.Geometry` (world-space triangles),
:class:`adsref.pipeline.raster.Triangles` (clipped, snapped screen triangles with their edge functions),
the visibility buffer and :class:`adsref.pipeline.raster.Spans` of a band, :class:`adsref.shaders.ads.Layers`
per chunk of :class:`adsref.pipeline.raster.Fragments`, and :class:`adsref.pipeline.film.Film` (the images).
Shading is deferred: after the z-buffer has picked one triangle per sample, each visible sample is shaded
exactly once (flat: per triangle, Gouraud: per vertex then interpolated, Phong: per sample;
:mod:`adsref.shaders.modes`).  Bands of rows bound the memory (:mod:`adsref.pipeline.schedule`), and who runs
the raster and shade stages (numpy, or drjit kernels) is chosen once (:mod:`adsref.backends.select`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from time import perf_counter
from typing import Callable

import numpy as np

from adsref.backends import select
from adsref.backends.base import Backend, SetupStage
from adsref.geometry.world import Geometry, cached_geometry
from adsref.pipeline import raster, schedule
from adsref.pipeline.cameras import CameraFrame, camera_frame
from adsref.pipeline.film import Film
from adsref.pipeline.raster import Triangles
from adsref.scene.model import Scene
from adsref.scene.validate import validate
from adsref.pipeline import budget
from adsref.shaders.context import ShadingContext
from adsref.shaders.modes import shader_for


@dataclass
class RenderResult:
    """``rgb`` float32 (H, W, 3) linear; ``mask`` bool (H, W) covered pixels; ``layers`` the ambient, diffuse and
    specular parts (zero off coverage; with ``ssaa > 1`` each is the box-filtered mean of its samples);
    ``coverage`` the fraction of samples covered; ``timings`` seconds per stage; ``object_id`` (H, W) the
    index of the object seen (-1 background, -2 a pixel whose samples see several): int16 below 32767
    objects, else int32."""

    rgb: np.ndarray
    mask: np.ndarray
    layers: dict[str, np.ndarray]
    timings: dict[str, float]
    coverage: np.ndarray
    stats: dict = field(default_factory=dict)
    object_id: np.ndarray | None = None


def render(scene: Scene, layers: bool = True, progress: Callable[[int, int], None] | None = None,
           backend: str | None = None) -> RenderResult:
    """Render ``scene`` with the classic ADS model and its conventions (docs/model.md).

    Geometry (cached by the identity of ``scene.objects``, so re-rendering with another camera, lights or
    settings skips it), then setup (transform, clip, snap, edge functions; the shading mode's attribute planes
    and tables), on the backend decided once (``backend``: ``"auto"``, ``"numpy"`` or ``"drjit"``, see
    :mod:`adsref.backends.select`; one :class:`adsref.backends.base.Backend` record; ``stats["backend"]`` says
    which ran, ``stats["backend_note"]`` why not the kernel), then every image band rasterized, shaded and
    resolved, and the film finished.

    ``layers=False`` skips the ambient/diffuse/specular images.  ``timings`` of the raster/shade/resolve stages
    add up the times of the ``stats["band_threads"]`` band threads (``ADSREF_THREADS``, default one per CPU), so
    they are CPU-summed and may add up to more than ``total``, which is wall-clock; geometry and setup are
    wall-clock.
    ``progress(done, total)`` is called as image bands complete.
    """
    validate(scene)                          # the loader's checks, for scenes built in Python too
    requested = select.request(backend)
    budget.check_render(scene, requested)    # refuse before allocating: the estimate over the memory budget
    timings: dict[str, float] = {}
    t_start = perf_counter()
    geo = cached_geometry(scene)
    timings["geometry"] = perf_counter() - t_start
    t = perf_counter()
    plan = select.decide(requested, scene, len(geo.faces))   # auto: numpy while drjit's start-up would not pay
    frame, tris = setup(scene, geo, plan.setup)
    ctx = ShadingContext.of(scene, geo, frame, tris, plan.depth)
    shader = shader_for(ctx)
    rs = scene.render
    W, H = rs.width * rs.ssaa, rs.height * rs.ssaa
    chosen, tris = select.stages(plan, ctx, shader, tris, H)   # the edge functions dropped where drjit has them
    tris = ctx.tris = tris.without_vertices()   # the raster prep and the shader's planes hold all that is needed
    timings["setup"] = perf_counter() - t
    film = Film(rs, layers, ctx.materials.tri_object, len(scene.objects), chosen.shading)
    stage_times, threads = schedule.run(schedule.BandWorker(tris, W, H, film, chosen.shading, chosen.span_solver),
                                        progress)
    timings.update(stage_times)
    t = perf_counter()
    film.collect(chosen.shading)             # what the backend still holds (the kernel's launches) runs now
    timings["shade"] += perf_counter() - t
    t = perf_counter()
    overflow = film.finish(getattr(shader, "clamped_vertices", 0))
    timings["resolve"] += perf_counter() - t
    timings["total"] = perf_counter() - t_start
    return RenderResult(**film.outputs(), timings=timings,
                        stats={**_stats(scene, geo, frame, tris, ctx, shader, chosen, overflow),
                               "band_threads": threads})


def setup(scene: Scene, geo: Geometry, impl: SetupStage = raster) -> tuple[CameraFrame, Triangles]:
    """Transform to clip space, clip, cull, snap to the sub-pixel grid and set up the edge functions, on the setup
    stage ``impl`` (the backend's: numpy, or the drjit kernels, the same numbers)."""
    rs = scene.render
    W, H = rs.width * rs.ssaa, rs.height * rs.ssaa
    frame = camera_frame(scene.camera, W, H, geo.bounds)
    clip, view_z = impl.transform(geo.vertices, frame)
    tris = impl.setup(clip, view_z, geo.faces, W, H, cull_back=rs.cull == "back", perspective=frame.perspective)
    return frame, tris


def _stats(scene, geo, frame, tris, ctx, shader, chosen: Backend, overflow: int) -> dict:
    inputs = getattr(shader, "inputs", None)
    float64 = 0
    if inputs is not None and inputs.precision == "float64":
        float64 = len(tris)
    elif inputs is not None and inputs.precise is not None:
        float64 = int(np.count_nonzero(inputs.precise))
    return {"triangles": len(geo.faces), "raster_triangles": len(tris), "clipped_pieces": len(tris) - tris.n_direct,
            "specular_pass": ctx.with_specular, "near": frame.near, "far": frame.far, "overflow_values": overflow,
            "clamped_vertices": getattr(shader, "clamped_vertices", 0), "backend": chosen.name,
            "backend_note": chosen.note, "float64_triangles": float64,
            "shadow_rays": ctx.shadows.rays if ctx.shadows is not None else 0}
