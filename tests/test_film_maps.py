"""The film's maps at ssaa 1 made by the drjit kernels (adsref.backends.drjit_samples.FilmMaps) are numpy's.

With the kernel backend the coverage, object ids and mask of an ``ssaa = 1`` render are computed on drjit from
the visibility buffers the shading reads, and the images are allocated uncleared: the same kernel zeroes the
pixels no sample covers.  The numpy film (adsref.pipeline.film.Film.resolve) is the reference: coverage is
``vis >= 0`` as 1.0/0.0, the object id is the visible triangle's object (-1 for background), the mask is
``coverage > 0``; so every one of those arrays must be equal, with its dtype, and every uncovered pixel of
every image must hold the background (rgb) or 0 (the layers), exactly.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import adsref
from adsref.scene.load import load_scene
from adsref.scene import bundled
from conftest import require_drjit

DATA = bundled.data_dir()


@pytest.mark.parametrize("name,size", [("showcase.toml", (61, 37)), ("ambient_corner.toml", (1500, 1501)),
                                       ("ambient_convex.toml", (64, 48))])
@pytest.mark.parametrize("shading", ["phong", "gouraud"])
def test_kernel_maps_and_uncovered_pixels_are_numpys(name, size, shading):
    """Odd sizes (int16 ids are packed two to a 32-bit lane), an image of two bands and several launches
    (1500 x 1501 is over a band's 2^21 samples), one object and several, a background colour, with layers."""
    require_drjit()
    scene = load_scene(DATA / name)
    rs = dataclasses.replace(scene.render, width=size[0], height=size[1], ssaa=1, shading=shading,
                             background=(0.2, 0.1, 0.05))
    scene = dataclasses.replace(scene, render=rs)
    want = adsref.render(scene, backend="numpy")
    got = adsref.render(scene, backend="drjit")
    assert got.stats["backend"] == "drjit-llvm"
    assert 0 < np.count_nonzero(want.mask) < want.mask.size          # both covered and uncovered pixels
    for key in ("mask", "coverage", "object_id"):
        a, b = getattr(want, key), getattr(got, key)
        assert a.dtype == b.dtype and a.shape == b.shape, key
        np.testing.assert_array_equal(b, a, err_msg=key)
    if len(scene.objects) > 1:
        assert len(np.unique(got.object_id[got.mask])) > 1
    np.testing.assert_array_equal(got.rgb[~got.mask], np.broadcast_to(np.float32(rs.background),
                                                                      got.rgb[~got.mask].shape))
    for layer in got.layers.values():
        assert not np.any(layer[~got.mask])
    np.testing.assert_allclose(got.rgb, want.rgb, atol=1e-4)     # the kernel's shading: float32 rounding apart


@pytest.mark.parametrize("count", [1, 7, 8, 1001])
@pytest.mark.parametrize("ids", ["one object", "int16", "int32"])
def test_maps_of_launches_in_pieces_are_the_numpy_film_rule(count, ids):
    """FilmMaps fed a visibility buffer in two launches (a copy into the image's buffer), odd and even counts (the
    last 32-bit lane of int16 ids holds one pixel), int32 ids (32767 objects or more): coverage ``vis >= 0`` as
    1.0/0.0, mask ``vis >= 0``, ids ``min(vis, 0)`` (one object) or ``obj_of[vis]``, as the numpy film makes them."""
    require_drjit()
    import drjit as dr
    import drjit.llvm as L

    from adsref.backends.drjit_samples import FilmMaps

    rng = np.random.default_rng(count)
    vis = rng.integers(-1, 50, count).astype(np.int32)
    dtype = np.int32 if ids == "int32" else np.int16
    obj_of = None if ids == "one object" else np.append(rng.integers(0, 30000, 50), -1).astype(dtype)
    maps = FilmMaps(dr, L, count, obj_of, np.dtype(dtype))
    cut = count // 2
    for first, part in ((0, vis[:cut]), (cut, vis[cut:])):
        if len(part):
            maps.write(L.Int32(part), first)
    dr.eval(*maps.record())
    coverage, got, mask = maps.collect()
    np.testing.assert_array_equal(coverage, (vis >= 0).astype(np.float32))
    np.testing.assert_array_equal(mask, vis >= 0)
    want = np.minimum(vis, 0).astype(dtype) if obj_of is None else obj_of[vis]
    assert got.dtype == dtype
    np.testing.assert_array_equal(got, want)
