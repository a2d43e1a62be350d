"""The ``tripedal`` command line.

:func:`build_parser` makes the parser from the subcommands' modules, each of which registers its
own subparser beside its handler: :mod:`.simulation` (``simulate``, ``gait-map``),
:mod:`.follow`, :mod:`.reproduce`, :mod:`.hardware` (``run``, ``calibrate``, ``plot-run``) and
:mod:`.virtual` (``virtual-robot``). The option groups they share are in :mod:`.options`, the
option value types in :mod:`.argtypes`, and the exit codes and one-line errors in :mod:`.exits`.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from typing import Optional

from .. import __version__
from . import exits, follow, hardware, reproduce, simulation, virtual
from .exits import ExitCode, Parser

__all__ = ["ExitCode", "build_parser", "main"]


def build_parser() -> argparse.ArgumentParser:
    """The ``tripedal`` command's parser: one subparser per subcommand, each option with its
    unit and default (the documentation's CLI reference is generated from it)."""
    parser = Parser(prog="tripedal", description="Simulate, design gaits for, and drive a friction-driven tripedal robot.")
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)
    # in the order --help lists them
    simulation.register_simulate(sub)
    simulation.register_gait_map(sub)
    hardware.register_run(sub)
    hardware.register_calibrate(sub)
    virtual.register_virtual_robot(sub)
    hardware.register_plot_run(sub)
    follow.register_follow(sub)
    reproduce.register_reproduce(sub)
    return parser


def main(argv: Optional[Sequence[str]] = None) -> ExitCode:
    """Runs ``tripedal ARGS``. Returns :class:`ExitCode` ``OK`` (0) on success, ``FAILED`` (1)
    when the work ran and failed (a run that failed, an output that could not be written),
    ``USAGE`` (2) for an input refused before the work started (bad option values exit through
    argparse with 2), ``INTERRUPTED`` (130) on Ctrl-C; each failure is one line on stderr, never
    a traceback."""
    return exits.run(build_parser, argv)
