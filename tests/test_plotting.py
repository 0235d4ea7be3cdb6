"""Tests of the run figures (synthetic datasets, no simulation)."""

from __future__ import annotations

import errno
import warnings

import numpy as np
import pytest
import xarray as xr
from matplotlib.figure import Figure

from quadswarm import plotting
from quadswarm.graph import Formation, chain_graph, grid_graph, grid_offsets, paper_triangle
from quadswarm.results import build_dataset

BASE_FILES = {
    "positions.png",
    "velocities.png",
    "attitudes.png",
    "controls.png",
    "formation_3d.png",
    "formation_top.png",
    "formation_errors.png",
    "distances.png",
}


def synthetic(
    formation: Formation,
    *,
    n_time: int = 201,
    t_end: float = 20.0,
    wind: bool = False,
    attrs: dict | None = None,
) -> xr.Dataset:
    """Followers converging onto their offsets around a leader flying a horizontal circle."""
    rng = np.random.default_rng(0)
    n = formation.n_agents
    t = np.linspace(0.0, t_end, n_time)
    w = 1.5 * np.pi / t_end  # three quarters of a turn
    lead = np.column_stack([5 * np.cos(w * t), 5 * np.sin(w * t), 2 + 0.1 * t])
    lead_v = np.column_stack([-5 * w * np.sin(w * t), 5 * w * np.cos(w * t), 0.1 + 0 * t])
    decay = np.exp(-t / 3)[:, None, None]
    err0 = rng.normal(0.0, 1.0, (1, n, 3))
    state = np.zeros((n_time, n, 12))
    state[:, :, 0:3] = lead[:, None] + formation.offsets_m[None] + err0 * decay
    state[:, :, 3:6] = lead_v[:, None] - err0 * decay / 3
    phase = np.arange(n)[None, :, None] + np.arange(3)[None, None, :]
    state[:, :, 6:9] = 0.05 * np.sin(t[:, None, None] + phase) * decay
    control = np.concatenate(
        [np.full((n_time, n, 1), 9.81), 0.01 * rng.normal(size=(n_time, n, 3))], axis=2
    )
    wind_mps = rng.normal(0.0, 1.0, (n_time, n, 3)) + 3.0 if wind else np.zeros((n_time, n, 3))
    return build_dataset(
        time_s=t,
        state=state,
        control=control,
        desired_attitude=state[:, :, 6:9] * 1.1,
        rotor_speed=np.full((n_time, n, 4), 400.0),
        wind_mps=wind_mps,
        leader_position_m=lead,
        leader_velocity_mps=lead_v,
        controller_state=np.zeros((n_time, n, 0)),
        controller_var_names=[],
        formation=formation,
        attrs={"scenario": "synthetic", "controller": "test", "status": "ok", **(attrs or {})},
    )


@pytest.fixture(scope="module")
def ds3() -> xr.Dataset:
    return synthetic(paper_triangle())


def _check_pngs(paths, out_dir, expected: set[str]) -> None:
    assert {p.name for p in paths} == expected
    for p in paths:
        assert p.parent == out_dir
        data = p.read_bytes()
        assert data.startswith(b"\x89PNG\r\n\x1a\n")
        assert len(data) > 5000
    assert {p.name for p in out_dir.iterdir()} == expected  # no temp files left


def test_plot_run_with_wind(tmp_path):
    ds = synthetic(paper_triangle(), wind=True)
    paths = plotting.plot_run(ds, tmp_path, zoom=(5.0, 10.0), dpi=60)
    _check_pngs(paths, tmp_path, BASE_FILES | {"wind.png"})


@pytest.mark.parametrize(
    ("func", "n_axes"),
    [
        (plotting.fig_positions, 3),
        (plotting.fig_velocities, 3),
        (plotting.fig_attitudes, 3),
        (plotting.fig_controls, 4),
        (plotting.fig_formation_3d, 1),
        (plotting.fig_formation_top, 1),
        (plotting.fig_formation_errors, 3),
        (plotting.fig_distances, 2),
        (plotting.fig_wind, 4),
    ],
)
def test_figure_axes(ds3, func, n_axes):
    fig = func(ds3)
    assert isinstance(fig, Figure)
    assert len(fig.axes) == n_axes
    assert all(not ax.child_axes for ax in fig.axes)
    assert "synthetic" in fig.get_suptitle()


def test_agent_labels_and_leader_in_legend(ds3):
    fig = plotting.fig_positions(ds3)
    labels = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert labels == ["QUAV 1", "QUAV 2", "QUAV 3", "Leader"]
    assert [ax.get_ylabel() for ax in fig.axes] == ["x [m]", "y [m]", "z [m]"]
    assert fig.axes[-1].get_xlabel() == "time [s]"


def test_custom_title(ds3):
    fig = plotting.fig_controls(ds3, title="ABRINFTSMC, no wind")
    assert fig.get_suptitle() == "ABRINFTSMC, no wind"


def test_zoom_inset(ds3):
    fig = plotting.fig_formation_errors(ds3, zoom=(5.0, 12.0))
    assert len(fig.axes) == 3
    for ax in fig.axes:
        assert len(ax.child_axes) == 1
        assert ax.child_axes[0].get_xlim() == pytest.approx((5.0, 12.0))
    # a window reaching past the end of the run is clipped; one outside it leaves an empty inset
    clipped = plotting.fig_formation_errors(ds3, zoom=(15.0, 100.0))
    assert clipped.axes[0].child_axes[0].get_xlim() == pytest.approx((15.0, 20.0))
    outside = plotting.fig_formation_errors(ds3, zoom=(30.0, 40.0))
    assert all(len(ax.child_axes) == 1 for ax in outside.axes)
    with pytest.raises(ValueError, match="zoom"):
        plotting.fig_formation_errors(ds3, zoom=(10.0, 5.0))


def test_distances_targets(ds3):
    fig = plotting.fig_distances(ds3)
    ax_adj, ax_lead = fig.axes
    # three sides of the 3 m triangle, one target line each for sides and leader distances
    assert len(ax_adj.get_lines()) == 3
    (adj_target,) = [c for c in ax_adj.collections]
    assert adj_target.get_segments()[0][0, 1] == pytest.approx(3.0)
    (lead_target,) = [c for c in ax_lead.collections]
    assert lead_target.get_segments()[0][0, 1] == pytest.approx(np.sqrt(3.0))


def test_single_agent(tmp_path):
    ds = synthetic(Formation(np.zeros((1, 1)), np.ones(1), np.array([[1.0, 0.0, 0.0]])))
    paths = plotting.plot_run(ds, tmp_path, zoom=(2.0, 4.0), dpi=50)
    _check_pngs(paths, tmp_path, BASE_FILES)


def test_many_agents(tmp_path):
    n = 50
    ds = synthetic(Formation(grid_graph(n), np.ones(n), grid_offsets(n, 2.0)))
    fig = plotting.fig_positions(ds)
    labels = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
    assert labels == ["QUAV 1–50 (colour: index)", "Leader"]
    out = tmp_path / "nested" / "figs"  # created on demand
    paths = plotting.plot_run(ds, out, zoom=(5.0, 10.0), dpi=50)
    _check_pngs(paths, out, BASE_FILES)  # no wind: no wind.png


def test_diverged_truncated_run(tmp_path):
    ds = synthetic(
        Formation(chain_graph(3), np.array([1.0, 0, 0]), paper_triangle().offsets_m),
        n_time=40,
        attrs={"status": "diverged", "message": "agent 2 diverged at t = 3.9 s"},
    )
    ds["position"][-1, 1, :] = np.inf  # a non-finite last sample must not break the axes
    ds["formation_error"][-1, 1, :] = np.nan
    assert "(diverged)" in plotting.fig_positions(ds).get_suptitle()
    paths = plotting.plot_run(ds, tmp_path, zoom=(3.0, 100.0), dpi=50)
    _check_pngs(paths, tmp_path, BASE_FILES)


@pytest.mark.parametrize(
    "func", [plotting.fig_formation_3d, plotting.fig_formation_top, plotting.fig_distances]
)
def test_single_instant(func):
    """A run that diverged right after t = 0 keeps one instant: the figures still draw."""
    func(synthetic(paper_triangle(), n_time=1)).canvas.draw()
    plotting.fig_formation_errors(synthetic(paper_triangle(), n_time=1), zoom=(1.0, 2.0))


def test_time_subsampling():
    idx = plotting.time_index(10_001, 2000)
    assert idx.size <= 2001
    assert idx[0] == 0 and idx[-1] == 10_000
    ds = synthetic(paper_triangle(), n_time=5001)
    fig = plotting.fig_positions(ds, max_points=500)
    assert all(line.get_xdata().size <= 501 for line in fig.axes[0].get_lines())
    # many agents: the per-panel point budget lowers the instants per line, within bounds
    assert plotting._points_per_line(2000, 3) == 2000
    assert plotting._points_per_line(2000, 1000) == plotting.PANEL_POINT_BUDGET // 1000
    assert plotting._points_per_line(2000, 10**6) == plotting.MIN_POINTS


def test_failed_write_leaves_no_file(ds3, tmp_path, monkeypatch):
    def boom(*args, **kwargs):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(Figure, "savefig", boom)
    with pytest.raises(OSError, match="No space left"):
        plotting.plot_run(ds3, tmp_path)
    assert list(tmp_path.iterdir()) == []


def test_a_figure_that_cannot_be_drawn_is_a_warning_and_the_others_are_written(
        ds3, tmp_path, monkeypatch):
    def broken(ds):
        raise IndexError("index 0 is out of bounds")

    monkeypatch.setattr(plotting, "fig_controls", broken)
    with pytest.warns(RuntimeWarning, match=r"figure not drawn: controls \(IndexError"):
        paths = plotting.plot_run(ds3, tmp_path, dpi=50)
    _check_pngs(paths, tmp_path, BASE_FILES - {"controls.png"})


def test_absurd_magnitudes_and_empty_lines_still_draw(tmp_path):
    # a run started 1e308 m away diverges at t = 0: values beyond any axis, and lines with no
    # finite point, on which matplotlib's spaced markers and ticks used to fail
    ds = synthetic(paper_triangle(), n_time=1)
    ds["position"][:] = 1e308
    ds["formation_error"][:] = 1e308
    ds["thrust"][:, 0] = np.nan
    ds["torque"][:, 1, :] = -1e300
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)  # no figure left out
        paths = plotting.plot_run(ds, tmp_path, dpi=50)
    assert {p.name for p in paths} == BASE_FILES
