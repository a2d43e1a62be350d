"""Gait-map benchmarks: prints wall times, simulations per second, per-core scaling, step counts.

    python benches/bench_gait_map.py [--only map,mc,scaling,steps] [--repeat 3] [--mc-samples 1000]

map:     the default map (31 alphas x 3 mus x 10 cycles), all cores in-process; target < 10 s.
mc:      a Monte-Carlo build of --mc-samples samples x --mc-alphas (default 1000 x 1 alpha = 1000
         simulations of 10 cycles; mu 0.85 +- 0.043, amplitude error 0.5 deg); target < 120 s.
scaling: the default map in a child process with RAYON_NUM_THREADS=1, then =2; target >= 1.8x.
steps:   RK45 steps of one 10-cycle run ([15, 30, -30], mu 0.85) against rtol, at eps 1e-4 and
         1e-3 m/s: flat in rtol means stability-limited.
Times are medians over --repeat runs. Solver options are SolverOptions() defaults unless given.
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import time
from typing import Callable

import numpy as np

import tripedal as tp
from tripedal.gait_map import Normal, Uncertainty, build_gait_map, build_monte_carlo_map


def timed(fn: Callable[[], object], repeat: int) -> tuple[float, list[float]]:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), times


def bench_map(repeat: int) -> float:
    med, times = timed(lambda: build_gait_map(progress=False), repeat)
    print(
        f"default map: 93 runs x 10 cycles: median {med:.2f} s (runs {', '.join(f'{t:.2f}' for t in times)}), "
        f"{93 / med:.1f} simulations/s, {930 / med:.1f} cycles/s; target < 10 s: {'met' if med < 10 else 'NOT met'}"
    )
    return med


def bench_mc(repeat: int, n_samples: int, alphas: list[float]) -> None:
    unc = Uncertainty(mu=Normal(0.85, 0.043), amplitude_error_deg=Normal(0.0, 0.5))
    n = n_samples * len(alphas)
    med, times = timed(lambda: build_monte_carlo_map(n_samples, 1, unc, alphas_deg=alphas, progress=False), repeat)
    print(
        f"Monte-Carlo: {n_samples} samples x {len(alphas)} alphas = {n} simulations x 10 cycles: median {med:.1f} s "
        f"(runs {', '.join(f'{t:.1f}' for t in times)}), {n / med:.1f} simulations/s; "
        f"1000 simulations would take {1000 * med / n:.1f} s, target < 120 s: {'met' if 1000 * med / n < 120 else 'NOT met'}"
    )


def bench_scaling(repeat: int) -> None:
    # Child CPU time shows how busy the cores were: on a loaded machine the wall-time ratio
    # understates the scaling, and "cores busy" says so.
    results = {}
    for threads in (1, 2):
        env = dict(os.environ, RAYON_NUM_THREADS=str(threads))
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        out = subprocess.run(
            [sys.executable, __file__, "--only", "map", "--repeat", str(repeat), "--quiet-child"], env=env, check=True, capture_output=True, text=True
        ).stdout
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        wall, total = (float(v) for v in out.strip().splitlines()[-1].split())
        cpu = (after.ru_utime + after.ru_stime) - (before.ru_utime + before.ru_stime)
        results[threads] = wall
        print(f"default map on {threads} thread(s): median {wall:.2f} s; CPU {cpu / repeat:.1f} s per map, cores busy {cpu / total:.2f} of {threads}")
    print(f"speed-up 1 -> 2 cores: {results[1] / results[2]:.2f}x (target >= 1.8x); load average now {os.getloadavg()[0]:.1f}")


def bench_steps() -> None:
    gait = tp.Gait((15.0, 30.0, -30.0))
    for eps in (1e-4, 1e-3):
        robot = tp.Robot(friction_eps=eps)
        print(f"RK45 steps, 10 cycles of [15, 30, -30], mu 0.85, eps {eps:g} m/s:")
        print(f"{'rtol':>8} {'atol':>8} {'accepted':>10} {'rejected':>10} {'nfev':>10} {'theta [deg]':>12}")
        for rtol in (1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8):
            atol = rtol * 1e-3
            tr = tp.simulate(
                robot, gait, 10.0, t_eval=np.arange(11.0), options=tp.SolverOptions(method="rk45", rtol=rtol, atol=atol)
            ).raise_for_status()
            d = tr.state[-1, :2] - tr.state[-2, :2]
            theta = np.degrees(np.arctan2(d[1], d[0]) - tr.state[-2, 4])
            print(f"{rtol:>8.0e} {atol:>8.0e} {tr.naccept:>10d} {tr.nreject:>10d} {tr.nfev:>10d} {theta:>12.4f}")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--only", default="steps,map,scaling,mc", help="comma-separated sections (default all)")
    p.add_argument("--repeat", type=int, default=3, help="runs per timing, median reported (default 3)")
    p.add_argument("--mc-samples", type=int, default=1000, help="Monte-Carlo samples (default 1000)")
    p.add_argument("--mc-alphas", default="15", help="Monte-Carlo alphas [deg], comma-separated (default 15)")
    p.add_argument("--quiet-child", action="store_true", help=argparse.SUPPRESS)
    a = p.parse_args()
    if a.quiet_child:
        med, times = timed(lambda: build_gait_map(progress=False), a.repeat)
        print(med, sum(times))
        return
    print(f"tripedal {tp.__version__}, {os.cpu_count()} cores, solver {tp.SolverOptions()}")
    sections = a.only.split(",")
    if "steps" in sections:
        bench_steps()
    if "map" in sections:
        bench_map(a.repeat)
    if "scaling" in sections:
        bench_scaling(a.repeat)
    if "mc" in sections:
        bench_mc(a.repeat, a.mc_samples, [float(v) for v in a.mc_alphas.split(",")])


if __name__ == "__main__":
    main()
