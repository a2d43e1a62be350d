"""Every ```python block of the README runs as written, in order, in one namespace (as a reader
pasting them into one notebook would); blocks that need the robot's serial ports are skipped."""

from __future__ import annotations

import importlib.util
import re
from pathlib import Path

import pytest

README = Path(__file__).resolve().parent.parent / "README.md"


def python_blocks() -> list[tuple[int, str]]:
    """(line number, code) of each ```python block."""
    text = README.read_text(encoding="utf-8")
    return [(text[: m.start()].count("\n") + 2, m.group(1)) for m in re.finditer(r"^```python\n(.*?)^```", text, flags=re.S | re.M)]


def needs_hardware(code: str) -> bool:
    return "/dev/tty" in code or "COM3" in code


def test_readme_has_python_blocks() -> None:
    blocks = python_blocks()
    assert len(blocks) >= 4
    assert sum(needs_hardware(code) for _, code in blocks) == 1  # only the one driving the real robot


def test_readme_python_blocks_run(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import matplotlib.pyplot as plt

    monkeypatch.chdir(tmp_path)
    namespace: dict[str, object] = {}
    has_pandas = importlib.util.find_spec("pandas") is not None
    ran = 0
    for line, code in python_blocks():
        if needs_hardware(code) or ("to_pandas" in code and not has_pandas):
            continue
        exec(compile(code, f"README.md, block at line {line}", "exec"), namespace)
        ran += 1
    plt.close("all")
    assert ran >= 3
    assert (tmp_path / "walk.gif").exists() and (tmp_path / "map.npz").exists()
