"""Fitting the model's imperfections to what the robot did, by least squares with the Jacobian
of the forward sensitivities (:func:`tripedal.simulate` with ``sensitivities``).

Each :class:`CommandRecord` is one command: the pose the camera saw when it was sent, the gait
and how long it ran, and the pose the camera saw after it. :func:`fit_commands` simulates every
command from its start pose at rest and fits the chosen parameters so that the simulated end
poses match the seen ones: one friction coefficient ``mu`` [-] (every limb's), the servo
``gains`` (limb i's swing about its offset times 1 + g_i) and ``offsets`` [rad] (added to limb
i's angle), and a constant world-frame ``force`` [N] (a tether, a fan, a slope). SciPy's
``least_squares`` (trust-region reflective, a robust ``soft_l1`` loss against frames the camera
got wrong) runs on residuals in metres: x and y, and the heading times the robot's reach.

This is the fitting core of run-log identification; reading run logs and the command line are
not built yet.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Optional

import numpy as np

from . import _validation as check
from .exceptions import InvalidParameterError
from .model import simulate_batch
from .params import Gait, Robot, SolverOptions

__all__ = ["BOUNDS", "CORRELATION_WARNING", "FAILED_RESIDUAL_M", "GROUPS", "CommandRecord", "Identification", "fit_commands"]

#: The groups of parameters :func:`fit_commands` can fit, and the names of their entries.
GROUPS = ("mu", "gains", "offsets", "force")

#: The bounds of the fit: mu [-], gains [-], offsets [rad], force components [N].
BOUNDS = {"mu": (0.05, 2.0), "gain": (-0.5, 0.5), "offset": (-0.25, 0.25), "force": (-1.0, 1.0)}

#: The residual [m] of a command whose run failed at a trial point (the robot tipped).
FAILED_RESIDUAL_M = 1.0

#: Pairs of fitted parameters whose correlation exceeds this are reported as not separable.
CORRELATION_WARNING = 0.95


@dataclass(frozen=True)
class CommandRecord:
    """One command as the camera saw it: ``start_pose`` (x [m], y [m], heading [rad]) when it was
    sent, the ``gait`` run for ``duration_s`` [s] from rest, and ``end_pose`` seen after it."""

    start_pose: tuple[float, float, float]
    gait: Gait
    duration_s: float
    end_pose: tuple[float, float, float]

    def __post_init__(self) -> None:
        for name in ("start_pose", "end_pose"):
            object.__setattr__(self, name, check.vector(name, getattr(self, name), 3, what="x [m], y [m], heading [rad]"))
        check.instance("gait", self.gait, Gait, "a tripedal.Gait")
        duration = check.real("duration_s", self.duration_s, "s")
        if not (duration > 0 and math.isfinite(duration)):
            raise InvalidParameterError.of("duration_s", self.duration_s, "a finite time > 0 [s]")


@dataclass(frozen=True)
class Identification:
    """The result of :func:`fit_commands`. ``names``: the fitted parameters (``mu``,
    ``gain_<i>``, ``offset_<i>`` [rad], ``force_x``/``force_y`` [N]; limbs from 0); ``values``
    and ``sigma`` (their 1-sigma intervals from the Jacobian at the solution and the residual's
    scatter), shape (k,); ``correlation`` (k, k); ``warnings``: the pairs not separable from
    these data (absolute correlation above ``CORRELATION_WARNING``). ``rms_before_m`` and ``rms_after_m``
    [m]: the RMS residual of the nominal and the fitted model. ``robot`` carries the fitted
    mu; ``gains``, ``offsets_rad`` (shape (3,)) and ``external_force_N`` the rest (the nominal
    values where not fitted). ``status`` and ``message`` are SciPy's."""

    names: tuple[str, ...]
    values: np.ndarray
    sigma: np.ndarray
    correlation: np.ndarray
    warnings: tuple[str, ...]
    rms_before_m: float
    rms_after_m: float
    robot: Robot
    gains: tuple[float, ...]
    offsets_rad: tuple[float, ...]
    external_force_N: tuple[float, float]
    status: int
    message: str

    def table(self) -> str:
        """The fitted parameters as text: name, value, 1-sigma; then the warnings and the
        residuals."""
        lines = [f"{'parameter':<12} {'value':>12} {'1-sigma':>12}"]
        lines += [f"{n:<12} {v:>12.5g} {s:>12.2g}" for n, v, s in zip(self.names, self.values, self.sigma)]
        lines += [f"warning: {w}" for w in self.warnings]
        lines.append(f"RMS residual: {self.rms_before_m * 1e3:.3g} mm nominal, {self.rms_after_m * 1e3:.3g} mm fitted")
        return "\n".join(lines)


def _names(groups: Sequence[str], n_limbs: int) -> list[str]:
    if isinstance(groups, str) or not isinstance(groups, (list, tuple)) or not groups or any(g not in GROUPS for g in groups):
        raise InvalidParameterError.of("fit", groups, "a non-empty list of " + ", ".join(GROUPS))
    names: list[str] = []
    for group in GROUPS:
        if group not in groups:
            continue
        if group == "mu":
            names.append("mu")
        elif group == "gains":
            names += [f"gain_{i}" for i in range(n_limbs)]
        elif group == "offsets":
            names += [f"offset_{i}" for i in range(n_limbs)]
        else:
            names += ["force_x", "force_y"]
    return names


def _scipy_least_squares() -> Any:
    try:
        from scipy.optimize import least_squares
    except ImportError:
        raise ImportError("tripedal.identify needs SciPy (pip install scipy)") from None
    return least_squares


def fit_commands(
    commands: Sequence[CommandRecord],
    robot: Optional[Robot] = None,
    fit: Sequence[str] = ("mu", "gains", "offsets", "force"),
    options: Optional[SolverOptions] = None,
    loss_scale_m: float = 0.002,
) -> Identification:
    """Fits ``fit`` (groups of :data:`GROUPS`) to ``commands`` starting from ``robot`` (default
    the paper's; its mu is the starting value, its friction law and geometry are kept).

    ``loss_scale_m`` [m]: residuals beyond about this count less (SciPy's ``soft_l1`` loss,
    ``f_scale``), so that a frame the camera got wrong does not pull the fit. The parameters
    stay within :data:`BOUNDS`; a trial point where a command's run fails (the robot tips)
    gets a residual of :data:`FAILED_RESIDUAL_M`. ``options``: the
    runs' solver options (default BDF at rtol 1e-8). Needs SciPy."""
    robot = Robot() if robot is None else check.instance("robot", robot, Robot, "a tripedal.Robot")
    if not isinstance(commands, (list, tuple)) or not commands or not all(isinstance(c, CommandRecord) for c in commands):
        raise InvalidParameterError.of("commands", type(commands).__name__, "a non-empty list of CommandRecord")
    scale = check.real("loss_scale_m", loss_scale_m, "m")
    if not (1e-6 <= scale <= 1.0):
        raise InvalidParameterError.of("loss_scale_m", loss_scale_m, "a length within [1e-6, 1] m (about the camera's error)")
    opts = SolverOptions(method="bdf", rtol=1e-8, atol=1e-11) if options is None else options
    check.instance("options", opts, SolverOptions, "a tripedal.SolverOptions or None")
    names = _names(fit, 3)
    k = len(names)
    reach = robot.hinge_radius + robot.limb_length
    mu0 = float(np.mean(np.atleast_1d(np.asarray(robot.mu, dtype=float))))

    def unpack(p: np.ndarray) -> tuple[float, np.ndarray, np.ndarray, tuple[float, float]]:
        values = dict(zip(names, p))
        gains = np.array([values.get(f"gain_{i}", 0.0) for i in range(3)])
        offsets = np.array([values.get(f"offset_{i}", 0.0) for i in range(3)])
        return values.get("mu", mu0), gains, offsets, (values.get("force_x", 0.0), values.get("force_y", 0.0))

    def gait_of(g: Gait, gains: np.ndarray, offsets: np.ndarray) -> Gait:
        amps = tuple(float(a) * (1.0 + float(s)) for a, s in zip(g.amplitudes_deg, gains))
        offs = tuple(float(o) + math.degrees(float(d)) for o, d in zip(g.offsets_deg, offsets))
        harmonics = tuple((h[0], h[1], h[2] * (1.0 + float(gains[h[0] - 1])), h[3]) for h in g.harmonics)
        return g.replace(amplitudes_deg=amps, offsets_deg=offs, harmonics=harmonics)

    def runs(p: np.ndarray, with_sensitivities: bool) -> tuple[np.ndarray, np.ndarray]:
        mu, gains, offsets, force = unpack(p)
        trs = simulate_batch(
            robot.replace(mu=mu),
            [gait_of(c.gait, gains, offsets) for c in commands],
            [c.duration_s for c in commands],
            t_eval=[np.array([c.duration_s]) for c in commands],
            state0=[(c.start_pose[0], c.start_pose[1], 0.0, 0.0, c.start_pose[2], 0.0) for c in commands],
            options=opts,
            external_force_N=force,
            sensitivities=names if with_sensitivities else None,
        )
        residual = np.empty((len(commands), 3))
        jac = np.zeros((len(commands), 3, k))
        for j, (c, tr) in enumerate(zip(commands, trs)):
            if not tr.success:
                # A trial point where the robot would tip: a residual of a metre, which the
                # trust region steps back from.
                residual[j] = FAILED_RESIDUAL_M
                continue
            end = tr.state[-1]
            turn = math.remainder(float(end[4]) - c.end_pose[2], 2.0 * math.pi)
            residual[j] = (end[0] - c.end_pose[0], end[1] - c.end_pose[1], reach * turn)
            if with_sensitivities and tr.sensitivities is not None:
                s = tr.sensitivities[-1][[0, 1, 4], :]
                s[2] *= reach
                # The sensitivity to a gain is taken at the gait as run: relative to the
                # amplitude already scaled by 1 + g.
                for col, name in enumerate(names):
                    if name.startswith("gain_"):
                        s[:, col] /= 1.0 + float(gains[int(name[5:])])
                jac[j] = s
        return residual.reshape(-1), jac.reshape(-1, k)

    p0 = np.array([mu0 if n == "mu" else 0.0 for n in names])
    cache: dict[bytes, tuple[np.ndarray, np.ndarray]] = {}

    def evaluate(p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        key = np.asarray(p, dtype=float).tobytes()
        if key not in cache:
            cache.clear()
            cache[key] = runs(np.asarray(p, dtype=float), True)
        return cache[key]

    least_squares = _scipy_least_squares()
    bounds = np.array([BOUNDS[n.split("_")[0]] for n in names]).T
    r_before = runs(p0, False)[0]
    if np.any(r_before == FAILED_RESIDUAL_M):
        raise InvalidParameterError.of("robot", "a robot that tips on these commands", "a starting robot that walks every command")
    result = least_squares(
        lambda p: evaluate(p)[0], p0, jac=lambda p: evaluate(p)[1], method="trf", loss="soft_l1", f_scale=scale, bounds=(bounds[0], bounds[1])
    )
    r_after, jac = evaluate(result.x)
    dof = max(r_after.size - k, 1)
    s2 = float(r_after @ r_after) / dof
    cov = s2 * np.linalg.pinv(jac.T @ jac)
    sigma = np.sqrt(np.maximum(np.diag(cov), 0.0))
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = cov / np.outer(sigma, sigma)
    warnings = tuple(
        f"{names[a]} and {names[b]} are not separable from these commands (correlation {corr[a, b]:+.3f})"
        for a in range(k)
        for b in range(a + 1, k)
        if abs(corr[a, b]) > CORRELATION_WARNING
    )
    mu, gains, offsets, force = unpack(result.x)
    return Identification(
        names=tuple(names),
        values=np.asarray(result.x, dtype=float),
        sigma=sigma,
        correlation=corr,
        warnings=warnings,
        rms_before_m=float(np.sqrt(np.mean(r_before**2))),
        rms_after_m=float(np.sqrt(np.mean(r_after**2))),
        robot=robot.replace(mu=mu),
        gains=tuple(1.0 + float(g) for g in gains),
        offsets_rad=tuple(float(o) for o in offsets),
        external_force_N=(float(force[0]), float(force[1])),
        status=int(result.status),
        message=str(result.message),
    )
