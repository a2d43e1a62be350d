"""``tripedal simulate`` (one gait, a per-cycle summary) and ``tripedal gait-map`` (the gait map M,
plain or Monte-Carlo)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any, Optional

import numpy as np

from .. import _validation as check
from ..exceptions import InvalidParameterError
from ..gaits import family_text
from ..model import Gait, Robot, Trajectory, Wind, simulate
from ..plotting import FIGURE_SUFFIXES
from .argtypes import int_in, limb_floats, non_negative_float, non_negative_int, parse_alphas, positive_float, positive_floats, positive_int
from .exits import ExitCode, fail
from .options import (
    MAX_WORKERS,
    Outputs,
    add_animation_arguments,
    add_limbs_argument,
    add_robot_arguments,
    add_robot_file_argument,
    add_robot_option,
    add_solver_arguments,
    add_wind_arguments,
    animation_path,
    options_from_args,
    output_path,
    robot_from_args,
)

__all__ = ["cmd_gait_map", "cmd_simulate", "cycle_table", "register_gait_map", "register_simulate", "write_trajectory"]


def register_simulate(sub: Any) -> None:
    """Adds ``simulate`` to the subcommands ``sub``."""
    p = sub.add_parser("simulate", help="simulate one gait and print a per-cycle summary")
    p.add_argument(
        "--limbs",
        type=int_in(check.MIN_LIMBS, check.MAX_LIMBS),
        metavar="N",
        help="number of limbs N, 3 to 12, hinged every 360/N deg (default: --robot's, else the count of --amplitudes, else 3)",
    )
    p.add_argument(
        "--amplitudes",
        type=limb_floats,
        help="limb amplitudes a1,...,aN [deg], one per limb; three limbs take the translation gait when left out, others need them "
        "(default 0,30,-30)",
    )
    p.add_argument("--phases", type=limb_floats, help="limb phases psi1,...,psiN [deg] (default 0 each)")
    p.add_argument("--frequency", type=positive_float, default=1.0, help="actuation frequency [Hz] (default 1)")
    p.add_argument("--cycles", type=positive_int, default=6, help="number of actuation cycles (default 6)")
    p.add_argument("--samples-per-cycle", type=positive_int, default=100, help="output samples per cycle (default 100)")
    add_wind_arguments(p)
    p.add_argument("--out", help="write the trajectory to this .csv or .npz file")
    p.add_argument("--plot", help="write a PNG of the path to this file")
    add_animation_arguments(p, speed=1.0)
    add_solver_arguments(p)
    add_robot_arguments(p)
    p.set_defaults(func=cmd_simulate)


def cycle_table(traj: Trajectory, period: float, n_cycles: Optional[int] = None) -> list[tuple[int, float, float, float]]:
    """Per cycle: index, step length [m], direction of travel [deg, world], heading change [deg],
    from the output sample nearest each cycle boundary ``k period`` [s] up to ``t_final``; at
    most ``n_cycles`` rows (default: as many as there are output samples)."""
    t = np.asarray(traj.t, dtype=float)
    if len(t) < 2:
        return []
    n = n_cycles if n_cycles is not None else len(t) - 1
    boundaries = period * np.arange(min(n, len(t) - 1) + 1)
    boundaries = boundaries[boundaries <= traj.t_final + 1e-9 * period]
    right = np.clip(np.searchsorted(t, boundaries), 1, len(t) - 1)
    nearest = np.where(boundaries - t[right - 1] <= t[right] - boundaries, right - 1, right)
    states = traj.state[nearest]
    rows = []
    for k in range(1, len(states)):
        d = states[k, :2] - states[k - 1, :2]
        rows.append((k, float(np.hypot(*d)), float(np.degrees(np.arctan2(d[1], d[0]))), float(np.degrees(states[k, 4] - states[k - 1, 4]))))
    return rows


def gait_of_args(a: argparse.Namespace, n_limbs: int) -> Gait:
    """The gait of ``--amplitudes``, ``--phases`` and ``--frequency`` for a robot of ``n_limbs``
    limbs (``--amplitudes`` defaults to the paper's translation gait, 0,30,-30, for three limbs
    only); a count that differs from it is refused naming the option."""
    if a.amplitudes is None and n_limbs != 3:
        raise InvalidParameterError(
            f"--amplitudes is needed for a robot of {n_limbs} limbs (the default 0,30,-30 is the three-limb translation gait)",
            "--amplitudes",
            "not given",
            f"{n_limbs} values, one per limb",
        )
    amplitudes = a.amplitudes if a.amplitudes is not None else [0.0, 30.0, -30.0]
    phases = a.phases if a.phases is not None else [0.0] * n_limbs
    for flag, values in (("--amplitudes", amplitudes), ("--phases", phases)):
        if len(values) != n_limbs:
            raise InvalidParameterError(
                f"{flag} has {len(values)} values for a robot of {n_limbs} limbs: allowed are {n_limbs}, one per limb",
                flag,
                ",".join(f"{v:g}" for v in values),
                f"{n_limbs} values, one per limb",
            )
    return Gait(amplitudes_deg=tuple(amplitudes), frequency=a.frequency, phases_deg=tuple(phases))


def robot_of_args(a: argparse.Namespace) -> Robot:
    """The robot of ``--robot``, ``--limbs`` and the robot options: ``--limbs`` must agree with
    ``--robot``'s count when both are given; without either, the count of ``--amplitudes``
    (else 3)."""
    robot = robot_from_args(a)
    given = getattr(a, "robot", None)
    if a.limbs is not None and given is not None and a.limbs != given.n_limbs:
        raise InvalidParameterError(
            f"--limbs {a.limbs} differs from --robot's robot of {given.n_limbs} limbs: give one of them, or the same count",
            "--limbs",
            str(a.limbs),
            f"{given.n_limbs} (--robot's count), or leave it out",
        )
    n = a.limbs if a.limbs is not None else (given.n_limbs if given is not None else len(a.amplitudes) if a.amplitudes is not None else 3)
    return robot if robot.n_limbs == n else robot.replace(n_limbs=n)


def write_trajectory(traj: Trajectory, path: Path) -> None:
    """Writes a trajectory as .csv (one row per time: t, the state, then per limb its normal
    force, contact point x, y and the gait's limb angle) or .npz (:meth:`Trajectory.save`, which
    :meth:`Trajectory.load` reads back with its robot and gait); a file that cannot be written
    raises DataFileError."""
    from ..exceptions import DataFileError

    path = check.output_path("--out", path, (".csv", ".npz"))
    if path.suffix.lower() == ".npz":
        traj.save(path)
        return
    n = traj.n_limbs
    limbs = range(1, n + 1)
    header = ["t_s", "x_m", "y_m", "vx_m_s", "vy_m_s", "xi_rad", "omega_rad_s", *(f"N{i}_N" for i in limbs)]
    header += [f"r{i}{c}_m" for i in limbs for c in "xy"]
    columns = [traj.t, traj.state, traj.normal_forces, traj.contacts.reshape(len(traj.t), 2 * n)]
    if traj.limb_angles is not None:
        header += [f"phi{i}_rad" for i in limbs]
        columns.append(traj.limb_angles)
    try:
        np.savetxt(path, np.column_stack(columns), delimiter=",", header=",".join(header), comments="", fmt="%.10g")
    except OSError as e:
        raise DataFileError(path, f"cannot be written ({e.strerror or e})") from None


def cmd_simulate(a: argparse.Namespace) -> ExitCode:
    """Runs ``tripedal simulate``."""
    out, plot, animation = output_path(a, "out", (".csv", ".npz")), output_path(a, "plot", FIGURE_SUFFIXES), animation_path(a)
    robot = robot_of_args(a)
    gait = gait_of_args(a, robot.n_limbs)
    wind = Wind(speed=a.wind_speed, direction_deg=a.wind_dir) if a.wind_speed else None
    options = options_from_args(a)
    t_end = a.cycles * gait.period
    per_sample = 7 + 5 * robot.n_limbs
    check.size_budget("--cycles x --samples-per-cycle", a.cycles * a.samples_per_cycle * per_sample, what=f"output values ({per_sample} per sample)")
    t_eval = np.linspace(0.0, t_end, a.cycles * a.samples_per_cycle + 1)
    traj = simulate(robot, gait, t_end, t_eval=t_eval, wind=wind, options=options)
    print(
        f"{robot.n_limbs} limbs, gait a = {list(gait.amplitudes_deg)} deg, phases = {list(gait.phases_deg)} deg, f = {gait.frequency} Hz, "
        f"mu = {robot.mu}, eps = {robot.friction_eps} m/s"
    )
    print(f"method {options.method}, status {traj.status}: {traj.message}")
    print(f"nfev = {traj.nfev}, njev = {traj.njev}, nlu = {traj.nlu}, steps = {traj.naccept} accepted + {traj.nreject} rejected")
    print(f"{'cycle':>5} {'step [cm]':>10} {'direction [deg]':>16} {'turn [deg]':>11}")
    for k, step, direction, turn in cycle_table(traj, gait.period, a.cycles):
        print(f"{k:>5d} {100 * step:>10.4f} {direction:>16.3f} {turn:>11.3f}")
    x, y, _, _, xi, _ = traj.state[-1]
    print(f"final pose: x = {100 * x:.4f} cm, y = {100 * y:.4f} cm, xi = {np.degrees(xi):.3f} deg at t = {traj.t[-1]:.3f} s", flush=True)
    outputs = Outputs(a.command)
    if out is not None:
        outputs.write("--out", out, lambda p: write_trajectory(traj, p))
    if plot is not None:
        from ..plotting import plot_path, save

        ax = plot_path(traj)
        ax.set_title(f"a = {tuple(gait.amplitudes_deg)} deg, {a.cycles} cycles")
        outputs.write("--plot", plot, lambda p: save(ax, p))
    if animation is not None and len(traj.t):
        title = f"a = ({', '.join(f'{v:g}' for v in gait.amplitudes_deg)}) deg, {gait.frequency:g} Hz"

        outputs.write_animation(animation, lambda p: traj.animate(p, robot, gait, wind, fps=a.fps, speed=a.animation_speed, title=title))
    if not traj.success:
        fail(f"tripedal simulate: the run failed at t = {traj.t_final:g} s (status {traj.status}: {traj.message})")
        return ExitCode.FAILED
    return outputs.exit_code()


def register_gait_map(sub: Any) -> None:
    """Adds ``gait-map`` to the subcommands ``sub``."""
    p = sub.add_parser("gait-map", help="build the gait map M (theta vs alpha per mu, and M_avg) and print it")
    p.add_argument("--mu", type=positive_floats, default=[0.33, 0.59, 0.87], help="friction coefficients [-] (default 0.33,0.59,0.87)")
    p.add_argument(
        "--alphas", type=parse_alphas, default=parse_alphas("0:30:1"), help="alpha amplitudes [deg]: start:stop[:step] or a,b,c (default 0:30:1)"
    )
    p.add_argument("--cycles", type=positive_int, default=10, help="cycles per run (default 10)")
    p.add_argument("--transient", type=non_negative_int, default=2, help="first cycles left out of the average (default 2)")
    p.add_argument("--monte-carlo", type=non_negative_int, default=0, metavar="N", help="N Monte-Carlo samples per mu (default 0: plain map)")
    p.add_argument("--seed", type=non_negative_int, default=0, help="Monte-Carlo seed (default 0)")
    p.add_argument("--mu-std", type=non_negative_float, default=0.043, help="Monte-Carlo standard deviation of mu [-] (default 0.043)")
    p.add_argument("--amplitude-std", type=non_negative_float, default=0.0, help="Monte-Carlo per-limb amplitude error std [deg] (default 0)")
    p.add_argument(
        "--workers",
        type=int_in(0, MAX_WORKERS),
        default=0,
        help=f"spread chunks over this many single-threaded processes, at most {MAX_WORKERS} (default 0: all cores in-process)",
    )
    add_robot_option(p, "eps")
    add_limbs_argument(p)
    add_robot_file_argument(p)
    p.add_argument("--out", help="write the map to this .npz file")
    p.add_argument("--plot", help="write Fig. 4 (or the Monte-Carlo band) to this PNG")
    add_solver_arguments(p)
    p.set_defaults(func=cmd_gait_map)


def cmd_gait_map(a: argparse.Namespace) -> ExitCode:
    """Runs ``tripedal gait-map``."""
    from contextlib import ExitStack

    from ..gait_map import MonteCarloGaitMap, Normal, Uncertainty, build_gait_map, build_monte_carlo_map, process_pool

    out, plot = output_path(a, "out", (".npz",)), output_path(a, "plot", FIGURE_SUFFIXES)
    # a Monte-Carlo build over several mus writes one map per mu beside --out
    per_mu = [check.output_path("--out", out.with_name(f"{out.stem}_mu{mu:g}.npz"), (".npz",)) for mu in a.mu] if a.monte_carlo and out else []
    robot = robot_from_args(a, ("eps",))  # --mu lists the map's friction coefficients
    options = options_from_args(a)
    maps: list[MonteCarloGaitMap] = []
    with ExitStack() as stack:
        executor = stack.enter_context(process_pool(a.workers)) if a.workers else None
        if a.monte_carlo:
            for mu in a.mu:
                unc = Uncertainty(mu=Normal(mu, a.mu_std), amplitude_error_deg=Normal(0.0, a.amplitude_std) if a.amplitude_std else None)
                maps.append(
                    build_monte_carlo_map(
                        a.monte_carlo,
                        a.seed,
                        unc,
                        robot=robot,
                        executor=executor,
                        alphas_deg=a.alphas,
                        n_cycles=a.cycles,
                        transient_cycles=a.transient,
                        options=options,
                    )
                )
        else:
            gm = build_gait_map(
                robot, mus=a.mu, executor=executor, alphas_deg=a.alphas, n_cycles=a.cycles, transient_cycles=a.transient, options=options
            )
    outputs = Outputs(a.command)
    if a.monte_carlo:
        limbs = "" if robot.n_limbs == 3 else f", {robot.n_limbs} limbs {family_text(robot.n_limbs, maps[0].amplitude_deg)}"
        print(f"Monte-Carlo gait map: {a.monte_carlo} samples per mu, seed {a.seed}, mu std {a.mu_std}, amplitude std {a.amplitude_std} deg{limbs}")
        lo, hi = maps[0].percentiles[0], maps[0].percentiles[-1]
        print(
            f"{'alpha [deg]':>11}"
            + "".join(f" | {'mu=' + format(mu, 'g') + ' mean':>14} {f'{lo:g}%':>8} {f'{hi:g}%':>8}" for mu in a.mu)
            + "   (theta [deg])"
        )
        for j, alpha in enumerate(maps[0].alphas_deg):
            print(
                f"{alpha:>11.2f}"
                + "".join(
                    f" | {m.theta_mean_deg[j]:>14.3f} {m.theta_percentiles_deg[0, j]:>8.3f} {m.theta_percentiles_deg[-1, j]:>8.3f}" for m in maps
                )
            )
        failed = sum(m.n_failed for m in maps)
        if failed:
            print(f"{failed} runs failed and were left out")
        sys.stdout.flush()
        if out is not None:
            for m, file in zip(maps, per_mu if len(maps) > 1 else [out]):
                outputs.write("--out", file, m.save)
        if plot is not None:
            from ..plotting import new_axes, save

            ax = new_axes(figsize=(5.5, 4.5))
            for i, m in enumerate(maps):
                m.plot(ax, color=f"C{i}", label=f"μ {a.mu[i]:g} ± {a.mu_std:g}")
            outputs.write("--plot", plot, lambda p: save(ax, p))
        return outputs.exit_code()
    family = family_text(robot.n_limbs, gm.amplitude_deg)
    limbs = "" if robot.n_limbs == 3 else f"{robot.n_limbs} limbs, "
    print(f"gait map {family} deg, {limbs}{a.cycles} cycles ({a.transient} transient), rtol {a.rtol}, atol {a.atol}, eps {robot.friction_eps} m/s")
    print(f"{'alpha [deg]':>11}" + "".join(f" {'theta mu=' + format(m, 'g'):>14}" for m in gm.mus) + f" {'M_avg [deg]':>12}")
    for j, alpha in enumerate(gm.alphas_deg):
        print(f"{alpha:>11.2f}" + "".join(f" {gm.theta_deg[i, j]:>14.3f}" for i in range(len(gm.mus))) + f" {gm.theta_avg_deg[j]:>12.3f}")
    print(f"{int(gm.nfev.sum())} right-hand sides over {gm.nfev.size} runs", flush=True)
    if out is not None:
        outputs.write("--out", out, gm.save)
    if plot is not None:
        from ..plotting import save

        outputs.write("--plot", plot, lambda p: save(gm.plot(), p))
    return outputs.exit_code()
