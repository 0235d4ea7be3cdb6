"""Figures of a run dataset (the histories and formation views of the paper, figs 3-23).

Every ``fig_*`` function takes a run dataset (layout of ``docs/timeseries.md``) and returns a
:class:`matplotlib.figure.Figure` drawn on its own Agg canvas: no ``pyplot`` state is created or
touched, so the functions are safe in threads and batch jobs. :func:`plot_run` writes the whole
set as PNG files, each atomically.

Followers are labelled "QUAV 1", "QUAV 2", … from the ``agent`` coordinate and the virtual leader
is drawn black dashed. With more than ``LEGEND_MAX_AGENTS`` followers the per-agent legend is
dropped and the agents are drawn as thin lines coloured by index (viridis), one line collection
per panel. For speed every line is subsampled in time to at most ``max_points`` instants
(default ``MAX_POINTS`` = 2000; a uniform stride that keeps the first and last instant), and
with many agents to fewer, so that a panel draws at most ``PANEL_POINT_BUDGET`` points (never
fewer than ``MIN_POINTS`` instants per line): a 1000-agent run renders in seconds per figure.
Short spikes between kept instants may not show. Non-finite values (a diverged run) are left
as gaps.
"""

from __future__ import annotations

import io
import math
import os
import warnings
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr
from matplotlib import colormaps
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import LineCollection
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from mpl_toolkits.mplot3d import proj3d
from mpl_toolkits.mplot3d.art3d import Line3DCollection
from PIL import Image

from .graph import adjacent_pairs
from .results import ANGLES, atomic_path

__all__ = [
    "LEADER_STYLE",
    "LEGEND_MAX_AGENTS",
    "MAX_POINTS",
    "MIN_POINTS",
    "PANEL_POINT_BUDGET",
    "POLYGON_COLOR",
    "Agents",
    "clip_spikes",
    "coincide",
    "error_inset",
    "fig_attitudes",
    "fig_controls",
    "distance_data",
    "fig_distances",
    "fig_formation_3d",
    "fig_formation_errors",
    "fig_formation_top",
    "fig_positions",
    "fig_velocities",
    "fig_wind",
    "finite",
    "formation_data",
    "limits_3d",
    "new_figure",
    "plot_run",
    "save_png",
    "snapshot_labels",
    "subsample",
    "time_index",
]

MAX_POINTS = 2000
"""Default maximum number of time instants drawn per line."""

PANEL_POINT_BUDGET = 500_000
"""Many agents: fewer instants per line so that one panel draws at most this many points."""

MIN_POINTS = 200
"""The point budget never cuts a line below this many instants."""

LEGEND_MAX_AGENTS = 10
"""Above this many followers: no per-agent legend, thin colormapped lines."""

_TIME_LABEL = "time [s]"
LEADER_STYLE = {"color": "k", "linestyle": "--", "linewidth": 1.2}
"""Line style of the virtual leader (black dashed)."""
POLYGON_COLOR = "0.35"
"""Colour of the formation polygons of the snapshots."""


# --- helpers (the public ones are shared with quadswarm.study) ---------------------------------


PLOTTABLE = 1e100
"""Largest magnitude a figure draws: matplotlib's axis ticks overflow near 1e308, and a run
that diverged (or started 1e308 m away) may have recorded such values."""


def finite(a: np.ndarray) -> np.ndarray:
    """Float copy of ``a`` with non-finite entries, and those beyond ±:data:`PLOTTABLE`,
    replaced by NaN (drawn as gaps)."""
    a = np.asarray(a, dtype=float)
    return np.where(np.abs(a) <= PLOTTABLE, a, np.nan)


def time_index(n_time: int, max_points: int) -> np.ndarray:
    """Uniform-stride indices of at most ~``max_points`` instants, first and last included."""
    if n_time == 0:
        return np.zeros(0, dtype=int)
    stride = max(1, math.ceil(n_time / max(int(max_points), 2)))
    idx = np.arange(0, n_time, stride)
    if idx[-1] != n_time - 1:
        idx = np.append(idx, n_time - 1)
    return idx


def _points_per_line(max_points: int, n_lines: int) -> int:
    """``max_points``, lowered so that a panel draws at most ``PANEL_POINT_BUDGET`` points."""
    return max(MIN_POINTS, min(int(max_points), PANEL_POINT_BUDGET // max(n_lines, 1)))


def subsample(ds: xr.Dataset, max_points: int) -> xr.Dataset:
    """``ds`` at uniformly strided instants: at most ``max_points`` per line, fewer with many
    agents (the panel point budget); ``ds`` itself when it is short enough."""
    n = ds.sizes.get("time", 0)
    per_line = _points_per_line(max_points, ds.sizes.get("agent", 1))
    if n <= per_line:
        return ds
    return ds.isel(time=time_index(n, per_line))


def _title(ds: xr.Dataset, base: str, title: str | None) -> str:
    """``title`` if given, else ``base`` with the scenario, controller and divergence noted."""
    if title is not None:
        return title
    parts = [str(ds.attrs[k]) for k in ("scenario", "controller") if ds.attrs.get(k)]
    text = base + (f" — {' / '.join(parts)}" if parts else "")
    if ds.attrs.get("status") == "diverged":
        text += " (diverged)"
    return text


def new_figure(figsize: tuple[float, float], title: str) -> Figure:
    """A constrained-layout figure [inches] on its own Agg canvas (no pyplot state)."""
    fig = Figure(figsize=figsize, layout="constrained")
    FigureCanvasAgg(fig)
    fig.suptitle(title)
    return fig


def _stacked(nrows: int, title: str, row_height: float = 2.0) -> tuple[Figure, list[Axes]]:
    fig = new_figure((8.5, 1.0 + row_height * nrows), title)
    axes = list(fig.subplots(nrows, 1, sharex=True, squeeze=False)[:, 0])
    for ax in axes:
        ax.grid(True, linewidth=0.4, alpha=0.5)
    axes[-1].set_xlabel(_TIME_LABEL)
    return fig, axes


COINCIDE_FRACTION = 0.005
"""Curves of all followers closer than this fraction of the panel's range are noted as
coinciding (they would hide each other)."""

_LINESTYLES = ("-", "--", "-.", ":")
_MARKERS = ("o", "s", "^", "D", "v", "P", "X", "<", ">", "h")


class Agents:
    """Labels, colours, line styles, markers and line drawing for the followers of a dataset.

    With at most :data:`LEGEND_MAX_AGENTS` followers each one has its own colour, line style and
    open marker (markers staggered along the line), so that coinciding curves stay
    distinguishable; a panel whose curves all coincide says so (:data:`COINCIDE_FRACTION`).
    """

    def __init__(self, ds: xr.Dataset) -> None:
        names = [str(a) for a in ds["agent"].values]
        self.labels = [f"QUAV {a}" for a in names]
        self.n = len(names)
        self.many = self.n > LEGEND_MAX_AGENTS
        if self.many:
            self.colors: list = list(colormaps["viridis"](np.linspace(0.0, 1.0, self.n)))
            self.range_label = f"QUAV {names[0]}–{names[-1]} (colour: index)"
        else:
            self.colors = [f"C{i % 10}" for i in range(self.n)]
            self.range_label = ""
        self.lw = 0.5 if self.many else 1.2

    def style(self, i: int, linestyle: str | None = None, markers: bool = True) -> dict:
        """Keyword arguments of ``Axes.plot`` for follower ``i`` (few followers)."""
        kw = {"color": self.colors[i], "lw": self.lw,
              "ls": linestyle or _LINESTYLES[i % len(_LINESTYLES)]}
        if markers:
            kw |= {"marker": _MARKERS[i % len(_MARKERS)], "ms": 4.5, "mfc": "none",
                   "mew": 0.9, "markevery": (0.03 + 0.1 * i / max(self.n, 1), 0.1)}
        return kw

    def lines(self, ax: Axes, t: np.ndarray, y: np.ndarray, linestyle: str | None = None, *,
              markers: bool = True, note: bool = True, **kw) -> None:
        """Draw one line per agent; ``y`` is (T, N); ``kw`` override the style of every line.

        With ``note`` a panel whose agents' curves all coincide gets the text "curves of all
        followers coincide".
        """
        y = finite(y)
        if self.many:
            seg = np.empty((self.n, t.size, 2))
            seg[..., 0] = t
            seg[..., 1] = y.T
            ax.add_collection(LineCollection(seg, colors=self.colors, linewidths=self.lw,
                                             linestyles=linestyle or "-"))
            ax.autoscale_view()
            return
        for i in range(self.n):
            style = self.style(i, linestyle, markers)
            if np.count_nonzero(np.isfinite(y[:, i])) < 2:  # markers spaced along a line
                style["markevery"] = None  # need two points of it (matplotlib fails on none)
            ax.plot(t, y[:, i], **(style | kw))
        if note and coincide(y):
            ax.text(0.01, 0.96, "curves of all followers coincide", transform=ax.transAxes,
                    ha="left", va="top", fontsize="x-small", color="0.25",
                    bbox={"boxstyle": "round,pad=0.2", "fc": "white", "ec": "0.7", "alpha": 0.85})

    def handles(self, linestyle: str | None = None, markers: bool = True) -> list[Line2D]:
        """Legend proxies: one per agent, or one for the whole colormapped range."""
        if self.many:
            mid = self.colors[self.n // 2]
            return [Line2D([], [], color=mid, lw=1.5, label=self.range_label)]
        return [Line2D([], [], label=lab, **(self.style(i, linestyle, markers)
                                             | {"markevery": None}))
                for i, lab in enumerate(self.labels)]


def coincide(y: np.ndarray, fraction: float = COINCIDE_FRACTION) -> bool:
    """True when the (T, N) curves of N ≥ 2 agents differ by less than ``fraction`` of their
    range everywhere (they would be drawn on top of each other)."""
    y = finite(y)
    if y.ndim != 2 or y.shape[1] < 2 or not np.isfinite(y).any():
        return False
    span = float(np.nanmax(y) - np.nanmin(y))
    spread = float(np.nanmax(np.nanmax(y, axis=1) - np.nanmin(y, axis=1)))
    return spread <= fraction * span if span > 0 else True


def clip_spikes(ax: Axes, t: np.ndarray, y: np.ndarray, unit: str, *,
                quantile: float = 0.005, margin: float = 0.3) -> tuple[float, float] | None:
    """Clip the y axis of ``ax`` to the bulk of ``y`` when a short spike would flatten it.

    The bulk is the ``quantile`` … 1 − ``quantile`` range of all finite samples of ``y``
    (T, N), widened by ``margin`` of its span. When the extreme samples lie beyond it by more
    than half the span, the axis is clipped to the bulk and the peak is stated in the panel
    ("peak 160 N m at t = 0.00 s, QUAV 2; axis clipped"). Returns the peak ``(t, value)`` or
    ``None`` (nothing clipped).
    """
    y = finite(y)
    if not np.isfinite(y).any():
        return None
    lo, hi = np.nanquantile(y, [quantile, 1.0 - quantile])
    span = max(float(hi - lo), 1e-12)
    lim = (lo - margin * span, hi + margin * span)
    ymin, ymax = float(np.nanmin(y)), float(np.nanmax(y))
    if ymax <= lim[1] + 0.5 * span and ymin >= lim[0] - 0.5 * span:
        return None
    k, i = np.unravel_index(np.nanargmax(np.abs(y)), y.shape)
    peak = float(y[k, i])
    ax.set_ylim(*lim)
    agent = f", QUAV {i + 1}" if y.shape[1] > 1 else ""
    ax.text(0.99, 0.96, f"peak {peak:.3g} {unit} at t = {t[k]:.2f} s{agent}; axis clipped",
            transform=ax.transAxes, ha="right", va="top", fontsize="x-small", color="0.15",
            bbox={"boxstyle": "round,pad=0.2", "fc": "#fff3d6", "ec": "0.6"})
    return float(t[k]), peak


def _leader_handle() -> Line2D:
    return Line2D([], [], label="Leader", **LEADER_STYLE)


def _axes_legend(ax: Axes, handles: Sequence[Line2D]) -> None:
    """Legend of one panel, outside it on the right."""
    ax.legend(handles=list(handles), loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize="small")


def _targets(ax: Axes, values: np.ndarray, t_span: tuple[float, float]) -> None:
    """Target distances as horizontal dashed lines (thin and light when there are many)."""
    many = values.size > LEGEND_MAX_AGENTS
    ax.hlines(
        values,
        *t_span,
        colors="k",
        linestyles="--",
        linewidths=0.4 if many else 1.0,
        alpha=0.5 if many else 1.0,
        zorder=3,
    )


def _series(
    ds: xr.Dataset,
    *,
    base: str,
    title: str | None,
    panels: Sequence[tuple[str, np.ndarray, np.ndarray | None, np.ndarray | None]],
    extra_handles: Sequence[Line2D] = (),
    row_height: float = 2.0,
    clip: Sequence[tuple[np.ndarray, np.ndarray, str]] | None = None,
) -> Figure:
    """Stacked time histories; each panel is ``(ylabel, agents (T, N), leader (T,), ref (T, N))``.

    ``leader`` is drawn black dashed. A panel with a per-agent reference ``ref`` draws the
    agents wide and translucent and the reference thin and dotted *on top*, so both show where
    they coincide. ``clip`` gives per panel ``(time, full-resolution values, unit)``: the panel
    is clipped to the bulk of the values when a spike would flatten it (:func:`clip_spikes`).
    """
    agents = Agents(ds)
    t = np.asarray(ds["time"].values, dtype=float)
    fig, axes = _stacked(len(panels), _title(ds, base, title), row_height)
    has_leader = has_ref = False
    for k, (ax, (ylabel, y, leader, ref)) in enumerate(zip(axes, panels, strict=True)):
        if ref is None:
            agents.lines(ax, t, y)
        else:
            agents.lines(ax, t, y, lw=2.6, alpha=0.45, markers=False, note=False)
            agents.lines(ax, t, ref, linestyle=":", lw=1.1, zorder=3, note=False)
            has_ref = True
            if agents.n > 1 and coincide(y) and coincide(ref):
                ax.text(0.01, 0.96, "curves of all followers coincide", transform=ax.transAxes,
                        ha="left", va="top", fontsize="x-small", color="0.25")
        if leader is not None:
            ax.plot(t, finite(leader), **LEADER_STYLE)
            has_leader = True
        if clip is not None:
            clip_spikes(ax, *clip[k])
        ax.set_ylabel(ylabel)
    handles = agents.handles()
    if has_ref:
        handles += [Line2D([], [], color="0.45", lw=2.6, alpha=0.45, label="actual (wide)"),
                    Line2D([], [], color="0.2", ls=":", lw=1.1, label="desired (dotted, on top)")]
    handles += ([_leader_handle()] if has_leader else []) + list(extra_handles)
    _axes_legend(axes[0], handles)
    return fig


# --- time histories -------------------------------------------------------------------------


def fig_positions(
    ds: xr.Dataset, *, title: str | None = None, max_points: int = MAX_POINTS
) -> Figure:
    """Positions x, y, z of every follower and of the leader (dashed) vs time (paper figs 3, 14).

    Parameters
    ----------
    ds : xarray.Dataset
        Run dataset (``docs/timeseries.md``).
    title : str, optional
        Figure title; default names the quantity, scenario and controller.
    max_points : int
        At most this many time instants per line (uniform subsampling; fewer with many
        agents, see the module notes).

    Returns
    -------
    matplotlib.figure.Figure
        Three stacked axes sharing the time axis.
    """
    d = subsample(ds, max_points)
    pos, lead = d["position"], d["leader_position"]
    panels = [(f"{a} [m]", pos.sel(axis=a).values, lead.sel(axis=a).values, None) for a in "xyz"]
    return _series(d, base="Positions", title=title, panels=panels)


def fig_velocities(
    ds: xr.Dataset, *, title: str | None = None, max_points: int = MAX_POINTS
) -> Figure:
    """Velocities of every follower and of the leader (dashed) vs time (paper figs 4, 15).

    Parameters are those of :func:`fig_positions`; returns three stacked axes.
    """
    d = subsample(ds, max_points)
    vel, lead = d["velocity"], d["leader_velocity"]
    panels = [
        (f"$v_{a}$ [m/s]", vel.sel(axis=a).values, lead.sel(axis=a).values, None) for a in "xyz"
    ]
    return _series(d, base="Velocities", title=title, panels=panels)


def fig_attitudes(
    ds: xr.Dataset, *, title: str | None = None, max_points: int = MAX_POINTS
) -> Figure:
    """Roll, pitch, yaw in degrees vs time (wide) with the desired attitude η^d dotted on top
    (paper figs 5, 16).

    Parameters are those of :func:`fig_positions`; returns three stacked axes.
    """
    d = subsample(ds, max_points)
    att, des = np.rad2deg(d["attitude"]), np.rad2deg(d["desired_attitude"])
    symbols = {"phi": r"$\phi$", "theta": r"$\theta$", "psi": r"$\psi$"}
    panels = [
        (f"{symbols[a]} [deg]", att.sel(angle=a).values, None, des.sel(angle=a).values)
        for a in ("phi", "theta", "psi")
    ]
    return _series(d, base="Attitudes", title=title, panels=panels)


def fig_controls(
    ds: xr.Dataset, *, title: str | None = None, max_points: int = MAX_POINTS
) -> Figure:
    """Thrust u_z [N] and torques u_φ, u_θ, u_ψ [N m] vs time (paper figs 6, 17).

    A start-up spike that would flatten a panel is clipped, with its peak stated in the panel
    (:func:`clip_spikes`, on the full-resolution data).

    Parameters are those of :func:`fig_positions`; returns four stacked axes.
    """
    d = subsample(ds, max_points)
    t_full = np.asarray(ds["time"].values, dtype=float)
    thrust = ("$u_z$ [N]", d["thrust"].transpose("time", "agent").values,
              ds["thrust"].transpose("time", "agent").values, "N")
    symbols = {"phi": r"$u_\phi$", "theta": r"$u_\theta$", "psi": r"$u_\psi$"}
    rows = [thrust] + [(f"{symbols[a]} [N m]", d["torque"].sel(angle=a).values,
                        ds["torque"].sel(angle=a).values, "N m") for a in ANGLES]
    return _series(
        d,
        base="Control inputs",
        title=title,
        panels=[(label, y, None, None) for label, y, _, _ in rows],
        row_height=1.7,
        clip=[(t_full, full, unit) for _, _, full, unit in rows],
    )


def fig_wind(ds: xr.Dataset, *, title: str | None = None, max_points: int = MAX_POINTS) -> Figure:
    """Wind speed |W| and its x, y, z components at each follower vs time (paper fig 13).

    Only meaningful when the run has wind (otherwise every line is zero). Parameters are those
    of :func:`fig_positions`; returns four stacked axes.
    """
    d = subsample(ds, max_points)
    w = finite(d["wind"].transpose("time", "agent", "axis").values)
    panels = [("$|W|$ [m/s]", np.linalg.norm(w, axis=-1), None, None)]
    panels += [(f"$W_{a}$ [m/s]", w[:, :, k], None, None) for k, a in enumerate("xyz")]
    return _series(d, base="Wind speed", title=title, panels=panels, row_height=1.7)


def fig_formation_errors(
    ds: xr.Dataset,
    zoom: tuple[float, float] | None = None,
    *,
    title: str | None = None,
    max_points: int = MAX_POINTS,
) -> Figure:
    """Formation errors e_x, e_y, e_z = ξ_i − ξ_0 − δ_i0 of every follower (paper fig 10a).

    Parameters
    ----------
    ds : xarray.Dataset
        Run dataset.
    zoom : (t0, t1), optional
        Time window [s] magnified in an inset of each panel (the paper uses (30, 70) and
        (20, 80)); the inset is the only child axes of its panel (``ax.child_axes``). The
        window is clipped to the recorded time span (a truncated run).
    title, max_points
        As in :func:`fig_positions`.

    Returns
    -------
    matplotlib.figure.Figure
        Three stacked axes, each with one inset when ``zoom`` is given.
    """
    if zoom is not None:
        t0, t1 = (float(v) for v in zoom)
        if not t1 > t0:
            raise ValueError(f"zoom must be (t0, t1) with t1 > t0, got {zoom!r}")
    d = subsample(ds, max_points)
    err = d["formation_error"]
    panels = [(f"$e_{a}$ [m]", err.sel(axis=a).values, None, None) for a in "xyz"]
    fig = _series(d, base="Formation errors", title=title, panels=panels)
    if zoom is None:
        return fig
    agents = Agents(ds)
    for ax, a in zip(fig.axes, "xyz", strict=True):
        error_inset(ax, ds, a, (t0, t1), agents, max_points)
    return fig


def error_inset(ax: Axes, ds: xr.Dataset, axis: str, zoom: tuple[float, float],
                agents: Agents, max_points: int = MAX_POINTS) -> Axes:
    """Inset of ``ax`` magnifying the formation error on ``axis`` over the window ``zoom``.

    Uses the full-resolution data inside the window (itself subsampled to ``max_points``),
    clipped to the recorded span (a truncated run may end inside or before it); placed below
    the data when the windowed error sits high in the panel, above it otherwise.
    """
    t_full = np.asarray(ds["time"].values, dtype=float)
    t0, t1 = zoom
    if t_full.size and t0 < t_full[-1] and t1 > t_full[0]:
        t0, t1 = max(t0, t_full[0]), min(t1, t_full[-1])
    sel = np.flatnonzero((t_full >= t0) & (t_full <= t1)) if t1 > t0 else np.array([], int)
    lo, hi = ax.get_ylim()
    level = finite(ds["formation_error"].sel(axis=axis).values[sel]) if sel.size else None
    high = (level is not None and np.isfinite(level).any()
            and np.nanmedian(level) > 0.5 * (lo + hi))
    inset = ax.inset_axes((0.5, 0.07 if high else 0.45, 0.47, 0.47))
    inset.tick_params(labelsize="x-small")
    inset.grid(True, linewidth=0.3, alpha=0.5)
    inset.set_xlim(t0, t1)
    if sel.size < 2:
        inset.text(0.5, 0.5, "no data in the zoom window", transform=inset.transAxes,
                   ha="center", va="center", fontsize="x-small", color="0.4")
        return inset
    window = subsample(ds[["formation_error"]].isel(time=sel), max_points)
    y = finite(window["formation_error"].sel(axis=axis).values)
    agents.lines(inset, np.asarray(window["time"].values, dtype=float), y, note=False)
    if np.isfinite(y).any():
        lo, hi = np.nanmin(y), np.nanmax(y)
        pad = 0.08 * (hi - lo) if hi > lo else max(abs(hi), 1e-6) * 0.1
        inset.set_ylim(lo - pad, hi + pad)
    ax.indicate_inset_zoom(inset, edgecolor="0.4")
    return inset


def distance_data(ds: xr.Dataset, max_points: int = MAX_POINTS) -> tuple:
    """What the distance figures draw, from the subsampled dataset ``d``.

    Returns ``(d, t, span, pairs, adjacent, adjacent_target, leader, leader_target)``: time
    [s] and its span, the adjacent follower pairs (:func:`quadswarm.graph.adjacent_pairs`),
    their distances (time, pair) [m] (``None`` without pairs), the distinct target distances
    |δ_i0 − δ_j0|, the follower-to-leader distances (time, agent) [m] and the distinct |δ_i0|.
    """
    d = subsample(ds, max_points)
    t = np.asarray(d["time"].values, dtype=float)
    pos = finite(d["position"].transpose("time", "agent", "axis").values)
    lead = finite(d["leader_position"].transpose("time", "axis").values)
    off = np.asarray(d["formation_offset"].transpose("agent", "axis").values, dtype=float)
    span = (t[0], t[-1]) if t.size else (0.0, 1.0)
    pairs = adjacent_pairs(off)
    dist = target = None
    if pairs:
        i, j = (np.array(p) for p in zip(*pairs, strict=True))
        dist = np.linalg.norm(pos[:, i] - pos[:, j], axis=-1)
        target = np.unique(np.round(np.linalg.norm(off[i] - off[j], axis=-1), 9))
    leader = np.linalg.norm(pos - lead[:, None, :], axis=-1)
    leader_target = np.unique(np.round(np.linalg.norm(off, axis=-1), 9))
    return d, t, span, pairs, dist, target, leader, leader_target


def fig_distances(
    ds: xr.Dataset, *, title: str | None = None, max_points: int = MAX_POINTS
) -> Figure:
    """Adjacent follower distances and follower-to-leader distances vs time (paper fig 10b).

    Adjacent pairs come from :func:`quadswarm.graph.adjacent_pairs` on ``formation_offset``;
    the target distances |δ_i0 − δ_j0| and |δ_i0| are drawn as horizontal dashed lines.

    Parameters are those of :func:`fig_positions`; returns two stacked axes (the upper one
    says so when there are no adjacent pairs, e.g. a single follower).
    """
    d, t, t_span, pairs, dist, target, lead_dist, lead_target = distance_data(ds, max_points)
    names = [str(a) for a in d["agent"].values]
    agents = Agents(d)
    fig, (ax_adj, ax_lead) = _stacked(2, _title(d, "Inter-agent distances", title), 2.6)

    target_handle = Line2D([], [], color="k", ls="--", lw=1.0, label="target")
    if pairs:
        if len(pairs) > LEGEND_MAX_AGENTS:
            colors = colormaps["plasma"](np.linspace(0.0, 0.9, len(pairs)))
            seg = np.empty((len(pairs), t.size, 2))
            seg[..., 0] = t
            seg[..., 1] = dist.T
            ax_adj.add_collection(LineCollection(seg, colors=colors, linewidths=0.5))
            ax_adj.autoscale_view()
            pair_handles = [
                Line2D([], [], color=colors[len(pairs) // 2], label=f"{len(pairs)} adjacent pairs")
            ]
        else:
            pair_handles = []
            for k, (a, b) in enumerate(pairs):
                label = f"QUAV {names[a]}–{names[b]}"
                ax_adj.plot(t, dist[:, k], lw=1.2, color=f"C{k % 10}")
                pair_handles.append(Line2D([], [], lw=1.2, color=f"C{k % 10}", label=label))
        _targets(ax_adj, target, t_span)
        _axes_legend(ax_adj, pair_handles + [target_handle])
    else:
        ax_adj.text(
            0.5,
            0.5,
            "no adjacent follower pairs",
            transform=ax_adj.transAxes,
            ha="center",
            va="center",
            color="0.4",
        )
    ax_adj.set_ylabel("adjacent distance [m]")

    agents.lines(ax_lead, t, lead_dist)
    _targets(ax_lead, lead_target, t_span)
    ax_lead.set_ylabel("distance to leader [m]")
    _axes_legend(ax_lead, agents.handles() + [target_handle])
    return fig


# --- formation views ------------------------------------------------------------------------


def _snapshot_index(n_time: int, snapshots: int) -> np.ndarray:
    """``snapshots`` instants evenly spread from first to last (one snapshot: the last)."""
    if n_time == 0 or snapshots <= 0:
        return np.zeros(0, dtype=int)
    if snapshots == 1:
        return np.array([n_time - 1])
    return np.unique(np.linspace(0, n_time - 1, snapshots).round().astype(int))


def formation_data(ds: xr.Dataset, snapshots: int, max_points: int) -> dict:
    """Trajectories (subsampled) and snapshot positions/segments (full resolution)."""
    d = subsample(ds, max_points)
    pos = finite(d["position"].transpose("time", "agent", "axis").values)
    lead = finite(d["leader_position"].transpose("time", "axis").values)
    off = np.asarray(ds["formation_offset"].transpose("agent", "axis").values, dtype=float)
    pairs = adjacent_pairs(off)
    idx = _snapshot_index(ds.sizes.get("time", 0), snapshots)
    snap = ds[["position", "leader_position"]].isel(time=idx)
    snap_pos = finite(snap["position"].transpose("time", "agent", "axis").values)
    snap_lead = finite(snap["leader_position"].transpose("time", "axis").values)
    if pairs:
        i, j = (np.array(p) for p in zip(*pairs, strict=True))
        seg = np.stack([snap_pos[:, i], snap_pos[:, j]], axis=2)  # (S, P, 2, 3)
    else:
        seg = np.zeros((idx.size, 0, 2, 3))
    return {
        "pos": pos,
        "lead": lead,
        "snap_t": np.asarray(ds["time"].values, float)[idx],
        "snap_pos": snap_pos,
        "snap_lead": snap_lead,
        "seg": seg,
    }


def _formation_handles(agents: Agents, n_snap: int) -> list[Line2D]:
    handles = agents.handles() + [_leader_handle()]
    if n_snap:
        handles.append(
            Line2D(
                [],
                [],
                color=POLYGON_COLOR,
                marker="o",
                ms=4,
                lw=1.0,
                label="formation (snapshots)",
            )
        )
    return handles


LABEL_MIN_DISTANCE = 0.09
"""Snapshot labels closer than this fraction of the plotted extent are merged into one."""


def snapshot_labels(points: np.ndarray, times: np.ndarray,
                    extent: np.ndarray | None) -> list[tuple[int, str]]:
    """Labels ``"t = 0, 100 s"`` of the snapshot points (S, k), merged where they would overlap.

    Points closer than :data:`LABEL_MIN_DISTANCE` of ``extent`` ((k, 2) axis limits) share one
    label at the first of them; non-finite points get none.
    """
    if extent is None:
        return []
    scale = np.maximum(extent[: points.shape[1], 1] - extent[: points.shape[1], 0], 1e-12)
    groups: list[list[int]] = []
    for s, p in enumerate(points):
        if not np.isfinite(p).all():
            continue
        for g in groups:
            if np.linalg.norm((p - points[g[0]]) / scale) < LABEL_MIN_DISTANCE:
                g.append(s)
                break
        else:
            groups.append([s])
    return [(g[0], "t = " + ", ".join(f"{times[s]:.3g}" for s in g) + " s") for g in groups]


def limits_3d(*arrays: np.ndarray) -> np.ndarray | None:
    """(3, 2) min/max per axis over point arrays ``(..., 3)``, with a 5 % margin."""
    pts = np.concatenate([a.reshape(-1, 3) for a in arrays])
    pts = pts[np.isfinite(pts).all(axis=1)]
    if pts.size == 0:
        return None
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    pad = np.maximum(0.05 * (hi - lo), 0.5)
    return np.column_stack([lo - pad, hi + pad])


def fig_formation_3d(
    ds: xr.Dataset,
    snapshots: int = 4,
    *,
    title: str | None = None,
    max_points: int = MAX_POINTS,
) -> Figure:
    """3-D trajectories of the followers and the leader with formation snapshots (paper fig 7a).

    At ``snapshots`` instants evenly spread over the run (first and last included) the
    followers are marked and adjacent pairs (:func:`quadswarm.graph.adjacent_pairs`) are joined,
    which draws the formation polygon; the leader is marked with a star.

    Parameters
    ----------
    ds : xarray.Dataset
        Run dataset.
    snapshots : int
        Number of snapshot instants (0: none).
    title, max_points
        As in :func:`fig_positions`.

    Returns
    -------
    matplotlib.figure.Figure
        One 3-D axes.
    """
    agents = Agents(ds)
    f = formation_data(ds, snapshots, max_points)
    fig = new_figure((8.5, 6.5), _title(ds, "Formation trajectories (3-D)", title))
    ax = fig.add_subplot(projection="3d")
    pos, lead = f["pos"], f["lead"]
    if agents.many:
        ax.add_collection3d(
            Line3DCollection(np.swapaxes(pos, 0, 1), colors=agents.colors, linewidths=agents.lw)
        )
    else:
        for k in range(agents.n):
            ax.plot(pos[:, k, 0], pos[:, k, 1], pos[:, k, 2], color=agents.colors[k], lw=agents.lw)
    ax.plot(lead[:, 0], lead[:, 1], lead[:, 2], **LEADER_STYLE)
    for s in range(f["snap_t"].size):
        if f["seg"].shape[1]:
            ax.add_collection3d(
                Line3DCollection(f["seg"][s], colors=POLYGON_COLOR, linewidths=1.0)
            )
        p = f["snap_pos"][s]
        ax.scatter(
            p[:, 0], p[:, 1], p[:, 2], c=agents.colors, s=6 if agents.many else 18, depthshade=False
        )
        lx, ly, lz = f["snap_lead"][s]
        ax.scatter([lx], [ly], [lz], c="k", marker="*", s=50, depthshade=False)
    lim = limits_3d(pos, lead[:, None, :], f["snap_pos"])
    # snapshot times in a column at the top left, each joined to its leader star: in a 3-D
    # view labels beside the stars overlap wherever the path runs towards the viewer
    proj = ax.get_proj()
    for k, (s, text) in enumerate(snapshot_labels(f["snap_lead"], f["snap_t"], lim)):
        x2, y2, _ = proj3d.proj_transform(*f["snap_lead"][s], proj)
        ax.annotate(text, xy=(x2, y2), xycoords="data", xytext=(0.01, 0.98 - 0.045 * k),
                    textcoords="axes fraction", va="top", fontsize="x-small",
                    arrowprops={"arrowstyle": "-", "color": "0.55", "lw": 0.6})
    if lim is not None:
        ax.set_xlim(*lim[0])
        ax.set_ylim(*lim[1])
        ax.set_zlim(*lim[2])
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    # constrained layout does not reserve room for a 3-D axes' outside legend: use the figure's
    fig.legend(
        handles=_formation_handles(agents, f["snap_t"].size),
        loc="outside right upper",
        fontsize="small",
    )
    return fig


def fig_formation_top(
    ds: xr.Dataset,
    snapshots: int = 4,
    *,
    title: str | None = None,
    max_points: int = MAX_POINTS,
) -> Figure:
    """Top (x-y) view of the trajectories with formation snapshots (paper fig 7b).

    Same content and parameters as :func:`fig_formation_3d`, drawn with equal axis scales;
    returns one axes.
    """
    agents = Agents(ds)
    f = formation_data(ds, snapshots, max_points)
    fig = new_figure((8.5, 6.5), _title(ds, "Formation trajectories (top view)", title))
    ax = fig.add_subplot()
    pos, lead = f["pos"], f["lead"]
    if agents.many:
        seg = np.swapaxes(pos[:, :, :2], 0, 1)
        ax.add_collection(LineCollection(seg, colors=agents.colors, linewidths=agents.lw))
    else:
        for k in range(agents.n):
            ax.plot(pos[:, k, 0], pos[:, k, 1], color=agents.colors[k], lw=agents.lw)
    ax.plot(lead[:, 0], lead[:, 1], **LEADER_STYLE)
    for s in range(f["snap_t"].size):
        if f["seg"].shape[1]:
            ax.add_collection(
                LineCollection(f["seg"][s][..., :2], colors=POLYGON_COLOR, linewidths=1.0)
            )
        p = f["snap_pos"][s]
        ax.scatter(p[:, 0], p[:, 1], c=agents.colors, s=6 if agents.many else 18, zorder=3)
        lx, ly = f["snap_lead"][s][:2]
        ax.scatter([lx], [ly], c="k", marker="*", s=50, zorder=3)
    lim = limits_3d(pos, lead[:, None, :], f["snap_pos"])
    for s, text in snapshot_labels(f["snap_lead"][:, :2], f["snap_t"], lim):
        ax.annotate(text, tuple(f["snap_lead"][s][:2]), xytext=(4, 4),
                    textcoords="offset points", fontsize="x-small")
    ax.autoscale_view()
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, linewidth=0.4, alpha=0.5)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    _axes_legend(ax, _formation_handles(agents, f["snap_t"].size))
    return fig


# --- the whole set --------------------------------------------------------------------------


PNG_COLORS = 256
"""Palette size of the written PNG files (quantized: a third of the size, no visible loss)."""


def save_png(fig: Figure, target: str | os.PathLike[str], dpi: int = 120) -> Path:
    """Write ``fig`` as a palette PNG (:data:`PNG_COLORS` colours, optimized) atomically."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    buf.seek(0)
    with Image.open(buf) as im:
        small = im.convert("RGB").quantize(colors=PNG_COLORS, method=Image.Quantize.MEDIANCUT,
                                           dither=Image.Dither.NONE)
    target = Path(target)
    with atomic_path(target) as tmp:
        small.save(tmp, format="PNG", optimize=True)
    return target


def _has_wind(ds: xr.Dataset) -> bool:
    return "wind" in ds and bool(np.any(np.nan_to_num(ds["wind"].values) != 0))


def plot_run(
    ds: xr.Dataset,
    out_dir: str | os.PathLike[str],
    *,
    zoom: tuple[float, float] | None = None,
    dpi: int = 120,
    figures: Sequence[str] | None = None,
) -> list[Path]:
    """Write the figure set of a run as PNG files in ``out_dir`` (created if missing).

    Files: ``positions.png``, ``velocities.png``, ``attitudes.png``, ``controls.png``,
    ``formation_3d.png``, ``formation_top.png``, ``formation_errors.png``, ``distances.png``,
    and ``wind.png`` only when ``ds.wind`` is not all zero. Each file is written by
    :func:`save_png` (palette PNG, atomic), so no half-written PNG is ever left. A figure
    that cannot be drawn (a bug, or data no axis can show) is a warning naming it, and the
    others are written: the run's data beside them are not lost for a figure. A file system
    that refuses is still an error (``OSError``).

    Parameters
    ----------
    ds : xarray.Dataset
        Run dataset.
    out_dir : path
        Output folder.
    zoom : (t0, t1), optional
        Inset window [s] of the formation-error figure.
    dpi : int
        Resolution of the PNG files.
    figures : sequence of str, optional
        Only these of the files above (names without ``.png``); default all.

    Returns
    -------
    list of pathlib.Path
        The files written, in the order above (those drawn).
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    makers: dict[str, Callable[[], Figure]] = {
        "positions": lambda: fig_positions(ds),
        "velocities": lambda: fig_velocities(ds),
        "attitudes": lambda: fig_attitudes(ds),
        "controls": lambda: fig_controls(ds),
        "formation_3d": lambda: fig_formation_3d(ds),
        "formation_top": lambda: fig_formation_top(ds),
        "formation_errors": lambda: fig_formation_errors(ds, zoom),
        "distances": lambda: fig_distances(ds),
    }
    if _has_wind(ds):
        makers["wind"] = lambda: fig_wind(ds)
    unknown = set(figures or ()) - set(makers) - {"wind"}
    if unknown:
        raise ValueError(f"unknown figures {sorted(unknown)}; known: {sorted(makers)}")
    names = [n for n in makers if figures is None or n in figures]
    drawn = [drawn_or_warn(n, lambda n=n: save_png(makers[n](), out / f"{n}.png", dpi))
             for n in names]
    return [p for p in drawn if p is not None]


def drawn_or_warn(what: str, draw: Callable[[], Any]) -> Any:
    """``draw()``, or None with a warning ("figure not drawn: WHAT (the error)") where it
    fails, but for a file system that refuses (an ``OSError``, raised): a figure that cannot
    be drawn (a bug, or data no axis can show) costs that figure, not the data and the other
    figures written beside it."""
    try:
        return draw()
    except OSError:
        raise
    except Exception as exc:  # one figure: the rest goes on
        warnings.warn(f"figure not drawn: {what} ({type(exc).__name__}: {exc})",
                      RuntimeWarning, stacklevel=3)
        return None
