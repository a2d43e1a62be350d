"""Gait maps: the direction of travel theta [deg] of ``[alpha, 30, -30]`` as a function of alpha.

The map definition (paper, "Gait Map"): for each mu and alpha, run ``[alpha, 30, -30]`` from
rest; for each cycle take the angle of that cycle's displacement relative to the heading at the
cycle's start; average (circular mean) the cycles after ``transient_cycles``. M_avg is the
mean over the mus. Builds send all runs to the Rust batch (GIL released, all cores), in chunks
so that a progress bar can advance and an ``executor`` can spread the chunks out.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import zipfile
from collections.abc import Sequence
from concurrent.futures import Executor, Future
from dataclasses import dataclass, field
from functools import lru_cache
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING, Any, Optional, Protocol, Union

import numpy as np

from .exceptions import GaitMapBuildError, InvalidParameterError
from .gaits import omnidirectional
from .model import Gait, Robot, SolverOptions, simulate_batch

if TYPE_CHECKING:
    from matplotlib.axes import Axes

__all__ = [
    "DEFAULT_MAP_FILE",
    "AccuracyReport",
    "Distribution",
    "FrictionEstimate",
    "GaitMap",
    "GaitMapBuildError",
    "MonteCarloGaitMap",
    "Normal",
    "Uncertainty",
    "Uniform",
    "build_gait_map",
    "build_monte_carlo_map",
    "default_gait_map",
    "default_map_path",
    "estimate_mu",
    "omnidirectional_accuracy",
    "process_pool",
]

#: Name of the shipped default map inside the package's ``data`` folder.
DEFAULT_MAP_FILE = "default_gait_map.npz"
_FORMAT = {"GaitMap": "tripedal.GaitMap/1", "MonteCarloGaitMap": "tripedal.MonteCarloGaitMap/1"}

PathLike = Union[str, Path]


# --------------------------------------------------------------------------------------------
# checks


def _angles(name: str, values: Any) -> np.ndarray:
    arr = np.asarray(values, dtype=float).reshape(-1)
    if arr.size == 0:
        raise InvalidParameterError(f"{name} is empty: allowed is at least one amplitude [deg]")
    if not np.all(np.isfinite(arr)):
        raise InvalidParameterError(f"{name} = {arr.tolist()} is not allowed: finite amplitudes [deg]")
    if np.any(np.abs(arr) > 90.0):
        raise InvalidParameterError(f"{name} = {arr.tolist()} is not allowed: |alpha| <= 90 deg (the servo's reach)")
    return arr


def _mus(values: Any) -> np.ndarray:
    arr = np.asarray(values, dtype=float).reshape(-1)
    if arr.size == 0:
        raise InvalidParameterError("mus is empty: allowed is at least one friction coefficient > 0")
    if not np.all(np.isfinite(arr)) or np.any(arr <= 0.0):
        raise InvalidParameterError(f"mus = {arr.tolist()} is not allowed: finite friction coefficients > 0")
    return arr


def _cycles(n_cycles: Any, transient_cycles: Any) -> tuple[int, int]:
    if isinstance(n_cycles, bool) or not isinstance(n_cycles, (int, np.integer)) or n_cycles < 1:
        raise InvalidParameterError(f"n_cycles = {n_cycles!r} is not allowed: an integer >= 1")
    if isinstance(transient_cycles, bool) or not isinstance(transient_cycles, (int, np.integer)) or transient_cycles < 0:
        raise InvalidParameterError(f"transient_cycles = {transient_cycles!r} is not allowed: an integer >= 0")
    if transient_cycles >= n_cycles:
        raise InvalidParameterError(
            f"transient_cycles = {transient_cycles} is not allowed with n_cycles = {n_cycles}: "
            "transient_cycles < n_cycles, so that at least one cycle is averaged"
        )
    return int(n_cycles), int(transient_cycles)


# --------------------------------------------------------------------------------------------
# running cycles (chunks of Rust batches)


def _simulate_chunk(
    robots: list[Robot], gaits: list[Gait], n_cycles: int, options: Optional[SolverOptions]
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One Rust batch. Returns states at the cycle boundaries (n, n_cycles + 1, 6) (NaN after a
    failure), status (n,) and right-hand-side counts nfev (n,)."""
    t_evals = [np.arange(n_cycles + 1) * g.period for g in gaits]
    trajs = simulate_batch(robots, gaits, [n_cycles * g.period for g in gaits], t_eval=t_evals, options=options)
    states = np.full((len(trajs), n_cycles + 1, 6), np.nan)
    for i, tr in enumerate(trajs):
        states[i, : len(tr.t)] = tr.state
    return states, np.array([tr.status for tr in trajs]), np.array([tr.nfev for tr in trajs], dtype=np.int64)


def _progress_bar(progress: Optional[bool], total: int, desc: str) -> Any:
    from tqdm.auto import tqdm

    # None: shown only if the build is still running after 2 s.
    return tqdm(total=total, desc=desc, unit="run", disable=progress is False, delay=0.0 if progress else 2.0, leave=False)


def _run_cycles(
    robots: list[Robot],
    gaits: list[Gait],
    n_cycles: int,
    options: Optional[SolverOptions],
    progress: Optional[bool],
    executor: Optional[Executor],
    chunk_size: Optional[int],
    desc: str,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Runs every (robot, gait) pair for ``n_cycles`` in chunks; results do not depend on the
    chunking or the executor (each run is deterministic and independent)."""
    n = len(gaits)
    if chunk_size is None:
        cores = os.cpu_count() or 1
        chunk_size = max(8 * cores, math.ceil(n / 10)) if executor is None else max(1, math.ceil(n / 32))
    if isinstance(chunk_size, bool) or not isinstance(chunk_size, (int, np.integer)) or chunk_size < 1:
        raise InvalidParameterError(f"chunk_size = {chunk_size!r} is not allowed: an integer >= 1")
    bounds = [(s, min(s + int(chunk_size), n)) for s in range(0, n, int(chunk_size))]
    states = np.empty((n, n_cycles + 1, 6))
    status = np.empty(n, dtype=np.int64)
    nfev = np.empty(n, dtype=np.int64)
    with _progress_bar(progress, n, desc) as bar:
        if executor is None:
            for s, e in bounds:
                states[s:e], status[s:e], nfev[s:e] = _simulate_chunk(robots[s:e], gaits[s:e], n_cycles, options)
                bar.update(e - s)
        else:
            futures: list[tuple[int, int, Future[Any]]] = [
                (s, e, executor.submit(_simulate_chunk, robots[s:e], gaits[s:e], n_cycles, options)) for s, e in bounds
            ]
            for s, e, fut in futures:  # in submission order: placement never depends on timing
                states[s:e], status[s:e], nfev[s:e] = fut.result()
                bar.update(e - s)
    return states, status, nfev


def _cycle_measures(states: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per cycle, from boundary states (..., n_cycles + 1, 6): direction of the displacement
    relative to the heading at the cycle's start [deg, in (-180, 180]], step length [m], and
    heading change [deg]; each shape (..., n_cycles)."""
    d = states[..., 1:, 0:2] - states[..., :-1, 0:2]
    xi0 = states[..., :-1, 4]
    rel = np.arctan2(d[..., 1], d[..., 0]) - xi0
    theta = np.degrees(np.arctan2(np.sin(rel), np.cos(rel)))
    step = np.hypot(d[..., 0], d[..., 1])
    turn = np.degrees(states[..., 1:, 4] - xi0)
    return theta, step, turn


def _circular_mean_deg(theta_deg: np.ndarray, axis: int = -1) -> np.ndarray:
    rad = np.radians(theta_deg)
    return np.degrees(np.arctan2(np.mean(np.sin(rad), axis=axis), np.mean(np.cos(rad), axis=axis)))


# --------------------------------------------------------------------------------------------
# saving and loading


def _to_jsonable(value: Any) -> Any:
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: _to_jsonable(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if isinstance(value, (list, tuple)):
        return [_to_jsonable(v) for v in value]
    if isinstance(value, dict):
        return {k: _to_jsonable(v) for k, v in value.items()}
    if isinstance(value, (np.floating, np.integer)):
        return value.item()
    return value


def _robot_from(d: dict[str, Any]) -> Robot:
    d = dict(d)
    if isinstance(d.get("mu"), list):
        d["mu"] = tuple(d["mu"])
    d["com_offset"] = tuple(d["com_offset"])
    return Robot(**d)


def _save(obj: Any, path: PathLike) -> Path:
    path = Path(path)
    if path.suffix != ".npz":
        raise InvalidParameterError(f"map file {path}: allowed ending is .npz")
    from . import __version__

    arrays = {f.name: getattr(obj, f.name) for f in dataclasses.fields(obj) if isinstance(getattr(obj, f.name), np.ndarray)}
    meta = {f.name: _to_jsonable(getattr(obj, f.name)) for f in dataclasses.fields(obj) if f.name not in arrays}
    meta["format"] = _FORMAT[type(obj).__name__]
    meta["tripedal_version"] = __version__
    np.savez(path, __meta__=np.array(json.dumps(meta)), **arrays)
    return path


def _load(cls: type, path: PathLike) -> dict[str, Any]:
    path = Path(path)
    expected = _FORMAT[cls.__name__]
    try:
        with np.load(path, allow_pickle=False) as data:
            meta = json.loads(str(data["__meta__"][()]))
            arrays = {k: data[k] for k in data.files if k != "__meta__"}
    except FileNotFoundError:
        raise InvalidParameterError(f"map file {path} does not exist") from None
    except (OSError, ValueError, KeyError, zipfile.BadZipFile, EOFError, json.JSONDecodeError) as e:
        raise InvalidParameterError(f"map file {path} is corrupt or not a tripedal map ({type(e).__name__}: {e})") from None
    if not isinstance(meta, dict) or meta.get("format") != expected:
        found = meta.get("format") if isinstance(meta, dict) else None
        raise InvalidParameterError(f"map file {path} holds {found!r}: allowed is a {expected} file")
    meta.pop("format")
    meta.pop("tripedal_version", None)
    names = {f.name for f in dataclasses.fields(cls)}
    values = {**meta, **arrays}
    if set(values) != names:
        raise InvalidParameterError(f"map file {path} is corrupt: fields {sorted(set(values) ^ names)} are missing or unexpected")
    values["robot"] = _robot_from(values["robot"])
    for k in ("n_cycles", "transient_cycles"):
        values[k] = int(values[k])
    return values


# --------------------------------------------------------------------------------------------
# the map


@dataclass(frozen=True, eq=False)
class GaitMap:
    """A gait map M: direction of travel theta [deg] of ``[alpha, a, -a]`` versus alpha [deg].

    Arrays: ``alphas_deg`` (n_alpha,) [deg]; ``mus`` (n_mu,) [-]; ``theta_deg`` (n_mu, n_alpha)
    [deg], M for each mu; ``theta_avg_deg`` (n_alpha,) [deg], M_avg (mean over mus);
    ``cycle_theta_deg``, ``step_length_m`` [m], ``heading_change_deg`` [deg], each
    (n_mu, n_alpha, n_cycles): every cycle's direction (relative to the heading at its start),
    step length and turn; ``nfev`` (n_mu, n_alpha): right-hand sides per run.
    Settings: the ``robot`` (its mu replaced by each of ``mus``), ``n_cycles``,
    ``transient_cycles``, ``amplitude_deg`` of the two anti-phase limbs [deg], ``frequency``
    [Hz], and the solver ``options`` as a dict.
    """

    alphas_deg: np.ndarray
    mus: np.ndarray
    theta_deg: np.ndarray
    theta_avg_deg: np.ndarray
    cycle_theta_deg: np.ndarray
    step_length_m: np.ndarray
    heading_change_deg: np.ndarray
    nfev: np.ndarray
    robot: Robot
    n_cycles: int
    transient_cycles: int
    amplitude_deg: float = 30.0
    frequency: float = 1.0
    options: dict[str, Any] = field(default_factory=dict)

    def theta_for(self, alpha_deg: Any) -> np.ndarray:
        """M_avg at ``alpha_deg`` [deg] (scalar or array), linear interpolation [deg]; raises
        outside the map's alpha range."""
        a = np.asarray(alpha_deg, dtype=float)
        lo, hi = float(self.alphas_deg[0]), float(self.alphas_deg[-1])
        if not np.all(np.isfinite(a)) or np.any(a < lo) or np.any(a > hi):
            raise InvalidParameterError(f"alpha_deg = {a.tolist()} is not allowed: the map covers [{lo}, {hi}] deg")
        return np.interp(a, self.alphas_deg, self.theta_avg_deg)

    def alpha_for(self, theta_deg: Any, clip: bool = False) -> np.ndarray:
        """Inverts M_avg: the alpha [deg] whose direction is ``theta_deg`` [deg] (scalar or array).

        Requires M_avg to be strictly increasing from the map's first alpha up to the asked
        angle (raises otherwise). Angles outside the map's range raise, unless ``clip``, which
        saturates them at the first/last alpha (for angles in [0, 60] deg, the zone's range).
        """
        t = np.asarray(theta_deg, dtype=float)
        if not np.all(np.isfinite(t)):
            raise InvalidParameterError(f"theta_deg = {t.tolist()} is not allowed: finite angles [deg]")
        th = self.theta_avg_deg
        rising = np.diff(th) > 0.0
        n_mono = len(th) if rising.all() else int(np.argmin(rising)) + 1  # strictly increasing prefix
        lo, hi = float(th[0]), float(th[n_mono - 1])
        if clip:
            if np.any(t < min(lo, 0.0)) or np.any(t > max(hi, 60.0)):
                raise InvalidParameterError(f"theta_deg = {t.tolist()} is not allowed: [0, 60] deg when clipping")
            if n_mono < len(th) and np.any(t > hi):
                raise InvalidParameterError(
                    f"the gait map is not monotone beyond theta = {hi:.3f} deg (alpha = {self.alphas_deg[n_mono - 1]} deg): "
                    f"cannot invert it at theta_deg = {t.tolist()}"
                )
            t = np.clip(t, lo, hi)
        elif np.any(t < lo) or np.any(t > hi):
            if n_mono < len(th) and np.all(t >= lo):
                raise InvalidParameterError(
                    f"the gait map is not monotone beyond theta = {hi:.3f} deg (alpha = {self.alphas_deg[n_mono - 1]} deg): "
                    f"cannot invert it at theta_deg = {t.tolist()}"
                )
            raise InvalidParameterError(f"theta_deg = {t.tolist()} is not allowed: the map covers [{lo:.4f}, {hi:.4f}] deg")
        return np.interp(t, th[:n_mono], self.alphas_deg[:n_mono])

    def for_mu(self, mu_index: int) -> GaitMap:
        """The single-mu map M for ``mus[mu_index]`` (its M_avg is that mu's curve)."""
        i = int(mu_index)
        return dataclasses.replace(
            self,
            mus=self.mus[i : i + 1],
            theta_deg=self.theta_deg[i : i + 1],
            theta_avg_deg=self.theta_deg[i].copy(),
            cycle_theta_deg=self.cycle_theta_deg[i : i + 1],
            step_length_m=self.step_length_m[i : i + 1],
            heading_change_deg=self.heading_change_deg[i : i + 1],
            nfev=self.nfev[i : i + 1],
        )

    def save(self, path: PathLike) -> Path:
        """Writes the map to ``path`` (.npz: arrays plus JSON metadata with the package version)."""
        return _save(self, path)

    @classmethod
    def load(cls, path: PathLike) -> GaitMap:
        """Reads a map written by :meth:`save`; a corrupt or foreign file raises InvalidParameterError."""
        return cls(**_load(cls, path))

    def equals(self, other: GaitMap) -> bool:
        """True if every array and setting is identical (bit for bit)."""
        return _equal(self, other)

    def plot(self, ax: Optional[Axes] = None, measured: Optional[PathLike] = None) -> Axes:
        """Draws Fig. 4: theta [deg] versus alpha [deg], one curve per mu and M_avg.

        ``measured``: an optional CSV of measured points, columns ``alpha_deg,theta_deg``
        (a header row is allowed), drawn as markers.
        """
        from .plotting import new_axes

        ax = ax or new_axes(figsize=(5.5, 4.5))
        for i, mu in enumerate(self.mus):
            ax.plot(self.alphas_deg, self.theta_deg[i], lw=1.0, ls="--", label=f"M, mu = {mu:g}")
        ax.plot(self.alphas_deg, self.theta_avg_deg, lw=2.2, color="C3", label="M_avg")
        if measured is not None:
            pts = _read_points(measured)
            ax.plot(pts[:, 0], pts[:, 1], "o", color="C0", mfc="none", label="measured")
        ax.set_xlabel("alpha [deg]")
        ax.set_ylabel("theta [deg]")
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize="small")
        ax.set_title(f"gait map [alpha, {self.amplitude_deg:g}, -{self.amplitude_deg:g}] deg, {self.frequency:g} Hz")
        return ax


def _equal(a: Any, b: Any) -> bool:
    if type(a) is not type(b):
        return False
    for f in dataclasses.fields(a):
        x, y = getattr(a, f.name), getattr(b, f.name)
        if isinstance(x, np.ndarray):
            if not (isinstance(y, np.ndarray) and x.shape == y.shape and x.dtype == y.dtype and np.array_equal(x, y, equal_nan=x.dtype.kind == "f")):
                return False
        elif _to_jsonable(x) != _to_jsonable(y):
            return False
    return True


def _read_points(path: PathLike) -> np.ndarray:
    try:
        pts = np.genfromtxt(path, delimiter=",", comments="#", dtype=float)
    except (OSError, ValueError) as e:
        raise InvalidParameterError(f"measured points {path}: {e}") from None
    pts = np.atleast_2d(pts)
    pts = pts[~np.all(np.isnan(pts), axis=1)]  # a header row reads as NaN
    if pts.ndim != 2 or pts.shape[1] != 2 or not np.all(np.isfinite(pts)):
        raise InvalidParameterError(f"measured points {path}: allowed is a CSV of finite alpha_deg,theta_deg rows")
    return pts


def _options_dict(options: Optional[SolverOptions]) -> dict[str, Any]:
    return _to_jsonable(options if options is not None else SolverOptions())  # type: ignore[no-any-return]


def build_gait_map(
    robot: Robot = Robot(),
    mus: Sequence[float] = (0.33, 0.59, 0.87),
    alphas_deg: Any = np.arange(0, 31),
    n_cycles: int = 10,
    transient_cycles: int = 2,
    options: Optional[SolverOptions] = None,
    progress: Optional[bool] = None,
    executor: Optional[Executor] = None,
    amplitude_deg: float = 30.0,
    frequency: float = 1.0,
    chunk_size: Optional[int] = None,
) -> GaitMap:
    """Builds the gait map M (and M_avg) by simulating ``[alpha, a, -a]`` from rest.

    ``robot``: every field but mu is used; ``mus`` [-] (n_mu,); ``alphas_deg`` [deg] (n_alpha,),
    increasing for inversion; ``n_cycles`` cycles per run, the first ``transient_cycles`` left
    out of the average; ``options``: solver settings passed through (None: ``SolverOptions()``,
    rtol 1e-6, atol 1e-9). ``progress``: None shows a tqdm bar if the build lasts over 2 s,
    True always, False never. ``executor``: any ``concurrent.futures.Executor`` (e.g. a dask
    ``Client.get_executor()``) to run the chunks of ``chunk_size`` runs, each one Rust batch;
    the result is the same bit for bit with or without it. Raises GaitMapBuildError if a run fails.
    """
    mus_a = _mus(mus)
    alphas = _angles("alphas_deg", alphas_deg)
    n_cycles, transient_cycles = _cycles(n_cycles, transient_cycles)
    robots = [robot.replace(mu=float(m)) for m in mus_a for _ in alphas]
    gaits = [omnidirectional(float(a), amplitude_deg=amplitude_deg, frequency=frequency) for _ in mus_a for a in alphas]
    states, status, nfev = _run_cycles(robots, gaits, n_cycles, options, progress, executor, chunk_size, "gait map")
    shape = (len(mus_a), len(alphas))
    if np.any(status != 0):
        bad = [(float(mus_a[i // len(alphas)]), float(alphas[i % len(alphas)]), int(status[i])) for i in np.flatnonzero(status)]
        raise GaitMapBuildError(f"{len(bad)} runs failed, (mu, alpha_deg, status): {bad[:5]}", status.reshape(shape))
    theta, step, turn = (m.reshape(shape + (n_cycles,)) for m in _cycle_measures(states))
    theta_mu = _circular_mean_deg(theta[..., transient_cycles:])
    return GaitMap(
        alphas_deg=alphas,
        mus=mus_a,
        theta_deg=theta_mu,
        theta_avg_deg=np.mean(theta_mu, axis=0),
        cycle_theta_deg=theta,
        step_length_m=step,
        heading_change_deg=turn,
        nfev=nfev.reshape(shape),
        robot=robot,
        n_cycles=n_cycles,
        transient_cycles=transient_cycles,
        amplitude_deg=float(amplitude_deg),
        frequency=float(frequency),
        options=_options_dict(options),
    )


def default_map_path() -> Path:
    """Path of the shipped default map (built by ``scripts/build_default_map.py``)."""
    return Path(str(resources.files("tripedal") / "data" / DEFAULT_MAP_FILE))


@lru_cache(maxsize=1)
def default_gait_map() -> GaitMap:
    """The shipped default map (paper's robot, mus 0.33/0.59/0.87, alpha 0..30 deg), loaded once."""
    return GaitMap.load(default_map_path())


# --------------------------------------------------------------------------------------------
# Monte-Carlo builds


class Distribution(Protocol):
    """Anything that draws ``size`` independent values from a NumPy Generator."""

    def sample(self, rng: np.random.Generator, size: int) -> np.ndarray: ...


@dataclass(frozen=True)
class Normal:
    """Normal distribution, ``mean`` and standard deviation ``std`` in the parameter's unit."""

    mean: float
    std: float

    def __post_init__(self) -> None:
        if not (math.isfinite(self.mean) and math.isfinite(self.std) and self.std >= 0.0):
            raise InvalidParameterError(f"Normal(mean={self.mean}, std={self.std}) is not allowed: finite mean, std >= 0")

    def sample(self, rng: np.random.Generator, size: int) -> np.ndarray:
        return rng.normal(self.mean, self.std, size)


@dataclass(frozen=True)
class Uniform:
    """Uniform distribution on [low, high] in the parameter's unit."""

    low: float
    high: float

    def __post_init__(self) -> None:
        if not (math.isfinite(self.low) and math.isfinite(self.high) and self.low <= self.high):
            raise InvalidParameterError(f"Uniform(low={self.low}, high={self.high}) is not allowed: finite, low <= high")

    def sample(self, rng: np.random.Generator, size: int) -> np.ndarray:
        return rng.uniform(self.low, self.high, size)


#: Robot fields a Monte-Carlo build can vary, in the order they are drawn.
UNCERTAIN_FIELDS = ("mu", "mass", "inertia", "limb_length", "hinge_radius")


@dataclass(frozen=True)
class Uncertainty:
    """Distributions of uncertain parameters; None keeps the nominal robot's value.

    ``mu`` [-] (one value for all three contacts), ``mass`` [kg], ``inertia`` [kg m^2],
    ``limb_length`` [m], ``hinge_radius`` [m]; ``amplitude_error_deg`` [deg]: an additive
    error drawn independently for each limb and added to its commanded amplitude. The default
    is the paper's sandpaper friction, mu = 0.85 +- 0.043 (taken as one standard deviation).
    """

    mu: Optional[Distribution] = Normal(0.85, 0.043)
    mass: Optional[Distribution] = None
    inertia: Optional[Distribution] = None
    limb_length: Optional[Distribution] = None
    hinge_radius: Optional[Distribution] = None
    amplitude_error_deg: Optional[Distribution] = None

    def describe(self) -> dict[str, Any]:
        """A JSON-able description (distribution name and parameters per field)."""
        return {
            f.name: None if getattr(self, f.name) is None else {"type": type(getattr(self, f.name)).__name__, **_to_jsonable(getattr(self, f.name))}
            for f in dataclasses.fields(self)
        }


def _draw(uncertainty: Uncertainty, robot: Robot, seed: Any, n_samples: int) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """Parameters of every sample, each from its own child of ``SeedSequence(seed)``, so sample
    ``i`` is the same whatever the chunking or worker count. Returns {field: (n,)} and the
    amplitude errors (n, 3) [deg]."""
    children = np.random.SeedSequence(seed).spawn(n_samples)
    values = {name: np.full(n_samples, getattr(robot, name), dtype=float) for name in UNCERTAIN_FIELDS if name != "mu"}
    values["mu"] = np.array([np.mean(robot.mu_per_limb)] * n_samples)
    errors = np.zeros((n_samples, 3))
    for i, child in enumerate(children):
        rng = np.random.default_rng(child)
        for name in UNCERTAIN_FIELDS:
            dist = getattr(uncertainty, name)
            if dist is not None:
                values[name][i] = float(dist.sample(rng, 1)[0])
        if uncertainty.amplitude_error_deg is not None:
            errors[i] = uncertainty.amplitude_error_deg.sample(rng, 3)
    return values, errors


@dataclass(frozen=True, eq=False)
class MonteCarloGaitMap:
    """A Monte-Carlo gait map: M for ``n_samples`` robots drawn from an :class:`Uncertainty`.

    ``alphas_deg`` (n_alpha,) [deg]; ``theta_samples_deg`` (n_samples, n_alpha) [deg] (NaN
    where a run failed, see ``status`` (n_samples, n_alpha)); ``theta_mean_deg`` (n_alpha,)
    [deg], the mean map over successful samples; ``percentiles`` (n_p,) [%] and
    ``theta_percentiles_deg`` (n_p, n_alpha) [deg]; ``step_length_m`` (n_samples, n_alpha) [m]
    mean step after the transient; the drawn parameters ``sample_mu``, ``sample_mass``
    [kg], ``sample_inertia`` [kg m^2], ``sample_limb_length`` [m], ``sample_hinge_radius`` [m],
    each (n_samples,), and ``sample_amplitude_error_deg`` (n_samples, 3) [deg]. Settings:
    nominal ``robot``, ``seed``, ``uncertainty`` (described), cycles, amplitude, frequency, options.
    """

    alphas_deg: np.ndarray
    theta_samples_deg: np.ndarray
    theta_mean_deg: np.ndarray
    percentiles: np.ndarray
    theta_percentiles_deg: np.ndarray
    step_length_m: np.ndarray
    status: np.ndarray
    sample_mu: np.ndarray
    sample_mass: np.ndarray
    sample_inertia: np.ndarray
    sample_limb_length: np.ndarray
    sample_hinge_radius: np.ndarray
    sample_amplitude_error_deg: np.ndarray
    robot: Robot
    seed: Any
    uncertainty: dict[str, Any]
    n_cycles: int
    transient_cycles: int
    amplitude_deg: float = 30.0
    frequency: float = 1.0
    options: dict[str, Any] = field(default_factory=dict)

    @property
    def n_samples(self) -> int:
        return int(self.theta_samples_deg.shape[0])

    @property
    def n_failed(self) -> int:
        """Runs that did not finish (their theta is NaN)."""
        return int(np.count_nonzero(self.status))

    def band(self, low: float, high: float) -> tuple[np.ndarray, np.ndarray]:
        """The band between percentiles ``low`` and ``high`` [%] of theta [deg], each (n_alpha,)."""
        lo, hi = np.nanpercentile(self.theta_samples_deg, [low, high], axis=0)
        return lo, hi

    def equals(self, other: MonteCarloGaitMap) -> bool:
        """True if every array and setting is identical (bit for bit)."""
        return _equal(self, other)

    def save(self, path: PathLike) -> Path:
        """Writes the map to ``path`` (.npz plus JSON metadata)."""
        return _save(self, path)

    @classmethod
    def load(cls, path: PathLike) -> MonteCarloGaitMap:
        """Reads a file written by :meth:`save`; a corrupt or foreign file raises InvalidParameterError."""
        return cls(**_load(cls, path))

    def plot(self, ax: Optional[Axes] = None, color: str = "C3", label: Optional[str] = None) -> Axes:
        """Draws the mean map and the band between the outermost percentiles: theta [deg] vs alpha [deg]."""
        from .plotting import new_axes

        ax = ax or new_axes(figsize=(5.5, 4.5))
        p = self.percentiles
        lo, hi = self.theta_percentiles_deg[0], self.theta_percentiles_deg[-1]
        name = label or f"mu {self.uncertainty.get('mu')}"
        ax.fill_between(self.alphas_deg, lo, hi, color=color, alpha=0.25, lw=0, label=f"{p[0]:g}-{p[-1]:g} % band, {name}")
        ax.plot(self.alphas_deg, self.theta_mean_deg, color=color, lw=1.8, label=f"mean of {self.n_samples} samples, {name}")
        ax.set_xlabel("alpha [deg]")
        ax.set_ylabel("theta [deg]")
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize="small")
        return ax


def build_monte_carlo_map(
    n_samples: int,
    seed: Any,
    uncertainty: Uncertainty = Uncertainty(),
    robot: Robot = Robot(),
    alphas_deg: Any = np.arange(0, 31),
    n_cycles: int = 10,
    transient_cycles: int = 2,
    percentiles: Sequence[float] = (2.5, 50.0, 97.5),
    options: Optional[SolverOptions] = None,
    progress: Optional[bool] = None,
    executor: Optional[Executor] = None,
    amplitude_deg: float = 30.0,
    frequency: float = 1.0,
    chunk_size: Optional[int] = None,
) -> MonteCarloGaitMap:
    """Builds ``n_samples`` gait maps for robots drawn from ``uncertainty`` around ``robot``.

    ``seed``: anything ``numpy.random.SeedSequence`` accepts; sample ``i`` draws from child
    ``i``, so the result depends only on (seed, n_samples, uncertainty), never on
    ``executor``, ``chunk_size`` or the number of workers. Every sample runs every alpha
    (n_samples x n_alpha simulations). Invalid drawn parameters (e.g. a negative mu) raise
    before any run. Failed runs give NaN and a non-zero ``status``; statistics skip them.
    Other arguments as in :func:`build_gait_map`.
    """
    if isinstance(n_samples, bool) or not isinstance(n_samples, (int, np.integer)) or n_samples < 1:
        raise InvalidParameterError(f"n_samples = {n_samples!r} is not allowed: an integer >= 1")
    alphas = _angles("alphas_deg", alphas_deg)
    n_cycles, transient_cycles = _cycles(n_cycles, transient_cycles)
    pct = np.asarray(percentiles, dtype=float).reshape(-1)
    if pct.size == 0 or not np.all(np.isfinite(pct)) or np.any(pct < 0) or np.any(pct > 100) or np.any(np.diff(pct) <= 0):
        raise InvalidParameterError(f"percentiles = {pct.tolist()} is not allowed: increasing values in [0, 100] [%]")
    values, errors = _draw(uncertainty, robot, seed, int(n_samples))
    robots = []
    for i in range(int(n_samples)):
        try:
            robots.append(robot.replace(**{name: float(values[name][i]) for name in UNCERTAIN_FIELDS}))
        except ValueError as e:
            raise InvalidParameterError(f"Monte-Carlo sample {i} has invalid parameters: {e}") from None
    gaits = []
    for i in range(int(n_samples)):
        for a in alphas:
            base = omnidirectional(float(a), amplitude_deg=amplitude_deg, frequency=frequency).amplitudes_deg
            amps = tuple(float(b + e) for b, e in zip(base, errors[i]))
            try:
                gaits.append(Gait(amps, frequency=frequency))  # type: ignore[arg-type]
            except ValueError as e:
                raise InvalidParameterError(f"Monte-Carlo sample {i}, alpha {a} deg: {e}") from None
    run_robots = [r for r in robots for _ in alphas]
    states, status, _ = _run_cycles(run_robots, gaits, n_cycles, options, progress, executor, chunk_size, "Monte-Carlo map")
    shape = (int(n_samples), len(alphas))
    theta, step, _ = (m.reshape(shape + (n_cycles,)) for m in _cycle_measures(states))
    status = status.reshape(shape)
    samples = _circular_mean_deg(theta[..., transient_cycles:])
    samples[status != 0] = np.nan
    steps = np.mean(step[..., transient_cycles:], axis=-1)
    steps[status != 0] = np.nan
    with np.errstate(all="ignore"):
        mean = np.nanmean(samples, axis=0) if np.any(status == 0) else np.full(len(alphas), np.nan)
        bands = np.nanpercentile(samples, pct, axis=0) if np.any(status == 0) else np.full((pct.size, len(alphas)), np.nan)
    return MonteCarloGaitMap(
        alphas_deg=alphas,
        theta_samples_deg=samples,
        theta_mean_deg=mean,
        percentiles=pct,
        theta_percentiles_deg=bands,
        step_length_m=steps,
        status=status,
        sample_mu=values["mu"],
        sample_mass=values["mass"],
        sample_inertia=values["inertia"],
        sample_limb_length=values["limb_length"],
        sample_hinge_radius=values["hinge_radius"],
        sample_amplitude_error_deg=errors,
        robot=robot,
        seed=_to_jsonable(seed),
        uncertainty=uncertainty.describe(),
        n_cycles=n_cycles,
        transient_cycles=transient_cycles,
        amplitude_deg=float(amplitude_deg),
        frequency=float(frequency),
        options=_options_dict(options),
    )


# --------------------------------------------------------------------------------------------
# friction estimation (the inverse problem)


@dataclass(frozen=True)
class FrictionEstimate:
    """Least-squares mu from observed (alpha, theta) pairs.

    ``mu`` [-] and its standard uncertainty ``mu_std`` [-] (linearised: theta noise over the
    sensitivity d theta / d mu; inf if theta does not depend on mu there); ``theta_std_deg``
    [deg], the noise used (given, or the residual standard deviation); ``residual_rms_deg``
    [deg]; ``mu_grid`` (m,) and ``sse_deg2`` (m,) [deg^2], the misfit curve; ``at_bound``:
    the minimum sits at the edge of the map's mus (the true mu may lie outside).
    """

    mu: float
    mu_std: float
    theta_std_deg: float
    residual_rms_deg: float
    n_points: int
    at_bound: bool
    mu_grid: np.ndarray
    sse_deg2: np.ndarray


def estimate_mu(
    alphas_deg: Any, thetas_deg: Any, gait_map: GaitMap, theta_std_deg: Optional[float] = None, grid_points: int = 2001
) -> FrictionEstimate:
    """Estimates mu by fitting observed directions against the per-mu maps of ``gait_map``.

    ``alphas_deg``, ``thetas_deg`` [deg], shape (n,): observed alpha and direction (body frame,
    same definition as the map). ``gait_map`` needs at least 2 mus (a polynomial of degree
    min(n_mu - 1, 3) in mu is fitted to each observation's model direction). ``theta_std_deg``
    [deg]: measurement noise; None estimates it from the residuals (needs n >= 2).
    """
    a = _angles("alphas_deg", alphas_deg)
    t = np.asarray(thetas_deg, dtype=float).reshape(-1)
    if t.shape != a.shape or not np.all(np.isfinite(t)):
        raise InvalidParameterError(f"thetas_deg has {t.size} values: allowed is {a.size} finite angles [deg], one per alpha")
    if len(gait_map.mus) < 2:
        raise InvalidParameterError(f"gait_map has {len(gait_map.mus)} mu: allowed is a map built at >= 2 mus")
    if theta_std_deg is None and a.size < 2:
        raise InvalidParameterError("one observation cannot estimate its own noise: give theta_std_deg or >= 2 pairs")
    if theta_std_deg is not None and not (math.isfinite(theta_std_deg) and theta_std_deg > 0):
        raise InvalidParameterError(f"theta_std_deg = {theta_std_deg!r} is not allowed: a finite value > 0 [deg]")
    lo_a, hi_a = gait_map.alphas_deg[0], gait_map.alphas_deg[-1]
    if np.any(a < lo_a) or np.any(a > hi_a):
        raise InvalidParameterError(f"alphas_deg = {a.tolist()} is not allowed: the map covers [{lo_a}, {hi_a}] deg")
    model = np.array([np.interp(a, gait_map.alphas_deg, row) for row in gait_map.theta_deg])  # (n_mu, n)
    deg = min(len(gait_map.mus) - 1, 3)
    coef = np.polynomial.polynomial.polyfit(gait_map.mus, model, deg)  # (deg + 1, n)
    grid = np.linspace(gait_map.mus.min(), gait_map.mus.max(), int(grid_points))
    pred = np.polynomial.polynomial.polyval(grid, coef)  # (n, m)
    sse = np.sum((pred - t[:, None]) ** 2, axis=0)
    k = int(np.argmin(sse))
    mu = float(grid[k])
    slope = np.polynomial.polynomial.polyval(mu, np.polynomial.polynomial.polyder(coef))  # (n,) [deg per unit mu]
    rms = math.sqrt(sse[k] / a.size)
    noise = float(theta_std_deg) if theta_std_deg is not None else math.sqrt(sse[k] / (a.size - 1))
    sens = math.sqrt(float(np.sum(slope**2)))
    return FrictionEstimate(
        mu=mu,
        mu_std=noise / sens if sens > 0 else math.inf,
        theta_std_deg=noise,
        residual_rms_deg=rms,
        n_points=int(a.size),
        at_bound=k in (0, len(grid) - 1),
        mu_grid=grid,
        sse_deg2=sse,
    )


# --------------------------------------------------------------------------------------------
# omnidirectional accuracy


@dataclass(frozen=True)
class AccuracyReport:
    """Commanded versus achieved direction of the omnidirectional gait (body frame).

    ``theta_command_deg``, ``theta_achieved_deg``, ``error_deg`` (achieved - command, wrapped
    into (-180, 180]) [deg], ``step_length_m`` [m] (mean step after the transient), each (n,);
    ``amplitudes_deg`` (n, 3) [deg], the selected gaits; ``mean_abs_error_deg`` and
    ``max_abs_error_deg`` [deg].
    """

    theta_command_deg: np.ndarray
    theta_achieved_deg: np.ndarray
    error_deg: np.ndarray
    step_length_m: np.ndarray
    amplitudes_deg: np.ndarray
    mean_abs_error_deg: float
    max_abs_error_deg: float


def omnidirectional_accuracy(
    gait_map: Optional[GaitMap] = None,
    thetas_deg: Any = np.arange(0.0, 360.0, 5.0),
    robot: Robot = Robot(),
    n_cycles: int = 10,
    transient_cycles: int = 2,
    options: Optional[SolverOptions] = None,
    progress: Optional[bool] = None,
    executor: Optional[Executor] = None,
) -> AccuracyReport:
    """Commands each ``thetas_deg`` [deg] through zone selection and M_avg of ``gait_map``
    (default: the shipped map), simulates ``robot`` from rest, and measures the achieved
    direction exactly as the map defines it (cycles after ``transient_cycles``)."""
    from .gaits import select_amplitudes

    gm = gait_map or default_gait_map()
    cmd = np.asarray(thetas_deg, dtype=float).reshape(-1)
    if cmd.size == 0 or not np.all(np.isfinite(cmd)):
        raise InvalidParameterError(f"thetas_deg = {cmd.tolist()} is not allowed: at least one finite angle [deg]")
    n_cycles, transient_cycles = _cycles(n_cycles, transient_cycles)
    amps = np.array([select_amplitudes(float(c), gm) for c in cmd])
    gaits = [Gait(tuple(row), frequency=gm.frequency) for row in amps]  # type: ignore[arg-type]
    states, status, _ = _run_cycles([robot] * len(gaits), gaits, n_cycles, options, progress, executor, None, "accuracy sweep")
    if np.any(status != 0):
        raise GaitMapBuildError(f"runs failed at theta_deg = {cmd[status != 0].tolist()}", status)
    theta, step, _ = _cycle_measures(states)
    achieved = _circular_mean_deg(theta[:, transient_cycles:])
    err = (achieved - cmd + 180.0) % 360.0 - 180.0
    return AccuracyReport(
        theta_command_deg=cmd,
        theta_achieved_deg=achieved,
        error_deg=err,
        step_length_m=np.mean(step[:, transient_cycles:], axis=1),
        amplitudes_deg=amps,
        mean_abs_error_deg=float(np.mean(np.abs(err))),
        max_abs_error_deg=float(np.max(np.abs(err))),
    )


# --------------------------------------------------------------------------------------------
# local scale-out


def _one_rayon_thread() -> None:
    os.environ["RAYON_NUM_THREADS"] = "1"  # read when the worker's first batch builds its pool


def process_pool(workers: int) -> Executor:
    """An executor of ``workers`` spawned processes, each running its Rust batches on one thread
    (so ``workers`` is the number of cores used). Close it with ``shutdown()`` or ``with``."""
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    if isinstance(workers, bool) or not isinstance(workers, (int, np.integer)) or workers < 1:
        raise InvalidParameterError(f"workers = {workers!r} is not allowed: an integer >= 1")
    return ProcessPoolExecutor(int(workers), mp_context=multiprocessing.get_context("spawn"), initializer=_one_rayon_thread)
