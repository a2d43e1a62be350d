"""One command as the firmware runs it, measured on the model: for each mu, alpha and cycles per
command, the direction, step and body turn of ``[alpha, 30, -30]`` from rest (its cycles, then
the limbs still for the host's gap), the body's speed as the limbs stop, how long and how far it
then coasts, and the steady map's direction beside it.

    python scripts/command_motion.py --out docs/command_motion.json

Prints the tables of README's "Closed-loop path following" section and docs/control.md.
"""

from __future__ import annotations

import argparse
import math

import numpy as np

from tripedal import Robot
from tripedal._json import write_json
from tripedal.command import HOST_GAP_S, simulate_commands
from tripedal.gait_map import build_gait_map
from tripedal.gaits import omnidirectional

MUS = (0.33, 0.59, 0.85, 0.87)
ALPHAS = (0.0, 10.0, 20.0, 30.0)
CYCLES = (1, 2)
#: Output spacing over the coast [s]: the rest time is resolved to this.
COAST_DT_S = 0.0005


def coast(mu: float, alpha: float, cycles: int) -> dict[str, float]:
    """One command of ``[alpha, 30, -30]`` from rest on the paper's robot at ``mu``."""
    t = cycles + np.arange(0.0, HOST_GAP_S + 1e-12, COAST_DT_S)
    (run,) = simulate_commands(Robot(mu=mu), omnidirectional(alpha), float(cycles), HOST_GAP_S, t_eval=t)
    speed = np.hypot(run.state[:, 2], run.state[:, 3])
    spin = np.abs(run.state[:, 5])
    still = np.flatnonzero((speed < 1e-5) & (spin < 1e-4))
    x, y, _, _, xi, _ = run.end
    return {
        "direction_deg": math.degrees(math.atan2(y, x)),
        "step_m": math.hypot(x, y),
        "turn_deg": math.degrees(xi),
        "speed_at_stop_m_s": float(speed[0]),
        "spin_at_stop_deg_s": math.degrees(float(spin[0])),
        "rest_after_s": float(run.t[still[0]] - cycles) if still.size else math.inf,
        "coast_m": float(math.hypot(*(run.end[0:2] - run.cycles_end[0:2]))),
        "speed_at_gap_end_m_s": float(math.hypot(run.end[2], run.end[3])),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", required=True, help="JSON of every row")
    a = parser.parse_args()
    steady = build_gait_map(mus=MUS, alphas_deg=ALPHAS, progress=False)
    rows = []
    for i, mu in enumerate(MUS):
        for j, alpha in enumerate(ALPHAS):
            for cycles in CYCLES:
                row = {"mu": mu, "alpha_deg": alpha, "cycles": cycles, **coast(mu, alpha, cycles)}
                rows.append({**row, "steady_direction_deg": float(steady.theta_deg[i, j])})
    write_json(a.out, {"gap_s": HOST_GAP_S, "rows": rows})
    print(f"one command from rest, then the limbs still for the host's {1000 * HOST_GAP_S:g} ms gap (the paper's robot)\n")
    print("| mu | alpha [deg] | 1 cycle: direction, step, turn | 2 cycles: direction, step, turn | steady map M (per cycle) |")
    print("|---|---|---|---|---|")
    for mu in MUS:
        for alpha in ALPHAS:
            one, two = (next(r for r in rows if (r["mu"], r["alpha_deg"], r["cycles"]) == (mu, alpha, c)) for c in CYCLES)
            cells = [f"{r['direction_deg']:.1f} deg, {100 * r['step_m']:.2f} cm, {r['turn_deg']:+.1f} deg" for r in (one, two)]
            print(f"| {mu:g} | {alpha:g} | {cells[0]} | {cells[1]} | {one['steady_direction_deg']:.1f} deg |")
    print("\n| mu | speed as the limbs stop [cm/s] | at rest after [ms] | coast [mm] | speed at the gap's end [m/s] |")
    print("|---|---|---|---|---|")
    for mu in MUS:
        sel = [r for r in rows if r["mu"] == mu]
        speeds = [100 * r["speed_at_stop_m_s"] for r in sel]
        rests = [1000 * r["rest_after_s"] for r in sel]
        coasts = [1000 * r["coast_m"] for r in sel]
        print(
            f"| {mu:g} | {min(speeds):.1f} to {max(speeds):.1f} | {min(rests):.1f} to {max(rests):.1f} | {min(coasts):.2f} to {max(coasts):.2f} | "
            f"< {max(r['speed_at_gap_end_m_s'] for r in sel):.0e} |"
        )
    print(f"\nwrote {a.out}")


if __name__ == "__main__":
    main()
