"""The run log: one CSV row per camera sample, command, ready line, outcome and event, handed
to the OS as written, in a file locked against other runs; and :func:`read_run_log` to read
it back (no pyserial needed)."""

from __future__ import annotations

import contextlib
import csv
import errno
import io
import logging
import os
import stat
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Optional, Protocol, Union, runtime_checkable

import numpy as np

from .. import _extensions
from .. import _validation as check
from ..exceptions import DataFileError, InvalidParameterError
from .rescue import check_space, save_elsewhere

try:
    import fcntl
except ImportError:  # pragma: no cover - Windows: the log is not locked
    fcntl = None  # type: ignore[assignment]

__all__ = ["LOG_COLUMNS", "LOG_KINDS", "RunLog", "RunRecord", "default_log_name", "read_run_log", "write_follow_log"]


@runtime_checkable
class _ControlRecord(Protocol):
    """What a ``control`` row is written from: a :class:`tripedal.control.CommandRecord`, named by
    its attributes so that the run log (beside the controllers, not above them) need not import them."""

    t: float
    index: int
    x: float
    y: float
    xi: float
    target_index: int
    target: Any
    step: Any


@runtime_checkable
class _FollowRecord(Protocol):
    """What :func:`write_follow_log` writes: a :class:`tripedal.FollowResult`, by its attributes."""

    path: Any
    samples: Any
    commands: Any
    status: Any
    message: Any


#: Columns of the run log. ``kind`` is one of: ``target`` (a waypoint: index, target_x/y),
#: ``sample`` (a valid pose: t, x, y, xi, blocks, residual), ``rejected`` (a frame without a
#: valid pose: t, blocks, message), ``command`` (amplitudes sent: t, a1..a3, command index,
#: sent = 1), ``ready`` (every ready line the motor board printed: t, command index; completed =
#: 1 if it ended that command, 0 for a line that came too early or while the board was idle,
#: whose message says so), ``outcome`` (one per command sent, once it is settled: sent,
#: acknowledged = 1 if the board printed a ready or boot line for it, completed = 1 if it ran
#: the command in full, and why in the message), ``event`` (boot, reboot, reached, error,
#: stop: message), ``control`` (a controller decision: the pose it used, target, signed line
#: error, the unrounded amplitudes). ``tripedal run`` writes ``target``, ``control`` and its
#: own events.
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
    "sent",
    "acknowledged",
    "completed",
    "message",
)
#: The values of a log row's ``kind`` column.
LOG_KINDS = ("target", "sample", "rejected", "command", "ready", "outcome", "event", "control")
logger = logging.getLogger("tripedal.hardware")

_REQUIRED = ("kind", "t_s", "x_m", "y_m", "xi_rad", "a1_deg", "a2_deg", "a3_deg", "target_x_m", "target_y_m", "message")


def default_log_name(attempt: int = 1) -> Path:
    """``tripedal-run-DATE-TIME.csv`` in the working directory, ``-2``, ``-3``, ... for later attempts."""
    attempt = check.integer("attempt", attempt, minimum=1)
    stem = time.strftime("tripedal-run-%Y%m%d-%H%M%S")
    return Path(f"{stem}.csv" if attempt == 1 else f"{stem}-{attempt}.csv")


def _exists_already(path: Path) -> DataFileError:
    return DataFileError(path, "exists already: a run log is never overwritten (choose another name, or pass --overwrite)")


class RunLog:
    """CSV log, one row per camera sample, command, ready line, outcome and event, each handed
    to the OS as it is written (a crash loses nothing already measured). ``wall_s`` is seconds
    since the epoch, ``t_s`` the plant time [s]; empty cells are fields a row kind does not have.

    The file is taken when the log is made, before any port is opened: created exclusively (an
    existing ``path`` is refused with :class:`DataFileError` unless ``overwrite``; without a
    ``path`` the name is :func:`default_log_name`, with a suffix if taken), and locked
    (``flock``, held until :meth:`close`), so a log another run holds is refused, never
    truncated. A missing or read-only folder, a device or FIFO, a disk with less than
    :data:`~tripedal.hardware.rescue.MIN_FREE_BYTES` free are refused the same way.
    ``defer`` writes the header (and, with ``overwrite``, empties the old file) only at
    :meth:`open`; :class:`~tripedal.hardware.HardwarePlant` calls it once both ports are
    locked, so a run that cannot get the ports leaves an existing file as it was, and removes
    the empty file it created. Where the OS has no ``flock`` (Windows) the file is not locked.

    A row that cannot be written (disk full) is kept and written with the next row that can
    be; at :meth:`close`, if rows are still unwritten or the file was removed meanwhile, the
    whole log is saved under a new name (:func:`~tripedal.hardware.rescue.save_elsewhere`):
    ``rescued_to`` is that name and ``write_error`` says what happened (None while the log at
    ``path`` is whole). ``live=False`` is for a log written after the fact (a finished simulated
    run, whose data is still in memory): a row that cannot be written raises DataFileError at
    once, and nothing is kept or saved elsewhere.
    """

    def __init__(self, path: Optional[Union[str, Path]] = None, *, overwrite: bool = False, defer: bool = False, live: bool = True) -> None:
        self.overwrite = check.flag("overwrite", overwrite)
        defer = check.flag("defer", defer)
        self._live = check.flag("live", live)
        self._requested = check.input_path("path", path) if path is not None else None
        #: The file's path (chosen when the log is made).
        self.path: Optional[Path] = self._requested
        #: What went wrong writing the log at ``path`` (None while every row is there).
        self.write_error: Optional[str] = None
        #: Where the whole log was saved when it could not be kept whole at ``path``.
        self.rescued_to: Optional[Path] = None
        self._os_error: Optional[str] = None  # the OS's first refusal, e.g. "No space left on device"
        self._file: Optional[io.FileIO] = None
        self._absolute: Optional[Path] = None  # the file where it was taken, whatever the working directory is later
        self._created = False  # this log created the file (and removes it if never opened)
        self._opened = False  # the header is written
        self._unwritten = bytearray()  # rows the OS refused so far (disk full), oldest first
        self._row = io.StringIO(newline="")
        self._csv = csv.DictWriter(self._row, fieldnames=LOG_COLUMNS, extrasaction="raise")
        self.check()
        self._take()
        if not defer:
            self.open()

    def check(self) -> None:
        """Raises DataFileError if the file could not be created: it exists (and not ``overwrite``),
        is a directory, or its directory does not exist."""
        p = self._requested
        if p is None or self._file is not None:
            return
        if p.is_dir():
            raise DataFileError(p, "is a directory, not a log file name")
        if p.exists() and not self.overwrite:
            raise _exists_already(p)
        if not p.parent.is_dir():
            raise DataFileError(p, f"its directory {str(p.parent)!r} does not exist")

    def _take(self) -> None:
        """Creates or opens the file without truncating it, and locks it."""
        attempt = 1
        for _ in range(100):
            path = self._requested if self._requested is not None else default_log_name(attempt)
            exclusive = self._requested is None or not self.overwrite
            try:
                fd = os.open(path, os.O_RDWR | os.O_CREAT | _O_NONBLOCK | _O_CLOEXEC | _O_BINARY | (os.O_EXCL if exclusive else 0), 0o666)
            except FileExistsError:
                if self._requested is not None:
                    raise _exists_already(path) from None
                attempt += 1
                continue
            except FileNotFoundError:
                raise DataFileError(path, f"its directory {str(path.parent)!r} does not exist") from None
            except OSError as e:
                raise DataFileError(path, f"cannot be created: {e.strerror or e}") from None
            created = exclusive
            file = io.FileIO(fd, "r+", closefd=True)
            if not stat.S_ISREG(os.fstat(fd).st_mode):
                file.close()
                raise DataFileError(path, "is not a regular file (a device, FIFO or socket): a run log is written to a file")
            if _O_NONBLOCK:
                fcntl.fcntl(fd, fcntl.F_SETFL, fcntl.fcntl(fd, fcntl.F_GETFL) & ~_O_NONBLOCK)
            try:
                _lock(fd, path, created)
            except DataFileError:
                file.close()
                if self._requested is not None:
                    raise
                attempt += 1  # a default name another run took at the same moment
                continue
            if not _same_file(fd, path):  # unlinked by the run that held it, between our open and lock
                file.close()
                continue
            try:
                check_space(path, path.parent)
            except DataFileError:
                if created:
                    _remove(path)
                file.close()
                raise
            self._file, self._created, self.path, self._absolute = file, created, path, Path(os.path.abspath(path))
            return
        raise DataFileError(self._requested or default_log_name(attempt), "could not be taken: it kept being replaced")

    @property
    def is_open(self) -> bool:
        return self._opened and self._file is not None

    def open(self) -> Path:
        """Writes the header, after emptying the file if it existed (idempotent); returns its path."""
        assert self.path is not None
        if self._opened:
            return self.path
        if self._file is None:
            raise DataFileError(self.path, "the run log is closed")
        try:
            os.ftruncate(self._file.fileno(), 0)  # empty when created; the old run's log with overwrite
        except OSError as e:
            raise DataFileError(self.path, f"cannot be emptied: {e.strerror or e}") from None
        self._opened = True
        self._csv.writeheader()
        self._emit()
        return self.path

    def write_targets(self, targets: Any) -> None:
        """One ``target`` row per waypoint of ``targets`` [m], shape (m, 2), numbered from 1."""
        for i, (tx, ty) in enumerate(check.points("targets", targets)):
            self.write("target", target=i + 1, target_x_m=float(tx), target_y_m=float(ty))

    def write_control(self, record: Any) -> None:
        """The ``control`` row of a :class:`~tripedal.control.CommandRecord`: the pose it used,
        its target, the signed line error and the unrounded amplitudes."""
        if not isinstance(record, _ControlRecord):
            raise InvalidParameterError.of("record", record, "a tripedal.control.CommandRecord")
        s = record.step
        self.write(
            "control",
            t_s=record.t,
            command=record.index + 1,
            x_m=record.x,
            y_m=record.y,
            xi_rad=record.xi,
            target=record.target_index + 1,
            target_x_m=float(record.target[0]),
            target_y_m=float(record.target[1]),
            error_m=s.error_m,
            a1_deg=s.amplitudes_deg[0],
            a2_deg=s.amplitudes_deg[1],
            a3_deg=s.amplitudes_deg[2],
            message=f"theta_D {s.theta_d_deg:.1f} deg, correction {s.correction_deg:.1f} deg, theta_PI {s.theta_pi_deg:.1f} deg",
        )

    def write(self, kind: str, **values: Any) -> None:
        """Appends one row of ``kind`` (one of :data:`LOG_KINDS`) with ``values`` (column name
        from :data:`LOG_COLUMNS` -> value) and hands it to the OS."""
        check.choice("kind", kind, LOG_KINDS)
        check.keywords("RunLog.write", values, (c for c in LOG_COLUMNS if c not in ("kind", "wall_s")))
        if not self._opened:
            self.open()
        row = {k: ("" if v is None else (f"{v:.9g}" if isinstance(v, float) else v)) for k, v in values.items()}
        row["kind"] = kind
        row["wall_s"] = f"{time.time():.6f}"  # epoch wall time for people, whatever the host clock is
        self._csv.writerow(row)
        self._emit()

    def _emit(self) -> None:
        """Writes the formatted rows and any the OS refused before; what it refuses again is kept."""
        self._unwritten += self._row.getvalue().encode("utf-8")
        self._row.seek(0)
        self._row.truncate()
        if self._file is None:
            raise DataFileError(self.path, "the run log is closed")
        try:
            while self._unwritten:
                n = self._write_some(self._unwritten)
                del self._unwritten[:n]
        except OSError as e:
            if not self._live:
                self.write_error = f"{self.path}: cannot be written ({e.strerror or e})"
                raise DataFileError(self.path, f"cannot be written ({e.strerror or e})") from None
            if self.write_error is None:
                self._os_error = str(e.strerror or e)
                self.write_error = f"{self.path}: cannot be written ({self._os_error})"
                logger.warning("%s; the rows are kept and written once they can be (or saved elsewhere at the end)", self.write_error)

    def _write_some(self, data: bytearray) -> int:
        """One write of the OS: how many bytes of ``data`` it took (raises OSError when it took none)."""
        assert self._file is not None
        n = self._file.write(data)
        if not n:
            raise OSError(errno.EIO, "the OS took no bytes")
        return n

    def close(self) -> None:
        """Releases the file (idempotent). A file created but never opened is removed; a log
        whose rows could not all be written, or that was removed meanwhile, is saved whole
        elsewhere (``rescued_to``, ``write_error``)."""
        file = self._file
        if file is None:
            return
        try:
            if not self._opened:
                where = self._absolute
                if self._created and where is not None and _same_file(file.fileno(), where) and os.fstat(file.fileno()).st_size == 0:
                    _remove(where)  # still locked and empty: no other run is using it
                return
            if not self._live and self.write_error is not None:
                return  # refused at the failed row; the caller has the data
            self._emit()
            if self._unwritten:
                self._rescue(f"{len(self._unwritten)} bytes of it could not be written ({self.write_error})")
            elif self._absolute is not None and not _same_file(file.fileno(), self._absolute):
                self._rescue("it was removed or replaced while the run wrote it")
            else:
                self.write_error = None
        finally:
            self._file = None
            file.close()  # releases the lock

    def _rescue(self, problem: str) -> None:
        if not self._live:  # an export: its caller still holds the data and is told
            self.write_error = f"run log {self.path}: {problem}"
            return
        assert self._file is not None and self.path is not None and self._absolute is not None
        fd = self._file.fileno()
        size = os.fstat(fd).st_size
        chunks, offset = [], 0
        while offset < size:
            chunk = os.pread(fd, size - offset, offset) if hasattr(os, "pread") else _read_at(fd, offset, size - offset)
            if not chunk:
                break
            chunks.append(chunk)
            offset += len(chunk)
        data = b"".join(chunks) + bytes(self._unwritten)
        saved, errors = save_elsewhere(lambda p: p.write_bytes(data), self._absolute)
        self.rescued_to = saved
        if saved is not None:
            self.write_error = f"run log {self.path}: {problem}; the whole log ({len(data)} bytes) is saved as {saved}"
            self._unwritten.clear()
        else:
            self.write_error = f"run log {self.path}: {problem}; it could not be saved elsewhere either ({'; '.join(errors)})"
        logger.info("%s", self.write_error)  # write_error is the caller's to report

    def __enter__(self) -> RunLog:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()


_O_NONBLOCK = getattr(os, "O_NONBLOCK", 0)  # opening a FIFO must not wait for a reader
_O_CLOEXEC = getattr(os, "O_CLOEXEC", 0)  # child processes (the live view) do not hold the lock
_O_BINARY = getattr(os, "O_BINARY", 0)


def _lock(fd: int, path: Path, created: bool) -> None:
    """Locks ``fd`` exclusively without waiting; a file another process holds raises DataFileError."""
    if fcntl is None:
        return
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        raise DataFileError(
            path, "is in use by another run (another process holds its lock): a live run log is never replaced; choose another name"
        ) from None
    except OSError as e:  # a file system without locks (some network mounts)
        if not created:
            raise DataFileError(path, f"cannot be locked ({e.strerror or e}), so it is not replaced: choose another name") from None
        logger.warning("run log %s cannot be locked (%s); it is a new file, carrying on", path, e.strerror or e)


def _same_file(fd: int, path: Path) -> bool:
    """``path`` still names the open file ``fd``."""
    try:
        a, b = os.fstat(fd), os.stat(path)
    except OSError:
        return False
    return (a.st_dev, a.st_ino) == (b.st_dev, b.st_ino)


def _remove(path: Path) -> None:
    try:
        path.unlink()
    except OSError:
        pass  # a file left empty is harmless


def _read_at(fd: int, offset: int, n: int) -> bytes:
    os.lseek(fd, offset, os.SEEK_SET)
    return os.read(fd, n)


@dataclass(frozen=True)
class RunRecord:
    """A run log read back. ``samples`` (n, 4): t [s], x, y [m], xi [rad] of every valid pose;
    ``targets`` (m, 2) [m]; ``commands`` (k, 4): t [s] and the amplitudes sent a1..a3 [deg];
    ``outcomes`` (k', 4) integers: command index, sent, acknowledged, completed (0/1), one per
    settled command; ``rejected_t`` (r,) [s]: times of rejected frames; ``events``: (t [s],
    message) pairs; ``reached_t`` (j,) [s]: times of the ``reached target`` events;
    ``command_ends`` (k,): index into ``samples`` of the first sample taken after each ready
    line that ended a command (the pose at rest); ``stray_ready`` (s,) [s]: times of ready
    lines that ended no command."""

    samples: np.ndarray
    targets: np.ndarray
    commands: np.ndarray
    outcomes: np.ndarray
    rejected_t: np.ndarray
    events: list[tuple[float, str]]
    reached_t: np.ndarray
    command_ends: np.ndarray
    stray_ready: np.ndarray


@contextlib.contextmanager
def _field_limit(size: int) -> Iterator[None]:
    """The csv module's longest field (128 KiB by default, a global setting) raised to ``size``
    characters while a file of that size is read, then restored."""
    old = csv.field_size_limit()
    csv.field_size_limit(max(old, size))
    try:
        yield
    finally:
        csv.field_size_limit(old)


def read_run_log(path: Union[str, Path]) -> RunRecord:
    """Reads a :class:`RunLog` CSV (a regular file of at most ``tripedal._files.TEXT_BUDGET``
    bytes; rows end only at the CSV's own line ends, so a message may hold any character); a
    missing, unreadable or special file, missing columns, a row of the wrong length, a stray
    quote, an unknown row kind or a bad number raises
    :class:`~tripedal.exceptions.DataFileError` naming the file (and the line)."""
    from .._files import TEXT_BUDGET, read_text

    path = check.input_path("path", path)
    text = read_text(path, TEXT_BUDGET)
    # Rows end at the line ends the csv module writes; a message may hold any other character
    # (U+2028, U+0085, form feeds), which str.splitlines would take for line ends.
    # strict: a stray quote (a damaged file) is an error, not a field swallowing the rest of the log
    reader = csv.DictReader(io.StringIO(text, newline=""), strict=True)
    try:
        with _field_limit(len(text)):
            rows = list(reader)
    except csv.Error as e:
        raise DataFileError(path, f"line {reader.line_num}: is not a CSV row ({e})") from None
    missing = [c for c in _REQUIRED if c not in (reader.fieldnames or ())]
    if missing:
        raise DataFileError(path, f"is not a tripedal run log: columns {', '.join(missing)} are missing")
    samples: list[list[float]] = []
    targets: list[list[float]] = []
    commands: list[list[float]] = []
    outcomes: list[list[float]] = []
    rejected: list[float] = []
    events: list[tuple[float, str]] = []
    reached: list[float] = []
    readies: list[float] = []
    stray: list[float] = []

    def num(row: dict[str, str], key: str, line: int) -> float:
        try:
            return float(row[key])
        except (TypeError, ValueError, KeyError):
            raise DataFileError(path, f"line {line}: {key} = {row.get(key)!r} is not a number") from None

    for line, row in enumerate(rows, start=2):
        if None in row or None in row.values():
            raise DataFileError(path, f"line {line}: the number of fields is not the header's {len(reader.fieldnames or ())}")
        kind = row["kind"]
        if kind not in LOG_KINDS:
            raise DataFileError(path, f"line {line}: kind {kind!r} is not one of {', '.join(LOG_KINDS)}")
        if kind == "sample":
            samples.append([num(row, k, line) for k in ("t_s", "x_m", "y_m", "xi_rad")])
        elif kind == "ready":
            (stray if row.get("completed") == "0" else readies).append(num(row, "t_s", line))
        elif kind == "target":
            targets.append([num(row, k, line) for k in ("target_x_m", "target_y_m")])
        elif kind == "command":
            commands.append([num(row, k, line) for k in ("t_s", "a1_deg", "a2_deg", "a3_deg")])
        elif kind == "outcome":
            outcomes.append([num(row, k, line) for k in ("command", "sent", "acknowledged", "completed")])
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
    return RunRecord(
        table,
        np.array(targets).reshape(-1, 2),
        np.array(commands).reshape(-1, 4),
        np.array(outcomes, dtype=int).reshape(-1, 4),
        np.array(rejected),
        events,
        np.array(reached),
        ends,
        np.array(stray),
    )


def write_follow_log(result: Any, path: Union[str, Path], overwrite: bool = True) -> Path:
    """Writes a :class:`~tripedal.control.FollowResult` (simulated or not) in the run-log layout
    of ``tripedal run``, so that :func:`read_run_log` and ``tripedal plot-run`` read both: a
    ``target`` row per waypoint, a ``sample`` row per camera sample, a ``command`` and a
    ``control`` row per command, and a closing ``event`` with the status. Returns the path; a
    file that cannot be written whole (a full disk) raises DataFileError, with no copy saved
    elsewhere (the result is still in memory)."""
    import math

    if not isinstance(result, _FollowRecord):
        raise InvalidParameterError.of("result", result, "a tripedal.FollowResult")
    log = RunLog(path, overwrite=overwrite, live=False)
    try:
        log.write_targets(result.path.targets)
        for t, x, y, xi in result.samples:
            log.write("sample", t_s=float(t), x_m=float(x), y_m=float(y), xi_rad=float(xi))
        for c in result.commands:
            amplitudes = {f"a{k + 1}_deg": float(v) for k, v in enumerate(c.step.amplitudes_deg)}
            log.write("command", t_s=c.t, command=c.index + 1, sent=1, **amplitudes)
            log.write_control(c)
        last = float(result.samples[-1, 0]) if len(result.samples) else math.nan
        log.write("event", t_s=last, message=f"{result.status}: {result.message}")
    finally:
        log.close()
    assert log.path is not None
    if log.write_error is not None:
        raise DataFileError(log.path, f"cannot be written ({log._os_error or log.write_error})")
    return log.path


# FollowResult's convenience methods (tripedal.control.loop) forward here through tripedal._extensions.
def _write_follow_csv(result: Any, file: Union[str, Path]) -> Path:
    """``FollowResult.write_csv``: :func:`write_follow_log` to ``file``, checked as a .csv path."""
    return write_follow_log(result, check.output_path("file", file, (".csv",)))


_extensions.register("FollowResult.write_csv", _write_follow_csv)
