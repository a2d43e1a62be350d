"""A model-predictive, time-aware path follower: every command, it simulates each candidate
gait on its nominal model and runs the cheapest (:class:`ModelPredictiveController`, with
:class:`MPCSettings`); what the model gets wrong it learns in :mod:`~tripedal.control.estimator`.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any, Optional

import numpy as np

from .. import _validation as check
from ..angles import _wrap_deg, signed_deg
from ..command import HOST_GAP_S, CommandRun, simulate_commands
from ..exceptions import InvalidParameterError, PlantError
from ..gaits import Amplitudes
from ..model import Gait, Robot, SolverOptions, Wind
from ..paths import _line_error
from ..plant import CameraSample
from ..selection import Selector
from ..surface import Surface, check_robot_on
from .base import ControlStep, _check_select, _register, _Selecting, default_selector
from .estimator import _GAIN_STEP, _MAX_GAIN_ERROR, _wind_for_force, _WindGainEstimate

__all__ = ["MPCSettings", "ModelPredictiveController"]

#: The candidates of one decision: directions [deg], commanded amplitudes [deg], the gaits to predict.
_Candidates = tuple[list[float], list[Amplitudes], list[Gait]]


@dataclass(frozen=True)
class MPCSettings:
    """Settings of the model-predictive, time-aware path follower
    (:class:`ModelPredictiveController`).

    Candidates: the gait selection ``select`` (default None:
    :func:`~tripedal.control.default_selector`) asked for every direction on a
    ``direction_step_deg`` [deg] grid (default 15: 24 gaits, four per Table II zone); within
    ``short_step_within_m`` [m] (default 0.04) of the target also each of them with all three
    amplitudes scaled by every factor of ``step_scales`` [-] (default (0.5, 0.25)): shorter
    steps for the last centimetres.

    Cost of a candidate [m], from ``samples_per_command`` (default 4) predicted poses evenly
    spaced over the command's cycles (and one more at the end of its gap, if it has one):
    ``mean |e_k| + time_weight * r``, where ``e_k`` [m] is each pose's signed distance to the
    current segment's line (what Delta sums) and ``r`` [m] the distance still to go at the end,
    ``max(0, |target - p_end| - reach_radius_m)``, or 0 if a predicted pose comes within
    ``reach_radius_m`` [m] (default 0.012, inside the loop's 1.5 cm so that a small prediction
    error still reaches). ``time_weight`` [-] >= 0 (default 2) trades Delta against completion
    time: 0 only holds the line, a large weight drives straight at the target. ``horizon`` 1
    (default) or 2 [commands]: with 2, each of the ``horizon_candidates`` (default 4) cheapest
    first commands that does not reach the target is followed by every full step (the unscaled
    candidates) from its predicted end state, and costs ``mean |e|`` of its own poses plus the
    best second command's cost (one more batch; the other candidates drop out).

    Each prediction is one command on the nominal ``robot`` (default the paper's; never the
    plant's own): the loop's command period, then the limbs still for ``gap_s`` [s] (default
    :data:`~tripedal.command.HOST_GAP_S`, as the firmware and the simulated plant run a
    command; ``gap_s = 0`` predicts the continuous plant, each command starting with the
    velocities the previous one ended with), at gait ``frequency`` [Hz] (default 1), with the
    solver settings ``options`` (default rtol 1e-6: in wind a looser tolerance takes more steps,
    not fewer, through the feet's stick-slip, and a 72-gait batch ran 2 to 3 times slower at
    1e-5). ``surface``: the table the predictions run on (a :class:`~tripedal.Surface` known to
    the controller, e.g. painted from a photograph of the table; None, the default: the nominal
    ``robot``'s own mu everywhere). Across a boundary between two materials most gaits stall
    (docs/surface.md); predicting on the table lets the controller pick one that crosses.

    Wind estimate (``estimate_wind``, default True): a constant world-frame force ``F`` [N],
    shape (2,), by recursive least squares (:mod:`~tripedal.control.estimator`) with
    exponential forgetting ``forgetting`` in (0, 1] (default 0.95: a memory of about 1 / (1 -
    0.95) = 20 commands, which averages out the measured flow's turbulence, uncorrelated from
    one 1 s command to the next, and still follows its gradient across the table). After each
    decision two more runs of the chosen gait, with the force perturbed by ``force_step_n`` [N]
    (default 0.02) along x and y, give the Jacobian ``J`` (2 x 2) [m/N] of the end position
    with respect to ``F``; the residual's sd is ``residual_sd_m`` [m] (default 0.002: camera
    noise plus what the nominal model gets wrong) and ``|F|`` is bounded by ``max_force_n`` [N]
    (default 1).

    Gain estimate (``estimate_gains``, default False): each limb's amplitude gain error ``g``
    [-], shape (N,) (the servos run ``(1 + g) a`` for a commanded ``a``), joins the same
    least-squares estimate, with prior sd ``gain_prior_sd`` [-] (default 0.1), each bounded to
    +-0.5; three more runs of the chosen command, each with one gain error raised by 0.02, give
    its columns of ``J`` [m]. Every prediction then runs the corrected amplitudes; the command
    sent is the uncorrected one. On a plant whose only imperfection is its gains it converges to
    them; on the full simulated plant it also absorbs the other imperfections, and it did not
    improve the reproduction consistently (docs/control.md), so it is off by default.
    """

    time_weight: float = 2.0
    direction_step_deg: float = 15.0
    step_scales: tuple[float, ...] = (0.5, 0.25)
    short_step_within_m: float = 0.04
    reach_radius_m: float = 0.012
    samples_per_command: int = 4
    gap_s: float = HOST_GAP_S
    horizon: int = 1
    horizon_candidates: int = 4
    estimate_wind: bool = True
    estimate_gains: bool = False
    gain_prior_sd: float = 0.1
    forgetting: float = 0.95
    force_step_n: float = 0.02
    residual_sd_m: float = 0.002
    max_force_n: float = 1.0
    robot: Robot = field(default_factory=Robot)
    surface: Optional[Surface] = None
    frequency: float = 1.0
    options: SolverOptions = field(default_factory=lambda: SolverOptions(rtol=1e-6))
    select: Optional[Selector] = None

    def __post_init__(self) -> None:
        def store(name: str, value: object) -> None:
            object.__setattr__(self, name, value)

        store("time_weight", check.non_negative("time_weight", self.time_weight, "-"))
        store("direction_step_deg", check.in_range("direction_step_deg", self.direction_step_deg, 1.0, 120.0, "deg"))
        scales = self.step_scales if isinstance(self.step_scales, (tuple, list)) else None
        if scales is None or not all(check._is_number(v) and 0.0 < v < 1.0 for v in scales):
            raise InvalidParameterError.of("step_scales", self.step_scales, "a tuple of factors in (0, 1) [-], possibly empty")
        store("step_scales", tuple(float(v) for v in scales))
        store("short_step_within_m", check.non_negative("short_step_within_m", self.short_step_within_m, "m"))
        store("reach_radius_m", check.positive("reach_radius_m", self.reach_radius_m, "m"))
        store("samples_per_command", check.integer("samples_per_command", self.samples_per_command, minimum=1, maximum=1000))
        store("gap_s", check.gap("gap_s", self.gap_s))
        store("horizon", check.integer("horizon", self.horizon, minimum=1, maximum=2, unit="commands"))
        store("horizon_candidates", check.integer("horizon_candidates", self.horizon_candidates, minimum=1, maximum=100))
        for name in ("estimate_wind", "estimate_gains"):
            store(name, check.flag(name, getattr(self, name)))
        store("gain_prior_sd", check.in_range("gain_prior_sd", self.gain_prior_sd, 1e-6, _MAX_GAIN_ERROR, "-"))
        store("forgetting", check.in_range("forgetting", self.forgetting, 1e-3, 1.0, "-"))
        store("force_step_n", check.positive("force_step_n", self.force_step_n, "N"))
        store("max_force_n", check.positive("max_force_n", self.max_force_n, "N"))
        store("residual_sd_m", check.positive("residual_sd_m", self.residual_sd_m, "m"))
        check.instance("robot", self.robot, Robot, "a tripedal.Robot")
        if self.surface is not None:
            check_robot_on(self.robot, self.surface)
        store("frequency", check.positive("frequency", self.frequency, "Hz"))
        check.instance("options", self.options, SolverOptions, "a tripedal.SolverOptions")
        _check_select(self.select)


class ModelPredictiveController(_Selecting):
    """A model-predictive, time-aware path follower (stateful: it holds its wind estimate),
    with ``settings`` (default :class:`MPCSettings`).

    Once per command, from the measured pose, it simulates one command of every candidate gait
    on the nominal robot in one batch (:func:`~tripedal.command.simulate_commands`), under a
    uniform wind equivalent to its own force estimate, and runs the cheapest. The gait selection
    is asked for each direction once, at the first decision after :meth:`reset`, and its gaits
    are reused (it is a function of the direction alone). The initial velocities of a prediction
    are the end velocities the previous one predicted (the camera measures only the pose; after
    a gap they are those of a body at rest). ``decision_times_s`` holds each decision's wall
    time [s] since the last :meth:`reset`. A decision raises PlantError if no prediction ran.
    """

    def __init__(self, settings: Optional[MPCSettings] = None) -> None:
        self.settings = MPCSettings() if settings is None else check.instance("settings", settings, MPCSettings, "an MPCSettings or None")
        s = self.settings
        super().__init__(default_selector() if s.select is None else s.select)
        self._estimate = _WindGainEstimate(
            s.estimate_wind, s.estimate_gains, s.gain_prior_sd, s.forgetting, s.residual_sd_m, s.max_force_n, s.robot.n_limbs
        )
        self.reset()

    @property
    def wind_force_n(self) -> tuple[float, float]:
        """The current estimate of the constant wind force [N], world frame, shape (2,)."""
        force = self._estimate.force
        return float(force[0]), float(force[1])

    @property
    def gain_errors(self) -> tuple[float, ...]:
        """The current estimate of each limb's amplitude gain error ``g`` [-], shape (N,), N the
        robot's limbs: the servos run ``(1 + g) a`` for a commanded ``a`` (zeros unless
        ``estimate_gains``)."""
        return tuple(float(g) for g in self._estimate.gains)

    def reset(self) -> None:
        """Forgets the estimates, the carried velocities and the decision times."""
        self._estimate.reset()
        self._velocity = np.zeros(3)
        self._candidate_lists: Optional[dict[bool, _Candidates]] = None
        self.decision_times_s: list[float] = []

    def _observe(self, pose: CameraSample) -> None:
        self._estimate.observe(np.array([pose.x, pose.y]))

    def _gait(self, amplitudes_deg: Amplitudes, gains: Optional[np.ndarray] = None) -> Gait:
        """The gait the servos are predicted to run for commanded ``amplitudes_deg`` [deg] with
        gain errors ``gains`` [-], shape (N,) (default the current estimate)."""
        g = self._estimate.gains if gains is None else gains
        return Gait(tuple(a * (1.0 + gk) for a, gk in zip(amplitudes_deg, g)), frequency=self.settings.frequency)

    def _decide(self, pose: CameraSample, line_start: tuple[float, float], target: tuple[float, float], segment: int, period: float) -> ControlStep:
        started = time.perf_counter()
        s = self.settings
        tx, ty = target
        theta_d = _wrap_deg(math.degrees(math.atan2(ty - pose.y, tx - pose.x)) - math.degrees(pose.xi))
        e = _line_error((pose.x, pose.y), line_start, target)
        thetas, amplitudes, gaits = self._candidates(math.hypot(tx - pose.x, ty - pose.y) < s.short_step_within_m)
        n = s.samples_per_command
        t_eval = np.arange(1, n + 1) * (period / n)
        if s.gap_s > 0.0:
            t_eval = np.append(t_eval, period + s.gap_s)
        state0 = np.array([pose.x, pose.y, self._velocity[0], self._velocity[1], pose.xi, self._velocity[2]])
        wind = _wind_for_force(self._estimate.force) if s.estimate_wind else None
        runs = self._predict(gaits, period, t_eval, state0, wind)
        track, remaining = self._terms(runs, line_start, target)
        costs = self._cost(track, remaining)
        if s.horizon == 2:
            costs = self._second_command(costs, track, remaining, runs, period, t_eval, wind, line_start, target)
        best = int(np.argmin(costs))
        if not math.isfinite(costs[best]):
            raise PlantError(f"no prediction of the next command succeeded ({runs[best].message})")
        end = runs[best].end
        self._velocity = np.array([end[2], end[3], end[5]])
        if s.estimate_wind or s.estimate_gains:
            self._estimate.expect(end[0:2].copy(), self._jacobian(amplitudes[best], period, state0, end[0:2]))
        correction = signed_deg(thetas[best] - theta_d)
        self.decision_times_s.append(time.perf_counter() - started)
        return ControlStep(theta_d, e, 0.0, correction, thetas[best], amplitudes[best])

    def _candidates(self, near: bool) -> _Candidates:
        """The candidates' directions [deg], commanded amplitudes [deg] and the gaits to predict:
        the full steps, or (``near`` the target) each full step followed by its scaled ones. The
        commanded ones are built from the gait selection at the first decision after
        :meth:`reset` and reused: the grid is the same at every decision. With
        ``estimate_gains`` the predicted gaits carry the current gain errors."""
        s = self.settings
        if self._candidate_lists is None:
            lists: dict[bool, _Candidates] = {False: ([], [], []), True: ([], [], [])}
            for theta in np.arange(0.0, 360.0, s.direction_step_deg):
                a = self._amplitudes(float(theta))
                for with_short, scales in ((False, (1.0,)), (True, (1.0, *s.step_scales))):
                    for k in scales:
                        scaled = tuple(k * v for v in a)
                        lists[with_short][0].append(float(theta))
                        lists[with_short][1].append(scaled)
                        lists[with_short][2].append(Gait(scaled, frequency=s.frequency))
            self._candidate_lists = lists
        thetas, amplitudes, gaits = self._candidate_lists[near]
        if s.estimate_gains:
            return thetas, amplitudes, [self._gait(a) for a in amplitudes]
        return thetas, amplitudes, gaits

    def _predict(self, gaits: list[Gait], period: float, t_eval: Any, state0: np.ndarray, wind: Any) -> list[CommandRun]:
        """One command of each of ``gaits`` on the nominal robot from ``state0`` (6,) or (n, 6),
        its cycles for ``period`` [s] and then its gap, with outputs at ``t_eval`` [s]."""
        s = self.settings
        return simulate_commands(s.robot, gaits, period, s.gap_s, t_eval=t_eval, state0=state0, wind=wind, options=s.options, surface=s.surface)

    def _terms(self, runs: list[CommandRun], start: tuple[float, float], target: tuple[float, float]) -> tuple[np.ndarray, np.ndarray]:
        """The cost's terms of each predicted command, shape (len(runs),): mean |e| [m] and the
        distance to go [m]; both inf for a run that failed."""
        s = self.settings
        rows = s.samples_per_command + (1 if s.gap_s > 0.0 else 0)
        ok = [k for k, r in enumerate(runs) if r.success and len(r.state) == rows]
        track, remaining = np.full(len(runs), math.inf), np.full(len(runs), math.inf)
        if ok:
            p = np.stack([runs[k].state[:, 0:2] for k in ok])  # (runs, poses, 2)
            dx, dy = target[0] - start[0], target[1] - start[1]
            norm = math.hypot(dx, dy)
            e = ((p[..., 0] - start[0]) * dy - (p[..., 1] - start[1]) * dx) / norm if norm > 0.0 else np.zeros(p.shape[:2])
            track[ok] = np.abs(e).mean(axis=1)
            dist = np.hypot(p[..., 0] - target[0], p[..., 1] - target[1])
            remaining[ok] = np.where((dist <= s.reach_radius_m).any(axis=1), 0.0, dist[:, -1] - s.reach_radius_m)
        return track, remaining

    def _cost(self, track: np.ndarray, remaining: np.ndarray) -> np.ndarray:
        """``track + time_weight * remaining`` [m]; inf for a failed run (also at weight 0)."""
        return np.where(np.isfinite(track), track + self.settings.time_weight * np.where(np.isfinite(remaining), remaining, 0.0), math.inf)

    def _second_command(
        self,
        costs: np.ndarray,
        track: np.ndarray,
        remaining: np.ndarray,
        runs: list[CommandRun],
        period: float,
        t_eval: np.ndarray,
        wind: Optional[Wind],
        start: tuple[float, float],
        target: tuple[float, float],
    ) -> np.ndarray:
        """Costs [m], shape (len(runs),), over two commands for the ``horizon_candidates``
        cheapest first commands that do not reach the target (each followed by its best second
        command, a full step); the others keep their one-command cost, or inf if they are not
        cheap enough."""
        order = [int(i) for i in np.argsort(costs) if math.isfinite(costs[i])]
        kept = order[: self.settings.horizon_candidates]
        extend = [i for i in kept if remaining[i] > 0.0]
        out = np.full(len(costs), math.inf)
        out[kept] = costs[kept]
        if not extend:
            return out
        full = self._candidates(False)[2]
        state0 = np.vstack([np.repeat(runs[i].end.reshape(1, 6), len(full), axis=0) for i in extend])
        second = self._predict(full * len(extend), period, t_eval, state0, wind)
        second_costs = self._cost(*self._terms(second, start, target)).reshape(len(extend), len(full))
        out[extend] = track[extend] + second_costs.min(axis=1)
        return out

    def _jacobian(self, amplitudes_deg: Amplitudes, period: float, state0: np.ndarray, end: np.ndarray) -> np.ndarray:
        """d(end position)/d(parameters), shape (2, 2 + N) or fewer: [m/N] for the force and
        [m] for the gain errors, by forward differences, for commanded ``amplitudes_deg``."""
        s, force = self.settings, self._estimate.force
        gait, wind = self._gait(amplitudes_deg), _wind_for_force(force)
        gaits: list[Gait] = []
        winds: list[Optional[Wind]] = []
        steps: list[float] = []
        if s.estimate_wind:
            for d in ((1.0, 0.0), (0.0, 1.0)):
                gaits.append(gait)
                winds.append(_wind_for_force(force + s.force_step_n * np.array(d)))
                steps.append(s.force_step_n)
        if s.estimate_gains:
            n = len(self._estimate.gains)
            for limb in range(n):
                gaits.append(self._gait(amplitudes_deg, self._estimate.gains + _GAIN_STEP * np.eye(n)[limb]))
                winds.append(wind)
                steps.append(_GAIN_STEP)
        runs = self._predict(gaits, period, None, state0, winds)
        columns = [(r.end[0:2] - end) / h if r.success else np.zeros(2) for r, h in zip(runs, steps)]
        return np.column_stack(columns)


_register("mpc", ModelPredictiveController, MPCSettings)
