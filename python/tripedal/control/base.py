"""The controller protocol: what :func:`~tripedal.control.follow_path` calls on a controller
(:class:`Controller`), the decision it returns (:class:`ControlStep`), and the checked gait
selection the built-in controllers share.

The built-in controllers are siblings, each with only its own settings (a frozen dataclass):
:class:`~tripedal.control.pi.PIController` (:class:`~tripedal.control.pi.PISettings`),
:class:`~tripedal.control.pi.BasicController` (:class:`~tripedal.control.pi.BasicSettings`) and
:class:`~tripedal.control.mpc.ModelPredictiveController`
(:class:`~tripedal.control.mpc.MPCSettings`). Their modules register them here, so that
:meth:`Controller.pi`, :meth:`Controller.basic` and :meth:`Controller.mpc` build them without
this module importing the modules that build on it.
"""

from __future__ import annotations

import abc
import math
from collections.abc import Sequence
from dataclasses import dataclass, fields
from typing import TYPE_CHECKING, Any, Callable, Optional, cast

import numpy as np

from .. import _validation as check
from ..exceptions import InvalidParameterError, _short
from ..gaits import Amplitudes
from ..plant import CameraSample
from ..selection import Selector, map_selector

if TYPE_CHECKING:  # the factories' return types: names only, the modules import this one
    from .mpc import ModelPredictiveController
    from .pi import BasicController, PIController

__all__ = ["ControlStep", "Controller", "default_selector"]


def default_selector() -> Selector:
    """The shipped gait selection: Table II zones and the inverse of the default M_avg."""
    return map_selector()


@dataclass(frozen=True)
class ControlStep:
    """One controller decision. ``theta_d_deg`` desired direction (body frame) [deg];
    ``error_m`` signed line error [m]; ``integral_m_s`` the clamped ``Ts sum e`` [m s] (0 for
    the model-predictive follower, which has none); ``correction_deg`` the clamped ``Kp e + Ki
    I`` [deg] (the model-predictive follower's: its chosen direction minus ``theta_D``);
    ``theta_pi_deg`` = ``theta_D + correction`` wrapped to [0, 360) [deg], the commanded
    direction; ``amplitudes_deg`` [deg], shape (N,), one per limb."""

    theta_d_deg: float
    error_m: float
    integral_m_s: float
    correction_deg: float
    theta_pi_deg: float
    amplitudes_deg: tuple[float, ...]


#: The built-in controllers by their constructor's name ("pi", "basic", "mpc"): the class, built
#: from its settings, and the settings' class. Filled by the modules that define them.
_KINDS: dict[str, tuple[Callable[[Any], Controller], type]] = {}


def _register(kind: str, controller: Callable[[Any], Controller], settings: type) -> None:
    """Makes :meth:`Controller.<kind>` build ``controller(settings(**fields))``."""
    _KINDS[kind] = (controller, settings)


def _build(kind: str, given: dict[str, Any], named: dict[str, Any]) -> Controller:
    """The ``kind`` controller of the settings ``named`` (the constructor's own parameters) and
    ``given`` (its ``**settings``); a setting the controller does not have is refused by name."""
    controller, settings = _KINDS[kind]
    allowed = tuple(f.name for f in fields(settings) if f.name not in named)
    for name in given:
        if name not in allowed:
            raise InvalidParameterError.of(name, given[name], f"not a setting of Controller.{kind}: allowed are " + ", ".join(allowed))
    return controller(settings(**named, **given))


def _check_select(select: Any) -> None:
    """Refuses a gait selection ``select`` that is neither a function nor None."""
    if select is not None and not callable(select):
        raise InvalidParameterError.of("select", select, "a function theta_deg -> one amplitude per limb [deg], or None (the shipped map)")


def _checked_decision(
    pose: Any, line_start: Any, target: Any, segment: Any, period: Any
) -> tuple[CameraSample, tuple[float, float], tuple[float, float], int, float]:
    """The arguments of :meth:`Controller.decide`, checked (in this order, as the loop's
    controller always checked them)."""
    checked_pose = check.instance("pose", pose, CameraSample, "a tripedal.CameraSample")
    checked_target = check.pair("target", target, "m")
    checked_start = check.pair("line_start", line_start, "m")
    checked_segment = check.integer("segment", segment, minimum=0)
    return checked_pose, checked_start, checked_target, checked_segment, check.positive("period", period, "s")


class Controller(abc.ABC):
    """A path controller: what :func:`~tripedal.control.follow_path` calls. Before a run the
    loop calls :meth:`check_directions` and :meth:`reset`; at each command :meth:`step`:
    :meth:`observe` the pose the previous command ended at (its outcome), then :meth:`decide`
    the next command from the same pose and the path state (the segment's start and target, its
    index, the command period).

    The constructors :meth:`pi`, :meth:`basic` and :meth:`mpc` build the built-in controllers.
    A controller of one's own subclasses Controller and implements :meth:`reset` and
    ``_decide`` (and ``_observe`` if it learns from outcomes, ``_check_directions`` if it can
    refuse directions): they take the arguments of :meth:`decide`, :meth:`observe` and
    :meth:`check_directions` after these have checked them.
    """

    @staticmethod
    def pi(kp_deg_per_cm: float = 15.0, ki_deg_per_cm: float = 1.0, select: Optional[Selector] = None, **settings: Any) -> PIController:
        """The paper's PI controller (15 deg/cm, 1 deg/(cm s)): a
        :class:`~tripedal.control.pi.PIController`; ``settings`` are the other fields of
        :class:`~tripedal.control.pi.PISettings` (``integral_limit_deg``,
        ``max_correction_deg``, ``integral_at_switch``, ``adaptive_friction``, ``gait_map``,
        ``escape_stalls``, ``stall_window``, ``stall_progress_m``, ``stuck_limbs``,
        ``impaired_map``, ``diagnose``, ``fault``): ``stuck_limbs={2: 0.0}`` plans around a
        failed servo, ``diagnose=True`` watches for one."""
        return cast("PIController", _build("pi", settings, {"kp_deg_per_cm": kp_deg_per_cm, "ki_deg_per_cm": ki_deg_per_cm, "select": select}))

    @staticmethod
    def basic(select: Optional[Selector] = None) -> BasicController:
        """The paper's basic position update, steering at the target without error
        compensation: a :class:`~tripedal.control.pi.BasicController`."""
        return cast("BasicController", _build("basic", {}, {"select": select}))

    @staticmethod
    def mpc(select: Optional[Selector] = None, **settings: Any) -> ModelPredictiveController:
        """The model-predictive, time-aware follower: a
        :class:`~tripedal.control.mpc.ModelPredictiveController`; ``settings`` are the other
        fields of :class:`~tripedal.control.mpc.MPCSettings` (``time_weight``,
        ``direction_step_deg``, ``step_scales``, ``short_step_within_m``, ``reach_radius_m``,
        ``samples_per_command``, ``gap_s``, ``horizon``, ``horizon_candidates``,
        ``estimate_wind``, ``surface``, ``estimate_gains``, ``gain_prior_sd``, ``forgetting``,
        ``force_step_n``, ``residual_sd_m``, ``max_force_n``, ``robot``, ``frequency``,
        ``options``)."""
        return cast("ModelPredictiveController", _build("mpc", settings, {"select": select}))

    @abc.abstractmethod
    def reset(self) -> None:
        """Forgets what the controller learnt (the loop calls it before every run)."""

    @abc.abstractmethod
    def _decide(self, pose: CameraSample, line_start: tuple[float, float], target: tuple[float, float], segment: int, period: float) -> ControlStep:
        """:meth:`decide` with checked arguments."""

    def _observe(self, pose: CameraSample) -> None:
        """:meth:`observe` with a checked pose; a controller that learns nothing ignores it."""
        return None

    def _check_directions(self, step_deg: float) -> None:
        """:meth:`check_directions` with a checked step [deg]; a controller without gait
        selection has nothing to check."""
        return None

    def decide(self, pose: CameraSample, line_start: Sequence[float], target: Sequence[float], segment: int, period: float) -> ControlStep:
        """The next command from the measured ``pose`` towards ``target`` [m], shape (2,), on
        the segment that starts at ``line_start`` [m]; ``segment`` is the target's index (a
        change is a target switch) and ``period`` [s] the command period ``Ts``."""
        return self._decide(*_checked_decision(pose, line_start, target, segment, period))

    def observe(self, pose: CameraSample) -> None:
        """The outcome of the last command decided: the measured ``pose`` it ended at, the one
        the next decision is based on (the loop reports it just before that decision)."""
        self._observe(check.instance("pose", pose, CameraSample, "a tripedal.CameraSample"))

    def step(self, pose: CameraSample, line_start: Sequence[float], target: Sequence[float], segment: int, period: float) -> ControlStep:
        """One command as the loop runs it: :meth:`observe` the ``pose``, then :meth:`decide`
        from it (same arguments)."""
        args = _checked_decision(pose, line_start, target, segment, period)
        self._observe(args[0])
        return self._decide(*args)

    def check_directions(self, step_deg: float = 5.0) -> None:
        """Raises InvalidParameterError unless the controller can command every direction on a
        ``step_deg`` [deg] grid over [0, 360) (the loop checks before the first command)."""
        step = check.positive("step_deg", step_deg, "deg")
        check.size_budget("step_deg", 360.0 / step, budget=1e6, what="directions")
        self._check_directions(step)


class _Selecting(Controller):
    """A controller that commands directions through gait selection ``select`` (a function
    ``theta_deg -> (a1, ..., aN)`` [deg], one per limb); what it returns is checked."""

    def __init__(self, select: Selector) -> None:
        self._select = select

    def __repr__(self) -> str:
        return f"{type(self).__name__}({getattr(self, 'settings', '')!r})"

    def amplitudes(self, theta_deg: float) -> Amplitudes:
        """Gait selection for ``theta_deg`` [deg, body frame], checked: 3 to 12 finite amplitudes (one per limb)
        within the servo's +-90 deg, else InvalidParameterError naming the direction."""
        return self._amplitudes(check.finite("theta_deg", theta_deg, "deg"))

    def _amplitudes(self, theta_deg: float) -> Amplitudes:
        # The selection is the user's function: its answer is checked at every call.
        try:
            raw = self._select(theta_deg)
        except InvalidParameterError as e:
            raise InvalidParameterError(
                f"gait selection cannot reach commanded direction {theta_deg:.2f} deg: {e}", e.name or "select", e.value, e.allowed
            ) from None
        try:
            a = check.limb_values("amplitudes_deg", raw, "deg")
        except InvalidParameterError:
            a = (math.nan,)
        if not all(abs(v) <= 90.0 for v in a):
            raise InvalidParameterError(
                f"gait selection for commanded direction {theta_deg:.2f} deg returned {_short(raw)}: "
                "allowed are finite amplitudes within +-90 deg, one per limb (3 to 12)",
                "select",
                _short(raw),
                "finite amplitudes within +-90 deg, one per limb (3 to 12)",
            )
        return a

    def _check_directions(self, step_deg: float) -> None:
        for theta in np.arange(0.0, 360.0, step_deg):
            self._amplitudes(float(theta))
