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


@pytest.fixture
def without_pandas(monkeypatch) -> None:
    """An import of pandas fails as it does where pandas is not installed."""
    real = builtins.__import__

    def no_pandas(name, *args, **kwargs):
        if name == "pandas":
            raise ImportError("No module named 'pandas'")
        return real(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_pandas)


def test_missing_pandas_names_the_install_command(traj, without_pandas) -> None:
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


def test_gait_map_to_pandas_has_a_row_per_mu_and_alpha_then_m_avg() -> None:
    pytest.importorskip("pandas")
    gm = tp.build_gait_map(mus=[0.33, 0.85], alphas_deg=[0.0, 10.0, 20.0], n_cycles=4, transient_cycles=1)
    df = gm.to_pandas()
    per_mu, average = df[df.curve == "M"], df[df.curve == "M_avg"]
    assert len(per_mu) == 6 and len(average) == 3 and average.mu.isna().all()
    for i, mu in enumerate(gm.mus):
        rows = per_mu[per_mu.mu == mu]
        np.testing.assert_array_equal(rows.alpha_deg.to_numpy(), gm.alphas_deg)
        np.testing.assert_array_equal(rows.theta_deg.to_numpy(), gm.theta_deg[i])
        for j in range(3):  # the cycles after the transient one, averaged by hand
            assert rows.step_m.iloc[j] == pytest.approx(sum(gm.step_length_m[i, j, 1:]) / 3, rel=1e-12)
            assert rows.turn_deg.iloc[j] == pytest.approx(sum(gm.heading_change_deg[i, j, 1:]) / 3, rel=1e-12, abs=1e-15)
        np.testing.assert_array_equal(rows.nfev.to_numpy(), gm.nfev[i])
    np.testing.assert_array_equal(average.theta_deg.to_numpy(), gm.theta_avg_deg)
    np.testing.assert_array_equal(average.nfev.to_numpy(), gm.nfev.sum(axis=0))


@pytest.mark.parametrize("what", ["gait map", "reproduction"])
def test_missing_pandas_names_the_install_command_for_maps_and_reproductions(what: str, without_pandas) -> None:
    from tripedal.experiments import ReproduceSettings, Reproduction

    obj = tp.default_gait_map() if what == "gait map" else Reproduction(ReproduceSettings(seeds=1), [], 0.0)
    with pytest.raises(ImportError, match="pip install pandas"):
        obj.to_pandas()
