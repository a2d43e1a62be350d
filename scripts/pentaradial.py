"""Animates a five-limb (pentaradial) robot walking straight, for the README.

The robot is the paper's (mass, inertia, hinge radius, limb length, mu) with five limbs hinged
every 72 deg; the gait keeps limb 1 idle and swings the two limbs on each side of it together,
mirror-symmetric about limb 1's axis: ``(0, 40, 40, -40, -40)`` deg at 1 Hz, which walks
towards the idle limb (+x) without turning. (This kind of gait, one amplitude on every limb
of a side, walks for an odd number of limbs only: with an even number, each limb also has a
mirror image across the robot's y axis, and the gait is then its own front-back mirror half a
cycle later, so it makes no headway: 0.000 cm per cycle for four and six limbs.) Prints the
step per cycle beside the three-limb robot's mirror gait of the same amplitude,
``(0, 40, -40)``. The README's copy is rebuilt from the repository root with
``python scripts/pentaradial.py --gif docs/pentaradial.gif``.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

import tripedal as tp

#: The five-limb gait [deg]: limb 1 idle, limbs 2, 3 and 5, 4 swinging in mirror image.
FIVE_LIMB_GAIT = tp.Gait((0.0, 40.0, 40.0, -40.0, -40.0))


def step_per_cycle(robot: tp.Robot, gait: tp.Gait, cycles: int = 6) -> tuple[float, float]:
    """(step [cm], heading change [deg]) per cycle after the first, averaged over ``cycles``."""
    traj = tp.simulate(robot, gait, float(cycles), t_eval=[1.0, float(cycles)]).raise_for_status()
    d = traj.state[1] - traj.state[0]
    return 100.0 * float(np.hypot(d[0], d[1])) / (cycles - 1), float(np.degrees(d[4])) / (cycles - 1)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--gif", type=Path, default=Path("pentaradial.gif"), help="animation to write (default pentaradial.gif here)")
    parser.add_argument("--cycles", type=int, default=5, help="actuation cycles drawn (default 5)")
    a = parser.parse_args()
    robot = tp.Robot(n_limbs=5)
    for name, r, g in (("five limbs", robot, FIVE_LIMB_GAIT), ("three limbs", tp.Robot(), tp.Gait((0.0, 40.0, -40.0)))):
        step, turn = step_per_cycle(r, g)
        print(f"{name}, a = {g.amplitudes_deg} deg: {step:.3f} cm per cycle, {turn:+.2e} deg per cycle")
    start = time.perf_counter()
    t_end = float(a.cycles)
    traj = tp.simulate(robot, FIVE_LIMB_GAIT, t_end, t_eval=np.linspace(0.0, t_end, 50 * a.cycles + 1)).raise_for_status()
    stats = traj.animate(a.gif, fps=10, dpi=80, figsize=(4.2, 4.2), title="five limbs, gait (0, 40, 40, −40, −40) deg, 1 Hz")
    print(f"wrote {a.gif}: {stats.frames} frames, {stats.size_bytes / 1024:.0f} KiB in {time.perf_counter() - start:.1f} s")


if __name__ == "__main__":
    main()
