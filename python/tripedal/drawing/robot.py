"""The robot drawn at any instant of a run: its kinematics at given times (:func:`kinematics`,
:func:`pose_kinematics`), the artist that draws and moves it (:class:`RobotArtist`), a figure
(:func:`draw_robot`) and several poses on one axes (:func:`snapshot`).

Geometry and forces come from the Rust core (:mod:`tripedal.kinematics`: the functions the
integrator itself runs), at the trajectory's states: at its output times its stored rows, in
between the run's continuous extension (:meth:`Trajectory.sol`) when the trajectory knows its
problem (``traj.source``), else states interpolated linearly. Without the gait, limb angles
come from the stored contact points and contact velocities from finite differences of them
(approximate).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Optional

import numpy as np

from .. import _extensions
from .. import _validation as check
from .._files import PathLike
from ..exceptions import InvalidParameterError
from ..kinematics import kinematics_at, kinematics_of_limbs, limbs_from_contacts
from ..model import Gait, Robot, Trajectory, Wind
from ..plotting import CM, axes_for, finish_axes, tidy

if TYPE_CHECKING:
    from matplotlib.axes import Axes

    from ..surface import Surface

__all__ = [
    "BODY_COLOR",
    "SLIP_COLOR",
    "STICK_COLOR",
    "Kinematics",
    "RobotArtist",
    "draw_robot",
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
    ``contacts`` [m] (n, N, 2) for a robot of N limbs, world frame; ``limb_angles`` [rad]
    (n, N): ``phi_i``; ``slip_velocity`` [m/s] (n, N, 2): the contact points' velocities;
    ``normal_forces`` [N] (n, N) (0: a lifted foot); ``friction`` [N] (n, N, 2); ``sticking``
    (n, N) bool: slip speed below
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
    robot = robot if robot is not None else Robot(n_limbs=traj.n_limbs)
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

    ``samples`` (n, 4): t [s], centre x, y [m], heading xi [rad]; ``commands`` (k, 1 + N): the
    time each command started [s] and its amplitudes a1..aN [deg] for the robot's N limbs
    (``robot`` None: the paper's robot with as many limbs): limb ``i`` is drawn at
    ``a_i sin(2 pi f (t - t_command))`` with ``frequency`` f [Hz]. ``times`` [s] (default the
    samples' own); ``wind_velocity`` [m/s], shape (2,), is drawn as the wind. No forces.
    """
    if robot is None:  # the robot of as many limbs as the commands have amplitudes
        given = check.float_array("commands", commands, "an array of numbers, shape (k, 1 + N) [s, deg]")
        width = given.shape[1] if given.ndim == 2 else 0
        robot = Robot(n_limbs=width - 1 if check.MIN_LIMBS < width <= check.MAX_LIMBS + 1 else 3)
    robot = check.instance("robot", robot, Robot, "a tripedal.Robot or None")
    frequency = check.positive("frequency", frequency, "Hz")
    samples = _samples(samples)
    commands = check.points("commands", commands, "s, deg", columns=1 + robot.n_limbs)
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
        robot = check.instance("robot", robot if robot is not None else Robot(n_limbs=kin.hinges.shape[1]), Robot, "a tripedal.Robot or None")
        forces, trace, timestamp = (check.flag(n, v) for n, v in (("forces", forces), ("trace", trace), ("timestamp", timestamp)))
        alpha = check.in_range("alpha", alpha, 0.0, 1.0)
        marker_area = check.positive("marker_area", marker_area, "pt^2")
        zorder = check.finite("zorder", zorder)
        self.limb_cm = CM * float(np.mean(robot.limb_lengths_per_limb))
        self.mu_max = max(robot.mu_per_limb)
        self.marker_area = marker_area
        n = kin.hinges.shape[1]
        # The body's outline through the hinges in the order of their angles (limbs may be numbered otherwise).
        arms = kin.hinges[0] - kin.centre[0] if len(kin) else np.zeros((n, 2))
        self.outline = np.argsort(np.mod(np.arctan2(arms[:, 1], arms[:, 0]) - (kin.heading[0] if len(kin) else 0.0), 2.0 * math.pi), kind="stable")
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
        self.body.set_xy(hinges[self.outline])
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
    finish_axes(ax, path)
    return ax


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


# --- the methods of the lower layers this module implements (see tripedal._extensions) ----------


def _trajectory_draw(
    traj: Trajectory, t: float, robot: Optional[Robot], gait: Optional[Gait], wind: Optional[Wind], ax: Optional[Axes], **kwargs: Any
) -> Axes:
    check.keywords("Trajectory.draw", kwargs, check.keyword_only(draw_robot))
    return draw_robot(traj, t, robot, gait, wind, ax, **kwargs)


_extensions.register("Trajectory.draw", _trajectory_draw)
