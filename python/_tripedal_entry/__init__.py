"""The ``tripedal`` console script's entry point.

Ctrl-C while the package is still being imported (about half a second: NumPy, the Rust core,
matplotlib's pieces) ends the command like Ctrl-C at any later moment: one line and exit status
130, no traceback. The module lives outside the ``tripedal`` package because importing anything
inside it imports the whole package first.
"""

import sys


def main() -> int:
    """Imports and runs :func:`tripedal.cli.main`; returns its exit status."""
    try:
        from tripedal.cli import main as run
    except KeyboardInterrupt:
        sys.stderr.write("tripedal: interrupted\n")
        return 130
    return run()
