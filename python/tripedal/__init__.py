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
    "__version__",
]
