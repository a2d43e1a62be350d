"""The paper's PI path controller and its basic position update.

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

Choices the paper leaves open (documented defaults of :class:`PISettings`):

* At a target switch the integral is reset to zero (``integral_at_switch="reset"``): the error
  is then measured against a different line, and a world-frame disturbance such as wind needs a
  different correction on every side of the path. ``"keep"`` carries it over.
* Anti-windup: the sum is clamped so that ``|Ki I| <= integral_limit_deg`` (default 30 deg).
* The whole correction ``Kp e + Ki I`` is clamped to ``+-max_correction_deg`` (default 60 deg),
  so the robot always keeps at least half its speed towards the target (a larger bound, such as
  90 deg, lets a robot pushed far off the line by wind crawl along the line away from it).

The basic position update of the paper (:class:`BasicController`) is the same decision with
``Kp = Ki = 0``: it steers at the target.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Optional

from .. import _validation as check
from ..angles import _wrap_deg, signed_deg
from ..command import check_stuck_limbs
from ..exceptions import InvalidParameterError
from ..gait_map import GaitMap, ImpairedMap, build_impaired_map
from ..gaits import Amplitudes, limb_angles_deg, translation
from ..paths import _line_error
from ..plant import CameraSample
from ..selection import AdaptiveFrictionSelector, ImpairedSelector, Selector
from .base import ControlStep, _check_select, _register, _Selecting, default_selector
from .diagnosis import Diagnosis, FaultDetector, FaultSettings

__all__ = ["BasicController", "BasicSettings", "PIController", "PISettings"]

_M_PER_CM = 0.01


@dataclass(frozen=True)
class PISettings:
    """Settings of the paper's PI path controller (:class:`PIController`).

    ``kp_deg_per_cm`` [deg/cm] >= 0, default 15; ``ki_deg_per_cm`` [deg/(cm s)] >= 0, default 1;
    ``integral_limit_deg`` [deg] >= 0, anti-windup bound on ``|Ki I|``, default 30;
    ``max_correction_deg`` [deg] in [0, 180], bound on ``|Kp e + Ki I|``, default 60;
    ``integral_at_switch`` ``"reset"`` (default) or ``"keep"``: what the integral does when the
    target changes; ``select``: gait selection, default (None)
    :func:`~tripedal.control.default_selector`.
    ``adaptive_friction`` (default False): select through ``gait_map`` (None: the shipped map)
    at the friction estimated from the last commands' measured directions and steps instead of
    M_avg (:class:`~tripedal.selection.AdaptiveFrictionSelector`, the controller's
    ``friction_selector``; exclusive with ``select``). The controller observes each command
    itself, from the pose it was decided on to the pose the next one is, so it runs unchanged
    on any plant.
    ``escape_stalls`` (default False): when the distance to the target has shrunk by less than
    ``stall_progress_m`` [m per command] (default 0.004) over the last ``stall_window``
    commands (default 3) of one segment, the next ``stall_window`` commands are the translation
    gait towards the limb nearest the desired direction then (alpha = 0, limbs at +-30 deg), the
    only gaits that carry the robot across a boundary between two materials as different as
    0.33 and 0.88 (omnidirectional gaits stall a few cm before it); then gait selection resumes.
    ``stuck_limbs`` (default None): the robot's failed servos, ``{limb from 1: angle [deg]}``:
    the controller builds the map of the commands left (:func:`~tripedal.gait_map.build_impaired_map`
    on ``fault``'s robot, command and amplitude grid) and plans with it
    (:class:`~tripedal.selection.ImpairedSelector`: two commands alternated across the gap the
    stuck limb leaves); or ``impaired_map``, such a map already built (its stuck limbs).
    ``diagnose`` (default False): a controller not told of a fault watches for one
    (:class:`~tripedal.control.diagnosis.FaultDetector` with ``fault``'s settings) and, once it
    finds a limb stuck, plans around it as above (``diagnosis`` says what it found and when).
    ``fault``: what the controller knows of the robot for both
    (:class:`~tripedal.control.diagnosis.FaultSettings`). All three are exclusive with
    ``select``, ``adaptive_friction`` and ``escape_stalls`` (whose gaits need every limb).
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
    stuck_limbs: Optional[Mapping[int, float]] = None
    impaired_map: Optional[ImpairedMap] = field(default=None, repr=False)
    diagnose: bool = False
    fault: FaultSettings = field(default_factory=FaultSettings)

    def __post_init__(self) -> None:
        def store(name: str, value: object) -> None:
            object.__setattr__(self, name, value)

        store("kp_deg_per_cm", check.non_negative("kp_deg_per_cm", self.kp_deg_per_cm, "deg/cm"))
        store("ki_deg_per_cm", check.non_negative("ki_deg_per_cm", self.ki_deg_per_cm, "deg/(cm s)"))
        store("integral_limit_deg", check.non_negative("integral_limit_deg", self.integral_limit_deg, "deg"))
        store("max_correction_deg", check.in_range("max_correction_deg", self.max_correction_deg, 0.0, 180.0, "deg"))
        store("integral_at_switch", check.choice("integral_at_switch", self.integral_at_switch, ("reset", "keep")))
        for name in ("adaptive_friction", "escape_stalls"):
            store(name, check.flag(name, getattr(self, name)))
        store("stall_window", check.integer("stall_window", self.stall_window, minimum=1, maximum=1000, unit="commands"))
        store("stall_progress_m", check.non_negative("stall_progress_m", self.stall_progress_m, "m per command"))
        if self.gait_map is not None:
            check.instance("gait_map", self.gait_map, GaitMap, "a tripedal.GaitMap or None (the shipped map)")
        if self.adaptive_friction and self.select is not None:
            raise InvalidParameterError.of(
                "select", self.select, "None with adaptive_friction=True (it selects through the estimated friction's map)"
            )
        if not self.adaptive_friction and self.gait_map is not None:
            raise InvalidParameterError.of("gait_map", "a GaitMap", "None unless adaptive_friction=True (give select=map_selector(gait_map))")
        _check_select(self.select)
        store("diagnose", check.flag("diagnose", self.diagnose))
        check.instance("fault", self.fault, FaultSettings, "a tripedal.control.FaultSettings")
        if self.impaired_map is not None:
            check.instance("impaired_map", self.impaired_map, ImpairedMap, "a tripedal.gait_map.ImpairedMap or None")
        if self.stuck_limbs is not None:
            store("stuck_limbs", check_stuck_limbs("stuck_limbs", self.stuck_limbs, self.fault.n_limbs))
            if self.impaired_map is not None and self.impaired_map.stuck_limbs != self.stuck_limbs:
                raise InvalidParameterError.of("impaired_map", f"a map of stuck limbs {self.impaired_map.stuck_limbs}", f"one of {self.stuck_limbs}")
        told = self.stuck_limbs is not None or self.impaired_map is not None
        if told or self.diagnose:
            what = "stuck_limbs or impaired_map" if told else "diagnose=True"
            for name in ("select", "adaptive_friction", "escape_stalls"):
                if getattr(self, name) not in (None, False):
                    raise InvalidParameterError.of(name, getattr(self, name), f"None or False with {what} (it plans with the impaired map)")
        if told and self.diagnose:
            raise InvalidParameterError.of("diagnose", True, "False with stuck_limbs or impaired_map (the fault is known)")


class PIController(_Selecting):
    """The paper's PI path controller (stateful: it holds the integral), with ``settings``
    (default :class:`PISettings`: the paper's gains and the shipped gait selection)."""

    def __init__(self, settings: Optional[PISettings] = None) -> None:
        self.settings = PISettings() if settings is None else check.instance("settings", settings, PISettings, "a PISettings or None")
        s = self.settings
        self._friction = AdaptiveFrictionSelector(s.gait_map) if s.adaptive_friction else None
        self._impaired: Optional[ImpairedSelector] = None
        if s.impaired_map is not None or s.stuck_limbs is not None:
            self._impaired = ImpairedSelector(s.impaired_map if s.impaired_map is not None else _impaired_map(s.fault, s.stuck_limbs or {}))
        self._detector = FaultDetector(s.fault) if s.diagnose else None
        self._healthy_select = self._friction if self._friction is not None else default_selector() if s.select is None else s.select
        super().__init__(self._impaired if self._impaired is not None else self._healthy_select)
        self._escape_limb = 0
        self.reset()

    @property
    def integral_m_s(self) -> float:
        """The current integral ``Ts sum e`` [m s]."""
        return self._integral

    @property
    def impaired_selector(self) -> Optional[ImpairedSelector]:
        """The planner around stuck limbs, when told of them or once a fault was diagnosed, else None."""
        return self._impaired

    @property
    def diagnosis(self) -> Optional[Diagnosis]:
        """With ``diagnose=True``: the fault believed in this run (limb, angle, after how many
        commands), None while none is; None without ``diagnose``."""
        return None if self._detector is None else self._detector.diagnosis

    @property
    def diagnoses(self) -> list[Diagnosis]:
        """With ``diagnose=True``: every diagnosis of this run in order, the first when the
        fault was noticed, the later ones revisions; empty without ``diagnose``."""
        return [] if self._detector is None else list(self._detector.diagnoses)

    @property
    def friction_selector(self) -> Optional[AdaptiveFrictionSelector]:
        """The friction estimator and selector with ``adaptive_friction=True`` (its
        ``mu_history`` [-] holds the estimate behind each selection), else None."""
        return self._friction

    def reset(self) -> None:
        """Forgets the integral, the current segment and what adaptive friction observed (call
        before a new run)."""
        self._integral = 0.0
        self._segment: Optional[int] = None
        self._last_command: Optional[tuple[CameraSample, Amplitudes, float]] = None
        self._progress: deque[tuple[int, float]] = deque(maxlen=self.settings.stall_window + 1)
        self._escaping = 0
        if self._friction is not None:
            self._friction.clear()
        if self._detector is not None:
            # a new run: healthy until shown otherwise
            self._detector.clear()
            self._impaired = None
            self._select = self._healthy_select
        if self._impaired is not None:
            self._impaired.clear()

    def _observe(self, pose: CameraSample) -> None:
        # Adaptive friction learns from the last command: from the pose it was decided on to this one.
        if self._friction is not None and self._last_command is not None:
            start, amplitudes, period = self._last_command
            self._friction.observe(amplitudes, start, pose, duration_s=period)
        if self._impaired is not None and self._last_command is not None:
            start, amplitudes, _ = self._last_command
            self._impaired.observe(amplitudes, start, pose)
        if self._detector is not None and self._last_command is not None:
            start, amplitudes, _ = self._last_command
            before = self._detector.diagnosis
            found = self._detector.observe(amplitudes, start, pose)
            if found is not None and found is not before:  # a first or a revised diagnosis
                self._impaired = ImpairedSelector(_impaired_map(self.settings.fault, {found.limb: found.angle_deg}))
                self._select = self._impaired

    def _escape_gait(self, pose: CameraSample, target: Sequence[float], segment: int, theta_d: float) -> Optional[tuple[float, Amplitudes]]:
        """(direction [deg], amplitudes [deg]) of the translation gait that replaces the
        selection while escaping a stall, else None."""
        s = self.settings
        if not s.escape_stalls:
            return None
        self._progress.append((segment, math.hypot(target[0] - pose.x, target[1] - pose.y)))
        if self._escaping > 0:
            self._escaping -= 1
        elif len(self._progress) > s.stall_window and len({k for k, _ in self._progress}) == 1:
            if self._progress[0][1] - self._progress[-1][1] < s.stall_window * s.stall_progress_m:
                self._escaping = s.stall_window
                self._progress.clear()
                # One limb for the whole escape: re-choosing it each command zig-zags between
                # two limbs 60 deg either side of a target behind the robot.
                limbs = limb_angles_deg(self._n_limbs())
                self._escape_limb = min(range(len(limbs)), key=lambda k: abs(signed_deg(theta_d - limbs[k])))
        if self._escaping == 0:
            return None
        n = self._n_limbs()
        return limb_angles_deg(n)[self._escape_limb], translation(self._escape_limb + 1, n_limbs=n).amplitudes_deg

    def _n_limbs(self) -> int:
        """The robot's limbs, as many as the commands the selection gives (3 before the first)."""
        return 3 if self._last_command is None else len(self._last_command[1])

    def _decide(self, pose: CameraSample, line_start: tuple[float, float], target: tuple[float, float], segment: int, period: float) -> ControlStep:
        s = self.settings
        bearing = math.degrees(math.atan2(target[1] - pose.y, target[0] - pose.x))
        theta_d = _wrap_deg(bearing - math.degrees(pose.xi))
        e = _line_error((pose.x, pose.y), line_start, target)
        if self._segment is not None and segment != self._segment and s.integral_at_switch == "reset":
            self._integral = 0.0
        self._segment = segment
        self._integral += e * period
        if s.ki_deg_per_cm > 0:
            bound = s.integral_limit_deg / s.ki_deg_per_cm * _M_PER_CM
            self._integral = min(max(self._integral, -bound), bound)
        correction = (s.kp_deg_per_cm * e + s.ki_deg_per_cm * self._integral) / _M_PER_CM
        correction = min(max(correction, -s.max_correction_deg), s.max_correction_deg)
        theta_pi = _wrap_deg(theta_d + correction)
        escape = self._escape_gait(pose, target, segment, theta_d)
        if escape is None:
            amplitudes = self._amplitudes(theta_pi)
        else:
            theta_pi, amplitudes = escape
        self._last_command = (pose, amplitudes, period)
        return ControlStep(theta_d, e, self._integral, correction, theta_pi, amplitudes)


@dataclass(frozen=True)
class BasicSettings:
    """Settings of the paper's basic position update (:class:`BasicController`): ``select``,
    its gait selection (default None: :func:`~tripedal.control.default_selector`)."""

    select: Optional[Selector] = None

    def __post_init__(self) -> None:
        _check_select(self.select)


class BasicController(_Selecting):
    """The paper's basic position update with ``settings`` (default :class:`BasicSettings`):
    it steers at the target, without error compensation. Its decisions are the PI's with
    ``Kp = Ki = 0`` (their ``integral_m_s`` still reports ``Ts sum e`` [m s], unused)."""

    def __init__(self, settings: Optional[BasicSettings] = None) -> None:
        self.settings = BasicSettings() if settings is None else check.instance("settings", settings, BasicSettings, "a BasicSettings or None")
        self._pi = PIController(PISettings(kp_deg_per_cm=0.0, ki_deg_per_cm=0.0, select=self.settings.select))
        super().__init__(self._pi._select)

    def reset(self) -> None:
        """Forgets the current segment (call before a new run)."""
        self._pi.reset()

    def _decide(self, pose: CameraSample, line_start: tuple[float, float], target: tuple[float, float], segment: int, period: float) -> ControlStep:
        return self._pi._decide(pose, line_start, target, segment, period)


def _impaired_map(fault: FaultSettings, stuck_limbs: Mapping[int, float]) -> ImpairedMap:
    """The map of the commands left to ``fault``'s robot with ``stuck_limbs``."""
    return build_impaired_map(
        fault.robot,
        stuck_limbs,
        amplitudes_deg=fault.command_grid_deg,
        per_command=fault.per_command,
        frequency=fault.frequency,
        options=fault.options,
        progress=False,
    )


_register("pi", PIController, PISettings)
_register("basic", BasicController, BasicSettings)
