"""The camera board's protocol: the byte ``0`` asks for a frame, answered by three lines
(signature, x, y [px]) per small block and then silence."""

from __future__ import annotations

import logging
import threading
from dataclasses import dataclass
from typing import Optional

from .. import _validation as check
from ..exceptions import BoardNotAnswering, HardwareError
from .clock import Clock, Deadline
from .settings import HardwareSettings
from .transport import Line, connect, parse_int, wait_for_input

__all__ = ["Block", "CameraBoard", "Frame"]

logger = logging.getLogger("tripedal.hardware.camera")

_BOOT = "calibration is"


@dataclass(frozen=True)
class Block:
    """One small colour block: ``signature``, centre ``x_px``, ``y_px`` [px, camera frame]."""

    signature: int
    x_px: int
    y_px: int


@dataclass(frozen=True)
class Frame:
    """One camera frame: request time ``t`` [s, plant time], its blocks, and the number of
    value lines that did not form a valid block (``dropped_lines``)."""

    t: float
    blocks: tuple[Block, ...]
    dropped_lines: int


class CameraBoard:
    """The camera board on ``url``. :meth:`wait_boot` waits for ``calibration is N``;
    :meth:`request` asks for a frame, :meth:`poll_frame` returns it once complete and
    :meth:`frame_due` says when to look again. ``clock`` and ``bell`` as for
    :class:`~tripedal.hardware.motor.MotorBoard`."""

    def __init__(
        self,
        url: str,
        settings: Optional[HardwareSettings] = None,
        clock: Optional[Clock] = None,
        bell: Optional[threading.Condition] = None,
    ) -> None:
        #: ``opened_at``: when the port was opened (and the board reset) [s, host clock].
        self.settings, self.clock, self.opened_at, self.reader = connect("camera board", url, settings, clock, bell, logger)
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

    def _boot_line(self, line: Line) -> bool:
        if not line.text.startswith(_BOOT):
            return False
        self.calibration_px = parse_int(line.text[len(_BOOT) :].strip())
        return True

    def wait_boot(self) -> float:
        """Waits for ``calibration is N`` (``boot_timeout`` from opening); returns when it came [s after opening]."""
        line = self.reader.wait_for(self._boot_line, Deadline(self.clock, self.settings.boot_timeout, self.opened_at))
        if line is not None:
            return line.t - self.opened_at
        raise BoardNotAnswering(
            f"camera board on {self.url} printed no boot line ('calibration is N') within {self.settings.boot_timeout:g} s of opening the port: "
            "check the USB cable and port name, that the camera firmware is flashed, and the Pixy2 cable"
        )

    @property
    def busy(self) -> bool:
        """A frame was requested and is not complete yet."""
        return self._requested_at is not None

    def request(self, t: float) -> None:
        """Asks for a frame; ``t`` [s] is the plant time stamped on it."""
        t = check.finite("t", t, "s")
        self.reader.discard_input()
        self._requested_at = self.reader.write(b"0")
        self._t = t
        self._values, self._blocks, self._dropped = [], [], 0

    def _take(self, line: Line) -> None:
        value = parse_int(line.text)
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

    def frame_due(self) -> float:
        """When the frame in progress ends if nothing more arrives [s, host clock]: ``frame_gap``
        after the request or the last byte, at most ``frame_timeout`` after the request."""
        if self._requested_at is None:
            raise HardwareError(f"camera board on {self.url}: no frame requested (a bug in the caller)")
        s = self.settings
        return min(max(self._requested_at, self.reader.last_rx) + s.frame_gap, self._requested_at + s.frame_timeout)

    def poll_frame(self) -> Optional[Frame]:
        """Takes what has arrived; returns the frame once it is complete (see :meth:`frame_due`), else None."""
        if self._requested_at is None:
            raise HardwareError(f"camera board on {self.url}: poll_frame without a request (a bug in the caller)")
        while (line := self.reader.pop()) is not None:
            self._take(line)
        if self.clock.now() < self.frame_due():
            return None
        self.reader.end_partial()
        self._dropped += len(self._values)
        self.reader.counters.unexpected += self._dropped
        frame = Frame(self._t, tuple(self._blocks), self._dropped)
        self._requested_at = None
        return frame

    def wait_frame(self) -> Frame:
        """Blocks until the frame in progress is complete (at most ``frame_timeout``)."""
        while (frame := self.poll_frame()) is None:
            wait_for_input(self.reader.bell, (self.reader,), self.frame_due() - self.clock.now())
        return frame

    def close(self) -> None:
        self.reader.close()
