"""``tripedal reproduce``: the paper's path-following experiment (Table III, Fig. 5) with the basic,
PI and MPC controllers over many plant seeds."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from ..experiments import ReproduceSettings
from ..model import SolverOptions
from ..plotting import FIGURE_SUFFIXES
from .argtypes import controller_names, int_in, non_negative_int, positive_int
from .exits import ExitCode
from .options import (
    MAX_WORKERS,
    Outputs,
    add_deprecated_alias,
    add_mpc_time_weight_argument,
    add_perfect_argument,
    add_plant_arguments,
    add_solver_arguments,
    imperfections_from_args,
    options_from_args,
    output_path,
)

__all__ = ["cmd_reproduce", "register_reproduce"]


def register_reproduce(sub: Any) -> None:
    """Adds ``reproduce`` to the subcommands ``sub``; its defaults are :class:`ReproduceSettings`'."""
    d = ReproduceSettings()
    p = sub.add_parser("reproduce", help="the paper's path-following experiment with basic, PI and MPC: Table III and Fig. 5")
    p.add_argument("--seeds", type=positive_int, default=d.seeds, help=f"number of plant seeds (default {d.seeds})")
    p.add_argument("--first-seed", type=non_negative_int, default=d.first_seed, help=f"first plant seed (default {d.first_seed})")
    threads = p.add_argument(
        "--threads", type=int_in(1, MAX_WORKERS), default=d.workers, help=f"threads running simulations, at most {MAX_WORKERS} (default {d.workers})"
    )
    add_deprecated_alias(p, "--workers", threads, " here (it counts threads; gait-map --workers counts processes)")
    p.add_argument(
        "--wind",
        choices=("measured", "uniform", "fitted"),
        default=d.wind,
        help="measured: 6.4 -> 4.5 m/s gradient plus turbulence; uniform: the paper's 5.5 m/s; fitted: the measured flow with the drag "
        "area fitted to the paper's rows in flow (default measured)",
    )
    add_perfect_argument(p)
    add_plant_arguments(p)
    p.add_argument(
        "--map",
        choices=("steady", "command"),
        default=d.gait_map,
        help="gait map the controllers select through: steady (the shipped steady map, the paper's) or command (the command map of "
        "--cycles-per-command, each command from rest) (default steady)",
    )
    p.add_argument(
        "--max-commands",
        type=positive_int,
        default=d.max_commands,
        help=f"most commands (each --cycles-per-command cycles) per run before it stops and counts as failed (default {d.max_commands}, "
        "the experiment's: its table counts the runs done within it)",
    )
    p.add_argument(
        "--controllers", type=controller_names, default="basic,pi,mpc", help="comma-separated controllers to run: basic, pi, mpc (default all three)"
    )
    add_mpc_time_weight_argument(p)
    plot = p.add_argument("--plot", help="write Fig. 5 (one row of 3 panels per controller) to this PNG")
    add_deprecated_alias(p, "--figure", plot)
    p.add_argument("--json", help="write the results to this JSON file")
    p.add_argument("-q", "--quiet", action="store_true", help="no progress bar (there is none either when stderr is not a terminal)")
    add_solver_arguments(p)
    p.set_defaults(func=cmd_reproduce)


def cmd_reproduce(a: argparse.Namespace) -> ExitCode:
    """Runs ``tripedal reproduce``."""
    from ..command import HOST_GAP_S
    from ..experiments import reproduce

    json_file, plot = output_path(a, "json", (".json",)), output_path(a, "plot", FIGURE_SUFFIXES)
    options = options_from_args(a)
    settings = ReproduceSettings(
        seeds=a.seeds,
        first_seed=a.first_seed,
        workers=a.threads,
        wind=a.wind,
        max_commands=a.max_commands,
        cycles_per_command=a.cycles_per_command,
        continuous=a.continuous,
        gap_s=HOST_GAP_S if a.gap is None else a.gap,
        gait_map=a.map,
        imperfections=imperfections_from_args(a),
        options=None if options == SolverOptions() else options,
        controllers=a.controllers,
        mpc_time_weight=a.mpc_time_weight,
    )
    print(f"running {len(settings.controllers)} controllers x 3 flows x {a.seeds} seeds on {a.threads} threads ...", flush=True)
    from tqdm import tqdm

    # on stderr, and only on a terminal: a log or a pipe gets the table alone
    with tqdm(
        total=len(settings.controllers) * 3 * a.seeds,
        desc="reproduce",
        unit="run",
        file=sys.stderr,
        disable=a.quiet or not sys.stderr.isatty(),
        leave=False,
    ) as bar:
        result = reproduce(settings, on_run=lambda _: bar.update())
    print(result.table())
    print(result.notes())
    print(f"{len(result.runs)} runs in {result.elapsed_s:.1f} s", flush=True)
    outputs = Outputs(a.command)
    if json_file is not None:
        outputs.write("--json", json_file, result.write_json)
    if plot is not None:
        outputs.write("--plot", plot, result.figure)
    return outputs.exit_code()
