"""The optimizer: scipy's bounded least squares on the per-pixel residuals, and the statistics of its answer.

Both metrics a fit can minimize are sums of squares of per-pixel, per-channel residuals: ``rmse`` of ``m - t``,
``relmse`` of ``(m - t) / sqrt(t^2 + 0.01)`` (:mod:`adsref.report.metrics`), so the solver is
``scipy.optimize.least_squares`` with the trust region reflective method (``method = "trf"``: bounds by
reflection, Branch, Coleman & Li 1999), given the Jacobian of :class:`adsref.fitting.shading.ImageModel` and
``x_scale = "jac"`` (parameters of any magnitude).  A spot whose ``inner`` and ``outer`` are both fitted is solved
for ``outer`` and ``inner / outer`` in [0, 1], keeping ``inner <= outer`` by a box.

At the solution the standard errors are those of the Gauss-Newton covariance ``s^2 (J^T J)^-1`` with ``s^2 =
sum r^2 / (m - p)`` (``J`` the residuals' Jacobian in the scene's units, a pseudo-inverse where it is singular),
and the correlations its normalized off-diagonal.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from time import perf_counter
from typing import Callable

import numpy as np

from adsref.fitting.params import Param, bounds, spot_pairs
from adsref.report.metrics import RELMSE_EPS

METRICS = ("rmse", "relmse")


@dataclass
class Solution:
    """``x`` the fitted values (scene units, flat), ``iterations`` the solver's evaluations of the image,
    ``jacobians`` of its Jacobian, ``stop_reason`` scipy's message, ``history`` each evaluation's
    ``{"evaluation", "loss", "x"}``, ``stderr`` and ``correlation`` (flat, scene units), ``cost`` the final
    metric, ``seconds`` the solver's wall-clock time."""

    x: np.ndarray
    iterations: int
    jacobians: int
    stop_reason: str
    status: int
    history: list = field(default_factory=list)
    stderr: np.ndarray | None = None
    correlation: np.ndarray | None = None
    cost: float = float("nan")
    seconds: float = 0.0


class _Reparam:
    """Scene values ``theta`` from the solver's ``z``: the same, except each doubly fitted spot's inner angle,
    ``inner = z_inner * outer`` (``z_inner`` in [0, 1])."""

    def __init__(self, params: tuple[Param, ...]):
        offsets = np.cumsum([0] + [p.size for p in params])
        self.pairs = [(offsets[a], offsets[b]) for a, b in spot_pairs(params)]
        self.lower, self.upper = bounds(params)
        for i, _ in self.pairs:
            self.lower[i], self.upper[i] = 0.0, 1.0

    def to_z(self, theta):
        z = np.array(theta, dtype=np.float64)
        for i, o in self.pairs:
            z[i] = theta[i] / theta[o] if theta[o] > 0 else 1.0
        return z

    def to_theta(self, z):
        t = np.array(z, dtype=np.float64)
        for i, o in self.pairs:
            t[i] = z[i] * z[o]
        return t

    def chain(self, z, J_theta):
        """``dr/dz = dr/dtheta dtheta/dz``."""
        J = J_theta.copy()
        for i, o in self.pairs:
            J[:, i] = J_theta[:, i] * z[o]
            J[:, o] = J_theta[:, o] + J_theta[:, i] * z[i]
        return J


def solve(model, target: np.ndarray, x0: np.ndarray, params: tuple[Param, ...], metric: str = "rmse",
          max_evaluations: int | None = None, progress: Callable[[int, float], None] | None = None,
          tolerance: float = 1e-8) -> Solution:
    """Fit ``x`` so that ``model.image(x)`` (the region's pixels, (R, 3)) matches ``target`` (R, 3) in ``metric``.
    ``progress(evaluation, loss)`` is called after each evaluation of the image."""
    from scipy.optimize import least_squares

    weight = 1.0 if metric == "rmse" else 1.0 / np.sqrt(target * target + RELMSE_EPS)
    rp = _Reparam(params)
    history: list = []
    n = target.size
    t0 = perf_counter()

    def loss(r):
        mse = float(np.dot(r, r) / max(n, 1))
        return float(np.sqrt(mse)) if metric == "rmse" else mse

    def residuals(z):
        theta = rp.to_theta(z)
        r = ((model.image(theta) - target) * weight).ravel()
        history.append({"evaluation": len(history) + 1, "loss": loss(r), "x": theta.tolist()})
        if progress is not None:
            progress(len(history), history[-1]["loss"])
        return r

    jac_count = [0]

    def jacobian(z):
        jac_count[0] += 1
        _, J = model.jacobian(rp.to_theta(z))
        return rp.chain(z, J * np.broadcast_to(weight, target.shape).reshape(-1, 1))

    z0 = np.clip(rp.to_z(x0), rp.lower, rp.upper)
    res = least_squares(residuals, z0, jac=jacobian, bounds=(rp.lower, rp.upper), method="trf", x_scale="jac",
                        ftol=tolerance, xtol=tolerance, gtol=tolerance,
                        max_nfev=max_evaluations or 50 * max(len(x0), 1))
    theta = rp.to_theta(res.x)
    img, J = model.jacobian(theta)
    r = ((img - target) * weight).ravel()
    Jw = J * np.broadcast_to(weight, target.shape).reshape(-1, 1)
    se, corr = _covariance(Jw, r)
    return Solution(theta, len(history), jac_count[0] + 1, str(res.message), int(res.status), history, se, corr,
                    loss(r), perf_counter() - t0)


def _covariance(J: np.ndarray, r: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Standard errors and correlations of the Gauss-Newton covariance ``s^2 (J^T J)^+``."""
    m, p = J.shape
    s2 = float(np.dot(r, r)) / max(m - p, 1)
    cov = np.linalg.pinv(J.T @ J) * s2
    se = np.sqrt(np.maximum(np.diag(cov), 0.0))
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = cov / np.outer(se, se)
    corr[~np.isfinite(corr)] = 0.0
    np.fill_diagonal(corr, 1.0)
    return se, corr
