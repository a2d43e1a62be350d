"""The subcommands that drive the boards, real or virtual: ``tripedal run`` (a path with the
closed-loop controller), ``tripedal calibrate`` (the gait map measured on the robot), and
``tripedal plot-run`` (a run's log drawn). Every argument and output is checked, and the log
taken, before a port is opened: opening resets both boards."""

from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path
from typing import Any, Callable, Optional, Union

import numpy as np

from .. import _validation as check
from ..exceptions import DataFileError, InvalidParameterError
from ..hardware.settings import HardwareSettings, three_limbed
from ..model import Robot
from ..plotting import FIGURE_SUFFIXES
from .argtypes import parse_alphas, parse_waypoints
from .exits import ExitCode, fail
from .options import (
    PATH_HELP,
    Outputs,
    add_animation_arguments,
    add_controller_argument,
    add_deprecated_alias,
    add_limit_arguments,
    add_pi_arguments,
    add_robot_file_argument,
    animation_path,
    check_pi_only,
    named_map,
    path_of,
)

__all__ = [
    "add_board_arguments",
    "add_port_arguments",
    "cmd_calibrate",
    "cmd_plot_run",
    "cmd_run",
    "register_calibrate",
    "register_plot_run",
    "register_run",
    "settings_from_args",
]

#: Options that set a HardwareSettings field, by field name (each option's dest is the field's name).
_SETTINGS_OPTIONS = {
    "limit_deg": "--limit-deg",
    "boot_timeout": "--boot-timeout",
    "frame_gap": "--frame-gap",
    "speed": "--speed",
    "ready_tolerance": "--ready-tolerance",
}
#: How long one command of the board runs [s] and how many actuation cycles it is.
_COMMAND_S = HardwareSettings().cycles_per_command / HardwareSettings().frequency
_COMMAND_CYCLES = HardwareSettings().cycles_per_command

# ---------------------------------------------------------------- shared by run and calibrate


def add_port_arguments(p: argparse.ArgumentParser) -> None:
    """``--motor-port`` and ``--camera-port``, both required."""
    p.add_argument("--motor-port", required=True, help="motor board: device path or pyserial URL (e.g. /dev/ttyACM0)")
    p.add_argument("--camera-port", required=True, help="camera board: device path or pyserial URL (e.g. /dev/ttyACM1)")


def add_board_arguments(p: argparse.ArgumentParser, limit: bool) -> None:
    """The host's timing options of :class:`~tripedal.hardware.HardwareSettings` (with ``limit``,
    also ``--limit-deg``), defaulting to its defaults."""
    d = HardwareSettings()
    if limit:
        p.add_argument("--limit-deg", type=float, default=d.limit_deg, help=f"amplitudes are clamped to +-this [deg] (default {d.limit_deg:g})")
    p.add_argument(
        "--boot-timeout",
        type=float,
        default=d.boot_timeout,
        help=f"longest wait for each board's boot line after opening [s] (default {d.boot_timeout:g})",
    )
    p.add_argument("--frame-gap", type=float, default=d.frame_gap, help=f"silence that ends a camera frame [s] (default {d.frame_gap:g})")
    p.add_argument(
        "--ready-tolerance",
        type=float,
        default=d.ready_tolerance,
        help=f"how far the motor board's clock may be off, as a fraction of a command's {_COMMAND_S:g} s (default {d.ready_tolerance:g}): "
        "its ready lines are expected that close",
    )
    p.add_argument(
        "--speed",
        type=float,
        default=d.speed,
        help=f"the boards run this many times faster than real time (only a virtual robot does; default {d.speed:g})",
    )


def _add_verbose_argument(p: argparse.ArgumentParser) -> None:
    p.add_argument("-v", "--verbose", action="count", default=0, help="-v: driver events and warnings on stderr; -vv: also every line in and out")


def settings_from_args(a: argparse.Namespace, fields: tuple[str, ...] = tuple(_SETTINGS_OPTIONS)) -> HardwareSettings:
    """The :class:`~tripedal.hardware.HardwareSettings` of the board options ``fields`` (dests);
    a refused value is blamed on its option."""
    try:
        return HardwareSettings(**{name: getattr(a, name) for name in fields})
    except InvalidParameterError as e:
        option = _SETTINGS_OPTIONS.get(e.name.split(".")[-1], e.name)
        raise InvalidParameterError.of(option, a.__dict__.get(option[2:].replace("-", "_"), e.value), e.allowed) from None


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


def _close_log(command: str, log: Any) -> bool:
    """Closes the run log of ``tripedal COMMAND``; False (after saying where the log is) if it
    could not be kept whole at its path and was saved elsewhere, or lost."""
    log.close()
    if log.write_error is None:
        return True
    print(f"tripedal {command}: {log.write_error}", file=sys.stderr)
    return False


def _open_plant(command: str, a: argparse.Namespace, settings: HardwareSettings, log: Any) -> Union[Any, ExitCode]:
    """Opens (and so resets) both boards for ``tripedal COMMAND``: the HardwarePlant, or the exit
    code after saying why it could not (FAILED a fault, INTERRUPTED Ctrl-C while the boards booted)."""
    from ..hardware import HardwareError, HardwarePlant

    try:
        plant = HardwarePlant(a.motor_port, a.camera_port, settings, log=log, on_event=lambda m: print(m, flush=True))
    except (HardwareError, DataFileError) as e:
        fail(f"tripedal {command}: {e}")
        return ExitCode.FAILED
    except KeyboardInterrupt:
        fail(f"tripedal {command}: interrupted while the boards booted; ports closed")
        return ExitCode.INTERRUPTED
    print(f"logging every sample and command to {log.path}", flush=True)
    return plant


# ---------------------------------------------------------------- run


def register_run(sub: Any) -> None:
    """Adds ``run`` to the subcommands ``sub``."""
    p = sub.add_parser("run", help="drive the real robot (or the virtual one) along a path with the closed-loop controller")
    add_port_arguments(p)
    g = p.add_mutually_exclusive_group()
    g.add_argument("--path", default="rectangle", help="path relative to the robot's start: " + PATH_HELP)
    g.add_argument("--waypoints", type=parse_waypoints, help="targets 'x,y;x,y;...' [m] in the camera's flipped, scaled frame")
    add_controller_argument(p)
    add_robot_file_argument(p, "the model the mpc controller predicts with (--controller mpc only)")
    p.add_argument(
        "--map",
        default="command",
        help=f"gait map to select gaits with: command (the shipped command map of the board's {_COMMAND_CYCLES} cycles per command, each from rest), "
        "steady (the shipped steady map, the paper's) or a .npz, e.g. from tripedal calibrate (default command)",
    )
    add_pi_arguments(p)
    p.add_argument(
        "--map-tolerance-deg",
        type=float,
        default=10.0,
        help="how far a --map's directions at its first and last alpha may be from 0 and 60 deg [deg] (default 10)",
    )
    limit = add_limit_arguments(p, f"each the board's {_COMMAND_CYCLES} actuation cycles")
    add_deprecated_alias(p, "--max-cycles", limit, " (it counts commands)")
    p.add_argument(
        "--log", help="CSV log, one row per sample, command and event, flushed per row; never overwritten (default tripedal-run-DATE-TIME[-N].csv)"
    )
    p.add_argument("--overwrite", action="store_true", help="replace an existing --log file (it is replaced only once both ports are locked)")
    p.add_argument(
        "--live",
        action="store_true",
        help="show the run as it happens: a matplotlib window, or without a display LOG.live.png rewritten every second",
    )
    _add_verbose_argument(p)
    add_board_arguments(p, limit=True)
    p.set_defaults(func=cmd_run)


def cmd_run(a: argparse.Namespace) -> ExitCode:
    """Runs ``tripedal run``."""
    import math

    from ..control import Controller, map_selector
    from ..hardware import RunLog
    from ..paths import polyline

    three_limbed("--robot", a.robot)
    settings = settings_from_args(a)
    if not (math.isfinite(a.map_tolerance_deg) and 0 < a.map_tolerance_deg < 60):
        raise InvalidParameterError.of("--map-tolerance-deg", a.map_tolerance_deg, "a finite number in (0, 60) [deg]")
    check_pi_only(a)
    if a.robot is not None and a.controller != "mpc":
        raise InvalidParameterError.of(
            "--robot", "a robot file", "only with --controller mpc, whose model it is (pi and basic select gaits through --map)"
        )
    gait_map = named_map(a, settings.cycles_per_command)
    if gait_map is None:
        return ExitCode.USAGE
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
    relative = None if absolute is not None else path_of(a.path)
    try:
        # taken and locked now, before any port is opened; its header is written once both ports are locked
        log = RunLog(a.log, overwrite=a.overwrite, defer=True)
    except DataFileError as e:
        fail(f"tripedal run: error: --log {e}")
        return ExitCode.USAGE
    handler = _run_logging(a.verbose)
    try:
        rc = _drive(a, settings, controller, absolute, relative, log)
    finally:
        whole = _close_log("run", log)
        if handler is not None:
            logging.getLogger("tripedal").removeHandler(handler)
    return rc if whole or rc != ExitCode.OK else ExitCode.FAILED


def _drive(a: argparse.Namespace, settings: HardwareSettings, controller: Any, absolute: Any, relative: Any, log: Any) -> ExitCode:
    """The part of ``tripedal run`` that holds the ports."""
    from ..control import CommandRecord, follow_path
    from ..hardware import HardwareError
    from ..hardware.live import LiveView
    from ..plant import CameraSample

    plant = _open_plant("run", a, settings, log)
    if isinstance(plant, ExitCode):
        return plant
    live: Optional[LiveView] = None
    try:
        try:
            start = plant.observe()
        except HardwareError as e:
            log.write("event", t_s=plant.now(), message=f"error: {e}")
            fail(f"tripedal run: {e}")
            return ExitCode.FAILED
        except KeyboardInterrupt:
            log.write("event", t_s=plant.now(), message="interrupted by the user before the first command")
            fail("tripedal run: interrupted before the first command; ports closed")
            return ExitCode.INTERRUPTED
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
            fail("tripedal run: interrupted before the first command; ports closed")
            return ExitCode.INTERRUPTED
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
        return ExitCode.OK
    fail(summary)
    return ExitCode.INTERRUPTED if result.status == "interrupted" else ExitCode.FAILED


# ---------------------------------------------------------------- calibrate


def register_calibrate(sub: Any) -> None:
    """Adds ``calibrate`` to the subcommands ``sub``."""
    p = sub.add_parser("calibrate", help="measure the gait map on the robot itself (direction per alpha) and write it for run --map")
    add_port_arguments(p)
    p.add_argument(
        "--alphas", type=parse_alphas, default=parse_alphas("0:30:5"), help="alphas to measure [deg]: start:stop[:step] or a,b,c (default 0:30:5)"
    )
    p.add_argument(
        "--commands-per-alpha", type=int, default=3, help="measurements per alpha of each map, spread over the three limbs or per zone (default 3)"
    )
    p.add_argument(
        "--zones",
        default="shared",
        help="shared: one map for every zone (default); all: a map per zone, alpha on each limb with either sign (six times the commands)",
    )
    p.add_argument("--out", help="the measured map (.npz, default tripedal-map-DATE-TIME.npz); never overwritten without --overwrite")
    p.add_argument("--plot", help="PNG of the measured directions against the shipped map")
    p.add_argument(
        "--log", help="CSV log, one row per sample, command and event, flushed per row; never overwritten (default tripedal-run-DATE-TIME[-N].csv)"
    )
    p.add_argument("--overwrite", action="store_true", help="replace existing --out, --plot and --log files")
    add_robot_file_argument(p, "the robot whose simulated maps the measured directions are fitted against to estimate mu")
    add_board_arguments(p, limit=False)
    _add_verbose_argument(p)
    p.set_defaults(func=cmd_calibrate)


def cmd_calibrate(a: argparse.Namespace) -> ExitCode:
    """Runs ``tripedal calibrate``."""
    import math
    import os
    import time

    from ..exceptions import PlantError
    from ..hardware import RunLog
    from ..hardware.calibrate import CalibrationSettings, calibrate, plot_calibration
    from ..hardware.rescue import check_output
    from ..plotting import figure_path

    three_limbed("--robot", a.robot)
    settings = settings_from_args(a, ("boot_timeout", "frame_gap", "speed", "ready_tolerance"))
    if not a.alphas or not all(math.isfinite(v) and 0 <= v <= settings.limit_deg for v in a.alphas):
        raise InvalidParameterError.of("--alphas", a.alphas, f"angles in [0, {settings.limit_deg:g}] deg")
    try:
        cal_settings = CalibrationSettings(alphas_deg=tuple(a.alphas), commands_per_alpha=a.commands_per_alpha, zones=a.zones)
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
                fail(f"tripedal calibrate: error: {other} and {option} both name {path}: give each its own file")
                return ExitCode.USAGE
    for option, path, what in outputs:
        try:
            if option == "--out":
                check.output_path("--out", path, (".npz",))
            else:
                figure_path("--plot", path)
            check_output(path, a.overwrite, what)
        except DataFileError as e:
            fail(f"tripedal calibrate: error: {option} {e}")
            return ExitCode.USAGE
    try:
        log = RunLog(a.log, overwrite=a.overwrite, defer=True)  # refuses a FIFO, a device, a log another run holds
    except DataFileError as e:
        fail(f"tripedal calibrate: error: --log {e}")
        return ExitCode.USAGE
    handler = _run_logging(a.verbose)
    try:
        plant = _open_plant("calibrate", a, settings, log)
        if isinstance(plant, ExitCode):
            return plant
        try:
            cal = calibrate(plant, cal_settings, on_event=lambda m: print(m, flush=True), robot=a.robot)
            log.write("event", t_s=plant.now(), message=f"calibration {cal.message}; {cal.commands} commands in {cal.duration_s:.1f} s")
        except PlantError as e:  # a fault before the first measurement
            log.write("event", t_s=plant.now(), message=f"error: {e}")
            fail(f"tripedal calibrate: {e}")
            return ExitCode.FAILED
        finally:
            plant.close()
    finally:
        whole = _close_log("calibrate", log)
        if handler is not None:
            logging.getLogger("tripedal").removeHandler(handler)
    if cal.gait_map is None:
        fail(f"tripedal calibrate: {cal.message}; {cal.commands} commands; no map written")
        return ExitCode.INTERRUPTED if cal.message.endswith("interrupted by the user") else ExitCode.FAILED
    print(f"{'alpha [deg]':>11} {'theta [deg]':>11} {'spread':>7} {'step [cm]':>9}")
    for i, alpha in enumerate(cal.alphas_deg):
        print(f"{alpha:11.1f} {cal.gait_map.theta_avg_deg[i]:11.2f} {cal.spread_deg[i]:7.2f} {100 * np.nanmean(cal.step_m[i]):9.2f}")
    if cal.gait_map.zone_theta_deg is not None:
        print("theta per zone [deg]:")
        print(f"{'alpha [deg]':>11} " + " ".join(f"{'zone ' + str(z):>7}" for z in range(1, 7)))
        for i, alpha in enumerate(cal.alphas_deg):
            print(f"{alpha:11.1f} " + " ".join(f"{v:7.2f}" for v in cal.gait_map.zone_theta_deg[:, i]))
    if cal.friction is not None:
        f = cal.friction
        bound = " (at the edge of the simulated mus)" if f.at_bound else ""
        print(f"mu = {f.mu:.3f} +- {f.mu_std:.3f} against simulated maps{bound}; residual {f.residual_rms_deg:.2f} deg")
    gait_map = cal.gait_map
    written = [
        _write_measured("--out", out, gait_map.save, f"({cal.commands} commands, {cal.duration_s:.0f} s)"),
        *([_write_measured("--plot", Path(a.plot), lambda p: plot_calibration(cal, str(p)), "")] if a.plot else []),
    ]
    return ExitCode.OK if whole and all(written) else ExitCode.FAILED


def _write_measured(option: str, path: Path, write: Callable[[Path], object], note: str) -> bool:
    """Writes one output of ``tripedal calibrate`` with ``write(path)``; if that fails this late
    (disk full, folder removed meanwhile), saves it under a new name elsewhere and says where.
    True if it was written to ``path``."""
    from ..hardware.rescue import save_elsewhere

    try:
        write(path)
    except OSError as e:  # DataFileError included
        saved, errors = save_elsewhere(write, path)
        where = f"saved as {saved} instead" if saved is not None else f"could not be saved anywhere ({'; '.join(errors)})"
        print(f"tripedal calibrate: {option} {e}; {where}", file=sys.stderr)
        return False
    print(f"wrote {path}{' ' + note if note else ''}")
    return True


# ---------------------------------------------------------------- plot-run


def register_plot_run(sub: Any) -> None:
    """Adds ``plot-run`` to the subcommands ``sub``."""
    p = sub.add_parser("plot-run", help="plot a run log: measured path against the targets, and the path error over time")
    p.add_argument("log", help="the CSV log of tripedal run")
    p.add_argument("--out", help="figure to write (default LOG.png beside the log: run.csv -> run.csv.png)")
    add_animation_arguments(p, speed=4.0)
    p.set_defaults(func=cmd_plot_run)


def cmd_plot_run(a: argparse.Namespace) -> ExitCode:
    """Runs ``tripedal plot-run``."""
    from ..hardware import plot_run, read_run_log

    animation = animation_path(a)
    # LOG.png beside the log (run.csv -> run.csv.png): never the run.png that follow --plot writes
    out = check.output_path("--out", Path(a.out) if a.out else Path(a.log).with_name(Path(a.log).name + ".png"), FIGURE_SUFFIXES)
    run = read_run_log(a.log)  # a bad log is refused before anything is written
    if len(run.samples) == 0:
        raise DataFileError(a.log, "has no camera samples to plot")
    outputs = Outputs(a.command)
    outputs.write("--out", out, lambda p: plot_run(a.log, p))
    if animation is not None:
        from ..drawing import animate_poses

        nominal = np.vstack([run.samples[:1, 1:3], run.targets]) if len(run.targets) else None

        outputs.write_animation(
            animation,
            lambda p: animate_poses(
                run.samples,
                run.commands,
                p,
                targets=run.targets if len(run.targets) else None,
                nominal=nominal,
                fps=a.fps,
                speed=a.animation_speed,
                title=f"{Path(a.log).name}: {len(run.commands)} commands",
            ),
        )
    return outputs.exit_code()
