"""The paper's rectangle on a table of two materials (polymer 0.33 / sandpaper 0.88), and the
open-loop boundary sweep.

Writes ``surface_experiment.json`` and ``surface_experiment.png`` into ``--out`` (default the current
folder; Table III-style:
Delta and T_c of the basic update, PI with M_avg, PI with the adaptive map, each of the PIs with
the stall escape, 10 seeds on 4 tables; with ``--with-mpc`` also the model-predictive follower on
its nominal robot and on the table) and ``surface_sweep.png`` (how far each commanded
direction gets towards a boundary across it):
``python scripts/surface_experiment.py [--with-mpc]`` (25 s on 2 cores; about 6 min with the MPCs,
10 min on the stopping plant with the cores shared); ``--out docs`` rebuilds the files of
docs/surface.md; ``--continuous`` runs the former, continuous plant.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from tripedal.mixed_table import DEFAULT_MIXED_CONTROLLERS, MixedTableSettings, boundary_sweep, mixed_table


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=10, help="plant seeds (default 10)")
    parser.add_argument("--threads", type=int, default=2, help="threads (default 2); gait-map's --workers counts processes")
    parser.add_argument("--out", type=Path, default=Path("."), help="folder for the JSON and the figures (default the current folder)")
    parser.add_argument(
        "--with-mpc",
        action="store_true",
        help="also the model-predictive follower: nominal, on the table, on the table 2 commands ahead (about 6 min)",
    )
    parser.add_argument("--continuous", action="store_true", help="the continuous plant (commands back to back) instead of the stopping one")
    a = parser.parse_args()
    controllers = DEFAULT_MIXED_CONTROLLERS + (("mpc", "mpc_table", "mpc_table_h2") if a.with_mpc else ())
    result = mixed_table(MixedTableSettings(seeds=a.seeds, workers=a.threads, controllers=controllers, continuous=a.continuous))
    print(result.table())
    print(f"{len(result.runs)} runs in {result.elapsed_s:.1f} s")
    result.write_json(a.out / "surface_experiment.json")
    result.figure(a.out / "surface_experiment.png")
    start = time.perf_counter()
    sweep = boundary_sweep()
    print(f"boundary sweep: {sweep.travelled_m.size * 2} runs in {time.perf_counter() - start:.1f} s")
    for (before, after), row, plain in zip(sweep.pairs, sweep.travelled_m, sweep.uniform_m):
        crossed = sweep.directions_deg[row > sweep.distance_m]
        median, alone = 100 * np.median(row), 100 * np.median(plain)
        print(f"  {before:g} -> {after:g}: crossed at {np.round(crossed, 1).tolist()} deg; median distance {median:.1f} cm (alone {alone:.1f} cm)")
    sweep.plot(path=a.out / "surface_sweep.png")
    print(f"wrote {a.out / 'surface_experiment.json'}, {a.out / 'surface_experiment.png'}, {a.out / 'surface_sweep.png'}")


if __name__ == "__main__":
    main()
