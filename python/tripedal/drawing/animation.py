"""Animations of whole runs, drawn with :mod:`tripedal.drawing.robot`: a trajectory
(:func:`animate`), measured poses (:func:`animate_poses`), a path-following run
(:func:`animate_follow`), written as a GIF (Pillow, blitting the moving artists) or an MP4
(ffmpeg)."""

from __future__ import annotations

import math
import shutil
import subprocess
import time
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, Optional

import numpy as np

from .. import _extensions
from .. import _validation as check
from .._files import PathLike
from ..exceptions import DataFileError, InvalidParameterError
from ..model import AnimationStats, Gait, Robot, Trajectory, Wind
from ..plotting import CM
from .robot import Kinematics, RobotArtist, _limits, _own_problem, _samples, _style, kinematics, pose_kinematics

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from ..control import FollowResult

__all__ = [
    "ANIMATION_SUFFIXES",
    "MAX_FRAMES",
    "AnimationStats",
    "animate",
    "animate_follow",
    "animate_kinematics",
    "animate_poses",
    "check_animation_path",
    "ffmpeg_executable",
]


#: File endings an animation can be written to (.mp4 needs ffmpeg).
ANIMATION_SUFFIXES = (".gif", ".mp4")


def check_animation_path(path: Any) -> Path:
    """``path`` checked as an animation to write, before any drawing: a .gif, or an .mp4 when
    ffmpeg is available (RuntimeError naming ffmpeg otherwise); see
    :func:`tripedal._validation.output_path` for the rest."""
    file = check.output_path("path", path, ANIMATION_SUFFIXES)
    if file.suffix.lower() == ".mp4" and ffmpeg_executable() is None:
        raise RuntimeError(
            f"writing {file.name} needs ffmpeg, which is not installed: install it (e.g. apt-get install ffmpeg, "
            "or pip install imageio-ffmpeg) or write a .gif"
        )
    return file


def ffmpeg_executable() -> Optional[str]:
    """The ffmpeg that writes .mp4 files: matplotlib's ``animation.ffmpeg_path`` if it runs,
    else the one the imageio-ffmpeg package ships, else None."""
    import matplotlib

    found = shutil.which(str(matplotlib.rcParams["animation.ffmpeg_path"]))
    if found is not None:
        return found
    try:
        import imageio_ffmpeg  # type: ignore[import-untyped, import-not-found, unused-ignore]
    except ImportError:
        return None
    try:
        return str(imageio_ffmpeg.get_ffmpeg_exe())
    except RuntimeError:  # the package without its binary
        return None


def _write_frames(fig: Figure, update: Any, n: int, path: Path, fps: int, dpi: float) -> AnimationStats:
    """Writes ``n`` frames, ``update(k)`` moving the animated artists to frame ``k`` and
    returning them. A GIF draws the static figure once and then only the moving artists
    (blitting); an MP4 goes through matplotlib's ffmpeg writer."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    start = time.perf_counter()
    if path.suffix.lower() == ".gif":
        from PIL import Image

        fig.set_dpi(dpi)
        canvas: Any = FigureCanvasAgg(fig)  # its blitting methods carry no type hints
        moving = sorted(update(0), key=lambda a: a.get_zorder())
        for a in moving:
            a.set_animated(True)
        canvas.draw()
        background = canvas.copy_from_bbox(fig.bbox)
        frames = []
        for k in range(n):
            canvas.restore_region(background)
            for a in moving if k == 0 else sorted(update(k), key=lambda a: a.get_zorder()):
                fig.draw_artist(a)
            # A palette image per frame, as the GIF stores it: a third of the memory of RGB.
            rgb = Image.frombytes("RGBA", canvas.get_width_height(), bytes(canvas.buffer_rgba())).convert("RGB")
            frames.append(rgb.quantize(colors=255))
        try:
            frames[0].save(path, save_all=True, append_images=frames[1:], duration=round(1000 / fps), loop=0)
        except OSError as e:
            raise DataFileError(path, f"cannot be written ({e.strerror or e})") from None
    else:
        import matplotlib
        from matplotlib import animation

        FigureCanvasAgg(fig)
        with matplotlib.rc_context({"animation.ffmpeg_path": ffmpeg_executable()}):
            writer = animation.FFMpegWriter(fps=fps, codec="h264", extra_args=["-pix_fmt", "yuv420p"])
            try:
                with writer.saving(fig, str(path), dpi):
                    for k in range(n):
                        update(k)
                        writer.grab_frame()
            except (OSError, subprocess.CalledProcessError) as e:  # ffmpeg could not write (a full disk) and quit
                raise DataFileError(path, f"cannot be written (ffmpeg: {getattr(e, 'strerror', None) or e})") from None
    seconds = time.perf_counter() - start
    return AnimationStats(path, n, seconds, path.stat().st_size)


#: Most frames an animation may have: every frame is held in memory until the GIF is written.
MAX_FRAMES = 3000
#: Highest frame rate [frames/s] an animation may have (a GIF stores whole milliseconds per frame).
MAX_FPS = 1000


def _frame_grid(t0: float, t1: float, fps: Any, speed: Any) -> np.ndarray:
    """Frame times [s] from ``t0`` to ``t1``, one every ``speed / fps`` seconds of the run."""
    fps = check.integer("fps", fps, minimum=1, maximum=MAX_FPS, unit="frames/s")
    speed = check.positive("speed", speed, "times real time")
    n = math.floor((t1 - t0) * fps / speed + 1e-9) + 1
    if n > MAX_FRAMES:
        raise InvalidParameterError.of(
            "speed", speed, f"at most {MAX_FRAMES} frames: {t1 - t0:g} s at {fps} frames/s needs speed >= {(t1 - t0) * fps / (MAX_FRAMES - 1):.3g}"
        )
    times: np.ndarray = t0 + np.arange(n) * (speed / fps)
    return times


def animate_kinematics(
    kin: Kinematics,
    path: PathLike,
    *,
    robot: Optional[Robot] = None,
    fps: int = 20,
    dpi: float = 80.0,
    figsize: tuple[float, float] = (4.5, 4.5),
    forces: bool = True,
    title: Optional[str] = None,
    background: Optional[Any] = None,
    extra_points: Optional[np.ndarray] = None,
) -> AnimationStats:
    """Writes one frame per instant of ``kin`` to ``path`` (.gif, or .mp4 with ffmpeg) at
    ``fps`` frames/s. ``background(ax)`` draws anything static first (targets, a nominal path);
    ``extra_points`` [m] (m, 2) widen the fixed view to include them."""
    from matplotlib.figure import Figure

    check.instance("kin", kin, Kinematics, "a tripedal.drawing.Kinematics")
    fps = check.integer("fps", fps, minimum=1, maximum=MAX_FPS, unit="frames/s")
    dpi = check.dpi("dpi", dpi)
    figsize = check.figsize("figsize", figsize)
    title = check.optional_text("title", title)
    check.callback("background", background, "a function of the Axes")
    if extra_points is not None:
        extra_points = check.points("extra_points", extra_points)
    if not 1 <= len(kin) <= MAX_FRAMES:
        raise InvalidParameterError.of("kin", f"{len(kin)} instants", f"1 to {MAX_FRAMES} frames")
    path = check_animation_path(path)  # before drawing anything
    fig = Figure(figsize=figsize, layout="constrained")
    ax = fig.add_subplot()
    before = set(ax.get_children())
    if background is not None:
        background(ax)
    # Drawn over the robot, so redrawn with it every frame (blitting draws the moving parts last).
    overlay = [a for a in ax.get_children() if a not in before and a.get_zorder() > 4.0]
    artist = RobotArtist(ax, kin, robot=robot, forces=forces)
    xlim, ylim = _limits(kin, 1.5, extra_points)
    ax.set_xlim(*xlim)
    ax.set_ylim(*ylim)
    _style(ax)
    if title:
        ax.set_title(title, fontsize="medium")
    return _write_frames(fig, lambda k: artist.update(k) + overlay, len(kin), path, fps, dpi)


def animate(
    traj: Trajectory,
    path: PathLike,
    robot: Optional[Robot] = None,
    gait: Optional[Gait] = None,
    wind: Optional[Wind] = None,
    *,
    fps: int = 20,
    speed: float = 1.0,
    dpi: float = 80.0,
    figsize: tuple[float, float] = (4.5, 4.5),
    forces: bool = True,
    title: Optional[str] = None,
    stick_factor: float = 3.0,
) -> AnimationStats:
    """Writes an animation of ``traj`` to ``path``: a .gif (Pillow), or an .mp4 when ffmpeg
    is installed (RuntimeError otherwise). ``speed`` times real time at ``fps`` frames/s, so
    one frame every ``speed / fps`` seconds of the run; the view is fixed, the path is traced
    behind the robot, a clock runs in the corner. ``robot``/``gait``/``wind`` as in
    :func:`kinematics`. Returns what it took (:class:`AnimationStats`)."""
    check.instance("traj", traj, Trajectory, "a tripedal.Trajectory")
    if len(traj.t) == 0:
        raise InvalidParameterError.of("traj", "an empty trajectory", "a trajectory with at least one sample")
    times = _frame_grid(float(traj.t[0]), float(traj.t[-1]), fps, speed)
    check_animation_path(path)
    robot, gait, wind = _own_problem(traj, robot, gait, wind)
    kin = kinematics(traj, robot, gait, wind, times, stick_factor=stick_factor)
    return animate_kinematics(kin, path, robot=robot, fps=fps, dpi=dpi, figsize=figsize, forces=forces, title=title)


def animate_poses(
    samples: np.ndarray,
    commands: np.ndarray,
    path: PathLike,
    *,
    targets: Optional[np.ndarray] = None,
    nominal: Optional[np.ndarray] = None,
    reach_radius: Optional[float] = None,
    wind_velocity: Optional[Sequence[float]] = None,
    robot: Optional[Robot] = None,
    frequency: float = 1.0,
    fps: int = 20,
    speed: float = 4.0,
    dpi: float = 80.0,
    figsize: tuple[float, float] = (4.5, 4.5),
    title: Optional[str] = None,
) -> AnimationStats:
    """Animates measured poses (see :func:`pose_kinematics` for ``samples`` and ``commands``)
    over the ``nominal`` path [m] (m, 2) and its ``targets`` [m] (k, 2) with their
    ``reach_radius`` [m] circles; ``speed`` times real time (default 4)."""
    samples = _samples(samples)
    targets = None if targets is None else check.points("targets", targets)
    nominal = None if nominal is None else check.points("nominal", nominal)
    reach_radius = None if reach_radius is None else check.non_negative("reach_radius", reach_radius, "m")
    times = _frame_grid(float(samples[0, 0]), float(samples[-1, 0]), fps, speed)
    check_animation_path(path)
    kin = pose_kinematics(samples, commands, times, robot=robot, frequency=frequency, wind_velocity=wind_velocity)

    def background(ax: Axes) -> None:
        from matplotlib.patches import Circle

        if nominal is not None:
            ax.plot(CM * nominal[:, 0], CM * nominal[:, 1], "--", color="white", lw=1.0, zorder=4.6)
        if targets is not None:
            ax.plot(CM * targets[:, 0], CM * targets[:, 1], "s", color="C3", mec="white", ms=5, zorder=4.7)
            if reach_radius:
                for x, y in targets:
                    ax.add_patch(Circle((CM * x, CM * y), CM * reach_radius, fill=False, color="C3", lw=0.8, zorder=4.7))

    extra = np.concatenate([a for a in (targets, nominal) if a is not None]) if (targets is not None or nominal is not None) else None
    return animate_kinematics(
        kin, path, robot=robot, fps=fps, dpi=dpi, figsize=figsize, forces=False, title=title, background=background, extra_points=extra
    )


def animate_follow(result: FollowResult, path: PathLike, *, wind: Optional[Any] = None, frequency: float = 1.0, **kwargs: Any) -> AnimationStats:
    """Animates a path-following run (:func:`animate_poses`): its camera samples, limbs at the
    commanded amplitudes at ``frequency`` [Hz], the nominal path, targets and reach circles,
    and ``wind`` (any object with ``speed`` [m/s] and ``direction_deg``) as an arrow."""
    from ..control import FollowResult

    check.instance("result", result, FollowResult, "a tripedal.FollowResult")
    set_here = ("targets", "nominal", "reach_radius", "wind_velocity", "frequency")
    check.keywords("animate_follow", kwargs, [k for k in check.keyword_only(animate_poses) if k not in set_here])
    wind_velocity = None
    speed, direction = check.wind_of("wind", wind) or (0.0, 0.0)
    if speed > 0:
        d = math.radians(direction)
        wind_velocity = (speed * math.cos(d), speed * math.sin(d))
    commands = np.array([[c.t, *c.step.amplitudes_deg] for c in result.commands], dtype=float).reshape(-1, 4)
    nominal = result.nominal()
    return animate_poses(
        result.samples,
        commands,
        path,
        targets=nominal[1:],
        nominal=nominal,
        reach_radius=result.reach_radius,
        wind_velocity=wind_velocity,
        frequency=frequency,
        **kwargs,
    )


# --- the methods of the lower layers this module implements (see tripedal._extensions) ----------


def _trajectory_animate(
    traj: Trajectory, path: PathLike, robot: Optional[Robot], gait: Optional[Gait], wind: Optional[Wind], **kwargs: Any
) -> AnimationStats:
    check.keywords("Trajectory.animate", kwargs, check.keyword_only(animate))
    return animate(traj, path, robot, gait, wind, **kwargs)


_extensions.register("Trajectory.animate", _trajectory_animate)

# FollowResult's convenience methods (tripedal.control.loop) forward here through tripedal._extensions.
_extensions.register("FollowResult.animate", animate_follow)
