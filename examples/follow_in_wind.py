"""Follow the 8 x 5 cm rectangle with the paper's PI controller in a 5.5 m/s wind at 25 deg.

    python examples/follow_in_wind.py [--out DIR]

The simulated robot has the closed loop's imperfections (seed 3) and a turbulent wind it does
not know about, on the drag area fitted to the paper's runs in flow (with the paper's C_d A_d =
0.02 m^2 the robot, which stops between commands, is blown off the rectangle in about half the
seeds). Writes ``follow.png`` (the path, one pose per command emphasised) and
``follow.gif``.
"""

import argparse
from pathlib import Path

import tripedal as tp
from tripedal.control import Controller, follow_path
from tripedal.paths import rectangle
from tripedal.turbulence import FITTED_DRAG_AREA_M2

parser = argparse.ArgumentParser()
parser.add_argument("--out", type=Path, default=Path("."), help="folder for the files (default .)")
out = parser.parse_args().out

wind = tp.WindField(speed=5.5, direction_deg=25.0, intensity=0.15, direction_sd_deg=5.0, drag_area_m2=FITTED_DRAG_AREA_M2)
plant = tp.SimulatedPlant(tp.Robot(), wind, tp.Imperfections(), seed=3)
result = follow_path(plant, rectangle(0.08, 0.05), Controller.pi(), max_commands=60)
print(f"{result.status}: {result.n_commands} commands, Delta = {result.delta_m:.2f} m, mean |e| = {100 * result.mean_error_m:.2f} cm")

result.plot(path=out / "follow.png", wind=wind)
stats = result.animate(out / "follow.gif", wind=wind, fps=8, speed=6.0, dpi=50)
print(f"wrote {out / 'follow.png'} and {stats.path} ({stats.frames} frames)")
