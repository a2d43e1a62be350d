"""tripedal: simulate, design gaits for, and drive a friction-driven tripedal robot.

The model is that of Hermes, McLaughlin, Luhar and Nguyen, "Locomotion and Control of a
Friction-Driven Tripedal Robot". Physics and integration run in Rust (``tripedal._core``).
"""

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
from .gaits import amplitudes_for, omnidirectional, rotation, select_amplitudes, select_gait, translation, zone_for
from .gait_map import GaitMap, build_gait_map, default_gait_map
from .hardware import HardwareError, HardwarePlant, HardwareSettings

__version__ = "0.1.0"

__all__ = [
    "STATE_COLUMNS",
    "Gait",
    "IntegrationError",
    "InvalidParameterError",
    "Robot",
    "SolverOptions",
    "Trajectory",
    "Wind",
    "simulate",
    "simulate_batch",
    "GaitMap",
    "HardwareError",
    "HardwarePlant",
    "HardwareSettings",
    "amplitudes_for",
    "build_gait_map",
    "default_gait_map",
    "omnidirectional",
    "rotation",
    "select_amplitudes",
    "select_gait",
    "translation",
    "zone_for",
    "__version__",
]
