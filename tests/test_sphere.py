"""A finely tessellated sphere in Phong mode against the analytic sphere (ray-sphere hit, n = P / r)."""

import numpy as np

import adsref
from adsref.testing.analytic import ads_reference, camera_rays, hit_sphere, unit

W = H = 128
CAM = dict(position=[0.0, 0.4, 3.5], target=[0, 0, 0], up=[0, 1, 0], fov=40)
LIGHTS = [dict(type="point", position=[2.0, 2.0, 2.5], color=[6, 6, 6]),
          dict(type="directional", direction=[-0.5, -0.2, -1.0], color=[0.3, 0.3, 0.3])]
KA, KD, KS, P = [0.8, 0.3, 0.2], [0.8, 0.3, 0.2], [0.4, 0.4, 0.4], 16.0


def test_tessellated_sphere_within_half_percent_of_analytic(backend):
    scene = adsref.scene_from_dict({
        "render": {"width": W, "height": H, "shading": "phong"},
        "camera": CAM,
        "ambient": {"color": [0.05, 0.05, 0.05]},
        "objects": [{"mesh": "sphere", "radius": 1.0, "subdivisions": 6,
                     "material": {"ambient": KA, "diffuse": KD, "specular": KS, "shininess": P}}],
        "lights": LIGHTS,
    })
    res = adsref.render(scene, backend=backend)
    o, d = camera_rays(CAM["position"], CAM["target"], CAM["up"], CAM["fov"], W, H)
    Ph, hit = hit_sphere(o, d, np.zeros(3), 1.0)
    n = unit(Ph)
    cos_view = np.sum(n * -d, -1)
    away = hit & (cos_view > 0.3)  # away from the silhouette
    amb, dif, spe = ads_reference(Ph[away], n[away], CAM["position"], KA, KD, KS, P, [0.05] * 3, LIGHTS)
    ref = amb + dif + spe
    got = res.rgb[away]
    assert res.mask[away].all()
    rel = np.abs(got - ref).max(-1) / ref.max(-1)
    assert away.sum() > 5000
    assert rel.max() < 5e-3, f"max relative error {rel.max():.4f}"
