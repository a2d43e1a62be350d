"""The robot, its gaits, wind, solver options, and simulation (a typed facade over the Rust core).

SI units throughout; angles given in degrees carry ``_deg`` in their names.
State columns are ``x, y, vx, vy, xi, omega`` (m, m, m/s, m/s, rad, rad/s).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Optional, TypeVar, Union

import numpy as np

from . import _core
from . import _validation as check
from .exceptions import IntegrationError, InvalidParameterError
from .surface import Surface, check_robot_on

if TYPE_CHECKING:  # the TypedDicts exist only in the stub _core.pyi; pandas is optional
    from pathlib import Path

    import pandas as pd
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from ._core import EventDict, GaitDict, OptionsDict, ProblemDict, RobotDict, SteadyStateDict, WindDict
    from .drawing import AnimationStats
    from .plotting import PathLike

__all__ = [
    "METHODS",
    "STATE_COLUMNS",
    "AtTime",
    "Event",
    "Gait",
    "HeadingCrossing",
    "IntegrationError",
    "InvalidParameterError",
    "ReachPoint",
    "Robot",
    "SolverOptions",
    "SteadyState",
    "Trajectory",
    "Wind",
    "simulate",
    "simulate_batch",
]

#: Names of the state's columns: x, y [m], vx, vy [m/s], xi [rad], omega [rad/s].
STATE_COLUMNS = ("x", "y", "vx", "vy", "xi", "omega")
#: The integrators of :class:`SolverOptions` ``method``.
METHODS = ("auto", "rk45", "rodas5p", "bdf")

Triple = tuple[float, float, float]

#: Most actuation cycles the runs of one call may span between them when every accepted step
#: is output (``t_eval=None``): a stick-slip cycle takes 1e2-1e5 steps, each a row of 22 floats,
#: so more needs ``t_eval``. (The rows themselves are bounded too: a run that would output more
#: than ``tripedal._core.OUTPUT_ROW_BUDGET`` between them stops with status -8.)
EVERY_STEP_CYCLES = 1000
#: Floats per output row: t, the state (6), normal forces (3), contact points (3 x 2), limb
#: angles (3) and rates (3).
_ROW_VALUES = 22


_D = TypeVar("_D")


def _replace(obj: _D, changes: dict[str, Any]) -> _D:
    """``dataclasses.replace``, with an unknown field refused as InvalidParameterError naming it."""
    check.keywords(f"{type(obj).__name__}.replace", changes, [f.name for f in dataclasses.fields(obj)])  # type: ignore[arg-type]
    return dataclasses.replace(obj, **changes)  # type: ignore[type-var]


@dataclass(frozen=True)
class Robot:
    """Physical parameters (SI). Defaults are the paper's robot.

    ``inertia`` defaults to 1.0e-3 kg m^2: the 0.8 kg central structure as a uniform disc of
    radius ``hinge_radius`` (the 88 g of limbs are neglected, as in the paper).
    ``mu`` is one friction coefficient for all three contacts, or three (one per limb).
    ``friction_eps`` [m/s] regularises Coulomb's law, ``F = -mu N v / sqrt(|v|^2 + eps^2)``:
    smaller is closer to Coulomb (gait angles converge about 6x per decade of eps) but stiffer
    (an explicit solver's step is then limited to about ``eps`` times a mass-to-friction time).
    The default 1e-6 m/s puts the default gait map M_avg within 0.03 deg of its Coulomb limit
    (eps -> 0); the implicit methods cost about the same at any eps, "rk45" about 1/eps.
    ``com_offset`` [m] is the centre of mass relative to the geometric centre, body frame.
    """

    mass: float = 0.888
    inertia: float = 1.0e-3
    hinge_radius: float = 0.05
    limb_length: float = 0.075
    mu: Union[float, Triple] = 0.85
    friction_eps: float = 1e-6
    gravity: float = 9.81
    com_offset: tuple[float, float] = (0.0, 0.0)

    def __post_init__(self) -> None:
        _core.check_robot(self._as_core())
        _warn_unit_slips(self)

    @property
    def mu_per_limb(self) -> Triple:
        """Friction coefficient of each contact [-], shape (3,)."""
        if isinstance(self.mu, (str, bytes, dict)) or not hasattr(self.mu, "__iter__"):
            m = check.real("mu", self.mu, "-", "a finite number > 0 or three, one per limb [-]")
            return (m, m, m)
        return check.triple("mu", self.mu, "-", check_finite=False)

    def replace(self, **changes: Any) -> Robot:
        """A copy with some fields changed (validated)."""
        return _replace(self, changes)

    def to_dict(self) -> dict[str, Any]:
        """Every field as JSON-ready values (SI units, as the field names say; ``mu`` a number or
        a list of three, ``com_offset`` a list of two) plus ``"format": "tripedal.Robot/1"``."""
        from ._schema import robot_to_dict

        return robot_to_dict(self)

    @classmethod
    def from_dict(cls, d: Any) -> Robot:
        """The robot of a dict as :meth:`to_dict` writes it; keys left out take the paper's
        values, ``"format"`` (optional) must be ``"tripedal.Robot/1"``, and an unknown key or a
        bad value raises InvalidParameterError naming it."""
        from ._schema import robot_from_dict

        return robot_from_dict(d)

    def save_json(self, path: Any) -> Any:
        """Writes :meth:`to_dict` to ``path`` (.json) for :meth:`load_json` and the command
        line's ``--robot FILE``. Returns the path."""
        from ._schema import save_robot

        return save_robot(self, path)

    @classmethod
    def load_json(cls, path: Any) -> Robot:
        """The robot of a JSON file written by :meth:`save_json` (or by hand: an object of
        :meth:`from_dict`'s keys); a missing or unreadable file, malformed JSON, an unknown key
        or a bad value raises DataFileError naming the file and the key."""
        from ._schema import load_robot

        return load_robot(path)

    def _as_core(self) -> RobotDict:
        return {
            "mass": check.real("mass", self.mass, "kg"),
            "inertia": check.real("inertia", self.inertia, "kg m^2"),
            "hinge_radius": check.real("hinge_radius", self.hinge_radius, "m"),
            "limb_length": check.real("limb_length", self.limb_length, "m"),
            "mu": self.mu_per_limb,
            "friction_eps": check.real("friction_eps", self.friction_eps, "m/s"),
            "gravity": check.real("gravity", self.gravity, "m/s^2"),
            "com_offset": check.pair("com_offset", self.com_offset, "m", check_finite=False),
        }


@dataclass(frozen=True)
class Gait:
    """Periodic actuation ``phi_i(t) = offset_i + a_i sin(2 pi f t + psi_i)`` plus harmonics.

    ``amplitudes_deg`` [deg], shape (3,), limb 1 first (the lead limb at body angle 0, limbs 2
    and 3 follow CCW). ``frequency`` [Hz]; ``phases_deg`` and ``offsets_deg`` [deg], shape (3,).
    ``harmonics``: further Fourier terms, each ``(limb, k, amplitude_deg, phase_deg)`` adding
    ``amplitude sin(2 pi k f t + phase)`` to limb 1..3 (k = 1..64), so that any smooth periodic
    waveform can be given; the crate differentiates them exactly. Per limb
    ``|offset| + |a| + sum |harmonic amplitudes| <= 90`` deg, the servo's reach.
    """

    amplitudes_deg: Triple
    frequency: float = 1.0
    phases_deg: Triple = (0.0, 0.0, 0.0)
    offsets_deg: Triple = (0.0, 0.0, 0.0)
    harmonics: tuple[tuple[int, int, float, float], ...] = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, "amplitudes_deg", check.triple("amplitudes_deg", self.amplitudes_deg, "deg"))
        object.__setattr__(self, "phases_deg", check.triple("phases_deg", self.phases_deg, "deg"))
        object.__setattr__(self, "offsets_deg", check.triple("offsets_deg", self.offsets_deg, "deg"))
        object.__setattr__(self, "frequency", check.positive("frequency", self.frequency, "Hz"))
        object.__setattr__(self, "harmonics", _harmonics(self.harmonics))
        _core.check_gait(self._as_core())
        _warn_radians(self)

    @property
    def period(self) -> float:
        """One actuation cycle [s]."""
        return 1.0 / self.frequency

    def replace(self, **changes: Any) -> Gait:
        """A copy with some fields changed (validated)."""
        return _replace(self, changes)

    def _as_core(self) -> GaitDict:
        return {
            "amplitudes": _radians(self.amplitudes_deg),
            "frequency": self.frequency,
            "phases": _radians(self.phases_deg),
            "offsets": _radians(self.offsets_deg),
            "harmonics": [
                {"limb": limb - 1, "order": k, "amplitude": math.radians(a), "phase": math.radians(ph)} for limb, k, a, ph in self.harmonics
            ],
        }


#: Beyond this a robot's hinge radius or limb length [m] is implausible for this robot (the
#: paper's: R 0.05 m, l 0.075 m) and most likely centimetres or millimetres given as metres; such
#: a value is allowed, with a TripedalWarning.
PLAUSIBLE_LENGTH_M = 1.0
#: Beyond this a robot's mass [kg] is implausible (the paper's: 0.888 kg) and most likely grams
#: given as kilograms; allowed, with a TripedalWarning.
PLAUSIBLE_MASS_KG = 50.0
#: Amplitudes all within this [deg], at least two of them moving a limb (at least 0.05 deg,
#: as a gait that walks has), look like radians: pi/2 rad is the servo's whole reach, 90 deg.
RADIAN_LIKE_DEG = 1.6


def _warn_unit_slips(robot: Robot) -> None:
    for name, paper in (("hinge_radius", 0.05), ("limb_length", 0.075)):
        value = float(getattr(robot, name))
        if value > PLAUSIBLE_LENGTH_M:
            check.unit_slip(
                f"{name} = {value:g} m is implausible for this robot (the paper's: {paper:g} m): centimetres given as metres? "
                f"(lengths are in metres: {value:g} cm is {value / 100:g} m)",
                stacklevel=5,
            )
    if float(robot.mass) > PLAUSIBLE_MASS_KG:
        check.unit_slip(
            f"mass = {float(robot.mass):g} kg is implausible for this robot (the paper's: 0.888 kg): grams given as kilograms? "
            f"(masses are in kg: {float(robot.mass):g} g is {float(robot.mass) / 1000:g} kg)",
            stacklevel=5,
        )


def _warn_radians(gait: Gait) -> None:
    values = [*gait.amplitudes_deg, *(h[2] for h in gait.harmonics)]
    if sum(abs(v) >= 0.05 for v in values) >= 2 and all(abs(v) <= RADIAN_LIKE_DEG for v in values):
        shown = ", ".join(f"{v:g}" for v in gait.amplitudes_deg)
        check.unit_slip(
            f"amplitudes_deg = ({shown}) are all within {RADIAN_LIKE_DEG:g} deg: radians given as degrees? "
            f"(amplitudes are in degrees: {max(values, key=abs):g} rad is {math.degrees(max(values, key=abs)):.1f} deg)",
            stacklevel=5,
        )


def _harmonics(value: Any) -> tuple[tuple[int, int, float, float], ...]:
    if not isinstance(value, (list, tuple)):
        raise InvalidParameterError.of("harmonics", value, "a sequence of (limb 1..3, k >= 1, amplitude_deg, phase_deg)")
    check.size_budget("harmonics", len(value), budget=3 * 64, what="harmonics")
    out = []
    for j, h in enumerate(value):
        if not isinstance(h, (list, tuple)) or len(h) != 4:
            raise InvalidParameterError.of(f"harmonics[{j}]", h, "(limb 1..3, k >= 1, amplitude_deg, phase_deg)")
        limb = check.integer(f"harmonics[{j}] limb", h[0], minimum=1, maximum=3)
        k = check.integer(f"harmonics[{j}] k", h[1], minimum=1, maximum=64)
        out.append((limb, k, check.finite(f"harmonics[{j}] amplitude_deg", h[2], "deg"), check.finite(f"harmonics[{j}] phase_deg", h[3], "deg")))
    return tuple(out)


def _radians(values_deg: Triple) -> Triple:
    a, b, c = values_deg
    return math.radians(a), math.radians(b), math.radians(c)


@dataclass(frozen=True)
class Wind:
    """Wind drag ``F = 1/2 rho C_d A_d |u| u``, ``u = v_wind - v_body``.

    ``speed`` [m/s] towards ``direction_deg`` [deg, CCW from +x], at the world origin.
    ``gradient`` [1/m], shape (2,): the wind is scaled by ``max(0, 1 + gradient . p)`` at
    position ``p``. ``gust_times`` [s], shape (n,), and ``gust_velocity`` [m/s], shape (n, 2):
    a table added to the mean wind, linear between samples and held outside.
    Defaults ``density = 1.204`` kg/m^3, ``drag_coefficient = 1``, ``area = 0.02`` m^2 (the paper).
    """

    speed: float = 0.0
    direction_deg: float = 0.0
    density: float = 1.204
    drag_coefficient: float = 1.0
    area: float = 0.02
    gradient: tuple[float, float] = (0.0, 0.0)
    gust_times: Any = field(default_factory=lambda: np.zeros(0))
    gust_velocity: Any = field(default_factory=lambda: np.zeros((0, 2)))

    def __post_init__(self) -> None:
        # Checked here, so that a bad speed or direction is blamed on itself rather than on the
        # velocity the core receives.
        check.finite("speed", self.speed, "m/s")
        check.finite("direction_deg", self.direction_deg, "deg")
        object.__setattr__(self, "gradient", check.pair("gradient", self.gradient, "1/m"))
        object.__setattr__(self, "gust_times", check.array_1d("gust_times", self.gust_times, "s", check_finite=False))
        allowed = "an array of numbers, shape (n, 2) [m/s]"
        gust = check.float_array("gust_velocity", self.gust_velocity, allowed, values_per_entry=2)
        if gust.size == 0:
            gust = gust.reshape(0, 2)
        if gust.ndim != 2 or gust.shape[1] != 2:
            raise InvalidParameterError(f"gust_velocity has shape {gust.shape}: allowed is (n, 2) [m/s]", "gust_velocity", str(gust.shape), allowed)
        object.__setattr__(self, "gust_velocity", gust)
        _core.check_wind(self._as_core())

    @property
    def velocity(self) -> tuple[float, float]:
        """Mean wind velocity at the origin [m/s], shape (2,)."""
        d = math.radians(self.direction_deg)
        return (self.speed * math.cos(d), self.speed * math.sin(d))

    def _as_core(self) -> WindDict:
        return {
            "velocity": self.velocity,
            "density": check.real("density", self.density, "kg/m^3"),
            "drag_coefficient": check.real("drag_coefficient", self.drag_coefficient, "-"),
            "area": check.real("area", self.area, "m^2"),
            "gradient": self.gradient,
            "gust_times": [float(t) for t in self.gust_times],
            "gust_velocity": [(float(a), float(b)) for a, b in self.gust_velocity],
        }


@dataclass(frozen=True)
class SteadyState:
    """Ends a run at the first cycle boundary where its motion per actuation cycle repeats.

    From the second cycle on, a gait's motion per cycle seen in the body frame at the cycle's
    start repeats (a periodic steady state). A run given this setting stops at the first
    boundary ``k / f`` with ``k >= min_cycles`` where the per-cycle displacement in that frame
    changed by at most ``distance_tol_m`` [m] and the per-cycle heading change by at most
    ``angle_tol_deg`` [deg] since the previous cycle; ``Trajectory.steady_cycles`` is then ``k``,
    and every later cycle repeats the last one. Gait maps use it to stop each run early.
    The defaults sit just above the cycle-to-cycle scatter that the default solver tolerance
    (rtol 1e-6) leaves, about 5e-7 m and 5e-4 deg; tighten them with the tolerance (rtol 1e-8:
    about 1e-8 m and 1e-5 deg), or a run never finds its steady state and runs every cycle.
    """

    distance_tol_m: float = 1e-6
    angle_tol_deg: float = 1e-3
    min_cycles: int = 3

    def __post_init__(self) -> None:
        check.positive("distance_tol_m", self.distance_tol_m, "m")
        check.positive("angle_tol_deg", self.angle_tol_deg, "deg")
        check.integer("min_cycles", self.min_cycles, minimum=2)

    def _as_core(self) -> SteadyStateDict:
        return {
            "distance_tol": float(self.distance_tol_m),
            "angle_tol": math.radians(self.angle_tol_deg),
            "min_cycles": int(self.min_cycles),
        }


@dataclass(frozen=True)
class ReachPoint:
    """Terminal event: the centre of mass comes within ``radius`` [m] of ``point`` (x, y) [m].
    Not counted while the run starts inside the circle, only once it has left it. Looked for at
    every step's end (steps here are about a millisecond): a pass through the circle and out
    again within one step goes unseen."""

    point: tuple[float, float]
    radius: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "point", check.pair("point", self.point, "m"))
        check.positive("radius", self.radius, "m")

    def _as_core(self) -> EventDict:
        return {"kind": "reach", "point": self.point, "radius": float(self.radius)}


@dataclass(frozen=True)
class HeadingCrossing:
    """Terminal event: the heading xi crosses ``heading_deg`` [deg] (either way; xi is not
    wrapped, so 370 deg is one turn past 10 deg)."""

    heading_deg: float

    def __post_init__(self) -> None:
        check.finite("heading_deg", self.heading_deg, "deg")

    def _as_core(self) -> EventDict:
        return {"kind": "heading", "heading": math.radians(self.heading_deg)}


@dataclass(frozen=True)
class AtTime:
    """Terminal event: the time reaches ``time`` [s]."""

    time: float

    def __post_init__(self) -> None:
        check.finite("time", self.time, "s")

    def _as_core(self) -> EventDict:
        return {"kind": "time", "time": float(self.time)}


#: A terminal event of :func:`simulate`: reaching a point, crossing a heading, or a time.
Event = Union[ReachPoint, HeadingCrossing, AtTime]


def _events(events: Any) -> list[EventDict]:
    if events is None:
        return []
    if isinstance(events, (ReachPoint, HeadingCrossing, AtTime)):
        events = [events]
    if not isinstance(events, (list, tuple)):
        raise InvalidParameterError.of("events", events, "a ReachPoint, HeadingCrossing or AtTime, or a list of them")
    out = []
    for k, e in enumerate(events):
        if not isinstance(e, (ReachPoint, HeadingCrossing, AtTime)):
            raise InvalidParameterError.of(f"events[{k}]", e, "a tripedal.ReachPoint, HeadingCrossing or AtTime")
        out.append(e._as_core())
    return out


@dataclass(frozen=True)
class SolverOptions:
    """Integrator settings.

    method: "auto" (default), "rk45", "rodas5p" or "bdf", in any case ("RK45", "BDF" and
      "Rodas5P" as SciPy and Julia spell them); stored in lower case.
      "rk45" is Dormand–Prince 5(4), the paper's ode45: explicit, so while a foot sticks its step
      is held near ``friction_eps`` times a friction time (about 1e-7 s at eps 1e-6 m/s) whatever
      the tolerance. "rodas5p" is an L-stable order-5 Rosenbrock method with the exact Jacobian
      (most accurate per step). "bdf" is a variable-order (1..5) BDF/NDF method like ode15s,
      reusing its Jacobian and LU across steps (fastest on the robot). Implicit steps follow
      accuracy, so small ``friction_eps`` stays cheap. "auto" runs bdf throughout when the
      friction law is stiff (mu g / eps > 1e4 f, as at the default eps), else starts with rk45 and
      switches to bdf when Hairer's stiffness test (dopri5's) fires; the message says which.
      "rk45" refuses at once (status -2) a run whose friction law would hold it to more than
      ``max_steps`` steps.

    rtol: relative tolerance [-], default 1e-6. atol: absolute tolerance [state units], default
    1e-9. The velocity components are held to at most 0.03 ``friction_eps`` (omega to that over
    the reach R + l) whatever rtol and atol allow: a foot's friction force turns over slip
    speeds of about eps, and a coarser velocity left it undetermined (at eps 1e-10 m/s the
    robot accelerated to 3.5 m/s); at the default eps this binds only above 0.03 m/s.
    first_step [s]: None chooses it automatically. max_step [s]: default inf.
    min_step [s]: the run fails below it; None (default) is 1e-12, or a thousandth of the
    friction law's time scale eps / (mu g) when that is shorter (below eps ~ 1e-8 m/s).
    max_steps: most step attempts, default 20,000,000.
    """

    method: str = "auto"
    rtol: float = 1e-6
    atol: float = 1e-9
    first_step: Optional[float] = None
    max_step: float = math.inf
    min_step: Optional[float] = None
    max_steps: int = 20_000_000

    def __post_init__(self) -> None:
        object.__setattr__(self, "method", _method(self.method))
        _core.check_options(self._as_core())

    def replace(self, **changes: Any) -> SolverOptions:
        """A copy with some fields changed (validated)."""
        return _replace(self, changes)

    def _as_core(self) -> OptionsDict:
        return {
            "method": check.choice("method", self.method, METHODS),
            "rtol": check.real("rtol", self.rtol),
            "atol": check.real("atol", self.atol),
            "first_step": None if self.first_step is None else check.real("first_step", self.first_step, "s"),
            "max_step": check.real("max_step", self.max_step, "s"),
            "min_step": None if self.min_step is None else check.real("min_step", self.min_step, "s"),
            "max_steps": check.integer("max_steps", self.max_steps, minimum=1),
        }


def _method(value: Any) -> str:
    """The method name in lower case; anything else is refused naming ``method``."""
    if isinstance(value, str) and value.lower() in METHODS:
        return value.lower()
    return check.choice("method", value, METHODS)


@dataclass(frozen=True)
class Trajectory:
    """A simulated run. Row ``k`` of every array belongs to ``t[k]``.

    t [s] (n,); state (n, 6) columns x, y, vx, vy, xi, omega (SI); normal_forces [N] (n, 3);
    contacts [m] (n, 3, 2), world-frame contact points; limb_angles [rad] (n, 3), the gait's
    phi_i (offsets and harmonics included), and limb_rates [rad/s] (n, 3), its dphi_i/dt, as
    the crate's own gait gives them (None in a file saved before they were recorded).
    Counters: nfev (right-hand sides), njev (Jacobians), nlu (LU decompositions), naccept,
    nreject. status, numbered as solve_ivp's: 0 reached t_end (or a steady state ended it),
    1 a terminal event ended it (``success`` is True for both), -1 step too small, -2
    max_steps, -3 tipped (a normal force < 0), -4 singular normal-force system, -5 non-finite
    state, -6 interrupted (Ctrl-C), -7 the body gained more kinetic energy over a step than
    its limbs and the wind can supply (the integrator did not resolve the friction law), -8
    the output at every step (t_eval None) outgrew its budget. message says how it ended;
    t_final [s] is where integration stopped. steady_cycles: the cycles simulated when a
    steady-state test ended the run early (every later cycle repeats the last one), else None.
    """

    t: np.ndarray
    state: np.ndarray
    normal_forces: np.ndarray
    contacts: np.ndarray
    nfev: int
    njev: int
    nlu: int
    naccept: int
    nreject: int
    status: int
    message: str
    t_final: float
    steady_cycles: Optional[int] = None
    event_index: Optional[int] = None
    t_event: Optional[float] = None
    state_event: Optional[np.ndarray] = None
    limb_angles: Optional[np.ndarray] = None
    limb_rates: Optional[np.ndarray] = None
    #: The problem this run solved (robot, gait, wind, state0, t0, options, steady state,
    #: events, surface), kept for :meth:`sol`, :meth:`draw` and :meth:`animate` and saved with
    #: the trajectory; None for a trajectory built otherwise (or loaded from an older file).
    source: Optional[dict[str, Any]] = field(default=None, repr=False, compare=False)

    @property
    def success(self) -> bool:
        """True when the run reached t_end, its steady state or a terminal event (status 0 or
        1, as solve_ivp's ``success`` is ``status >= 0``)."""
        return self.status >= 0

    @property
    def position(self) -> np.ndarray:
        """Centre of mass [m], shape (n, 2)."""
        return self.state[:, 0:2]

    @property
    def heading(self) -> np.ndarray:
        """Body angle xi [rad], shape (n,)."""
        return self.state[:, 4]

    def sol(self, t: Any) -> np.ndarray:
        """The state at time(s) ``t`` [s] (scalar or shape (m,), within ``[t[0], t_final]``) from
        the integrator's continuous extension, shape (6,) or (m, 6): the same deterministic
        integration runs again with ``t`` as its output times, so the values are exactly those
        the run's steps interpolate (one run's cost per call, not one per point)."""
        if self.source is None:
            raise InvalidParameterError.of("sol", "a trajectory without its problem", "a trajectory returned by simulate or simulate_batch")
        times = check.float_array("t", t, "a time or an array of times [s]")
        flat = times.reshape(-1)
        lo, hi = float(self.t[0]), float(self.t_final)
        if flat.size == 0 or not np.all(np.isfinite(flat)) or flat.min() < lo or flat.max() > hi:
            raise InvalidParameterError.of("t", t, f"times within the run, [{lo:g}, {hi:g}] s")
        order = np.argsort(flat, kind="stable")
        src = self.source
        again = simulate_batch(
            src["robot"],
            src["gait"],
            src["t_end"],
            t_eval=flat[order],
            state0=src["state0"],
            wind=src["wind"],
            options=src["options"],
            steady_state=src["steady_state"],
            events=src["events"],
            t0=src["t0"],
            surface=src["surface"],
        )[0]
        out = np.empty((flat.size, 6))
        out[order] = again.state[: flat.size]
        return out.reshape((*times.shape, 6)) if times.ndim else out[0]

    def raise_for_status(self) -> Trajectory:
        """Returns self on success, else raises IntegrationError carrying this trajectory."""
        if not self.success:
            raise IntegrationError(self)
        return self

    # --- figures and data out (tripedal.figures, tripedal.drawing, tripedal.export) ---------

    def plot(self, fig: Optional[Figure] = None, *, path: Optional[PathLike] = None, title: Optional[str] = None) -> Figure:
        """Path [cm], position [cm] and heading ξ [deg] against time [s] on ``fig`` (default
        a new figure); written to ``path`` if given. Returns the matplotlib Figure."""
        from .figures import plot_trajectory

        return plot_trajectory(self, fig, path=path, title=title)

    def draw(
        self,
        t: float,
        robot: Optional[Robot] = None,
        gait: Optional[Gait] = None,
        wind: Optional[Wind] = None,
        ax: Optional[Axes] = None,
        **kwargs: Any,
    ) -> Axes:
        """The robot at time ``t`` [s]: see :func:`tripedal.drawing.draw_robot` (``robot``,
        ``gait`` and ``wind`` default to the run's own, as in :meth:`animate`). Returns the Axes."""
        from .drawing import draw_robot

        check.keywords("Trajectory.draw", kwargs, check.keyword_only(draw_robot))
        return draw_robot(self, t, robot, gait, wind, ax, **kwargs)

    def animate(
        self, path: PathLike, robot: Optional[Robot] = None, gait: Optional[Gait] = None, wind: Optional[Wind] = None, **kwargs: Any
    ) -> AnimationStats:
        """Writes an animation (.gif, or .mp4 with ffmpeg) of the run: see
        :func:`tripedal.drawing.animate` (``fps``, ``speed``, ``dpi``, ...). ``robot``, ``gait``
        and ``wind`` default to the run's own (``source``, kept by :func:`simulate` and by
        :meth:`save`), so limbs and forces are exact. Returns AnimationStats."""
        from .drawing import animate

        check.keywords("Trajectory.animate", kwargs, check.keyword_only(animate))
        return animate(self, path, robot, gait, wind, **kwargs)

    def to_pandas(self) -> pd.DataFrame:
        """A pandas DataFrame, one row per time: see :func:`tripedal.export.trajectory_frame`
        (ImportError naming the missing package if pandas is not installed)."""
        from .export import trajectory_frame

        return trajectory_frame(self)

    def save(self, path: PathLike) -> Path:
        """Writes every field, and the problem the run solved (robot, gait, wind, options,
        events), to an .npz file; :meth:`load` reads it back. Returns the path."""
        from .export import save_trajectory

        return save_trajectory(self, path)

    @classmethod
    def load(cls, path: PathLike) -> Trajectory:
        """Reads a file written by :meth:`save` (``source`` is None for files written before
        trajectories kept their problem); a damaged or foreign file raises DataFileError."""
        from .export import load_trajectory

        return load_trajectory(path)


def _state0(state0: Any) -> tuple[float, float, float, float, float, float]:
    if state0 is None:
        return (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    values = check.vector("state0", state0, 6, what="x, y, vx, vy, xi, omega [SI]", check_finite=False)
    return values[0], values[1], values[2], values[3], values[4], values[5]


def _t_eval(t_eval: Any) -> Optional[np.ndarray]:
    if t_eval is None:
        return None
    arr = check.array_1d("t_eval", t_eval, "s", check_finite=False, budget=check.ELEMENT_BUDGET / _ROW_VALUES)
    if check.ndim_of(t_eval) != 1:
        raise InvalidParameterError.of("t_eval", t_eval, "a 1-D array of times [s], or None")
    return np.ascontiguousarray(arr)


def _problem(
    robot: Robot,
    gait: Gait,
    t_end: Any,
    t_eval: Any,
    state0: Any,
    wind: Optional[Wind],
    steady_state: Optional[SteadyState] = None,
    events: Optional[list[EventDict]] = None,
    t0: float = 0.0,
    surface: Optional[Surface] = None,
) -> ProblemDict:
    check.instance("robot", robot, Robot, "a tripedal.Robot")
    check.instance("gait", gait, Gait, "a tripedal.Gait")
    if wind is not None:
        check.instance("wind", wind, Wind, "a tripedal.Wind or None")
    t_end_s = check.real("t_end", t_end, "s")
    times = _t_eval(t_eval)
    return {
        "robot": robot._as_core(),
        "gait": gait._as_core(),
        "wind": None if wind is None else wind._as_core(),
        "state0": _state0(state0),
        "t0": t0,
        "t_end": t_end_s,
        "t_eval": times,
        "steady_state": None if steady_state is None else check.instance("steady_state", steady_state, SteadyState)._as_core(),
        "events": events or [],
        "surface": None if surface is None else check_robot_on(robot, surface)._as_core(),
    }


def _every_step_cycles(runs: list[tuple[Any, Gait]], t0: float) -> None:
    """Refuses runs that output every step (``(t_end, gait)`` each) and span more than
    ``EVERY_STEP_CYCLES`` actuation cycles between them."""
    ends = [(check.real("t_end", t_end, "s"), gait) for t_end, gait in runs]
    # A non-finite t_end is the core's to refuse, in its own words.
    cycles = sum((t_end - t0) * gait.frequency for t_end, gait in ends if math.isfinite(t_end))
    if cycles <= EVERY_STEP_CYCLES:
        return
    if len(ends) == 1:
        t_end, gait = ends[0]
        what = f"t_end = {t_end:g} s is {cycles:.4g} cycles at {gait.frequency:g} Hz"
    else:
        what = f"the {len(ends)} runs span {cycles:.4g} cycles between them"
    raise InvalidParameterError(
        f"{what} with every step output (t_eval=None): allowed are at most {EVERY_STEP_CYCLES} cycles; give t_eval for longer runs",
        "t_end",
        f"{max(t for t, _ in ends):g}",
        f"at most {EVERY_STEP_CYCLES} cycles in all when t_eval is None",
    )


def _options(options: Optional[SolverOptions], rtol: Optional[float], atol: Optional[float], method: Optional[str] = None) -> SolverOptions:
    if options is None:
        options = SolverOptions() if method is None else SolverOptions(method=method)
    check.instance("options", options, SolverOptions, "a tripedal.SolverOptions or None")
    if method is not None and _method(method) != options.method:
        raise InvalidParameterError(
            f"method = {method!r} conflicts with options.method = {options.method!r}: give one of them",
            "method",
            repr(method),
            f"{options.method!r} (the method of options), or leave it out",
        )
    changes = {k: check.real(k, v) for k, v in (("rtol", rtol), ("atol", atol)) if v is not None}
    return options.replace(**changes) if changes else options


def simulate(
    robot: Robot,
    gait: Gait,
    t_end: float,
    t_eval: Any = None,
    rtol: Optional[float] = None,
    atol: Optional[float] = None,
    state0: Any = None,
    wind: Optional[Wind] = None,
    options: Optional[SolverOptions] = None,
    events: Any = None,
    t0: float = 0.0,
    surface: Optional[Surface] = None,
    method: Optional[str] = None,
) -> Trajectory:
    """Simulates one run from ``t = 0`` to ``t_end`` [s].

    t_eval [s], shape (n,): non-decreasing output times in [0, t_end] (dense output, no extra
    steps); None outputs every accepted step (then at most ``EVERY_STEP_CYCLES`` cycles).
    rtol/atol override the fields of ``options``. state0: shape (6,), default at rest at the
    origin. events: terminal events (``ReachPoint``, ``HeadingCrossing``, ``AtTime``, or a list
    of them), evaluated in Rust and located to 1e-12 s on the continuous extension; the run
    ends at the first, reported as ``event_index``, ``t_event`` [s] and ``state_event`` (6,),
    and its state is the trajectory's last row. t0 [s]: the start time (state0 is the state
    there and the gait's phase is that of t0), so that a run can continue another; t_eval and
    t_end lie after it. ``surface``: friction by position (a :class:`~tripedal.Surface`;
    ``robot.mu`` must then be the default). ``method``: the integrator (as
    ``SolverOptions.method``, any case), short for ``options=SolverOptions(method=...)``; with
    ``options`` too, it must agree with ``options.method``. A failed run returns its partial
    trajectory with a negative ``status``; call ``raise_for_status()`` to turn it into an error.

    >>> import numpy as np, tripedal as tp
    >>> traj = tp.simulate(tp.Robot(), tp.Gait((0, 30, -30)), 2.0, t_eval=np.linspace(0.0, 2.0, 201))
    >>> traj.status, traj.state.shape
    (0, (201, 6))
    >>> round(100 * float(traj.position[-1, 0]), 2)  # x [cm] after 2 cycles: towards the idle limb 1
    2.03
    """
    check.instance("robot", robot, Robot, "a tripedal.Robot")
    check.instance("gait", gait, Gait, "a tripedal.Gait")
    if wind is not None:
        check.instance("wind", wind, Wind, "a tripedal.Wind or None")
    check.real("t_end", t_end, "s")
    if t_eval is not None and check.ndim_of(t_eval) != 1:
        raise InvalidParameterError.of("t_eval", t_eval, "a 1-D array of times [s], or None")
    return simulate_batch(
        robot,
        gaits=gait,
        t_end=t_end,
        t_eval=t_eval,
        rtol=rtol,
        atol=atol,
        state0=state0,
        wind=wind,
        options=options,
        events=events,
        surface=surface,
        t0=t0,
        method=method,
    )[0]


#: Most runs one batch may hold (each becomes a problem dict before any run starts).
MAX_RUNS = 10_000_000


def _per_run(name: str, value: Any, kinds: tuple[type, ...], allowed: str) -> Optional[list[Any]]:
    """``value`` as one entry per run if it is a list or tuple (checked entry by entry), None if
    it is one value for all runs (checked later, where it is used)."""
    if not isinstance(value, (list, tuple, np.ndarray)) or (isinstance(value, np.ndarray) and value.ndim == 0):
        return None
    check.size_budget(name, len(value), budget=MAX_RUNS, what="runs")
    if len(value) == 0:
        raise InvalidParameterError.of(name, value, f"{allowed}, or a non-empty sequence of them, one per run")
    entries = list(value)
    for entry in entries:
        if not isinstance(entry, kinds):
            raise InvalidParameterError.of(name, value, f"{allowed}, or a sequence of them, one per run")
    return entries


def _broadcast(name: str, entries: Optional[list[Any]], value: Any, n: int) -> list[Any]:
    if entries is None:
        return [value] * n
    if len(entries) != n:
        raise InvalidParameterError.of(
            name, f"a sequence of {len(entries)}", f"one value for all runs (not in a list) or a sequence of {n}, one per run"
        )
    return entries


def simulate_batch(
    robots: Union[Robot, Sequence[Robot]],
    gaits: Union[Gait, Sequence[Gait]],
    t_end: Union[float, Sequence[float]],
    t_eval: Any = None,
    rtol: Optional[float] = None,
    atol: Optional[float] = None,
    state0: Any = None,
    wind: Union[Wind, Sequence[Optional[Wind]], None] = None,
    options: Optional[SolverOptions] = None,
    steady_state: Optional[SteadyState] = None,
    events: Any = None,
    t0: float = 0.0,
    surface: Union[Surface, Sequence[Optional[Surface]], None] = None,
    method: Optional[str] = None,
) -> list[Trajectory]:
    """Simulates many runs in parallel in Rust (all cores, GIL released).

    Robots, gaits, t_end [s], winds and initial states broadcast against each other (each one
    value or one per run). ``t_eval`` [s] is one array for all runs or a list of arrays, one per
    run; ``state0`` is shape (6,) or (n, 6). Every input is checked before any run starts, and
    the output rows of all runs together must fit the memory budget (``ELEMENT_BUDGET`` floats).
    ``steady_state`` (one for all runs) ends each run once its cycles repeat (see SteadyState);
    ``events`` (one list for all runs) end each run at the first that happens (see simulate).
    ``surface`` (one, or one per run; None: the robot's own mu) gives friction by position.
    ``method`` as in :func:`simulate`. The runs with ``t_eval=None`` span at most
    ``EVERY_STEP_CYCLES`` cycles between them.
    """
    opts = _options(options, rtol, atol, method)
    robots_p = _per_run("robots", robots, (Robot,), "a tripedal.Robot")
    gaits_p = _per_run("gaits", gaits, (Gait,), "a tripedal.Gait")
    winds_p = _per_run("wind", wind, (Wind, type(None)), "a tripedal.Wind or None")
    t_end_p = _per_run("t_end", t_end, (int, float, np.integer, np.floating), "a number [s]")
    surfaces_p = _per_run("surface", surface, (Surface, type(None)), "a tripedal.Surface or None")
    lengths = [len(p) for p in (robots_p, gaits_p, winds_p, t_end_p, surfaces_p) if p is not None]
    s0: Optional[np.ndarray] = None
    if state0 is not None:
        s0 = check.float_array("state0", state0, "6 numbers (x, y, vx, vy, xi, omega [SI]) or one row of them per run", values_per_entry=6)
        if s0.ndim == 2:
            lengths.append(s0.shape[0])
    per_run_t_eval = (
        isinstance(t_eval, (list, tuple)) and len(t_eval) > 0 and not isinstance(t_eval[0], (str, bytes)) and check.ndim_of(t_eval[0]) == 1
    )
    if per_run_t_eval:
        lengths.append(len(t_eval))
    n = max(lengths) if lengths else 1
    robots_l = _broadcast("robots", robots_p, robots, n)
    gaits_l = _broadcast("gaits", gaits_p, gaits, n)
    winds_l = _broadcast("wind", winds_p, wind, n)
    t_end_l = _broadcast("t_end", t_end_p, t_end, n)
    surfaces_l = _broadcast("surface", surfaces_p, surface, n)
    t_eval_l = list(t_eval) if per_run_t_eval else [t_eval] * n
    if len(t_eval_l) != n:
        raise InvalidParameterError.of("t_eval", f"a list of {len(t_eval_l)} arrays", f"one array for all runs or {n} arrays, one per run")
    s0_l: list[Any] = [None] * n if s0 is None else (list(s0) if s0.ndim == 2 else [s0] * n)
    if len(s0_l) != n:
        assert s0 is not None  # only rows of states can number other than n
        raise InvalidParameterError.of("state0", f"shape {s0.shape}", f"shape (6,) for all runs or ({n}, 6), one row per run")
    rows = sum(check.size_of(tv) for tv in t_eval_l if tv is not None)
    check.size_budget("t_eval", rows * _ROW_VALUES, what="output values (runs x output times x 16)")
    event_dicts = _events(events)
    t0_s = check.finite("t0", t0, "s")
    for g in gaits_l:
        check.instance("gait", g, Gait, "a tripedal.Gait")
    _every_step_cycles([(te, g) for te, g, tv in zip(t_end_l, gaits_l, t_eval_l) if tv is None], t0_s)
    problems = [
        _problem(r, g, te, tv, s, w, steady_state, event_dicts, t0=t0_s, surface=su)
        for r, g, te, tv, s, w, su in zip(robots_l, gaits_l, t_end_l, t_eval_l, s0_l, winds_l, surfaces_l)
    ]
    out = []
    for k, raw in enumerate(_core.simulate_many(problems, opts._as_core())):
        fields: dict[str, Any] = dict(raw)
        if fields["state_event"] is not None:
            fields["state_event"] = np.array(fields["state_event"])
        source = dict(
            robot=robots_l[k],
            gait=gaits_l[k],
            t_end=t_end_l[k],
            state0=s0_l[k],
            wind=winds_l[k],
            options=opts,
            steady_state=steady_state,
            events=events,
            t0=t0_s,
            surface=surfaces_l[k],
        )
        out.append(Trajectory(**fields, source=source))
    return out
