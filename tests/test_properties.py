"""Property tests (hypothesis) over random valid scenes.

- outputs are finite and non-negative, and the layers sum to rgb;
- translating the whole scene (camera and lights included) changes nothing;
- scaling every length by s, with inverse-square intensities times s^2, changes nothing;
- the two Phong backends (numpy and the drjit kernel) agree (smooth scenes with no light in a triangle's plane,
  so that no pixel sits on a step that float32 rounding could put on either side).

The invariances are checked on pixels away from silhouettes, with smooth
light falloffs (a hard spot edge or an area light's rim may move by a rounding
step under translation, which is correct behaviour, not a difference).
"""

from __future__ import annotations

import copy

import numpy as np
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

import adsref
from adsref import testing
from adsref.geometry.world import build_geometry
from conftest import require_drjit

unit = st.floats(0.0, 1.0)
colour = st.lists(st.floats(0.0, 1.0), min_size=3, max_size=3)
vec = st.lists(st.floats(-1.0, 1.0), min_size=3, max_size=3)


def _nonzero(v):
    return v if max(abs(x) for x in v) > 1e-3 else [0.0, -1.0, 0.0]


@st.composite
def lights(draw, smooth=False):
    kind = draw(st.sampled_from(["point", "directional", "spot"] + ([] if smooth else ["area"])))
    c = draw(st.lists(st.floats(0.0, 3.0), min_size=3, max_size=3))
    if smooth:  # lights well clear of every surface: on a surface, spec's n.l > 0 rule is a step
        u = np.asarray(_nonzero(draw(vec)), dtype=float)
        far = (3.5 * u / np.linalg.norm(u)).tolist()
    if kind == "point":
        pos = far if smooth else draw(st.lists(st.floats(-2.0, 2.0), min_size=3, max_size=3))
        return {"type": "point", "position": pos, "color": c}
    if kind == "directional":
        return {"type": "directional", "direction": _nonzero(draw(vec)), "color": c}
    if kind == "spot":
        inner = draw(st.floats(0.0, 60.0))
        outer = draw(st.floats(inner + (5.0 if smooth else 0.0), 90.0)) if inner + 5.0 <= 90.0 else 90.0
        falloff = draw(st.sampled_from(["linear_cosine", "smoothstep", "d3d9"] if smooth else
                                       ["linear_angle", "linear_cosine", "smoothstep", "d3d9"]))
        pos = far if smooth else [draw(st.floats(-1.0, 1.0)), draw(st.floats(1.0, 3.0)), draw(st.floats(-1.0, 1.0))]
        return {"type": "spot", "position": pos, "direction": [-x for x in pos] if smooth else [0.0, -1.0, 0.0],
                "color": c, "inner": inner, "outer": outer, "falloff": falloff}
    return {"type": "area", "direction": [draw(st.floats(-0.5, 0.5)), -1.0, draw(st.floats(-0.5, 0.5))],
            "center": [0.0, 2.0, 0.0], "edge1": [draw(st.floats(0.2, 2.0)), 0, 0],
            "edge2": [0, 0, draw(st.floats(0.2, 2.0))], "color": c}


@st.composite
def scenes(draw, smooth=False):
    objects = []
    for _ in range(draw(st.integers(1, 2))):
        mesh = draw(st.sampled_from(["plane", "sphere", "box"]))
        obj = {"mesh": mesh, "translate": [0.5 * x for x in draw(vec)],
               "rotate": draw(st.lists(st.floats(-90, 90), min_size=3, max_size=3)),
               "scale": draw(st.lists(st.floats(0.5, 1.2), min_size=3, max_size=3)),
               "material": {"ambient": draw(colour), "diffuse": draw(colour), "specular": draw(colour),
                            # shininess 0 makes the specular term a step at n.l = 0 (0^0 = 1): not smooth
                            "shininess": draw(st.floats(1.0 if smooth else 0.0, 100.0))}}
        if mesh == "sphere":
            obj["subdivisions"] = 2
        objects.append(obj)
    theta = draw(st.floats(0.0, 2 * np.pi))
    return {
        "render": {"width": 40, "height": 30, "shading": draw(st.sampled_from(
                       ["none", "gouraud", "phong"] if smooth else ["none", "flat", "gouraud", "phong"])),
                   "specular_model": draw(st.sampled_from(["phong", "blinn"])),
                   "ssaa": draw(st.sampled_from([1, 2])), "cull": draw(st.sampled_from(["back", "none"]))},
        "camera": {"position": [3.5 * np.cos(theta), draw(st.floats(0.5, 3.0)), 3.5 * np.sin(theta)],
                   "target": [0.0, 0.0, 0.0], "fov": draw(st.floats(30.0, 70.0))},
        "ambient": {"color": draw(st.lists(st.floats(0.0, 0.3), min_size=3, max_size=3))},
        "objects": objects,
        "lights": draw(st.lists(lights(smooth), min_size=1, max_size=3)),
    }


SETTINGS = settings(max_examples=30, deadline=None, derandomize=True,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])


@SETTINGS
@given(scenes())
def test_outputs_finite_nonnegative_and_layers_sum(d):
    res = adsref.render(adsref.scene_from_dict(d))
    assert np.all(np.isfinite(res.rgb)) and res.rgb.min() >= 0
    total = sum(res.layers[k].astype(np.float64) for k in ("ambient", "diffuse", "specular"))
    full = res.coverage == 1
    np.testing.assert_allclose(total[full], res.rgb[full], rtol=1e-5, atol=1e-6)
    for layer in res.layers.values():
        assert np.all(np.isfinite(layer)) and layer.min() >= 0


def _translate(d, t):
    d = copy.deepcopy(d)
    add = lambda p: [a + b for a, b in zip(p, t)]  # noqa: E731
    for o in d["objects"]:
        o["translate"] = add(o["translate"])
    d["camera"]["position"] = add(d["camera"]["position"])
    d["camera"]["target"] = add(d["camera"]["target"])
    for L in d["lights"]:
        for k in ("position", "center"):
            if k in L:
                L[k] = add(L[k])
    return d


def _scale(d, s):
    d = copy.deepcopy(d)
    mul = lambda p: [a * s for a in p]  # noqa: E731
    for o in d["objects"]:
        o["translate"] = mul(o["translate"])
        o["scale"] = mul(o["scale"])
    d["camera"]["position"] = mul(d["camera"]["position"])
    d["camera"]["target"] = mul(d["camera"]["target"])
    for L in d["lights"]:
        if "position" in L:
            L["position"] = mul(L["position"])
            L["color"] = [c * s * s for c in L["color"]]   # inverse square: the same irradiance at s times the distance
    return d


def _assert_same(a, b):
    mask = testing.interior_mask(a, margin=1) & testing.interior_mask(b, margin=1) & (a.coverage == 1)
    assume(mask.sum() >= 50)  # scenes whose objects hardly show say nothing about invariance
    x, y = a.rgb[mask].astype(np.float64), b.rgb[mask].astype(np.float64)
    scale = max(float(np.abs(y).max()), 1e-12)
    np.testing.assert_allclose(x, y, rtol=1e-3, atol=1e-5 * scale)


def _grazing(d) -> bool:
    """Whether a light grazes a vertex (``|n.l| < 1e-9``), where Gouraud shading is not invariant: the model's
    specular term is gated by ``n.l > 0`` and jumps from 0 to ``(n.h)^p`` there, so a normal's last-bit rounding
    (a sphere's equator vertex under a light straight above: ``n.l = +-9e-18``) flips a vertex colour."""
    from adsref.geometry.world import build_geometry

    geo = build_geometry(adsref.scene_from_dict(d))
    for light in d["lights"]:
        if "position" in light:
            l = np.asarray(light["position"]) - geo.vertices
            l /= np.maximum(np.linalg.norm(l, axis=1, keepdims=True), 1e-300)
        elif "direction" in light:
            l = -np.asarray(light["direction"], dtype=float) / np.linalg.norm(light["direction"])
        else:
            continue
        if np.any(np.abs(np.sum(geo.normals * l, axis=-1)) < 1e-9):
            return True
    return False


@SETTINGS
@given(scenes(smooth=True), st.lists(st.floats(-100.0, 100.0), min_size=3, max_size=3))
def test_translating_everything_changes_nothing(d, t):
    assume(d["render"]["shading"] != "gouraud" or not _grazing(d))
    a = adsref.render(adsref.scene_from_dict(d))
    b = adsref.render(adsref.scene_from_dict(_translate(d, t)))
    _assert_same(b, a)


@SETTINGS
@given(scenes(smooth=True), st.sampled_from([1e-3, 0.1, 7.0, 1e3]))
def test_uniform_scaling_with_inverse_square_rescaled_changes_nothing(d, s):
    assume(d["render"]["shading"] != "gouraud" or not _grazing(d))
    a = adsref.render(adsref.scene_from_dict(d))
    b = adsref.render(adsref.scene_from_dict(_scale(d, s)))
    _assert_same(b, a)


@SETTINGS
@given(scenes(smooth=True))
def test_numpy_and_drjit_backends_agree(d):
    """The reference numpy shader against the drjit kernel on random smooth Phong scenes (both cameras' worth of
    geometry, one or two objects, several lights, ssaa 1 or 2, both cull modes): identical coverage and ids, colours
    equal to float32 rounding (``x^p`` multiplies the base's rounding by p <= 100), or within 1e-5 of the image's
    peak where a value crosses zero."""
    require_drjit()
    d = {**d, "render": {**d["render"], "shading": "phong"}}
    scene = adsref.scene_from_dict(d)
    # a light in a triangle's plane (or grazing it) puts the whole triangle on the model's step at n.l = 0, where
    # float32 rounding decides the side: such scenes compare nothing but rounding
    geo = build_geometry(scene)
    corner = geo.vertices[geo.faces[:, 0]]
    for light in scene.lights:
        if hasattr(light, "position"):
            gap = np.abs(np.einsum("fk,fk->f", geo.face_normals, np.asarray(light.position) - corner))
        else:
            gap = np.abs(geo.face_normals @ (np.asarray(light.direction) / np.linalg.norm(light.direction)))
        assume(gap.min() > 1e-3)
        if isinstance(light, adsref.SpotLight):
            # the ramp divides by cos(inner) - cos(outer) (0.0038 for a 0-5 degree cone), which multiplies the
            # float32 rounding of the light vector alike in both backends, but not identically
            assume(np.cos(np.radians(light.inner)) - np.cos(np.radians(light.outer)) > 0.02)
    a = adsref.render(scene, backend="numpy")
    b = adsref.render(scene, backend="drjit")
    np.testing.assert_array_equal(a.coverage, b.coverage)
    np.testing.assert_array_equal(a.object_id, b.object_id)
    scale = max(float(a.rgb.max()), 1e-6)
    np.testing.assert_allclose(b.rgb, a.rgb, rtol=1e-5 + 5e-7 * 100, atol=1e-5 * scale)
