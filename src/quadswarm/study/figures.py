"""Comparison figures: several controllers' runs of one scenario side by side.

Paper figs 7-12 and 18-23 drawn as one figure per kind, one column per controller, plus an
overlay of every controller on one axis. Built on the public helpers of
:mod:`quadswarm.plotting`; every function returns a :class:`matplotlib.figure.Figure` on its own
Agg canvas.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
import xarray as xr
from matplotlib.axes import Axes
from matplotlib.collections import LineCollection
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from mpl_toolkits.mplot3d.art3d import Line3DCollection

from ..plotting import (
    LEADER_STYLE,
    LEGEND_MAX_AGENTS,
    MAX_POINTS,
    POLYGON_COLOR,
    Agents,
    distance_data,
    error_inset,
    finite,
    formation_data,
    limits_3d,
    new_figure,
    subsample,
)
from .tables import status_text

__all__ = [
    "fig_compare_distances",
    "fig_compare_errors",
    "fig_compare_formation",
    "fig_compare_overlay",
]


def _label(name: str, ds: xr.Dataset) -> str:
    if ds.attrs.get("status") == "diverged":
        return f"{name} ({status_text(dict(ds.attrs))})"
    return name


def _grid(nrows: int, ncols: int, title: str, cell: tuple[float, float],
          projection_rows: Sequence[int] = ()) -> tuple[Figure, list[list[Axes]]]:
    fig = new_figure((cell[0] * ncols + 1.2, cell[1] * nrows + 0.8), title)
    axes: list[list[Axes]] = []
    for r in range(nrows):
        row = []
        for c in range(ncols):
            kw = {"projection": "3d"} if r in projection_rows else {}
            row.append(fig.add_subplot(nrows, ncols, r * ncols + c + 1, **kw))
        axes.append(row)
    return fig, axes


def _check(datasets: Mapping[str, xr.Dataset]) -> None:
    if not datasets:
        raise ValueError("no runs to compare")


def fig_compare_formation(datasets: Mapping[str, xr.Dataset], snapshots: int = 4, *,
                          title_prefix: str = "", max_points: int = MAX_POINTS) -> Figure:
    """3-D (top row) and top view (bottom row) of each controller's formation flight.

    One column per controller (paper figs 7-9 and 18-20 side by side): trajectories of the
    followers and the leader (black dashed) with formation snapshots at ``snapshots`` instants.
    """
    _check(datasets)
    n = len(datasets)
    title = f"{title_prefix}: formation flight per controller" if title_prefix else \
        "Formation flight per controller"
    fig, axes = _grid(2, n, title, (4.4, 4.0), projection_rows=(0,))
    for col, (name, ds) in enumerate(datasets.items()):
        agents = Agents(ds)
        f = formation_data(ds, snapshots, max_points)
        pos, lead = f["pos"], f["lead"]
        ax3, ax2 = axes[0][col], axes[1][col]
        ax3.add_collection3d(Line3DCollection(np.swapaxes(pos, 0, 1), colors=agents.colors,
                                              linewidths=agents.lw))
        ax3.plot(lead[:, 0], lead[:, 1], lead[:, 2], **LEADER_STYLE)
        ax2.add_collection(LineCollection(np.swapaxes(pos[:, :, :2], 0, 1),
                                          colors=agents.colors, linewidths=agents.lw))
        ax2.plot(lead[:, 0], lead[:, 1], **LEADER_STYLE)
        for s in range(f["snap_t"].size):
            if f["seg"].shape[1]:
                ax3.add_collection3d(Line3DCollection(f["seg"][s], colors=POLYGON_COLOR,
                                                      linewidths=0.9))
                ax2.add_collection(LineCollection(f["seg"][s][..., :2], colors=POLYGON_COLOR,
                                                  linewidths=0.9))
            p = f["snap_pos"][s]
            size = 5 if agents.many else 14
            ax3.scatter(p[:, 0], p[:, 1], p[:, 2], c=agents.colors, s=size, depthshade=False)
            ax2.scatter(p[:, 0], p[:, 1], c=agents.colors, s=size, zorder=3)
            lx, ly, lz = f["snap_lead"][s]
            ax3.scatter([lx], [ly], [lz], c="k", marker="*", s=40, depthshade=False)
            ax2.scatter([lx], [ly], c="k", marker="*", s=40, zorder=3)
        lim = limits_3d(pos, lead[:, None, :], f["snap_pos"])
        if lim is not None:
            ax3.set_xlim(*lim[0])
            ax3.set_ylim(*lim[1])
            ax3.set_zlim(*lim[2])
        ax2.autoscale_view()
        ax2.set_aspect("equal", adjustable="datalim")
        ax2.grid(True, linewidth=0.4, alpha=0.5)
        ax3.set_title(_label(name, ds), fontsize="medium")
        ax3.set_xlabel("x [m]")
        ax3.set_ylabel("y [m]")
        ax3.set_zlabel("z [m]")
        ax2.set_xlabel("x [m]")
        ax2.set_ylabel("y [m]")
    first = next(iter(datasets.values()))
    handles = Agents(first).handles() + [Line2D([], [], label="Leader", **LEADER_STYLE)]
    if snapshots:
        handles.append(Line2D([], [], color=POLYGON_COLOR, marker="o", ms=4, lw=1.0,
                              label="formation (snapshots)"))
    fig.legend(handles=handles, loc="outside right upper", fontsize="small")
    return fig


def fig_compare_errors(datasets: Mapping[str, xr.Dataset],
                       zoom: tuple[float, float] | None = None, *, title_prefix: str = "",
                       max_points: int = MAX_POINTS) -> Figure:
    """Formation errors e_x, e_y, e_z (rows) per controller (columns), zoomed inset.

    Paper figs 10a-12a and 21a-23a side by side; the inset magnifies ``zoom`` (the paper's
    [30, 70] s and [20, 80] s windows) on the full-resolution data.
    """
    _check(datasets)
    n = len(datasets)
    title = "Formation errors per controller"
    if zoom is not None:
        title += f" (inset: {zoom[0]:g}–{zoom[1]:g} s)"
    if title_prefix:
        title = f"{title_prefix}: {title}"
    fig, axes = _grid(3, n, title, (4.4, 2.6))
    for col, (name, ds) in enumerate(datasets.items()):
        agents = Agents(ds)
        d = subsample(ds, max_points)
        t = np.asarray(d["time"].values, dtype=float)
        for row, a in enumerate("xyz"):
            ax = axes[row][col]
            agents.lines(ax, t, d["formation_error"].sel(axis=a).values)
            ax.grid(True, linewidth=0.4, alpha=0.5)
            if col == 0:
                ax.set_ylabel(f"$e_{a}$ [m]")
            if row == 0:
                ax.set_title(_label(name, ds), fontsize="medium")
            if row == 2:
                ax.set_xlabel("time [s]")
            if zoom is not None:
                error_inset(ax, ds, a, zoom, agents, max_points)
    fig.legend(handles=Agents(next(iter(datasets.values()))).handles(),
               loc="outside right upper", fontsize="small")
    return fig


def fig_compare_distances(datasets: Mapping[str, xr.Dataset], *, title_prefix: str = "",
                          max_points: int = MAX_POINTS) -> Figure:
    """Adjacent follower distances (top) and distances to the leader (bottom) per controller.

    Paper figs 10b-12b and 21b-23b side by side; targets dashed black.
    """
    _check(datasets)
    n = len(datasets)
    title = f"{title_prefix}: inter-agent distances per controller" if title_prefix else \
        "Inter-agent distances per controller"
    fig, axes = _grid(2, n, title, (4.4, 3.0))
    pair_handles: list[Line2D] = []
    for col, (name, ds) in enumerate(datasets.items()):
        d, t, span, pairs, dist, target, lead_dist, lead_target = distance_data(ds, max_points)
        names = [str(a) for a in d["agent"].values]
        ax_adj, ax_lead = axes[0][col], axes[1][col]
        if pairs:
            many = len(pairs) > LEGEND_MAX_AGENTS
            seg = np.empty((len(pairs), t.size, 2))
            seg[..., 0] = t
            seg[..., 1] = dist.T
            colors = [f"C{k % 10}" for k in range(len(pairs))]
            ax_adj.add_collection(LineCollection(seg, colors=colors,
                                                 linewidths=0.5 if many else 1.2))
            ax_adj.autoscale_view()
            ax_adj.hlines(target, *span, colors="k", linestyles="--",
                          linewidths=0.8)
            if col == 0 and not many:
                pair_handles = [Line2D([], [], color=colors[k], lw=1.2,
                                       label=f"QUAV {names[a]}–{names[b]}")
                                for k, (a, b) in enumerate(pairs)]
        else:
            ax_adj.text(0.5, 0.5, "no adjacent follower pairs", transform=ax_adj.transAxes,
                        ha="center", va="center", color="0.4")
        agents = Agents(d)
        agents.lines(ax_lead, t, lead_dist)
        ax_lead.hlines(lead_target, *span,
                       colors="k", linestyles="--", linewidths=0.8)
        for ax in (ax_adj, ax_lead):
            ax.grid(True, linewidth=0.4, alpha=0.5)
        ax_adj.set_title(_label(name, ds), fontsize="medium")
        ax_lead.set_xlabel("time [s]")
        if col == 0:
            ax_adj.set_ylabel("adjacent distance [m]")
            ax_lead.set_ylabel("distance to leader [m]")
    first = next(iter(datasets.values()))
    target = Line2D([], [], color="k", ls="--", lw=1.0, label="target")
    for ax, handles in ((axes[0][-1], pair_handles), (axes[1][-1], Agents(first).handles())):
        ax.legend(handles=[*handles, target], loc="upper left", bbox_to_anchor=(1.01, 1.0),
                  fontsize="small")
    return fig


def fig_compare_overlay(datasets: Mapping[str, xr.Dataset],
                        zoom: tuple[float, float] | None = None, *, title_prefix: str = "",
                        max_points: int = MAX_POINTS) -> Figure:
    """All controllers on one axis: |e_i| (log scale) and the altitude error e_z,i.

    One row per follower (with more than :data:`LEGEND_MAX_AGENTS` followers: one row, the
    largest over the followers); left the norm of the formation error over the whole run,
    right e_z over ``zoom`` (the whole run without it): the paper's claim that the baselines'
    altitude error never returns to zero reads best here.
    """
    _check(datasets)
    first = next(iter(datasets.values()))
    agent_names = [str(a) for a in first["agent"].values]
    many = len(agent_names) > LEGEND_MAX_AGENTS
    rows = ["max over followers"] if many else [f"QUAV {a}" for a in agent_names]
    title = "Formation error of every controller on one axis"
    if title_prefix:
        title = f"{title_prefix}: {title}"
    fig = new_figure((12.0, 1.2 + 2.3 * len(rows)), title)
    axes = fig.subplots(len(rows), 2, squeeze=False, sharex="col")
    drawn = [False] * len(rows)
    for k, (name, ds) in enumerate(datasets.items()):
        color = f"C{k % 10}"
        d = subsample(ds, max_points)
        t = np.asarray(d["time"].values, dtype=float)
        err = finite(d["formation_error"].transpose("time", "agent", "axis").values)
        norm = np.linalg.norm(err, axis=-1)
        ez = err[:, :, 2]
        if zoom is not None:
            tf = np.asarray(ds["time"].values, dtype=float)
            sel = np.flatnonzero((tf >= zoom[0]) & (tf <= zoom[1]))
            w = subsample(ds[["formation_error"]].isel(time=sel), max_points)
            tz = np.asarray(w["time"].values, dtype=float)
            ez = finite(w["formation_error"].sel(axis="z").transpose("time", "agent").values)
        else:
            tz = t
        if many:
            norm = np.nanmax(norm, axis=1, keepdims=True) if norm.size else norm[:, :1]
            ez = (ez[:, [int(np.argmax(np.nanmax(np.abs(ez), axis=0)))]]
                  if ez.size and np.isfinite(ez).any() else ez[:, :1])
        for r in range(len(rows)):
            axes[r, 0].plot(t, np.maximum(norm[:, r], 1e-6), color=color, lw=1.0,
                            label=_label(name, ds))
            drawn[r] = drawn[r] or bool(np.isfinite(norm[:, r]).any())
            if tz.size:
                axes[r, 1].plot(tz, ez[:, r], color=color, lw=1.0)
    for r, row_name in enumerate(rows):
        if drawn[r]:  # a log axis with nothing on it fails to draw (a run diverged at t = 0)
            axes[r, 0].set_yscale("log")
        axes[r, 0].set_ylabel(f"{row_name}\n|e| [m]")
        axes[r, 1].set_ylabel("$e_z$ [m]")
        for ax in axes[r]:
            ax.grid(True, linewidth=0.4, alpha=0.5)
    axes[-1, 0].set_xlabel("time [s]")
    zl = f"time [s] (window {zoom[0]:g}–{zoom[1]:g} s)" if zoom else "time [s]"
    axes[-1, 1].set_xlabel(zl)
    if zoom is not None:
        axes[0, 1].set_xlim(*zoom)
    axes[0, 0].set_title("norm of the formation error (log scale)", fontsize="medium")
    axes[0, 1].set_title("altitude formation error" + (" (the worst follower)" if many else ""),
                         fontsize="medium")
    fig.legend(*axes[0, 0].get_legend_handles_labels(), loc="outside right upper",
               fontsize="small")
    return fig


