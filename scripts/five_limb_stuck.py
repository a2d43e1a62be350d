"""A five-limb robot with a stuck servo: the rectangle on the simulated plant, healthy (the PI
controller through the robot's own steady map) against limb 2 stuck at 0 deg (the PI controller
told of it, planning with the impaired map of the four free limbs' commands on a 15 deg grid).

Usage: python scripts/five_limb_stuck.py [--seeds 10] [--limb 2] [--angle 0] [--json five_limb_stuck.json]
"""

from __future__ import annotations

import argparse
import json
import statistics
from pathlib import Path

import tripedal as tp
from tripedal.control import Controller, follow_path
from tripedal.paths import rectangle
from tripedal.selection import map_selector


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=10, help="plant seeds 0..SEEDS-1 (default 10)")
    parser.add_argument("--limb", type=int, default=2, help="the stuck limb, 1..5 (default 2)")
    parser.add_argument("--angle", type=float, default=0.0, help="its angle [deg] (default 0)")
    parser.add_argument("--json", type=Path, default=Path("five_limb_stuck.json"), help="results file (default ./five_limb_stuck.json)")
    args = parser.parse_args()
    five = tp.Robot(n_limbs=5)
    stuck = {args.limb: args.angle}
    healthy_select = map_selector(tp.build_gait_map(robot=five, progress=False))
    impaired = tp.build_impaired_map(five, stuck, progress=False)  # the four free limbs on a 15 deg grid
    cover = impaired.coverage()
    gap = f"gap {cover.gap_deg:.1f} deg ({cover.gap_from_deg:.1f} to {cover.gap_to_deg:.1f} deg, body frame)"
    print(f"impaired map: {len(impaired.amplitudes_deg)} commands, {gap}")
    print(f"{'seed':>4}  {'healthy: done, Delta [m], T_c [s]':>34}  {'stuck, told: done, Delta [m], T_c [s]':>38}")
    results: dict[str, list[tuple[bool, float, float]]] = {"healthy": [], "stuck": []}
    for seed in range(args.seeds):
        row = []
        for kind in ("healthy", "stuck"):
            if kind == "healthy":
                plant = tp.SimulatedPlant(five, seed=seed)
                controller = Controller.pi(select=healthy_select)
            else:
                plant = tp.SimulatedPlant(five, imperfections=tp.Imperfections(stuck_limbs=stuck), seed=seed)
                controller = Controller.pi(impaired_map=impaired)
            run = follow_path(plant, rectangle(), controller, max_commands=200)
            done = run.status == "completed"
            results[kind].append((done, run.delta_m, run.completion_s))
            row.append(f"{'yes' if done else run.status:>10} {run.delta_m:>10.1f} {run.completion_s:>10.1f}")
        print(f"{seed:>4}  {row[0]:>34}  {row[1]:>38}", flush=True)
    for kind, rows in results.items():
        completed = [r for r in rows if r[0]]
        if completed:
            delta, t_c = statistics.mean(r[1] for r in completed), statistics.mean(r[2] for r in completed)
            print(f"{kind}: {len(completed)}/{len(rows)} completed, mean Delta {delta:.1f} m, mean T_c {t_c:.1f} s")
        else:
            print(f"{kind}: 0/{len(rows)} completed")
    table = {kind: [{"seed": s, "completed": r[0], "delta_m": r[1], "completion_s": r[2]} for s, r in enumerate(v)] for kind, v in results.items()}
    args.json.write_text(json.dumps({"stuck_limbs": stuck, "runs": table}, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
