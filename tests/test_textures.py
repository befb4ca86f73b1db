"""Textures: the 256-entry sRGB table, the mip level the image can show, box filtering in linear colour."""

from __future__ import annotations

import numpy as np
from PIL import Image

import adsref
from adsref.geometry.world import build_geometry
from adsref.materials.colors import decode8
from adsref.materials.textures import reduce_texture, texels_needed, texture_level


def test_table_decode_is_the_srgb_formula():
    # IEC 61966-2-1 by hand for every 8-bit code: c/12.92 up to 0.04045, else ((c + 0.055) / 1.055)^2.4
    c = np.arange(256) / 255.0
    expected = np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)
    np.testing.assert_allclose(decode8(np.arange(256, dtype=np.uint8)), expected, rtol=1e-15, atol=0)
    np.testing.assert_allclose(decode8(np.arange(256, dtype=np.uint8), "linear"), c, rtol=0, atol=0)


def test_level_keeps_a_texel_per_sample():
    # 8000^2 on a 64 x 48 image: 64 samples across; 8000 / 64 = 125 >= 64 but 8000 / 128 = 62 < 64, so f = 64
    assert texture_level((8000, 8000), 64) == 64
    assert texture_level((512, 512), 640) == 1                     # smaller than the image: untouched
    rs = adsref.RenderSettings(width=64, height=48, ssaa=2)
    assert texels_needed(rs, None) == 128                          # 64 * ssaa 2 samples along the longer side
    assert texels_needed(rs, np.array([[0.0, 0.0], [0.25, 0.1]])) == 512   # a quarter of the texture: 4x magnified


def test_box_filter_is_the_block_mean_in_linear_colour():
    # 8-bit codes 0 and 255 in each 2 x 2 block: linear values 0 and 1, mean 0.5 (not the decode of code 128, 0.216)
    tex = np.zeros((4, 4, 3), np.uint8)
    tex[0::2, 0::2] = 255
    tex[1::2, 1::2] = 255
    out = reduce_texture(tex, 2, "srgb")
    assert out.shape == (2, 2, 3)
    np.testing.assert_allclose(out, 0.5, atol=1e-15)


def test_large_texture_is_read_at_the_level_the_image_shows(tmp_path):
    """A 2048^2 texture on a 32 x 24 image is kept at 32^2 (f = 64: 2048 / 64 = 32 >= 32 texels needed, 2048 / 128
    = 16 is not); a constant
    texture renders its decoded value (code 200 -> ((200/255 + 0.055) / 1.055)^2.4) either way."""
    Image.fromarray(np.full((2048, 2048, 3), 200, np.uint8)).save(tmp_path / "t.png")
    scene = adsref.scene_from_dict({
        "render": {"width": 32, "height": 24, "shading": "none"},
        "camera": {"type": "orthographic", "position": [0, 5, 0], "target": [0, 0, 0], "up": [0, 0, -1], "height": 2},
        "objects": [{"mesh": "plane", "material": {"texture": "t.png"}}]}, base_dir=tmp_path)
    geo = build_geometry(scene)
    assert geo.textures[0].shape == (32, 32, 3)
    res = adsref.render(scene, backend="numpy")
    expected = ((200 / 255 + 0.055) / 1.055) ** 2.4
    np.testing.assert_allclose(res.rgb[res.mask], expected, rtol=1e-6)
