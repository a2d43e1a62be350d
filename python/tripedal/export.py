"""Data out: pandas tables of runs (pandas optional) and trajectories as .npz files."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import TYPE_CHECKING, Any, Union

import numpy as np

from . import _validation as check
from .exceptions import DataFileError, InvalidParameterError
from .model import Trajectory

if TYPE_CHECKING:
    from .control import FollowResult

__all__ = ["follow_frame", "load_trajectory", "save_trajectory", "trajectory_frame"]

_FORMAT = "tripedal.Trajectory"
_FORMAT_VERSION = 1


def _pandas() -> Any:
    try:
        import pandas
    except ImportError:
        raise ImportError("this needs pandas, which is not installed: pip install pandas") from None
    return pandas


def trajectory_frame(traj: Trajectory) -> Any:
    """A pandas DataFrame with one row per time, indexed by ``t_s`` [s]: columns ``x_m``,
    ``y_m``, ``vx_m_s``, ``vy_m_s``, ``xi_rad``, ``omega_rad_s``, normal forces ``N1_N`` ..
    ``N3_N`` [N], contact points ``r1x_m``, ``r1y_m`` .. ``r3y_m`` [m], and the gait's limb
    angles ``phi1_rad`` .. ``phi3_rad`` [rad] and rates ``phidot1_rad_s`` .. ``phidot3_rad_s``
    [rad/s] when the trajectory has them. Needs pandas."""
    pd = _pandas()
    columns: dict[str, np.ndarray] = {}
    for k, name in enumerate(("x_m", "y_m", "vx_m_s", "vy_m_s", "xi_rad", "omega_rad_s")):
        columns[name] = traj.state[:, k]
    for i in range(3):
        columns[f"N{i + 1}_N"] = traj.normal_forces[:, i]
    for i in range(3):
        columns[f"r{i + 1}x_m"] = traj.contacts[:, i, 0]
        columns[f"r{i + 1}y_m"] = traj.contacts[:, i, 1]
    for prefix, unit, values in (("phi", "rad", traj.limb_angles), ("phidot", "rad_s", traj.limb_rates)):
        if values is not None:
            for i in range(3):
                columns[f"{prefix}{i + 1}_{unit}"] = values[:, i]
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


def save_trajectory(traj: Trajectory, path: Union[str, Path]) -> Path:
    """Writes every array, counter and message of ``traj`` to ``path`` (.npz, uncompressed, no
    pickles). A field that is not numbers or text (such as a solution object) is left out if it
    has a default, and refused otherwise. A file that cannot be written raises DataFileError."""
    check.instance("traj", traj, Trajectory, "a tripedal.Trajectory")
    file = check.output_path("path", path, (".npz",))
    payload: dict[str, Any] = {"__format__": np.array(_FORMAT), "__version__": np.array(_FORMAT_VERSION)}
    for f in dataclasses.fields(traj):
        value = np.asarray(getattr(traj, f.name))
        if value.dtype.kind not in "biufUS":
            if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
                raise InvalidParameterError.of(f"traj.{f.name}", type(getattr(traj, f.name)).__name__, "numbers or text, to be saved")
            continue
        payload[f.name] = value
    try:
        np.savez(file, **payload)
    except OSError as e:
        raise DataFileError(file, f"cannot be written ({e.strerror or e})") from None
    return file


def load_trajectory(path: Union[str, Path]) -> Trajectory:
    """Reads a file written by :func:`save_trajectory`; a missing, foreign or corrupt file
    raises DataFileError naming it."""
    required = [f.name for f in dataclasses.fields(Trajectory) if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING]
    names = {f.name for f in dataclasses.fields(Trajectory)}
    try:
        with np.load(path, allow_pickle=False) as data:
            if "__format__" not in data or str(data["__format__"]) != _FORMAT:
                raise DataFileError(path, "is not a tripedal trajectory file")
            missing = [n for n in required if n not in data]
            if missing:
                raise DataFileError(path, f"is corrupt: fields {missing} are missing")
            raw = {n: data[n] for n in data.files if n in names}
    except (OSError, ValueError, EOFError) as e:
        if isinstance(e, DataFileError):
            raise
        raise DataFileError(path, f"cannot be read ({e})") from None
    return Trajectory(**{n: _scalar(v) if v.ndim == 0 else v for n, v in raw.items()})


def _scalar(v: np.ndarray) -> Any:
    """A 0-d array as the Python int, float or str it was saved from."""
    if v.dtype.kind in "iu":
        return int(v)
    if v.dtype.kind == "b":
        return bool(v)
    if v.dtype.kind == "f":
        return float(v)
    return str(v)
