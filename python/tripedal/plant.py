"""The plant interface: what a controller may ask of a robot, simulated or real, and the
simulated robot :class:`SimulatedPlant` with its :class:`Imperfections`.

A plant executes one command (one amplitude per limb, run for the plant's command period) and
reports what its camera saw meanwhile. The controller sees nothing else, so the same controller
code runs against the simulated robot and the hardware. The simulated robot runs a command as
the firmware does (:mod:`tripedal.command`): its cycles, then the limbs still while the body
coasts to rest and the host decides; ``continuous=True`` runs the commands back to back instead.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Optional, Protocol

import numpy as np

from . import _validation as check
from .command import HOST_GAP_S, CommandRun, check_stuck_limbs, simulate_commands, stuck_gait
from .exceptions import InvalidParameterError, PlantError
from .model import Gait, Robot, SolverOptions, Wind
from .pixy import FRAME_PX, METRES_PER_PX
from .surface import Surface, check_robot_on
from .turbulence import WindField


@dataclass(frozen=True)
class CameraSample:
    """One pose measurement: time ``t`` [s] since the plant started, centre ``x``, ``y`` [m]
    and heading ``xi`` [rad] (bearing of the lead limb's marker, CCW from +x), in the camera's
    world frame."""

    t: float
    x: float
    y: float
    xi: float


class Plant(Protocol):
    """A robot the controller can drive."""

    #: Duration of one command [s] (``cycles_per_command / frequency``): how long the limbs
    #: move, without the gap before the next command.
    command_period: float

    def observe(self) -> CameraSample:
        """The current pose measurement, without moving."""
        ...

    def execute(self, amplitudes_deg: Sequence[float]) -> list[CameraSample]:
        """Runs one command with limb amplitudes ``amplitudes_deg`` [deg], shape (N,), and
        returns the camera samples taken while it ran, oldest first; the last one is the pose
        at the end of the command."""
        ...

    def close(self) -> None:
        """Releases the plant's resources (ports, threads)."""
        ...


#: Pixy2 frame [px] (width, height): :data:`tripedal.pixy.FRAME_PX`.
PIXY_FRAME_PX = FRAME_PX
#: The authors' camera scale [m per px]: :data:`tripedal.pixy.METRES_PER_PX`.
PIXY_M_PER_PX = METRES_PER_PX


@dataclass(frozen=True)
class Imperfections:
    """What makes the simulated robot differ from the model the gait map was built on.

    Each is drawn once per plant (per seed) unless said otherwise; a magnitude of 0 (or False)
    switches it off, and the random draws do not depend on which are on.

    ``amplitude_gain_sd`` [-]: per-limb amplitude gain ``1 + sd z`` (default 0.05);
    ``amplitude_offset_sd_deg`` [deg]: per-limb zero offset of the servo (default 1.5);
    ``com_offset_sd_m`` [m]: each body-frame component of the centre of mass relative to the
    geometric centre (default 0.002; it enters the normal-force balance; an offset of about 7 mm
    towards one limb stalls the gaits that move away from it);
    ``mu_spread`` [-]: per-limb friction ``mu (1 + spread z)`` (default 0.02; the gaits are very
    sensitive to it: at 0.1 some seeds' robots stall in some zones);
    ``servo_lag_s`` [s]: first-order servo lag time constant, per limb ``tau (1 + 0.3 z)``
    (default 0.03): the amplitude is attenuated by ``1/sqrt(1 + (w tau)^2)`` and delayed by
    ``atan(w tau)``, ``w = 2 pi f``;
    ``camera_noise_px`` [px]: standard deviation of each marker coordinate, every frame
    (default 0.3); ``quantise_pixels``: round the markers to the Pixy2 pixel grid (default True);
    ``command_latency``: periods between a command and its execution (default 0; 1 models the
    firmware finishing its current command first, and the robot then idles for the first
    period; with it, the paper's PI gains go unstable in 5.5 m/s wind in this model);
    ``stuck_limbs``: failed servos, ``{limb number from 1: angle [deg]}`` (default none): each
    such limb holds its angle whatever it is commanded (amplitude 0, offset that angle, within
    the servo's +-90 deg), its own drawn gain, offset and lag unused (the draws stay the same).
    """

    amplitude_gain_sd: float = 0.05
    amplitude_offset_sd_deg: float = 1.5
    com_offset_sd_m: float = 0.002
    mu_spread: float = 0.02
    servo_lag_s: float = 0.03
    camera_noise_px: float = 0.3
    quantise_pixels: bool = True
    command_latency: int = 0
    stuck_limbs: Mapping[int, float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        units = {
            "amplitude_gain_sd": "-",
            "amplitude_offset_sd_deg": "deg",
            "com_offset_sd_m": "m",
            "mu_spread": "-",
            "servo_lag_s": "s",
            "camera_noise_px": "px",
        }
        for name, unit in units.items():
            check.non_negative(name, getattr(self, name), unit)
        if not isinstance(self.quantise_pixels, (bool, np.bool_)):
            raise InvalidParameterError.of("quantise_pixels", self.quantise_pixels, "True or False")
        check.integer("command_latency", self.command_latency, minimum=0, unit="periods")
        object.__setattr__(self, "stuck_limbs", check_stuck_limbs("stuck_limbs", self.stuck_limbs))

    @classmethod
    def none(cls) -> Imperfections:
        """A perfect robot and camera: the model itself, no latency."""
        return cls(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, False, 0)


@dataclass(frozen=True)
class DrawnImperfections:
    """One plant's drawn imperfections: per-limb ``gains`` [-], ``offsets_deg`` [deg],
    ``lag_s`` [s] and ``mu`` [-], shape (N,) each (N the robot's limbs), and ``com_offset``
    [m], shape (2,)."""

    gains: tuple[float, ...]
    offsets_deg: tuple[float, ...]
    lag_s: tuple[float, ...]
    mu: tuple[float, ...]
    com_offset: tuple[float, float]


class SimulatedPlant:
    """The simulated robot behind a Pixy2-like camera; implements :class:`Plant`.

    Each command runs as the authors' firmware runs it (:mod:`tripedal.command`):
    ``cycles_per_command`` actuation cycles at ``frequency`` [Hz] (the phase restarts at every
    command), then the limbs still at their servo offsets for ``gap_s`` [s] (default
    :data:`~tripedal.command.HOST_GAP_S`, the hardware host's 65 ms from the ready line to the
    next command) while the body coasts to rest, on which the next command starts.
    ``continuous=True`` leaves the gap out: each command starts where the previous one's last
    cycle left the body, moving (the steady gait the gait map is built from). The camera sees
    the marker centroid (the geometric centre, which is ``Rot(xi) com_offset`` from the centre of
    mass) and the lead limb's hinge marker, ``camera_rate`` [Hz] times per second (default 60)
    while the limbs move and as often over the gap, its last frame at the gap's end (the pose
    the next decision uses, as ``tripedal run`` takes its final frames after the ready line);
    the heading is the bearing from the centroid to that marker. ``frame_origin`` [m], shape (2,):
    the world position of pixel (0, 0); the frame spans 316 x 208 px of ``PIXY_M_PER_PX``;
    leaving it raises PlantError.

    ``robot`` is the nominal robot (default the paper's; any number of limbs N, each command
    then one amplitude per limb); ``wind`` a :class:`WindField` or None;
    ``imperfections`` default :class:`Imperfections` (``Imperfections.none()`` for a perfect
    plant); ``seed`` seeds the robot's imperfections, the turbulence and the camera noise with
    independent streams (the same seed gives the same robot under every controller and wind);
    ``start_pose`` (x [m], y [m], xi [rad]) of the geometric centre; ``options`` the solver's.
    ``surface``: friction by position (a :class:`~tripedal.Surface`, None: the robot's own mu,
    which must then be the default); the drawn per-limb friction spread becomes the feet's
    ``material`` factor on it.
    """

    def __init__(
        self,
        robot: Optional[Robot] = None,
        wind: Optional[WindField] = None,
        imperfections: Optional[Imperfections] = None,
        seed: int = 0,
        *,
        cycles_per_command: int = 1,
        frequency: float = 1.0,
        camera_rate: float = 60.0,
        start_pose: Sequence[float] = (0.0, 0.0, 0.0),
        frame_origin: Sequence[float] = (-0.25, -0.20),
        options: Optional[SolverOptions] = None,
        surface: Optional[Surface] = None,
        continuous: bool = False,
        gap_s: Optional[float] = None,
    ) -> None:
        self.robot_nominal = Robot() if robot is None else check.instance("robot", robot, Robot, "a tripedal.Robot or None")
        if surface is not None:
            check_robot_on(self.robot_nominal, surface)
        self.imperfections = (
            Imperfections()
            if imperfections is None
            else check.instance("imperfections", imperfections, Imperfections, "a tripedal.Imperfections or None")
        )
        # limb numbers within this robot's limbs
        check_stuck_limbs("imperfections.stuck_limbs", self.imperfections.stuck_limbs, len(self.robot_nominal.mu_per_limb))
        if wind is not None:
            check.instance("wind", wind, WindField, "a tripedal.WindField or None")
        if options is not None:
            check.instance("options", options, SolverOptions, "a tripedal.SolverOptions or None")
        self.cycles_per_command = check.integer("cycles_per_command", cycles_per_command, minimum=1, maximum=1_000_000)
        self.frequency = check.positive("frequency", frequency, "Hz")
        self.command_period = self.cycles_per_command / self.frequency
        if not isinstance(continuous, (bool, np.bool_)):
            raise InvalidParameterError.of("continuous", continuous, "True or False")
        self.continuous = bool(continuous)
        if gap_s is None:
            gap_s = 0.0 if self.continuous else HOST_GAP_S
        #: The gap after each command's cycles [s] (0 for the continuous plant).
        self.gap_s = check.gap("gap_s", gap_s)
        if self.continuous and self.gap_s > 0.0:
            raise InvalidParameterError.of("gap_s", gap_s, "0 or None with continuous=True (commands run back to back)")
        rate = check.positive("camera_rate", camera_rate, "Hz")
        # Each frame is an output row of the simulation and a sample kept by the controller.
        check.size_budget("camera_rate", check.product(rate, self.command_period + self.gap_s), budget=1e6, what="frames per command")
        self._n_frames = round(rate * self.command_period)
        self._n_gap_frames = max(1, round(rate * self.gap_s)) if self.gap_s > 0.0 else 0
        if self._n_frames < 1:
            raise InvalidParameterError.of(
                "camera_rate", camera_rate, f"a finite rate > 0 [Hz] with at least one frame per command ({self.command_period} s)"
            )
        self.camera_rate = rate
        x0, y0, xi0 = check.triple("start_pose", start_pose, what="x [m], y [m], xi [rad]")
        self.frame_origin = np.array(check.pair("frame_origin", frame_origin, "m"))
        self.options = options
        self.seed = check.integer("seed", seed, minimum=0)
        robot_rng, wind_rng, camera_rng = (np.random.default_rng(s) for s in np.random.SeedSequence(self.seed).spawn(3))
        self.drawn = self._draw(robot_rng)
        if surface is None:
            self.robot = self.robot_nominal.replace(mu=self.drawn.mu, com_offset=self.drawn.com_offset)
        else:
            self.robot = self.robot_nominal.replace(com_offset=self.drawn.com_offset)
            spread = np.asarray(self.drawn.mu) / np.asarray(self.robot_nominal.mu_per_limb)
            # A surface's factors of 1 (its default) stand for 1 on every limb, whatever their count.
            material = np.asarray(surface.material) if len(surface.material) == self.n_limbs else np.ones(self.n_limbs)
            surface = surface.with_material(material * spread)
        self.surface = surface
        self.wind_field = wind
        self._wind = wind.process(wind_rng) if wind is not None else None
        self._camera_rng = camera_rng
        cx, cy = self._com_from_centre(x0, y0, xi0)
        self._state = np.array([cx, cy, 0.0, 0.0, xi0, 0.0])
        self._t = 0.0
        self._queue: list[tuple[float, ...]] = [(0.0,) * self.n_limbs] * self.imperfections.command_latency
        self._truth_t: list[np.ndarray] = [np.zeros(1)]
        self._truth_state: list[np.ndarray] = [self._state.reshape(1, 6).copy()]
        self.executed: list[tuple[float, ...]] = []

    @property
    def n_limbs(self) -> int:
        """The robot's number of limbs N: each command has N amplitudes."""
        return int(self.robot_nominal.n_limbs)

    def _draw(self, rng: np.random.Generator) -> DrawnImperfections:
        imp = self.imperfections
        n = self.n_limbs
        # One stream in a fixed order, N values per per-limb draw: three limbs draw what they always did.
        z_gain, z_off, z_lag, z_mu = (rng.standard_normal(n) for _ in range(4))
        z_com = rng.standard_normal(2)
        mu0 = np.asarray(self.robot_nominal.mu_per_limb)
        mu = np.maximum(mu0 * (1.0 + imp.mu_spread * z_mu), 0.05 * mu0)
        lag = np.maximum(imp.servo_lag_s * (1.0 + 0.3 * z_lag), 0.0)
        com = np.asarray(self.robot_nominal.com_offset) + imp.com_offset_sd_m * z_com
        return DrawnImperfections(
            gains=check.per_limb("gains", 1.0 + imp.amplitude_gain_sd * z_gain, n),
            offsets_deg=check.per_limb("offsets_deg", imp.amplitude_offset_sd_deg * z_off, n, "deg"),
            lag_s=check.per_limb("lag_s", lag, n, "s"),
            mu=check.per_limb("mu", mu, n),
            com_offset=(float(com[0]), float(com[1])),
        )

    def _com_from_centre(self, x: float, y: float, xi: float) -> tuple[float, float]:
        ox, oy = self.robot.com_offset
        c, s = math.cos(xi), math.sin(xi)
        return x + c * ox - s * oy, y + s * ox + c * oy

    def gait(self, amplitudes_deg: Sequence[float]) -> Gait:
        """The gait the servos actually run for commanded ``amplitudes_deg`` [deg], shape (N,)
        (a stuck limb holds its angle)."""
        return self._gait(self._commanded(amplitudes_deg))

    def _commanded(self, amplitudes_deg: Sequence[float]) -> tuple[float, ...]:
        """``amplitudes_deg`` checked: one finite amplitude [deg] per limb of the robot."""
        return check.per_limb("amplitudes_deg", amplitudes_deg, self.n_limbs, "deg")

    def _gait(self, commanded: tuple[float, ...]) -> Gait:
        # commanded: one amplitude per limb [deg], already checked
        w = 2.0 * math.pi * self.frequency
        d = self.drawn
        amps = tuple(float(a) * g / math.sqrt(1.0 + (w * tau) ** 2) for a, g, tau in zip(commanded, d.gains, d.lag_s))
        phases = tuple(-math.degrees(math.atan(w * tau)) for tau in d.lag_s)
        gait = Gait(amplitudes_deg=amps, frequency=self.frequency, phases_deg=phases, offsets_deg=d.offsets_deg)
        return stuck_gait(gait, self.imperfections.stuck_limbs)

    def _camera(self, t: np.ndarray, states: np.ndarray) -> list[CameraSample]:
        imp = self.imperfections
        xi = states[:, 4]
        ox, oy = self.robot.com_offset
        c, s = np.cos(xi), np.sin(xi)
        centre = states[:, 0:2] - np.column_stack([c * ox - s * oy, s * ox + c * oy])
        lead = centre + self.robot.hinge_radius * np.column_stack([c, s])
        markers = []
        for p in (centre, lead):
            px = (p - self.frame_origin) / PIXY_M_PER_PX + imp.camera_noise_px * self._camera_rng.standard_normal(p.shape)
            if imp.quantise_pixels:
                px = np.floor(px) + 0.5
            outside = (px < 0).any(axis=1) | (px[:, 0] >= PIXY_FRAME_PX[0]) | (px[:, 1] >= PIXY_FRAME_PX[1])
            if outside.any():
                k = int(np.argmax(outside))
                raise PlantError(f"the robot left the camera's view at t = {t[k]:.3f} s (at x = {p[k, 0]:.3f} m, y = {p[k, 1]:.3f} m)")
            markers.append(px * PIXY_M_PER_PX + self.frame_origin)
        mc, ml = markers
        heading = np.arctan2(ml[:, 1] - mc[:, 1], ml[:, 0] - mc[:, 0])
        # Unwrap against the true heading so xi stays continuous over many turns.
        heading = heading + 2 * np.pi * np.round((xi - heading) / (2 * np.pi))
        return [CameraSample(float(tk), float(x), float(y), float(h)) for tk, (x, y), h in zip(t, mc, heading)]

    def observe(self) -> CameraSample:
        return self._camera(np.array([self._t]), self._state.reshape(1, 6))[0]

    def frame_times(self) -> np.ndarray:
        """The camera's frame times within one command [s] from its start, shape (n,): evenly
        over the cycles, then over the gap; the last at the command's end, gap included."""
        T, gap = self.command_period, self.gap_s
        moving = np.arange(1, self._n_frames + 1) * (T / self._n_frames)
        return np.concatenate([moving, T + np.arange(1, self._n_gap_frames + 1) * (gap / max(self._n_gap_frames, 1))])

    def simulate_command(
        self,
        amplitudes_deg: Sequence[float],
        state0: np.ndarray,
        t_eval: Any = None,
        *,
        duration: Optional[float] = None,
        gap_s: Optional[float] = None,
        wind: Optional[Wind] = None,
    ) -> CommandRun:
        """One command of this robot (its servos' :meth:`gait` for ``amplitudes_deg`` [deg],
        shape (N,)) from ``state0`` (6,), for ``duration`` [s] (default the command period),
        then the limbs still for ``gap_s`` [s] (default the plant's); outputs at ``t_eval`` [s]
        from the command's start. :meth:`execute` runs every command through it, and so does the
        virtual robot (:class:`tripedal.hardware.emulator.SimulatorPhysics`)."""
        # one command: a batch's forms (rows of states, a list of winds) are refused, not run and dropped
        state = np.array(check.vector("state0", state0, 6, what="x, y, vx, vy, xi, omega [SI]"))
        if wind is not None:
            check.instance("wind", wind, Wind, "a tripedal.Wind or None")
        return self._simulate_command(self._commanded(amplitudes_deg), state, t_eval, duration, gap_s, wind)

    def _simulate_command(
        self,
        commanded: tuple[float, ...],
        state: np.ndarray,
        t_eval: Any,
        duration: Optional[float],
        gap_s: Optional[float],
        wind: Optional[Wind],
    ) -> CommandRun:
        # simulate_command's body, for arguments already checked (or built by the plant itself)
        return simulate_commands(
            self.robot,
            self._gait(commanded),
            self.command_period if duration is None else duration,
            self.gap_s if gap_s is None else gap_s,
            t_eval=t_eval,
            state0=state,
            wind=wind,
            options=self.options,
            surface=self.surface,
        )[0]

    def execute(self, amplitudes_deg: Sequence[float]) -> list[CameraSample]:
        """Runs one command (its cycles and the gap after them). With a command latency the
        amplitudes run that many commands later, and the queued older command runs now (zeros
        at first: the robot idles)."""
        commanded = self._commanded(amplitudes_deg)
        self._queue.append(commanded)
        running = self._queue.pop(0)
        t_local = self.frame_times()
        span = self.command_period + self.gap_s
        wind = self._wind.wind(self._t, span) if self._wind is not None else None
        run = self._simulate_command(running, self._state, t_local, None, None, wind)
        if not run.success:
            raise PlantError(f"simulation of the command at t = {self._t:.3f} s failed (status {run.status}): {run.message}")
        self.executed.append(running)
        t_global = self._t + run.t
        self._truth_t.append(t_global)
        self._truth_state.append(run.state)
        self._state = run.end.copy()
        self._t += span
        return self._camera(t_global, run.state)

    @property
    def truth(self) -> tuple[np.ndarray, np.ndarray]:
        """The simulated truth: times [s], shape (n,), and states, shape (n, 6) (centre of mass)."""
        return np.concatenate(self._truth_t), np.vstack(self._truth_state)

    def close(self) -> None:
        """Nothing to release."""
