"""The spot study (``adsref study spot``) and the curves of :mod:`adsref.lights.spot_falloff`.

The study's headline numbers are checked against values derived here
independently: Mitsuba's spot written out from anchors 2.1, the engines'
curves written out from their formulas, best parameters by dense grid
searches, fluxes by integrating the ramps by hand.  The curves are checked at
hand-derived values (each comment says where a value comes from).
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from adsref.lights import spot_falloff as sf

BEAM, CUT = 20.0, 30.0  # the quick study's cone (half-angles, degrees)


def cosd(deg):
    return np.array([math.cos(math.radians(deg))])


def cos_between(inner, outer, t):
    """The cosine a fraction ``t`` of the way from cos(outer) to cos(inner)."""
    co, ci = math.cos(math.radians(outer)), math.cos(math.radians(inner))
    return np.array([co + t * (ci - co)])


def mitsuba_closed_form(theta_rad, beam=BEAM, cut=CUT):
    """anchors 2.1: 1 inside the beam, (tc - theta)/(tc - tb) in the penumbra, 0 beyond."""
    tb, tc = math.radians(beam), math.radians(cut)
    return np.where(theta_rad <= tb, 1.0, np.where(theta_rad < tc, (tc - theta_rad) / (tc - tb), 0.0))


def mitsuba_flux_by_hand(beam=BEAM, cut=CUT):
    """int f dcos for the closed form: 1 - cos tb for the core plus the penumbra integral by parts."""
    tb, tc = math.radians(beam), math.radians(cut)
    return (1 - math.cos(tb)) + (math.cos(tb) - (math.sin(tc) - math.sin(tb)) / (tc - tb))


def dense_samples(cut=CUT, m=4000):
    """Midpoints uniform in cos theta over [0, 1.1 cut] (uniform in solid angle), and Mitsuba's curve there."""
    cmin = math.cos(math.radians(1.1 * cut))
    c = 1.0 - (np.arange(m) + 0.5) * (1.0 - cmin) / m
    return c, mitsuba_closed_form(np.arccos(c))


# --- the curves at hand-derived values --------------------------------------------------------------------

def test_mitsuba_curve():
    f = lambda deg: sf.mitsuba(cosd(deg), BEAM, CUT)[0]
    assert f(0) == 1.0 and f(BEAM) == 1.0          # full intensity inside the beam
    assert f(25.0) == pytest.approx(0.5, abs=1e-12)  # halfway in ANGLE between 20 and 30 degrees
    assert f(22.5) == pytest.approx(0.75, abs=1e-12)
    assert f(CUT) == pytest.approx(0.0, abs=1e-12) and f(31.0) == 0.0
    # halfway in COSINE is not halfway: theta = acos((cos20 + cos30)/2) = 25.19 deg -> (30 - 25.19)/10
    th = math.degrees(math.acos(cos_between(BEAM, CUT, 0.5)[0]))
    assert sf.mitsuba(cos_between(BEAM, CUT, 0.5), BEAM, CUT)[0] == pytest.approx((CUT - th) / (CUT - BEAM))
    assert sf.mitsuba(cosd(10.0))[0] == 1.0 and sf.mitsuba(cosd(17.5))[0] == pytest.approx(0.5)  # defaults 20, 15


def test_mitsuba_flux_closed_form():
    from scipy.integrate import quad

    for beam, cut in ((20.0, 30.0), (10.0, 45.0), (5.0, 60.0)):
        tb, tc = math.radians(beam), math.radians(cut)
        num = quad(lambda t: mitsuba_closed_form(np.array([t]), beam, cut)[0] * math.sin(t), 0, math.pi,
                   points=[tb, tc], limit=200)[0]
        assert sf.mitsuba_flux(beam, cut) == pytest.approx(num, rel=1e-9)
    assert sf.mitsuba_flux(30.0, 30.0) == pytest.approx(1 - math.cos(math.radians(30)))  # a hard cone
    assert sf.mitsuba_flux(29.999, 30.0) == pytest.approx(1 - math.cos(math.radians(30)), rel=1e-4)


def test_adsref_falloffs():
    angles = np.radians(np.linspace(0.0, 40.0, 81))
    # linear_angle is Mitsuba's curve at every angle
    assert np.allclose(sf.linear_angle(np.cos(angles), BEAM, CUT), mitsuba_closed_form(angles), atol=1e-12)
    half, quarter = cos_between(BEAM, CUT, 0.5), cos_between(BEAM, CUT, 0.25)
    assert sf.linear_cosine(half, BEAM, CUT)[0] == pytest.approx(0.5)            # the ramp t itself
    assert sf.smoothstep(half, BEAM, CUT)[0] == pytest.approx(0.5)               # 0.5^2 (3 - 1) = 0.5
    assert sf.smoothstep(quarter, BEAM, CUT)[0] == pytest.approx(0.15625)        # 0.25^2 (3 - 0.5)
    assert sf.d3d9(quarter, BEAM, CUT, 2.0)[0] == pytest.approx(0.0625)          # 0.25^2
    assert sf.d3d9(half, BEAM, CUT, 3.0)[0] == pytest.approx(0.125)              # 0.5^3
    for fn in (sf.linear_angle, sf.linear_cosine, sf.smoothstep, sf.d3d9):
        assert fn(cosd(BEAM - 1), BEAM, CUT)[0] == 1.0 and fn(cosd(CUT + 1), BEAM, CUT)[0] == 0.0


def test_opengl():
    assert sf.opengl(cosd(20.0), 30.0, 2.0)[0] == pytest.approx(math.cos(math.radians(20)) ** 2)  # cos^e inside
    assert sf.opengl(cosd(29.9), 30.0, 0.0)[0] == 1.0                     # exponent 0: a uniform disc
    assert sf.opengl(cosd(30.1), 30.0, 2.0)[0] == 0.0                     # hard edge
    assert sf.opengl(cosd(120.0))[0] == 1.0                               # defaults: cutoff 180 = no spot


def test_direct3d9():
    half = cos_between(BEAM, CUT, 0.5)
    assert sf.direct3d9(half, BEAM, CUT, 3.0)[0] == pytest.approx(0.125)  # ((rho - cos Phi/2)/(...))^Falloff
    assert sf.direct3d9(cosd(BEAM - 0.1), BEAM, CUT, 3.0)[0] == 1.0       # rho > cos(Theta/2)
    assert sf.direct3d9(cosd(CUT), BEAM, CUT)[0] == 0.0                   # rho <= cos(Phi/2)
    c = np.cos(np.radians(np.linspace(0, 40, 401)))
    assert np.allclose(sf.direct3d9(c, BEAM, CUT, 1.7), sf.d3d9(c, BEAM, CUT, 1.7), atol=1e-12)


def test_threejs():
    # angle 30, penumbra 1/3: the penumbra cosine is cos(30 (1 - 1/3)) = cos 20
    assert sf.threejs(cos_between(BEAM, CUT, 0.5), 30.0, 1 / 3)[0] == pytest.approx(0.5)
    assert sf.threejs(cos_between(BEAM, CUT, 0.25), 30.0, 1 / 3)[0] == pytest.approx(0.15625)
    assert sf.threejs(cosd(29.9), 30.0, 0.0)[0] == 1.0 and sf.threejs(cosd(30.1), 30.0, 0.0)[0] == 0.0  # a step
    assert sf.threejs(cosd(59.0))[0] == 1.0 and sf.threejs(cosd(61.0))[0] == 0.0  # default angle pi/3


def test_squared_ramp():
    assert sf.squared_ramp(cos_between(BEAM, CUT, 0.5), BEAM, CUT)[0] == pytest.approx(0.25)  # 0.5^2
    assert sf.squared_ramp(cosd(BEAM), BEAM, CUT)[0] == pytest.approx(1.0)
    # inner == outer: Frostbite's guard scale = 1/0.001, so 0.0005 above cos(outer) gives t = 0.5 -> 0.25
    co = math.cos(math.radians(CUT))
    assert sf.squared_ramp(np.array([co + 0.0005]), CUT, CUT)[0] == pytest.approx(0.25)


def test_godot():
    # angle 60 (c = 0.5): at cos 0.75, rim = (1 - 0.75)/(1 - 0.5) = 0.5
    assert sf.godot(np.array([0.75]), 60.0, 1.0)[0] == pytest.approx(0.5)
    assert sf.godot(np.array([0.75]), 60.0, 2.0)[0] == pytest.approx(0.75)   # 1 - 0.5^2
    assert sf.godot(np.array([1.0]), 60.0, 1.0)[0] == pytest.approx(1 - 1e-4)  # the max(1e-4, .) clamp
    assert sf.godot(np.array([0.3]), 60.0, 1.0)[0] == 0.0                       # beyond the edge (s = c)
    assert sf.godot(cosd(44.9))[0] > 0 and sf.godot(cosd(45.1))[0] == 0.0       # default spot_angle 45


def test_blender():
    cs = math.cos(math.radians(30))  # spot_size 60 (full): cos(s/2) = cos 30
    mid = cs + 0.5 * (1 - cs) * 0.5  # halfway through a blend-0.5 ramp
    assert sf.blender(np.array([mid]), 60.0, 0.5)[0] == pytest.approx(0.5)
    assert sf.blender(np.array([cs + (1 - cs) * 0.5]), 60.0, 0.5)[0] == pytest.approx(1.0)
    assert sf.blender(cosd(22.4))[0] > 0 and sf.blender(cosd(22.6))[0] == 0.0   # default size 45 -> edge 22.5
    # the exporter: beam = acos(b + (1 - b) cos(size/2)) inverts blender_blend
    b = sf.blender_blend(BEAM, CUT)
    assert math.degrees(math.acos(b + (1 - b) * math.cos(math.radians(CUT)))) == pytest.approx(BEAM)


def test_registry():
    c = np.cos(np.radians(np.linspace(0, 50, 201)))
    assert set(sf.MODELS) >= {"mitsuba", "linear_angle", "linear_cosine", "smoothstep", "d3d9", "opengl",
                              "direct3d9", "threejs", "squared_ramp", "godot", "blender"}
    for name, m in sf.MODELS.items():
        assert set(m.naive(BEAM, CUT)) == set(m.params), name
        f = m(c, **m.naive(BEAM, CUT))
        assert f.shape == c.shape and np.all((f >= 0) & (f <= 1)), name
        assert sum(p.role == "edge" for p in m.params.values()) == 1, name
        for k, p in m.params.items():
            assert p.lo < p.hi, (name, k)
            if p.role != "edge":
                assert p.lo <= p.default <= p.hi, (name, k)
        assert m.function.__doc__, name
    assert sf.evaluate("linear_angle", cosd(25.0), inner=BEAM, outer=CUT)[0] == pytest.approx(0.5)


# --- the quick study against independent derivations ------------------------------------------------------

@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    pytest.importorskip("mitsuba")
    from adsref.studies import run_study

    out = tmp_path_factory.mktemp("spot_study")
    study = run_study("spot", out, quick=True, variant="scalar_rgb")
    return study, out


def test_files(quick):
    study, out = quick
    for name in ("README.md", "index.html", "results.json", "mitsuba_profile.png", "profiles_30_20.png",
                 "plane_30_20.png"):
        assert (out / name).is_file() and (out / name).stat().st_size > 500, name
    readme = (out / "README.md").read_text()
    assert "](profiles_30_20.png)" in readme and "## Findings" in readme
    assert json.loads((out / "results.json").read_text())["headline"] == pytest.approx(study.headline)
    assert study.name == "spot" and all(v >= 0 for v in study.timings.values())


def test_rendered_profile_is_anchors_formula(quick):
    study, _ = quick
    h = study.headline
    assert h["mitsuba_profile_max_err"] < 1e-5
    probes = next(t for s in study.sections for t in s.tables if t.title.startswith("Probes"))
    theta = np.radians([r[0] for r in probes.rows])
    rendered = np.array([r[1] for r in probes.rows])
    assert len(rendered) >= 8 and theta.max() > math.radians(CUT)
    assert np.max(np.abs(rendered - mitsuba_closed_form(theta))) < 1e-5
    # the probe at mid-penumbra is 0.5 (a cosine ramp would give 0.547)
    i = int(np.argmin(np.abs(theta - math.radians(25.0))))
    assert rendered[i] == pytest.approx(0.5, abs=1e-5)
    assert abs(h["mitsuba_flux_rel_err"]) < 1e-4


def test_linear_angle_is_mitsuba(quick):
    h = quick[0].headline
    assert h["rms_naive.linear_angle"] < 1e-5 and h["max_naive.linear_angle"] < 1e-5
    assert h["rms_fit.linear_angle"] < 1e-5 and h["fit.linear_angle.inner"] == pytest.approx(BEAM, abs=1e-3)
    assert h["flux_naive.linear_angle"] == pytest.approx(1.0, abs=1e-5)
    assert h["image_max_err.linear_angle"] < 1e-4          # the adsref render (peak 1/h^2 = 0.25)
    assert h["image_max_err.linear_cosine"] > 1e-3         # ... and a different curve shows


def test_naive_mid_penumbra_and_flux(quick):
    h = quick[0].headline
    co, ci = math.cos(math.radians(CUT)), math.cos(math.radians(BEAM))
    t = (math.cos(math.radians(25.0)) - co) / (ci - co)   # the cosine ramp at mid-penumbra: 0.547
    assert h["mid_naive.linear_cosine"] == pytest.approx(t, abs=1e-9)
    assert h["mid_naive.smoothstep"] == pytest.approx(t * t * (3 - 2 * t), abs=1e-9)
    assert h["mid_naive.squared_ramp"] == pytest.approx(t * t, abs=1e-9)    # 0.30: 40% darker than 0.5
    assert h["mid_naive.threejs"] == pytest.approx(t * t * (3 - 2 * t), abs=1e-9)
    # fluxes: int of the core (1 - cos i) plus the ramp t^k over [cos o, cos i]: (cos i - cos o) / (k + 1)
    phi_m = mitsuba_flux_by_hand()
    core, width = 1 - ci, ci - co
    assert h["flux_naive.squared_ramp"] == pytest.approx((core + width / 3) / phi_m, rel=1e-4)
    assert h["flux_naive.linear_cosine"] == pytest.approx((core + width / 2) / phi_m, rel=1e-4)
    assert h["flux_naive.smoothstep"] == pytest.approx((core + width / 2) / phi_m, rel=1e-4)  # int smoothstep = 1/2
    assert h["flux_naive.opengl"] == pytest.approx((1 - co) / phi_m, rel=1e-4)              # a uniform disc
    assert h["flux_naive.godot"] == pytest.approx((1 - co) / 2 / phi_m, rel=1e-3)           # ramp from the axis


def test_naive_rms_against_dense_closed_form(quick):
    h = quick[0].headline
    c, fm = dense_samples()
    co, ci = math.cos(math.radians(CUT)), math.cos(math.radians(BEAM))
    t = np.clip((c - co) / (ci - co), 0, 1)
    for key, curve in (("squared_ramp", t * t), ("linear_cosine", t), ("smoothstep", t * t * (3 - 2 * t)),
                       ("opengl", (c >= co).astype(float))):
        rms = math.sqrt(np.mean((curve - fm) ** 2))
        assert h[f"rms_naive.{key}"] == pytest.approx(rms, rel=0.02), key


def test_best_parameters_by_grid_search(quick):
    h = quick[0].headline
    c, fm = dense_samples()
    co = math.cos(math.radians(CUT))

    def best(values, curves):
        rms = np.sqrt(np.mean((curves - fm[None, :]) ** 2, axis=1))
        return values[int(np.argmin(rms))], float(rms.min())

    # OpenGL, same cutoff: cos^e inside the cone
    e = np.arange(0.0, 15.0, 0.005)
    e_best, rms_gl = best(e, np.where(c[None, :] >= co, c[None, :] ** e[:, None], 0.0))
    assert h["fit.opengl.exponent"] == pytest.approx(e_best, rel=0.01)
    assert h["rms_fit.opengl"] == pytest.approx(rms_gl, rel=0.02)
    # URP / UE4 / Frostbite, same outer angle: the inner angle
    inner = np.arange(10.0, 30.0, 0.005)
    ci = np.cos(np.radians(inner))[:, None]
    i_best, rms_sq = best(inner, np.clip((c[None, :] - co) / (ci - co), 0, 1) ** 2)
    assert h["fit.squared_ramp.inner"] == pytest.approx(i_best, abs=0.05)
    assert h["rms_fit.squared_ramp"] == pytest.approx(rms_sq, rel=0.02)
    assert h["rms_fit.squared_ramp"] < h["rms_naive.squared_ramp"]
    # Godot, same spot_angle: the attenuation exponent
    a = np.arange(0.5, 6.0, 0.002)
    s = np.maximum(c, co)[None, :]
    a_best, _ = best(a, 1 - np.maximum(1e-4, (1 - s) / (1 - co)) ** a[:, None])
    assert h["fit.godot.attenuation"] == pytest.approx(a_best, rel=0.01)
    # smoothstep's best inner angle, re-expressed as three.js's penumbra and Blender's blend
    si = h["fit.smoothstep.inner"]
    assert h["fit.threejs.penumbra"] == pytest.approx(1 - si / CUT, abs=2e-3)
    assert h["fit.blender.blend"] == pytest.approx((math.cos(math.radians(si)) - co) / (1 - co), abs=2e-3)
    # OpenGL with the cutoff free too: a 2-D grid.  c falls along the samples, so the cone cos >= cos(cut) is the
    # first k samples; the squared error is the inside part, (c^e - fm)^2 summed over those k, plus the outside
    # part, fm^2 summed over the rest: prefix sums give every (cut, e) of the grid from one pass over e
    es = np.arange(2.0, 6.0, 0.02)
    cuts = np.arange(24.0, 30.0, 0.04)
    assert np.all(np.diff(c) < 0)
    inside = np.concatenate([np.zeros((len(es), 1)), np.cumsum((c[None, :] ** es[:, None] - fm) ** 2, axis=1)],
                            axis=1)
    outside = np.concatenate([np.cumsum((fm ** 2)[::-1])[::-1], [0.0]])
    k = np.searchsorted(-c, -np.cos(np.radians(cuts)), side="right")       # samples with c >= cos(cut)
    rms = np.sqrt((inside[:, k] + outside[k][None, :]) / len(c))             # [e, cut]
    ie, ic = np.unravel_index(int(np.argmin(rms)), rms.shape)
    best_gl = (float(rms[ie, ic]), cuts[ic], es[ie])
    assert h["free.opengl.cutoff"] == pytest.approx(best_gl[1], abs=0.15)
    assert h["free.opengl.exponent"] == pytest.approx(best_gl[2], abs=0.15)
    assert h["rms_free.opengl"] == pytest.approx(best_gl[0], rel=0.02)
    # an extra free parameter never hurts: a free-cone fit is at least as good as the same-cone one
    for name in ("linear_cosine", "smoothstep", "squared_ramp", "godot", "opengl", "direct3d9"):
        assert h[f"rms_free.{name}"] <= h[f"rms_fit.{name}"] * (1 + 1e-6), name
        assert h[f"rms_fit.{name}"] <= h[f"rms_naive.{name}"] * (1 + 1e-6), name


def test_identities(quick):
    h = quick[0].headline
    for key in ("identity.linear_cosine.d3d9", "identity.d3d9.direct3d9", "identity.smoothstep.threejs",
                "identity.smoothstep.blender", "identity.squared_ramp.d3d9_exp2"):
        assert h[key] < 1e-12, key
    assert 0 < h["identity.godot_a1.linear_cosine_inner0"] <= 1.0001e-4   # only the 1e-4 clamp on the axis


def test_findings_say_it_plainly(quick):
    findings = " ".join(quick[0].findings)
    assert "`linear_angle` matches Mitsuba's spot profile" in findings
    assert "OpenGL's cos^e cannot match" in findings
    assert "URP/UE4/Frostbite squared ramp -40% (too dark)" in findings
