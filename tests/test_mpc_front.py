"""scripts/mpc_front.py on a tiny setting: it runs every cell, tabulates and draws the front."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path
from types import ModuleType

import pytest

from tripedal.exceptions import InvalidParameterError
from tripedal.experiments import ReproduceSettings


def _script() -> ModuleType:
    file = Path(__file__).resolve().parent.parent / "scripts" / "mpc_front.py"
    spec = importlib.util.spec_from_file_location("mpc_front", file)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # its dataclasses look their module up by name
    spec.loader.exec_module(module)
    return module


def test_front_on_a_short_path_tabulates_and_draws_every_point(tmp_path: Path) -> None:
    # One seed, two weights and PI, in no flow on a 3 x 2 cm rectangle.
    front = _script()
    settings = ReproduceSettings(rectangle_m=(0.03, 0.02), max_commands=12)
    points = front.front((1.0, 4.0), seeds=1, conditions=("no_flow",), references=("pi",), settings=settings)
    assert [(p.controller, p.time_weight) for p in points] == [("mpc", 1.0), ("mpc", 4.0), ("pi", None)]
    assert all(len(p.runs) == 1 and p.runs[0].seed == 0 for p in points)
    text = front.table(points)
    assert len(text.splitlines()) == 1 + len(points) and "w 4" in text and "PI" in text
    png = front.plot(points, tmp_path / "front.png")
    assert png.stat().st_size > 10_000


@pytest.mark.parametrize(("name", "kwargs"), [("weights", {"weights": (-1.0,)}), ("conditions", {"conditions": ("gale",)}), ("seeds", {"seeds": 0})])
def test_front_refuses_bad_settings_by_name(name: str, kwargs: dict[str, object]) -> None:
    with pytest.raises(InvalidParameterError) as info:
        _script().front(**kwargs)
    assert info.value.name == name
