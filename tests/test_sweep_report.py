"""The sweep report's plots and images as a reader sees them: tick labels at the sweep's values (written to their
axis's precision), integer axes with integer ticks, the Pareto front numbered and keyed (no smeared labels), a
colour legend on the small multiples, and thumbnails at one exposure per row, spaced apart."""

from __future__ import annotations

from pathlib import Path

import matplotlib.figure
import numpy as np
import pandas as pd
import pytest

from adsref.sweep import report as R
from adsref.sweep.run import execute
from adsref.scene import bundled

AXES = ["render.shading", "render.ssaa", "harness.spp"]


def _showcase_like() -> pd.DataFrame:
    """27 rows shaped like the showcase sweep: 3 shadings x SSAA 1, 2, 4 x spp 4, 16, 64, errors within 15 %
    (0.088-0.1, the narrow span that left log axes unlabelled) and times 20-300 ms."""
    rng = np.random.default_rng(1)
    rows = []
    for sh, base in (("flat", 0.1), ("gouraud", 0.091), ("phong", 0.088)):
        for ss in (1, 2, 4):
            for spp in (4, 16, 64):
                rows.append({"point": f"{sh}-{ss}-{spp}", "render.shading": sh, "render.ssaa": ss,
                             "harness.spp": spp, "rmse": base * (1 - 0.004 * np.log2(ss)) * (1 + 0.003 * rng.random()),
                             "adsref_s": 0.02 * ss ** 1.2 * (1 + 0.3 * rng.random()) * (1.3 if sh == "phong" else 1)})
    return pd.DataFrame(rows)


@pytest.fixture
def figures(monkeypatch):
    """Every matplotlib figure saved while the test runs, in order (the real savefig still writes it)."""
    saved = []
    real = matplotlib.figure.Figure.savefig

    def record(self, *args, **kwargs):
        saved.append(self)
        return real(self, *args, **kwargs)

    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", record)
    return saved


def _labels(axis) -> list[str]:
    return [t.get_text() for t in axis.get_ticklabels() if t.get_text()]


def _axes_figure(figures, ok, axes, colour_by, tmp_path):
    R.axes_plot(ok, axes, tmp_path / "axes.png", colour_by)
    fig = figures[-1]
    return fig, {ax.get_title(): ax for ax in fig.axes if ax.get_title()}


def test_log_axis_labels_each_value_of_the_sweep(figures, tmp_path):
    """spp 4, 16, 64 on a log axis: one label a decade left 4, 16 and 64 unlabelled (only 10 was)."""
    ok = _showcase_like()
    _, panels = _axes_figure(figures, ok, [{"key": k, "log": k == "harness.spp"} for k in AXES], "render.shading",
                             tmp_path)
    assert _labels(panels["harness.spp"].xaxis) == ["4", "16", "64"]


def test_integer_axis_has_integer_ticks(figures, tmp_path):
    """SSAA 1, 2, 4 on a linear axis: ticks at its values, none at 1.5 or 2.5."""
    ok = _showcase_like()
    _, panels = _axes_figure(figures, ok, [{"key": k, "log": k == "harness.spp"} for k in AXES], "render.shading",
                             tmp_path)
    assert _labels(panels["render.ssaa"].xaxis) == ["1", "2", "4"]


def test_values_are_written_to_their_axis_precision(figures, tmp_path):
    """A linspace's 0.49999999999999 is 0.5 on the tick, in the Pareto key and in the table."""
    ok = _showcase_like().iloc[:12].copy()
    noisy = [0.25, 0.49999999999999, 0.75, 1.0000000000000002]
    ok["lights[0].position[1]"] = noisy * 3
    _, panels = _axes_figure(figures, ok, [{"key": "lights[0].position[1]", "log": False}], None, tmp_path)
    assert _labels(panels["lights[0].position[1]"].xaxis) == ["0.25", "0.5", "0.75", "1"]
    front = R.pareto_front(ok["adsref_s"].to_numpy(), ok["rmse"].to_numpy())
    R.pareto_plot(ok, front, tmp_path / "pareto.png", None, ["lights[0].position[1]"])
    text = " ".join(t.get_text() for t in figures[-1].texts)
    assert "position[1]=" in text and "0.4999" not in text and "1.0000" not in text
    assert R.value_format(noisy)(noisy[1]) == "0.5"
    assert R.value_format([1.0, 3.1622776601683795, 10.0])(3.1622776601683795) == "3.16228"


def test_narrow_log_axes_get_several_labels(figures, tmp_path):
    """Errors 0.088-0.1 and times 20-300 ms: under one label a decade the error axis had one label (0.1) or
    none; every log axis gets at least three."""
    ok = _showcase_like()
    front = R.pareto_front(ok["adsref_s"].to_numpy(), ok["rmse"].to_numpy())
    R.pareto_plot(ok, front, tmp_path / "pareto.png", "render.shading", AXES)
    ax = figures[-1].axes[0]
    assert len(_labels(ax.xaxis)) >= 3 and len(_labels(ax.yaxis)) >= 3
    lo, hi = ax.get_ylim()
    ticks = [t for t in ax.get_yticks() if lo <= t <= hi]
    assert len(ticks) >= 3


def test_pareto_front_is_numbered_and_keyed_not_smeared(figures, tmp_path):
    """The front's points carry numbers that do not overlap; their settings are in a key beside the plot."""
    ok = _showcase_like()
    front = R.pareto_front(ok["adsref_s"].to_numpy(), ok["rmse"].to_numpy())
    R.pareto_plot(ok, front, tmp_path / "pareto.png", "render.shading", AXES)
    fig = figures[-1]
    ax = fig.axes[0]
    notes = [c for c in ax.texts]
    n = int(front.sum())
    assert [a.get_text() for a in notes] == [str(i + 1) for i in range(n)]
    fig.canvas.draw()
    boxes = [a.get_window_extent() for a in notes]
    for i in range(n):
        for j in range(i + 1, n):
            assert not boxes[i].overlaps(boxes[j]), (notes[i].get_text(), notes[j].get_text())
    key = "\n".join(t.get_text() for t in fig.texts)
    fastest = ok[front].sort_values("adsref_s").iloc[0]
    first = f"shading={fastest['render.shading']}, ssaa={fastest['render.ssaa']}, spp={fastest['harness.spp']}"
    assert f" 1  {first}" in key


def test_small_multiples_have_a_colour_legend(figures, tmp_path):
    ok = _showcase_like()
    fig, panels = _axes_figure(figures, ok, [{"key": k, "log": k == "harness.spp"} for k in AXES],
                               "render.shading", tmp_path)
    assert len(fig.legends) == 1
    assert [t.get_text() for t in fig.legends[0].get_texts()] == [f"render.shading = {s}"
                                                                  for s in ("flat", "gouraud", "phong")]
    # the legend's colours are the points' colours, as in the Pareto plot
    legend_colours = [tuple(h.get_color()) if not isinstance(h.get_color(), str) else
                      matplotlib.colors.to_rgba(h.get_color()) for h in fig.legends[0].legend_handles]
    point_colours = [tuple(c.get_facecolor()[0]) for c in panels["render.ssaa"].collections]
    assert [c[:3] for c in map(matplotlib.colors.to_rgba, legend_colours)] == [c[:3] for c in point_colours]


LIGHT_SCENE = """
[render]
width = 24
height = 18
[camera]
position = [0, 1.5, 3.5]
target = [0, 0.4, 0]
fov = 45
[[objects]]
mesh = "plane"
size = 4
[objects.material]
diffuse = [0.7, 0.7, 0.7]
[[lights]]
type = "point"
position = [1, 2.5, 2]
color = [6, 6, 6]
"""


@pytest.fixture(scope="module")
def light_sweep(tmp_path_factory):
    """A light at intensity 1 and 4 (one axis), two Mitsuba renders at 2 spp."""
    tmp = tmp_path_factory.mktemp("exposure")
    (tmp / "scene.toml").write_text(LIGHT_SCENE)
    (tmp / "sweep.toml").write_text('scene = "scene.toml"\n[harness]\nspp = 2\nvariant = "scalar_rgb"\n'
                                    '[[axes]]\nkey = "lights[0].color"\nvalues = [[1, 1, 1], [4, 4, 4]]\n')
    df, _ = execute(tmp / "sweep.toml", tmp / "out", workers=1, progress=False)
    return tmp / "out", df


def test_thumbnails_share_one_exposure_per_row(light_sweep):
    """Normalized per pair, the light at intensity 1 looked as bright as the one at 4; at one exposure per row
    its render is darker, and the page says so."""
    from PIL import Image

    out, df = light_sweep
    page = (out / "index.html").read_text()
    assert page.count("one exposure") >= 2          # the Pareto row and the worst row
    mean = {}
    for name in ("worst0", "worst1"):
        src = np.asarray(Image.open(out / "images" / f"{name}_adsref.png"), dtype=float)
        mean[name] = src.mean()
    dim, bright = sorted(mean.values())
    # linear ratio 4; sRGB's curve makes it about 1.9 on the mean of the lit pixels: far from 1 either way
    assert bright > 1.5 * dim


def test_thumbnails_do_not_touch(light_sweep):
    sync_api = pytest.importorskip("playwright.sync_api", reason="playwright is not installed")
    if not Path("/usr/bin/chromium").exists():
        pytest.skip("no Chromium at /usr/bin/chromium")
    out, _ = light_sweep
    with sync_api.sync_playwright() as p:
        browser = p.chromium.launch(executable_path="/usr/bin/chromium",
                                    args=["--headless", "--no-sandbox", "--disable-gpu"])
        page = browser.new_page(viewport={"width": 1300, "height": 900})
        page.goto((out / "index.html").resolve().as_uri())
        page.wait_for_load_state("load")
        rects = page.evaluate("Array.from(document.querySelectorAll('figure img')).map(i => {"
                              "const r = i.getBoundingClientRect(); return [r.left, r.top, r.right, r.bottom]; })")
        browser.close()
    assert len(rects) >= 4
    for i, a in enumerate(rects):
        for b in rects[i + 1:]:
            apart = a[2] + 4 <= b[0] or b[2] + 4 <= a[0] or a[3] + 4 <= b[1] or b[3] + 4 <= a[1]
            assert apart, (a, b)


def test_bundled_showcase_sweep_measures_shadows():
    """The sweep a user runs first compared with ``shadows = "none"``, so its whole front measured the missing
    shadow; it now steps through no shadows, three map sizes and exact shadows, sharing one Mitsuba render."""
    from adsref.sweep.plan import make_plan
    from adsref.sweep.spec import load_sweep, point_scene

    plan = make_plan(load_sweep(bundled.path("showcase_time", "sweep")))
    assert len(plan.points) == 30 and len(plan.references) == 1
    settings = set()
    for p in plan.points:
        render = point_scene(plan.sweep, plan.scene_dict(p)).render
        settings.add((render.shadows, render.shadow_map.size if render.shadows == "map" else None))
    assert settings == {("none", None), ("map", 256), ("map", 1024), ("map", 2048), ("exact", None)}
