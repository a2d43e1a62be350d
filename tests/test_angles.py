"""tripedal.angles against independent definitions: the signed difference against atan2 of the
sine and cosine, the circular mean against the direction of the summed unit vectors."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tripedal.angles import circular_mean_deg, signed_deg, wrap_deg


def test_signed_deg_is_the_angle_atan2_gives_in_minus_180_to_180() -> None:
    angles = np.linspace(-1000.0, 1000.0, 4001) + 0.25  # off the +-180 boundary, where atan2 and the interval differ
    expected = np.degrees(np.arctan2(np.sin(np.radians(angles)), np.cos(np.radians(angles))))
    np.testing.assert_allclose(signed_deg(angles), expected, atol=1e-9)
    for a in angles[::97]:
        got = signed_deg(float(a))
        assert isinstance(got, float) and -180.0 <= got < 180.0 and got == pytest.approx(float(signed_deg(np.array([a]))[0]))


def test_signed_deg_keeps_the_half_open_interval_and_nan() -> None:
    assert signed_deg(180.0) == -180.0 and signed_deg(-180.0) == -180.0 and signed_deg(540.0) == -180.0
    assert math.isnan(signed_deg(float("nan")))
    assert signed_deg(np.zeros((2, 3))).shape == (2, 3)


def test_wrap_deg_intervals() -> None:
    assert wrap_deg(-30.0) == 330.0 and wrap_deg(720.0) == 0.0
    assert wrap_deg(720.0, "(0, 360]") == 360.0 and wrap_deg(-30.0, "(0, 360]") == 330.0


def test_circular_mean_is_the_direction_of_the_summed_unit_vectors() -> None:
    rng = np.random.default_rng(3)
    theta = rng.uniform(-400.0, 400.0, size=(5, 7))
    for axis in (0, 1):
        x, y = np.cos(np.radians(theta)).sum(axis=axis), np.sin(np.radians(theta)).sum(axis=axis)
        np.testing.assert_allclose(circular_mean_deg(theta, axis=axis), np.degrees(np.arctan2(y, x)), atol=1e-9)
    assert float(circular_mean_deg(np.array([350.0, 10.0]))) == pytest.approx(0.0, abs=1e-12)  # not the arithmetic 180


def test_circular_mean_ignores_missing_angles_only_when_asked() -> None:
    theta = np.array([[170.0, np.nan, -170.0], [np.nan, np.nan, np.nan]])
    assert np.isnan(circular_mean_deg(theta)).all()
    mean = circular_mean_deg(theta, ignore_nan=True)
    assert abs(float(mean[0])) == pytest.approx(180.0) and np.isnan(mean[1])
