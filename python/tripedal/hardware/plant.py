"""The real robot as a :class:`tripedal.plant.Plant`: both boards, the pose estimator and the
run log, driven from one thread that blocks until either board has something to say."""

from __future__ import annotations

import logging
import math
import threading
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, Callable, Optional

from .. import _validation as check
from ..exceptions import HardwareError, InvalidParameterError, NoValidPose, ReadyTimeout
from ..plant import CameraSample
from .camera import CameraBoard, Frame
from .clock import Clock, Deadline, WallClock
from .motor import MotorBoard, is_ready_line, quantise_amplitudes
from .pose import estimate_pose
from .runlog import RunLog
from .settings import HardwareSettings
from .transport import Line, LineCounters, LineReader, wait_for_input

__all__ = ["HardwarePlant", "HardwareStats"]

logger = logging.getLogger("tripedal.hardware")
_motor_log = logging.getLogger("tripedal.hardware.motor")
_camera_log = logging.getLogger("tripedal.hardware.camera")


@dataclass
class HardwareStats:
    """Counters of a :class:`HardwarePlant`: ``commands`` sent, ``completed`` (ran in full),
    ``frames`` received, ``rejected`` frames (no valid pose), ``capped`` frames (more blocks
    than ``max_blocks``), ``motor_reboots`` and ``camera_reboots`` seen mid-run,
    ``stray_ready`` ready lines that ended no command, and the two ports' :class:`LineCounters`."""

    commands: int = 0
    completed: int = 0
    frames: int = 0
    rejected: int = 0
    capped: int = 0
    motor_reboots: int = 0
    camera_reboots: int = 0
    stray_ready: int = 0
    motor_lines: LineCounters = field(default_factory=LineCounters)
    camera_lines: LineCounters = field(default_factory=LineCounters)


class HardwarePlant:
    """The real robot as a :class:`tripedal.plant.Plant`: commands go to the motor board, poses
    come from the camera board's markers.

    Opens both ports (which resets both boards and locks the ports), then creates ``log`` if it
    was deferred, and waits for both boot lines. ``execute`` sends one command, asks the camera
    for a frame every ``sample_interval`` while the limbs move, and returns once the command is
    settled, with the valid samples, the last one taken afterwards. The host never sends while
    the board runs a command: a ready line sooner than the command's duration less
    ``ready_tolerance`` ended nothing (logged as such), and the host waits for the real one
    until the duration plus ``ready_margin``; if none comes, the early line was the boot line
    of a board that rebooted mid-command (logged, counted, the run carries on: the board is
    ready again). A ready line within the tolerance of the duration settles the command only
    once a working board must have printed its own (duration plus ``ready_tolerance`` plus
    ``link_latency``): a duplicate of an earlier line arriving just before the real one then
    cannot start the next command early, and of two lines in that window the last ends it.
    Every command gets an ``outcome`` row: sent, acknowledged, completed. Faults raise
    :class:`HardwareError` subclasses; everything measured up to then is in the log.
    ``on_event`` gets every event message (for printing progress); ``clock`` times every wait.
    """

    def __init__(
        self,
        motor_port: str,
        camera_port: str,
        settings: Optional[HardwareSettings] = None,
        log: Optional[RunLog] = None,
        on_event: Optional[Callable[[str], None]] = None,
        clock: Optional[Clock] = None,
    ) -> None:
        # Every argument is checked before a port is opened (opening resets a board).
        for name, port in (("motor_port", motor_port), ("camera_port", camera_port)):
            if not isinstance(port, str) or not port:
                raise InvalidParameterError.of(name, port, "a port name (a device path such as /dev/ttyACM0, or a pyserial URL)")
        if settings is not None:
            check.instance("settings", settings, HardwareSettings, "a tripedal.HardwareSettings or None")
        if log is not None:
            check.instance("log", log, RunLog, "a tripedal.hardware.RunLog or None")
        check.callback("on_event", on_event, "a function of the event's message")
        if clock is not None:
            check.protocol("clock", clock, ("now", "sleep"), "a clock (now() [s], sleep(seconds)) or None")
        self.settings = settings if settings is not None else HardwareSettings()
        settings = self.settings
        self.command_period = settings.command_duration
        self.log = log
        self.on_event = on_event
        self.clock: Clock = clock if clock is not None else WallClock()
        self.stats = HardwareStats()
        self._closed = False
        self._last_xy: Optional[tuple[float, float]] = None
        self._bell = threading.Condition()
        self._t0 = self.clock.now()
        self.motor = MotorBoard(motor_port, settings, self.clock, self._bell)
        try:
            self.camera = CameraBoard(camera_port, settings, self.clock, self._bell)
        except BaseException:
            self.motor.close()
            raise
        self.stats.motor_lines = self.motor.reader.counters
        self.stats.camera_lines = self.camera.reader.counters
        try:
            if log is not None:
                log.open()  # both ports are ours now: no other run can be writing this file
            wait = self.motor.wait_boot()
            self._event(f"motor board on {motor_port} booted ({wait:.2f} s after open)")
            wait = self.camera.wait_boot()
            self._event(f"camera board on {camera_port} booted ({wait:.2f} s after open), calibration is {self.camera.calibration_px} px")
        except BaseException as e:
            self._event(f"error: {e}")
            self.close()
            raise

    def now(self) -> float:
        """Plant time [s]: host-clock time since the ports were opened, times ``speed``."""
        return self._plant_time(self.clock.now())

    def _plant_time(self, t: float) -> float:
        return (t - self._t0) * self.settings.speed

    def _write(self, kind: str, **values: Any) -> None:
        if self.log is not None and self.log.is_open:
            self.log.write(kind, **values)

    def _event(self, message: str, t: Optional[float] = None) -> None:
        logger.info("%s", message)
        self._write("event", t_s=self.now() if t is None else t, message=message)
        if self.on_event is not None:
            self.on_event(message)

    def _frame_to_sample(self, frame: Frame) -> Optional[CameraSample]:
        self.stats.frames += 1
        if self.camera.reboots != self.stats.camera_reboots:
            self.stats.camera_reboots = self.camera.reboots
            self._event(f"camera board on {self.camera.url} printed its boot line again (rebooted); carrying on")
        pose = estimate_pose(frame.blocks, self.settings, self._last_xy)
        note = ""
        if pose.considered < len(frame.blocks):
            note = f"{pose.considered} of {len(frame.blocks)} blocks considered"
            if self._last_xy is None:
                self.stats.capped += 1
                _camera_log.warning("frame at t = %.2f s had %d blocks: only %d searched", frame.t, len(frame.blocks), pose.considered)
        if not pose.valid:
            self.stats.rejected += 1
            self._write(
                "rejected",
                t_s=frame.t,
                command=self.stats.commands,
                blocks=len(frame.blocks),
                residual_m=pose.residual if math.isfinite(pose.residual) else None,
                message=f"{pose.reason}; {note}" if note else pose.reason,
            )
            return None
        self._last_xy = (pose.x, pose.y)
        self._write(
            "sample",
            t_s=frame.t,
            command=self.stats.commands,
            x_m=pose.x,
            y_m=pose.y,
            xi_rad=pose.xi,
            blocks=len(frame.blocks),
            residual_m=pose.residual,
            message=note or None,
        )
        return CameraSample(frame.t, pose.x, pose.y, pose.xi)

    def _frame(self) -> Optional[CameraSample]:
        """Takes one frame (blocking for at most ``frame_timeout``)."""
        self.camera.request(self.now())
        return self._frame_to_sample(self.camera.wait_frame())

    def _valid_sample(self, what: str) -> CameraSample:
        deadline = Deadline(self.clock, self.settings.pose_timeout)
        while True:
            sample = self._frame()
            if sample is not None:
                return sample
            if deadline.expired():
                raise NoValidPose(
                    f"camera board on {self.camera.url}: no frame showed the robot's three markers within {self.settings.pose_timeout:g} s {what} "
                    f"({self.stats.rejected} of {self.stats.frames} frames rejected so far): is the robot in view, are the markers uncovered "
                    "and the lighting unchanged?"
                )

    def observe(self) -> CameraSample:
        """The current pose from the next valid frame (waits up to ``pose_timeout``)."""
        self._check_open()
        return self._valid_sample("while observing")

    def _ready_row(self, line: Line, index: int, completed: bool, message: str) -> None:
        if not completed:
            self.stats.stray_ready += 1
            _motor_log.warning("ready line %s", message)
        self._write("ready", t_s=self._plant_time(line.t), command=index, completed=int(completed), message=message)

    def execute(self, amplitudes_deg: Sequence[float]) -> list[CameraSample]:
        """Runs one command (``amplitudes_deg`` [deg], shape (3,), rounded and clamped as the
        board requires) and returns the valid camera samples taken meanwhile, oldest first; the
        last is taken after the command is settled."""
        self._check_open()
        s = self.settings
        amplitudes = quantise_amplitudes(amplitudes_deg, s.limit_deg)
        if not self.motor.ready:
            raise HardwareError(f"motor board on {self.motor.url} is not ready for a command (a previous command did not end)")
        index = self.stats.commands + 1
        sent_from, sent_at, flushed = self.motor.send(amplitudes)
        self.stats.commands = index
        for stray in flushed:
            if is_ready_line(stray):
                self._ready_row(stray, index - 1, False, f"while the board was idle (a duplicate?); flushed before command {index}")
        a1, a2, a3 = amplitudes
        self._write("command", t_s=self._plant_time(sent_at), command=index, a1_deg=a1, a2_deg=a2, a3_deg=a3, sent=1)
        duration = s.command_wall_duration  # host-clock seconds the board needs
        # no ready line for this command can come sooner (the board's clock may run ready_tolerance fast) ...
        earliest = sent_from + (1.0 - s.ready_tolerance) * duration
        # ... and a working board has printed it by then (its clock may run as much slow, the bytes take link_latency)
        settled = sent_at + (1.0 + s.ready_tolerance) * duration + s.link_latency
        wait_out = Deadline(self.clock, duration + s.ready_margin, sent_at)
        settle_at = min(settled, wait_out.at)
        early: Optional[Line] = None
        ends: list[Line] = []  # ready lines that may have ended the command, oldest first
        outcome: Optional[tuple[int, int, str]] = None  # acknowledged, completed, why
        samples: list[CameraSample] = []
        next_frame = sent_at
        try:
            while outcome is None:
                while (line := self.motor.pop()) is not None:
                    if not is_ready_line(line):
                        self.motor.reader.skip(line)
                    elif line.t < sent_from:  # printed before the command went out
                        self._ready_row(line, index - 1, False, f"while the board was idle (a duplicate?), just before command {index}")
                    elif line.t < earliest:
                        elapsed = line.t - sent_at
                        message = f"early, after {elapsed * s.speed:.3f} s of a {s.command_duration:g} s command: waiting the command out"
                        self._ready_row(line, index, False, message)
                        if early is None:
                            early = line
                    else:
                        ends.append(line)
                if ends and (ends[-1].t >= settled or self.clock.now() >= settle_at):
                    # the last line ends the command: any before it in the window was a stray or a
                    # duplicate (the board prints one per command), and the board is idle by now
                    for extra in ends[:-1]:
                        self._ready_row(
                            extra, index, False, f"after {(extra.t - sent_at) * s.speed:.3f} s, followed by another ready line: a stray or duplicate"
                        )
                    message = f"after {(ends[-1].t - sent_at) * s.speed:.3f} s"
                    self._ready_row(ends[-1], index, True, message)
                    outcome = (1, 1, message if early is None else f"{message}; the early ready line was a stray or duplicate")
                    break
                if wait_out.expired():
                    if early is None:
                        raise ReadyTimeout(
                            f"motor board on {self.motor.url} printed no ready line within {duration + s.ready_margin:.2f} s of command {index} "
                            f"{list(amplitudes)} deg (the command takes {duration:.2f} s): has the board hung, lost servo power, or been reset "
                            "without rebooting?"
                        )
                    elapsed = early.t - sent_at
                    self.stats.motor_reboots += 1
                    fast = (
                        f"; a line this near the end may instead be the ready line of a board whose clock runs more than "
                        f"{100 * s.ready_tolerance:g} % fast: if that repeats, raise ready_tolerance (tripedal run --ready-tolerance)"
                        if early.t >= sent_from + 0.8 * duration
                        else ""
                    )
                    self._event(
                        f"motor board on {self.motor.url} rebooted during command {index}: boot line after {elapsed * s.speed:.2f} s of a "
                        f"{s.command_duration:g} s command and no ready line after it; the command did not run in full; carrying on "
                        f"(check the servo supply: brown-outs reset the Arduino){fast}"
                    )
                    outcome = (1, 0, f"rebooted: boot line after {elapsed * s.speed:.3f} s, no ready line")
                    break
                if self.camera.busy:
                    frame = self.camera.poll_frame()
                    if frame is not None and (sample := self._frame_to_sample(frame)) is not None:
                        samples.append(sample)
                now = self.clock.now()
                # no new frame once a ready line may have ended the command: the one after it comes once settled
                if not self.camera.busy and now >= next_frame and not ends:
                    self.camera.request(self._plant_time(now))
                    next_frame = now + s.sample_interval / s.speed
                wake = min(settle_at if ends else wait_out.at, self.camera.frame_due() if self.camera.busy else next_frame)
                readers: tuple[LineReader, ...] = (self.motor.reader, self.camera.reader) if self.camera.busy else (self.motor.reader,)
                wait_for_input(self._bell, readers, wake - self.clock.now())
        except BaseException as e:  # the log says what became of the command, whatever ended the run
            why = f"not settled: {type(e).__name__}: {e}" if str(e) else f"not settled: {type(e).__name__}"
            acknowledged = int(early is not None or bool(ends))
            self._write("outcome", t_s=self.now(), command=index, sent=1, acknowledged=acknowledged, completed=0, message=why)
            raise
        acknowledged, completed, why = outcome
        self._write("outcome", t_s=self.now(), command=index, sent=1, acknowledged=acknowledged, completed=completed, message=why)
        self.stats.completed += completed
        self.motor.acknowledge()
        if self.camera.busy and (sample := self._frame_to_sample(self.camera.wait_frame())) is not None:
            samples.append(sample)
        samples.append(self._valid_sample(f"after command {index}"))
        return samples

    def _check_open(self) -> None:
        if self._closed:
            raise HardwareError("the hardware plant is closed")

    def close(self) -> None:
        """Closes both ports (idempotent). A command already sent finishes on the board."""
        if self._closed:
            return
        self._closed = True
        self.motor.close()
        self.camera.close()

    def __enter__(self) -> HardwarePlant:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()
