"""Drive the real robot: serial drivers for the authors' two Arduino boards, the marker pose
estimator, a :class:`tripedal.plant.Plant` on top of them, and a CSV run log.

Protocols (both boards 115200 baud 8N1, Arduino ``println`` lines end in ``\\r\\n``):

* Motor board: opening the port resets it; after boot it prints ``0``. A command is exactly 3
  raw bytes ``a_i + 60`` (whole degrees, limb 1 = lead limb first, then CCW); a first byte 0 means
  "do not move". It then runs ``phi_i = a_i sin(2 pi t)`` for 2 cycles at 1 Hz and prints ``0``.
* Camera board (Pixy2): after boot it prints ``calibration is N``; on the byte ``0`` it prints
  three lines (signature, x, y in pixels) per small block of the current frame, and nothing else,
  so a frame ends with silence.

Every wait has a deadline; every serial error becomes a :class:`HardwareError` subclass naming
the port and what to check. Time on the host is ``speed`` times wall time, so the same code
drives the virtual robot running ``speed`` times faster than real time.
"""

from __future__ import annotations

import csv
import itertools
import math
import time
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import IO, Any, Callable, Optional, Union

import numpy as np
import serial

from .exceptions import BoardNotAnswering, HardwareError, InvalidParameterError, NoValidPose, PortLost, ReadyTimeout
from .plant import CameraSample

try:  # termios raises its own error type (not OSError) when a pty vanishes
    import termios

    _PORT_ERRORS: tuple[type[BaseException], ...] = (OSError, termios.error)
except ImportError:  # pragma: no cover - Windows
    _PORT_ERRORS = (OSError,)

__all__ = [
    "LOG_COLUMNS",
    "Block",
    "BoardNotAnswering",
    "CameraBoard",
    "Frame",
    "HardwareError",
    "HardwarePlant",
    "HardwareSettings",
    "HardwareStats",
    "LineCounters",
    "MotorBoard",
    "NoValidPose",
    "PortLost",
    "PoseEstimate",
    "ReadyTimeout",
    "RunLog",
    "RunRecord",
    "encode_command",
    "estimate_pose",
    "plot_run",
    "quantise_amplitudes",
    "read_run_log",
]

#: Pixels per metre of the authors' set-up: 263 px between calibration blocks 32 in apart.
DEFAULT_METRES_PER_PX = 1.0 / (263.0 / 32.0 * 39.37)


@dataclass(frozen=True)
class HardwareSettings:
    """Everything the drivers and the plant need; defaults are the authors' set-up.

    Motor board: ``limit_deg`` [deg]: amplitudes are rounded to whole degrees and clamped to
    ``[-limit_deg, limit_deg]`` (default 30; at most 59 so no byte is 0 = "do not move").
    ``cycles_per_command`` (2) at ``frequency`` [Hz] (1.0) is what the firmware runs per
    command. ``boot_timeout`` [s wall] (5.0): longest wait for a board's boot line after opening
    (an Arduino resets on open and boots in about 0.5-2 s). ``ready_margin`` [s wall] (2.0): a
    ready line later than the command's duration plus this is a fault. ``reboot_fraction`` (0.75):
    a ready line sooner than this fraction of the command's duration is the boot line of a
    board that rebooted mid-command.

    Camera board: ``frame_gap`` [s wall] (0.05): silence that ends a frame (also the wait for a
    frame with no blocks). ``frame_timeout`` [s wall] (0.5): longest one frame may take.
    ``sample_interval`` [s] (0.1): least time between frame requests while the limbs move.
    ``pose_timeout`` [s wall] (2.0): longest wait for a valid pose (in ``observe`` and after each
    command). ``frame_width_px`` x ``frame_height_px`` (316 x 208, Pixy2): blocks outside are
    dropped. ``y_flip_px`` (160): ``y' = y_flip_px - y``. ``metres_per_px`` [m/px]
    (1/(263/32 x 39.37)). ``lead_signature`` (2): the lead limb's marker. ``marker_signature``
    (None): the other two markers' signature, None accepts any but the lead's.
    ``marker_side`` [m] (0.05 sqrt 3 = 0.0866): side of the marker triangle (markers over the
    hinges, ``R sqrt 3``). ``side_tolerance`` [m] (0.012): a frame whose best three markers
    have a side further than this from ``marker_side`` is rejected.

    Both: ``baudrate`` (115200); ``exclusive`` (True): lock each port (pyserial
    ``exclusive=True``; ignored by URL types without locks); ``speed`` (1.0): the boards run
    this many times faster than real time (only the virtual robot does; robot durations and
    sample times scale with it, transport timeouts do not).
    """

    baudrate: int = 115200
    limit_deg: float = 30.0
    cycles_per_command: int = 2
    frequency: float = 1.0
    boot_timeout: float = 5.0
    ready_margin: float = 2.0
    reboot_fraction: float = 0.75
    frame_gap: float = 0.05
    frame_timeout: float = 0.5
    sample_interval: float = 0.1
    pose_timeout: float = 2.0
    frame_width_px: int = 316
    frame_height_px: int = 208
    y_flip_px: float = 160.0
    metres_per_px: float = DEFAULT_METRES_PER_PX
    lead_signature: int = 2
    marker_signature: Optional[int] = None
    marker_side: float = 0.05 * math.sqrt(3.0)
    side_tolerance: float = 0.012
    exclusive: bool = True
    speed: float = 1.0

    def __post_init__(self) -> None:
        positive = (
            "frequency",
            "boot_timeout",
            "frame_gap",
            "frame_timeout",
            "pose_timeout",
            "metres_per_px",
            "marker_side",
            "side_tolerance",
            "speed",
        )
        for name in positive:
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise InvalidParameterError(f"HardwareSettings.{name} = {value!r} is not allowed: a finite number > 0")
        for name in ("ready_margin", "sample_interval"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise InvalidParameterError(f"HardwareSettings.{name} = {value!r} is not allowed: a finite number >= 0")
        if not (0 < self.limit_deg <= 59):
            raise InvalidParameterError(
                f"HardwareSettings.limit_deg = {self.limit_deg!r} is not allowed: 0 < limit_deg <= 59 [deg] (a byte a + 60 must stay in 1..119)"
            )
        if not (isinstance(self.cycles_per_command, int) and self.cycles_per_command >= 1):
            raise InvalidParameterError(f"HardwareSettings.cycles_per_command = {self.cycles_per_command!r} is not allowed: an integer >= 1")
        if not (0 <= self.reboot_fraction < 1):
            raise InvalidParameterError(f"HardwareSettings.reboot_fraction = {self.reboot_fraction!r} is not allowed: 0 <= reboot_fraction < 1")
        if not (isinstance(self.baudrate, int) and self.baudrate > 0):
            raise InvalidParameterError(f"HardwareSettings.baudrate = {self.baudrate!r} is not allowed: a positive integer")
        if self.marker_signature == self.lead_signature:
            raise InvalidParameterError(
                f"HardwareSettings.marker_signature = {self.marker_signature!r} is not allowed: it must differ from lead_signature = {self.lead_signature}"
            )

    @property
    def command_duration(self) -> float:
        """One command in robot time [s]: ``cycles_per_command / frequency``."""
        return self.cycles_per_command / self.frequency


# --- line reading -----------------------------------------------------------------------------


@dataclass
class LineCounters:
    """What a port's reader received and skipped.

    ``lines``: complete lines; ``blank``: empty lines (e.g. a lone ``\\r``); ``stray_cr``: ``\\r``
    not just before the ``\\n`` (removed); ``non_numeric``: lines that are not an integer (stray
    text; skipped); ``partial``: unterminated fragments discarded when input was flushed or a frame
    ended; ``unexpected``: numeric lines the protocol had no place for (skipped).
    """

    lines: int = 0
    blank: int = 0
    stray_cr: int = 0
    non_numeric: int = 0
    partial: int = 0
    unexpected: int = 0

    def as_dict(self) -> dict[str, int]:
        return {f.name: getattr(self, f.name) for f in fields(self)}


class _LineReader:
    """Non-blocking line splitter over one pyserial port (``timeout=0``)."""

    def __init__(self, name: str, url: str, port: serial.SerialBase) -> None:
        self.name = name
        self.url = url
        self.port = port
        self.counters = LineCounters()
        self._buf = bytearray()
        self._lines: deque[str] = deque()
        self.last_rx = time.monotonic()

    def _lost(self, exc: BaseException) -> PortLost:
        return PortLost(f"{self.name} port {self.url} failed ({exc}): was the cable unplugged or the board powered off?")

    def pump(self) -> bool:
        """Reads whatever has arrived; returns True if any byte did."""
        try:
            n = self.port.in_waiting
            data = self.port.read(n) if n else b""
        except _PORT_ERRORS as e:
            raise self._lost(e) from e
        if not data:
            return False
        self.last_rx = time.monotonic()
        self._buf.extend(data)
        while True:
            i = self._buf.find(b"\n")
            if i < 0:
                break
            raw = bytes(self._buf[:i])
            del self._buf[: i + 1]
            if raw.endswith(b"\r"):
                raw = raw[:-1]
            self.counters.stray_cr += raw.count(b"\r")
            text = raw.replace(b"\r", b"").decode("ascii", errors="replace").strip()
            self.counters.lines += 1
            if not text:
                self.counters.blank += 1
                continue
            self._lines.append(text)
        return True

    def skip(self, line: str) -> None:
        """Counts a line the protocol has no place for: stray text or an unexpected number."""
        if _parse_int(line) is None:
            self.counters.non_numeric += 1
        else:
            self.counters.unexpected += 1

    def pop(self) -> Optional[str]:
        """The oldest complete, non-blank line (without line end), or None."""
        return self._lines.popleft() if self._lines else None

    def take(self, accept: Callable[[str], bool]) -> bool:
        """Pops complete lines until one is accepted (True); the others are skipped and counted."""
        while (line := self.pop()) is not None:
            if accept(line):
                return True
            self.skip(line)
        return False

    def wait_for(self, accept: Callable[[str], bool], timeout: float) -> Optional[float]:
        """Reads until a line is accepted: the wall time it took [s], or None after ``timeout`` [s]."""
        start = time.monotonic()
        while time.monotonic() < start + timeout:
            if not self.pump():
                _sleep_briefly()
            if self.take(accept):
                return time.monotonic() - start
        return None

    def end_partial(self) -> None:
        """Drops an unterminated fragment (counted) so the next line starts clean."""
        if self._buf:
            self.counters.partial += 1
            self._buf.clear()

    def discard_input(self) -> None:
        """Flushes the OS buffer and every line not yet consumed (counted as unexpected)."""
        try:
            self.port.reset_input_buffer()
        except _PORT_ERRORS as e:
            raise self._lost(e) from e
        self.end_partial()
        self.counters.unexpected += len(self._lines)
        self._lines.clear()

    def write(self, data: bytes) -> None:
        try:
            self.port.write(data)
            self.port.flush()
        except _PORT_ERRORS as e:
            raise self._lost(e) from e

    def close(self) -> None:
        try:
            self.port.close()
        except _PORT_ERRORS:
            pass  # already gone; nothing left to release


def _is_ready_line(line: str) -> bool:
    """The motor board's boot and ready line (Arduino ``println(0)``)."""
    return line == "0"


def _parse_int(text: str) -> Optional[int]:
    try:
        return int(text)
    except ValueError:
        return None


def _open_port(name: str, url: str, settings: HardwareSettings) -> serial.SerialBase:
    try:
        return serial.serial_for_url(
            url, baudrate=settings.baudrate, bytesize=8, parity="N", stopbits=1, timeout=0, write_timeout=1.0, exclusive=settings.exclusive
        )
    except (serial.SerialException, ValueError, OSError) as e:
        raise HardwareError(
            f"cannot open the {name} port {url!r}: {e} (is the name right, the board plugged in, and no other program using it?)"
        ) from e


def _sleep_briefly() -> None:
    time.sleep(0.001)


# --- motor board ------------------------------------------------------------------------------


def quantise_amplitudes(amplitudes_deg: Sequence[float], limit_deg: float = 30.0) -> tuple[int, int, int]:
    """What the motor board runs for ``amplitudes_deg`` [deg], shape (3,): each rounded to whole
    degrees (halves away from zero, as MATLAB's ``round``) and clamped to ``[-limit_deg,
    limit_deg]``. Non-finite values raise. A simulation can apply it to see the same quantisation."""
    try:
        values = [float(a) for a in amplitudes_deg]
    except (TypeError, ValueError):
        raise InvalidParameterError(f"amplitudes_deg = {amplitudes_deg!r} is not allowed: three numbers [deg]") from None
    if len(values) != 3 or not all(math.isfinite(v) for v in values):
        raise InvalidParameterError(f"amplitudes_deg = {amplitudes_deg!r} is not allowed: three finite numbers [deg]")
    lim = math.floor(limit_deg)
    return tuple(max(-lim, min(lim, int(math.copysign(math.floor(abs(v) + 0.5), v)))) for v in values)  # type: ignore[return-value]


def encode_command(amplitudes_deg: Sequence[float], limit_deg: float = 30.0) -> bytes:
    """The 3 raw bytes ``a_i + 60`` for the motor board (after :func:`quantise_amplitudes`)."""
    return bytes(a + 60 for a in quantise_amplitudes(amplitudes_deg, limit_deg))


class MotorBoard:
    """The motor board on ``url`` (a device path or any pyserial URL).

    Opening resets the board; :meth:`wait_boot` waits for its boot line. :meth:`send` flushes
    input and writes one command; :meth:`poll_ready` reports the ready line without blocking.
    """

    def __init__(self, url: str, settings: HardwareSettings = HardwareSettings()) -> None:
        self.settings = settings
        self.reader = _LineReader("motor board", url, _open_port("motor board", url, settings))
        self.ready = False

    @property
    def url(self) -> str:
        return self.reader.url

    def wait_boot(self) -> float:
        """Waits for the boot line ``0``; returns the wall time it took [s]."""
        elapsed = self.reader.wait_for(_is_ready_line, self.settings.boot_timeout)
        if elapsed is not None:
            self.ready = True
            return elapsed
        raise BoardNotAnswering(
            f"motor board on {self.url} printed no boot line ('0') within {self.settings.boot_timeout:g} s of opening the port: "
            "check the USB cable and port name, that the motor firmware is flashed, and that the board resets on open (DTR)"
        )

    def send(self, amplitudes_deg: Sequence[float]) -> tuple[int, int, int]:
        """Sends one command; returns the whole-degree amplitudes actually sent, shape (3,)."""
        amplitudes = quantise_amplitudes(amplitudes_deg, self.settings.limit_deg)
        if not self.ready:
            raise HardwareError(f"motor board on {self.url}: a command was sent before its ready line (a bug in the caller)")
        self.reader.discard_input()
        self.reader.write(encode_command(amplitudes, self.settings.limit_deg))
        self.ready = False
        return amplitudes

    def poll_ready(self) -> bool:
        """Reads what has arrived; True once the ready line ``0`` is in."""
        self.reader.pump()
        if self.reader.take(_is_ready_line):
            self.ready = True
            return True
        return False

    def close(self) -> None:
        self.reader.close()


# --- camera board and pose ---------------------------------------------------------------------


@dataclass(frozen=True)
class Block:
    """One small colour block: ``signature``, centre ``x_px``, ``y_px`` [px, camera frame]."""

    signature: int
    x_px: int
    y_px: int


@dataclass(frozen=True)
class Frame:
    """One camera frame: request time ``t`` [s, host clock x speed], its blocks, and the number of
    value lines that did not form a valid block (``dropped_lines``)."""

    t: float
    blocks: tuple[Block, ...]
    dropped_lines: int


@dataclass(frozen=True)
class PoseEstimate:
    """A frame's pose: centre ``x``, ``y`` [m] and heading ``xi`` [rad] (NaN when not ``valid``),
    ``residual`` [m] (largest deviation of a triangle side from ``marker_side``; inf if no three
    markers), ``markers`` (indices of the lead and the two other blocks used), ``reason`` (why
    rejected, empty when valid)."""

    valid: bool
    x: float
    y: float
    xi: float
    residual: float
    markers: tuple[int, ...]
    reason: str


def _to_metres(b: Block, s: HardwareSettings) -> tuple[float, float]:
    return b.x_px * s.metres_per_px, (s.y_flip_px - b.y_px) * s.metres_per_px


def estimate_pose(blocks: Sequence[Block], settings: HardwareSettings = HardwareSettings()) -> PoseEstimate:
    """Picks the lead marker and two others whose triangle best matches the robot's (side
    ``marker_side``), and returns the centre (mean of the three) and heading (bearing from the
    centre to the lead marker) in the flipped, scaled frame; rejects the frame when no triple is
    within ``side_tolerance``."""
    s = settings
    nan = math.nan
    lead = [i for i, b in enumerate(blocks) if b.signature == s.lead_signature]
    other = [i for i, b in enumerate(blocks) if b.signature != s.lead_signature and (s.marker_signature is None or b.signature == s.marker_signature)]
    if not lead or len(other) < 2:
        return PoseEstimate(
            False, nan, nan, nan, math.inf, (), f"{len(blocks)} blocks: need one with signature {s.lead_signature} and two other markers"
        )
    pts = [_to_metres(b, s) for b in blocks]
    best: Optional[tuple[float, int, int, int]] = None
    for i in lead:
        for j, k in itertools.combinations(other, 2):
            sides = (math.dist(pts[i], pts[j]), math.dist(pts[j], pts[k]), math.dist(pts[k], pts[i]))
            residual = max(abs(d - s.marker_side) for d in sides)
            if best is None or residual < best[0]:
                best = (residual, i, j, k)
    assert best is not None
    residual, i, j, k = best
    if residual > s.side_tolerance:
        return PoseEstimate(
            False,
            nan,
            nan,
            nan,
            residual,
            (i, j, k),
            f"{len(blocks)} blocks: best marker triangle is off by {100 * residual:.1f} cm (tolerance {100 * s.side_tolerance:.1f} cm)",
        )
    cx = (pts[i][0] + pts[j][0] + pts[k][0]) / 3.0
    cy = (pts[i][1] + pts[j][1] + pts[k][1]) / 3.0
    xi = math.atan2(pts[i][1] - cy, pts[i][0] - cx)
    return PoseEstimate(True, cx, cy, xi, residual, (i, j, k), "")


class CameraBoard:
    """The camera board on ``url``. :meth:`wait_boot` waits for ``calibration is N``;
    :meth:`request` asks for a frame and :meth:`poll_frame` returns it once complete."""

    def __init__(self, url: str, settings: HardwareSettings = HardwareSettings()) -> None:
        self.settings = settings
        self.reader = _LineReader("camera board", url, _open_port("camera board", url, settings))
        self.calibration_px: Optional[int] = None
        #: Times the board printed its boot line again mid-run.
        self.reboots = 0
        self._requested_at: Optional[float] = None
        self._t = 0.0
        self._values: list[int] = []
        self._blocks: list[Block] = []
        self._dropped = 0

    @property
    def url(self) -> str:
        return self.reader.url

    def _boot_line(self, line: str) -> bool:
        if not line.startswith("calibration is"):
            return False
        self.calibration_px = _parse_int(line[len("calibration is") :].strip())
        return True

    def wait_boot(self) -> float:
        """Waits for ``calibration is N``; returns the wall time it took [s]."""
        elapsed = self.reader.wait_for(self._boot_line, self.settings.boot_timeout)
        if elapsed is not None:
            return elapsed
        raise BoardNotAnswering(
            f"camera board on {self.url} printed no boot line ('calibration is N') within {self.settings.boot_timeout:g} s of opening the port: "
            "check the USB cable and port name, that the camera firmware is flashed, and the Pixy2 cable"
        )

    @property
    def busy(self) -> bool:
        return self._requested_at is not None

    def request(self, t: float) -> None:
        """Asks for a frame; ``t`` [s] is the host time stamped on it."""
        self.reader.discard_input()
        self.reader.write(b"0")
        self._requested_at = time.monotonic()
        self._t = t
        self._values, self._blocks, self._dropped = [], [], 0

    def _take(self, line: str) -> None:
        value = _parse_int(line)
        if value is None:
            if self._boot_line(line):
                self.reboots += 1
            else:
                self.reader.counters.non_numeric += 1
            # a stray line breaks the current triple: its values cannot be trusted to align
            self._dropped += len(self._values)
            self._values = []
            return
        self._values.append(value)
        if len(self._values) == 3:
            sig, x, y = self._values
            self._values = []
            s = self.settings
            if 1 <= sig <= 7 and 0 <= x < s.frame_width_px and 0 <= y < s.frame_height_px:
                self._blocks.append(Block(sig, x, y))
            else:
                self._dropped += 3

    def poll_frame(self) -> Optional[Frame]:
        """Reads what has arrived; returns the frame once ``frame_gap`` of silence (or
        ``frame_timeout``) has passed since the request or the last byte, else None."""
        if self._requested_at is None:
            raise HardwareError(f"camera board on {self.url}: poll_frame without a request (a bug in the caller)")
        self.reader.pump()
        while (line := self.reader.pop()) is not None:
            self._take(line)
        now = time.monotonic()
        quiet_since = max(self._requested_at, self.reader.last_rx)
        if now - quiet_since < self.settings.frame_gap and now - self._requested_at < self.settings.frame_timeout:
            return None
        self.reader.end_partial()
        self._dropped += len(self._values)
        self.reader.counters.unexpected += self._dropped
        frame = Frame(self._t, tuple(self._blocks), self._dropped)
        self._requested_at = None
        return frame

    def close(self) -> None:
        self.reader.close()


# --- run log ----------------------------------------------------------------------------------

#: Columns of the run log. ``kind`` is one of: ``target`` (a waypoint: index, target_x/y),
#: ``sample`` (a valid pose: t, x, y, xi, blocks, residual), ``rejected`` (a frame without a
#: valid pose: t, blocks, message), ``command`` (amplitudes sent: t, a1..a3, command index),
#: ``ready`` (ready line: t, command index), ``event`` (boot, reboot, reached, error, stop: message),
#: ``control`` (a controller decision: the pose it used, target, signed line error, the
#: unrounded amplitudes). ``tripedal run`` writes ``target``, ``control`` and its own events.
LOG_COLUMNS = (
    "kind",
    "wall_s",
    "t_s",
    "command",
    "x_m",
    "y_m",
    "xi_rad",
    "a1_deg",
    "a2_deg",
    "a3_deg",
    "blocks",
    "residual_m",
    "target",
    "target_x_m",
    "target_y_m",
    "error_m",
    "message",
)
LOG_KINDS = ("target", "sample", "rejected", "command", "ready", "event", "control")


class RunLog:
    """CSV log, one row per camera sample, command, ready line and event, flushed as written
    (a crash loses nothing already measured). ``wall_s`` is seconds since the epoch, ``t_s``
    the plant time [s]; empty cells are fields a row kind does not have."""

    def __init__(self, path: Union[str, Path]) -> None:
        self.path = Path(path)
        try:
            self._file: IO[str] = open(self.path, "w", newline="", encoding="utf-8")
        except OSError as e:
            raise InvalidParameterError(f"log file {str(self.path)!r} cannot be written: {e}") from e
        self._writer = csv.DictWriter(self._file, fieldnames=LOG_COLUMNS, extrasaction="raise")
        self._writer.writeheader()
        self._file.flush()

    def write(self, kind: str, **values: Any) -> None:
        row = {k: ("" if v is None else (f"{v:.9g}" if isinstance(v, float) else v)) for k, v in values.items()}
        row["kind"] = kind
        row["wall_s"] = f"{time.time():.6f}"
        self._writer.writerow(row)
        self._file.flush()

    def close(self) -> None:
        if not self._file.closed:
            self._file.close()

    def __enter__(self) -> RunLog:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()


@dataclass(frozen=True)
class RunRecord:
    """A run log read back. ``samples`` (n, 4): t [s], x, y [m], xi [rad] of every valid pose;
    ``targets`` (m, 2) [m]; ``commands`` (k, 4): t [s] and the amplitudes sent a1..a3 [deg];
    ``rejected_t`` (r,) [s]: times of rejected frames; ``events``: (t [s], message) pairs;
    ``reached_t`` (j,) [s]: times of the ``reached target`` events; ``command_ends`` (k,):
    index into ``samples`` of the first sample taken after each ready line (the pose at rest)."""

    samples: np.ndarray
    targets: np.ndarray
    commands: np.ndarray
    rejected_t: np.ndarray
    events: list[tuple[float, str]]
    reached_t: np.ndarray
    command_ends: np.ndarray


def read_run_log(path: Union[str, Path]) -> RunRecord:
    """Reads a :class:`RunLog` CSV; a missing file, missing columns, an unknown row kind or a
    bad number raises InvalidParameterError naming the file and the line."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as e:
        raise InvalidParameterError(f"run log {str(path)!r} cannot be read: {e.strerror}") from None
    reader = csv.DictReader(text.splitlines())
    missing = [
        c
        for c in ("kind", "t_s", "x_m", "y_m", "xi_rad", "a1_deg", "a2_deg", "a3_deg", "target_x_m", "target_y_m", "message")
        if c not in (reader.fieldnames or ())
    ]
    if missing:
        raise InvalidParameterError(f"run log {str(path)!r} is not a tripedal run log: columns {', '.join(missing)} are missing")
    samples, targets, commands, rejected, events, reached, readies = [], [], [], [], [], [], []

    def num(row: dict[str, str], key: str, line: int) -> float:
        try:
            return float(row[key])
        except (TypeError, ValueError):
            raise InvalidParameterError(f"run log {str(path)!r} line {line}: {key} = {row.get(key)!r} is not a number") from None

    for line, row in enumerate(reader, start=2):
        kind = row["kind"]
        if kind not in LOG_KINDS:
            raise InvalidParameterError(f"run log {str(path)!r} line {line}: kind {kind!r} is not one of {', '.join(LOG_KINDS)}")
        if kind == "sample":
            samples.append([num(row, k, line) for k in ("t_s", "x_m", "y_m", "xi_rad")])
        elif kind == "ready":
            readies.append(num(row, "t_s", line))
        elif kind == "target":
            targets.append([num(row, k, line) for k in ("target_x_m", "target_y_m")])
        elif kind == "command":
            commands.append([num(row, k, line) for k in ("t_s", "a1_deg", "a2_deg", "a3_deg")])
        elif kind == "rejected":
            rejected.append(num(row, "t_s", line))
        elif kind == "event":
            t = num(row, "t_s", line)
            events.append((t, row["message"] or ""))
            if (row["message"] or "").startswith("reached target"):
                reached.append(t)
    table = np.array(samples).reshape(-1, 4)
    # a frame requested before the ready line is logged after it: go by the frames' times
    ends = np.searchsorted(table[:, 0], readies, side="left") if len(table) else np.zeros(0)
    ends = np.unique(ends[ends < len(table)]).astype(int)
    return RunRecord(table, np.array(targets).reshape(-1, 2), np.array(commands).reshape(-1, 4), np.array(rejected), events, np.array(reached), ends)


def plot_run(log_path: Union[str, Path], out: Union[str, Path]) -> Path:
    """Writes a PNG of a run log: the measured path against the targets (left) and the path
    error over time (right), the distance [cm] of each sample from the nominal path (the
    polyline from the first sample through every target). Returns the PNG's path."""
    from .control import path_distance
    from .plotting import new_axes, save

    run = read_run_log(log_path)
    if len(run.samples) == 0:
        raise InvalidParameterError(f"run log {str(log_path)!r} has no camera samples to plot")
    ax = new_axes(figsize=(11.0, 4.8))
    fig = ax.figure
    grid = fig.add_gridspec(1, 2, width_ratios=(1.0, 1.2))
    ax.set_subplotspec(grid[0])
    ax_err = fig.add_subplot(grid[1])
    xy = run.samples[:, 1:3]
    ax.plot(xy[:, 0], xy[:, 1], ".-", ms=2, lw=0.5, color="C0", alpha=0.4, label="every sample (limbs moving)")
    ends = np.concatenate([[0], run.command_ends])
    ax.plot(xy[ends, 0], xy[ends, 1], "o-", ms=3.5, lw=1.2, color="C0", label="pose after each command")
    ax.plot(xy[0, 0], xy[0, 1], "o", color="C2", label="start")
    if len(run.targets):
        nominal = np.vstack([xy[:1], run.targets])
        ax.plot(nominal[:, 0], nominal[:, 1], "--", color="0.5", lw=1.0, label="nominal path")
        ax.plot(run.targets[:, 0], run.targets[:, 1], "s", color="C3", label="targets")
        for i, (tx, ty) in enumerate(run.targets):
            ax.annotate(str(i + 1), (tx, ty), textcoords="offset points", xytext=(5, 5), fontsize="small", color="C3")
        err = path_distance(xy, nominal)
        ax_err.plot(run.samples[:, 0], 100 * err, lw=0.6, color="C0", alpha=0.5, label="every sample")
        ax_err.plot(run.samples[ends, 0], 100 * err[ends], "o-", ms=3, lw=1.2, color="C0", label="after each command")
        for k, t in enumerate(run.reached_t):
            ax_err.axvline(t, color="C3", lw=0.8, ls=":", label="target reached" if k == 0 else None)
        ax_err.set_title(f"path error: mean {100 * err.mean():.2f} cm, max {100 * err.max():.2f} cm ({len(err)} samples)", fontsize="medium")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.13), ncol=3, fontsize="small")
    ax.set_title(f"{len(run.commands)} commands, {len(run.rejected_t)} frames rejected", fontsize="medium")
    ax_err.set_xlabel("t [s]")
    ax_err.set_ylabel("path error [cm]")
    ax_err.grid(True, alpha=0.3)
    if len(run.targets):
        ax_err.legend(loc="best", fontsize="small")
    return save(ax, out)


# --- the plant --------------------------------------------------------------------------------


@dataclass
class HardwareStats:
    """Counters of a :class:`HardwarePlant`: ``commands`` sent, ``frames`` received, ``rejected``
    frames (no valid pose), ``motor_reboots`` and ``camera_reboots`` seen mid-run, and the two
    ports' :class:`LineCounters`."""

    commands: int = 0
    frames: int = 0
    rejected: int = 0
    motor_reboots: int = 0
    camera_reboots: int = 0
    motor_lines: LineCounters = field(default_factory=LineCounters)
    camera_lines: LineCounters = field(default_factory=LineCounters)


class HardwarePlant:
    """The real robot as a :class:`tripedal.plant.Plant`: commands go to the motor board, poses
    come from the camera board's markers.

    Opens both ports (which resets both boards) and waits for both boot lines. ``execute`` sends
    one command, polls the camera every ``sample_interval`` while the limbs move, and returns at
    the ready line with the valid samples, the last one taken after the ready line. A ready line
    sooner than ``reboot_fraction`` of the command's duration is a reboot: logged as an event,
    counted, and the run carries on (the board is ready again). Faults raise
    :class:`HardwareError` subclasses; everything measured up to then is in the log. ``on_event``
    gets every event message (for printing progress).
    """

    def __init__(
        self,
        motor_port: str,
        camera_port: str,
        settings: HardwareSettings = HardwareSettings(),
        log: Optional[RunLog] = None,
        on_event: Optional[Callable[[str], None]] = None,
    ) -> None:
        self.settings = settings
        self.command_period = settings.command_duration
        self.log = log
        self.on_event = on_event
        self.stats = HardwareStats()
        self._closed = False
        self._t0 = time.monotonic()
        self.motor = MotorBoard(motor_port, settings)
        try:
            self.camera = CameraBoard(camera_port, settings)
        except BaseException:
            self.motor.close()
            raise
        self.stats.motor_lines = self.motor.reader.counters
        self.stats.camera_lines = self.camera.reader.counters
        try:
            wait = self.motor.wait_boot()
            self._event(f"motor board on {motor_port} booted ({wait:.2f} s after open)")
            wait = self.camera.wait_boot()
            self._event(f"camera board on {camera_port} booted ({wait:.2f} s after open), calibration is {self.camera.calibration_px} px")
        except BaseException as e:
            self._event(f"error: {e}")
            self.close()
            raise

    def now(self) -> float:
        """Plant time [s]: wall time since the ports were opened, times ``speed``."""
        return (time.monotonic() - self._t0) * self.settings.speed

    def _event(self, message: str) -> None:
        if self.log is not None:
            self.log.write("event", t_s=self.now(), message=message)
        if self.on_event is not None:
            self.on_event(message)

    def _frame_to_sample(self, frame: Frame) -> Optional[CameraSample]:
        self.stats.frames += 1
        if self.camera.reboots != self.stats.camera_reboots:
            self.stats.camera_reboots = self.camera.reboots
            self._event(f"camera board on {self.camera.url} printed its boot line again (rebooted); carrying on")
        pose = estimate_pose(frame.blocks, self.settings)
        if not pose.valid:
            self.stats.rejected += 1
            if self.log is not None:
                self.log.write(
                    "rejected",
                    t_s=frame.t,
                    command=self.stats.commands,
                    blocks=len(frame.blocks),
                    residual_m=pose.residual if math.isfinite(pose.residual) else None,
                    message=pose.reason,
                )
            return None
        if self.log is not None:
            self.log.write(
                "sample",
                t_s=frame.t,
                command=self.stats.commands,
                x_m=pose.x,
                y_m=pose.y,
                xi_rad=pose.xi,
                blocks=len(frame.blocks),
                residual_m=pose.residual,
            )
        return CameraSample(frame.t, pose.x, pose.y, pose.xi)

    def _frame(self) -> Optional[CameraSample]:
        """Takes one frame (blocking for at most ``frame_timeout``)."""
        self.camera.request(self.now())
        while (frame := self.camera.poll_frame()) is None:
            _sleep_briefly()
        return self._frame_to_sample(frame)

    def _valid_sample(self, what: str) -> CameraSample:
        deadline = time.monotonic() + self.settings.pose_timeout
        while True:
            sample = self._frame()
            if sample is not None:
                return sample
            if time.monotonic() >= deadline:
                raise NoValidPose(
                    f"camera board on {self.camera.url}: no frame showed the robot's three markers within {self.settings.pose_timeout:g} s {what} "
                    f"({self.stats.rejected} of {self.stats.frames} frames rejected so far): is the robot in view, are the markers uncovered and the lighting unchanged?"
                )

    def observe(self) -> CameraSample:
        """The current pose from the next valid frame (waits up to ``pose_timeout``)."""
        self._check_open()
        return self._valid_sample("while observing")

    def execute(self, amplitudes_deg: Sequence[float]) -> list[CameraSample]:
        """Runs one command (``amplitudes_deg`` [deg], shape (3,), rounded and clamped as the
        board requires) and returns the valid camera samples taken meanwhile, oldest first; the
        last is taken after the ready line."""
        self._check_open()
        s = self.settings
        amplitudes = quantise_amplitudes(amplitudes_deg, s.limit_deg)
        if not self.motor.ready:
            raise HardwareError(f"motor board on {self.motor.url} is not ready for a command (a previous command did not end)")
        index = self.stats.commands + 1
        sent_at = time.monotonic()
        self.motor.send(amplitudes)
        self.stats.commands = index
        if self.log is not None:
            self.log.write("command", t_s=self.now(), command=index, a1_deg=amplitudes[0], a2_deg=amplitudes[1], a3_deg=amplitudes[2])
        duration = s.command_duration / s.speed
        deadline = sent_at + duration + s.ready_margin
        samples: list[CameraSample] = []
        next_frame = sent_at
        while not self.motor.poll_ready():
            now = time.monotonic()
            if now > deadline:
                raise ReadyTimeout(
                    f"motor board on {self.motor.url} printed no ready line within {duration + s.ready_margin:.2f} s of command {index} {list(amplitudes)} deg "
                    f"(the command takes {duration:.2f} s): has the board hung, lost servo power, or been reset without rebooting?"
                )
            if self.camera.busy:
                frame = self.camera.poll_frame()
                if frame is not None and (sample := self._frame_to_sample(frame)) is not None:
                    samples.append(sample)
            elif now >= next_frame:
                self.camera.request(self.now())
                next_frame = now + s.sample_interval / s.speed
            else:
                _sleep_briefly()
        elapsed = time.monotonic() - sent_at
        if self.log is not None:
            self.log.write("ready", t_s=self.now(), command=index, message=f"after {elapsed * s.speed:.3f} s")
        if elapsed < s.reboot_fraction * duration:
            self.stats.motor_reboots += 1
            self._event(
                f"motor board on {self.motor.url} rebooted during command {index}: boot line after {elapsed * s.speed:.2f} s of a {s.command_duration:g} s command; "
                "the command did not run in full; carrying on (check the servo supply: brown-outs reset the Arduino)"
            )
        if self.camera.busy:
            frame = self.camera.poll_frame()
            while frame is None:
                _sleep_briefly()
                frame = self.camera.poll_frame()
            if (sample := self._frame_to_sample(frame)) is not None:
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
