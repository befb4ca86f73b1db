"""What a reader meets on the study pages: inline code without stray reST backticks, findings that agree in
number, the attenuation table's families from each model's law, legends for every colour and line style
(one meaning in every panel), and ``adsref study all``'s index page."""

from __future__ import annotations

import re
from types import SimpleNamespace

import numpy as np

from adsref import cli
from adsref.lights import spot_falloff as sf
from adsref.lights.attenuation import AttenuationModel
from adsref.studies import STUDIES
from adsref.studies import writeup as W


def _page(tmp_path, **kw) -> str:
    study = W.Study(name="t", title="T", setup=kw.get("setup", "set-up"), findings=kw.get("findings", ["f"]),
                    headline={}, sections=[W.Section("S", kw.get("text", ""))])
    W.write(study, tmp_path)
    return (tmp_path / "index.html").read_text()


def _visible(page: str) -> str:
    """The page's text outside <code> and tags."""
    return re.sub(r"<[^>]+>", " ", re.sub(r"<code>.*?</code>", " ", page, flags=re.S))


def test_double_backticks_are_code_not_stray_backticks(tmp_path):
    """The shadow study's set-up (``shadows = "map"``, reST) showed backticks around wrongly paired code."""
    page = _page(tmp_path, setup='rendered with ``shadows = "map"`` over size, against ``shadows = "exact"`` '
                                 "and Mitsuba's ``direct`` integrator.", text="also `single` here")
    assert "`" not in _visible(page)
    assert re.findall(r"<code>(.*?)</code>", page)[:4] == ["shadows = &quot;map&quot;", "shadows = &quot;exact&quot;",
                                                           "direct", "single"]


def test_docstring_roles_become_code():
    doc = "Title.\n\nUses :func:`~adsref.lights.incident.rectangle_form_factor` and :class:`adsref.Scene`, ``x``."
    assert W.docstring_setup(doc) == "Uses `rectangle_form_factor` and `adsref.Scene`, `x`."


def _fits(rms_mid: dict[str, float]):
    from adsref.studies.attenuation.theory import Fits

    return Fits(per_range={(k, "mid"): (1.0, v, v) for k, v in rms_mid.items()}, curves={}, bands={}, poly={},
                poly_full=np.zeros(3))


def test_range_finding_agrees_in_number():
    """'1 are within 2 %' read on the mid range; one model within, then two."""
    from adsref.studies.attenuation.theory import INVERSE_SQUARE, NOT_INVERSE_SQUARE, Candidate
    from adsref.studies.attenuation.writeup import _finding_range

    cands = [Candidate("A", (0, 0, 1), INVERSE_SQUARE, 100.0), Candidate("B", (1, 0, 1), NOT_INVERSE_SQUARE, 100.0)]
    one = _finding_range("mid", 0.5, 5.0, cands, _fits({"A": 0.01, "B": 0.3}))
    assert "of the 2 models that reach beyond 10 m, 1 is within 2 % RMS of physics (A)" in one
    two = _finding_range("mid", 0.5, 5.0, cands, _fits({"A": 0.01, "B": 0.015}))
    assert "2 are within 2 %" in two
    alone = _finding_range("mid", 0.5, 5.0, cands[:1], _fits({"A": 0.01}))
    assert "of the 1 model that reaches beyond 10 m, 1 is within" in alone


def test_attenuation_families_follow_each_law():
    """[0, 0, 1] is the inverse square itself, not one 'with a window or clamp'; the classification is derived
    from the parameters (written out here from each engine's formula), not typed per row."""
    from adsref.studies.attenuation import theory as T

    def m(model, **p):
        return AttenuationModel(model, tuple(sorted((k, float(v)) for k, v in p.items())))

    exact, windowed, other = T.EXACT_INVERSE_SQUARE, T.INVERSE_SQUARE, T.NOT_INVERSE_SQUARE
    assert "window" not in exact and "window" in windowed
    cases = [((0, 0, 1), exact), ((0, 0, 2.5), exact), ((1, 0, 1), other), ((0, 1, 0), other),
             (m("opengl", constant=0, linear=0, quadratic=1), exact),
             (m("opengl", constant=1, linear=0, quadratic=1), other),
             (m("d3d9", att0=0, att1=0, att2=1, range=10), windowed),
             (m("d3d9", att0=1, att1=0, att2=1, range=10), other),
             (m("ue4", radius=10, bias=1e-4), windowed), (m("godot", range=10, decay=2), windowed),
             (m("godot", range=10, decay=1), other), (m("threejs", distance=0, decay=2), windowed),
             (m("threejs_legacy", distance=10, decay=1), other), (m("ogre", range=20), other),
             (m("gltf"), exact), (m("gltf", range=5), windowed)]
    assert [T.family(a) for a, _ in cases] == [f for _, f in cases]
    fams = {c.label: c.family for c in T.candidates(quick=True)}
    assert fams["lecture [0, 0, 1] (inverse square)"] == exact
    assert fams["UE4 radius 10"] == windowed and fams["OpenGL (1, 0, 1)"] == other


def test_shadow_pareto_legend_names_every_map_size():
    """The colour was log2 of the map size with neither a colour bar nor a legend entry for it."""
    from adsref.studies.shadows.writeup import pareto_figure

    results = [{"size": s, "bias": b, "pcf": k, "seconds": 0.1 * s / 256 * (1 + k / 10),
                "rmse_exact": 0.05 / (1 + s / 256) / (1 + b) + 0.01 * k}
               for s in (256, 1024, 2048) for b in (0.0, 1.0) for k in (1, 3)]
    from adsref.studies.shadows.theory import pareto

    front = pareto([(r["rmse_exact"], r["seconds"]) for r in results])
    fig = pareto_figure(results, front, 0.5).figure
    legend = fig.axes[0].get_legend()
    texts = [t.get_text() for t in legend.get_texts()]
    assert [t for t in texts if t.startswith("map ")] == ["map 256^2", "map 1024^2", "map 2048^2"]
    assert "PCF 1" in texts and "PCF 3" in texts
    # the points' colours are the legend's colours of their sizes
    handles = dict(zip(texts, legend.legend_handles))
    for coll in fig.axes[0].collections:
        for face in coll.get_facecolors():
            assert any(np.allclose(face[:3], np.array(matplotlib_rgba(handles[f"map {s}^2"].get_color()))[:3])
                       for s in (256, 1024, 2048))
    fig.canvas.draw()
    labels = [t.get_text() for t in fig.axes[0].get_xticklabels() if t.get_text()]
    assert len(labels) >= 3


def matplotlib_rgba(c):
    import matplotlib.colors

    return matplotlib.colors.to_rgba(c)


def test_spot_profile_styles_mean_one_model_in_every_panel():
    """Line styles were given per group of coinciding curves, so a style changed model between panels."""
    from adsref.studies.spot.theory import MODEL_NAMES, SHORT, Profile
    from adsref.studies.spot.writeup import _profile_figure

    beam, cut = 20.0, 30.0
    cos_t = np.cos(np.radians(np.linspace(0.0, 33.0, 200)))
    prof = Profile(beam, cut, cos_t, sf.mitsuba(cos_t, beam, cut), 1e-3, np.zeros(1), np.zeros(1))
    # panel 2 moves d3d9's cone, so the curves that coincide differ between panels
    results = {n: {"naive": SimpleNamespace(params=sf.MODELS[n].naive(beam, cut)),
                   "fit": SimpleNamespace(params=sf.MODELS[n].naive(10.0 if n == "d3d9" else beam, cut)),
                   "free": SimpleNamespace(params=sf.MODELS[n].naive(beam, cut))} for n in MODEL_NAMES}
    fig = _profile_figure(prof, results, "t")
    style: dict[str, set] = {}
    for ax in fig.axes:
        for line in ax.get_lines():
            for part in line.get_label().split(" = "):
                if part in SHORT.values():
                    style.setdefault(part, set()).add((line.get_linestyle(), matplotlib_rgba(line.get_color())))
    assert set(style) == {SHORT[n] for n in MODEL_NAMES}
    assert all(len(v) == 1 for v in style.values()), {k: v for k, v in style.items() if len(v) > 1}
    assert len(fig.legends) == 1
    names = [t.get_text() for t in fig.legends[0].get_texts()]
    assert sorted(n for n in names if n in SHORT.values()) == sorted(SHORT[n] for n in MODEL_NAMES)


def test_study_all_writes_an_index_linking_each_study(tmp_path, monkeypatch):
    """``adsref study all`` wrote OUT/NAME/ for each study and nothing at OUT/index.html."""
    import adsref.studies as S

    def fake(name, out, quick=False, variant=None, progress=None):
        st = W.Study(name=name, title=f"Study {name}", setup="s", findings=[f"finding of {name}"], headline={})
        W.write(st, out)
        return st

    monkeypatch.setattr(S, "run_study", fake)
    assert cli.main(["study", "all", "--quick", "--out", str(tmp_path)]) == 0
    page = (tmp_path / "index.html").read_text()
    links = re.findall(r"href='([^']+)'", page)
    pages = [link for link in links if link.endswith("/index.html")]
    assert list(dict.fromkeys(pages)) == [f"{n}/index.html" for n in STUDIES]
    assert all((tmp_path / link).is_file() for link in links)
    assert all(f"Study {n}" in page and f"finding of {n}" in page for n in STUDIES)
