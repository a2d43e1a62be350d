"""The ``tripedal gait-map`` command: builds, prints, saves and plots steady and Monte-Carlo maps;
refuses bad input."""

from __future__ import annotations

from pathlib import Path

import pytest

from tripedal import cli
from tripedal.gait_map import GaitMap, MonteCarloGaitMap


def test_cli_builds_prints_saves_and_plots(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out, png = tmp_path / "map.npz", tmp_path / "map.png"
    code = cli.main(
        ["gait-map", "--mu", "0.33,0.87", "--alphas", "0:30:15", "--cycles", "2", "--transient", "1", "--out", str(out), "--plot", str(png)]
    )
    text = capsys.readouterr().out
    assert code == 0 and "M_avg [deg]" in text and "theta mu=0.33" in text
    loaded = GaitMap.load(out)
    assert loaded.alphas_deg.tolist() == [0.0, 15.0, 30.0] and loaded.mus.tolist() == [0.33, 0.87]
    row = next(line for line in text.splitlines() if line.strip().startswith("15.00")).split()
    assert float(row[-1]) == pytest.approx(loaded.theta_avg_deg[1], abs=1e-3)
    assert png.stat().st_size > 1000


def test_cli_monte_carlo_and_bad_input(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "mc.npz"
    code = cli.main(
        ["gait-map", "--mu", "0.85", "--alphas", "0,20", "--cycles", "2", "--transient", "1", "--monte-carlo", "2", "--seed", "5", "--out", str(out)]
    )
    assert code == 0 and "97.5%" in capsys.readouterr().out
    assert MonteCarloGaitMap.load(out).n_samples == 2
    assert cli.main(["gait-map", "--alphas", "0,95"]) == 2
    assert "90 deg" in capsys.readouterr().err
    assert cli.main(["gait-map", "--cycles", "2", "--transient", "2"]) == 2
    assert "transient_cycles" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        cli.main(["gait-map", "--alphas", "a:b"])
