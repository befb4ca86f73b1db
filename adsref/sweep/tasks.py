"""What a worker does: render one Mitsuba reference, or compare one point against its reference.

Both are plain module functions of picklable arguments, so a process pool and
Dask workers (anywhere adsref is installed) run them alike.  Both tune glibc's
allocator as the CLI does (:func:`adsref.pipeline.memory.tune_allocator`; Dask's
nannies set ``MALLOC_TRIM_THRESHOLD_`` to 64 KiB, which made a point's numpy
temporaries fault fresh pages: twice the time of a pool worker's point).  A point's numbers
are :func:`adsref.harness.comparison.compare`'s (``reference=`` given), so they
equal ``adsref compare`` of the point's scene with the same settings.
"""

from __future__ import annotations

import socket
import time
from dataclasses import dataclass
from time import perf_counter
from pathlib import Path

from adsref.pipeline.memory import tune_allocator
from adsref.sweep.store import METRICS


_OBJECTS: dict = {}   # this worker's last objects: their description and the tuple


@dataclass(frozen=True)
class PointTask:
    """One point, self-contained: its resolved scene dict (validated again on the worker), settings and ids."""

    id: str
    scene: dict
    scene_dir: str
    scene_source: str
    harness: dict
    reference: str

    def load(self):
        """The validated Scene.  Consecutive points with the same objects on a worker share one objects tuple,
        so the renderer's geometry cache (:func:`adsref.geometry.world.cached_geometry`, by identity) builds
        the world-space geometry once, as for a light or camera sweep in one process."""
        import dataclasses
        import json

        from adsref.scene.load import scene_from_dict

        scene = scene_from_dict(self.scene, base_dir=self.scene_dir, source=self.scene_source)
        key = (json.dumps(self.scene.get("objects", []), sort_keys=True, default=str), self.scene_dir)
        if _OBJECTS.get("key") == key:
            return dataclasses.replace(scene, objects=_OBJECTS["objects"])
        _OBJECTS.update(key=key, objects=scene.objects)
        return scene


def render_reference(task: PointTask):
    """The Mitsuba render ``compare()`` would make for the task's scene (a MitsubaRender)."""
    from adsref.harness.mitsuba import render_mitsuba

    tune_allocator()
    h = task.harness
    return render_mitsuba(task.load(), spp=h["spp"], variant=h["variant"], mode=h["mode"], specular=h["specular"],
                          quiet=True)


def run_point(task: PointTask, reference) -> dict:
    """``compare()`` of the task's scene against ``reference`` (a MitsubaRender, or the path of a saved one):
    the covered-pixel metrics, the two run times (``adsref_s``: compare's warm render, the same backend's second
    run after its cold first one; ``adsref_backend`` says which backend) and ``worker_s``, the worker's whole time on the point (reference and scene loaded, both renders,
    metrics) and ``finished``, when the worker finished it (seconds since the epoch)."""
    from adsref.harness.comparison import compare
    from adsref.harness.reference import load_reference

    t0 = perf_counter()
    tune_allocator()
    if isinstance(reference, (str, Path)):
        reference = load_reference(Path(reference))
    h = task.harness
    comp = compare(task.load(), spp=h["spp"], variant=h["variant"], mode=h["mode"], specular=h["specular"],
                   reference=reference)
    m = comp.metrics["covered"]
    return {**{k: (None if m[k] is None else float(m[k])) for k in METRICS},
            "adsref_s": float(comp.timings["adsref_s"]), "mitsuba_s": float(comp.timings["mitsuba_s"]),
            "adsref_backend": comp.adsref.stats["backend"], "variant": reference.variant, "host": socket.gethostname(), "worker_s": perf_counter() - t0,
            "finished": time.time()}
