"""Exact shadows against Mitsuba 3 (scalar_rgb, small images): per light, the difference that shadows made
(the showcase's RMSE was mostly the sphere's shadow) is gone, and the report stops listing it.

References: Mitsuba's ``direct`` integrator, one pass per delta light (noise-free up to the box pixel filter),
against adsref at ssaa 8 (the same box filter), on covered pixels away from silhouettes and shadow edges.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import adsref
from adsref import testing
from adsref.harness.mitsuba import render_mitsuba
from adsref.scene.model import MeshData
from test_shadows import LIGHTS, grid_plane, scene_dict
from adsref.scene import bundled

CONFIGS = bundled.data_dir()
VARIANT = "scalar_rgb"


def occluder_up():
    """The square occluder facing the camera (up): both renderers see it lit from above."""
    from test_shadows import H_OCC, SQ

    V = np.array([[-SQ, H_OCC, -SQ], [SQ, H_OCC, -SQ], [SQ, H_OCC, SQ], [-SQ, H_OCC, SQ]], float)
    return MeshData(vertices=V, faces=np.array([[0, 2, 1], [0, 3, 2]]))


@pytest.mark.parametrize("light", ["point", "spot", "directional"])
def test_square_over_plane_matches_mitsuba_per_light(light):
    """Seen at an angle (so the shadow under the square shows): median relative error under 1e-4 (issue 14,
    item 4), 99th percentile under 1e-3, on pixels away from silhouettes and shadow edges; the shadow is as
    dark in both."""
    d = scene_dict([LIGHTS[light]], ssaa=8)
    d["camera"] = {"position": [0.0, 3.0, 4.0], "target": [0, 0, 0], "up": [0, 1, 0], "fov": 60}
    sc = adsref.scene_from_dict(d)
    sc = dataclasses.replace(sc, objects=(dataclasses.replace(sc.objects[0], mesh=grid_plane()),
                                          dataclasses.replace(sc.objects[1], mesh=occluder_up())))
    ads = adsref.render(sc)
    mit = render_mitsuba(sc, spp=64, variant=VARIANT)
    assert not any(n.startswith("shadows: Mitsuba traces them") for n in mit.notes)
    mask = testing.interior_mask(ads) & (ads.coverage == 1) & clean_pixels(sc)
    shadowed = mask & (ads.rgb[..., 0] == 0)
    assert mask.sum() > 4000 and shadowed.sum() > 100       # the shadow is part of the comparison
    assert np.max(mit.rgb[shadowed]) < 1e-6                  # Mitsuba's shadow is as dark
    testing.assert_relative_error(ads.rgb, mit.rgb, median=1e-4, p99=1e-3, mask=mask & ~shadowed)


def clean_pixels(sc) -> np.ndarray:
    """Covered pixels away from every shadow edge: rendered light by light with and without shadows, each
    light's ratio is 0 or 1 (no partial visibility in the pixel's ssaa samples) in the pixel's 3 x 3 neighbourhood."""
    from scipy.ndimage import minimum_filter

    ok = np.ones((sc.render.height, sc.render.width), dtype=bool)
    for light in sc.lights:
        one = dataclasses.replace(sc, lights=(light,))
        on = adsref.render(one).rgb.sum(-1)
        off = adsref.render(dataclasses.replace(one, render=dataclasses.replace(one.render, shadows="none")))
        ratio = on / np.maximum(off.rgb.sum(-1), 1e-30)
        ok &= (np.abs(ratio) < 1e-6) | (np.abs(ratio - 1) < 1e-6) | (off.rgb.sum(-1) == 0)
    return minimum_filter(ok, size=3)


def test_showcase_delta_lights_match_mitsuba_with_exact_shadows():
    """The showcase's point, spot and directional lights (no ambient, no area light; ks = 0 so that Mitsuba's
    diffuse BSDF renders it in C++), small: median relative error under 1e-3 on covered pixels away from
    silhouettes and shadow edges (issue 14, item 4); without shadows the shadowed pixels are far off."""
    base = adsref.load_scene(CONFIGS / "showcase.toml")
    objs = tuple(dataclasses.replace(o, material=dataclasses.replace(o.material, specular=(0.0, 0.0, 0.0)))
                 for o in base.objects)
    lights = tuple(light for light in base.lights if light.type in ("point", "spot", "directional"))
    sc = dataclasses.replace(base, objects=objs, lights=lights, ambient=(0.0, 0.0, 0.0),
                             render=dataclasses.replace(base.render, width=160, height=120, ssaa=4, shadows="exact"))
    ads = adsref.render(sc)
    mit = render_mitsuba(sc, spp=16, variant=VARIANT)
    mask = testing.interior_mask(ads) & (ads.coverage == 1) & clean_pixels(sc)
    assert mask.sum() > 4000
    testing.assert_relative_error(ads.rgb, mit.rgb, median=1e-3, mask=mask)
    none = adsref.render(dataclasses.replace(sc, render=dataclasses.replace(sc.render, shadows="none")))
    shadowed = mask & (none.rgb.sum(-1) > 1.5 * ads.rgb.sum(-1))
    assert shadowed.sum() > 100                             # the sphere's shadow is in the comparison
    excess = none.rgb.sum(-1)[shadowed] / np.maximum(mit.rgb.sum(-1)[shadowed], 1e-12)
    assert np.median(excess) > 1.5                          # without shadows those pixels are far too bright


def test_report_lists_shadows_only_when_adsref_has_none():
    base = adsref.load_scene(CONFIGS / "showcase.toml")          # the ball's shadow falls on the floor in view
    small = dataclasses.replace(base.render, width=32, height=24, ssaa=1)
    none = render_mitsuba(dataclasses.replace(base, render=small), spp=1, variant=VARIANT)
    exact = render_mitsuba(dataclasses.replace(base, render=dataclasses.replace(small, shadows="exact")), spp=1,
                           variant=VARIANT)
    assert any(n.startswith("shadows: Mitsuba traces them") for n in none.notes)
    assert not any(n.startswith("shadows: Mitsuba traces them") for n in exact.notes)
    assert any(n.startswith("shadows: traced by both") for n in exact.notes)
    # a plane and a ball whose lights cast no shadow in view (validation_lambert): two objects, but no pixel in a
    # shadow, so no shadows note
    lambert = adsref.load_scene(CONFIGS / "validation_lambert.toml")
    lit = render_mitsuba(dataclasses.replace(lambert, render=dataclasses.replace(lambert.render, width=16,
                                                                                  height=12, ssaa=1)),
                         spp=1, variant=VARIANT)
    assert not any(n.startswith("shadows") for n in lit.notes)
    # a single convex object cannot shadow itself: no note either way (area_lambert: one plane)
    plane = adsref.load_scene(CONFIGS / "area_lambert.toml")
    alone = render_mitsuba(dataclasses.replace(plane, render=dataclasses.replace(plane.render, width=8, height=8,
                                                                                 ssaa=1)), spp=1, variant=VARIANT)
    assert not any(n.startswith("shadows") for n in alone.notes)
