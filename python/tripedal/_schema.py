"""JSON-ready dicts of the problem a :class:`~tripedal.Trajectory` solved (robot, gait, wind,
solver options, steady state, events, surface), which a trajectory file keeps, and back (the
robot's own file format, ``tripedal.Robot/1``, is :mod:`tripedal.params`').

Reading back refuses unknown keys by name and checks every value with the class's own checks.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any, Optional

import numpy as np

from ._json import fields_of, jsonable, tuples
from .exceptions import InvalidParameterError
from .params import AtTime, Gait, HeadingCrossing, ReachPoint, Robot, SolverOptions, SteadyState, Wind
from .surface import Surface

__all__ = ["source_from_dict", "source_to_dict"]

_EVENTS: dict[str, type] = {"ReachPoint": ReachPoint, "HeadingCrossing": HeadingCrossing, "AtTime": AtTime}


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
    out = {
        "robot": source["robot"].to_dict(),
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
    if source.get("external_force_N") is not None:
        out["external_force_N"] = [float(v) for v in source["external_force_N"]]
    return out


def _optional(cls: type, d: Any, where: str) -> Any:
    return None if d is None else cls(**fields_of(cls, d, where))


def _number(name: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise InvalidParameterError.of(name, value, "a finite number")
    return float(value)


def source_from_dict(d: Any) -> dict[str, Any]:
    """The ``Trajectory.source`` of a dict written by :func:`source_to_dict`, every object
    rebuilt and checked; anything malformed raises InvalidParameterError naming it."""
    keys = ("robot", "gait", "t_end", "state0", "wind", "options", "steady_state", "events", "t0", "surface")
    # external_force_N is written only when a run had one.
    if not isinstance(d, Mapping) or set(d) - {"external_force_N"} != set(keys):
        raise InvalidParameterError.of("source", type(d).__name__ if not isinstance(d, Mapping) else sorted(d), "a dict of " + ", ".join(keys))
    events = d["events"]
    if not isinstance(events, list):
        raise InvalidParameterError.of("events", events, "a list of events")
    rebuilt = []
    for k, e in enumerate(events):
        if not isinstance(e, Mapping) or e.get("kind") not in _EVENTS:
            raise InvalidParameterError.of(f"events[{k}]", e, "a dict with kind " + ", ".join(_EVENTS))
        rest = {key: v for key, v in e.items() if key != "kind"}
        rebuilt.append(_EVENTS[e["kind"]](**fields_of(_EVENTS[e["kind"]], rest, f"events[{k}]")))
    state0: Optional[np.ndarray] = None
    if d["state0"] is not None:
        if not (isinstance(d["state0"], list) and len(d["state0"]) == 6):
            raise InvalidParameterError.of("state0", d["state0"], "six numbers or null")
        state0 = np.array([_number("state0", v) for v in d["state0"]])
    surface = d["surface"]
    if surface is not None:
        if not isinstance(surface, Mapping) or set(surface) != {"kind", "parameters", "material"} or not isinstance(surface["parameters"], Mapping):
            raise InvalidParameterError.of("surface", surface, "a dict of kind, parameters and material")
        surface = Surface(surface["kind"], {k: tuples(v) for k, v in surface["parameters"].items()}, tuples(surface["material"]))
    out = {
        "robot": Robot.from_dict(d["robot"]),
        "gait": Gait(**fields_of(Gait, d["gait"], "gait")),
        "t_end": _number("t_end", d["t_end"]),
        "state0": state0,
        "wind": _optional(Wind, d["wind"], "wind"),
        "options": SolverOptions(**fields_of(SolverOptions, d["options"], "options")),
        "steady_state": _optional(SteadyState, d["steady_state"], "steady_state"),
        "events": rebuilt or None,
        "t0": _number("t0", d["t0"]),
        "surface": surface,
    }
    force = d.get("external_force_N")
    if force is not None:
        if not (isinstance(force, list) and len(force) == 2):
            raise InvalidParameterError.of("external_force_N", force, "two numbers [N]")
        out["external_force_N"] = (_number("external_force_N", force[0]), _number("external_force_N", force[1]))
    return out
