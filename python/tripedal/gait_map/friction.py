"""Friction from observed directions (and step lengths): the inverse problem of the gait map.

Each observation's model direction (and steady step length) is a polynomial in mu fitted
through the per-mu maps of a :class:`~tripedal.gait_map.GaitMap`; mu minimises the weighted
squared misfit on a fine grid.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Optional

import numpy as np

from .. import _validation as check
from ..exceptions import InvalidParameterError
from .maps import GaitMap
from .runner import check_alphas

__all__ = ["FrictionEstimate", "estimate_mu"]


@dataclass(frozen=True)
class FrictionEstimate:
    """Least-squares mu from observed (alpha, theta) pairs, and step lengths if given.

    ``mu`` [-] and its standard uncertainty ``mu_std`` [-] (linearised: the noise over the
    sensitivity of the model to mu; inf if nothing observed depends on mu there);
    ``theta_std_deg`` [deg], the direction noise used (given, or the residual standard
    deviation); ``residual_rms_deg`` [deg] of the directions; ``mu_grid`` (m,) and ``sse_deg2``
    (m,) [deg^2], the directions' misfit curve; ``chi2`` (m,) [-], the weighted misfit that was
    minimised (``sse_deg2 / theta_std_deg^2`` plus the step lengths' share); ``at_bound``: the
    minimum sits at the edge of the map's mus (the true mu may lie outside).
    """

    mu: float
    mu_std: float
    theta_std_deg: float
    residual_rms_deg: float
    n_points: int
    at_bound: bool
    mu_grid: np.ndarray
    sse_deg2: np.ndarray
    chi2: np.ndarray


def estimate_mu(
    alphas_deg: Any,
    thetas_deg: Any,
    gait_map: GaitMap,
    theta_std_deg: Optional[float] = None,
    grid_points: int = 2001,
    step_lengths_m: Any = None,
    step_std_fraction: float = 0.1,
) -> FrictionEstimate:
    """Estimates mu by fitting observed directions (and step lengths) against the per-mu maps
    of ``gait_map``.

    ``alphas_deg``, ``thetas_deg`` [deg], shape (n,): observed alpha and direction (body frame,
    same definition as the map). ``gait_map`` needs at least 2 mus (a polynomial of degree
    min(n_mu - 1, 3) in mu is fitted to each observation's model direction). ``theta_std_deg``
    [deg]: measurement noise; None estimates it from the residuals (needs n >= 2).
    ``step_lengths_m`` [m per cycle], shape (n,), optional: the observed distance walked per
    cycle, fitted against the map's steady step length (the mean over its cycles after the
    transient ones) with a standard deviation of ``step_std_fraction`` [-] (1e-6 to 10, default 0.1)
    times the model's step. The step length halves from mu 0.33 to 0.87 while a direction
    moves by a few degrees, so on a walking robot the steps carry most of the information.
    """
    check.instance("gait_map", gait_map, GaitMap)
    a = check_alphas("alphas_deg", alphas_deg)
    t = check.array_1d("thetas_deg", thetas_deg, "deg")
    if t.shape != a.shape or np.any(np.abs(t) > 360.0):
        raise InvalidParameterError.of("thetas_deg", thetas_deg, f"{a.size} finite angles within +-360 deg, one per alpha")
    n_grid = check.integer("grid_points", grid_points, minimum=2)
    check.size_budget("grid_points", n_grid * a.size)
    if len(gait_map.mus) < 2:
        raise InvalidParameterError.of("gait_map", f"a map of {len(gait_map.mus)} mu", "a map built at >= 2 mus")
    if theta_std_deg is None and a.size < 2:
        raise InvalidParameterError.of("theta_std_deg", None, "a finite number > 0 [deg]: one observation cannot estimate its own noise")
    if theta_std_deg is not None:
        theta_std_deg = check.positive("theta_std_deg", theta_std_deg, "deg")
    steps: Optional[np.ndarray] = None
    if step_lengths_m is not None:
        steps = check.array_1d("step_lengths_m", step_lengths_m, "m")
        if steps.shape != a.shape or np.any(steps < 0.0) or np.any(steps > 1.0):
            raise InvalidParameterError.of("step_lengths_m", step_lengths_m, f"{a.size} lengths in [0, 1] [m per cycle], one per alpha")
    fraction = check.in_range("step_std_fraction", step_std_fraction, 1e-6, 10.0, "-")
    lo_a, hi_a = gait_map.alphas_deg[0], gait_map.alphas_deg[-1]
    if np.any(a < lo_a) or np.any(a > hi_a):
        raise InvalidParameterError.of("alphas_deg", alphas_deg, f"angles the map covers, [{lo_a}, {hi_a}] deg")
    model = np.array([np.interp(a, gait_map.alphas_deg, row) for row in gait_map.theta_deg])  # (n_mu, n)
    deg = min(len(gait_map.mus) - 1, 3)
    coef = np.polynomial.polynomial.polyfit(gait_map.mus, model, deg)  # (deg + 1, n)
    grid = np.linspace(gait_map.mus.min(), gait_map.mus.max(), n_grid)
    pred = np.polynomial.polynomial.polyval(grid, coef)  # (n, m)
    sse = np.sum((pred - t[:, None]) ** 2, axis=0)
    k = int(np.argmin(sse))
    noise = float(theta_std_deg) if theta_std_deg is not None else math.sqrt(sse[k] / (a.size - 1))
    weight = (1.0 / max(noise, 1e-12)) ** 2  # [1/deg^2]; underflows to 0 rather than overflow for a huge noise
    chi2 = weight * sse
    step_coef: Optional[np.ndarray] = None
    if steps is not None:
        steady = np.mean(gait_map.step_length_m[..., gait_map.transient_cycles :], axis=2)  # (n_mu, n_alpha) [m]
        step_model = np.array([np.interp(a, gait_map.alphas_deg, row) for row in steady])  # (n_mu, n)
        step_coef = np.polynomial.polynomial.polyfit(gait_map.mus, step_model, deg)
        step_pred = np.polynomial.polynomial.polyval(grid, step_coef)  # (n, m)
        chi2 = chi2 + np.sum(((step_pred - steps[:, None]) / (fraction * np.maximum(step_pred, 1e-9))) ** 2, axis=0)
        k = int(np.argmin(chi2))
    mu = float(grid[k])
    slope = np.polynomial.polynomial.polyval(mu, np.polynomial.polynomial.polyder(coef))  # (n,) [deg per unit mu]
    rms = math.sqrt(sse[k] / a.size)
    information = weight * float(np.sum(slope**2))  # [1 / mu^2]
    if step_coef is not None:
        step_slope = np.polynomial.polynomial.polyval(mu, np.polynomial.polynomial.polyder(step_coef))  # (n,) [m per unit mu]
        step_at = np.maximum(np.polynomial.polynomial.polyval(mu, step_coef), 1e-9)
        information += float(np.sum((step_slope / (fraction * step_at)) ** 2))
    if theta_std_deg is None and noise == 0.0:
        information = math.inf
    return FrictionEstimate(
        mu=mu,
        mu_std=1.0 / math.sqrt(information) if information > 0 else math.inf,
        theta_std_deg=noise,
        residual_rms_deg=rms,
        n_points=int(a.size),
        at_bound=k in (0, len(grid) - 1),
        mu_grid=grid,
        sse_deg2=sse,
        chi2=chi2,
    )
