"""A folder in which this process cannot create files, for the tests of outputs that must be
refused before a board is touched."""

from __future__ import annotations

import shutil
import subprocess
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import pytest


def _can_create(folder: Path) -> bool:
    try:
        with tempfile.TemporaryFile(dir=folder):
            return True
    except OSError:
        return False


@contextmanager
def read_only_dir(path: Path) -> Iterator[Path]:
    """Makes the folder ``path`` (mode 0o555; where that does not stop this process, as for
    root, also immutable with ``chattr +i``) and yields it; skips the test where neither works."""
    path.mkdir()
    path.chmod(0o555)
    immutable = False
    try:
        if _can_create(path) and shutil.which("chattr"):
            immutable = subprocess.run(["chattr", "+i", str(path)], capture_output=True).returncode == 0
        if _can_create(path):
            pytest.skip("cannot make a folder read-only for this process (root, and no chattr +i here)")
        yield path
    finally:
        if immutable:
            subprocess.run(["chattr", "-i", str(path)], check=True)
        path.chmod(0o755)
