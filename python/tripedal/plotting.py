"""Figure plumbing shared by every figure of the package (matplotlib).

No function here or in :mod:`tripedal.figures` changes matplotlib's backend. A figure drawn
for the screen or a notebook comes from ``pyplot`` (so ``plt.show()`` and inline display work);
a figure drawn only to be written to a file is a bare :class:`matplotlib.figure.Figure`, which
no backend and no window ever sees.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import TYPE_CHECKING, Any, Optional, Union

import numpy as np

from . import _validation as check
from ._files import PathLike as PathLike  # re-exported: the figure modules name file arguments by it
from .exceptions import DataFileError, InvalidParameterError

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from .model import Trajectory

#: Centimetres per metre: positions are plotted in cm, the scale of the robot's motion.
CM = 100.0

#: File endings matplotlib writes without extra packages.
FIGURE_SUFFIXES = (".png", ".pdf", ".svg", ".eps", ".ps", ".jpg", ".jpeg", ".tif", ".tiff", ".webp")


def figure_path(name: str, path: Any) -> Path:
    """``path`` checked as a figure to write (see :func:`tripedal._validation.output_path`)."""
    return check.output_path(name, path, FIGURE_SUFFIXES)


def _write(fig: Any, path: Any, dpi: int) -> Path:
    """Writes ``fig`` to the checked ``path``; a file that cannot be written raises DataFileError."""
    dpi = check.dpi("dpi", dpi)  # type: ignore[assignment]
    file = figure_path("path", path)
    try:
        fig.savefig(file, dpi=dpi)
    except OSError as e:
        raise DataFileError(file, f"cannot be written ({e.strerror or e})") from None
    return file


def _pyplot() -> Any:
    """matplotlib.pyplot, imported with the user's backend left as it is."""
    import matplotlib.pyplot as plt

    return plt


def new_figure(figsize: tuple[float, float] = (5.0, 5.0), *, for_file: bool = False) -> Figure:
    """A fresh figure [inches] with constrained layout (no overlapping labels).

    ``for_file``: a bare Figure, unknown to pyplot, for a figure that is only written to a file;
    otherwise a pyplot figure, which a notebook or ``plt.show()`` displays.
    """
    figsize = check.figsize("figsize", figsize)
    if check.flag("for_file", for_file):
        from matplotlib.figure import Figure

        return Figure(figsize=figsize, layout="constrained")
    fig: Figure = _pyplot().figure(figsize=figsize, layout="constrained")
    return fig


def new_axes(figsize: tuple[float, float] = (5.0, 5.0), *, for_file: bool = False) -> Axes:
    """A fresh figure [inches] with one axes (see :func:`new_figure`)."""
    return new_figure(figsize, for_file=for_file).add_subplot()


def is_pyplot_figure(fig: Any) -> bool:
    """True if pyplot manages ``fig`` (it would show in a notebook or a window)."""
    from matplotlib import _pylab_helpers

    return any(m.canvas.figure is fig for m in _pylab_helpers.Gcf.get_all_fig_managers())


def save(target: Union[Axes, Figure], path: PathLike, *, dpi: int = 150, close: bool = True) -> Path:
    """Writes the figure of ``target`` (an Axes or a Figure) to ``path``; with ``close`` a
    pyplot figure is closed afterwards (a bare Figure needs no closing). A file that cannot be
    written raises DataFileError."""
    from matplotlib.axes import Axes
    from matplotlib.figure import FigureBase

    if not isinstance(target, (Axes, FigureBase)):
        raise InvalidParameterError.of("target", target, "a matplotlib Axes or Figure")
    close = check.flag("close", close)
    fig = target if isinstance(target, FigureBase) else target.figure
    try:
        return _write(fig, path, dpi)
    finally:
        if close and is_pyplot_figure(fig):
            _pyplot().close(fig)


def finish(fig: Figure, path: Optional[PathLike], *, dpi: int = 150) -> None:
    """Writes ``fig`` to ``path`` when one is given (the figure stays open); a file that
    cannot be written raises DataFileError."""
    check.figure("fig", fig, optional=False)
    if path is not None:
        _write(fig, path, dpi)


def root_figure(ax: Axes) -> Figure:
    """The Figure ``ax`` is drawn on (for an axes in a subfigure, the Figure the subfigure is on)."""
    fig = check.axes("ax", ax, optional=False).figure
    root: Figure = check.figure("ax", None if fig is None else fig.figure, optional=False)  # a Figure's .figure is itself
    return root


def finish_axes(ax: Axes, path: Optional[PathLike], *, dpi: int = 150) -> None:
    """Writes the figure ``ax`` is drawn on (:func:`root_figure`) to ``path`` when one is given,
    as :func:`finish`."""
    finish(root_figure(ax), path, dpi=dpi)


def axes_for(ax: Optional[Axes], path: Optional[PathLike], figsize: tuple[float, float]) -> Axes:
    """``ax`` itself, or a new axes: bare when the figure is only written to ``path`` (checked
    here, before anything is drawn)."""
    if path is not None:
        figure_path("path", path)
    check.axes("ax", ax)
    if ax is not None:
        return ax
    return new_axes(figsize, for_file=path is not None)


def tidy(ax: Axes, *, nbins: int = 6) -> None:
    """Grid and at most ``nbins`` ticks per axis, so tick labels never run into each other."""
    from matplotlib.ticker import MaxNLocator

    check.axes("ax", ax, optional=False)
    nbins = check.integer("nbins", nbins, minimum=1, maximum=100)
    ax.xaxis.set_major_locator(MaxNLocator(nbins=nbins))
    ax.yaxis.set_major_locator(MaxNLocator(nbins=nbins))
    ax.grid(True, alpha=0.3, lw=0.6)


def legend_outside(ax: Axes, *, ncol: int = 2) -> None:
    """A legend below the axes, off the data."""
    check.axes("ax", ax, optional=False)
    ncol = check.integer("ncol", ncol, minimum=1, maximum=100)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=ncol, fontsize="small", frameon=False)


def wind_arrow(ax: Axes, direction_deg: float, speed: Optional[float] = None, *, at: tuple[float, float] = (0.12, 0.88), color: str = "C2") -> None:
    """An arrow towards ``direction_deg`` [deg, CCW from +x] in the axes' top-left corner,
    labelled with ``speed`` [m/s]; its direction is true on an equal-aspect plot."""
    check.axes("ax", ax, optional=False)
    d = math.radians(check.finite("direction_deg", direction_deg, "deg"))
    speed = None if speed is None else check.finite("speed", speed, "m/s")
    at = check.pair("at", at, "axes fraction")
    check.color("color", color)
    length = 0.09
    tip = (at[0] + length * math.cos(d), at[1] + length * math.sin(d))
    ax.annotate("", xy=tip, xytext=at, xycoords="axes fraction", arrowprops={"arrowstyle": "-|>", "color": color, "lw": 1.8})
    text = "wind" if speed is None else f"wind {speed:g} m/s"
    ax.annotate(text, xy=(at[0], at[1] - 0.07), xycoords="axes fraction", ha="center", va="top", fontsize="small", color=color)


def plot_path(
    traj: Trajectory, ax: Optional[Axes] = None, *, path: Optional[PathLike] = None, label: str = "centre of mass", arrows: int = 10
) -> Axes:
    """Draws the path of the centre of mass [cm] with a start marker and the heading (limb 1)
    as arrows at ``arrows`` instants; writes the figure to ``path`` if given. Returns the Axes."""
    from .model import Trajectory

    check.instance("traj", traj, Trajectory, "a tripedal.Trajectory")
    check.text("label", label)
    arrows = check.integer("arrows", arrows, minimum=0, maximum=1000)
    ax = axes_for(ax, path, (5.0, 5.0))
    xy = CM * traj.position
    ax.plot(xy[:, 0], xy[:, 1], lw=1.5, color="C0", label=label)
    ax.plot(xy[0, 0], xy[0, 1], "o", color="C2", ms=6, label="start", zorder=5)
    if arrows and len(traj.t) > 1:
        idx = np.linspace(0, len(traj.t) - 1, arrows).astype(int)
        scale = max(float(np.ptp(xy[:, 0])), float(np.ptp(xy[:, 1])), 0.5) * 0.08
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
            label="heading ξ (limb 1)",
        )
    ax.set_xlabel("x [cm]")
    ax.set_ylabel("y [cm]")
    ax.set_aspect("equal", adjustable="datalim")
    tidy(ax)
    legend_outside(ax, ncol=3)
    finish_axes(ax, path)
    return ax
