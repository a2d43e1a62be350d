"""The ``tripedal`` command line."""

from __future__ import annotations

import argparse
import logging
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any, Callable, Optional

import numpy as np

from .model import METHODS, Gait, IntegrationError, InvalidParameterError, Robot, SolverOptions, Trajectory, Wind, simulate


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
    options = SolverOptions(method=a.method, rtol=a.rtol, atol=a.atol)
    t_end = a.cycles * gait.period
    t_eval = np.linspace(0.0, t_end, a.cycles * a.samples_per_cycle + 1)
    traj = simulate(robot, gait, t_end, t_eval=t_eval, wind=wind, options=options)
    print(
        f"gait a = {list(gait.amplitudes_deg)} deg, phases = {list(gait.phases_deg)} deg, f = {gait.frequency} Hz, mu = {robot.mu}, eps = {robot.friction_eps} m/s"
    )
    print(f"method {options.method}, status {traj.status}: {traj.message}")
    print(f"nfev = {traj.nfev}, njev = {traj.njev}, nlu = {traj.nlu}, steps = {traj.naccept} accepted + {traj.nreject} rejected")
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


def parse_waypoints(text: str) -> list[tuple[float, float]]:
    """``"x,y;x,y;..."`` [m] into points."""
    points = []
    for part in text.split(";"):
        if part.strip():
            x, y = parse_floats(part, 2)
            points.append((x, y))
    if not points:
        raise argparse.ArgumentTypeError(f"{text!r} has no waypoints: allowed is 'x,y;x,y;...' [m]")
    return points


#: ``tripedal run`` options that set a HardwareSettings field, by field name.
_RUN_SETTINGS = {"limit_deg": "--limit-deg", "boot_timeout": "--boot-timeout", "frame_gap": "--frame-gap", "speed": "--speed"}


def _run_logging(verbosity: int) -> Optional[logging.Handler]:
    """``-v``: the drivers' events and warnings on stderr; ``-vv``: also every line in and out."""
    if verbosity <= 0:
        return None
    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(logging.Formatter("%(asctime)s.%(msecs)03d %(name)s %(levelname)s: %(message)s", datefmt="%H:%M:%S"))
    root = logging.getLogger("tripedal")
    root.addHandler(handler)
    root.setLevel(logging.DEBUG if verbosity >= 2 else logging.INFO)
    return handler


def cmd_run(a: argparse.Namespace) -> int:
    import math

    from .control import Controller
    from .exceptions import DataFileError
    from .hardware import HardwareSettings, RunLog
    from .paths import path_from_spec, polyline

    # every argument is checked before a port is opened: opening resets both boards
    if a.max_cycles < 1:
        raise InvalidParameterError.of("--max-cycles", a.max_cycles, "an integer >= 1")
    if not (math.isfinite(a.reach_radius) and a.reach_radius > 0):
        raise InvalidParameterError.of("--reach-radius", a.reach_radius, "a finite number > 0 [m]")
    try:
        settings = HardwareSettings(limit_deg=a.limit_deg, boot_timeout=a.boot_timeout, frame_gap=a.frame_gap, speed=a.speed)
    except InvalidParameterError as e:
        option = _RUN_SETTINGS.get(e.name.split(".")[-1], e.name)
        raise InvalidParameterError.of(option, a.__dict__.get(option[2:].replace("-", "_"), e.value), e.allowed) from None
    if not (math.isfinite(a.map_tolerance_deg) and 0 < a.map_tolerance_deg < 60):
        raise InvalidParameterError.of("--map-tolerance-deg", a.map_tolerance_deg, "a finite number in (0, 60) [deg]")
    select = None
    if a.map:
        from .control import map_selector
        from .gait_map import GaitMap

        try:
            # a measured map never passes exactly through 0 and 60 deg: directions beyond its
            # ends saturate at its first and last alpha
            select = map_selector(GaitMap.load(a.map), tolerance_deg=a.map_tolerance_deg)
        except DataFileError as e:
            print(f"tripedal run: error: --map {e}", file=sys.stderr)
            return 2
    controller = Controller.pi(select=select) if a.controller == "pi" else Controller.basic(select=select)
    controller.check_directions()
    absolute = polyline(a.waypoints, name="waypoints") if a.waypoints else None
    relative = None if absolute is not None else path_from_spec(a.path)
    try:
        log = RunLog(a.log, overwrite=a.overwrite, defer=True)  # created once both ports are locked
    except DataFileError as e:
        print(f"tripedal run: error: --log {e}", file=sys.stderr)
        return 2
    handler = _run_logging(a.verbose)
    try:
        return _drive(a, settings, controller, absolute, relative, log)
    finally:
        log.close()
        if handler is not None:
            logging.getLogger("tripedal").removeHandler(handler)


def _drive(a: argparse.Namespace, settings: Any, controller: Any, absolute: Any, relative: Any, log: Any) -> int:
    """The part of ``tripedal run`` that holds the ports."""
    from .control import CommandRecord, follow_path
    from .exceptions import DataFileError
    from .hardware import HardwareError, HardwarePlant
    from .hardware.live import LiveView
    from .plant import CameraSample

    try:
        plant = HardwarePlant(a.motor_port, a.camera_port, settings, log=log, on_event=lambda m: print(m, flush=True))
    except (HardwareError, DataFileError) as e:
        print(f"tripedal run: {e}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("tripedal run: interrupted while the boards booted; ports closed", file=sys.stderr)
        return 130
    print(f"logging every sample and command to {log.path}", flush=True)
    live: Optional[LiveView] = None
    try:
        try:
            start = plant.observe()
        except HardwareError as e:
            log.write("event", t_s=plant.now(), message=f"error: {e}")
            print(f"tripedal run: {e}", file=sys.stderr)
            return 1
        except KeyboardInterrupt:
            log.write("event", t_s=plant.now(), message="interrupted by the user before the first command")
            return 130
        path = absolute if absolute is not None else relative.translated((start.x, start.y))
        print(
            f"start at x = {start.x:.4f} m, y = {start.y:.4f} m, xi = {np.degrees(start.xi):.1f} deg; {path.name}: {len(path.targets)} targets",
            flush=True,
        )
        for i, (tx, ty) in enumerate(path.targets):
            log.write("target", target=i + 1, target_x_m=float(tx), target_y_m=float(ty))
        reached = [0]
        if a.live:
            assert log.path is not None
            live = LiveView(path.targets, log.path.with_suffix(".live.png"), marker_radius=settings.marker_side / np.sqrt(3.0))
            print(f"live view: a window, or without a display {live.png} rewritten every second", flush=True)

        def on_sample(sample: CameraSample) -> None:
            if live is not None:
                live.sample(sample.t, sample.x, sample.y, sample.xi)
            # the loop's own reach test, repeated here to log and print each target as it is reached
            while reached[0] < len(path.targets) and np.hypot(*(path.targets[reached[0]] - (sample.x, sample.y))) <= a.reach_radius:
                reached[0] += 1
                log.write("event", t_s=sample.t, target=reached[0], message=f"reached target {reached[0]}")
                print(f"reached target {reached[0]} of {len(path.targets)} at t = {sample.t:.1f} s", flush=True)

        def on_command(c: CommandRecord) -> None:
            s = c.step
            if live is not None:
                live.command(c.index + 1, s.amplitudes_deg, plant.stats.rejected)
            log.write(
                "control",
                t_s=c.t,
                command=c.index + 1,
                x_m=c.x,
                y_m=c.y,
                xi_rad=c.xi,
                target=c.target_index + 1,
                target_x_m=c.target[0],
                target_y_m=c.target[1],
                error_m=s.error_m,
                a1_deg=s.amplitudes_deg[0],
                a2_deg=s.amplitudes_deg[1],
                a3_deg=s.amplitudes_deg[2],
                message=f"theta_D {s.theta_d_deg:.1f} deg, correction {s.correction_deg:.1f} deg, theta_PI {s.theta_pi_deg:.1f} deg",
            )
            distance = float(np.hypot(c.target[0] - c.x, c.target[1] - c.y))
            print(
                f"command {c.index + 1:>3}: t = {c.t:6.1f} s, target {c.target_index + 1} at {100 * distance:5.1f} cm, "
                f"e = {100 * s.error_m:+5.2f} cm, a = ({', '.join(f'{v:+.0f}' for v in s.amplitudes_deg)}) deg",
                flush=True,
            )

        result = follow_path(
            plant, path, controller, max_commands=a.max_cycles, reach_radius=a.reach_radius, on_command=on_command, on_sample=on_sample
        )
        st = plant.stats
        log.write(
            "event",
            t_s=plant.now(),
            message=f"counters: {st.commands} commands ({st.completed} completed), {st.frames} frames ({st.rejected} rejected, {st.capped} capped), "
            f"{st.motor_reboots} motor reboots, {st.stray_ready} stray ready lines, "
            f"motor lines {st.motor_lines.as_dict()}, camera lines {st.camera_lines.as_dict()}",
        )
        log.write("event", t_s=plant.now(), message=f"{result.status}: {result.message}")
    finally:
        plant.close()  # stops sending; both ports closed (a command already sent finishes on the board)
        if live is not None:
            live.close()
    print(
        f"{result.status}: {result.message}; {result.n_commands} commands, {len(result.samples)} samples, "
        f"{plant.stats.rejected} of {plant.stats.frames} frames rejected, mean path error {100 * result.mean_error_m:.2f} cm; log {log.path}",
        file=sys.stdout if result.completed else sys.stderr,
    )
    if result.completed:
        return 0
    return 130 if result.status == "interrupted" else 1


def cmd_calibrate(a: argparse.Namespace) -> int:
    import math
    import time

    from .exceptions import DataFileError, PlantError
    from .hardware import HardwareError, HardwarePlant, HardwareSettings, RunLog
    from .hardware.calibrate import CalibrationSettings, calibrate, plot_calibration

    # every argument is checked before a port is opened: opening resets both boards
    try:
        settings = HardwareSettings(boot_timeout=a.boot_timeout, frame_gap=a.frame_gap, speed=a.speed)
    except InvalidParameterError as e:
        option = _RUN_SETTINGS.get(e.name.split(".")[-1], e.name)
        raise InvalidParameterError.of(option, a.__dict__.get(option[2:].replace("-", "_"), e.value), e.allowed) from None
    if not a.alphas or not all(math.isfinite(v) and 0 <= v <= settings.limit_deg for v in a.alphas):
        raise InvalidParameterError.of("--alphas", a.alphas, f"angles in [0, {settings.limit_deg:g}] deg")
    try:
        cal_settings = CalibrationSettings(alphas_deg=tuple(a.alphas), commands_per_alpha=a.commands_per_alpha)
    except InvalidParameterError as e:
        raise InvalidParameterError.of("--" + e.name.replace("_deg", "").replace("_", "-"), e.value, e.allowed) from None
    out = Path(a.out) if a.out else Path(time.strftime("tripedal-map-%Y%m%d-%H%M%S.npz"))
    for option, path in (("--out", out), ("--plot", Path(a.plot) if a.plot else None)):
        if path is None:
            continue
        if path.exists() and not a.overwrite:
            print(f"tripedal calibrate: error: {option} {path}: exists already (pass --overwrite to replace it)", file=sys.stderr)
            return 2
        if not path.parent.is_dir():
            print(f"tripedal calibrate: error: {option} {path}: its directory does not exist", file=sys.stderr)
            return 2
    try:
        log = RunLog(a.log, overwrite=a.overwrite, defer=True)
    except DataFileError as e:
        print(f"tripedal calibrate: error: --log {e}", file=sys.stderr)
        return 2
    handler = _run_logging(a.verbose)
    try:
        try:
            plant = HardwarePlant(a.motor_port, a.camera_port, settings, log=log, on_event=lambda m: print(m, flush=True))
        except (HardwareError, DataFileError) as e:
            print(f"tripedal calibrate: {e}", file=sys.stderr)
            return 1
        except KeyboardInterrupt:
            print("tripedal calibrate: interrupted while the boards booted; ports closed", file=sys.stderr)
            return 130
        print(f"logging every sample and command to {log.path}", flush=True)
        try:
            cal = calibrate(plant, cal_settings, on_event=lambda m: print(m, flush=True))
            log.write("event", t_s=plant.now(), message=f"calibration {cal.message}; {cal.commands} commands in {cal.duration_s:.1f} s")
        except PlantError as e:  # a fault before the first measurement
            log.write("event", t_s=plant.now(), message=f"error: {e}")
            print(f"tripedal calibrate: {e}", file=sys.stderr)
            return 1
        finally:
            plant.close()
    finally:
        log.close()
        if handler is not None:
            logging.getLogger("tripedal").removeHandler(handler)
    if cal.gait_map is None:
        print(f"tripedal calibrate: {cal.message}; {cal.commands} commands; no map written", file=sys.stderr)
        return 1
    print(f"{'alpha [deg]':>11} {'theta [deg]':>11} {'spread':>7} {'step [cm]':>9}")
    for i, alpha in enumerate(cal.alphas_deg):
        print(f"{alpha:11.1f} {cal.gait_map.theta_avg_deg[i]:11.2f} {cal.spread_deg[i]:7.2f} {100 * np.nanmean(cal.step_m[i]):9.2f}")
    if cal.friction is not None:
        f = cal.friction
        bound = " (at the edge of the simulated mus)" if f.at_bound else ""
        print(f"mu = {f.mu:.3f} +- {f.mu_std:.3f} against simulated maps{bound}; residual {f.residual_rms_deg:.2f} deg")
    print(f"wrote {cal.gait_map.save(out)} ({cal.commands} commands, {cal.duration_s:.0f} s)")
    if a.plot:
        print(f"wrote {plot_calibration(cal, a.plot)}")
    return 0


def parse_fault(text: str) -> tuple[str, str]:
    name, sep, value = text.partition("=")
    if not sep:
        raise argparse.ArgumentTypeError(f"{text!r}: allowed is NAME=VALUE, e.g. reboot_at=3")
    return name.strip(), value.strip()


def cmd_virtual_robot(a: argparse.Namespace) -> int:
    import dataclasses
    import signal

    from .plant import Imperfections
    from .virtual_robot import SimulatorPhysics, VirtualFaults, VirtualRobot, VirtualRobotSettings

    kinds = {f.name: f.type for f in dataclasses.fields(VirtualFaults)}
    faults: dict[str, object] = {}
    for name, value in a.fault:
        if name not in kinds:
            raise InvalidParameterError(f"--fault {name}: allowed names are {', '.join(kinds)}")
        kind = str(kinds[name])
        try:
            faults[name] = (
                value.lower() in ("1", "true", "yes")
                if "bool" in kind
                else value
                if name == "vanish_port"
                else float(value)
                if "rate" in name
                else int(value)
            )
        except ValueError:
            raise InvalidParameterError(f"--fault {name}={value}: not a valid {kind}") from None
    x, y, xi_deg = a.start
    settings = VirtualRobotSettings(
        speed=a.speed,
        start=(x, y, np.radians(xi_deg)),
        noise_px=a.noise_px,
        missing_rate=a.missing_rate,
        extra_rate=a.extra_rate,
        seed=a.seed,
        faults=VirtualFaults(**faults),
    )  # type: ignore[arg-type]
    physics = SimulatorPhysics(
        Robot(friction_eps=a.eps, mu=a.mu), imperfections=Imperfections.none() if a.perfect else None, seed=a.seed if a.seed is not None else 0
    )
    robot = VirtualRobot(settings, physics)

    def terminate(signum: int, frame: object) -> None:
        raise KeyboardInterrupt  # SIGTERM stops as cleanly as Ctrl-C

    signal.signal(signal.SIGTERM, terminate)
    print(f"motor board:  {robot.motor_port}")
    print(f"camera board: {robot.camera_port}")
    print(f"running {a.speed:g}x real time; Ctrl-C stops", flush=True)
    try:
        robot.serve_forever()
    except KeyboardInterrupt:
        pass
    print(f"stopped after {len(robot.commands)} commands and {robot.frames} frames")
    return 0


def cmd_plot_run(a: argparse.Namespace) -> int:
    from .exceptions import DataFileError
    from .hardware import plot_run

    out = Path(a.out) if a.out else Path(a.log).with_suffix(".png")
    try:
        print(f"wrote {plot_run(a.log, out)}")
    except DataFileError as e:
        print(f"tripedal plot-run: error: {e}", file=sys.stderr)
        return 2
    return 0


def cmd_follow(a: argparse.Namespace) -> int:
    from .control import Controller, follow_path
    from .paths import path_from_spec
    from .plant import Imperfections, SimulatedPlant
    from .turbulence import WindField

    path = path_from_spec(a.path)
    wind = None
    if a.wind_speed:
        wind = WindField(
            speed=a.wind_speed, direction_deg=a.wind_dir, gradient_per_m=a.wind_gradient, intensity=a.turbulence, direction_sd_deg=a.turbulence_dir
        )
    imperfections = Imperfections.none() if a.perfect else Imperfections(command_latency=a.latency)
    plant = SimulatedPlant(robot_from_args(a), wind, imperfections, a.seed, cycles_per_command=a.cycles_per_command, camera_rate=a.camera_rate)
    controller = Controller.basic() if a.controller == "basic" else Controller.pi(a.kp, a.ki)
    print(
        f"following {path.name} ({len(path)} targets) with the {a.controller} controller, seed {a.seed}"
        + (f", wind {a.wind_speed} m/s towards {a.wind_dir} deg" if wind else ", no wind")
    )
    result = follow_path(plant, path, controller, max_commands=a.max_commands, reach_radius=a.reach_radius)
    print(f"status {result.status}: {result.message}; {result.n_commands} commands")
    print(
        f"Delta = {result.delta_m:.3f} m over {len(result.samples)} camera samples at {a.camera_rate:g} Hz; "
        f"mean |e| = {1000 * result.mean_error_m:.2f} mm, max |e| = {1000 * result.max_error_m:.2f} mm; T_c = {result.completion_s:.2f} s"
    )
    if a.out:
        result.write_csv(a.out)
        print(f"wrote {a.out}")
    if a.plot:
        from .plotting import new_axes, save

        ax = new_axes()
        nominal = 100 * result.nominal()
        frames = 100 * result.position
        per_command = frames[:: max(1, int(round(a.camera_rate * plant.command_period)))]
        ax.plot(frames[:, 0], frames[:, 1], color="C3", lw=0.5, alpha=0.5, label="every camera frame")
        ax.plot(per_command[:, 0], per_command[:, 1], "o-", color="C3", ms=2.5, lw=1.5, label="once per command")
        ax.plot(nominal[:, 0], nominal[:, 1], "k--", lw=1.2, label="nominal path")
        ax.set_xlabel("x [cm]")
        ax.set_ylabel("y [cm]")
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize="small")
        ax.set_title(f"{path.name}, {a.controller}: Delta = {result.delta_m:.2f} m, {result.status}")
        save(ax, a.plot)
        print(f"wrote {a.plot}")
    return 0 if result.completed else 1


def cmd_reproduce(a: argparse.Namespace) -> int:
    from .experiments import ReproduceSettings, reproduce
    from .plant import Imperfections

    imperfections = Imperfections.none() if a.perfect else Imperfections(command_latency=a.latency)
    settings = ReproduceSettings(
        seeds=a.seeds,
        first_seed=a.first_seed,
        workers=a.workers,
        wind=a.wind,
        max_commands=a.max_commands,
        cycles_per_command=a.cycles_per_command,
        imperfections=imperfections,
    )
    print(f"running 2 controllers x 3 flows x {a.seeds} seeds on {a.workers} threads ...", flush=True)
    result = reproduce(settings)
    print(result.table())
    print(f"{len(result.runs)} runs in {result.elapsed_s:.1f} s")
    if a.json:
        result.write_json(a.json)
        print(f"wrote {a.json}")
    if a.figure:
        result.figure(a.figure)
        print(f"wrote {a.figure}")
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
    p.add_argument(
        "--method",
        choices=METHODS,
        default="auto",
        help="integrator: auto (rk45, switching to rodas5p when stiff), rk45 (the paper's ode45) or rodas5p (default auto)",
    )
    p.add_argument("--out", help="write the trajectory to this .csv or .npz file")
    p.add_argument("--plot", help="write a PNG of the path to this file")
    add_robot_arguments(p)
    p.set_defaults(func=cmd_simulate)

    p = sub.add_parser("gait-map", help="build the gait map M (theta vs alpha per mu, and M_avg) and print it")
    p.add_argument("--mu", type=parse_floats, default=[0.33, 0.59, 0.87], help="friction coefficients [-] (default 0.33,0.59,0.87)")
    p.add_argument(
        "--alphas", type=parse_alphas, default=parse_alphas("0:30:1"), help="alpha amplitudes [deg]: start:stop[:step] or a,b,c (default 0:30:1)"
    )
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

    p = sub.add_parser("run", help="drive the real robot (or the virtual one) along a path with the closed-loop controller")
    p.add_argument("--motor-port", required=True, help="motor board: device path or pyserial URL (e.g. /dev/ttyACM0)")
    p.add_argument("--camera-port", required=True, help="camera board: device path or pyserial URL (e.g. /dev/ttyACM1)")
    g = p.add_mutually_exclusive_group()
    g.add_argument(
        "--path",
        default="rectangle",
        help="path relative to the robot's start: rectangle[:W,H], sine[:L,A,WL], text:WORD or a .csv of x,y [m] (default rectangle, 8 x 5 cm)",
    )
    g.add_argument("--waypoints", type=parse_waypoints, help="targets 'x,y;x,y;...' [m] in the camera's flipped, scaled frame")
    p.add_argument(
        "--controller",
        choices=("pi", "basic"),
        default="pi",
        help="pi: the paper's PI (15 deg/cm, 1 deg/(cm s)); basic: position update only (default pi)",
    )
    p.add_argument("--map", help="gait map .npz to select gaits with, e.g. from tripedal calibrate (default: the shipped simulated map)")
    p.add_argument(
        "--map-tolerance-deg",
        type=float,
        default=10.0,
        help="how far a --map's directions at its first and last alpha may be from 0 and 60 deg [deg] (default 10)",
    )
    p.add_argument("--max-cycles", type=int, default=100, help="most closed-loop cycles, i.e. commands of 2 actuation cycles each (default 100)")
    p.add_argument("--reach-radius", type=float, default=0.015, help="a target is reached within this distance [m] (default 0.015)")
    p.add_argument(
        "--log", help="CSV log, one row per sample, command and event, flushed per row; never overwritten (default tripedal-run-DATE-TIME[-N].csv)"
    )
    p.add_argument("--overwrite", action="store_true", help="replace an existing --log file (it is replaced only once both ports are locked)")
    p.add_argument(
        "--live",
        action="store_true",
        help="show the run as it happens: a matplotlib window, or without a display LOG.live.png rewritten every second",
    )
    p.add_argument("-v", "--verbose", action="count", default=0, help="-v: driver events and warnings on stderr; -vv: also every line in and out")
    p.add_argument("--limit-deg", type=float, default=30.0, help="amplitudes are clamped to +-this [deg] (default 30)")
    p.add_argument("--boot-timeout", type=float, default=5.0, help="longest wait for each board's boot line after opening [s] (default 5)")
    p.add_argument("--frame-gap", type=float, default=0.05, help="silence that ends a camera frame [s] (default 0.05)")
    p.add_argument(
        "--speed", type=float, default=1.0, help="the boards run this many times faster than real time (only a virtual robot does; default 1)"
    )
    p.set_defaults(func=cmd_run)

    p = sub.add_parser("calibrate", help="measure the gait map on the robot itself (direction per alpha) and write it for run --map")
    p.add_argument("--motor-port", required=True, help="motor board: device path or pyserial URL")
    p.add_argument("--camera-port", required=True, help="camera board: device path or pyserial URL")
    p.add_argument(
        "--alphas", type=parse_alphas, default=parse_alphas("0:30:5"), help="alphas to measure [deg], start:stop:step or a list (default 0:30:5)"
    )
    p.add_argument("--commands-per-alpha", type=int, default=3, help="measurements per alpha, spread over the three limbs (default 3)")
    p.add_argument("--out", help="the measured map (.npz, default tripedal-map-DATE-TIME.npz); never overwritten without --overwrite")
    p.add_argument("--plot", help="PNG of the measured directions against the shipped map")
    p.add_argument("--log", help="CSV run log (default tripedal-run-DATE-TIME[-N].csv)")
    p.add_argument("--overwrite", action="store_true", help="replace existing --out, --plot and --log files")
    p.add_argument("--boot-timeout", type=float, default=5.0, help="longest wait for each board's boot line after opening [s] (default 5)")
    p.add_argument("--frame-gap", type=float, default=0.05, help="silence that ends a camera frame [s] (default 0.05)")
    p.add_argument("--speed", type=float, default=1.0, help="the boards run this many times faster than real time (virtual robot only; default 1)")
    p.add_argument("-v", "--verbose", action="count", default=0, help="-v: driver events and warnings on stderr; -vv: also every line in and out")
    p.set_defaults(func=cmd_calibrate)

    p = sub.add_parser("virtual-robot", help="emulate both boards on two pseudo-terminals, backed by the simulator, until Ctrl-C")
    p.add_argument("--speed", type=float, default=1.0, help="times faster than real time (default 1)")
    p.add_argument("--seed", type=int, help="seed of the pixel noise and the robot's imperfections (default random)")
    p.add_argument(
        "--start", type=triple, default=[0.30, 0.20, 0.0], help="initial pose x [m], y [m], xi [deg] in the camera frame (default 0.30,0.20,0)"
    )
    p.add_argument("--noise-px", type=float, default=0.5, help="marker pixel noise, standard deviation [px] (default 0.5)")
    p.add_argument("--missing-rate", type=float, default=0.02, help="chance a marker is missing from a frame (default 0.02)")
    p.add_argument("--extra-rate", type=float, default=0.02, help="chance a frame has 1-2 spurious blocks (default 0.02)")
    p.add_argument("--mu", type=float, default=Robot().mu, help="friction coefficient [-] (default %(default)s)")
    p.add_argument("--eps", type=float, default=1e-3, help="friction regularisation speed [m/s] (default 1e-3)")
    p.add_argument("--perfect", action="store_true", help="no servo, friction or centre-of-mass imperfections")
    p.add_argument(
        "--fault",
        type=parse_fault,
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="inject a fault (repeatable): motor_silent, camera_silent, ready_lost_at, reboot_at, vanish_at, vanish_port, "
        "duplicate_ready_at, duplicate_delay, echo, empty_rate, garbage_rate, jump_rate",
    )
    p.set_defaults(func=cmd_virtual_robot)

    p = sub.add_parser("plot-run", help="plot a run log: measured path against the targets, and the path error over time")
    p.add_argument("log", help="the CSV log of tripedal run")
    p.add_argument("--out", help="PNG to write (default: the log's name with .png)")
    p.set_defaults(func=cmd_plot_run)

    p = sub.add_parser("follow", help="follow a path once with the simulated robot and the basic or PI controller")
    p.add_argument(
        "--path", default="rectangle", help="rectangle[:W,H], sine[:L,A,WL], text:WORD (all [m]) or a CSV file of x,y [m] (default rectangle)"
    )
    p.add_argument("--controller", choices=("basic", "pi"), default="pi", help="basic position update or PI (default pi)")
    p.add_argument("--kp", type=float, default=15.0, help="proportional gain [deg/cm] (default 15)")
    p.add_argument("--ki", type=float, default=1.0, help="integral gain [deg/(cm s)] (default 1)")
    p.add_argument("--wind-speed", type=float, default=0.0, help="wind speed at the origin [m/s] (default 0)")
    p.add_argument("--wind-dir", type=float, default=0.0, help="direction the wind blows towards [deg from +x] (default 0)")
    p.add_argument("--wind-gradient", type=float, default=0.0, help="relative change of wind speed per metre downstream [1/m] (default 0)")
    p.add_argument("--turbulence", type=float, default=0.0, help="turbulence intensity, sd of speed / mean [-] (default 0)")
    p.add_argument("--turbulence-dir", type=float, default=0.0, help="sd of the wind direction [deg] (default 0)")
    p.add_argument("--seed", type=int, default=0, help="plant seed: imperfections, turbulence, camera noise (default 0)")
    p.add_argument("--perfect", action="store_true", help="switch every imperfection off")
    p.add_argument("--latency", type=int, default=0, help="command latency [periods] (default 0)")
    p.add_argument("--cycles-per-command", type=int, default=1, help="actuation cycles per command (default 1)")
    p.add_argument("--camera-rate", type=float, default=60.0, help="camera frame rate [Hz] (default 60)")
    p.add_argument("--max-commands", type=int, default=200, help="give up after this many commands (default 200)")
    p.add_argument("--reach-radius", type=float, default=0.015, help="target reach radius [m] (default 0.015)")
    p.add_argument("--out", help="write the per-command log to this CSV file")
    p.add_argument("--plot", help="write a PNG of the path to this file")
    add_robot_arguments(p)
    p.set_defaults(func=cmd_follow)

    p = sub.add_parser("reproduce", help="the paper's 2 x 3 path-following experiment: Table III and Fig. 5")
    p.add_argument("--seeds", type=int, default=10, help="number of plant seeds (default 10)")
    p.add_argument("--first-seed", type=int, default=0, help="first plant seed (default 0)")
    p.add_argument("--workers", type=int, default=2, help="threads running simulations (default 2)")
    p.add_argument(
        "--wind",
        choices=("measured", "uniform"),
        default="measured",
        help="measured: 6.4 -> 4.5 m/s gradient plus turbulence; uniform: the paper's 5.5 m/s (default measured)",
    )
    p.add_argument("--perfect", action="store_true", help="switch every plant imperfection off")
    p.add_argument("--latency", type=int, default=0, help="command latency [periods] (default 0)")
    p.add_argument("--cycles-per-command", type=int, default=1, help="actuation cycles per command (default 1)")
    p.add_argument("--max-commands", type=int, default=80, help="commands per run before it counts as failed (default 80)")
    p.add_argument("--figure", help="write Fig. 5 (2 x 3 panels) to this PNG")
    p.add_argument("--json", help="write the results to this JSON file")
    p.set_defaults(func=cmd_reproduce)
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
