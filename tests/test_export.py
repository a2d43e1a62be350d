"""Data out: npz round trips, pandas tables (only where pandas is installed), and the message
when pandas is missing."""

from __future__ import annotations

import builtins

import numpy as np
import pytest

import tripedal as tp
from determinism import assert_same_build
from tripedal.exceptions import DataFileError


@pytest.fixture(scope="module")
def traj() -> tp.Trajectory:
    return tp.simulate(tp.Robot(), tp.Gait((0, 30, -30)), 1.0, t_eval=np.linspace(0, 1, 11))


def test_trajectory_save_load_round_trip(traj, tmp_path) -> None:
    back = tp.Trajectory.load(traj.save(tmp_path / "run.npz"))
    for name in ("t", "state", "normal_forces", "contacts"):
        assert_same_build(getattr(back, name), getattr(traj, name), name)  # a file reads back its bits
    for name in ("nfev", "njev", "nlu", "naccept", "nreject", "status", "message", "t_final"):
        assert getattr(back, name) == getattr(traj, name) and type(getattr(back, name)) is type(getattr(traj, name))


def test_load_refuses_foreign_files(tmp_path) -> None:
    np.savez(tmp_path / "other.npz", t=np.zeros(3))
    with pytest.raises(DataFileError, match="not a tripedal trajectory"):
        tp.Trajectory.load(tmp_path / "other.npz")
    (tmp_path / "junk.npz").write_bytes(b"junk")
    with pytest.raises(DataFileError, match="cannot be read"):
        tp.Trajectory.load(tmp_path / "junk.npz")
    with pytest.raises(DataFileError, match="cannot be read"):
        tp.Trajectory.load(tmp_path / "absent.npz")


def test_save_refuses_other_endings(traj, tmp_path) -> None:
    with pytest.raises(tp.InvalidParameterError, match=r"\.npz"):
        traj.save(tmp_path / "run.csv")


def test_missing_pandas_names_the_install_command(traj, monkeypatch) -> None:
    real = builtins.__import__

    def no_pandas(name, *args, **kwargs):
        if name == "pandas":
            raise ImportError("No module named 'pandas'")
        return real(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_pandas)
    with pytest.raises(ImportError, match="pip install pandas"):
        traj.to_pandas()


def test_trajectory_to_pandas(traj) -> None:
    pytest.importorskip("pandas")
    df = traj.to_pandas()
    assert df.index.name == "t_s" and len(df) == 11
    np.testing.assert_array_equal(df["xi_rad"].to_numpy(), traj.heading)
    np.testing.assert_array_equal(df["r3y_m"].to_numpy(), traj.contacts[:, 2, 1])
    np.testing.assert_array_equal(df["N2_N"].to_numpy(), traj.normal_forces[:, 1])


def test_follow_result_to_pandas() -> None:
    pytest.importorskip("pandas")
    from tripedal.control import Controller, follow_path
    from tripedal.paths import rectangle
    from tripedal.plant import Imperfections, SimulatedPlant

    plant = SimulatedPlant(tp.Robot(friction_eps=1e-3), None, Imperfections.none(), 0)
    result = follow_path(plant, rectangle(0.03, 0.02), Controller.pi(), max_commands=3)
    df = result.to_pandas()
    assert len(df) == len(result.samples)
    np.testing.assert_array_equal(df["path_error_m"].to_numpy(), result.path_errors_m)
    assert df["command"].iloc[0] == 0 and df["command"].iloc[-1] == result.n_commands - 1
