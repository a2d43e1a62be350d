"""``tripedal virtual-robot``: both boards emulated on two pseudo-terminals, backed by the
simulator, until Ctrl-C; and its ``--fault NAME=VALUE`` parser."""

from __future__ import annotations

import argparse
import typing
from collections.abc import Sequence
from typing import Any

import numpy as np

from ..exceptions import InvalidParameterError
from .argtypes import non_negative_int, surface_spec, triple
from .exits import ExitCode
from .options import SURFACE_HELP, add_robot_file_argument, add_robot_option, robot_from_args

__all__ = ["cmd_virtual_robot", "fault_values", "parse_fault", "register_virtual_robot"]


def parse_fault(text: str) -> tuple[str, str]:
    """An argparse type: ``NAME=VALUE``, both stripped."""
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


def register_virtual_robot(sub: Any) -> None:
    """Adds ``virtual-robot`` to the subcommands ``sub``."""
    p = sub.add_parser("virtual-robot", help="emulate both boards on two pseudo-terminals, backed by the simulator, until Ctrl-C")
    p.add_argument("--speed", type=float, default=1.0, help="times faster than real time (default 1)")
    p.add_argument("--seed", type=non_negative_int, default=0, help="seed of the pixel noise and the robot's imperfections (default 0)")
    p.add_argument(
        "--start", type=triple, default=[0.30, 0.20, 0.0], help="initial pose x [m], y [m], xi [deg] in the camera frame (default 0.30,0.20,0)"
    )
    p.add_argument("--noise-px", type=float, default=0.5, help="marker pixel noise, standard deviation [px] (default 0.5)")
    p.add_argument("--missing-rate", type=float, default=0.02, help="chance a marker is missing from a frame (default 0.02)")
    p.add_argument("--extra-rate", type=float, default=0.02, help="chance a frame has 1-2 spurious blocks (default 0.02)")
    add_robot_file_argument(p, "--mu and --eps override its values")
    add_robot_option(p, "mu")
    add_robot_option(p, "eps")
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


def cmd_virtual_robot(a: argparse.Namespace) -> ExitCode:
    """Runs ``tripedal virtual-robot`` until Ctrl-C or SIGTERM."""
    import signal

    from ..hardware.emulator import SimulatorPhysics, VirtualFaults, VirtualRobot, VirtualRobotSettings
    from ..hardware.settings import three_limbed
    from ..plant import Imperfections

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
        three_limbed("--robot", robot_from_args(a, ("mu", "eps"))),
        imperfections=Imperfections.none() if a.perfect else None,
        seed=a.seed,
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
    return ExitCode.OK
