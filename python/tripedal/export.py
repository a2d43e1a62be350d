"""Data out: pandas tables of runs (pandas optional) and trajectories as .npz files."""

from __future__ import annotations

import dataclasses
import json
import os
from pathlib import Path
from typing import TYPE_CHECKING, Any, Union

import numpy as np

from . import _validation as check
from ._files import loads_json, read_npz
from .exceptions import DataFileError, InvalidParameterError
from .model import Trajectory

if TYPE_CHECKING:
    from .control import FollowResult

__all__ = ["follow_frame", "load_trajectory", "save_trajectory", "trajectory_frame"]

_FORMAT = "tripedal.Trajectory"
#: 2: the problem the trajectory solved is kept (``__source__``); version 1 files still load.
_FORMAT_VERSION = 2


def _pandas() -> Any:
    try:
        import pandas
    except ImportError:
        raise ImportError("this needs pandas, which is not installed: pip install pandas") from None
    return pandas


def trajectory_frame(traj: Trajectory) -> Any:
    """A pandas DataFrame with one row per time, indexed by ``t_s`` [s]: columns ``x_m``,
    ``y_m``, ``vx_m_s``, ``vy_m_s``, ``xi_rad``, ``omega_rad_s``, normal forces ``N1_N`` ..
    ``N3_N`` [N] and contact points ``r1x_m``, ``r1y_m`` .. ``r3y_m`` [m]. Needs pandas."""
    pd = _pandas()
    columns: dict[str, np.ndarray] = {}
    for k, name in enumerate(("x_m", "y_m", "vx_m_s", "vy_m_s", "xi_rad", "omega_rad_s")):
        columns[name] = traj.state[:, k]
    for i in range(3):
        columns[f"N{i + 1}_N"] = traj.normal_forces[:, i]
    for i in range(3):
        columns[f"r{i + 1}x_m"] = traj.contacts[:, i, 0]
        columns[f"r{i + 1}y_m"] = traj.contacts[:, i, 1]
    return pd.DataFrame(columns, index=pd.Index(traj.t, name="t_s"))


def follow_frame(result: FollowResult) -> Any:
    """A pandas DataFrame with one row per camera sample of a path-following run: ``t_s``
    [s], ``x_m``, ``y_m`` [m], ``xi_rad`` [rad], ``target_index``, ``error_m`` (signed line
    error) and ``path_error_m`` [m], and ``command`` (the index of the command in force, -1
    before the first). The per-command decisions are in ``result.commands``. Needs pandas."""
    pd = _pandas()
    t = result.samples[:, 0]
    starts = np.array([c.t for c in result.commands], dtype=float)
    command = np.searchsorted(starts, t, side="right") - 1 if len(starts) else np.full(len(t), -1)
    return pd.DataFrame(
        {
            "t_s": t,
            "x_m": result.samples[:, 1],
            "y_m": result.samples[:, 2],
            "xi_rad": result.samples[:, 3],
            "target_index": result.sample_target,
            "error_m": result.errors_m,
            "path_error_m": result.path_errors_m,
            "command": command.astype(int),
        }
    )


#: Checks of each field a trajectory file may hold: dtype kind ("f" float64, "i" integer, "U"
#: text) and shape, "rows" being the number of output times (the length of ``t``); a scalar
#: has shape (). ``Trajectory`` fields not listed are loaded as they are.
_FIELDS: dict[str, tuple[str, tuple[Union[int, str], ...]]] = {
    "t": ("f", ("rows",)),
    "state": ("f", ("rows", 6)),
    "normal_forces": ("f", ("rows", 3)),
    "contacts": ("f", ("rows", 3, 2)),
    "nfev": ("i", ()),
    "njev": ("i", ()),
    "nlu": ("i", ()),
    "naccept": ("i", ()),
    "nreject": ("i", ()),
    "status": ("i", ()),
    "message": ("U", ()),
    "t_final": ("f", ()),
    "steady_cycles": ("i", ()),
    "event_index": ("i", ()),
    "t_event": ("f", ()),
    "state_event": ("f", (6,)),
}


def save_trajectory(traj: Trajectory, path: Union[str, Path]) -> Path:
    """Writes every array, counter and message of ``traj`` to ``path`` (.npz, uncompressed, no
    pickles), and the problem it solved (robot, gait, wind, solver options, events, ...) as JSON,
    so that the loaded trajectory can ``sol()``, ``draw()`` and ``animate()`` with its own robot.
    A field that is not numbers or text is left out if it has a default, and refused otherwise.
    A file that cannot be written raises DataFileError."""
    from ._schema import source_to_dict

    check.instance("traj", traj, Trajectory, "a tripedal.Trajectory")
    file = check.output_path("path", path, (".npz",))
    payload: dict[str, Any] = {"__format__": np.array(_FORMAT), "__version__": np.array(_FORMAT_VERSION)}
    for f in dataclasses.fields(traj):
        if f.name == "source":
            continue
        value = np.asarray(getattr(traj, f.name))
        if value.dtype.kind not in "biufUS":
            if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
                raise InvalidParameterError.of(f"traj.{f.name}", type(getattr(traj, f.name)).__name__, "numbers or text, to be saved")
            continue
        payload[f.name] = value
    if traj.source is not None:
        payload["__source__"] = np.array(json.dumps(source_to_dict(traj.source)))
    try:
        np.savez(file, **payload)
    except OSError as e:
        raise DataFileError(file, f"cannot be written ({e.strerror or e})") from None
    return file


def load_trajectory(path: Union[str, Path]) -> Trajectory:
    """Reads a file written by :func:`save_trajectory`, its problem included (``source``; None
    for files written before trajectories kept it); a missing, foreign, damaged or malformed
    file raises DataFileError naming it and what is wrong. The file may hold at most
    ``tripedal._files.FILE_BUDGET`` bytes, each array at most 50 million values, checked before
    anything is decompressed."""
    if not isinstance(path, (str, os.PathLike)) or str(path) == "":
        raise InvalidParameterError.of("path", path, "a file name (str or pathlib.Path) of a .npz trajectory")
    try:
        data = read_npz(path)
    except DataFileError as e:
        raise DataFileError(path, f"cannot be read: {e.problem}") from None
    fmt = data.get("__format__")
    if fmt is None or fmt.shape != () or fmt.dtype.kind != "U" or str(fmt) != _FORMAT:
        raise DataFileError(path, "is not a tripedal trajectory file")
    version = data.get("__version__")
    if version is None or version.shape != () or version.dtype.kind not in "iu" or not 1 <= int(version) <= _FORMAT_VERSION:
        raise DataFileError(path, f"has format version {version}: this tripedal reads versions 1 to {_FORMAT_VERSION}")
    fields = {f.name: f for f in dataclasses.fields(Trajectory)}
    required = [n for n, f in fields.items() if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING]
    missing = [n for n in required if n not in data]
    if missing:
        raise DataFileError(path, f"is corrupt: fields {missing} are missing")
    values: dict[str, Any] = {}
    rows = data["t"].shape[0] if data["t"].ndim == 1 else -1
    for name, value in data.items():
        if name not in fields or name == "source":
            continue
        if name in _FIELDS:
            kind, shape = _FIELDS[name]
            expected = tuple(rows if n == "rows" else n for n in shape)
            kind_ok = value.dtype.kind == kind or (kind == "i" and value.dtype.kind == "u")
            if not kind_ok or (kind == "f" and value.dtype.itemsize != 8):
                wanted = {"f": "float64", "i": "an integer", "U": "text"}[kind]
                raise DataFileError(path, f"{name} has dtype {value.dtype}: allowed is {wanted}")
            if value.shape != expected:
                shown = "(" + ", ".join(str(n) for n in shape) + ("," if len(shape) == 1 else "") + ")"
                raise DataFileError(path, f"{name} has shape {value.shape}: allowed is {shown} with rows = len(t) = {rows}")
        values[name] = _scalar(value) if value.ndim == 0 else value
    t = values["t"]
    if not (np.all(np.isfinite(t)) and np.all(np.diff(t) >= 0.0)):
        raise DataFileError(path, "t holds times that are not finite or not non-decreasing")
    if "__source__" in data:
        values["source"] = _source(path, data["__source__"])
    return Trajectory(**values)


def _source(path: Union[str, Path], raw: np.ndarray) -> dict[str, Any]:
    from ._schema import source_from_dict

    if raw.shape != () or raw.dtype.kind != "U":
        raise DataFileError(path, f"__source__ has dtype {raw.dtype} and shape {raw.shape}: allowed is one text")
    document = loads_json(path, str(raw), what="its problem (__source__)")
    try:
        return source_from_dict(document)
    except (InvalidParameterError, TypeError, ValueError, KeyError) as e:
        raise DataFileError(path, f"its problem (__source__) is malformed: {e}") from None


def _scalar(v: np.ndarray) -> Any:
    """A 0-d array as the Python int, float or str it was saved from."""
    if v.dtype.kind in "iu":
        return int(v)
    if v.dtype.kind == "b":
        return bool(v)
    if v.dtype.kind == "f":
        return float(v)
    return str(v)
