"""The ``tripedal`` command line."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Callable, Optional, Sequence

import numpy as np

from .model import Gait, IntegrationError, InvalidParameterError, Robot, SolverOptions, Trajectory, Wind, simulate


def parse_floats(text: str, n: Optional[int] = None) -> list[float]:
    """Parses ``"a,b,c"`` into floats; ``n`` demands exactly that many."""
    try:
        values = [float(v) for v in text.replace(";", ",").split(",") if v.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a comma-separated list of numbers") from None
    if n is not None and len(values) != n:
        raise argparse.ArgumentTypeError(f"{text!r} has {len(values)} numbers, expected {n}")
    return values


def triple(text: str) -> list[float]:
    return parse_floats(text, 3)


def add_robot_arguments(p: argparse.ArgumentParser) -> None:
    """Robot parameters as flags (SI), defaulting to the paper's robot."""
    d = Robot()
    g = p.add_argument_group("robot (SI units; defaults are the paper's robot)")
    g.add_argument("--mass", type=float, default=d.mass, help="total mass [kg] (default %(default)s)")
    g.add_argument("--inertia", type=float, default=d.inertia, help="rotational inertia [kg m^2] (default %(default)s)")
    g.add_argument("--hinge-radius", type=float, default=d.hinge_radius, help="hinge radius R [m] (default %(default)s)")
    g.add_argument("--limb-length", type=float, default=d.limb_length, help="limb length l [m] (default %(default)s)")
    g.add_argument("--mu", type=float, default=d.mu, help="friction coefficient [-] (default %(default)s)")
    g.add_argument("--eps", type=float, default=d.friction_eps, help="friction regularisation speed [m/s] (default %(default)s)")


def robot_from_args(a: argparse.Namespace) -> Robot:
    return Robot(mass=a.mass, inertia=a.inertia, hinge_radius=a.hinge_radius, limb_length=a.limb_length, mu=a.mu, friction_eps=a.eps)


def cycle_table(traj: Trajectory, period: float) -> list[tuple[int, float, float, float]]:
    """Per cycle: index, step length [m], direction of travel [deg, world], heading change [deg]."""
    boundaries = np.arange(0.0, traj.t_final + 1e-9, period)
    states = np.array([traj.state[np.argmin(np.abs(traj.t - tb))] for tb in boundaries])
    rows = []
    for k in range(1, len(states)):
        d = states[k, :2] - states[k - 1, :2]
        rows.append((k, float(np.hypot(*d)), float(np.degrees(np.arctan2(d[1], d[0]))), float(np.degrees(states[k, 4] - states[k - 1, 4]))))
    return rows


def write_trajectory(traj: Trajectory, path: Path) -> None:
    """Writes a trajectory as .csv (one row per time) or .npz (the arrays by name)."""
    if path.suffix == ".npz":
        np.savez(path, t=traj.t, state=traj.state, normal_forces=traj.normal_forces, contacts=traj.contacts, status=traj.status, message=traj.message)
        return
    if path.suffix != ".csv":
        raise InvalidParameterError(f"--out {path}: allowed endings are .csv and .npz")
    header = "t_s,x_m,y_m,vx_m_s,vy_m_s,xi_rad,omega_rad_s,N1_N,N2_N,N3_N," + ",".join(f"r{i}{c}_m" for i in (1, 2, 3) for c in "xy")
    table = np.column_stack([traj.t, traj.state, traj.normal_forces, traj.contacts.reshape(len(traj.t), 6)])
    np.savetxt(path, table, delimiter=",", header=header, comments="", fmt="%.10g")


def cmd_simulate(a: argparse.Namespace) -> int:
    robot = robot_from_args(a)
    gait = Gait(amplitudes_deg=a.amplitudes, frequency=a.frequency, phases_deg=a.phases)
    wind = Wind(speed=a.wind_speed, direction_deg=a.wind_dir) if a.wind_speed else None
    options = SolverOptions(rtol=a.rtol, atol=a.atol)
    t_end = a.cycles * gait.period
    t_eval = np.linspace(0.0, t_end, a.cycles * a.samples_per_cycle + 1)
    traj = simulate(robot, gait, t_end, t_eval=t_eval, wind=wind, options=options)
    print(f"gait a = {list(gait.amplitudes_deg)} deg, phases = {list(gait.phases_deg)} deg, f = {gait.frequency} Hz, mu = {robot.mu}, eps = {robot.friction_eps} m/s")
    print(f"status {traj.status}: {traj.message}; nfev = {traj.nfev}, steps = {traj.naccept} accepted + {traj.nreject} rejected")
    print(f"{'cycle':>5} {'step [cm]':>10} {'direction [deg]':>16} {'turn [deg]':>11}")
    for k, step, direction, turn in cycle_table(traj, gait.period):
        print(f"{k:>5d} {100 * step:>10.4f} {direction:>16.3f} {turn:>11.3f}")
    x, y, _, _, xi, _ = traj.state[-1]
    print(f"final pose: x = {100 * x:.4f} cm, y = {100 * y:.4f} cm, xi = {np.degrees(xi):.3f} deg at t = {traj.t[-1]:.3f} s")
    if a.out:
        write_trajectory(traj, Path(a.out))
        print(f"wrote {a.out}")
    if a.plot:
        from .plotting import plot_path, save

        ax = plot_path(traj)
        ax.set_title(f"a = {tuple(gait.amplitudes_deg)} deg, {a.cycles} cycles")
        save(ax, a.plot)
        print(f"wrote {a.plot}")
    return 0 if traj.success else 1


def parse_alphas(text: str) -> list[float]:
    """``"0:30:1"`` (start:stop:step, stop included) or ``"0,10,20"`` [deg]."""
    if ":" in text:
        try:
            parts = [float(v) for v in text.split(":")]
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not start:stop[:step] in degrees") from None
        if len(parts) not in (2, 3) or (len(parts) == 3 and parts[2] <= 0):
            raise argparse.ArgumentTypeError(f"{text!r}: allowed is start:stop[:step] with step > 0")
        start, stop, step = parts[0], parts[1], parts[2] if len(parts) == 3 else 1.0
        return [float(v) for v in np.arange(start, stop + step / 2, step)]
    return parse_floats(text)


def cmd_gait_map(a: argparse.Namespace) -> int:
    from contextlib import ExitStack

    from .gait_map import Normal, Uncertainty, build_gait_map, build_monte_carlo_map, process_pool

    robot = Robot(friction_eps=a.eps)
    options = SolverOptions(rtol=a.rtol, atol=a.atol)
    common = dict(alphas_deg=a.alphas, n_cycles=a.cycles, transient_cycles=a.transient, options=options)
    with ExitStack() as stack:
        executor = stack.enter_context(process_pool(a.workers)) if a.workers else None
        if a.monte_carlo:
            maps = []
            for mu in a.mu:
                unc = Uncertainty(mu=Normal(mu, a.mu_std), amplitude_error_deg=Normal(0.0, a.amplitude_std) if a.amplitude_std else None)
                maps.append(build_monte_carlo_map(a.monte_carlo, a.seed, unc, robot=robot, executor=executor, **common))  # type: ignore[arg-type]
        else:
            gm = build_gait_map(robot, mus=a.mu, executor=executor, **common)  # type: ignore[arg-type]
    if a.monte_carlo:
        print(f"Monte-Carlo gait map: {a.monte_carlo} samples per mu, seed {a.seed}, mu std {a.mu_std}, amplitude std {a.amplitude_std} deg")
        lo, hi = maps[0].percentiles[0], maps[0].percentiles[-1]
        print(f"{'alpha [deg]':>11}" + "".join(f" | {'mu=' + format(mu, 'g') + ' mean':>14} {f'{lo:g}%':>8} {f'{hi:g}%':>8}" for mu in a.mu) + "   (theta [deg])")
        for j, alpha in enumerate(maps[0].alphas_deg):
            print(f"{alpha:>11.2f}" + "".join(f" | {m.theta_mean_deg[j]:>14.3f} {m.theta_percentiles_deg[0, j]:>8.3f} {m.theta_percentiles_deg[-1, j]:>8.3f}" for m in maps))
        failed = sum(m.n_failed for m in maps)
        if failed:
            print(f"{failed} runs failed and were left out")
        if a.out:
            if len(maps) > 1:
                for mu, m in zip(a.mu, maps):
                    path = Path(a.out).with_name(f"{Path(a.out).stem}_mu{mu:g}.npz")
                    print(f"wrote {m.save(path)}")
            else:
                print(f"wrote {maps[0].save(a.out)}")
        if a.plot:
            from .plotting import new_axes, save

            ax = new_axes(figsize=(5.5, 4.5))
            for i, m in enumerate(maps):
                m.plot(ax, color=f"C{i}", label=f"mu {a.mu[i]:g} +- {a.mu_std:g}")
            save(ax, a.plot)
            print(f"wrote {a.plot}")
        return 0
    print(f"gait map [alpha, 30, -30] deg, {a.cycles} cycles ({a.transient} transient), rtol {a.rtol}, atol {a.atol}, eps {a.eps} m/s")
    print(f"{'alpha [deg]':>11}" + "".join(f" {'theta mu=' + format(m, 'g'):>14}" for m in gm.mus) + f" {'M_avg [deg]':>12}")
    for j, alpha in enumerate(gm.alphas_deg):
        print(f"{alpha:>11.2f}" + "".join(f" {gm.theta_deg[i, j]:>14.3f}" for i in range(len(gm.mus))) + f" {gm.theta_avg_deg[j]:>12.3f}")
    print(f"{int(gm.nfev.sum())} right-hand sides over {gm.nfev.size} runs")
    if a.out:
        print(f"wrote {gm.save(a.out)}")
    if a.plot:
        from .plotting import save

        save(gm.plot(), a.plot)
        print(f"wrote {a.plot}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="tripedal", description="Simulate, design gaits for, and drive a friction-driven tripedal robot.")
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("simulate", help="simulate one gait and print a per-cycle summary")
    p.add_argument("--amplitudes", type=triple, default=[0.0, 30.0, -30.0], help="limb amplitudes a1,a2,a3 [deg] (default 0,30,-30)")
    p.add_argument("--phases", type=triple, default=[0.0, 0.0, 0.0], help="limb phases [deg] (default 0,0,0)")
    p.add_argument("--frequency", type=float, default=1.0, help="actuation frequency [Hz] (default 1)")
    p.add_argument("--cycles", type=int, default=6, help="number of actuation cycles (default 6)")
    p.add_argument("--samples-per-cycle", type=int, default=100, help="output samples per cycle (default 100)")
    p.add_argument("--wind-speed", type=float, default=0.0, help="uniform wind speed [m/s] (default 0)")
    p.add_argument("--wind-dir", type=float, default=0.0, help="direction the wind blows towards [deg from +x] (default 0)")
    p.add_argument("--rtol", type=float, default=1e-8, help="relative tolerance (default 1e-8)")
    p.add_argument("--atol", type=float, default=1e-10, help="absolute tolerance (default 1e-10)")
    p.add_argument("--out", help="write the trajectory to this .csv or .npz file")
    p.add_argument("--plot", help="write a PNG of the path to this file")
    add_robot_arguments(p)
    p.set_defaults(func=cmd_simulate)

    p = sub.add_parser("gait-map", help="build the gait map M (theta vs alpha per mu, and M_avg) and print it")
    p.add_argument("--mu", type=parse_floats, default=[0.33, 0.59, 0.87], help="friction coefficients [-] (default 0.33,0.59,0.87)")
    p.add_argument("--alphas", type=parse_alphas, default=parse_alphas("0:30:1"), help="alpha amplitudes [deg]: start:stop[:step] or a,b,c (default 0:30:1)")
    p.add_argument("--cycles", type=int, default=10, help="cycles per run (default 10)")
    p.add_argument("--transient", type=int, default=2, help="first cycles left out of the average (default 2)")
    p.add_argument("--monte-carlo", type=int, default=0, metavar="N", help="N Monte-Carlo samples per mu (default 0: plain map)")
    p.add_argument("--seed", type=int, default=0, help="Monte-Carlo seed (default 0)")
    p.add_argument("--mu-std", type=float, default=0.043, help="Monte-Carlo standard deviation of mu [-] (default 0.043)")
    p.add_argument("--amplitude-std", type=float, default=0.0, help="Monte-Carlo per-limb amplitude error std [deg] (default 0)")
    p.add_argument("--workers", type=int, default=0, help="spread chunks over this many single-threaded processes (default 0: all cores in-process)")
    p.add_argument("--rtol", type=float, default=1e-6, help="relative tolerance (default 1e-6)")
    p.add_argument("--atol", type=float, default=1e-9, help="absolute tolerance (default 1e-9)")
    p.add_argument("--eps", type=float, default=Robot().friction_eps, help="friction regularisation speed [m/s] (default %(default)s)")
    p.add_argument("--out", help="write the map to this .npz file")
    p.add_argument("--plot", help="write Fig. 4 (or the Monte-Carlo band) to this PNG")
    p.set_defaults(func=cmd_gait_map)
    return parser


def main(argv: Optional[Sequence[str]] = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if getattr(args, "cycles", 1) is not None and getattr(args, "cycles", 1) < 1:
        parser.error(f"--cycles {args.cycles}: allowed is an integer >= 1")
    if getattr(args, "samples_per_cycle", 1) < 1:
        parser.error(f"--samples-per-cycle {args.samples_per_cycle}: allowed is an integer >= 1")
    func: Callable[[argparse.Namespace], int] = args.func
    try:
        return func(args)
    except (InvalidParameterError, ValueError) as e:
        print(f"tripedal {args.command}: error: {e}", file=sys.stderr)
        return 2
    except IntegrationError as e:
        print(f"tripedal {args.command}: {e}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
