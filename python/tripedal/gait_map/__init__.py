"""Gait maps: the direction of travel theta [deg] of ``[alpha, 30, -30]`` as a function of alpha.

One job per module:

- :mod:`~tripedal.gait_map.maps`: :class:`GaitMap` (M per mu and M_avg, its inverse),
  :func:`build_gait_map` (steady maps, and command maps with ``per_command``), the shipped
  steady :func:`default_gait_map` and the shipped :func:`default_command_map` for 1 and 2
  cycles per command;
- :mod:`~tripedal.gait_map.impaired`: :class:`ImpairedMap`, :func:`build_impaired_map`,
  what each command does on a robot with stuck limbs (direction, step, turn) and the
  directions it covers;
- :mod:`~tripedal.gait_map.limit`: :func:`coulomb_limit_map`, a map extrapolated to
  Coulomb friction (eps -> 0);
- :mod:`~tripedal.gait_map.monte_carlo`: maps for robots drawn from an :class:`Uncertainty`;
- :mod:`~tripedal.gait_map.friction`: :func:`estimate_mu`, mu from observed directions;
- :mod:`~tripedal.gait_map.io`: the ``.npz`` file format (save, load, content checks);
- :mod:`~tripedal.gait_map.runner`: chunked Rust batches, executors, :func:`process_pool`,
  the progress bar and the per-cycle measures.

Gait selection through a map (``select_amplitudes``, ``omnidirectional_accuracy``) lives in
:mod:`tripedal.selection`, which imports this package (never the other way round).
"""

from ..angles import circular_mean_deg
from ..exceptions import GaitMapBuildError
from .friction import FrictionEstimate, estimate_mu
from .impaired import Coverage, ImpairedMap, build_impaired_map
from .limit import CoulombLimit, coulomb_limit_map
from .maps import (
    COMMAND_MAP_FILES,
    DEFAULT_MAP_FILE,
    GaitMap,
    MapSweep,
    build_gait_map,
    command_map_path,
    default_command_map,
    default_gait_map,
    default_map_path,
)
from .monte_carlo import UNCERTAIN_FIELDS, Distribution, MonteCarloGaitMap, Normal, Uncertainty, Uniform, build_monte_carlo_map
from .runner import cycle_measures, process_pool

__all__ = [
    "COMMAND_MAP_FILES",
    "DEFAULT_MAP_FILE",
    "UNCERTAIN_FIELDS",
    "CoulombLimit",
    "Coverage",
    "Distribution",
    "FrictionEstimate",
    "GaitMap",
    "GaitMapBuildError",
    "ImpairedMap",
    "MapSweep",
    "MonteCarloGaitMap",
    "Normal",
    "Uncertainty",
    "Uniform",
    "build_gait_map",
    "build_impaired_map",
    "build_monte_carlo_map",
    "circular_mean_deg",
    "command_map_path",
    "coulomb_limit_map",
    "cycle_measures",
    "default_command_map",
    "default_gait_map",
    "default_map_path",
    "estimate_mu",
    "process_pool",
]
