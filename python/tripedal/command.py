"""One command as the authors' firmware runs it: a few actuation cycles, then the limbs held
still while the body coasts to rest and the host decides the next command.

The firmware runs each command for its ``NUMCYCLES`` (2) cycles of ``a_i sin(2 pi f t)`` and then
holds the servos at ``phi = 0`` (plus each servo's zero offset) until the next command arrives.
``phi = 0`` is where the limbs move fastest, so the body leaves the last cycle at about 15 cm/s
and slides to rest on its feet: in 18 ms at mu 0.85 and 53 ms at mu 0.33 (1.3 to 4.5 mm), on
the paper's robot at the converged friction law. The host's gap on the hardware path (ready line
to the next command, its final camera frames included) is 65 ms (``benches/hardware_loop.py``),
longer than that, so every command starts with the body at rest.

:class:`CommandSpec` says how a command runs; :func:`simulate_commands` simulates one command or
a batch of them, and is the one model of a command behind the simulated plant, the virtual
robot, the command maps and the model-predictive follower. A gap of 0 is the continuous plant:
the next command starts where the last cycle left the body, velocities and all.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Optional, Union

import numpy as np

from . import _validation as check
from .exceptions import InvalidParameterError
from .model import Gait, Robot, SolverOptions, Wind, simulate_batch
from .surface import Surface

__all__ = ["HOST_GAP_S", "SERVO_REACH_DEG", "CommandRun", "CommandSpec", "check_stuck_limbs", "simulate_commands", "still_gait", "stuck_gait"]

#: The servo's reach [deg]: a limb's angle stays within +-90 deg of its radial direction.
SERVO_REACH_DEG = 90.0

#: The host's gap on the hardware path [s]: the board's ready line to the next command sent
#: (median 65 ms, of which two camera ``frame_gap``\ s of 0.05 s dominate; README, "Measured").
HOST_GAP_S = 0.065


@dataclass(frozen=True)
class CommandSpec:
    """How the robot runs one command: ``cycles`` actuation cycles (the firmware's
    ``NUMCYCLES``, default 2), then the limbs held still at their zero for ``gap_s`` [s]
    (default :data:`HOST_GAP_S`, 0.065) while the body coasts and the host decides; the next
    command starts after the gap. ``gap_s = 0`` runs the commands back to back (continuous)."""

    cycles: int = 2
    gap_s: float = HOST_GAP_S

    def __post_init__(self) -> None:
        object.__setattr__(self, "cycles", check.integer("cycles", self.cycles, minimum=1, maximum=1000, unit="cycles"))
        object.__setattr__(self, "gap_s", check.gap("gap_s", self.gap_s))

    def duration(self, frequency: float) -> float:
        """How long the limbs move [s] at ``frequency`` [Hz]: ``cycles / frequency``."""
        return self.cycles / check.positive("frequency", frequency, "Hz")

    def as_dict(self) -> dict[str, Any]:
        """The spec as stored in a map file's metadata."""
        return {"cycles": self.cycles, "gap_s": self.gap_s}

    @classmethod
    def from_dict(cls, values: Any) -> CommandSpec:
        """The spec from :meth:`as_dict`'s form; anything else raises InvalidParameterError."""
        if not isinstance(values, dict) or set(values) != {"cycles", "gap_s"}:
            raise InvalidParameterError.of("per_command", values, "a dict with the keys cycles and gap_s")
        return cls(cycles=values["cycles"], gap_s=values["gap_s"])


@dataclass(frozen=True)
class CommandRun:
    """One simulated command. ``t`` [s], shape (n,), the asked output times from the command's
    start; ``state`` (n, 6), the centre of mass's state there (x, y, vx, vy, xi, omega; SI);
    ``cycles_end`` (6,): the state as the limbs stop; ``end`` (6,): the state after the gap,
    where the next command starts (both NaN if the run failed before them); ``status`` (0
    success, otherwise the failing phase's, see :class:`~tripedal.Trajectory`), ``message``
    and ``nfev`` (right-hand sides of both phases)."""

    t: np.ndarray
    state: np.ndarray
    cycles_end: np.ndarray
    end: np.ndarray
    status: int
    message: str
    nfev: int
    success: bool


def still_gait(gait: Gait) -> Gait:
    """The limbs of ``gait`` held still at their zero: each at its ``offsets_deg`` [deg]."""
    check.instance("gait", gait, Gait, "a tripedal.Gait")
    return Gait((0.0,) * gait.n_limbs, frequency=gait.frequency, offsets_deg=gait.offsets_deg)


def check_stuck_limbs(name: str, stuck_limbs: Any, n_limbs: Optional[int] = None) -> dict[int, float]:
    """Stuck limbs as ``{limb: angle_deg}``: limb numbers from 1 (up to ``n_limbs`` if given),
    each holding a finite angle [deg] within the servo's reach (+-90 deg); sorted by limb.
    Anything else raises InvalidParameterError naming ``name``."""
    allowed = "a dict {limb number from 1: the angle it holds [deg], finite, within +-90 deg}"
    check.text("name", name)
    if n_limbs is not None:
        n_limbs = check.integer("n_limbs", n_limbs, minimum=1, maximum=1000)
    if not isinstance(stuck_limbs, Mapping):
        raise InvalidParameterError.of(name, stuck_limbs, allowed)
    check.size_budget(name, len(stuck_limbs), budget=1000, what="stuck limbs")
    out: dict[int, float] = {}
    for limb, angle in stuck_limbs.items():
        k = check.integer(f"{name} limb", limb, minimum=1, maximum=n_limbs, unit="limb number")
        out[k] = check.in_range(f"{name}[{k}]", angle, -SERVO_REACH_DEG, SERVO_REACH_DEG, "deg")
    return dict(sorted(out.items()))


def stuck_gait(gait: Gait, stuck_limbs: Mapping[int, float]) -> Gait:
    """``gait`` with each limb of ``stuck_limbs`` (``{limb from 1: angle [deg]}``) held at its
    angle whatever it is commanded: amplitude 0, phase 0, offset the angle, no harmonics; the
    other limbs as they were. Without stuck limbs, ``gait`` itself."""
    check.instance("gait", gait, Gait, "a tripedal.Gait")
    stuck = check_stuck_limbs("stuck_limbs", stuck_limbs, len(gait.amplitudes_deg))
    if not stuck:
        return gait

    def held(values: Sequence[float], stuck_value: Callable[[int], float]) -> tuple[float, ...]:
        return tuple(stuck_value(i + 1) if i + 1 in stuck else float(v) for i, v in enumerate(values))

    return gait.replace(
        amplitudes_deg=held(gait.amplitudes_deg, lambda _: 0.0),
        phases_deg=held(gait.phases_deg, lambda _: 0.0),
        offsets_deg=held(gait.offsets_deg, lambda limb: stuck[limb]),
        harmonics=tuple(h for h in gait.harmonics if h[0] not in stuck),
    )


def _each(value: Any, n: int) -> list[Any]:
    """``value`` as one entry per run (a list or tuple is already one per run)."""
    return list(value) if isinstance(value, (list, tuple)) else [value] * n


def simulate_commands(
    robots: Union[Robot, Sequence[Robot]],
    gaits: Union[Gait, Sequence[Gait]],
    duration: float,
    gap_s: float,
    *,
    t_eval: Any = None,
    state0: Any = None,
    wind: Union[Wind, Sequence[Optional[Wind]], None] = None,
    options: Optional[SolverOptions] = None,
    surface: Union[Surface, Sequence[Optional[Surface]], None] = None,
) -> list[CommandRun]:
    """Simulates commands (a batch, in parallel in Rust): each ``gait`` for ``duration`` [s]
    (its limbs move), then its limbs still at their offsets for ``gap_s`` [s] (>= 0), from
    ``state0`` ((6,) or (n, 6), default at rest at the origin).

    ``t_eval`` [s], shape (m,): non-decreasing output times within ``[0, duration + gap_s]``
    for every run (None: only the ``cycles_end`` and ``end`` states). ``wind`` (one, or one per
    run) acts over the whole command, its gust table in the command's own time (0 at its start);
    ``robots``, ``gaits``, ``surface`` and ``options`` as in :func:`~tripedal.simulate_batch`.
    """
    t_end = check.positive("duration", duration, "s")
    gap = check.gap("gap_s", gap_s)
    times = np.zeros(0) if t_eval is None else check.array_1d("t_eval", t_eval, "s", min_size=0)
    if times.size and (np.any(np.diff(times) < 0.0) or times[0] < 0.0 or times[-1] > t_end + gap):
        raise InvalidParameterError.of("t_eval", t_eval, f"non-decreasing times within [0, {t_end + gap:g}] [s] (the command and its gap)")
    moving_t, still_t = times[times <= t_end], times[times > t_end]
    first = simulate_batch(robots, gaits, t_end, t_eval=np.append(moving_t, t_end), state0=state0, wind=wind, options=options, surface=surface)
    n = len(first)
    nan = np.full(6, np.nan)
    runs: list[Optional[CommandRun]] = [None] * n
    follow = []
    for k, tr in enumerate(first):
        rows = tr.state[:-1] if tr.success else tr.state[: len(moving_t)]
        if not tr.success:
            runs[k] = CommandRun(moving_t[: len(rows)], rows, nan, nan, tr.status, tr.message, tr.nfev, False)
        elif gap == 0.0:
            runs[k] = CommandRun(moving_t, rows, tr.state[-1], tr.state[-1], tr.status, tr.message, tr.nfev, True)
        else:
            follow.append(k)
    if follow:
        each_robot, each_gait = _each(robots, n), _each(gaits, n)
        each_wind, each_surface = _each(wind, n), _each(surface, n)
        stills: dict[tuple[float, tuple[float, ...]], Gait] = {}  # most commands share their limbs' zero
        for k in follow:
            g = each_gait[k]
            stills.setdefault((g.frequency, g.offsets_deg), still_gait(g))
        second = simulate_batch(
            [each_robot[k] for k in follow],
            [stills[each_gait[k].frequency, each_gait[k].offsets_deg] for k in follow],
            t_end + gap,
            t_eval=np.append(still_t, t_end + gap),
            state0=np.array([first[k].state[-1] for k in follow]),
            wind=[each_wind[k] for k in follow],
            options=options,
            surface=[each_surface[k] for k in follow],
            t0=t_end,
        )
        for k, tr in zip(follow, second):
            moved = first[k]
            done = tr.state[:-1] if tr.success else tr.state[: len(still_t)]
            t = np.concatenate([moving_t, still_t[: len(done)]])
            state = np.concatenate([moved.state[:-1], done])
            end = tr.state[-1] if tr.success else nan
            runs[k] = CommandRun(t, state, moved.state[-1], end, tr.status, tr.message, moved.nfev + tr.nfev, tr.success)
    out = [r for r in runs if r is not None]
    assert len(out) == n
    return out
