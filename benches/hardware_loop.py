"""Timing of the hardware path against the virtual robot (prints figures; no pass/fail).

* camera round trip: request byte ``0`` -> first byte of the answer, over a pty [ms];
* virtual robot physics: one 2-cycle command with the plant imperfections [ms], which bounds
  the usable ``--speed`` (a command must simulate faster than 2 s / speed);
* host overhead per command: ready line -> next command sent, with the PI controller, at
  ``--speed 5`` [ms of wall time] (mostly the final frame's ``frame_gap``).

Run: ``python benches/hardware_loop.py``.
"""

from __future__ import annotations

import csv
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np
import serial

from tripedal import cli
from tripedal.virtual_robot import SimulatorPhysics, VirtualRobot, VirtualRobotSettings


def camera_round_trip(n: int = 200) -> list[float]:
    with VirtualRobot(VirtualRobotSettings(speed=5, seed=1)) as vr, serial.serial_for_url(vr.camera_port, baudrate=115200, timeout=1) as port:
        port.readline()
        out = []
        for _ in range(n):
            port.reset_input_buffer()
            t = time.perf_counter()
            port.write(b"0")
            port.read(1)
            out.append(1e3 * (time.perf_counter() - t))
            time.sleep(0.003)
        return out


def physics_per_command(n: int = 10) -> list[float]:
    physics = SimulatorPhysics(seed=1)
    out = []
    for _ in range(n):
        t = time.perf_counter()
        physics.command(np.zeros(6), (0, 30, -30), 2.0)
        out.append(1e3 * (time.perf_counter() - t))
    return out


def host_overhead(speed: float = 5.0) -> list[float]:
    with tempfile.TemporaryDirectory() as tmp, VirtualRobot(VirtualRobotSettings(speed=speed, seed=3)) as vr:
        log = Path(tmp) / "run.csv"
        cli.main(
            [
                "run",
                "--motor-port",
                vr.motor_port,
                "--camera-port",
                vr.camera_port,
                "--speed",
                str(speed),
                "--log",
                str(log),
                "--path",
                "rectangle:0.06,0.04",
            ]
        )
        rows = list(csv.DictReader(log.open()))
    out, ready_wall = [], None
    for r in rows:
        if r["kind"] == "ready":
            ready_wall = float(r["wall_s"])
        elif r["kind"] == "command" and ready_wall is not None:
            out.append(1e3 * (float(r["wall_s"]) - ready_wall))
    return out


def summary(name: str, values: list[float]) -> None:
    q = np.percentile(values, [10, 50, 90])
    print(f"{name:<44} median {q[1]:7.2f} ms  (p10 {q[0]:.2f}, p90 {q[2]:.2f}, n = {len(values)})")


if __name__ == "__main__":
    summary("camera round trip over a pty", camera_round_trip())
    phys = physics_per_command()
    summary("virtual-robot physics per 2 s command", phys)
    print(f"{'':<44} -> real-time factor {2000 / statistics.median(phys):.0f}: --speed above this lags")
    summary("host: ready line -> next command (speed 5)", host_overhead())
