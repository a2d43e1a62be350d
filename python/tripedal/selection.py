"""Gait selection through a gait map: a desired direction [deg, body frame] to one amplitude
per limb [deg], and how accurately the selected gaits go where they are sent.

Zone selection (Table II, :mod:`tripedal.gaits`) picks the alpha-limb and the sign; the inverse
of the map's M_avg (:class:`tripedal.gait_map.GaitMap`) picks alpha. A map of a robot of N
limbs selects among that robot's 2N zones and the family of
:func:`tripedal.gaits.family_amplitudes`. Imports run one way:
``gaits`` -> ``gait_map`` -> ``selection`` -> ``control``.
"""

from __future__ import annotations

import dataclasses
import math
from collections import deque
from collections.abc import Callable, Sequence
from concurrent.futures import Executor
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Optional

import numpy as np

from . import _validation as check
from .angles import circular_mean_deg, signed_deg
from .exceptions import GaitMapBuildError, InvalidParameterError, _short
from .gait_map import GaitMap, ImpairedMap, default_gait_map, estimate_mu
from .gait_map.impaired import MAX_COMMANDS
from .gait_map.runner import check_cycles, cycle_measures, run_cycles
from .gaits import Amplitudes, alpha_limb_for, amplitudes_for, family_amplitudes, limb_angles_deg, mirror_amplitudes, rotate_amplitudes, zone_for
from .model import Gait, Robot, SolverOptions, SteadyState
from .surface import Surface, check_robot_on

if TYPE_CHECKING:
    from .plant import CameraSample

__all__ = [
    "DEFAULT_THETAS_DEG",
    "AccuracyReport",
    "AdaptiveFrictionSelector",
    "ImpairedSelector",
    "Mixture",
    "Selector",
    "map_selector",
    "omnidirectional_accuracy",
    "open_loop_commands",
    "predicted_turn_deg",
    "select_amplitudes",
    "select_gait",
]

#: The directions :func:`omnidirectional_accuracy` commands by default [deg]: every 5 deg.
DEFAULT_THETAS_DEG = tuple(5.0 * k for k in range(72))

#: Gait selection: desired direction [deg, body frame] -> limb amplitudes [deg], shape (N,).
Selector = Callable[[float], tuple[float, ...]]


def _map_or_default(gait_map: Optional[GaitMap]) -> GaitMap:
    if gait_map is None:
        return default_gait_map()
    return check.instance("gait_map", gait_map, GaitMap, "a tripedal.GaitMap or None (the shipped map)")


def select_amplitudes(theta_deg: float, gait_map: Optional[GaitMap] = None) -> Amplitudes:
    """Limb amplitudes [deg], shape (N,), for direction ``theta_deg`` [deg, body frame], N the
    map's robot's limbs (3 for the shipped map).

    Zone selection (Table II; 2N zones of 180/N deg) plus inversion of the map's M_avg
    (``gait_map``, default the shipped map). Offsets beyond the map's largest angle (M_avg(30) = 59.6 deg, not 60, in the
    shipped map) saturate at the map's largest alpha. A map with a per-zone table
    (:attr:`~tripedal.gait_map.GaitMap.zone_theta_deg`, from ``tripedal calibrate --zones
    all``) inverts the zone's own curve instead (:meth:`~tripedal.gait_map.GaitMap.zone_alpha_for`).

    >>> import tripedal as tp
    >>> [round(a, 2) for a in tp.select_amplitudes(100.0)]  # zone 2 through the shipped M_avg
    [-30.0, -9.74, 30.0]
    """
    return _select(theta_deg, _map_or_default(gait_map))


def _select(theta_deg: float, gm: GaitMap) -> Amplitudes:
    # select_amplitudes through a map already checked (theta_deg is checked here)
    if gm.zone_theta_deg is None:
        return amplitudes_for(theta_deg, lambda offset: float(gm.alpha_for(offset, clip=True)), gm.amplitude_deg, gm.n_limbs)
    zone = zone_for(theta_deg, gm.n_limbs)  # a map measured per zone: the zone's own curve
    return amplitudes_for(theta_deg, lambda offset: gm.zone_alpha_for(zone, offset), gm.amplitude_deg, gm.n_limbs)


def predicted_turn_deg(theta_deg: float, gait_map: Optional[GaitMap] = None) -> float:
    """The body's turn [deg, CCW] that ``gait_map`` (default the shipped steady map) predicts for
    the command :func:`select_amplitudes` selects for ``theta_deg`` [deg, body frame]: one
    command's for a command map, one cycle's for a steady map (mirrored in the zones of negative
    alpha)."""
    gm = _map_or_default(gait_map)
    _, offset = alpha_limb_for(theta_deg, gm.n_limbs)
    turn = float(gm.turn_for(float(gm.alpha_for(abs(offset), clip=True))))
    return turn if offset > 0.0 else -turn


def open_loop_commands(theta_deg: float, n_commands: int, gait_map: Optional[GaitMap] = None) -> list[Amplitudes]:
    """Amplitudes [deg] of ``n_commands`` commands, run without feedback, that walk towards
    ``theta_deg`` [deg, in the body frame at the first command's start] through ``gait_map``
    (default the shipped steady map): each aims at ``theta_deg`` minus the heading that the map's
    known turns of the commands before it have added up to (a command map's turns are up to
    5 deg per command; without the correction a run of commands curves by their sum). A steady
    map knows one cycle's turn, so with it the correction holds for one cycle per command."""
    gm = _map_or_default(gait_map)
    n = check.integer("n_commands", n_commands, minimum=1, maximum=100_000)
    theta = check.finite("theta_deg", theta_deg, "deg")
    out, heading = [], 0.0
    for _ in range(n):
        aim = theta - heading
        out.append(_select(aim, gm))
        heading += predicted_turn_deg(aim, gm)
    return out


def select_gait(theta_deg: float, gait_map: Optional[GaitMap] = None) -> Gait:
    """The omnidirectional :class:`Gait` for direction ``theta_deg`` [deg], at the map's frequency [Hz]."""
    gm = _map_or_default(gait_map)
    return Gait(_select(theta_deg, gm), frequency=gm.frequency)


def map_selector(gait_map: Optional[GaitMap] = None, tolerance_deg: float = 1.0) -> Selector:
    """Gait selection :func:`select_amplitudes` with ``gait_map`` (default the shipped map),
    checked first: the map's M_avg must rise monotonically from 0 (or below) to within
    ``tolerance_deg`` [deg] of 180/N deg (60 for three limbs), the edge of a zone, else no gait
    reaches the directions in between and InvalidParameterError says which."""
    gm = _map_or_default(gait_map)
    tolerance = check.non_negative("tolerance_deg", tolerance_deg, "deg")
    th = np.asarray(gm.theta_avg_deg, dtype=float)
    rising = np.diff(th) > 0.0
    top = float(th[len(th) - 1 if rising.all() else int(np.argmin(rising))])
    edge = gm.zone_half_width_deg
    # Three limbs need the map to start at the alpha-limb; a family that starts below it (six
    # limbs: M_avg(0) < 0) covers the zone as well.
    start_ok = abs(float(th[0])) <= tolerance if gm.n_limbs == 3 else float(th[0]) <= tolerance
    if not start_ok or top < edge - tolerance:
        raise InvalidParameterError(
            f"gait map reaches directions {float(th[0]):.2f} to {top:.2f} deg from the alpha-limb: a commanded direction "
            f"needs 0 to {edge:g} deg (within {tolerance} deg), so gaits between {top:.2f} and {edge:g} deg in every zone cannot be selected",
            "gait_map",
            f"M_avg from {float(th[0]):.2f} to {top:.2f} deg",
            f"M_avg rising from 0 to {edge:g} deg within {tolerance} deg",
        )
    return lambda theta_deg: _select(theta_deg, gm)


@dataclass(frozen=True)
class AccuracyReport:
    """Commanded versus achieved direction of the omnidirectional gait (body frame).

    ``theta_command_deg``, ``theta_achieved_deg``, ``error_deg`` (achieved - command, wrapped
    into (-180, 180]) [deg], ``step_length_m`` [m] (mean step after the transient), each (n,);
    ``amplitudes_deg`` (n, N) [deg], the selected gaits; ``mean_abs_error_deg`` and
    ``max_abs_error_deg`` [deg].
    """

    theta_command_deg: np.ndarray
    theta_achieved_deg: np.ndarray
    error_deg: np.ndarray
    step_length_m: np.ndarray
    amplitudes_deg: np.ndarray
    mean_abs_error_deg: float
    max_abs_error_deg: float


def omnidirectional_accuracy(
    gait_map: Optional[GaitMap] = None,
    thetas_deg: Any = DEFAULT_THETAS_DEG,
    robot: Optional[Robot] = None,
    n_cycles: int = 10,
    transient_cycles: int = 2,
    options: Optional[SolverOptions] = None,
    progress: Optional[bool] = None,
    executor: Optional[Executor] = None,
    surface: Optional[Surface] = None,
) -> AccuracyReport:
    """Commands each ``thetas_deg`` [deg] through zone selection and M_avg of ``gait_map``
    (default: the shipped map), simulates ``robot`` (None: the paper's robot with the map's
    number of limbs) from rest at the origin, heading 0, and
    measures the achieved direction exactly as the map defines it (cycles after
    ``transient_cycles``). ``surface``: friction by position (``robot.mu`` must then be the
    default), e.g. a boundary through the origin for the sweep across it; on a surface whose
    ``mu`` varies every cycle is simulated (a cycle that repeats its predecessor near a
    boundary need not repeat later)."""
    gm = _map_or_default(gait_map)
    robot = Robot(n_limbs=gm.n_limbs) if robot is None else check.instance("robot", robot, Robot)
    cmd = check.array_1d("thetas_deg", thetas_deg, "deg", min_size=1)
    n_cycles, transient_cycles = check_cycles(n_cycles, transient_cycles)
    amps = np.array([_select(float(c), gm) for c in cmd])
    gaits = [Gait(tuple(float(v) for v in row), frequency=gm.frequency) for row in amps]
    if surface is not None:
        check_robot_on(robot, surface)
    steady = None if surface is not None and surface.kind != "uniform" else SteadyState()
    states, status, _, _ = run_cycles([robot] * len(gaits), gaits, n_cycles, options, progress, executor, None, "accuracy sweep", steady, surface)
    if np.any(status != 0):
        raise GaitMapBuildError(f"runs failed at theta_deg = {_short(cmd[status != 0].tolist())}", status)
    theta, step, _ = cycle_measures(states)
    achieved = circular_mean_deg(theta[:, transient_cycles:])
    err = signed_deg(achieved - cmd)
    return AccuracyReport(
        theta_command_deg=cmd,
        theta_achieved_deg=achieved,
        error_deg=err,
        step_length_m=np.mean(step[:, transient_cycles:], axis=1),
        amplitudes_deg=amps,
        mean_abs_error_deg=float(np.mean(np.abs(err))),
        max_abs_error_deg=float(np.max(np.abs(err))),
    )


# --------------------------------------------------------------------------------------------


def _map_frame(amplitudes_deg: Sequence[float], theta_body_deg: float, amplitude_deg: float) -> Optional[tuple[float, float]]:
    """The map's (alpha [deg], theta [deg]) of an omnidirectional command ``amplitudes_deg``
    [deg], shape (N,), that went ``theta_body_deg`` [deg, body frame]; None for another gait."""
    a = tuple(float(v) for v in amplitudes_deg)
    n = len(a)
    limbs = limb_angles_deg(n)
    for k in range(n):
        lead = rotate_amplitudes(a, n - k + 1 if k else 1)  # the command with limb k + 1 turned to limb 1
        # A zero or negative offset selects the mirror image: its direction is mirrored about the alpha-limb.
        for mirrored in (False, True):
            base = mirror_amplitudes(lead) if mirrored else lead
            alpha = base[0] if n % 2 else amplitude_deg - base[1]
            if (alpha > 0.0 or (mirrored and alpha == 0.0)) and np.allclose(family_amplitudes(alpha, n, amplitude_deg), base, rtol=0.0, atol=1e-9):
                offset = signed_deg(theta_body_deg - limbs[k])
                return alpha, (-offset if mirrored else offset)
    return None


#: Longest step per cycle [m] :class:`AdaptiveFrictionSelector` believes (the robot makes 1-3 cm).
_MAX_STEP_M = 1.0


class AdaptiveFrictionSelector:
    """Gait selection through the map of the friction estimated while walking.

    ``Controller.pi(adaptive_friction=True)`` holds one and reports every command to
    :meth:`observe`: the measured translation (camera centre from the pose a command was
    decided on to the pose the next one is decided on, relative to the heading at its start)
    becomes the map's (alpha, theta) and a step length per cycle, and the last ``window`` of
    them are kept. Each selection then estimates mu from those with
    :func:`tripedal.estimate_mu` (weighted least squares against the per-mu maps: direction
    noise ``theta_std_deg`` [deg], step-length noise ``step_std_fraction`` [-] of the model's
    step, or directions only if it is None) and inverts the map's directions at that mu (linear
    between the map's mus) instead of M_avg. With fewer than ``window`` observations it selects
    through M_avg. The first command after a reset starts from rest (its step is the map's
    transient, not its steady step) and is left out. ``mu_history`` [-]: the estimate used at
    each selection (NaN while on M_avg).
    """

    def __init__(
        self, gait_map: Optional[GaitMap] = None, window: int = 3, theta_std_deg: float = 5.0, step_std_fraction: Optional[float] = 0.1
    ) -> None:
        self.gait_map = _map_or_default(gait_map)
        if len(self.gait_map.mus) < 2:
            raise InvalidParameterError.of("gait_map", f"a map of {len(self.gait_map.mus)} mu", "a map built at >= 2 mus")
        self.window = check.integer("window", window, minimum=1, maximum=1000)
        self.theta_std_deg = check.positive("theta_std_deg", theta_std_deg, "deg")
        self.step_std_fraction = None if step_std_fraction is None else check.in_range("step_std_fraction", step_std_fraction, 1e-6, 10.0, "-")
        self._observed: deque[tuple[float, float, float]] = deque(maxlen=self.window)
        self._commands_seen = 0
        self.mu_history: list[float] = []

    def clear(self) -> None:
        """Forgets the observations and the estimates (a new run)."""
        self._observed.clear()
        self._commands_seen = 0
        self.mu_history = []

    def observe(self, amplitudes_deg: Sequence[float], start: CameraSample, end: CameraSample, duration_s: Optional[float] = None) -> None:
        """Records one executed command ``amplitudes_deg`` [deg], shape (N,), from the camera
        poses at its ``start`` and ``end``; ``duration_s`` [s] is how long the limbs moved (None:
        the time between the two poses, which on the hardware also holds the host's and the
        boards' idle time); other gaits than the map's, still commands, the first command from
        rest and steps over 1 m per cycle (a camera's jumped pose) are left out."""
        from .plant import CameraSample

        amplitudes_deg = check.per_limb("amplitudes_deg", amplitudes_deg, self.gait_map.n_limbs, "deg")
        check.instance("start", start, CameraSample, "a tripedal.CameraSample")
        check.instance("end", end, CameraSample, "a tripedal.CameraSample")
        if duration_s is not None:
            duration_s = check.non_negative("duration_s", duration_s, "s")
        self._commands_seen += 1
        dx, dy = end.x - start.x, end.y - start.y
        cycles = (end.t - start.t if duration_s is None else duration_s) * self.gait_map.frequency
        if self._commands_seen == 1 or math.hypot(dx, dy) == 0.0 or not cycles > 0.0:
            return
        theta_body = math.degrees(math.atan2(dy, dx) - start.xi)
        pair = _map_frame(amplitudes_deg, theta_body, self.gait_map.amplitude_deg)
        alphas = self.gait_map.alphas_deg
        step = math.hypot(dx, dy) / cycles
        if pair is not None and alphas[0] <= pair[0] <= alphas[-1] and step <= _MAX_STEP_M:
            self._observed.append((pair[0], pair[1], step))

    def estimate(self) -> Optional[float]:
        """mu [-] from the last ``window`` observations, None before there are that many."""
        if len(self._observed) < self.window:
            return None
        alphas, thetas, steps = (np.array(v) for v in zip(*self._observed))
        fraction = self.step_std_fraction
        return estimate_mu(
            alphas,
            thetas,
            self.gait_map,
            theta_std_deg=self.theta_std_deg,
            step_lengths_m=None if fraction is None else steps,
            step_std_fraction=0.1 if fraction is None else fraction,
        ).mu

    def map_at(self, mu: float) -> GaitMap:
        """The single-mu map at ``mu`` [-] (within the map's mus): each alpha's direction linear
        in mu between the map's rows."""
        gm = self.gait_map
        m = check.in_range("mu", mu, float(gm.mus.min()), float(gm.mus.max()), "-")
        order = np.argsort(gm.mus)
        curve = np.array([np.interp(m, gm.mus[order], gm.theta_deg[order, j]) for j in range(len(gm.alphas_deg))])
        return dataclasses.replace(gm.for_mu(0), mus=np.array([m]), theta_deg=curve[None, :], theta_avg_deg=curve)

    def __call__(self, theta_deg: float) -> Amplitudes:
        mu = self.estimate()
        self.mu_history.append(math.nan if mu is None else mu)
        return _select(theta_deg, self.gait_map if mu is None else self.map_at(mu))


# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Mixture:
    """Two commands of an impaired map whose mean displacement points in a direction: run
    ``first`` a fraction ``1 - fraction`` of the time and ``second`` the rest (indices into the
    map's commands; equal for one command alone); ``speed_m`` [m per command] is the mean
    displacement's length along the direction."""

    first: int
    second: int
    fraction: float
    speed_m: float


class ImpairedSelector:
    """Gait selection for a robot with stuck limbs, through its
    :class:`~tripedal.gait_map.ImpairedMap` (what each command it can still send does), learning
    the commands' real motion as it walks.

    A direction in the gap the commands leave cannot be reached by any one command, but the
    covered arc is wider than 180 deg, so every direction is a positive combination of two
    commands. :meth:`plan` finds, for a direction, the two commands (or one) whose mix moves
    fastest along it: the point of the convex hull of the commands' displacements (body frame,
    one command each) on the ray in that direction. Each call then runs whichever of the two
    keeps the sum of the planned displacements' sideways components (across the direction,
    carried from call to call) nearest zero, so the commands alternate in the ratio whose mean
    points at the target; within the covered arc the two are neighbours a few degrees apart.

    A robot with a stuck limb is far more sensitive to its own imperfections than a healthy one
    (a centre of mass 5 mm off turns some commands' directions by 90 deg), so the displacements
    are the map's plus a correction learnt from every command observed (:meth:`observe`): Gaussian-process
    regression of the measured minus the mapped displacement over the commands' amplitudes
    (squared-exponential kernel of ``length_deg`` [deg], prior sd ``prior_sd_m`` [m] per
    component, measurement sd ``noise_sd_m`` [m]), so one command's outcome also corrects its
    neighbours'. ``learn=False`` plans with the map alone. ``history``: the (direction [deg],
    mixture, index run) of every call since :meth:`clear`.
    """

    def __init__(
        self,
        impaired_map: ImpairedMap,
        *,
        learn: bool = True,
        length_deg: float = 10.0,
        prior_sd_m: float = 0.004,
        noise_sd_m: float = 0.0015,
        window: int = 200,
    ) -> None:
        self.impaired_map = check.instance("impaired_map", impaired_map, ImpairedMap, "a tripedal.gait_map.ImpairedMap")
        self.learn = check.flag("learn", learn)
        self.length_deg = check.positive("length_deg", length_deg, "deg")
        self.prior_sd_m = check.positive("prior_sd_m", prior_sd_m, "m")
        self.noise_sd_m = check.positive("noise_sd_m", noise_sd_m, "m")
        self.window = check.integer("window", window, minimum=1, maximum=10_000, unit="commands")
        n = impaired_map.n_commands
        check.size_budget("impaired_map", n, budget=MAX_COMMANDS, what="commands (the planner weighs every pair)")
        self._mapped = impaired_map.displacements_m()
        self._amps = np.asarray(impaired_map.amplitudes_deg, dtype=float)
        self._pairs = np.triu_indices(n, k=0)
        self.clear()

    def clear(self) -> None:
        """Forgets the carried sideways sum, what was learnt and the history (a new run)."""
        self._sideways = 0.0
        self._seen: deque[tuple[np.ndarray, np.ndarray]] = deque(maxlen=self.window)
        self._d = self._mapped.copy()
        self.history: list[tuple[float, Mixture, int]] = []

    def _kernel(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        d2 = np.sum((a[:, None, :] - b[None, :, :]) ** 2, axis=-1)
        out: np.ndarray = self.prior_sd_m**2 * np.exp(-0.5 * d2 / self.length_deg**2)
        return out

    def displacements_m(self) -> np.ndarray:
        """The body-frame displacement [m] of one command the planner expects of each of the
        map's commands, shape (n_cmd, 2): the map's plus what it has learnt."""
        return self._d.copy()

    def observe(self, amplitudes_deg: Sequence[float], start: CameraSample, end: CameraSample) -> None:
        """Learns from one executed command ``amplitudes_deg`` [deg] (one of the map's; others
        are left out) measured from the camera pose at its ``start`` to that at its ``end``."""
        from .plant import CameraSample

        amps = np.array(check.vector("amplitudes_deg", amplitudes_deg, self._amps.shape[1], "deg"))
        check.instance("start", start, CameraSample, "a tripedal.CameraSample")
        check.instance("end", end, CameraSample, "a tripedal.CameraSample")
        if not self.learn:
            return
        match = np.flatnonzero(np.all(self._amps == amps, axis=1))
        if match.size == 0:
            return
        c, s = math.cos(start.xi), math.sin(start.xi)
        dx, dy = end.x - start.x, end.y - start.y
        seen = np.array([c * dx + s * dy, -s * dx + c * dy])
        self._seen.append((self._amps[match[0]], seen - self._mapped[match[0]]))
        at = np.array([a for a, _ in self._seen])
        residual = np.array([r for _, r in self._seen])
        gram = self._kernel(at, at) + self.noise_sd_m**2 * np.eye(len(at))
        weights = np.linalg.solve(gram, residual)
        self._d = self._mapped + self._kernel(self._amps, at) @ weights

    def plan(self, theta_deg: float) -> Mixture:
        """The fastest mix of at most two commands along ``theta_deg`` [deg, body frame]; where
        no mix moves along it (the commands' displacements, as learnt, leave a gap wider than
        180 deg), the one command that moves furthest along it (its ``speed_m`` may be <= 0)."""
        theta = math.radians(check.finite("theta_deg", theta_deg, "deg"))
        u = np.array([math.cos(theta), math.sin(theta)])
        d = self._d
        across = d[:, 0] * u[1] - d[:, 1] * u[0]  # each displacement's side of the ray
        i, j = self._pairs
        ci, cj = across[i], across[j]
        denom = ci - cj
        straddle = (ci * cj <= 0.0) & (denom != 0.0)
        t = np.where(straddle, ci / np.where(denom == 0.0, 1.0, denom), 0.0)
        p = d[i] + t[:, None] * (d[j] - d[i])
        speed = np.where(straddle, p @ u, -np.inf)
        k = int(np.argmax(speed))
        if not speed[k] > 0.0:
            best = int(np.argmax(d @ u))
            return Mixture(best, best, 0.0, float(d[best] @ u))
        return Mixture(int(i[k]), int(j[k]), float(t[k]), float(speed[k]))

    def __call__(self, theta_deg: float) -> Amplitudes:
        mix = self.plan(theta_deg)
        theta = math.radians(theta_deg)
        u = (math.cos(theta), math.sin(theta))
        side = {k: float(self._d[k, 1] * u[0] - self._d[k, 0] * u[1]) for k in (mix.first, mix.second)}
        k = min(side, key=lambda c: abs(self._sideways + side[c]))
        self._sideways += side[k]
        self.history.append((float(theta_deg), mix, k))
        return tuple(float(v) for v in self._amps[k])
