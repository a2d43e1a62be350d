"""Open loop: N commands of one gait under each plant against what each map predicts (the
paper's Fig. 4 says open-loop experiments confirmed its map).

A perfect robot (the paper's, mu 0.85, no imperfections) is asked to walk towards ``--theta``
[deg, body frame at the start] for N commands without feedback, with the gait each map selects
for that direction: the steady map's (the paper's M_avg) and the command map's of the plant's
cycles per command. Each runs on the continuous plant (commands back to back, 1 cycle each),
and on the stopping plant (the firmware's way) at 1 and 2 cycles per command. The predictions:
the steady map's, one step per cycle in its direction with its (nearly zero) turn; the command
map's, one step per command in its direction, the body turning by its turn after each (each
map's row at mu 0.87, nearest the robot's: M_avg picks the gait, the row says where it goes).

    python scripts/open_loop.py --out docs/open_loop.png --json docs/open_loop.json [--commands 8]
"""

from __future__ import annotations

import argparse
import math
from typing import Any

import numpy as np

from tripedal import Robot
from tripedal._json import write_json
from tripedal.gait_map import GaitMap, default_command_map, default_gait_map
from tripedal.gaits import alpha_limb_for
from tripedal.plant import Imperfections, SimulatedPlant
from tripedal.selection import select_amplitudes

ROBOT = Robot()
PLANTS = (
    ("continuous plant, 1 cycle per command", True, 1),
    ("stopping plant, 1 cycle per command", False, 1),
    ("stopping plant, 2 cycles per command", False, 2),
)


def predicted(gm: GaitMap, theta_deg: float, steps: int, mu: float) -> np.ndarray:
    """Positions [m], shape (steps + 1, 2), that ``gm`` predicts for ``steps`` repeats of its
    unit (a command for a command map, a cycle for a steady one) of the gait it selects for
    ``theta_deg`` [deg] through its M_avg: each a step of the map's length in the map's
    direction from the heading at its start, which then turns by the map's turn (mirrored in the
    zones of negative alpha), all three from the map's row nearest ``mu`` (the robot's)."""
    limb, offset = alpha_limb_for(theta_deg)
    alpha = float(gm.alpha_for(abs(offset), clip=True))
    row = gm.for_mu(int(np.argmin(np.abs(gm.mus - mu))))
    sign = 1.0 if offset > 0.0 else -1.0
    direction = 120.0 * (limb - 1) + sign * float(row.theta_for(alpha))
    step, turn = float(row.step_for(alpha)), sign * float(row.turn_for(alpha))
    out, heading = np.zeros((steps + 1, 2)), 0.0
    for k in range(steps):
        angle = math.radians(heading + direction)
        out[k + 1] = out[k] + step * np.array([math.cos(angle), math.sin(angle)])
        heading += turn
    return out


def run(continuous: bool, cycles: int, amplitudes: tuple[float, float, float], commands: int) -> tuple[np.ndarray, np.ndarray]:
    """Every camera frame's position [m] (n, 2) and the positions at each command's end (commands + 1, 2)."""
    plant = SimulatedPlant(ROBOT, imperfections=Imperfections.none(), cycles_per_command=cycles, continuous=continuous, camera_rate=60.0)
    start = plant.observe()
    frames, ends = [[start.x, start.y]], [[start.x, start.y]]
    for _ in range(commands):
        samples = plant.execute(amplitudes)
        frames += [[s.x, s.y] for s in samples]
        ends.append([samples[-1].x, samples[-1].y])
    return np.array(frames), np.array(ends)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", required=True, help="the figure (PNG)")
    parser.add_argument("--json", help="end points and errors of every run and prediction")
    parser.add_argument("--commands", type=int, default=8, help="commands per run (default 8)")
    parser.add_argument("--theta", type=float, default=30.0, help="the asked direction [deg, body frame at the start] (default 30)")
    a = parser.parse_args()
    from tripedal.plotting import new_figure, save

    steady = default_gait_map()
    fig = new_figure(figsize=(15.0, 5.2))
    axes = fig.subplots(1, len(PLANTS))
    results: list[dict[str, Any]] = []
    for ax, (title, continuous, cycles) in zip(axes, PLANTS):
        maps = {"steady map": steady, f"command map, {cycles} cycle(s)": default_command_map(cycles)}
        for colour, (name, gm) in zip(("C0", "C3"), maps.items()):
            amplitudes = select_amplitudes(a.theta, gm)
            frames, ends = run(continuous, cycles, amplitudes, a.commands)
            unit_steps = a.commands * (cycles if gm.command is None else 1)
            guess = predicted(gm, a.theta, unit_steps, ROBOT.mu)
            ax.plot(100 * frames[:, 0], 100 * frames[:, 1], "-", color=colour, lw=0.5, alpha=0.5)
            label = f"{name}: a = ({', '.join(f'{v:.1f}' for v in amplitudes)})"
            ax.plot(100 * ends[:, 0], 100 * ends[:, 1], "o-", color=colour, ms=3, lw=1.4, label=label)
            ax.plot(100 * guess[:, 0], 100 * guess[:, 1], "--", color=colour, lw=1.2, label="  its prediction")
            d = ends[-1] - ends[0]
            went = math.degrees(math.atan2(d[1], d[0]))
            miss = float(np.hypot(*(ends[-1] - guess[-1])))
            results.append(
                {
                    "plant": title,
                    "continuous": continuous,
                    "cycles_per_command": cycles,
                    "map": name,
                    "amplitudes_deg": list(amplitudes),
                    "end_m": ends[-1].tolist(),
                    "predicted_end_m": guess[-1].tolist(),
                    "end_miss_m": miss,
                    "direction_deg": went,
                    "direction_error_deg": (went - a.theta + 180.0) % 360.0 - 180.0,
                }
            )
            print(f"{title}, {name}: went {went:.1f} deg (asked {a.theta:g}), {100 * np.hypot(*d):.1f} cm; {100 * miss:.2f} cm from its prediction")
        r = 115.0 * max(float(np.hypot(*row["end_m"])) for row in results if row["plant"] == title)
        ray = r * np.array([math.cos(math.radians(a.theta)), math.sin(math.radians(a.theta))])
        ax.plot([0, ray[0]], [0, ray[1]], ":", color="0.3", lw=1.0, label=f"asked: {a.theta:g} deg")
        ax.set_title(f"{title}", fontsize="medium")
        ax.set_xlabel("x [cm]")
        ax.set_aspect("equal", adjustable="box")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize="x-small", loc="lower right")
    axes[0].set_ylabel("y [cm]")
    lo = np.min([ax.get_xlim()[0] for ax in axes] + [ax.get_ylim()[0] for ax in axes])
    hi = np.max([ax.get_xlim()[1] for ax in axes] + [ax.get_ylim()[1] for ax in axes])
    for ax in axes:
        ax.set_xlim(lo, hi)
        ax.set_ylim(lo, hi)
    fig.suptitle(
        f"{a.commands} open-loop commands towards {a.theta:g} deg, each gait selected through one map's M_avg (perfect robot, mu {ROBOT.mu:g})\n"
        "dots: each command's end, thin: every frame; dashed: the map's prediction (its row at mu 0.87, the body turning by its turn)",
        fontsize="medium",
    )
    save(fig, a.out)
    print(f"wrote {a.out}")
    if a.json:
        write_json(a.json, {"theta_deg": a.theta, "commands": a.commands, "runs": results})
        print(f"wrote {a.json}")


if __name__ == "__main__":
    main()
