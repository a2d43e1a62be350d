"""Simulation (a typed facade over the Rust core) and its result, :class:`Trajectory`.

The settings of a run (:class:`Robot`, :class:`Gait`, :class:`Wind`, :class:`SolverOptions`,
steady state and events) live in :mod:`tripedal.params` and are re-exported here. SI units
throughout; state columns are ``x, y, vx, vy, xi, omega`` (m, m, m/s, m/s, rad, rad/s).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Optional, Union, cast

import numpy as np

from . import _core, _extensions
from . import _validation as check
from ._files import PathLike
from .exceptions import IntegrationError, InvalidParameterError
from .params import (
    METHODS,
    AtTime,
    Event,
    Gait,
    HeadingCrossing,
    ReachPoint,
    Robot,
    SolverOptions,
    SteadyState,
    Wind,
    _events,
    _method,
    check_gait_fits,
)
from .surface import Surface, check_robot_on

if TYPE_CHECKING:  # the TypedDicts exist only in the stub _core.pyi; pandas is optional
    import pandas as pd
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from ._core import EventDict, ProblemDict, SensitivitiesDict

__all__ = [
    "METHODS",
    "STATE_COLUMNS",
    "AnimationStats",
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

#: Most actuation cycles the runs of one call may span between them when every accepted step
#: is output (``t_eval=None``): a stick-slip cycle takes 1e2-1e5 steps, each a row of 22 floats,
#: so more needs ``t_eval``. (The rows themselves are bounded too: a run that would output more
#: than ``tripedal._core.OUTPUT_ROW_BUDGET`` between them stops with status -8.)
EVERY_STEP_CYCLES = 1000


def _row_values(n_limbs: int) -> int:
    """Floats per output row of an ``n_limbs``-limb run: t, the state (6), and per limb its
    normal force, contact point (2), angle and rate."""
    return 7 + 5 * n_limbs


@dataclass(frozen=True)
class AnimationStats:
    """What writing an animation took: ``frames``, ``seconds`` [s] of wall time and the
    writing rate ``fps_written`` [frames/s]; ``path`` and its ``size_bytes``."""

    path: Path
    frames: int
    seconds: float
    size_bytes: int

    @property
    def fps_written(self) -> float:
        return self.frames / self.seconds if self.seconds > 0 else math.inf


@dataclass(frozen=True)
class Trajectory:
    """A simulated run. Row ``k`` of every array belongs to ``t[k]``.

    t [s] (n,); state (n, 6) columns x, y, vx, vy, xi, omega (SI); normal_forces [N] (n, N)
    for a robot of N limbs (0 for a lifted foot); contacts [m] (n, N, 2), world-frame contact
    points; limb_angles [rad] (n, N), the gait's phi_i (offsets and harmonics included), and
    limb_rates [rad/s] (n, N), its dphi_i/dt, as the crate's own gait gives them (None in a
    file saved before they were recorded).
    Counters: nfev (right-hand sides), njev (Jacobians), nlu (LU decompositions), naccept,
    nreject. status, numbered as solve_ivp's: 0 reached t_end (or a steady state ended it),
    1 a terminal event ended it (``success`` is True for both), -1 step too small, -2
    max_steps, -3 tipped (fewer than three feet left on the ground, or a support polygon
    that no longer holds the centre of mass: the message names the time), -4 singular normal-force system, -5 non-finite
    state, -6 interrupted (Ctrl-C), -7 the body gained more kinetic energy over a step than
    its limbs and the wind can supply (the integrator did not resolve the friction law), -8
    the output at every step (t_eval None) outgrew its budget. message says how it ended;
    t_final [s] is where integration stopped. steady_cycles: the cycles simulated when a
    steady-state test ended the run early (every later cycle repeats the last one), else None.
    sensitivities (n, 6, k): d state / d parameter along the run [state units per parameter
    unit] for the k parameters ``sensitivity_names`` asked of :func:`simulate` (None when
    none were asked; at an event they are those at the event's time, its own dependence on
    the parameters not included).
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
    sensitivities: Optional[np.ndarray] = None
    sensitivity_names: tuple[str, ...] = ()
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
    def n_limbs(self) -> int:
        """The robot's number of limbs N (the columns of ``normal_forces``)."""
        return int(self.normal_forces.shape[1]) if self.normal_forces.ndim == 2 else 3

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
            external_force_N=src.get("external_force_N"),
        )[0]
        out = np.empty((flat.size, 6))
        out[order] = again.state[: flat.size]
        return out.reshape((*times.shape, 6)) if times.ndim else out[0]

    def raise_for_status(self) -> Trajectory:
        """Returns self on success, else raises IntegrationError carrying this trajectory."""
        if not self.success:
            raise IntegrationError(self)
        return self

    # --- figures and data out: one-line forwards to the layers above (tripedal.figures,
    # tripedal.drawing, tripedal.export), which register them in tripedal._extensions ---------

    def plot(self, fig: Optional[Figure] = None, *, path: Optional[PathLike] = None, title: Optional[str] = None) -> Figure:
        """Path [cm], position [cm] and heading ξ [deg] against time [s] on ``fig`` (default
        a new figure); written to ``path`` if given. Returns the matplotlib Figure."""
        return cast("Figure", _extensions.call("Trajectory.plot", self, fig, path=path, title=title))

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
        return cast("Axes", _extensions.call("Trajectory.draw", self, t, robot, gait, wind, ax, **kwargs))

    def animate(
        self, path: PathLike, robot: Optional[Robot] = None, gait: Optional[Gait] = None, wind: Optional[Wind] = None, **kwargs: Any
    ) -> AnimationStats:
        """Writes an animation (.gif, or .mp4 with ffmpeg) of the run: see
        :func:`tripedal.drawing.animate` (``fps``, ``speed``, ``dpi``, ...). ``robot``, ``gait``
        and ``wind`` default to the run's own (``source``, kept by :func:`simulate` and by
        :meth:`save`), so limbs and forces are exact. Returns AnimationStats."""
        return cast("AnimationStats", _extensions.call("Trajectory.animate", self, path, robot, gait, wind, **kwargs))

    def to_pandas(self) -> pd.DataFrame:
        """A pandas DataFrame, one row per time: see :func:`tripedal.export.trajectory_frame`
        (ImportError naming the missing package if pandas is not installed)."""
        return cast("pd.DataFrame", _extensions.call("Trajectory.to_pandas", self))

    def save(self, path: PathLike) -> Path:
        """Writes every field, and the problem the run solved (robot, gait, wind, options,
        events), to an .npz file; :meth:`load` reads it back. Returns the path."""
        return cast("Path", _extensions.call("Trajectory.save", self, path))

    @classmethod
    def load(cls, path: PathLike) -> Trajectory:
        """Reads a file written by :meth:`save` (``source`` is None for files written before
        trajectories kept their problem); a damaged or foreign file raises DataFileError."""
        return cast("Trajectory", _extensions.call("Trajectory.load", path))


def _state0(state0: Any) -> tuple[float, float, float, float, float, float]:
    if state0 is None:
        return (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    values = check.vector("state0", state0, 6, what="x, y, vx, vy, xi, omega [SI]", check_finite=False)
    return values[0], values[1], values[2], values[3], values[4], values[5]


def _t_eval(t_eval: Any) -> Optional[np.ndarray]:
    if t_eval is None:
        return None
    arr = check.array_1d("t_eval", t_eval, "s", check_finite=False, budget=check.ELEMENT_BUDGET / _row_values(3))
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
    external_force: tuple[float, float] = (0.0, 0.0),
    sensitivities: Optional[SensitivitiesDict] = None,
) -> ProblemDict:
    check.instance("robot", robot, Robot, "a tripedal.Robot")
    check.instance("gait", gait, Gait, "a tripedal.Gait")
    check_gait_fits(robot, gait)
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
        "external_force": external_force,
        "sensitivities": sensitivities or {"parameters": [], "error_control": False},
    }


def _external_force(force: Any) -> tuple[float, float]:
    if force is None:
        return (0.0, 0.0)
    return check.pair("external_force_N", force, "N", what="fx, fy, world frame")


def _sensitivities(names: Any, error_control: Any) -> Optional[SensitivitiesDict]:
    """The request of ``sensitivities`` (names; the core checks each and lists the allowed
    ones) and ``sensitivity_error_control``."""
    if not isinstance(error_control, (bool, np.bool_)):
        raise InvalidParameterError.of("sensitivity_error_control", error_control, "True or False")
    flag = bool(error_control)
    if names is None:
        return None
    if isinstance(names, str) or not isinstance(names, (list, tuple)) or not all(isinstance(n, str) for n in names):
        raise InvalidParameterError.of("sensitivities", names, "a list of parameter names such as ['mu', 'gain_0', 'force_x']")
    return {"parameters": list(names), "error_control": flag}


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


#: The options of a run given none (frozen: one instance serves every run).
_DEFAULT_OPTIONS = SolverOptions()


def _options(options: Optional[SolverOptions], rtol: Optional[float], atol: Optional[float], method: Optional[str] = None) -> SolverOptions:
    if options is None:
        options = _DEFAULT_OPTIONS if method is None else SolverOptions(method=method)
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
    external_force_N: Any = None,
    sensitivities: Optional[Sequence[str]] = None,
    sensitivity_error_control: bool = False,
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

    ``external_force_N``: a constant world-frame force (fx, fy) [N] on the body (a tether, a
    fan), default none. ``sensitivities``: names of parameters whose forward sensitivities
    the run carries, returned as ``Trajectory.sensitivities`` (n, 6, k) in that order: ``mu``
    (every limb's together), ``mu_<i>``, ``friction_eps`` [m/s], ``mass`` [kg], ``inertia``
    [kg m^2], ``com_offset_x``/``_y`` [m], ``gain_<i>`` (limb i's swing about its offset
    times 1 + g, at g = 0), ``offset_<i>`` [rad], ``force_x``/``_y`` [N] (the external force)
    and ``cd_area_m2`` [m^2] (the wind's C_d A_d); limbs count from 0. They are integrated
    with the state by the BDF (``method`` "bdf", or "auto", which then runs the BDF
    throughout; "rk45" and "rodas5p" are refused), and leave its steps unchanged unless
    ``sensitivity_error_control`` makes them part of the error test.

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
        external_force_N=external_force_N,
        sensitivities=sensitivities,
        sensitivity_error_control=sensitivity_error_control,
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
    external_force_N: Any = None,
    sensitivities: Optional[Sequence[str]] = None,
    sensitivity_error_control: bool = False,
) -> list[Trajectory]:
    """Simulates many runs in parallel in Rust (all cores, GIL released).

    Robots, gaits, t_end [s], winds and initial states broadcast against each other (each one
    value or one per run). ``t_eval`` [s] is one array for all runs or a list of arrays, one per
    run; ``state0`` is shape (6,) or (n, 6). Every input is checked before any run starts, and
    the output rows of all runs together must fit the memory budget (``ELEMENT_BUDGET`` floats).
    ``steady_state`` (one for all runs) ends each run once its cycles repeat (see SteadyState);
    ``events`` (one list for all runs) end each run at the first that happens (see simulate).
    ``surface`` (one, or one per run; None: the robot's own mu) gives friction by position.
    ``method``, ``external_force_N``, ``sensitivities`` and ``sensitivity_error_control`` as
    in :func:`simulate` (one for all runs). The runs with ``t_eval=None`` span at most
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
    rows = sum(check.size_of(tv) * _row_values(r.n_limbs if isinstance(r, Robot) else 3) for tv, r in zip(t_eval_l, robots_l) if tv is not None)
    check.size_budget("t_eval", rows, what="output values (runs x output times x values per row)")
    event_dicts = _events(events)
    force = _external_force(external_force_N)
    request = _sensitivities(sensitivities, sensitivity_error_control)
    t0_s = check.finite("t0", t0, "s")
    for g in gaits_l:
        check.instance("gait", g, Gait, "a tripedal.Gait")
    _every_step_cycles([(te, g) for te, g, tv in zip(t_end_l, gaits_l, t_eval_l) if tv is None], t0_s)
    problems = [
        _problem(r, g, te, tv, s, w, steady_state, event_dicts, t0=t0_s, surface=su, external_force=force, sensitivities=request)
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
        if force != (0.0, 0.0):
            source["external_force_N"] = force
        fields["sensitivity_names"] = tuple(fields["sensitivity_names"])
        out.append(Trajectory(**fields, source=source))
    return out
