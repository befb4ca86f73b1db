"""Study: engine distance-attenuation models fitted to inverse-square physics (``adsref study attenuation``).

Reference: Mitsuba 3's ``point`` emitter (``I / d^2``, src/emitters/point.cpp) over a Lambertian plane
(reflectance 1), probed at exact points with the ``direct`` integrator on rays of our own (scalar_rgb: a
few hundred rays).  The light hangs at height ``h`` over the plane, the plane is scaled with ``h`` (so
float32 offsets stay relative), and the probe point is ``0`` or ``h/2`` off the foot, so the distance is
``d`` and ``cos`` is known; with ``intensity = pi`` (ADS intensity 1: adsref's convention is E = pi I) the radiance is
``cos / d^2``, so ``ref(d) = L / cos`` is Mitsuba's distance law.

adsref side: :func:`adsref.shaders.ads.shade` (the function the renderer calls per sample) at the same points,
with each model as the light's ``attenuation``; ``att(d) = diffuse / cos``.

Error measure: the relative error of the shaded value, ``e(d) = s att(d) / ref(d) - 1``, least squares
over distances spaced uniformly in ``log d`` (every octave weighs the same) within each range; ``s`` is
the best light scale (engine intensity units differ), fitted per range.  Every fit (the light scales and the
lecture's polynomial) is :func:`adsref.fit`'s: the light's colour or attenuation fitted, metric ``relmse``, on a
probe scene of one tile per distance whose target image is the probe's values
(:mod:`adsref.studies.attenuation.probe`), so the fit's objective is this least squares in relative error.
"""

from __future__ import annotations

import numpy as np

from adsref.studies.attenuation import measure, theory, writeup
from adsref.studies.writeup import Study, Timer


def run(quick: bool = False, variant: str | None = None, progress=None) -> Study:
    """Probe Mitsuba's point light at log-spaced distances, shade every engine model at the same distances, fit
    each one's light scale per range, render the floor strip, and write it up."""
    say = progress or (lambda msg: None)
    timer = Timer()
    d = np.geomspace(*theory.FULL, 61 if quick else 241)
    with timer("Mitsuba inverse-square probe"):
        say(f"probing Mitsuba's point light at {len(d)} distances ({theory.FULL[0]:g}-{theory.FULL[1]:g} m)")
        ref = measure.mitsuba_inverse_square(d)            # always scalar_rgb: a few hundred rays
    cands = theory.candidates(quick)
    with timer("adsref models and fits"):
        att = measure.adsref_attenuations(cands, d)
        fits = theory.fit_all(cands, d, att, ref)
    with timer("pictures"):
        say("rendering the floor strip")
        strip = measure.floor_strip(quick, variant)
    return writeup.study(__doc__, d, ref, att, cands, fits, strip, timer.seconds)
