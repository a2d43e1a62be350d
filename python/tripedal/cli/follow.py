"""``tripedal follow``: one path followed by the simulated robot with the basic, PI or MPC controller."""

from __future__ import annotations

import argparse
import dataclasses
from typing import Any

from ..exceptions import InvalidParameterError
from ..plotting import FIGURE_SUFFIXES
from .argtypes import non_negative_float, non_negative_int, positive_float, stuck_limb, surface_spec
from .exits import ExitCode, fail
from .options import (
    MAP_KEYWORDS,
    PATH_HELP,
    SURFACE_HELP,
    Outputs,
    add_animation_arguments,
    add_controller_argument,
    add_deprecated_alias,
    add_limbs_argument,
    add_limit_arguments,
    add_mpc_time_weight_argument,
    add_perfect_argument,
    add_pi_arguments,
    add_plant_arguments,
    add_robot_arguments,
    add_solver_arguments,
    add_wind_arguments,
    animation_path,
    check_pi_only,
    imperfections_from_args,
    named_map,
    options_from_args,
    output_path,
    path_of,
    robot_from_args,
)

__all__ = ["cmd_follow", "register_follow"]


def register_follow(sub: Any) -> None:
    """Adds ``follow`` to the subcommands ``sub``."""
    p = sub.add_parser("follow", help="follow a path once with the simulated robot and the basic, PI or MPC controller")
    p.add_argument("--path", default="rectangle", help=PATH_HELP)
    add_controller_argument(p)
    add_deprecated_alias(p, "--time-weight", add_mpc_time_weight_argument(p))
    p.add_argument("--mpc-knows-surface", action="store_true", help="mpc: predict on the --surface instead of the nominal robot's mu everywhere")
    p.add_argument("--kp", type=non_negative_float, default=15.0, help="proportional gain [deg/cm] (default 15)")
    p.add_argument("--ki", type=non_negative_float, default=1.0, help="integral gain [deg/(cm s)] (default 1)")
    add_pi_arguments(p)
    p.add_argument(
        "--stuck-limb",
        type=stuck_limb,
        action="append",
        metavar="LIMB[=ANGLE_DEG]",
        help="a failed servo: the plant's limb LIMB (from 1) holds ANGLE_DEG (default 0) whatever it is commanded, and the pi "
        "controller, told of it, plans with the map of the commands left (repeat for more limbs)",
    )
    p.add_argument(
        "--diagnose",
        action="store_true",
        help="pi only: the controller is not told of --stuck-limb; it watches the motion against the model, and once it finds a "
        "limb stuck it plans around it",
    )
    add_wind_arguments(p, field=True)
    p.add_argument("--seed", type=non_negative_int, default=0, help="plant seed: imperfections, turbulence, camera noise (default 0)")
    add_perfect_argument(p)
    p.add_argument("--surface", type=surface_spec, metavar="SPEC|FILE", help=SURFACE_HELP)
    add_plant_arguments(p)
    p.add_argument(
        "--map",
        default="steady",
        help="gait map the controller selects through: steady (the shipped steady map, the paper's), command (the command map of "
        "--cycles-per-command, each command from rest) or a .npz (default steady)",
    )
    p.add_argument("--camera-rate", type=positive_float, default=60.0, help="camera frame rate [Hz] (default 60)")
    add_limit_arguments(p, "each --cycles-per-command cycles")
    p.add_argument("--out", help="write the per-command log to this CSV file")
    p.add_argument("--plot", help="write a PNG of the path to this file")
    add_animation_arguments(p, speed=4.0)
    add_solver_arguments(p)
    add_robot_arguments(p)
    add_limbs_argument(p)
    p.set_defaults(func=cmd_follow)


def cmd_follow(a: argparse.Namespace) -> ExitCode:
    """Runs ``tripedal follow``."""
    from ..command import CommandSpec
    from ..control import Controller, FaultSettings, follow_path, map_selector
    from ..gait_map import COMMAND_MAP_FILES, build_gait_map
    from ..plant import SimulatedPlant
    from ..turbulence import WindField

    out, plot, animation = output_path(a, "out", (".csv",)), output_path(a, "plot", FIGURE_SUFFIXES), animation_path(a)
    path = path_of(a.path)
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
    imperfections = imperfections_from_args(a)
    stuck = {}
    for limb, angle in a.stuck_limb or ():
        if limb in stuck:
            raise InvalidParameterError.of("--stuck-limb", f"{limb} twice", "each limb at most once")
        stuck[limb] = angle
    if stuck:
        imperfections = dataclasses.replace(imperfections, stuck_limbs=stuck)
    robot = robot_from_args(a)
    if robot.n_limbs != 3 and out is not None:
        raise InvalidParameterError.of("--out", str(out), f"left out with --limbs {robot.n_limbs} (the run log is the hardware's, of three limbs)")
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
    check_pi_only(a)
    if (stuck or a.diagnose) and a.controller != "pi":
        raise InvalidParameterError.of("--stuck-limb" if stuck else "--diagnose", True, "only with --controller pi (it plans around the fault)")
    fault = FaultSettings(robot=robot, per_command=CommandSpec(a.cycles_per_command, plant.gap_s), options=options_from_args(a))
    if a.mpc_knows_surface and (a.controller != "mpc" or a.surface is None):
        raise InvalidParameterError.of("--mpc-knows-surface", True, "only with --controller mpc and a --surface")
    if a.map in MAP_KEYWORDS and robot.n_limbs != 3:
        # The shipped maps are the paper's robot's: another robot's is built for it (about a second).
        spec = CommandSpec(a.cycles_per_command, plant.gap_s) if a.map == "command" else None
        gait_map = build_gait_map(robot, per_command=spec, progress=False)
    elif a.map == "command" and a.cycles_per_command not in COMMAND_MAP_FILES:
        gait_map = build_gait_map(per_command=CommandSpec(a.cycles_per_command, plant.gap_s), progress=False)
    else:
        gait_map = named_map(a, a.cycles_per_command, robot.n_limbs)
        if gait_map is None:
            return ExitCode.USAGE
    select = map_selector(gait_map, tolerance_deg=10.0)
    if a.controller == "mpc":
        known = a.surface if a.mpc_knows_surface else None
        controller = Controller.mpc(select, time_weight=a.mpc_time_weight, robot=robot, surface=known, gap_s=plant.gap_s)
    elif a.controller == "basic":
        controller = Controller.basic(select)
    elif a.diagnose:
        controller = Controller.pi(a.kp, a.ki, diagnose=True, fault=fault)
    elif stuck:
        controller = Controller.pi(a.kp, a.ki, stuck_limbs=stuck, fault=fault)
    elif a.adaptive_friction:
        controller = Controller.pi(a.kp, a.ki, adaptive_friction=True, gait_map=gait_map, escape_stalls=a.escape_stalls)
    else:
        controller = Controller.pi(a.kp, a.ki, select=select, escape_stalls=a.escape_stalls)
    print(
        f"following {path.name} ({len(path)} targets) with the {a.controller} controller, seed {a.seed}, "
        + (f"{robot.n_limbs} limbs, " if robot.n_limbs != 3 else "")
        + (f"{a.map} map, " if a.map in MAP_KEYWORDS else "")
        + ("continuous plant" if a.continuous else f"stop-start plant ({1000 * plant.gap_s:g} ms gap)")
        + (f", wind {a.wind_speed} m/s towards {a.wind_dir} deg" if wind else ", no wind")
        + (f", on a {a.surface.kind} surface" if a.surface is not None else "")
        + (", adaptive friction" if a.adaptive_friction else "")
        + (", stall escape" if a.escape_stalls else "")
        + ("".join(f", limb {k} stuck at {v:g} deg" for k, v in stuck.items()))
        + (", diagnosing faults" if a.diagnose else (", the controller told of it" if stuck else ""))
        + (", predicting on the surface" if a.mpc_knows_surface else ""),
        flush=True,
    )
    result = follow_path(plant, path, controller, max_commands=a.max_commands, reach_radius=a.reach_radius)
    print(f"status {result.status}: {result.message}; {result.n_commands} commands")
    if a.diagnose:
        for k, found in enumerate(getattr(controller, "diagnoses", [])):
            print(f"{'revised to' if k else 'noticed'} limb {found.limb} stuck at {found.angle_deg:g} deg after {found.command} commands")
        if not getattr(controller, "diagnoses", []):
            print("no fault noticed")
    print(
        f"Delta = {result.delta_m:.3f} m over {len(result.samples)} camera samples at {a.camera_rate:g} Hz; "
        f"mean |e| = {1000 * result.mean_error_m:.2f} mm, max |e| = {1000 * result.max_error_m:.2f} mm; T_c = {result.completion_s:.2f} s",
        flush=True,
    )
    outputs = Outputs(a.command)
    if out is not None:
        outputs.write("--out", out, result.write_csv)  # kept also when interrupted: it is what was measured
    if result.status == "interrupted":
        fail("tripedal follow: interrupted")
        return ExitCode.INTERRUPTED
    if plot is not None:
        title = f"{path.name}, {a.controller}: Δ = {result.delta_m:.2f} m, {result.status}"
        outputs.write("--plot", plot, lambda p: result.plot(path=p, wind=wind, title=title))
    if animation is not None:
        from ..drawing import animate_follow

        title = f"{path.name}, {a.controller}"
        outputs.write_animation(animation, lambda p: animate_follow(result, p, wind=wind, fps=a.fps, speed=a.animation_speed, title=title))
    if not result.completed:
        fail(f"tripedal follow: {result.status}: {result.message}")
        return ExitCode.FAILED
    return outputs.exit_code()
