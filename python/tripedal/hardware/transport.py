"""Lines over a serial port: opening a port (pyserial is imported only here, and only when a
port is opened), a reader thread per port that splits what arrives into time-stamped lines,
and a shared doorbell so that one thread can wait for either board without polling."""

from __future__ import annotations

import logging
import math
import threading
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass, fields
from typing import Any, Callable, Optional

from .. import _validation as check
from ..exceptions import HardwareError, InvalidParameterError, PortLost
from .clock import Clock, Deadline, WallClock
from .settings import HardwareSettings

__all__ = ["Line", "LineCounters", "LineReader", "open_port", "parse_int", "wait_for_input"]

#: Longest a write of a few bytes may take [s, wall time: pyserial's write timeout].
WRITE_TIMEOUT = 10.0
#: How long one blocking read waits [s, wall time: the OS's read timeout] before the reader
#: thread looks at its stop flag again; data wakes it at once.
READ_TIMEOUT = 0.1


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


@dataclass(frozen=True)
class Line:
    """One complete, non-blank line: arrival time ``t`` [s, host clock], ``text`` (ASCII, without
    line end, ``\\r`` removed, stripped) and ``raw`` (the bytes before ``\\n``, as received)."""

    t: float
    text: str
    raw: bytes


def parse_int(text: str) -> Optional[int]:
    """The integer a line's ``text`` spells, or None if it spells none."""
    check.text("text", text)
    try:
        return int(text)
    except ValueError:
        return None


def open_port(name: str, url: str, settings: HardwareSettings) -> tuple[Any, tuple[type[BaseException], ...]]:
    """Opens ``url`` (a device path or any pyserial URL) 8N1 with blocking reads of at most
    ``READ_TIMEOUT``; returns the port and the exception types its failures raise."""
    check.text("name", name)
    _url(url)
    check.instance("settings", settings, HardwareSettings, "a tripedal.HardwareSettings")
    import serial  # here, so that importing tripedal does not import pyserial

    errors: tuple[type[BaseException], ...] = (OSError,)
    try:  # termios raises its own error type (not OSError) when a pty vanishes
        import termios

        errors = (OSError, termios.error)
    except ImportError:  # pragma: no cover - Windows
        pass
    try:
        port = serial.serial_for_url(
            url,
            baudrate=settings.baudrate,
            bytesize=8,
            parity="N",
            stopbits=1,
            timeout=READ_TIMEOUT,
            # generous: pyserial checks this after the write returns, so a thread that waited
            # long for the interpreter lock on a busy machine fails a write that succeeded
            write_timeout=WRITE_TIMEOUT,
            exclusive=settings.exclusive,
        )
    except (serial.SerialException, ValueError, OSError) as e:
        raise HardwareError(
            f"cannot open the {name} port {url!r}: {e} (is the name right, the board plugged in, and no other program using it?)"
        ) from e
    return port, errors


class LineReader:
    """Reads one port in a daemon thread and keeps its complete lines, oldest first.

    ``name`` ("motor board") and ``url`` appear in messages; ``port`` is an open pyserial port
    whose failures raise ``errors``; ``clock`` stamps each line on arrival; ``bell`` (a
    ``threading.Condition``, shared between the readers a thread waits on) is notified on every
    arrival and failure; ``logger`` gets every line in and every write out at debug level.
    A port failure is kept and raised as :class:`PortLost` by the next call that reads.
    """

    def __init__(
        self,
        name: str,
        url: str,
        port: Any,
        errors: tuple[type[BaseException], ...],
        clock: Clock,
        bell: Optional[threading.Condition] = None,
        logger: Optional[logging.Logger] = None,
    ) -> None:
        check.text("name", name)
        check.text("url", url)
        check.protocol("port", port, ("read", "write", "flush", "close"), "an open pyserial port")
        if not (isinstance(errors, tuple) and all(isinstance(e, type) and issubclass(e, BaseException) for e in errors)):
            raise InvalidParameterError.of("errors", errors, "a tuple of exception types")
        _clock(clock, optional=False)
        _bell(bell)
        if logger is not None:
            check.instance("logger", logger, logging.Logger, "a logging.Logger or None")
        self.name = name
        self.url = url
        self.port = port
        self.errors = errors
        self.clock = clock
        self.bell = bell if bell is not None else threading.Condition()
        self.logger = logger if logger is not None else logging.getLogger("tripedal.hardware")
        self.counters = LineCounters()
        #: Arrival time [s, host clock] of the last byte received (also of a partial line).
        self.last_rx = clock.now()
        self._buf = bytearray()
        self._lines: deque[Line] = deque()
        self._failure: Optional[BaseException] = None
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name=f"tripedal {name} reader", daemon=True)
        self._thread.start()

    def _lost(self, exc: BaseException) -> PortLost:
        return PortLost(f"{self.name} port {self.url} failed ({exc}): was the cable unplugged or the board powered off?")

    def _run(self) -> None:
        while not self._stop.is_set():
            try:
                data = self.port.read(1)  # blocks until a byte or READ_TIMEOUT
                if data:
                    waiting = self.port.in_waiting
                    if waiting:
                        data += self.port.read(waiting)
            except self.errors as e:
                if not self._stop.is_set():
                    with self.bell:
                        self._failure = e
                        self.bell.notify_all()
                return
            if data:
                self._received(data, self.clock.now())

    def _received(self, data: bytes, t: float) -> None:
        with self.bell:
            self.last_rx = t
            self._buf.extend(data)
            while (i := self._buf.find(b"\n")) >= 0:
                raw = bytes(self._buf[:i])
                del self._buf[: i + 1]
                self.logger.debug("%s in  t=%.4f %r", self.name, t, raw + b"\n")
                body = raw[:-1] if raw.endswith(b"\r") else raw
                self.counters.stray_cr += body.count(b"\r")
                text = body.replace(b"\r", b"").decode("ascii", errors="replace").strip()
                self.counters.lines += 1
                if not text:
                    self.counters.blank += 1
                    continue
                self._lines.append(Line(t, text, raw))
            self.bell.notify_all()

    def _raise_failure(self) -> None:
        if self._failure is not None and not self._lines:
            raise self._lost(self._failure) from self._failure

    def has_input(self) -> bool:
        """True if a line or a failure is waiting (call with ``bell`` held or not)."""
        return bool(self._lines) or self._failure is not None

    def skip(self, line: Line) -> None:
        """Counts a line the protocol has no place for: stray text or an unexpected number."""
        check.instance("line", line, Line, "a tripedal.hardware.Line")
        if parse_int(line.text) is None:
            self.counters.non_numeric += 1
        else:
            self.counters.unexpected += 1

    def pop(self) -> Optional[Line]:
        """The oldest line not yet taken, or None; raises PortLost once the port failed and every
        line received before is taken."""
        with self.bell:
            if self._lines:
                return self._lines.popleft()
            self._raise_failure()
            return None

    def wait_for(self, accept: Callable[[Line], bool], deadline: Deadline) -> Optional[Line]:
        """Takes lines until one is accepted and returns it (the others are skipped and counted),
        or None at ``deadline``."""
        check.callback("accept", accept, "a function of a Line returning True or False")
        check.instance("deadline", deadline, Deadline, "a tripedal.hardware.Deadline")
        while True:
            while (line := self.pop()) is not None:
                if accept(line):
                    return line
                self.skip(line)
            if deadline.expired():
                return None
            wait_for_input(self.bell, (self,), deadline.remaining())

    def end_partial(self) -> None:
        """Drops an unterminated fragment (counted) so the next line starts clean."""
        with self.bell:
            if self._buf:
                self.counters.partial += 1
                self._buf.clear()

    def discard_input(self) -> list[Line]:
        """Drops a partial line and every line not yet taken; returns the lines. The OS buffer is
        left alone: the reader thread empties it as bytes arrive, and flushing it under the
        thread's blocking read makes pyserial take the vanished bytes for a lost port."""
        with self.bell:
            self._raise_failure()
            dropped = list(self._lines)
            self._lines.clear()
            if self._buf:
                self.counters.partial += 1
                self._buf.clear()
        return dropped

    def write(self, data: bytes) -> float:
        """Writes ``data`` and waits until it is out; returns the time it was handed over [s, host clock]."""
        check.instance("data", data, (bytes, bytearray), "bytes")  # type: ignore[arg-type]
        self.logger.debug("%s out t=%.4f %r", self.name, self.clock.now(), data)
        try:
            self.port.write(data)
            self.port.flush()
        except self.errors as e:
            raise self._lost(e) from e
        return self.clock.now()

    def close(self) -> None:
        """Stops the reader thread and closes the port (idempotent; a vanished port is fine)."""
        self._stop.set()
        cancel = getattr(self.port, "cancel_read", None)
        if cancel is not None:
            try:
                cancel()
            except Exception:  # the port may be gone; READ_TIMEOUT ends the read anyway
                pass
        if self._thread is not threading.current_thread():
            self._thread.join(timeout=2 * READ_TIMEOUT + 1.0)
        try:
            self.port.close()
        except self.errors:
            pass  # already gone; nothing left to release


def _url(url: Any) -> str:
    if not isinstance(url, str) or not url:
        raise InvalidParameterError.of("url", url, "a port name (a device path such as /dev/ttyACM0, or a pyserial URL)")
    return url


def _clock(clock: Any, optional: bool = True) -> Optional[Clock]:
    if clock is None and optional:
        return None
    return check.protocol("clock", clock, ("now", "sleep"), "a clock (now() [s], sleep(seconds))" + (" or None" if optional else ""))  # type: ignore[no-any-return]


def _bell(bell: Any, optional: bool = True) -> None:
    if not (bell is None and optional):
        check.instance("bell", bell, threading.Condition, "a threading.Condition" + (" or None" if optional else ""))


def connect(
    name: str,
    url: str,
    settings: Optional[HardwareSettings],
    clock: Optional[Clock],
    bell: Optional[threading.Condition],
    logger: logging.Logger,
) -> tuple[HardwareSettings, Clock, float, LineReader]:
    """Opens board ``name``'s port (which resets the board) and starts its reader: the settings
    and clock in use (defaults filled in), the time the port was opened [s, host clock] and
    the reader."""
    _url(url)
    if settings is not None:
        check.instance("settings", settings, HardwareSettings, "a tripedal.HardwareSettings or None")
    _bell(bell)
    settings = settings if settings is not None else HardwareSettings()
    clock = _clock(clock) or WallClock()
    port, errors = open_port(name, url, settings)
    opened_at = clock.now()
    return settings, clock, opened_at, LineReader(name, url, port, errors, clock, bell, logger)


def wait_for_input(bell: threading.Condition, readers: Sequence[LineReader], timeout: float) -> None:
    """Blocks until one of ``readers`` (all sharing ``bell``) has a line or a failure, or
    ``timeout`` [s] has passed. The condition's wait runs on wall time."""
    _bell(bell, optional=False)
    if not (isinstance(readers, (list, tuple)) and all(isinstance(r, LineReader) for r in readers)):
        raise InvalidParameterError.of("readers", readers, "a sequence of tripedal.hardware.LineReader")
    timeout = check.real("timeout", timeout, "s")
    if math.isnan(timeout):  # <= 0: the time is up, no wait; inf: no timeout
        raise InvalidParameterError.of("timeout", timeout, "a number [s] (<= 0: no wait, inf: no timeout)")
    with bell:
        if timeout > 0 and not any(r.has_input() for r in readers):
            bell.wait(min(timeout, threading.TIMEOUT_MAX))  # inf (a deadline that never expires) is allowed
