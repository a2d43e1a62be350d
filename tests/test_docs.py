"""The API reference builds from the docstrings with warnings as errors."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


def test_api_reference_builds_without_warnings(tmp_path) -> None:
    pytest.importorskip("sphinx")
    run = subprocess.run(
        [sys.executable, "-m", "sphinx", "-E", "-W", "--keep-going", "-q", "-b", "html", str(ROOT / "docs" / "api"), str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert run.returncode == 0, run.stderr
    assert (tmp_path / "drawing.html").exists()


def test_every_public_module_has_a_page() -> None:
    import tripedal

    package = Path(tripedal.__file__).parent
    modules = {p.stem for p in package.glob("*.py") if not p.stem.startswith("_")} | {
        p.name for p in package.iterdir() if (p / "__init__.py").exists()
    }
    pages = {p.stem for p in (ROOT / "docs" / "api").glob("*.rst")} - {"index"}
    assert modules <= pages, f"modules without a page: {sorted(modules - pages)}"
