"""Wall time of `tripedal reproduce` (2 x 3 conditions x N seeds) on 1 and on 2 threads.

Prints the median of --repeat runs per thread count, the speed-up, the time per simulated
command, and how the default job (10 seeds) compares with the one-minute target.
``--compare-plants`` instead runs the stopping and the continuous plant in turn on 2 threads
(``--controllers basic,pi`` by default) and prints both medians per command and their ratio.

    python benches/bench_reproduce.py --seeds 10 --repeat 3
    python benches/bench_reproduce.py --compare-plants --repeat 3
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
    p.add_argument("--compare-plants", action="store_true", help="the stopping against the continuous plant, interleaved, 2 threads")
    p.add_argument("--controllers", default="basic,pi", help="with --compare-plants: the controllers (default basic,pi)")
    a = p.parse_args()
    select = default_selector()
    if a.compare_plants:
        controllers = tuple(k.strip() for k in a.controllers.split(","))
        per_command: dict[bool, list[float]] = {False: [], True: []}
        for _ in range(a.repeat):
            for continuous in (False, True):
                t0 = time.perf_counter()
                r = reproduce(ReproduceSettings(seeds=a.seeds, workers=2, continuous=continuous, controllers=controllers), select=select)
                per_command[continuous].append((time.perf_counter() - t0) / sum(run.n_commands for run in r.runs))
        stop, cont = (statistics.median(per_command[c]) for c in (False, True))
        print(f"{','.join(controllers)}, 2 threads: {1000 * stop:.2f} ms per command stopping, {1000 * cont:.2f} ms continuous: {stop / cont:.2f}x")
        return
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
