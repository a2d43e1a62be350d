"""tripedal: simulate, design gaits for, and drive a friction-driven tripedal robot.

The model is that of Hermes, McLaughlin, Luhar and Nguyen, "Locomotion and Control of a
Friction-Driven Tripedal Robot". Physics and integration run in Rust (``tripedal._core``).
"""

# The figures, drawing and export layers register the convenience methods of the lower layers
# (Trajectory.plot, GaitMap.to_pandas, ...) in tripedal._extensions when imported.
from . import drawing, export, figures  # noqa: F401
from ._version import __version__
from .command import CommandSpec
from .control import Controller, FollowResult, follow_path
from .exceptions import DataFileError, GaitMapBuildError, HardwareError, IntegrationError, InvalidParameterError, PlantError, TripedalWarning
from .experiments import ReproduceSettings, reproduce
from .gait_map import (
    GaitMap,
    ImpairedMap,
    MapSweep,
    MonteCarloGaitMap,
    Normal,
    Uncertainty,
    Uniform,
    build_gait_map,
    build_impaired_map,
    build_monte_carlo_map,
    default_command_map,
    default_gait_map,
    estimate_mu,
)
from .gaits import amplitudes_for, omnidirectional, rotation, translation, zone_for
from .hardware import HardwarePlant, HardwareSettings
from .kinematics import RobotKinematics, kinematics_at
from .model import (
    STATE_COLUMNS,
    AtTime,
    Gait,
    HeadingCrossing,
    ReachPoint,
    Robot,
    SolverOptions,
    SteadyState,
    Trajectory,
    Wind,
    simulate,
    simulate_batch,
)
from .paths import WaypointPath
from .plant import CameraSample, Imperfections, Plant, SimulatedPlant
from .selection import AdaptiveFrictionSelector, omnidirectional_accuracy, select_amplitudes, select_gait
from .surface import Surface
from .turbulence import WindField

__all__ = [
    "STATE_COLUMNS",
    "AdaptiveFrictionSelector",
    "AtTime",
    "CameraSample",
    "CommandSpec",
    "Controller",
    "DataFileError",
    "FollowResult",
    "Gait",
    "GaitMap",
    "GaitMapBuildError",
    "HardwareError",
    "HardwarePlant",
    "HardwareSettings",
    "HeadingCrossing",
    "ImpairedMap",
    "Imperfections",
    "IntegrationError",
    "InvalidParameterError",
    "MapSweep",
    "MonteCarloGaitMap",
    "Normal",
    "Plant",
    "PlantError",
    "ReachPoint",
    "ReproduceSettings",
    "Robot",
    "RobotKinematics",
    "SimulatedPlant",
    "SolverOptions",
    "SteadyState",
    "Surface",
    "Trajectory",
    "TripedalWarning",
    "Uncertainty",
    "Uniform",
    "WaypointPath",
    "Wind",
    "WindField",
    "__version__",
    "amplitudes_for",
    "build_gait_map",
    "build_impaired_map",
    "build_monte_carlo_map",
    "default_command_map",
    "default_gait_map",
    "estimate_mu",
    "follow_path",
    "kinematics_at",
    "omnidirectional",
    "omnidirectional_accuracy",
    "reproduce",
    "rotation",
    "select_amplitudes",
    "select_gait",
    "simulate",
    "simulate_batch",
    "translation",
    "zone_for",
]
