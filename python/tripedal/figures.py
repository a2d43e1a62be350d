"""The package's figures: trajectories, path following, gait maps, Fig. 3 and Fig. 5.

Every function draws on the ``ax`` (one panel) or ``fig`` (several panels) it is given, or on a
new figure; returns the Axes or Figure; and writes a file only when given ``path``. None of
them changes matplotlib's backend (see :mod:`tripedal.plotting`). Positions are in centimetres,
angles in degrees, labels read "quantity [unit]" with the paper's symbols (α, θ, ξ, μ, Δ).
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import TYPE_CHECKING, Any, Optional, Union

import numpy as np

from . import _extensions
from . import _validation as check
from ._files import PathLike
from .exceptions import InvalidParameterError
from .gaits import family_text
from .model import Gait, Robot, SolverOptions, Trajectory, simulate
from .plotting import CM, axes_for, figure_path, finish, finish_axes, legend_outside, new_figure, tidy, wind_arrow

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from .control import FollowResult
    from .experiments import Reproduction
    from .gait_map import GaitMap, MonteCarloGaitMap
    from .mixed_table import BoundarySweep, MixedTable

__all__ = [
    "FIG3_ROTATION",
    "FIG3_TRANSLATION",
    "fig3",
    "plot_boundary_sweep",
    "plot_follow",
    "plot_follow_errors",
    "plot_gait_map",
    "plot_mixed_table",
    "plot_monte_carlo_map",
    "plot_reproduction",
    "plot_trajectory",
]

#: The paper's translation gait of Fig. 3, (0, 30, -30) deg at 1 Hz: walks towards the idle limb 1.
FIG3_TRANSLATION = Gait(amplitudes_deg=(0.0, 30.0, -30.0), frequency=1.0, phases_deg=(0.0, 0.0, 0.0))
#: The paper's rotation gait of Fig. 3, (30, 30, 30) deg with phases (0, 120, 240) deg: turns in place.
FIG3_ROTATION = Gait(amplitudes_deg=(30.0, 30.0, 30.0), frequency=1.0, phases_deg=(0.0, 120.0, 240.0))


def _of(name: str, value: Any, module: str, cls: str) -> None:
    """``value`` must be a ``cls`` of ``tripedal.<module>`` (imported here: the figures'
    subjects import this module)."""
    import importlib

    check.instance(name, value, getattr(importlib.import_module(f"tripedal.{module}"), cls), f"a tripedal.{cls}")


def _figure_for(fig: Optional[Figure], path: Optional[PathLike], figsize: tuple[float, float]) -> Figure:
    """``fig`` itself, or a new figure (bare when only written to ``path``, checked first)."""
    if path is not None:
        figure_path("path", path)
    check.figure("fig", fig)
    if fig is not None:
        return fig
    return new_figure(figsize, for_file=path is not None)


# --- trajectories -----------------------------------------------------------------------------


def plot_trajectory(traj: Trajectory, fig: Optional[Figure] = None, *, path: Optional[PathLike] = None, title: Optional[str] = None) -> Figure:
    """Three panels: the path of the centre of mass [cm] with heading arrows, position x, y
    [cm] against time [s], and heading ξ [deg] against time. Returns the Figure."""
    from .plotting import plot_path

    check.instance("traj", traj, Trajectory, "a tripedal.Trajectory")
    check.optional_text("title", title)
    fig = _figure_for(fig, path, (11.0, 3.8))
    grid = fig.add_gridspec(1, 3, width_ratios=(1.0, 1.15, 1.15))
    ax_path = fig.add_subplot(grid[0])
    plot_path(traj, ax_path)
    ax_pos = fig.add_subplot(grid[1])
    ax_pos.plot(traj.t, CM * traj.position[:, 0], color="C0", label="x")
    ax_pos.plot(traj.t, CM * traj.position[:, 1], color="C1", label="y")
    ax_pos.set_xlabel("time t [s]")
    ax_pos.set_ylabel("position [cm]")
    tidy(ax_pos)
    legend_outside(ax_pos)
    ax_xi = fig.add_subplot(grid[2])
    ax_xi.plot(traj.t, np.degrees(traj.heading), color="C3")
    ax_xi.set_xlabel("time t [s]")
    ax_xi.set_ylabel("heading ξ [deg]")
    tidy(ax_xi)
    if title:
        fig.suptitle(title)
    finish(fig, path)
    return fig


# --- path following ---------------------------------------------------------------------------


def _command_poses(result: FollowResult) -> np.ndarray:
    """The pose each command started from, then the last sample [m], shape (k + 1, 2)."""
    poses = [(c.x, c.y) for c in result.commands] + [tuple(result.position[-1])]
    return np.asarray(poses, dtype=float).reshape(-1, 2)


def plot_follow(
    result: FollowResult,
    ax: Optional[Axes] = None,
    *,
    path: Optional[PathLike] = None,
    wind: Optional[Any] = None,
    title: Optional[str] = None,
    every_frame: bool = True,
) -> Axes:
    """The measured path [cm] of a path-following run against the nominal path: the pose at
    every command (thick, with markers) over every camera frame (thin, faint, the within-cycle
    back-and-forth), the start, the targets with their reach circles, and the wind (any object
    with ``speed`` [m/s] and ``direction_deg``, e.g. :class:`~tripedal.Wind` or
    :class:`~tripedal.WindField`) as an arrow. Returns the Axes."""
    from matplotlib.patches import Circle

    _of("result", result, "control", "FollowResult")
    check.optional_text("title", title)
    every_frame = check.flag("every_frame", every_frame)
    wind_speed, wind_dir = check.wind_of("wind", wind) or (0.0, 0.0)
    ax = axes_for(ax, path, (5.5, 5.5))
    nominal = CM * result.nominal()
    if every_frame:
        frames = CM * result.position
        ax.plot(frames[:, 0], frames[:, 1], color="C0", lw=0.5, alpha=0.35, label="every camera frame", zorder=2)
    poses = CM * _command_poses(result)
    ax.plot(poses[:, 0], poses[:, 1], "o-", color="C0", ms=3.0, lw=1.6, label="pose at each command", zorder=3)
    ax.plot(nominal[:, 0], nominal[:, 1], "--", color="0.2", lw=1.1, label="nominal path", zorder=1)
    targets = nominal[1:]
    ax.plot(targets[:, 0], targets[:, 1], "s", color="C3", ms=4.5, label="targets", zorder=4)
    for x, y in targets:
        ax.add_patch(Circle((x, y), CM * result.reach_radius, fill=False, color="C3", lw=0.6, alpha=0.6, zorder=1))
    ax.plot(nominal[0, 0], nominal[0, 1], "o", color="C2", ms=7, mec="black", label="start", zorder=5)
    if wind_speed > 0:
        wind_arrow(ax, wind_dir, wind_speed)
    ax.set_xlabel("x [cm]")
    ax.set_ylabel("y [cm]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.margins(0.12)
    tidy(ax)
    legend_outside(ax, ncol=3)
    ax.set_title(title or f"{result.path.name}: Δ = {result.delta_m:.2f} m, {result.n_commands} commands, {result.status}", fontsize="medium")
    finish_axes(ax, path)
    return ax


def plot_follow_errors(result: FollowResult, ax: Optional[Axes] = None, *, path: Optional[PathLike] = None) -> Axes:
    """Distance from the nominal path [cm] against time [s]: every camera frame (thin) and the
    pose at each command (thick), with the times targets were reached. Returns the Axes."""
    _of("result", result, "control", "FollowResult")
    ax = axes_for(ax, path, (6.0, 3.5))
    t = result.samples[:, 0]
    ax.plot(t, CM * result.path_errors_m, color="C0", lw=0.5, alpha=0.4, label="every camera frame")
    idx = np.searchsorted(t, [c.t for c in result.commands])
    idx = np.clip(idx, 0, len(t) - 1)
    ax.plot(t[idx], CM * result.path_errors_m[idx], "o-", color="C0", ms=3, lw=1.5, label="at each command")
    for k, tr in enumerate(result.reached_s):
        ax.axvline(tr, color="C3", lw=0.8, ls=":", label="target reached" if k == 0 else None)
    ax.set_xlabel("time t [s]")
    ax.set_ylabel("distance from path |e| [cm]")
    tidy(ax)
    legend_outside(ax, ncol=3)
    finish_axes(ax, path)
    return ax


# --- gait maps --------------------------------------------------------------------------------


def _points(measured: Union[PathLike, np.ndarray]) -> np.ndarray:
    """(α, θ) points [deg], shape (n, 2), from an array or a CSV file of them."""
    if isinstance(measured, (str, Path)):
        from .gait_map.io import read_points

        return read_points(measured)
    allowed = "(n, 2) finite alpha_deg, theta_deg rows [deg], or the name of a CSV of them"
    if isinstance(measured, (bytes, os.PathLike)):
        raise InvalidParameterError.of("measured", measured, allowed)
    pts = check.float_array("measured", measured, allowed, values_per_entry=2)
    if pts.ndim != 2 or pts.shape[1] != 2 or not np.all(np.isfinite(pts)):
        raise InvalidParameterError.of("measured", measured, allowed)
    return pts


def plot_gait_map(
    gm: GaitMap, ax: Optional[Axes] = None, *, path: Optional[PathLike] = None, measured: Optional[Union[PathLike, np.ndarray]] = None
) -> Axes:
    """Fig. 4: direction of travel θ [deg] against α [deg], one dashed curve per μ and M_avg
    (thick). ``measured``: (n, 2) points (α, θ) [deg], or a CSV of them, drawn as circles."""
    _of("gm", gm, "gait_map", "GaitMap")
    pts = None if measured is None else _points(measured)  # before drawing
    ax = axes_for(ax, path, (5.5, 4.5))
    for i, mu in enumerate(gm.mus):
        ax.plot(gm.alphas_deg, gm.theta_deg[i], lw=1.0, ls="--", label=f"M, μ = {mu:g}")
    ax.plot(gm.alphas_deg, gm.theta_avg_deg, lw=2.2, color="C3", label="M_avg")
    if pts is not None:
        ax.plot(pts[:, 0], pts[:, 1], "o", color="C0", mfc="none", label="measured")
    ax.set_xlabel("amplitude α [deg]")
    ax.set_ylabel("direction of travel θ [deg]")
    tidy(ax)
    legend_outside(ax, ncol=3)
    family = family_text(gm.n_limbs, gm.amplitude_deg).replace("alpha", "α").replace("-", "−")
    limbs = "" if gm.n_limbs == 3 else f"{gm.n_limbs} limbs, "
    ax.set_title(f"gait map {family} deg, {limbs}{gm.frequency:g} Hz", fontsize="medium")
    finish_axes(ax, path)
    return ax


def plot_monte_carlo_map(
    mc: MonteCarloGaitMap, ax: Optional[Axes] = None, *, path: Optional[PathLike] = None, color: str = "C3", label: Optional[str] = None
) -> Axes:
    """The mean Monte-Carlo map θ [deg] against α [deg] and the band between its outermost
    percentiles. Several maps can share one ``ax`` (give each a ``color`` and ``label``)."""
    _of("mc", mc, "gait_map", "MonteCarloGaitMap")
    check.color("color", color)
    check.optional_text("label", label)
    ax = axes_for(ax, path, (5.5, 4.5))
    p = mc.percentiles
    lo, hi = mc.theta_percentiles_deg[0], mc.theta_percentiles_deg[-1]
    name = label or f"μ {mc.uncertainty.get('mu')}"
    ax.fill_between(mc.alphas_deg, lo, hi, color=color, alpha=0.25, lw=0, label=f"{p[0]:g}–{p[-1]:g} % band, {name}")
    ax.plot(mc.alphas_deg, mc.theta_mean_deg, color=color, lw=1.8, label=f"mean of {mc.n_samples} samples, {name}")
    ax.set_xlabel("amplitude α [deg]")
    ax.set_ylabel("direction of travel θ [deg]")
    tidy(ax)
    legend_outside(ax, ncol=1)
    finish_axes(ax, path)
    return ax


# --- Fig. 5 -----------------------------------------------------------------------------------


def plot_reproduction(
    rep: Reproduction, fig: Optional[Figure] = None, *, path: Optional[PathLike] = None, highlight_seed: Optional[int] = None
) -> Figure:
    """Fig. 5: one row of 3 panels per controller run (no PI, with PI, MPC; columns: no flow, 0 deg, 25 deg flow) of the
    poses at every command of every seed against the nominal rectangle [cm]; one seed (default
    the first) also at every camera frame, which shows the back-and-forth within each cycle."""
    from matplotlib.patches import Circle

    from .experiments import _CONDITION_TITLES, _CONTROLLER_TITLES, CONDITIONS
    from .paths import rectangle

    _of("rep", rep, "experiments", "Reproduction")
    s = rep.settings
    seed = s.first_seed if highlight_seed is None else check.integer("highlight_seed", highlight_seed, minimum=0)
    rows = len(s.controllers)
    fig = _figure_for(fig, path, (12.0, 0.6 + 3.5 * rows))
    axes = fig.subplots(rows, 3, sharex=True, sharey=True, squeeze=False)
    nominal = np.vstack([[0.0, 0.0], rectangle(*s.rectangle_m).targets])
    for row, k in enumerate(s.controllers):
        for col, c in enumerate(CONDITIONS):
            ax = axes[row, col]
            for r in rep.select(c, k):
                per_command = CM * r.command_xy
                if r.seed == seed:
                    xy = CM * r.samples[:, 1:3]
                    ax.plot(xy[:, 0], xy[:, 1], color="C3", lw=0.5, alpha=0.35, zorder=3, label=f"seed {seed}, every frame")
                    ax.plot(per_command[:, 0], per_command[:, 1], "o-", color="C3", lw=1.6, ms=2.5, zorder=4, label=f"seed {seed}, each command")
                else:
                    ax.plot(per_command[:, 0], per_command[:, 1], color="C0", lw=0.8, alpha=0.5, zorder=2)
            ax.plot(CM * nominal[:, 0], CM * nominal[:, 1], "k--", lw=1.2, zorder=5, label="nominal path")
            ax.plot(0.0, 0.0, "o", color="C2", mec="black", ms=6, zorder=6, label="start")
            for tx, ty in CM * nominal[1:]:
                ax.add_patch(Circle((tx, ty), CM * s.reach_radius_m, fill=False, color="0.5", lw=0.6, zorder=1))
            direction = CONDITIONS[c]
            if direction is not None:
                wind_arrow(ax, direction, None, at=(0.1, 0.9))
            m = rep.summary(c, k)
            ax.set_title(
                f"({'abcdefghi'[3 * row + col]}) {_CONTROLLER_TITLES[k]}, {_CONDITION_TITLES[c]}: Δ = {m['delta_m']:.2f} m",
                fontsize="medium",
            )
            ax.set_aspect("equal", adjustable="box")
            tidy(ax, nbins=5)
            if row == rows - 1:
                ax.set_xlabel("x [cm]")
            if col == 0:
                ax.set_ylabel("y [cm]")
    everything = np.vstack([nominal] + [r.samples[:, 1:3] for r in rep.runs])
    lo, hi = CM * everything.min(axis=0) - 1.5, CM * everything.max(axis=0) + 1.5
    axes[0, 0].set_xlim(lo[0], hi[0])
    axes[0, 0].set_ylim(min(lo[1], -3.0), max(hi[1], 11.0))
    handles, labels = axes[0, 0].get_legend_handles_labels()
    axes[rows - 1, 1].legend(handles, labels, loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=4, fontsize="small", frameon=False)
    plant = "continuous plant" if s.continuous else f"stop-start plant ({1000 * s.gap_s:g} ms gap)"
    fig.suptitle(
        f"Simulated path following, {s.seeds} seeds: poses at each command (blue: other seeds)\n"
        f"{s.wind} wind, {plant}, {s.cycles_per_command} cycle(s) per command, {s.gait_map} map"
    )
    finish(fig, path)
    return fig


# --- mixed tables -----------------------------------------------------------------------------


def plot_mixed_table(result: MixedTable, fig: Optional[Figure] = None, *, path: Optional[PathLike] = None) -> Figure:
    """Top: for each boundary table, the poses at every command of every seed with PI and M_avg
    and with the last controller run, over the friction coefficient μ [-] as a shade [cm];
    bottom: mean Δ [m] (sd as error bars) per table and controller, with the completed runs.
    Returns the Figure."""
    from .mixed_table import MIXED_CONTROLLERS, MIXED_TABLES
    from .paths import rectangle

    _of("result", result, "mixed_table", "MixedTable")
    s = result.settings
    walls = [t for t in s.tables if t.startswith("boundary")]
    fig = _figure_for(fig, path, (12.0, 9.0))
    grid = fig.add_gridspec(2, max(1, len(walls)), height_ratios=(1.3, 1.0))
    nominal = CM * np.vstack([[0.0, 0.0], rectangle(*s.rectangle_m).targets])
    shown = [k for k in ("pi", s.controllers[-1]) if k in s.controllers]
    shown = list(dict.fromkeys(shown))
    for col, t in enumerate(walls):
        ax = fig.add_subplot(grid[0, col])
        xs, ys = np.linspace(-4.0, 12.0, 161), np.linspace(-6.0, 11.0, 171)
        gx, gy = np.meshgrid(xs / CM, ys / CM)
        mu = s.surface(t).mu_at(np.column_stack([gx.ravel(), gy.ravel()])).reshape(gx.shape)
        shade = ax.pcolormesh(xs, ys, mu, cmap="Greys", vmin=0.0, vmax=1.2, shading="auto", alpha=0.5, zorder=0)
        for colour, k in zip(("C0", "C3"), shown):
            for j, r in enumerate(result.select(t, k)):
                xy = CM * r.samples[::60, 1:3]
                ax.plot(xy[:, 0], xy[:, 1], color=colour, lw=0.8, alpha=0.6, label=MIXED_CONTROLLERS[k] if j == 0 else None, zorder=2)
        ax.plot(nominal[:, 0], nominal[:, 1], "k--", lw=1.2, label="nominal path", zorder=3)
        ax.set_title(f"({'ab'[col]}) {MIXED_TABLES[t]}: poses about once per second", fontsize="medium")
        ax.set_xlabel("x [cm]")
        ax.set_ylabel("y [cm]")
        ax.set_aspect("equal", adjustable="box")
        ax.set_xlim(xs[0], xs[-1])
        ax.set_ylim(ys[0], ys[-1])
        tidy(ax, nbins=5)
        legend_outside(ax, ncol=3)
        fig.colorbar(shade, ax=ax, label="μ [-]", shrink=0.8)
    ax = fig.add_subplot(grid[1, :])
    width = 0.8 / len(s.controllers)
    for j, k in enumerate(s.controllers):
        cells = [result.summary(t, k) for t in s.tables]
        x = np.arange(len(s.tables)) + (j - (len(s.controllers) - 1) / 2) * width
        ax.bar(x, [c["delta_m"] for c in cells], width, yerr=[c["delta_m_sd"] for c in cells], capsize=2, label=MIXED_CONTROLLERS[k])
        for xi, c in zip(x, cells):
            ax.annotate(
                f"{c['completed_runs']}/{c['runs']}",
                (xi, c["delta_m"]),
                textcoords="offset points",
                xytext=(0, 2),
                ha="center",
                va="bottom",
                fontsize="x-small",
                rotation=90 if len(s.controllers) > 5 else 0,
            )
    tidy(ax)
    ax.set_xticks(np.arange(len(s.tables)), [MIXED_TABLES[t] for t in s.tables])
    ax.set_ylim(bottom=0.0)
    ax.set_ylabel("Δ [m]")
    ax.set_title(f"(c) Δ, mean and sd over {s.seeds} seeds; above each bar the runs that completed the path", fontsize="medium")
    legend_outside(ax, ncol=len(s.controllers))
    fig.suptitle("The paper's rectangle on polymer, sandpaper and both (no flow, simulated robot with imperfections)")
    finish(fig, path)
    return fig


def plot_boundary_sweep(sweep: BoundarySweep, ax: Optional[Axes] = None, *, path: Optional[PathLike] = None) -> Axes:
    """Distance walked [cm] along each commanded direction θ [deg] towards a boundary across
    it, with the boundary and on the first material alone. Returns the Axes."""
    _of("sweep", sweep, "mixed_table", "BoundarySweep")
    ax = axes_for(ax, path, (7.5, 4.5))
    for k, (before, after) in enumerate(sweep.pairs):
        colour = f"C{k}"
        ax.plot(sweep.directions_deg, CM * sweep.travelled_m[k], "o-", ms=3, color=colour, label=f"μ {before:g} → {after:g} boundary")
        ax.plot(sweep.directions_deg, CM * sweep.uniform_m[k], ":", color=colour, label=f"μ {before:g} everywhere")
    ax.axhline(CM * sweep.distance_m, color="k", lw=1.0, ls="--", label="the boundary")
    ax.set_xlabel("commanded direction θ [deg] (limbs at 0 and 120 deg)")
    ax.set_ylabel(f"distance walked in {sweep.cycles} cycles [cm]")
    ax.set_ylim(bottom=0.0)
    ax.set_title("Open loop from rest towards a boundary 10 cm ahead", fontsize="medium")
    tidy(ax)
    legend_outside(ax, ncol=3)
    finish_axes(ax, path)
    return ax


# --- Fig. 3 -----------------------------------------------------------------------------------


def fig3(
    path: Optional[PathLike] = None,
    fig: Optional[Figure] = None,
    *,
    cycles: int = 8,
    robot: Optional[Robot] = None,
    snapshots: int = 3,
    trajectories: Optional[tuple[Trajectory, Trajectory]] = None,
) -> Figure:
    """The paper's Fig. 3, simulated: (a) path of the translation gait (0, 30, −30) deg with
    the robot drawn at ``snapshots`` instants, (b) x [cm] against time, (c) the rotation gait
    (30, 30, 30) deg, phases (0, 120, 240) deg, drawn the same way, (d) heading ξ [deg]
    against time. Both at 1 Hz for ``cycles`` cycles on ``robot`` (default the paper's, μ 0.85),
    rtol 1e-8. ``trajectories``: the two runs, if already simulated. Returns the Figure."""
    from matplotlib.ticker import MultipleLocator

    from .drawing import snapshot

    robot = check.instance("robot", robot if robot is not None else Robot(), Robot, "a tripedal.Robot or None")
    cycles = check.integer("cycles", cycles, minimum=1, maximum=1000)
    snapshots = check.integer("snapshots", snapshots, minimum=1, maximum=20)
    if path is not None:
        figure_path("path", path)  # before simulating
    check.figure("fig", fig)
    if trajectories is not None:
        allowed = "None, or the two runs (translation, rotation): Trajectory objects sampled 100 times per cycle from t = 0"
        if not (isinstance(trajectories, (tuple, list)) and len(trajectories) == 2 and all(isinstance(t, Trajectory) for t in trajectories)):
            raise InvalidParameterError.of("trajectories", trajectories, allowed)
        if any(len(t.t) < 2 for t in trajectories):
            raise InvalidParameterError.of("trajectories", "a run with fewer than 2 samples", allowed)
    else:
        t_end = float(cycles) * FIG3_TRANSLATION.period
        t_eval = np.linspace(0.0, t_end, 100 * int(cycles) + 1)
        options = SolverOptions(rtol=1e-8, atol=1e-10)
        trajectories = (
            simulate(robot, FIG3_TRANSLATION, t_end, t_eval=t_eval, options=options).raise_for_status(),
            simulate(robot, FIG3_ROTATION, t_end, t_eval=t_eval, options=options).raise_for_status(),
        )
    trans, rot = trajectories
    fig = _figure_for(fig, path, (10.0, 8.0))
    grid = fig.add_gridspec(2, 2, width_ratios=(1.0, 1.1))
    letters = iter("abcd")
    for row, (traj, gait, name) in enumerate(((trans, FIG3_TRANSLATION, "translation"), (rot, FIG3_ROTATION, "rotation"))):
        ax = fig.add_subplot(grid[row, 0])
        t_end = float(traj.t[-1])
        # Whole cycles would show every limb at phi = 0; rotation happens in place, so its
        # snapshots are three quarters of a cycle apart to stay distinguishable.
        last = max(0.0, t_end - 0.75 * gait.period) if name == "translation" else min(t_end, 0.75 * (snapshots - 1) * gait.period)
        times = np.linspace(0.0, last, snapshots) if snapshots > 1 else np.array([0.0])
        alphas = np.linspace(0.25, 0.9, len(times))
        snapshot(ax, traj, times, robot, gait, alphas=alphas, forces=False)
        xy = CM * traj.position
        ax.plot(xy[:, 0], xy[:, 1], color="C3", lw=1.8, zorder=8, label="simulated path x(t)")
        ax.plot(xy[0, 0], xy[0, 1], "o", color="C2", mec="black", ms=6, zorder=9, label="start")
        a = gait.amplitudes_deg
        ax.set_title(f"({next(letters)}) {name}, a = ({a[0]:g}, {a[1]:g}, {a[2]:g}) deg", fontsize="medium", loc="left")
        reach = CM * (robot.hinge_radius + robot.limb_length) + 1.0
        lo, hi = xy.min(axis=0) - reach, xy.max(axis=0) + reach
        half = float((hi - lo).max()) / 2.0
        mid = (lo + hi) / 2.0
        ax.set_xlim(mid[0] - half, mid[0] + half)
        ax.set_ylim(mid[1] - half, mid[1] + half)
        ax.set_aspect("equal", adjustable="box")
        ax.set_xlabel("x [cm]")
        ax.set_ylabel("y [cm]")
        tidy(ax, nbins=5)
        legend_outside(ax, ncol=2)
        ax_t = fig.add_subplot(grid[row, 1])
        if name == "translation":
            ax_t.plot(traj.t, CM * traj.position[:, 0], color="C3", lw=1.6, label="x")
            ax_t.plot(traj.t, CM * traj.position[:, 1], color="C0", lw=1.0, ls="--", label="y")
            ax_t.set_ylabel("position [cm]")
            per_cycle = CM * (traj.position[-1, 0] - traj.position[min(100, len(traj.t) - 1), 0]) / max(1, len(traj.t) // 100 - 1)
            ax_t.set_title(f"({next(letters)}) x against time: {per_cycle:.2f} cm per cycle after the first", fontsize="medium", loc="left")
        else:
            ax_t.plot(traj.t, np.degrees(traj.heading), color="C3", lw=1.6, label="ξ")
            ax_t.set_ylabel("heading ξ [deg]")
            ax_t.yaxis.set_major_locator(MultipleLocator(90.0 if abs(np.degrees(np.ptp(traj.heading))) > 180 else 30.0))
            turn = math.degrees(traj.heading[-1] - traj.heading[0]) / (t_end / gait.period)
            ax_t.set_title(f"({next(letters)}) ξ against time: {turn:.1f} deg per cycle", fontsize="medium", loc="left")
        for tk in times:
            ax_t.axvline(tk, color="0.6", lw=0.6, ls=":")
        ax_t.set_xlabel("time t [s]")
        ax_t.grid(True, alpha=0.3, lw=0.6)
        if name == "translation":
            tidy(ax_t)
        legend_outside(ax_t, ncol=2)
    fig.suptitle(f"Fig. 3, simulated: μ = {robot.mu}, f = 1 Hz, {cycles} cycles (dotted lines: the snapshots)")
    finish(fig, path)
    return fig


# --- the methods of the lower layers this module implements (see tripedal._extensions) ----------
_extensions.register("Trajectory.plot", plot_trajectory)
_extensions.register("GaitMap.plot", plot_gait_map)
_extensions.register("MonteCarloGaitMap.plot", plot_monte_carlo_map)
_extensions.register("Reproduction.figure", plot_reproduction)
_extensions.register("MixedTable.figure", plot_mixed_table)
_extensions.register("BoundarySweep.plot", plot_boundary_sweep)

# FollowResult's convenience methods (tripedal.control.loop) forward here through tripedal._extensions.
_extensions.register("FollowResult.plot", plot_follow)
