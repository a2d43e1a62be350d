"""Paths to follow: target points in the camera's world frame [m], and their geometry.

A path is a sequence of targets; the robot starts wherever it stands, heads for the first target,
and switches to the next target once it is within the reach radius. The first segment is the
line from the start position to the first target, so every builder here places its path
relative to a start at the origin. :func:`line_error` is the controllers' signed cross-track
error, :func:`path_distance` the distance to a polyline by which runs are scored.
"""

from __future__ import annotations

import math
import os
import pathlib
import re
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Union

import numpy as np

from . import _validation as check
from ._files import read_text
from .exceptions import DataFileError, InvalidParameterError, _short

#: Most bytes a path CSV may hold (16 MiB: about a million targets).
MAX_PATH_FILE_BYTES = 16 << 20
#: Largest coordinate [m] a target may have: far beyond any table, and far from where squared
#: distances overflow.
MAX_COORDINATE_M = 1e4

__all__ = ["LETTERS", "WaypointPath", "line_error", "load_csv", "path_distance", "path_from_spec", "polyline", "rectangle", "sine", "text"]


#: A path whose targets span more than this [m] in x or y cannot stay in the camera's view
#: (0.98 m x 0.64 m) and most likely has centimetres given as metres; it is allowed, with a
#: TripedalWarning.
PLAUSIBLE_SPAN_M = 1.0


@dataclass(frozen=True)
class WaypointPath:
    """Target points ``targets`` [m], shape (n, 2), n >= 1, visited in order; ``name`` labels
    figures and logs. Points must be finite, within ``MAX_COORDINATE_M`` of the origin in each
    coordinate, and no two consecutive points may coincide."""

    targets: np.ndarray
    name: str = "path"

    def __post_init__(self) -> None:
        if not isinstance(self.name, str):
            raise InvalidParameterError.of("name", self.name, "a string")
        allowed = "an array of finite numbers, shape (n, 2) with n >= 1 [m]"
        arr = check.float_array("targets", self.targets, allowed, values_per_entry=2).copy()
        if arr.ndim != 2 or arr.shape[1] != 2:
            raise InvalidParameterError(
                f"path {self.name!r}: targets have shape {arr.shape}: allowed is (n, 2) [m]", "targets", str(arr.shape), allowed
            )
        if arr.shape[0] < 1:
            raise InvalidParameterError(f"path {self.name!r}: has no targets: allowed is at least one target", "targets", "[]", allowed)
        bad = np.flatnonzero(~np.isfinite(arr).all(axis=1))
        if bad.size:
            shown = _short(arr[bad[0]].tolist())
            raise InvalidParameterError(f"path {self.name!r}: target {bad[0]} = {shown} is not finite", "targets", shown, allowed)
        far = np.flatnonzero((np.abs(arr) > MAX_COORDINATE_M).any(axis=1))
        if far.size:
            shown = _short(arr[far[0]].tolist())
            raise InvalidParameterError(
                f"path {self.name!r}: target {far[0]} = {shown} is not allowed: coordinates within +-{MAX_COORDINATE_M:g} m",
                "targets",
                shown,
                f"coordinates within +-{MAX_COORDINATE_M:g} m",
            )
        same = np.flatnonzero((np.diff(arr, axis=0) == 0).all(axis=1))
        if same.size:
            k = int(same[0])
            raise InvalidParameterError(
                f"path {self.name!r}: targets {k} and {k + 1} are the same point {arr[k].tolist()}: consecutive targets must differ",
                "targets",
                str(arr[k].tolist()),
                "consecutive targets that differ",
            )
        span = np.ptp(arr, axis=0)
        if np.any(span > PLAUSIBLE_SPAN_M):
            check.unit_slip(
                f"path {self.name!r} spans {span[0]:g} m x {span[1]:g} m, more than the camera's whole view (0.98 m x 0.64 m): "
                f"centimetres given as metres? (paths are in metres: {span.max():g} cm is {span.max() / 100:g} m)",
                stacklevel=4,
            )
        arr.setflags(write=False)
        object.__setattr__(self, "targets", arr)

    def __len__(self) -> int:
        return int(self.targets.shape[0])

    def length(self, start: Sequence[float] = (0.0, 0.0)) -> float:
        """Length [m] of the polyline from ``start`` [m], shape (2,), through all targets."""
        pts = np.vstack([np.array(check.pair("start", start, "m")).reshape(1, 2), self.targets])
        return float(np.hypot(*np.diff(pts, axis=0).T).sum())

    def translated(self, offset: Sequence[float]) -> WaypointPath:
        """The same path shifted by ``offset`` [m], shape (2,)."""
        return WaypointPath(self.targets + np.array(check.pair("offset", offset, "m")).reshape(1, 2), self.name)


def line_error(position: Sequence[float], line_start: Sequence[float], line_end: Sequence[float]) -> float:
    """Signed perpendicular distance [m] from ``position`` to the line from ``line_start`` to
    ``line_end`` (all [m], shape (2,)): positive to the right of the direction of travel."""
    return _line_error(check.pair("position", position, "m"), check.pair("line_start", line_start, "m"), check.pair("line_end", line_end, "m"))


def _line_error(position: Sequence[float], line_start: Sequence[float], line_end: Sequence[float]) -> float:
    # Unchecked: the loop calls it at every camera sample with points it built itself.
    px, py = float(position[0]) - float(line_start[0]), float(position[1]) - float(line_start[1])
    dx, dy = float(line_end[0]) - float(line_start[0]), float(line_end[1]) - float(line_start[1])
    norm = math.hypot(dx, dy)
    if norm == 0.0:
        return 0.0
    return (px * dy - py * dx) / norm


def _points(name: str, value: Any, minimum: int) -> np.ndarray:
    """``value`` as points [m], shape (n, 2), n >= ``minimum``."""
    allowed = f"an array of finite points, shape (n, 2) with n >= {minimum} [m]"
    arr = check.float_array(name, value, allowed, values_per_entry=2)
    if arr.ndim != 2 or arr.shape[1] != 2 or arr.shape[0] < minimum or not np.all(np.isfinite(arr)):
        raise InvalidParameterError.of(name, value, allowed)
    return arr


def path_distance(points: np.ndarray, polyline: np.ndarray) -> np.ndarray:
    """Distance [m] from each of ``points`` [m], shape (n, 2), to the nearest point of the
    polyline through ``polyline`` [m], shape (m, 2), m >= 2; shape (n,)."""
    p = _points("points", points, 1).reshape(-1, 1, 2)
    line = _points("polyline", polyline, 2)
    check.size_budget("points x polyline", check.product(len(p), len(line), 2))
    a, b = line[:-1].reshape(1, -1, 2), line[1:].reshape(1, -1, 2)
    ab = b - a
    denom = np.maximum((ab**2).sum(axis=2), 1e-300)
    u = np.clip(((p - a) * ab).sum(axis=2) / denom, 0.0, 1.0)
    d = p - (a + u[..., None] * ab)
    out: np.ndarray = np.sqrt((d**2).sum(axis=2)).min(axis=1)
    return out


def rectangle(width: float = 0.08, height: float = 0.05) -> WaypointPath:
    """The paper's rectangle of 4 targets, counter-clockwise from a start at the origin:
    ``(w, 0), (w, h), (0, h), (0, 0)`` with ``width`` and ``height`` [m].

    The paper does not give its size; the default 8 cm x 5 cm makes the nominal completion
    time at the measured ~1.4 cm per cycle (minus the 1.5 cm reach radius at each corner)
    about the paper's 16 s without flow.

    >>> from tripedal.paths import rectangle
    >>> path = rectangle()
    >>> path.targets.tolist(), round(path.length(), 2)
    ([[0.08, 0.0], [0.08, 0.05], [0.0, 0.05], [0.0, 0.0]], 0.26)
    """
    w, h = check.positive("width", width, "m"), check.positive("height", height, "m")
    return WaypointPath(np.array([[w, 0.0], [w, h], [0.0, h], [0.0, 0.0]]), name=f"rectangle {100 * w:g} x {100 * h:g} cm")


def polyline(points: Sequence[Sequence[float]], name: str = "polyline") -> WaypointPath:
    """Any polyline of targets [m], shape (n, 2)."""
    empty = isinstance(points, (list, tuple)) and len(points) == 0
    return WaypointPath(np.zeros((0, 2)) if empty else points, name=name)  # type: ignore[arg-type]


def load_csv(file: Union[str, pathlib.Path]) -> WaypointPath:
    """Reads targets [m] from a CSV file: one ``x,y`` pair per line (``;`` also separates).

    Blank lines and ``#`` comments are skipped, a UTF-8 byte-order mark is ignored, and the
    first non-blank line is taken as a header only if it holds no digit (``x_m,y_m``); any
    other line that is not two finite numbers raises DataFileError naming the file and line, as
    does a file that is not a regular file of at most ``MAX_PATH_FILE_BYTES``.
    """
    if not isinstance(file, (str, os.PathLike)) or str(file) == "":
        raise InvalidParameterError.of("file", file, "a CSV file name (str or pathlib.Path)")
    path = pathlib.Path(file)
    text = read_text(path, MAX_PATH_FILE_BYTES, encoding="utf-8-sig")
    points: list[tuple[float, float]] = []
    first = True
    for number, raw in enumerate(re.split(r"\r\n|\r|\n", text), start=1):
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        header_allowed, first = first and not any(c.isdigit() for c in line), False
        if header_allowed:
            continue  # a header such as "x_m,y_m"
        fields = [f.strip() for f in line.replace(";", ",").split(",")]
        shown = _short(raw.strip())
        try:
            values = [float(f) for f in fields]
        except ValueError:
            raise DataFileError(path, f"line {number}: {shown} is not two numbers x,y [m]") from None
        if len(values) != 2:
            raise DataFileError(path, f"line {number}: {shown} has {len(values)} fields: allowed is two (x,y [m])")
        if not all(math.isfinite(v) for v in values):
            raise DataFileError(path, f"line {number}: {shown} is not finite")
        points.append((values[0], values[1]))
    if not points:
        raise DataFileError(path, "has no targets: allowed is at least one x,y line [m]")
    try:
        return WaypointPath(np.array(points), name=path.stem)
    except InvalidParameterError as e:
        raise DataFileError(path, str(e)) from None


def sine(length: float = 0.30, amplitude: float = 0.03, wavelength: float = 0.15, spacing: float = 0.02) -> WaypointPath:
    """Targets on ``y = amplitude sin(2 pi x / wavelength)`` every ``spacing`` in x, from
    ``x = spacing`` to ``x = length`` (all [m]); the start at the origin is on the curve."""
    length, wavelength, spacing = (
        check.positive("length", length, "m"),
        check.positive("wavelength", wavelength, "m"),
        check.positive("spacing", spacing, "m"),
    )
    amplitude = check.finite("amplitude", amplitude, "m")
    if spacing > length:
        raise InvalidParameterError.of("spacing", spacing, f"a finite number > 0, at most length = {length} [m]")
    check.size_budget("length / spacing", length / spacing, budget=1e6, what="targets")
    x = np.arange(1, math.floor(length / spacing + 1e-9) + 1) * spacing
    return WaypointPath(np.column_stack([x, amplitude * np.sin(2 * np.pi * x / wavelength)]), name="sine")


#: Single-stroke glyphs in a cell 0.6 wide and 1 high (lower-left corner at the origin),
#: drawn in the order a robot that cannot lift a pen would crawl them.
LETTERS: dict[str, tuple[tuple[float, float], ...]] = {
    "C": ((0.6, 0.9), (0.5, 1.0), (0.1, 1.0), (0.0, 0.9), (0.0, 0.1), (0.1, 0.0), (0.5, 0.0), (0.6, 0.1)),
    "I": ((0.3, 0.0), (0.3, 1.0)),
    "J": ((0.6, 1.0), (0.6, 0.1), (0.5, 0.0), (0.1, 0.0), (0.0, 0.1), (0.0, 0.3)),
    "L": ((0.0, 1.0), (0.0, 0.0), (0.6, 0.0)),
    "M": ((0.0, 0.0), (0.0, 1.0), (0.3, 0.5), (0.6, 1.0), (0.6, 0.0)),
    "N": ((0.0, 0.0), (0.0, 1.0), (0.6, 0.0), (0.6, 1.0)),
    "O": ((0.3, 1.0), (0.0, 0.8), (0.0, 0.2), (0.3, 0.0), (0.6, 0.2), (0.6, 0.8), (0.3, 1.0)),
    "S": (
        (0.6, 0.9),
        (0.5, 1.0),
        (0.1, 1.0),
        (0.0, 0.9),
        (0.0, 0.6),
        (0.1, 0.5),
        (0.5, 0.5),
        (0.6, 0.4),
        (0.6, 0.1),
        (0.5, 0.0),
        (0.1, 0.0),
        (0.0, 0.1),
    ),
    "U": ((0.0, 1.0), (0.0, 0.15), (0.15, 0.0), (0.45, 0.0), (0.6, 0.15), (0.6, 1.0)),
    "V": ((0.0, 1.0), (0.3, 0.0), (0.6, 1.0)),
    "W": ((0.0, 1.0), (0.15, 0.0), (0.3, 0.6), (0.45, 0.0), (0.6, 1.0)),
    "Z": ((0.0, 1.0), (0.6, 1.0), (0.0, 0.0), (0.6, 0.0)),
}


def text(word: str = "USC", height: float = 0.15, letter_gap: float = 0.3) -> WaypointPath:
    """``word`` spelled with :data:`LETTERS` (case-insensitive; spaces leave a letter-wide gap),
    letters ``height`` [m] high, ``letter_gap`` (fraction of ``height``) apart. The robot
    crawls from its start at the origin to the first stroke, and between letters it crawls
    straight from one letter's end to the next one's start (it cannot lift a pen)."""
    height = check.positive("height", height, "m")
    gap = check.non_negative("letter_gap", letter_gap, "fraction of height")
    if not isinstance(word, str) or not word.strip():
        raise InvalidParameterError.of("word", word, "a string of at least one letter")
    check.size_budget("word", len(word), budget=10_000, what="letters")
    unknown = sorted({c for c in word.upper() if c != " " and c not in LETTERS})
    if unknown:
        raise InvalidParameterError(
            f"text {_short(repr(word))}: letters {_short(repr(''.join(unknown)))} are not in the library: "
            f"allowed are {''.join(sorted(LETTERS))} and space",
            "word",
            _short(word),
            f"letters {''.join(sorted(LETTERS))} and space",
        )
    points: list[tuple[float, float]] = []
    x0 = 0.0
    for c in word.upper():
        if c != " ":
            for gx, gy in LETTERS[c]:
                p = ((x0 + gx) * height, gy * height)
                if not points or p != points[-1]:
                    points.append(p)
        x0 += 0.6 + gap
    if points[0] == (0.0, 0.0):
        points = points[1:]  # the start already stands there
    return WaypointPath(np.array(points), name=f"text {word!r}")


def path_from_spec(spec: str) -> WaypointPath:
    """A path from a command-line spec: ``rectangle`` or ``rectangle:W,H`` [m], ``sine`` or
    ``sine:LENGTH,AMPLITUDE,WAVELENGTH`` [m], ``text:WORD`` (letters 15 cm high), or the name of
    a CSV file of ``x,y`` lines [m]."""
    if not isinstance(spec, str):
        raise InvalidParameterError.of("path", spec, "rectangle[:W,H], sine[:L,A,WL], text:WORD or a .csv file")
    kind, _, arg = spec.partition(":")
    try:
        numbers = [float(v) for v in arg.split(",")] if arg and kind in ("rectangle", "sine") else []
    except ValueError:
        raise InvalidParameterError.of("path", spec, f"{kind}:NUMBERS with a comma-separated list of numbers [m]") from None
    if kind == "rectangle":
        if numbers and len(numbers) != 2:
            raise InvalidParameterError.of("path", spec, "rectangle:WIDTH,HEIGHT [m]")
        return rectangle(*numbers)
    if kind == "sine":
        if numbers and len(numbers) != 3:
            raise InvalidParameterError.of("path", spec, "sine:LENGTH,AMPLITUDE,WAVELENGTH [m]")
        return sine(*numbers)
    if kind == "text":
        return text(arg)
    if spec.lower().endswith(".csv"):
        return load_csv(spec)
    raise InvalidParameterError.of("path", repr(spec), "rectangle[:W,H], sine[:L,A,WL], text:WORD or a .csv file")
