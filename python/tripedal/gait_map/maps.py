"""Gait maps M: the direction of travel theta [deg] of ``[alpha, 30, -30]`` as a function of alpha.

The map definition (paper, "Gait Map"): for each mu and alpha, run ``[alpha, 30, -30]`` from
rest (on a robot of N limbs the family of :func:`tripedal.gaits.family_amplitudes`, lead limb
1; the map's ``robot`` carries N as its ``n_limbs``); for each cycle take the angle of that cycle's displacement relative to the heading at the
cycle's start; average (circular mean) the cycles after ``transient_cycles``. M_avg is the
mean over the mus: the steady map, the direction of a gait that runs on and on.

A command map (``per_command=CommandSpec(...)``) is the same for one command as the robot runs
it: its cycles from rest, then the limbs still while the body coasts to rest; its direction is
that of the net displacement relative to the heading at the command's start (so the body's turn
during the command is part of it), with the command's step and turn. The authors' firmware
stops between commands, so on the robot every command goes where the command map says, not the
steady map (at 2 cycles up to 16 deg apart, at 1 cycle up to 34 deg).

The shipped maps (the steady :func:`default_gait_map` and the command maps
:func:`default_command_map` for 1 and 2 cycles per command) are built by
``scripts/build_default_map.py``.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from concurrent.futures import Executor
from dataclasses import dataclass, field
from functools import lru_cache
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING, Any, Optional, Union, cast, overload

import numpy as np

from .. import _extensions
from .. import _validation as check
from .._files import PathLike
from ..angles import circular_mean_deg
from ..command import CommandSpec
from ..exceptions import GaitMapBuildError, InvalidParameterError, _short
from ..gaits import omnidirectional
from ..model import Gait, Robot, SolverOptions, SteadyState
from ..surface import Surface, check_robot_on
from .io import load_fields, maps_equal, options_dict, save_map
from .runner import DEFAULT_ALPHAS_DEG, check_alphas, check_cycles, check_mus, cycle_measures, run_cycles

if TYPE_CHECKING:
    import pandas as pd
    from matplotlib.axes import Axes

__all__ = [
    "COMMAND_MAP_FILES",
    "DEFAULT_MAP_FILE",
    "GaitMap",
    "MapSweep",
    "build_gait_map",
    "command_map_path",
    "default_command_map",
    "default_gait_map",
    "default_map_path",
]

#: Angles given as an array: a sequence of numbers or a NumPy array [deg].
Angles = Union[Sequence[float], np.ndarray]

#: Name of the shipped default (steady) map inside the package's ``data`` folder.
DEFAULT_MAP_FILE = "default_gait_map.npz"
#: Names of the shipped command maps there, by cycles per command.
COMMAND_MAP_FILES = {1: "command_map_1cycle.npz", 2: "command_map_2cycles.npz"}


@dataclass(frozen=True, eq=False)
class GaitMap:
    """A gait map M: direction of travel theta [deg] of ``[alpha, a, -a]`` versus alpha [deg]
    (for a robot of N limbs, :attr:`n_limbs`, the family of
    :func:`tripedal.gaits.family_amplitudes` with amplitude ``a``, lead limb 1).

    Arrays: ``alphas_deg`` (n_alpha,) [deg]; ``mus`` (n_mu,) [-]; ``theta_deg`` (n_mu, n_alpha)
    [deg], M for each mu; ``theta_avg_deg`` (n_alpha,) [deg], M_avg (mean over mus);
    ``cycle_theta_deg``, ``step_length_m`` [m], ``heading_change_deg`` [deg], each
    (n_mu, n_alpha, n_cycles): every cycle's direction (relative to the heading at its start),
    step length and turn; ``nfev`` (n_mu, n_alpha): right-hand sides per run;
    ``cycles_simulated`` (n_mu, n_alpha): cycles each run integrated before its steady state
    ended it (the later cycles repeat the last one; ``n_cycles`` without a steady-state test).
    Settings: the ``robot`` (its mu replaced by each of ``mus``), ``n_cycles``,
    ``transient_cycles``, ``amplitude_deg`` of the two anti-phase limbs [deg], ``frequency``
    [Hz], the solver ``options`` as a dict, the ``steady_state`` test, and ``per_command``: None
    for a steady map, else the :class:`~tripedal.command.CommandSpec` of a command map as a dict
    (:attr:`command`). A command map holds one entry per command on the last axis (per alpha
    and mu, or per measurement for a map measured on the robot), ``n_cycles`` is the command's
    cycles and ``transient_cycles`` 0; ``step_length_m`` and ``heading_change_deg`` are then the
    command's step and turn divided by its cycles (per cycle, as in a steady map).

    ``zone_theta_deg`` (2N, n_alpha) [deg] or None: each zone's own M_avg (row ``z - 1`` for
    Table II's zone z, :func:`tripedal.gaits.zone_for`), the direction's offset from the zone's
    alpha-limb, mirrored in the zones of negative offset so that every row reads like M_avg;
    a robot whose limbs differ has one per zone (``tripedal calibrate --zones all``). None: the
    same map, M_avg, in every zone (every simulated map and files without the table).
    """

    alphas_deg: np.ndarray
    mus: np.ndarray
    theta_deg: np.ndarray
    theta_avg_deg: np.ndarray
    cycle_theta_deg: np.ndarray
    step_length_m: np.ndarray
    heading_change_deg: np.ndarray
    nfev: np.ndarray
    cycles_simulated: np.ndarray
    robot: Robot
    n_cycles: int
    transient_cycles: int
    amplitude_deg: float = 30.0
    frequency: float = 1.0
    options: dict[str, Any] = field(default_factory=dict)
    steady_state: Optional[dict[str, Any]] = None
    per_command: Optional[dict[str, Any]] = None
    zone_theta_deg: Optional[np.ndarray] = None

    @property
    def n_limbs(self) -> int:
        """The number of limbs N of the map's robot (3 for the paper's)."""
        return int(self.robot.n_limbs)

    @property
    def zone_half_width_deg(self) -> float:
        """Half the angle between neighbouring limbs [deg], ``180 / N``: the largest offset from
        the nearest limb a direction has (60 deg for three limbs)."""
        return 180.0 / self.n_limbs

    @property
    def command(self) -> Optional[CommandSpec]:
        """The command a command map is for (None for a steady map)."""
        return None if self.per_command is None else CommandSpec.from_dict(self.per_command)

    def _per_entry(self, values: np.ndarray) -> np.ndarray:
        """Per mu and alpha, (n_mu, n_alpha): the mean of ``values`` (n_mu, n_alpha, n) over a
        command map's commands times its cycles (one command), or over a steady map's cycles
        after the transient (one cycle)."""
        if self.per_command is None:
            out: np.ndarray = np.mean(values[..., self.transient_cycles :], axis=-1)
            return out
        return np.asarray(np.nanmean(values, axis=-1) * self.n_cycles)

    @overload
    def step_for(self, alpha_deg: float) -> float: ...
    @overload
    def step_for(self, alpha_deg: Angles) -> np.ndarray: ...
    def step_for(self, alpha_deg: Union[float, Angles]) -> Union[float, np.ndarray]:
        """The step [m] at ``alpha_deg`` [deg], averaged over the mus: one command's for a command
        map, one steady cycle's otherwise; a float for a number, an array for an array."""
        a = self._alphas_checked(alpha_deg)
        return _like(alpha_deg, np.interp(a, self.alphas_deg, self._per_entry(self.step_length_m).mean(axis=0)))

    @overload
    def turn_for(self, alpha_deg: float) -> float: ...
    @overload
    def turn_for(self, alpha_deg: Angles) -> np.ndarray: ...
    def turn_for(self, alpha_deg: Union[float, Angles]) -> Union[float, np.ndarray]:
        """The body's turn [deg, CCW] at ``alpha_deg`` [deg], averaged over the mus: one command's
        for a command map, one steady cycle's otherwise; a float for a number, an array for an array."""
        a = self._alphas_checked(alpha_deg)
        return _like(alpha_deg, np.interp(a, self.alphas_deg, self._per_entry(self.heading_change_deg).mean(axis=0)))

    def _alphas_checked(self, alpha_deg: Any) -> np.ndarray:
        a = check.float_array("alpha_deg", alpha_deg, "a number or an array of numbers [deg]")
        lo, hi = float(self.alphas_deg[0]), float(self.alphas_deg[-1])
        if not np.all(np.isfinite(a)) or np.any(a < lo) or np.any(a > hi):
            raise InvalidParameterError.of("alpha_deg", alpha_deg, f"angles the map covers, [{lo}, {hi}] deg")
        return a

    @overload
    def theta_for(self, alpha_deg: float) -> float: ...
    @overload
    def theta_for(self, alpha_deg: Angles) -> np.ndarray: ...
    def theta_for(self, alpha_deg: Union[float, Angles]) -> Union[float, np.ndarray]:
        """M_avg at ``alpha_deg`` [deg], linear interpolation [deg]: a float for a number, an
        array of the same shape for an array; raises outside the map's alpha range.

        >>> import tripedal
        >>> gm = tripedal.default_gait_map()
        >>> round(gm.theta_for(30.0), 1)
        59.6
        """
        return _like(alpha_deg, np.interp(self._alphas_checked(alpha_deg), self.alphas_deg, self.theta_avg_deg))

    @overload
    def alpha_for(self, theta_deg: float, clip: bool = False) -> float: ...
    @overload
    def alpha_for(self, theta_deg: Angles, clip: bool = False) -> np.ndarray: ...
    def alpha_for(self, theta_deg: Union[float, Angles], clip: bool = False) -> Union[float, np.ndarray]:
        """Inverts M_avg: the alpha [deg] whose direction is ``theta_deg`` [deg]: a float for a
        number, an array of the same shape for an array.

        Requires M_avg to be strictly increasing from the map's first alpha up to the asked
        angle (raises otherwise). Angles outside the map's range raise, unless ``clip``, which
        saturates them at the first/last alpha (for angles in [0, 180/N] deg, the zone's range:
        [0, 60] for three limbs).

        >>> import tripedal
        >>> gm = tripedal.default_gait_map()
        >>> round(gm.alpha_for(40.0), 2)
        20.95
        >>> gm.alpha_for([20.0, 40.0, 60.0], clip=True).round(2)
        array([ 9.74, 20.95, 30.  ])
        """
        t = check.float_array("theta_deg", theta_deg, "a number or an array of numbers [deg]")
        if not np.all(np.isfinite(t)):
            raise InvalidParameterError.of("theta_deg", theta_deg, "finite angles [deg]")
        th = self.theta_avg_deg
        rising = np.diff(th) > 0.0
        n_mono = len(th) if rising.all() else int(np.argmin(rising)) + 1  # strictly increasing prefix
        lo, hi = float(th[0]), float(th[n_mono - 1])
        if check.flag("clip", clip):
            edge = self.zone_half_width_deg
            if np.any(t < min(lo, 0.0)) or np.any(t > max(hi, edge)):
                raise InvalidParameterError.of("theta_deg", theta_deg, f"angles in [0, {edge:g}] deg when clipping")
            if n_mono < len(th) and np.any(t > hi):
                raise self._not_monotone(t, n_mono)
            t = np.clip(t, lo, hi)
        elif np.any(t < lo) or np.any(t > hi):
            if n_mono < len(th) and np.all(t >= lo):
                raise self._not_monotone(t, n_mono)
            raise InvalidParameterError.of("theta_deg", theta_deg, f"angles the map covers, [{lo:.4f}, {hi:.4f}] deg")
        return _like(theta_deg, np.interp(t, th[:n_mono], self.alphas_deg[:n_mono]))

    def _not_monotone(self, theta_deg: np.ndarray, n_mono: int) -> InvalidParameterError:
        hi = float(self.theta_avg_deg[n_mono - 1])
        return InvalidParameterError(
            f"the gait map is not monotone beyond theta = {hi:.3f} deg (alpha = {self.alphas_deg[n_mono - 1]} deg): "
            f"cannot invert it at theta_deg = {_short(theta_deg)}",
            "theta_deg",
            _short(theta_deg),
            f"angles up to {hi:.3f} deg, where M_avg still rises",
        )

    def for_mu(self, mu_index: int) -> GaitMap:
        """The single-mu map M for ``mus[mu_index]`` (its M_avg is that mu's curve)."""
        i = check.integer("mu_index", mu_index, minimum=-len(self.mus), maximum=len(self.mus) - 1)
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

    def _zone_row(self, zone: int) -> np.ndarray:
        z = check.integer("zone", zone, minimum=1, maximum=2 * self.n_limbs)
        return self.theta_avg_deg if self.zone_theta_deg is None else np.asarray(self.zone_theta_deg[z - 1])

    def for_zone(self, zone: int) -> GaitMap:
        """The map of Table II's ``zone`` (1..2N): M_avg replaced by the zone's own
        (:attr:`zone_theta_deg`), every mu's curve shifted by the same difference, and no zone
        table; the map itself if it has none."""
        if self.zone_theta_deg is None:
            self._zone_row(zone)  # checks zone
            return self
        row = self._zone_row(zone).copy()
        return dataclasses.replace(self, theta_deg=self.theta_deg + (row - self.theta_avg_deg), theta_avg_deg=row, zone_theta_deg=None)

    def zone_alpha_for(self, zone: int, offset_deg: float) -> float:
        """The alpha [deg] whose direction in ``zone`` (1..2N) is ``offset_deg`` [deg] from the
        zone's alpha-limb (unsigned, mirrored as :attr:`zone_theta_deg`): the first crossing of
        the zone's curve, linear between the map's alphas; where the curve never reaches it (a
        zone that falls short of its edge, or starts beyond it) the alpha whose direction comes
        nearest. A rising curve gives what :meth:`alpha_for` with ``clip`` gives."""
        th = self._zone_row(zone)
        t = check.finite("offset_deg", offset_deg, "deg")
        a = self.alphas_deg
        left, right = th[:-1], th[1:]
        hit = np.flatnonzero((np.minimum(left, right) <= t) & (t <= np.maximum(left, right)))
        if hit.size == 0:
            return float(a[int(np.argmin(np.abs(th - t)))])
        i = int(hit[0])
        if right[i] == left[i]:
            return float(a[i])
        return float(a[i] + (t - left[i]) / (right[i] - left[i]) * (a[i + 1] - a[i]))

    def save(self, path: PathLike) -> Path:
        """Writes the map to ``path`` (.npz: arrays plus JSON metadata with the package version)."""
        return save_map(self, path)

    @classmethod
    def load(cls, path: PathLike) -> GaitMap:
        """Reads a map written by :meth:`save`; a corrupt or foreign file raises DataFileError."""
        return cls(**load_fields(cls, path))

    def equals(self, other: GaitMap) -> bool:
        """True if every array and setting is identical (bit for bit)."""
        return maps_equal(self, other)

    def to_pandas(self) -> pd.DataFrame:
        """A pandas DataFrame, one row per mu and alpha plus the M_avg rows: see
        :func:`tripedal.export.gait_map_frame` (ImportError if pandas is not installed)."""
        return cast("pd.DataFrame", _extensions.call("GaitMap.to_pandas", self))

    def plot(self, ax: Optional[Axes] = None, measured: Optional[PathLike] = None, *, path: Optional[PathLike] = None) -> Axes:
        """Draws Fig. 4 on ``ax`` (default a new figure), written to ``path`` if given: see
        :func:`tripedal.figures.plot_gait_map` (``measured``: a CSV of ``alpha_deg,theta_deg``
        points, or an (n, 2) array [deg]). Returns the Axes."""
        return cast("Axes", _extensions.call("GaitMap.plot", self, ax, path=path, measured=measured))


def _like(given: object, values: Any) -> Union[float, np.ndarray]:
    """``values`` as a float if ``given`` was a number, else as an array of its shape (a 0-d
    array stays an array, as its type promises)."""
    out = np.asarray(values, dtype=float)
    return float(out) if out.ndim == 0 and not isinstance(given, np.ndarray) else out


#: The mus of a map built without a surface: the paper's three materials [-].
DEFAULT_MUS = (0.33, 0.59, 0.87)


@dataclass(frozen=True)
class MapSweep:
    """How a map builder (:func:`build_gait_map`, :func:`~tripedal.gait_map.build_monte_carlo_map`)
    sweeps and runs its simulations; each builder also takes these fields as keywords.

    ``alphas_deg`` [deg] (n_alpha,): the amplitudes alpha of ``[alpha, a, -a]``, strictly
    increasing (a map is inverted by interpolation), within +-90 deg; default
    :data:`~tripedal.gait_map.runner.DEFAULT_ALPHAS_DEG` (0, 1, ..., 30), stored as a tuple.
    ``n_cycles``: cycles per run (None: 10), the first ``transient_cycles`` (None: 2) left out of
    the average; both None with ``per_command``, a :class:`~tripedal.command.CommandSpec` that
    builds the command map instead (one command from rest per run, its cycles the spec's).
    ``amplitude_deg`` [deg]: ``a``, the two anti-phase limbs' amplitude, default 30;
    ``frequency`` [Hz], default 1. ``options``: the solver's settings (None:
    ``SolverOptions()``); ``steady_state``: each run stops once its cycles repeat to these
    tolerances (default ``SteadyState()``; None runs every cycle; not used with ``per_command``).
    How the runs are run (the result is the same bit for bit whatever they are): ``progress``
    None shows a tqdm bar if the build lasts over 2 s, True always, False never; ``executor``
    any ``concurrent.futures.Executor`` (e.g. a dask ``Client.get_executor()``), None the
    package's own threads; ``chunk_size`` runs per Rust batch (None: chosen to keep every core
    busy and the bar moving).
    """

    alphas_deg: Any = DEFAULT_ALPHAS_DEG
    n_cycles: Optional[int] = None
    transient_cycles: Optional[int] = None
    amplitude_deg: float = 30.0
    frequency: float = 1.0
    options: Optional[SolverOptions] = None
    steady_state: Optional[SteadyState] = SteadyState()
    per_command: Optional[CommandSpec] = None
    progress: Optional[bool] = None
    executor: Optional[Executor] = None
    chunk_size: Optional[int] = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "alphas_deg", tuple(float(a) for a in check_alphas("alphas_deg", self.alphas_deg, increasing=True)))
        cycles_of(self.n_cycles, self.transient_cycles, self.per_command)
        omnidirectional(0.0, amplitude_deg=self.amplitude_deg, frequency=self.frequency)  # checks both
        if self.options is not None:
            check.instance("options", self.options, SolverOptions, "a tripedal.SolverOptions or None")
        if self.steady_state is not None:
            check.instance("steady_state", self.steady_state, SteadyState, "a tripedal.SteadyState or None")
        if self.progress is not None and not isinstance(self.progress, bool):
            raise InvalidParameterError.of("progress", self.progress, "True, False or None")
        if self.executor is not None and not callable(getattr(self.executor, "submit", None)):
            raise InvalidParameterError.of("executor", self.executor, "a concurrent.futures.Executor or None")
        if self.chunk_size is not None:
            check.integer("chunk_size", self.chunk_size, minimum=1)

    def replace(self, **changes: Any) -> MapSweep:
        """A copy with some fields changed (validated)."""
        check.keywords("MapSweep.replace", changes, [f.name for f in dataclasses.fields(self)])
        return dataclasses.replace(self, **changes)

    @classmethod
    def _of(cls, function: str, sweep: Optional[MapSweep], settings: dict[str, Any]) -> MapSweep:
        """The sweep of a builder named ``function``: ``sweep`` (None: the defaults) with the
        fields given as keywords (``settings``) replaced; an unknown keyword is refused by name."""
        check.keywords(function, settings, [f.name for f in dataclasses.fields(cls)])
        if sweep is None:
            return cls(**settings)
        check.instance("sweep", sweep, cls, "a tripedal.gait_map.MapSweep or None")
        return sweep.replace(**settings) if settings else sweep

    def cycles(self) -> tuple[int, int]:
        """``(n_cycles, transient_cycles)`` of the build: as given (default 10 and 2), or for a
        command map the spec's cycles and 0."""
        return cycles_of(self.n_cycles, self.transient_cycles, self.per_command)

    def _run(self, robots: list[Robot], gaits: list[Gait], desc: str, surfaces: Optional[list[Surface]] = None) -> tuple[np.ndarray, ...]:
        """:func:`~tripedal.gait_map.runner.run_cycles` of the (robot, gait) pairs with this
        sweep's cycles, solver, steady state, command and execution settings."""
        return run_cycles(
            robots,
            gaits,
            self.cycles()[0],
            self.options,
            self.progress,
            self.executor,
            self.chunk_size,
            desc,
            self.steady_state,
            surfaces,
            self.per_command,
        )

    def _recorded(self) -> dict[str, Any]:
        """The settings a map keeps of its sweep (``n_cycles``, ``transient_cycles``,
        ``amplitude_deg``, ``frequency``, ``options`` as a dict, ``steady_state`` as a dict or
        None, ``per_command`` as a dict or None)."""
        n_cycles, transient_cycles = self.cycles()
        return {
            "n_cycles": n_cycles,
            "transient_cycles": transient_cycles,
            "amplitude_deg": float(self.amplitude_deg),
            "frequency": float(self.frequency),
            "options": options_dict(self.options),
            "steady_state": None if self.steady_state is None or self.per_command is not None else dataclasses.asdict(self.steady_state),
            "per_command": None if self.per_command is None else self.per_command.as_dict(),
        }


def build_gait_map(
    robot: Robot = Robot(),
    mus: Optional[Sequence[float]] = None,
    *,
    sweep: Optional[MapSweep] = None,
    surface: Optional[Surface] = None,
    **settings: Any,
) -> GaitMap:
    """Builds the gait map M (and M_avg) by simulating ``[alpha, a, -a]`` from rest (on a robot
    of N limbs the family :func:`tripedal.gaits.family_amplitudes`, lead limb 1).

    ``robot``: every field but mu is used (its ``n_limbs`` chooses the family); ``mus`` [-] (n_mu,), default :data:`DEFAULT_MUS`;
    ``surface``: the table the map is for (a :class:`~tripedal.Surface`, exclusive with
    ``mus``): one row per material of :meth:`Surface.materials`, each simulated on that material
    alone under the surface's per-limb ``material`` factors, so M_avg averages the table's own
    materials (a robot straddling two of them follows neither row: see ``docs/surface.md``).
    ``sweep``: the alphas, cycles, gait, solver and execution settings (a :class:`MapSweep`,
    None: its defaults), whose fields may also be given as keywords (``alphas_deg``,
    ``n_cycles``, ``transient_cycles``, ``amplitude_deg``, ``frequency``, ``options``,
    ``steady_state``, ``per_command``, ``progress``, ``executor``, ``chunk_size``), replacing
    those of ``sweep``. ``per_command`` builds the command map (one command from rest per mu and
    alpha, see the module's description). The result is the same bit for bit with or without an
    executor. Raises GaitMapBuildError if a run fails.
    """
    sweep = MapSweep._of("build_gait_map", sweep, settings)
    check.instance("robot", robot, Robot)
    tables: Optional[list[Surface]] = None
    if surface is not None:
        check_robot_on(robot, surface)
        if mus is not None:
            raise InvalidParameterError.of("mus", mus, "None with a surface (the map's mus are the surface's materials)")
        mus = surface.materials()
    mus_a = check_mus(DEFAULT_MUS if mus is None else mus)
    alphas = np.array(sweep.alphas_deg)
    n_cycles, transient_cycles = sweep.cycles()
    if surface is None:
        robots = [robot.replace(mu=float(m)) for m in mus_a for _ in alphas]
    else:
        robots = [robot for _ in mus_a for _ in alphas]
        tables = [Surface.uniform(float(m), material=surface.material) for m in mus_a for _ in alphas]
    n_limbs = robot.n_limbs
    gaits = [omnidirectional(float(a), amplitude_deg=sweep.amplitude_deg, frequency=sweep.frequency, n_limbs=n_limbs) for _ in mus_a for a in alphas]
    states, status, nfev, cycles = sweep._run(robots, gaits, "gait map" if sweep.per_command is None else "command map", tables)
    shape = (len(mus_a), len(alphas))
    if np.any(status != 0):
        bad = [(float(mus_a[i // len(alphas)]), float(alphas[i % len(alphas)]), int(status[i])) for i in np.flatnonzero(status)]
        raise GaitMapBuildError(f"{len(bad)} runs failed, (mu, alpha_deg, status): {bad[:5]}", status.reshape(shape))
    theta, step, turn = (m.reshape((*shape, states.shape[1] - 1)) for m in cycle_measures(states))
    if sweep.per_command is None:
        theta_mu = circular_mean_deg(theta[..., transient_cycles:])
    else:
        theta_mu, step, turn = theta[..., 0], step / n_cycles, turn / n_cycles
    return GaitMap(
        alphas_deg=alphas,
        mus=mus_a,
        theta_deg=theta_mu,
        theta_avg_deg=np.mean(theta_mu, axis=0),
        cycle_theta_deg=theta,
        step_length_m=step,
        heading_change_deg=turn,
        nfev=nfev.reshape(shape),
        cycles_simulated=cycles.reshape(shape),
        robot=robot,
        **sweep._recorded(),
    )


def cycles_of(n_cycles: Optional[int], transient_cycles: Optional[int], per_command: Optional[CommandSpec]) -> tuple[int, int]:
    """``(n_cycles, transient_cycles)`` of a build: as given (default 10 and 2), checked; or, for
    a command map, the spec's cycles and 0 (giving either is then an error)."""
    if per_command is None:
        return check_cycles(10 if n_cycles is None else n_cycles, 2 if transient_cycles is None else transient_cycles)
    check.instance("per_command", per_command, CommandSpec, "a tripedal.command.CommandSpec or None")
    for name, value in (("n_cycles", n_cycles), ("transient_cycles", transient_cycles)):
        if value is not None:
            raise InvalidParameterError.of(name, value, "None with per_command (a command map runs the spec's cycles, from rest)")
    return per_command.cycles, 0


def default_map_path() -> Path:
    """Path of the shipped default (steady) map (built by ``scripts/build_default_map.py``)."""
    return Path(str(resources.files("tripedal") / "data" / DEFAULT_MAP_FILE))


@lru_cache(maxsize=1)
def default_gait_map() -> GaitMap:
    """The shipped default (steady) map (paper's robot, mus 0.33/0.59/0.87, alpha 0..30 deg), loaded once."""
    return GaitMap.load(default_map_path())


def command_map_path(cycles: int) -> Path:
    """Path of the shipped command map for ``cycles`` (1 or 2) cycles per command."""
    n = check.integer("cycles", cycles, minimum=1, unit="cycles per command")
    if n not in COMMAND_MAP_FILES:
        shipped = " or ".join(map(str, COMMAND_MAP_FILES))
        raise InvalidParameterError.of("cycles", cycles, f"{shipped} (shipped); build others with build_gait_map(per_command=CommandSpec(cycles=n))")
    return Path(str(resources.files("tripedal") / "data" / COMMAND_MAP_FILES[n]))


@lru_cache(maxsize=len(COMMAND_MAP_FILES))
def _load_command_map(cycles: int) -> GaitMap:
    return GaitMap.load(command_map_path(cycles))


def default_command_map(cycles: int = 2) -> GaitMap:
    """The shipped command map for ``cycles`` (1 or 2, default 2: the authors' firmware) cycles
    per command (paper's robot, mus 0.33/0.59/0.87, alpha 0..30 deg, each command from rest with
    the host's 65 ms gap), loaded once."""
    command_map_path(cycles)  # checked before the cache sees it
    return _load_command_map(int(cycles))
