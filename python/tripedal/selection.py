"""Gait selection through a gait map: a desired direction [deg, body frame] to three limb
amplitudes [deg], and how accurately the selected gaits go where they are sent.

Zone selection (Table II, :mod:`tripedal.gaits`) picks the alpha-limb and the sign; the inverse
of the map's M_avg (:class:`tripedal.gait_map.GaitMap`) picks alpha. Imports run one way:
``gaits`` -> ``gait_map`` -> ``selection`` -> ``control``.
"""

from __future__ import annotations

from collections.abc import Callable
from concurrent.futures import Executor
from dataclasses import dataclass
from typing import Any, Optional

import numpy as np

from . import _validation as check
from .exceptions import GaitMapBuildError, InvalidParameterError, _short
from .gait_map import GaitMap, default_gait_map
from .gait_map.runner import check_cycles, circular_mean_deg, cycle_measures, run_cycles
from .gaits import Triple, amplitudes_for
from .model import Gait, Robot, SolverOptions, SteadyState
from .surface import Surface, check_robot_on

__all__ = ["DEFAULT_THETAS_DEG", "AccuracyReport", "Selector", "map_selector", "omnidirectional_accuracy", "select_amplitudes", "select_gait"]

#: The directions :func:`omnidirectional_accuracy` commands by default [deg]: every 5 deg.
DEFAULT_THETAS_DEG = tuple(5.0 * k for k in range(72))

#: Gait selection: desired direction [deg, body frame] -> limb amplitudes [deg], shape (3,).
Selector = Callable[[float], tuple[float, float, float]]


def _map_or_default(gait_map: Optional[GaitMap]) -> GaitMap:
    if gait_map is None:
        return default_gait_map()
    return check.instance("gait_map", gait_map, GaitMap, "a tripedal.GaitMap or None (the shipped map)")


def select_amplitudes(theta_deg: float, gait_map: Optional[GaitMap] = None) -> Triple:
    """Limb amplitudes [deg], shape (3,), for direction ``theta_deg`` [deg, body frame].

    Zone selection (Table II) plus inversion of the map's M_avg (``gait_map``, default the
    shipped map). Offsets beyond the map's largest angle (M_avg(30) = 59.8 deg, not 60, in the
    shipped map) saturate at the map's largest alpha.
    """
    gm = _map_or_default(gait_map)
    return amplitudes_for(theta_deg, lambda offset: float(gm.alpha_for(offset, clip=True)), gm.amplitude_deg)


def select_gait(theta_deg: float, gait_map: Optional[GaitMap] = None) -> Gait:
    """The omnidirectional :class:`Gait` for direction ``theta_deg`` [deg], at the map's frequency [Hz]."""
    gm = _map_or_default(gait_map)
    return Gait(select_amplitudes(theta_deg, gm), frequency=gm.frequency)


def map_selector(gait_map: Optional[GaitMap] = None, tolerance_deg: float = 1.0) -> Selector:
    """Gait selection :func:`select_amplitudes` with ``gait_map`` (default the shipped map),
    checked first: the map's M_avg must rise monotonically from 0 to within ``tolerance_deg``
    [deg] of 60 deg, the edge of a zone, else no gait reaches the directions in between and
    InvalidParameterError says which."""
    gm = _map_or_default(gait_map)
    tolerance = check.non_negative("tolerance_deg", tolerance_deg, "deg")
    th = np.asarray(gm.theta_avg_deg, dtype=float)
    rising = np.diff(th) > 0.0
    top = float(th[len(th) - 1 if rising.all() else int(np.argmin(rising))])
    if abs(float(th[0])) > tolerance or top < 60.0 - tolerance:
        raise InvalidParameterError(
            f"gait map reaches directions {float(th[0]):.2f} to {top:.2f} deg from the alpha-limb: a commanded direction "
            f"needs 0 to 60 deg (within {tolerance} deg), so gaits between {top:.2f} and 60 deg in every zone cannot be selected",
            "gait_map",
            f"M_avg from {float(th[0]):.2f} to {top:.2f} deg",
            f"M_avg rising from 0 to 60 deg within {tolerance} deg",
        )
    return lambda theta_deg: select_amplitudes(theta_deg, gm)


@dataclass(frozen=True)
class AccuracyReport:
    """Commanded versus achieved direction of the omnidirectional gait (body frame).

    ``theta_command_deg``, ``theta_achieved_deg``, ``error_deg`` (achieved - command, wrapped
    into (-180, 180]) [deg], ``step_length_m`` [m] (mean step after the transient), each (n,);
    ``amplitudes_deg`` (n, 3) [deg], the selected gaits; ``mean_abs_error_deg`` and
    ``max_abs_error_deg`` [deg].
    """

    theta_command_deg: np.ndarray
    theta_achieved_deg: np.ndarray
    error_deg: np.ndarray
    step_length_m: np.ndarray
    amplitudes_deg: np.ndarray
    mean_abs_error_deg: float
    max_abs_error_deg: float


def omnidirectional_accuracy(
    gait_map: Optional[GaitMap] = None,
    thetas_deg: Any = DEFAULT_THETAS_DEG,
    robot: Robot = Robot(),
    n_cycles: int = 10,
    transient_cycles: int = 2,
    options: Optional[SolverOptions] = None,
    progress: Optional[bool] = None,
    executor: Optional[Executor] = None,
    surface: Optional[Surface] = None,
) -> AccuracyReport:
    """Commands each ``thetas_deg`` [deg] through zone selection and M_avg of ``gait_map``
    (default: the shipped map), simulates ``robot`` from rest at the origin, heading 0, and
    measures the achieved direction exactly as the map defines it (cycles after
    ``transient_cycles``). ``surface``: friction by position (``robot.mu`` must then be the
    default), e.g. a boundary through the origin for the sweep across it; on a surface whose
    ``mu`` varies every cycle is simulated (a cycle that repeats its predecessor near a
    boundary need not repeat later)."""
    gm = _map_or_default(gait_map)
    check.instance("robot", robot, Robot)
    cmd = check.array_1d("thetas_deg", thetas_deg, "deg", min_size=1)
    n_cycles, transient_cycles = check_cycles(n_cycles, transient_cycles)
    amps = np.array([select_amplitudes(float(c), gm) for c in cmd])
    gaits = [Gait((float(row[0]), float(row[1]), float(row[2])), frequency=gm.frequency) for row in amps]
    steady = None if surface is not None and surface.kind != "uniform" else SteadyState()
    if surface is not None:
        check_robot_on(robot, surface)
    states, status, _, _ = run_cycles([robot] * len(gaits), gaits, n_cycles, options, progress, executor, None, "accuracy sweep", steady, surface)
    if np.any(status != 0):
        raise GaitMapBuildError(f"runs failed at theta_deg = {_short(cmd[status != 0].tolist())}", status)
    theta, step, _ = cycle_measures(states)
    achieved = circular_mean_deg(theta[:, transient_cycles:])
    err = (achieved - cmd + 180.0) % 360.0 - 180.0
    return AccuracyReport(
        theta_command_deg=cmd,
        theta_achieved_deg=achieved,
        error_deg=err,
        step_length_m=np.mean(step[:, transient_cycles:], axis=1),
        amplitudes_deg=amps,
        mean_abs_error_deg=float(np.mean(np.abs(err))),
        max_abs_error_deg=float(np.max(np.abs(err))),
    )


# --------------------------------------------------------------------------------------------
