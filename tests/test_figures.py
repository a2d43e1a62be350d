"""Figures: the user's matplotlib backend survives, every figure function returns its Figure or
Axes, draws on the axes it is given, and writes a file only when given a path."""

from __future__ import annotations

import subprocess
import sys
import textwrap

import numpy as np
import pytest

import tripedal as tp
from tripedal import figures
from tripedal.control import Controller, follow_path
from tripedal.paths import rectangle
from tripedal.plant import Imperfections, SimulatedPlant


@pytest.fixture(scope="module")
def traj() -> tp.Trajectory:
    return tp.simulate(tp.Robot(), tp.Gait((0, 30, -30)), 2.0, t_eval=np.linspace(0, 2, 201))


@pytest.fixture(scope="module")
def follow() -> tp.FollowResult:
    plant = SimulatedPlant(tp.Robot(friction_eps=1e-3), None, Imperfections.none(), 0)
    return follow_path(plant, rectangle(0.03, 0.02), Controller.pi(), max_commands=12)


def test_plotting_leaves_a_non_agg_backend_unchanged() -> None:
    # A fresh process, so that the backend is the one set here and not the test runner's.
    code = textwrap.dedent(
        """
        import matplotlib
        matplotlib.use("svg")
        import numpy as np, tripedal as tp
        from tripedal import figures, plotting
        traj = tp.simulate(tp.Robot(), tp.Gait((0, 30, -30)), 1.0, t_eval=np.linspace(0, 1, 51))
        traj.plot()
        plotting.plot_path(traj)
        figures.plot_gait_map(tp.default_gait_map())
        tp.default_gait_map().plot()
        traj.draw(0.5, gait=tp.Gait((0, 30, -30)))
        import matplotlib.pyplot as plt
        print(matplotlib.get_backend(), len(plt.get_fignums()))
        """
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=True).stdout.split()
    assert out[0] == "svg"
    assert int(out[1]) == 5  # every figure meant for the screen is a pyplot figure


def test_writing_a_file_makes_no_pyplot_figure(traj: tp.Trajectory, tmp_path) -> None:
    import matplotlib.pyplot as plt

    before = set(plt.get_fignums())
    fig = traj.plot(path=tmp_path / "t.png")
    assert (tmp_path / "t.png").stat().st_size > 1000
    assert set(plt.get_fignums()) == before
    assert fig.axes, "the written figure is returned"


def test_figure_functions_draw_on_the_given_axes_and_write_nothing(traj, follow, tmp_path, monkeypatch) -> None:
    from matplotlib.figure import Figure

    monkeypatch.chdir(tmp_path)
    fig = Figure()
    axes = fig.subplots(1, 3)
    assert follow.plot(axes[0], wind=tp.WindField(speed=5.5, direction_deg=25)) is axes[0]
    assert figures.plot_follow_errors(follow, axes[1]) is axes[1]
    assert figures.plot_gait_map(tp.default_gait_map(), axes[2]) is axes[2]
    assert traj.plot(Figure()).axes
    assert list(tmp_path.iterdir()) == []
    labels = [axes[0].get_xlabel(), axes[0].get_ylabel(), axes[2].get_xlabel(), axes[2].get_ylabel()]
    assert labels == ["x [cm]", "y [cm]", "amplitude α [deg]", "direction of travel θ [deg]"]
    texts = [t.get_text() for t in axes[0].texts]
    assert "wind 5.5 m/s" in texts
    assert [t.get_text() for t in axes[0].get_legend().get_texts()][-1] == "start"
    assert "Δ =" in axes[0].get_title()


def test_follow_plot_emphasises_one_pose_per_command(follow) -> None:
    ax = follow.plot()
    lines = {ln.get_label(): ln for ln in ax.get_lines()}
    assert len(lines["pose at each command"].get_xdata()) == follow.n_commands + 1
    assert len(lines["every camera frame"].get_xdata()) == len(follow.samples)
    assert lines["pose at each command"].get_linewidth() > lines["every camera frame"].get_linewidth()


def test_positions_are_drawn_in_centimetres(traj) -> None:
    fig = traj.plot()
    x = fig.axes[0].get_lines()[0].get_xdata()
    np.testing.assert_allclose(x, 100 * traj.position[:, 0])


def test_tick_labels_do_not_overlap(traj, follow, tmp_path) -> None:
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    for fig in (traj.plot(path=tmp_path / "a.png"), follow.plot(path=tmp_path / "b.png").figure, figures.fig3(tmp_path / "c.png", cycles=2)):
        canvas = FigureCanvasAgg(fig)
        canvas.draw()
        renderer = canvas.get_renderer()
        for ax in fig.axes:
            for axis in (ax.xaxis, ax.yaxis):
                boxes = [t.get_window_extent(renderer) for t in axis.get_ticklabels() if t.get_visible() and t.get_text()]
                for a, b in zip(boxes, boxes[1:]):
                    assert not a.overlaps(b), f"{ax.get_title()!r}: tick labels {a} and {b} overlap"


def test_fig3_has_the_papers_four_panels(tmp_path) -> None:
    fig = figures.fig3(tmp_path / "fig3.png", cycles=2)
    panels = [ax for ax in fig.axes if ax.get_title(loc="left")]
    assert [ax.get_title(loc="left")[:3] for ax in panels] == ["(a)", "(b)", "(c)", "(d)"]
    assert panels[1].get_ylabel() == "position [cm]" and panels[3].get_ylabel() == "heading ξ [deg]"
    assert (tmp_path / "fig3.png").stat().st_size > 10_000


def test_monte_carlo_plot_shares_axes(tmp_path) -> None:
    mc = tp.build_monte_carlo_map(4, seed=1, alphas_deg=[0, 15, 30], n_cycles=3, transient_cycles=1, progress=False)
    ax = figures.plot_monte_carlo_map(mc, path=tmp_path / "mc.png")
    figures.plot_monte_carlo_map(mc, ax, color="C0", label="again")
    assert len(ax.collections) == 2 and (tmp_path / "mc.png").exists()
