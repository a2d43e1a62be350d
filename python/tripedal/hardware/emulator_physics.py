"""What moves the emulated robot (:mod:`tripedal.hardware.emulator`): the :class:`Physics`
protocol and :class:`SimulatorPhysics`, the simulator with the closed loop's plant imperfections."""

from __future__ import annotations

import math
from typing import Optional, Protocol

import numpy as np

from .. import _validation as check
from ..command import HOST_GAP_S, still_gait
from ..exceptions import IntegrationError
from ..model import Robot, SolverOptions, simulate
from ..plant import Imperfections, SimulatedPlant
from ..surface import Surface
from .settings import three_limbed

__all__ = ["Physics", "SimulatorPhysics"]


#: Longest the virtual robot's body coasts beyond its ``settle`` time [s].
_MAX_EXTRA_COAST_S = 1.0


def _at_rest(state: np.ndarray) -> bool:
    """Body speed below 1e-6 m/s and spin below 1e-5 rad/s (state (6,), SI)."""
    return bool(math.hypot(state[2], state[3]) < 1e-6 and abs(state[5]) < 1e-5)


class Physics(Protocol):
    """What moves the virtual robot. States are the centre of mass (x, y, vx, vy, xi, omega; SI)."""

    def command(self, state: np.ndarray, amplitudes_deg: tuple[int, int, int], duration: float) -> tuple[np.ndarray, np.ndarray]:
        """One command from ``state`` (6,): times [s] from 0, shape (n,), and states, shape
        (n, 6); the table may run past ``duration`` (coasting)."""
        ...

    def centre(self, state: np.ndarray) -> tuple[float, float]:
        """The geometric centre (where the markers' centroid is) [m] of a state (6,)."""
        ...

    def state_at_centre(self, x: float, y: float, xi: float) -> np.ndarray:
        """The state (6,) at rest with geometric centre (x, y) [m] and heading xi [rad]."""
        ...


class SimulatorPhysics:
    """The simulator with the closed loop's plant imperfections
    (:class:`tripedal.plant.Imperfections`, drawn once from ``seed`` by a
    :class:`tripedal.plant.SimulatedPlant`: per-limb servo gain, zero offset and lag, per-limb
    friction, centre-of-mass offset). The camera-side imperfections and the command latency of
    that class are not used: the virtual camera makes its own pixel noise, and latency is real.

    Each command is the simulated plant's own (:meth:`tripedal.plant.SimulatedPlant.simulate_command`,
    the firmware's model in :mod:`tripedal.command`): the servos' actual gait for ``duration``,
    then the limbs still at their offsets for ``settle`` [s] (default
    :data:`~tripedal.command.HOST_GAP_S`, the host's 65 ms gap, the simulated plant's default)
    while the body coasts to rest (18 ms and 1.3 to 1.6 mm at mu 0.85, 53 ms at mu 0.33); a body
    still moving then coasts on, ``settle`` at a time, until it rests (at most 1 s more), so
    that a slower host finds it at rest too. ``robot`` defaults to the paper's robot at the
    converged default ``friction_eps`` (one 2-cycle command simulates in 3 to 4 ms, so any
    ``--speed`` up to a few hundred keeps real time). ``samples_per_second`` (100): resolution of
    the pose table the camera interpolates. ``surface``: friction by position in the camera frame
    (see :class:`tripedal.plant.SimulatedPlant`).
    """

    def __init__(
        self,
        robot: Optional[Robot] = None,
        imperfections: Optional[Imperfections] = None,
        seed: int = 0,
        *,
        frequency: float = 1.0,
        settle: float = HOST_GAP_S,
        samples_per_second: int = 100,
        options: Optional[SolverOptions] = None,
        surface: Optional[Surface] = None,
    ) -> None:
        self.settle = check.non_negative("settle", settle, "s")
        self.samples_per_second = check.integer("samples_per_second", samples_per_second, minimum=1, maximum=100_000)
        if options is not None:
            check.instance("options", options, SolverOptions, "a tripedal.SolverOptions or None")
        if robot is not None:
            three_limbed("robot", check.instance("robot", robot, Robot, "a tripedal.Robot or None"))
        self.plant = SimulatedPlant(
            robot if robot is not None else Robot(),
            imperfections=imperfections,
            seed=seed,
            frequency=frequency,
            options=options,
            surface=surface,
            gap_s=settle,
        )
        self.robot = self.plant.robot
        self.settle = self.plant.gap_s
        self.options = options

    def command(self, state: np.ndarray, amplitudes_deg: tuple[int, int, int], duration: float) -> tuple[np.ndarray, np.ndarray]:
        """One command (see :class:`Physics`); a simulation that fails raises IntegrationError."""
        state = np.array(check.vector("state", state, 6, what="x, y, vx, vy, xi, omega [SI]"))
        amplitudes_deg = check.triple("amplitudes_deg", amplitudes_deg, "deg")  # type: ignore[assignment]
        duration = check.positive("duration", duration, "s")
        check.size_budget("duration", check.product(duration, self.samples_per_second), budget=check.ELEMENT_BUDGET / 16, what="pose samples")
        n = max(2, round(duration * self.samples_per_second) + 1)
        m = max(2, round(self.settle * self.samples_per_second) + 1)
        t_eval = np.concatenate([np.linspace(0.0, duration, n), duration + np.linspace(0.0, self.settle, m)[1:]])
        run = self.plant.simulate_command(amplitudes_deg, state, t_eval, duration=duration)
        if not run.success:
            raise IntegrationError(run)
        t, states = run.t, run.state
        still = still_gait(self.plant.gait(amplitudes_deg))
        while not _at_rest(states[-1]) and t[-1] < duration + self.settle + _MAX_EXTRA_COAST_S:
            more = simulate(
                self.robot,
                still,
                t[-1] + self.settle,
                t_eval=t[-1] + np.linspace(0.0, self.settle, m)[1:],
                t0=t[-1],
                state0=states[-1],
                options=self.options,
                surface=self.plant.surface,
            ).raise_for_status()
            t, states = np.concatenate([t, more.t]), np.concatenate([states, more.state])
        return t, states

    def _offset(self, xi: float) -> tuple[float, float]:
        ox, oy = self.robot.com_offset
        c, s = math.cos(xi), math.sin(xi)
        return c * ox - s * oy, s * ox + c * oy

    def centre(self, state: np.ndarray) -> tuple[float, float]:
        state = np.array(check.vector("state", state, 6, what="x, y, vx, vy, xi, omega [SI]"))
        dx, dy = self._offset(float(state[4]))
        return float(state[0]) - dx, float(state[1]) - dy

    def state_at_centre(self, x: float, y: float, xi: float) -> np.ndarray:
        x, y, xi = check.finite("x", x, "m"), check.finite("y", y, "m"), check.finite("xi", xi, "rad")
        dx, dy = self._offset(xi)
        return np.array([x + dx, y + dy, 0.0, 0.0, xi, 0.0])
