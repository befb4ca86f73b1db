"""The fit study (``adsref study fit``): each bundled scene's best classic fit to Mitsuba and the floor left.

Independent checks, on the quick run: where nothing is occluded and the lights are inverse square (the
validation scenes), ADS Lambert with adsref's ``E = pi I`` is Mitsuba's direct illumination, so the fit must
leave the scene's light colours where they are; on a lone sphere the ambient term is exact (the ambient
study: Mitsuba's constant emitter converges to ``ka A``), so the fitted ambient is the scene's; where the
ambient term is all the light (the corner), the image is linear in ``A`` and the fitted value must satisfy the
normal equations of linear least squares; and a fit never ends worse than the scene's own values, which the
test renders and measures itself against the study's saved Mitsuba image.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from adsref.studies import run_study


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    out = tmp_path_factory.mktemp("fit")
    st = run_study("fit", out, quick=True)
    with np.load(out / "arrays.npz") as z:
        arrays = {k: z[k] for k in z.files}
    return st, out, arrays


def _values(out, scene: str) -> dict:
    table = next(t for t in json.loads((out / "results.json").read_text())["tables"]
                 if t["title"] == "The fitted values")
    return {r[1]: r[3] for r in table["rows"] if r[0] == scene}


def _rmse(a, b, mask) -> float:
    return float(np.sqrt(np.mean((a[mask] - b[mask]) ** 2)))


def test_unoccluded_inverse_square_scene_keeps_its_lights(study):
    st, out, _ = study
    from adsref import load_scene

    scene = load_scene("validation_lambert")
    fitted = _values(out, "validation_lambert")
    for i, light in enumerate(scene.lights):
        got = [float(c) for c in fitted[f"lights[{i}].color"].strip("[]").split(",")]
        np.testing.assert_allclose(got, light.color, rtol=0.03)
    assert st.headline["floor_relative.validation_lambert"] < 0.02


def test_convex_sphere_ambient_is_the_scenes(study):
    st, out, _ = study
    got = [float(c) for c in _values(out, "ambient_convex")["ambient.color"].strip("[]").split(",")]
    np.testing.assert_allclose(got, [0.5, 0.5, 0.5], rtol=0.03)


def test_corner_ambient_meets_the_normal_equations(study):
    """ADS = ka A per pixel (the corner has no lights), so at the RMSE optimum sum F (F - M) = 0 per channel
    (F the fitted image, proportional to ka); relative to sum F M."""
    _, _, arrays = study
    F, M, mask = (arrays[f"{k}: ambient_corner"] for k in ("fitted", "mitsuba", "mask"))
    f, m = F[mask].astype(np.float64), M[mask].astype(np.float64)
    np.testing.assert_allclose(np.sum(f * (f - m), axis=0) / np.sum(f * m, axis=0), 0.0, atol=1e-4)


@pytest.mark.parametrize("name", ["ambient_convex", "ambient_corner", "area_lambert", "area_plane", "showcase",
                                  "validation_lambert", "validation_phong"])
def test_a_fit_never_ends_worse_than_the_scene(study, name):
    """The initial RMSE is adsref's render of the (quick-size) scene against the saved Mitsuba image, measured
    here; the fitted one is no larger; with exact shadows, no larger than the scene's own values with them."""
    from adsref import render
    from adsref.harness.comparison import comparable_image
    from adsref.studies.fit.measure import scene_at, with_exact_shadows

    st, _, arrays = study
    h = st.headline
    M, mask = arrays[f"mitsuba: {name}"], arrays[f"mask: {name}"]
    scene = scene_at(name, quick=True)
    specular = any(any(o.material.specular) for o in scene.objects) and bool(scene.lights)
    img, _ = comparable_image(render(scene), True, specular)
    assert h[f"initial_rmse.{name}"] == pytest.approx(_rmse(img, M, mask), rel=1e-4)
    assert h[f"final_rmse.{name}"] <= h[f"initial_rmse.{name}"] * (1 + 1e-9)
    if f"shadowed_rmse.{name}" in h:
        shadowed, _ = comparable_image(render(with_exact_shadows(scene)), True, specular)
        assert h[f"shadowed_rmse.{name}"] <= _rmse(shadowed, M, mask) * (1 + 1e-9)


def test_showcase_floor_is_mostly_its_missing_shadows(study):
    st, out, _ = study
    h = st.headline
    assert h["shadowed_rmse.showcase"] < 0.5 * h["final_rmse.showcase"]
    assert "shadows (" in (out / "README.md").read_text()
