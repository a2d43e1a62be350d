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
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any, Optional, TypeVar

import numpy as np

from ._files import writable_target
from .exceptions import DataFileError, InvalidParameterError

__all__ = [
    "ELEMENT_BUDGET",
    "array_1d",
    "choice",
    "finite",
    "float_array",
    "in_range",
    "instance",
    "integer",
    "non_negative",
    "output_path",
    "pair",
    "positive",
    "product",
    "real",
    "size_budget",
    "size_of",
    "triple",
    "vector",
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
    if isinstance(value, (str, bytes, dict)) or not isinstance(value, (Iterable, np.ndarray)):
        raise _invalid(name, value, allowed)
    if isinstance(value, np.ndarray) and value.ndim != 1:
        raise _invalid(name, value, allowed)
    try:
        items = list(itertools.islice(iter(value), n + 1))
    except TypeError:
        raise _invalid(name, value, allowed) from None
    if len(items) != n or not all(_is_number(v) for v in items):
        raise _invalid(name, value, allowed)
    out = tuple(float(v) for v in items)
    if check_finite and not all(math.isfinite(v) for v in out):
        raise _invalid(name, value, allowed)
    return out


def triple(name: str, value: Any, unit: str = "", what: str = "one per limb", check_finite: bool = True) -> tuple[float, float, float]:
    """Exactly three numbers, e.g. one per limb."""
    a, b, c = vector(name, value, 3, unit, what, check_finite)
    return a, b, c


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
    converted. Anything else raises InvalidParameterError with ``allowed``."""
    if isinstance(value, (str, bytes, dict)) or value is None:
        raise _invalid(name, value, allowed)
    size_budget(name, values_per_entry * size_of(value), budget)
    try:
        return np.asarray(value, dtype=float)
    except (TypeError, ValueError, OverflowError):
        raise _invalid(name, value, allowed) from None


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
