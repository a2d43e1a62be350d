"""The plant and map options of `tripedal follow` and `tripedal reproduce`: the stopping plant by
default, `--continuous`, `--gap`, `--map` and the fitted wind reach the runs."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from tripedal import cli
from tripedal.turbulence import FITTED_DRAG_AREA_M2


def test_reproduce_passes_the_plant_map_and_wind_settings_to_every_run(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "r.json"
    argv = ["reproduce", "--seeds", "1", "--controllers", "basic", "--max-commands", "2"]
    assert cli.main([*argv, "--json", str(out), "--continuous", "--map", "command", "--wind", "fitted"]) == 0
    assert "continuous plant, 1 cycle(s) per command, command map" in capsys.readouterr().out
    settings = json.loads(out.read_text())["settings"]
    assert settings["continuous"] is True and settings["gait_map"] == "command" and settings["wind"] == "fitted"
    assert settings["wind_fields"]["flow_25deg"]["drag_area_m2"] == FITTED_DRAG_AREA_M2
    assert cli.main([*argv, "--gap", "0.2", "--cycles-per-command", "2"]) == 0
    assert "stop-start plant (200 ms gap), 2 cycle(s) per command, steady map" in capsys.readouterr().out


def test_follow_runs_the_stopping_plant_through_the_named_map(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    argv = ["follow", "--path", "rectangle:0.02,0.02", "--max-commands", "2", "--perfect"]
    assert cli.main([*argv, "--map", "command", "--cycles-per-command", "3"]) in (0, 1)  # a 3-cycle command map, built
    assert "command map, stop-start plant (65 ms gap)" in capsys.readouterr().out
    assert cli.main([*argv, "--continuous"]) in (0, 1)
    assert "steady map, continuous plant" in capsys.readouterr().out
    assert cli.main([*argv, "--continuous", "--gap", "0.2"]) == 2  # the continuous plant has no gap: refused, not ignored
    assert "--gap = 0.2 is not allowed: 0 or left out with --continuous" in capsys.readouterr().err
    assert cli.main([*argv, "--gap", "0.2"]) in (0, 1)
    assert "stop-start plant (200 ms gap)" in capsys.readouterr().out
    assert cli.main([*argv, "--map", str(tmp_path / "missing.npz")]) == 2
    assert "does not exist" in capsys.readouterr().err
