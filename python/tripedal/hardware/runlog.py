"""The run log: one CSV row per camera sample, command, ready line, outcome and event, flushed
as written; and :func:`read_run_log` to read it back (no pyserial needed)."""

from __future__ import annotations

import contextlib
import csv
import io
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any, Optional, Union

import numpy as np

from .. import _validation as check
from ..exceptions import DataFileError

__all__ = ["LOG_COLUMNS", "LOG_KINDS", "RunLog", "RunRecord", "default_log_name", "read_run_log", "write_follow_log"]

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
_REQUIRED = ("kind", "t_s", "x_m", "y_m", "xi_rad", "a1_deg", "a2_deg", "a3_deg", "target_x_m", "target_y_m", "message")


def default_log_name(attempt: int = 1) -> Path:
    """``tripedal-run-DATE-TIME.csv`` in the working directory, ``-2``, ``-3``, ... for later attempts."""
    attempt = check.integer("attempt", attempt, minimum=1)
    stem = time.strftime("tripedal-run-%Y%m%d-%H%M%S")
    return Path(f"{stem}.csv" if attempt == 1 else f"{stem}-{attempt}.csv")


class RunLog:
    """CSV log, one row per camera sample, command, ready line, outcome and event, flushed as
    written (a crash loses nothing already measured). ``wall_s`` is seconds since the epoch,
    ``t_s`` the plant time [s]; empty cells are fields a row kind does not have.

    The file is created exclusively: an existing ``path`` is refused (:class:`DataFileError`)
    unless ``overwrite``; without a ``path`` the name is :func:`default_log_name`, with a
    suffix if taken, so two runs never share a file. ``defer`` checks the name now and creates
    the file at :meth:`open` (:class:`~tripedal.hardware.HardwarePlant` does so once both
    ports are locked, so that a run that cannot get the ports leaves every file alone).
    """

    def __init__(self, path: Optional[Union[str, Path]] = None, *, overwrite: bool = False, defer: bool = False) -> None:
        self.overwrite = check.flag("overwrite", overwrite)
        defer = check.flag("defer", defer)
        self._requested = check.input_path("path", path) if path is not None else None
        #: The file's path (None until a default name is chosen at :meth:`open`).
        self.path: Optional[Path] = self._requested
        self._file: Optional[IO[str]] = None
        self._writer: Optional[csv.DictWriter[str]] = None
        self.check()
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
            raise DataFileError(p, "exists already: a run log is never overwritten (choose another name, or pass --overwrite)")
        if not p.parent.is_dir():
            raise DataFileError(p, f"its directory {str(p.parent)!r} does not exist")

    @property
    def is_open(self) -> bool:
        return self._file is not None

    def open(self) -> Path:
        """Creates the file and writes the header (idempotent); returns its path."""
        if self._file is not None:
            assert self.path is not None
            return self.path
        if self._requested is not None:
            self.check()
            self._file = self._create(self._requested, "w" if self.overwrite else "x")
            self.path = self._requested
        else:
            attempt = 1
            while self._file is None:
                name = default_log_name(attempt)
                try:
                    self._file = open(name, "x", newline="", encoding="utf-8")
                except FileExistsError:
                    attempt += 1
                except OSError as e:
                    raise DataFileError(name, f"cannot be created: {e.strerror}") from e
                self.path = name
        self._writer = csv.DictWriter(self._file, fieldnames=LOG_COLUMNS, extrasaction="raise")
        self._writer.writeheader()
        self._file.flush()
        assert self.path is not None
        return self.path

    @staticmethod
    def _create(path: Path, mode: str) -> IO[str]:
        try:
            return open(path, mode, newline="", encoding="utf-8")
        except FileExistsError:
            raise DataFileError(path, "exists already: a run log is never overwritten (choose another name, or pass --overwrite)") from None
        except OSError as e:
            raise DataFileError(path, f"cannot be created: {e.strerror}") from e

    def write_targets(self, targets: Any) -> None:
        """One ``target`` row per waypoint of ``targets`` [m], shape (m, 2), numbered from 1."""
        for i, (tx, ty) in enumerate(check.points("targets", targets)):
            self.write("target", target=i + 1, target_x_m=float(tx), target_y_m=float(ty))

    def write_control(self, record: Any) -> None:
        """The ``control`` row of a :class:`~tripedal.control.CommandRecord`: the pose it used,
        its target, the signed line error and the unrounded amplitudes."""
        from ..control import CommandRecord

        check.instance("record", record, CommandRecord, "a tripedal.control.CommandRecord")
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
        from :data:`LOG_COLUMNS` -> value) and flushes it."""
        check.choice("kind", kind, LOG_KINDS)
        check.keywords("RunLog.write", values, (c for c in LOG_COLUMNS if c not in ("kind", "wall_s")))
        if self._writer is None or self._file is None:
            self.open()
        assert self._writer is not None and self._file is not None
        row = {k: ("" if v is None else (f"{v:.9g}" if isinstance(v, float) else v)) for k, v in values.items()}
        row["kind"] = kind
        row["wall_s"] = f"{time.time():.6f}"  # epoch wall time for people, whatever the host clock is
        self._writer.writerow(row)
        self._file.flush()

    def close(self) -> None:
        if self._file is not None and not self._file.closed:
            self._file.close()

    def __enter__(self) -> RunLog:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()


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
    ``control`` row per command, and a closing ``event`` with the status. Returns the path."""
    import math

    from ..control import FollowResult

    check.instance("result", result, FollowResult, "a tripedal.FollowResult")
    log = RunLog(path, overwrite=overwrite)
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
    return log.path
