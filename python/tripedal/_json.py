"""One conversion of results and settings to JSON-ready values (dicts, lists, floats, ints, strings)."""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

__all__ = ["jsonable"]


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
