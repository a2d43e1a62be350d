"""The paper's path-following experiment on a table of two materials, and the boundary sweep.

:func:`mixed_table` drives the simulated robot (the plant's imperfections and camera, no flow)
around the paper's rectangle on uniform polymer (mu 0.33), uniform sandpaper (0.88) and the two
laid side by side, the boundary through the middle of the rectangle either across its long
sides (``boundary_x``: the line x = w / 2) or its short ones (``boundary_y``: y = h / 2), with
several controllers over the same plant seeds (paired), and reports it like Table III.
:func:`boundary_sweep` walks each commanded direction open loop towards a boundary ahead of it
and measures how far the robot gets past it: the omnidirectional gaits stall a few centimetres
before a 0.33 / 0.88 boundary, the translation gaits cross it.
"""

from __future__ import annotations

import math
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Optional, Union, cast

import numpy as np

from . import _extensions, _futures
from . import _validation as check
from ._json import jsonable, write_json
from .control import Controller, follow_path
from .exceptions import InvalidParameterError
from .experiments import RunSummary, summarise
from .model import Gait, Robot, simulate_batch
from .paths import rectangle
from .plant import Imperfections, SimulatedPlant
from .selection import select_amplitudes
from .surface import Surface

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

__all__ = [
    "DEFAULT_MIXED_CONTROLLERS",
    "MIXED_CONTROLLERS",
    "MIXED_TABLES",
    "SWEEP_DIRECTIONS_DEG",
    "BoundarySweep",
    "MixedTable",
    "MixedTableSettings",
    "boundary_sweep",
    "mixed_table",
]

#: Tables: name -> title.
MIXED_TABLES = {
    "polymer": "polymer 0.33",
    "sandpaper": "sandpaper 0.88",
    "boundary_x": "boundary x = w/2",
    "boundary_y": "boundary y = h/2",
}
#: Controllers: name -> title. ``mpc`` predicts on its nominal robot (mu 0.85 everywhere),
#: ``mpc_table`` on the table itself (the controller knows the surface), ``mpc_table_h2`` the
#: same two commands ahead.
MIXED_CONTROLLERS = {
    "basic": "No PI",
    "pi": "PI, M_avg",
    "pi_adaptive": "PI, adaptive",
    "pi_escape": "PI, M_avg + escape",
    "pi_adaptive_escape": "PI, adaptive + escape",
    "mpc": "MPC",
    "mpc_table": "MPC on the table",
    "mpc_table_h2": "MPC on the table, 2 cmds",
}
#: The controllers :class:`MixedTableSettings` runs by default (the MPCs cost about 20 times a PI run).
DEFAULT_MIXED_CONTROLLERS = ("basic", "pi", "pi_adaptive", "pi_escape", "pi_adaptive_escape")


@dataclass(frozen=True)
class MixedTableSettings:
    """Settings of :func:`mixed_table` (defaults in brackets): ``seeds`` plant seeds from
    ``first_seed`` [10, from 0]; ``workers`` threads [2]; ``mu_polymer``, ``mu_sandpaper`` [-]
    the two materials [0.33, 0.88]; ``width_m`` [m] the boundary's tanh width [0.005];
    ``rectangle_m`` (width, height) [m] [(0.08, 0.05)]; ``max_commands`` per run [120];
    ``reach_radius_m`` [m] [0.015]; ``tables`` and ``controllers``: names from
    :data:`MIXED_TABLES` [all] and :data:`MIXED_CONTROLLERS` [:data:`DEFAULT_MIXED_CONTROLLERS`];
    ``imperfections`` [defaults]; ``continuous``: the plant runs its commands back to back
    instead of stopping between them as the firmware does [False]."""

    seeds: int = 10
    first_seed: int = 0
    workers: int = 2
    mu_polymer: float = 0.33
    mu_sandpaper: float = 0.88
    width_m: float = 0.005
    rectangle_m: tuple[float, float] = (0.08, 0.05)
    max_commands: int = 120
    reach_radius_m: float = 0.015
    tables: tuple[str, ...] = tuple(MIXED_TABLES)
    controllers: tuple[str, ...] = DEFAULT_MIXED_CONTROLLERS
    imperfections: Imperfections = field(default_factory=Imperfections)
    continuous: bool = False

    def __post_init__(self) -> None:
        for name in ("seeds", "workers", "max_commands"):
            check.integer(name, getattr(self, name), minimum=1)
        check.integer("first_seed", self.first_seed, minimum=0)
        if not isinstance(self.continuous, (bool, np.bool_)):
            raise InvalidParameterError.of("continuous", self.continuous, "True or False")
        check.non_negative("mu_polymer", self.mu_polymer, "-")
        check.non_negative("mu_sandpaper", self.mu_sandpaper, "-")
        check.positive("width_m", self.width_m, "m")
        rectangle(*check.pair("rectangle_m", self.rectangle_m, "m", what="width, height"))
        check.positive("reach_radius_m", self.reach_radius_m, "m")
        for name, known in (("tables", MIXED_TABLES), ("controllers", MIXED_CONTROLLERS)):
            value = getattr(self, name)
            if not isinstance(value, (tuple, list)) or not value or len(set(value)) != len(value) or any(v not in known for v in value):
                raise InvalidParameterError.of(name, value, "a non-empty tuple of distinct names from " + ", ".join(known))
            object.__setattr__(self, name, tuple(value))
        check.instance("imperfections", self.imperfections, Imperfections, "a tripedal.Imperfections")

    def surface(self, table: str) -> Surface:
        """The :class:`Surface` of ``table`` (a name from :data:`MIXED_TABLES`)."""
        check.choice("table", table, tuple(MIXED_TABLES))
        w, h = self.rectangle_m
        low, high = self.mu_polymer, self.mu_sandpaper
        if table == "polymer":
            return Surface.uniform(low)
        if table == "sandpaper":
            return Surface.uniform(high)
        if table == "boundary_x":
            return Surface.boundary(point=(w / 2, 0.0), normal_deg=0.0, mu_before=low, mu_after=high, width=self.width_m)
        if table == "boundary_y":
            return Surface.boundary(point=(0.0, h / 2), normal_deg=90.0, mu_before=low, mu_after=high, width=self.width_m)
        raise InvalidParameterError.of("table", table, "one of " + ", ".join(MIXED_TABLES))


def _controller(name: str, surface: Surface, gap_s: float) -> Controller:
    if name == "basic":
        return Controller.basic()
    if name.startswith("mpc"):
        return Controller.mpc(surface=None if name == "mpc" else surface, horizon=2 if name.endswith("h2") else 1, gap_s=gap_s)
    return Controller.pi(adaptive_friction="adaptive" in name, escape_stalls="escape" in name)


def _run_one(settings: MixedTableSettings, table: str, controller: str, seed: int) -> RunSummary:
    surface = settings.surface(table)
    plant = SimulatedPlant(Robot(), None, settings.imperfections, seed, surface=surface, continuous=settings.continuous)
    ctl = _controller(controller, surface, plant.gap_s)
    result = follow_path(plant, rectangle(*settings.rectangle_m), ctl, max_commands=settings.max_commands, reach_radius=settings.reach_radius_m)
    return RunSummary.of(table, controller, seed, result)


@dataclass
class MixedTable:
    """The experiment's outcome: ``settings``, every run (``runs``, :class:`RunSummary` with
    the table's name as ``condition``) and the wall time ``elapsed_s`` [s]."""

    settings: MixedTableSettings
    runs: list[RunSummary]
    elapsed_s: float

    def select(self, table: str, controller: str) -> list[RunSummary]:
        """The runs of one cell (every seed): ``table`` in :data:`MIXED_TABLES`, ``controller`` in :data:`MIXED_CONTROLLERS`."""
        check.choice("table", table, tuple(MIXED_TABLES))
        check.choice("controller", controller, tuple(MIXED_CONTROLLERS))
        return [r for r in self.runs if r.condition == table and r.controller == controller]

    def summary(self, table: str, controller: str) -> dict[str, Any]:
        """Means and standard deviations (``_sd``) over seeds of Delta [m] and mean ``|e|`` [m]
        (all runs) and T_c [s] (the completed ones), and ``completed_runs`` of ``runs``."""
        return summarise(self.select(table, controller), ("delta_m", "mean_error_m", "completion_s"))

    def table(self) -> str:
        """The result like Table III: Delta [m], T_c [s] and completed runs per table and controller."""
        s = self.settings
        lines = [
            f"Rectangle {100 * s.rectangle_m[0]:g} x {100 * s.rectangle_m[1]:g} cm on mixed tables: {s.seeds} seeds, no flow, "
            f"mu {s.mu_polymer:g} / {s.mu_sandpaper:g}, boundary width {1000 * s.width_m:g} mm, at most {s.max_commands} commands",
            f"{'table':20}{'controller':24}{'Delta [m]':>16}{'T_c [s]':>14}{'|e| [mm]':>10}{'done':>7}",
        ]
        for t in s.tables:
            for k in s.controllers:
                m = self.summary(t, k)
                delta = f"{m['delta_m']:>8.1f} +- {m['delta_m_sd']:<5.1f}"
                tc = f"{m['completion_s']:>7.1f} +- {m['completion_s_sd']:<4.1f}"
                done = f"{m['completed_runs']:>4}/{m['runs']:<2}"
                lines.append(f"{MIXED_TABLES[t]:20}{MIXED_CONTROLLERS[k]:24}{delta}{tc}{1000 * m['mean_error_m']:>10.1f}{done}")
        return "\n".join(lines)

    def to_json(self) -> dict[str, Any]:
        """Settings, per table and controller the summary, and every run's metrics."""
        s = self.settings
        settings = {k: getattr(s, k) for k in ("seeds", "first_seed", "mu_polymer", "mu_sandpaper", "width_m", "max_commands", "reach_radius_m")}
        settings.update(rectangle_m=list(s.rectangle_m), tables=list(s.tables), controllers=list(s.controllers))
        runs = [
            {k: getattr(r, k) for k in ("condition", "controller", "seed", "delta_m", "mean_error_m", "completion_s", "status", "n_commands")}
            for r in self.runs
        ]
        summary = {t: {k: self.summary(t, k) for k in s.controllers} for t in s.tables}
        return jsonable({"settings": settings, "tables": summary, "runs": runs, "elapsed_s": self.elapsed_s})  # type: ignore[no-any-return]

    def write_json(self, file: Union[str, Path]) -> Path:
        """Writes :meth:`to_json` to ``file`` (.json); a file that cannot be written raises DataFileError."""
        return write_json(file, self.to_json())

    def figure(self, path: Union[str, Path, None] = None, fig: Optional[Figure] = None) -> Figure:
        """Paths on the boundary tables and Delta per table (:func:`tripedal.figures.plot_mixed_table`)."""
        return cast("Figure", _extensions.call("MixedTable.figure", self, fig, path=path))


def mixed_table(settings: Optional[MixedTableSettings] = None) -> MixedTable:
    """Runs every table x controller x seed of ``settings`` on ``settings.workers`` threads
    (the result does not depend on their number)."""
    settings = MixedTableSettings() if settings is None else check.instance("settings", settings, MixedTableSettings, "a MixedTableSettings or None")
    jobs = [
        (t, k, s) for s in range(settings.first_seed, settings.first_seed + settings.seeds) for t in settings.tables for k in settings.controllers
    ]
    t0 = time.perf_counter()
    pool = ThreadPoolExecutor(max_workers=settings.workers)
    try:
        runs = [_futures.result(f) for f in [pool.submit(_run_one, settings, t, k, s) for t, k, s in jobs]]
    except BaseException:
        pool.shutdown(wait=False, cancel_futures=True)
        raise
    pool.shutdown()
    return MixedTable(settings, runs, time.perf_counter() - t0)


#: The directions :func:`boundary_sweep` commands by default [deg]: one third of the circle.
SWEEP_DIRECTIONS_DEG = tuple(2.5 * k for k in range(49))


@dataclass(frozen=True)
class BoundarySweep:
    """How far each commanded direction gets past a boundary ahead of it.

    ``directions_deg`` (n,) [deg, body frame] the commanded directions (the map's gaits);
    ``pairs`` (k, 2) [-] (mu behind, mu past) of each boundary; ``travelled_m`` (k, n) [m] the
    end position's distance from the start along the line's normal (the line lies at
    ``distance_m`` [m]); ``uniform_m`` (k, n) [m] the same on the behind material alone;
    ``cycles`` of each run.
    """

    directions_deg: np.ndarray
    pairs: np.ndarray
    travelled_m: np.ndarray
    uniform_m: np.ndarray
    distance_m: float
    cycles: int

    def plot(self, ax: Optional[Axes] = None, *, path: Union[str, Path, None] = None) -> Axes:
        """:func:`tripedal.figures.plot_boundary_sweep` of this sweep."""
        return cast("Axes", _extensions.call("BoundarySweep.plot", self, ax, path=path))


def boundary_sweep(
    directions_deg: Any = SWEEP_DIRECTIONS_DEG,
    pairs: Any = ((0.33, 0.88), (0.88, 0.33)),
    distance_m: float = 0.1,
    cycles: int = 30,
    width_m: float = 0.005,
) -> BoundarySweep:
    """For each direction [deg] (the shipped map's gait for it, the robot starting at rest at
    the origin with heading 0) and each (mu behind, mu past) pair [-], a boundary of ``width_m``
    [m] across the direction at ``distance_m`` [m]; runs ``cycles`` cycles, with and without it.
    Directions repeat every 120 deg by symmetry, so the default covers one third of the circle."""
    thetas = check.array_1d("directions_deg", directions_deg, "deg", min_size=1)
    table = check.float_array("pairs", pairs, "pairs (mu behind, mu past) of finite numbers >= 0 [-]", values_per_entry=2)
    if table.ndim != 2 or table.shape[1] != 2 or not np.all(np.isfinite(table)) or np.any(table < 0):
        raise InvalidParameterError.of("pairs", pairs, "pairs (mu behind, mu past) of finite numbers >= 0 [-], shape (k, 2)")
    distance = check.positive("distance_m", distance_m, "m")
    n_cycles = check.integer("cycles", cycles, minimum=1, maximum=10_000)
    width = check.positive("width_m", width_m, "m")
    check.size_budget("directions x pairs", check.product(thetas.size, table.shape[0], 2), budget=1e5, what="runs")
    gaits = [Gait(select_amplitudes(float(th))) for th in thetas]
    normals = [(math.cos(math.radians(th)), math.sin(math.radians(th))) for th in thetas]
    travelled = np.empty((table.shape[0], thetas.size))
    uniform = np.empty_like(travelled)
    t_end = n_cycles * gaits[0].period
    for k, (before, after) in enumerate(table):
        walls = [
            Surface.boundary(point=(distance * c, distance * s), normal_deg=float(th), mu_before=float(before), mu_after=float(after), width=width)
            for th, (c, s) in zip(thetas, normals)
        ]
        # one batch: each direction with its boundary, then on the behind material alone
        runs = simulate_batch(Robot(), gaits * 2, t_end, t_eval=[t_end], surface=walls + [Surface.uniform(float(before))] * len(gaits))
        ends = np.array([run.raise_for_status().position[-1, 0:2] for run in runs]).reshape(2, len(gaits), 2)
        along = ends[..., 0] * np.array([c for c, _ in normals]) + ends[..., 1] * np.array([s for _, s in normals])
        travelled[k], uniform[k] = along
    return BoundarySweep(thetas, table, travelled, uniform, distance, n_cycles)
