"""The option groups several subcommands of ``tripedal`` share, each defined once with its unit,
default and help text, and the readers that turn the parsed values into the package's objects:
robot (:func:`add_robot_arguments`), integrator (:func:`add_solver_arguments`), wind
(:func:`add_wind_arguments`), simulated plant (:func:`add_plant_arguments`), controller, path,
gait map and command limits, and output files (:class:`Outputs`, :func:`add_animation_arguments`).
A renamed option keeps its former name as a hidden alias that says it is deprecated
(:func:`add_deprecated_alias`)."""

from __future__ import annotations

import argparse
import subprocess
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any, Callable, Optional

from .. import _validation as check
from .._files import replacing
from .._validation import MAX_LIMBS, MIN_LIMBS
from ..exceptions import DataFileError, InvalidParameterError
from ..model import METHODS, Robot, SolverOptions
from ..surface import SPEC_HELP
from .argtypes import CONTROLLERS, controller_name, drag_area, finite_float, int_in, non_negative_float, positive_float, positive_int, robot_file
from .exits import ExitCode, fail

__all__ = [
    "MAP_KEYWORDS",
    "MAX_COMMANDS",
    "MAX_LATENCY",
    "MAX_STEPS",
    "MAX_WORKERS",
    "MPC_TIME_WEIGHT",
    "PATH_HELP",
    "REACH_RADIUS_M",
    "ROBOT_OPTIONS",
    "SURFACE_HELP",
    "Outputs",
    "add_animation_arguments",
    "add_controller_argument",
    "add_deprecated_alias",
    "add_limit_arguments",
    "add_mpc_time_weight_argument",
    "add_perfect_argument",
    "add_pi_arguments",
    "add_plant_arguments",
    "add_robot_arguments",
    "add_robot_file_argument",
    "add_robot_option",
    "add_solver_arguments",
    "add_wind_arguments",
    "animation_path",
    "check_pi_only",
    "imperfections_from_args",
    "named_map",
    "options_from_args",
    "output_path",
    "path_of",
    "robot_from_args",
]

#: Help of every subcommand's ``--surface``.
SURFACE_HELP = "friction by position instead of --mu: " + SPEC_HELP
#: Most processes (gait-map ``--workers``) or threads (reproduce ``--threads``) a command may ask for.
MAX_WORKERS = 256
#: Most periods ``--latency`` may delay each command by.
MAX_LATENCY = 1000
#: Most step attempts ``--max-steps`` may allow (the core counts them in 64 bits).
MAX_STEPS = 10**15
#: Default ``--max-commands`` of ``follow`` and ``run`` (:func:`tripedal.control.follow_path`'s).
MAX_COMMANDS = 200
#: Default ``--reach-radius`` [m] of ``follow`` and ``run`` (:func:`tripedal.control.follow_path`'s).
REACH_RADIUS_M = 0.015
#: Default ``--mpc-time-weight`` [-] of ``follow`` and ``reproduce`` (the model-predictive controller's).
MPC_TIME_WEIGHT = 2.0
#: ``--map`` keywords of ``run`` and ``follow``: the shipped maps.
MAP_KEYWORDS = ("command", "steady")
#: Help of ``--path`` (``run`` says its path is relative to the robot's start).
PATH_HELP = "rectangle[:W,H], sine[:L,A,WL], text:WORD (all [m]) or a .csv of x,y [m] (default rectangle, 8 x 5 cm)"

# ---------------------------------------------------------------- renamed options


class _DeprecatedAlias(argparse.Action):
    """A renamed option's former name: sets the new option's value and says, in one line on
    stderr, that it is deprecated and which name to use."""

    def __init__(self, option_strings: Sequence[str], dest: str, *, new: str, why: str, **kwargs: Any) -> None:
        super().__init__(option_strings, dest, **kwargs)
        self.new, self.why = new, why

    def __call__(self, parser: argparse.ArgumentParser, namespace: argparse.Namespace, values: Any, option_string: Optional[str] = None) -> None:
        print(f"{parser.prog}: warning: {option_string} is deprecated{self.why}: use {self.new}", file=sys.stderr, flush=True)
        setattr(namespace, self.dest, values)


def add_deprecated_alias(p: argparse.ArgumentParser, old: str, new: argparse.Action, why: str = "") -> None:
    """``old``, left out of ``--help``, as another name of option ``new`` (the action
    ``add_argument`` returned); ``why`` follows "deprecated" in its warning, e.g. " (it counts
    threads)"."""
    p.add_argument(
        old,
        dest=new.dest,
        type=new.type if new.type is not None else str,
        default=argparse.SUPPRESS,
        help=argparse.SUPPRESS,
        action=_DeprecatedAlias,
        new=new.option_strings[0],
        why=why,
    )


# ---------------------------------------------------------------- robot

#: Robot options of the command line: dest -> Robot field.
ROBOT_OPTIONS = {
    "mass": "mass",
    "inertia": "inertia",
    "hinge_radius": "hinge_radius",
    "limb_length": "limb_length",
    "mu": "mu",
    "eps": "friction_eps",
}
#: dest -> (flag, what it is, unit) of each robot option.
_ROBOT_FLAGS = {
    "mass": ("--mass", "total mass", "kg"),
    "inertia": ("--inertia", "rotational inertia", "kg m^2"),
    "hinge_radius": ("--hinge-radius", "hinge radius R", "m"),
    "limb_length": ("--limb-length", "limb length l", "m"),
    "mu": ("--mu", "friction coefficient", "-"),
    "eps": ("--eps", "friction regularisation speed", "m/s"),
}


def add_robot_file_argument(p: Any, use: str = "the robot options given override its values") -> None:
    """``--robot FILE``: a robot of one's own, read when the options are parsed; ``use`` says
    what the command does with it."""
    p.add_argument(
        "--robot",
        type=robot_file,
        metavar="FILE",
        help=f"the robot's parameters from this JSON file (Robot.save_json; keys left out are the paper's); {use} (default: the paper's robot)",
    )


def add_robot_option(p: Any, dest: str) -> None:
    """The robot parameter ``dest`` (a key of :data:`ROBOT_OPTIONS`) as a flag [SI], > 0; it
    overrides ``--robot``'s value when given."""
    flag, what, unit = _ROBOT_FLAGS[dest]
    default = getattr(Robot(), ROBOT_OPTIONS[dest])
    p.add_argument(flag, type=positive_float, help=f"{what} [{unit}] (default {default}, or --robot's)")


def add_robot_arguments(p: argparse.ArgumentParser) -> None:
    """Robot parameters as flags (SI): ``--robot FILE`` and each parameter, which overrides the
    file's value when given (default the paper's robot)."""
    g = p.add_argument_group("robot (SI units; defaults are the paper's robot, or --robot's)")
    add_robot_file_argument(g)
    for dest in ROBOT_OPTIONS:
        add_robot_option(g, dest)


def robot_from_args(a: argparse.Namespace, options: Sequence[str] = tuple(ROBOT_OPTIONS)) -> Robot:
    """The robot of ``--robot FILE`` (default the paper's) with each robot option of ``options``
    (dests) that was given in its place, and ``--limbs`` (where the command has it)."""
    base: Robot = getattr(a, "robot", None) or Robot()
    changes = {ROBOT_OPTIONS[dest]: getattr(a, dest) for dest in options if getattr(a, dest, None) is not None}
    if getattr(a, "limbs", None) is not None:
        changes["n_limbs"] = a.limbs
    return base.replace(**changes) if changes else base


def add_limbs_argument(p: Any) -> None:
    """``--limbs N``: a radially symmetric robot of N limbs (3..12), otherwise the paper's (or
    ``--robot``'s) robot; it overrides ``--robot``'s count when given."""
    p.add_argument(
        "--limbs",
        type=int_in(MIN_LIMBS, MAX_LIMBS),
        metavar="N",
        help=f"number of limbs N ({MIN_LIMBS} to {MAX_LIMBS}) of a radially symmetric robot, limb i at 360 (i - 1) / N deg (default 3, or --robot's)",
    )


# ---------------------------------------------------------------- integrator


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


# ---------------------------------------------------------------- wind and the simulated plant


def add_wind_arguments(p: argparse.ArgumentParser, field: bool = False) -> None:
    """``--wind-speed`` and ``--wind-dir``; with ``field``, also the flow's gradient, turbulence
    and the body's drag area (:class:`tripedal.turbulence.WindField`)."""
    speed = "wind speed at the origin" if field else "uniform wind speed"
    p.add_argument("--wind-speed", type=non_negative_float, default=0.0, help=f"{speed} [m/s] (default 0)")
    p.add_argument("--wind-dir", type=finite_float, default=0.0, help="direction the wind blows towards [deg from +x] (default 0)")
    if not field:
        return
    p.add_argument(
        "--wind-gradient",
        type=finite_float,
        default=0.0,
        help="relative change of the wind speed per metre downstream of the origin [1/m] (default 0)",
    )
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


def add_perfect_argument(p: argparse.ArgumentParser) -> None:
    """``--perfect``: the simulated plant without imperfections."""
    p.add_argument("--perfect", action="store_true", help="switch every plant imperfection off")


def add_plant_arguments(p: argparse.ArgumentParser) -> None:
    """``--latency``, ``--cycles-per-command``, ``--continuous`` and ``--gap`` of the simulated plant."""
    from ..command import HOST_GAP_S

    p.add_argument("--latency", type=int_in(0, MAX_LATENCY), default=0, help=f"command latency [periods], at most {MAX_LATENCY} (default 0)")
    p.add_argument("--cycles-per-command", type=positive_int, default=1, help="actuation cycles per command (default 1)")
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


def imperfections_from_args(a: argparse.Namespace) -> Any:
    """The :class:`~tripedal.plant.Imperfections` of ``--perfect`` and ``--latency``."""
    from ..plant import Imperfections

    return Imperfections.none() if a.perfect else Imperfections(command_latency=a.latency)


# ---------------------------------------------------------------- controller, path, map, limits


def add_controller_argument(p: argparse.ArgumentParser) -> None:
    """``--controller basic|pi|mpc`` (any case)."""
    p.add_argument(
        "--controller",
        type=controller_name,
        choices=CONTROLLERS,
        default="pi",
        help="basic: position update only; pi: the paper's PI (15 deg/cm, 1 deg/(cm s)); mpc: model-predictive (default pi)",
    )


def add_pi_arguments(p: argparse.ArgumentParser) -> None:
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


def check_pi_only(a: argparse.Namespace) -> None:
    """Refuses a PI option with another controller."""
    for flag in ("--adaptive-friction", "--escape-stalls"):
        if getattr(a, flag[2:].replace("-", "_")) and a.controller != "pi":
            raise InvalidParameterError.of(flag, True, "only with --controller pi")


def add_mpc_time_weight_argument(p: argparse.ArgumentParser) -> argparse.Action:
    """``--mpc-time-weight`` (default :data:`MPC_TIME_WEIGHT`); returns its action."""
    return p.add_argument(
        "--mpc-time-weight",
        type=non_negative_float,
        default=MPC_TIME_WEIGHT,
        help=f"mpc: weight of the distance to go against cross-track error [-] (default {MPC_TIME_WEIGHT:g})",
    )


def path_of(spec: str) -> Any:
    """The path of ``--path``; a bad spec is blamed on ``--path`` (a file's problem names the file)."""
    from ..paths import path_from_spec

    try:
        return path_from_spec(spec)
    except InvalidParameterError as e:
        raise InvalidParameterError(f"--path {spec}: {e}", "--path", spec, e.allowed) from None


def named_map(a: argparse.Namespace, cycles: int, n_limbs: int = 3) -> Any:
    """The map ``--map`` names (``command``: the shipped command map of ``cycles`` cycles per
    command; ``steady``: the shipped steady map; else a .npz file, which must be the map of a
    robot of ``n_limbs`` limbs), or None after saying why a file could not be read or does not
    fit. A map file made for other commands than those that run (``cycles`` per command) is
    used, with a note on stderr."""
    from ..gait_map import GaitMap, default_command_map, default_gait_map

    if a.map == "steady":
        return default_gait_map()
    if a.map == "command":
        return default_command_map(cycles)
    try:
        gait_map = GaitMap.load(a.map)
    except DataFileError as e:
        fail(f"tripedal {a.command}: error: --map {e}")
        return None
    if gait_map.n_limbs != n_limbs:
        made = f"the map of a {gait_map.n_limbs}-limb robot"
        fail(f"tripedal {a.command}: error: --map {a.map} is {made}: allowed is a map of {n_limbs} limbs, the robot's")
        return None
    spec = gait_map.command
    if spec is None or spec.cycles != cycles:
        made = "a steady map" if spec is None else f"a map of {spec.cycles}-cycle commands"
        fail(f"tripedal {a.command}: note: --map {a.map} is {made}; the commands here run {cycles} cycles each")
    return gait_map


def add_limit_arguments(p: argparse.ArgumentParser, command: str) -> argparse.Action:
    """``--max-commands`` (default :data:`MAX_COMMANDS`; ``command`` says what one command is)
    and ``--reach-radius`` of a path following; returns the ``--max-commands`` action."""
    limit = p.add_argument(
        "--max-commands",
        type=positive_int,
        default=MAX_COMMANDS,
        help=f"most commands ({command}) before the run stops and counts as failed (default {MAX_COMMANDS})",
    )
    p.add_argument(
        "--reach-radius", type=positive_float, default=REACH_RADIUS_M, help=f"a target is reached within this distance [m] (default {REACH_RADIUS_M})"
    )
    return limit


# ---------------------------------------------------------------- output files


def output_path(a: argparse.Namespace, dest: str, suffixes: Optional[Sequence[str]]) -> Optional[Path]:
    """The output file of flag ``dest``, checked before any work starts (None if not given)."""
    value = getattr(a, dest, None)
    if value is None:
        return None
    return check.output_path("--" + dest.replace("_", "-"), value, suffixes)


def animation_path(a: argparse.Namespace) -> Optional[Path]:
    """The ``--animate`` file (.gif, or .mp4 with ffmpeg), checked before any work starts."""
    if getattr(a, "animate", None) is None:
        return None
    from ..drawing import check_animation_path

    try:
        return check_animation_path(a.animate)
    except InvalidParameterError as e:
        raise InvalidParameterError(str(e).replace("path = ", "--animate = ", 1), "--animate", e.value, e.allowed) from None
    except RuntimeError as e:
        raise InvalidParameterError(f"--animate {a.animate}: {e}", "--animate", str(a.animate), "a .gif, or an .mp4 with ffmpeg installed") from None


def add_animation_arguments(p: argparse.ArgumentParser, speed: float) -> None:
    """``--animate FILE`` and its frame rate and speed (default ``speed`` times real time)."""
    p.add_argument("--animate", metavar="FILE", help="write an animation of the robot to this .gif (or .mp4, with ffmpeg)")
    p.add_argument("--fps", type=positive_int, default=20, help="animation frames per second (default 20)")
    p.add_argument("--animation-speed", type=positive_float, default=speed, help=f"animation time over real time (default {speed:g})")


class Outputs:
    """The output files of one command, each written through a temporary file beside it that
    replaces it once complete: a write that fails (a full disk) leaves any earlier file of that
    name intact and nothing partial behind, is reported as one line naming the file, and the
    command goes on with its other outputs and exits :attr:`ExitCode.FAILED`."""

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
            fail(f"tripedal {self.command}: error: {option} {path}: {problem}")
            self.failed.append(option)
            return False
        print(f"wrote {path}{': ' + detail if isinstance(detail, str) else ''}", flush=True)
        return True

    def write_animation(self, path: Path, animate: Callable[[Path], Any]) -> bool:
        """Writes the ``--animate`` file with ``animate(tmp)``, which returns the drawing's
        :class:`~tripedal.drawing.AnimationStats` (said as "N frames in S s")."""

        def write(p: Path) -> str:
            stats = animate(p)
            return f"{stats.frames} frames in {stats.seconds:.1f} s"

        return self.write("--animate", path, write)

    def exit_code(self, code: ExitCode = ExitCode.OK) -> ExitCode:
        """``code``, or :attr:`ExitCode.FAILED` instead of OK if an output could not be written."""
        return ExitCode.FAILED if self.failed and code == ExitCode.OK else code
