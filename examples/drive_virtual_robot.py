"""Drive the virtual robot over its serial protocol with the closed-loop controller (POSIX).

    python examples/drive_virtual_robot.py [--out DIR]

The virtual robot emulates the authors' two Arduino boards on pseudo-terminals (here 25 times
faster than real time); ``HardwarePlant`` drives it exactly as it would drive the real robot.
Follows a 4 x 3 cm rectangle from where the robot stands; writes ``run.csv`` (the log, replaced
if it exists) and ``run.png``.
"""

import argparse
from pathlib import Path

from tripedal.control import Controller, follow_path
from tripedal.hardware import HardwarePlant, HardwareSettings, RunLog, plot_run
from tripedal.paths import rectangle
from tripedal.hardware.emulator import VirtualRobot, VirtualRobotSettings

parser = argparse.ArgumentParser()
parser.add_argument("--out", type=Path, default=Path("."), help="folder for the files (default .)")
out = parser.parse_args().out

speed = 25.0
host = HardwareSettings(speed=speed, frame_gap=0.02, boot_timeout=0.5)
# A real run's log is never overwritten; this example replaces its own from a previous run (the
# file is created, or replaced, once the plant has locked both ports).
with VirtualRobot(VirtualRobotSettings(speed=speed, seed=3)) as robot, RunLog(out / "run.csv", overwrite=True, defer=True) as log:
    with HardwarePlant(robot.motor_port, robot.camera_port, host, log=log) as plant:
        start = plant.observe()
        path = rectangle(0.04, 0.03).translated((start.x, start.y))
        for i, (tx, ty) in enumerate(path.targets):  # so that plot_run can draw them
            log.write("target", target=i + 1, target_x_m=float(tx), target_y_m=float(ty))
        result = follow_path(plant, path, Controller.pi(), max_commands=25)
print(f"{result.status}: {result.message}; {result.n_commands} commands")
print(f"wrote {plot_run(out / 'run.csv', out / 'run.png')}")
