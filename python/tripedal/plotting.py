"""Figures (matplotlib, Agg backend unless one is already chosen)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any, Optional, Union

import numpy as np

from . import _validation as check
from .exceptions import DataFileError

if TYPE_CHECKING:
    from matplotlib.axes import Axes

    from .model import Trajectory


#: File endings matplotlib writes without extra packages.
FIGURE_SUFFIXES = (".png", ".pdf", ".svg", ".eps", ".ps", ".jpg", ".jpeg", ".tif", ".tiff", ".webp")


def figure_path(name: str, path: Any) -> Path:
    """``path`` checked as a figure to write (see :func:`tripedal._validation.output_path`)."""
    return check.output_path(name, path, FIGURE_SUFFIXES)


def _pyplot() -> Any:
    import matplotlib

    if matplotlib.get_backend().lower() not in {"agg", "pdf", "svg", "ps", "cairo"}:
        matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def new_axes(*, figsize: tuple[float, float] = (5.0, 5.0)) -> Axes:
    """A fresh figure with one axes."""
    plt = _pyplot()
    _, ax = plt.subplots(figsize=figsize)
    axes: Axes = ax
    return axes


def plot_path(traj: Trajectory, ax: Optional[Axes] = None, *, label: str = "centre of mass", arrows: int = 10) -> Axes:
    """Draws the path of the centre of mass [m] with heading arrows at ``arrows`` instants."""
    ax = ax or new_axes()
    xy = traj.position
    ax.plot(xy[:, 0], xy[:, 1], lw=1.5, label=label)
    if arrows and len(traj.t) > 1:
        idx = np.linspace(0, len(traj.t) - 1, arrows).astype(int)
        scale = max(float(np.ptp(xy[:, 0])), float(np.ptp(xy[:, 1])), 1e-3) * 0.08
        xi = traj.heading[idx]
        ax.quiver(
            xy[idx, 0],
            xy[idx, 1],
            np.cos(xi) * scale,
            np.sin(xi) * scale,
            angles="xy",
            scale_units="xy",
            scale=1,
            width=0.004,
            color="C3",
            label="heading (limb 1)",
        )
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize="small")
    return ax


def save(ax: Axes, path: Union[str, Path], *, dpi: int = 150) -> Path:
    """Saves the figure of ``ax`` to ``path`` and closes it; a file that cannot be written
    raises DataFileError."""
    plt = _pyplot()
    file = figure_path("path", path)
    fig: Any = ax.figure  # a Figure: new_axes never makes subfigures
    fig.tight_layout()
    try:
        fig.savefig(file, dpi=dpi)
    except OSError as e:
        raise DataFileError(file, f"cannot be written ({e.strerror or e})") from None
    finally:
        plt.close(fig)
    return file
