"""Paths: builders, the CSV reader and the errors for bad targets."""

from pathlib import Path

import numpy as np
import pytest

from tripedal import DataFileError, InvalidParameterError
from tripedal.paths import LETTERS, WaypointPath, load_csv, path_from_spec, rectangle, sine, text


def test_rectangle_visits_four_corners_counter_clockwise_back_to_start() -> None:
    p = rectangle(0.1, 0.04)
    np.testing.assert_allclose(p.targets, [[0.1, 0.0], [0.1, 0.04], [0.0, 0.04], [0.0, 0.0]])
    assert p.length() == pytest.approx(2 * (0.1 + 0.04))


@pytest.mark.parametrize(
    "targets, words",
    [
        (np.zeros((0, 2)), "at least one target"),
        ([[0.0, 0.0], [np.nan, 1.0]], "target 1"),
        ([[0.0, 0.0], [0.1, 0.0], [0.1, 0.0]], "targets 1 and 2 are the same point"),
        ([[0.0, 0.0, 0.0]], "(n, 2)"),
    ],
)
def test_bad_targets_are_named(targets: object, words: str) -> None:
    with pytest.raises(InvalidParameterError, match=words.replace("(", r"\(").replace(")", r"\)")):
        WaypointPath(np.asarray(targets, dtype=float))


def test_csv_with_header_comments_and_blank_lines(tmp_path: Path) -> None:
    f = tmp_path / "p.csv"
    f.write_text("x_m,y_m\n# a comment\n0.1, 0.0\n\n0.1,0.05  # trailing\n")
    np.testing.assert_allclose(load_csv(f).targets, [[0.1, 0.0], [0.1, 0.05]])


@pytest.mark.parametrize(
    "content, words",
    [
        ("0.1,0.0\n0.2,oops\n", "line 2"),
        ("0.1,0.0,0.3\n", "3 fields"),
        ("# nothing\n\n", "no targets"),
        ("0.1,inf\n", "not finite"),
        ("0.1,0.0\n0.1,0.0\n", "same point"),
    ],
)
def test_bad_csv_is_an_error_naming_the_file_and_line(tmp_path: Path, content: str, words: str) -> None:
    f = tmp_path / "bad.csv"
    f.write_text(content)
    with pytest.raises(DataFileError, match=words) as err:
        load_csv(f)
    assert isinstance(err.value, OSError) and err.value.filename == str(f)


def test_missing_csv_is_an_error(tmp_path: Path) -> None:
    with pytest.raises(DataFileError, match="does not exist"):
        load_csv(tmp_path / "absent.csv")


def test_a_byte_order_mark_does_not_cost_the_first_waypoint(tmp_path: Path) -> None:
    f = tmp_path / "bom.csv"
    f.write_bytes("0.05,0.0\n0.05,0.05\n".encode("utf-8-sig"))
    np.testing.assert_allclose(load_csv(f).targets, [[0.05, 0.0], [0.05, 0.05]])


def test_a_first_line_with_digits_is_data_not_a_header(tmp_path: Path) -> None:
    f = tmp_path / "typo.csv"
    f.write_text("0.05,0.0m\n0.05,0.05\n")
    with pytest.raises(DataFileError, match=r"line 1: 0.05,0.0m is not two numbers"):
        load_csv(f)


def test_sine_targets_lie_on_the_curve() -> None:
    p = sine(length=0.2, amplitude=0.02, wavelength=0.1, spacing=0.025)
    assert len(p) == 8
    np.testing.assert_allclose(p.targets[:, 1], 0.02 * np.sin(2 * np.pi * p.targets[:, 0] / 0.1), atol=1e-15)


def test_text_spells_letters_left_to_right_and_rejects_unknown_ones() -> None:
    p = text("LI", height=0.1, letter_gap=0.3)
    # L from its top down and right, then the I at x = 0.9 h + 0.3 h.
    np.testing.assert_allclose(p.targets, [[0.0, 0.1], [0.0, 0.0], [0.06, 0.0], [0.12, 0.0], [0.12, 0.1]])
    assert len(text("USC")) == sum(len(LETTERS[c]) for c in "USC")
    with pytest.raises(InvalidParameterError, match="'Q'"):
        text("QU")


def test_path_specs() -> None:
    assert len(path_from_spec("rectangle")) == 4
    np.testing.assert_allclose(path_from_spec("rectangle:0.2,0.1").targets[1], [0.2, 0.1])
    assert path_from_spec("text:usc").name == "text 'usc'"
    with pytest.raises(InvalidParameterError, match="not allowed"):
        path_from_spec("circle")
