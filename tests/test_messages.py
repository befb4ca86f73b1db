"""What the command line says: the version, the stage times beside the wall-clock total, one wording of the Mitsuba
variant line, and the shadows note only where a shadow falls."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from importlib.metadata import version

import pytest

import adsref
from adsref.harness import variant as V
from adsref.harness.mitsuba import occluded_pixels, shadow_notes
from adsref.scene import bundled



def _cli(*args, env=None):
    return subprocess.run([sys.executable, "-m", "adsref.cli", *args], capture_output=True, text=True,
                          env={**os.environ, **(env or {})})


def test_version_is_the_package_metadata():
    r = _cli("--version")
    assert r.returncode == 0
    assert r.stdout.strip() == f"adsref {version('adsref')}"     # pip's record of the installed distribution
    assert adsref.__version__ == version("adsref")


@pytest.mark.parametrize("threads", ["1", "2"])
def test_render_labels_thread_summed_stage_times_beside_the_wall_clock_total(tmp_path, threads):
    """The band stages add up the threads' times, so they can exceed the total (before: ``in 375 ms (raster
    13.9 ms, shade 685.1 ms ...)``): the line says which time is wall-clock and which is summed over how many
    threads, and the numbers printed are the render's."""
    r = _cli("render", str(bundled.path("validation_phong")), "-o", str(tmp_path / "x.exr"),
             "--backend", "numpy", env={"ADSREF_THREADS": threads})
    assert r.returncode == 0, r.stderr
    line = r.stderr.strip().splitlines()[-1]
    m = re.search(r"in ([\d.]+) ms wall-clock \(geometry \+ setup ([\d.]+) ms; (.*): raster ([\d.]+) ms, "
                  r"shade ([\d.]+) ms, resolve ([\d.]+) ms\) on numpy$", line)
    assert m, line
    total, before = float(m.group(1)), float(m.group(2))
    assert before <= total
    if threads == "1":     # one thread: its stage times are wall-clock too, and fit in the total
        assert m.group(3) == "on 1 band thread"
        assert before + sum(float(m.group(k)) for k in (4, 5, 6)) <= total + 0.5
    else:
        assert re.fullmatch(r"CPU-summed over \d+ band threads", m.group(3)), m.group(3)


def test_every_variant_line_has_one_wording(monkeypatch, tmp_path):
    """``Mitsuba variant V: why`` whether the variant was requested, found or fallen back to (before: three forms,
    ``V (requested)``, ``V: why`` and ``V (why)``)."""
    lines = [V.choose_variant("scalar_rgb")[1], V.choose_variant(None)[1]]
    monkeypatch.setenv("DRJIT_LIBLLVM_PATH", str(tmp_path / "missing.so"))   # no LLVM: the fallback's line
    lines += [V.choose_variant(None)[1], V.choose_variant("llvm_ad_rgb")[1]]
    for line in lines:
        assert re.fullmatch(r"Mitsuba variant (scalar_rgb|llvm_ad_rgb): \S.*", line), line
    assert lines[2].startswith("Mitsuba variant scalar_rgb: DRJIT_LIBLLVM_PATH=")


def _two_balls(**render):
    """Two balls side by side, lit from above and in front: neither can shadow the other, nor itself where lit."""
    return adsref.scene_from_dict({
        "render": {"width": 64, "height": 48, **render}, "camera": {"position": [0, 0, 5], "target": [0, 0, 0]},
        "objects": [{"mesh": "sphere", "radius": 0.5, "translate": [-1, 0, 0]},
                    {"mesh": "sphere", "radius": 0.5, "translate": [1, 0, 0]}],
        "lights": [{"type": "directional", "direction": [0, -1, -0.2]}, {"type": "point", "position": [0, 3, 2]}]})


def test_shadows_note_only_where_a_shadow_falls():
    """Two objects that cast no shadow on each other get no shadows note (before: "every occluded pixel is a
    measured difference" for any scene of two objects); the showcase's ball does shadow its floor, and the note
    counts the pixels."""
    balls = _two_balls()
    assert occluded_pixels(balls) == 0
    assert shadow_notes(balls, ambient_compared=False) == []
    assert [n.split(":")[0] for n in shadow_notes(balls, ambient_compared=True)] == ["ambient occlusion"]
    showcase = adsref.load_scene(bundled.path("showcase"))
    n = occluded_pixels(showcase)
    assert n > 1000          # the ball's shadow on the floor, under the point and the spot light
    (note,) = shadow_notes(showcase, ambient_compared=False)
    assert note.startswith("shadows: Mitsuba traces them, adsref has none") and f"the {n} pixels" in note


def test_a_light_without_shadows_still_counts_as_mitsuba_shadows_it():
    """Mitsuba shadows every light, so a scene whose only occluder's light has ``shadows = false`` still has
    occluded pixels to note."""
    showcase = adsref.load_scene(bundled.path("showcase"))
    import dataclasses

    off = dataclasses.replace(showcase, lights=tuple(dataclasses.replace(light, shadows=False)
                                                     for light in showcase.lights))
    assert occluded_pixels(off) == occluded_pixels(showcase) > 0


def test_the_occlusion_count_is_made_once_per_scene(monkeypatch):
    """compare's curves hand the same scene to Mitsuba four more times; its shadows note counts the occluded
    pixels once (two adsref renders), not once per Mitsuba render."""
    import adsref.pipeline.render as R
    from adsref.harness import mitsuba

    calls = []
    real = R.render
    monkeypatch.setattr(R, "render", lambda *a, **k: calls.append(1) or real(*a, **k))
    scene = adsref.load_scene(bundled.path("showcase"))
    first = shadow_notes(scene, ambient_compared=False)
    assert shadow_notes(scene, ambient_compared=False) == first and len(calls) == 2
    other = adsref.load_scene(bundled.path("showcase"))   # another scene object: counted anew
    assert f"the {mitsuba.occluded_pixels(other)} pixels in a shadow" in first[0] and len(calls) == 4


def test_a_closed_pipe_ends_quietly():
    """``adsref scenes | head -1``: the reader closes the pipe after one line; adsref stops with 141 (128 + SIGPIPE,
    what the shell reports for a writer killed by the signal) and no traceback, as cat and grep do."""
    import subprocess
    import sys

    proc = subprocess.Popen([sys.executable, "-c", "import sys; from adsref.cli import main; "
                             "sys.exit(main(['scenes']))"], stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    proc.stdout.close()                       # a reader that took nothing and left
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 141, err.decode()
    assert b"Traceback" not in err and b"internal error" not in err
