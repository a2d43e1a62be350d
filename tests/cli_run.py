"""The command line run in this process, for the CLI tests."""

from __future__ import annotations

import contextlib
import io

from tripedal import cli


def run_cli(argv: list[str]) -> tuple[int, str, str]:
    """``tripedal.cli.main(argv)``: its exit status (argparse's refusal as its SystemExit
    code, 2 when it has none), stdout and stderr."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code: int = cli.main(argv)
        except SystemExit as e:
            code = int(e.code) if isinstance(e.code, int) else 2
    return code, out.getvalue(), err.getvalue()
