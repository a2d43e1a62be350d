"""A live view of a run (``tripedal run --live``): the path, the targets, every camera sample,
the robot's pose drawn as its marker triangle, the last command and the rejected-frame count.

The figure lives in its own process, fed through a queue, so that drawing never holds up the
control loop (the host's process only pickles a few numbers per sample). With a display the
process opens a matplotlib window; without one (matplotlib's backend resolves to Agg) it
rewrites a PNG every ``interval`` seconds, atomically, so a viewer never sees half a file.
"""

from __future__ import annotations

import math
import multiprocessing
import os
import queue
from collections.abc import Sequence
from pathlib import Path
from typing import Any, Optional, Union

from .. import _validation as check

__all__ = ["LiveView"]

_NON_GUI = {"agg", "pdf", "svg", "ps", "cairo", "pgf", "template"}


class LiveView:
    """Starts the drawing process. ``targets`` [m], shape (n, 2); ``png``: the file rewritten
    when there is no display (and also written at the end when there is); ``interval`` [s]:
    the redraw period (0.01 to 3600); ``marker_radius`` [m]: distance of each marker from the
    centre (up to 1 m)."""

    def __init__(self, targets: Sequence[Sequence[float]], png: Union[str, Path], interval: float = 1.0, marker_radius: float = 0.05) -> None:
        from ..plotting import figure_path

        points = [(float(x), float(y)) for x, y in check.points("targets", targets, min_rows=1)]
        self.png = figure_path("png", png)
        interval = check.in_range("interval", interval, 0.01, 3600.0, "s")
        marker_radius = check.in_range("marker_radius", marker_radius, 1e-4, 1.0, "m")
        ctx = multiprocessing.get_context("spawn")  # a fresh interpreter: no fork of the reader threads
        self._queue: Any = ctx.Queue()
        self._proc = ctx.Process(
            target=_serve,
            args=(self._queue, points, str(self.png), interval, marker_radius),
            name="tripedal live view",
            daemon=True,
        )
        self._proc.start()

    def _put(self, item: tuple[Any, ...]) -> None:
        try:
            self._queue.put_nowait(item)
        except (queue.Full, ValueError, OSError):
            pass  # the view is gone or closed; the run does not depend on it

    def sample(self, t: float, x: float, y: float, xi: float) -> None:
        """A camera sample: t [s], x, y [m], xi [rad]."""
        self._put(("sample", check.finite("t", t, "s"), check.finite("x", x, "m"), check.finite("y", y, "m"), check.finite("xi", xi, "rad")))

    def command(self, index: int, amplitudes_deg: Sequence[float], rejected: int) -> None:
        """Command ``index`` (from 1) with ``amplitudes_deg`` [deg], shape (3,); ``rejected`` frames so far."""
        index = check.integer("index", index, minimum=1)
        amplitudes = check.triple("amplitudes_deg", amplitudes_deg, "deg")
        self._put(("command", index, amplitudes, check.integer("rejected", rejected, minimum=0)))

    def close(self, timeout: float = 10.0) -> None:
        """Asks the process to draw a last time and end; waits up to ``timeout`` [s]."""
        timeout = check.non_negative("timeout", timeout, "s")
        self._put(("close",))
        self._proc.join(timeout)
        if self._proc.is_alive():
            self._proc.terminate()
        self._queue.close()


def _serve(q: Any, targets: list[tuple[float, float]], png: str, interval: float, radius: float) -> None:
    """The drawing process: takes items from ``q`` and redraws every ``interval`` [s]."""
    import time

    import matplotlib

    if not os.environ.get("DISPLAY") and not os.environ.get("WAYLAND_DISPLAY") and os.name == "posix" and not _is_macos():
        matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    gui = matplotlib.get_backend().lower() not in _NON_GUI
    if gui:
        plt.ion()
    fig, ax = plt.subplots(figsize=(7.0, 5.5))
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, alpha=0.3)
    if targets:
        tx, ty = zip(*targets)
        ax.plot(tx, ty, "s--", color="C3", lw=0.8, label="targets")
    (samples_line,) = ax.plot([], [], ".-", ms=2, lw=0.5, color="C0", alpha=0.5, label="camera samples")
    (body,) = ax.plot([], [], "-", color="k", lw=1.2, label="robot (markers)")
    (lead,) = ax.plot([], [], "o", color="C2", ms=6, label="lead marker (limb 1)")
    ax.legend(loc="upper right", fontsize="small")
    xs: list[float] = []
    ys: list[float] = []
    pose: Optional[tuple[float, float, float]] = None
    title = "waiting for the first command"
    closing = False
    next_draw = time.monotonic()
    while not closing:
        timeout = max(0.0, next_draw - time.monotonic())
        try:
            item = q.get(timeout=timeout)
        except queue.Empty:
            item = None
        while item is not None:
            if item[0] == "sample":
                _, _, x, y, xi = item
                xs.append(x)
                ys.append(y)
                pose = (x, y, xi)
            elif item[0] == "command":
                _, index, amps, rejected = item
                title = f"command {index}: a = ({', '.join(f'{a:+.0f}' for a in amps)}) deg; {rejected} frames rejected"
            else:
                closing = True
            try:
                item = q.get_nowait()
            except queue.Empty:
                item = None
        if time.monotonic() < next_draw and not closing:
            continue
        next_draw = time.monotonic() + interval
        samples_line.set_data(xs, ys)
        if pose is not None:
            x, y, xi = pose
            corners = [(x + radius * math.cos(xi + 2 * math.pi * k / 3), y + radius * math.sin(xi + 2 * math.pi * k / 3)) for k in (0, 1, 2, 0)]
            body.set_data([c[0] for c in corners], [c[1] for c in corners])
            lead.set_data([corners[0][0]], [corners[0][1]])
        ax.set_title(title, fontsize="medium")
        ax.relim()
        ax.autoscale_view()
        if gui:
            fig.canvas.draw_idle()
            plt.pause(0.01)
        if not gui or closing:
            tmp = f"{png}.tmp.png"
            fig.savefig(tmp, dpi=100)
            os.replace(tmp, png)
    plt.close(fig)


def _is_macos() -> bool:
    import sys

    return sys.platform == "darwin"
