"""Build a small gait map (Fig. 4) and a Monte-Carlo band around it, and plot both.

    python examples/gait_map_with_bands.py [--out DIR]

Small settings so it runs in seconds: 4 amplitudes, 4 cycles, 16 Monte-Carlo samples with
mu ~ Normal(0.85, 0.043) (the paper's sandpaper). Writes ``gait_map.png``.
"""

import argparse
from pathlib import Path

from matplotlib.figure import Figure

import tripedal as tp
from tripedal.figures import plot_gait_map, plot_monte_carlo_map

parser = argparse.ArgumentParser()
parser.add_argument("--out", type=Path, default=Path("."), help="folder for the files (default .)")
out = parser.parse_args().out

alphas = [0, 10, 20, 30]
gm = tp.build_gait_map(mus=(0.33, 0.85), alphas_deg=alphas, n_cycles=4, transient_cycles=1, progress=False)
mc = tp.build_monte_carlo_map(
    16, seed=1, uncertainty=tp.Uncertainty(mu=tp.Normal(0.85, 0.043)), alphas_deg=alphas, n_cycles=4, transient_cycles=1, progress=False
)
for alpha, theta, lo, hi in zip(alphas, gm.theta_avg_deg, mc.theta_percentiles_deg[0], mc.theta_percentiles_deg[-1]):
    print(f"alpha {alpha:>2} deg: M_avg {theta:6.2f} deg, Monte-Carlo band {lo:6.2f} .. {hi:6.2f} deg")

fig = Figure(figsize=(10, 4.5), layout="constrained")
left, right = fig.subplots(1, 2)
plot_gait_map(gm, left)
plot_monte_carlo_map(mc, right, label="μ ~ N(0.85, 0.043)")
fig.savefig(out / "gait_map.png", dpi=120)
print(f"wrote {out / 'gait_map.png'}")
