"""Every script in examples/ runs to the end, within its time budget, and writes its files."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"

WRITES = {
    "simulate_and_animate.py": ["robot.png", "trajectory.png", "walk.gif"],
    "gait_map_with_bands.py": ["gait_map.png"],
    "follow_in_wind.py": ["follow.png", "follow.gif"],
    "drive_virtual_robot.py": ["run.csv", "run.png"],
}


def test_every_example_is_listed() -> None:
    assert sorted(p.name for p in EXAMPLES.glob("*.py")) == sorted(WRITES)


@pytest.mark.parametrize("name", sorted(WRITES))
def test_example_runs(name: str, tmp_path: Path) -> None:
    if name == "drive_virtual_robot.py" and os.name != "posix":
        pytest.skip("the virtual robot needs POSIX pseudo-terminals")
    env = {**os.environ, "MPLBACKEND": "Agg"}
    run = subprocess.run([sys.executable, str(EXAMPLES / name), "--out", str(tmp_path)], capture_output=True, text=True, timeout=60, env=env)
    assert run.returncode == 0, run.stderr
    for file in WRITES[name]:
        assert (tmp_path / file).stat().st_size > 0, f"{name} did not write {file}"
