"""Keeping what the robot measured when its file cannot be written: every output is checked
before a port is opened (:func:`check_output`), and a late write failure (disk full, folder
removed meanwhile) saves the data under a unique name elsewhere (:func:`save_elsewhere`)."""

from __future__ import annotations

import os
import stat
import tempfile
from collections.abc import Sequence
from pathlib import Path
from typing import Callable, Optional

from .. import _validation as check
from ..exceptions import DataFileError, InvalidParameterError

__all__ = ["MIN_FREE_BYTES", "check_output", "check_space", "rescue_dirs", "save_elsewhere"]

#: An output whose disk has less free space than this [bytes] is refused before the work starts
#: (a run log takes about 1 MiB per 7 000 rows; a gait map a few KiB).
MIN_FREE_BYTES = 1 << 20


def check_space(path: Path, directory: Path) -> None:
    """Raises DataFileError naming ``path`` if the disk holding ``directory`` has less than
    :data:`MIN_FREE_BYTES` free (skipped where the file system reports no sizes)."""
    path, directory = check.input_path("path", path), check.input_path("directory", directory)
    try:
        st = os.statvfs(directory)
    except (OSError, AttributeError):  # no statvfs (Windows) or no answer: the write will tell
        return
    free = st.f_bavail * st.f_frsize
    if st.f_blocks > 0 and free < MIN_FREE_BYTES:
        raise DataFileError(path, f"cannot be written: the disk holding {str(directory)!r} has only {free // 1024} KiB free")


def check_output(path: Path, overwrite: bool, what: str = "file") -> None:
    """Raises DataFileError naming ``path`` unless the work could write it: not a directory,
    not an existing file (unless ``overwrite``, and then a regular file that can be opened for
    writing), in an existing directory in which a file can be created (tried, with a nameless
    temporary file) and whose disk has :data:`MIN_FREE_BYTES` free. ``what`` names the file in
    the message ("gait map", "figure")."""
    path, overwrite, what = check.input_path("path", path), check.flag("overwrite", overwrite), check.text("what", what)
    if path.is_dir():
        raise DataFileError(path, f"is a directory, not a {what} file name")
    if path.exists() or path.is_symlink():
        if not overwrite:
            raise DataFileError(path, "exists already (pass --overwrite to replace it)")
        if not stat.S_ISREG(path.stat().st_mode):
            raise DataFileError(path, f"is not a regular file (a device, FIFO or socket): a {what} is written to a file")
        try:
            with open(path, "ab"):  # opened for writing without changing it
                pass
        except OSError as e:
            raise DataFileError(path, f"cannot be replaced: {e.strerror or e}") from None
    parent = path.parent
    if not parent.is_dir():
        raise DataFileError(path, f"its directory {str(parent)!r} does not exist")
    try:
        with tempfile.TemporaryFile(dir=parent):  # without a name where the OS allows (O_TMPFILE)
            pass
    except OSError as e:
        raise DataFileError(path, f"cannot be written: no file can be created in {str(parent)!r} ({e.strerror or e})") from None
    check_space(path, parent)


def rescue_dirs(path: Path) -> list[Path]:
    """Where data meant for ``path`` is saved when ``path`` cannot be written, in order: its own
    directory (if it still exists), the working directory, the temporary directory."""
    path = check.input_path("path", path)
    out: list[Path] = []
    for d in (path.parent, Path.cwd(), Path(tempfile.gettempdir())):
        try:
            if d.is_dir() and not any(os.path.samefile(d, o) for o in out):
                out.append(d)
        except OSError:
            continue
    return out


def save_elsewhere(write: Callable[[Path], object], path: Path, dirs: Optional[Sequence[Path]] = None) -> tuple[Optional[Path], list[str]]:
    """Saves with ``write(name)`` under a new unique name ``STEM-rescued-XXXX.SUFFIX`` in the
    first of ``dirs`` (default :func:`rescue_dirs` of ``path``) where it succeeds. Returns the
    name (None if it failed everywhere) and, per directory tried in vain, why."""
    if not callable(write):
        raise InvalidParameterError.of("write", write, "a function writing the data to the path it is given")
    path = check.input_path("path", path)
    if dirs is None:
        dirs = rescue_dirs(path)
    elif isinstance(dirs, (list, tuple)):
        dirs = [check.input_path("dirs", d) for d in dirs]
    else:
        raise InvalidParameterError.of("dirs", dirs, "None or a list of directories (str or pathlib.Path), in order")
    errors: list[str] = []
    for d in dirs:
        try:
            fd, name = tempfile.mkstemp(prefix=f"{path.stem}-rescued-", suffix=path.suffix, dir=d)
        except OSError as e:
            errors.append(f"{d}: {e.strerror or e}")
            continue
        os.close(fd)
        try:
            write(Path(name))
        except OSError as e:  # DataFileError included
            errors.append(f"{d}: {getattr(e, 'problem', None) or e.strerror or e}")
            try:
                os.unlink(name)
            except OSError:
                pass
            continue
        return Path(name), errors
    return None, errors
