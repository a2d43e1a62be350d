"""The robot, its gaits, wind, solver options, and simulation (a typed facade over the Rust core).

SI units throughout; angles given in degrees carry ``_deg`` in their names.
State columns are ``x, y, vx, vy, xi, omega`` (m, m, m/s, m/s, rad, rad/s).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, Optional, Union

import numpy as np

from . import _core
from .exceptions import IntegrationError, InvalidParameterError

__all__ = [
    "METHODS",
    "STATE_COLUMNS",
    "Gait",
    "IntegrationError",
    "InvalidParameterError",
    "Robot",
    "SolverOptions",
    "Trajectory",
    "Wind",
    "simulate",
    "simulate_batch",
]

STATE_COLUMNS = ("x", "y", "vx", "vy", "xi", "omega")
METHODS = ("auto", "rk45", "rodas5p")

Triple = tuple[float, float, float]


def _triple(name: str, value: Any) -> Triple:
    try:
        values = tuple(float(v) for v in value)
    except TypeError:
        raise InvalidParameterError(f"{name} = {value!r} is not allowed: three numbers") from None
    if len(values) != 3:
        raise InvalidParameterError(f"{name} = {value!r} is not allowed: exactly three numbers, one per limb")
    return values  # type: ignore[return-value]


def _pair(name: str, value: Any) -> tuple[float, float]:
    values = tuple(float(v) for v in value)
    if len(values) != 2:
        raise InvalidParameterError(f"{name} = {value!r} is not allowed: exactly two numbers (x, y)")
    return values  # type: ignore[return-value]


@dataclass(frozen=True)
class Robot:
    """Physical parameters (SI). Defaults are the paper's robot.

    ``inertia`` defaults to 1.0e-3 kg m^2: the 0.8 kg central structure as a uniform disc of
    radius ``hinge_radius`` (the 88 g of limbs are neglected, as in the paper).
    ``mu`` is one friction coefficient for all three contacts, or three (one per limb).
    ``friction_eps`` [m/s] regularises Coulomb's law, ``F = -mu N v / sqrt(|v|^2 + eps^2)``:
    smaller is closer to Coulomb (errors in gait angles shrink roughly with eps) but stiffer
    (an explicit solver's step is then limited to about ``eps`` times a mass-to-friction time).
    ``com_offset`` [m] is the centre of mass relative to the geometric centre, body frame.
    """

    mass: float = 0.888
    inertia: float = 1.0e-3
    hinge_radius: float = 0.05
    limb_length: float = 0.075
    mu: Union[float, Triple] = 0.85
    friction_eps: float = 1e-4
    gravity: float = 9.81
    com_offset: tuple[float, float] = (0.0, 0.0)

    def __post_init__(self) -> None:
        _core.check_robot(self._as_core())

    @property
    def mu_per_limb(self) -> Triple:
        """Friction coefficient of each contact [-], shape (3,)."""
        if isinstance(self.mu, (int, float, np.floating, np.integer)):
            return (float(self.mu),) * 3  # type: ignore[return-value]
        return _triple("mu", self.mu)

    def replace(self, **changes: Any) -> Robot:
        """A copy with some fields changed (validated)."""
        return dataclasses.replace(self, **changes)

    def _as_core(self) -> dict[str, Any]:
        return {
            "mass": float(self.mass),
            "inertia": float(self.inertia),
            "hinge_radius": float(self.hinge_radius),
            "limb_length": float(self.limb_length),
            "mu": self.mu_per_limb,
            "friction_eps": float(self.friction_eps),
            "gravity": float(self.gravity),
            "com_offset": _pair("com_offset", self.com_offset),
        }


@dataclass(frozen=True)
class Gait:
    """Sinusoidal actuation ``phi_i(t) = offset_i + a_i sin(2 pi f t + psi_i)``.

    ``amplitudes_deg`` [deg], shape (3,), limb 1 first (the lead limb at body angle 0, limbs 2
    and 3 follow CCW); ``|a_i| + |offset_i| <= 90`` deg, the servo's reach.
    ``frequency`` [Hz]; ``phases_deg`` and ``offsets_deg`` [deg], shape (3,).
    """

    amplitudes_deg: Triple
    frequency: float = 1.0
    phases_deg: Triple = (0.0, 0.0, 0.0)
    offsets_deg: Triple = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        object.__setattr__(self, "amplitudes_deg", _triple("amplitudes_deg", self.amplitudes_deg))
        object.__setattr__(self, "phases_deg", _triple("phases_deg", self.phases_deg))
        object.__setattr__(self, "offsets_deg", _triple("offsets_deg", self.offsets_deg))
        object.__setattr__(self, "frequency", float(self.frequency))
        _core.check_gait(self._as_core())

    @property
    def period(self) -> float:
        """One actuation cycle [s]."""
        return 1.0 / self.frequency

    def replace(self, **changes: Any) -> Gait:
        """A copy with some fields changed (validated)."""
        return dataclasses.replace(self, **changes)

    def _as_core(self) -> dict[str, Any]:
        return {
            "amplitudes": tuple(math.radians(a) for a in self.amplitudes_deg),
            "frequency": self.frequency,
            "phases": tuple(math.radians(a) for a in self.phases_deg),
            "offsets": tuple(math.radians(a) for a in self.offsets_deg),
        }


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
        object.__setattr__(self, "gust_times", np.asarray(self.gust_times, dtype=float).reshape(-1))
        gust = np.asarray(self.gust_velocity, dtype=float)
        if gust.size == 0:
            gust = gust.reshape(0, 2)
        if gust.ndim != 2 or gust.shape[1] != 2:
            raise InvalidParameterError(f"gust_velocity has shape {gust.shape}: allowed is (n, 2) [m/s]")
        object.__setattr__(self, "gust_velocity", gust)
        _core.check_wind(self._as_core())

    @property
    def velocity(self) -> tuple[float, float]:
        """Mean wind velocity at the origin [m/s], shape (2,)."""
        d = math.radians(self.direction_deg)
        return (self.speed * math.cos(d), self.speed * math.sin(d))

    def _as_core(self) -> dict[str, Any]:
        return {
            "velocity": self.velocity,
            "density": float(self.density),
            "drag_coefficient": float(self.drag_coefficient),
            "area": float(self.area),
            "gradient": _pair("gradient", self.gradient),
            "gust_times": [float(t) for t in self.gust_times],
            "gust_velocity": [(float(a), float(b)) for a, b in self.gust_velocity],
        }


@dataclass(frozen=True)
class SolverOptions:
    """Integrator settings.

    method: "auto" (default), "rk45" or "rodas5p".
      "rk45" is Dormand–Prince 5(4), the paper's ode45: explicit, so while a foot sticks its step
      is held near ``friction_eps`` times a friction time (about 1e-5 s at eps 1e-4 m/s) whatever
      the tolerance. "rodas5p" is an L-stable order-5 Rosenbrock method with the exact Jacobian:
      its step follows accuracy, so small ``friction_eps`` stays cheap. "auto" starts with rk45
      and switches to rodas5p for the rest of the run when Hairer's stiffness test (dopri5's)
      fires; the message of the trajectory says when it switched.

    rtol: relative tolerance [-], default 1e-6. atol: absolute tolerance [state units], default
    1e-9. first_step [s]: None chooses it automatically. max_step [s]: default inf.
    min_step [s]: the run fails below it, default 1e-12. max_steps: most step attempts, default
    20,000,000.
    """

    method: str = "auto"
    rtol: float = 1e-6
    atol: float = 1e-9
    first_step: Optional[float] = None
    max_step: float = math.inf
    min_step: float = 1e-12
    max_steps: int = 20_000_000

    def __post_init__(self) -> None:
        _core.check_options(self._as_core())

    def replace(self, **changes: Any) -> SolverOptions:
        return dataclasses.replace(self, **changes)

    def _as_core(self) -> dict[str, Any]:
        if not isinstance(self.method, str):
            raise InvalidParameterError(f"method = {self.method!r} is not allowed: one of {METHODS}")
        return {
            "method": self.method,
            "rtol": float(self.rtol),
            "atol": float(self.atol),
            "first_step": None if self.first_step is None else float(self.first_step),
            "max_step": float(self.max_step),
            "min_step": float(self.min_step),
            "max_steps": int(self.max_steps),
        }


@dataclass(frozen=True)
class Trajectory:
    """A simulated run. Row ``k`` of every array belongs to ``t[k]``.

    t [s] (n,); state (n, 6) columns x, y, vx, vy, xi, omega (SI); normal_forces [N] (n, 3);
    contacts [m] (n, 3, 2), world-frame contact points. Counters: nfev (right-hand sides), njev
    (Jacobians), nlu (LU decompositions), naccept, nreject. status: 0 success, -1 step too
    small, -2 max_steps, -3 tipped (a normal force < 0), -4 singular normal-force system,
    -5 non-finite state. message says how it ended; t_final [s] is where integration stopped.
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

    @property
    def success(self) -> bool:
        return self.status == 0

    @property
    def position(self) -> np.ndarray:
        """Centre of mass [m], shape (n, 2)."""
        return self.state[:, 0:2]

    @property
    def heading(self) -> np.ndarray:
        """Body angle xi [rad], shape (n,)."""
        return self.state[:, 4]

    def raise_for_status(self) -> Trajectory:
        """Returns self on success, else raises IntegrationError carrying this trajectory."""
        if not self.success:
            raise IntegrationError(self)
        return self

    # --- figures and data out (tripedal.figures, tripedal.drawing, tripedal.export) ---------

    def plot(self, fig: Any = None, *, path: Any = None, title: Optional[str] = None) -> Any:
        """Path [cm], position [cm] and heading ξ [deg] against time [s] on ``fig`` (default
        a new figure); written to ``path`` if given. Returns the matplotlib Figure."""
        from .figures import plot_trajectory

        return plot_trajectory(self, fig, path=path, title=title)

    def draw(
        self, t: float, robot: Optional[Robot] = None, gait: Optional[Gait] = None, wind: Optional[Wind] = None, ax: Any = None, **kwargs: Any
    ) -> Any:
        """The robot at time ``t`` [s]: see :func:`tripedal.drawing.draw_robot`. Returns the Axes."""
        from .drawing import draw_robot

        return draw_robot(self, t, robot, gait, wind, ax, **kwargs)

    def animate(self, path: Any, robot: Optional[Robot] = None, gait: Optional[Gait] = None, wind: Optional[Wind] = None, **kwargs: Any) -> Any:
        """Writes an animation (.gif, or .mp4 with ffmpeg) of the run: see
        :func:`tripedal.drawing.animate` (``fps``, ``speed``, ``dpi``, ...). Pass the ``robot``,
        ``gait`` and ``wind`` of the run so limbs and forces are exact. Returns AnimationStats."""
        from .drawing import animate

        return animate(self, path, robot, gait, wind, **kwargs)

    def to_pandas(self) -> Any:
        """A pandas DataFrame, one row per time: see :func:`tripedal.export.trajectory_frame`."""
        from .export import trajectory_frame

        return trajectory_frame(self)

    def save(self, path: Any) -> Any:
        """Writes every field to an .npz file; :meth:`load` reads it back. Returns the path."""
        from .export import save_trajectory

        return save_trajectory(self, path)

    @classmethod
    def load(cls, path: Any) -> Trajectory:
        """Reads a file written by :meth:`save`."""
        from .export import load_trajectory

        return load_trajectory(path)


def _state0(state0: Any) -> tuple[float, ...]:
    if state0 is None:
        return (0.0,) * 6
    arr = np.asarray(state0, dtype=float).reshape(-1)
    if arr.shape != (6,):
        raise InvalidParameterError(f"state0 has {arr.size} values: allowed is 6 (x, y, vx, vy, xi, omega)")
    return tuple(float(v) for v in arr)


def _t_eval(t_eval: Any) -> Optional[np.ndarray]:
    if t_eval is None:
        return None
    arr = np.ascontiguousarray(t_eval, dtype=float)
    if arr.ndim != 1:
        raise InvalidParameterError(f"t_eval has shape {arr.shape}: allowed is a 1-D array of times [s]")
    return arr


def _problem(robot: Robot, gait: Gait, t_end: float, t_eval: Any, state0: Any, wind: Optional[Wind]) -> dict[str, Any]:
    if not isinstance(robot, Robot):
        raise TypeError(f"robot must be a tripedal.Robot, not {type(robot).__name__}")
    if not isinstance(gait, Gait):
        raise TypeError(f"gait must be a tripedal.Gait, not {type(gait).__name__}")
    if wind is not None and not isinstance(wind, Wind):
        raise TypeError(f"wind must be a tripedal.Wind or None, not {type(wind).__name__}")
    return {
        "robot": robot._as_core(),
        "gait": gait._as_core(),
        "wind": None if wind is None else wind._as_core(),
        "state0": _state0(state0),
        "t_end": float(t_end),
        "t_eval": _t_eval(t_eval),
    }


def _options(options: Optional[SolverOptions], rtol: Optional[float], atol: Optional[float]) -> SolverOptions:
    options = options or SolverOptions()
    changes = {k: v for k, v in (("rtol", rtol), ("atol", atol)) if v is not None}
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
) -> Trajectory:
    """Simulates one run from ``t = 0`` to ``t_end`` [s].

    t_eval [s], shape (n,): non-decreasing output times in [0, t_end] (dense output, no extra
    steps); None outputs every accepted step. rtol/atol override the fields of ``options``.
    state0: shape (6,), default at rest at the origin. A failed run returns its partial
    trajectory with a non-zero ``status``; call ``raise_for_status()`` to turn it into an error.
    """
    return simulate_batch(robot, gait, t_end, t_eval=t_eval, rtol=rtol, atol=atol, state0=state0, wind=wind, options=options)[0]


def _broadcast(name: str, value: Any, n: int, scalar_types: tuple[type, ...]) -> list[Any]:
    if value is None or isinstance(value, scalar_types):
        return [value] * n
    values = list(value)
    if len(values) != n:
        raise InvalidParameterError(f"{name} has {len(values)} entries: allowed is 1 or {n}")
    return values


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
) -> list[Trajectory]:
    """Simulates many runs in parallel in Rust (all cores, GIL released).

    Robots, gaits, t_end, winds and initial states broadcast against each other (each one
    value or one per run). ``t_eval`` is one array for all runs or a list of arrays, one per
    run; ``state0`` is shape (6,) or (n, 6). Every input is checked before any run starts.
    """
    lengths = [len(x) for x in (robots, gaits, wind) if isinstance(x, (list, tuple))]
    if isinstance(t_end, (list, tuple, np.ndarray)):
        lengths.append(len(t_end))
    s0 = None if state0 is None else np.asarray(state0, dtype=float)
    if s0 is not None and s0.ndim == 2:
        lengths.append(s0.shape[0])
    per_run_t_eval = isinstance(t_eval, (list, tuple)) and len(t_eval) > 0 and np.ndim(t_eval[0]) == 1
    if per_run_t_eval:
        lengths.append(len(t_eval))
    n = max(lengths) if lengths else 1
    robots_l = _broadcast("robots", robots, n, (Robot,))
    gaits_l = _broadcast("gaits", gaits, n, (Gait,))
    winds_l = _broadcast("wind", wind, n, (Wind,))
    t_end_l = _broadcast("t_end", np.asarray(t_end, dtype=float).tolist() if np.ndim(t_end) else t_end, n, (int, float))
    t_eval_l = list(t_eval) if per_run_t_eval else [t_eval] * n
    if len(t_eval_l) != n:
        raise InvalidParameterError(f"t_eval has {len(t_eval_l)} arrays: allowed is 1 or {n}")
    s0_l = [None] * n if s0 is None else (list(s0) if s0.ndim == 2 else [s0] * n)
    if len(s0_l) != n:
        raise InvalidParameterError(f"state0 has {len(s0_l)} rows: allowed is 1 or {n}")
    problems = [_problem(r, g, te, tv, s, w) for r, g, te, tv, s, w in zip(robots_l, gaits_l, t_end_l, t_eval_l, s0_l, winds_l)]
    opts = _options(options, rtol, atol)
    return [Trajectory(**raw) for raw in _core.simulate_many(problems, opts._as_core())]
