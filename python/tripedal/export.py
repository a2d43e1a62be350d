"""Data out: pandas tables of runs, gait maps and the reproduction (pandas optional) and
trajectories as .npz files."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path
from typing import TYPE_CHECKING, Any, Union

import numpy as np

from . import _extensions
from . import _validation as check
from ._files import loads_json, read_npz
from .exceptions import DataFileError, InvalidParameterError
from .model import Trajectory

if TYPE_CHECKING:  # pandas is optional: imported when a table is asked for
    import pandas as pd

    from .control import FollowResult
    from .experiments import Reproduction
    from .gait_map import GaitMap

__all__ = ["follow_frame", "gait_map_frame", "load_trajectory", "reproduction_frame", "save_trajectory", "trajectory_frame"]

_FORMAT = "tripedal.Trajectory"
#: 2: the problem the trajectory solved is kept (``__source__``); version 1 files still load.
_FORMAT_VERSION = 2


def _pandas() -> Any:
    try:
        import pandas
    except ImportError:
        raise ImportError("this needs pandas, which is not installed: pip install pandas") from None
    return pandas


def trajectory_frame(traj: Trajectory) -> pd.DataFrame:
    """A pandas DataFrame with one row per time, indexed by ``t_s`` [s]: columns ``x_m``,
    ``y_m``, ``vx_m_s``, ``vy_m_s``, ``xi_rad``, ``omega_rad_s``, normal forces ``N1_N`` ..
    ``NN_N`` [N] (N the robot's limbs, e.g. ``N5_N`` for five), contact points ``r1x_m``,
    ``r1y_m`` .. ``rNy_m`` [m], and the gait's limb angles ``phi1_rad`` .. ``phiN_rad`` [rad]
    and rates ``phidot1_rad_s`` .. ``phidotN_rad_s`` [rad/s] when the trajectory has them.
    Needs pandas."""
    check.instance("traj", traj, Trajectory, "a tripedal.Trajectory")
    pandas = _pandas()
    columns: dict[str, np.ndarray] = {}
    for k, name in enumerate(("x_m", "y_m", "vx_m_s", "vy_m_s", "xi_rad", "omega_rad_s")):
        columns[name] = traj.state[:, k]
    n = traj.n_limbs
    for i in range(n):
        columns[f"N{i + 1}_N"] = traj.normal_forces[:, i]
    for i in range(n):
        columns[f"r{i + 1}x_m"] = traj.contacts[:, i, 0]
        columns[f"r{i + 1}y_m"] = traj.contacts[:, i, 1]
    for prefix, unit, values in (("phi", "rad", traj.limb_angles), ("phidot", "rad_s", traj.limb_rates)):
        if values is not None:
            for i in range(n):
                columns[f"{prefix}{i + 1}_{unit}"] = values[:, i]
    frame: pd.DataFrame = pandas.DataFrame(columns, index=pandas.Index(traj.t, name="t_s"))
    return frame


def follow_frame(result: FollowResult) -> pd.DataFrame:
    """A pandas DataFrame with one row per camera sample of a path-following run: ``t_s``
    [s], ``x_m``, ``y_m`` [m], ``xi_rad`` [rad], ``target_index``, ``error_m`` (signed line
    error) and ``path_error_m`` [m], and ``command`` (the index of the command in force, -1
    before the first). The per-command decisions are in ``result.commands``. Needs pandas."""
    from .control import FollowResult

    check.instance("result", result, FollowResult, "a tripedal.FollowResult")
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
    from .gait_map import GaitMap

    check.instance("gm", gm, GaitMap, "a tripedal.GaitMap")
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
    from .experiments import Reproduction

    check.instance("rep", rep, Reproduction, "a Reproduction (what tripedal.reproduce returns)")
    pandas = _pandas()
    rows = [{name: getattr(r, name) for name in REPRODUCTION_COLUMNS} for r in rep.runs]
    frame: pd.DataFrame = pandas.DataFrame(rows, columns=list(REPRODUCTION_COLUMNS))
    return frame


#: Checks of each field a trajectory file may hold: dtype kind ("f" float64, "i" integer, "U"
#: text) and shape, "rows" being the number of output times (the length of ``t``) and "limbs"
#: the robot's (3..12, the columns of ``normal_forces``); a scalar has shape ().
#: ``Trajectory`` fields not listed are loaded as they are.
_FIELDS: dict[str, tuple[str, tuple[Union[int, str], ...]]] = {
    "t": ("f", ("rows",)),
    "state": ("f", ("rows", 6)),
    "normal_forces": ("f", ("rows", "limbs")),
    "contacts": ("f", ("rows", "limbs", 2)),
    "limb_angles": ("f", ("rows", "limbs")),
    "limb_rates": ("f", ("rows", "limbs")),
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
        if f.name == "source" or (f.name == "sensitivity_names" and not traj.sensitivity_names):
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
    path = check.input_path("path", path)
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
    forces = data["normal_forces"]
    limbs = forces.shape[1] if forces.ndim == 2 and check.MIN_LIMBS <= forces.shape[1] <= check.MAX_LIMBS else check.MIN_LIMBS
    sizes: dict[str, int] = {"rows": rows, "limbs": limbs}
    for name, value in data.items():
        if name not in fields or name == "source":
            continue
        if name in _FIELDS:
            kind, shape = _FIELDS[name]
            expected = tuple(sizes[n] if isinstance(n, str) else n for n in shape)
            kind_ok = value.dtype.kind == kind or (kind == "i" and value.dtype.kind == "u")
            if not kind_ok or (kind == "f" and value.dtype.itemsize != 8):
                wanted = {"f": "float64", "i": "an integer", "U": "text"}[kind]
                raise DataFileError(path, f"{name} has dtype {value.dtype}: allowed is {wanted}")
            if value.shape != expected:
                shown = "(" + ", ".join(str(n) for n in shape) + ("," if len(shape) == 1 else "") + ")"
                raise DataFileError(path, f"{name} has shape {value.shape}: allowed is {shown} with rows = len(t) = {rows}, limbs = {limbs}")
        values[name] = _scalar(value) if value.ndim == 0 else value
    if "sensitivity_names" in values:
        values["sensitivity_names"] = tuple(str(v) for v in np.asarray(values["sensitivity_names"]).reshape(-1))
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


# --- the methods of the lower layers this module implements (see tripedal._extensions) ----------
_extensions.register("Trajectory.to_pandas", trajectory_frame)
_extensions.register("Trajectory.save", save_trajectory)
_extensions.register("Trajectory.load", load_trajectory)
_extensions.register("GaitMap.to_pandas", gait_map_frame)
_extensions.register("Reproduction.to_pandas", reproduction_frame)

# FollowResult's convenience methods (tripedal.control.loop) forward here through tripedal._extensions.
_extensions.register("FollowResult.to_pandas", follow_frame)
