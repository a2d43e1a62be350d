"""The plant interface: what a controller may ask of a robot, simulated or real.

A plant executes one command (three limb amplitudes, run for the plant's command period) and
reports what its camera saw meanwhile. The controller sees nothing else, so the same controller
code runs against the simulated robot and the hardware.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, Sequence


@dataclass(frozen=True)
class CameraSample:
    """One pose measurement: time ``t`` [s] since the plant started, centre ``x``, ``y`` [m]
    and heading ``xi`` [rad] (bearing of the lead limb's marker, CCW from +x), in the camera's
    world frame."""

    t: float
    x: float
    y: float
    xi: float


class Plant(Protocol):
    """A robot the controller can drive."""

    #: Duration of one command [s] (``cycles_per_command / frequency``).
    command_period: float

    def observe(self) -> CameraSample:
        """The current pose measurement, without moving."""
        ...

    def execute(self, amplitudes_deg: Sequence[float]) -> list[CameraSample]:
        """Runs one command with limb amplitudes ``amplitudes_deg`` [deg], shape (3,), and
        returns the camera samples taken while it ran, oldest first; the last one is the pose
        at the end of the command."""
        ...

    def close(self) -> None:
        """Releases the plant's resources (ports, threads)."""
        ...
