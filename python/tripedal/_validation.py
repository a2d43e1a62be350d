"""Checks of user inputs, one helper per kind, mirroring the crate's ``require_*`` (rust/src/error.rs).

Each helper returns the value converted (``float``, ``int``, a tuple or a NumPy array) or raises
:class:`~tripedal.exceptions.InvalidParameterError` naming the parameter as the user spelled it
and what is allowed, in the crate's words (``"mass = 'abc' is not allowed: a finite number > 0
[kg]"``). A wrong type is reported like a wrong value, never as a bare ``TypeError`` from
``float()``; messages show at most a short repr of the value, never a whole array.
"""

from __future__ import annotations

import itertools
import math
import numbers
import os
import warnings
from collections.abc import Iterable, Mapping, MappingView, Sequence
from collections.abc import Set as AbstractSet
from pathlib import Path
from typing import Any, Callable, Optional, TypeVar

import numpy as np

from ._files import writable_target
from .exceptions import DataFileError, InvalidParameterError, TripedalWarning

__all__ = [
    "DPI_RANGE",
    "ELEMENT_BUDGET",
    "MAX_FIGURE_INCHES",
    "MAX_LIMBS",
    "MIN_LIMBS",
    "array_1d",
    "axes",
    "callback",
    "choice",
    "color",
    "dpi",
    "figsize",
    "figure",
    "finite",
    "flag",
    "float_array",
    "in_range",
    "input_path",
    "instance",
    "integer",
    "keyword_only",
    "keywords",
    "limb_count",
    "limb_values",
    "ndim_of",
    "non_negative",
    "one_line_warnings",
    "optional_text",
    "output_path",
    "pair",
    "per_limb",
    "points",
    "positive",
    "product",
    "protocol",
    "real",
    "size_budget",
    "size_of",
    "text",
    "triple",
    "unit_slip",
    "vector",
    "wind_of",
]

#: Most float64 values any one array built from user input may hold (400 MB): beyond it a call is
#: refused before anything is allocated.
ELEMENT_BUDGET = 50_000_000

T = TypeVar("T")


def _invalid(name: str, value: Any, allowed: str) -> InvalidParameterError:
    # Quoted, so that a string is told apart from the number it spells.
    return InvalidParameterError.of(name, repr(value) if isinstance(value, str) else value, allowed)


def _unit(unit: str) -> str:
    return f" [{unit}]" if unit else ""


def _is_number(value: Any) -> bool:
    if isinstance(value, (bool, np.bool_)):
        return False
    if isinstance(value, np.ndarray):
        return value.ndim == 0 and value.dtype.kind in "iuf"
    return isinstance(value, numbers.Real)


_IN_ORDER = ", in order (a list, tuple or array: a set or a dict has no order)"


def _unordered(value: Any) -> bool:
    """A set, a mapping or a view of one: iterating it does not give the order the user wrote."""
    return isinstance(value, (AbstractSet, Mapping, MappingView))


def real(name: str, value: Any, unit: str = "", allowed: Optional[str] = None) -> float:
    """``value`` as a float (an int, float or NumPy real, not a bool or a string); NaN and inf pass."""
    if _is_number(value):
        try:
            return float(value)
        except OverflowError:  # an int beyond the float range
            pass
    raise _invalid(name, value, allowed or f"a number{_unit(unit)}")


def finite(name: str, value: Any, unit: str = "") -> float:
    """A finite number, as ``require_finite``."""
    allowed = f"a finite number{_unit(unit)}"
    v = real(name, value, unit, allowed)
    if not math.isfinite(v):
        raise _invalid(name, value, allowed)
    return v


def positive(name: str, value: Any, unit: str = "") -> float:
    """A finite number > 0, as ``require_positive``."""
    allowed = f"a finite number > 0{_unit(unit)}"
    v = real(name, value, unit, allowed)
    if not (math.isfinite(v) and v > 0.0):
        raise _invalid(name, value, allowed)
    return v


def non_negative(name: str, value: Any, unit: str = "") -> float:
    """A finite number >= 0, as ``require_non_negative``."""
    allowed = f"a finite number >= 0{_unit(unit)}"
    v = real(name, value, unit, allowed)
    if not (math.isfinite(v) and v >= 0.0):
        raise _invalid(name, value, allowed)
    return v


def in_range(name: str, value: Any, low: float, high: float, unit: str = "") -> float:
    """A finite number in ``[low, high]``."""
    allowed = f"a finite number in [{low:g}, {high:g}]{_unit(unit)}"
    v = real(name, value, unit, allowed)
    if not (math.isfinite(v) and low <= v <= high):
        raise _invalid(name, value, allowed)
    return v


def integer(name: str, value: Any, minimum: Optional[int] = None, maximum: Optional[int] = None, unit: str = "") -> int:
    """An int (or NumPy integer, not a bool, not a float) within ``[minimum, maximum]``."""
    if minimum is not None and maximum is not None:
        allowed = f"an integer from {minimum} to {maximum}{_unit(unit)}"
    elif minimum is not None:
        allowed = f"an integer >= {minimum}{_unit(unit)}"
    elif maximum is not None:
        allowed = f"an integer <= {maximum}{_unit(unit)}"
    else:
        allowed = f"an integer{_unit(unit)}"
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (numbers.Integral, np.integer)):
        raise _invalid(name, value, allowed)
    v = int(value)
    if (minimum is not None and v < minimum) or (maximum is not None and v > maximum):
        raise _invalid(name, value, allowed)
    return v


def choice(name: str, value: Any, allowed: Sequence[T]) -> T:
    """One of ``allowed`` (compared with ``==``, so a string must match exactly)."""
    if isinstance(value, (str, int, float, type(None))) and not isinstance(value, bool):
        for option in allowed:
            if type(option) is type(value) and option == value:
                return option
    raise _invalid(name, value, "one of " + ", ".join(repr(a) for a in allowed))


def instance(name: str, value: Any, cls: type[T], description: Optional[str] = None) -> T:
    """``value`` if it is an instance of ``cls``."""
    if not isinstance(value, cls):
        raise _invalid(name, value, description or f"a {cls.__module__.split('.')[0]}.{cls.__name__}")
    return value


def vector(name: str, value: Any, n: int, unit: str = "", what: str = "", check_finite: bool = True) -> tuple[float, ...]:
    """Exactly ``n`` numbers (a list, tuple or array), finite unless ``check_finite`` is False."""
    allowed = f"{n} {'finite ' if check_finite else ''}numbers{' (' + what + ')' if what else ''}{_unit(unit)}"
    if _unordered(value):
        raise _invalid(name, value, allowed + _IN_ORDER)
    if isinstance(value, (str, bytes)) or not isinstance(value, (Iterable, np.ndarray)):
        raise _invalid(name, value, allowed)
    if isinstance(value, np.ndarray) and value.ndim != 1:
        raise _invalid(name, value, allowed)
    try:
        items = list(itertools.islice(iter(value), n + 1))
    except TypeError:
        raise _invalid(name, value, allowed) from None
    if len(items) != n or not all(_is_number(v) for v in items):
        raise _invalid(name, value, allowed)
    try:
        out = tuple(float(v) for v in items)
    except OverflowError:  # an int beyond the float range
        raise _invalid(name, value, allowed) from None
    if check_finite and not all(math.isfinite(v) for v in out):
        raise _invalid(name, value, allowed)
    return out


def triple(name: str, value: Any, unit: str = "", what: str = "one per limb", check_finite: bool = True) -> tuple[float, float, float]:
    """Exactly three numbers, e.g. one per limb."""
    a, b, c = vector(name, value, 3, unit, what, check_finite)
    return a, b, c


#: The limb counts a robot may have (the crate's ``MIN_LIMBS``, ``MAX_LIMBS``).
MIN_LIMBS = 3
MAX_LIMBS = 12


def limb_count(name: str, value: Any) -> int:
    """A number of limbs, an integer from ``MIN_LIMBS`` to ``MAX_LIMBS``."""
    return integer(name, value, minimum=MIN_LIMBS, maximum=MAX_LIMBS)


def per_limb(name: str, value: Any, n: int, unit: str = "", check_finite: bool = True) -> tuple[float, ...]:
    """Exactly ``n`` numbers, one per limb of an ``n``-limb robot (or gait)."""
    return vector(name, value, n, unit, f"one per limb of {n}", check_finite)


def limb_values(name: str, value: Any, unit: str = "") -> tuple[float, ...]:
    """``MIN_LIMBS`` to ``MAX_LIMBS`` finite numbers, one per limb (their count is the number of
    limbs), e.g. a gait's amplitudes."""
    allowed = f"{MIN_LIMBS} to {MAX_LIMBS} finite numbers, one per limb{_unit(unit)}"
    n = size_of(value) if not _unordered(value) and not isinstance(value, (str, bytes)) else 0
    if not MIN_LIMBS <= n <= MAX_LIMBS:
        raise _invalid(name, value, allowed)
    try:
        return vector(name, value, n, unit, "one per limb")
    except InvalidParameterError:
        raise _invalid(name, value, allowed) from None


def pair(name: str, value: Any, unit: str = "", what: str = "x, y", check_finite: bool = True) -> tuple[float, float]:
    """Exactly two numbers, e.g. ``(x, y)``."""
    a, b = vector(name, value, 2, unit, what, check_finite)
    return a, b


def product(*factors: float) -> float:
    """The product of ``factors`` as a float, inf where it overflows (for sizes from user input)."""
    out = 1.0
    for f in factors:
        try:
            out *= float(f)
        except OverflowError:
            out = math.inf
    return out if math.isfinite(out) or math.isnan(out) else math.inf


def size_of(value: Any) -> int:
    """How many values ``value`` holds at its top level (an array's ``size``, else ``len``; 0 if
    neither), read without converting it, so a size check can come before any allocation."""
    size = getattr(value, "size", None)
    if isinstance(size, int):
        return size
    try:
        return len(value) if not isinstance(value, (str, bytes, dict)) else 0
    except TypeError:
        return 0


def size_budget(name: str, n_values: float, budget: float = ELEMENT_BUDGET, what: str = "values") -> None:
    """Refuses, before anything is allocated, an array of ``n_values`` beyond ``budget``."""
    try:
        n_values = n_values if isinstance(n_values, int) else float(n_values)
    except OverflowError:
        n_values = math.inf
    if not (n_values <= budget):  # also catches NaN
        shown = f"{n_values:.3g}" if isinstance(n_values, float) else str(n_values)
        memory = f" (a memory budget of {8 * budget / 1e6:.0f} MB per array)" if budget == ELEMENT_BUDGET else ""
        raise InvalidParameterError(
            f"{name} would need {shown} {what}: allowed are at most {budget:.3g}{memory}",
            name,
            shown,
            f"at most {budget:.3g} {what}",
        )


def float_array(name: str, value: Any, allowed: str, values_per_entry: int = 1, budget: float = ELEMENT_BUDGET) -> np.ndarray:
    """``value`` (a number, list, tuple or array) as a float64 array of its own shape; its size
    (``values_per_entry`` per top-level entry) is checked against ``budget`` before it is
    converted. Only real numbers are taken: booleans, complex numbers, strings, sets and
    mappings are refused (never converted), as is anything else, with ``allowed``."""
    if _unordered(value):
        raise _invalid(name, value, allowed + _IN_ORDER)
    if isinstance(value, (str, bytes, bool, np.bool_)) or value is None:
        raise _invalid(name, value, allowed)
    size_budget(name, values_per_entry * size_of(value), budget)
    try:
        arr = np.asarray(value)
    except (TypeError, ValueError, OverflowError):
        raise _invalid(name, value, allowed) from None
    if arr.dtype.kind == "O":  # e.g. a list holding an int beyond int64: convert only real numbers
        if not all(_is_number(v) for v in arr.flat):
            raise _invalid(name, value, allowed)
        try:
            return arr.astype(float)
        except OverflowError:
            raise _invalid(name, value, allowed) from None
    if arr.dtype.kind not in "iuf":
        raise _invalid(name, value, allowed)
    return arr.astype(float, copy=False)


def array_1d(
    name: str,
    value: Any,
    unit: str = "",
    *,
    min_size: int = 0,
    check_finite: bool = True,
    budget: float = ELEMENT_BUDGET,
) -> np.ndarray:
    """A 1-D float64 array (from a list, tuple, array or scalar) of at least ``min_size`` values,
    finite unless ``check_finite`` is False, and at most ``budget`` values."""
    allowed = f"a 1-D array of {'finite ' if check_finite else ''}numbers{_unit(unit)}" + (f", at least {min_size}" if min_size else "")
    arr = float_array(name, value, allowed, budget=budget)
    if arr.ndim == 0:
        arr = arr.reshape(1)
    if arr.ndim != 1 or arr.size < min_size or (check_finite and not np.all(np.isfinite(arr))):
        raise _invalid(name, value, allowed)
    return arr


def output_path(name: str, path: Any, suffixes: Optional[Sequence[str]] = None) -> Path:
    """A file the work will write to, checked before the work starts: a ``str`` or ``os.PathLike``
    ending in one of ``suffixes`` (any if None), not a directory or other special file (a FIFO
    would block the writer), in a directory that exists and is writable. A wrong name raises InvalidParameterError; a missing or read-only directory
    raises :class:`~tripedal.exceptions.DataFileError` (an ``OSError`` naming the file)."""
    allowed = "a file name" + (" ending in " + " or ".join(suffixes) if suffixes else "")
    if not isinstance(path, (str, os.PathLike)) or str(path) == "":
        raise _invalid(name, path, allowed)
    p = Path(path)
    if suffixes is not None and p.suffix.lower() not in suffixes:
        raise _invalid(name, str(path), allowed)
    if p.is_dir():
        raise DataFileError(p, "is a directory, not a file")
    writable_target(p)
    parent = p.parent if str(p.parent) else Path(".")
    if not parent.is_dir():
        raise DataFileError(p, f"cannot be written: the directory {str(parent)!r} does not exist")
    if not os.access(parent, os.W_OK | os.X_OK) or (p.exists() and not os.access(p, os.W_OK)):
        raise DataFileError(p, "cannot be written: permission denied")
    return p


def flag(name: str, value: Any) -> bool:
    """True or False (a ``bool`` or NumPy bool; not 0/1, not a string, not an array)."""
    if not isinstance(value, (bool, np.bool_)):
        raise _invalid(name, value, "True or False")
    return bool(value)


def text(name: str, value: Any, allowed: str = "a string") -> str:
    """A ``str``."""
    if not isinstance(value, str):
        raise _invalid(name, value, allowed)
    return value


def optional_text(name: str, value: Any) -> Optional[str]:
    """A ``str`` or None (a title, a label)."""
    return None if value is None else text(name, value, "a string or None")


def callback(name: str, value: Any, what: str = "a function") -> Optional[Callable[..., Any]]:
    """A callable or None."""
    if value is not None and not callable(value):
        raise _invalid(name, value, f"{what} or None")
    return value  # type: ignore[no-any-return]


def keywords(name: str, given: Mapping[str, Any], allowed: Iterable[str]) -> None:
    """Refuses a keyword argument of ``name`` (a function's name) that is not in ``allowed``,
    naming the keyword, before it reaches a call that would raise a bare ``TypeError``."""
    known = sorted(allowed)
    for key in given:
        if key not in known:
            raise InvalidParameterError.of(key, given[key], f"not a keyword of {name}: allowed are " + ", ".join(known))


def keyword_only(fn: Callable[..., Any]) -> list[str]:
    """The names of ``fn``'s keyword-only parameters (what a ``**kwargs`` forwarded to it may hold)."""
    import inspect

    return [p.name for p in inspect.signature(fn).parameters.values() if p.kind is p.KEYWORD_ONLY]


def points(name: str, value: Any, unit: str = "m", *, min_rows: int = 0, columns: int = 2, check_finite: bool = True) -> np.ndarray:
    """An array of shape (n, ``columns``) with ``n >= min_rows`` (finite unless ``check_finite``
    is False), e.g. (x, y) points [m]."""
    allowed = (
        f"an array of {'finite ' if check_finite else ''}numbers, shape (n, {columns})" + (f" with n >= {min_rows}" if min_rows else "") + _unit(unit)
    )
    arr = float_array(name, value, allowed, values_per_entry=columns)
    if arr.size == 0 and min_rows == 0:
        return arr.reshape(0, columns)
    if arr.ndim != 2 or arr.shape[1] != columns or arr.shape[0] < min_rows or (check_finite and not np.all(np.isfinite(arr))):
        raise _invalid(name, value, allowed)
    return arr


#: Longest gap between two commands [s], and the shortest other than 0 (a run after a command
#: resolves no shorter one).
MAX_GAP_S = 60.0
MIN_GAP_S = 1e-6


def gap(name: str, value: Any) -> float:
    """A pause between commands [s]: 0 (commands back to back) or within [1e-6, 60] s."""
    g = in_range(name, value, 0.0, MAX_GAP_S, "s")
    if 0.0 < g < MIN_GAP_S:
        raise _invalid(name, value, f"0 (commands back to back) or a time in [{MIN_GAP_S:g}, {MAX_GAP_S:g}] [s]")
    return g


def input_path(name: str, path: Any) -> Path:
    """A file name to read: a non-empty ``str`` or ``os.PathLike`` (whether it exists is the
    reader's to say, as a DataFileError naming it)."""
    if not isinstance(path, (str, os.PathLike)) or str(path) == "" or isinstance(os.fspath(path), bytes):
        raise _invalid(name, path, "a file name (str or pathlib.Path)")
    return Path(path)


def unit_slip(message: str, stacklevel: int = 3) -> None:
    """Warns (a :class:`~tripedal.exceptions.TripedalWarning`) that a value, though allowed, is
    implausible for this robot; ``message`` names the value and the likely unit slip."""
    warnings.warn(message, TripedalWarning, stacklevel=stacklevel)


def one_line_warnings() -> None:
    """Shows every TripedalWarning as one line on stderr, ``tripedal: warning: ...`` (no file
    name, no source line), as a command-line tool prints; other warnings as before."""
    previous = warnings.showwarning
    if getattr(previous, "_tripedal_one_line", False):
        return

    def show(message: Any, category: type[Warning], filename: str, lineno: int, file: Any = None, line: Optional[str] = None) -> None:
        if issubclass(category, TripedalWarning):
            import sys

            print(f"tripedal: warning: {message}", file=sys.stderr if file is None else file)
        else:
            previous(message, category, filename, lineno, file, line)

    show._tripedal_one_line = True  # type: ignore[attr-defined]
    warnings.showwarning = show


def ndim_of(value: Any) -> int:
    """How many dimensions ``np.asarray(value)`` would have, read without converting it (the
    first entry of each nesting level is looked at), so that ``range(10**12)`` costs nothing."""
    n = 0
    while True:
        if isinstance(value, np.ndarray):
            return n + value.ndim
        if not isinstance(value, (list, tuple, range)):
            return n
        n += 1
        if len(value) == 0:
            return n
        value = value[0]


def axes(name: str, value: Any, optional: bool = True) -> Any:
    """A matplotlib Axes (or None if ``optional``)."""
    if value is not None or not optional:
        from matplotlib.axes import Axes

        if not isinstance(value, Axes):
            raise _invalid(name, value, "a matplotlib Axes" + (" or None" if optional else ""))
    return value


def figure(name: str, value: Any, optional: bool = True) -> Any:
    """A matplotlib Figure or SubFigure (or None if ``optional``)."""
    if value is not None or not optional:
        from matplotlib.figure import FigureBase

        if not isinstance(value, FigureBase):
            raise _invalid(name, value, "a matplotlib Figure" + (" or None" if optional else ""))
    return value


#: Largest figure side [in] and the resolution range [dots per inch] a figure may be drawn at:
#: matplotlib cannot render beyond 2^16 pixels a side, nor text below about 10 dpi.
MAX_FIGURE_INCHES = 100.0
DPI_RANGE = (10.0, 2000.0)


def figsize(name: str, value: Any) -> tuple[float, float]:
    """A figure size (width, height) [in], each in (0, ``MAX_FIGURE_INCHES``]."""
    w, h = pair(name, value, "in", what="width, height")
    if not (0.0 < w <= MAX_FIGURE_INCHES and 0.0 < h <= MAX_FIGURE_INCHES):
        raise _invalid(name, value, f"(width, height), each in (0, {MAX_FIGURE_INCHES:g}] [in]")
    return w, h


def dpi(name: str, value: Any) -> float:
    """A resolution [dots per inch] in ``DPI_RANGE``."""
    return in_range(name, value, DPI_RANGE[0], DPI_RANGE[1], "dots per inch")


def color(name: str, value: Any) -> Any:
    """A matplotlib colour: a name or hex string, or 3 or 4 numbers in [0, 1]."""
    from matplotlib.colors import is_color_like

    ok = isinstance(value, str) or (isinstance(value, (tuple, list)) and len(value) in (3, 4) and all(_is_number(v) and 0 <= v <= 1 for v in value))
    if not (ok and is_color_like(value)):
        raise _invalid(name, value, "a matplotlib colour (a name such as 'C3', a hex string, or 3 or 4 numbers in [0, 1])")
    return value


def protocol(name: str, value: Any, methods: Sequence[str], description: str) -> Any:
    """``value`` if it has every one of ``methods`` as a callable (a duck-typed object such as a
    clock or a plant); ``description`` says what is allowed."""
    if not all(callable(getattr(value, m, None)) for m in methods):
        raise _invalid(name, value, description)
    return value


def wind_of(name: str, wind: Any) -> Optional[tuple[float, float]]:
    """(speed [m/s], direction [deg]) of ``wind`` (any object with ``speed`` and
    ``direction_deg``, such as a Wind or a WindField), or None for None."""
    if wind is None:
        return None
    allowed = "an object with speed [m/s] and direction_deg [deg] (a tripedal.Wind or WindField), or None"
    if not (hasattr(wind, "speed") and hasattr(wind, "direction_deg")):
        raise _invalid(name, wind, allowed)
    return finite(f"{name}.speed", wind.speed, "m/s"), finite(f"{name}.direction_deg", wind.direction_deg, "deg")
