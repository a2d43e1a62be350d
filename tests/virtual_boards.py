"""The options that connect a `tripedal` hardware subcommand (`run`, `calibrate`) to a
:class:`~tripedal.hardware.emulator.VirtualRobot` running ``speed`` times faster than real time."""

from __future__ import annotations

from tripedal.hardware.emulator import VirtualRobot


def board_args(vr: VirtualRobot, speed: float) -> list[str]:
    """Both ports, the speed, a 20 ms frame gap and a 1 s boot timeout (the boards boot at once)."""
    return ["--motor-port", vr.motor_port, "--camera-port", vr.camera_port, "--speed", str(speed), "--frame-gap", "0.02", "--boot-timeout", "1.0"]
