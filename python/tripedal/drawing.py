"""A drawing of the robot at any instant of a run, and animations of whole runs.

The drawing shows the body (the triangle of the three hinges at radius ``R``), the limbs of
length ``l`` at their angles ``phi_i``, the contact points coloured by whether the foot sticks
or slips (slip speed against ``Robot.friction_eps``), the friction forces as arrows, the normal
forces as marker area, the heading (limb 1) and the wind. Positions are drawn in centimetres.

Geometry and forces come from the Rust core (:mod:`tripedal.kinematics`: the functions the
integrator itself runs), at the trajectory's states: at its output times its stored rows, in
between the run's continuous extension (:meth:`Trajectory.sol`) when the trajectory knows its
problem (``traj.source``), else states interpolated linearly. Without the gait, limb angles
come from the stored contact points and contact velocities from finite differences of them
(approximate).
"""

from __future__ import annotations

import math
import shutil
import subprocess
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Optional

import numpy as np

from . import _extensions
from . import _validation as check
from .exceptions import DataFileError, InvalidParameterError
from .kinematics import kinematics_at, kinematics_of_limbs, limbs_from_contacts
from .model import Gait, Robot, Trajectory, Wind
from .plotting import CM, PathLike, axes_for, finish, tidy

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

    from .control import FollowResult
    from .surface import Surface

__all__ = [
    "ANIMATION_SUFFIXES",
    "BODY_COLOR",
    "MAX_FRAMES",
    "SLIP_COLOR",
    "STICK_COLOR",
    "AnimationStats",
    "Kinematics",
    "RobotArtist",
    "animate",
    "animate_follow",
    "animate_kinematics",
    "animate_poses",
    "check_animation_path",
    "draw_robot",
    "ffmpeg_executable",
    "kinematics",
    "legend_handles",
    "pose_kinematics",
    "snapshot",
]

#: Fill of the body; the animation test finds the body in a frame by this colour.
BODY_COLOR = "#3559c0"
#: Fill of a foot that sticks (slip speed below ``stick_factor`` x ``friction_eps``).
STICK_COLOR = "#1b9e77"
#: Fill of a foot that slips.
SLIP_COLOR = "#d95f02"


@dataclass(frozen=True)
class Kinematics:
    """The robot's geometry and contact forces at ``n`` instants (SI units).

    ``t`` [s] (n,); ``centre`` [m] (n, 2): the geometric centre (the hinges' centroid);
    ``com`` [m] (n, 2): the centre of mass; ``heading`` [rad] (n,); ``hinges`` and
    ``contacts`` [m] (n, 3, 2), world frame; ``limb_angles`` [rad] (n, 3): ``phi_i``;
    ``slip_velocity`` [m/s] (n, 3, 2): the contact points' velocities; ``normal_forces`` [N]
    (n, 3); ``friction`` [N] (n, 3, 2); ``sticking`` (n, 3) bool: slip speed below
    ``stick_speed`` [m/s]; ``wind`` [m/s] (n, 2): wind velocity at the centre of mass.
    The force and velocity fields are None when the drawing is of measured poses only.
    """

    t: np.ndarray
    centre: np.ndarray
    com: np.ndarray
    heading: np.ndarray
    hinges: np.ndarray
    contacts: np.ndarray
    limb_angles: np.ndarray
    slip_velocity: Optional[np.ndarray]
    normal_forces: Optional[np.ndarray]
    friction: Optional[np.ndarray]
    sticking: Optional[np.ndarray]
    wind: Optional[np.ndarray]
    stick_speed: float
    weight: float

    def __len__(self) -> int:
        return len(self.t)


def _interp_rows(t: np.ndarray, tp: np.ndarray, values: np.ndarray) -> np.ndarray:
    """Linear interpolation of ``values`` (m, ...) sampled at ``tp`` (m,) to ``t`` (n,)."""
    flat = values.reshape(len(tp), -1)
    out = np.stack([np.interp(t, tp, flat[:, k]) for k in range(flat.shape[1])], axis=1)
    return out.reshape((len(t), *values.shape[1:]))


def _frame_times(traj: Trajectory, times: Any) -> np.ndarray:
    if times is None:
        return np.asarray(traj.t, dtype=float)
    t = check.array_1d("times", times, "s", min_size=1)
    lo, hi = float(traj.t[0]), float(traj.t[-1])
    if np.any(t < lo - 1e-12) or np.any(t > hi + 1e-12):
        shown = f"[{t.min():g}, {t.max():g}] s"
        raise InvalidParameterError(
            f"times span {shown}: allowed is within the trajectory, [{lo:g}, {hi:g}] s", "times", shown, f"times in [{lo:g}, {hi:g}] s"
        )
    out: np.ndarray = np.clip(t, lo, hi)
    return out


def _source(traj: Trajectory) -> dict[str, Any]:
    """The problem ``traj`` solved (``traj.source``), or an empty dict."""
    return traj.source if isinstance(traj, Trajectory) and isinstance(traj.source, dict) else {}


def _own_problem(traj: Trajectory, robot: Optional[Robot], gait: Optional[Gait], wind: Optional[Wind]) -> tuple[Any, Any, Any]:
    """``robot``, ``gait`` and ``wind``, each defaulting to the one the trajectory was simulated
    with (``traj.source``: kept by ``simulate`` and by a trajectory file) when not given."""
    source = _source(traj)
    return (
        robot if robot is not None else source.get("robot"),
        gait if gait is not None else source.get("gait"),
        wind if wind is not None else source.get("wind"),
    )


def _states_at(traj: Trajectory, t: np.ndarray) -> np.ndarray:
    """The states (n, 6) at ``t`` [s] (n,): the stored rows at output times; in between, the
    run's continuous extension when ``traj`` knows its problem, else linear interpolation."""
    tp = np.asarray(traj.t, dtype=float)
    if len(tp) == 1:
        return np.repeat(traj.state[:1], len(t), axis=0)
    if _source(traj).get("gait") is None:
        return _interp_rows(t, tp, traj.state)
    k = np.minimum(np.searchsorted(tp, t), len(tp) - 1)
    stored = tp[k] == t
    states = np.empty((len(t), 6))
    states[stored] = traj.state[k[stored]]
    if not stored.all():
        states[~stored] = traj.sol(t[~stored])
    return states


def kinematics(
    traj: Trajectory,
    robot: Optional[Robot] = None,
    gait: Optional[Gait] = None,
    wind: Optional[Wind] = None,
    times: Any = None,
    *,
    stick_factor: float = 3.0,
    surface: Optional[Surface] = None,
) -> Kinematics:
    """The robot's geometry and forces along ``traj`` at ``times`` [s], shape (n,) (default:
    the trajectory's own times), for the ``robot``, ``gait``, ``wind`` and ``surface`` that
    produced it (each defaulting to that of ``traj.source``, which ``simulate`` and a
    trajectory file keep; else the paper's robot, still air and the robot's own mu).

    A foot counts as sticking while its slip speed is below ``stick_factor * friction_eps``
    [m/s] (at 3, the regularised friction is below 95 % of ``mu N``). Without ``gait``, limb
    angles come from ``traj.contacts`` and contact velocities from their finite differences.
    """
    check.instance("traj", traj, Trajectory, "a tripedal.Trajectory")
    robot, gait, wind = _own_problem(traj, robot, gait, wind)
    robot = robot if robot is not None else Robot()
    surface = surface if surface is not None else _source(traj).get("surface")
    check.positive("stick_factor", stick_factor)
    if len(traj.t) < 1:
        raise InvalidParameterError.of("traj", "an empty trajectory", "a trajectory with at least one sample")
    t = _frame_times(traj, times)
    state = _states_at(traj, t)
    if gait is not None:
        kin = kinematics_at(robot, gait, t, state, wind, surface)
    else:
        tp = np.asarray(traj.t, dtype=float)
        contacts = _interp_rows(t, tp, traj.contacts) if len(tp) > 1 else np.repeat(traj.contacts[:1], len(t), axis=0)
        grad = np.gradient(traj.contacts, tp, axis=0) if len(tp) > 2 else np.zeros_like(traj.contacts)
        vel = _interp_rows(t, tp, grad) if len(tp) > 1 else grad[:1].repeat(len(t), axis=0)
        angles, rates = limbs_from_contacts(robot, state, contacts, vel)
        kin = kinematics_of_limbs(robot, t, state, angles, rates, wind, surface)
    speed = np.linalg.norm(kin.contact_velocities, axis=-1)
    stick_speed = float(stick_factor) * robot.friction_eps
    return Kinematics(
        t=t,
        centre=kin.hinges.mean(axis=1),
        com=state[:, 0:2],
        heading=state[:, 4],
        hinges=kin.hinges,
        contacts=kin.contacts,
        limb_angles=kin.limb_angles,
        slip_velocity=kin.contact_velocities,
        normal_forces=kin.normal_forces,
        friction=kin.friction,
        sticking=speed < stick_speed,
        wind=None if wind is None else kin.wind_velocity,
        stick_speed=stick_speed,
        weight=robot.mass * robot.gravity,
    )


def _samples(samples: Any) -> np.ndarray:
    """Camera samples (n, 4), n >= 1: t [s], x, y [m], xi [rad]."""
    return check.points("samples", samples, "s, m, m, rad", min_rows=1, columns=4)


def pose_kinematics(
    samples: np.ndarray,
    commands: np.ndarray,
    times: Any = None,
    *,
    robot: Optional[Robot] = None,
    frequency: float = 1.0,
    wind_velocity: Optional[Sequence[float]] = None,
) -> Kinematics:
    """The robot drawn from measured poses (a path-following run or a hardware log).

    ``samples`` (n, 4): t [s], centre x, y [m], heading xi [rad]; ``commands`` (k, 4): the time
    each command started [s] and its amplitudes a1..a3 [deg]: limb ``i`` is drawn at
    ``a_i sin(2 pi f (t - t_command))`` with ``frequency`` f [Hz]. ``times`` [s] (default the
    samples' own); ``wind_velocity`` [m/s], shape (2,), is drawn as the wind. No forces.
    """
    robot = check.instance("robot", robot if robot is not None else Robot(), Robot, "a tripedal.Robot or None")
    frequency = check.positive("frequency", frequency, "Hz")
    samples = _samples(samples)
    commands = check.points("commands", commands, "s, deg", columns=4)
    tp = samples[:, 0]
    t = tp.copy() if times is None else check.array_1d("times", times, "s", min_size=1)
    xy = _interp_rows(t, tp, samples[:, 1:3]) if len(tp) > 1 else np.repeat(samples[:1, 1:3], len(t), axis=0)
    xi = np.interp(t, tp, np.unwrap(samples[:, 3])) if len(tp) > 1 else np.repeat(samples[:1, 3], len(t))
    n_limbs = commands.shape[1] - 1
    phi = np.zeros((len(t), n_limbs))
    rate = np.zeros((len(t), n_limbs))
    if len(commands):
        k = np.searchsorted(commands[:, 0], t, side="right") - 1
        active = k >= 0
        start = commands[np.maximum(k, 0), 0]
        amp = np.radians(commands[np.maximum(k, 0), 1:])
        w = 2.0 * math.pi * frequency
        phi = np.where(active[:, None], amp * np.sin(w * (t - start))[:, None], 0.0)
        rate = np.where(active[:, None], amp * w * np.cos(w * (t - start))[:, None], 0.0)
    wind = None if wind_velocity is None else np.tile(np.array(check.pair("wind_velocity", wind_velocity, "m/s")).reshape(1, 2), (len(t), 1))
    # The samples are of the geometric centre: the core's hinges about it, of a robot whose
    # centre of mass is there; no velocities are measured, so no forces are drawn.
    zero = np.zeros(len(t))
    states = np.column_stack([xy, zero, zero, xi, zero])
    kin = kinematics_of_limbs(robot.replace(com_offset=(0.0, 0.0)), t, states, phi, rate)
    return Kinematics(t, xy, xy, xi, kin.hinges, kin.contacts, phi, None, None, None, None, wind, 0.0, robot.mass * robot.gravity)


class RobotArtist:
    """The matplotlib artists of one robot drawing on ``ax`` (positions in cm); :meth:`update`
    moves them to instant ``k`` of ``kin``, so an animation redraws nothing else.

    ``forces``: friction arrows (scaled so that ``mu M g / N`` is 0.6 limb lengths, ``N`` the
    number of limbs) and normal forces as marker area (``M g / N`` is ``marker_area`` [pt^2]). ``trace``: the centre of
    mass's path up to the instant. ``timestamp``: ``t = ... s`` in the corner.
    """

    def __init__(
        self,
        ax: Axes,
        kin: Kinematics,
        *,
        robot: Optional[Robot] = None,
        forces: bool = True,
        trace: bool = True,
        timestamp: bool = True,
        alpha: float = 1.0,
        marker_area: float = 60.0,
        zorder: float = 4.0,
    ) -> None:
        from matplotlib.patches import Polygon

        self.ax = check.axes("ax", ax, optional=False)
        self.kin = check.instance("kin", kin, Kinematics, "a tripedal.drawing.Kinematics")
        robot = check.instance("robot", robot if robot is not None else Robot(), Robot, "a tripedal.Robot or None")
        forces, trace, timestamp = (check.flag(n, v) for n, v in (("forces", forces), ("trace", trace), ("timestamp", timestamp)))
        alpha = check.in_range("alpha", alpha, 0.0, 1.0)
        marker_area = check.positive("marker_area", marker_area, "pt^2")
        zorder = check.finite("zorder", zorder)
        self.limb_cm = CM * robot.limb_length
        self.mu_max = max(robot.mu_per_limb)
        self.marker_area = marker_area
        n = kin.hinges.shape[1]
        self.forces = forces and kin.friction is not None
        # The path is drawn over the body: it is shorter than the robot is wide.
        self.trace_line = ax.plot([], [], color="0.1", lw=1.2, zorder=zorder + 0.5, alpha=alpha)[0] if trace else None
        self.body = Polygon(np.zeros((n, 2)), closed=True, facecolor=BODY_COLOR, edgecolor="black", lw=0.8, alpha=alpha, zorder=zorder)
        ax.add_patch(self.body)
        self.limbs = [ax.plot([], [], color="0.15", lw=2.2, solid_capstyle="round", alpha=alpha, zorder=zorder + 0.1)[0] for _ in range(n)]
        self.heading = ax.annotate(
            "",
            xy=(0, 0),
            xytext=(0, 0),
            arrowprops={"arrowstyle": "-|>", "color": "white", "lw": 1.4, "shrinkA": 0, "shrinkB": 0},
            zorder=zorder + 0.2,
        )
        self.feet = ax.scatter(
            np.zeros(n), np.zeros(n), s=marker_area, c=["0.5"] * n, edgecolors="black", linewidths=0.6, alpha=alpha, zorder=zorder + 0.3
        )
        self.quiver = None
        if self.forces:
            self.quiver = ax.quiver(
                np.zeros(n),
                np.zeros(n),
                np.zeros(n),
                np.zeros(n),
                angles="xy",
                scale_units="xy",
                scale=1.0,
                color="C3",
                width=0.006,
                alpha=alpha,
                zorder=zorder + 0.4,
            )
        self.clock = ax.text(0.03, 0.97, "", transform=ax.transAxes, ha="left", va="top", fontsize="small", family="monospace") if timestamp else None
        self.wind = self.wind_text = None
        if kin.wind is not None:
            self.wind = ax.annotate(
                "",
                xy=(0.2, 0.12),
                xytext=(0.1, 0.12),
                xycoords="axes fraction",
                arrowprops={"arrowstyle": "-|>", "color": "C2", "lw": 2.0},
            )
            self.wind_text = ax.text(0.03, 0.03, "", transform=ax.transAxes, fontsize="small", color="C2")

    def artists(self) -> list[Any]:
        """Every artist this drawing owns."""
        out: list[Any] = [self.body, *self.limbs, self.heading, self.feet]
        out += [a for a in (self.trace_line, self.quiver, self.clock, self.wind, self.wind_text) if a is not None]
        return out

    def update(self, k: int) -> list[Any]:
        """Moves the drawing to instant ``k``; returns the changed artists."""
        kin = self.kin
        k = check.integer("k", k, minimum=-len(kin), maximum=len(kin) - 1)
        hinges, contacts = CM * kin.hinges[k], CM * kin.contacts[k]
        centre = CM * kin.centre[k]
        self.body.set_xy(hinges)
        for i, line in enumerate(self.limbs):
            line.set_data([hinges[i, 0], contacts[i, 0]], [hinges[i, 1], contacts[i, 1]])
        xi = float(kin.heading[k])
        r = 0.6 * float(np.linalg.norm(hinges[0] - centre))
        self.heading.xy = (centre[0] + r * math.cos(xi), centre[1] + r * math.sin(xi))
        self.heading.set_position((centre[0] - 0.35 * r * math.cos(xi), centre[1] - 0.35 * r * math.sin(xi)))
        self.feet.set_offsets(contacts)
        if kin.normal_forces is not None:
            share = np.clip(kin.normal_forces[k] / (kin.weight / len(contacts)), 0.05, 3.0)
            self.feet.set_sizes(self.marker_area * share)
        if kin.sticking is not None:
            self.feet.set_facecolor([STICK_COLOR if s else SLIP_COLOR for s in kin.sticking[k]])
        if self.quiver is not None and kin.friction is not None:
            f = kin.friction[k] * (0.6 * self.limb_cm / (self.mu_max * kin.weight / len(contacts)))
            self.quiver.set_offsets(contacts)
            self.quiver.set_UVC(f[:, 0], f[:, 1])
        if self.trace_line is not None:
            self.trace_line.set_data(CM * kin.com[: k + 1, 0], CM * kin.com[: k + 1, 1])
        if self.clock is not None:
            self.clock.set_text(f"t = {kin.t[k]:6.2f} s")
        if self.wind is not None and self.wind_text is not None and kin.wind is not None:
            w = kin.wind[k]
            speed = float(np.hypot(w[0], w[1]))
            d = math.atan2(w[1], w[0])
            base = (0.14, 0.14)
            self.wind.set_position(base)
            self.wind.xy = (base[0] + 0.09 * math.cos(d), base[1] + 0.09 * math.sin(d))
            self.wind_text.set_text(f"wind {speed:.1f} m/s")
        return self.artists()


def _limits(kin: Kinematics, margin_cm: float, extra: Optional[np.ndarray] = None) -> tuple[tuple[float, float], tuple[float, float]]:
    pts = CM * np.concatenate([kin.contacts.reshape(-1, 2), kin.hinges.reshape(-1, 2)] + ([extra.reshape(-1, 2)] if extra is not None else []))
    lo, hi = pts.min(axis=0) - margin_cm, pts.max(axis=0) + margin_cm
    centre, half = (lo + hi) / 2.0, float((hi - lo).max()) / 2.0
    return (centre[0] - half, centre[0] + half), (centre[1] - half, centre[1] + half)


def _style(ax: Axes) -> None:
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel("x [cm]")
    ax.set_ylabel("y [cm]")
    tidy(ax, nbins=5)


def legend_handles() -> list[Any]:
    """Legend entries for the feet and arrows of a robot drawing."""
    from matplotlib.lines import Line2D

    return [
        Line2D([], [], ls="", marker="o", mfc=STICK_COLOR, mec="black", label="foot sticks"),
        Line2D([], [], ls="", marker="o", mfc=SLIP_COLOR, mec="black", label="foot slips (area ∝ N)"),
        Line2D([], [], color="C3", lw=1.5, label="friction force"),
    ]


def draw_robot(
    traj: Trajectory,
    t: float,
    robot: Optional[Robot] = None,
    gait: Optional[Gait] = None,
    wind: Optional[Wind] = None,
    ax: Optional[Axes] = None,
    *,
    path: Optional[PathLike] = None,
    forces: bool = True,
    trace: bool = True,
    legend: bool = True,
) -> Axes:
    """Draws the robot at time ``t`` [s] of ``traj`` (see :func:`kinematics` for ``robot``,
    ``gait`` and ``wind``) on ``ax`` (default a new figure), with the path so far; writes the
    figure to ``path`` if given. Returns the Axes."""
    check.instance("traj", traj, Trajectory, "a tripedal.Trajectory")
    t = check.finite("t", t, "s")
    legend = check.flag("legend", legend)
    check.axes("ax", ax)
    robot, gait, wind = _own_problem(traj, robot, gait, wind)
    kin = kinematics(traj, robot, gait, wind, times=np.concatenate([traj.t[traj.t < t], [t]]))
    ax = axes_for(ax, path, (5.0, 5.0))
    artist = RobotArtist(ax, kin, robot=robot, forces=forces, trace=trace)
    artist.update(len(kin) - 1)
    xlim, ylim = _limits(kin, 2.0)
    ax.set_xlim(*xlim)
    ax.set_ylim(*ylim)
    _style(ax)
    if legend and kin.sticking is not None:
        ax.legend(handles=legend_handles(), loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=3, fontsize="small", frameon=False)
    finish(ax.figure, path)  # type: ignore[arg-type]
    return ax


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
    from .control import FollowResult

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


def snapshot(
    ax: Axes,
    traj: Trajectory,
    times: Any,
    robot: Optional[Robot] = None,
    gait: Optional[Gait] = None,
    *,
    alphas: Any = 0.9,
    forces: bool = False,
) -> list[RobotArtist]:
    """Draws the robot at each of ``times`` [s], shape (m,), on ``ax`` (no trace, no clock),
    for figures with several poses along a path; ``alphas``: one opacity or m of them."""
    check.axes("ax", ax, optional=False)
    forces = check.flag("forces", forces)
    kin = kinematics(traj, robot, gait, times=check.array_1d("times", times, "s", min_size=1))
    allowed = f"one opacity in [0, 1] or {len(kin)}, one per time"
    alpha_arr = check.float_array("alphas", alphas, allowed)
    if alpha_arr.ndim > 1 or alpha_arr.size not in (1, len(kin)) or not np.all((alpha_arr >= 0.0) & (alpha_arr <= 1.0)):
        raise InvalidParameterError.of("alphas", alphas, allowed)
    alpha_list = np.broadcast_to(alpha_arr.reshape(-1), (len(kin),))
    out = []
    for k in range(len(kin)):
        one = Kinematics(
            *(getattr(kin, f)[k : k + 1] if isinstance(getattr(kin, f), np.ndarray) else getattr(kin, f) for f in kin.__dataclass_fields__)
        )
        artist = RobotArtist(ax, one, robot=robot, forces=forces, trace=False, timestamp=False, alpha=alpha_list[k], marker_area=25.0)
        artist.update(0)
        out.append(artist)
    return out


# FollowResult's convenience methods (tripedal.control.loop) forward here through tripedal._extensions.
_extensions.register("FollowResult.animate", animate_follow)
