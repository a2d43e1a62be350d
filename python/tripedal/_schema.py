"""JSON-ready dicts of the settings objects and back: :class:`~tripedal.Robot` (its own versioned
file format, ``tripedal.Robot/1``), and the problem a :class:`~tripedal.Trajectory` solved (robot,
gait, wind, solver options, steady state, events, surface), which a trajectory file keeps.

Reading back refuses unknown keys by name and checks every value with the class's own checks.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any, Optional, Union

import numpy as np

from ._json import jsonable
from .exceptions import DataFileError, InvalidParameterError
from .model import AtTime, Gait, HeadingCrossing, ReachPoint, Robot, SolverOptions, SteadyState, Wind
from .surface import Surface

__all__ = ["ROBOT_FORMAT", "load_robot", "robot_from_dict", "robot_to_dict", "save_robot", "source_from_dict", "source_to_dict"]

#: The format tag of a robot dict and file; the number counts incompatible changes.
ROBOT_FORMAT = "tripedal.Robot/1"
#: Most bytes a robot file may hold.
ROBOT_FILE_BUDGET = 1 << 20

_EVENTS: dict[str, type] = {"ReachPoint": ReachPoint, "HeadingCrossing": HeadingCrossing, "AtTime": AtTime}


def _tuples(value: Any) -> Any:
    """Lists (from JSON) as tuples, nested: the form the frozen settings classes hold."""
    if isinstance(value, (list, tuple)):
        return tuple(_tuples(v) for v in value)
    return value


def _fields_of(cls: type, d: Any, where: str) -> dict[str, Any]:
    """The keyword arguments of dataclass ``cls`` in the dict ``d``; an unknown key is refused
    by name (``where`` names the dict in the message)."""
    names = [f.name for f in dataclasses.fields(cls)]
    if not isinstance(d, Mapping):
        raise InvalidParameterError.of(where, d, f"a dict of {cls.__name__} fields ({', '.join(names)})")
    unknown = [k for k in d if k not in names]
    if unknown:
        allowed = ", ".join(names)
        key = unknown[0]
        raise InvalidParameterError(f"{where} has unknown key {key!r}: allowed keys are {allowed}", f"{where}.{key}", repr(key), allowed)
    return {k: _tuples(v) for k, v in d.items()}


def robot_to_dict(robot: Robot) -> dict[str, Any]:
    """Every field of ``robot`` (SI, as the field names and :class:`~tripedal.Robot` say) plus
    ``"format": ROBOT_FORMAT``; ``mu`` is a number or a list of three, ``com_offset`` a list of two."""
    d: dict[str, Any] = {"format": ROBOT_FORMAT}
    d.update(jsonable(robot, strict=False))
    return d


def robot_from_dict(d: Any) -> Robot:
    """The :class:`~tripedal.Robot` of a dict as :func:`robot_to_dict` writes it. Keys left out
    take the paper's values; ``"format"``, if given, must be :data:`ROBOT_FORMAT`; an unknown key
    or a bad value raises InvalidParameterError naming it."""
    if not isinstance(d, Mapping):
        raise InvalidParameterError.of("robot", d, "a dict of Robot fields")
    d = dict(d)
    tag = d.pop("format", ROBOT_FORMAT)
    if tag != ROBOT_FORMAT:
        newer = isinstance(tag, str) and tag.startswith("tripedal.Robot/")
        allowed = f"{ROBOT_FORMAT!r}" + (" (this one was written by a newer tripedal)" if newer else "")
        raise InvalidParameterError.of("format", repr(tag) if isinstance(tag, str) else tag, allowed)
    return Robot(**_fields_of(Robot, d, "robot"))


def save_robot(robot: Robot, path: Union[str, Path]) -> Path:
    """Writes :func:`robot_to_dict` of ``robot`` to ``path`` (.json); returns the path."""
    from ._json import write_json

    if not isinstance(robot, Robot):
        raise InvalidParameterError.of("robot", robot, "a tripedal.Robot")
    return write_json(path, robot_to_dict(robot), name="path")


def load_robot(path: Union[str, Path]) -> Robot:
    """The robot of a JSON file written by :func:`save_robot` (or by hand, see
    :func:`robot_from_dict`); an unreadable file, malformed JSON or a bad field raises
    DataFileError naming the file and the field."""
    from ._files import loads_json, read_text

    if not isinstance(path, (str, Path)) or str(path) == "":
        raise InvalidParameterError.of("path", path, "a file name (str or pathlib.Path) of a robot .json file")
    document = loads_json(path, read_text(path, ROBOT_FILE_BUDGET), what="its JSON")
    if not isinstance(document, dict):
        raise DataFileError(path, f"holds a JSON {type(document).__name__}: allowed is an object of Robot fields")
    try:
        return robot_from_dict(document)
    except InvalidParameterError as e:
        raise DataFileError(path, str(e)) from None


def source_to_dict(source: Mapping[str, Any]) -> dict[str, Any]:
    """The problem of a trajectory (``Trajectory.source``) as JSON-ready values (NaN and
    infinities kept, as Python's ``json`` writes and reads them)."""
    events = source.get("events")
    if events is None:
        events = []
    elif not isinstance(events, (list, tuple)):
        events = [events]
    surface = source.get("surface")
    state0 = source.get("state0")
    return {
        "robot": robot_to_dict(source["robot"]),
        "gait": jsonable(source["gait"], strict=False),
        "t_end": float(source["t_end"]),
        "state0": None if state0 is None else [float(v) for v in np.asarray(state0, dtype=float).reshape(-1)],
        "wind": None if source.get("wind") is None else jsonable(source["wind"], strict=False),
        "options": jsonable(source["options"], strict=False),
        "steady_state": None if source.get("steady_state") is None else jsonable(source["steady_state"], strict=False),
        "events": [{"kind": type(e).__name__, **jsonable(e, strict=False)} for e in events],
        "t0": float(source.get("t0", 0.0)),
        "surface": None
        if surface is None
        else {"kind": surface.kind, "parameters": jsonable(surface.parameters, strict=False), "material": list(surface.material)},
    }


def _optional(cls: type, d: Any, where: str) -> Any:
    return None if d is None else cls(**_fields_of(cls, d, where))


def _number(name: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise InvalidParameterError.of(name, value, "a finite number")
    return float(value)


def source_from_dict(d: Any) -> dict[str, Any]:
    """The ``Trajectory.source`` of a dict written by :func:`source_to_dict`, every object
    rebuilt and checked; anything malformed raises InvalidParameterError naming it."""
    keys = ("robot", "gait", "t_end", "state0", "wind", "options", "steady_state", "events", "t0", "surface")
    if not isinstance(d, Mapping) or set(d) != set(keys):
        raise InvalidParameterError.of("source", type(d).__name__ if not isinstance(d, Mapping) else sorted(d), "a dict of " + ", ".join(keys))
    events = d["events"]
    if not isinstance(events, list):
        raise InvalidParameterError.of("events", events, "a list of events")
    rebuilt = []
    for k, e in enumerate(events):
        if not isinstance(e, Mapping) or e.get("kind") not in _EVENTS:
            raise InvalidParameterError.of(f"events[{k}]", e, "a dict with kind " + ", ".join(_EVENTS))
        rest = {key: v for key, v in e.items() if key != "kind"}
        rebuilt.append(_EVENTS[e["kind"]](**_fields_of(_EVENTS[e["kind"]], rest, f"events[{k}]")))
    state0: Optional[np.ndarray] = None
    if d["state0"] is not None:
        if not (isinstance(d["state0"], list) and len(d["state0"]) == 6):
            raise InvalidParameterError.of("state0", d["state0"], "six numbers or null")
        state0 = np.array([_number("state0", v) for v in d["state0"]])
    surface = d["surface"]
    if surface is not None:
        if not isinstance(surface, Mapping) or set(surface) != {"kind", "parameters", "material"} or not isinstance(surface["parameters"], Mapping):
            raise InvalidParameterError.of("surface", surface, "a dict of kind, parameters and material")
        surface = Surface(surface["kind"], {k: _tuples(v) for k, v in surface["parameters"].items()}, _tuples(surface["material"]))
    return {
        "robot": robot_from_dict(d["robot"]),
        "gait": Gait(**_fields_of(Gait, d["gait"], "gait")),
        "t_end": _number("t_end", d["t_end"]),
        "state0": state0,
        "wind": _optional(Wind, d["wind"], "wind"),
        "options": SolverOptions(**_fields_of(SolverOptions, d["options"], "options")),
        "steady_state": _optional(SteadyState, d["steady_state"], "steady_state"),
        "events": rebuilt or None,
        "t0": _number("t0", d["t0"]),
        "surface": surface,
    }
