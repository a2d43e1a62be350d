"""Convergence of the physics to Coulomb friction, and what the default gait map costs.

1. M_avg (31 alphas x mus 0.33, 0.59, 0.87, 10 cycles, cycles 3..10 averaged) for friction eps
   1e-3 .. 1e-8 m/s with bdf at rtol 1e-9, atol 1e-12, every cycle simulated; the Coulomb limit
   is extrapolated from eps 1e-6, 1e-7, 1e-8 with the measured decade factor; printed: the
   largest distance of each eps's M_avg (and of the per-mu maps) from that limit, the
   translation angle at alpha 10 deg for mu 0.85, and the translation gait's step.
2. The default gait map as ``scripts/build_default_map.py`` builds it (auto, rtol 1e-6,
   steady-state stop), timed on all cores and on one (median of ``--repeats``), and its
   distance to the limit.

Usage: python benches/eps_convergence.py [--repeats 5]
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

import numpy as np

import tripedal as tp
from tripedal.gait_map import build_gait_map

EPS = (1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8)
TIGHT = tp.SolverOptions(method="bdf", rtol=1e-9, atol=1e-12)


def translation_step_cm(eps: float) -> float:
    traj = tp.simulate(tp.Robot(friction_eps=eps), tp.Gait((0.0, 30.0, -30.0)), 4.0, t_eval=np.arange(5.0), options=TIGHT)
    return float(100 * (traj.state[4, 0] - traj.state[3, 0]))


def alpha10_deg(eps: float) -> float:
    traj = tp.simulate(tp.Robot(friction_eps=eps), tp.Gait((10.0, 30.0, -30.0)), 10.0, t_eval=np.arange(11.0), options=TIGHT)
    d = np.diff(traj.state[:, :2], axis=0)[2:]
    rel = np.arctan2(d[:, 1], d[:, 0]) - traj.state[2:-1, 4]
    return float(np.degrees(np.angle(np.mean(np.exp(1j * rel)))))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--repeats", type=int, default=5)
    a = parser.parse_args()

    maps = {}
    for eps in EPS:
        t0 = time.perf_counter()
        maps[eps] = build_gait_map(tp.Robot(friction_eps=eps), options=TIGHT, steady_state=None, progress=False)
        print(f"built the eps {eps:g} map in {time.perf_counter() - t0:.1f} s", flush=True)
    a6, a7, a8 = (maps[e].theta_deg for e in (1e-6, 1e-7, 1e-8))
    resolved = np.abs(a8 - a7) > 1e-9
    factor = float(np.median((a7 - a6)[resolved] / (a8 - a7)[resolved]))
    limit = a8 + (a8 - a7) / (factor - 1.0)
    print(f"\n== distance to the Coulomb limit (decade factor {factor:.2f}, extrapolated from eps 1e-6, 1e-7, 1e-8)")
    print(f"{'eps [m/s]':>10} {'max |M_avg - lim| [deg]':>24} {'max |M_mu - lim| [deg]':>23} {'alpha 10, mu 0.85 [deg]':>24} {'step [cm/cycle]':>16}")
    for eps in EPS:
        m = maps[eps]
        print(
            f"{eps:>10g} {np.abs(m.theta_avg_deg - limit.mean(axis=0)).max():24.4f} {np.abs(m.theta_deg - limit).max():23.4f} "
            f"{alpha10_deg(eps):24.4f} {translation_step_cm(eps):16.5f}"
        )

    print(f"\n== the default gait map (auto, rtol 1e-6, steady-state stop), median of {a.repeats} on all cores")
    print("(one core: rerun with RAYON_NUM_THREADS=1)")
    walls = []
    for _ in range(a.repeats):
        t0 = time.perf_counter()
        gm = build_gait_map(progress=False)
        walls.append(time.perf_counter() - t0)
    threads = os.environ.get("RAYON_NUM_THREADS", os.cpu_count())
    cycles = gm.cycles_simulated.mean()
    print(f"{statistics.median(walls):.3f} s on {threads} threads, cycles simulated {cycles:.1f} of 10")
    print(f"shipped map vs limit: {np.abs(tp.gait_map.default_gait_map().theta_avg_deg - limit.mean(axis=0)).max():.4f} deg (M_avg)")


if __name__ == "__main__":
    main()
