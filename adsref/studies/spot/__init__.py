"""Study ``spot``: spot falloff curves (adsref's four and the engines') against Mitsuba 3's ``spot``.

Mitsuba's profile is measured by rendering: a ``spot`` emitter (``intensity = pi``)
at height ``h`` above a Lambertian plane (reflectance 1) facing it, evaluated at
exact points by calling the ``direct`` integrator on our own rays
(``integrator.sample``).  With ``L = (rho/pi) I f(theta) cos_i / d^2``,
``f(theta) = pi L d^2 / (I cos_i)`` at each hit point (geometry from Mitsuba's own
intersection, in float64).  Every curve of :mod:`adsref.lights.spot_falloff` is then
compared with that profile, with its naive parameters (the same cone) and with
its best-fitting ones (least squares, uniform in solid angle).
"""

from __future__ import annotations

from adsref.studies.spot import measure, theory, writeup
from adsref.studies.writeup import Study, Timer


def run(quick: bool = False, variant: str | None = None, progress=None) -> Study:
    """For each cone, render Mitsuba's spot on a Lambertian plane, recover its profile and fit every curve to it;
    render the plane with adsref's falloffs against Mitsuba's radiance at the same pixel centres; write it up."""
    from adsref.harness.variant import load_mitsuba

    say = progress or (lambda msg: None)
    timer = Timer()
    mi = load_mitsuba(variant, quiet=progress is None)
    n_rays = 600 if quick else 4000
    cones = theory.CONES[:1] if quick else theory.CONES
    profiles, all_results = [], {}
    for beam, cutoff in cones:
        say(f"rendering Mitsuba's spot (cutoff {cutoff:g}, beam {beam:g}) at {n_rays} points ({mi.variant()})")
        with timer("Mitsuba profile (rendering)"):
            profiles.append(measure.measure(mi, beam, cutoff, n_rays))
        say(f"fitting {len(theory.MODEL_NAMES)} curves (cutoff {cutoff:g}, beam {beam:g})")
        with timer("fits"):
            all_results[(beam, cutoff)] = theory.fit_models(profiles[-1])
    size = 64 if quick else 160
    say(f"rendering the plane {size}x{size} (adsref x{len(measure.STRIP)}, Mitsuba at pixel centres)")
    with timer("plane images"):
        mits_img, images = measure.plane_images(mi, *cones[0], size)
    say("writing figures and tables")
    with timer("figures"):
        study = writeup.study(mi, cones, profiles, all_results, theory.identities(*cones[0]), mits_img, images,
                              n_rays)
    study.timings = dict(timer.seconds)
    return study
