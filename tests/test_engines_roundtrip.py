"""Export round trips through the real engines: a glTF file read with an engine's reading, written back by
``adsref export --lights READING``, renders in that engine as adsref's reading of the *source* says.

The expected image is independent of the exported file: it is adsref's reading of the bundled source file
(spot.glb: one spot with a 6 m range; point_lights.glb: eight 0.25 cd lights, four of them with a 1.5 m range),
a transcription of the engine's formulas checked against the engines themselves in the other engine tests.  What
the export must carry for the engine to match it is the reading's window as a glTF ``range`` (three.js squares the
window: without the range, spot.glb's floor at d = 0.75 R would be 1 / (1 - 0.75^4)^2 = 2.14 times too bright) and,
for Blender, the intensity times 683 (its importer divides by 683).  Criterion: the one of ``adsref check
--convention radiance --mask interior --median 1e-2``.  Each engine skips with its reason where it cannot run.
"""

from __future__ import annotations

import dataclasses
import warnings

import pytest

from adsref.engines import READINGS, availability, render_engine, session
from adsref.export.gltf import export_gltf
from adsref.report.check import check_image
from adsref.scene import bundled
from adsref.scene.load import load_scene

ENGINES = ("threejs", "babylon", "filament", "khronos", "cycles")
SIZES = {"spot": (96, 72), "point_lights": (96, 48)}


@pytest.fixture(scope="module")
def browser():
    with session(timeout=180) as s:
        yield s


def _sized(scene, width, height):
    return dataclasses.replace(scene, render=dataclasses.replace(scene.render, width=width, height=height))


@pytest.mark.parametrize("name", list(SIZES))
@pytest.mark.parametrize("engine", ENGINES)
def test_export_for_an_engine_renders_as_the_source_reads(browser, tmp_path, engine, name):
    reason = availability(engine)
    if reason is not None:
        pytest.skip(f"{engine} cannot run here: {reason}")
    reading = READINGS[engine]
    source = load_scene(bundled.path(name), lights=reading)
    out = tmp_path / f"{name}-{reading}.glb"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")           # the ADS terms glTF cannot carry go to extras, with a warning each
        export_gltf(source, out, lights=reading)
    w, h = SIZES[name]
    image = render_engine(engine, out, width=w, height=h, session=browser).rgb
    res = check_image(image, _sized(source, w, h), convention="radiance", mask="interior", metric="relmse",
                      median=1e-2)
    assert res.passed, res.summary()
