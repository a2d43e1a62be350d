"""On-robot gait-map calibration (``tripedal calibrate``): the direction of travel of
``[alpha, a, -a]`` measured with the camera, per alpha, on the robot itself.

Each measurement is one command with ``alpha`` on one limb, ``+a`` on the next limb CCW and
``-a`` on the one after; by the robot's three-fold symmetry any limb may carry ``alpha``, and
every alpha is measured equally often on each limb (so a limb's own bias averages out as it does
when the controller uses all six zones). The direction is measured between the rest poses
before and after the command, relative to the carrying limb's direction at the start; each rest
pose is the mean of ``rest_frames`` valid frames. The limb whose predicted step ends nearest the
field's centre goes next, and the robot is driven back towards the centre whenever it strays
beyond ``return_radius_m``. Predictions and returns use the shipped command map of the board's
cycles per command (what the robot does, command by command), and the measured map is itself a
command map (:attr:`~tripedal.gait_map.GaitMap.command`).

With ``zones="all"`` every alpha is measured in each of Table II's six zones, on its lead limb
and with its sign (the family rotated to the limb, or its mirror image): a robot whose limbs
differ (servo gains and offsets, friction, centre of mass) goes elsewhere in each, so the map
then carries each zone's own curve (:attr:`~tripedal.gait_map.GaitMap.zone_theta_deg`), which
selection uses; its M_avg is the mean over the six zones.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Callable, Optional

import numpy as np

from .. import _validation as check
from ..angles import circular_mean_deg, signed_deg
from ..command import HOST_GAP_S, CommandSpec
from ..exceptions import InvalidParameterError, PlantError
from ..gait_map import COMMAND_MAP_FILES, FrictionEstimate, GaitMap, build_gait_map, default_command_map, default_gait_map, estimate_mu
from ..gaits import Amplitudes, family_amplitudes, mirror_amplitudes, rotate_amplitudes
from ..model import Robot
from ..selection import select_amplitudes
from .plant import HardwarePlant
from .settings import HardwareSettings, three_limbed

__all__ = ["ZONES", "Calibration", "CalibrationSettings", "calibrate", "plot_calibration", "reference_map"]

#: What a calibration measures (:attr:`CalibrationSettings.zones`): one map for every zone, or a map per zone.
ZONES = ("shared", "all")


@dataclass(frozen=True)
class CalibrationSettings:
    """``alphas_deg`` [deg], increasing, in [0, limit]; ``commands_per_alpha`` (3: one per limb);
    ``amplitude_deg`` [deg] (30) of the two anti-phase limbs; ``rest_frames`` (8) valid frames
    averaged per rest pose; ``margin_m`` [m] (0.06): the robot's centre must stay this far
    inside the camera's field, or the calibration stops; ``return_radius_m`` [m] (0.08): beyond
    this from the field's centre the robot is driven back first, with at most
    ``max_return_commands`` (20) commands each time; ``mus`` [-]: the simulated maps that
    :func:`tripedal.gait_map.estimate_mu` fits the measured directions against. ``zones``:
    ``"shared"`` (default) measures one map, alpha on each limb with a positive sign (zones 1,
    3 and 5), used in every zone; ``"all"`` measures ``commands_per_alpha`` per alpha in each
    of the six zones (six times the commands) and gives every zone its own map."""

    alphas_deg: tuple[float, ...] = (0.0, 5.0, 10.0, 15.0, 20.0, 25.0, 30.0)
    commands_per_alpha: int = 3
    amplitude_deg: float = 30.0
    rest_frames: int = 8
    margin_m: float = 0.06
    return_radius_m: float = 0.08
    max_return_commands: int = 20
    mus: tuple[float, ...] = (0.2, 0.35, 0.5, 0.65, 0.8, 1.0, 1.2)
    zones: str = "shared"

    def __post_init__(self) -> None:
        if not (isinstance(self.zones, str) and self.zones in ZONES):
            raise InvalidParameterError.of("zones", self.zones, "'shared' (one map for every zone) or 'all' (a map per zone)")
        allowed = "at least two increasing angles in [0, 59] [deg]"
        a = check.float_array("alphas_deg", self.alphas_deg, allowed)
        if a.ndim != 1 or a.size < 2 or not np.all(np.isfinite(a)) or np.any(np.diff(a) <= 0) or a[0] < 0 or a[-1] > 59:
            raise InvalidParameterError.of("alphas_deg", self.alphas_deg, allowed)
        for name in ("commands_per_alpha", "rest_frames", "max_return_commands"):
            check.integer(name, getattr(self, name), minimum=1, maximum=100_000)
        check.in_range("amplitude_deg", self.amplitude_deg, 1e-9, 59.0, "deg")
        for name in ("margin_m", "return_radius_m"):
            check.positive(name, getattr(self, name), "m")
        m = check.float_array("mus", self.mus, "at least two friction coefficients > 0")
        if m.ndim != 1 or m.size < 2 or not np.all(np.isfinite(m) & (m > 0)):
            raise InvalidParameterError.of("mus", self.mus, "at least two friction coefficients > 0")


@dataclass(frozen=True)
class Calibration:
    """What :func:`calibrate` measured. ``alphas_deg`` (n,) [deg]; per alpha and command, shape
    (n, k): ``theta_deg`` [deg] (direction relative to the carrying limb at the start, negated
    in the zones of negative offset, so every entry reads like the map's theta),
    ``step_m`` [m] (displacement of the centre per command), ``turn_deg`` [deg] (heading
    change per command, negated as ``theta_deg``) and ``limbs`` (1..3, the limb that carried
    alpha); NaN where not measured; ``zones`` (n, k): Table II's zone (1..6) of each
    measurement, 0 where not measured (None: zones 1, 3 and 5 of ``limbs``). ``gait_map``: the measured map (None if the calibration stopped early);
    ``friction``: the fit of ``mu`` (None if it could not be made); ``completed``,
    ``message``; ``commands``: all commands sent (returns included); ``duration_s`` [s]
    plant time."""

    alphas_deg: np.ndarray
    theta_deg: np.ndarray
    step_m: np.ndarray
    turn_deg: np.ndarray
    limbs: np.ndarray
    gait_map: Optional[GaitMap]
    friction: Optional[FrictionEstimate]
    completed: bool
    message: str
    commands: int
    duration_s: float
    zones: Optional[np.ndarray] = None

    @property
    def spread_deg(self) -> np.ndarray:
        """Standard deviation of the measured directions per alpha [deg], shape (n,)."""
        return np.asarray(np.nanstd(self.theta_deg, axis=1))


def _command(alpha_deg: float, limb: int, mirrored: bool, amplitude_deg: float) -> Amplitudes:
    """``[alpha, a, -a]`` [deg] rotated to lead limb ``limb`` (1..3), or its mirror image."""
    lead = family_amplitudes(alpha_deg, 3, amplitude_deg)
    return rotate_amplitudes(mirror_amplitudes(lead) if mirrored else lead, limb)


def _zone(limb: int, mirrored: bool) -> int:
    """Table II's zone (1..6) of lead limb ``limb`` (1..3) with a negative (``mirrored``) or positive offset."""
    return 2 * (limb - 1) + (0 if mirrored else 1) or 6


def reference_map(cycles: int) -> GaitMap:
    """The map a calibration starts from: the shipped command map of ``cycles`` cycles per
    command, or the shipped steady map if there is none for that many."""
    n = check.integer("cycles", cycles, minimum=1, unit="cycles per command")
    return default_command_map(n) if n in COMMAND_MAP_FILES else default_gait_map()


def calibrate(
    plant: HardwarePlant,
    settings: Optional[CalibrationSettings] = None,
    on_event: Optional[Callable[[str], None]] = None,
    robot: Optional[Robot] = None,
) -> Calibration:
    """Measures the gait map on ``plant`` (see the module's description) and fits ``mu``
    against simulated command maps of ``robot`` (default the paper's) at ``settings.mus``: one
    command of the board's cycles from rest, then the host's gap, as the robot runs it. Stops
    cleanly, with what was measured and ``completed`` False, if the robot leaves the field
    (``margin_m``), the camera loses it, a board fails, or on Ctrl-C."""
    if not (
        isinstance(getattr(plant, "settings", None), HardwareSettings)
        and all(callable(getattr(plant, m, None)) for m in ("now", "observe", "execute"))
    ):
        raise InvalidParameterError.of("plant", plant, "a tripedal.HardwarePlant (settings, now(), observe(), execute(amplitudes_deg))")
    cs = CalibrationSettings() if settings is None else check.instance("settings", settings, CalibrationSettings, "a CalibrationSettings or None")
    check.callback("on_event", on_event)
    if robot is not None:
        three_limbed("robot", check.instance("robot", robot, Robot, "a tripedal.Robot or None"))
    hs = plant.settings
    say = on_event if on_event is not None else (lambda message: None)
    mpp = hs.metres_per_px
    lo = np.array([0.0, (hs.y_flip_px - hs.frame_height_px) * mpp])
    hi = np.array([hs.frame_width_px * mpp, hs.y_flip_px * mpp])
    centre = (lo + hi) / 2.0
    cycles = hs.cycles_per_command
    spec = CommandSpec(cycles=cycles, gap_s=HOST_GAP_S)
    guess = reference_map(cycles)
    alphas = np.asarray(cs.alphas_deg, dtype=float)
    # (lead limb, mirrored) of each zone measured: the positive ones, or all six
    leads = [(limb, mirrored) for limb in (1, 2, 3) for mirrored in ((False, True) if cs.zones == "all" else (False,))]
    n, k = alphas.size, cs.commands_per_alpha * (6 if cs.zones == "all" else 1)
    theta, step, turn = (np.full((n, k), np.nan) for _ in range(3))
    limbs, zones = np.zeros((n, k), dtype=int), np.zeros((n, k), dtype=int)
    t_start = plant.now()
    commands = 0

    def rest(first: Optional[tuple[float, float, float]] = None) -> tuple[float, float, float]:
        poses = [first] if first is not None else []
        while len(poses) < cs.rest_frames:
            s = plant.observe()
            poses.append((s.x, s.y, s.xi))
        p = np.array(poses)
        x, y = float(p[:, 0].mean()), float(p[:, 1].mean())
        xi = math.atan2(float(np.sin(p[:, 2]).mean()), float(np.cos(p[:, 2]).mean()))
        if not (lo[0] + cs.margin_m <= x <= hi[0] - cs.margin_m and lo[1] + cs.margin_m <= y <= hi[1] - cs.margin_m):
            raise PlantError(f"the robot left the camera's field (centre at x = {x:.3f} m, y = {y:.3f} m; margin {100 * cs.margin_m:g} cm)")
        return x, y, xi

    def run(amplitudes: Sequence[float]) -> tuple[float, float, float]:
        nonlocal commands
        samples = plant.execute(amplitudes)
        commands += 1
        last = samples[-1]
        return rest((last.x, last.y, last.xi))

    message = "completed"
    completed = False
    try:
        pose = rest()
        for i, alpha in enumerate(alphas):
            returns = 0
            while math.hypot(pose[0] - centre[0], pose[1] - centre[1]) > cs.return_radius_m:
                if returns == cs.max_return_commands:
                    raise PlantError(
                        f"the robot did not come back within {cs.return_radius_m * 100:g} cm of the field's centre in {returns} commands"
                    )
                bearing = math.degrees(math.atan2(centre[1] - pose[1], centre[0] - pose[0]) - pose[2])
                pose = run(select_amplitudes(bearing, guess))
                returns += 1
            if returns:
                say(f"drove back towards the field's centre in {returns} commands")
            used = [0] * len(leads)
            for j in range(k):
                # the least-used zones first; of those, the one whose step ends nearest the centre
                expected = math.radians(float(guess.theta_for(min(alpha, float(guess.alphas_deg[-1])))))
                best = None
                for c, (limb, mirrored) in enumerate(leads):
                    if used[c] != min(used):
                        continue
                    d = pose[2] + math.radians(120.0 * (limb - 1)) + (-expected if mirrored else expected)
                    gap = math.hypot(pose[0] + 0.02 * math.cos(d) - centre[0], pose[1] + 0.02 * math.sin(d) - centre[1])
                    if best is None or gap < best[0]:
                        best = (gap, c)
                assert best is not None
                limb, mirrored = leads[best[1]]
                used[best[1]] += 1
                before = pose
                pose = run(_command(float(alpha), limb, mirrored, cs.amplitude_deg))
                dx, dy = pose[0] - before[0], pose[1] - before[1]
                sign = -1.0 if mirrored else 1.0
                limbs[i, j], zones[i, j] = limb, _zone(limb, mirrored)
                step[i, j] = math.hypot(dx, dy)
                theta[i, j] = sign * signed_deg(math.degrees(math.atan2(dy, dx) - before[2]) - 120.0 * (limb - 1))
                turn[i, j] = sign * signed_deg(math.degrees(pose[2] - before[2]))
            say(
                f"alpha {alpha:g} deg: theta {float(circular_mean_deg(theta[i], ignore_nan=True)):.1f} deg "
                f"(spread {float(np.nanstd(theta[i])):.1f} deg), step {100 * float(np.nanmean(step[i])):.2f} cm per command"
            )
        completed = True
    except PlantError as e:
        message = f"stopped: {e}"
    except KeyboardInterrupt:
        message = "stopped: interrupted by the user"
    duration = plant.now() - t_start
    if not completed:
        return Calibration(alphas, theta, step, turn, limbs, None, None, False, message, commands, duration, zones)
    theta_mean = circular_mean_deg(theta, axis=1, ignore_nan=True)
    per_zone = None
    if cs.zones == "all":
        per_zone = np.array([circular_mean_deg(np.where(zones == z, theta, np.nan), axis=1, ignore_nan=True) for z in range(1, 7)])
    base = robot if robot is not None else Robot()
    friction: Optional[FrictionEstimate] = None
    try:
        simulated = build_gait_map(
            base, mus=cs.mus, alphas_deg=alphas, amplitude_deg=cs.amplitude_deg, frequency=hs.frequency, per_command=spec, progress=False
        )
        friction = estimate_mu(alphas, theta_mean, simulated)
    except (InvalidParameterError, RuntimeError) as e:
        message = f"completed; mu not estimated ({e})"
    mu = friction.mu if friction is not None else base.mu
    gm = GaitMap(
        alphas_deg=alphas,
        mus=np.array([mu]),
        theta_deg=theta_mean.reshape(1, n),
        theta_avg_deg=theta_mean.copy(),
        cycle_theta_deg=theta.reshape(1, n, k),
        step_length_m=(step / cycles).reshape(1, n, k),
        heading_change_deg=(turn / cycles).reshape(1, n, k),
        nfev=np.zeros((1, n), dtype=np.int64),
        cycles_simulated=np.full((1, n), cycles, dtype=np.int64),
        robot=base.replace(mu=mu),
        n_cycles=cycles,
        transient_cycles=0,
        amplitude_deg=float(cs.amplitude_deg),
        frequency=float(hs.frequency),
        per_command=spec.as_dict(),
        zone_theta_deg=per_zone,
    )
    return Calibration(alphas, theta, step, turn, limbs, gm, friction, True, message, commands, duration, zones)


def plot_calibration(cal: Calibration, out: str, reference: Optional[GaitMap] = None) -> str:
    """Writes a PNG of a calibration: every measured direction per alpha (by the limb that
    carried alpha), their mean, and ``reference``'s M_avg (default the shipped command map of the
    calibration's cycles per command) [deg]."""
    from ..plotting import figure_path, new_axes, save

    check.instance("cal", cal, Calibration, "a tripedal.hardware.calibrate.Calibration")
    figure_path("out", out)
    cycles = int(cal.gait_map.n_cycles) if cal.gait_map is not None else 2
    ref = reference_map(cycles) if reference is None else check.instance("reference", reference, GaitMap, "a tripedal.GaitMap or None")
    ax = new_axes(figsize=(6.0, 4.5))
    zones = cal.zones if cal.zones is not None else np.where(cal.limbs > 0, 2 * cal.limbs - 1, 0)
    for zone in (1, 2, 3, 4, 5, 6):
        mask = zones == zone
        if not mask.any():
            continue
        limb, sign = zone // 2 % 3 + 1, "-" if zone % 2 == 0 else "+"
        xs = np.broadcast_to(cal.alphas_deg[:, None], cal.limbs.shape)[mask]
        ax.plot(xs + 0.15 * (zone - 3.5), cal.theta_deg[mask], ".", ms=5, alpha=0.6, label=f"measured, alpha on limb {limb} ({sign}, zone {zone})")
    mean = circular_mean_deg(cal.theta_deg, axis=1, ignore_nan=True)
    ax.errorbar(cal.alphas_deg, mean, yerr=cal.spread_deg, fmt="o-", color="C3", lw=1.8, capsize=3, label="calibrated map (mean, spread)")
    kind = "steady map" if ref.command is None else f"command map, {ref.n_cycles} cycle(s)"
    ax.plot(ref.alphas_deg, ref.theta_avg_deg, "--", color="0.4", label=f"shipped {kind}")
    ax.set_xlabel("alpha [deg]")
    ax.set_ylabel("theta [deg]")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize="small")
    mu = f", fitted mu {cal.friction.mu:.2f}" if cal.friction is not None else ""
    ax.set_title(f"on-robot gait map, {int(np.sum(cal.limbs > 0))} commands{mu}", fontsize="medium")
    return str(save(ax, out))
