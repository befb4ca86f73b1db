"""The shadow study's expectations, derived without rendering: the acne share without bias, the slope bias a
PCF kernel needs, and the Pareto front of error against time."""

from __future__ import annotations

import math

EXPECTED_ACNE_WITHOUT_BIAS = 0.5


def acne_without_bias() -> float:
    """Acne share on a lit planar receiver with no bias: a shaded point's offset from its texel's centre is
    uniform over the texel and the receiver's depth is linear across it, so the point lies behind the depth
    stored at the centre with probability 1/2 (whatever the slope, when it is not zero)."""
    return EXPECTED_ACNE_WITHOUT_BIAS


def pcf_slope_excess(tilt_deg: float, radius: int) -> float:
    """Worst depth excess, in texels, of a planar receiver at ``tilt_deg`` from the light over a PCF kernel of
    ``radius`` texels: ``tan(theta) (radius + 1/2) sqrt 2`` (the far corner of the farthest texel), against which
    a bias of ``b (1 + tan theta)`` texels is compared."""
    return math.tan(math.radians(tilt_deg)) * (radius + 0.5) * math.sqrt(2.0)


def pareto(points: list[tuple[float, float]]) -> list[int]:
    """Indices of the settings no other setting beats in both error and time (the lower-left front)."""
    order = sorted(range(len(points)), key=lambda i: (points[i][1], points[i][0]))
    front, best = [], math.inf
    for i in order:
        if points[i][0] < best:
            front.append(i)
            best = points[i][0]
    return front
