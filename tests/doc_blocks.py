"""The code blocks of a Markdown document (the README, the documentation's pages), and how the
tests run them: python blocks in order in one namespace, shell blocks command by command in one
folder, as a reader pasting them would."""

from __future__ import annotations

import os
import re
import shlex
import signal
import subprocess
import sys
from pathlib import Path
from typing import Optional

ROOT = Path(__file__).resolve().parent.parent

#: Flags whose value is a file the command writes.
OUTPUT_FLAGS = ("--out", "--plot", "--animate", "--figure", "--json", "--log")


def code_blocks(path: Path, language: str) -> list[tuple[int, str]]:
    """(line number, code) of each ```language block of ``path``."""
    text = path.read_text(encoding="utf-8")
    pattern = rf"^```{re.escape(language)}\n(.*?)^```"
    return [(text[: m.start()].count("\n") + 2, m.group(1)) for m in re.finditer(pattern, text, flags=re.S | re.M)]


def shell_blocks(path: Path) -> list[tuple[int, list[list[str]]]]:
    """(line number, commands) of each ```bash block: one argument list per line, comments dropped."""
    blocks = []
    for line, code in code_blocks(path, "bash"):
        commands = [shlex.split(text, comments=True) for text in code.splitlines()]
        blocks.append((line, [c for c in commands if c]))
    return blocks


def is_install(commands: list[list[str]]) -> bool:
    """A set-up block (pip install ..., the suite itself): what .ci/run runs in a fresh venv."""
    return any(c[:2] == ["pip", "install"] for c in commands)


def outputs(command: list[str]) -> list[str]:
    """The files a command of the package writes: its output flags' values, and plot-run's
    default figure (LOG.png beside the log)."""
    files = [command[i + 1] for i, a in enumerate(command[:-1]) if a in OUTPUT_FLAGS]
    if command[:2] == ["tripedal", "plot-run"] and "--out" not in command:
        files.append(command[2] + ".png")
    return files


def argv(command: list[str], scaled: list[tuple[str, str, Optional[str], str]], used: set[int]) -> list[str]:
    """The command as this interpreter runs it: ``tripedal`` is ``python -m tripedal``, a script of
    scripts/ is the repository's; a long run is scaled down by ``scaled``: (subcommand, flag,
    the document's value or None if it gives none, the value here), recording which in ``used``."""
    if command[0] == "tripedal":
        args = list(command[1:])
        for k, (sub, flag, value, here) in enumerate(scaled):
            if args[:1] != [sub]:
                continue
            if value is None and flag not in args:
                args += [flag, here]
                used.add(k)
            elif value is not None and flag in args and args[args.index(flag) + 1] == value:
                args[args.index(flag) + 1] = here
                used.add(k)
        return [sys.executable, "-m", "tripedal", *args]
    if command[0] == "python" and command[1].startswith("scripts/"):
        return [sys.executable, str(ROOT / command[1]), *command[2:]]
    raise AssertionError(f"the document runs {command[0]!r}: teach tests/doc_blocks.py to run it")


def run_shell_block(
    where: str, commands: list[list[str]], cwd: Path, scaled: Optional[list[tuple[str, str, Optional[str], str]]] = None
) -> tuple[dict[str, int], set[int]]:
    """Runs a block's commands in order in ``cwd``: each must exit 0 and write every file it is
    told to, and none may overwrite a file an earlier one wrote. ``tripedal virtual-robot`` runs
    in the background until the block ends, and the example ports ``/dev/pts/0`` and
    ``/dev/pts/1`` of later commands become its two ports. Returns the files written (name ->
    size) and which entries of ``scaled`` applied."""
    env = {**os.environ, "MPLBACKEND": "Agg"}
    scaled = scaled or []
    used: set[int] = set()
    written: dict[str, int] = {}
    robot: Optional[subprocess.Popen[str]] = None
    ports: dict[str, str] = {}
    try:
        for command in commands:
            if command[:2] == ["tripedal", "virtual-robot"]:
                robot = subprocess.Popen(argv(command, scaled, used), cwd=cwd, env=env, stdout=subprocess.PIPE, text=True)
                assert robot.stdout is not None
                ports = {f"/dev/pts/{k}": robot.stdout.readline().split(":", 1)[1].strip() for k in range(2)}
                continue
            command = [ports.get(a, a) for a in command]
            run = subprocess.run(argv(command, scaled, used), cwd=cwd, env=env, capture_output=True, text=True, timeout=300)
            assert run.returncode == 0, f"{where}: {shlex.join(command)} exited {run.returncode}:\n{run.stderr}"
            for file in outputs(command):
                size = (cwd / file).stat().st_size
                assert size > 0, f"{where}: {shlex.join(command)} did not write {file}"
                assert file not in written, f"{where}: {shlex.join(command)} overwrites {file}, written before in the same block"
                written[file] = size
    finally:
        if robot is not None:
            robot.send_signal(signal.SIGINT)
            robot.communicate(timeout=30)
    return written, used
