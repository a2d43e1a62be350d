"""tripedal's Rust RK45 against SciPy's solve_ivp(method="RK45") on the same problem.

Both integrate the paper's model (SciPy with the plain-float Python right-hand side
``make_rhs`` of tests/reference_model.py, the fastest one would write without compiling) for the omnidirectional gait
[10, 30, -30] deg at 1 Hz from rest with
identical tolerances, and report wall time (median of --repeats runs), nfev, end position and
the ratios. SciPy needs millions of Python right-hand sides at eps = 1e-4: it runs once.

    python benches/bench_scipy.py [--cycles 10] [--repeats 5] [--rtol 1e-8] [--atol 1e-10]
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from scipy.integrate import solve_ivp

import tripedal
from reference_model import ReferenceModel, make_rhs


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--cycles", type=int, default=10)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--rtol", type=float, default=1e-8)
    ap.add_argument("--atol", type=float, default=1e-10)
    ap.add_argument("--eps", type=float, default=1e-4)
    ap.add_argument("--batch", type=int, default=100, help="runs in the batch-scaling measurement")
    ap.add_argument(
        "--numpy-rhs",
        action="store_true",
        help="give SciPy the numpy-style reference right-hand side (np.linalg.solve per call) instead of the plain-float one",
    )
    a = ap.parse_args()

    amplitudes = (10.0, 30.0, -30.0)
    t_end = float(a.cycles)
    robot = tripedal.Robot(friction_eps=a.eps)
    gait = tripedal.Gait(amplitudes)
    options = tripedal.SolverOptions(rtol=a.rtol, atol=a.atol, method="rk45")

    times = []
    for _ in range(a.repeats):
        t0 = time.perf_counter()
        traj = tripedal.simulate(robot, gait, t_end, t_eval=[t_end], options=options)
        times.append(time.perf_counter() - t0)
    rust_t = statistics.median(times)

    rhs = ReferenceModel(amplitudes_deg=amplitudes, eps=a.eps).rhs if a.numpy_rhs else make_rhs(amplitudes, eps=a.eps)
    t0 = time.perf_counter()
    sol = solve_ivp(rhs, (0.0, t_end), np.zeros(6), method="RK45", rtol=a.rtol, atol=a.atol, t_eval=[t_end])
    scipy_t = time.perf_counter() - t0

    print(f"problem: gait {amplitudes} deg, 1 Hz, {a.cycles} cycles, eps {a.eps} m/s, rtol {a.rtol}, atol {a.atol}")
    print(f"machine: {os.cpu_count()} cores; tripedal median of {a.repeats} runs, SciPy one run")
    print(f"{'solver':<22} {'wall [s]':>10} {'nfev':>10} {'x_end [m]':>14} {'y_end [m]':>14}")
    print(f"{'tripedal RK45 (Rust)':<22} {rust_t:>10.4f} {traj.nfev:>10d} {traj.state[-1, 0]:>14.9f} {traj.state[-1, 1]:>14.9f}")
    scipy_name = "SciPy RK45 (numpy f)" if a.numpy_rhs else "SciPy RK45"
    print(f"{scipy_name:<22} {scipy_t:>10.4f} {sol.nfev:>10d} {sol.y[0, -1]:>14.9f} {sol.y[1, -1]:>14.9f}")
    print(
        f"speed-up: {scipy_t / rust_t:.0f}x; nfev ratio (tripedal / SciPy): {traj.nfev / sol.nfev:.3f}; "
        f"end-position difference: {np.hypot(traj.state[-1, 0] - sol.y[0, -1], traj.state[-1, 1] - sol.y[1, -1]):.2e} m"
    )

    gaits = [tripedal.Gait((float(k % 31), 30.0, -30.0)) for k in range(a.batch)]
    one = tripedal.simulate_batch(robot, gaits[:2], 2.0, t_eval=[2.0], options=options)  # warm-up
    del one
    t0 = time.perf_counter()
    for g in gaits:
        tripedal.simulate(robot, g, 2.0, t_eval=[2.0], options=options)
    serial = time.perf_counter() - t0
    t0 = time.perf_counter()
    tripedal.simulate_batch(robot, gaits, 2.0, t_eval=[2.0], options=options)
    parallel = time.perf_counter() - t0
    print(
        f"batch of {a.batch} x 2 cycles: one at a time {serial:.3f} s, simulate_batch {parallel:.3f} s "
        f"({serial / parallel:.2f}x on {os.cpu_count()} cores)"
    )


if __name__ == "__main__":
    main()
