"""The ``tripedal`` command line."""

from __future__ import annotations

import argparse
import logging
import os
import re
import subprocess
import sys
import typing
from collections.abc import Sequence
from pathlib import Path
from typing import Any, Callable, NoReturn, Optional

import numpy as np

from . import __version__
from . import _validation as check
from ._argtypes import (
    controller_name,
    controller_names,
    drag_area,
    finite_float,
    int_in,
    non_negative_float,
    non_negative_int,
    parse_alphas,
    parse_floats,
    positive_float,
    positive_floats,
    positive_int,
    robot_file,
    surface_spec,
    triple,
)
from ._files import replacing
from .exceptions import DataFileError, GaitMapBuildError, IntegrationError, InvalidParameterError, PlantError
from .model import METHODS, Gait, Robot, SolverOptions, Trajectory, Wind, simulate
from .plotting import FIGURE_SUFFIXES
from .surface import SPEC_HELP

__all__ = ["build_parser", "main"]

#: Help of every subcommand's ``--surface``.
SURFACE_HELP = "friction by position instead of --mu: " + SPEC_HELP

#: Python parameter name -> dest of the flag that sets it, where the two differ (for error messages).
_FLAG_FOR = {
    "amplitudes_deg": "amplitudes",
    "phases_deg": "phases",
    "friction_eps": "eps",
    "n_cycles": "cycles",
    "transient_cycles": "transient",
    "n_samples": "monte_carlo",
    "mus": "mu",
    "alphas_deg": "alphas",
    "kp_deg_per_cm": "kp",
    "ki_deg_per_cm": "ki",
    "command_latency": "latency",
    "gradient_per_m": "wind_gradient",
    "intensity": "turbulence",
    "direction_sd_deg": "turbulence_dir",
    "std": "mu_std",
    "camera_rate_hz": "camera_rate",
    "reach_radius_m": "reach_radius",
    "gap_s": "gap",
    "gait_map": "map",
    "speed": "animation_speed",
}

#: Most processes (gait-map) or threads (reproduce) ``--workers`` may ask for.
MAX_WORKERS = 256
#: Most periods ``--latency`` may delay each command by.
MAX_LATENCY = 1000
#: Most step attempts ``--max-steps`` may allow (the core counts them in 64 bits).
MAX_STEPS = 10**15


class _Parser(argparse.ArgumentParser):
    """argparse with two changes: a value that starts with a minus sign and a digit
    (``--amplitudes -30,30,0``, ``--start -.1,.2,0``) is always a value, never an option (no
    option of this command starts so), and a refused value is one line on stderr (the error,
    not the whole usage; ``--help`` shows that)."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        # argparse reads "-3" and "-.5" as numbers; this pattern (newer Pythons' own) makes "-30,30,0" one too
        self._negative_number_matcher = re.compile(r"^-\.?\d")

    def error(self, message: str) -> NoReturn:
        self.exit(2, _one_line(f"{self.prog}: error: {message}") + "\n")


#: Characters that would end or colour a terminal line: escaped in error messages, which embed
#: the user's values and must stay one line.
_LINE_BREAKING = re.compile("[\x00-\x08\x0a-\x1f\x7f\x85\u2028\u2029]")


def _one_line(text: str) -> str:
    """``text`` with line ends and other control characters escaped (``\\n``, ``\\x1b``)."""
    return _LINE_BREAKING.sub(lambda m: repr(m.group())[1:-1], text)


def _fail(text: str) -> None:
    """Says ``text`` on stderr as one line."""
    print(_one_line(text), file=sys.stderr, flush=True)


class _Outputs:
    """The output files of one command, each written through a temporary file beside it that
    replaces it once complete: a write that fails (a full disk) leaves any earlier file of that
    name intact and nothing partial behind, is reported as one line naming the file, and the
    command goes on with its other outputs and exits 1."""

    def __init__(self, command: str) -> None:
        self.command = command
        self.failed: list[str] = []

    def write(self, option: str, path: Path, write: Callable[[Path], object]) -> bool:
        """``write(tmp)`` writes the file of ``option`` to ``tmp``; a string it returns is said
        after "wrote PATH". Returns whether the file was written."""
        try:
            with replacing(path) as tmp:
                detail = write(tmp)
        except (OSError, subprocess.CalledProcessError) as e:
            reason = e.problem if isinstance(e, DataFileError) else (getattr(e, "strerror", None) or str(e))
            problem = reason if reason.startswith("cannot be written") else f"cannot be written ({reason})"
            _fail(f"tripedal {self.command}: error: {option} {path}: {problem}")
            self.failed.append(option)
            return False
        print(f"wrote {path}{': ' + detail if isinstance(detail, str) else ''}", flush=True)
        return True

    def exit_code(self, code: int) -> int:
        """``code``, or 1 if an output could not be written."""
        return 1 if self.failed and code == 0 else code


#: Robot options of the command line: dest -> Robot field.
_ROBOT_OPTIONS = {
    "mass": "mass",
    "inertia": "inertia",
    "hinge_radius": "hinge_radius",
    "limb_length": "limb_length",
    "mu": "mu",
    "eps": "friction_eps",
}


def add_robot_file_argument(p: Any, use: str = "the robot options given override its values") -> None:
    """``--robot FILE``: a robot of one's own, read when the options are parsed."""
    p.add_argument(
        "--robot",
        type=robot_file,
        metavar="FILE",
        help=f"the robot's parameters from this JSON file (Robot.save_json; keys left out are the paper's); {use} (default: the paper's robot)",
    )


def add_robot_arguments(p: argparse.ArgumentParser) -> None:
    """Robot parameters as flags (SI): ``--robot FILE`` and each parameter, which overrides the
    file's value when given (default the paper's robot)."""
    d = Robot()
    g = p.add_argument_group("robot (SI units; defaults are the paper's robot, or --robot's)")
    add_robot_file_argument(g)
    g.add_argument("--mass", type=positive_float, help=f"total mass [kg] (default {d.mass})")
    g.add_argument("--inertia", type=positive_float, help=f"rotational inertia [kg m^2] (default {d.inertia})")
    g.add_argument("--hinge-radius", type=positive_float, help=f"hinge radius R [m] (default {d.hinge_radius})")
    g.add_argument("--limb-length", type=positive_float, help=f"limb length l [m] (default {d.limb_length})")
    g.add_argument("--mu", type=positive_float, help=f"friction coefficient [-] (default {d.mu})")
    g.add_argument("--eps", type=positive_float, help=f"friction regularisation speed [m/s] (default {d.friction_eps})")


def add_solver_arguments(p: argparse.ArgumentParser) -> None:
    """The integrator's flags, defaulting to :class:`~tripedal.SolverOptions`' defaults; every
    subcommand that simulates takes them."""
    d = SolverOptions()
    g = p.add_argument_group("integrator (defaults are tripedal.SolverOptions')")
    g.add_argument(
        "--method",
        type=str.lower,
        choices=METHODS,
        default=d.method,
        help="auto (bdf when the friction law is stiff, else rk45 switching to bdf when stiff), rk45 (the paper's ode45), "
        "rodas5p or bdf (default %(default)s)",
    )
    g.add_argument("--rtol", type=positive_float, default=d.rtol, help="relative tolerance [-] (default %(default)s)")
    g.add_argument("--atol", type=positive_float, default=d.atol, help="absolute tolerance [state units] (default %(default)s)")
    g.add_argument(
        "--max-steps",
        type=int_in(1, MAX_STEPS),
        default=d.max_steps,
        help=f"most step attempts per run, at most {MAX_STEPS:.0e} (default {d.max_steps})",
    )


def options_from_args(a: argparse.Namespace) -> SolverOptions:
    """The :class:`~tripedal.SolverOptions` of the integrator's flags."""
    return SolverOptions(method=a.method, rtol=a.rtol, atol=a.atol, max_steps=a.max_steps)


def _output(a: argparse.Namespace, dest: str, suffixes: Optional[Sequence[str]]) -> Optional[Path]:
    """The output file of flag ``dest``, checked before any work starts (None if not given)."""
    value = getattr(a, dest, None)
    if value is None:
        return None
    return check.output_path("--" + dest.replace("_", "-"), value, suffixes)


def _animation(a: argparse.Namespace) -> Optional[Path]:
    """The ``--animate`` file (.gif, or .mp4 with ffmpeg), checked before any work starts."""
    if getattr(a, "animate", None) is None:
        return None
    from .drawing import check_animation_path

    try:
        return check_animation_path(a.animate)
    except InvalidParameterError as e:
        raise InvalidParameterError(str(e).replace("path = ", "--animate = ", 1), "--animate", e.value, e.allowed) from None
    except RuntimeError as e:
        raise InvalidParameterError(f"--animate {a.animate}: {e}", "--animate", str(a.animate), "a .gif, or an .mp4 with ffmpeg installed") from None


def add_animation_arguments(p: argparse.ArgumentParser, speed: float) -> None:
    """``--animate FILE`` and its frame rate and speed."""
    p.add_argument("--animate", metavar="FILE", help="write an animation of the robot to this .gif (or .mp4, with ffmpeg)")
    p.add_argument("--fps", type=positive_int, default=20, help="animation frames per second (default 20)")
    p.add_argument("--animation-speed", type=positive_float, default=speed, help=f"animation time over real time (default {speed:g})")


def robot_from_args(a: argparse.Namespace, options: Sequence[str] = tuple(_ROBOT_OPTIONS)) -> Robot:
    """The robot of ``--robot FILE`` (default the paper's) with each robot option of ``options``
    (dests) that was given in its place."""
    base: Robot = getattr(a, "robot", None) or Robot()
    changes = {_ROBOT_OPTIONS[dest]: getattr(a, dest) for dest in options if getattr(a, dest, None) is not None}
    return base.replace(**changes) if changes else base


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


def write_trajectory(traj: Trajectory, path: Path) -> None:
    """Writes a trajectory as .csv (one row per time) or .npz (:meth:`Trajectory.save`, which
    :meth:`Trajectory.load` reads back with its robot and gait); a file that cannot be written
    raises DataFileError."""
    path = check.output_path("--out", path, (".csv", ".npz"))
    if path.suffix.lower() == ".npz":
        traj.save(path)
        return
    try:
        header = "t_s,x_m,y_m,vx_m_s,vy_m_s,xi_rad,omega_rad_s,N1_N,N2_N,N3_N," + ",".join(f"r{i}{c}_m" for i in (1, 2, 3) for c in "xy")
        table = np.column_stack([traj.t, traj.state, traj.normal_forces, traj.contacts.reshape(len(traj.t), 6)])
        np.savetxt(path, table, delimiter=",", header=header, comments="", fmt="%.10g")
    except OSError as e:
        raise DataFileError(path, f"cannot be written ({e.strerror or e})") from None


def cmd_simulate(a: argparse.Namespace) -> int:
    out, plot, animation = _output(a, "out", (".csv", ".npz")), _output(a, "plot", FIGURE_SUFFIXES), _animation(a)
    robot = robot_from_args(a)
    gait = Gait(amplitudes_deg=a.amplitudes, frequency=a.frequency, phases_deg=a.phases)
    wind = Wind(speed=a.wind_speed, direction_deg=a.wind_dir) if a.wind_speed else None
    options = options_from_args(a)
    t_end = a.cycles * gait.period
    check.size_budget("--cycles x --samples-per-cycle", a.cycles * a.samples_per_cycle * 16, what="output values (16 per sample)")
    t_eval = np.linspace(0.0, t_end, a.cycles * a.samples_per_cycle + 1)
    traj = simulate(robot, gait, t_end, t_eval=t_eval, wind=wind, options=options)
    print(
        f"gait a = {list(gait.amplitudes_deg)} deg, phases = {list(gait.phases_deg)} deg, f = {gait.frequency} Hz, "
        f"mu = {robot.mu}, eps = {robot.friction_eps} m/s"
    )
    print(f"method {options.method}, status {traj.status}: {traj.message}")
    print(f"nfev = {traj.nfev}, njev = {traj.njev}, nlu = {traj.nlu}, steps = {traj.naccept} accepted + {traj.nreject} rejected")
    print(f"{'cycle':>5} {'step [cm]':>10} {'direction [deg]':>16} {'turn [deg]':>11}")
    for k, step, direction, turn in cycle_table(traj, gait.period, a.cycles):
        print(f"{k:>5d} {100 * step:>10.4f} {direction:>16.3f} {turn:>11.3f}")
    x, y, _, _, xi, _ = traj.state[-1]
    print(f"final pose: x = {100 * x:.4f} cm, y = {100 * y:.4f} cm, xi = {np.degrees(xi):.3f} deg at t = {traj.t[-1]:.3f} s", flush=True)
    outputs = _Outputs(a.command)
    if out is not None:
        outputs.write("--out", out, lambda p: write_trajectory(traj, p))
    if plot is not None:
        from .plotting import plot_path, save

        ax = plot_path(traj)
        ax.set_title(f"a = {tuple(gait.amplitudes_deg)} deg, {a.cycles} cycles")
        outputs.write("--plot", plot, lambda p: save(ax, p))
    if animation is not None and len(traj.t):
        title = f"a = ({', '.join(f'{v:g}' for v in gait.amplitudes_deg)}) deg, {gait.frequency:g} Hz"

        def write_animation(p: Path) -> str:
            stats = traj.animate(p, robot, gait, wind, fps=a.fps, speed=a.animation_speed, title=title)
            return f"{stats.frames} frames in {stats.seconds:.1f} s"

        outputs.write("--animate", animation, write_animation)
    if not traj.success:
        _fail(f"tripedal simulate: the run failed at t = {traj.t_final:g} s (status {traj.status}: {traj.message})")
        return 1
    return outputs.exit_code(0)


def cmd_gait_map(a: argparse.Namespace) -> int:
    from contextlib import ExitStack

    from .gait_map import MonteCarloGaitMap, Normal, Uncertainty, build_gait_map, build_monte_carlo_map, process_pool

    out, plot = _output(a, "out", (".npz",)), _output(a, "plot", FIGURE_SUFFIXES)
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
    outputs = _Outputs(a.command)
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
        sys.stdout.flush()
        if out is not None:
            for m, file in zip(maps, per_mu if len(maps) > 1 else [out]):
                outputs.write("--out", file, m.save)
        if plot is not None:
            from .plotting import new_axes, save

            ax = new_axes(figsize=(5.5, 4.5))
            for i, m in enumerate(maps):
                m.plot(ax, color=f"C{i}", label=f"μ {a.mu[i]:g} ± {a.mu_std:g}")
            outputs.write("--plot", plot, lambda p: save(ax, p))
        return outputs.exit_code(0)
    print(f"gait map [alpha, 30, -30] deg, {a.cycles} cycles ({a.transient} transient), rtol {a.rtol}, atol {a.atol}, eps {robot.friction_eps} m/s")
    print(f"{'alpha [deg]':>11}" + "".join(f" {'theta mu=' + format(m, 'g'):>14}" for m in gm.mus) + f" {'M_avg [deg]':>12}")
    for j, alpha in enumerate(gm.alphas_deg):
        print(f"{alpha:>11.2f}" + "".join(f" {gm.theta_deg[i, j]:>14.3f}" for i in range(len(gm.mus))) + f" {gm.theta_avg_deg[j]:>12.3f}")
    print(f"{int(gm.nfev.sum())} right-hand sides over {gm.nfev.size} runs", flush=True)
    if out is not None:
        outputs.write("--out", out, gm.save)
    if plot is not None:
        from .plotting import save

        outputs.write("--plot", plot, lambda p: save(gm.plot(), p))
    return outputs.exit_code(0)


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
_RUN_SETTINGS = {
    "limit_deg": "--limit-deg",
    "boot_timeout": "--boot-timeout",
    "frame_gap": "--frame-gap",
    "speed": "--speed",
    "ready_tolerance": "--ready-tolerance",
}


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


def _check_pi_only(a: argparse.Namespace) -> None:
    for flag in ("--adaptive-friction", "--escape-stalls"):
        if getattr(a, flag[2:].replace("-", "_")) and a.controller != "pi":
            raise InvalidParameterError.of(flag, True, "only with --controller pi")


def add_plant_options(p: argparse.ArgumentParser) -> None:
    """``--continuous`` and ``--gap`` of the simulated plant."""
    from .command import HOST_GAP_S

    p.add_argument(
        "--continuous",
        action="store_true",
        help="run the commands back to back (the former plant) instead of stopping between them as the firmware does",
    )
    p.add_argument(
        "--gap",
        type=non_negative_float,
        default=None,  # given or not: follow refuses a gap with --continuous
        help=f"the stopping plant's gap after each command's cycles, limbs still [s] (default {HOST_GAP_S:g}, the hardware host's)",
    )


def add_pi_options(p: argparse.ArgumentParser) -> None:
    """``--adaptive-friction`` and ``--escape-stalls`` of the PI controller."""
    p.add_argument(
        "--adaptive-friction",
        action="store_true",
        help="pi only: select gaits through the map at the friction estimated from the last 3 commands' directions and steps instead of M_avg",
    )
    p.add_argument(
        "--escape-stalls",
        action="store_true",
        help="pi only: after 3 commands with under 4 mm of progress each, 3 commands of the translation gait nearest the target",
    )


#: ``--map`` keywords of ``run`` and ``follow``: the shipped maps.
MAP_KEYWORDS = ("command", "steady")


def _named_map(a: argparse.Namespace, cycles: int) -> Any:
    """The map ``--map`` names (``command``: the shipped command map of ``cycles`` cycles per
    command; ``steady``: the shipped steady map; else a .npz file), or None after saying why a
    file could not be read. A map file made for other commands than those that run (``cycles``
    per command) is used, with a note on stderr."""
    from .gait_map import GaitMap, default_command_map, default_gait_map

    if a.map == "steady":
        return default_gait_map()
    if a.map == "command":
        return default_command_map(cycles)
    try:
        gait_map = GaitMap.load(a.map)
    except DataFileError as e:
        _fail(f"tripedal {a.command}: error: --map {e}")
        return None
    spec = gait_map.command
    if spec is None or spec.cycles != cycles:
        made = "a steady map" if spec is None else f"a map of {spec.cycles}-cycle commands"
        _fail(f"tripedal {a.command}: note: --map {a.map} is {made}; the commands here run {cycles} cycles each")
    return gait_map


def cmd_run(a: argparse.Namespace) -> int:
    import math

    from .control import Controller, map_selector
    from .hardware import HardwareSettings, RunLog
    from .paths import polyline

    # every argument is checked before a port is opened: opening resets both boards
    if a.max_commands < 1:
        raise InvalidParameterError.of("--max-commands", a.max_commands, "an integer >= 1")
    if not (math.isfinite(a.reach_radius) and a.reach_radius > 0):
        raise InvalidParameterError.of("--reach-radius", a.reach_radius, "a finite number > 0 [m]")
    try:
        settings = HardwareSettings(
            limit_deg=a.limit_deg, boot_timeout=a.boot_timeout, frame_gap=a.frame_gap, speed=a.speed, ready_tolerance=a.ready_tolerance
        )
    except InvalidParameterError as e:
        option = _RUN_SETTINGS.get(e.name.split(".")[-1], e.name)
        raise InvalidParameterError.of(option, a.__dict__.get(option[2:].replace("-", "_"), e.value), e.allowed) from None
    if not (math.isfinite(a.map_tolerance_deg) and 0 < a.map_tolerance_deg < 60):
        raise InvalidParameterError.of("--map-tolerance-deg", a.map_tolerance_deg, "a finite number in (0, 60) [deg]")
    _check_pi_only(a)
    if a.robot is not None and a.controller != "mpc":
        raise InvalidParameterError.of(
            "--robot", "a robot file", "only with --controller mpc, whose model it is (pi and basic select gaits through --map)"
        )
    gait_map = _named_map(a, settings.cycles_per_command)
    if gait_map is None:
        return 2
    # a measured map never passes exactly through 0 and 60 deg: directions beyond its ends
    # saturate at its first and last alpha
    select = map_selector(gait_map, tolerance_deg=a.map_tolerance_deg)
    controller: Controller
    if a.controller == "mpc":
        controller = Controller.mpc(select=select, robot=a.robot or Robot())
    elif a.controller == "basic":
        controller = Controller.basic(select=select)
    elif a.adaptive_friction:
        controller = Controller.pi(adaptive_friction=True, gait_map=gait_map, escape_stalls=a.escape_stalls)
    else:
        controller = Controller.pi(select=select, escape_stalls=a.escape_stalls)
    controller.check_directions()
    absolute = polyline(a.waypoints, name="waypoints") if a.waypoints else None
    relative = None if absolute is not None else _path_of(a.path)
    try:
        # taken and locked now, before any port is opened; its header is written once both ports are locked
        log = RunLog(a.log, overwrite=a.overwrite, defer=True)
    except DataFileError as e:
        _fail(f"tripedal run: error: --log {e}")
        return 2
    handler = _run_logging(a.verbose)
    try:
        rc = _drive(a, settings, controller, absolute, relative, log)
    finally:
        whole = _close_log("run", log)
        if handler is not None:
            logging.getLogger("tripedal").removeHandler(handler)
    return rc if whole else rc or 1


def _close_log(command: str, log: Any) -> bool:
    """Closes the run log of ``tripedal COMMAND``; False (after saying where the log is) if it
    could not be kept whole at its path and was saved elsewhere, or lost."""
    log.close()
    if log.write_error is None:
        return True
    print(f"tripedal {command}: {log.write_error}", file=sys.stderr)
    return False


def _open_plant(command: str, a: argparse.Namespace, settings: Any, log: Any) -> Any:
    """Opens (and so resets) both boards for ``tripedal COMMAND``: the HardwarePlant, or the exit
    code after saying why it could not (1 a fault, 130 Ctrl-C while the boards booted)."""
    from .exceptions import DataFileError
    from .hardware import HardwareError, HardwarePlant

    try:
        plant = HardwarePlant(a.motor_port, a.camera_port, settings, log=log, on_event=lambda m: print(m, flush=True))
    except (HardwareError, DataFileError) as e:
        _fail(f"tripedal {command}: {e}")
        return 1
    except KeyboardInterrupt:
        _fail(f"tripedal {command}: interrupted while the boards booted; ports closed")
        return 130
    print(f"logging every sample and command to {log.path}", flush=True)
    return plant


def _drive(a: argparse.Namespace, settings: Any, controller: Any, absolute: Any, relative: Any, log: Any) -> int:
    """The part of ``tripedal run`` that holds the ports."""
    from .control import CommandRecord, follow_path
    from .hardware import HardwareError
    from .hardware.live import LiveView
    from .plant import CameraSample

    plant = _open_plant("run", a, settings, log)
    if isinstance(plant, int):
        return plant
    live: Optional[LiveView] = None
    try:
        try:
            start = plant.observe()
        except HardwareError as e:
            log.write("event", t_s=plant.now(), message=f"error: {e}")
            _fail(f"tripedal run: {e}")
            return 1
        except KeyboardInterrupt:
            log.write("event", t_s=plant.now(), message="interrupted by the user before the first command")
            _fail("tripedal run: interrupted before the first command; ports closed")
            return 130
        path = absolute if absolute is not None else relative.translated((start.x, start.y))
        print(
            f"start at x = {start.x:.4f} m, y = {start.y:.4f} m, xi = {np.degrees(start.xi):.1f} deg; {path.name}: {len(path.targets)} targets",
            flush=True,
        )
        log.write_targets(path.targets)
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
            log.write_control(c)
            distance = float(np.hypot(c.target[0] - c.x, c.target[1] - c.y))
            print(
                f"command {c.index + 1:>3}: t = {c.t:6.1f} s, target {c.target_index + 1} at {100 * distance:5.1f} cm, "
                f"e = {100 * s.error_m:+5.2f} cm, a = ({', '.join(f'{v:+.0f}' for v in s.amplitudes_deg)}) deg",
                flush=True,
            )

        try:
            result = follow_path(
                plant, path, controller, max_commands=a.max_commands, reach_radius=a.reach_radius, on_command=on_command, on_sample=on_sample
            )
        except KeyboardInterrupt:  # before the loop's first sample
            log.write("event", t_s=plant.now(), message="interrupted by the user before the first command")
            _fail("tripedal run: interrupted before the first command; ports closed")
            return 130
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
    summary = (
        f"{result.status}: {result.message}; {result.n_commands} commands, {len(result.samples)} samples, "
        f"{plant.stats.rejected} of {plant.stats.frames} frames rejected, mean path error {100 * result.mean_error_m:.2f} cm; log {log.path}"
    )
    if result.completed:
        print(summary)
        return 0
    _fail(summary)
    return 130 if result.status == "interrupted" else 1


def cmd_calibrate(a: argparse.Namespace) -> int:
    import math
    import os
    import time

    from .exceptions import DataFileError, PlantError
    from .hardware import HardwareSettings, RunLog
    from .hardware.calibrate import CalibrationSettings, calibrate, plot_calibration
    from .hardware.rescue import check_output
    from .plotting import figure_path

    # every argument is checked before a port is opened: opening resets both boards
    try:
        settings = HardwareSettings(boot_timeout=a.boot_timeout, frame_gap=a.frame_gap, speed=a.speed, ready_tolerance=a.ready_tolerance)
    except InvalidParameterError as e:
        option = _RUN_SETTINGS.get(e.name.split(".")[-1], e.name)
        raise InvalidParameterError.of(option, a.__dict__.get(option[2:].replace("-", "_"), e.value), e.allowed) from None
    if not a.alphas or not all(math.isfinite(v) and 0 <= v <= settings.limit_deg for v in a.alphas):
        raise InvalidParameterError.of("--alphas", a.alphas, f"angles in [0, {settings.limit_deg:g}] deg")
    try:
        cal_settings = CalibrationSettings(alphas_deg=tuple(a.alphas), commands_per_alpha=a.commands_per_alpha)
    except InvalidParameterError as e:
        raise InvalidParameterError.of("--" + e.name.replace("_deg", "").replace("_", "-"), e.value, e.allowed) from None
    # every output is checked (and the log taken) before a port is opened: a calibration that
    # cannot write its results is refused before the boards are reset, not after it ran
    out = Path(a.out) if a.out else Path(time.strftime("tripedal-map-%Y%m%d-%H%M%S.npz"))
    outputs = [("--out", out, "gait map")] + ([("--plot", Path(a.plot), "figure")] if a.plot else [])
    named = [(option, path) for option, path, _ in outputs] + ([("--log", Path(a.log))] if a.log else [])
    for i, (option, path) in enumerate(named):
        for other, other_path in named[:i]:
            if os.path.abspath(path) == os.path.abspath(other_path):
                _fail(f"tripedal calibrate: error: {other} and {option} both name {path}: give each its own file")
                return 2
    for option, path, what in outputs:
        try:
            if option == "--out":
                check.output_path("--out", path, (".npz",))
            else:
                figure_path("--plot", path)
            check_output(path, a.overwrite, what)
        except DataFileError as e:
            _fail(f"tripedal calibrate: error: {option} {e}")
            return 2
    try:
        log = RunLog(a.log, overwrite=a.overwrite, defer=True)  # refuses a FIFO, a device, a log another run holds
    except DataFileError as e:
        _fail(f"tripedal calibrate: error: --log {e}")
        return 2
    handler = _run_logging(a.verbose)
    try:
        plant = _open_plant("calibrate", a, settings, log)
        if isinstance(plant, int):
            return plant
        try:
            cal = calibrate(plant, cal_settings, on_event=lambda m: print(m, flush=True), robot=a.robot)
            log.write("event", t_s=plant.now(), message=f"calibration {cal.message}; {cal.commands} commands in {cal.duration_s:.1f} s")
        except PlantError as e:  # a fault before the first measurement
            log.write("event", t_s=plant.now(), message=f"error: {e}")
            _fail(f"tripedal calibrate: {e}")
            return 1
        finally:
            plant.close()
    finally:
        whole = _close_log("calibrate", log)
        if handler is not None:
            logging.getLogger("tripedal").removeHandler(handler)
    if cal.gait_map is None:
        _fail(f"tripedal calibrate: {cal.message}; {cal.commands} commands; no map written")
        return 130 if cal.message.endswith("interrupted by the user") else 1
    print(f"{'alpha [deg]':>11} {'theta [deg]':>11} {'spread':>7} {'step [cm]':>9}")
    for i, alpha in enumerate(cal.alphas_deg):
        print(f"{alpha:11.1f} {cal.gait_map.theta_avg_deg[i]:11.2f} {cal.spread_deg[i]:7.2f} {100 * np.nanmean(cal.step_m[i]):9.2f}")
    if cal.friction is not None:
        f = cal.friction
        bound = " (at the edge of the simulated mus)" if f.at_bound else ""
        print(f"mu = {f.mu:.3f} +- {f.mu_std:.3f} against simulated maps{bound}; residual {f.residual_rms_deg:.2f} deg")
    gait_map = cal.gait_map
    written = [
        _write_measured("--out", out, gait_map.save, f"({cal.commands} commands, {cal.duration_s:.0f} s)"),
        *([_write_measured("--plot", Path(a.plot), lambda p: plot_calibration(cal, str(p)), "")] if a.plot else []),
    ]
    return 0 if whole and all(written) else 1


def _write_measured(option: str, path: Path, write: Callable[[Path], object], note: str) -> bool:
    """Writes one output of ``tripedal calibrate`` with ``write(path)``; if that fails this late
    (disk full, folder removed meanwhile), saves it under a new name elsewhere and says where.
    True if it was written to ``path``."""
    from .hardware.rescue import save_elsewhere

    try:
        write(path)
    except OSError as e:  # DataFileError included
        saved, errors = save_elsewhere(write, path)
        where = f"saved as {saved} instead" if saved is not None else f"could not be saved anywhere ({'; '.join(errors)})"
        print(f"tripedal calibrate: {option} {e}; {where}", file=sys.stderr)
        return False
    print(f"wrote {path}{' ' + note if note else ''}")
    return True


def parse_fault(text: str) -> tuple[str, str]:
    name, sep, value = text.partition("=")
    if not sep:
        raise argparse.ArgumentTypeError(f"{text!r}: allowed is NAME=VALUE, e.g. reboot_at=3")
    return name.strip(), value.strip()


def _fault_type(annotation: Any) -> type:
    """The value type of a fault field's resolved annotation (``Optional[int]`` is ``int``)."""
    args = [t for t in typing.get_args(annotation) if t is not type(None)]
    kind = args[0] if typing.get_origin(annotation) is typing.Union and len(args) == 1 else annotation
    if kind not in (bool, int, float, str):
        raise TypeError(f"fault fields must be bool, int, float or str, not {annotation!r}")
    return kind  # type: ignore[no-any-return]


def fault_values(faults_class: type, pairs: Sequence[tuple[str, str]]) -> dict[str, Any]:
    """``--fault NAME=VALUE`` pairs converted by the resolved types of ``faults_class``' fields
    (bool: 1/true/yes or 0/false/no; int; float; str); an unknown name or a bad value raises
    InvalidParameterError naming ``--fault``."""
    kinds = {name: _fault_type(t) for name, t in typing.get_type_hints(faults_class).items()}
    out: dict[str, Any] = {}
    for name, value in pairs:
        if name not in kinds:
            names = ", ".join(kinds)
            raise InvalidParameterError(
                f"--fault {name}: allowed names are {names}", "--fault", f"{name}={value}", f"NAME=VALUE, NAME one of {names}"
            )
        kind = kinds[name]
        try:
            if kind is bool:
                if value.lower() not in ("1", "true", "yes", "0", "false", "no"):
                    raise ValueError(value)
                out[name] = value.lower() in ("1", "true", "yes")
            else:
                out[name] = kind(value)
        except ValueError:
            raise InvalidParameterError.of("--fault", f"{name}={value}", f"a {kind.__name__} value for {name}") from None
    return out


def cmd_virtual_robot(a: argparse.Namespace) -> int:
    import signal

    from .plant import Imperfections
    from .virtual_robot import SimulatorPhysics, VirtualFaults, VirtualRobot, VirtualRobotSettings

    faults = fault_values(VirtualFaults, a.fault)
    try:
        virtual_faults = VirtualFaults(**faults)
    except InvalidParameterError as e:
        given = ", ".join(f"{k}={v}" for k, v in a.fault)
        raise InvalidParameterError(f"--fault {given}: {e}", "--fault", given, e.allowed) from None
    x, y, xi_deg = a.start
    settings = VirtualRobotSettings(
        speed=a.speed,
        start=(x, y, np.radians(xi_deg)),
        noise_px=a.noise_px,
        missing_rate=a.missing_rate,
        extra_rate=a.extra_rate,
        seed=a.seed,
        faults=virtual_faults,
    )
    physics = SimulatorPhysics(
        robot_from_args(a, ("mu", "eps")),
        imperfections=Imperfections.none() if a.perfect else None,
        seed=a.seed if a.seed is not None else 0,
        surface=a.surface,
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
    from .hardware import plot_run, read_run_log

    animation = _animation(a)
    # LOG.png beside the log (run.csv -> run.csv.png): never the run.png that follow --plot writes
    out = check.output_path("--out", Path(a.out) if a.out else Path(a.log).with_name(Path(a.log).name + ".png"), FIGURE_SUFFIXES)
    run = read_run_log(a.log)  # a bad log is refused before anything is written
    if len(run.samples) == 0:
        raise DataFileError(a.log, "has no camera samples to plot")
    outputs = _Outputs(a.command)
    outputs.write("--out", out, lambda p: plot_run(a.log, p))
    if animation is not None:
        from .drawing import animate_poses

        nominal = np.vstack([run.samples[:1, 1:3], run.targets]) if len(run.targets) else None

        def write_animation(p: Path) -> str:
            stats = animate_poses(
                run.samples,
                run.commands,
                p,
                targets=run.targets if len(run.targets) else None,
                nominal=nominal,
                fps=a.fps,
                speed=a.animation_speed,
                title=f"{Path(a.log).name}: {len(run.commands)} commands",
            )
            return f"{stats.frames} frames in {stats.seconds:.1f} s"

        outputs.write("--animate", animation, write_animation)
    return outputs.exit_code(0)


def _path_of(spec: str) -> Any:
    """The path of ``--path``; a bad spec is blamed on ``--path`` (a file's problem names the file)."""
    from .paths import path_from_spec

    try:
        return path_from_spec(spec)
    except InvalidParameterError as e:
        raise InvalidParameterError(f"--path {spec}: {e}", "--path", spec, e.allowed) from None


def cmd_follow(a: argparse.Namespace) -> int:
    from .command import CommandSpec
    from .control import Controller, follow_path, map_selector
    from .gait_map import COMMAND_MAP_FILES, build_gait_map
    from .plant import Imperfections, SimulatedPlant
    from .turbulence import WindField

    out, plot, animation = _output(a, "out", (".csv",)), _output(a, "plot", FIGURE_SUFFIXES), _animation(a)
    path = _path_of(a.path)
    wind = None
    if a.wind_speed:
        wind = WindField(
            speed=a.wind_speed,
            direction_deg=a.wind_dir,
            gradient_per_m=a.wind_gradient,
            intensity=a.turbulence,
            direction_sd_deg=a.turbulence_dir,
            drag_area_m2=a.drag_area,
        )
    imperfections = Imperfections.none() if a.perfect else Imperfections(command_latency=a.latency)
    robot = robot_from_args(a)
    if a.continuous and a.gap:
        raise InvalidParameterError.of("--gap", a.gap, "0 or left out with --continuous (its commands run back to back)")
    plant = SimulatedPlant(
        robot,
        wind,
        imperfections,
        a.seed,
        cycles_per_command=a.cycles_per_command,
        camera_rate=a.camera_rate,
        options=options_from_args(a),
        surface=a.surface,
        continuous=a.continuous,
        gap_s=a.gap,  # None: the plant's default, HOST_GAP_S (0 with continuous)
    )
    controller: Controller
    _check_pi_only(a)
    if a.mpc_knows_surface and (a.controller != "mpc" or a.surface is None):
        raise InvalidParameterError.of("--mpc-knows-surface", True, "only with --controller mpc and a --surface")
    if a.map == "command" and a.cycles_per_command not in COMMAND_MAP_FILES:
        gait_map = build_gait_map(per_command=CommandSpec(a.cycles_per_command, plant.gap_s), progress=False)
    else:
        gait_map = _named_map(a, a.cycles_per_command)
        if gait_map is None:
            return 2
    select = map_selector(gait_map, tolerance_deg=10.0)
    if a.controller == "mpc":
        known = a.surface if a.mpc_knows_surface else None
        controller = Controller.mpc(select, time_weight=a.time_weight, robot=robot, surface=known, gap_s=plant.gap_s)
    elif a.controller == "basic":
        controller = Controller.basic(select)
    elif a.adaptive_friction:
        controller = Controller.pi(a.kp, a.ki, adaptive_friction=True, gait_map=gait_map, escape_stalls=a.escape_stalls)
    else:
        controller = Controller.pi(a.kp, a.ki, select=select, escape_stalls=a.escape_stalls)
    print(
        f"following {path.name} ({len(path)} targets) with the {a.controller} controller, seed {a.seed}, "
        + (f"{a.map} map, " if a.map in MAP_KEYWORDS else "")
        + ("continuous plant" if a.continuous else f"stop-start plant ({1000 * plant.gap_s:g} ms gap)")
        + (f", wind {a.wind_speed} m/s towards {a.wind_dir} deg" if wind else ", no wind")
        + (f", on a {a.surface.kind} surface" if a.surface is not None else "")
        + (", adaptive friction" if a.adaptive_friction else "")
        + (", stall escape" if a.escape_stalls else "")
        + (", predicting on the surface" if a.mpc_knows_surface else ""),
        flush=True,
    )
    result = follow_path(plant, path, controller, max_commands=a.max_commands, reach_radius=a.reach_radius)
    print(f"status {result.status}: {result.message}; {result.n_commands} commands")
    print(
        f"Delta = {result.delta_m:.3f} m over {len(result.samples)} camera samples at {a.camera_rate:g} Hz; "
        f"mean |e| = {1000 * result.mean_error_m:.2f} mm, max |e| = {1000 * result.max_error_m:.2f} mm; T_c = {result.completion_s:.2f} s",
        flush=True,
    )
    outputs = _Outputs(a.command)
    if out is not None:
        outputs.write("--out", out, result.write_csv)  # kept also when interrupted: it is what was measured
    if result.status == "interrupted":
        _fail("tripedal follow: interrupted")
        return 130
    if plot is not None:
        title = f"{path.name}, {a.controller}: Δ = {result.delta_m:.2f} m, {result.status}"
        outputs.write("--plot", plot, lambda p: result.plot(path=p, wind=wind, title=title))
    if animation is not None:
        from .drawing import animate_follow

        def write_animation(p: Path) -> str:
            stats = animate_follow(result, p, wind=wind, fps=a.fps, speed=a.animation_speed, title=f"{path.name}, {a.controller}")
            return f"{stats.frames} frames in {stats.seconds:.1f} s"

        outputs.write("--animate", animation, write_animation)
    if not result.completed:
        _fail(f"tripedal follow: {result.status}: {result.message}")
        return 1
    return outputs.exit_code(0)


def cmd_reproduce(a: argparse.Namespace) -> int:
    from .command import HOST_GAP_S
    from .experiments import ReproduceSettings, reproduce
    from .plant import Imperfections

    json_file, figure = _output(a, "json", (".json",)), _output(a, "figure", FIGURE_SUFFIXES)
    imperfections = Imperfections.none() if a.perfect else Imperfections(command_latency=a.latency)
    options = options_from_args(a)
    settings = ReproduceSettings(
        seeds=a.seeds,
        first_seed=a.first_seed,
        workers=a.workers,
        wind=a.wind,
        max_commands=a.max_commands,
        cycles_per_command=a.cycles_per_command,
        continuous=a.continuous,
        gap_s=HOST_GAP_S if a.gap is None else a.gap,
        gait_map=a.map,
        imperfections=imperfections,
        options=None if options == SolverOptions() else options,
        controllers=a.controllers,
        mpc_time_weight=a.mpc_time_weight,
    )
    print(f"running {len(settings.controllers)} controllers x 3 flows x {a.seeds} seeds on {a.workers} threads ...", flush=True)
    from tqdm import tqdm

    # on stderr, and only on a terminal: a log or a pipe gets the table alone
    with tqdm(
        total=len(settings.controllers) * 3 * a.seeds,
        desc="reproduce",
        unit="run",
        file=sys.stderr,
        disable=a.quiet or not sys.stderr.isatty(),
        leave=False,
    ) as bar:
        result = reproduce(settings, on_run=lambda _: bar.update())
    print(result.table())
    print(result.notes())
    print(f"{len(result.runs)} runs in {result.elapsed_s:.1f} s", flush=True)
    outputs = _Outputs(a.command)
    if json_file is not None:
        outputs.write("--json", json_file, result.write_json)
    if figure is not None:
        outputs.write("--figure", figure, result.figure)
    return outputs.exit_code(0)


def build_parser() -> argparse.ArgumentParser:
    """The ``tripedal`` command's parser: one subparser per subcommand, each option with its
    unit and default (the documentation's CLI reference is generated from it)."""
    parser = _Parser(prog="tripedal", description="Simulate, design gaits for, and drive a friction-driven tripedal robot.")
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("simulate", help="simulate one gait and print a per-cycle summary")
    p.add_argument("--amplitudes", type=triple, default=[0.0, 30.0, -30.0], help="limb amplitudes a1,a2,a3 [deg] (default 0,30,-30)")
    p.add_argument("--phases", type=triple, default=[0.0, 0.0, 0.0], help="limb phases [deg] (default 0,0,0)")
    p.add_argument("--frequency", type=positive_float, default=1.0, help="actuation frequency [Hz] (default 1)")
    p.add_argument("--cycles", type=positive_int, default=6, help="number of actuation cycles (default 6)")
    p.add_argument("--samples-per-cycle", type=positive_int, default=100, help="output samples per cycle (default 100)")
    p.add_argument("--wind-speed", type=non_negative_float, default=0.0, help="uniform wind speed [m/s] (default 0)")
    p.add_argument("--wind-dir", type=finite_float, default=0.0, help="direction the wind blows towards [deg from +x] (default 0)")
    p.add_argument("--out", help="write the trajectory to this .csv or .npz file")
    p.add_argument("--plot", help="write a PNG of the path to this file")
    add_animation_arguments(p, speed=1.0)
    add_solver_arguments(p)
    add_robot_arguments(p)
    p.set_defaults(func=cmd_simulate)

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
    p.add_argument("--eps", type=positive_float, help=f"friction regularisation speed [m/s] (default {Robot().friction_eps}, or --robot's)")
    add_robot_file_argument(p)
    p.add_argument("--out", help="write the map to this .npz file")
    p.add_argument("--plot", help="write Fig. 4 (or the Monte-Carlo band) to this PNG")
    add_solver_arguments(p)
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
        type=controller_name,
        choices=("pi", "basic", "mpc"),
        default="pi",
        help="pi: the paper's PI (15 deg/cm, 1 deg/(cm s)); basic: position update only; mpc: model-predictive (default pi)",
    )
    add_robot_file_argument(p, "the model the mpc controller predicts with (--controller mpc only)")
    p.add_argument(
        "--map",
        default="command",
        help="gait map to select gaits with: command (the shipped command map of the board's 2 cycles per command, each from rest), "
        "steady (the shipped steady map, the paper's) or a .npz, e.g. from tripedal calibrate (default command)",
    )
    add_pi_options(p)
    p.add_argument(
        "--map-tolerance-deg",
        type=float,
        default=10.0,
        help="how far a --map's directions at its first and last alpha may be from 0 and 60 deg [deg] (default 10)",
    )
    p.add_argument("--max-commands", type=int, default=100, help="most commands (each 2 actuation cycles) before giving up (default 100)")
    p.add_argument("--max-cycles", dest="max_commands", type=int, default=argparse.SUPPRESS, help=argparse.SUPPRESS)  # the old name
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
        "--ready-tolerance",
        type=float,
        default=0.03,
        help="how far the motor board's clock may be off, as a fraction of a command's 2 s (default 0.03): its ready lines are expected that close",
    )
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
    add_robot_file_argument(p, "the robot whose simulated maps the measured directions are fitted against to estimate mu")
    p.add_argument("--boot-timeout", type=float, default=5.0, help="longest wait for each board's boot line after opening [s] (default 5)")
    p.add_argument("--frame-gap", type=float, default=0.05, help="silence that ends a camera frame [s] (default 0.05)")
    p.add_argument(
        "--ready-tolerance",
        type=float,
        default=0.03,
        help="how far the motor board's clock may be off, as a fraction of a command's 2 s (default 0.03): its ready lines are expected that close",
    )
    p.add_argument("--speed", type=float, default=1.0, help="the boards run this many times faster than real time (virtual robot only; default 1)")
    p.add_argument("-v", "--verbose", action="count", default=0, help="-v: driver events and warnings on stderr; -vv: also every line in and out")
    p.set_defaults(func=cmd_calibrate)

    p = sub.add_parser("virtual-robot", help="emulate both boards on two pseudo-terminals, backed by the simulator, until Ctrl-C")
    p.add_argument("--speed", type=float, default=1.0, help="times faster than real time (default 1)")
    p.add_argument("--seed", type=int, default=0, help="seed of the pixel noise and the robot's imperfections (default 0)")
    p.add_argument(
        "--start", type=triple, default=[0.30, 0.20, 0.0], help="initial pose x [m], y [m], xi [deg] in the camera frame (default 0.30,0.20,0)"
    )
    p.add_argument("--noise-px", type=float, default=0.5, help="marker pixel noise, standard deviation [px] (default 0.5)")
    p.add_argument("--missing-rate", type=float, default=0.02, help="chance a marker is missing from a frame (default 0.02)")
    p.add_argument("--extra-rate", type=float, default=0.02, help="chance a frame has 1-2 spurious blocks (default 0.02)")
    add_robot_file_argument(p, "--mu and --eps override its values")
    p.add_argument("--mu", type=float, help=f"friction coefficient [-] (default {Robot().mu}, or --robot's)")
    p.add_argument("--eps", type=float, help=f"friction regularisation speed [m/s] (default {Robot().friction_eps}, or --robot's)")
    p.add_argument("--perfect", action="store_true", help="no servo, friction or centre-of-mass imperfections")
    p.add_argument("--surface", type=surface_spec, metavar="SPEC|FILE", help=SURFACE_HELP + " (in the camera frame)")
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
    p.add_argument("--out", help="figure to write (default LOG.png beside the log: run.csv -> run.csv.png)")
    add_animation_arguments(p, speed=4.0)
    p.set_defaults(func=cmd_plot_run)

    p = sub.add_parser("follow", help="follow a path once with the simulated robot and the basic, PI or MPC controller")
    p.add_argument(
        "--path", default="rectangle", help="rectangle[:W,H], sine[:L,A,WL], text:WORD (all [m]) or a CSV file of x,y [m] (default rectangle)"
    )
    p.add_argument(
        "--controller",
        type=controller_name,
        choices=("basic", "pi", "mpc"),
        default="pi",
        help="basic position update, PI or model-predictive (default pi)",
    )
    p.add_argument(
        "--time-weight", type=non_negative_float, default=2.0, help="mpc: weight of the distance to go against cross-track error [-] (default 2)"
    )
    p.add_argument("--mpc-knows-surface", action="store_true", help="mpc: predict on the --surface instead of the nominal robot's mu everywhere")
    p.add_argument("--kp", type=non_negative_float, default=15.0, help="proportional gain [deg/cm] (default 15)")
    p.add_argument("--ki", type=non_negative_float, default=1.0, help="integral gain [deg/(cm s)] (default 1)")
    add_pi_options(p)
    p.add_argument("--wind-speed", type=non_negative_float, default=0.0, help="wind speed at the origin [m/s] (default 0)")
    p.add_argument("--wind-dir", type=finite_float, default=0.0, help="direction the wind blows towards [deg from +x] (default 0)")
    p.add_argument("--wind-gradient", type=finite_float, default=0.0, help="relative change of wind speed per metre downstream [1/m] (default 0)")
    p.add_argument("--turbulence", type=non_negative_float, default=0.0, help="turbulence intensity, sd of speed / mean [-] (default 0)")
    p.add_argument("--turbulence-dir", type=non_negative_float, default=0.0, help="sd of the wind direction [deg] (default 0)")
    p.add_argument(
        "--drag-area",
        type=drag_area,
        default="paper",
        metavar="M2|paper|fitted",
        help="the body's drag area C_d A_d [m^2]: a number, paper (0.02: C_d 1, A_d 0.02 m^2) or fitted "
        "(0.014, fitted to the paper's runs in flow on the stopping plant) (default paper)",
    )
    p.add_argument("--seed", type=non_negative_int, default=0, help="plant seed: imperfections, turbulence, camera noise (default 0)")
    p.add_argument("--perfect", action="store_true", help="switch every imperfection off")
    p.add_argument("--surface", type=surface_spec, metavar="SPEC|FILE", help=SURFACE_HELP)
    p.add_argument("--latency", type=int_in(0, MAX_LATENCY), default=0, help=f"command latency [periods], at most {MAX_LATENCY} (default 0)")
    p.add_argument("--cycles-per-command", type=positive_int, default=1, help="actuation cycles per command (default 1)")
    add_plant_options(p)
    p.add_argument(
        "--map",
        default="steady",
        help="gait map the controller selects through: steady (the shipped steady map, the paper's), command (the command map of "
        "--cycles-per-command, each command from rest) or a .npz (default steady)",
    )
    p.add_argument("--camera-rate", type=positive_float, default=60.0, help="camera frame rate [Hz] (default 60)")
    p.add_argument("--max-commands", type=positive_int, default=200, help="give up after this many commands (default 200)")
    p.add_argument("--reach-radius", type=positive_float, default=0.015, help="target reach radius [m] (default 0.015)")
    p.add_argument("--out", help="write the per-command log to this CSV file")
    p.add_argument("--plot", help="write a PNG of the path to this file")
    add_animation_arguments(p, speed=4.0)
    add_solver_arguments(p)
    add_robot_arguments(p)
    p.set_defaults(func=cmd_follow)

    p = sub.add_parser("reproduce", help="the paper's path-following experiment with basic, PI and MPC: Table III and Fig. 5")
    p.add_argument("--seeds", type=positive_int, default=10, help="number of plant seeds (default 10)")
    p.add_argument("--first-seed", type=non_negative_int, default=0, help="first plant seed (default 0)")
    p.add_argument("--workers", type=int_in(1, MAX_WORKERS), default=2, help=f"threads running simulations, at most {MAX_WORKERS} (default 2)")
    p.add_argument(
        "--wind",
        choices=("measured", "uniform", "fitted"),
        default="measured",
        help="measured: 6.4 -> 4.5 m/s gradient plus turbulence; uniform: the paper's 5.5 m/s; fitted: the measured flow with the drag "
        "area fitted to the paper's rows in flow (default measured)",
    )
    p.add_argument("--perfect", action="store_true", help="switch every plant imperfection off")
    p.add_argument("--latency", type=int_in(0, MAX_LATENCY), default=0, help=f"command latency [periods], at most {MAX_LATENCY} (default 0)")
    p.add_argument("--cycles-per-command", type=positive_int, default=1, help="actuation cycles per command (default 1)")
    add_plant_options(p)
    p.add_argument(
        "--map",
        choices=("steady", "command"),
        default="steady",
        help="gait map the controllers select through: steady (the shipped steady map, the paper's) or command (the command map of "
        "--cycles-per-command, each command from rest) (default steady)",
    )
    p.add_argument("--max-commands", type=positive_int, default=80, help="commands per run before it counts as failed (default 80)")
    p.add_argument(
        "--controllers", type=controller_names, default="basic,pi,mpc", help="comma-separated controllers to run: basic, pi, mpc (default all three)"
    )
    p.add_argument("--mpc-time-weight", type=non_negative_float, default=2.0, help="the MPC's time weight [-] (default 2)")
    p.add_argument("--figure", help="write Fig. 5 (one row of 3 panels per controller) to this PNG")
    p.add_argument("--json", help="write the results to this JSON file")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress bar (there is none either when stderr is not a terminal)")
    add_solver_arguments(p)
    p.set_defaults(func=cmd_reproduce)
    return parser


def _flag(parser: argparse.ArgumentParser, command: str, name: str) -> Optional[str]:
    """The flag of subcommand ``command`` that sets the Python parameter ``name``, if any."""
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction)).choices.get(command)
    if sub is None:
        return None
    base = name.split("[", 1)[0].rsplit(".", 1)[-1]  # "amplitudes_deg[2]" is set by --amplitudes, "Settings.speed" by --speed
    for candidate in (_FLAG_FOR.get(base, base), base):
        dest = candidate.replace("-", "_").lstrip("_")
        for action in sub._actions:
            if action.dest == dest and action.option_strings:
                return str(action.option_strings[0])
    return None


def _quiet_stdout() -> None:
    """Points stdout at /dev/null once its reader has gone (``tripedal ... | head``), so that
    Python's final flush does not fail again."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)
    except (OSError, ValueError, AttributeError):  # no real stdout (a test capturing it)
        pass


def main(argv: Optional[Sequence[str]] = None) -> int:
    """Runs ``tripedal ARGS``. Returns 0 on success, 1 when the work ran and failed (a run that
    failed, an output that could not be written), 2 for an input refused before the work started
    (bad option values exit through argparse with 2), 130 on Ctrl-C; each failure is one line on
    stderr, never a traceback."""
    command = "tripedal"
    parser: Optional[argparse.ArgumentParser] = None
    args: Optional[argparse.Namespace] = None
    check.one_line_warnings()  # a TripedalWarning (a likely unit slip) is one line on stderr
    try:
        parser = build_parser()
        args = parser.parse_args(argv)
        command = f"tripedal {args.command}"
        func: Callable[[argparse.Namespace], int] = args.func
        return func(args)
    except InvalidParameterError as e:
        flag = None
        if parser is not None and args is not None and e.name and not e.name.startswith("-"):
            flag = _flag(parser, args.command, e.name)
        _fail(f"{command}: error: {flag + ': ' if flag else ''}{e}")
        return 2
    except DataFileError as e:
        _fail(f"{command}: error: {e}")
        return 2
    except (IntegrationError, GaitMapBuildError, PlantError) as e:
        _fail(f"{command}: {e}")
        return 1
    except BrokenPipeError:  # stdout's reader has gone: nothing more can be said there
        _quiet_stdout()
        return 1
    except OSError as e:  # the machine's, not the input's: a full disk, a lost device
        where = f"{e.filename}: " if e.filename else ""
        _fail(f"{command}: error: {where}{e.strerror or e}")
        return 1
    except MemoryError:
        _fail(f"{command}: error: out of memory")
        return 1
    except KeyboardInterrupt:
        _fail(f"{command}: interrupted")
        return 130


if __name__ == "__main__":
    sys.exit(main())
