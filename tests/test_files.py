"""Every loader against a corpus of damaged files made here: truncations at many offsets, bit
flips, wrong members, wrong shapes and dtypes, special files, and bombs made cheaply (a zip
directory or an .npy header claiming gigabytes). Each file either loads into the right kind of
object or raises DataFileError naming it; nothing else escapes, nothing blocks, and no bomb
allocates more than a few megabytes."""

from __future__ import annotations

import csv
import io
import json
import os
import struct
import tracemalloc
import zipfile
import zlib
from pathlib import Path
from typing import Any, Callable

import numpy as np
import pytest

import tripedal as tp
from tripedal._files import FILE_BUDGET, json_depth, read_npz
from tripedal.exceptions import DataFileError
from tripedal.gait_map import GaitMap, MonteCarloGaitMap
from tripedal.gait_map.io import read_points
from tripedal.hardware import RunLog, read_run_log
from tripedal.hardware.runlog import RunRecord
from tripedal.paths import WaypointPath, load_csv

# ----------------------------------------------------------------------------- the loaders

NPZ_LOADERS: dict[str, Callable[[Path], Any]] = {
    "trajectory": tp.Trajectory.load,
    "gait map": GaitMap.load,
    "Monte-Carlo map": MonteCarloGaitMap.load,
}


def surface_csv(path: Path) -> tp.Surface:
    return tp.Surface.from_csv(path, (0.0, 1.0, 0.0, 1.0))


def surface_image(path: Path) -> tp.Surface:
    return tp.Surface.from_image(path, (0.0, 1.0, 0.0, 1.0), (0.2, 0.9))


TEXT_LOADERS: dict[str, Callable[[Path], Any]] = {
    "run log": read_run_log,
    "surface csv": surface_csv,
    "path csv": load_csv,
    "measured points": read_points,
    "robot json": tp.Robot.load_json,
}
LOADERS = {**NPZ_LOADERS, **TEXT_LOADERS, "surface image": surface_image}
RESULT_TYPES: dict[str, type] = {
    "trajectory": tp.Trajectory,
    "gait map": GaitMap,
    "Monte-Carlo map": MonteCarloGaitMap,
    "run log": RunRecord,
    "surface csv": tp.Surface,
    "surface image": tp.Surface,
    "path csv": WaypointPath,
    "measured points": np.ndarray,
    "robot json": tp.Robot,
}
SUFFIX = {"trajectory": ".npz", "gait map": ".npz", "Monte-Carlo map": ".npz", "surface image": ".png", "robot json": ".json"}

#: A message holding every character str.splitlines takes for a line end, quotes and a comma.
AWKWARD = 'motor said "a\u2028b\x85c\x1cd\x1de\x1ef\x0bg\x0ch", then\r\nnothing,'


def write_valid(kind: str, path: Path) -> Path:
    """A file of ``kind`` as the package writes it (or a user would)."""
    if kind == "trajectory":
        traj = tp.simulate(tp.Robot(mu=0.6), tp.Gait((0, 30, -30)), 0.5, t_eval=np.linspace(0, 0.5, 6), wind=tp.Wind(speed=1.0))
        return Path(traj.save(path))
    if kind == "gait map":
        return Path(tp.default_gait_map().save(path))
    if kind == "Monte-Carlo map":
        mc = tp.build_monte_carlo_map(2, seed=1, alphas_deg=[10.0, 20.0], n_cycles=2, transient_cycles=1, progress=False)
        return Path(mc.save(path))
    if kind == "run log":
        with RunLog(path) as log:
            log.write_targets([(0.1, 0.0), (0.1, 0.1)])
            for k in range(4):
                log.write("sample", t_s=0.1 * k, x_m=0.01 * k, y_m=0.0, xi_rad=0.0)
            log.write("command", t_s=0.2, command=1, sent=1, a1_deg=0.0, a2_deg=30.0, a3_deg=-30.0)
            log.write("event", t_s=0.3, message=AWKWARD)
        return path
    if kind == "surface csv":
        path.write_text("0.5,0.6,0.7\n0.4,0.5,0.6\n0.3,0.4,0.5\n")
    elif kind == "path csv":
        path.write_text("x_m,y_m\n0.05,0\n0.05,0.05\n0,0.05\n")
    elif kind == "measured points":
        path.write_text("alpha_deg,theta_deg\n0,1.5\n10,20\n20,41\n")
    elif kind == "robot json":
        return Path(tp.Robot(mass=1.2, mu=(0.5, 0.6, 0.7)).save_json(path))
    elif kind == "surface image":
        from PIL import Image

        Image.fromarray(np.arange(48, dtype=np.uint8).reshape(6, 8) * 5).save(path)
    return path


@pytest.fixture(scope="module")
def valid(tmp_path_factory: pytest.TempPathFactory) -> dict[str, bytes]:
    folder = tmp_path_factory.mktemp("valid")
    return {kind: write_valid(kind, folder / f"valid{SUFFIX.get(kind, '.csv')}").read_bytes() for kind in LOADERS}


def outcome(kind: str, path: Path) -> str:
    """ "loaded" or "refused"; anything but DataFileError (or a result of the wrong type) fails."""
    try:
        result = LOADERS[kind](path)
    except DataFileError as e:
        assert e.filename == str(path), (kind, e)
        assert str(path) in str(e) and len(str(e)) < 800, str(e)
        return "refused"
    assert isinstance(result, RESULT_TYPES[kind]), (kind, type(result))
    return "loaded"


# ----------------------------------------------------------------------------- damage


def offsets(n: int) -> list[int]:
    """Cut points: every byte of the first 64 and 48 more spread over the file."""
    return sorted(set(range(min(n, 64))) | {int(v) for v in np.linspace(0, n - 1, 48)})


@pytest.mark.parametrize("kind", sorted(LOADERS))
def test_valid_files_load(kind: str, valid: dict[str, bytes], tmp_path: Path) -> None:
    path = tmp_path / f"f{SUFFIX.get(kind, '.csv')}"
    path.write_bytes(valid[kind])
    assert outcome(kind, path) == "loaded"


@pytest.mark.parametrize("kind", sorted(LOADERS))
def test_every_truncation_loads_or_is_refused(kind: str, valid: dict[str, bytes], tmp_path: Path) -> None:
    data = valid[kind]
    results = []
    for k, cut in enumerate(offsets(len(data))):
        path = tmp_path / f"cut{k}{SUFFIX.get(kind, '.csv')}"
        path.write_bytes(data[:cut])
        results.append(outcome(kind, path))
    if kind in NPZ_LOADERS:
        assert set(results) == {"refused"}  # a cut archive loses its directory


@pytest.mark.parametrize("kind", sorted(LOADERS))
@pytest.mark.filterwarnings("ignore::tripedal.TripedalWarning")  # a flipped digit may make a valid but implausible path
def test_every_bit_flip_loads_or_is_refused(kind: str, valid: dict[str, bytes], tmp_path: Path) -> None:
    data = bytearray(valid[kind])
    rng = np.random.default_rng(18)
    positions = sorted(set(rng.integers(0, len(data), 120).tolist()) | set(range(min(len(data), 40))))
    for k, pos in enumerate(positions):
        damaged = bytearray(data)
        damaged[pos] ^= 1 << int(rng.integers(8))
        path = tmp_path / f"flip{k}{SUFFIX.get(kind, '.csv')}"
        path.write_bytes(bytes(damaged))
        outcome(kind, path)
    (tmp_path / f"tail{SUFFIX.get(kind, '.csv')}").write_bytes(bytes(data) + b"\x00junk\xff" * 10)
    outcome(kind, tmp_path / f"tail{SUFFIX.get(kind, '.csv')}")


@pytest.mark.parametrize("kind", sorted(LOADERS))
def test_special_files_are_refused_without_blocking(kind: str, tmp_path: Path) -> None:
    specials = [tmp_path, Path("/dev/zero"), Path("/dev/null"), tmp_path / "missing.npz"]
    if hasattr(os, "mkfifo"):
        fifo = tmp_path / "fifo"
        os.mkfifo(fifo)
        specials.append(fifo)  # opened for reading it would wait for a writer for ever
    for path in specials:
        if path.exists() or path.name == "missing.npz":
            with pytest.raises(DataFileError, match=r"not a regular file|does not exist|is a directory") as err:
                LOADERS[kind](path)
            assert err.value.filename == str(path)


@pytest.mark.parametrize("kind", sorted(LOADERS))
def test_a_file_over_its_budget_is_refused_before_it_is_read(kind: str, tmp_path: Path) -> None:
    path = tmp_path / f"big{SUFFIX.get(kind, '.csv')}"
    with open(path, "wb") as f:  # a sparse file: its size costs no disk
        f.truncate(FILE_BUDGET + 1)
    tracemalloc.start()
    try:
        with pytest.raises(DataFileError, match="allowed are at most"):
            LOADERS[kind](path)
        assert tracemalloc.get_traced_memory()[1] < 16 << 20
    finally:
        tracemalloc.stop()


# ----------------------------------------------------------------------------- archives


def npy(array: np.ndarray) -> bytes:
    buf = io.BytesIO()
    np.lib.format.write_array(buf, array, allow_pickle=False)
    return buf.getvalue()


def npy_header(descr: str, shape: tuple[int, ...], version: int = 1) -> bytes:
    """An .npy header (and nothing after it) claiming ``shape`` of ``descr``."""
    text = repr({"descr": descr, "fortran_order": False, "shape": shape}).encode("latin1")
    text += b" " * (63 - (len(text) + 10) % 64) + b"\n"
    size = struct.pack("<H", len(text)) if version == 1 else struct.pack("<I", len(text))
    return b"\x93NUMPY" + bytes([version, 0]) + size + text


def archive(members: dict[str, bytes], method: int = zipfile.ZIP_STORED) -> bytes:
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", method) as z:
        for name, data in members.items():
            z.writestr(name, data)
    return buf.getvalue()


def declare_size(zip_data: bytes, size: int) -> bytes:
    """The archive with every member's uncompressed size, in the local headers and the central
    directory, replaced by ``size`` (a 32-bit field)."""
    out = bytearray(zip_data)
    for signature, offset in ((b"PK\x03\x04", 22), (b"PK\x01\x02", 24)):
        at = out.find(signature)
        while at >= 0:
            out[at + offset : at + offset + 4] = struct.pack("<I", size)
            at = out.find(signature, at + 4)
    return bytes(out)


def members_of(kind: str, valid: dict[str, bytes]) -> dict[str, bytes]:
    with zipfile.ZipFile(io.BytesIO(valid[kind])) as z:
        return {name: z.read(name) for name in z.namelist()}


def deflated(data: bytes, zero_mib: int) -> bytes:
    """A raw deflate stream of ``data`` followed by ``zero_mib`` MiB of zeros, made without
    compressing the zeros (one flushed block of a MiB, repeated)."""
    head = zlib.compressobj(9, zlib.DEFLATED, -15)
    first = head.compress(data) + head.flush(zlib.Z_FULL_FLUSH)
    zeros = zlib.compressobj(9, zlib.DEFLATED, -15)
    block = zeros.compress(b"\0" * (1 << 20)) + zeros.flush(zlib.Z_FULL_FLUSH)
    return first + block * zero_mib + zlib.compressobj(9, zlib.DEFLATED, -15).flush()


def expanding_member(name: str, zero_mib: int) -> bytes:
    """An archive of one deflated member whose directory declares 4 kB (a small valid array)
    while its stream goes on to ``zero_mib`` MiB of zeros."""
    content = npy_header("<f8", (496,)) + b"\0" * (496 * 8)
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr(name, content)
    small = buf.getvalue()
    info = zipfile.ZipFile(io.BytesIO(small)).infolist()[0]
    start = info.header_offset + 30 + len(info.filename.encode()) + len(info.extra)
    body = deflated(content, zero_mib)
    local = bytearray(small[:start])
    local[18:22] = struct.pack("<I", len(body))  # compressed size
    central = bytearray(small[start + info.compress_size :])
    central[20:24] = struct.pack("<I", len(body))
    end = central.find(b"PK\x05\x06")
    central[end + 16 : end + 20] = struct.pack("<I", len(local) + len(body))  # where the directory starts
    return bytes(local) + body + bytes(central)


def bombs(kind: str, valid: dict[str, bytes]) -> dict[str, bytes]:
    """Archives that would exhaust memory if read naively, each made in milliseconds."""
    real = members_of(kind, valid)
    first = next(n for n in real if not n.startswith("__"))
    return {
        "npy renamed npz": npy(np.zeros(10)),
        "npy header of 1e12 elements, renamed": npy_header("<f8", (10**12,)),
        "member claiming 1e12 elements": archive({**real, first: npy_header("<f8", (10**12,))}),
        "member claiming 4.5 GB": archive({**real, first: npy_header("<f8", (562_500_000,)) + b"\0" * 64}),
        "directory claiming 4 GB per member": declare_size(archive(real), 0xFFFFFFF0),
        "256 MiB of deflated zeros behind a 4 kB member": archive(real) if not real else expanding_member(first, 256),
    }


@pytest.mark.parametrize("kind", sorted(NPZ_LOADERS))
def test_bombs_are_refused_at_their_headers(kind: str, valid: dict[str, bytes], tmp_path: Path) -> None:
    for name, data in bombs(kind, valid).items():
        path = tmp_path / "bomb.npz"
        path.write_bytes(data)
        tracemalloc.start()
        try:
            with pytest.raises(DataFileError) as err:
                NPZ_LOADERS[kind](path)
            peak = tracemalloc.get_traced_memory()[1]
        finally:
            tracemalloc.stop()
        assert err.value.filename == str(path), name
        assert peak < 16 << 20, (name, peak)


def test_the_expanding_member_really_expands() -> None:
    data = expanding_member("t.npy", 256)
    with zipfile.ZipFile(io.BytesIO(data)) as z:
        info = z.infolist()[0]
        assert info.file_size == 4096 and info.compress_size < 1 << 20
        assert len(z.read("t.npy")) == 4096  # zipfile itself stops at the declared size
    start = info.header_offset + 30 + len(info.filename.encode()) + len(info.extra)
    stream, rest, total = zlib.decompressobj(-15), data[start : start + info.compress_size], 0
    while rest:
        total += len(stream.decompress(rest, 1 << 20))
        rest = stream.unconsumed_tail
    assert total == 4096 + (256 << 20)


def wrong_members(kind: str, valid: dict[str, bytes]) -> dict[str, bytes]:
    real = members_of(kind, valid)
    first = next(n for n in real if not n.startswith("__"))
    pickled = io.BytesIO()
    np.lib.format.write_array(pickled, np.array([{"a": 1}], dtype=object), allow_pickle=True)
    structured = npy(np.zeros(3, dtype=[("a", "<f8"), ("b", "<i8")]))
    return {
        "a text member": archive({**real, "notes.txt": b"hello"}),
        "a folder": archive({**real, "sub/x.npy": npy(np.zeros(2))}),
        "an object array (a pickle)": archive({**real, first: pickled.getvalue()}),
        "a structured array": archive({**real, first: structured}),
        "npy version 9": archive({**real, first: b"\x93NUMPY\x09\x00" + real[first][8:]}),
        "a header that is not a dict": archive({**real, first: b"\x93NUMPY\x01\x00\x06\x00[1, 2]"}),
        "a header with code": archive({**real, first: b"\x93NUMPY\x01\x00\x14\x00__import__('os')    "}),
        "a header of 70 kB": archive({**real, first: b"\x93NUMPY\x02\x00" + struct.pack("<I", 70_000) + b" " * 70_000}),
        "more data than the header says": archive({**real, first: real[first] + b"\0" * 8}),
        "less data than the header says": archive({**real, first: real[first][:-8]}),
        "every member missing": archive({}),
        "an empty file": b"",
        "300 members": archive({**real, **{f"x{k}.npy": npy(np.zeros(1)) for k in range(300)}}),
        "bzip2-compressed": archive(real, zipfile.ZIP_BZIP2),
    }


@pytest.mark.parametrize("kind", sorted(NPZ_LOADERS))
def test_wrong_members_are_refused(kind: str, valid: dict[str, bytes], tmp_path: Path) -> None:
    outcomes = {}
    for name, data in wrong_members(kind, valid).items():
        path = tmp_path / "wrong.npz"
        path.write_bytes(data)
        outcomes[name] = outcome(kind, path)
    assert {name for name, result in outcomes.items() if result == "loaded"} == set()


def test_the_npz_reader_reads_what_numpy_writes(tmp_path: Path) -> None:
    arrays: dict[str, Any] = {
        "f": np.arange(12.0).reshape(3, 4),
        "fortran": np.asfortranarray(np.arange(6.0).reshape(2, 3)),
        "big_endian": np.arange(5, dtype=">i4"),
        "text": np.array("héllo"),
        "empty": np.zeros((0, 6)),
        "flags": np.array([True, False]),
    }
    for compressed in (False, True):
        path = tmp_path / f"a{compressed}.npz"
        (np.savez_compressed if compressed else np.savez)(path, **arrays)
        back = read_npz(path)
        assert set(back) == set(arrays)
        for name, value in arrays.items():
            assert back[name].dtype == value.dtype and back[name].shape == value.shape and np.array_equal(back[name], value), name
            assert back[name].flags.writeable


# ----------------------------------------------------------------------------- trajectories


def resave(path: Path, valid: bytes, **changes: Any) -> Path:
    """The trajectory file ``valid`` written to ``path`` with some members replaced (None: removed)."""
    with np.load(io.BytesIO(valid)) as data:
        contents = {k: data[k] for k in data.files}
    for k, v in changes.items():
        if v is None:
            contents.pop(k, None)
        else:
            contents[k] = v
    np.savez(path, **contents)
    return path


@pytest.mark.parametrize(
    "changes, words",
    [
        ({"state": np.zeros(5)}, "state has shape"),
        ({"state": np.zeros((6, 5))}, "state has shape"),
        ({"contacts": np.zeros((6, 3))}, "contacts has shape"),
        ({"t": np.linspace(0, 1, 6).astype(np.float32)}, "t has dtype"),
        ({"t": np.array([0.0, 0.2, 0.1, 0.3, 0.4, 0.5])}, "non-decreasing"),
        ({"t": np.array([0.0, np.nan, 0.2, 0.3, 0.4, 0.5])}, "not finite"),
        ({"message": np.array(3)}, "message has dtype"),
        ({"status": np.array(0.5)}, "status has dtype"),
        ({"nfev": np.zeros(2, dtype=int)}, "nfev has shape"),
        ({"state": None}, "missing"),
        ({"__format__": np.array("tripedal.GaitMap/1")}, "not a tripedal trajectory"),
        ({"__version__": np.array(99)}, "format version 99"),
        ({"__source__": np.array("{not json")}, "not valid JSON"),
        ({"__source__": np.array("[" * 100_000 + "]" * 100_000)}, "nested 100000 levels"),
        ({"__source__": np.array(json.dumps({"robot": {}}))}, "malformed"),
        ({"__source__": np.zeros(3)}, "__source__ has dtype"),
    ],
)
def test_malformed_trajectory_fields_are_named(changes: dict[str, Any], words: str, valid: dict[str, bytes], tmp_path: Path) -> None:
    path = resave(tmp_path / "t.npz", valid["trajectory"], **changes)
    with pytest.raises(DataFileError, match=words) as err:
        tp.Trajectory.load(path)
    assert err.value.filename == str(path)


def test_a_source_with_an_unknown_key_is_refused_by_name(valid: dict[str, bytes], tmp_path: Path) -> None:
    with np.load(io.BytesIO(valid["trajectory"])) as data:
        source = json.loads(str(data["__source__"]))
    source["robot"]["masss"] = 1.0
    path = resave(tmp_path / "t.npz", valid["trajectory"], __source__=np.array(json.dumps(source)))
    with pytest.raises(DataFileError, match="unknown key 'masss'"):
        tp.Trajectory.load(path)


def test_deep_map_metadata_is_refused(valid: dict[str, bytes], tmp_path: Path) -> None:
    path = resave(tmp_path / "m.npz", valid["gait map"], __meta__=np.array("[" * 100_000 + "]" * 100_000))
    with pytest.raises(DataFileError, match="nested 100000 levels"):
        GaitMap.load(path)


def test_json_depth_ignores_brackets_in_strings() -> None:
    assert json_depth('{"a": "[[[[{{{", "b": [[1], {"c": "\\"]]]]"}]}') == 3
    assert json_depth("[" * 70) == 70 and json_depth("3") == 0


# ----------------------------------------------------------------------------- text files


def test_the_run_log_reads_back_every_message_it_wrote(tmp_path: Path) -> None:
    path = tmp_path / "run.csv"
    long = "x" * 300_000  # over the csv module's 128 KiB field limit
    messages = [AWKWARD, long, "\u2029", "\x00 nul", "tab\there"]
    limit = csv.field_size_limit()
    with RunLog(path) as log:
        for k, m in enumerate(messages):
            log.write("event", t_s=float(k), message=m)
    run = read_run_log(path)
    assert [m for _, m in run.events] == messages
    assert csv.field_size_limit() == limit  # the global setting is restored


@pytest.mark.parametrize(
    "text, words",
    [
        ("kind,t_s\nsample,1\n", "columns"),
        ("", "columns"),
        ('kind,t_s,x_m,y_m,xi_rad,a1_deg,a2_deg,a3_deg,target_x_m,target_y_m,message\nevent,0,,,,,,,,,"unterminated\n', "line"),
        ("kind,t_s,x_m,y_m,xi_rad,a1_deg,a2_deg,a3_deg,target_x_m,target_y_m,message\nsample,1,2\n", "line 2"),
        ("kind,t_s,x_m,y_m,xi_rad,a1_deg,a2_deg,a3_deg,target_x_m,target_y_m,message\nsample,1,2,3,4,,,,,,,,,extra\n", "line 2"),
        ("kind,t_s,x_m,y_m,xi_rad,a1_deg,a2_deg,a3_deg,target_x_m,target_y_m,message\nmystery,1,,,,,,,,,\n", "kind"),
    ],
)
def test_a_malformed_run_log_names_the_file_and_line(text: str, words: str, tmp_path: Path) -> None:
    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(DataFileError, match=words) as err:
        read_run_log(path)
    assert err.value.filename == str(path)
    (tmp_path / "latin1.csv").write_bytes("kind,t_s\nÿ".encode("latin1"))
    with pytest.raises(DataFileError, match="UTF-8"):
        read_run_log(tmp_path / "latin1.csv")


@pytest.mark.parametrize(
    "text, words",
    [
        ("0.5,0.6\n0.4\n", "not a CSV table"),
        ("0.5,-0.6\n0.4,0.5\n", "negative"),
        ("0.5,nan\n0.4,0.5\n", "negative, NaN or infinite"),
        ("0.5,0.6,0.7\n", "at least 2 rows"),
        ("", "at least 2 rows"),
        ("a,b\nc,d\n", "not a CSV table"),
        ("0.5," * 2100 + "1\n" + ("0.5," * 2100 + "1\n") * 2100, "allowed are at most 4194304"),
    ],
)
def test_a_bad_surface_csv_names_the_file_not_an_array(text: str, words: str, tmp_path: Path) -> None:
    path = tmp_path / "table.csv"
    path.write_text(text)
    with pytest.raises(DataFileError, match=words) as err:
        surface_csv(path)
    assert err.value.filename == str(path) and "array(" not in str(err.value)


def png(width: int, height: int, idat: bytes) -> bytes:
    """A PNG with a valid header of ``width`` x ``height`` 8-bit grey pixels and ``idat`` as its data."""

    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))

    ihdr = struct.pack(">IIBBBBB", width, height, 8, 0, 0, 0, 0)
    return b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", idat) + chunk(b"IEND", b"")


def test_a_huge_image_is_refused_from_its_header(tmp_path: Path) -> None:
    path = tmp_path / "table.png"
    path.write_bytes(png(3000, 3000, zlib.compress(b"\0" * 3001 * 16)))  # under Pillow's limit, over ours
    with pytest.raises(DataFileError, match="3000 x 3000 image"):
        surface_image(path)
    path.write_bytes(png(20_000, 20_000, zlib.compress(b"\0" * 20_001 * 16)))  # would decode to 400 M pixels
    tracemalloc.start()
    try:
        with pytest.raises(DataFileError, match=r"400000000 pixels.*allowed are at most 4194304") as err:
            surface_image(path)
        assert tracemalloc.get_traced_memory()[1] < 16 << 20
    finally:
        tracemalloc.stop()
    assert err.value.filename == str(path)
    path.write_bytes(png(1, 5, zlib.compress(b"\0\x80" * 5)))
    with pytest.raises(DataFileError, match="at least 2 rows and 2 columns"):
        surface_image(path)
    path.write_bytes(b"GIF89a not really")
    with pytest.raises(DataFileError, match="not an image"):
        surface_image(path)


def test_a_small_png_paints_the_surface_it_shows(tmp_path: Path) -> None:
    path = tmp_path / "table.png"
    path.write_bytes(png(2, 2, zlib.compress(b"\0\x00\xff\0\x00\xff")))  # rows black-white, black-white
    s = surface_image(path)
    np.testing.assert_allclose(s.mu_at([(0.0, 0.5), (1.0, 0.5)]), [0.2, 0.9])


@pytest.mark.parametrize(
    "text, words",
    [
        ("{not json", "not valid JSON"),
        ("[" * 100_000 + "]" * 100_000, "nested 100000 levels"),
        ("[1, 2]", "allowed is an object"),
        ('{"masss": 1}', "unknown key 'masss'"),
        ('{"mass": -1}', "mass = -1"),
        ('{"mass": "heavy"}', "mass = 'heavy'"),
        ('{"format": "tripedal.Robot/7"}', "newer tripedal"),
        ('{"mu": [0.5, 0.5]}', "mu = "),
        ('{"mass": 1' + "0" * 5000 + "}", "not valid JSON"),
        ("\ufeff{}", "not valid JSON"),
    ],
)
def test_a_bad_robot_file_names_the_file_and_the_key(text: str, words: str, tmp_path: Path) -> None:
    path = tmp_path / "robot.json"
    path.write_text(text)
    with pytest.raises(DataFileError, match=words) as err:
        tp.Robot.load_json(path)
    assert err.value.filename == str(path)


def test_path_and_points_files_split_rows_only_at_line_ends(tmp_path: Path) -> None:
    path = tmp_path / "p.csv"
    path.write_text("0.1,0\u20280.2\r\n")  # U+2028 is not a line end in a CSV
    with pytest.raises(DataFileError, match="line 1"):
        load_csv(path)
    path.write_text("0.1,0\r0.2,0.1\n0.3,0.1\r\n")
    assert load_csv(path).targets.shape == (3, 2)


# ----------------------------------------------------------------------------- robots and the problem a trajectory solved


def test_a_robot_dict_holds_every_field_as_json_and_reads_back_equal() -> None:
    robot = tp.Robot(
        mass=1.2, inertia=2e-3, hinge_radius=0.06, limb_length=0.09, mu=(0.5, 0.6, 0.7), friction_eps=1e-5, gravity=9.8, com_offset=(1e-3, -2e-3)
    )
    d = robot.to_dict()
    assert set(d) == {"format", *(f for f in tp.Robot.__dataclass_fields__)}
    text = json.dumps(d, allow_nan=False)  # plain JSON
    assert tp.Robot.from_dict(json.loads(text)) == robot
    assert tp.Robot.from_dict({"mass": 2.0}) == tp.Robot(mass=2.0)  # keys left out are the paper's
    with pytest.raises(tp.InvalidParameterError, match="unknown key 'legs'") as err:
        tp.Robot.from_dict({"legs": 3})
    assert err.value.name == "robot.legs"
    with pytest.raises(tp.InvalidParameterError, match="format"):
        tp.Robot.from_dict({"format": "tripedal.Gait/1"})


def test_a_robot_file_round_trips(tmp_path: Path) -> None:
    robot = tp.Robot(mass=0.5, mu=0.4)
    path = robot.save_json(tmp_path / "robot.json")
    assert tp.Robot.load_json(path) == robot
    with pytest.raises(tp.InvalidParameterError, match=r"\.json"):
        robot.save_json(tmp_path / "robot.txt")


def test_a_loaded_trajectory_solves_and_draws_with_its_own_problem(tmp_path: Path) -> None:
    from tripedal.drawing import kinematics

    robot, gait, wind = tp.Robot(mass=1.0, limb_length=0.07), tp.Gait((0, 25, -25), frequency=2.0), tp.Wind(speed=1.5, direction_deg=30)
    surface = tp.Surface.disc((0.02, 0.0), 0.01, 0.4, 0.85, 0.002)
    traj = tp.simulate(
        tp.Robot(limb_length=0.07, mass=1.0), gait, 0.5, t_eval=np.linspace(0, 0.5, 6), wind=wind, surface=surface, events=tp.AtTime(0.4)
    )
    back = tp.Trajectory.load(traj.save(tmp_path / "t.npz"))
    assert back.source is not None
    assert back.source["robot"] == robot and back.source["gait"] == gait and back.source["wind"].speed == 1.5
    assert back.source["surface"].kind == "disc" and back.source["events"] == [tp.AtTime(0.4)]
    np.testing.assert_array_equal(back.sol([0.1, 0.3]), traj.sol([0.1, 0.3]))  # the same integration runs again
    own, given = kinematics(back), kinematics(traj, robot, gait, wind)
    np.testing.assert_array_equal(own.contacts, given.contacts)


def test_a_trajectory_file_written_before_trajectories_kept_their_problem_still_loads(valid: dict[str, bytes], tmp_path: Path) -> None:
    path = resave(tmp_path / "old.npz", valid["trajectory"], __source__=None, __version__=np.array(1))
    old = tp.Trajectory.load(path)
    assert old.source is None and old.t.shape == (6,)
    with pytest.raises(tp.InvalidParameterError, match="without its problem"):
        old.sol(0.1)
