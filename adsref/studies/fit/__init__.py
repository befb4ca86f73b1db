"""Study: the best classic fit of each bundled scene to Mitsuba, and the error floor that remains
(``adsref study fit``).

For each bundled TOML scene (``adsref scenes``), Mitsuba 3 renders the scene once (direct illumination, per
light) and :func:`adsref.fit` moves the classic parameters the scene has (:func:`adsref.studies.fit.theory.parameters`:
every light's colour, a spot's cone, the ambient colour where the scene has one, the shininess of a material
with a specular colour) to the values whose ADS render is closest to it in RMSE over covered pixels.  What the
fit cannot remove is the floor: what the ADS model cannot express in that scene.  Where adsref's exact shadows
change its render, the scene is fitted again with them on (the share of the floor that is the missing
shadow); the rest is named from the scene's content (:func:`adsref.studies.fit.theory.left`): ambient
occlusion where the light is the ambient term, the area light's lecture form, or Mitsuba's own sampling noise.
"""

from __future__ import annotations

from adsref.studies.fit import measure, theory, writeup
from adsref.studies.writeup import Study, Timer


def run(quick: bool = False, variant: str | None = None, progress=None) -> Study:
    """Render each bundled scene with Mitsuba, fit its classic parameters, refit with shadows where they
    matter, and write it up."""
    say = progress or (lambda msg: None)
    timer = Timer()
    rows = []
    for name in theory.scene_names():
        with timer(name):
            say(f"{name}: Mitsuba reference, then the fit")
            rows.append(measure.fit_scene(name, quick, variant, say))
    return writeup.study(__doc__, rows, quick, timer.seconds)
