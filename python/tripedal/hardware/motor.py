"""The motor board's protocol: 3-byte amplitude commands, the boot/ready line ``0``."""

from __future__ import annotations

import logging
import math
import threading
from collections.abc import Sequence
from typing import Optional

from .. import _validation as check
from ..exceptions import BoardNotAnswering, EchoingBoard, HardwareError
from .clock import Clock, Deadline
from .settings import HardwareSettings
from .transport import Line, connect

__all__ = ["MotorBoard", "encode_command", "is_ready_line", "quantise_amplitudes"]

logger = logging.getLogger("tripedal.hardware.motor")


#: Largest amplitude the firmware takes [deg]: the byte ``a + 60`` must stay in 1..119.
MAX_LIMIT_DEG = 59.0


def quantise_amplitudes(amplitudes_deg: Sequence[float], limit_deg: float = 30.0) -> tuple[int, int, int]:
    """What the motor board runs for ``amplitudes_deg`` [deg], shape (3,): each rounded to whole
    degrees (halves away from zero, as MATLAB's ``round``) and clamped to ``[-limit_deg,
    limit_deg]``. Non-finite values raise. ``limit_deg`` is in [1, 59] deg: the firmware takes
    bytes ``a + 60`` in 1..119 (0 means "do not move"). A simulation can apply it to see the same
    quantisation."""
    values = check.triple("amplitudes_deg", amplitudes_deg, "deg")
    lim = math.floor(check.in_range("limit_deg", limit_deg, 1.0, MAX_LIMIT_DEG, "deg"))
    a, b, c = (max(-lim, min(lim, int(math.copysign(math.floor(abs(v) + 0.5), v)))) for v in values)
    return a, b, c


def encode_command(amplitudes_deg: Sequence[float], limit_deg: float = 30.0) -> bytes:
    """The 3 raw bytes ``a_i + 60`` for the motor board (after :func:`quantise_amplitudes`).

    >>> from tripedal.hardware import encode_command
    >>> list(encode_command((0.5, 30, -42)))  # rounded half away from zero, clamped to +-30 deg
    [61, 90, 30]
    """
    return bytes(a + 60 for a in quantise_amplitudes(amplitudes_deg, limit_deg))


def is_ready_line(line: Line) -> bool:
    """The motor board's boot and ready line (Arduino ``println(0)``)."""
    return check.instance("line", line, Line, "a tripedal.hardware.Line").text == "0"


class MotorBoard:
    """The motor board on ``url`` (a device path or any pyserial URL).

    Opening resets the board; :meth:`wait_boot` waits for its boot line. :meth:`send` flushes
    input and writes one command; :meth:`pop` hands out what the board printed since.
    ``clock`` times every wait; ``bell`` is shared with the camera board when one thread waits
    on both.
    """

    def __init__(
        self,
        url: str,
        settings: Optional[HardwareSettings] = None,
        clock: Optional[Clock] = None,
        bell: Optional[threading.Condition] = None,
    ) -> None:
        #: ``opened_at``: when the port was opened (and the board reset) [s, host clock].
        self.settings, self.clock, self.opened_at, self.reader = connect("motor board", url, settings, clock, bell, logger)
        #: The board has printed a ready line since the last command (it takes a command now).
        self.ready = False
        self._sent: Optional[bytes] = None
        self._since_send = bytearray()

    @property
    def url(self) -> str:
        return self.reader.url

    def wait_boot(self) -> float:
        """Waits for the boot line ``0`` (``boot_timeout`` from opening); returns when it came [s after opening]."""
        line = self.reader.wait_for(is_ready_line, Deadline(self.clock, self.settings.boot_timeout, self.opened_at))
        if line is not None:
            self.ready = True
            return line.t - self.opened_at
        raise BoardNotAnswering(
            f"motor board on {self.url} printed no boot line ('0') within {self.settings.boot_timeout:g} s of opening the port: "
            "check the USB cable and port name, that the motor firmware is flashed, and that the board resets on open (DTR)"
        )

    def send(self, amplitudes_deg: Sequence[float]) -> tuple[float, float, list[Line]]:
        """Sends one command (``amplitudes_deg`` [deg], shape (3,), quantised first); returns the
        times [s, host clock] just before the write began (the board cannot start sooner) and
        once it was out, and the lines flushed unread before it (a stray ready line the board
        printed while idle, for instance)."""
        if not self.ready:
            raise HardwareError(f"motor board on {self.url}: a command was sent before its ready line (a bug in the caller)")
        data = encode_command(amplitudes_deg, self.settings.limit_deg)
        dropped = self.reader.discard_input()
        self._sent, self._since_send = data, bytearray()
        before = self.clock.now()
        after = self.reader.write(data)
        self.ready = False
        return before, after, dropped

    def pop(self) -> Optional[Line]:
        """The next line the board printed, or None; an echo of the last command raises EchoingBoard."""
        line = self.reader.pop()
        if line is None or is_ready_line(line):
            return line
        self._since_send += line.raw + b"\n"
        if self._sent is not None and self._sent in self._since_send:
            raise EchoingBoard(
                f"motor board on {self.url} echoes what it is sent: it printed {line.raw!r}, the command bytes {self._sent!r} "
                "(and its ready line on the same line): the firmware on it echoes serial input, a terminal program has local "
                "echo on, or the port is a loop-back; flash the authors' motor firmware and close other programs on the port"
            )
        return line

    def acknowledge(self) -> None:
        """Marks the board ready for the next command (its ready or boot line was seen)."""
        self.ready = True

    def close(self) -> None:
        self.reader.close()
