"""The 3 x 3 reproduction: PI against basic, MPC beside them, determinism, the JSON schema,
table and figure, the plant and map settings.

One small reproduction (2 seeds, 18 runs on 2 threads, the stopping plant in the flow fitted to
the paper) is shared by most tests of this module.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from determinism import assert_same_build
from tripedal import InvalidParameterError
from tripedal.command import HOST_GAP_S
from tripedal.control import default_selector
from tripedal.experiments import CONDITIONS, CONTROLLERS, PAPER_REDUCTION_PCT, PAPER_TABLE_III, ReproduceSettings, Reproduction, reproduce, run_one
from tripedal.gait_map import default_command_map, default_gait_map
from tripedal.turbulence import FITTED_DRAG_AREA_M2

SETTINGS = ReproduceSettings(seeds=2, workers=2, max_commands=60, wind="fitted")


@pytest.fixture(scope="module")
def result() -> Reproduction:
    return reproduce(SETTINGS)


@pytest.mark.parametrize("condition", list(CONDITIONS))
def test_pi_beats_basic_on_delta_in_every_flow(result: Reproduction, condition: str) -> None:
    basic, pi = result.summary(condition, "basic"), result.summary(condition, "pi")
    assert basic["runs"] == pi["runs"] == 2
    assert pi["delta_m"] < basic["delta_m"]
    assert pi["mean_error_m"] < basic["mean_error_m"]


def test_runs_are_deterministic_per_seed_whatever_the_thread_count(result: Reproduction) -> None:
    again = run_one(SETTINGS, "flow_25deg", "pi", 1, default_selector())
    (before,) = [r for r in result.runs if (r.condition, r.controller, r.seed) == ("flow_25deg", "pi", 1)]
    assert_same_build(again.samples, before.samples, "one run alone against the same run in the threaded reproduction")
    assert again.delta_m == before.delta_m


def test_json_has_settings_seeds_conditions_and_the_paper(result: Reproduction, tmp_path: Path) -> None:
    data = json.loads(result.write_json(tmp_path / "r.json").read_text())
    assert set(data) >= {"settings", "seeds", "conditions", "paper"}
    assert data["seeds"] == 2 and data["settings"]["seeds"] == 2
    assert set(data["conditions"]) == set(CONDITIONS) == set(data["paper"])
    for c, cell in data["conditions"].items():
        assert math.isfinite(cell["mpc_reduction_pct"])
        for k in CONTROLLERS:
            m = cell[k]
            assert isinstance(m["delta_m"], float) and isinstance(m["mean_error_m"], float)
            assert isinstance(m["completed"], bool)
            assert m["completion_s"] is None or isinstance(m["completion_s"], float)
            assert m["delta_m"] == pytest.approx(np.mean([r.delta_m for r in result.select(c, k)]))
            assert k == "mpc" or data["paper"][c][k] == PAPER_TABLE_III[c][k]
    assert [data["paper"][c]["reduction_pct"] for c in CONDITIONS] == [46, 65, 49] == list(PAPER_REDUCTION_PCT.values())


def test_table_sets_the_simulation_beside_the_paper(result: Reproduction) -> None:
    table = result.table()
    for value in ("3.39", "8.12", "5.34", "1.81", "2.81", "2.73"):
        assert value in table
    assert f"{result.summary('no_flow', 'pi')['delta_m']:.2f}" in table
    assert f"{result.summary('flow_25deg', 'mpc')['delta_m']:.2f}" in table
    assert "Reduction by MPC against With PI" in table


def test_every_controller_runs_every_condition_and_seed(result: Reproduction) -> None:
    for c in CONDITIONS:
        for k in CONTROLLERS:
            assert result.summary(c, k)["runs"] == 2


def test_a_subset_of_controllers_runs_alone_and_keeps_their_order() -> None:
    settings = ReproduceSettings(seeds=1, max_commands=2, controllers=("pi", "basic"))
    assert settings.controllers == ("basic", "pi")
    rep = reproduce(settings)
    assert {r.controller for r in rep.runs} == {"basic", "pi"}
    assert "mpc" not in rep.to_json()["conditions"]["no_flow"]
    assert math.isnan(rep.reduction_pct("no_flow", "mpc", "pi"))


def test_the_plant_stops_between_commands_unless_continuous_and_the_map_is_the_one_asked_for() -> None:
    def last_sample_time(**kwargs: object) -> float:
        run = run_one(ReproduceSettings(max_commands=3, controllers=("basic",), **kwargs), "flow_25deg", "basic", 0, default_selector())  # type: ignore[arg-type]
        assert run.n_commands == 3 and len(run.command_xy) == 4
        return float(run.samples[-1, 0])

    assert last_sample_time() == pytest.approx(3 * (1.0 + HOST_GAP_S))
    assert last_sample_time(continuous=True) == pytest.approx(3.0)
    assert last_sample_time(cycles_per_command=2, gap_s=0.2) == pytest.approx(3 * 2.2)
    assert ReproduceSettings().selection_map() is default_gait_map()
    assert ReproduceSettings(gait_map="command", cycles_per_command=2).selection_map() is default_command_map(2)
    built = ReproduceSettings(gait_map="command", cycles_per_command=3).selection_map()
    assert built.command is not None and built.command.cycles == 3
    fitted = ReproduceSettings(wind="fitted").as_dict()["wind_fields"]["flow_0deg"]
    assert fitted["drag_area_m2"] == FITTED_DRAG_AREA_M2 and fitted["gradient_per_m"] < 0.0


def test_figure_is_written(result: Reproduction, tmp_path: Path) -> None:
    fig = result.figure(tmp_path / "fig5.png")
    assert (tmp_path / "fig5.png").stat().st_size > 20_000
    assert len([ax for ax in fig.axes if ax.get_title().startswith("(")]) == 9


@pytest.mark.parametrize(
    "kwargs, words",
    [
        ({"seeds": 0}, "seeds"),
        ({"wind": "gale"}, "wind"),
        ({"gait_map": "measured"}, "gait_map"),
        ({"gap_s": -0.1}, "gap_s"),
        ({"drag_area_m2": 0.0}, "drag_area_m2"),
        ({"controllers": ()}, "controllers"),
        ({"controllers": ("pi", "pid")}, "controllers"),
        ({"controllers": ("pi", "pi")}, "controllers"),
        ({"mpc_time_weight": -1.0}, "mpc_time_weight"),
        ({"kp_deg_per_cm": -1.0}, "kp_deg_per_cm"),
        ({"rectangle_m": (0.0, 0.05)}, "width"),
    ],
)
def test_bad_settings(kwargs: dict[str, Any], words: str) -> None:
    with pytest.raises(InvalidParameterError, match=words):
        ReproduceSettings(**kwargs)


def test_to_pandas_has_one_row_per_run_and_its_means_are_the_table(result: Reproduction) -> None:
    pytest.importorskip("pandas")
    df = result.to_pandas()
    assert len(df) == len(result.runs)
    assert list(df.columns[:6]) == ["condition", "controller", "seed", "delta_m", "completion_s", "completed"]
    means = df.groupby(["condition", "controller"]).delta_m.mean()
    for c in CONDITIONS:
        for k in CONTROLLERS:
            assert means[(c, k)] == pytest.approx(result.summary(c, k)["delta_m"], rel=1e-12)
    assert df.completed.sum() == sum(r.completed for r in result.runs)


def test_notes_give_this_results_ratio_to_the_paper_and_explain_a_negative_reduction(result: Reproduction) -> None:
    text = " ".join(result.notes().split())
    ratios = [result.summary(c, k)["delta_m"] / PAPER_TABLE_III[c][k]["delta_m"] for c in CONDITIONS for k in ("basic", "pi")]
    assert f"{min(ratios):.1f}-{max(ratios):.1f} times the paper's" in text
    assert "every camera frame (60 Hz)" in text and "A negative reduction means" in text


class _Terminal:
    """A stderr that says it is a terminal and keeps what is written to it."""

    def __init__(self) -> None:
        self.text = ""

    def write(self, s: str) -> int:
        self.text += s
        return len(s)

    def flush(self) -> None:
        pass

    def isatty(self) -> bool:
        return True


@pytest.mark.parametrize(("terminal", "quiet", "bar"), [(True, False, True), (True, True, False), (False, False, False)])
def test_cli_progress_bar_only_on_a_terminal_and_not_with_quiet(
    terminal: bool, quiet: bool, bar: bool, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    import sys

    from tripedal import cli

    err = _Terminal()
    if terminal:
        monkeypatch.setattr(sys, "stderr", err)
    args = ["reproduce", "--seeds", "1", "--controllers", "basic", "--max-commands", "3"] + (["--quiet"] if quiet else [])
    assert cli.main(args) == 0
    out = capsys.readouterr()
    assert ("reproduce:" in err.text and "run" in err.text) == bar
    assert "reproduce:" not in out.err and "reproduce:" not in out.out  # never on stdout, nor on a stderr that is no terminal
    assert "times the paper's" in out.out and "A negative reduction means" in out.out
