"""Builds the default gait map that the package ships as python/tripedal/data/default_gait_map.npz.

The paper's robot (tripedal.Robot() defaults), mus 0.33, 0.59, 0.87, alpha 0..30 deg in 1 deg
steps, 10 cycles of which the first 2 are transient, solver rtol 1e-6, atol 1e-9 (the rest of
SolverOptions at its defaults). Rerun after any change to the model or the solver defaults:
tests/test_gait_map.py checks the shipped map against a fresh build of a few alphas.
Writes ``default_gait_map.npz`` in the current folder unless ``--out`` says where; from the
repository root, the shipped map and the README's figures are rebuilt with

    python scripts/build_default_map.py --out python/tripedal/data/default_gait_map.npz [--plot docs/gait_map.png]
    python scripts/build_default_map.py --skip-map --mc-plot docs/gait_map_mc.png [--mc-samples 20]

``--mc-plot`` also draws the Monte-Carlo band for the paper's two surfaces, mu = 0.85 +- 0.043
(sandpaper) and 0.33 +- 0.012 (polymer tape), with a 0.5 deg per-limb amplitude error, seed 0.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from tripedal import Robot, SolverOptions
from tripedal.gait_map import DEFAULT_MAP_FILE, Normal, Uncertainty, build_gait_map, build_monte_carlo_map

#: The settings of the shipped map; the test rebuilds part of it with exactly these.
SETTINGS = dict(mus=(0.33, 0.59, 0.87), alphas_deg=np.arange(0, 31), n_cycles=10, transient_cycles=2)
OPTIONS = SolverOptions(rtol=1e-6, atol=1e-9)


def plot_monte_carlo(path: str, n_samples: int) -> None:
    from tripedal.plotting import new_axes, save

    ax = new_axes(figsize=(5.5, 4.5))
    for i, (mu, std) in enumerate(((0.85, 0.043), (0.33, 0.012))):
        t0 = time.perf_counter()
        unc = Uncertainty(mu=Normal(mu, std), amplitude_error_deg=Normal(0.0, 0.5))
        mc = build_monte_carlo_map(n_samples, 0, unc, alphas_deg=np.arange(0, 31, 2), options=OPTIONS)
        print(
            f"Monte-Carlo mu {mu} +- {std}: {n_samples} x 16 runs in {time.perf_counter() - t0:.1f} s, "
            f"widest 2.5-97.5 % band {np.max(np.ptp(mc.theta_percentiles_deg[[0, -1]], axis=0)):.2f} deg"
        )
        mc.plot(ax, color=f"C{3 * i}", label=f"μ {mu} ± {std}")
    ax.set_title(f"Monte-Carlo gait map, amplitude error 0.5 deg, {n_samples} samples")
    save(ax, path)
    print(f"wrote {path}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", default=DEFAULT_MAP_FILE, help=f"the map to write (default {DEFAULT_MAP_FILE} here)")
    parser.add_argument("--plot", help="also write Fig. 4 to this PNG")
    parser.add_argument("--skip-map", action="store_true", help="do not rebuild the default map")
    parser.add_argument("--mc-plot", help="write the Monte-Carlo band figure to this PNG")
    parser.add_argument("--mc-samples", type=int, default=20, help="Monte-Carlo samples per surface (default 20)")
    a = parser.parse_args()
    if a.mc_plot:
        plot_monte_carlo(a.mc_plot, a.mc_samples)
    if a.skip_map:
        return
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
