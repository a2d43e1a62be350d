"""Wall time of `tripedal reproduce` (2 x 3 conditions x N seeds) on 1 and on 2 threads.

Prints the median of --repeat runs per thread count, the speed-up, the time per simulated
command, and how the default job (10 seeds) compares with the one-minute target.

    python benches/bench_reproduce.py --seeds 10 --repeat 3
"""

from __future__ import annotations

import argparse
import statistics
import time

from tripedal.control import default_selector
from tripedal.experiments import ReproduceSettings, reproduce

TARGET_S = 60.0


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--seeds", type=int, default=10, help="plant seeds per cell (default 10)")
    p.add_argument("--repeat", type=int, default=3, help="runs per thread count (default 3)")
    a = p.parse_args()
    select = default_selector()
    medians = {}
    for workers in (1, 2):
        times, commands = [], 0
        for _ in range(a.repeat):
            t0 = time.perf_counter()
            r = reproduce(ReproduceSettings(seeds=a.seeds, workers=workers), select=select)
            times.append(time.perf_counter() - t0)
            commands = sum(run.n_commands for run in r.runs)
        medians[workers] = statistics.median(times)
        print(
            f"workers {workers}: median {medians[workers]:.2f} s of {[round(t, 2) for t in times]}; "
            f"{commands} commands, {1000 * medians[workers] / commands:.2f} ms per command (wall)"
        )
    print(f"speed-up 2 vs 1 thread: {medians[1] / medians[2]:.2f}x")
    per_seed = medians[2] / a.seeds
    print(f"default job (10 seeds, 2 threads): ~{10 * per_seed:.1f} s, target {TARGET_S:.0f} s -> ratio {10 * per_seed / TARGET_S:.2f}")


if __name__ == "__main__":
    main()
