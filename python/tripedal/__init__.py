"""tripedal: simulate, design gaits for, and drive a friction-driven tripedal robot.

The model is that of Hermes, McLaughlin, Luhar and Nguyen, "Locomotion and Control of a
Friction-Driven Tripedal Robot". Physics and integration run in Rust (``tripedal._core``).
"""

from importlib import metadata as _metadata

from .control import Controller, FollowResult, follow_path
from .experiments import ReproduceSettings, reproduce
from .gait_map import (
    GaitMap,
    MonteCarloGaitMap,
    Normal,
    Uncertainty,
    Uniform,
    build_gait_map,
    build_monte_carlo_map,
    default_gait_map,
    estimate_mu,
    omnidirectional_accuracy,
)
from .gaits import amplitudes_for, omnidirectional, rotation, select_amplitudes, select_gait, translation, zone_for

# Hardware (issue 5).
from .hardware import HardwareError, HardwarePlant, HardwareSettings
from .model import (
    STATE_COLUMNS,
    Gait,
    IntegrationError,
    InvalidParameterError,
    Robot,
    SolverOptions,
    Trajectory,
    Wind,
    simulate,
    simulate_batch,
)

# Path following (issue 4).
from .plant import CameraSample, Imperfections, Plant, PlantError, SimulatedPlant
from .turbulence import WindField

try:
    __version__ = _metadata.version("tripedal")
except _metadata.PackageNotFoundError:  # imported from a source tree that was never installed
    __version__ = "0+unknown"

__all__ = [
    "STATE_COLUMNS",
    "CameraSample",
    "Controller",
    "FollowResult",
    "Gait",
    "GaitMap",
    "HardwareError",
    "HardwarePlant",
    "HardwareSettings",
    "Imperfections",
    "IntegrationError",
    "InvalidParameterError",
    "MonteCarloGaitMap",
    "Normal",
    "Plant",
    "PlantError",
    "ReproduceSettings",
    "Robot",
    "SimulatedPlant",
    "SolverOptions",
    "Trajectory",
    "Uncertainty",
    "Uniform",
    "Wind",
    "WindField",
    "__version__",
    "amplitudes_for",
    "build_gait_map",
    "build_monte_carlo_map",
    "default_gait_map",
    "estimate_mu",
    "follow_path",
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
