"""Timing of the hardware path against the virtual robot (prints figures; no pass/fail).

* camera round trip: request byte ``0`` -> first byte of the answer, over a pty [ms];
* virtual robot physics: one 2-cycle command with the plant imperfections [ms], which bounds
  the usable ``--speed`` (a command must simulate faster than 2 s / speed);
* host overhead per command: ready line -> next command sent, at ``--speed 5`` [ms of wall
  time], with the PI controller (mostly the final frame's ``frame_gap``) without and with
  ``--live``, and with ``--controller mpc`` (which adds its decision; three runs each);
* pose estimator: one frame of 255 blocks (the most a Pixy2 reports), with and without the
  last pose, and the exhaustive search over every triangle it replaced [ms];
* CPU of a whole ``tripedal run`` process (rectangle 6 x 4 cm, virtual robot in another
  process at speed 1) [% of one core, start-up included].

Run: ``python benches/hardware_loop.py``.
"""

from __future__ import annotations

import csv
import math
import os
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import serial

from tripedal import cli
from tripedal.hardware import Block, HardwareSettings, estimate_pose
from tripedal.hardware.emulator import SimulatorPhysics, VirtualRobot, VirtualRobotSettings

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
from reference_pose import exhaustive_residual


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


def host_overhead(speed: float = 5.0, live: bool = False, controller: str = "pi") -> list[float]:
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
                "--controller",
                controller,
                *(["--live"] if live else []),
            ]
        )
        rows = list(csv.DictReader(log.open()))
    # from the ready line's arrival to the command's send, both on the host's clock (t_s is plant
    # time, speed times the host's): the row of a ready line is written once it is settled
    out, ready_t = [], None
    for r in rows:
        if r["kind"] == "ready" and r["completed"] == "1":
            ready_t = float(r["t_s"])
        elif r["kind"] == "command" and ready_t is not None:
            out.append(1e3 * (float(r["t_s"]) - ready_t) / speed)
    return out


def crowded_frame(n: int = 255, seed: int = 0) -> list[Block]:
    """The robot's three markers at (0.3 m, 0.2 m) among n - 3 random blocks."""
    s = HardwareSettings()
    rng = np.random.default_rng(seed)
    out = []
    for k in range(3):
        a = 0.4 + 2 * math.pi * k / 3
        x, y = 0.3 + 0.05 * math.cos(a), 0.2 + 0.05 * math.sin(a)
        out.append(Block(2 if k == 0 else 1, round(x / s.metres_per_px), round(s.y_flip_px - y / s.metres_per_px)))
    return out + [Block(int(rng.integers(1, 4)), int(rng.integers(0, 316)), int(rng.integers(0, 208))) for _ in range(n - 3)]


def pose_times(n: int = 20) -> dict[str, list[float]]:
    frame = crowded_frame()
    out: dict[str, list[float]] = {"near": [], "cap": [], "exhaustive": []}
    for _ in range(n):
        t = time.perf_counter()
        estimate_pose(frame, near=(0.31, 0.19))
        out["near"].append(1e3 * (time.perf_counter() - t))
        t = time.perf_counter()
        estimate_pose(frame)
        out["cap"].append(1e3 * (time.perf_counter() - t))
    for _ in range(2):
        t = time.perf_counter()
        exhaustive_residual(frame)
        out["exhaustive"].append(1e3 * (time.perf_counter() - t))
    return out


def run_cpu() -> tuple[float, float]:
    """(wall [s], CPU [s]) of one ``tripedal run`` process against a virtual robot in another."""
    vr = subprocess.Popen([sys.executable, "-m", "tripedal.cli", "virtual-robot", "--speed", "1", "--seed", "3"], stdout=subprocess.PIPE, text=True)
    assert vr.stdout is not None
    motor, camera = vr.stdout.readline().split()[-1], vr.stdout.readline().split()[-1]
    with tempfile.TemporaryDirectory() as tmp:
        t = time.monotonic()
        run = subprocess.Popen(
            [
                sys.executable,
                "-m",
                "tripedal.cli",
                "run",
                "--motor-port",
                motor,
                "--camera-port",
                camera,
                "--path",
                "rectangle:0.06,0.04",
                "--log",
                f"{tmp}/run.csv",
            ],
            stdout=subprocess.DEVNULL,
        )
        _, _, usage = os.wait4(run.pid, 0)
        wall = time.monotonic() - t
    vr.send_signal(signal.SIGINT)
    vr.wait()
    return wall, usage.ru_utime + usage.ru_stime


def summary(name: str, values: list[float]) -> None:
    q = np.percentile(values, [10, 50, 90])
    print(f"{name:<44} median {q[1]:7.2f} ms  (p10 {q[0]:.2f}, p90 {q[2]:.2f}, max {max(values):.2f}, n = {len(values)})")


if __name__ == "__main__":
    summary("camera round trip over a pty", camera_round_trip())
    phys = physics_per_command()
    summary("virtual-robot physics per 2 s command", phys)
    print(f"{'':<44} -> real-time factor {2000 / statistics.median(phys):.0f}: --speed above this lags")
    summary("host: ready line -> next command (speed 5)", [v for _ in range(3) for v in host_overhead()])
    summary("the same with --live (PNG every second)", [v for _ in range(3) for v in host_overhead(live=True)])
    summary("the same with --controller mpc", [v for _ in range(3) for v in host_overhead(controller="mpc")])
    poses = pose_times()
    summary("pose, 255 blocks, last pose known", poses["near"])
    summary("pose, 255 blocks, no last pose (max_blocks)", poses["cap"])
    summary("pose, 255 blocks, every triangle (replaced)", poses["exhaustive"])
    wall, cpu = run_cpu()
    print(f"{'tripedal run, speed 1, rectangle 6 x 4 cm':<44} {100 * cpu / wall:.1f} % of a core ({cpu:.2f} s CPU in {wall:.1f} s)")
