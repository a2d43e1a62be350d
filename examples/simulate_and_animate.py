"""Simulate the translation gait, draw the robot at one instant, and animate the run.

    python examples/simulate_and_animate.py [--out DIR]

Writes ``robot.png`` (the robot at t = 2.25 s: limbs, feet coloured stick/slip, friction
arrows), ``trajectory.png`` (path, position and heading against time) and ``walk.gif``.
"""

import argparse
from pathlib import Path

import numpy as np

import tripedal as tp

parser = argparse.ArgumentParser()
parser.add_argument("--out", type=Path, default=Path("."), help="folder for the files (default .)")
out = parser.parse_args().out

robot = tp.Robot()  # the paper's robot, mu 0.85
gait = tp.Gait(amplitudes_deg=(0, 30, -30), frequency=1.0)  # walks towards the idle limb 1
wind = tp.Wind(speed=3.0, direction_deg=90.0)  # 3 m/s towards +y
traj = tp.simulate(robot, gait, t_end=4.0, t_eval=np.linspace(0, 4, 401), wind=wind).raise_for_status()
print(f"after 4 cycles: x = {100 * traj.position[-1, 0]:.2f} cm, y = {100 * traj.position[-1, 1]:.2f} cm")

traj.draw(2.25, robot, gait, wind, path=out / "robot.png")
traj.plot(path=out / "trajectory.png")
stats = traj.animate(out / "walk.gif", robot, gait, wind, fps=10, dpi=60)
print(f"wrote {stats.path}: {stats.frames} frames at {stats.fps_written:.0f} frames/s, {stats.size_bytes // 1024} KiB")
