"""Gaits that translate in any direction on robots of N = 3, 4, 5, 6 limbs, measured on the model.

For each N: the steady gait map of the family :func:`tripedal.gaits.family_amplitudes` (mus
0.33, 0.59, 0.87, alpha 0..30 deg), the directions its zones cover (the arcs of every rotation
and mirror image of each mu's M, and their largest gap), and a sweep of commanded directions
every ``--step`` deg on the paper's-size robot of N limbs at mu 0.85: each selected gait run
from rest for 10 cycles, its achieved direction (the map's definition: cycles after the first
two), speed and turn per cycle, and the largest gap between achieved directions. Beside the
family, the alternatives measured before choosing it, all in phase at 30 deg toward limb 1
(alpha = 0): the three-limb pattern carried over (the limbs CCW of the lead at +30, CW at -30,
an opposite limb still) and a first-harmonic pattern (limb i at ``30 sin(beta_i) / max``).

    nice -n 10 python scripts/n_limb_gaits.py --json docs/n_limbs.json --plot docs/map_5_limbs.png --follow --search

Prints the tables of ``docs/n-limbs.md`` and writes its files (by default into the current
folder); ``--follow`` adds the paper's rectangle followed by the three- and five-limb robots (PI
and MPC, plant seeds 0-4, no wind; seeds 0-2 in the paper's 5.5 m/s flow towards 25 deg), each
selecting through the steady map of its own robot; ``--search`` the search of in-phase patterns
the family was chosen from. About 10 s without either, two minutes with ``--follow``, half a
minute more with ``--search``, on two cores.
"""

from __future__ import annotations

import argparse
import itertools
from typing import Any

import numpy as np

from tripedal import Gait, Robot
from tripedal._json import write_json
from tripedal.angles import circular_mean_deg, signed_deg
from tripedal.control import Controller, follow_path
from tripedal.gait_map import GaitMap, build_gait_map
from tripedal.gait_map.runner import cycle_measures
from tripedal.gaits import limb_angles_deg
from tripedal.model import simulate_batch
from tripedal.paths import rectangle
from tripedal.plant import SimulatedPlant
from tripedal.selection import map_selector
from tripedal.turbulence import FITTED_DRAG_AREA_M2, WindField

LIMB_COUNTS = (3, 4, 5, 6)
#: The robot the sweep runs on [-]: the paper's sandpaper.
SWEEP_MU = 0.85
CYCLES, TRANSIENT = 10, 2


def covered_arcs(gm: GaitMap, mu_index: int) -> list[tuple[float, float]]:
    """The directions [deg] the family reaches at one mu: per lead limb the arc of M from alpha
    0 to the largest alpha and its mirror image, as (start, width) on [0, 360)."""
    theta = gm.theta_deg[mu_index]
    lo, hi = float(theta.min()), float(theta.max())  # M rises with alpha (checked by map_selector)
    arcs = []
    for beta in limb_angles_deg(gm.n_limbs):
        arcs.append(((beta + lo) % 360.0, hi - lo))
        arcs.append(((beta - hi) % 360.0, hi - lo))
    return arcs


def largest_gap_of_arcs(arcs: list[tuple[float, float]]) -> float:
    """The widest stretch of directions [deg] no arc (start, width) covers; 0 if they cover all."""
    events = sorted(arcs)
    reach, gap = events[0][0], 0.0
    first = events[0][0]
    for start, width in events:
        gap = max(gap, start - reach)
        reach = max(reach, start + width)
    return max(gap, first + 360.0 - reach, 0.0)


def largest_gap(directions_deg: np.ndarray) -> float:
    """The widest gap [deg] between neighbouring directions on the circle."""
    d = np.sort(np.mod(directions_deg, 360.0))
    return float(np.max(np.diff(np.append(d, d[0] + 360.0))))


def run_from_rest(robot: Robot, amplitudes: list[tuple[float, ...]]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Achieved direction [deg], step per cycle [m] and turn per cycle [deg] of each gait, (n,)."""
    gaits = [Gait(a) for a in amplitudes]
    trajs = simulate_batch(robot, gaits, float(CYCLES), t_eval=np.arange(CYCLES + 1.0))
    for tr in trajs:
        tr.raise_for_status()
    theta, step, turn = cycle_measures(np.array([tr.state for tr in trajs]))
    return circular_mean_deg(theta[:, TRANSIENT:]), step[:, TRANSIENT:].mean(axis=1), turn[:, TRANSIENT:].mean(axis=1)


def alternatives(n: int) -> dict[str, dict[str, float]]:
    """Speed [mm per cycle] and direction [deg] toward limb 1 of the patterns not chosen."""
    beta = np.radians(limb_angles_deg(n))
    carried = tuple(30.0 * float(np.sign(np.round(np.sin(b), 12))) for b in beta)
    harmonic = 30.0 * np.sin(beta) / np.max(np.abs(np.sin(beta)))
    theta, step, turn = run_from_rest(Robot(n_limbs=n, mu=SWEEP_MU), [carried, tuple(float(v) for v in harmonic)])
    names = ("three-limb pattern carried over", "first harmonic")
    return {k: {"direction_deg": float(t), "step_mm": 1000 * float(s), "turn_deg": float(u)} for k, t, s, u in zip(names, theta, step, turn)}


def measure(n: int, step_deg: float) -> tuple[dict[str, Any], GaitMap, np.ndarray, np.ndarray]:
    gm = build_gait_map(Robot(n_limbs=n), progress=False)
    select = map_selector(gm, tolerance_deg=1.0)
    commands = np.arange(0.0, 360.0, step_deg)
    amplitudes = [select(float(c)) for c in commands]
    achieved, step, turn = run_from_rest(Robot(n_limbs=n, mu=SWEEP_MU), amplitudes)
    error = signed_deg(achieved - commands)
    arc_gaps = [largest_gap_of_arcs(covered_arcs(gm, i)) for i in range(len(gm.mus))]
    row = {
        "n_limbs": n,
        "zone_half_width_deg": gm.zone_half_width_deg,
        "map_theta_at_alpha_0_deg": gm.theta_avg_deg[0].item(),
        "map_theta_at_alpha_max_deg": gm.theta_avg_deg[-1].item(),
        "map_arc_gap_deg_per_mu": dict(zip((f"{m:g}" for m in gm.mus), arc_gaps)),
        "sweep_largest_gap_deg": largest_gap(achieved),
        "sweep_mean_abs_error_deg": float(np.mean(np.abs(error))),
        "sweep_max_abs_error_deg": float(np.max(np.abs(error))),
        "step_mm_min": 1000 * float(step.min()),
        "step_mm_mean": 1000 * float(step.mean()),
        "step_mm_max": 1000 * float(step.max()),
        "turn_deg_max_abs": float(np.max(np.abs(turn))),
        "sweep": {
            "command_deg": commands.tolist(),
            "achieved_deg": achieved.tolist(),
            "step_mm": (1000 * step).tolist(),
            "turn_deg": turn.tolist(),
        },
        "alternatives_toward_limb_1": alternatives(n),
    }
    return row, gm, commands, step


def search(n: int) -> None:
    """Prints the fastest straight gait (|turn| < 0.5 deg per cycle) of every in-phase pattern with
    amplitudes in {-30, 0, 30} per quarter of the zone (offset from the nearest limb); for six
    limbs also the fastest straight mirror-symmetric gait toward a limb on a 10 deg grid."""
    patterns = [tuple(30.0 * v for v in p) for p in itertools.product((-1, 0, 1), repeat=n) if any(p)]
    theta, step, turn = run_from_rest(Robot(n_limbs=n, mu=SWEEP_MU), patterns)
    spacing = 360.0 / n
    offset = np.abs(signed_deg(theta - spacing * np.round(theta / spacing)))
    straight = (np.abs(turn) < 0.5) & (step > 1e-5)
    edges = np.linspace(0.0, spacing / 2.0, 5)
    cells = []
    for lo, hi in zip(edges[:-1], edges[1:]):
        inside = np.flatnonzero(straight & (offset >= lo) & (offset <= hi))
        best = inside[np.argmax(step[inside])] if inside.size else None
        cells.append(f"[{lo:.0f}, {hi:.0f}] " + ("none" if best is None else f"{1000 * step[best]:.1f} mm {patterns[best]}"))
    print(f"  N = {n}, {len(patterns)} patterns: " + "; ".join(cells))
    if n == 6:
        v = [float(x) for x in np.arange(-30.0, 31.0, 10.0)]
        odd: list[tuple[float, ...]] = [(0.0, x, y, 0.0, -y, -x) for x in v for y in v]
        even: list[tuple[float, ...]] = [(w, x, y, z, y, x) for w in v for x in v for y in v for z in v]
        theta, step, turn = run_from_rest(Robot(n_limbs=n, mu=SWEEP_MU), odd + even)
        along = (np.abs(turn) < 0.5) & (np.abs(signed_deg(theta - 180.0 * np.round(theta / 180.0))) < 3.0)
        print(
            f"  N = 6, {len(odd) + len(even)} mirror-symmetric gaits about limb 1's axis: fastest straight along it {1000 * step[along].max():.2f} mm"
        )


def follow_runs(maps: dict[int, GaitMap]) -> list[dict[str, Any]]:
    """The rectangle followed by the three- and five-limb robots, PI and MPC, per plant seed."""
    rows = []
    conditions = [
        ("no wind", None, range(5)),
        ("5.5 m/s towards 25 deg", WindField(speed=5.5, direction_deg=25.0, drag_area_m2=FITTED_DRAG_AREA_M2), range(3)),
    ]
    for condition, wind, seeds in conditions:
        for n in (3, 5):
            robot = Robot(n_limbs=n)
            select = map_selector(maps[n], tolerance_deg=10.0)
            for name in ("pi", "mpc"):
                for seed in seeds:
                    plant = SimulatedPlant(robot, wind, seed=seed)
                    controller = Controller.pi(select=select) if name == "pi" else Controller.mpc(select, robot=robot, gap_s=plant.gap_s)
                    r = follow_path(plant, rectangle(), controller)
                    rows.append(
                        {
                            "condition": condition,
                            "n_limbs": n,
                            "controller": name,
                            "seed": seed,
                            "status": r.status,
                            "completed": r.completed,
                            "commands": r.n_commands,
                            "delta_m": r.delta_m,
                            "completion_s": r.completion_s,
                        }
                    )
                    print(
                        f"  {condition}, {n} limbs, {name}, seed {seed}: {r.status}, {r.n_commands} commands, "
                        f"Delta {r.delta_m:.2f} m, T_c {r.completion_s:.1f} s",
                        flush=True,
                    )
    return rows


def plot(maps: dict[int, GaitMap], sweeps: dict[int, tuple[np.ndarray, np.ndarray]], path: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=(10.5, 4.4))
    ax = fig.add_subplot(1, 2, 1)
    gm = maps[5]
    for i, mu in enumerate(gm.mus):
        ax.plot(gm.alphas_deg, gm.theta_deg[i], lw=1.0, ls="--", label=f"M, μ = {mu:g}")
    ax.plot(gm.alphas_deg, gm.theta_avg_deg, lw=2.2, color="C3", label="M_avg")
    ax.axhline(gm.zone_half_width_deg, color="0.5", lw=0.8, ls=":", label="zone edge, 180/N")
    ax.set_xlabel("amplitude α [deg]")
    ax.set_ylabel("direction of travel θ [deg]")
    ax.set_title("five-limb gait map [α, 30, 30, −30, −30] deg, 1 Hz", fontsize="medium")
    ax.legend(fontsize="small")
    ax.grid(alpha=0.3)
    polar = fig.add_subplot(1, 2, 2, projection="polar")
    for n, (commands, step) in sweeps.items():
        c = np.radians(np.append(commands, commands[0]))
        polar.plot(c, 1000 * np.append(step, step[0]), lw=2.0 if n == 5 else 1.0, label=f"{n} limbs")
    polar.set_title("speed per commanded direction [mm/s] (body frame, μ 0.85)", fontsize="medium")
    polar.legend(loc="lower left", bbox_to_anchor=(-0.25, -0.12), fontsize="small")
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--step", type=float, default=2.0, help="spacing of the commanded directions [deg] (default 2)")
    parser.add_argument("--json", default="n_limbs.json", help="write every number to this JSON file (default n_limbs.json, here)")
    parser.add_argument(
        "--plot", default="map_5_limbs.png", help="write the five-limb map and the speeds per direction to this PNG (default map_5_limbs.png, here)"
    )
    parser.add_argument("--follow", action="store_true", help="also follow the rectangle with three and five limbs (PI, MPC)")
    parser.add_argument("--search", action="store_true", help="also search the in-phase patterns of amplitudes -30, 0, 30 for N = 4, 5, 6")
    a = parser.parse_args()
    rows, maps, sweeps = [], {}, {}
    for n in LIMB_COUNTS:
        row, gm, commands, step = measure(n, a.step)
        rows.append(row)
        maps[n], sweeps[n] = gm, (commands, step)
    print(
        "| N | zone 180/N [deg] | M_avg(0), M_avg(30) [deg] | map gap [deg] (per mu) | sweep gap [deg] | |error| mean / max [deg] "
        "| speed min / mean / max [mm/s] | max turn [deg/cycle] |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for r in rows:
        gaps = ", ".join(f"{g:.2f}" for g in r["map_arc_gap_deg_per_mu"].values())
        print(
            f"| {r['n_limbs']} | {r['zone_half_width_deg']:.0f} | {r['map_theta_at_alpha_0_deg']:.2f}, {r['map_theta_at_alpha_max_deg']:.2f} "
            f"| {gaps} | {r['sweep_largest_gap_deg']:.2f} | {r['sweep_mean_abs_error_deg']:.2f} / {r['sweep_max_abs_error_deg']:.2f} "
            f"| {r['step_mm_min']:.1f} / {r['step_mm_mean']:.1f} / {r['step_mm_max']:.1f} | {r['turn_deg_max_abs']:.2f} |"
        )
    print()
    print("speed [mm/s] by offset from the nearest limb (mean over the limbs' zones, both signs):")
    for r in rows:
        n = r["n_limbs"]
        commands, step = np.array(r["sweep"]["command_deg"]), np.array(r["sweep"]["step_mm"])
        offset = np.abs(signed_deg(commands - (360.0 / n) * np.round(commands / (360.0 / n))))
        edges = np.linspace(0.0, 180.0 / n, 5)
        cells = [f"{np.mean(step[(offset >= lo) & (offset <= hi)]):.1f}" for lo, hi in zip(edges[:-1], edges[1:])]
        print(f"  N = {n}: " + "  ".join(f"[{lo:.0f}, {hi:.0f}] {c}" for lo, hi, c in zip(edges[:-1], edges[1:], cells)))
    print()
    print("toward limb 1 at 30 deg, patterns not chosen (direction [deg], step [mm/cycle], turn [deg/cycle]):")
    for r in rows:
        alt = r["alternatives_toward_limb_1"]
        print(
            f"  N = {r['n_limbs']}: " + "; ".join(f"{k}: {v['direction_deg']:.1f}, {v['step_mm']:.2f}, {v['turn_deg']:.2f}" for k, v in alt.items())
        )
    if a.search:
        print()
        print("fastest straight in-phase patterns [mm per cycle] by offset from the nearest limb [deg]:")
        for n in (4, 5, 6):
            search(n)
    follow = []
    if a.follow:
        print()
        print("the rectangle followed (steady map of each robot, stop-start plant, default imperfections):")
        follow = follow_runs(maps)
    if a.json:
        document = {"mu_sweep": SWEEP_MU, "cycles": CYCLES, "transient": TRANSIENT, "step_deg": a.step, "rows": rows, "follow": follow}
        write_json(a.json, document, name="--json")
    if a.plot:
        plot(maps, sweeps, a.plot)


if __name__ == "__main__":
    main()
