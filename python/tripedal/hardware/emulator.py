"""The emulated robot (the virtual robot): two pseudo-terminals that speak the authors' motor-board and camera-board
protocols byte for byte, backed by the simulator.

Open the two slave paths with any serial program (or ``tripedal run``) as if they were the two
Arduinos. Opening a port resets that board, as the Arduino's DTR auto-reset does: a pty carries
no DTR line, so the board watches for the slave being opened (the master stops reporting
``POLLHUP``). After ``boot_delay`` the motor board prints ``0`` and the camera board
``calibration is N``. Each 3-byte command runs ``cycles_per_command`` cycles in the simulator
(from the pose where the previous command left the robot) and ends with ``0``; each byte ``0``
to the camera board answers with the markers of the current frame (signature, x, y per block,
integers, pixel noise, occasional missing and extra blocks). ``speed`` runs everything that many
times faster than real time. Faults (:class:`VirtualFaults`) can be injected for tests. The
boards keep time on an injected clock (:class:`tripedal.hardware.Clock`, wall clock by default)
and sleep in ``poll`` until their next event or a byte arrives.

POSIX only (``pty``).
"""

from __future__ import annotations

import math
import os
import select
import threading
from dataclasses import dataclass, field
from typing import Callable, Optional

import numpy as np

from .. import _validation as check
from ..exceptions import InvalidParameterError
from ..pixy import CALIBRATION_PX, FRAME_PX, METRES_PER_PX, Y_FLIP_PX
from .clock import Clock, WallClock
from .emulator_physics import Physics, SimulatorPhysics

__all__ = ["Physics", "SimulatorPhysics", "VirtualFaults", "VirtualRobot", "VirtualRobotSettings"]


@dataclass(frozen=True)
class VirtualFaults:
    """Faults to inject; commands are counted from 1 since the virtual robot started.

    ``motor_silent`` / ``camera_silent``: that board never prints its boot line nor answers.
    ``ready_lost_at``: command after which the motor board hangs (no ready line, ever).
    ``reboot_at``: command during which the motor board resets and prints its
    boot line again (a tenth into it). ``vanish_at``: command halfway through which the ``vanish_port`` ("motor" or
    "camera") disappears, as if unplugged. ``duplicate_ready_at``: command whose ready line the
    motor board prints twice, the second ``duplicate_delay`` [s, robot time] (0.15) after the
    first. ``early_ready_at``: command during which the motor board prints a stray ready line at
    ``early_ready_fraction`` (0.98) of its duration, then its real one at the end (what a duplicate
    of the previous ready line delayed into the command looks like to the host). ``echo``: the
    motor board sends every byte it receives straight back (so the command bytes and its ready
    line share a line), as echoing firmware or a terminal's local echo do.
    Per camera frame: ``empty_rate`` (no blocks at all),
    ``garbage_rate`` (stray text, a lone ``\\r``, a partial line mixed in), ``jump_rate`` (one
    marker displaced by 15-40 px), probabilities in [0, 1].
    """

    motor_silent: bool = False
    camera_silent: bool = False
    ready_lost_at: Optional[int] = None
    reboot_at: Optional[int] = None
    vanish_at: Optional[int] = None
    vanish_port: str = "motor"
    duplicate_ready_at: Optional[int] = None
    duplicate_delay: float = 0.15
    early_ready_at: Optional[int] = None
    early_ready_fraction: float = 0.98
    echo: bool = False
    empty_rate: float = 0.0
    garbage_rate: float = 0.0
    jump_rate: float = 0.0

    def __post_init__(self) -> None:
        for name in ("motor_silent", "camera_silent", "echo"):
            check.flag(f"VirtualFaults.{name}", getattr(self, name))
        check.choice("VirtualFaults.vanish_port", self.vanish_port, ("motor", "camera"))
        for name in ("empty_rate", "garbage_rate", "jump_rate"):
            check.in_range(f"VirtualFaults.{name}", getattr(self, name), 0.0, 1.0, "a probability")
        check.non_negative("VirtualFaults.duplicate_delay", self.duplicate_delay, "s")
        if not (check.real("VirtualFaults.early_ready_fraction", self.early_ready_fraction) >= 0 and self.early_ready_fraction < 1):
            raise InvalidParameterError.of("VirtualFaults.early_ready_fraction", self.early_ready_fraction, "a fraction in [0, 1)")
        for name in ("ready_lost_at", "reboot_at", "vanish_at", "duplicate_ready_at", "early_ready_at"):
            value = getattr(self, name)
            if value is not None:
                check.integer(f"VirtualFaults.{name}", value, minimum=1, unit="a command number, or None")


@dataclass(frozen=True)
class VirtualRobotSettings:
    """The virtual set-up. ``speed``: times faster than real time (default 1). ``start``: initial
    pose x [m], y [m], xi [rad] in the camera's flipped, scaled frame (default (0.30, 0.20, 0),
    inside the 0.98 m x 0.64 m view). ``boot_delay`` [s] (0.5): from open to boot line.
    ``cycles_per_command`` (2) at ``frequency`` [Hz] (1). ``noise_px`` [px] (0.5): standard
    deviation of each marker coordinate before rounding to whole pixels. ``missing_rate`` (0.02):
    chance each marker is not seen in a frame; ``extra_rate`` (0.02): chance a frame has one or
    two spurious small blocks. ``calibration_px`` (263): what the camera prints at boot.
    ``metres_per_px``, ``y_flip_px``: the camera geometry (as :class:`tripedal.hardware.HardwareSettings`).
    ``hinge_radius`` [m] (0.05): the markers sit over the hinges. ``seed``: seeds the pixel noise and the
    robot's drawn imperfections (None: random).
    """

    speed: float = 1.0
    start: tuple[float, float, float] = (0.30, 0.20, 0.0)
    boot_delay: float = 0.5
    cycles_per_command: int = 2
    frequency: float = 1.0
    noise_px: float = 0.5
    missing_rate: float = 0.02
    extra_rate: float = 0.02
    calibration_px: int = CALIBRATION_PX
    metres_per_px: float = METRES_PER_PX
    y_flip_px: float = Y_FLIP_PX
    hinge_radius: float = 0.05
    seed: Optional[int] = None
    faults: VirtualFaults = field(default_factory=VirtualFaults)

    def __post_init__(self) -> None:
        def name(key: str) -> str:
            return f"VirtualRobotSettings.{key}"

        for key in ("speed", "frequency", "metres_per_px", "hinge_radius"):
            check.positive(name(key), getattr(self, key))
        check.non_negative(name("boot_delay"), self.boot_delay, "s")
        check.non_negative(name("noise_px"), self.noise_px, "px")
        for key in ("missing_rate", "extra_rate"):
            check.in_range(name(key), getattr(self, key), 0.0, 1.0, "a probability")
        check.integer(name("cycles_per_command"), self.cycles_per_command, minimum=1)
        check.integer(name("calibration_px"), self.calibration_px, minimum=1)
        check.finite(name("y_flip_px"), self.y_flip_px, "px")
        check.triple(name("start"), self.start, what="x [m], y [m], xi [rad]")
        if self.seed is not None:
            check.integer(name("seed"), self.seed, minimum=0)
        check.instance(name("faults"), self.faults, VirtualFaults, "a tripedal.hardware.emulator.VirtualFaults")

    @property
    def command_duration(self) -> float:
        """One command [s, robot time]."""
        return self.cycles_per_command / self.frequency


def _open_pty() -> tuple[int, str]:
    """A pty master fd and its slave's path; the slave is raw and closed so that the master
    reports POLLHUP until a client opens the slave."""
    import pty  # POSIX only: imported where used, so that importing this module works anywhere
    import tty

    master, slave = pty.openpty()
    path = os.ttyname(slave)
    tty.setraw(slave)
    os.close(slave)
    return master, path


#: Longest a board sleeps in ``poll`` [s, wall time: the OS's poll timeout] before it looks at
#: its stop flag again; a byte, the host opening or closing the port, or a due event wake it sooner.
_IDLE = 0.05
#: How often a board looks for the host opening its port while nobody has it open [s]: a pty
#: without a client reports POLLHUP at once, so ``poll`` cannot wait for the opening.
_UNOPENED_POLL = 0.005


class _Port:
    """One emulated board's end of a pty."""

    def __init__(self, clock: Clock) -> None:
        self.clock = clock
        self.fd, self.path = _open_pty()
        self.connected = False
        self.gone = False
        self._poll = select.poll()
        self._poll.register(self.fd, select.POLLIN | select.POLLHUP)

    def check(self, timeout: float) -> tuple[bool, bytes]:
        """(connected now, bytes received), waiting up to ``timeout`` [s] for a byte."""
        if self.gone:
            self.clock.sleep(timeout)
            return False, b""
        events = dict(self._poll.poll(max(0, math.ceil(1e3 * timeout)))).get(self.fd, 0)  # wakes at once on data or hang-up
        if events & select.POLLHUP:
            self.clock.sleep(min(timeout, _UNOPENED_POLL))  # POLLHUP stays set while nobody has the port open
            return False, b""
        data = b""
        if events & select.POLLIN:
            try:
                data = os.read(self.fd, 4096)
            except OSError:
                return False, b""
        return True, data

    def write(self, data: bytes) -> None:
        if self.connected and not self.gone:
            try:
                os.write(self.fd, data)
            except OSError:
                pass  # the client closed the port meanwhile; a real board's output is lost too

    def vanish(self) -> None:
        if not self.gone:
            self.gone = True
            os.close(self.fd)


class VirtualRobot:
    """Both virtual boards, served by background threads (:meth:`start`, or
    :meth:`serve_forever` to block until Ctrl-C). ``motor_port`` and ``camera_port`` are the slave paths.

    ``commands`` lists the amplitudes received, ``frames`` counts frames served, ``boots``
    counts motor-board boots, ``overruns`` the bytes the host sent while a command ran (a host
    that waits for each ready line sends none), ``started_at`` and ``ready_at`` the clock times
    [s] at which the motor board started each command and printed the ready line that ended it,
    in order (duplicates not included; a command still running or cut short by a reset has no
    ``ready_at``); :meth:`pose` is the true pose (x [m], y [m], xi [rad]). ``clock`` keeps the
    boards' time (wall clock by default).
    """

    def __init__(
        self, settings: VirtualRobotSettings = VirtualRobotSettings(), physics: Optional[Physics] = None, clock: Optional[Clock] = None
    ) -> None:
        if os.name != "posix":
            raise OSError(f"the virtual robot needs POSIX pseudo-terminals (Linux, macOS); this platform ({os.name}) has none")
        self.settings = check.instance("settings", settings, VirtualRobotSettings, "a tripedal.hardware.emulator.VirtualRobotSettings")
        if physics is not None:
            check.protocol("physics", physics, ("command", "centre", "state_at_centre"), "a Physics (command, centre, state_at_centre) or None")
        if clock is not None:
            check.protocol("clock", clock, ("now", "sleep"), "a clock (now() [s], sleep(seconds)) or None")
        self.clock: Clock = clock if clock is not None else WallClock()
        self._rng = np.random.default_rng(settings.seed)
        self.physics: Physics = (
            physics if physics is not None else SimulatorPhysics(seed=int(self._rng.integers(2**31)), frequency=settings.frequency)
        )
        self._motor = _Port(self.clock)
        self._camera = _Port(self.clock)
        self.motor_port = self._motor.path
        self.camera_port = self._camera.path
        self.commands: list[tuple[int, int, int]] = []
        self.frames = 0
        self.boots = 0
        self.overruns = 0
        self.started_at: list[float] = []
        self.ready_at: list[float] = []
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._threads: list[threading.Thread] = []
        self._camera_vanish = threading.Event()
        self._table_t = np.array([0.0])
        self._table_s = self.physics.state_at_centre(*settings.start).reshape(1, 6)
        self._table_start = self.clock.now()  # clock time at which the table's t = 0
        self._motor_boot_at: Optional[float] = None
        self._camera_boot_at: Optional[float] = None
        self._motor_booted = False
        self._camera_booted = False
        self._motor_rx = bytearray()
        self._busy_until: Optional[float] = None
        self._hung = False
        self._fault_at: Optional[tuple[float, str]] = None
        self._duplicate_at: Optional[float] = None
        self._early_at: Optional[float] = None
        #: Exception that stopped the serving thread, if any.
        self.error: Optional[BaseException] = None

    # -- state --

    def _state_at(self, wall: float) -> np.ndarray:
        tau = (wall - self._table_start) * self.settings.speed
        t, s = self._table_t, self._table_s
        if tau >= t[-1]:
            last: np.ndarray = s[-1].copy()
            return last
        return np.array([np.interp(tau, t, s[:, c]) for c in range(6)])

    def pose(self) -> tuple[float, float, float]:
        """The true pose now: geometric centre x, y [m] (what the markers show) and xi [rad]."""
        with self._lock:
            s = self._state_at(self.clock.now())
        return (*self.physics.centre(s), float(s[4]))

    # -- motor board --

    def _reset_motor(self, now: float, stop_motion: bool = True) -> None:
        """Power-on or DTR reset: motion stops where it is (the body coasts), buffer lost."""
        state = self._state_at(now)
        if stop_motion and self._busy_until is not None:  # limbs stop (their snap back to centre is not modelled)
            t, s = self.physics.command(state, (0, 0, 0), 0.1)
            with self._lock:
                self._table_t, self._table_s, self._table_start = t, s, now
        self._busy_until = None
        self._hung = False
        self._fault_at = None
        self._duplicate_at = None
        self._early_at = None
        self._motor_rx.clear()
        self._motor_booted = False
        self._motor_boot_at = None if self.settings.faults.motor_silent else now + self.settings.boot_delay / self.settings.speed

    def _start_command(self, data: bytes, now: float) -> None:
        amplitudes = (data[0] - 60, data[1] - 60, data[2] - 60)
        self.commands.append(amplitudes)
        k = len(self.commands)
        s = self.settings
        duration = s.command_duration
        if data[0] == 0:  # the firmware's "do not move"
            amplitudes = (0, 0, 0)
        f = s.faults
        # a reboot a tenth into the command stops the limbs there: simulate only that part, which
        # also keeps the (fast) reset on time when the full simulation would lag real time
        moving = 0.1 * duration if f.reboot_at == k else duration
        state = self._state_at(now)  # velocities carried: the body may still be coasting
        t, table = self.physics.command(state, amplitudes, moving)
        with self._lock:
            self._table_t, self._table_s, self._table_start = t, table, now
        self._busy_until = now + duration / s.speed
        if f.early_ready_at == k:
            self._early_at = now + f.early_ready_fraction * duration / s.speed
        if f.ready_lost_at == k:
            self._hung = True
        if f.reboot_at == k:
            self._fault_at = (now + moving / s.speed, "reboot")
        elif f.vanish_at == k:
            self._fault_at = (now + 0.5 * duration / s.speed, "vanish")

    def _motor_timeout(self, now: float) -> float:
        """Seconds [s] until the motor board's next own event, at most ``_IDLE``."""
        due = [
            self._motor_boot_at,
            None if self._hung else self._busy_until,
            self._fault_at[0] if self._fault_at else None,
            self._duplicate_at,
            self._early_at,
        ]
        return min([_IDLE, *(max(0.0, t - now) for t in due if t is not None)])

    def _serve_motor(self, now: float) -> None:
        port = self._motor
        connected, data = port.check(self._motor_timeout(now))
        now = self.clock.now()
        if connected and not port.connected:
            port.connected = True
            self._reset_motor(now)
        port.connected = connected
        if not connected:
            return
        if self._fault_at is not None and now >= self._fault_at[0]:
            kind = self._fault_at[1]
            self._fault_at = None
            if kind == "reboot":
                self._reset_motor(now, stop_motion=False)  # the table already stops there
            elif self.settings.faults.vanish_port == "motor":
                port.vanish()
                return
            else:
                self._camera_vanish.set()  # the camera thread owns its fd
        if self._motor_boot_at is not None and now >= self._motor_boot_at:
            self._motor_boot_at = None
            self._motor_booted = True
            self.boots += 1
            port.write(b"0\r\n")
        if not self._motor_booted:
            return  # the bootloader drops what arrives while it runs
        if self.settings.faults.echo and data:
            port.write(data)
        if self._duplicate_at is not None and now >= self._duplicate_at:
            self._duplicate_at = None
            port.write(b"0\r\n")
        if self._early_at is not None and now >= self._early_at:
            self._early_at = None
            port.write(b"0\r\n")
        if self._busy_until is not None:
            self.overruns += len(data)
        self._motor_rx.extend(data)
        if self._busy_until is not None:
            if now < self._busy_until or self._hung:
                return
            self._busy_until = None
            port.write(b"0\r\n")
            self.ready_at.append(now)
            if self.settings.faults.duplicate_ready_at == len(self.commands):
                self._duplicate_at = now + self.settings.faults.duplicate_delay / self.settings.speed
        if len(self._motor_rx) >= 3:
            command = bytes(self._motor_rx[:3])
            del self._motor_rx[:3]
            self.started_at.append(now)
            self._start_command(command, now)

    # -- camera board --

    def _frame_lines(self, now: float) -> bytes:
        s = self.settings
        f = s.faults
        rng = self._rng
        with self._lock:
            state = self._state_at(now)
        (x, y), xi = self.physics.centre(state), float(state[4])
        if rng.random() < f.empty_rate:
            blocks: list[tuple[int, float, float]] = []
        else:
            blocks = []
            for k in range(3):
                if rng.random() < s.missing_rate:
                    continue
                angle = xi + 2.0 * math.pi * k / 3.0
                mx = x + s.hinge_radius * math.cos(angle)
                my = y + s.hinge_radius * math.sin(angle)
                blocks.append((2 if k == 0 else 1, mx / s.metres_per_px, s.y_flip_px - my / s.metres_per_px))
            if blocks and rng.random() < f.jump_rate:
                i = int(rng.integers(len(blocks)))
                r, a = rng.uniform(15.0, 40.0), rng.uniform(0.0, 2.0 * math.pi)
                sig, bx, by = blocks[i]
                blocks[i] = (sig, bx + r * math.cos(a), by + r * math.sin(a))
            if rng.random() < s.extra_rate:
                for _ in range(int(rng.integers(1, 3))):
                    blocks.append((int(rng.integers(1, 4)), rng.uniform(0, FRAME_PX[0] - 1), rng.uniform(0, FRAME_PX[1] - 1)))
        rng.shuffle(blocks)
        lines: list[bytes] = []
        for sig, bx, by in blocks:
            px = round(bx + rng.normal(0.0, s.noise_px))
            py = round(by + rng.normal(0.0, s.noise_px))
            if 0 <= px < FRAME_PX[0] and 0 <= py < FRAME_PX[1]:  # outside the sensor: not seen
                lines += [b"%d\r\n" % sig, b"%d\r\n" % px, b"%d\r\n" % py]
        if rng.random() < f.garbage_rate:
            junk = [b"Error: no blocks\r\n", b"\r\n", b"1x7\r\n", b"\r\r\n"]
            lines.insert(int(rng.integers(len(lines) + 1)), junk[int(rng.integers(len(junk)))])
            if rng.random() < 0.5:
                lines.append(b"14")  # a partial line: the rest never comes
        return b"".join(lines)

    def _serve_camera(self, now: float) -> None:
        port = self._camera
        if self._camera_vanish.is_set():
            port.vanish()
        timeout = _IDLE if self._camera_boot_at is None else min(_IDLE, max(0.0, self._camera_boot_at - now))
        connected, data = port.check(timeout)
        now = self.clock.now()
        if connected and not port.connected:
            self._camera_booted = False
            self._camera_boot_at = None if self.settings.faults.camera_silent else now + self.settings.boot_delay / self.settings.speed
        port.connected = connected
        if not connected:
            return
        if self._camera_boot_at is not None and now >= self._camera_boot_at:
            self._camera_boot_at = None
            self._camera_booted = True
            port.write(b"calibration is %d\r\n" % self.settings.calibration_px)
        if not self._camera_booted:
            return
        for _ in range(data.count(b"0")):
            self.frames += 1
            port.write(self._frame_lines(now))

    # -- serving --

    def _loop(self, serve: Callable[[float], None]) -> None:
        try:
            while not self._stop.is_set():
                serve(self.clock.now())
        except BaseException as e:  # kept for the owner; the other board stops too
            self.error = e
            self._stop.set()

    def start(self) -> VirtualRobot:
        """Serves both boards in daemon threads (one per board, so that the motor board's
        simulation never delays a camera frame); returns self."""
        if self._threads:
            raise RuntimeError("the virtual robot is already running")
        self._threads = [
            threading.Thread(target=self._loop, args=(serve,), name=f"virtual-{name}-board", daemon=True)
            for name, serve in (("motor", self._serve_motor), ("camera", self._serve_camera))
        ]
        for thread in self._threads:
            thread.start()
        return self

    def serve_forever(self) -> None:
        """Serves until :meth:`stop` or KeyboardInterrupt; then removes both ports. Re-raises
        an error that stopped a board."""
        self.start()
        try:
            while not self._stop.wait(0.2):
                pass
        finally:
            self.stop()
        if self.error is not None:
            raise self.error

    def stop(self) -> None:
        """Stops serving and removes both ports (idempotent)."""
        self._stop.set()
        for thread in self._threads:
            thread.join(timeout=5.0)
        self._threads = []
        self._motor.vanish()
        self._camera.vanish()

    def __enter__(self) -> VirtualRobot:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()
