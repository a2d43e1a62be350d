"""Accuracy of ``tripedal calibrate`` against the virtual robot (prints the README's table).

For the imperfect robot (seed 11, mu 0.45) and the same robot without imperfections, with 3 and 6
commands per alpha, over real pyserial at speed 25: the worst difference between the calibrated
map and the robot's true map (each limb's direction from rest, averaged over the limbs the
calibration used), the fitted mu, the mean direction error of a 24-direction sweep driven with
the calibrated map, with the shipped 2-cycle command map (what the hardware path uses without a
calibration) and with the shipped steady map, and the calibration's mean correction of the
command map and of the steady map (|calibrated - shipped| over the alphas). Run:
``python benches/calibration_accuracy.py``.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

from tripedal import Robot, default_gait_map
from tripedal.angles import signed_deg
from tripedal.gait_map import default_command_map
from tripedal.hardware import HardwarePlant, HardwareSettings
from tripedal.hardware.calibrate import CalibrationSettings, calibrate
from tripedal.hardware.emulator import SimulatorPhysics, VirtualRobot, VirtualRobotSettings
from tripedal.plant import Imperfections

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
from true_directions import direction_error_deg, map_theta_deg

SPEED = 25.0
HOST = HardwareSettings(speed=SPEED, frame_gap=0.02, boot_timeout=2.0, ready_margin=5.0, pose_timeout=5.0)


def one(perfect: bool, commands_per_alpha: int) -> str:
    physics = SimulatorPhysics(Robot(mu=0.45), Imperfections.none() if perfect else None, seed=11)
    started = time.perf_counter()
    with (
        VirtualRobot(VirtualRobotSettings(speed=SPEED, seed=11, start=(0.45, 0.2, 0.3)), physics) as vr,
        HardwarePlant(vr.motor_port, vr.camera_port, HOST) as plant,
    ):
        cal = calibrate(plant, CalibrationSettings(commands_per_alpha=commands_per_alpha))
    if not cal.completed or cal.gait_map is None or cal.friction is None:
        return f"calibration did not complete: {cal.message}"
    worst = max(
        abs(signed_deg(float(cal.gait_map.theta_avg_deg[i]) - map_theta_deg(physics, alpha, cal.limbs[i]))) for i, alpha in enumerate(cal.alphas_deg)
    )
    command, steady = default_command_map(2), default_gait_map()
    correction = [float(np.mean(np.abs(cal.gait_map.theta_avg_deg - m.theta_for(cal.alphas_deg)))) for m in (command, steady)]
    return (
        f"calibrated - true map, worst alpha {worst:.2f} deg; fitted mu {cal.friction.mu:.2f}; sweep error "
        f"{direction_error_deg(physics, cal.gait_map):.1f} deg calibrated, {direction_error_deg(physics, command):.1f} deg shipped command map, "
        f"{direction_error_deg(physics, steady):.1f} deg shipped steady map; mean correction {correction[0]:.1f} deg of the command map, "
        f"{correction[1]:.1f} deg of the steady map ({cal.commands} commands, {time.perf_counter() - started:.0f} s at speed {SPEED:g})"
    )


def main() -> None:
    for perfect in (False, True):
        for n in (3, 6):
            print(f"{'perfect' if perfect else 'imperfect (seed 11)':20} {n} per alpha: {one(perfect, n)}", flush=True)


if __name__ == "__main__":
    main()
