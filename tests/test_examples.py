"""Every script in examples/ runs to the end, within its time budget, and writes its files, and
runs again in the same folder (a user runs an example twice); scripts/ write where they are told,
by default into the current folder, never into docs/ or the package unless asked."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = ROOT / "examples"
SCRIPTS = ROOT / "scripts"

WRITES = {
    "simulate_and_animate.py": ["robot.png", "trajectory.png", "walk.gif"],
    "gait_map_with_bands.py": ["gait_map.png"],
    "follow_in_wind.py": ["follow.png", "follow.gif"],
    "drive_virtual_robot.py": ["run.csv", "run.png"],
}
ENV = {**os.environ, "MPLBACKEND": "Agg"}


def test_every_example_is_listed() -> None:
    assert sorted(p.name for p in EXAMPLES.glob("*.py")) == sorted(WRITES)


@pytest.mark.parametrize("name", sorted(WRITES))
def test_example_runs_twice_in_the_same_folder(name: str, tmp_path: Path) -> None:
    if name == "drive_virtual_robot.py" and os.name != "posix":
        pytest.skip("the virtual robot needs POSIX pseudo-terminals")
    for attempt in (1, 2):
        run = subprocess.run([sys.executable, str(EXAMPLES / name), "--out", str(tmp_path)], capture_output=True, text=True, timeout=60, env=ENV)
        assert run.returncode == 0, f"run {attempt}: {run.stderr}"
        for file in WRITES[name]:
            assert (tmp_path / file).stat().st_size > 0, f"{name} did not write {file}"


def test_fig3_script_writes_into_the_current_folder(tmp_path: Path) -> None:
    committed = (ROOT / "docs" / "fig3.png").read_bytes()
    run = subprocess.run(
        [sys.executable, str(SCRIPTS / "fig3.py"), "--cycles", "2"], capture_output=True, text=True, timeout=60, env=ENV, cwd=tmp_path
    )
    assert run.returncode == 0, run.stderr
    assert (tmp_path / "fig3.png").stat().st_size > 10_000
    assert (ROOT / "docs" / "fig3.png").read_bytes() == committed


class _Parsed(Exception):
    pass


@pytest.mark.parametrize("name", sorted(p.name for p in SCRIPTS.glob("*.py")))
def test_no_script_defaults_to_a_committed_folder(name: str, monkeypatch: pytest.MonkeyPatch) -> None:
    # The script's own parser, caught where main() parses: every path default is relative (the
    # current folder), so docs/ and the package's data are written only when given.
    import argparse
    import runpy

    parsers: list[argparse.ArgumentParser] = []

    def catch(self: argparse.ArgumentParser, *args: object, **kwargs: object) -> None:
        parsers.append(self)
        raise _Parsed

    monkeypatch.setattr(argparse.ArgumentParser, "parse_args", catch)
    monkeypatch.setattr(sys, "argv", [name])
    with pytest.raises(_Parsed):
        runpy.run_path(str(SCRIPTS / name), run_name="__main__")
    defaults = [a.default for a in parsers[0]._actions] + [a.const for a in parsers[0]._actions]
    paths = [Path(d) for d in defaults if isinstance(d, (str, Path)) and ("/" in str(d) or "." in str(d))]
    required = [a.dest for a in parsers[0]._actions if a.required]  # an output with no default cannot default to docs/
    assert paths or required, "the script has no output default to check and no required output"
    assert not [p for p in paths if p.is_absolute() or "docs" in p.parts or "data" in p.parts], paths
