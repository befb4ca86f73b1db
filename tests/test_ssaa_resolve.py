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
    from adsref.backends import select
    from adsref.geometry.world import cached_geometry
    from adsref.pipeline.render import setup
    from adsref.shaders.context import ShadingContext
    from adsref.shaders.modes import shader_for

    geo = cached_geometry(scene)
    plan = select.decide("drjit", scene, len(geo.faces))
    frame, tris = setup(scene, geo, plan.setup)
    ctx = ShadingContext.of(scene, geo, frame, tris, plan.depth)
    rs = scene.render
    return select.stages(plan, ctx, shader_for(ctx), tris, rs.height * rs.ssaa)[0].shading, ctx.materials.tri_object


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
        L = kernel.L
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


@pytest.mark.parametrize("k,shading", [(2, "phong"), (3, "phong"), (3, "gouraud"), (5, "flat")])
def test_fused_resolve_shades_the_samples_the_unfused_one_stores(k, shading, monkeypatch):
    """Without shadows the drjit resolve shades each pixel's samples inside its filter loop
    (``KernelResolve.fused``) instead of reading a band of stored samples.  The samples are the same expressions
    (``SampleKernel.values``) at the same sample centres, summed in the same order, so the images are bit-equal
    to the stored-samples path; pixels that see nothing (skipped by the fused loop) keep the background, object
    -1 and coverage 0, which the numpy backend gives independently (its box filter over numpy-shaded samples)."""
    require_drjit()
    from adsref.backends import drjit_resolve

    scene = adsref.scene_from_dict({
        "render": {"width": 23, "height": 17, "ssaa": k, "shading": shading, "background": [0.25, 0.5, 0.125]},
        "camera": {"position": [0, 0, 4], "target": [0, 0, 0]},
        "objects": [{"mesh": "sphere", "radius": 0.8, "translate": [-0.7, 0, 0]},
                    {"mesh": "box", "size": 1.0, "translate": [0.8, 0, 0],
                     "material": {"specular": [0.5, 0.5, 0.5], "shininess": 30}}],
        "lights": [{"type": "point", "position": [1, 2, 3], "color": [5, 5, 5]},
                   {"type": "directional", "direction": [-1, -1, -1], "color": [0.5, 0.5, 0.5]}]})
    fused = adsref.render(scene, backend="drjit")
    init = drjit_resolve.KernelResolve.__init__

    def stored(self, *args):
        init(self, *args)
        assert self.fused                                   # no shadows: the fused path is what ran above
        self.fused = False

    monkeypatch.setattr(drjit_resolve.KernelResolve, "__init__", stored)
    unfused = adsref.render(scene, backend="drjit")
    host = adsref.render(scene, backend="numpy")
    np.testing.assert_array_equal(fused.rgb, unfused.rgb)
    for name in fused.layers:
        np.testing.assert_array_equal(fused.layers[name], unfused.layers[name])
    np.testing.assert_array_equal(fused.coverage, host.coverage)
    np.testing.assert_array_equal(fused.object_id, host.object_id)
    assert (host.coverage == 0).any() and (host.object_id == -2).any()   # background pixels and mixed ones
    np.testing.assert_allclose(fused.rgb, host.rgb, rtol=1e-5, atol=1e-6)
