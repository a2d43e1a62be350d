"""Builds the shipped gait maps: the steady default map (default_gait_map.npz) and the command
maps for 1 and 2 cycles per command (command_map_1cycle.npz, command_map_2cycles.npz).

The paper's robot (tripedal.Robot() defaults), mus 0.33, 0.59, 0.87, alpha 0..30 deg in 1 deg
steps, solver rtol 1e-6, atol 1e-9 (the rest of SolverOptions at its defaults). The steady map:
10 cycles of which the first 2 are transient. Each command map: one command from rest as the
firmware runs it, its cycles then the host's 65 ms gap (tripedal.command.CommandSpec). Rerun
after any change to the model or the solver defaults: tests/test_gait_map.py and
tests/test_command_maps.py check the shipped maps against fresh builds of a few entries.
Writes the three maps into the current folder unless ``--out-dir`` says where; from the
repository root, the shipped maps and the README's figures are rebuilt with

    python scripts/build_default_map.py --out-dir python/tripedal/data [--plot docs/gait_map.png] [--command-plot docs/command_maps.png]
    python scripts/build_default_map.py --skip-map --mc-plot docs/gait_map_mc.png [--mc-samples 20]

``--mc-plot`` also draws the Monte-Carlo band for the paper's two surfaces, mu = 0.85 +- 0.043
(sandpaper) and 0.33 +- 0.012 (polymer tape), with a 0.5 deg per-limb amplitude error, seed 0.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from tripedal import Robot, SolverOptions
from tripedal.command import CommandSpec
from tripedal.gait_map import COMMAND_MAP_FILES, DEFAULT_MAP_FILE, GaitMap, Normal, Uncertainty, build_gait_map, build_monte_carlo_map

#: The settings of the shipped map; the test rebuilds part of it with exactly these.
SETTINGS = dict(mus=(0.33, 0.59, 0.87), alphas_deg=np.arange(0, 31), n_cycles=10, transient_cycles=2)
#: The settings of the shipped command maps (the spec's gap is tripedal.command.HOST_GAP_S).
COMMAND_SETTINGS = dict(mus=(0.33, 0.59, 0.87), alphas_deg=np.arange(0, 31))
OPTIONS = SolverOptions(rtol=1e-6, atol=1e-9)


def plot_command_maps(steady: GaitMap, commands: dict[int, GaitMap], path: str) -> None:
    """M_avg of the steady map and of each command map, with each command map's per-mu curves,
    and each command map's turn per command."""
    from tripedal.plotting import new_figure, save

    fig = new_figure(figsize=(11.0, 4.5))
    ax, turn_ax = fig.subplots(1, 2)
    ax.plot(steady.alphas_deg, steady.theta_avg_deg, "k-", lw=2.0, label="steady map M_avg (the paper's)")
    turn_ax.plot(steady.alphas_deg, steady.turn_for(steady.alphas_deg), "k-", lw=2.0, label="steady map, per cycle")
    for i, (cycles, gm) in enumerate(sorted(commands.items())):
        colour = f"C{3 * i}"
        ax.plot(gm.alphas_deg, gm.theta_avg_deg, "-", color=colour, lw=2.0, label=f"command map, {cycles} cycle(s), M_avg")
        mus = ", ".join(f"{mu:g}" for mu in gm.mus)
        for j in range(len(gm.mus)):
            ax.plot(gm.alphas_deg, gm.theta_deg[j], ":", color=colour, lw=1.0, label=f"  each mu ({mus})" if j == 0 else None)
        turn_ax.plot(gm.alphas_deg, gm.turn_for(gm.alphas_deg), "-", color=colour, lw=2.0, label=f"command map, {cycles} cycle(s), per command")
    ax.axhline(60.0, color="0.6", lw=0.8)
    ax.set_xlabel("alpha [deg]")
    ax.set_ylabel("theta [deg]")
    ax.set_title("direction of [alpha, 30, -30]: steady gait against one command from rest", fontsize="medium")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize="small")
    turn_ax.set_xlabel("alpha [deg]")
    turn_ax.set_ylabel("body turn [deg]")
    turn_ax.set_title("body turn, averaged over the maps' mus", fontsize="medium")
    turn_ax.grid(True, alpha=0.3)
    turn_ax.legend(fontsize="small")
    save(fig, path)
    print(f"wrote {path}")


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
    parser.add_argument("--out-dir", default=".", help="folder to write the three maps to (default: here)")
    parser.add_argument("--plot", help="also write Fig. 4 to this PNG")
    parser.add_argument("--command-plot", help="also write the steady and command maps side by side to this PNG")
    parser.add_argument("--skip-map", action="store_true", help="do not rebuild the maps")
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
    out = Path(a.out_dir) / DEFAULT_MAP_FILE
    gm.save(out)
    print(f"wrote {out}")
    commands = {}
    for cycles, name in COMMAND_MAP_FILES.items():
        t0 = time.perf_counter()
        commands[cycles] = build_gait_map(Robot(), options=OPTIONS, per_command=CommandSpec(cycles=cycles), **COMMAND_SETTINGS)  # type: ignore[arg-type]
        out = Path(a.out_dir) / name
        commands[cycles].save(out)
        print(f"command map, {cycles} cycle(s): built in {time.perf_counter() - t0:.1f} s; wrote {out}")
    if a.plot:
        from tripedal.plotting import save

        save(gm.plot(), a.plot)
        print(f"wrote {a.plot}")
    if a.command_plot:
        plot_command_maps(gm, commands, a.command_plot)


if __name__ == "__main__":
    main()
