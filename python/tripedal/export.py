"""Data out: pandas tables of runs, gait maps and the reproduction (pandas optional) and
trajectories as .npz files."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import TYPE_CHECKING, Any, Union

import numpy as np

from . import _validation as check
from .exceptions import DataFileError, InvalidParameterError
from .model import Trajectory

if TYPE_CHECKING:  # pandas is optional: imported when a table is asked for
    import pandas as pd

    from .control import FollowResult
    from .experiments import Reproduction
    from .gait_map import GaitMap

__all__ = ["follow_frame", "gait_map_frame", "load_trajectory", "reproduction_frame", "save_trajectory", "trajectory_frame"]

_FORMAT = "tripedal.Trajectory"
_FORMAT_VERSION = 1


def _pandas() -> Any:
    try:
        import pandas
    except ImportError:
        raise ImportError("this needs pandas, which is not installed: pip install pandas") from None
    return pandas


def trajectory_frame(traj: Trajectory) -> pd.DataFrame:
    """A pandas DataFrame with one row per time, indexed by ``t_s`` [s]: columns ``x_m``,
    ``y_m``, ``vx_m_s``, ``vy_m_s``, ``xi_rad``, ``omega_rad_s``, normal forces ``N1_N`` ..
    ``N3_N`` [N] and contact points ``r1x_m``, ``r1y_m`` .. ``r3y_m`` [m]. Needs pandas."""
    pandas = _pandas()
    columns: dict[str, np.ndarray] = {}
    for k, name in enumerate(("x_m", "y_m", "vx_m_s", "vy_m_s", "xi_rad", "omega_rad_s")):
        columns[name] = traj.state[:, k]
    for i in range(3):
        columns[f"N{i + 1}_N"] = traj.normal_forces[:, i]
    for i in range(3):
        columns[f"r{i + 1}x_m"] = traj.contacts[:, i, 0]
        columns[f"r{i + 1}y_m"] = traj.contacts[:, i, 1]
    frame: pd.DataFrame = pandas.DataFrame(columns, index=pandas.Index(traj.t, name="t_s"))
    return frame


def follow_frame(result: FollowResult) -> pd.DataFrame:
    """A pandas DataFrame with one row per camera sample of a path-following run: ``t_s``
    [s], ``x_m``, ``y_m`` [m], ``xi_rad`` [rad], ``target_index``, ``error_m`` (signed line
    error) and ``path_error_m`` [m], and ``command`` (the index of the command in force, -1
    before the first). The per-command decisions are in ``result.commands``. Needs pandas."""
    pandas = _pandas()
    t = result.samples[:, 0]
    starts = np.array([c.t for c in result.commands], dtype=float)
    command = np.searchsorted(starts, t, side="right") - 1 if len(starts) else np.full(len(t), -1)
    frame: pd.DataFrame = pandas.DataFrame(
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
    return frame


def gait_map_frame(gm: GaitMap) -> pd.DataFrame:
    """A pandas DataFrame of a gait map, one row per mu and alpha (``curve`` "M"), then one per
    alpha for M_avg (``curve`` "M_avg", ``mu`` NaN): ``mu`` [-], ``alpha_deg`` [deg],
    ``theta_deg`` (the map's direction [deg]), and over the cycles after the transient ones the
    mean ``step_m`` (step length [m]) and ``turn_deg`` (heading change per cycle [deg]);
    ``nfev``, the right-hand sides of the run (of all the mus' runs on an M_avg row). M_avg
    rows take the mean step and turn over the mus. Needs pandas."""
    pandas = _pandas()
    k = gm.transient_cycles
    n_mu, n_alpha = gm.theta_deg.shape
    step = gm.step_length_m[..., k:].mean(axis=-1)
    turn = gm.heading_change_deg[..., k:].mean(axis=-1)
    per_mu = {
        "curve": ["M"] * (n_mu * n_alpha),
        "mu": np.repeat(gm.mus, n_alpha),
        "alpha_deg": np.tile(gm.alphas_deg, n_mu),
        "theta_deg": gm.theta_deg.reshape(-1),
        "step_m": step.reshape(-1),
        "turn_deg": turn.reshape(-1),
        "nfev": gm.nfev.reshape(-1).astype(np.int64),
    }
    average = {
        "curve": ["M_avg"] * n_alpha,
        "mu": np.full(n_alpha, np.nan),
        "alpha_deg": gm.alphas_deg,
        "theta_deg": gm.theta_avg_deg,
        "step_m": step.mean(axis=0),
        "turn_deg": turn.mean(axis=0),
        "nfev": gm.nfev.sum(axis=0).astype(np.int64),
    }
    frame: pd.DataFrame = pandas.concat([pandas.DataFrame(per_mu), pandas.DataFrame(average)], ignore_index=True)
    return frame


#: The per-run columns of :func:`reproduction_frame`, in order (:class:`~tripedal.experiments.RunSummary` fields).
REPRODUCTION_COLUMNS = (
    "condition",
    "controller",
    "seed",
    "delta_m",
    "completion_s",
    "completed",
    "mean_error_m",
    "max_error_m",
    "command_mean_error_m",
    "n_commands",
    "status",
)


def reproduction_frame(rep: Reproduction) -> pd.DataFrame:
    """A pandas DataFrame of :func:`~tripedal.experiments.reproduce`'s runs, one row per run:
    ``condition`` ("no_flow", "flow_0deg", "flow_25deg"), ``controller`` ("basic", "pi",
    "mpc"), ``seed``, ``delta_m`` (the paper's Delta [m]), ``completion_s`` (T_c [s], NaN if
    not completed), ``completed``, ``mean_error_m``, ``max_error_m`` and
    ``command_mean_error_m`` [m], ``n_commands`` and ``status``. Table III is its
    ``groupby(["condition", "controller"])`` mean. Needs pandas."""
    pandas = _pandas()
    rows = [{name: getattr(r, name) for name in REPRODUCTION_COLUMNS} for r in rep.runs]
    frame: pd.DataFrame = pandas.DataFrame(rows, columns=list(REPRODUCTION_COLUMNS))
    return frame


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
