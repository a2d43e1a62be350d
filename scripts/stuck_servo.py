"""The robot with a failed servo: the map of the commands left, the rectangle followed with the
fault known and with it diagnosed, and the stuck angles at which it stops being possible.

What it measures (the simulated stopping plant at 1 cycle per command, the default
imperfections, no wind, the paper's PI gains; limb 2 stuck at 0 deg unless said otherwise):

* the coverage of the impaired map (every amplitude pair on limbs 1 and 3 from -30 to 30 deg in
  5 deg steps; one 1-cycle command from rest each, the follower's command), and for comparison
  the same commands as steady gaits (10 cycles, the last 8 averaged): directions reached by a
  step of at least a fifth of the longest, the largest gap, the largest turn per cycle;
* per plant seed: the healthy robot, the stuck robot with the controller told of the fault
  (``Controller.pi(stuck_limbs=...)``), not told (the plain PI) and diagnosing it
  (``Controller.pi(diagnose=True)``): status, Delta, T_c, commands, when the fault was noticed;
* false alarms of the diagnosing controller on healthy robots (whole rectangle);
* the stuck angles swept for each limb, the controller told: completed runs of the seeds.

    python scripts/stuck_servo.py --out docs            # docs/stuck_servo.json and docs/stuck_servo.png (about 20 min on 2 cores)
    python scripts/stuck_servo.py --quick               # 3 seeds, a coarse sweep
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path
from typing import Any, Optional

import numpy as np

from tripedal import Gait, Robot
from tripedal._json import write_json
from tripedal.angles import circular_mean_deg
from tripedal.command import stuck_gait
from tripedal.control import Controller, FollowResult, follow_path
from tripedal.gait_map import ImpairedMap, build_impaired_map, process_pool
from tripedal.gait_map.impaired import MIN_STEP_FRACTION, command_grid
from tripedal.gait_map.maps import MapSweep
from tripedal.gait_map.runner import cycle_measures
from tripedal.paths import rectangle
from tripedal.plant import Imperfections, SimulatedPlant

STUCK = {2: 0.0}


def largest_gap(directions_deg: np.ndarray) -> tuple[float, float, float]:
    """(gap [deg], from [deg], to [deg]) of the largest empty arc between ``directions_deg``."""
    d = np.sort(np.mod(directions_deg, 360.0))
    gaps = np.diff(np.append(d, d[0] + 360.0))
    k = int(np.argmax(gaps))
    return float(gaps[k]), float(d[k]), float(np.mod(d[k] + gaps[k], 360.0))


def steady_coverage(robot: Robot) -> dict[str, float]:
    """The impaired map's commands run as steady gaits (10 cycles, 2 transient) through the
    maps' runner: the largest gap of the directions with a step of at least a fifth of the
    longest, and the largest turn per cycle."""
    commands = command_grid(np.arange(-30.0, 31.0, 5.0), STUCK, 3)
    gaits = [stuck_gait(Gait(tuple(row)), STUCK) for row in commands]
    states, status, _, _ = MapSweep(progress=False)._run([robot] * len(gaits), gaits, "steady gaits")
    assert np.all(status == 0)
    theta, step, turn = cycle_measures(states)
    theta_mean, step_mean, turn_mean = circular_mean_deg(theta[:, 2:]), step[:, 2:].mean(axis=1), turn[:, 2:].mean(axis=1)
    keep = step_mean >= MIN_STEP_FRACTION * step_mean.max()
    gap, start, end = largest_gap(theta_mean[keep])
    return {"gap_deg": gap, "gap_from_deg": start, "gap_to_deg": end, "max_turn_deg_per_cycle": float(np.abs(turn_mean).max())}


def follow(seed: int, stuck: Optional[dict[int, float]], controller: Controller) -> FollowResult:
    plant = SimulatedPlant(imperfections=Imperfections(stuck_limbs=stuck or {}), seed=seed)
    return follow_path(plant, rectangle(), controller)


def summary(r: FollowResult) -> dict[str, Any]:
    return {"status": r.status, "delta_m": r.delta_m, "completion_s": r.completion_s, "commands": r.n_commands}


def seeds_table(seeds: int) -> tuple[list[dict[str, Any]], dict[str, FollowResult]]:
    rows, shown = [], {}
    for seed in range(seeds):
        healthy = follow(seed, None, Controller.pi())
        told = follow(seed, STUCK, Controller.pi(stuck_limbs=STUCK))
        not_told = follow(seed, STUCK, Controller.pi())
        diagnosing = Controller.pi(diagnose=True)
        diagnosed = follow(seed, STUCK, diagnosing)
        found = diagnosing.diagnoses[0] if diagnosing.diagnoses else None
        final = diagnosing.diagnosis
        row = {
            "seed": seed,
            "healthy": summary(healthy),
            "stuck_told": summary(told),
            "stuck_not_told": summary(not_told),
            "stuck_diagnose": {
                **summary(diagnosed),
                "noticed_after_commands": None if found is None else found.command,
                "limb": None if found is None else found.limb,
                "angle_deg": None if found is None else found.angle_deg,
                "final_limb": None if final is None else final.limb,
                "final_angle_deg": None if final is None else final.angle_deg,
                "revisions": max(len(diagnosing.diagnoses) - 1, 0),
            },
        }
        rows.append(row)
        if seed == 0:
            shown = {"healthy": healthy, "stuck, controller told": told, "stuck, not told": not_told, "stuck, diagnosed": diagnosed}
        print(
            f"seed {seed}: healthy {healthy.delta_m:.1f} m {healthy.completion_s:.1f} s; told {told.status} {told.delta_m:.1f} m "
            f"{told.completion_s:.1f} s; not told {not_told.status}; diagnose {diagnosed.status} {diagnosed.delta_m:.1f} m "
            f"{diagnosed.completion_s:.1f} s, noticed {None if found is None else (found.command, found.limb, found.angle_deg)}",
            flush=True,
        )
    return rows, shown


def false_alarms(seeds: int) -> list[dict[str, Any]]:
    out = []
    for seed in range(seeds):
        c = Controller.pi(diagnose=True)
        r = follow(seed, None, c)
        found = c.diagnoses[0] if c.diagnoses else None
        out.append({**summary(r), "seed": seed, "alarm_after_commands": None if found is None else found.command})
    print(f"false alarms on healthy robots: {sum(row['alarm_after_commands'] is not None for row in out)} of {seeds}", flush=True)
    return out


def sweep_cell(limb: int, angle: float, seeds: int) -> dict[str, Any]:
    """The told controller on ``seeds`` plants with ``limb`` stuck at ``angle`` [deg]."""
    stuck = {limb: angle}
    runs = [follow(seed, stuck, Controller.pi(stuck_limbs=stuck)) for seed in range(seeds)]
    done = [r for r in runs if r.completed]
    return {
        "limb": limb,
        "angle_deg": angle,
        "completed": len(done),
        "of": seeds,
        "statuses": [r.status for r in runs],
        "delta_m": float(np.mean([r.delta_m for r in done])) if done else math.nan,
        "completion_s": float(np.mean([r.completion_s for r in done])) if done else math.nan,
    }


def angle_sweep(angles: list[float], seeds: int, workers: int) -> list[dict[str, Any]]:
    cells = [(limb, angle) for limb in (1, 2, 3) for angle in angles]
    with process_pool(workers) as pool:  # spawned: a forked child of a process with Rust threads can hang
        out = list(pool.map(sweep_cell, *zip(*cells), [seeds] * len(cells)))
    for row in out:
        print(
            f"limb {row['limb']} at {row['angle_deg']:g} deg: {row['completed']}/{seeds} completed, "
            f"Delta {row['delta_m']:.1f} m, T_c {row['completion_s']:.1f} s",
            flush=True,
        )
    return out


def figure(path: Path, impaired: ImpairedMap, shown: dict[str, FollowResult], sweep: list[dict[str, Any]]) -> None:
    from tripedal.plotting import new_figure, save

    fig = new_figure(figsize=(16.0, 5.4))
    ax_map, ax_paths, ax_sweep = fig.subplots(1, 3)
    d = 100.0 * impaired.displacements_m()
    cover = impaired.coverage()
    ax_map.scatter(d[:, 0], d[:, 1], s=10, c=impaired.turns_deg(), cmap="coolwarm", vmin=-5, vmax=5)
    r = 1.1 * float(np.hypot(d[:, 0], d[:, 1]).max())
    wedge = np.radians(np.linspace(cover.gap_from_deg, cover.gap_from_deg + cover.gap_deg, 50))
    ax_map.fill(np.r_[0, r * np.cos(wedge), 0], np.r_[0, r * np.sin(wedge), 0], color="0.85", zorder=0, label=f"gap: {cover.gap_deg:.0f} deg")
    for limb, angle in ((1, 0.0), (2, 120.0), (3, 240.0)):
        a = math.radians(angle)
        ax_map.annotate(
            f"limb {limb}" + (" (stuck)" if limb in impaired.stuck_limbs else ""), (0.9 * r * math.cos(a), 0.9 * r * math.sin(a)), ha="center"
        )
    ax_map.plot(0, 0, "k+")
    ax_map.set_title("one 1-cycle command from rest each (colour: turn [deg])", fontsize="medium")
    ax_map.set_xlabel("body-frame x [cm]")
    ax_map.set_ylabel("body-frame y [cm]")
    ax_map.set_aspect("equal", adjustable="box")
    ax_map.legend(loc="lower left", fontsize="small")
    ax_map.grid(True, alpha=0.3)
    for colour, (name, res) in zip(("k", "C0", "C3", "C2"), shown.items()):
        ends = np.array([[c.x, c.y] for c in res.commands])
        label = f"{name}: {res.status}" + (f", Δ {res.delta_m:.1f} m, T_c {res.completion_s:.0f} s" if res.completed else "")
        ax_paths.plot(100 * ends[:, 0], 100 * ends[:, 1], "o-", color=colour, ms=2, lw=1.0, label=label)
    nominal = 100 * next(iter(shown.values())).nominal()
    ax_paths.plot(nominal[:, 0], nominal[:, 1], ":", color="0.4", lw=1.5, label="the rectangle")
    ax_paths.set_title("seed 0, limb 2 stuck at 0 deg: the pose at each command", fontsize="medium")
    ax_paths.set_xlabel("x [cm]")
    ax_paths.set_ylabel("y [cm]")
    ax_paths.set_aspect("equal", adjustable="datalim")
    ax_paths.legend(loc="best", fontsize="x-small")
    ax_paths.grid(True, alpha=0.3)
    for limb, marker in ((1, "o"), (2, "s"), (3, "^")):
        rows = [row for row in sweep if row["limb"] == limb]
        ax_sweep.plot([row["angle_deg"] for row in rows], [row["completed"] for row in rows], marker + "-", label=f"limb {limb} stuck")
    ax_sweep.set_xlabel("stuck angle [deg]")
    ax_sweep.set_ylabel(f"rectangles completed [of {sweep[0]['of']} seeds]" if sweep else "rectangles completed")
    ax_sweep.set_title("the controller told of the fault", fontsize="medium")
    ax_sweep.legend(fontsize="small")
    ax_sweep.grid(True, alpha=0.3)
    save(fig, path)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", default=".", help="folder for stuck_servo.json and stuck_servo.png (default here)")
    parser.add_argument("--seeds", type=int, default=10, help="plant seeds per row (default 10)")
    parser.add_argument("--false-alarm-seeds", type=int, default=30, help="healthy plants for the false-alarm count (default 30)")
    parser.add_argument("--angles", default="-60,-45,-30,-15,0,15,30,45,60", help="stuck angles swept per limb [deg]")
    parser.add_argument("--workers", type=int, default=2, help="processes for the angle sweep (default 2)")
    parser.add_argument("--reuse-sweep", action="store_true", help="take the angle sweep from the existing stuck_servo.json in --out")
    parser.add_argument("--quick", action="store_true", help="3 seeds, 5 false-alarm seeds, angles -30,0,30")
    a = parser.parse_args()
    if a.quick:
        a.seeds, a.false_alarm_seeds, a.angles = 3, 5, "-30,0,30"
    out = Path(a.out)
    t0 = time.perf_counter()
    impaired = build_impaired_map(stuck_limbs=STUCK, progress=False)
    cover = impaired.coverage()
    coverage = {
        "command_1cycle": {
            "gap_deg": cover.gap_deg,
            "gap_from_deg": cover.gap_from_deg,
            "gap_to_deg": cover.gap_to_deg,
            "max_turn_deg_per_cycle": cover.max_turn_deg,
            "commands": impaired.n_commands,
        },
        "steady": steady_coverage(Robot()),
    }
    print(f"coverage: {coverage}", flush=True)
    rows, shown = seeds_table(a.seeds)
    alarms = false_alarms(a.false_alarm_seeds)
    if a.reuse_sweep:
        sweep = json.loads((out / "stuck_servo.json").read_text())["angle_sweep"]
    else:
        sweep = angle_sweep([float(v) for v in a.angles.split(",")], a.seeds, a.workers)
    write_json(out / "stuck_servo.json", {"coverage": coverage, "seeds": rows, "false_alarms": alarms, "angle_sweep": sweep})
    figure(out / "stuck_servo.png", impaired, shown, sweep)
    print(f"wrote {out / 'stuck_servo.json'} and {out / 'stuck_servo.png'} in {time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    main()
