"""Waiting for a future without missing Ctrl-C.

The operating system delivers SIGINT to any thread of the process; Python runs its handler only
in the main thread, at its next bytecode. A main thread blocked in ``future.result()`` would see
Ctrl-C only when the future completes (a whole run or chunk later), so it waits in short slices.
"""

from __future__ import annotations

from concurrent.futures import Future, wait
from typing import TypeVar

__all__ = ["POLL_S", "result"]

T = TypeVar("T")

#: Longest the main thread sleeps between looks at pending signals [s].
POLL_S = 0.05


def result(future: Future[T]) -> T:
    """``future.result()``, waiting in slices of :data:`POLL_S` so that Ctrl-C delivered to
    another thread is raised here within a slice."""
    while not future.done():
        wait([future], timeout=POLL_S)
    return future.result()
