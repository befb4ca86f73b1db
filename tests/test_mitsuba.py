"""The Mitsuba harness: translation, pi bookkeeping, per-light references, the Phong BSDF, variants.

References are Mitsuba 3 renders (scalar_rgb, so the suite runs anywhere in
seconds); the tolerances are the issue's: adsref at ssaa = 8 against a 64-spp
per-light Mitsuba render agree to a median relative error of 1e-4 and a 99th
percentile of 1e-3 on covered pixels away from silhouettes.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

import adsref
from adsref import testing
from adsref.harness.mitsuba import DIRECT_DELTA, DIRECT_MIS, render_mitsuba
from adsref.harness.variant import choose_variant, find_llvm
from adsref.scene import bundled

CONFIGS = bundled.data_dir()
VARIANT = "scalar_rgb"


def _load(name):
    return adsref.load_scene(CONFIGS / f"{name}.toml")


@pytest.mark.parametrize("name", ["validation_lambert", "validation_phong"])
def test_per_light_reference_agrees_with_adsref(name):
    scene = _load(name)
    assert scene.render.ssaa == 8
    ads = adsref.render(scene)
    mit = render_mitsuba(scene, spp=64, variant=VARIANT)
    assert mit.mode == "per-light" and len(mit.passes) == 3
    assert mit.includes_specular == (name == "validation_phong")
    mask = testing.interior_mask(ads) & (ads.coverage == 1)
    assert mask.sum() > 1000
    got = testing.assert_relative_error(mit.rgb, ads.rgb, median=1e-4, p99=1e-3, mask=mask)
    assert got["median"] > 0  # two different renderers: not the same image by accident


def test_direct_integrator_keeps_one_emitter_sample():
    """Mitsuba 3.9.1 counts delta lights emitter_samples times (issue 1861): 4 samples gave 4x the brightness.

    The harness must build 'direct' with emitter_samples = 1; this also shows the bug is still there, so that
    a Mitsuba upgrade that fixes it is noticed (then the guard may go)."""
    assert DIRECT_DELTA["emitter_samples"] == 1 and DIRECT_MIS["emitter_samples"] == 1
    import mitsuba as mi

    from adsref.harness import mitsuba as MB

    scene = adsref.scene_from_dict({"render": {"width": 8, "height": 6},
                                    "camera": {"position": [0, 3, 0.01], "target": [0, 0, 0]},
                                    "objects": [{"mesh": "plane", "size": 20, "material": {"diffuse": [0.5] * 3}}],
                                    "lights": [{"type": "directional", "direction": [0, -1, 0], "color": [1, 1, 1]}]})
    adsref.harness.variant.load_mitsuba(VARIANT, quiet=True)
    b = MB._Builder(mi, scene, adsref.geometry.world.cached_geometry(scene), 4, False, 0)
    light = {"light": b.emitter(scene.lights[0])}
    one = np.asarray(mi.render(mi.load_dict(b.scene_dict(light, DIRECT_DELTA)), spp=4))
    four = np.asarray(mi.render(mi.load_dict(b.scene_dict(light, {**DIRECT_DELTA, "emitter_samples": 4})), spp=4))
    # kd * c * cos = 0.5 exactly: E = pi, L = kd / pi * E
    np.testing.assert_allclose(one, 0.5, rtol=1e-5)
    np.testing.assert_allclose(four, 2.0, rtol=1e-5)


def test_joint_render_is_noisier_than_per_light():
    scene = _load("validation_lambert")
    ads = adsref.render(scene)
    mask = testing.interior_mask(ads)
    per = render_mitsuba(scene, spp=16, variant=VARIANT)
    joint = render_mitsuba(scene, spp=16, variant=VARIANT, mode="joint")
    e_per = np.median(adsref.report.metrics.relative_error(per.rgb, ads.rgb)[mask])
    e_joint = np.median(adsref.report.metrics.relative_error(joint.rgb, ads.rgb)[mask])
    assert e_joint > 10 * e_per


def test_ambient_on_convex_object_matches_constant_emitter():
    """ka == kd and a convex, isolated sphere: Mitsuba's constant emitter gives kd * A exactly (no occlusion);
    the residual is Monte-Carlo noise of the cosine-weighted hemisphere (1/sqrt(spp))."""
    scene = _load("ambient_convex")
    ads = adsref.render(scene)
    mit = render_mitsuba(scene, spp=256, variant=VARIANT)
    assert mit.includes_ambient and mit.passes == ["ambient (constant emitter)"]
    mask = testing.interior_mask(ads)
    ratio = mit.rgb[mask].sum(-1) / ads.rgb[mask].sum(-1)
    assert abs(np.mean(ratio) - 1.0) < 2e-3
    assert np.percentile(np.abs(ratio - 1), 99) < 0.05


def test_ambient_not_comparable_when_ka_differs():
    scene = _load("validation_lambert")
    objs = tuple(dataclasses.replace(o, material=dataclasses.replace(o.material, ambient=(1.0, 1.0, 1.0)))
                 for o in scene.objects)
    scene = dataclasses.replace(scene, objects=objs, ambient=(0.2, 0.2, 0.2),
                                render=dataclasses.replace(scene.render, width=16, height=12, ssaa=1))
    mit = render_mitsuba(scene, spp=4, variant=VARIANT)
    assert not mit.includes_ambient
    assert any("ambient not comparable" in n for n in mit.notes)


def test_ptracer_spp_not_a_power_of_four_finishes():
    """Mitsuba 3.9.1's ptracer hangs with the multijitter sampler unless spp is a power of 4: area passes use
    the independent sampler (this would time out otherwise)."""
    mit = render_mitsuba(_load("area_plane"), spp=6, variant=VARIANT)
    assert mit.passes == ["area light 0 (ptracer)"] and np.isfinite(mit.rgb).all()


def test_ambient_pass_has_no_specular_lobe():
    """ks > 0 with ambient: the constant emitter must light only ka * A (the ADS ambient has no specular part).

    64 spp: the mean ratio's Monte-Carlo error there is a few 1e-4 (measured |mean - 1| <= 3.4e-4 over seeds 0-2,
    6.5e-5 to 1e-4 at 256 spp), far inside 5e-3; the bug moved it by 0.44.  (The Phong BSDF is Python in
    scalar_rgb, so each spp costs; 256 spp took 20 s.)"""
    scene = _load("ambient_convex")
    objs = tuple(dataclasses.replace(o, material=dataclasses.replace(o.material, specular=(0.8, 0.8, 0.8),
                                                                     shininess=8.0)) for o in scene.objects)
    scene = dataclasses.replace(scene, objects=objs)
    ads = adsref.render(scene)
    mit = render_mitsuba(scene, spp=64, variant=VARIANT)
    mask = testing.interior_mask(ads)
    ratio = mit.rgb[mask].sum(-1) / ads.rgb[mask].sum(-1)
    assert abs(np.mean(ratio) - 1.0) < 5e-3  # the bug gave 1.44


def test_area_light_directionalarea_ptracer():
    """The lecture's area light against directionalarea + ptracer: unit scale (E = pi c) up to particle noise."""
    scene = _load("area_plane")
    ads = adsref.render(scene)
    mit = render_mitsuba(scene, spp=256, variant=VARIANT)
    from scipy.ndimage import binary_dilation, binary_erosion

    beam = ads.rgb.sum(-1) > 0
    lit = testing.interior_mask(ads) & binary_erosion(beam, iterations=2)
    dark = testing.interior_mask(ads) & ~binary_dilation(beam, iterations=2)
    assert lit.sum() > 50 and dark.sum() > 50
    ratio = mit.rgb[lit].sum(-1) / ads.rgb[lit].sum(-1)
    assert abs(np.median(ratio) - 1.0) < 0.02
    # outside the beam the rasterizer's mask and the physical beam agree: no light there
    assert np.all(mit.rgb[dark] < 1e-3 * ads.rgb[lit].mean())


def test_orthographic_camera_matches():
    scene = adsref.scene_from_dict({
        "render": {"width": 32, "height": 24, "ssaa": 8},
        "camera": {"type": "orthographic", "position": [0.5, 4, 3], "target": [0, 0, 0], "height": 3},
        "objects": [{"mesh": "plane", "size": 8, "material": {"diffuse": [0.6, 0.5, 0.4]}}],
        "lights": [{"type": "point", "position": [0.4, 1.5, -0.3], "color": [2, 2, 2]}]})
    ads = adsref.render(scene)
    mit = render_mitsuba(scene, spp=64, variant=VARIANT)
    testing.assert_relative_error(mit.rgb, ads.rgb, median=1e-4, p99=1e-3, mask=testing.interior_mask(ads))


def test_non_physical_choices_are_reported():
    d = {"render": {"width": 8, "height": 6}, "objects": [{"mesh": "plane", "size": 4}],
         "lights": [{"type": "point", "position": [0, 1, 0], "attenuation": [1, 0.5, 0.2]},
                    {"type": "spot", "position": [0, 2, 0], "direction": [0, -1, 0], "falloff": "smoothstep"}]}
    mit = render_mitsuba(adsref.scene_from_dict(d), spp=1, variant=VARIANT)
    assert any("not inverse square" in n for n in mit.notes)
    assert any("smoothstep" in n for n in mit.notes)


def test_variant_falls_back_to_scalar_without_llvm16(monkeypatch, tmp_path):
    """No LLVM 16+: scalar_rgb with one line saying why; an LLVM 15 path is refused (it crashes drjit)."""
    monkeypatch.setattr("adsref.backends.runtime._SEARCH", (str(tmp_path),))
    monkeypatch.delenv("DRJIT_LIBLLVM_PATH", raising=False)
    (tmp_path / "libLLVM-15.so.1").write_bytes(b"")
    variant, msg = choose_variant()
    assert variant == "scalar_rgb" and "LLVM 15" in msg and "libllvm19" in msg and "\n" not in msg
    monkeypatch.setenv("DRJIT_LIBLLVM_PATH", str(tmp_path / "libLLVM-15.so.1"))
    path, why = find_llvm()
    assert path is None and "needs 16" in why
    (tmp_path / "libLLVM-19.so").write_bytes(b"")
    monkeypatch.delenv("DRJIT_LIBLLVM_PATH")
    assert find_llvm()[0] == str(tmp_path / "libLLVM-19.so")
    assert choose_variant("scalar_rgb")[0] == "scalar_rgb"


def test_texture_carried_over_with_the_same_orientation(tmp_path):
    """A smooth, asymmetric 4 x 4 texture: bilinear in both renderers, v up in adsref, flipped for Mitsuba."""
    from PIL import Image

    yy, xx = np.mgrid[0:4, 0:4]
    tex = np.stack([xx * 60 + 20, yy * 60 + 20, np.full_like(xx, 90)], -1).astype(np.uint8)
    Image.fromarray(tex).save(tmp_path / "grad.png")
    scene = adsref.scene_from_dict({
        "render": {"width": 32, "height": 32, "ssaa": 8},
        "camera": {"position": [0.2, 3, 0.3], "target": [0, 0, 0], "up": [0, 0, -1], "fov": 50},
        "objects": [{"mesh": "plane", "size": 2, "material": {"texture": "grad.png"}}],
        "lights": [{"type": "directional", "direction": [0.2, -1, 0.1], "color": [1, 1, 1]}]}, base_dir=tmp_path)
    ads = adsref.render(scene)
    mit = render_mitsuba(scene, spp=64, variant=VARIANT)
    testing.assert_relative_error(mit.rgb, ads.rgb, median=1e-4, p99=1e-3, mask=testing.interior_mask(ads, 2))


def test_vertex_colours_and_two_sided_carried_over():
    """Per-vertex kd (mesh_attribute in Mitsuba) on a quad seen from below with cull = "none" (twosided)."""
    V = np.array([[-1.0, 0, -1.0], [-1.0, 0, 1.0], [1.0, 0, -1.0], [1.0, 0, 1.0]])
    kd = np.array([[0.9, 0.1, 0.1], [0.1, 0.9, 0.1], [0.1, 0.1, 0.9], [0.8, 0.8, 0.8]])
    quad = adsref.MeshData(vertices=V, faces=np.array([[0, 1, 2], [2, 1, 3]]), kd=kd)
    scene = adsref.Scene(
        render=adsref.RenderSettings(width=32, height=32, ssaa=8, cull="none"),
        camera=adsref.Camera(position=(0.2, -3, 0.3), target=(0, 0, 0), up=(0, 0, -1), fov=50),
        objects=(adsref.SceneObject(mesh=quad),),
        lights=(adsref.PointLight(position=(0.3, -1.5, 0.2), color=(2, 2, 2)),))
    ads = adsref.render(scene)
    assert ads.mask.sum() > 300
    mit = render_mitsuba(scene, spp=64, variant=VARIANT)
    testing.assert_relative_error(mit.rgb, ads.rgb, median=1e-4, p99=1e-3, mask=testing.interior_mask(ads, 1))


def test_non_finite_mitsuba_pixels_are_reported_not_propagated(monkeypatch):
    """If Mitsuba returns NaN or inf somewhere, the harness zeroes those pixels, says so, and the metrics leave
    them out instead of becoming NaN."""
    import mitsuba as mi

    from adsref.harness.comparison import compare

    real = mi.render

    def spoiled(*a, **k):
        img = np.array(real(*a, **k))
        img[5, 7] = np.nan
        img[6, 8] = np.inf
        return img

    monkeypatch.setattr(mi, "render", spoiled)
    comp = compare(_load("validation_lambert"), spp=4, variant=VARIANT)
    assert any("non-finite" in n for n in comp.notes)
    assert not comp.mitsuba.finite[5, 7] and not comp.mitsuba.finite[6, 8]
    for region in ("covered", "all"):
        m = comp.metrics[region]
        assert all(np.isfinite(m[k]) for k in ("rmse", "relmse", "max_abs", "cie2000_mean", "flip_mean"))
    H, W = comp.mitsuba.rgb.shape[:2]
    assert comp.metrics["all"]["pixels"] == H * W - 2 and comp.metrics["all"]["nonfinite"] == 2


def test_missing_mitsuba_names_an_install_that_exists(monkeypatch):
    """Without Mitsuba the error says how to install it: the pin in pyproject.toml's dependencies (there is no
    ``[mitsuba]`` extra to name)."""
    import sys
    import tomllib

    from adsref.harness.variant import load_mitsuba

    meta = tomllib.loads((Path(__file__).resolve().parents[1] / "pyproject.toml").read_text())["project"]
    pin = next(d for d in meta["dependencies"] if d.startswith("mitsuba"))
    monkeypatch.setitem(sys.modules, "mitsuba", None)   # `import mitsuba` now raises ImportError
    with pytest.raises(RuntimeError, match="not installed") as err:
        load_mitsuba("scalar_rgb", quiet=True)
    assert f"pip install '{pin}'" in str(err.value)
    assert "mitsuba" not in meta.get("optional-dependencies", {}) and "[mitsuba]" not in str(err.value)
