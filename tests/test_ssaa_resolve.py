"""The resolve stage of a supersampled render on both backends, on the same samples.

``ssaa = k`` averages each pixel's k x k samples (SPEC section 3, a box filter). The film's numpy box filter
(:func:`adsref.pipeline.film.box_filter`, itself checked against block means of a k-times larger render in
tests/test_raster.py) is the reference; the drjit resolve (:class:`adsref.backends.drjit_resolve.KernelResolve`)
does the same float64 sums in the same order, so on identical samples the pixels, coverage and object ids are
bit-equal. The samples here are random (so no shading agreement is assumed), with uncovered samples, a
background colour and two objects.
"""

from __future__ import annotations

import numpy as np
import pytest

import adsref
from adsref.backends.numpy_shading import NumpyShading
from adsref.pipeline.film import Film, box_filter
from conftest import require_drjit


def _kernel(scene):
    """The drjit sample kernel that ``render(backend="drjit")`` would shade ``scene`` with."""
    from adsref.backends.select import select
    from adsref.geometry.world import cached_geometry
    from adsref.pipeline.render import setup
    from adsref.shaders.context import ShadingContext
    from adsref.shaders.modes import shader_for

    geo = cached_geometry(scene)
    frame, tris = setup(scene, geo, "drjit")
    ctx = ShadingContext.of(scene, geo, frame, tris)
    rs = scene.render
    return select("drjit", ctx, shader_for(ctx), tris, rs.height * rs.ssaa).shading, ctx.materials.tri_object


@pytest.mark.parametrize("k,layers", [(2, False), (3, True), (4, True)])
def test_kernel_resolve_is_the_numpy_box_filter_bit_for_bit(k, layers):
    require_drjit()
    scene = adsref.scene_from_dict({
        "render": {"width": 7, "height": 6, "ssaa": k, "background": [0.25, 0.5, 0.125]},
        "camera": {"position": [0, 0, 4], "target": [0, 0, 0]},
        "objects": [{"mesh": "sphere", "radius": 0.8, "translate": [-0.7, 0, 0]},
                    {"mesh": "box", "size": 1.0, "translate": [0.8, 0, 0]}],
        "lights": [{"type": "point", "position": [1, 2, 3], "color": [5, 5, 5]}]})
    kernel, tri_object = _kernel(scene)
    R = len(tri_object)
    rs = scene.render
    device = Film(rs, layers, tri_object, 2, kernel)
    host = Film(rs, layers, tri_object, 2, NumpyShading(None))
    assert device.device is not None and host.device is None
    rng = np.random.default_rng(k)
    W = rs.width * k
    for band in ((0, 2 * k), (2 * k, rs.height * k)):        # two bands of whole pixel rows
        n = (band[1] - band[0]) * W
        vis = rng.integers(-1, R, n).astype(np.int32)
        vis[rng.random(n) < 0.3] = -1                        # uncovered samples
        vis[: W * k] = rng.integers(0, 3, W * k)             # a pixel row whose samples all see object 0
        vis[-W * k:] = -1                                    # and one that sees nothing
        values = [rng.random((n, 3), dtype=np.float32) * 3 for _ in range(4 if layers else 1)]
        for v in values:
            v[vis < 0] = 0.0                                 # no sample is shaded where nothing is seen
        dr, L = kernel.dr, kernel.L
        device.resolve(band, vis, device.shaded(kernel, [L.Float(v.ravel()) for v in values]))
        host.resolve(band, vis, [v.copy() for v in values])
    device.collect(kernel)
    for got, ref in zip(device.images, host.images):
        np.testing.assert_array_equal(got, ref)
    np.testing.assert_array_equal(device.coverage, host.coverage)
    np.testing.assert_array_equal(device.object_id, host.object_id)
    assert (host.object_id == -2).any() and (host.object_id >= 0).any() and (host.object_id == -1).any()


def test_box_filter_is_the_block_mean():
    """The numpy box filter against the mean of each k x k block, computed by reshaping (k = 3)."""
    img = np.random.default_rng(0).random((6, 9, 3), dtype=np.float32)
    blocks = img.astype(np.float64).reshape(2, 3, 3, 3, 3).mean(axis=(1, 3))
    np.testing.assert_allclose(box_filter(img, 3), blocks, rtol=1e-7)
