"""The catalogue of stiff and extreme cases (issue 4), with each case's expected behaviour.

Each :class:`Case` builds a small scene and states what must happen: a
closed-form value at a probe pixel (computed here from the equations, not by
adsref) with a tolerance, or a named error, or a stated property of the whole
image.  ``tests/test_stability.py`` runs every case; ``python
comparisons/stability_report.py`` writes the table (with Mitsuba's result) to
``comparisons/stability.md``.

Most cases look straight down at the plane y = 0 with an orthographic camera,
so pixel (i, j) of a W x W image sees x = -1 + 2 (j + 0.5) / W and
z = -1 + 2 (i + 0.5) / W (view height 2, up = -z).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

import adsref
from adsref import testing
from adsref.testing.analytic import ads_reference, camera_rays, hit_plane_y0  # independent closed forms

W = 8
KD = [0.8, 0.6, 0.4]


@dataclass
class Case:
    name: str
    what: str                                   # the expected behaviour, in words
    scene: Callable[[], dict]                   # a scene dict (scene_from_dict)
    check: Callable | None = None               # check(result) -> (got, expected, error, ok)
    error: str | None = None                    # a SceneError expected to contain this
    mitsuba: bool = True                        # render it with Mitsuba in the report
    warns: str | None = None                    # a RuntimeWarning expected to contain this
    tags: list[str] = field(default_factory=list)


def top_down(objects, lights, shading="phong", ambient=(0, 0, 0), size=W, **render):
    return {"render": {"width": size, "height": size, "shading": shading, **render},
            "camera": {"type": "orthographic", "position": [0, 5, 0], "target": [0, 0, 0], "up": [0, 0, -1],
                       "height": 2},
            "ambient": {"color": list(ambient)},
            "objects": objects, "lights": lights}


def plane(size=4.0, **material):
    return {"mesh": "plane", "size": size, "material": {"ambient": KD, "diffuse": KD, **material}}


def pixel_xz(i, j, size=W):
    return -1 + 2 * (j + 0.5) / size, -1 + 2 * (i + 0.5) / size


def probe_plane(i, j, lights, rtol, eye=("dir", [0, -1, 0]), ks=(0, 0, 0), p=32.0, ambient=(0, 0, 0),
                atol=0.0, model="phong"):
    """check(): adsref's pixel (i, j) against the closed-form ADS colour at the plane point it sees."""
    x, z = pixel_xz(i, j)

    def check(res):
        P = np.array([[x, 0.0, z]])
        amb, dif, spe = ads_reference(P, np.array([[0, 1.0, 0]]), eye, KD, KD, list(ks), p, list(ambient), lights,
                                      model)
        want = (amb + dif + spe)[0]
        got = res.rgb[i, j].astype(np.float64)
        err = float(np.max(np.abs(got - want) / np.maximum(np.abs(want), 1e-300))) if np.any(want) else \
            float(np.max(np.abs(got)))
        ok = bool(np.all(np.abs(got - want) <= rtol * np.abs(want) + atol))
        return _fmt(got), _fmt(want), err, ok

    return check


def _fmt(v) -> str:
    return "[" + ", ".join(f"{x:.6g}" for x in np.ravel(v)) + "]"


def image_property(pred, describe: str):
    def check(res):
        ok, got = pred(res)
        return got, describe, 0.0 if ok else 1.0, bool(ok)
    return check


def finite_nonneg(res):
    return bool(np.all(np.isfinite(res.rgb)) and res.rgb.min() >= 0), f"finite, min {res.rgb.min():.3g}"


def same_as(other: Callable[[], dict], rtol: float, interior=True):
    """check(): the image equals the render of another scene (an invariance)."""
    def check(res):
        ref = adsref.render(adsref.scene_from_dict(other()))
        mask = testing.interior_mask(ref) if interior else np.ones(ref.mask.shape, bool)
        a, b = res.rgb[mask].astype(np.float64), ref.rgb[mask].astype(np.float64)
        err = float(np.max(np.abs(a - b) / np.maximum(np.abs(b), 1e-30))) if mask.any() else 0.0
        return f"{mask.sum()} px", "equal images", err, bool(mask.any() and err <= rtol)
    return check


def _scaled_scene(s: float):
    """The point-light plane scene with every length times s and the inverse-square intensity times s^2."""
    def build():
        d = top_down([plane(4.0 * s)], [{"type": "point", "position": [0.3 * s, 0.7 * s, -0.2 * s],
                                         "color": [s * s] * 3}])
        d["camera"].update(position=[0, 5 * s, 0], height=2 * s)
        return d
    return build


# pixel (0, 7) sees (0.875, 0, -0.875): a spot 1.75 / tan 60 above (-0.875, ., -0.875) sees it at theta = 60 deg
SPOT60 = (-0.875, 1.75 / math.tan(math.radians(60)), -0.875)
# pixel (4, 4) sees (0.125, 0, 0.125): a spot 1 above, offset by tan(1e-4 deg), sees it at theta = 1e-4 deg
SPOT_AXIS = (0.125 - math.tan(math.radians(1e-4)), 1.0, 0.125)
ZROW = -1 + 2 * 32.5 / 64   # the world z of pixel row 32's centres in a 64 x 64 top-down view
POINT = {"type": "point", "position": [0.3, 0.7, -0.2], "color": [1, 1, 1]}
AT30 = {"type": "directional", "direction": [math.sin(math.radians(30)), -math.cos(math.radians(30)), 0],
        "color": [1, 1, 1]}


def _grazing(deg):
    t = math.radians(deg)
    return {"type": "directional", "direction": [math.sin(t), -math.cos(t), 0], "color": [1, 1, 1]}


def _spot(inner, outer, falloff="linear_angle", pos=(0, 1, 0)):
    return {"type": "spot", "position": list(pos), "direction": [0, -1, 0], "color": [1, 1, 1], "inner": inner,
            "outer": outer, "falloff": falloff}


def _sheet_both_ways():
    """A quad and its mirror image on the same vertices: every vertex's adjacent normals cancel."""
    V = [[-1, 0, -1], [-1, 0, 1], [1, 0, -1], [1, 0, 1]]
    F = [[0, 1, 2], [2, 1, 3], [0, 2, 1], [2, 3, 1]]
    return V, F


def catalogue() -> list[Case]:
    """All cases, in the report's order."""
    c: list[Case] = []
    add = c.append
    # -- lights close to surfaces -------------------------------------------------------------
    add(Case("light on the surface", "point light exactly on the plane: n.l = 0 everywhere, so 0 (finite)",
             lambda: top_down([plane()], [{**POINT, "position": [0.3, 0.0, -0.2]}]),
             probe_plane(3, 4, [{**POINT, "position": [0.3, 0.0, -0.2]}], 0.0, atol=1e-15)))
    add(Case("light 1e-9 above the surface", "diffuse = c h / r^3 with h = 1e-9 (float64 light vectors)",
             lambda: top_down([plane()], [{**POINT, "position": [0.3, 1e-9, -0.2]}]),
             probe_plane(3, 4, [{**POINT, "position": [0.3, 1e-9, -0.2]}], 1e-5)))
    add(Case("light 1e-9 above a pixel centre", "the pixel under the light: r = h, n.l = 1: kd c / h^2 = 8e17",
             lambda: top_down([plane()], [{**POINT, "position": [-0.875, 1e-9, -0.875]}]),
             probe_plane(0, 0, [{**POINT, "position": [-0.875, 1e-9, -0.875]}], 1e-5)))
    add(Case("light 1e-9 above the surface, with specular", "oblique camera, Phong highlight of a light 1e-9 above "
             "the plane: n.l = h / r > 0, so spec = ks max(r.v, 0)^8 / r^2 on every pixel (n.l decided in float64)",
             _low_light_specular, _low_light_specular_check, tags=["precision"]))
    x34, z34 = pixel_xz(3, 4)
    rect_low = {"type": "rectangle", "center": [x34, 1e-9, z34], "edge1": [0.4, 0, 0], "edge2": [0, 0, 0.4],
                "color": [2.0, 2.0, 2.0]}
    add(Case("rectangle light 1e-9 above the surface", "the pixel under it sees the whole hemisphere filled: "
             "F = 1 - O(1e-9), so kd c; elsewhere the rectangle lies in the tangent plane: finite, >= 0",
             lambda: top_down([plane()], [rect_low]),
             image_property(lambda r: (bool(np.allclose(r.rgb[3, 4], 2.0 * np.asarray(KD), rtol=1e-6)
                                            and np.all(np.isfinite(r.rgb)) and r.rgb.min() >= 0),
                                       _fmt(r.rgb[3, 4])), f"{_fmt(2.0 * np.asarray(KD))} at (3, 4)"),
             tags=["rectangle"]))
    add(Case("rectangle light facing away", "a one-sided emitter whose lit side faces up: the plane below gets 0",
             lambda: top_down([plane()], [{**rect_low, "center": [0, 0.5, 0], "edge2": [0, 0, -0.4]}]),
             image_property(lambda r: (bool(np.all(r.rgb == 0)), f"max {r.rgb.max():.3g}"), "0 everywhere"),
             tags=["rectangle"]))
    # -- grazing ----------------------------------------------------------------------------
    add(Case("grazing light 89.999 deg", "kd c cos(89.999 deg) = 1.745e-5 kd",
             lambda: top_down([plane()], [_grazing(89.999)]), probe_plane(4, 4, [_grazing(89.999)], 1e-4)))
    add(Case("light just below the horizon", "90.001 deg: n.l < 0, exactly 0",
             lambda: top_down([plane()], [_grazing(90.001)]), probe_plane(4, 4, [_grazing(90.001)], 0.0)))
    add(Case("grazing view", "camera 0.01 deg above the plane: finite, the covered pixels equal kd c cos 30",
             lambda: {"render": {"width": 32, "height": 8},
                      "camera": {"position": [0, 1.7e-4, 1], "target": [0, 0, 0], "fov": 20},
                      "objects": [plane(40.0)], "lights": [AT30]},
             image_property(lambda r: (bool(r.mask.any() and np.allclose(
                 r.rgb[r.mask], math.cos(math.radians(30)) * np.array(KD), rtol=1e-5)), f"{r.mask.sum()} px"),
                 "covered pixels = kd cos 30")))
    # -- shininess ----------------------------------------------------------------------------
    add(Case("shininess 0, lit", "0^0 = 1: a lit point gets ks S whatever the view",
             lambda: top_down([plane(specular=[0.5, 0.5, 0.5], shininess=0)], [AT30]),
             probe_plane(2, 5, [AT30], 1e-5, ks=(0.5, 0.5, 0.5), p=0.0)))
    add(Case("shininess 0, unlit", "spec = 0 where n.l <= 0, even with 0^0",
             lambda: top_down([plane(specular=[0.5, 0.5, 0.5], shininess=0)], [_grazing(120)]),
             probe_plane(2, 5, [_grazing(120)], 0.0, ks=(0.5, 0.5, 0.5), p=0.0)))
    add(Case("shininess 1e4", "a needle highlight: max(r.v, 0)^1e4 at a pixel beside the mirror point",
             lambda: top_down([plane(specular=[1, 1, 1], shininess=1e4)], [_grazing(0.5)], specular_model="phong"),
             probe_plane(4, 4, [_grazing(0.5)], 2e-3, ks=(1, 1, 1), p=1e4)))
    add(Case("shininess 1e4, Blinn", "max(n.h, 0)^1e4 with h halfway between l and v",
             lambda: top_down([plane(specular=[1, 1, 1], shininess=1e4)], [_grazing(1.0)], specular_model="blinn"),
             probe_plane(4, 4, [_grazing(1.0)], 2e-3, ks=(1, 1, 1), p=1e4, model="blinn")))
    # -- spot cones ---------------------------------------------------------------------------
    add(Case("spot inner == outer", "a hard edge at 30 deg: 1 inside (pixel under the light), 0 outside",
             lambda: top_down([plane()], [_spot(30, 30)]), _hard_edge_check))
    add(Case("spot outer = 0", "a zero cone lights only its axis: every pixel 0",
             lambda: top_down([plane()], [_spot(0, 0)]),
             image_property(lambda r: (bool(np.all(r.rgb == 0)), f"max {r.rgb.max():.3g}"), "all 0")))
    add(Case("spot outer = 90", "inner 45, outer 90 (linear_angle): at theta = 60 deg the factor is 2/3",
             lambda: top_down([plane()], [_spot(45, 90, pos=SPOT60)]), probe_plane(0, 7, [_spot(45, 90, pos=SPOT60)], 1e-5)))
    add(Case("spot near its axis", "theta = 1e-4 deg inside inner = 1e-3 deg: full intensity (atan2, not acos)",
             lambda: top_down([plane()], [_spot(1e-3, 2e-3, pos=SPOT_AXIS)]),
             probe_plane(4, 4, [_spot(1e-3, 2e-3, pos=SPOT_AXIS)], 1e-5)))
    # -- geometry -----------------------------------------------------------------------------
    add(Case("zero-area triangle", "three collinear vertices: draws nothing",
             lambda: top_down([{"mesh_data": ([[-1, 0, -1], [0, 0, 0], [1, 0, 1]], [[0, 1, 2]])}], [AT30],
                              cull="none"),
             image_property(lambda r: (not r.mask.any(), f"{r.mask.sum()} px"), "no pixel"), mitsuba=False))
    add(Case("sliver triangle", "0.02 px high, 64 px wide, around the centres of row 32 of 64, with vertex "
                                "colours 0, 0 and 1: covers pixels, finite, within [0, 1] (no extrapolation)",
             lambda: top_down([{"mesh_data": ([[-1, 0, ZROW + 3e-4], [1, 0, ZROW + 3e-4], [0, 0, ZROW - 3e-4]],
                                              [[0, 1, 2]], [[0, 0, 0], [0, 0, 0], [1, 1, 1]])}],
                              [], shading="none", cull="none", size=64),
             image_property(lambda r: (bool(r.mask.sum() > 5 and np.all(np.isfinite(r.rgb)) and r.rgb.min() >= 0
                                            and r.rgb.max() <= 1 + 1e-6),
                                       f"{r.mask.sum()} px, in [{r.rgb.min():.3g}, {r.rgb.max():.3g}]"),
                            "covered, values in [0, 1]"), mitsuba=False))
    add(Case("cancelling vertex normals", "a sheet drawn both ways: mean normals are 0; Phong falls back to the "
                                          "triangle normal (lit like a plane)",
             lambda: top_down([{"mesh_data": _sheet_both_ways(), "material": {"ambient": KD, "diffuse": KD}}], [AT30]),
             probe_plane(4, 4, [AT30], 1e-5), mitsuba=False))
    add(Case("triangle behind the camera", "wholly behind: nothing drawn, finite",
             lambda: {"render": {"width": 16, "height": 12, "cull": "none"},
                      "camera": {"position": [0, 2, 4], "target": [0, 0, 0]},
                      "objects": [{"mesh_data": ([[-1, 0, 6], [0, 0, 8], [1, 0, 6]], [[0, 1, 2]])}],
                      "lights": [AT30]},
             image_property(lambda r: (not r.mask.any() and bool(np.all(np.isfinite(r.rgb))), f"{r.mask.sum()} px"),
                            "no pixel")))
    add(Case("triangle across the near plane", "a ground triangle through the eye's plane: clipped, pixels exact",
             lambda: {"render": {"width": 32, "height": 24}, "camera": {"position": [0, 1, 0], "target": [0, 0, -3],
                                                                        "fov": 60, "near": 0.5},
                      "objects": [{"mesh_data": ([[-20, 0, -20], [0, 0, 20], [20, 0, -20]], [[0, 1, 2]]),
                                   "material": {"diffuse": KD}}], "lights": [AT30]},
             image_property(lambda r: (bool(r.stats["clipped_pieces"] > 0 and np.allclose(
                 r.rgb[r.coverage == 1], math.cos(math.radians(30)) * np.array(KD), rtol=1e-5)),
                 f"{r.stats['clipped_pieces']} pieces"), "clipped; covered = kd cos 30")))
    add(Case("camera inside a sphere, culled", "inside faces are back faces: nothing drawn",
             lambda: {"render": {"width": 16, "height": 12}, "camera": {"position": [0, 0, 0.1], "target": [0, 0, -1]},
                      "objects": [{"mesh": "sphere", "radius": 1}], "lights": [POINT]},
             image_property(lambda r: (not r.mask.any(), f"{r.mask.sum()} px"), "no pixel"), mitsuba=False))
    add(Case("camera inside a sphere, two-sided", "cull = none: every pixel sees the inside, lit with flipped "
                                                  "normals; a light at the centre lights it (n.l > 0)",
             lambda: {"render": {"width": 16, "height": 12, "cull": "none"},
                      "camera": {"position": [0, 0, 0.1], "target": [0, 0, -1]},
                      "objects": [{"mesh": "sphere", "radius": 1, "normals": "mesh"}],
                      "lights": [{"type": "point", "position": [0, 0, 0], "color": [1, 1, 1]}]},
             image_property(lambda r: (bool(r.mask.all() and np.all(r.rgb > 0) and np.all(np.isfinite(r.rgb))),
                                       f"{r.mask.sum()} px, min {r.rgb.min():.3g}"), "all covered, lit")))
    add(Case("duplicate vertices", "a plane whose 4 corners are duplicated per triangle: same image as shared ones",
             lambda: top_down([{"mesh_data": ([[-2, 0, -2], [-2, 0, 2], [2, 0, -2], [2, 0, -2], [-2, 0, 2], [2, 0, 2]],
                                              [[0, 1, 2], [3, 4, 5]]), "material": {"ambient": KD, "diffuse": KD}}],
                              [POINT]),
             same_as(lambda: top_down([plane()], [POINT]), 1e-6)))
    add(Case("inconsistent winding", "one triangle of the plane flipped: repaired at load (warning), then the "
                                     "same image as the consistent plane",
             lambda: top_down([{"mesh_data": ([[-2, 0, -2], [-2, 0, 2], [2, 0, -2], [2, 0, 2]],
                                              [[0, 1, 2], [2, 3, 1]]), "material": {"ambient": KD, "diffuse": KD},
                                "normals": "angle"}], [POINT], cull="none"),
             same_as(lambda: top_down([plane()], [POINT], cull="none"), 1e-5), warns="inconsistent winding"))
    # -- scale and intensity ------------------------------------------------------------------
    add(Case("coordinates at 1e-6 scale", "all lengths x 1e-6, intensity x 1e-12: the unit-scale image",
             _scaled_scene(1e-6), same_as(_scaled_scene(1.0), 1e-5)))
    add(Case("coordinates at 1e6 scale", "all lengths x 1e6, intensity x 1e12: the unit-scale image",
             _scaled_scene(1e6), same_as(_scaled_scene(1.0), 1e-5)))
    add(Case("scene far from the origin", "the point-light plane translated by 1e6 (camera and light too): same image",
             lambda: _translated(1e6), same_as(lambda: _translated(0.0), 1e-5)))
    add(Case("light 1e6 away", "point light 1e6 above with colour 1e12: the directional value kd cos(theta)",
             lambda: top_down([plane()], [{"type": "point", "position": [0, 1e6, 0], "color": [1e12] * 3}]),
             probe_plane(0, 0, [{"type": "point", "position": [0, 1e6, 0], "color": [1e12] * 3}], 1e-5)))
    add(Case("intensity 1e-30", "tiny but exact: kd c cos 30 with c = 1e-30",
             lambda: top_down([plane()], [{**AT30, "color": [1e-30] * 3}]),
             probe_plane(4, 4, [{**AT30, "color": [1e-30] * 3}], 1e-5)))
    add(Case("intensity 1e30", "large but representable: kd c cos 30 with c = 1e30",
             lambda: top_down([plane()], [{**AT30, "color": [1e30] * 3}]),
             probe_plane(4, 4, [{**AT30, "color": [1e30] * 3}], 1e-5)))
    add(Case("result beyond float32", "a 1e30 light 1e-9 above a vertex (Gouraud): 1e48 does not fit float32; "
                                      "clamped, with a RuntimeWarning, never inf or NaN",
             lambda: top_down([{"mesh": "plane", "size": 4, "subdivisions": 2}],
                              [{"type": "point", "position": [0, 1e-9, 0], "color": [1e30] * 3}], shading="gouraud"),
             image_property(lambda r: (bool(np.all(np.isfinite(r.rgb)) and r.stats["clamped_vertices"] > 0),
                                       f"max {r.rgb.max():.3g}, {r.stats['clamped_vertices']} vertices clamped"),
                            "finite, clamped"), warns="clamped"))
    # -- shadows (issue 14): exact shadow rays on stiff geometry ------------------------------------
    add(Case("shadow: light 1e-6 above the plane, occluder between",
             "a wall at x = 0.5 standing on the plane: x < 0.495 gets c h / r^3 kd, x > 0.505 exactly 0",
             lambda: _shadowed([plane(), _wall()], [{"type": "point", "position": [0, 1e-6, 0], "color": [1] * 3}]),
             shadow_image(_behind_wall, 1e-4), tags=["shadows"]))
    add(Case("shadow: occluder touching the receiver", "a box standing on the plane, light at 45 deg: the plane "
             "beside its base is dark up to the contact (no leak) and lit on the other side (no false shadow)",
             lambda: _box_on_plane(1.0, 0.0), shadow_image(_box_shadow, 1e-5), tags=["shadows"]))
    add(Case("shadow: grazing light 89.9 deg", "a 0.002-high ledge casts a 1.146-long shadow; elsewhere "
             "kd c cos(89.9 deg), no acne on the flat plane (the origin offset shortens the shadow by ~0.03)",
             lambda: _shadowed([plane(), _ledge()], [_grazing(89.9)]), shadow_image(_ledge_shadow, 1e-4),
             tags=["shadows"]))
    add(Case("shadow: scene 1e6 from the origin", "the box on the plane translated by 1e6 (camera and light too): "
             "the same image", lambda: _box_on_plane(1.0, 1e6), same_as(lambda: _box_on_plane(1.0, 0.0), 1e-5),
             tags=["shadows"]))
    add(Case("shadow: scene at 1e-6 scale", "the box on the plane with every length x 1e-6: the same image",
             lambda: _box_on_plane(1e-6, 0.0), same_as(lambda: _box_on_plane(1.0, 0.0), 1e-5), tags=["shadows"]))
    add(Case("shadow: degenerate occluder triangle", "three collinear vertices between the light and the plane: "
             "no area, no shadow: the unoccluded image",
             lambda: _shadowed([plane(), {"mesh_data": ([[-0.5, 0.3, 0], [0, 0.3, 0], [0.5, 0.3, 0]], [[0, 1, 2]])}],
                               [POINT]),
             same_as(lambda: top_down([plane()], [POINT], size=SHADOW_SIZE), 1e-6, interior=False),
             tags=["shadows"]))
    # -- refused at the boundary ----------------------------------------------------------------
    add(Case("NaN in a scene file", "refused: 'expected a finite number'",
             lambda: top_down([plane()], [{**POINT, "position": [float("nan"), 1, 0]}]), error="finite"))
    add(Case("intensity above 1e30", "refused: outside the range 1e-30 to 1e30",
             lambda: top_down([plane()], [{**POINT, "color": [1e31] * 3}]), error="<= 1e+30"))
    add(Case("zero-length spot axis", "refused: 'non-zero vector'",
             lambda: top_down([plane()], [{**_spot(10, 20), "direction": [0, 0, 0]}]), error="non-zero vector"))
    add(Case("outer < inner", "refused: 'must be >= inner'",
             lambda: top_down([plane()], [_spot(20, 10)]), error="must be >= inner"))
    return c


LOW_LIGHT = {"type": "point", "position": [0.3, 1e-9, -0.2], "color": [1, 1, 1]}
LOW_CAMERA = {"position": [0.9, 1.1, 2.3], "target": [0, 0, 0], "up": [0, 1, 0], "fov": 40}


def _low_light_specular() -> dict:
    return {"render": {"width": 48, "height": 48}, "camera": LOW_CAMERA,
            "objects": [plane(specular=[0.5, 0.5, 0.5], shininess=8)], "lights": [LOW_LIGHT]}


def _low_light_specular_check(res):
    """Every covered plane pixel against the closed form at the point its centre ray hits (tests/analytic.py)."""
    o, d = camera_rays(LOW_CAMERA["position"], LOW_CAMERA["target"], LOW_CAMERA["up"], LOW_CAMERA["fov"], 48, 48)
    P, t = hit_plane_y0(o, d)
    m = res.mask & (t > 0) & (np.abs(P[..., 0]) < 1.99) & (np.abs(P[..., 2]) < 1.99)
    amb, dif, spe = ads_reference(P[m], np.tile([0.0, 1.0, 0.0], (int(m.sum()), 1)), LOW_CAMERA["position"], KD, KD,
                                  [0.5] * 3, 8.0, [0, 0, 0], [LOW_LIGHT])
    want = amb + dif + spe
    err = float(np.max(np.abs(res.rgb[m] - want) / np.maximum(np.abs(want), 1e-30)))
    return f"{int(m.sum())} px, max rel {err:.3g}", "closed form within 1e-4", err, bool(m.sum() > 500 and err <= 1e-4)


SHADOW_SIZE = 64   # shadow cases: 64 x 64 pixels over [-1, 1]^2


def _shadowed(objects, lights) -> dict:
    return top_down(objects, lights, size=SHADOW_SIZE, shadows="exact")


def shadow_image(expect: Callable, rtol: float):
    """check(): every plane pixel the closed form is sure of: exactly 0 in the shadow, ``want kd`` within ``rtol``
    outside; ``expect(x, z) -> (want, sure)`` on the pixels' plane points."""
    def check(res):
        n = SHADOW_SIZE
        j, i = np.meshgrid(np.arange(n), np.arange(n))
        want, sure = expect(-1 + 2 * (j + 0.5) / n, -1 + 2 * (i + 0.5) / n)
        got = res.rgb.astype(np.float64)
        dark, lit = sure & (want == 0), sure & (want > 0)
        expected = want[..., None] * np.asarray(KD)
        leak = float(np.max(got[dark])) if dark.any() else 0.0
        rel = float(np.max(np.abs(got[lit] / expected[lit] - 1))) if lit.any() else 0.0
        ok = bool(dark.sum() > 20 and lit.sum() > 20 and leak == 0.0 and rel <= rtol)
        return f"{lit.sum()} lit px, {dark.sum()} dark px, max in shadow {leak:.3g}", "closed form", \
            max(rel, leak), ok
    return check


def _wall() -> dict:
    """A thin wall (0.01 x 1 x 4) standing on the plane at x = 0.5."""
    return {"mesh": "box", "size": 1, "scale": [0.01, 1, 4], "translate": [0.5, 0.5, 0],
            "material": {"ambient": KD, "diffuse": KD}}


def _behind_wall(x, z):
    h = 1e-6
    r = np.sqrt(x * x + z * z + h * h)
    return np.where(x < 0.5, h / r ** 3, 0.0), np.abs(x - 0.5) > 0.03


def _box_on_plane(s: float, t: float) -> dict:
    """A box of size 0.5 standing on the plane, a directional light at 45 degrees from +x; lengths x s, moved by t."""
    d = _shadowed([{**plane(4.0 * s), "translate": [t, t, t]},
                   {"mesh": "box", "size": 0.5 * s, "translate": [t, 0.25 * s + t, t],
                    "material": {"ambient": KD, "diffuse": KD}}],
                  [{"type": "directional", "direction": [1, -1, 0], "color": [1, 1, 1]}])
    d["camera"].update(position=[t, 5 * s + t, t], target=[t, t, t], height=2 * s)
    return d


def _box_shadow(x, z):
    """Plane points are dark where the ray towards (-1, 1, 0) meets the box: 0.25 < x <= 0.75, |z| < 0.25
    (contact at x = 0.25: no margin there, so a leak at the base would fail)."""
    dark = (x > 0.25) & (x <= 0.75) & (np.abs(z) < 0.25)
    on_box = (np.abs(x) <= 0.25) & (np.abs(z) <= 0.25)
    sure = ~on_box & (np.abs(np.abs(z) - 0.25) > 0.02) & (np.abs(x - 0.75) > 0.02)
    return np.where(dark, 0.0, math.cos(math.radians(45))), sure


def _ledge() -> dict:
    """A 0.002 x 0.002 x 4 bar lying on the plane at x = -0.9."""
    return {"mesh": "box", "size": 1, "scale": [0.002, 0.002, 4], "translate": [-0.9, 0.001, 0],
            "material": {"ambient": KD, "diffuse": KD}}


def _ledge_shadow(x, z):
    end = -0.899 + 0.002 * math.tan(math.radians(89.9))
    dark = (x > -0.899) & (x < end)
    sure = (np.abs(x - end) > 0.06) & (np.abs(x + 0.9) > 0.03)
    return np.where(dark, 0.0, math.cos(math.radians(89.9))), sure


def _hard_edge_check(res):
    """Inside the 30-degree cone (pixel (3, 3), theta = 10 deg): the full closed-form value; outside (pixel (0, 0),
    theta = 51 deg): exactly 0; a soft edge would fail the first."""
    got, want, err, ok = probe_plane(3, 3, [_spot(30, 30)], 1e-5)(res)
    outside = float(res.rgb[0, 0].max())
    return f"{got}; outside {outside:.3g}", f"{want}; outside 0", err, ok and outside == 0.0


def _translated(t: float) -> dict:
    d = top_down([{**plane(), "translate": [t, t, t]}], [{**POINT, "position": [0.3 + t, 0.7 + t, -0.2 + t]}])
    d["camera"].update(position=[t, 5 + t, t], target=[t, t, t])
    return d


def build_scene(case: Case):
    """The case's scene (``mesh_data`` objects become :class:`adsref.MeshData`)."""
    import dataclasses

    d = case.scene()
    meshes = {}
    for k, o in enumerate(d.get("objects", [])):
        if "mesh_data" in o:
            v, f, *kd = o.pop("mesh_data")
            meshes[k] = adsref.MeshData(vertices=np.asarray(v, float), faces=np.asarray(f),
                                        kd=np.asarray(kd[0], float) if kd else None)
            o["mesh"] = "plane"  # placeholder for validation; replaced below
    scene = adsref.scene_from_dict(d)
    objs = tuple(dataclasses.replace(o, mesh=meshes[k], params={}) if k in meshes else o
                 for k, o in enumerate(scene.objects))
    return dataclasses.replace(scene, objects=objs)
