"""The host's clock and the one deadline helper every wait of the drivers goes through.

The drivers and the virtual robot take a :class:`Clock` so that a test can drive time itself;
:class:`WallClock` (the default) is ``time.monotonic`` and ``time.sleep``. Transport timeouts
(``boot_timeout``, ``frame_gap``, ...) are seconds of this clock; robot durations are divided by
``speed`` first. What must stay on real wall time whatever the clock is marked where it is done
(the OS's blocking reads and the log's epoch stamps).
"""

from __future__ import annotations

import time
from typing import Optional, Protocol

from .. import _validation as check
from ..exceptions import InvalidParameterError

__all__ = ["Clock", "Deadline", "WallClock"]


class Clock(Protocol):
    """A monotonic clock: ``now()`` [s] from an arbitrary origin, ``sleep(seconds)`` [s]."""

    def now(self) -> float: ...

    def sleep(self, seconds: float) -> None: ...


class WallClock:
    """``time.monotonic`` and ``time.sleep``."""

    def now(self) -> float:
        return time.monotonic()

    def sleep(self, seconds: float) -> None:
        if seconds > 0:
            time.sleep(seconds)


class Deadline:
    """A point in time ``seconds`` [s] after ``start`` (default: now) on ``clock``.

    ``math.inf`` seconds never expires. :meth:`remaining` is what a blocking wait may take.
    """

    def __init__(self, clock: Clock, seconds: float, start: Optional[float] = None) -> None:
        check.protocol("clock", clock, ("now", "sleep"), "a clock (now() [s], sleep(seconds))")
        if not check.real("seconds", seconds, "s") >= 0.0:
            raise InvalidParameterError.of("seconds", seconds, "a number >= 0 (inf: never expires) [s]")
        if start is not None:
            start = check.finite("start", start, "s")
        self.clock = clock
        self.seconds = seconds
        self.at = (clock.now() if start is None else start) + seconds

    def remaining(self) -> float:
        """Seconds left [s], never negative."""
        return max(0.0, self.at - self.clock.now())

    def expired(self) -> bool:
        return self.clock.now() >= self.at
