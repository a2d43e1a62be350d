"""Gait maps M: the direction of travel theta [deg] of ``[alpha, 30, -30]`` as a function of alpha.

The map definition (paper, "Gait Map"): for each mu and alpha, run ``[alpha, 30, -30]`` from
rest; for each cycle take the angle of that cycle's displacement relative to the heading at the
cycle's start; average (circular mean) the cycles after ``transient_cycles``. M_avg is the
mean over the mus. The shipped default map is built by ``scripts/build_default_map.py``.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from concurrent.futures import Executor
from dataclasses import dataclass, field
from functools import lru_cache
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING, Any, Optional

import numpy as np

from .. import _validation as check
from ..exceptions import GaitMapBuildError, InvalidParameterError, _short
from ..gaits import omnidirectional
from ..model import Robot, SolverOptions, SteadyState
from ..surface import Surface, check_robot_on
from .io import PathLike, load_fields, maps_equal, options_dict, save_map
from .runner import DEFAULT_ALPHAS_DEG, check_alphas, check_cycles, check_mus, circular_mean_deg, cycle_measures, run_cycles

if TYPE_CHECKING:
    from matplotlib.axes import Axes

__all__ = ["DEFAULT_MAP_FILE", "GaitMap", "build_gait_map", "default_gait_map", "default_map_path"]

#: Name of the shipped default map inside the package's ``data`` folder.
DEFAULT_MAP_FILE = "default_gait_map.npz"


@dataclass(frozen=True, eq=False)
class GaitMap:
    """A gait map M: direction of travel theta [deg] of ``[alpha, a, -a]`` versus alpha [deg].

    Arrays: ``alphas_deg`` (n_alpha,) [deg]; ``mus`` (n_mu,) [-]; ``theta_deg`` (n_mu, n_alpha)
    [deg], M for each mu; ``theta_avg_deg`` (n_alpha,) [deg], M_avg (mean over mus);
    ``cycle_theta_deg``, ``step_length_m`` [m], ``heading_change_deg`` [deg], each
    (n_mu, n_alpha, n_cycles): every cycle's direction (relative to the heading at its start),
    step length and turn; ``nfev`` (n_mu, n_alpha): right-hand sides per run;
    ``cycles_simulated`` (n_mu, n_alpha): cycles each run integrated before its steady state
    ended it (the later cycles repeat the last one; ``n_cycles`` without a steady-state test).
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
    cycles_simulated: np.ndarray
    robot: Robot
    n_cycles: int
    transient_cycles: int
    amplitude_deg: float = 30.0
    frequency: float = 1.0
    options: dict[str, Any] = field(default_factory=dict)
    steady_state: Optional[dict[str, Any]] = None

    def theta_for(self, alpha_deg: Any) -> np.ndarray:
        """M_avg at ``alpha_deg`` [deg] (scalar or array), linear interpolation [deg]; raises
        outside the map's alpha range."""
        a = check.float_array("alpha_deg", alpha_deg, "a number or an array of numbers [deg]")
        lo, hi = float(self.alphas_deg[0]), float(self.alphas_deg[-1])
        if not np.all(np.isfinite(a)) or np.any(a < lo) or np.any(a > hi):
            raise InvalidParameterError.of("alpha_deg", alpha_deg, f"angles the map covers, [{lo}, {hi}] deg")
        out: np.ndarray = np.interp(a, self.alphas_deg, self.theta_avg_deg)
        return out

    def alpha_for(self, theta_deg: Any, clip: bool = False) -> np.ndarray:
        """Inverts M_avg: the alpha [deg] whose direction is ``theta_deg`` [deg] (scalar or array).

        Requires M_avg to be strictly increasing from the map's first alpha up to the asked
        angle (raises otherwise). Angles outside the map's range raise, unless ``clip``, which
        saturates them at the first/last alpha (for angles in [0, 60] deg, the zone's range).
        """
        t = check.float_array("theta_deg", theta_deg, "a number or an array of numbers [deg]")
        if not np.all(np.isfinite(t)):
            raise InvalidParameterError.of("theta_deg", theta_deg, "finite angles [deg]")
        th = self.theta_avg_deg
        rising = np.diff(th) > 0.0
        n_mono = len(th) if rising.all() else int(np.argmin(rising)) + 1  # strictly increasing prefix
        lo, hi = float(th[0]), float(th[n_mono - 1])
        if check.flag("clip", clip):
            if np.any(t < min(lo, 0.0)) or np.any(t > max(hi, 60.0)):
                raise InvalidParameterError.of("theta_deg", theta_deg, "angles in [0, 60] deg when clipping")
            if n_mono < len(th) and np.any(t > hi):
                raise self._not_monotone(t, n_mono)
            t = np.clip(t, lo, hi)
        elif np.any(t < lo) or np.any(t > hi):
            if n_mono < len(th) and np.all(t >= lo):
                raise self._not_monotone(t, n_mono)
            raise InvalidParameterError.of("theta_deg", theta_deg, f"angles the map covers, [{lo:.4f}, {hi:.4f}] deg")
        out: np.ndarray = np.interp(t, th[:n_mono], self.alphas_deg[:n_mono])
        return out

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

    def plot(self, ax: Optional[Axes] = None, measured: Optional[PathLike] = None, *, path: Optional[PathLike] = None) -> Axes:
        """Draws Fig. 4 on ``ax`` (default a new figure), written to ``path`` if given: see
        :func:`tripedal.figures.plot_gait_map` (``measured``: a CSV of ``alpha_deg,theta_deg``
        points, or an (n, 2) array [deg]). Returns the Axes."""
        from ..figures import plot_gait_map

        return plot_gait_map(self, ax, path=path, measured=measured)


#: The mus of a map built without a surface: the paper's three materials [-].
DEFAULT_MUS = (0.33, 0.59, 0.87)


def build_gait_map(
    robot: Robot = Robot(),
    mus: Optional[Sequence[float]] = None,
    alphas_deg: Any = DEFAULT_ALPHAS_DEG,
    n_cycles: int = 10,
    transient_cycles: int = 2,
    options: Optional[SolverOptions] = None,
    progress: Optional[bool] = None,
    executor: Optional[Executor] = None,
    amplitude_deg: float = 30.0,
    frequency: float = 1.0,
    chunk_size: Optional[int] = None,
    steady_state: Optional[SteadyState] = SteadyState(),
    surface: Optional[Surface] = None,
) -> GaitMap:
    """Builds the gait map M (and M_avg) by simulating ``[alpha, a, -a]`` from rest.

    ``robot``: every field but mu is used; ``mus`` [-] (n_mu,), default :data:`DEFAULT_MUS`;
    ``surface``: the table the map is for (a :class:`~tripedal.Surface`, exclusive with
    ``mus``): one row per material of :meth:`Surface.materials`, each simulated on that material
    alone under the surface's per-limb ``material`` factors, so M_avg averages the table's own
    materials (a robot straddling two of them follows neither row: see ``docs/surface.md``);
    ``alphas_deg`` [deg] (n_alpha,),
    increasing for inversion; ``n_cycles`` cycles per run, the first ``transient_cycles`` left
    out of the average; ``options``: solver settings passed through (None: ``SolverOptions()``,
    rtol 1e-6, atol 1e-9). ``progress``: None shows a tqdm bar if the build lasts over 2 s,
    True always, False never. ``executor``: any ``concurrent.futures.Executor`` (e.g. a dask
    ``Client.get_executor()``) to run the chunks of ``chunk_size`` runs, each one Rust batch;
    the result is the same bit for bit with or without it. ``steady_state``: each run stops once
    its cycles repeat to these tolerances (default 1e-6 m and 1e-3 deg between consecutive
    cycles, at least 3 cycles) and its later cycles are taken as repeats of the last; None runs
    every cycle. Raises GaitMapBuildError if a run fails.
    """
    check.instance("robot", robot, Robot)
    tables: Optional[list[Surface]] = None
    if surface is not None:
        check_robot_on(robot, surface)
        if mus is not None:
            raise InvalidParameterError.of("mus", mus, "None with a surface (the map's mus are the surface's materials)")
        mus = surface.materials()
    mus_a = check_mus(DEFAULT_MUS if mus is None else mus)
    alphas = check_alphas("alphas_deg", alphas_deg, increasing=True)
    n_cycles, transient_cycles = check_cycles(n_cycles, transient_cycles)
    if surface is None:
        robots = [robot.replace(mu=float(m)) for m in mus_a for _ in alphas]
    else:
        robots = [robot for _ in mus_a for _ in alphas]
        tables = [Surface.uniform(float(m), material=surface.material) for m in mus_a for _ in alphas]
    gaits = [omnidirectional(float(a), amplitude_deg=amplitude_deg, frequency=frequency) for _ in mus_a for a in alphas]
    states, status, nfev, cycles = run_cycles(robots, gaits, n_cycles, options, progress, executor, chunk_size, "gait map", steady_state, tables)
    shape = (len(mus_a), len(alphas))
    if np.any(status != 0):
        bad = [(float(mus_a[i // len(alphas)]), float(alphas[i % len(alphas)]), int(status[i])) for i in np.flatnonzero(status)]
        raise GaitMapBuildError(f"{len(bad)} runs failed, (mu, alpha_deg, status): {bad[:5]}", status.reshape(shape))
    theta, step, turn = (m.reshape((*shape, n_cycles)) for m in cycle_measures(states))
    theta_mu = circular_mean_deg(theta[..., transient_cycles:])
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
        n_cycles=n_cycles,
        transient_cycles=transient_cycles,
        amplitude_deg=float(amplitude_deg),
        frequency=float(frequency),
        options=options_dict(options),
        steady_state=None if steady_state is None else dataclasses.asdict(steady_state),
    )


def default_map_path() -> Path:
    """Path of the shipped default map (built by ``scripts/build_default_map.py``)."""
    return Path(str(resources.files("tripedal") / "data" / DEFAULT_MAP_FILE))


@lru_cache(maxsize=1)
def default_gait_map() -> GaitMap:
    """The shipped default map (paper's robot, mus 0.33/0.59/0.87, alpha 0..30 deg), loaded once."""
    return GaitMap.load(default_map_path())
