"""The shadow study's measurements: the scene, exact and unshadowed renders, Mitsuba's, and every shadow-map
setting measured against them."""

from __future__ import annotations

import dataclasses
import math
from time import perf_counter

import numpy as np
from scipy.ndimage import binary_dilation

LIGHT_TILT = 60.0   # degrees from the vertical
ACNE_MARGIN = 4     # pixels: lit pixels this close to an exact shadow are left out of the acne measure


def scene(width: int, height: int):
    """The sphere on the floor (the showcase's geometry) under one directional light, no ambient, matte."""
    from adsref import scene_from_dict

    t = math.radians(LIGHT_TILT)
    return scene_from_dict({
        "render": {"width": width, "height": height, "shading": "phong", "shadows": "exact"},
        "camera": {"position": [0, 1.6, 4.2], "target": [0, 0.5, 0], "fov": 45},
        "objects": [{"mesh": "plane", "size": 6, "subdivisions": 8, "material": {"diffuse": [0.7] * 3}},
                    {"mesh": "sphere", "radius": 0.8, "subdivisions": 5, "translate": [0, 0.8, 0],
                     "material": {"diffuse": [0.8, 0.3, 0.2]}}],
        "lights": [{"type": "directional", "direction": [math.sin(t) * 0.6, -math.cos(t), -math.sin(t) * 0.8],
                    "color": [1, 1, 1]}]})


def with_shadows(sc, mode: str, **shadow_map):
    sm = dataclasses.replace(sc.render.shadow_map, **shadow_map)
    return dataclasses.replace(sc, render=dataclasses.replace(sc.render, shadows=mode, shadow_map=sm))


def measures(img, exact, none, mit, mask, floor) -> dict:
    """The per-setting numbers (see the module docstring) of the luminance-free sums of channels."""
    a, e, u = img.sum(-1), exact.sum(-1), none.sum(-1)
    lit_u = u > 1e-9
    in_exact = (e < 0.5 * u) & lit_u
    in_map = (a < 0.5 * u) & lit_u
    near_shadow = binary_dilation(in_exact, iterations=ACNE_MARGIN)     # PCF softens real edges: not acne
    lit_exact = mask & lit_u & (np.abs(e - u) <= 1e-6 * u) & ~near_shadow
    rmse = lambda x, y: float(np.sqrt(np.mean((x[mask] - y[mask]) ** 2)))  # noqa: E731
    return {"rmse_exact": rmse(img, exact), "rmse_mitsuba": rmse(img, mit),
            "wrong": float(np.mean(in_exact[mask] != in_map[mask])),
            "acne": float(np.mean(a[lit_exact & floor] < (1 - 1e-4) * u[lit_exact & floor])),
            "peter_panning": float(np.mean(~in_map[mask & in_exact & floor]))}


def sweep(base, refs, sizes, biases, kernels, say) -> list[dict]:
    """Every map setting rendered (its map drawn afresh: the cache is cleared) and measured against ``refs``
    (exact, unshadowed and Mitsuba images, the pixel mask, the floor)."""
    from adsref import render
    from adsref.shadows import visibility

    results = []
    for size in sizes:
        for bias in biases:
            for k in kernels:
                visibility._MAP_CACHE.clear()          # every setting pays for drawing its map
                sc = with_shadows(base, "map", size=size, bias=bias, slope_bias=bias, pcf=k)
                t = perf_counter()
                res = render(sc)
                seconds = perf_counter() - t
                results.append({"size": size, "bias": bias, "pcf": k, "seconds": seconds,
                                **measures(res.rgb, *refs)})
        say(f"maps of {size}^2 done")
    return results


def references(W: int, H: int, spp: int, variant, say, timer) -> dict:
    """The scene at ``W`` x ``H`` with exact shadows (timed), without, and Mitsuba's ``direct`` render; the pixel
    mask (covered, away from silhouettes) and the floor."""
    from adsref import render
    from adsref.harness.mitsuba import render_mitsuba
    from adsref.testing import interior_mask

    base = scene(W, H)
    with timer("exact"):
        t = perf_counter()
        exact = render(base)
        t_exact = perf_counter() - t
    none = render(with_shadows(base, "none"))
    say("Mitsuba reference")
    with timer("Mitsuba"):
        mit = render_mitsuba(base, spp=spp, variant=variant, quiet=True)
    mask = interior_mask(exact) & (exact.coverage == 1)
    floor = exact.object_id == 0
    refs = (exact.rgb, none.rgb, mit.rgb, mask, floor)
    return {"base": base, "exact": exact, "none": none, "mit": mit, "t_exact": t_exact, "refs": refs,
            "ref": measures(exact.rgb, *refs), "unshadowed": measures(none.rgb, *refs)}
