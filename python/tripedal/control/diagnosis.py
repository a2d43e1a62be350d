"""Noticing a failed servo from the motion: :class:`FaultDetector` and its :class:`FaultSettings`.

Every command of the stopping plant starts from rest, so the model predicts what it does: the
nominal robot simulated for that command from rest (:func:`tripedal.command.simulate_commands`)
moves by a body-frame displacement, and so does the same robot with one limb stuck at an angle.
After each command the detector compares the camera's displacement (from the pose the command
was decided on to the next one, in the body frame at its start) with the prediction of the
healthy robot and of every hypothesis "limb k stuck at angle a" on a grid.

The test, over the last ``window`` commands, with residuals ``r`` normalised by the healthy
robot's measured spread ``sigma`` per component (the simulated plant's default imperfections
against the nominal model: 4-5 mm rms whatever the step, up to 7.4 mm on one seed of 20):

* ``S_0 = sum |r_healthy|^2 / sigma^2`` is chi-square with ``2 window`` degrees of freedom if
  the robot is healthy (two components per command); the healthy robot is rejected when
  ``S_0`` exceeds its ``1 - alpha`` quantile;
* and a stuck limb must explain the motion: the generalised likelihood ratio ``S_0 - min_h S_h``
  over the hypotheses must exceed ``min_log_ratio`` (the same residual scale), so that a
  mismatch no stuck limb explains (a gust, a camera jump) raises no alarm.

Both must hold. Commands that barely use the stuck limb predict nearly the same motion under
both, so they add nothing to either statistic; the window fills with the commands that do.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Optional

import numpy as np

from .. import _validation as check
from ..command import CommandSpec, simulate_commands, stuck_gait
from ..exceptions import InvalidParameterError
from ..gait_map.impaired import _default_command_amplitudes_deg
from ..model import Gait, Robot, SolverOptions
from ..plant import CameraSample

__all__ = ["Diagnosis", "FaultDetector", "FaultSettings"]


def _chi2_quantile(dof: int, alpha: float) -> float:
    """The ``1 - alpha`` quantile of chi-square with an even ``dof``: its survival function is
    ``exp(-x/2) sum_{k < dof/2} (x/2)^k / k!``, inverted by bisection."""

    def survival(x: float) -> float:
        h = x / 2.0
        return math.exp(-h) * sum(h**k / math.factorial(k) for k in range(dof // 2))

    lo, hi = 0.0, 10.0 * dof + 100.0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if survival(mid) > alpha else (lo, mid)
    return 0.5 * (lo + hi)


@dataclass(frozen=True)
class FaultSettings:
    """What a controller knows of the robot to plan around a failed servo or to notice one.

    ``robot``: the nominal robot (default the paper's); ``per_command``: the command the plant
    runs (default one cycle, then the host's 65 ms gap: the simulated plant's); ``frequency``
    [Hz] (default 1; 1e-3 to 1e3); ``amplitudes_deg`` [deg]: the grid of each free limb's amplitude an
    impaired map is built on (None, the default: :func:`~tripedal.gait_map.build_impaired_map`'s
    for the robot's limb count, -30, -25, ..., 30 for three limbs and -30, -15, ..., 30 for more;
    the grid in use is :attr:`command_grid_deg`); ``options``: the solver's (None: ``SolverOptions()``).

    Detection: ``window`` commands (default 4) per test; ``alpha`` [-], the chi-square test's
    false-alarm probability per test (default 1e-4); ``min_log_ratio`` [-], the least
    likelihood ratio ``S_0 - min_h S_h`` of a stuck limb over the healthy robot (default 30);
    ``sigma_m`` [m]: the healthy robot's residual per displacement component against the
    nominal model (default 0.005, measured on the simulated plant's default imperfections:
    4-5 mm rms over 20 seeds); ``angles_deg`` [deg]: the stuck angles tried
    (default -30, -20, ..., 30), refined by ``refine_deg`` [deg] steps (default 2.5) either side
    of the best once the alarm is raised; ``identify_window`` commands (default 12) over which a
    diagnosis is revised after the alarm, when another hypothesis beats it by
    ``revise_log_ratio`` [-] (default 10: a fault is known by then, this only tells faults apart).
    """

    robot: Robot = field(default_factory=Robot)
    per_command: CommandSpec = field(default_factory=lambda: CommandSpec(cycles=1))
    frequency: float = 1.0
    amplitudes_deg: Optional[tuple[float, ...]] = None
    options: Optional[SolverOptions] = None
    window: int = 4
    alpha: float = 1e-4
    min_log_ratio: float = 30.0
    sigma_m: float = 0.005
    angles_deg: tuple[float, ...] = tuple(float(a) for a in range(-30, 31, 10))
    refine_deg: float = 2.5
    identify_window: int = 12
    revise_log_ratio: float = 10.0

    def __post_init__(self) -> None:
        check.instance("robot", self.robot, Robot)
        check.instance("per_command", self.per_command, CommandSpec, "a tripedal.command.CommandSpec")
        object.__setattr__(self, "frequency", check.in_range("frequency", self.frequency, 1e-3, 1e3, "Hz"))
        if self.amplitudes_deg is not None:
            grid = check.array_1d("amplitudes_deg", self.amplitudes_deg, "deg", min_size=2)
            if np.any(np.abs(grid) > 90.0) or np.any(np.diff(grid) <= 0.0):
                raise InvalidParameterError.of("amplitudes_deg", self.amplitudes_deg, "strictly increasing amplitudes within +-90 deg, or None")
            object.__setattr__(self, "amplitudes_deg", tuple(float(a) for a in grid))
        if self.options is not None:
            check.instance("options", self.options, SolverOptions, "a tripedal.SolverOptions or None")
        object.__setattr__(self, "window", check.integer("window", self.window, minimum=1, maximum=100, unit="commands"))
        object.__setattr__(self, "alpha", check.in_range("alpha", self.alpha, 1e-12, 0.5, "-"))
        object.__setattr__(self, "min_log_ratio", check.non_negative("min_log_ratio", self.min_log_ratio, "-"))
        object.__setattr__(self, "sigma_m", check.positive("sigma_m", self.sigma_m, "m"))
        angles = check.array_1d("angles_deg", self.angles_deg, "deg", min_size=1)
        if np.any(np.abs(angles) > 90.0):
            raise InvalidParameterError.of("angles_deg", self.angles_deg, "angles within the servo's +-90 deg")
        object.__setattr__(self, "angles_deg", tuple(float(a) for a in angles))
        object.__setattr__(self, "refine_deg", check.non_negative("refine_deg", self.refine_deg, "deg"))
        object.__setattr__(self, "revise_log_ratio", check.non_negative("revise_log_ratio", self.revise_log_ratio, "-"))
        object.__setattr__(self, "identify_window", check.integer("identify_window", self.identify_window, minimum=1, maximum=1000, unit="commands"))

    @property
    def command_grid_deg(self) -> tuple[float, ...]:
        """The amplitudes [deg] of each free limb an impaired map is built on: ``amplitudes_deg``,
        or its default for the robot's limb count."""
        if self.amplitudes_deg is not None:
            return self.amplitudes_deg
        return _default_command_amplitudes_deg(self.robot.n_limbs)

    @property
    def n_limbs(self) -> int:
        """The robot's limbs."""
        return len(self.robot.mu_per_limb)


@dataclass(frozen=True)
class Diagnosis:
    """A noticed fault: ``limb`` (from 1) stuck at ``angle_deg`` [deg], noticed after
    ``command`` commands (the observation count, the first command 1); ``chi2`` the healthy
    statistic ``S_0`` against its ``threshold``, ``log_ratio`` = ``S_0 - S_h`` of the best
    hypothesis."""

    limb: int
    angle_deg: float
    command: int
    chi2: float
    threshold: float
    log_ratio: float


class FaultDetector:
    """Tests, after every command, whether the robot still moves as the healthy model says, or
    as one with a limb stuck (see the module's description); ``settings`` a
    :class:`FaultSettings`. :meth:`observe` each executed command; :attr:`diagnosis` is None
    until the alarm, then the fault found. After the alarm it keeps weighing the hypotheses over
    the last ``identify_window`` commands, and revises the diagnosis when another limb or angle
    explains them better by ``revise_log_ratio`` (two stuck limbs can move a robot alike over a
    few commands; the planner's commands, which lean on the limbs believed free, soon tell
    them apart). ``diagnoses``: every diagnosis in order; ``statistics``: the (S_0, log ratio)
    of every test before the alarm."""

    def __init__(self, settings: Optional[FaultSettings] = None) -> None:
        self.settings = FaultSettings() if settings is None else check.instance("settings", settings, FaultSettings, "a FaultSettings or None")
        s = self.settings
        self._hypotheses = [(k, a) for k in range(1, s.n_limbs + 1) for a in s.angles_deg]
        self.threshold = _chi2_quantile(2 * s.window, s.alpha)
        self.clear()

    def clear(self) -> None:
        """Forgets the observations and any diagnosis (a new run)."""
        n = max(self.settings.window, self.settings.identify_window)
        self._window: deque[tuple[tuple[float, ...], np.ndarray]] = deque(maxlen=n)
        self._scores: deque[np.ndarray] = deque(maxlen=n)
        self.diagnosis: Optional[Diagnosis] = None
        self.diagnoses: list[Diagnosis] = []
        self.statistics: list[tuple[float, float]] = []
        self._count = 0
        self._believed = -1  # index of the diagnosed hypothesis on the grid

    def _predict(self, amplitudes_deg: Sequence[float], hypotheses: Sequence[Optional[tuple[int, float]]]) -> np.ndarray:
        """Body-frame displacements [m], shape (n_hypotheses, 2), of one command from rest on
        the nominal robot, healthy (None) or with a limb stuck."""
        s = self.settings
        gait = Gait(tuple(float(a) for a in amplitudes_deg), frequency=s.frequency)
        gaits = [gait if h is None else stuck_gait(gait, {h[0]: h[1]}) for h in hypotheses]
        runs = simulate_commands(s.robot, gaits, s.per_command.duration(s.frequency), s.per_command.gap_s, options=s.options)
        # From rest at the origin with heading 0: the end position is the body-frame displacement.
        return np.array([r.end[:2] if r.success else (np.nan, np.nan) for r in runs])

    def observe(self, amplitudes_deg: Sequence[float], start: CameraSample, end: CameraSample) -> Optional[Diagnosis]:
        """Records one executed command ``amplitudes_deg`` [deg] from the camera poses at its
        ``start`` and ``end`` (both at rest) and tests; returns the diagnosis once there is one."""
        amplitudes = check.vector("amplitudes_deg", amplitudes_deg, self.settings.n_limbs, "deg")
        check.instance("start", start, CameraSample, "a tripedal.CameraSample")
        check.instance("end", end, CameraSample, "a tripedal.CameraSample")
        self._count += 1
        c, s_ = math.cos(start.xi), math.sin(start.xi)
        dx, dy = end.x - start.x, end.y - start.y
        seen = np.array([c * dx + s_ * dy, -s_ * dx + c * dy])
        predicted = self._predict(amplitudes, [None, *self._hypotheses])
        self._window.append((amplitudes, seen))
        self._scores.append(self._score(seen, predicted))
        return self._test() if self.diagnosis is None else self._revise()

    def _score(self, seen: np.ndarray, predicted: np.ndarray) -> np.ndarray:
        """Each hypothesis's |r|^2 / sigma^2 for one command (healthy first); NaN predictions
        (a hypothesis the model cannot run) score infinity."""
        r2 = np.sum((seen[None, :] - predicted) ** 2, axis=1) / self.settings.sigma_m**2
        return np.where(np.isfinite(r2), r2, np.inf)

    def _test(self) -> Optional[Diagnosis]:
        s = self.settings
        if len(self._scores) < s.window:
            return None
        total = np.sum(np.array(self._scores)[-s.window :], axis=0)
        s0 = float(total[0])
        best = int(np.argmin(total[1:]))
        ratio = s0 - float(total[1 + best])
        self.statistics.append((s0, ratio))
        if s0 > self.threshold and ratio > s.min_log_ratio:
            self._diagnose(best, s0, ratio, s.window)
        return self.diagnosis

    def _revise(self) -> Optional[Diagnosis]:
        s = self.settings
        n = min(len(self._scores), s.identify_window)
        total = np.sum(np.array(self._scores)[-n:], axis=0)
        best = int(np.argmin(total[1:]))
        ratio = float(total[1 + self._believed] - total[1 + best])
        if best != self._believed and ratio > s.revise_log_ratio:
            self._diagnose(best, float(total[0]), ratio, n)
        return self.diagnosis

    def _diagnose(self, best: int, s0: float, ratio: float, n: int) -> None:
        limb, angle = self._hypotheses[best]
        self._believed = best
        self.diagnosis = Diagnosis(limb, self._refine(limb, angle, n), self._count, s0, self.threshold, ratio)
        self.diagnoses.append(self.diagnosis)

    def _refine(self, limb: int, angle: float, n: int) -> float:
        """The stuck angle [deg] nearest the last ``n`` commands' motion among ``angle`` and its
        neighbours ``refine_deg`` and twice that either side (within the servo's reach)."""
        s = self.settings
        if s.refine_deg == 0.0:
            return angle
        candidates = [a for a in (angle + k * s.refine_deg for k in (-2, -1, 0, 1, 2)) if abs(a) <= 90.0]
        totals = np.zeros(len(candidates))
        for amplitudes, seen in list(self._window)[-n:]:
            predicted = self._predict(amplitudes, [None] + [(limb, a) for a in candidates])
            totals += self._score(seen, predicted)[1:]
        return float(candidates[int(np.argmin(totals))])
