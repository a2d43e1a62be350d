"""Open loop: N commands of one gait under each plant against what each map predicts (the
paper's Fig. 4 says open-loop experiments confirmed its map).

A perfect robot (the paper's, mu 0.85, no imperfections) is asked to walk towards ``--theta``
[deg, body frame at the start] for N commands without feedback, with the gait each map selects
for that direction: the steady map's (the paper's M_avg) and the command map's of the plant's
cycles per command. Each runs on the continuous plant (commands back to back, 1 cycle each),
and on the stopping plant (the firmware's way) at 1 and 2 cycles per command; and the command map's
commands corrected for its known turn (``tripedal.selection.open_loop_commands``: each aims at
the direction minus the heading the map's turns of the commands before it have added up to).
The predictions: the steady map's, one step per cycle in its direction with its (nearly zero)
turn; the command map's, one step per command in its direction, the body turning by its turn
after each (each map's row at mu 0.87, nearest the robot's: M_avg picks the gait, the row says
where it goes).

    python scripts/open_loop.py --out docs/open_loop.png --json docs/open_loop.json [--commands 8]
"""

from __future__ import annotations

import argparse
import math
from typing import Any

import numpy as np

from tripedal import Robot
from tripedal._json import write_json
from tripedal.angles import signed_deg
from tripedal.gait_map import GaitMap, default_command_map, default_gait_map
from tripedal.gaits import alpha_limb_for
from tripedal.plant import Imperfections, SimulatedPlant
from tripedal.selection import open_loop_commands, predicted_turn_deg, select_amplitudes

ROBOT = Robot()
PLANTS = (
    ("continuous plant, 1 cycle per command", True, 1),
    ("stopping plant, 1 cycle per command", False, 1),
    ("stopping plant, 2 cycles per command", False, 2),
)


def predicted(gm: GaitMap, aims_deg: list[float], mu: float) -> np.ndarray:
    """Positions [m], shape (len(aims_deg) + 1, 2), that ``gm`` predicts for one unit each (a
    command for a command map, a cycle for a steady one) of the gaits it selects for
    ``aims_deg`` [deg, body frame at each unit's start] through its M_avg: each a step of the
    map's length in the map's direction from the heading at its start, which then turns by the
    map's turn (mirrored in the zones of negative alpha), all three from the map's row nearest
    ``mu`` (the robot's)."""
    row = gm.for_mu(int(np.argmin(np.abs(gm.mus - mu))))
    out, heading = np.zeros((len(aims_deg) + 1, 2)), 0.0
    for k, aim in enumerate(aims_deg):
        limb, offset = alpha_limb_for(aim)
        alpha = float(gm.alpha_for(abs(offset), clip=True))
        sign = 1.0 if offset > 0.0 else -1.0
        angle = math.radians(heading + 120.0 * (limb - 1) + sign * float(row.theta_for(alpha)))
        out[k + 1] = out[k] + float(row.step_for(alpha)) * np.array([math.cos(angle), math.sin(angle)])
        heading += sign * float(row.turn_for(alpha))
    return out


def run(continuous: bool, cycles: int, commands: list[tuple[float, ...]]) -> tuple[np.ndarray, np.ndarray]:
    """Every camera frame's position [m] (n, 2) and the positions at each command's end (len(commands) + 1, 2)."""
    plant = SimulatedPlant(ROBOT, imperfections=Imperfections.none(), cycles_per_command=cycles, continuous=continuous, camera_rate=60.0)
    start = plant.observe()
    frames, ends = [[start.x, start.y]], [[start.x, start.y]]
    for amplitudes in commands:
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
    fig = new_figure(figsize=(15.0, 5.4))
    axes = fig.subplots(1, len(PLANTS))
    results: list[dict[str, Any]] = []
    for ax, (title, continuous, cycles) in zip(axes, PLANTS):
        command_map = default_command_map(cycles)
        # name -> (map, the commands, the aim of each of the map's units)
        plans: dict[str, tuple[GaitMap, list[tuple[float, ...]], list[float]]] = {
            "steady map": (steady, [select_amplitudes(a.theta, steady)] * a.commands, [a.theta] * (a.commands * cycles)),
            "command map of the plant's cycles": (command_map, [select_amplitudes(a.theta, command_map)] * a.commands, [a.theta] * a.commands),
        }
        corrected = open_loop_commands(a.theta, a.commands, command_map)
        aims, heading = [], 0.0
        for _ in range(a.commands):
            aims.append(a.theta - heading)
            heading += predicted_turn_deg(aims[-1], command_map)
        plans["the same, corrected for its known turn"] = (command_map, corrected, aims)
        for colour, (name, (gm, commands, unit_aims)) in zip(("C0", "C3", "C2"), plans.items()):
            frames, ends = run(continuous, cycles, commands)
            guess = predicted(gm, unit_aims, ROBOT.mu)  # type: ignore[arg-type]  # the default robot's mu is one number
            ax.plot(100 * frames[:, 0], 100 * frames[:, 1], "-", color=colour, lw=0.5, alpha=0.5)
            ax.plot(100 * ends[:, 0], 100 * ends[:, 1], "o-", color=colour, ms=3, lw=1.4, label=name)
            ax.plot(100 * guess[:, 0], 100 * guess[:, 1], "--", color=colour, lw=1.2, label="its prediction")
            d = ends[-1] - ends[0]
            went = math.degrees(math.atan2(d[1], d[0]))
            miss = float(np.hypot(*(ends[-1] - guess[-1])))
            results.append(
                {
                    "plant": title,
                    "continuous": continuous,
                    "cycles_per_command": cycles,
                    "map": name,
                    "amplitudes_deg": [list(c) for c in commands],
                    "end_m": ends[-1].tolist(),
                    "predicted_end_m": guess[-1].tolist(),
                    "end_miss_m": miss,
                    "direction_deg": went,
                    "direction_error_deg": signed_deg(went - a.theta),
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
    axes[0].set_ylabel("y [cm]")
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=4, fontsize="small", frameon=False)
    lo = np.min([ax.get_xlim()[0] for ax in axes]), np.min([ax.get_ylim()[0] for ax in axes])
    hi = np.max([ax.get_xlim()[1] for ax in axes]), np.max([ax.get_ylim()[1] for ax in axes])
    for ax in axes:
        ax.set_xlim(lo[0], hi[0])
        ax.set_ylim(lo[1], min(hi[1], lo[1] + 0.75 * (hi[0] - lo[0])))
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
