"""The problem a simulation solves: the robot, its gait, wind, a steady-state test, terminal
events and the solver's options (typed, checked settings passed to the Rust core), and the robot's
own file format.

SI units throughout; angles given in degrees carry ``_deg`` in their names. :mod:`tripedal.model`
re-exports every public name here beside :func:`~tripedal.simulate` and
:class:`~tripedal.Trajectory`.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Optional, TypeVar, Union

import numpy as np

from . import _core
from . import _validation as check
from ._files import loads_json, read_text
from ._json import fields_of, jsonable, write_json
from .exceptions import DataFileError, InvalidParameterError

if TYPE_CHECKING:  # the TypedDicts exist only in the stub _core.pyi
    from ._core import EventDict, GaitDict, OptionsDict, RobotDict, SteadyStateDict, WindDict

__all__ = [
    "METHODS",
    "ROBOT_FORMAT",
    "AtTime",
    "Event",
    "Gait",
    "HeadingCrossing",
    "ReachPoint",
    "Robot",
    "SolverOptions",
    "SteadyState",
    "Wind",
]

#: The integrators of :class:`SolverOptions` ``method``.
METHODS = ("auto", "rk45", "rodas5p", "bdf")


#: The format tag of a robot dict and file (:meth:`Robot.to_dict`, :meth:`Robot.save_json`); the
#: number counts incompatible changes.
ROBOT_FORMAT = "tripedal.Robot/1"
#: Most bytes a robot file may hold.
ROBOT_FILE_BUDGET = 1 << 20

_D = TypeVar("_D")


def _replace(obj: _D, changes: dict[str, Any]) -> _D:
    """``dataclasses.replace``, with an unknown field refused as InvalidParameterError naming it."""
    check.keywords(f"{type(obj).__name__}.replace", changes, [f.name for f in dataclasses.fields(obj)])  # type: ignore[arg-type]
    return dataclasses.replace(obj, **changes)  # type: ignore[type-var]


@dataclass(frozen=True)
class Robot:
    """Physical parameters (SI). Defaults are the paper's robot, whatever the number of limbs.

    ``n_limbs`` (3..12, default 3): limb i (1..N) hinges at body angle ``360 (i - 1) / N`` deg
    at ``hinge_radius`` [m], limb 1 on the body's +x axis, the others following CCW.
    ``hinge_angles_deg`` [deg], shape (N,), overrides those angles for a robot that is not
    perfectly symmetric, as ``limb_lengths`` [m], shape (N,), overrides ``limb_length`` [m] (the
    length of every limb when not given). ``support_stiffness`` [-], shape (N,), each > 0
    (default 1 each): the relative vertical stiffness of each foot, which shares the weight
    among more than three feet (the weighted minimum-norm normal forces; three feet carry the
    weight whatever their stiffnesses).
    ``inertia`` defaults to 1.0e-3 kg m^2: the 0.8 kg central structure as a uniform disc of
    radius ``hinge_radius`` (the 88 g of limbs are neglected, as in the paper).
    ``mu`` is one friction coefficient for all contacts, or N (one per limb).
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
    mu: Union[float, tuple[float, ...]] = 0.85
    friction_eps: float = 1e-6
    gravity: float = 9.81
    com_offset: tuple[float, float] = (0.0, 0.0)
    n_limbs: int = 3
    hinge_angles_deg: Optional[tuple[float, ...]] = None
    limb_lengths: Optional[tuple[float, ...]] = None
    support_stiffness: Optional[tuple[float, ...]] = None

    def __post_init__(self) -> None:
        n = check.limb_count("n_limbs", self.n_limbs)
        object.__setattr__(self, "n_limbs", n)
        for name, unit in (("hinge_angles_deg", "deg"), ("limb_lengths", "m"), ("support_stiffness", "-")):
            value = getattr(self, name)
            if value is not None:
                object.__setattr__(self, name, check.per_limb(name, value, n, unit))
        if self.support_stiffness is not None:
            for i, k in enumerate(self.support_stiffness):
                check.positive(f"support_stiffness[{i}]", k, "-")
        core = self._checked_core()
        _core.check_robot(core)
        object.__setattr__(self, "_core_form", core)
        _warn_unit_slips(self)

    @property
    def mu_per_limb(self) -> tuple[float, ...]:
        """Friction coefficient of each contact [-], shape (N,)."""
        n = self.n_limbs
        if isinstance(self.mu, (str, bytes, dict)) or not hasattr(self.mu, "__iter__"):
            m = check.real("mu", self.mu, "-", f"a finite number > 0 or {n}, one per limb [-]")
            return (m,) * n
        return check.per_limb("mu", self.mu, n, "-", check_finite=False)

    @property
    def hinge_angles_per_limb_deg(self) -> tuple[float, ...]:
        """Body angle of each limb's hinge [deg], shape (N,): ``hinge_angles_deg``, or
        ``360 (i - 1) / N`` for limb i."""
        if self.hinge_angles_deg is not None:
            return self.hinge_angles_deg
        return tuple(360.0 * i / self.n_limbs for i in range(self.n_limbs))

    @property
    def limb_lengths_per_limb(self) -> tuple[float, ...]:
        """Length of each limb [m], shape (N,): ``limb_lengths``, or ``limb_length`` each."""
        return self.limb_lengths if self.limb_lengths is not None else (float(self.limb_length),) * self.n_limbs

    def replace(self, **changes: Any) -> Robot:
        """A copy with some fields changed (validated)."""
        return _replace(self, changes)

    def to_dict(self) -> dict[str, Any]:
        """Every field as JSON-ready values (SI units, as the field names say; ``mu`` a number or
        a list of N, ``com_offset`` a list of two, the per-limb fields lists of N or None) plus
        ``"format": "tripedal.Robot/1"``."""
        d: dict[str, Any] = {"format": ROBOT_FORMAT}
        d.update(jsonable(self, strict=False))
        return d

    @classmethod
    def from_dict(cls, d: Any) -> Robot:
        """The robot of a dict as :meth:`to_dict` writes it; keys left out take the paper's
        values (a file written before robots had other limb counts is a three-limb robot),
        ``"format"`` (optional) must be ``"tripedal.Robot/1"``, and an unknown key or a bad
        value raises InvalidParameterError naming it."""
        if not isinstance(d, Mapping):
            raise InvalidParameterError.of("robot", d, "a dict of Robot fields")
        d = dict(d)
        tag = d.pop("format", ROBOT_FORMAT)
        if tag != ROBOT_FORMAT:
            newer = isinstance(tag, str) and tag.startswith("tripedal.Robot/")
            allowed = f"{ROBOT_FORMAT!r}" + (" (this one was written by a newer tripedal)" if newer else "")
            raise InvalidParameterError.of("format", repr(tag) if isinstance(tag, str) else tag, allowed)
        return Robot(**fields_of(Robot, d, "robot"))

    def save_json(self, path: Any) -> Any:
        """Writes :meth:`to_dict` to ``path`` (.json) for :meth:`load_json` and the command
        line's ``--robot FILE``. Returns the path."""
        return write_json(path, self.to_dict(), name="path")

    @classmethod
    def load_json(cls, path: Any) -> Robot:
        """The robot of a JSON file written by :meth:`save_json` (or by hand: an object of
        :meth:`from_dict`'s keys); a missing or unreadable file, malformed JSON, an unknown key
        or a bad value raises DataFileError naming the file and the key."""
        if not isinstance(path, (str, Path)) or str(path) == "":
            raise InvalidParameterError.of("path", path, "a file name (str or pathlib.Path) of a robot .json file")
        document = loads_json(path, read_text(path, ROBOT_FILE_BUDGET), what="its JSON")
        if not isinstance(document, dict):
            raise DataFileError(path, f"holds a JSON {type(document).__name__}: allowed is an object of Robot fields")
        try:
            return Robot.from_dict(document)
        except InvalidParameterError as e:
            raise DataFileError(path, str(e)) from None

    def _as_core(self) -> RobotDict:
        # The fields as checked at construction (frozen: they stay as they were), unless mu or
        # com_offset was given as a list or array, which can still change in place.
        core: Optional[RobotDict] = self.__dict__.get("_core_form")
        mutable = not isinstance(self.mu, (int, float, tuple)) or not isinstance(self.com_offset, tuple)
        return self._checked_core() if core is None or mutable else core.copy()

    def _checked_core(self) -> RobotDict:
        core: RobotDict = {
            "mass": check.real("mass", self.mass, "kg"),
            "inertia": check.real("inertia", self.inertia, "kg m^2"),
            "hinge_radius": check.real("hinge_radius", self.hinge_radius, "m"),
            "limb_length": check.real("limb_length", self.limb_length, "m"),
            "mu": self.mu_per_limb,
            "friction_eps": check.real("friction_eps", self.friction_eps, "m/s"),
            "gravity": check.real("gravity", self.gravity, "m/s^2"),
            "com_offset": check.pair("com_offset", self.com_offset, "m", check_finite=False),
        }
        # Left out when not given: the crate's defaults (exact hinge directions at 360 i / N deg).
        if self.hinge_angles_deg is not None:
            core["hinge_angles"] = tuple(math.radians(a) for a in self.hinge_angles_deg)
        if self.limb_lengths is not None:
            core["limb_lengths"] = self.limb_lengths
        if self.support_stiffness is not None:
            core["support_stiffness"] = self.support_stiffness
        return core


@dataclass(frozen=True)
class Gait:
    """Periodic actuation ``phi_i(t) = offset_i + a_i sin(2 pi f t + psi_i)`` plus harmonics.

    ``amplitudes_deg`` [deg], shape (N,), one per limb of an N-limb robot (N = 3..12: their
    count is the gait's ``n_limbs``), limb 1 first (the lead limb at body angle 0, the others
    following CCW). ``frequency`` [Hz]; ``phases_deg`` and ``offsets_deg`` [deg], shape (N,)
    (left out: 0 for every limb). ``harmonics``: further Fourier terms, each ``(limb, k,
    amplitude_deg, phase_deg)`` adding ``amplitude sin(2 pi k f t + phase)`` to limb 1..N
    (k = 1..64), so that any smooth periodic waveform can be given; the crate differentiates
    them exactly. Per limb ``|offset| + |a| + sum |harmonic amplitudes| <= 90`` deg, the servo's
    reach.
    """

    amplitudes_deg: tuple[float, ...]
    frequency: float = 1.0
    phases_deg: tuple[float, ...] = ()
    offsets_deg: tuple[float, ...] = ()
    harmonics: tuple[tuple[int, int, float, float], ...] = ()

    def __post_init__(self) -> None:
        amplitudes = check.limb_values("amplitudes_deg", self.amplitudes_deg, "deg")
        n = len(amplitudes)
        object.__setattr__(self, "amplitudes_deg", amplitudes)
        for name in ("phases_deg", "offsets_deg"):
            value = getattr(self, name)
            given = not (isinstance(value, tuple) and value == ())
            object.__setattr__(self, name, check.per_limb(name, value, n, "deg") if given else (0.0,) * n)
        object.__setattr__(self, "frequency", check.positive("frequency", self.frequency, "Hz"))
        object.__setattr__(self, "harmonics", _harmonics(self.harmonics, n))
        _core.check_gait(self._as_core())
        _warn_radians(self)

    @property
    def n_limbs(self) -> int:
        """The number of limbs the gait drives, N = ``len(amplitudes_deg)``."""
        return len(self.amplitudes_deg)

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


def check_gait_fits(robot: Robot, gait: Gait, name: str = "gait") -> Gait:
    """``gait`` checked to drive as many limbs as ``robot`` has (InvalidParameterError naming
    ``name``'s amplitudes otherwise)."""
    if gait.n_limbs != robot.n_limbs:
        raise InvalidParameterError(
            f"{name}.amplitudes_deg has {gait.n_limbs} values for a robot of {robot.n_limbs} limbs: allowed are {robot.n_limbs}, one per limb",
            f"{name}.amplitudes_deg",
            str(gait.n_limbs),
            f"{robot.n_limbs} values, one per limb",
        )
    return gait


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
    lengths = [("hinge_radius", float(robot.hinge_radius), 0.05), ("limb_length", float(robot.limb_length), 0.075)]
    lengths += [(f"limb_lengths[{i}]", v, 0.075) for i, v in enumerate(robot.limb_lengths or ())]
    for name, value, paper in lengths:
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


def _harmonics(value: Any, n_limbs: int) -> tuple[tuple[int, int, float, float], ...]:
    term = f"(limb 1..{n_limbs}, k >= 1, amplitude_deg, phase_deg)"
    if not isinstance(value, (list, tuple)):
        raise InvalidParameterError.of("harmonics", value, f"a sequence of {term}")
    check.size_budget("harmonics", len(value), budget=n_limbs * 64, what="harmonics")
    out = []
    for j, h in enumerate(value):
        if not isinstance(h, (list, tuple)) or len(h) != 4:
            raise InvalidParameterError.of(f"harmonics[{j}]", h, term)
        limb = check.integer(f"harmonics[{j}] limb", h[0], minimum=1, maximum=n_limbs)
        k = check.integer(f"harmonics[{j}] k", h[1], minimum=1, maximum=64)
        out.append((limb, k, check.finite(f"harmonics[{j}] amplitude_deg", h[2], "deg"), check.finite(f"harmonics[{j}] phase_deg", h[3], "deg")))
    return tuple(out)


def _radians(values_deg: tuple[float, ...]) -> tuple[float, ...]:
    return tuple(math.radians(v) for v in values_deg)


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
        core = self._checked_core()
        _core.check_options(core)
        object.__setattr__(self, "_core_form", core)

    def replace(self, **changes: Any) -> SolverOptions:
        """A copy with some fields changed (validated)."""
        return _replace(self, changes)

    def _as_core(self) -> OptionsDict:
        # The fields as checked at construction (frozen: they stay as they were).
        core: Optional[OptionsDict] = self.__dict__.get("_core_form")
        return self._checked_core() if core is None else core.copy()

    def _checked_core(self) -> OptionsDict:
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
