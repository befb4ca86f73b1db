"""Study: classic shadow maps against exact shadow rays and Mitsuba (``adsref study shadows``).

A sphere resting on a floor under one directional light 60 degrees from the vertical (a fitted orthographic
map; the grazing floor is where shadow maps struggle), rendered with ``shadows = "map"`` over map size x
bias x PCF kernel (a bias of b texels: ``bias = slope_bias = b``), against ``shadows = "exact"`` (Embree rays)
and against Mitsuba's ``direct`` integrator.  Per setting: the RMSE against exact shadows and against Mitsuba on
covered pixels; the share of covered pixels wrongly in or out of shadow (classified at half the unshadowed
value); **acne**, the share of the floor's lit pixels (4 pixels or more from an exact shadow) that the map
darkens (self-shadowing); **peter-panning**,
the share of the floor's exactly shadowed pixels that the map lights (the shadow lost near the contact); the
render time with the map drawn; and the Pareto front of error against time.  Covered pixels away from
silhouettes (one pixel) are measured.
"""

from __future__ import annotations

from adsref.studies.shadows import measure, writeup
from adsref.studies.writeup import Study, Timer


def run(quick: bool = False, variant: str | None = None, progress=None) -> Study:
    """Render the references, sweep map size x bias x PCF, and write it up."""
    say = progress or (lambda msg: None)
    timer = Timer()
    W, H = (96, 72) if quick else (320, 240)
    sizes = (256, 1024) if quick else (256, 512, 1024, 2048)
    biases = (0.0, 1.0, 64.0) if quick else (0.0, 0.5, 1.0, 4.0, 16.0, 64.0)
    kernels = (1, 3) if quick else (1, 3, 5)
    R = measure.references(W, H, 16 if quick else 64, variant, say, timer)
    results = measure.sweep(R["base"], R["refs"], sizes, biases, kernels, say)
    return writeup.study(__doc__, R, results, sizes, timer.seconds)
