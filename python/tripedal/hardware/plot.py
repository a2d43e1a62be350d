"""A figure of a run log (:func:`plot_run`); needs matplotlib, not pyserial."""

from __future__ import annotations

from pathlib import Path
from typing import Union

import numpy as np

from ..exceptions import DataFileError
from ..paths import path_distance
from .runlog import read_run_log

__all__ = ["plot_run"]


def plot_run(log_path: Union[str, Path], out: Union[str, Path]) -> Path:
    """Writes a PNG of a run log: the measured path against the targets (left) and the path
    error over time (right), the distance [cm] of each sample from the nominal path (the
    polyline from the first sample through every target), with its mean and maximum as the loop
    scores them (a completed run up to the sample that reached the last target). Returns the
    PNG's path."""
    from ..plotting import figure_path, new_axes, root_figure, save

    figure_path("out", out)  # before reading the log
    run = read_run_log(log_path)
    if len(run.samples) == 0:
        raise DataFileError(log_path, "has no camera samples to plot")
    ax = new_axes(figsize=(11.0, 4.8))
    fig = root_figure(ax)
    grid = fig.add_gridspec(1, 2, width_ratios=(1.0, 1.2))
    ax.set_subplotspec(grid[0])
    ax_err = fig.add_subplot(grid[1])
    xy = run.samples[:, 1:3]
    ax.plot(xy[:, 0], xy[:, 1], ".-", ms=2, lw=0.5, color="C0", alpha=0.4, label="every sample (limbs moving)")
    ends = np.concatenate([[0], run.command_ends])
    ax.plot(xy[ends, 0], xy[ends, 1], "o-", ms=3.5, lw=1.2, color="C0", label="pose after each command")
    ax.plot(xy[0, 0], xy[0, 1], "o", color="C2", label="start")
    if len(run.targets):
        nominal = np.vstack([xy[:1], run.targets])
        ax.plot(nominal[:, 0], nominal[:, 1], "--", color="0.5", lw=1.0, label="nominal path")
        ax.plot(run.targets[:, 0], run.targets[:, 1], "s", color="C3", label="targets")
        for i, (tx, ty) in enumerate(run.targets):
            ax.annotate(str(i + 1), (tx, ty), textcoords="offset points", xytext=(5, 5), fontsize="small", color="C3")
        err = path_distance(xy, nominal)
        ax_err.plot(run.samples[:, 0], 100 * err, lw=0.6, color="C0", alpha=0.5, label="every sample")
        ax_err.plot(run.samples[ends, 0], 100 * err[ends], "o-", ms=3, lw=1.2, color="C0", label="after each command")
        for k, t in enumerate(run.reached_t):
            ax_err.axvline(t, color="C3", lw=0.8, ls=":", label="target reached" if k == 0 else None)
        # as the loop scores a run: a completed run up to the sample that reached the last target
        done = len(run.reached_t) >= len(run.targets)
        scored = err[: int(np.searchsorted(run.samples[:, 0], run.reached_t[-1], side="right"))] if done else err
        until = "to the last target" if done else "no last target"
        ax_err.set_title(
            f"path error: mean {100 * scored.mean():.2f} cm, max {100 * scored.max():.2f} cm ({len(scored)} samples, {until})", fontsize="medium"
        )
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.13), ncol=3, fontsize="small")
    ax.set_title(f"{len(run.commands)} commands, {len(run.rejected_t)} frames rejected", fontsize="medium")
    ax_err.set_xlabel("t [s]")
    ax_err.set_ylabel("path error [cm]")
    ax_err.grid(True, alpha=0.3)
    if len(run.targets):
        ax_err.legend(loc="best", fontsize="small")
    return save(ax, out)
