"""The compare report (issue 12, item 6), checked without Mitsuba: a Comparison whose "Mitsuba" image is adsref's
own render with a known perturbation, so every expected value is computed here by hand."""

from __future__ import annotations

import json
from types import SimpleNamespace

import numpy as np
import pytest

import adsref
from adsref.harness.comparison import Comparison, comparable_image, shading_notes
from adsref.report import html as H
from adsref.report import metrics as M


def _scene(specular=0.5, ambient=(0.1, 0.1, 0.1), shading="phong"):
    return adsref.scene_from_dict({
        "render": {"width": 40, "height": 30, "shading": shading},
        "ambient": {"color": list(ambient)},
        "objects": [{"mesh": "sphere", "subdivisions": 2, "material": {"specular": specular}}],
        "lights": [{"type": "directional", "direction": [-1, -1, -1]}]})


def _comparison(scene, include_ambient=True, include_specular=True, passes=("light 0 (directional)",)):
    res = adsref.render(scene, backend="numpy")
    img, compared = comparable_image(res, include_ambient, include_specular)
    ref = img.copy()
    ref[10, 20] += np.float32([0.5, 0.1, 0.2])   # one pixel off by a known amount per channel
    mit = SimpleNamespace(rgb=ref, seconds=1.0, variant="scalar_rgb", spp=4, mode="per-light", passes=list(passes),
                          notes=[], includes_ambient=include_ambient, includes_specular=include_specular,
                          finite=np.ones(ref.shape[:2], bool))
    met = M.compute(img, ref, res.mask, valid=mit.finite)
    return Comparison(scene=scene, adsref=res, adsref_image=img, mitsuba=mit, metrics=met,
                      timings={"adsref_s": 0.01, "adsref_cold_s": 0.3, "mitsuba_s": 1.0}, compared=compared,
                      notes=shading_notes(scene))


CURVES = [{"renderer": "mitsuba", "setting": f"joint {s} spp", "seconds": 0.01 * s, "rmse": e, "flip_mean": None,
           "cie2000_mean": 0.0} for s, e in ((1, 0.363), (4, 0.011), (16, 0.02))]


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    """One report of a comparison of every term (FLIP makes each report cost about a second)."""
    out = tmp_path_factory.mktemp("report")
    comp = _comparison(_scene())
    comp.curves = CURVES
    page = H.write_report(comp, out).read_text()
    return comp, out, page, json.loads((out / "metrics.json").read_text())


def test_no_duplicate_image_when_every_term_is_compared(report, tmp_path):
    comp, out, page, _ = report
    assert comp.compared == "diffuse + ambient + specular"
    assert "adsref_full.png" not in page and not (out / "adsref_full.png").exists()
    part = _comparison(_scene(), include_ambient=False)     # ambient not compared: the full image adds something
    page = H.write_report(part, tmp_path).read_text()
    assert "adsref_full.png" in page and (tmp_path / "adsref_full.png").is_file()


def test_heat_map_is_the_largest_channel_so_its_maximum_is_max_abs(report):
    comp = report[0]
    diff = H.difference_map(comp.adsref_image, comp.mitsuba.rgb)
    # the perturbed pixel differs by (0.5, 0.1, 0.2): its largest channel 0.5, which is also max_abs
    assert diff.max() == pytest.approx(0.5, rel=1e-6)
    assert comp.metrics["all"]["max_abs"] == pytest.approx(diff.max(), rel=1e-6)


def test_psnr_states_its_peak(report):
    comp, _, page, data = report
    peak = float(comp.mitsuba.rgb[comp.adsref.mask].max())   # the reference's maximum over covered pixels
    assert comp.metrics["covered"]["psnr_peak"] == pytest.approx(peak)
    assert data["covered"]["psnr_peak"] == pytest.approx(peak)
    assert "peak = the reference&#x27;s maximum" in page or "peak = the reference's maximum" in page
    assert H._fmt(peak) in page


def test_warm_and_cold_timings_in_report_and_json(report):
    _, _, page, data = report
    assert data["timings"] == {"adsref_s": 0.01, "adsref_cold_s": 0.3, "mitsuba_s": 1.0}
    assert "on numpy, warm: the same backend's second render" in page and "0.3000" in page and "0.0100" in page


def test_metrics_json_keys_are_compare_metrics_keys(report):
    comp, _, _, data = report
    assert {"covered", "all"} <= set(data) and "metrics_all_pixels" not in data
    assert data["schema_version"] == 1   # adsref.schemas' compare-metrics; tests/test_schemas.py validates the rest
    for region in ("covered", "all"):
        assert data[region].keys() == comp.metrics[region].keys()
        assert data[region]["rmse"] == pytest.approx(comp.metrics[region]["rmse"])


def test_pass_count_is_singular_for_one_pass(report):
    assert "(1 pass: light 0 (directional))" in report[2] and "1 passes" not in report[2]
    assert H.passes_text(["a", "b"]) == "2 passes: a, b"


def test_flat_and_gouraud_shading_say_what_mitsuba_gets():
    assert "smooth vertex normals" in shading_notes(_scene(shading="flat"))[0]
    assert "interpolates vertex colours" in shading_notes(_scene(shading="gouraud"))[0]
    assert shading_notes(_scene(shading="phong")) == []


def test_joint_curve_non_monotonicity_is_explained(report):
    _, out, page, _ = report
    assert "need not fall monotonically" in page and (out / "curve.png").is_file()


def test_curve_labels_do_not_overlap(tmp_path):
    # nine adsref points at nearly the same time and error: their labels start on top of each other
    rows = [{"renderer": "adsref", "setting": f"{mode} ssaa {k}", "seconds": 0.010 + 1e-5 * i,
             "rmse": 0.05 + 1e-6 * i, "flip_mean": None, "cie2000_mean": 0.0}
            for i, (mode, k) in enumerate((m, k) for m in ("flat", "gouraud", "phong") for k in (1, 2, 4))]
    fig = H._curve_plot(tmp_path / "curve.png", rows)
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    renderer = FigureCanvasAgg(fig).get_renderer()
    boxes = [t.get_window_extent(renderer) for t in fig.axes[0].texts]
    assert len(boxes) == 9
    assert not any(boxes[i].overlaps(boxes[j]) for i in range(9) for j in range(i))


def test_object_id_dtype_is_what_the_docs_say():
    # README and RenderResult: int16 below 32767 objects, int32 from there (the doc is the rule, checked here)
    res = adsref.render(_scene(), backend="numpy")
    assert res.object_id.dtype == np.int16
    assert "int16 below 32767 objects, else int32" in " ".join(adsref.RenderResult.__doc__.split())
    from pathlib import Path

    guide = (Path(__file__).resolve().parents[1] / "docs" / "index.md").read_text()   # the Python API's page
    assert "result.object_id  # int16 (H, W) (int32 from 32767 objects)" in guide
