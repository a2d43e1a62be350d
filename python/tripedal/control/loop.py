"""The closed loop: :func:`follow_path` drives a plant along a path with a controller, and
returns a :class:`FollowResult` (every camera sample, every command, the metrics).

The loop only uses ``Plant.observe``, ``Plant.execute`` and ``Plant.command_period``, so it
drives the simulated robot and the hardware alike. Before a run it asks the controller whether
it can command every direction (``check_directions``) and resets it; at each command it reports
the latest pose (the outcome of the previous command) and takes the controller's decision from
it (:class:`~tripedal.control.Controller`). FollowResult's figures, animation, table and run log
are those of the figures, drawing, export and run-log modules, reached through
:mod:`tripedal._extensions` (this module imports none of them).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable, Optional, Union, cast

import numpy as np

from .. import _extensions
from .. import _validation as check
from ..exceptions import InvalidParameterError, PlantError
from ..paths import WaypointPath, _line_error, path_distance
from ..plant import CameraSample, Plant
from .base import Controller, ControlStep

if TYPE_CHECKING:  # pandas is optional; the type of what the drawing layer returns
    import pandas as pd
    from matplotlib.axes import Axes

    from ..model import AnimationStats

__all__ = ["CommandRecord", "FollowResult", "follow_path"]


@dataclass(frozen=True)
class CommandRecord:
    """One command as the loop issued it: ``index`` k; the measured pose it was based on
    (``t`` [s], ``x``, ``y`` [m], ``xi`` [rad]); the ``target_index`` and ``target`` [m], shape
    (2,); and the controller's ``step``."""

    index: int
    t: float
    x: float
    y: float
    xi: float
    target_index: int
    target: tuple[float, float]
    step: ControlStep


@dataclass(frozen=True)
class FollowResult:
    """A path-following run.

    ``status``: ``"completed"`` (every target reached), ``"max_commands"`` (the command limit ran
    out), ``"plant_error"`` (the plant failed; ``message`` says how) or ``"interrupted"``
    (Ctrl-C). ``samples`` (n, 4): every camera sample, columns t [s], x, y [m], xi [rad];
    ``sample_target`` (n,): the index of the target being approached at each sample;
    ``errors_m`` (n,): each sample's signed distance to its segment's line [m] (the controller's
    ``e``); ``path_errors_m`` (n,): each sample's distance to the nominal path [m] (the polyline
    from the start through every target; unlike ``errors_m`` it does not jump at corners);
    ``reached_s`` (m,): the time each reached target was reached [s]; ``commands``: one record
    per command. Metrics over ``path_errors_m`` of the samples up to completion (all of them if
    not completed): ``delta_m`` = their sum [m] (the paper's Delta = ``sum |e|``; it scales with the
    camera rate), ``mean_error_m`` and ``max_error_m`` [m]; ``completion_s`` = time from the first sample to
    reaching the last target [s] (nan if not completed); ``command_mean_error_m`` = mean
    ``path_errors_m`` of the poses the commands were based on [m] (once per command, so free of
    the body's back-and-forth within a cycle that the camera-rate metrics include)."""

    status: str
    message: str
    path: WaypointPath
    start: tuple[float, float]
    reach_radius: float
    samples: np.ndarray
    sample_target: np.ndarray
    errors_m: np.ndarray
    path_errors_m: np.ndarray
    reached_s: np.ndarray
    commands: list[CommandRecord]
    delta_m: float
    mean_error_m: float
    max_error_m: float
    completion_s: float
    command_mean_error_m: float

    @property
    def completed(self) -> bool:
        return self.status == "completed"

    @property
    def n_commands(self) -> int:
        return len(self.commands)

    @property
    def position(self) -> np.ndarray:
        """Measured positions [m], shape (n, 2)."""
        return self.samples[:, 1:3]

    def nominal(self) -> np.ndarray:
        """The nominal path [m], shape (len(path) + 1, 2): the start, then the targets."""
        return np.vstack([np.asarray(self.start).reshape(1, 2), self.path.targets])

    def write_csv(self, file: Union[str, Path]) -> Path:
        """Writes the run to ``file`` (.csv) in the run-log layout of ``tripedal run`` (every
        camera sample, every command and controller decision; SI units, angles in radians
        except the amplitudes in degrees), which ``tripedal plot-run`` and
        :func:`tripedal.hardware.read_run_log` read; a file that cannot be written raises
        DataFileError. Returns the path written."""
        return cast(Path, _extensions.call("FollowResult.write_csv", self, file))

    def plot(
        self, ax: Optional[Axes] = None, *, path: Optional[Union[str, Path]] = None, wind: Optional[Any] = None, title: Optional[str] = None
    ) -> Axes:
        """The measured path [cm] against the nominal one, the pose at each command emphasised,
        start, targets and (given ``wind``, e.g. a WindField) a wind arrow: see
        :func:`tripedal.figures.plot_follow`. Written to ``path`` if given. Returns the Axes."""
        return cast("Axes", _extensions.call("FollowResult.plot", self, ax, path=path, wind=wind, title=title))

    def animate(self, path: Union[str, Path], *, wind: Optional[Any] = None, **kwargs: Any) -> AnimationStats:
        """Writes an animation (.gif, or .mp4 with ffmpeg) of the measured poses over the
        nominal path and targets: see :func:`tripedal.drawing.animate_follow`. Returns
        AnimationStats."""
        return cast("AnimationStats", _extensions.call("FollowResult.animate", self, path, wind=wind, **kwargs))

    def to_pandas(self) -> pd.DataFrame:
        """A pandas DataFrame, one row per camera sample: see :func:`tripedal.export.follow_frame`."""
        return cast("pd.DataFrame", _extensions.call("FollowResult.to_pandas", self))


def follow_path(
    plant: Plant,
    path: WaypointPath,
    controller: Controller,
    *,
    max_commands: int = 200,
    reach_radius: float = 0.015,
    on_command: Optional[Callable[[CommandRecord], None]] = None,
    on_sample: Optional[Callable[[CameraSample], None]] = None,
) -> FollowResult:
    """Drives ``plant`` along ``path`` with ``controller`` until the last target is reached or
    ``max_commands`` commands have run.

    A target counts as reached at the first camera sample within ``reach_radius`` [m] (default
    1.5 cm, as in the authors' code); the controller switches to the next target at the next
    command. ``on_sample`` sees every camera sample as it arrives (including the initial
    ``observe()``), ``on_command`` every command just before the plant executes it. A
    :class:`~tripedal.plant.PlantError` or Ctrl-C ends the run early with everything measured so
    far in the result; before the first sample there is nothing to keep, and they are raised.
    """
    if not all(callable(getattr(plant, m, None)) for m in ("observe", "execute")) or not hasattr(plant, "command_period"):
        raise InvalidParameterError.of("plant", plant, "a tripedal.plant.Plant (observe(), execute(amplitudes_deg), command_period)")
    check.instance("path", path, WaypointPath, "a tripedal.paths.WaypointPath")
    # cast: mypy passes no abstract class as a type[T].
    check.instance("controller", controller, cast(type, Controller), "a tripedal.Controller")
    max_commands = check.integer("max_commands", max_commands, minimum=1)
    reach_radius = check.positive("reach_radius", reach_radius, "m")
    period = check.positive("plant.command_period", plant.command_period, "s")
    for name, callback in (("on_command", on_command), ("on_sample", on_sample)):
        if callback is not None and not callable(callback):
            raise InvalidParameterError.of(name, callback, "a function or None")
    controller.check_directions()
    controller.reset()

    targets = path.targets
    samples: list[CameraSample] = []
    sample_target: list[int] = []
    errors: list[float] = []
    reached: list[float] = []
    commands: list[CommandRecord] = []
    decided_at: list[int] = []  # index of the sample each command was based on
    i = 0  # index of the target being approached
    line: tuple[tuple[float, float], tuple[float, float]] = ((0.0, 0.0), (0.0, 0.0))

    def take(s: CameraSample) -> None:
        # Reach is tested on every sample; the error is measured against the segment in force
        # (after the last target, against the last segment).
        nonlocal i, line
        while i < len(targets) and math.hypot(s.x - targets[i][0], s.y - targets[i][1]) <= reach_radius:
            reached.append(s.t)
            if i + 1 < len(targets):
                line = (line[1], (float(targets[i + 1][0]), float(targets[i + 1][1])))
            i += 1
        samples.append(s)
        sample_target.append(i)
        errors.append(_line_error((s.x, s.y), line[0], line[1]))
        if on_sample is not None:
            on_sample(s)

    status, message = "max_commands", f"the last target was not reached within {max_commands} commands"
    try:
        first = plant.observe()
        line = ((first.x, first.y), (float(targets[0][0]), float(targets[0][1])))
        take(first)
        for k in range(max_commands):
            if i >= len(targets):
                break
            pose = samples[-1]
            target = line[1]
            step = controller.step(pose, line[0], target, i, period)
            decided_at.append(len(samples) - 1)
            record = CommandRecord(k, pose.t, pose.x, pose.y, pose.xi, i, target, step)
            commands.append(record)
            if on_command is not None:
                on_command(record)
            for s in plant.execute(step.amplitudes_deg):
                take(s)
    except PlantError as e:
        status, message = "plant_error", str(e)
    except KeyboardInterrupt:
        if not samples:
            raise  # nothing measured to keep: Ctrl-C stays Ctrl-C
        status, message = "interrupted", "interrupted by the user"
    if not samples:
        raise PlantError(f"the plant gave no camera sample: {message}")
    if i >= len(targets):
        status, message = "completed", f"reached all {len(targets)} targets"
    table = np.array([[s.t, s.x, s.y, s.xi] for s in samples], dtype=float).reshape(-1, 4)
    err = np.asarray(errors, dtype=float)
    n_metric = len(samples)
    if status == "completed":
        n_metric = int(np.searchsorted(table[:, 0], reached[-1], side="right"))
    nominal = np.vstack([table[0:1, 1:3], targets])
    path_err = path_distance(table[:, 1:3], nominal)
    used = path_err[:n_metric]
    return FollowResult(
        status=status,
        message=message,
        path=path,
        start=(float(table[0, 1]), float(table[0, 2])),
        reach_radius=reach_radius,
        samples=table,
        sample_target=np.asarray(sample_target, dtype=int),
        errors_m=err,
        path_errors_m=path_err,
        reached_s=np.asarray(reached, dtype=float),
        commands=commands,
        delta_m=float(used.sum()),
        mean_error_m=float(used.mean()),
        max_error_m=float(used.max()),
        completion_s=float(reached[-1] - table[0, 0]) if status == "completed" else math.nan,
        command_mean_error_m=float(path_err[decided_at].mean()) if decided_at else math.nan,
    )
