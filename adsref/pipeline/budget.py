"""The memory budget: a render's (and a built-in mesh's) peak memory, estimated before anything is allocated.

``render`` calls :func:`check_render` first; a scene whose estimate exceeds the
budget is refused with :class:`MemoryBudgetError` (a ``SceneError``: the CLI's
one line and exit 2) naming the estimate, its largest part and the budget,
instead of a ``MemoryError`` traceback or, under an address-space cap, a
segfault in a kernel.  Built-in meshes are checked the same way before they are
generated (:func:`adsref.scene.limits.check_mesh_generation`, with the budget itself and byte counts: the
scene's vocabulary, re-exported here).

The estimate is linear in what a render holds:

- per output pixel: ``rgb`` and three layers (float32 RGB), coverage and object
  ids, and the resolve's temporaries;
- per sample of the image bands in flight (bands bound the visibility buffer,
  spans and shading temporaries; numpy runs a band per thread; with ``ssaa``
  each band also holds its own images until they are box-filtered);
- per triangle: world geometry, triangle setup, edge functions, attribute planes;
- textures: the decoded linear texture at the size the image can show
  (:func:`adsref.materials.textures.texture_level`).

The bytes per pixel, band sample and triangle are least-squares fits of the
measured peak (``VmHWM``) of today's renderer, both backends
(``python comparisons/bench_memory.py --fit``), rounded up.

The budget: ``render.max_memory`` (bytes), else ``ADSREF_MAX_MEMORY`` (``"8G"``,
``"512 MiB"``, ``3e9``), else :data:`SHARE` of the memory available now: the
smallest of ``MemAvailable``, the cgroup's ``memory.max - memory.current`` and
the address-space limit (``RLIMIT_AS``) less what the process has mapped.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

from adsref.scene.limits import (BUILTIN_PARAMS, MIB, SHARE, GENERATION_PER_TRIANGLE,  # noqa: F401  (re-exported)
                                 MemoryBudgetError, available_memory, budget, builtin_triangles,
                                 check_mesh_generation, human, parse_bytes)

# fitted bytes (comparisons/bench_memory.py --fit, 2 cores) times 1.3, the largest measured / fit ratio (1.25)
# numpy fit: 25.7 MiB + 44.6 B/pixel + 44.6 B/sample in flight + 25.6 B/ssaa sample + 485 B/triangle
# drjit fit: 10.6 MiB + 109 B/pixel - 4.8 B/sample in flight + 62.7 B/ssaa sample + 482 B/triangle
# (the fits trade pixels against samples in flight, which grow together: each constant is rounded up from the
# larger of two runs' fits, so that no measured case exceeds its estimate)
BASE = {"numpy": 32 * MIB, "drjit": 64 * MIB}     # drjit: its LLVM start-up is outside the fit
PER_PIXEL = {"numpy": 80.0, "drjit": 142.0}
PER_BAND_SAMPLE = {"numpy": 58.0, "drjit": 16.0}
PER_SSAA_SAMPLE = {"numpy": 60.0, "drjit": 82.0}      # with ssaa, a band's own images before the box filter
PER_TRIANGLE = {"numpy": 630.0, "drjit": 650.0}
# bytes per triangle in a mesh file, for the estimate before it is read (text formats hold ~30-40 per triangle)
FILE_BYTES_PER_TRIANGLE = {".stl": 50}
FILE_BYTES_PER_TRIANGLE_DEFAULT = 24


@dataclass
class Estimate:
    """Estimated peak bytes of a render, by part."""

    parts: dict[str, float] = field(default_factory=dict)

    @property
    def total(self) -> int:
        return int(sum(self.parts.values()))

    def largest(self) -> str:
        name = max(self.parts, key=self.parts.get)
        return f"{name} {human(self.parts[name])}"


def band_samples(render, backend: str, workers: int | None = None) -> int:
    """Samples in flight at once, by the banding the renderer will use (:func:`adsref.pipeline.schedule.plan_bands`:
    bands of at most ``BAND_SAMPLES``; numpy shades a few bands per worker thread, the drjit kernel one band at a
    time while workers rasterize)."""
    from adsref.pipeline import schedule

    k = render.ssaa
    W, H = render.width * k, render.height * k
    bands, workers = schedule.plan_bands(W, H, k, workers or schedule.thread_count(), threaded=backend == "numpy")
    r0, r1 = bands[0]
    return min(workers, len(bands)) * (r1 - r0) * W


def scene_triangles(scene) -> int:
    """Triangles of the scene before any mesh is made: built-ins by formula, MeshData by its faces, mesh files
    from their size (:data:`FILE_BYTES_PER_TRIANGLE`)."""
    from adsref.scene.model import MeshData

    total = 0
    for obj in scene.objects:
        if isinstance(obj.mesh, MeshData):
            total += len(obj.mesh.faces)
        elif obj.mesh in BUILTIN_PARAMS:
            total += builtin_triangles(obj.mesh, obj.params)
        else:
            try:
                size = os.stat(obj.mesh).st_size
            except OSError:
                size = 0
            suffix = Path(obj.mesh).suffix.lower()
            total += size // FILE_BYTES_PER_TRIANGLE.get(suffix, FILE_BYTES_PER_TRIANGLE_DEFAULT)
    return total


def render_estimate(scene, backend: str | None = None) -> Estimate:
    """Estimated peak bytes of ``render(scene)``: base + pixels + band samples + triangles + textures, on the
    memory model of ``backend`` (``"numpy"``; else, ``"auto"``, ``"drjit"`` or None, drjit's: the render's
    request as :func:`adsref.backends.select.request` resolves it)."""
    from adsref.materials.textures import texture_bytes

    b = "drjit" if backend != "numpy" else "numpy"
    rs = scene.render
    pixels = rs.width * rs.height
    in_flight = band_samples(rs, b)
    return Estimate({"base": BASE[b], "image": PER_PIXEL[b] * pixels,
                     "samples": (PER_BAND_SAMPLE[b] + (PER_SSAA_SAMPLE[b] if rs.ssaa > 1 else 0.0)) * in_flight,
                     "triangles": PER_TRIANGLE[b] * scene_triangles(scene),
                     "textures": sum(texture_bytes(obj, rs) for obj in scene.objects)})


def check_render(scene, backend: str | None = None) -> Estimate:
    """Refuse (``MemoryBudgetError``) a render whose estimated peak exceeds the budget; returns the estimate."""
    est = render_estimate(scene, backend)
    limit, where = budget(scene.render.max_memory)
    if est.total > limit:
        rs = scene.render
        raise MemoryBudgetError(scene.source, "render", f"{rs.width}x{rs.height} at ssaa {rs.ssaa} with "
                                f"{scene_triangles(scene)} triangles needs about {human(est.total)} (largest part: "
                                f"{est.largest()}), over the memory budget of {human(limit)} ({where}); "
                                "render smaller, or raise render.max_memory / ADSREF_MAX_MEMORY")
    return est
