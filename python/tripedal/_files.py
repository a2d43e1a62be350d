"""Data files read and written safely: every loader of the package reads through here.

- Inputs are opened without blocking and must be regular files: a FIFO, a device (``/dev/zero``),
  a socket or a directory is refused before a byte is read.
- Sizes are checked before anything is read or allocated: the file's size against a budget,
  each ``.npz`` member's declared uncompressed size and its ``.npy`` header's shape and dtype
  against the budget before it is decompressed (a zip bomb, or a header claiming 1e12
  elements, is refused at its header), and JSON's nesting depth before it is parsed.
- ``.npz`` members are read by this module's own ``.npy`` reader: numbers and text only, never
  a pickle or an object array.
- Every problem raises :class:`~tripedal.exceptions.DataFileError` naming the file and what is
  wrong with it.

Outputs: :func:`writable_target` refuses an existing target that is not a regular file (a
FIFO would block the writer for ever), and :func:`replacing` writes through a temporary file in
the same directory that replaces the target only once it is complete, so a failed write (a full
disk) leaves any earlier file of that name intact and no partial file behind.
"""

from __future__ import annotations

import ast
import contextlib
import json
import os
import re
import secrets
import stat
import struct
import zipfile
import zlib
from collections.abc import Iterator
from pathlib import Path
from typing import IO, Any, Union

import numpy as np

from .exceptions import DataFileError

__all__ = [
    "DAMAGE",
    "FILE_BUDGET",
    "JSON_DEPTH",
    "NPZ_MEMBERS",
    "TEXT_BUDGET",
    "PathLike",
    "loads_json",
    "open_regular",
    "read_bytes",
    "read_npz",
    "read_text",
    "replacing",
    "writable_target",
]

#: A file name: a string or a :class:`pathlib.Path`.
PathLike = Union[str, Path]

#: Most bytes a binary data file (.npz, image) may hold, and most bytes the arrays of one
#: ``.npz`` may decompress to (1 GiB): more than anything the package writes (a trajectory at
#: the 400 MB per-array budget of ``tripedal._validation.ELEMENT_BUDGET``).
FILE_BUDGET = 1 << 30
#: Most bytes a text data file (CSV, JSON) may hold (256 MiB: a run log of several hours at 60 Hz).
TEXT_BUDGET = 256 << 20
#: Most members an ``.npz`` file may have.
NPZ_MEMBERS = 256
#: Deepest nesting of lists and objects that JSON content may have.
JSON_DEPTH = 64
#: Most elements one ``.npy`` array may hold, as ``tripedal._validation.ELEMENT_BUDGET``.
_NPY_ELEMENTS = 50_000_000
#: Longest ``.npy`` header (numpy's own limit is 10 000 bytes).
_NPY_HEADER = 65_536
#: Bytes read at a time from an archive member.
_CHUNK = 1 << 20


def _kind(mode: int) -> str:
    for test, name in (
        (stat.S_ISDIR, "directory"),
        (stat.S_ISFIFO, "FIFO (named pipe)"),
        (stat.S_ISCHR, "character device"),
        (stat.S_ISBLK, "block device"),
        (stat.S_ISSOCK, "socket"),
    ):
        if test(mode):
            return name
    return "special file"


def _path(path: Any) -> Path:
    if not isinstance(path, (str, os.PathLike)) or str(path) == "":
        raise DataFileError(path, "is not a file name")
    return Path(path)


def _size(n: int) -> str:
    for unit, scale in (("GiB", 1 << 30), ("MiB", 1 << 20), ("KiB", 1 << 10)):
        if n >= scale:
            return f"{n / scale:.3g} {unit}"
    return f"{n} bytes"


def open_regular(path: Any, budget: int = FILE_BUDGET) -> IO[bytes]:
    """``path`` opened for binary reading, checked to be a regular file of at most ``budget``
    bytes. The file is opened without blocking, so a FIFO or a terminal is refused rather than
    waited on; a missing, unreadable or special file raises DataFileError."""
    p = _path(path)
    flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_NOCTTY", 0) | getattr(os, "O_CLOEXEC", 0)
    try:
        fd = os.open(p, flags)
    except FileNotFoundError:
        raise DataFileError(p, "does not exist") from None
    except PermissionError:
        raise DataFileError(p, "cannot be read: permission denied") from None
    except OSError as e:
        raise DataFileError(p, f"cannot be read ({e.strerror or e})") from None
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            raise DataFileError(p, f"is a {_kind(st.st_mode)}, not a regular file")
        if st.st_size > budget:
            raise DataFileError(p, f"holds {_size(st.st_size)}: allowed are at most {_size(budget)}")
        if hasattr(os, "set_blocking"):
            os.set_blocking(fd, True)
        return os.fdopen(fd, "rb")
    except BaseException:
        os.close(fd)
        raise


def read_bytes(path: Any, budget: int = FILE_BUDGET) -> bytes:
    """The contents of the regular file ``path``, at most ``budget`` bytes (see :func:`open_regular`)."""
    with open_regular(path, budget) as f:
        try:
            parts = [f.read(os.fstat(f.fileno()).st_size)]  # one buffer of the file's size, not of the budget
            total = len(parts[0])
            while total <= budget:  # a file that grew since it was opened: the rest, a MiB at a time
                more = f.read(_CHUNK)
                if not more:
                    break
                parts.append(more)
                total += len(more)
        except OSError as e:
            raise DataFileError(path, f"cannot be read ({e.strerror or e})") from None
    if total > budget:
        raise DataFileError(path, f"holds more than {_size(budget)}: allowed are at most {_size(budget)}")
    return parts[0] if len(parts) == 1 else b"".join(parts)


def read_text(path: Any, budget: int = TEXT_BUDGET, encoding: str = "utf-8") -> str:
    """The text of the regular file ``path`` (at most ``budget`` bytes), decoded as ``encoding``
    (``"utf-8-sig"`` drops a byte-order mark); text that does not decode raises DataFileError."""
    data = read_bytes(path, budget)
    try:
        return data.decode(encoding)
    except UnicodeDecodeError as e:
        raise DataFileError(path, f"is not {encoding.replace('-sig', '').upper()} text (byte {e.start} cannot be decoded)") from None


_STRING = re.compile(r'"[^"\\]*(?:\\.[^"\\]*)*"', re.DOTALL)


def json_depth(text: str) -> int:
    """The deepest nesting of lists and objects in JSON ``text`` (brackets inside strings do not
    count), found without parsing it."""
    if "[" not in text and "{" not in text:
        return 0
    bare = np.frombuffer(_STRING.sub("", text).encode("utf-8"), dtype=np.uint8)
    step = np.zeros(bare.size, dtype=np.int64)
    step[(bare == ord("[")) | (bare == ord("{"))] = 1
    step[(bare == ord("]")) | (bare == ord("}"))] = -1
    return int(np.cumsum(step).max(initial=0))


def loads_json(path: Any, text: str, what: str = "its JSON", max_depth: int = JSON_DEPTH) -> Any:
    """JSON ``text`` of file ``path`` parsed once its nesting depth is known to be at most
    ``max_depth``; malformed or too deep text raises DataFileError naming the file and ``what``."""
    depth = json_depth(text)
    if depth > max_depth:
        raise DataFileError(path, f"{what} is nested {depth} levels deep: allowed are at most {max_depth}")
    try:
        return json.loads(text)
    except (ValueError, RecursionError) as e:  # JSONDecodeError is a ValueError; so is an int of over 4300 digits
        raise DataFileError(path, f"{what} is not valid JSON ({e})") from None


def _read_exact(stream: IO[bytes], n: int) -> bytes:
    data = stream.read(n)
    if len(data) != n:
        raise EOFError(f"ends after {len(data)} of {n} bytes")
    return data


def _read_npy(stream: IO[bytes], declared: int, budget: int) -> np.ndarray:
    """One ``.npy`` array from ``stream`` (an archive member of ``declared`` bytes), its header
    checked before its data is read: numbers or text only, at most ``budget`` bytes and
    ``_NPY_ELEMENTS`` elements, and a size that matches the member's."""
    magic = _read_exact(stream, 8)
    if magic[:6] != b"\x93NUMPY":
        raise ValueError("is not a .npy array")
    major = magic[6]
    if major == 1:
        (length,) = struct.unpack("<H", _read_exact(stream, 2))
        start = 10
    elif major in (2, 3):
        (length,) = struct.unpack("<I", _read_exact(stream, 4))
        start = 12
    else:
        raise ValueError(f"has .npy format version {major}: allowed are 1 to 3")
    if length > _NPY_HEADER:
        raise ValueError(f"has a .npy header of {length} bytes: allowed are at most {_NPY_HEADER}")
    header = ast.literal_eval(_read_exact(stream, length).decode("utf-8" if major == 3 else "latin1"))
    if not isinstance(header, dict) or set(header) != {"descr", "fortran_order", "shape"}:
        raise ValueError("has a .npy header without exactly descr, fortran_order and shape")
    descr, fortran, shape = header["descr"], header["fortran_order"], header["shape"]
    if not isinstance(descr, str) or not isinstance(fortran, bool):
        raise ValueError("has a .npy header whose descr is not a plain dtype")
    dtype = np.dtype(descr)
    if dtype.kind not in "biufUS" or dtype.names is not None or dtype.shape != ():
        raise ValueError(f"holds dtype {dtype}: allowed are numbers and text")
    if not (isinstance(shape, tuple) and len(shape) <= 32 and all(type(n) is int and n >= 0 for n in shape)):
        raise ValueError(f"has a .npy shape {shape!r}: allowed is a tuple of integers >= 0")
    elements = 1
    for n in shape:
        elements *= n
    size = elements * dtype.itemsize
    if elements > _NPY_ELEMENTS or size > budget:
        raise ValueError(f"claims shape {shape} of {dtype} ({_size(size)}): allowed are at most {_NPY_ELEMENTS} elements and {_size(budget)}")
    if start + length + size != declared:
        raise ValueError(f"holds {declared - start - length} bytes of data, its header describes {size}")
    raw = np.empty(shape[::-1] if fortran else shape, dtype=dtype)
    view = memoryview(raw.reshape(-1).view(np.uint8).data) if size else memoryview(b"")
    done = 0
    while done < size:
        got = stream.readinto(view[done : done + _CHUNK])  # type: ignore[attr-defined]
        if not got:
            raise EOFError(f"ends after {done} of {size} bytes of data")
        done += got
    if stream.read(1):
        raise ValueError("holds more data than its header describes")
    return raw.T if fortran else raw


#: What parsing damaged file contents can raise (a zip archive, an npy header, an image), all
#: of it turned into DataFileError by the loaders.
DAMAGE = (
    OSError,
    EOFError,
    ValueError,  # also UnicodeDecodeError, zipfile's LargeZipFile is not raised when reading
    TypeError,
    KeyError,
    IndexError,
    SyntaxError,
    MemoryError,
    OverflowError,
    RecursionError,
    NotImplementedError,  # a compression method zipfile lacks
    RuntimeError,  # an encrypted member
    struct.error,
    zlib.error,
    zipfile.BadZipFile,
)


def read_npz(path: Any, budget: int = FILE_BUDGET) -> dict[str, np.ndarray]:
    """Every array of the ``.npz`` archive ``path`` by name (without ``.npy``).

    The file must be a regular file of at most ``budget`` bytes holding at most
    :data:`NPZ_MEMBERS` uniquely named ``.npy`` members, stored or deflated, whose declared sizes
    add up to at most ``budget``; each member's header is checked (numbers or text, shape within
    the budget, size matching) before its data is decompressed, and its CRC after. Anything else
    raises DataFileError naming the file (and the member)."""
    p = _path(path)
    with open_regular(p, budget) as f:
        member = ""
        try:
            if not zipfile.is_zipfile(f):
                raise DataFileError(p, "is not an .npz archive (no zip directory)")
            f.seek(0)
            with zipfile.ZipFile(f) as archive:
                infos = archive.infolist()
                names = [i.filename for i in infos]
                if len(infos) > NPZ_MEMBERS:
                    raise DataFileError(p, f"has {len(infos)} members: allowed are at most {NPZ_MEMBERS}")
                if len(set(names)) != len(names) or not all(n.endswith(".npy") and "/" not in n for n in names):
                    raise DataFileError(p, "is not an .npz archive of uniquely named .npy arrays")
                total = sum(i.file_size for i in infos)
                if total > budget:
                    raise DataFileError(p, f"would decompress to {_size(total)}: allowed are at most {_size(budget)}")
                out: dict[str, np.ndarray] = {}
                for info in infos:
                    member = info.filename
                    if info.compress_type not in (zipfile.ZIP_STORED, zipfile.ZIP_DEFLATED):
                        raise ValueError(f"is compressed with method {info.compress_type}: allowed are stored and deflated")
                    if info.flag_bits & 0x1:
                        raise ValueError("is encrypted")
                    with archive.open(info) as stream:
                        out[member[:-4]] = _read_npy(stream, info.file_size, budget)
                return out
        except DataFileError:
            raise
        except DAMAGE as e:
            where = f"member {member}: " if member else ""
            problem = str(e) if str(e) else type(e).__name__
            if isinstance(e, (zipfile.BadZipFile, zlib.error, EOFError, struct.error)):
                problem = f"is damaged ({type(e).__name__}: {problem})"
            raise DataFileError(p, f"{where}{problem}"[:300]) from None


def writable_target(path: Path) -> None:
    """Refuses an existing ``path`` that is not a regular file (a FIFO, a device, a socket): a
    writer would block on it or write nowhere. A missing ``path`` passes."""
    try:
        st = path.stat()
    except OSError:
        return
    if not stat.S_ISREG(st.st_mode) and not stat.S_ISDIR(st.st_mode):  # a directory has its own message
        raise DataFileError(path, f"is a {_kind(st.st_mode)}, not a regular file: allowed is a regular file to write")


@contextlib.contextmanager
def replacing(path: Path) -> Iterator[Path]:
    """A temporary file name beside ``path`` (same directory, same suffix) to write instead of
    it; once the block ends without an error the temporary file replaces ``path``, otherwise it
    is removed and ``path`` is left as it was. The file's permissions are those a new file gets."""
    token = secrets.token_hex(4)
    tmp = path.with_name(f".{path.stem}.{token}.partial{path.suffix}")
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_CLOEXEC", 0), 0o666)
    os.close(fd)
    try:
        yield tmp
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
