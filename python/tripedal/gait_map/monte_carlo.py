"""Monte-Carlo gait maps: the map M for many robots drawn from an :class:`Uncertainty`.

Sample ``i`` draws from child ``i`` of ``numpy.random.SeedSequence(seed)``, so a build depends
only on (seed, n_samples, uncertainty), never on the executor, the chunking or the workers.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Optional, Protocol, cast

import numpy as np

from .. import _extensions
from .. import _validation as check
from .._files import PathLike
from .._json import jsonable
from ..angles import circular_mean_deg
from ..exceptions import InvalidParameterError, _short
from ..gaits import omnidirectional
from ..model import Gait, Robot
from .io import load_fields, maps_equal, save_map
from .maps import MapSweep
from .runner import cycle_measures

if TYPE_CHECKING:
    from matplotlib.axes import Axes

__all__ = ["UNCERTAIN_FIELDS", "Distribution", "MonteCarloGaitMap", "Normal", "Uncertainty", "Uniform", "build_monte_carlo_map"]


class Distribution(Protocol):
    """Anything that draws ``size`` independent values from a NumPy Generator."""

    def sample(self, rng: np.random.Generator, size: int) -> np.ndarray: ...


def _sampler(rng: Any, size: Any) -> np.random.Generator:
    check.integer("size", size, minimum=0, maximum=check.ELEMENT_BUDGET)
    return check.instance("rng", rng, np.random.Generator, "a numpy.random.Generator")


@dataclass(frozen=True)
class Normal:
    """Normal distribution, ``mean`` and standard deviation ``std`` in the parameter's unit."""

    mean: float
    std: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "mean", check.finite("mean", self.mean))
        object.__setattr__(self, "std", check.non_negative("std", self.std))

    def sample(self, rng: np.random.Generator, size: int) -> np.ndarray:
        """``size`` draws from ``rng``, shape (size,)."""
        return _sampler(rng, size).normal(self.mean, self.std, int(size))


@dataclass(frozen=True)
class Uniform:
    """Uniform distribution on [low, high] in the parameter's unit."""

    low: float
    high: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "low", check.finite("low", self.low))
        object.__setattr__(self, "high", check.finite("high", self.high))
        if self.low > self.high:
            raise InvalidParameterError.of("high", self.high, f"a finite number >= low = {self.low:g}")

    def sample(self, rng: np.random.Generator, size: int) -> np.ndarray:
        """``size`` draws from ``rng``, shape (size,)."""
        return _sampler(rng, size).uniform(self.low, self.high, int(size))


#: Robot fields a Monte-Carlo build can vary, in the order they are drawn.
UNCERTAIN_FIELDS = ("mu", "mass", "inertia", "limb_length", "hinge_radius")


@dataclass(frozen=True)
class Uncertainty:
    """Distributions of uncertain parameters; None keeps the nominal robot's value.

    ``mu`` [-] (one value for all contacts), ``mass`` [kg], ``inertia`` [kg m^2],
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

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            dist = getattr(self, f.name)
            if dist is not None and not callable(getattr(dist, "sample", None)):
                raise InvalidParameterError.of(f.name, dist, "None or a distribution with sample(rng, size), e.g. Normal or Uniform")

    def describe(self) -> dict[str, Any]:
        """A JSON-able description (distribution name and parameters per field)."""
        return {
            f.name: None
            if getattr(self, f.name) is None
            else {"type": type(getattr(self, f.name)).__name__, **jsonable(getattr(self, f.name), strict=False)}
            for f in dataclasses.fields(self)
        }


def _draw(uncertainty: Uncertainty, robot: Robot, seed: Any, n_samples: int) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """Parameters of every sample, each from its own child of ``SeedSequence(seed)``, so sample
    ``i`` is the same whatever the chunking or worker count. Returns {field: (n,)} and the
    amplitude errors (n, N) [deg], N the robot's limbs (drawn after the fields, so a three-limb
    robot's draws are those of every earlier version)."""
    children = np.random.SeedSequence(seed).spawn(n_samples)
    values = {name: np.full(n_samples, getattr(robot, name), dtype=float) for name in UNCERTAIN_FIELDS if name != "mu"}
    values["mu"] = np.array([np.mean(robot.mu_per_limb)] * n_samples)
    n_limbs = robot.n_limbs
    errors = np.zeros((n_samples, n_limbs))
    for i, child in enumerate(children):
        rng = np.random.default_rng(child)
        for name in UNCERTAIN_FIELDS:
            dist = getattr(uncertainty, name)
            if dist is not None:
                values[name][i] = float(dist.sample(rng, 1)[0])
        if uncertainty.amplitude_error_deg is not None:
            errors[i] = uncertainty.amplitude_error_deg.sample(rng, n_limbs)
    return values, errors


@dataclass(frozen=True, eq=False)
class MonteCarloGaitMap:
    """A Monte-Carlo gait map: M for ``n_samples`` robots drawn from an :class:`Uncertainty`.

    ``alphas_deg`` (n_alpha,) [deg]; ``theta_samples_deg`` (n_samples, n_alpha) [deg] (NaN
    where a run failed, see ``status`` (n_samples, n_alpha)); ``theta_mean_deg`` (n_alpha,)
    [deg], the mean map over successful samples; ``percentiles`` (n_p,) [%] and
    ``theta_percentiles_deg`` (n_p, n_alpha) [deg]; ``step_length_m`` (n_samples, n_alpha) [m]
    mean step per cycle after the transient (a command map's: its command's step over its
    cycles); the drawn parameters ``sample_mu``, ``sample_mass``
    [kg], ``sample_inertia`` [kg m^2], ``sample_limb_length`` [m], ``sample_hinge_radius`` [m],
    each (n_samples,), and ``sample_amplitude_error_deg`` (n_samples, N) [deg], N the robot's limbs. Settings:
    nominal ``robot``, ``seed``, ``uncertainty`` (described), cycles, amplitude, frequency, options,
    the ``steady_state`` test (None: off), ``cycles_simulated`` (n_samples, n_alpha) per run, and
    ``per_command``: None, or the :class:`~tripedal.command.CommandSpec` (as a dict) of a
    Monte-Carlo command map (each sample's direction is then that of one command from rest).
    """

    alphas_deg: np.ndarray
    theta_samples_deg: np.ndarray
    theta_mean_deg: np.ndarray
    percentiles: np.ndarray
    theta_percentiles_deg: np.ndarray
    step_length_m: np.ndarray
    status: np.ndarray
    cycles_simulated: np.ndarray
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
    steady_state: Optional[dict[str, Any]] = None
    per_command: Optional[dict[str, Any]] = None

    @property
    def n_samples(self) -> int:
        return int(self.theta_samples_deg.shape[0])

    @property
    def n_failed(self) -> int:
        """Runs that did not finish (their theta is NaN)."""
        return int(np.count_nonzero(self.status))

    def band(self, low: float, high: float) -> tuple[np.ndarray, np.ndarray]:
        """The band between percentiles ``low`` and ``high`` [%] of theta [deg], each (n_alpha,)."""
        low = check.in_range("low", low, 0.0, 100.0, "%")
        high = check.in_range("high", high, low, 100.0, "%")
        lo, hi = np.nanpercentile(self.theta_samples_deg, [low, high], axis=0)
        return lo, hi

    def equals(self, other: MonteCarloGaitMap) -> bool:
        """True if every array and setting is identical (bit for bit)."""
        return maps_equal(self, other)

    def save(self, path: PathLike) -> Path:
        """Writes the map to ``path`` (.npz plus JSON metadata)."""
        return save_map(self, path)

    @classmethod
    def load(cls, path: PathLike) -> MonteCarloGaitMap:
        """Reads a file written by :meth:`save`; a corrupt or foreign file raises DataFileError."""
        return cls(**load_fields(cls, path))

    def plot(self, ax: Optional[Axes] = None, color: str = "C3", label: Optional[str] = None, *, path: Optional[PathLike] = None) -> Axes:
        """Draws the mean map and the band between the outermost percentiles, θ [deg] against
        α [deg], on ``ax`` (default a new figure), written to ``path`` if given: see
        :func:`tripedal.figures.plot_monte_carlo_map`. Returns the Axes."""
        return cast("Axes", _extensions.call("MonteCarloGaitMap.plot", self, ax, path=path, color=color, label=label))


def build_monte_carlo_map(
    n_samples: int,
    seed: Any,
    uncertainty: Uncertainty = Uncertainty(),
    robot: Robot = Robot(),
    *,
    percentiles: Sequence[float] = (2.5, 50.0, 97.5),
    sweep: Optional[MapSweep] = None,
    **settings: Any,
) -> MonteCarloGaitMap:
    """Builds ``n_samples`` gait maps for robots drawn from ``uncertainty`` around ``robot``.

    ``seed``: anything ``numpy.random.SeedSequence`` accepts; sample ``i`` draws from child
    ``i``, so the result depends only on (seed, n_samples, uncertainty), never on
    ``executor``, ``chunk_size`` or the number of workers. Every sample runs every alpha
    (n_samples x n_alpha simulations). Invalid drawn parameters (e.g. a negative mu) raise
    before any run. Failed runs give NaN and a non-zero ``status``; statistics skip them.
    ``percentiles`` [%]: increasing, in [0, 100], of the band. ``sweep`` and its fields as
    keywords as in :func:`~tripedal.gait_map.build_gait_map` (a :class:`MapSweep`;
    ``per_command`` builds a Monte-Carlo command map).
    """
    sweep = MapSweep._of("build_monte_carlo_map", sweep, settings)
    n_samples = check.integer("n_samples", n_samples, minimum=1)
    check.instance("robot", robot, Robot)
    check.instance("uncertainty", uncertainty, Uncertainty)
    alphas = np.array(sweep.alphas_deg)
    n_cycles, transient_cycles = sweep.cycles()
    pct = check.array_1d("percentiles", percentiles, "%", min_size=1)
    if np.any(pct < 0) or np.any(pct > 100) or np.any(np.diff(pct) <= 0):
        raise InvalidParameterError.of("percentiles", percentiles, "increasing values in [0, 100] [%]")
    seed_allowed = isinstance(seed, (int, np.integer)) or (isinstance(seed, (list, tuple, np.ndarray)) and check.size_of(seed) <= 1000)
    try:
        if isinstance(seed, (bool, np.bool_)) or not (seed is None or seed_allowed):
            raise TypeError
        np.random.SeedSequence(seed)
    except (TypeError, ValueError):
        raise InvalidParameterError.of(
            "seed", seed, "an integer >= 0, a sequence of at most 1000 of them, or None (numpy.random.SeedSequence)"
        ) from None
    check.size_budget("n_samples", check.product(n_samples, len(alphas), n_cycles + 1, 6), what="values (samples x alphas x (n_cycles + 1) x 6)")
    values, errors = _draw(uncertainty, robot, seed, int(n_samples))
    robots = []
    for i in range(int(n_samples)):
        try:
            robots.append(robot.replace(**{name: float(values[name][i]) for name in UNCERTAIN_FIELDS}))
        except InvalidParameterError as e:
            raise InvalidParameterError(f"Monte-Carlo sample {i} has invalid parameters: {e}", "uncertainty", _short(e.value), e.allowed) from None
    gaits = []
    for i in range(int(n_samples)):
        for a in alphas:
            base = omnidirectional(float(a), amplitude_deg=sweep.amplitude_deg, frequency=sweep.frequency, n_limbs=robot.n_limbs).amplitudes_deg
            amps = tuple(float(b + e) for b, e in zip(base, errors[i]))
            try:
                gaits.append(Gait(amps, frequency=sweep.frequency))
            except InvalidParameterError as e:
                raise InvalidParameterError(f"Monte-Carlo sample {i}, alpha {a} deg: {e}", "uncertainty", _short(e.value), e.allowed) from None
    run_robots = [r for r in robots for _ in alphas]
    states, status, _, cycles = sweep._run(run_robots, gaits, "Monte-Carlo map")
    shape = (int(n_samples), len(alphas))
    theta, step, _ = (m.reshape((*shape, states.shape[1] - 1)) for m in cycle_measures(states))
    status = status.reshape(shape)
    if sweep.per_command is None:
        samples = circular_mean_deg(theta[..., transient_cycles:])
        steps = np.mean(step[..., transient_cycles:], axis=-1)
    else:
        samples, steps = theta[..., 0].copy(), step[..., 0] / n_cycles
    samples[status != 0] = np.nan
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
        cycles_simulated=cycles.reshape(shape),
        sample_mu=values["mu"],
        sample_mass=values["mass"],
        sample_inertia=values["inertia"],
        sample_limb_length=values["limb_length"],
        sample_hinge_radius=values["hinge_radius"],
        sample_amplitude_error_deg=errors,
        robot=robot,
        seed=jsonable(seed, strict=False),
        uncertainty=uncertainty.describe(),
        **sweep._recorded(),
    )
