"""The paper's path-following experiment (Fig. 5, Table III) reproduced on the simulated robot.

3 controllers (the basic position update, PI and the model-predictive follower) x 3 flows (none,
towards 0 deg and towards 25 deg) on the rectangle, each over several plant seeds. A seed fixes
the robot's drawn imperfections, the turbulence and the camera noise, so every controller meets
the same robot and the same gusts (paired comparison). Runs go to a thread pool: the Rust simulator releases the
GIL, so ``workers`` threads keep that many cores busy.

The plant stops between commands as the firmware does (``continuous=True``: the former
back-to-back plant); the controllers select gaits through the steady map the paper used
(``gait_map="steady"``) or through the command map of the plant's cycles per command
(``"command"``).
"""

from __future__ import annotations

import dataclasses
import math
import textwrap
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable, Optional, Union, cast

import numpy as np

from . import _extensions, _futures
from . import _validation as check
from ._json import jsonable, write_json
from .command import HOST_GAP_S, CommandSpec
from .control import Controller, FollowResult, PISettings, Selector, follow_path, map_selector
from .exceptions import InvalidParameterError
from .gait_map import COMMAND_MAP_FILES, GaitMap, build_gait_map, default_command_map, default_gait_map
from .model import Robot, SolverOptions
from .paths import rectangle
from .plant import Imperfections, SimulatedPlant
from .turbulence import FITTED_DRAG_AREA_M2, PAPER_WIND_SPEED, WindField

if TYPE_CHECKING:  # pandas is optional
    import pandas as pd
    from matplotlib.figure import Figure

__all__ = [
    "CONDITIONS",
    "CONTROLLERS",
    "PAPER_REDUCTION_PCT",
    "PAPER_TABLE_III",
    "WINDS",
    "ReproduceSettings",
    "Reproduction",
    "RunSummary",
    "reproduce",
    "wind_for",
]

#: Flow conditions: name -> wind direction [deg] (None: no flow).
CONDITIONS: dict[str, Optional[float]] = {"no_flow": None, "flow_0deg": 0.0, "flow_25deg": 25.0}
#: The controllers :func:`reproduce` can run: the basic position update, PI, model-predictive.
CONTROLLERS = ("basic", "pi", "mpc")
#: The flows of ``ReproduceSettings.wind``: name -> what it is.
WINDS = {
    "measured": "6.4 -> 4.5 m/s across a 1 m table plus turbulence, C_d A_d = 0.02 m^2 (the paper's drag)",
    "uniform": "the paper's simulated 5.5 m/s, uniform and steady, C_d A_d = 0.02 m^2",
    "fitted": f"the measured flow with the drag area fitted to the paper's rows in flow, C_d A_d = {FITTED_DRAG_AREA_M2:g} m^2",
}
#: The maps ``ReproduceSettings.gait_map`` selects through.
GAIT_MAPS = ("steady", "command")
_CONTROLLER_TITLES = {"basic": "No PI", "pi": "With PI", "mpc": "MPC"}
_CONDITION_TITLES = {"no_flow": "no flow", "flow_0deg": "0 deg flow", "flow_25deg": "25 deg flow"}

#: Table III of the paper (experiments): Delta [m] and T_c [s].
PAPER_TABLE_III: dict[str, dict[str, dict[str, float]]] = {
    "no_flow": {"basic": {"delta_m": 3.39, "completion_s": 16.0}, "pi": {"delta_m": 1.81, "completion_s": 18.0}},
    "flow_0deg": {"basic": {"delta_m": 8.12, "completion_s": 39.0}, "pi": {"delta_m": 2.81, "completion_s": 26.0}},
    "flow_25deg": {"basic": {"delta_m": 5.34, "completion_s": 21.0}, "pi": {"delta_m": 2.73, "completion_s": 36.0}},
}
#: The paper's reduction of Delta by PI [%] as its text quotes it, rounded (Table III itself
#: gives 46.6, 65.4 and 48.9 %).
PAPER_REDUCTION_PCT = {"no_flow": 46, "flow_0deg": 65, "flow_25deg": 49}


@dataclass(frozen=True)
class ReproduceSettings:
    """Settings of :func:`reproduce` (defaults in brackets).

    ``seeds`` plant seeds ``first_seed .. first_seed + seeds - 1`` [10, from 0]; ``workers``
    threads [2]; ``wind``: one of :data:`WINDS`: ``"measured"`` (the experiment's flow: 6.4 ->
    4.5 m/s across a 1 m table plus turbulence, see :meth:`WindField.measured`), ``"uniform"``
    (the paper's simulated 5.5 m/s) or ``"fitted"`` (the measured flow with the drag area fitted
    to the paper's rows in flow, :data:`~tripedal.turbulence.FITTED_DRAG_AREA_M2`)
    ["measured"]; ``drag_area_m2`` [m^2]: ``C_d A_d`` of the flow instead of the wind
    setting's own (None: 0.02, the paper's, or the fitted one for ``"fitted"``) [None]; ``rectangle_m`` (width, height) [m] [(0.08, 0.05)];
    ``max_commands`` per run [80]; ``reach_radius_m`` [0.015]; ``cycles_per_command`` [1];
    ``continuous``: the plant runs its commands back to back instead of stopping between them
    [False]; ``gap_s`` [s]: the stopping plant's gap after each command's cycles
    [:data:`~tripedal.command.HOST_GAP_S`]; ``gait_map``: ``"steady"`` (the shipped steady map,
    the paper's) or ``"command"`` (the command map of ``cycles_per_command`` cycles: shipped for
    1 and 2, built for others) ["steady"];
    ``camera_rate_hz`` [60]; ``kp_deg_per_cm`` [15], ``ki_deg_per_cm`` [1],
    ``integral_limit_deg`` [30], ``max_correction_deg`` [60] and ``integral_at_switch``
    ["reset"] of the PI runs (see :class:`~tripedal.control.PISettings`);
    ``imperfections`` [:class:`Imperfections` defaults]; ``robot`` [the paper's]; ``options``
    the solver's [None: the simulator's defaults]; ``controllers``: which of :data:`CONTROLLERS`
    run [all three]; ``mpc_time_weight`` [-] the MPC's ``time_weight`` [2.0] (see
    :class:`~tripedal.control.MPCSettings`; the MPC predicts on the nominal
    ``robot`` with its own solver settings, and with the plant's gap).
    """

    seeds: int = 10
    first_seed: int = 0
    workers: int = 2
    wind: str = "measured"
    drag_area_m2: Optional[float] = None
    rectangle_m: tuple[float, float] = (0.08, 0.05)
    max_commands: int = 80
    reach_radius_m: float = 0.015
    cycles_per_command: int = 1
    continuous: bool = False
    gap_s: float = HOST_GAP_S
    gait_map: str = "steady"
    camera_rate_hz: float = 60.0
    kp_deg_per_cm: float = 15.0
    ki_deg_per_cm: float = 1.0
    integral_limit_deg: float = 30.0
    max_correction_deg: float = 60.0
    integral_at_switch: str = "reset"
    imperfections: Imperfections = field(default_factory=Imperfections)
    robot: Robot = field(default_factory=Robot)
    options: Optional[SolverOptions] = None
    controllers: tuple[str, ...] = CONTROLLERS
    mpc_time_weight: float = 2.0

    def __post_init__(self) -> None:
        for name in ("seeds", "workers", "max_commands"):
            check.integer(name, getattr(self, name), minimum=1)
        check.integer("cycles_per_command", self.cycles_per_command, minimum=1, maximum=1_000_000)
        check.integer("first_seed", self.first_seed, minimum=0)
        allowed = "a non-empty tuple of distinct names from " + ", ".join(CONTROLLERS)
        if not isinstance(self.controllers, (tuple, list)) or not self.controllers or not all(isinstance(k, str) for k in self.controllers):
            raise InvalidParameterError.of("controllers", self.controllers, allowed)
        if len(set(self.controllers)) != len(self.controllers) or any(k not in CONTROLLERS for k in self.controllers):
            raise InvalidParameterError.of("controllers", self.controllers, allowed)
        object.__setattr__(self, "controllers", tuple(k for k in CONTROLLERS if k in self.controllers))
        check.non_negative("mpc_time_weight", self.mpc_time_weight, "-")
        check.size_budget("seeds", self.seeds * len(CONDITIONS) * len(self.controllers), budget=1e6, what="runs")
        check.choice("wind", self.wind, tuple(WINDS))
        if self.drag_area_m2 is not None:
            check.positive("drag_area_m2", self.drag_area_m2, "m^2")
        check.choice("gait_map", self.gait_map, GAIT_MAPS)
        if not isinstance(self.continuous, (bool, np.bool_)):
            raise InvalidParameterError.of("continuous", self.continuous, "True or False")
        check.gap("gap_s", self.gap_s)
        width, height = check.pair("rectangle_m", self.rectangle_m, "m", what="width, height")
        rectangle(width, height)
        check.positive("reach_radius_m", self.reach_radius_m, "m")
        check.positive("camera_rate_hz", self.camera_rate_hz, "Hz")
        check.size_budget(
            "camera_rate_hz", check.product(self.camera_rate_hz, self.cycles_per_command + self.gap_s), budget=1e6, what="frames per command"
        )
        check.instance("imperfections", self.imperfections, Imperfections, "a tripedal.Imperfections")
        check.instance("robot", self.robot, Robot, "a tripedal.Robot")
        if self.options is not None:
            check.instance("options", self.options, SolverOptions, "a tripedal.SolverOptions or None")
        PISettings(self.kp_deg_per_cm, self.ki_deg_per_cm, self.integral_limit_deg, self.max_correction_deg, self.integral_at_switch)

    @property
    def plant_gap_s(self) -> float:
        """The plant's gap after each command's cycles [s]: 0 for the continuous plant."""
        return 0.0 if self.continuous else self.gap_s

    def selection_map(self) -> GaitMap:
        """The map the controllers select through: the shipped steady map, or the command map of
        ``cycles_per_command`` cycles (built, from rest with ``gap_s``, if none is shipped)."""
        if self.gait_map == "steady":
            return default_gait_map()
        if self.cycles_per_command in COMMAND_MAP_FILES:
            return default_command_map(self.cycles_per_command)
        return build_gait_map(self.robot, per_command=CommandSpec(self.cycles_per_command, self.gap_s), progress=False)

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready settings (SI units, as the field names say)."""
        d = {f.name: getattr(self, f.name) for f in dataclasses.fields(self) if f.name not in ("imperfections", "robot", "options")}
        d["rectangle_m"] = list(self.rectangle_m)
        d["controllers"] = list(self.controllers)
        d["imperfections"] = dataclasses.asdict(self.imperfections)
        d["robot"] = dataclasses.asdict(self.robot)
        d["options"] = None if self.options is None else dataclasses.asdict(self.options)
        d["wind_fields"] = {
            c: None if wf is None else dataclasses.asdict(wf) for c, wf in ((c, wind_for(c, self.wind, self.drag_area_m2)) for c in CONDITIONS)
        }
        return jsonable(d)  # type: ignore[no-any-return]


def wind_for(condition: str, kind: str = "measured", drag_area_m2: Optional[float] = None) -> Optional[WindField]:
    """The wind field of a flow ``condition`` (see :data:`CONDITIONS`); ``kind`` one of
    :data:`WINDS` and ``drag_area_m2`` [m^2] (None: the kind's own), as in
    :class:`ReproduceSettings`."""
    check.choice("condition", condition, tuple(CONDITIONS))
    check.choice("kind", kind, tuple(WINDS))
    direction = CONDITIONS[condition]
    if direction is None:
        return None
    flow = WindField.uniform(direction, PAPER_WIND_SPEED) if kind == "uniform" else WindField.measured(direction)
    if drag_area_m2 is None and kind == "fitted":
        drag_area_m2 = FITTED_DRAG_AREA_M2
    return flow if drag_area_m2 is None else dataclasses.replace(flow, drag_area_m2=check.positive("drag_area_m2", drag_area_m2, "m^2"))


@dataclass(frozen=True)
class RunSummary:
    """One run of the experiment: its ``condition``, ``controller`` ("basic", "pi" or "mpc") and ``seed``,
    the metrics of :class:`~tripedal.control.FollowResult` (SI), its ``status`` and
    ``n_commands``, the measured track ``samples`` (n, 4): t [s], x, y [m], xi [rad], and
    ``command_xy`` (n_commands + 1, 2) [m]: the poses the commands were decided on, then the
    last sample."""

    condition: str
    controller: str
    seed: int
    delta_m: float
    mean_error_m: float
    max_error_m: float
    completion_s: float
    command_mean_error_m: float
    completed: bool
    status: str
    n_commands: int
    samples: np.ndarray
    command_xy: np.ndarray

    @classmethod
    def of(cls, condition: str, controller: str, seed: int, r: FollowResult) -> RunSummary:
        """The summary of run ``r`` of ``controller`` in ``condition`` with plant ``seed``."""
        check.instance("r", r, FollowResult, "a tripedal.FollowResult")
        check.text("condition", condition)
        check.text("controller", controller)
        check.integer("seed", seed, minimum=0)
        return cls(
            condition,
            controller,
            seed,
            r.delta_m,
            r.mean_error_m,
            r.max_error_m,
            r.completion_s,
            r.command_mean_error_m,
            r.completed,
            r.status,
            r.n_commands,
            r.samples,
            np.vstack([np.array([[c.x, c.y] for c in r.commands]).reshape(-1, 2), r.samples[-1:, 1:3]]),
        )


def run_one(
    settings: ReproduceSettings, condition: str, controller: str, seed: int, select: Selector, stop: Optional[threading.Event] = None
) -> RunSummary:
    """One run of the experiment (deterministic in its arguments). Once ``stop`` is set, the
    run ends before its next command as if interrupted (status "interrupted")."""
    plant = SimulatedPlant(
        settings.robot,
        wind_for(condition, settings.wind, settings.drag_area_m2),
        settings.imperfections,
        seed,
        cycles_per_command=settings.cycles_per_command,
        camera_rate=settings.camera_rate_hz,
        options=settings.options,
        continuous=settings.continuous,
        gap_s=settings.plant_gap_s,
    )
    ctl: Controller
    if controller == "basic":
        ctl = Controller.basic(select)
    elif controller == "mpc":
        ctl = Controller.mpc(select, time_weight=settings.mpc_time_weight, robot=settings.robot, gap_s=settings.plant_gap_s)
    else:
        ctl = Controller.pi(
            settings.kp_deg_per_cm,
            settings.ki_deg_per_cm,
            select=select,
            integral_limit_deg=settings.integral_limit_deg,
            max_correction_deg=settings.max_correction_deg,
            integral_at_switch=settings.integral_at_switch,
        )

    def stop_here(record: object) -> None:
        if stop is not None and stop.is_set():
            raise KeyboardInterrupt  # the loop ends the run with what it measured

    result = follow_path(
        plant, rectangle(*settings.rectangle_m), ctl, max_commands=settings.max_commands, reach_radius=settings.reach_radius_m, on_command=stop_here
    )
    return RunSummary.of(condition, controller, seed, result)


def _stats(values: list[float]) -> tuple[float, float]:
    arr = np.asarray([v for v in values if math.isfinite(v)], dtype=float)
    if arr.size == 0:
        return math.nan, math.nan
    return float(arr.mean()), float(arr.std(ddof=1)) if arr.size > 1 else 0.0


def _reduction_pct(value: float, reference: float) -> float:
    """How much smaller ``value`` is than ``reference`` [%]; nan for a reference of 0 (a run
    that never left its start)."""
    return 100.0 * (1.0 - value / reference) if reference != 0.0 else math.nan


def summarise(runs: list[RunSummary], keys: tuple[str, ...]) -> dict[str, Any]:
    """Mean and standard deviation (``KEY_sd``) over ``runs`` of each metric in ``keys`` (its
    finite values: T_c of the completed runs), ``completed_runs`` and the number of ``runs``."""
    out: dict[str, Any] = {}
    for key in keys:
        out[key], out[key + "_sd"] = _stats([getattr(r, key) for r in runs])
    out["completed_runs"] = sum(r.completed for r in runs)
    out["runs"] = len(runs)
    return out


@dataclass
class Reproduction:
    """The experiment's outcome: ``settings``, every run (``runs``) and the wall time
    ``elapsed_s`` [s]."""

    settings: ReproduceSettings
    runs: list[RunSummary]
    elapsed_s: float

    def select(self, condition: str, controller: str) -> list[RunSummary]:
        """The runs of one cell (every seed): ``condition`` in :data:`CONDITIONS`, ``controller`` in :data:`CONTROLLERS`."""
        check.choice("condition", condition, tuple(CONDITIONS))
        check.choice("controller", controller, CONTROLLERS)
        return [r for r in self.runs if r.condition == condition and r.controller == controller]

    def summary(self, condition: str, controller: str) -> dict[str, Any]:
        """Means over seeds (and standard deviations, ``_sd``) of one cell. Completion time
        is averaged over the completed runs; Delta and the errors over all."""
        runs = self.select(condition, controller)
        out = summarise(runs, ("delta_m", "mean_error_m", "max_error_m", "completion_s", "command_mean_error_m"))
        out["completed"] = all(r.completed for r in runs)
        return out

    def reduction_pct(self, condition: str, controller: str = "pi", against: str = "basic") -> float:
        """Reduction of the mean Delta by ``controller`` against ``against`` [%] (default PI
        against the basic update); nan unless both ran."""
        check.choice("controller", controller, CONTROLLERS)
        check.choice("against", against, CONTROLLERS)
        if controller not in self.settings.controllers or against not in self.settings.controllers:
            check.choice("condition", condition, tuple(CONDITIONS))
            return math.nan
        b, p = self.summary(condition, against)["delta_m"], self.summary(condition, controller)["delta_m"]
        return _reduction_pct(float(p), float(b))

    def paired_reduction_pct(self, condition: str, controller: str = "pi", against: str = "basic") -> tuple[float, float]:
        """Mean and standard deviation over seeds of each seed's own reduction of Delta [%] by
        ``controller`` against ``against``."""
        b = {r.seed: r.delta_m for r in self.select(condition, against)}
        p = {r.seed: r.delta_m for r in self.select(condition, controller)}
        return _stats([_reduction_pct(p[s], b[s]) for s in b if s in p])

    def to_json(self) -> dict[str, Any]:
        """The result file's schema: settings, seeds, per condition and controller the means over
        seeds (plus ``_sd`` spreads, run counts, PI's reduction against basic and, as
        ``mpc_reduction_pct``, the MPC's against PI [%]), the paper's figures, and each run's
        metrics and status under ``runs``."""
        conditions: dict[str, Any] = {}
        for c in CONDITIONS:
            conditions[c] = {k: self.summary(c, k) for k in self.settings.controllers}
            conditions[c]["reduction_pct"] = self.reduction_pct(c)
            conditions[c]["mpc_reduction_pct"] = self.reduction_pct(c, "mpc", "pi")
        paper = {c: {**{k: dict(v) for k, v in cells.items()}, "reduction_pct": PAPER_REDUCTION_PCT[c]} for c, cells in PAPER_TABLE_III.items()}
        runs = [
            {
                "condition": r.condition,
                "controller": r.controller,
                "seed": r.seed,
                "delta_m": r.delta_m,
                "mean_error_m": r.mean_error_m,
                "max_error_m": r.max_error_m,
                "completion_s": r.completion_s,
                "command_mean_error_m": r.command_mean_error_m,
                "status": r.status,
                "n_commands": r.n_commands,
            }
            for r in self.runs
        ]
        return jsonable(  # type: ignore[no-any-return]
            {
                "settings": self.settings.as_dict(),
                "seeds": self.settings.seeds,
                "conditions": conditions,
                "paper": paper,
                "runs": runs,
                "elapsed_s": self.elapsed_s,
            }
        )

    def write_json(self, file: Union[str, Path]) -> Path:
        """Writes :meth:`to_json` to ``file`` (.json; NaN and inf as null); a file that cannot be
        written raises DataFileError."""
        return write_json(file, self.to_json())

    def to_pandas(self) -> pd.DataFrame:
        """A pandas DataFrame, one row per run (condition, controller, seed, Delta, T_c,
        completed, ...): see :func:`tripedal.export.reproduction_frame` (ImportError if pandas
        is not installed)."""
        return cast("pd.DataFrame", _extensions.call("Reproduction.to_pandas", self))

    def table(self) -> str:
        """Table III as the simulation finds it (mean +- sd over seeds) beside the paper's."""
        s = self.settings
        plant = "continuous plant" if s.continuous else f"stop-start plant ({1000 * s.gap_s:g} ms gap)"
        lines = [
            f"Table III, simulated: {s.seeds} seeds, {s.wind} wind, {plant}, {s.cycles_per_command} cycle(s) per command, "
            f"{s.gait_map} map, rectangle {100 * s.rectangle_m[0]:g} x {100 * s.rectangle_m[1]:g} cm, "
            f"camera {s.camera_rate_hz:g} Hz, reach {100 * s.reach_radius_m:g} cm; "
            "Delta [m], T_c [s], mean |e| [mm] at every frame and once per command",
            f"{'':12}{'':8}{'Delta sim':>16}{'paper':>7}{'T_c sim':>14}{'paper':>7}{'|e| frame':>11}{'|e| cmd':>9}{'done':>7}",
        ]
        for c in CONDITIONS:
            for k in s.controllers:
                m, p = self.summary(c, k), PAPER_TABLE_III[c].get(k)
                delta = f"{m['delta_m']:.2f} +- {m['delta_m_sd']:.2f}"
                tc = f"{m['completion_s']:.1f} +- {m['completion_s_sd']:.1f}"
                paper_delta = f"{p['delta_m']:>7.2f}" if p else f"{'-':>7}"
                paper_tc = f"{p['completion_s']:>7.0f}" if p else f"{'-':>7}"
                lines.append(
                    f"{_CONDITION_TITLES[c]:12}{_CONTROLLER_TITLES[k]:8}{delta:>16}{paper_delta}{tc:>14}{paper_tc}"
                    f"{1000 * m['mean_error_m']:>11.2f}{1000 * m['command_mean_error_m']:>9.2f}{m['completed_runs']:>4}/{m['runs']:<2}"
                )
        pairs = [(k, a, f"by {_CONTROLLER_TITLES[k]} against {_CONTROLLER_TITLES[a]}") for k, a in (("pi", "basic"), ("mpc", "pi"))]
        for k, a, title in pairs:
            if k not in s.controllers or a not in s.controllers:
                continue
            lines.append(f"Reduction {title} [%]   Delta: of the means (per-seed mean +- sd)   |e| once per command   paper")
            for c in CONDITIONS:
                pm, ps = self.paired_reduction_pct(c, k, a)
                b, p = self.summary(c, a)["command_mean_error_m"], self.summary(c, k)["command_mean_error_m"]
                paper = f"{PAPER_REDUCTION_PCT[c]:>11}" if k == "pi" else f"{'-':>11}"
                lines.append(
                    f"  {_CONDITION_TITLES[c]:12}{self.reduction_pct(c, k, a):14.0f} ({pm:5.0f} +- {ps:3.0f}){_reduction_pct(p, b):24.0f}{paper}"
                )
        return "\n".join(lines)

    def notes(self) -> str:
        """How to read :meth:`table` beside the paper: why the simulated Delta is several times
        the paper's (with this result's ratio) and what a negative reduction means."""
        ratios = [
            self.summary(c, k)["delta_m"] / PAPER_TABLE_III[c][k]["delta_m"]
            for c in CONDITIONS
            for k in ("basic", "pi")
            if k in self.settings.controllers
        ]
        lines = []
        finite = [r for r in ratios if math.isfinite(r)]
        if finite:
            lines.append(
                f"Delta here is {min(finite):.1f}-{max(finite):.1f} times the paper's: it sums |e| over every camera frame "
                f"({self.settings.camera_rate_hz:g} Hz), so it counts the body's 1-2 cm back-and-forth within each cycle, "
                "which no once-per-cycle controller removes (the paper does not state its camera rate); compare the "
                "reductions and |e| once per command instead."
            )
        lines.append("A negative reduction means the controller's Delta is larger than the one it is compared against: it made the path worse.")
        return "\n".join(textwrap.fill(line, 110, subsequent_indent="  ") for line in lines)

    def figure(self, path: Union[str, Path, None] = None, highlight_seed: Optional[int] = None, fig: Optional[Figure] = None) -> Figure:
        """Fig. 5 on ``fig`` (default a new figure), written to ``path`` if given: see
        :func:`tripedal.figures.plot_reproduction`. Returns the matplotlib Figure."""
        return cast("Figure", _extensions.call("Reproduction.figure", self, fig, path=path, highlight_seed=highlight_seed))


def reproduce(
    settings: Optional[ReproduceSettings] = None,
    *,
    select: Optional[Selector] = None,
    on_run: Optional[Callable[[RunSummary], None]] = None,
) -> Reproduction:
    """Runs the (up to) 3 x 3 experiment over ``settings.seeds`` seeds on ``settings.workers`` threads;
    ``select`` is the gait selection (default through ``settings.selection_map()``), ``on_run``
    sees each finished run (in submission order). The result does not depend on the number of
    workers."""
    settings = ReproduceSettings() if settings is None else check.instance("settings", settings, ReproduceSettings, "a ReproduceSettings or None")
    if select is not None and not callable(select):
        raise InvalidParameterError.of("select", select, "a function theta_deg -> three amplitudes [deg], or None (the shipped map)")
    if on_run is not None and not callable(on_run):
        raise InvalidParameterError.of("on_run", on_run, "a function or None")
    select = select or map_selector(settings.selection_map())
    jobs = [(c, k, s) for s in range(settings.first_seed, settings.first_seed + settings.seeds) for c in CONDITIONS for k in settings.controllers]
    t0 = time.perf_counter()
    runs: list[RunSummary] = []
    stop = threading.Event()
    pool = ThreadPoolExecutor(max_workers=settings.workers)
    try:
        futures = [pool.submit(run_one, settings, c, k, s, select, stop) for c, k, s in jobs]
        for f in futures:
            r = _futures.result(f)
            runs.append(r)
            if on_run is not None:
                on_run(r)
    except BaseException:
        # Ctrl-C (or a failure): drop the queued runs and end the running ones at their next
        # command, so that the threads (which the interpreter joins at exit) stop at once.
        stop.set()
        pool.shutdown(wait=False, cancel_futures=True)
        raise
    pool.shutdown()
    return Reproduction(settings, runs, time.perf_counter() - t0)
