"""Builds the shipped default gait map, python/tripedal/data/default_gait_map.npz.

The paper's robot (tripedal.Robot() defaults), mus 0.33, 0.59, 0.87, alpha 0..30 deg in 1 deg
steps, 10 cycles of which the first 2 are transient, solver rtol 1e-6, atol 1e-9 (the rest of
SolverOptions at its defaults). Rerun after any change to the model or the solver defaults:
tests/test_gait_map.py checks the shipped map against a fresh build of a few alphas.

    python scripts/build_default_map.py [--plot docs/gait_map.png]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from tripedal import Robot, SolverOptions
from tripedal.gait_map import DEFAULT_MAP_FILE, build_gait_map

#: The settings of the shipped map; the test rebuilds part of it with exactly these.
SETTINGS = dict(mus=(0.33, 0.59, 0.87), alphas_deg=np.arange(0, 31), n_cycles=10, transient_cycles=2)
OPTIONS = SolverOptions(rtol=1e-6, atol=1e-9)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", default=str(Path(__file__).resolve().parents[1] / "python" / "tripedal" / "data" / DEFAULT_MAP_FILE))
    parser.add_argument("--plot", help="also write Fig. 4 to this PNG")
    a = parser.parse_args()
    t0 = time.perf_counter()
    gm = build_gait_map(Robot(), options=OPTIONS, **SETTINGS)  # type: ignore[arg-type]
    print(f"built in {time.perf_counter() - t0:.1f} s, {int(gm.nfev.sum())} right-hand sides")
    gm.save(a.out)
    print(f"wrote {a.out}")
    if a.plot:
        from tripedal.plotting import save

        save(gm.plot(), a.plot)
        print(f"wrote {a.plot}")


if __name__ == "__main__":
    main()
