"""Study: the area light (``adsref study area``).

Three questions:

1. Is adsref's rectangular Lambertian emitter (``type = "rectangle"``: Lambert's polygon formula with
   horizon clipping, :func:`adsref.lights.incident.rectangle_form_factor`) exact?  Checked against the
   quadrature of a 2 x 2 square's form factor and, on the bundled scene area_lambert, against Mitsuba's ``area`` emitter on a
   ``rectangle`` (direct illumination with MIS) as its samples per pixel grow: the error must fall like
   ``1/sqrt(spp)`` towards zero, with no bias left.
2. How far is the lecture's area light (directional rays through a rectangle) from a real one?  The same
   rectangle 1 m above a floor, the lecture's light pointing straight down with the colour that carries the
   same power (``c = L``: all of a rectangle's power lands on an infinite floor, ``int F dA = A``).
3. When may a rectangle be treated as a point light?  On its axis, the exact form factor against the point
   approximation ``F = A cos cos' / (pi d^2)`` as the distance grows (the "five times" rule of thumb).
"""

from __future__ import annotations

from adsref.studies.area import measure, theory, writeup
from adsref.studies.writeup import Study, Timer


def run(quick: bool = False, variant: str | None = None, progress=None) -> Study:
    """Check the exact rectangle against quadrature and against Mitsuba as its spp grow, compare the
    lecture's beam with the Lambertian rectangle, find where the point-light limit holds, and write it up."""
    from adsref import load_scene
    from adsref.scene import bundled

    say = progress or (lambda msg: None)
    timer = Timer()
    scene = load_scene(bundled.path("area_lambert"))
    cv = measure.convergence(scene, (4, 16, 64) if quick else (4, 16, 64, 256, 1024), variant, say, timer)
    lec = theory.lecture_light(80 if quick else 200)
    return writeup.study(__doc__, scene, theory.anchor_irradiance(), cv, lec, theory.point_limit(), timer.seconds)
