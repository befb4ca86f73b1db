"""Study: one glTF file's KHR_lights_punctual lights as each engine reads them (``adsref study gltf-lights``).

The same lights (the extension's ``range`` and cone) under the extension's recommended formulas and under
three.js, Filament, Babylon.js and Blender's readings (:data:`adsref.scene.gltf.ENGINE_LIGHTS`), against the
extension's and against physics, Mitsuba 3's inverse-square point light:

1. distance: the range window ``1 - (d/R)^4`` (the extension) against its square (three.js, Filament, Babylon)
   and against no window (Blender does not import ``range``; Mitsuba's point light is ``I / d^2``);
2. the cone: the extension's squared cosine ramp (Filament and Babylon too) against three.js's smoothstep and
   Blender's blend, as curves and as flux through the cone;
3. images: ``point_lights.glb`` (eight lights, four with a range) and ``spot.glb`` rendered under
   each reading, and the point lights by Mitsuba (per light, inverse square).
"""

from __future__ import annotations

from adsref.studies.gltf_lights import measure, theory, writeup
from adsref.studies.writeup import Study, Timer


def run(quick: bool = False, variant: str | None = None, progress=None) -> Study:
    """The windows and cones in closed form, the bundled files rendered under each reading (and by Mitsuba),
    and the write-up."""
    say = progress or (lambda msg: None)
    timer = Timer()
    with timer("curves"):
        c = theory.curves()
    say("rendering the bundled files under each reading")
    with timer("images"):
        _, rel = measure.images(quick, variant, say)
    return writeup.study(c, rel, quick, timer.seconds)
