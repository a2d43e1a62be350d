"""How long `tripedal SUBCOMMAND` takes to exit after Ctrl-C, in the middle of its work.

Each case starts the command in a child process, waits until it is well into its work, sends
SIGINT and times the exit (the interpreter's shutdown included). Prints per case the median and
the worst of --repeat runs, and the exit statuses seen (130 expected). Target: well under 0.5 s.

    python benches/cli_interrupt.py --repeat 6
"""

from __future__ import annotations

import argparse
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

TARGET_S = 0.5

CASES = {
    "reproduce": (["reproduce", "--seeds", "200"], 2.5),
    "simulate": (["simulate", "--amplitudes", "10,30,-30", "--cycles", "900", "--method", "rk45"], 2.5),
    "follow": (["follow", "--path", "rectangle:0.3,0.2", "--controller", "mpc", "--max-commands", "1000"], 3.0),
    "gait-map": (["gait-map", "--monte-carlo", "2000", "--alphas", "0:30:1"], 4.0),
    "gait-map --workers 2": (["gait-map", "--workers", "2", "--monte-carlo", "2000", "--alphas", "0:30:1"], 6.0),
}


def once(argv: list[str], wait: float, folder: Path) -> tuple[float, int]:
    child = subprocess.Popen([sys.executable, "-m", "tripedal", *argv], cwd=folder, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    time.sleep(wait)
    sent = time.monotonic()
    child.send_signal(signal.SIGINT)
    child.communicate(timeout=120)
    return time.monotonic() - sent, child.returncode


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeat", type=int, default=6, help="interruptions per case (default 6)")
    p.add_argument("--case", choices=sorted(CASES), action="append", help="only these cases (default all)")
    a = p.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        for name in a.case or CASES:
            argv, wait = CASES[name]
            times, codes = [], set()
            for _ in range(a.repeat):
                elapsed, code = once(argv, wait, Path(tmp))
                times.append(elapsed)
                codes.add(code)
            print(
                f"{name:22} median {statistics.median(times):.3f} s, worst {max(times):.3f} s of {a.repeat} "
                f"(target {TARGET_S} s); exit {sorted(codes)}; all: {[round(t, 3) for t in times]}"
            )


if __name__ == "__main__":
    main()
