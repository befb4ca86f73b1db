"""Study: how far each real engine's KHR_lights_punctual lights are from physics (``adsref study engines``).

three.js, Babylon.js, Filament, Khronos' glTF Sample Viewer, Blender's Cycles and EEVEE, each read as adsref
transcribes its formulas (``--lights READING``) and, where the engine runs here, rendered by the engine itself,
against physics: the file's lights as the extension defines them (inverse square, no range window, its cone),
rendered by Mitsuba 3 (:mod:`adsref.engines.physics`).

1. distance: each engine's light over ``I / d^2`` from 1 mm to 20 m, with and without ``range``, from its
   reading: the squared range windows, the distance floors (0.01 in three.js, 1e-4 in Filament), Filament's
   range-less radius, EEVEE's influence radius;
2. the cone: each engine's spot factor against the extension's squared ramp (three.js' smoothstep, Blender's
   blend, Filament's cosines);
3. the scenes: ``point_lights.glb``, ``spot.glb``, ``directional.glb`` and the showcase through ``adsref
   engines``' line-up (:mod:`adsref.engines.lineup`): every reading against physics, every engine that runs
   against its reading and physics; ``spot.glb``'s floor against the angle from the axis, pixel by pixel.
"""

from __future__ import annotations

import numpy as np

from adsref.studies.engines import measure, theory, writeup
from adsref.studies.writeup import Study, Timer


def run(quick: bool = False, variant: str | None = None, progress=None, engines=None) -> Study:
    """The curves from the readings, the scenes in ``engines`` (default: every one, where it runs) against
    Mitsuba, the write-up."""
    say = progress or (lambda msg: None)
    timer = Timer()
    with timer("curves"):
        curves = theory.curves(quick)
    with timer("scenes (physics, readings, engines)"):
        lineups = measure.lineups(quick, variant, say, engines)
    with timer("angle profile"):
        profile = measure.angle_profiles(lineups["spot"], np.arange(0.0, 32.5, 0.5))
    with timer("figures"):
        study = writeup.study(curves, lineups, profile, quick, dict(timer.seconds))
    study.timings = dict(timer.seconds)
    return study
