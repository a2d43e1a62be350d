"""The map file format: one ``.npz`` holding every array of a map by name plus ``__meta__``, a
JSON string with the settings, the format tag (``tripedal.GaitMap/1``,
``tripedal.MonteCarloGaitMap/1`` or ``tripedal.ImpairedMap/1``, whose settings carry the stuck
limbs and their angles) and the package version. A command map's settings hold its
``per_command`` spec (cycles and gap); files written before command maps existed have none and
load as steady maps. The settings' robot carries the number of limbs N (``n_limbs``; a robot
written without it, as every file from before robots of other limb counts, has three), which
fixes the family the map was built with and the shape (n_samples, N) of a Monte-Carlo map's
amplitude errors. A map measured zone by zone also holds its per-zone table ``zone_theta_deg``
(2N, n_alpha); a map without one writes none, and a file without one (every file from before
there were any) loads with None: the same map in every zone.

Loading checks the size first (see :mod:`tripedal._files`), then the contents as well as the
format (dtypes, shapes against each other, finite values where a build always gives them,
increasing alphas); anything wrong raises :class:`~tripedal.exceptions.DataFileError` naming the
file.
"""

from __future__ import annotations

import dataclasses
import io
import json
import math
import warnings
from pathlib import Path
from typing import Any, Optional

import numpy as np

from .. import _validation as check
from .._files import TEXT_BUDGET, PathLike, loads_json, read_npz, read_text
from .._json import jsonable
from .._version import __version__
from ..command import CommandSpec, check_stuck_limbs
from ..exceptions import DataFileError, InvalidParameterError
from ..model import METHODS, Robot, SolverOptions

__all__ = ["FORMATS", "load_fields", "maps_equal", "options_dict", "read_points", "save_map"]

#: Format tag of each map class, stored in the file's metadata.
FORMATS = {"GaitMap": "tripedal.GaitMap/1", "MonteCarloGaitMap": "tripedal.MonteCarloGaitMap/1", "ImpairedMap": "tripedal.ImpairedMap/1"}

# Per array field: dtype kind ("f" float64, "i" int64), the symbolic shape and whether every
# value must be finite (a Monte-Carlo map holds NaN where a run failed). "n_per_run" is the
# cycles of a simulated map and the commands per alpha of a map measured on the robot, so it is
# checked for agreement between the arrays, not against the n_cycles setting.
_ARRAYS: dict[str, dict[str, tuple[str, tuple[str, ...], bool]]] = {
    "GaitMap": {
        "alphas_deg": ("f", ("n_alpha",), True),
        "mus": ("f", ("n_mu",), True),
        "theta_deg": ("f", ("n_mu", "n_alpha"), True),
        "theta_avg_deg": ("f", ("n_alpha",), True),
        "cycle_theta_deg": ("f", ("n_mu", "n_alpha", "n_per_run"), True),
        "step_length_m": ("f", ("n_mu", "n_alpha", "n_per_run"), True),
        "heading_change_deg": ("f", ("n_mu", "n_alpha", "n_per_run"), True),
        "nfev": ("i", ("n_mu", "n_alpha"), True),
        "cycles_simulated": ("i", ("n_mu", "n_alpha"), True),
    },
    "MonteCarloGaitMap": {
        "alphas_deg": ("f", ("n_alpha",), True),
        "theta_samples_deg": ("f", ("n_samples", "n_alpha"), False),
        "theta_mean_deg": ("f", ("n_alpha",), False),
        "percentiles": ("f", ("n_p",), True),
        "theta_percentiles_deg": ("f", ("n_p", "n_alpha"), False),
        "step_length_m": ("f", ("n_samples", "n_alpha"), False),
        "status": ("i", ("n_samples", "n_alpha"), True),
        "cycles_simulated": ("i", ("n_samples", "n_alpha"), True),
        "sample_mu": ("f", ("n_samples",), True),
        "sample_mass": ("f", ("n_samples",), True),
        "sample_inertia": ("f", ("n_samples",), True),
        "sample_limb_length": ("f", ("n_samples",), True),
        "sample_hinge_radius": ("f", ("n_samples",), True),
        "sample_amplitude_error_deg": ("f", ("n_samples", "n_limbs"), True),
    },
    "ImpairedMap": {
        "amplitudes_deg": ("f", ("n_cmd", "n_limbs"), True),
        "mus": ("f", ("n_mu",), True),
        "theta_deg": ("f", ("n_mu", "n_cmd"), True),
        "step_length_m": ("f", ("n_mu", "n_cmd"), True),
        "heading_change_deg": ("f", ("n_mu", "n_cmd"), True),
        "nfev": ("i", ("n_mu", "n_cmd"), True),
    },
}


# Arrays a map may carry or not (None, left out of the file): a measured map's per-zone table.
_OPTIONAL: dict[str, dict[str, tuple[str, tuple[str, ...], bool]]] = {
    "GaitMap": {"zone_theta_deg": ("f", ("n_zones", "n_alpha"), True)},
    "MonteCarloGaitMap": {},
    "ImpairedMap": {},
}


def options_dict(options: Optional[SolverOptions]) -> dict[str, Any]:
    """The solver settings of a build as stored in its map (None: ``SolverOptions()``)."""
    if options is not None:
        check.instance("options", options, SolverOptions, "a tripedal.SolverOptions or None")
    out: dict[str, Any] = jsonable(options if options is not None else SolverOptions(), strict=False)
    return out


def _robot_from(d: Any) -> Robot:
    if not isinstance(d, dict):
        raise TypeError("robot is not a dict")
    d = dict(d)
    if isinstance(d.get("mu"), list):
        d["mu"] = tuple(d["mu"])
    for name in ("com_offset", "hinge_angles_deg", "limb_lengths", "support_stiffness"):
        if isinstance(d.get(name), list):
            d[name] = tuple(d[name])
    return Robot(**d)


def save_map(obj: Any, path: PathLike) -> Path:
    """Writes the map dataclass ``obj`` to ``path`` (.npz); the directory must exist."""
    if not dataclasses.is_dataclass(obj) or type(obj).__name__ not in FORMATS:
        raise InvalidParameterError.of("obj", obj, "a tripedal.GaitMap, MonteCarloGaitMap or ImpairedMap")
    file = check.output_path("path", path, (".npz",))
    arrays = {f.name: getattr(obj, f.name) for f in dataclasses.fields(obj) if isinstance(getattr(obj, f.name), np.ndarray)}
    optional = _OPTIONAL[type(obj).__name__]
    meta = {f.name: jsonable(getattr(obj, f.name), strict=False) for f in dataclasses.fields(obj) if f.name not in arrays and f.name not in optional}
    meta["format"] = FORMATS[type(obj).__name__]
    meta["tripedal_version"] = __version__
    try:
        np.savez(file, __meta__=np.array(json.dumps(meta)), **arrays)
    except OSError as e:
        raise DataFileError(file, f"cannot be written ({e.strerror or e})") from None
    return file


def _check_arrays(path: Path, kind: str, arrays: dict[str, np.ndarray], n_limbs: int) -> None:
    sizes: dict[str, int] = {"n_limbs": n_limbs, "n_zones": 2 * n_limbs}
    first_name = "amplitudes_deg" if kind == "ImpairedMap" else "alphas_deg"
    first = arrays[first_name]
    if first.size == 0:
        raise DataFileError(path, f"{first_name} is empty")
    present = {name: spec for name, spec in _OPTIONAL[kind].items() if name in arrays}
    for name, (dtype, shape, must_be_finite) in {**_ARRAYS[kind], **present}.items():
        arr = arrays[name]
        if arr.dtype.kind != dtype or arr.dtype.itemsize != 8:
            raise DataFileError(path, f"{name} has dtype {arr.dtype}: allowed is {'float64' if dtype == 'f' else 'int64'}")
        if arr.ndim != len(shape):
            raise DataFileError(path, f"{name} has shape {arr.shape}: allowed is ({', '.join(shape)})")
        for axis, symbol in zip(arr.shape, shape):
            if sizes.setdefault(symbol, axis) != axis:
                raise DataFileError(path, f"{name} has shape {arr.shape}: allowed is ({', '.join(shape)}) with {symbol} = {sizes[symbol]}")
        if must_be_finite and dtype == "f" and not np.all(np.isfinite(arr)):
            raise DataFileError(path, f"{name} holds NaN or infinite values")
    if kind == "ImpairedMap":
        if np.any(np.abs(first) > 90.0):
            raise DataFileError(path, "amplitudes_deg holds amplitudes beyond the servo's reach: allowed is |a| <= 90 deg")
        if np.any(arrays["mus"] <= 0.0):
            raise DataFileError(path, "mus must hold friction coefficients > 0")
        return
    alphas = first
    if np.any(np.diff(alphas) <= 0.0):
        raise DataFileError(path, "alphas_deg is not strictly increasing")
    if np.any(np.abs(alphas) > 90.0):
        raise DataFileError(path, "alphas_deg holds amplitudes beyond the servo's reach: allowed is |alpha| <= 90 deg")
    if kind == "MonteCarloGaitMap":
        if np.any(arrays["percentiles"] < 0.0) or np.any(arrays["percentiles"] > 100.0):
            raise DataFileError(path, "percentiles must lie in [0, 100] [%]")
        for name in ("sample_mu", "sample_mass", "sample_inertia", "sample_limb_length", "sample_hinge_radius"):
            if np.any(arrays[name] <= 0.0):
                raise DataFileError(path, f"{name} must hold values > 0")
    if kind == "GaitMap" and (arrays["mus"].size == 0 or np.any(arrays["mus"] <= 0.0)):
        raise DataFileError(path, "mus must hold at least one friction coefficient > 0")


def _check_impaired_meta(values: dict[str, Any]) -> None:
    values["robot"] = _robot_from(values["robot"])
    stuck = values["stuck_limbs"]
    if not isinstance(stuck, dict) or not all(isinstance(k, str) and k.isdigit() for k in stuck):
        raise ValueError("stuck_limbs is not a dict of limb numbers")
    values["stuck_limbs"] = check_stuck_limbs("stuck_limbs", {int(k): v for k, v in stuck.items()}, len(values["robot"].mu_per_limb))
    v = values["frequency"]
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not (math.isfinite(v) and v > 0.0):
        raise ValueError(f"frequency = {v!r} is not a finite number > 0 [Hz]")
    values["frequency"] = float(v)
    if not isinstance(values["options"], dict):
        raise ValueError("options is not a dict")
    _check_options(values["options"])
    values["per_command"] = CommandSpec.from_dict(values["per_command"]).as_dict()


def _check_meta(path: Path, values: dict[str, Any], kind: str = "GaitMap") -> None:
    if kind == "ImpairedMap":
        try:
            _check_impaired_meta(values)
        except (InvalidParameterError, TypeError, ValueError) as e:
            raise DataFileError(path, f"malformed settings: {e}") from None
        return
    try:
        values["robot"] = _robot_from(values["robot"])
        values["n_cycles"], values["transient_cycles"] = _cycle_counts(values["n_cycles"], values["transient_cycles"])
        for name in ("amplitude_deg", "frequency"):
            v = values[name]
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ValueError(f"{name} = {v!r} is not a finite number")
            values[name] = float(v)
        if not values["frequency"] > 0.0:
            raise ValueError(f"frequency = {values['frequency']!r} Hz is not > 0")
        if not 0.0 < values["amplitude_deg"] <= 90.0:
            raise ValueError(f"amplitude_deg = {values['amplitude_deg']!r} is not in (0, 90] deg (the servo's reach)")
        if not isinstance(values["options"], dict):
            raise ValueError("options is not a dict")
        _check_options(values["options"])
        if values["per_command"] is not None:
            values["per_command"] = CommandSpec.from_dict(values["per_command"]).as_dict()
            if values["n_cycles"] != values["per_command"]["cycles"] or values["transient_cycles"] != 0:
                raise ValueError("a command map's n_cycles must be its per_command cycles, and its transient_cycles 0")
    except (InvalidParameterError, TypeError, ValueError) as e:
        raise DataFileError(path, f"malformed settings: {e}") from None


def _check_options(options: dict[str, Any]) -> None:
    """The solver settings a map was built with must be ones :class:`SolverOptions` takes: a
    known method, valid tolerances and step limits (fields a later version added may be missing)."""
    known = {f.name for f in dataclasses.fields(SolverOptions)}
    unknown = sorted(set(options) - known)
    if unknown:
        raise ValueError(f"options has unknown settings {unknown}")
    method = options.get("method", "auto")
    if not isinstance(method, str) or method.lower() not in METHODS:
        raise ValueError(f"options method = {method!r} is not one of {', '.join(METHODS)}")
    SolverOptions(**{**options, "method": method.lower()})


def _cycle_counts(n_cycles: Any, transient_cycles: Any) -> tuple[int, int]:
    if not (isinstance(n_cycles, int) and isinstance(transient_cycles, int) and 0 <= transient_cycles < n_cycles):
        raise ValueError(f"n_cycles = {n_cycles!r} and transient_cycles = {transient_cycles!r}: allowed are integers 0 <= transient < n_cycles")
    return n_cycles, transient_cycles


def load_fields(cls: type, path: PathLike) -> dict[str, Any]:
    """The constructor arguments of map class ``cls`` read from ``path``, checked; a missing,
    corrupt, foreign or malformed file raises DataFileError naming it. The archive is read by
    :func:`tripedal._files.read_npz` (sizes and headers checked before anything is
    decompressed), its metadata parsed once its JSON depth is known to be small."""
    if not (isinstance(cls, type) and cls.__name__ in FORMATS and dataclasses.is_dataclass(cls)):
        raise InvalidParameterError.of("cls", cls, "tripedal.GaitMap, tripedal.MonteCarloGaitMap or tripedal.ImpairedMap")
    if not isinstance(path, (str, Path)):
        raise InvalidParameterError.of("path", path, "a file name (str or pathlib.Path) of a .npz map")
    file = Path(path)
    kind = cls.__name__
    expected = FORMATS[kind]
    arrays = read_npz(file)
    raw = arrays.pop("__meta__", None)
    if raw is None or raw.shape != () or raw.dtype.kind != "U":
        raise DataFileError(file, "is not a tripedal map: it has no __meta__ text")
    meta = loads_json(file, str(raw), what="its settings (__meta__)")
    if not isinstance(meta, dict) or meta.get("format") != expected:
        found = meta.get("format") if isinstance(meta, dict) else None
        raise DataFileError(file, f"holds {found!r}: allowed is a {expected} file")
    meta.pop("format")
    meta.pop("tripedal_version", None)
    # Files written before maps stopped at a steady state simulated every cycle of every run.
    like = arrays.get("nfev", arrays.get("status"))
    if "cycles_simulated" not in arrays and "steady_state" not in meta and like is not None and isinstance(meta.get("n_cycles"), int):
        arrays["cycles_simulated"] = np.full(like.shape, meta["n_cycles"], dtype=np.int64)
        meta["steady_state"] = None
    # Files written before command maps existed are steady maps.
    meta.setdefault("per_command", None)
    # An optional array is there or not: files without a per-zone table (every file from before
    # there were any) mean the same map in every zone.
    optional = _OPTIONAL[kind]
    for name in optional:
        if meta.get(name) is not None:
            raise DataFileError(file, f"is corrupt: {name} is a setting: allowed is an array or nothing")
        meta[name] = None
    names = {f.name for f in dataclasses.fields(cls)}
    values = {**meta, **arrays}
    expected_arrays = set(_ARRAYS[kind]) | (set(optional) & set(arrays))
    if set(values) != names or set(arrays) != expected_arrays:
        wrong = sorted((set(values) ^ names) | (set(arrays) ^ expected_arrays))
        raise DataFileError(file, f"is corrupt: fields {wrong} are missing, unexpected or of the wrong kind")
    _check_meta(file, values, kind)
    _check_arrays(file, kind, arrays, values["robot"].n_limbs)
    return values


def maps_equal(a: Any, b: Any) -> bool:
    """True if the two maps are of one class and every array and setting is identical (bit for bit)."""
    if type(a) is not type(b):
        return False
    if not dataclasses.is_dataclass(a) or isinstance(a, type) or type(a).__name__ not in FORMATS:
        raise InvalidParameterError.of("a", a, "a tripedal.GaitMap, MonteCarloGaitMap or ImpairedMap")
    for f in dataclasses.fields(a):
        x, y = getattr(a, f.name), getattr(b, f.name)
        if isinstance(x, np.ndarray):
            if not (isinstance(y, np.ndarray) and x.shape == y.shape and x.dtype == y.dtype and np.array_equal(x, y, equal_nan=x.dtype.kind == "f")):
                return False
        elif jsonable(x, strict=False) != jsonable(y, strict=False):
            return False
    return True


def read_points(path: PathLike) -> np.ndarray:
    """Measured ``alpha_deg,theta_deg`` rows [deg], shape (n, 2), from a CSV (a header row and
    ``#`` comments are allowed); an unreadable or malformed file raises DataFileError."""
    if not isinstance(path, (str, Path)):
        raise InvalidParameterError.of("measured", path, "a file name (str or pathlib.Path) of a CSV")
    text = read_text(path, TEXT_BUDGET // 16)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # an empty file: reported below
            raw = np.genfromtxt(io.StringIO(text), delimiter=",", comments="#", dtype=float)
    except ValueError as e:
        raise DataFileError(path, f"measured points cannot be read ({e})") from None
    pts: np.ndarray = np.atleast_2d(raw)
    pts = pts[~np.all(np.isnan(pts), axis=1)]  # a header row reads as NaN
    if pts.ndim != 2 or pts.shape[1] != 2 or not np.all(np.isfinite(pts)):
        raise DataFileError(path, "measured points: allowed is a CSV of finite alpha_deg,theta_deg rows")
    return pts
