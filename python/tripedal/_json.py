"""One conversion of results and settings to JSON-ready values (dicts, lists, floats, ints, strings)."""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any, Union

import numpy as np

from . import _validation as check
from .exceptions import DataFileError, InvalidParameterError

__all__ = ["fields_of", "jsonable", "tuples", "write_json"]


def write_json(file: Union[str, Path], document: Any, name: str = "file") -> Path:
    """Writes ``document`` (already :func:`jsonable`) to ``file`` (.json, indented, a final
    newline); a name that is not allowed raises InvalidParameterError naming the parameter
    ``name``, a file that cannot be written DataFileError. Returns the path."""
    path = check.output_path(name, file, (".json",))
    try:
        path.write_text(json.dumps(document, indent=2) + "\n")
    except OSError as e:
        raise DataFileError(path, f"cannot be written ({e.strerror or e})") from None
    return path


def jsonable(value: Any, strict: bool = True) -> Any:
    """``value`` with dataclasses turned into dicts, tuples and arrays into lists and NumPy scalars
    into Python ones (dict keys become strings).

    ``strict``: NaN and infinities become ``None``, so any JSON reader accepts the text (result
    files). ``strict=False`` keeps them as floats, which Python's ``json`` writes as ``NaN`` and
    ``Infinity`` and reads back unchanged (metadata that must round-trip, such as
    ``max_step = inf`` in a map file).
    """
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: jsonable(getattr(value, f.name), strict) for f in dataclasses.fields(value)}
    if isinstance(value, dict):
        return {str(k): jsonable(v, strict) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v, strict) for v in value]
    if isinstance(value, np.ndarray):
        return jsonable(value.tolist(), strict)
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, (float, np.floating)):
        v = float(value)
        return None if strict and not math.isfinite(v) else v
    return value


def tuples(value: Any) -> Any:
    """Lists (from JSON) as tuples, nested: the form the frozen settings classes hold."""
    if isinstance(value, (list, tuple)):
        return tuple(tuples(v) for v in value)
    return value


def fields_of(cls: type, d: Any, where: str) -> dict[str, Any]:
    """The keyword arguments of dataclass ``cls`` in the dict ``d`` (lists as tuples); an
    unknown key is refused by name (``where`` names the dict in the message)."""
    names = [f.name for f in dataclasses.fields(cls)]
    if not isinstance(d, Mapping):
        raise InvalidParameterError.of(where, d, f"a dict of {cls.__name__} fields ({', '.join(names)})")
    unknown = [k for k in d if k not in names]
    if unknown:
        allowed = ", ".join(names)
        key = unknown[0]
        raise InvalidParameterError(f"{where} has unknown key {key!r}: allowed keys are {allowed}", f"{where}.{key}", repr(key), allowed)
    return {k: tuples(v) for k, v in d.items()}
