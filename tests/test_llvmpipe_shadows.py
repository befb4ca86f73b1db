"""The llvmpipe shadow-map peer (comparisons/llvmpipe_shadows.py) casts the shadow a closed form predicts.

A square of side 1 at height h = 1 over a floor, a light at height H = 3 straight above its centre: the shadow on
the floor is the central projection of the square from the light, the square of half-side 0.5 H / (H - h) = 0.75
(similar triangles).  Each floor pixel's point is the camera ray through its centre met with the plane y = 0
(adsref's camera frame and image plane, independent of the peer's GL matrices); pixels seeing the square itself
or within a margin of the shadow's edge (a pixel's and a few texels' footprint) are left out.  A cube face or
axis set up wrongly moves or loses the shadow, and the test fails.  Skipped where llvmpipe/moderngl is absent.
"""

import numpy as np
import pytest

from adsref.pipeline.cameras import camera_frame, image_plane
from adsref.scene.model import (Camera, Material, PointLight, RenderSettings, Scene, SceneObject, ShadowMapSettings,
                                SpotLight)

H, h, HALF = 3.0, 1.0, 0.5
SHADOW_HALF = HALF * H / (H - h)      # 0.75
SIZE, MAP = 256, 512
MARGIN = 0.06                         # world units: > pixel footprint (~0.02) + 2 texels + bias (~0.03)


def _peer_module():
    pytest.importorskip("moderngl", reason="moderngl is not installed")
    from comparisons import llvmpipe_peer
    ok, why = llvmpipe_peer.available()
    if not ok:
        pytest.skip(f"llvmpipe is unavailable: {why}")
    from comparisons import llvmpipe_shadows
    return llvmpipe_shadows


def _scene(light) -> Scene:
    floor = SceneObject(mesh="plane", params={"size": 8.0}, material=Material(diffuse=(0.7,) * 3))
    square = SceneObject(mesh="plane", params={"size": 2 * HALF}, translate=(0.0, h, 0.0),
                         material=Material(diffuse=(0.2, 0.4, 0.8)))
    return Scene(render=RenderSettings(width=SIZE, height=SIZE, shading="phong", shadows="map",
                                       shadow_map=ShadowMapSettings(size=MAP)),
                 camera=Camera(position=(0.7, 6.0, 3.0), target=(0.0, 0.0, 0.0), fov=45.0),
                 ambient=(0.05, 0.05, 0.05), objects=(floor, square), lights=(light,))


@pytest.mark.parametrize("light", [PointLight(position=(0.0, H, 0.0), color=(10.0,) * 3),
                                   SpotLight(position=(0.0, H, 0.0), direction=(0.0, -1.0, 0.0), color=(10.0,) * 3,
                                             inner=60.0, outer=70.0)], ids=["point-cube", "spot"])
def test_peer_shadow_is_the_squares_projection(light):
    ls = _peer_module()
    scene = _scene(light)
    peer = ls.ShadowPeer(scene)
    try:
        none = peer.frame("none").copy()
        shadowed = peer.frame("cold").copy()
    finally:
        peer.release()
    frame = camera_frame(scene.camera, SIZE, SIZE)
    j, i = np.meshgrid(np.arange(SIZE) + 0.5, np.arange(SIZE) + 0.5)
    sx, sy = image_plane(frame, j, i)
    d = sx[..., None] * frame.right + sy[..., None] * frame.up + frame.forward
    t_floor = -frame.eye[1] / d[..., 1]
    floor = frame.eye + t_floor[..., None] * d
    at_square = frame.eye + ((h - frame.eye[1]) / d[..., 1])[..., None] * d
    sees_square = (np.abs(at_square[..., 0]) < HALF + MARGIN) & (np.abs(at_square[..., 2]) < HALF + MARGIN)
    edge = np.maximum(np.abs(floor[..., 0]), np.abs(floor[..., 2]))
    lit_by_light = none.sum(-1) > 3 * 0.05 * 0.7 * 3       # the direct term well above ambient (0.7 x 0.05 x 3)
    keep = (t_floor > 0) & (np.abs(floor).max(-1) < 3.9) & ~sees_square & \
        (np.abs(edge - SHADOW_HALF) > MARGIN) & lit_by_light
    expected = edge < SHADOW_HALF
    got = shadowed.sum(-1) < 0.5 * none.sum(-1)
    assert keep.sum() > 10000 and expected[keep].sum() > 1000     # both states well represented
    wrong = np.flatnonzero((got != expected)[keep])
    assert len(wrong) == 0, f"{len(wrong)} of {keep.sum()} floor pixels with the wrong shadow state"
    # away from the shadow the image is the unshadowed one
    assert np.array_equal(shadowed[keep & ~expected], none[keep & ~expected])
