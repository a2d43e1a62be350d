"""The Coulomb limit of a gait map: maps at three friction regularisations, extrapolated to eps -> 0.

The regularised friction law approaches Coulomb's as ``eps -> 0`` with an error that shrinks
by a constant factor per decade of eps (about 6 on the robot, roughly eps^0.8). With maps at
``eps``, ``eps / 10`` and ``eps / 100`` the factor is measured and the geometric tail summed
(Richardson extrapolation with the observed rate), entry by entry.
"""

from __future__ import annotations

import dataclasses
import inspect
from dataclasses import dataclass
from typing import Any

import numpy as np

from .. import _validation as check
from ..exceptions import InvalidParameterError
from ..model import Robot
from .maps import GaitMap, MapSweep, build_gait_map

__all__ = ["CoulombLimit", "coulomb_limit_map"]


@dataclass(frozen=True, eq=False)
class CoulombLimit:
    """A gait map extrapolated to Coulomb friction.

    ``alphas_deg`` (n_alpha,) [deg], ``mus`` (n_mu,) [-]; ``theta_deg`` (n_mu, n_alpha) and
    ``theta_avg_deg`` (n_alpha,) [deg]: M and M_avg in the limit; ``error_deg`` (n_mu, n_alpha)
    [deg]: the size of the extrapolation step from the finest map, an estimate of that map's
    distance to the limit (the limit's own error is smaller by about the decade factor);
    ``decade_factor`` [-]: the measured shrink of the error per decade of eps (median over
    entries); ``eps_values`` (3,) [m/s] and ``maps``: the three maps it came from.
    """

    alphas_deg: np.ndarray
    mus: np.ndarray
    theta_deg: np.ndarray
    theta_avg_deg: np.ndarray
    error_deg: np.ndarray
    decade_factor: float
    eps_values: tuple[float, float, float]
    maps: tuple[GaitMap, GaitMap, GaitMap]


def coulomb_limit_map(robot: Robot = Robot(), coarsest_eps: float = 1e-6, **build: Any) -> CoulombLimit:
    """Builds maps at ``coarsest_eps``, ``/10`` and ``/100`` [m/s] (``robot``'s own
    ``friction_eps`` is replaced) and extrapolates them to eps -> 0. ``build``: any other
    argument of :func:`build_gait_map` (mus, sweep, or a :class:`MapSweep` field: alphas_deg, n_cycles, options, ...). Three times
    the cost of one map; with the implicit methods a smaller eps costs little more.
    Raises InvalidParameterError when the three maps do not converge geometrically (the
    differences between them do not shrink), which happens when the solver's tolerance is too
    loose for the differences to be resolved.
    """
    check.instance("robot", robot, Robot)
    eps0 = check.positive("coarsest_eps", coarsest_eps, "m/s")
    own = [p for p in inspect.signature(build_gait_map).parameters if p not in ("robot", "settings")]
    check.keywords("coulomb_limit_map", build, own + [f.name for f in dataclasses.fields(MapSweep)])
    eps = (eps0, eps0 / 10.0, eps0 / 100.0)
    maps = tuple(build_gait_map(robot.replace(friction_eps=e), **build) for e in eps)
    a, b, c = (m.theta_deg for m in maps)
    step_1, step_2 = b - a, c - b
    resolved = np.abs(step_2) > 1e-9
    ratios = step_1[resolved] / step_2[resolved]
    factor = float(np.median(ratios)) if ratios.size else float("nan")
    if not factor > 1.5:
        raise InvalidParameterError.of(
            "coarsest_eps",
            eps0,
            f"a value at which the maps converge geometrically (measured decade factor {factor:.3g}; "
            "tighten options.rtol, or start from a larger eps)",
        )
    correction = step_2 / (factor - 1.0)
    theta = c + correction
    return CoulombLimit(
        alphas_deg=maps[0].alphas_deg,
        mus=maps[0].mus,
        theta_deg=theta,
        theta_avg_deg=np.mean(theta, axis=0),
        error_deg=np.abs(correction),
        decade_factor=factor,
        eps_values=eps,
        maps=maps,  # type: ignore[arg-type]
    )
