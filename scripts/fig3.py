"""Reproduces the paper's Fig. 3 (translation and rotation validation) in simulation.

Writes ``fig3.png`` in the current folder (paths with snapshots of the robot, x against time for
translation, heading against time for rotation) and, with ``--gif``, ``translation.gif``, the
animation of the translation gait. The README's copies are rebuilt from the repository root with
``python scripts/fig3.py --out docs/fig3.png --gif docs/translation.gif``.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

import tripedal as tp
from tripedal.figures import FIG3_TRANSLATION, fig3


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("fig3.png"), help="figure to write (default fig3.png here)")
    parser.add_argument("--cycles", type=int, default=8, help="actuation cycles of each gait (default 8)")
    parser.add_argument("--gif", type=Path, nargs="?", const=Path("translation.gif"), help="also write the animation (default translation.gif here)")
    a = parser.parse_args()
    start = time.perf_counter()
    fig3(a.out, cycles=a.cycles)
    print(f"wrote {a.out} in {time.perf_counter() - start:.1f} s")
    if a.gif:
        robot = tp.Robot()
        traj = tp.simulate(robot, FIG3_TRANSLATION, 6.0, t_eval=np.linspace(0.0, 6.0, 601), rtol=1e-8, atol=1e-10)
        stats = traj.animate(a.gif, robot, FIG3_TRANSLATION, fps=12, dpi=80, figsize=(4.2, 4.2), title="translation gait (0, 30, −30) deg, 1 Hz")
        print(f"wrote {a.gif}: {stats.frames} frames, {stats.size_bytes / 1024:.0f} KiB, {stats.fps_written:.1f} frames/s written")


if __name__ == "__main__":
    main()
