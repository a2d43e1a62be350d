"""Closed-loop path following: the paper's PI controller and the loop that drives a plant.

Once per command period the controller reads the latest camera pose and computes

* ``theta_D`` [deg]: bearing from the measured position to the current target, minus the
  measured heading ``xi`` (body frame, 0 = limb 1, CCW), wrapped to [0, 360);
* ``e`` [m]: signed perpendicular distance from the measured position to the line through the
  previous target and the current one (for the first target: the line from the start position).
  **Sign convention:** ``e > 0`` when the robot is to the *right* of the directed line, so the
  paper's ``+`` sign steers back: a robot left of the line (``e < 0``) steers right;
* ``theta_PI = theta_D + Kp e + Ki I``, ``I = Ts sum_{j<=k} e[j]`` [m s] (``Ts`` = command period),
  with ``Kp`` [deg/cm] and ``Ki`` [deg/(cm s)] (the paper: 15 and 1);
* the three limb amplitudes [deg] from gait selection (Table II zones and the inverse of
  ``M_avg``), an injected callable ``select(theta_deg) -> (a1, a2, a3)``, or, with
  ``adaptive_friction=True``, the inverse of the map at the friction the controller estimates
  from its own commands' measured steps (:class:`~tripedal.selection.AdaptiveFrictionSelector`).

Choices the paper leaves open (documented defaults of :class:`Controller`):

* At a target switch the integral is reset to zero (``integral_at_switch="reset"``): the error
  is then measured against a different line, and a world-frame disturbance such as wind needs a
  different correction on every side of the path. ``"keep"`` carries it over.
* Anti-windup: the sum is clamped so that ``|Ki I| <= integral_limit_deg`` (default 30 deg).
* The whole correction ``Kp e + Ki I`` is clamped to ``+-max_correction_deg`` (default 60 deg),
  so the robot always keeps at least half its speed towards the target (a larger bound, such as
  90 deg, lets a robot pushed far off the line by wind crawl along the line away from it).

The basic position update of the paper is the same loop with ``Kp = Ki = 0``
(:meth:`Controller.basic`). :meth:`Controller.mpc` is a model-predictive, time-aware follower
that simulates every candidate gait before sending one (:class:`ModelPredictiveController`).
:func:`follow_path` only uses ``Plant.observe``, ``Plant.execute`` and ``Plant.command_period``,
so it drives the simulated robot and the hardware alike.
"""

from __future__ import annotations

import math
import time
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable, Optional, Union

import numpy as np

from . import _validation as check
from .command import HOST_GAP_S, CommandRun, simulate_commands
from .exceptions import InvalidParameterError, PlantError, _short
from .gait_map import GaitMap
from .gaits import Triple, translation, wrap_deg
from .model import Gait, Robot, SolverOptions, Wind
from .paths import WaypointPath
from .plant import CameraSample, Plant
from .selection import AdaptiveFrictionSelector, Selector, map_selector
from .surface import Surface, check_robot_on

if TYPE_CHECKING:  # pandas is optional
    import pandas as pd
    from matplotlib.axes import Axes

    from .drawing import AnimationStats
    from .plotting import PathLike

__all__ = [
    "CommandRecord",
    "ControlStep",
    "Controller",
    "FollowResult",
    "ModelPredictiveController",
    "Selector",
    "default_selector",
    "follow_path",
    "line_error",
    "map_selector",
    "path_distance",
]

_M_PER_CM = 0.01


def default_selector() -> Selector:
    """The shipped gait selection: Table II zones and the inverse of the default M_avg."""
    return map_selector()


def line_error(position: Sequence[float], line_start: Sequence[float], line_end: Sequence[float]) -> float:
    """Signed perpendicular distance [m] from ``position`` to the line from ``line_start`` to
    ``line_end`` (all [m], shape (2,)): positive to the right of the direction of travel."""
    return _line_error(check.pair("position", position, "m"), check.pair("line_start", line_start, "m"), check.pair("line_end", line_end, "m"))


def _line_error(position: Sequence[float], line_start: Sequence[float], line_end: Sequence[float]) -> float:
    # Unchecked: the loop calls it at every camera sample with points it built itself.
    px, py = float(position[0]) - float(line_start[0]), float(position[1]) - float(line_start[1])
    dx, dy = float(line_end[0]) - float(line_start[0]), float(line_end[1]) - float(line_start[1])
    norm = math.hypot(dx, dy)
    if norm == 0.0:
        return 0.0
    return (px * dy - py * dx) / norm


def _points(name: str, value: Any, minimum: int) -> np.ndarray:
    """``value`` as points [m], shape (n, 2), n >= ``minimum``."""
    allowed = f"an array of finite points, shape (n, 2) with n >= {minimum} [m]"
    arr = check.float_array(name, value, allowed, values_per_entry=2)
    if arr.ndim != 2 or arr.shape[1] != 2 or arr.shape[0] < minimum or not np.all(np.isfinite(arr)):
        raise InvalidParameterError.of(name, value, allowed)
    return arr


def path_distance(points: np.ndarray, polyline: np.ndarray) -> np.ndarray:
    """Distance [m] from each of ``points`` [m], shape (n, 2), to the nearest point of the
    polyline through ``polyline`` [m], shape (m, 2), m >= 2; shape (n,)."""
    p = _points("points", points, 1).reshape(-1, 1, 2)
    line = _points("polyline", polyline, 2)
    check.size_budget("points x polyline", check.product(len(p), len(line), 2))
    a, b = line[:-1].reshape(1, -1, 2), line[1:].reshape(1, -1, 2)
    ab = b - a
    denom = np.maximum((ab**2).sum(axis=2), 1e-300)
    u = np.clip(((p - a) * ab).sum(axis=2) / denom, 0.0, 1.0)
    d = p - (a + u[..., None] * ab)
    out: np.ndarray = np.sqrt((d**2).sum(axis=2)).min(axis=1)
    return out


@dataclass(frozen=True)
class ControlStep:
    """One controller decision. ``theta_d_deg`` desired direction (body frame) [deg];
    ``error_m`` signed line error [m]; ``integral_m_s`` the clamped ``Ts sum e`` [m s];
    ``correction_deg`` the clamped ``Kp e + Ki I`` [deg]; ``theta_pi_deg`` = ``theta_D +
    correction`` wrapped to [0, 360) [deg]; ``amplitudes_deg`` [deg], shape (3,)."""

    theta_d_deg: float
    error_m: float
    integral_m_s: float
    correction_deg: float
    theta_pi_deg: float
    amplitudes_deg: tuple[float, float, float]


@dataclass
class Controller:
    """The paper's PI path controller (stateful: it holds the integral).

    ``kp_deg_per_cm`` [deg/cm] >= 0, default 15; ``ki_deg_per_cm`` [deg/(cm s)] >= 0, default 1;
    ``integral_limit_deg`` [deg] >= 0, anti-windup bound on ``|Ki I|``, default 30;
    ``max_correction_deg`` [deg] in [0, 180], bound on ``|Kp e + Ki I|``, default 60;
    ``integral_at_switch`` ``"reset"`` (default) or ``"keep"``: what the integral does when the
    target changes; ``select``: gait selection, default :func:`default_selector`.
    ``adaptive_friction`` (default False): select through ``gait_map`` (None: the shipped map)
    at the friction estimated from the last commands' measured directions and steps instead of
    M_avg (:class:`~tripedal.selection.AdaptiveFrictionSelector`, its ``friction_selector``;
    exclusive with ``select``). The controller observes each command itself, from the pose it
    was decided on to the pose the next one is, so it runs unchanged on any plant.
    ``escape_stalls`` (default False): when the distance to the target has shrunk by less than
    ``stall_progress_m`` [m per command] (default 0.004) over the last ``stall_window``
    commands (default 3) of one segment, the next ``stall_window`` commands are the translation
    gait towards the limb nearest the desired direction then (alpha = 0, limbs at +-30 deg), the
    only gaits that carry the robot across a boundary between two materials as different as
    0.33 and 0.88 (omnidirectional gaits stall a few cm before it); then gait selection resumes.
    """

    kp_deg_per_cm: float = 15.0
    ki_deg_per_cm: float = 1.0
    integral_limit_deg: float = 30.0
    max_correction_deg: float = 60.0
    integral_at_switch: str = "reset"
    select: Optional[Selector] = None
    adaptive_friction: bool = False
    gait_map: Optional[GaitMap] = field(default=None, repr=False)
    escape_stalls: bool = False
    stall_window: int = 3
    stall_progress_m: float = 0.004
    _integral: float = field(default=0.0, init=False, repr=False)
    _segment: Optional[int] = field(default=None, init=False, repr=False)
    _friction: Optional[AdaptiveFrictionSelector] = field(default=None, init=False, repr=False)
    _last_command: Optional[tuple[CameraSample, tuple[float, float, float], float]] = field(default=None, init=False, repr=False)
    _progress: deque[tuple[int, float]] = field(default_factory=deque, init=False, repr=False)
    _escaping: int = field(default=0, init=False, repr=False)
    _escape_limb: int = field(default=0, init=False, repr=False)

    def __post_init__(self) -> None:
        self.kp_deg_per_cm = check.non_negative("kp_deg_per_cm", self.kp_deg_per_cm, "deg/cm")
        self.ki_deg_per_cm = check.non_negative("ki_deg_per_cm", self.ki_deg_per_cm, "deg/(cm s)")
        self.integral_limit_deg = check.non_negative("integral_limit_deg", self.integral_limit_deg, "deg")
        self.max_correction_deg = check.in_range("max_correction_deg", self.max_correction_deg, 0.0, 180.0, "deg")
        self.integral_at_switch = check.choice("integral_at_switch", self.integral_at_switch, ("reset", "keep"))
        for name in ("adaptive_friction", "escape_stalls"):
            if not isinstance(getattr(self, name), (bool, np.bool_)):
                raise InvalidParameterError.of(name, getattr(self, name), "True or False")
        self.stall_window = check.integer("stall_window", self.stall_window, minimum=1, maximum=1000, unit="commands")
        self.stall_progress_m = check.non_negative("stall_progress_m", self.stall_progress_m, "m per command")
        self._progress = deque(maxlen=self.stall_window + 1)
        if self.gait_map is not None:
            check.instance("gait_map", self.gait_map, GaitMap, "a tripedal.GaitMap or None (the shipped map)")
        if self.adaptive_friction:
            if self.select is not None:
                raise InvalidParameterError.of(
                    "select", self.select, "None with adaptive_friction=True (it selects through the estimated friction's map)"
                )
            self._friction = AdaptiveFrictionSelector(self.gait_map)
            self.select = self._friction
        elif self.gait_map is not None:
            raise InvalidParameterError.of("gait_map", "a GaitMap", "None unless adaptive_friction=True (give select=map_selector(gait_map))")
        if self.select is None:
            self.select = default_selector()
        elif not callable(self.select):
            raise InvalidParameterError.of("select", self.select, "a function theta_deg -> three amplitudes [deg], or None (the shipped map)")

    @classmethod
    def basic(cls, select: Optional[Selector] = None) -> Controller:
        """The paper's basic position update: steer at the target, no error compensation."""
        return cls(kp_deg_per_cm=0.0, ki_deg_per_cm=0.0, select=select)

    @classmethod
    def pi(cls, kp_deg_per_cm: float = 15.0, ki_deg_per_cm: float = 1.0, select: Optional[Selector] = None, **settings: Any) -> Controller:
        """The paper's PI controller (15 deg/cm, 1 deg/(cm s)); ``settings`` are the other
        fields (``integral_limit_deg``, ``max_correction_deg``, ``integral_at_switch``,
        ``adaptive_friction``, ``gait_map``, ``escape_stalls``, ``stall_window``,
        ``stall_progress_m``)."""
        allowed = tuple(f for f in Controller.__dataclass_fields__ if not f.startswith("_") and f not in ("kp_deg_per_cm", "ki_deg_per_cm", "select"))
        for name in settings:
            if name not in allowed:
                raise InvalidParameterError.of(name, settings[name], "not a setting of Controller.pi: allowed are " + ", ".join(allowed))
        return cls(kp_deg_per_cm=kp_deg_per_cm, ki_deg_per_cm=ki_deg_per_cm, select=select, **settings)

    @classmethod
    def mpc(cls, select: Optional[Selector] = None, **settings: Any) -> ModelPredictiveController:
        """The model-predictive, time-aware follower (:class:`ModelPredictiveController`);
        ``settings`` are its fields (``time_weight``, ``direction_step_deg``, ``step_scales``,
        ``short_step_within_m``, ``reach_radius_m``, ``samples_per_command``, ``gap_s``, ``horizon``,
        ``horizon_candidates``, ``estimate_wind``, ``surface``, ``estimate_gains``, ``gain_prior_sd``,
        ``forgetting``, ``force_step_n``, ``residual_sd_m``, ``max_force_n``,
        ``robot``, ``frequency``, ``options``)."""
        allowed = tuple(
            f for f in ModelPredictiveController.__dataclass_fields__ if not f.startswith("_") and f not in Controller.__dataclass_fields__
        )
        for name in settings:
            if name not in allowed:
                raise InvalidParameterError.of(name, settings[name], "not a setting of Controller.mpc: allowed are " + ", ".join(allowed))
        return ModelPredictiveController(select=select, **settings)

    @property
    def integral_m_s(self) -> float:
        """The current integral ``Ts sum e`` [m s]."""
        return self._integral

    @property
    def friction_selector(self) -> Optional[AdaptiveFrictionSelector]:
        """The friction estimator and selector with ``adaptive_friction=True`` (its
        ``mu_history`` [-] holds the estimate behind each selection), else None."""
        return self._friction

    def reset(self) -> None:
        """Forgets the integral, the current segment and what adaptive friction observed (call
        before a new run)."""
        self._integral = 0.0
        self._segment = None
        self._last_command = None
        self._progress = deque(maxlen=self.stall_window + 1)
        self._escaping = 0
        if self._friction is not None:
            self._friction.clear()

    def _escape_gait(self, pose: CameraSample, target: Sequence[float], segment: int, theta_d: float) -> Optional[tuple[float, Triple]]:
        """(direction [deg], amplitudes [deg]) of the translation gait that replaces the
        selection while escaping a stall, else None."""
        if not self.escape_stalls:
            return None
        self._progress.append((segment, math.hypot(float(target[0]) - pose.x, float(target[1]) - pose.y)))
        if self._escaping > 0:
            self._escaping -= 1
        elif len(self._progress) > self.stall_window and len({k for k, _ in self._progress}) == 1:
            if self._progress[0][1] - self._progress[-1][1] < self.stall_window * self.stall_progress_m:
                self._escaping = self.stall_window
                self._progress.clear()
                # One limb for the whole escape: re-choosing it each command zig-zags between
                # two limbs 60 deg either side of a target behind the robot.
                self._escape_limb = min(range(3), key=lambda k: abs(_signed_deg(theta_d - 120.0 * k)))
        if self._escaping == 0:
            return None
        return 120.0 * self._escape_limb, translation(self._escape_limb + 1).amplitudes_deg

    def _observe_last_command(self, pose: CameraSample) -> None:
        if self._friction is not None and self._last_command is not None:
            start, amplitudes, period = self._last_command
            self._friction.observe(amplitudes, start, pose, duration_s=period)

    def amplitudes(self, theta_deg: float) -> tuple[float, float, float]:
        """Gait selection for ``theta_deg`` [deg, body frame], checked: three finite amplitudes
        within the servo's +-90 deg, else InvalidParameterError naming the direction."""
        assert self.select is not None
        theta_deg = check.finite("theta_deg", theta_deg, "deg")
        try:
            raw = self.select(theta_deg)
        except InvalidParameterError as e:
            raise InvalidParameterError(
                f"gait selection cannot reach commanded direction {theta_deg:.2f} deg: {e}", e.name or "select", e.value, e.allowed
            ) from None
        try:
            a = check.triple("amplitudes_deg", raw, "deg")
        except InvalidParameterError:
            a = (math.nan, math.nan, math.nan)
        if not all(abs(v) <= 90.0 for v in a):
            raise InvalidParameterError(
                f"gait selection for commanded direction {theta_deg:.2f} deg returned {_short(raw)}: "
                "allowed are three finite amplitudes within +-90 deg",
                "select",
                _short(raw),
                "three finite amplitudes within +-90 deg",
            )
        return a

    def check_directions(self, step_deg: float = 5.0) -> None:
        """Raises InvalidParameterError unless gait selection reaches every direction on a
        ``step_deg`` [deg] grid over [0, 360)."""
        step = check.positive("step_deg", step_deg, "deg")
        check.size_budget("step_deg", 360.0 / step, budget=1e6, what="directions")
        for theta in np.arange(0.0, 360.0, step):
            self.amplitudes(float(theta))

    def step(self, pose: CameraSample, line_start: Sequence[float], target: Sequence[float], segment: int, period: float) -> ControlStep:
        """One decision from the measured ``pose`` towards ``target`` [m], shape (2,), on the
        segment that starts at ``line_start`` [m]; ``segment`` is the target's index (a change
        is a target switch) and ``period`` [s] the command period ``Ts``."""
        check.instance("pose", pose, CameraSample, "a tripedal.CameraSample")
        target = check.pair("target", target, "m")
        line_start = check.pair("line_start", line_start, "m")
        check.integer("segment", segment, minimum=0)
        period = check.positive("period", period, "s")
        bearing = math.degrees(math.atan2(float(target[1]) - pose.y, float(target[0]) - pose.x))
        theta_d = wrap_deg(bearing - math.degrees(pose.xi))
        e = _line_error((pose.x, pose.y), line_start, target)
        if self._segment is not None and segment != self._segment and self.integral_at_switch == "reset":
            self._integral = 0.0
        self._segment = segment
        self._integral += e * period
        if self.ki_deg_per_cm > 0:
            bound = self.integral_limit_deg / self.ki_deg_per_cm * _M_PER_CM
            self._integral = min(max(self._integral, -bound), bound)
        correction = (self.kp_deg_per_cm * e + self.ki_deg_per_cm * self._integral) / _M_PER_CM
        correction = min(max(correction, -self.max_correction_deg), self.max_correction_deg)
        theta_pi = wrap_deg(theta_d + correction)
        self._observe_last_command(pose)
        escape = self._escape_gait(pose, target, segment, theta_d)
        if escape is None:
            amplitudes = self.amplitudes(theta_pi)
        else:
            theta_pi, amplitudes = escape
        self._last_command = (pose, amplitudes, period)
        return ControlStep(theta_d, e, self._integral, correction, theta_pi, amplitudes)


#: ``1/2 rho C_d A`` of the default :class:`~tripedal.model.Wind` [kg/m]: drag per squared speed.
_HALF_RHO_CD_A = 0.5 * Wind().density * Wind().drag_coefficient * Wind().area


def _wind_for_force(force_n: np.ndarray) -> Optional[Wind]:
    """The uniform :class:`Wind` whose drag on a body at rest is ``force_n`` [N], shape (2,)."""
    magnitude = float(np.hypot(force_n[0], force_n[1]))
    if magnitude == 0.0:
        return None
    return Wind(speed=math.sqrt(magnitude / _HALF_RHO_CD_A), direction_deg=math.degrees(math.atan2(force_n[1], force_n[0])))


#: Bound on each estimated gain error [-], and the step of its finite difference [-] (a limb
#: at zero amplitude gives a zero column, which the estimate tolerates).
_MAX_GAIN_ERROR = 0.5
_GAIN_STEP = 0.02


def _signed_deg(angle_deg: float) -> float:
    """``angle_deg`` [deg] wrapped into [-180, 180)."""
    return (angle_deg + 180.0) % 360.0 - 180.0


@dataclass
class ModelPredictiveController(Controller):
    """A model-predictive, time-aware path follower (stateful: it holds its wind estimate).

    Once per command, from the measured pose, it simulates one command of every candidate gait
    on the nominal ``robot`` (never the plant's own) in one batch
    (:func:`~tripedal.command.simulate_commands`: the loop's command period, then the limbs
    still for ``gap_s`` [s], default :data:`~tripedal.command.HOST_GAP_S`, as the firmware and
    the simulated plant run a command; ``gap_s = 0`` predicts the continuous plant, each command
    starting with the velocities the previous one ended with), under a uniform wind equivalent
    to its own force estimate, and runs the cheapest.

    Candidates: the gait selection's amplitudes for every direction on a ``direction_step_deg``
    [deg] grid (default 15: 24 gaits, four per Table II zone); within ``short_step_within_m``
    [m] (default 0.04) of the target also each of them with all three amplitudes scaled by every
    factor of ``step_scales`` [-] (default (0.5, 0.25)): shorter steps for the last centimetres.
    The gait selection is asked for each direction once, at the first decision after
    :meth:`reset`, and its gaits are reused (it is a function of the direction alone).

    Cost of a candidate [m], from ``samples_per_command`` (default 4) predicted poses evenly
    spaced over the command's cycles (and one more at the end of its gap, if it has one):
    ``mean |e_k| + time_weight * r``, where ``e_k`` [m] is each pose's
    signed distance to the current segment's line (what Delta sums) and ``r`` [m] the distance
    still to go at the end, ``max(0, |target - p_end| - reach_radius_m)``, or 0 if a predicted
    pose comes within ``reach_radius_m`` [m] (default 0.012, inside the loop's 1.5 cm so that a
    small prediction error still reaches). ``time_weight`` [-] >= 0 (default 2) trades Delta
    against completion time: 0 only holds the line, a large weight drives straight at the target.
    ``horizon`` 1 (default) or 2 [commands]: with 2, each of the ``horizon_candidates`` (default
    4) cheapest first commands that does not reach the target is followed by every full step
    (the unscaled candidates) from its predicted end state, and costs ``mean |e|`` of its own poses plus the best
    second command's cost (one more batch; the other candidates drop out).

    Wind estimate (``estimate_wind``, default True): a constant world-frame force ``F`` [N],
    shape (2,), by recursive least squares with exponential forgetting ``forgetting`` in (0, 1]
    (default 0.95: a memory of about 1 / (1 - 0.95) = 20 commands, which averages out the
    measured flow's turbulence, uncorrelated from one 1 s command to the next, and still
    follows its gradient across the table). After each decision two more runs of the
    chosen gait, with the force perturbed by ``force_step_n`` [N] (default 0.02) along x and y,
    give the Jacobian ``J`` (2 x 2) [m/N] of the end position with respect to ``F``. At the
    next decision the residual ``y = p_measured - p_predicted`` [m] updates
    ``K = P J^T (lambda R + J P J^T)^-1``, ``F += K y``, ``P = (P - K J P) / lambda``, from
    ``P = (0.5 N)^2 I``, with ``R = residual_sd_m^2 I`` the residual's variance (default
    0.002 m: camera noise plus what the nominal model gets wrong); ``|F|`` is bounded by ``max_force_n`` [N] (default 1). The force enters
    the prediction as the uniform :class:`Wind` whose drag on the robot at rest equals it.

    Gain estimate (``estimate_gains``, default False): each limb's amplitude gain error ``g``
    [-], shape (3,) (the servos run ``(1 + g) a`` for a commanded ``a``), joins the same
    least-squares estimate, with prior sd ``gain_prior_sd`` [-] (default 0.1), each bounded to
    +-0.5; three more runs of the chosen command, each with one gain error raised by 0.02, give
    its columns of ``J`` [m]. Every prediction then runs the corrected amplitudes; the command
    sent is the uncorrected one. On a plant whose only imperfection is its gains it converges to
    them; on the full simulated plant it also absorbs the other imperfections, and it did not
    improve the reproduction consistently (docs/control.md), so it is off by default.

    ``surface``: the table the predictions run on (a :class:`~tripedal.Surface` known to the
    controller, e.g. painted from a photograph of the table; None, the default: the nominal
    ``robot``'s own mu everywhere). Across a boundary between two materials most gaits stall
    (docs/surface.md); predicting on the table lets the controller pick one that crosses.

    ``frequency`` [Hz] (default 1) is the gait frequency; each prediction lasts the loop's
    command period. ``options``: the prediction's solver settings (default rtol 1e-6: in wind a
    looser tolerance takes more steps, not fewer, through the feet's stick-slip, and a 72-gait
    batch ran 2 to 3 times slower at 1e-5). The
    initial velocities of a prediction are the end velocities the previous one predicted (the
    camera measures only the pose; after a gap they are those of a body at rest). ``decision_times_s`` holds each decision's wall time [s]
    since the last :meth:`reset`. ``kp_deg_per_cm``, ``ki_deg_per_cm`` and the other PI fields
    are not used.
    """

    kp_deg_per_cm: float = 0.0
    ki_deg_per_cm: float = 0.0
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
    decision_times_s: list[float] = field(default_factory=list, init=False, repr=False)
    _force: np.ndarray = field(default_factory=lambda: np.zeros(2), init=False, repr=False)
    _gains: np.ndarray = field(default_factory=lambda: np.zeros(3), init=False, repr=False)
    _cov: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)), init=False, repr=False)
    _velocity: np.ndarray = field(default_factory=lambda: np.zeros(3), init=False, repr=False)
    _pending: Optional[tuple[np.ndarray, np.ndarray]] = field(default=None, init=False, repr=False)
    _candidate_cache: Optional[tuple[tuple[float, tuple[float, ...], float], dict[bool, Any]]] = field(default=None, init=False, repr=False)

    def __post_init__(self) -> None:
        for name in ("adaptive_friction", "escape_stalls"):
            if check.flag(name, getattr(self, name)):
                raise InvalidParameterError.of(name, True, "False for the model-predictive follower (it chooses among simulated candidates)")
        super().__post_init__()
        self.time_weight = check.non_negative("time_weight", self.time_weight, "-")
        self.direction_step_deg = check.in_range("direction_step_deg", self.direction_step_deg, 1.0, 120.0, "deg")
        scales = self.step_scales if isinstance(self.step_scales, (tuple, list)) else None
        if scales is None or not all(check._is_number(v) and 0.0 < v < 1.0 for v in scales):
            raise InvalidParameterError.of("step_scales", self.step_scales, "a tuple of factors in (0, 1) [-], possibly empty")
        self.step_scales = tuple(float(v) for v in scales)
        self.short_step_within_m = check.non_negative("short_step_within_m", self.short_step_within_m, "m")
        self.reach_radius_m = check.positive("reach_radius_m", self.reach_radius_m, "m")
        self.samples_per_command = check.integer("samples_per_command", self.samples_per_command, minimum=1, maximum=1000)
        self.gap_s = check.gap("gap_s", self.gap_s)
        self.horizon = check.integer("horizon", self.horizon, minimum=1, maximum=2, unit="commands")
        self.horizon_candidates = check.integer("horizon_candidates", self.horizon_candidates, minimum=1, maximum=100)
        if not isinstance(self.estimate_wind, (bool, np.bool_)):
            raise InvalidParameterError.of("estimate_wind", self.estimate_wind, "True or False")
        if not isinstance(self.estimate_gains, (bool, np.bool_)):
            raise InvalidParameterError.of("estimate_gains", self.estimate_gains, "True or False")
        self.gain_prior_sd = check.in_range("gain_prior_sd", self.gain_prior_sd, 1e-6, _MAX_GAIN_ERROR, "-")
        self.forgetting = check.in_range("forgetting", self.forgetting, 1e-3, 1.0, "-")
        self.force_step_n = check.positive("force_step_n", self.force_step_n, "N")
        self.max_force_n = check.positive("max_force_n", self.max_force_n, "N")
        self.residual_sd_m = check.positive("residual_sd_m", self.residual_sd_m, "m")
        check.instance("robot", self.robot, Robot, "a tripedal.Robot")
        if self.surface is not None:
            check_robot_on(self.robot, self.surface)
        self.frequency = check.positive("frequency", self.frequency, "Hz")
        check.instance("options", self.options, SolverOptions, "a tripedal.SolverOptions")
        self._cov = self._prior_cov()

    @property
    def wind_force_n(self) -> tuple[float, float]:
        """The current estimate of the constant wind force [N], world frame, shape (2,)."""
        return float(self._force[0]), float(self._force[1])

    @property
    def gain_errors(self) -> tuple[float, float, float]:
        """The current estimate of each limb's amplitude gain error ``g`` [-], shape (3,): the
        servos run ``(1 + g) a`` for a commanded ``a`` (zeros unless ``estimate_gains``)."""
        return float(self._gains[0]), float(self._gains[1]), float(self._gains[2])

    def reset(self) -> None:
        """Forgets the estimates, the carried velocities and the decision times."""
        super().reset()
        self._force = np.zeros(2)
        self._gains = np.zeros(3)
        self._cov = self._prior_cov()
        self._velocity = np.zeros(3)
        self._pending = None
        self._candidate_cache = None
        self.decision_times_s = []

    def _prior_cov(self) -> np.ndarray:
        """P0: (0.5 N)^2 per force component, ``gain_prior_sd``^2 per gain error."""
        return np.diag([0.5**2] * (2 if self.estimate_wind else 0) + [self.gain_prior_sd**2] * (3 if self.estimate_gains else 0))

    def _update_estimate(self, measured: np.ndarray) -> None:
        # Recursive least squares with forgetting over the estimated parameters (the force, then
        # the gain errors): the residual is J (theta_true - theta_estimate).
        if self._pending is None:
            return
        predicted, jac = self._pending
        lam = self.forgetting
        noise = self.residual_sd_m**2 * np.eye(2)
        k = self._cov @ jac.T @ np.linalg.inv(lam * noise + jac @ self._cov @ jac.T)
        step = k @ (measured - predicted)
        self._cov = (self._cov - k @ jac @ self._cov) / lam
        if self.estimate_wind:
            self._force = self._force + step[0:2]
            norm = float(np.hypot(*self._force))
            if norm > self.max_force_n:
                self._force *= self.max_force_n / norm
        if self.estimate_gains:
            self._gains = np.clip(self._gains + step[-3:], -_MAX_GAIN_ERROR, _MAX_GAIN_ERROR)

    def _gait(self, amplitudes_deg: tuple[float, float, float], gains: Optional[np.ndarray] = None) -> Gait:
        """The gait the servos are predicted to run for commanded ``amplitudes_deg`` [deg] with
        gain errors ``gains`` [-], shape (3,) (default the current estimate)."""
        g = self._gains if gains is None else gains
        return Gait((amplitudes_deg[0] * (1.0 + g[0]), amplitudes_deg[1] * (1.0 + g[1]), amplitudes_deg[2] * (1.0 + g[2])), frequency=self.frequency)

    def step(self, pose: CameraSample, line_start: Sequence[float], target: Sequence[float], segment: int, period: float) -> ControlStep:
        """One decision from the measured ``pose`` towards ``target`` [m], shape (2,), on the
        segment that starts at ``line_start`` [m] (index ``segment``); ``period`` [s] is the
        command period, the length of each prediction. Raises PlantError if no prediction ran."""
        started = time.perf_counter()
        check.instance("pose", pose, CameraSample, "a tripedal.CameraSample")
        tx, ty = check.pair("target", target, "m")
        start = check.pair("line_start", line_start, "m")
        check.integer("segment", segment, minimum=0)
        period = check.positive("period", period, "s")
        here = np.array([pose.x, pose.y])
        self._update_estimate(here)
        theta_d = wrap_deg(math.degrees(math.atan2(ty - pose.y, tx - pose.x)) - math.degrees(pose.xi))
        e = _line_error((pose.x, pose.y), start, (tx, ty))
        thetas, amplitudes, gaits = self._candidates(math.hypot(tx - pose.x, ty - pose.y) < self.short_step_within_m)
        n = self.samples_per_command
        t_eval = np.arange(1, n + 1) * (period / n)
        if self.gap_s > 0.0:
            t_eval = np.append(t_eval, period + self.gap_s)
        state0 = np.array([pose.x, pose.y, self._velocity[0], self._velocity[1], pose.xi, self._velocity[2]])
        wind = _wind_for_force(self._force) if self.estimate_wind else None
        runs = self._predict(gaits, period, t_eval, state0, wind)
        track, remaining = self._terms(runs, start, (tx, ty))
        costs = self._cost(track, remaining)
        if self.horizon == 2:
            costs = self._second_command(costs, track, remaining, runs, period, t_eval, wind, start, (tx, ty))
        best = int(np.argmin(costs))
        if not math.isfinite(costs[best]):
            raise PlantError(f"no prediction of the next command succeeded ({runs[best].message})")
        end = runs[best].end
        self._velocity = np.array([end[2], end[3], end[5]])
        if self.estimate_wind or self.estimate_gains:
            self._pending = (end[0:2].copy(), self._jacobian(amplitudes[best], period, state0, end[0:2]))
        correction = _signed_deg(thetas[best] - theta_d)
        self.decision_times_s.append(time.perf_counter() - started)
        return ControlStep(theta_d, e, 0.0, correction, thetas[best], amplitudes[best])

    def _candidates(self, near: bool) -> tuple[list[float], list[tuple[float, float, float]], list[Gait]]:
        """The candidates' directions [deg], commanded amplitudes [deg] and the gaits to predict:
        the full steps, or (``near`` the target) each full step followed by its scaled ones. The
        commanded ones are built from the gait selection at the first decision after
        :meth:`reset` (or after a setting they depend on changed) and reused: the grid is the same
        at every decision. With ``estimate_gains`` the predicted gaits carry the current gain errors."""
        key = (self.direction_step_deg, self.step_scales, self.frequency)
        if self._candidate_cache is None or self._candidate_cache[0] != key:
            lists: dict[bool, tuple[list[float], list[tuple[float, float, float]], list[Gait]]] = {False: ([], [], []), True: ([], [], [])}
            for theta in np.arange(0.0, 360.0, self.direction_step_deg):
                a = self.amplitudes(float(theta))
                for with_short, scales in ((False, (1.0,)), (True, (1.0, *self.step_scales))):
                    for k in scales:
                        scaled = (k * a[0], k * a[1], k * a[2])
                        lists[with_short][0].append(float(theta))
                        lists[with_short][1].append(scaled)
                        lists[with_short][2].append(Gait(scaled, frequency=self.frequency))
            self._candidate_cache = (key, lists)
        thetas, amplitudes, gaits = self._candidate_cache[1][near]
        if self.estimate_gains:
            return thetas, amplitudes, [self._gait(a) for a in amplitudes]
        return thetas, amplitudes, gaits

    def _predict(self, gaits: list[Gait], period: float, t_eval: Any, state0: np.ndarray, wind: Any) -> list[CommandRun]:
        """One command of each of ``gaits`` on the nominal robot from ``state0`` (6,) or (n, 6),
        its cycles for ``period`` [s] and then its gap, with outputs at ``t_eval`` [s]."""
        return simulate_commands(
            self.robot, gaits, period, self.gap_s, t_eval=t_eval, state0=state0, wind=wind, options=self.options, surface=self.surface
        )

    def _terms(self, runs: list[CommandRun], start: tuple[float, float], target: tuple[float, float]) -> tuple[np.ndarray, np.ndarray]:
        """The cost's terms of each predicted command, shape (len(runs),): mean |e| [m] and the
        distance to go [m]; both inf for a run that failed."""
        rows = self.samples_per_command + (1 if self.gap_s > 0.0 else 0)
        ok = [k for k, r in enumerate(runs) if r.success and len(r.state) == rows]
        track, remaining = np.full(len(runs), math.inf), np.full(len(runs), math.inf)
        if ok:
            p = np.stack([runs[k].state[:, 0:2] for k in ok])  # (runs, poses, 2)
            dx, dy = target[0] - start[0], target[1] - start[1]
            norm = math.hypot(dx, dy)
            e = ((p[..., 0] - start[0]) * dy - (p[..., 1] - start[1]) * dx) / norm if norm > 0.0 else np.zeros(p.shape[:2])
            track[ok] = np.abs(e).mean(axis=1)
            dist = np.hypot(p[..., 0] - target[0], p[..., 1] - target[1])
            remaining[ok] = np.where((dist <= self.reach_radius_m).any(axis=1), 0.0, dist[:, -1] - self.reach_radius_m)
        return track, remaining

    def _cost(self, track: np.ndarray, remaining: np.ndarray) -> np.ndarray:
        """``track + time_weight * remaining`` [m]; inf for a failed run (also at weight 0)."""
        return np.where(np.isfinite(track), track + self.time_weight * np.where(np.isfinite(remaining), remaining, 0.0), math.inf)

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
        kept = order[: self.horizon_candidates]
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

    def _jacobian(self, amplitudes_deg: tuple[float, float, float], period: float, state0: np.ndarray, end: np.ndarray) -> np.ndarray:
        """d(end position)/d(parameters), shape (2, 2 + 3) or fewer: [m/N] for the force and
        [m] for the gain errors, by forward differences, for commanded ``amplitudes_deg``."""
        gait, wind = self._gait(amplitudes_deg), _wind_for_force(self._force)
        gaits: list[Gait] = []
        winds: list[Optional[Wind]] = []
        steps: list[float] = []
        if self.estimate_wind:
            for d in ((1.0, 0.0), (0.0, 1.0)):
                gaits.append(gait)
                winds.append(_wind_for_force(self._force + self.force_step_n * np.array(d)))
                steps.append(self.force_step_n)
        if self.estimate_gains:
            for limb in range(3):
                gaits.append(self._gait(amplitudes_deg, self._gains + _GAIN_STEP * np.eye(3)[limb]))
                winds.append(wind)
                steps.append(_GAIN_STEP)
        runs = self._predict(gaits, period, None, state0, winds)
        columns = [(r.end[0:2] - end) / h if r.success else np.zeros(2) for r, h in zip(runs, steps)]
        return np.column_stack(columns)


@dataclass(frozen=True)
class CommandRecord:
    """One command as the loop issued it: ``index`` k; the measured pose it was based on
    (``t`` [s], ``x``, ``y`` [m], ``xi`` [rad]); the ``target_index`` and ``target`` [m], shape
    (2,); and the controller's ``step``."""

    index: int
    t: float
    x: float
    y: float
    xi: float
    target_index: int
    target: tuple[float, float]
    step: ControlStep


@dataclass(frozen=True)
class FollowResult:
    """A path-following run.

    ``status``: ``"completed"`` (every target reached), ``"max_commands"`` (the command limit ran
    out), ``"plant_error"`` (the plant failed; ``message`` says how) or ``"interrupted"``
    (Ctrl-C). ``samples`` (n, 4): every camera sample, columns t [s], x, y [m], xi [rad];
    ``sample_target`` (n,): the index of the target being approached at each sample;
    ``errors_m`` (n,): each sample's signed distance to its segment's line [m] (the controller's
    ``e``); ``path_errors_m`` (n,): each sample's distance to the nominal path [m] (the polyline
    from the start through every target; unlike ``errors_m`` it does not jump at corners);
    ``reached_s`` (m,): the time each reached target was reached [s]; ``commands``: one record
    per command. Metrics over ``path_errors_m`` of the samples up to completion (all of them if
    not completed): ``delta_m`` = their sum [m] (the paper's Delta = ``sum |e|``; it scales with the
    camera rate), ``mean_error_m`` and ``max_error_m`` [m]; ``completion_s`` = time from the first sample to
    reaching the last target [s] (nan if not completed); ``command_mean_error_m`` = mean
    ``path_errors_m`` of the poses the commands were based on [m] (once per command, so free of
    the body's back-and-forth within a cycle that the camera-rate metrics include)."""

    status: str
    message: str
    path: WaypointPath
    start: tuple[float, float]
    reach_radius: float
    samples: np.ndarray
    sample_target: np.ndarray
    errors_m: np.ndarray
    path_errors_m: np.ndarray
    reached_s: np.ndarray
    commands: list[CommandRecord]
    delta_m: float
    mean_error_m: float
    max_error_m: float
    completion_s: float
    command_mean_error_m: float

    @property
    def completed(self) -> bool:
        return self.status == "completed"

    @property
    def n_commands(self) -> int:
        return len(self.commands)

    @property
    def position(self) -> np.ndarray:
        """Measured positions [m], shape (n, 2)."""
        return self.samples[:, 1:3]

    def nominal(self) -> np.ndarray:
        """The nominal path [m], shape (len(path) + 1, 2): the start, then the targets."""
        return np.vstack([np.asarray(self.start).reshape(1, 2), self.path.targets])

    def write_csv(self, file: Union[str, Path]) -> Path:
        """Writes the run to ``file`` (.csv) in the run-log layout of ``tripedal run`` (every
        camera sample, every command and controller decision; SI units, angles in radians
        except the amplitudes in degrees), which ``tripedal plot-run`` and
        :func:`tripedal.hardware.read_run_log` read; a file that cannot be written raises
        DataFileError."""
        from .hardware.runlog import write_follow_log

        return write_follow_log(self, check.output_path("file", file, (".csv",)))

    def plot(self, ax: Optional[Axes] = None, *, path: Optional[PathLike] = None, wind: Optional[Any] = None, title: Optional[str] = None) -> Axes:
        """The measured path [cm] against the nominal one, the pose at each command emphasised,
        start, targets and (given ``wind``, e.g. a WindField) a wind arrow: see
        :func:`tripedal.figures.plot_follow`. Written to ``path`` if given. Returns the Axes."""
        from .figures import plot_follow

        return plot_follow(self, ax, path=path, wind=wind, title=title)

    def animate(self, path: PathLike, *, wind: Optional[Any] = None, **kwargs: Any) -> AnimationStats:
        """Writes an animation (.gif, or .mp4 with ffmpeg) of the measured poses over the
        nominal path and targets: see :func:`tripedal.drawing.animate_follow`. Returns
        AnimationStats."""
        from .drawing import animate_follow

        return animate_follow(self, path, wind=wind, **kwargs)

    def to_pandas(self) -> pd.DataFrame:
        """A pandas DataFrame, one row per camera sample: see :func:`tripedal.export.follow_frame`."""
        from .export import follow_frame

        return follow_frame(self)


def follow_path(
    plant: Plant,
    path: WaypointPath,
    controller: Controller,
    *,
    max_commands: int = 200,
    reach_radius: float = 0.015,
    on_command: Optional[Callable[[CommandRecord], None]] = None,
    on_sample: Optional[Callable[[CameraSample], None]] = None,
) -> FollowResult:
    """Drives ``plant`` along ``path`` with ``controller`` until the last target is reached or
    ``max_commands`` commands have run.

    A target counts as reached at the first camera sample within ``reach_radius`` [m] (default
    1.5 cm, as in the authors' code); the controller switches to the next target at the next
    command. ``on_sample`` sees every camera sample as it arrives (including the initial
    ``observe()``), ``on_command`` every command just before the plant executes it. A
    :class:`~tripedal.plant.PlantError` or Ctrl-C ends the run early with everything measured so
    far in the result; before the first sample there is nothing to keep, and they are raised.
    """
    if not all(callable(getattr(plant, m, None)) for m in ("observe", "execute")) or not hasattr(plant, "command_period"):
        raise InvalidParameterError.of("plant", plant, "a tripedal.plant.Plant (observe(), execute(amplitudes_deg), command_period)")
    check.instance("path", path, WaypointPath, "a tripedal.paths.WaypointPath")
    check.instance("controller", controller, Controller, "a tripedal.Controller")
    max_commands = check.integer("max_commands", max_commands, minimum=1)
    reach_radius = check.positive("reach_radius", reach_radius, "m")
    period = check.positive("plant.command_period", plant.command_period, "s")
    for name, callback in (("on_command", on_command), ("on_sample", on_sample)):
        if callback is not None and not callable(callback):
            raise InvalidParameterError.of(name, callback, "a function or None")
    controller.check_directions()
    controller.reset()

    targets = path.targets
    samples: list[CameraSample] = []
    sample_target: list[int] = []
    errors: list[float] = []
    reached: list[float] = []
    commands: list[CommandRecord] = []
    decided_at: list[int] = []  # index of the sample each command was based on
    i = 0  # index of the target being approached
    line: tuple[tuple[float, float], tuple[float, float]] = ((0.0, 0.0), (0.0, 0.0))

    def take(s: CameraSample) -> None:
        # Reach is tested on every sample; the error is measured against the segment in force
        # (after the last target, against the last segment).
        nonlocal i, line
        while i < len(targets) and math.hypot(s.x - targets[i][0], s.y - targets[i][1]) <= reach_radius:
            reached.append(s.t)
            if i + 1 < len(targets):
                line = (line[1], (float(targets[i + 1][0]), float(targets[i + 1][1])))
            i += 1
        samples.append(s)
        sample_target.append(i)
        errors.append(_line_error((s.x, s.y), line[0], line[1]))
        if on_sample is not None:
            on_sample(s)

    status, message = "max_commands", f"the last target was not reached within {max_commands} commands"
    try:
        first = plant.observe()
        line = ((first.x, first.y), (float(targets[0][0]), float(targets[0][1])))
        take(first)
        for k in range(max_commands):
            if i >= len(targets):
                break
            pose = samples[-1]
            target = line[1]
            step = controller.step(pose, line[0], target, i, period)
            decided_at.append(len(samples) - 1)
            record = CommandRecord(k, pose.t, pose.x, pose.y, pose.xi, i, target, step)
            commands.append(record)
            if on_command is not None:
                on_command(record)
            for s in plant.execute(step.amplitudes_deg):
                take(s)
    except PlantError as e:
        status, message = "plant_error", str(e)
    except KeyboardInterrupt:
        if not samples:
            raise  # nothing measured to keep: Ctrl-C stays Ctrl-C
        status, message = "interrupted", "interrupted by the user"
    if not samples:
        raise PlantError(f"the plant gave no camera sample: {message}")
    if i >= len(targets):
        status, message = "completed", f"reached all {len(targets)} targets"
    table = np.array([[s.t, s.x, s.y, s.xi] for s in samples], dtype=float).reshape(-1, 4)
    err = np.asarray(errors, dtype=float)
    n_metric = len(samples)
    if status == "completed":
        n_metric = int(np.searchsorted(table[:, 0], reached[-1], side="right"))
    nominal = np.vstack([table[0:1, 1:3], targets])
    path_err = path_distance(table[:, 1:3], nominal)
    used = path_err[:n_metric]
    return FollowResult(
        status=status,
        message=message,
        path=path,
        start=(float(table[0, 1]), float(table[0, 2])),
        reach_radius=reach_radius,
        samples=table,
        sample_target=np.asarray(sample_target, dtype=int),
        errors_m=err,
        path_errors_m=path_err,
        reached_s=np.asarray(reached, dtype=float),
        commands=commands,
        delta_m=float(used.sum()),
        mean_error_m=float(used.mean()),
        max_error_m=float(used.max()),
        completion_s=float(reached[-1] - table[0, 0]) if status == "completed" else math.nan,
        command_mean_error_m=float(path_err[decided_at].mean()) if decided_at else math.nan,
    )
