"""Instructions per call of the model's right-hand side and Jacobian, and per step of a run, for
robots of 3 to 12 limbs: valgrind's callgrind counts, which the machine's load does not move
(timings on the shared 2-core machine vary by 10-30 %).

Builds the `calls` bench binary (`benches/calls.rs`), runs each case under callgrind with
REPEATS calls and with none, and prints (count(REPEATS) - count(0)) / REPEATS. Needs valgrind
(`apt-get install valgrind`).

Usage: python benches/instruction_counts.py [--limbs 3,4,5,6,8,12] [--repeats 20000]
"""

from __future__ import annotations

import argparse
import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
CASES = ("rhs_new_time", "rhs_same_time", "jacobian")


def build() -> Path:
    out = subprocess.run(
        ["cargo", "bench", "--bench", "calls", "--features", "fixtures", "--no-run", "--message-format=json"],
        cwd=ROOT,
        check=True,
        capture_output=True,
        text=True,
    ).stdout
    for line in out.splitlines():
        msg = json.loads(line)
        if msg.get("reason") == "compiler-artifact" and msg["target"]["name"] == "calls" and msg.get("executable"):
            return Path(msg["executable"])
    raise SystemExit("cargo built no calls binary")


def count(binary: Path, *args: str) -> tuple[int, str]:
    """Instructions the program executed under callgrind, and what it printed."""
    run = subprocess.run(
        ["valgrind", "--tool=callgrind", "--callgrind-out-file=/dev/null", str(binary), *args],
        capture_output=True,
        text=True,
        check=True,
    )
    found = re.search(r"Collected : (\d+)", run.stderr)
    if found is None:
        raise SystemExit(f"no callgrind total in: {run.stderr[-400:]}")
    return int(found.group(1)), run.stdout.strip()


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--limbs", default="3,4,5,6,8,12", help="limb counts, comma-separated (default 3,4,5,6,8,12)")
    parser.add_argument("--repeats", type=int, default=20000, help="calls per case (default 20000)")
    args = parser.parse_args()
    if shutil.which("valgrind") is None:
        print("valgrind is not installed (apt-get install valgrind)", file=sys.stderr)
        return 2
    binary = build()
    print(f"{'N':>3} " + " ".join(f"{c:>14}" for c in CASES) + f" {'run per step':>14}   [instructions]")
    for n in (int(v) for v in args.limbs.split(",")):
        base, _ = count(binary, "rhs_same_time", str(n), "0")
        row = []
        for case in CASES:
            total, _ = count(binary, case, str(n), str(args.repeats))
            row.append((total - base) / args.repeats)
        total, printed = count(binary, "run", str(n), "1")
        steps = int(printed.split()[-1])
        row.append((total - base) / steps)
        print(f"{n:>3} " + " ".join(f"{v:>14.0f}" for v in row))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
