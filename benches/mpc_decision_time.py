"""Decision time of the model-predictive follower (prints figures; no pass/fail).

* alone: one run at a time, the three flows x ``--alone-seeds`` seeds (default 3), so each
  decision's ``simulate_batch`` has both cores;
* inside reproduce: the default ``tripedal reproduce`` (basic, PI and MPC, 10 seeds, 2 threads),
  so two runs share the cores; the MPC's decisions are collected from every run.

For each: median, p90, p99 and max [ms] and the share of decisions above 0.1 s [%], then (for
the reproduction) Table III, to see that a faster decision did not change the control.

    python benches/mpc_decision_time.py               # both
    python benches/mpc_decision_time.py --skip-reproduce
"""

from __future__ import annotations

import argparse
import threading
import time
from typing import Any

import numpy as np

from tripedal.control import Controller, ModelPredictiveController, follow_path
from tripedal.experiments import CONDITIONS, ReproduceSettings, reproduce, wind_for
from tripedal.paths import rectangle
from tripedal.plant import SimulatedPlant

LIMIT_S = 0.1


def summary(name: str, times_s: list[float]) -> None:
    t = 1e3 * np.asarray(times_s)
    p50, p90, p99 = np.percentile(t, [50, 90, 99])
    print(
        f"{name:<24} n = {len(t):4d}: median {p50:6.1f} ms, p90 {p90:6.1f}, p99 {p99:6.1f}, max {t.max():6.1f}; "
        f"{100 * np.mean(t > 1e3 * LIMIT_S):4.1f} % above {1e3 * LIMIT_S:.0f} ms"
    )


def alone(seeds: int) -> list[float]:
    s = ReproduceSettings()
    out: list[float] = []
    for seed in range(seeds):
        for condition in CONDITIONS:
            plant = SimulatedPlant(s.robot, wind_for(condition, s.wind), s.imperfections, seed, camera_rate=s.camera_rate_hz)
            ctl = Controller.mpc(time_weight=s.mpc_time_weight, robot=s.robot)
            follow_path(plant, rectangle(*s.rectangle_m), ctl, max_commands=s.max_commands, reach_radius=s.reach_radius_m)
            out.extend(ctl.decision_times_s)
    return out


def inside_reproduce() -> tuple[list[float], Any]:
    # reproduce keeps no controller, so every MPC decision's time is collected as it is made.
    times: list[float] = []
    lock = threading.Lock()
    step = ModelPredictiveController.step

    def timed_step(self: ModelPredictiveController, *args: Any, **kwargs: Any) -> Any:
        out = step(self, *args, **kwargs)
        with lock:
            times.append(self.decision_times_s[-1])
        return out

    ModelPredictiveController.step = timed_step  # type: ignore[method-assign, assignment]
    try:
        result = reproduce(ReproduceSettings())
    finally:
        ModelPredictiveController.step = step  # type: ignore[method-assign]
    return times, result


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--alone-seeds", type=int, default=3, help="seeds per flow for the runs alone (default 3)")
    p.add_argument("--skip-reproduce", action="store_true", help="only the runs alone")
    a = p.parse_args()
    t0 = time.perf_counter()
    summary("alone", alone(a.alone_seeds))
    print(f"  ({time.perf_counter() - t0:.1f} s)")
    if not a.skip_reproduce:
        times, result = inside_reproduce()
        summary("inside reproduce", times)
        print(f"  ({result.elapsed_s:.1f} s for {len(result.runs)} runs)")
        print(result.table())


if __name__ == "__main__":
    main()
