"""The map of a robot with failed servos: what each command the firmware can still send does.

The firmware sends amplitude-only commands (every phase 0). With a limb stuck at an angle, the
commands left are the amplitudes of the other limbs; :func:`build_impaired_map` sweeps them on a
grid (every combination of ``amplitudes_deg`` over the free limbs) and records, for each, one
command as the robot runs it (the command maps' machinery: its cycles from rest, then the limbs
still for the host's gap, :class:`~tripedal.command.CommandSpec`): the direction of its net
displacement relative to the heading at its start, its step and its turn. A gait map's
``[alpha, 30, -30]`` family needs all three limbs; this map has no family, only commands.

:meth:`ImpairedMap.coverage` says which body-frame directions the commands reach (the largest
gap between them) and how much they turn; the planner that walks with it across its gap is
:class:`tripedal.selection.ImpairedSelector`.
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping, Sequence
from concurrent.futures import Executor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Optional

import numpy as np

from .. import _validation as check
from .._files import PathLike
from ..angles import circular_mean_deg
from ..command import CommandSpec, check_stuck_limbs, stuck_gait
from ..exceptions import GaitMapBuildError, InvalidParameterError
from ..model import Gait, Robot, SolverOptions
from .io import load_fields, maps_equal, save_map
from .maps import MapSweep
from .runner import check_alphas, check_mus, cycle_measures

__all__ = ["DEFAULT_COMMAND_AMPLITUDES_DEG", "Coverage", "ImpairedMap", "build_impaired_map"]

#: The amplitudes each free limb of a three-limb robot is swept over by default [deg]: -30, -25,
#: ..., 30.
DEFAULT_COMMAND_AMPLITUDES_DEG = tuple(float(a) for a in range(-30, 31, 5))


def _default_command_amplitudes_deg(n_limbs: int) -> tuple[float, ...]:
    """The amplitudes [deg] each free limb of a robot of ``n_limbs`` limbs is swept over by
    default: :data:`DEFAULT_COMMAND_AMPLITUDES_DEG` for three limbs (169 commands with one limb
    stuck), -30, -15, ..., 30 for more (5^(N-1) commands, 625 for five limbs: a finer grid grows
    as its size to the power N - 1)."""
    if n_limbs == 3:
        return DEFAULT_COMMAND_AMPLITUDES_DEG
    return tuple(float(a) for a in range(-30, 31, 15))


#: Most commands an impaired map holds (its planner weighs every pair of them).
MAX_COMMANDS = 2000

#: A command whose step is below this fraction of the map's longest step does not count as
#: reaching its direction in :meth:`ImpairedMap.coverage` (it barely moves).
MIN_STEP_FRACTION = 0.2


@dataclass(frozen=True)
class Coverage:
    """The body-frame directions an impaired map's commands reach.

    ``directions_deg`` (n,) [deg, in [0, 360)]: the directions of the commands whose step is at
    least ``min_step_m`` [m per command], sorted; ``gap_deg`` [deg]: the largest angle between
    two neighbours on the circle, from ``gap_from_deg`` to ``gap_to_deg`` [deg] (CCW), so the
    covered arc runs from ``gap_to_deg`` CCW to ``gap_from_deg``; ``max_turn_deg`` [deg per
    cycle]: the largest absolute turn of any command (mean over the map's mus)."""

    directions_deg: np.ndarray
    min_step_m: float
    gap_deg: float
    gap_from_deg: float
    gap_to_deg: float
    max_turn_deg: float

    @property
    def covered_deg(self) -> float:
        """The width of the covered arc [deg]: 360 minus the gap."""
        return 360.0 - self.gap_deg


@dataclass(frozen=True, eq=False)
class ImpairedMap:
    """Direction, step and turn of every command of a robot with stuck limbs.

    Arrays: ``amplitudes_deg`` (n_cmd, 3) [deg], the commanded amplitudes (a stuck limb's is 0;
    it holds its angle whatever it is sent); ``mus`` (n_mu,) [-]; ``theta_deg`` (n_mu, n_cmd)
    [deg, in (-180, 180]], the direction of each command's net displacement relative to the
    heading at its start; ``step_length_m`` [m] and ``heading_change_deg`` [deg, CCW], (n_mu,
    n_cmd), its step and turn divided by its cycles (per cycle, as in a command map);
    ``nfev`` (n_mu, n_cmd): right-hand sides per run. Settings: the ``robot`` (its mu replaced by
    each of ``mus``), ``stuck_limbs`` ``{limb from 1: angle [deg]}``, ``frequency`` [Hz], the
    solver ``options`` as a dict and ``per_command``, the command's
    :class:`~tripedal.command.CommandSpec` as a dict (:attr:`command`).
    """

    amplitudes_deg: np.ndarray
    mus: np.ndarray
    theta_deg: np.ndarray
    step_length_m: np.ndarray
    heading_change_deg: np.ndarray
    nfev: np.ndarray
    robot: Robot
    stuck_limbs: dict[int, float] = field(default_factory=dict)
    frequency: float = 1.0
    options: dict[str, Any] = field(default_factory=dict)
    per_command: dict[str, Any] = field(default_factory=lambda: CommandSpec(cycles=1).as_dict())

    @property
    def command(self) -> CommandSpec:
        """The command the map is for."""
        return CommandSpec.from_dict(self.per_command)

    @property
    def n_commands(self) -> int:
        """Commands in the map (n_cmd)."""
        return int(self.amplitudes_deg.shape[0])

    def displacements_m(self) -> np.ndarray:
        """Each command's net displacement in the body frame at its start [m], shape (n_cmd, 2)
        (x towards limb 1), the mean over the map's mus of one whole command (its cycles)."""
        cycles = self.command.cycles
        rad = np.radians(self.theta_deg)
        d = np.stack([np.cos(rad), np.sin(rad)], axis=-1) * (self.step_length_m * cycles)[..., None]
        out: np.ndarray = d.mean(axis=0)
        return out

    def turns_deg(self) -> np.ndarray:
        """Each command's turn [deg, CCW] over one whole command, mean over the mus, shape (n_cmd,)."""
        out: np.ndarray = self.heading_change_deg.mean(axis=0) * self.command.cycles
        return out

    def directions_deg(self) -> np.ndarray:
        """Each command's direction [deg, in (-180, 180]] (circular mean over the mus), shape (n_cmd,)."""
        return np.asarray(circular_mean_deg(self.theta_deg, axis=0))

    def coverage(self, min_step_fraction: float = MIN_STEP_FRACTION) -> Coverage:
        """The directions the commands reach: those whose step is at least ``min_step_fraction``
        [-] of the longest (default 0.2; a command that barely moves reaches nothing), with the
        largest gap between them; see :class:`Coverage`."""
        frac = check.in_range("min_step_fraction", min_step_fraction, 0.0, 1.0, "-")
        d = self.displacements_m()
        step = np.hypot(d[:, 0], d[:, 1])
        floor = frac * float(step.max())
        keep = step >= floor
        directions = np.sort(np.mod(np.degrees(np.arctan2(d[keep, 1], d[keep, 0])), 360.0))
        gaps = np.diff(np.append(directions, directions[0] + 360.0))
        k = int(np.argmax(gaps))
        return Coverage(
            directions_deg=directions,
            min_step_m=floor,
            gap_deg=float(gaps[k]),
            gap_from_deg=float(directions[k]),
            gap_to_deg=float(np.mod(directions[k] + gaps[k], 360.0)),
            max_turn_deg=float(np.max(np.abs(self.heading_change_deg.mean(axis=0)))),
        )

    def save(self, path: PathLike) -> Path:
        """Writes the map to ``path`` (.npz: arrays plus JSON metadata, as every map file)."""
        return save_map(self, path)

    @classmethod
    def load(cls, path: PathLike) -> ImpairedMap:
        """Reads a map written by :meth:`save`; a corrupt or foreign file raises DataFileError."""
        return cls(**load_fields(cls, path))

    def equals(self, other: ImpairedMap) -> bool:
        """True if every array and setting is identical (bit for bit)."""
        return maps_equal(self, other)


def command_grid(amplitudes_deg: Any, stuck_limbs: Mapping[int, float], n_limbs: int) -> np.ndarray:
    """Every command of ``amplitudes_deg`` [deg] (n,) on each free limb (0 on a stuck one),
    shape (n_cmd, n_limbs), without the command that moves no limb."""
    grid = check_alphas("amplitudes_deg", amplitudes_deg, increasing=True)
    free = [i for i in range(n_limbs) if i + 1 not in stuck_limbs]
    check.size_budget("amplitudes_deg", float(len(grid)) ** len(free), budget=MAX_COMMANDS, what="commands (amplitudes per limb ^ free limbs)")
    rows = []
    for combo in itertools.product(grid, repeat=len(free)):
        if any(a != 0.0 for a in combo):
            row = np.zeros(n_limbs)
            row[free] = combo
            rows.append(row)
    if not rows:
        raise InvalidParameterError.of("stuck_limbs", dict(stuck_limbs), "at least one limb left free, and an amplitude other than 0")
    return np.array(rows)


def build_impaired_map(
    robot: Robot = Robot(),
    stuck_limbs: Optional[Mapping[int, float]] = None,
    mus: Optional[Sequence[float]] = None,
    *,
    amplitudes_deg: Any = None,
    per_command: Optional[CommandSpec] = None,
    frequency: float = 1.0,
    options: Optional[SolverOptions] = None,
    progress: Optional[bool] = None,
    executor: Optional[Executor] = None,
    chunk_size: Optional[int] = None,
) -> ImpairedMap:
    """Builds the map of ``robot`` with ``stuck_limbs`` (``{limb from 1: angle [deg]}``,
    default ``{2: 0.0}``; ``{}`` builds the healthy robot's command map of the same commands).

    Commands: every combination of ``amplitudes_deg`` [deg] (strictly increasing, within +-90;
    None, the default: -30, -25, ..., 30 for three limbs, -30, -15, ..., 30 for more, as a
    finer grid grows as its size to the power N - 1) on the free limbs, at ``frequency`` [Hz], phases 0 (what the
    firmware sends; 1e-3 to 1e3 Hz); each runs once from rest as ``per_command`` says (default one cycle and
    the host's 65 ms gap, the simulated plant's command) through the command maps' runner.
    ``mus`` [-]: one row per friction coefficient (the robot's mu replaced); None: one row, the
    robot's own mu. ``options``, ``progress``, ``executor``, ``chunk_size`` as for
    :func:`~tripedal.gait_map.build_gait_map` (the result is the same bit for bit whatever
    they are). Raises GaitMapBuildError if a run fails.
    """
    check.instance("robot", robot, Robot)
    n_limbs = len(robot.mu_per_limb)
    stuck = check_stuck_limbs("stuck_limbs", {2: 0.0} if stuck_limbs is None else stuck_limbs, n_limbs)
    spec = CommandSpec(cycles=1) if per_command is None else check.instance("per_command", per_command, CommandSpec, "a CommandSpec or None")
    check.in_range("frequency", frequency, 1e-3, 1e3, "Hz")  # a command from rest of a few cycles, a gap of milliseconds
    sweep = MapSweep(per_command=spec, frequency=frequency, options=options, progress=progress, executor=executor, chunk_size=chunk_size)
    grid = _default_command_amplitudes_deg(n_limbs) if amplitudes_deg is None else amplitudes_deg
    commands = command_grid(grid, stuck, n_limbs)
    if mus is None:
        mus_a = np.array([float(np.mean(robot.mu_per_limb))])
        robots = [robot]
    else:
        mus_a = check_mus(mus)
        robots = [robot.replace(mu=float(m)) for m in mus_a]
    gaits = [stuck_gait(Gait(tuple(row), frequency=sweep.frequency), stuck) for row in commands]
    states, status, nfev, _ = sweep._run([r for r in robots for _ in gaits], gaits * len(robots), "impaired map")
    shape = (len(robots), len(commands))
    if np.any(status != 0):
        bad = [(float(mus_a[i // len(commands)]), commands[i % len(commands)].tolist(), int(status[i])) for i in np.flatnonzero(status)]
        raise GaitMapBuildError(f"{len(bad)} runs failed, (mu, amplitudes_deg, status): {bad[:5]}", status.reshape(shape))
    theta, step, turn = (m[:, 0].reshape(shape) for m in cycle_measures(states))
    return ImpairedMap(
        amplitudes_deg=commands,
        mus=mus_a,
        theta_deg=theta,
        step_length_m=step / spec.cycles,
        heading_change_deg=turn / spec.cycles,
        nfev=nfev.reshape(shape),
        robot=robot,
        stuck_limbs=stuck,
        frequency=float(sweep.frequency),
        options=sweep._recorded()["options"],
        per_command=spec.as_dict(),
    )
