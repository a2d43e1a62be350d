"""Eps-convergence table of the translation angle and timing of the default gait map.

Translation angle (the gait map's definition): per-cycle displacement angle relative to the heading
at the cycle's start, averaged over cycles 3..10, for gait (alpha, 30, -30) deg at 1 Hz from rest.
Table: alpha 10 deg, mu 0.85, eps 1e-3 .. 1e-7 m/s, rodas5p at rtol 1e-8 / atol 1e-10.
Gait map: 31 alphas (0..30 deg) x 3 mus (0.33, 0.59, 0.87) x 10 cycles in one ``simulate_batch``
(all cores), per method and tolerance; median wall time of ``--repeats`` runs, and the largest
angle difference between methods. Usage: python benches/eps_convergence.py [--repeats 3]
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

import tripedal as tp

CYCLES = 10


def angles_deg(trajs: list[tp.Trajectory]) -> np.ndarray:
    """Mean translation angle over cycles 3..10 [deg], one per trajectory sampled at cycle ends."""
    out = []
    for traj in trajs:
        traj.raise_for_status()
        d = np.diff(traj.state[:, :2], axis=0)[2:]
        rel = np.arctan2(d[:, 1], d[:, 0]) - traj.state[2:-1, 4]
        out.append(np.degrees(np.mean(np.angle(np.exp(1j * rel)))))
    return np.array(out)


def gait_map(method: str, rtol: float, atol: float, eps: float = 1e-4) -> tuple[float, np.ndarray, int]:
    alphas, mus = np.linspace(0.0, 30.0, 31), (0.33, 0.59, 0.87)
    robots = [tp.Robot(mu=mu, friction_eps=eps) for mu in mus for _ in alphas]
    gaits = [tp.Gait((a, 30.0, -30.0)) for _ in mus for a in alphas]
    options = tp.SolverOptions(method=method, rtol=rtol, atol=atol)
    t0 = time.perf_counter()
    trajs = tp.simulate_batch(robots, gaits, float(CYCLES), t_eval=np.arange(CYCLES + 1.0), options=options)
    return time.perf_counter() - t0, angles_deg(trajs), sum(t.nfev for t in trajs)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeats", type=int, default=3)
    a = parser.parse_args()

    print("== translation angle vs friction eps (alpha 10 deg, mu 0.85, rodas5p, rtol 1e-8, atol 1e-10)")
    print(f"{'eps [m/s]':>10} {'angle [deg]':>12} {'step [cm/cycle]':>16} {'wall [ms]':>10} {'steps':>8}")
    options = tp.SolverOptions(method="rodas5p", rtol=1e-8, atol=1e-10)
    for eps in (1e-3, 1e-4, 1e-5, 1e-6, 1e-7):
        t0 = time.perf_counter()
        traj = tp.simulate(tp.Robot(friction_eps=eps), tp.Gait((10.0, 30.0, -30.0)), float(CYCLES), t_eval=np.arange(CYCLES + 1.0), options=options)
        wall = time.perf_counter() - t0
        step = np.mean(np.hypot(*np.diff(traj.state[:, :2], axis=0)[2:].T))
        print(f"{eps:>10g} {angles_deg([traj])[0]:12.3f} {100 * step:16.4f} {1e3 * wall:10.1f} {traj.naccept + traj.nreject:8d}")

    print(f"\n== default gait map: 31 alphas x 3 mus x {CYCLES} cycles, eps 1e-4, simulate_batch on all cores (median of {a.repeats})")
    results = {}
    for method, rtol, atol in (("auto", 1e-6, 1e-9), ("auto", 1e-8, 1e-10), ("rodas5p", 1e-8, 1e-10), ("rk45", 1e-8, 1e-10)):
        runs = [gait_map(method, rtol, atol) for _ in range(a.repeats if method != "rk45" else 1)]
        wall = statistics.median(r[0] for r in runs)
        results[(method, rtol)] = runs[0][1]
        print(f"{method:>8} rtol {rtol:g}: {wall:7.3f} s, total nfev {runs[0][2]}")
    ref = results[("rk45", 1e-8)]
    for key, ang in results.items():
        print(f"max |angle - rk45 rtol 1e-8| for {key[0]} rtol {key[1]:g}: {np.abs(ang - ref).max():.1e} deg")


if __name__ == "__main__":
    main()
