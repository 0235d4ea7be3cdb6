"""Controller comparisons on one scenario, and the reproduction of the paper's section VI.

:func:`compare` flies several controllers on the *identical* scenario, the fair protocol of the
paper's comparison: the same seed, plant, parameter uncertainty, disturbance realization,
sampling and duration (each run is :func:`quadswarm.run` of the same :class:`Scenario`, only
the controller name differs). It writes::

    out_dir/
      <controller>/                   one folder per run (quadswarm.write_run + its figures)
      settling_time.{csv,md,tex}      paper Tables 2 / 4
      rmse.{csv,md,tex}               paper Tables 3 / 5, whole run
      rmse_after_transient.{csv,md,tex}
      compare_formation.png           3-D and top view per controller (figs 7-9, 18-20)
      compare_errors.png              formation errors with zoomed inset (figs 10a-12a, 21a-23a)
      compare_distances.png           adjacent / leader distances (figs 10b-12b, 21b-23b)
      compare_overlay.png             all controllers on one axis: |e_i| and e_z per agent
      animation.gif                   (``animation=True``) formation flight of the first run
      comparison.json                 statuses, timings, files, provenance

:func:`reproduce` runs the paper's scenarios (and the actuator-limited variant of scenario 1)
with every controller of the study and writes all of it plus a self-contained ``report.html``
(:mod:`quadswarm.report`).

A run that diverges is part of the result, not an error: its folder is written, its table rows
say "diverged at t = … s" and the figures show its truncated history.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr
from matplotlib.axes import Axes
from matplotlib.collections import LineCollection
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from mpl_toolkits.mplot3d.art3d import Line3DCollection

from .api import RunResult, run, write_run
from .config import Scenario, load_scenario
from .graph import adjacent_pairs
from .plotting import (
    _LEADER_STYLE,
    _POLYGON_COLOR,
    LEGEND_MAX_AGENTS,
    MAX_POINTS,
    _Agents,
    _finite,
    _formation_data,
    _limits,
    _new_figure,
    _subsample,
    error_inset,
    plot_run,
)
from .results import atomic_path, package_version, write_json
from .tables import Table, status_text, tables_for, write_table

__all__ = [
    "DEFAULT_SCENARIOS",
    "PAPER_ZOOM",
    "PROPOSED",
    "STUDY_CONTROLLERS",
    "ComparisonResult",
    "compare",
    "default_controllers",
    "fig_compare_distances",
    "fig_compare_errors",
    "fig_compare_formation",
    "fig_compare_overlay",
    "reproduce",
    "resolve_controllers",
]

PROPOSED = "abrinftsmc"
"""The paper's method: the reference of the claims and of "where a baseline wins"."""

STUDY_CONTROLLERS = ("abrinftsmc", "pcfsmc", "drfc", "pid")
"""The controllers of the study, in table order; those not registered are skipped."""

DEFAULT_SCENARIOS = ("paper-s1", "paper-s1-limited", "paper-s2")
"""Paper scenario 1, the same with realistic F450 actuator limits, paper scenario 2."""

PAPER_ZOOM = {"paper-s1": (30.0, 70.0), "paper-s1-limited": (30.0, 70.0),
              "paper-s2": (20.0, 80.0)}
"""The zoomed windows of the paper's formation-error figures (figs 10-12: [30, 70] s,
figs 21-23: [20, 80] s)."""

FIGURE_DPI = 110
"""Resolution of the comparison figures."""

RUN_FIGURE_DPI = 95
"""Resolution of every run's figure set (there are many of them in the report)."""

Progress = bool | Callable[[str], None] | None
"""``None``/``False``: silent; ``True``: a rich progress bar on stderr; a callable: called
with a short description after each completed step."""


def default_controllers() -> tuple[str, ...]:
    """Those of :data:`STUDY_CONTROLLERS` that are registered now."""
    from .controllers import REGISTRY

    return tuple(c for c in STUDY_CONTROLLERS if c in REGISTRY)


def resolve_controllers(controllers: Sequence[str] | str | None) -> tuple[str, ...]:
    """Validated controller names, in order, without duplicates.

    ``None``: :func:`default_controllers`; a string is split at commas. Raises
    :class:`ValueError` (one line, listing the known names) for an unknown name or an empty
    list.
    """
    from .controllers import get_controller

    if controllers is None:
        names = list(default_controllers())
    elif isinstance(controllers, str):
        names = [c.strip() for c in controllers.split(",") if c.strip()]
    else:
        names = [str(c).strip() for c in controllers]
    if not names:
        raise ValueError("no controllers to compare")
    out: list[str] = []
    for name in names:
        get_controller(name)  # ValueError for an unknown name
        if name not in out:
            out.append(name)
    return tuple(out)


@dataclass
class ComparisonResult:
    """All runs of one scenario and what :func:`compare` wrote from them."""

    scenario: Scenario
    out_dir: Path
    runs: dict[str, RunResult]
    """Controller → its run (dataset and metrics in memory), in table order."""
    tables: dict[str, Table]
    """``settling_time``, ``rmse``, ``rmse_after_transient``."""
    zoom: tuple[float, float] | None
    figures: dict[str, Path] = field(default_factory=dict)
    """Comparison figures: ``formation``, ``errors``, ``distances``, ``overlay``."""
    run_figures: dict[str, list[Path]] = field(default_factory=dict)
    """Controller → the PNG files of :func:`quadswarm.plotting.plot_run`."""
    animation: Path | None = None
    files: list[Path] = field(default_factory=list)
    timings_s: dict[str, float] = field(default_factory=dict)
    """Wall-clock seconds: ``simulate``, ``write``, ``plots``, ``tables``, ``animation``,
    ``total``."""

    @property
    def controllers(self) -> list[str]:
        """Controller names in table order."""
        return list(self.runs)

    @property
    def metrics(self) -> dict[str, dict[str, Any]]:
        """Controller → metrics dict."""
        return {name: r.metrics for name, r in self.runs.items()}


# --- progress -------------------------------------------------------------------------------


class _Bar:
    """A rich progress bar on stderr, used as a ``progress`` callable."""

    def __init__(self, total: int, description: str) -> None:
        from rich.console import Console
        from rich.progress import (
            BarColumn,
            MofNCompleteColumn,
            Progress,
            TextColumn,
            TimeElapsedColumn,
        )

        self._progress = Progress(
            TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(),
            TimeElapsedColumn(), console=Console(stderr=True), transient=False,
        )
        self._task = self._progress.add_task(description, total=total)
        self._progress.start()

    def __call__(self, text: str) -> None:
        self._progress.update(self._task, advance=1, description=text)

    def close(self) -> None:
        self._progress.stop()


def _n_steps(n_controllers: int, plots: bool, animation: bool) -> int:
    # per controller: simulate, write; then tables; comparison figures; animation
    return 2 * n_controllers + 1 + int(plots) + int(plots and animation)


# --- compare --------------------------------------------------------------------------------


def compare(
    scenario: Scenario | str | Path,
    controllers: Sequence[str] | str | None,
    out_dir: str | Path,
    *,
    plots: bool = True,
    progress: Progress = None,
    zoom: tuple[float, float] | None = None,
    animation: bool = False,
) -> ComparisonResult:
    """Fly every controller on the identical scenario and write runs, tables and figures.

    Parameters
    ----------
    scenario : Scenario, str or Path
        The scenario object, or a preset name / YAML path (:func:`quadswarm.load_scenario`).
    controllers : sequence of str, str or None
        Controller names (a string is split at commas); ``None``: :func:`default_controllers`.
    out_dir : path
        Output folder (created; existing files of the same names are replaced atomically).
    plots : bool
        Write the per-run figures and the comparison figures.
    progress : bool or callable, optional
        See :data:`Progress`.
    zoom : (t0, t1), optional
        Window [s] of the formation-error insets; default ``(transient_s, duration_s)``
        (none when the run is not longer than the transient).
    animation : bool
        Also write ``animation.gif`` (and ``.mp4`` where ffmpeg exists) of the first run.

    Returns
    -------
    ComparisonResult

    Raises
    ------
    ValueError
        Unknown scenario or controller (:class:`quadswarm.ScenarioError` is a ValueError),
        or a bad ``zoom``.
    """
    t_start = time.perf_counter()
    sc = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
    names = resolve_controllers(controllers)
    zoom = _zoom(sc, zoom)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)

    own_bar = None
    if progress is True:
        own_bar = _Bar(_n_steps(len(names), plots, animation), f"{sc.name}: starting")
        report: Callable[[str], None] = own_bar
    elif callable(progress):
        report = progress
    else:
        def report(_text: str) -> None:
            return None

    timings = dict.fromkeys(("simulate", "write", "plots", "tables", "animation"), 0.0)
    runs: dict[str, RunResult] = {}
    run_figures: dict[str, list[Path]] = {}
    files: list[Path] = []
    try:
        for name in names:
            t0 = time.perf_counter()
            result = run(sc, controller=name)
            timings["simulate"] += time.perf_counter() - t0
            runs[name] = result
            report(f"{sc.name} / {name}: simulated ({result.status})")
            t0 = time.perf_counter()
            files += write_run(result, out / name, plots=False)
            timings["write"] += time.perf_counter() - t0
            if plots:
                t0 = time.perf_counter()
                figs = plot_run(result.dataset, out / name, zoom=_clip(zoom, result.dataset),
                                dpi=RUN_FIGURE_DPI)
                timings["plots"] += time.perf_counter() - t0
                run_figures[name] = figs
                files += figs
            report(f"{sc.name} / {name}: written")

        t0 = time.perf_counter()
        metrics = {name: r.metrics for name, r in runs.items()}
        tables = tables_for(metrics, sc.name)
        for stem, table in tables.items():
            files += write_table(table, out, stem)
        timings["tables"] = time.perf_counter() - t0
        report(f"{sc.name}: tables written")

        figures: dict[str, Path] = {}
        if plots:
            t0 = time.perf_counter()
            datasets = {name: r.dataset for name, r in runs.items()}
            for key, make in (
                ("formation", lambda: fig_compare_formation(datasets, title_prefix=sc.name)),
                ("errors", lambda: fig_compare_errors(datasets, zoom, title_prefix=sc.name)),
                ("distances", lambda: fig_compare_distances(datasets, title_prefix=sc.name)),
                ("overlay", lambda: fig_compare_overlay(datasets, zoom, title_prefix=sc.name)),
            ):
                figures[key] = _save(make(), out / f"compare_{key}.png")
                files.append(figures[key])
            timings["plots"] += time.perf_counter() - t0
            report(f"{sc.name}: comparison figures written")

        anim_path = None
        if plots and animation:
            from .animation import write_animation

            t0 = time.perf_counter()
            first = names[0]
            written = write_animation(runs[first].dataset, out, stem="animation")
            anim_path = written[0]
            files += written
            timings["animation"] = time.perf_counter() - t0
            report(f"{sc.name}: animation of {first} written")
    finally:
        if own_bar is not None:
            own_bar.close()

    timings["total"] = time.perf_counter() - t_start
    result = ComparisonResult(sc, out, runs, tables, zoom, figures, run_figures, anim_path,
                              files, timings)
    files.append(write_json(_summary(result), out / "comparison.json"))
    return result


def _zoom(sc: Scenario, zoom: tuple[float, float] | None) -> tuple[float, float] | None:
    if zoom is not None:
        t0, t1 = (float(v) for v in zoom)
        if not t1 > t0:
            raise ValueError(f"zoom must be (t0, t1) with t1 > t0, got {zoom!r}")
        return (t0, t1)
    t0, t1 = float(sc.metrics.transient_s), float(sc.duration_s)
    return (t0, t1) if t1 > t0 else None


def _clip(zoom: tuple[float, float] | None, ds: xr.Dataset) -> tuple[float, float] | None:
    """``zoom`` as given when the run reaches into it (the figure clips it), else ``None``."""
    if zoom is None or ds.sizes.get("time", 0) < 2:
        return None
    return zoom if float(ds.time[-1]) > zoom[0] else None


def _save(fig: Figure, target: Path, dpi: int = FIGURE_DPI) -> Path:
    with atomic_path(target) as tmp:
        fig.savefig(tmp, format="png", dpi=dpi)
    return target


def _summary(c: ComparisonResult) -> dict[str, Any]:
    return {
        "scenario": c.scenario.name,
        "controllers": c.controllers,
        "seed": c.scenario.seed,
        "duration_s": c.scenario.duration_s,
        "dt_s": c.scenario.dt_s,
        "zoom_s": list(c.zoom) if c.zoom else None,
        "runs": {
            name: {
                "status": r.status,
                "status_text": status_text(r.metrics),
                "message": r.message,
                "wall_time_s": r.wall_time_s,
                "real_time_factor": r.real_time_factor,
            }
            for name, r in c.runs.items()
        },
        "timings_s": c.timings_s,
        "files": [str(p.relative_to(c.out_dir)) if p.is_relative_to(c.out_dir) else str(p)
                  for p in c.files],
        "quadswarm_version": package_version(),
        "created_utc": datetime.now(UTC).isoformat(timespec="seconds"),
    }


# --- comparison figures ---------------------------------------------------------------------


def _label(name: str, ds: xr.Dataset) -> str:
    if ds.attrs.get("status") == "diverged":
        return f"{name} ({status_text(dict(ds.attrs))})"
    return name


def _grid(nrows: int, ncols: int, title: str, cell: tuple[float, float],
          projection_rows: Sequence[int] = ()) -> tuple[Figure, list[list[Axes]]]:
    fig = _new_figure((cell[0] * ncols + 1.2, cell[1] * nrows + 0.8), title)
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
        agents = _Agents(ds)
        f = _formation_data(ds, snapshots, max_points)
        pos, lead = f["pos"], f["lead"]
        ax3, ax2 = axes[0][col], axes[1][col]
        ax3.add_collection3d(Line3DCollection(np.swapaxes(pos, 0, 1), colors=agents.colors,
                                              linewidths=agents.lw))
        ax3.plot(lead[:, 0], lead[:, 1], lead[:, 2], **_LEADER_STYLE)
        ax2.add_collection(LineCollection(np.swapaxes(pos[:, :, :2], 0, 1),
                                          colors=agents.colors, linewidths=agents.lw))
        ax2.plot(lead[:, 0], lead[:, 1], **_LEADER_STYLE)
        for s in range(f["snap_t"].size):
            if f["seg"].shape[1]:
                ax3.add_collection3d(Line3DCollection(f["seg"][s], colors=_POLYGON_COLOR,
                                                      linewidths=0.9))
                ax2.add_collection(LineCollection(f["seg"][s][..., :2], colors=_POLYGON_COLOR,
                                                  linewidths=0.9))
            p = f["snap_pos"][s]
            size = 5 if agents.many else 14
            ax3.scatter(p[:, 0], p[:, 1], p[:, 2], c=agents.colors, s=size, depthshade=False)
            ax2.scatter(p[:, 0], p[:, 1], c=agents.colors, s=size, zorder=3)
            lx, ly, lz = f["snap_lead"][s]
            ax3.scatter([lx], [ly], [lz], c="k", marker="*", s=40, depthshade=False)
            ax2.scatter([lx], [ly], c="k", marker="*", s=40, zorder=3)
        lim = _limits(pos, lead[:, None, :], f["snap_pos"])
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
    handles = _Agents(first).handles() + [Line2D([], [], label="Leader", **_LEADER_STYLE)]
    if snapshots:
        handles.append(Line2D([], [], color=_POLYGON_COLOR, marker="o", ms=4, lw=1.0,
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
        agents = _Agents(ds)
        d = _subsample(ds, max_points)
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
    fig.legend(handles=_Agents(next(iter(datasets.values()))).handles(),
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
        d = _subsample(ds, max_points)
        t = np.asarray(d["time"].values, dtype=float)
        pos = _finite(d["position"].transpose("time", "agent", "axis").values)
        lead = _finite(d["leader_position"].transpose("time", "axis").values)
        off = np.asarray(d["formation_offset"].transpose("agent", "axis").values, dtype=float)
        names = [str(a) for a in d["agent"].values]
        ax_adj, ax_lead = axes[0][col], axes[1][col]
        span = (t[0], t[-1]) if t.size else (0.0, 1.0)
        pairs = adjacent_pairs(off)
        if pairs:
            i, j = (np.array(p) for p in zip(*pairs, strict=True))
            dist = np.linalg.norm(pos[:, i] - pos[:, j], axis=-1)
            target = np.linalg.norm(off[i] - off[j], axis=-1)
            many = len(pairs) > LEGEND_MAX_AGENTS
            seg = np.empty((len(pairs), t.size, 2))
            seg[..., 0] = t
            seg[..., 1] = dist.T
            colors = [f"C{k % 10}" for k in range(len(pairs))]
            ax_adj.add_collection(LineCollection(seg, colors=colors,
                                                 linewidths=0.5 if many else 1.2))
            ax_adj.autoscale_view()
            ax_adj.hlines(np.unique(np.round(target, 9)), *span, colors="k", linestyles="--",
                          linewidths=0.8)
            if col == 0 and not many:
                pair_handles = [Line2D([], [], color=colors[k], lw=1.2,
                                       label=f"QUAV {names[a]}–{names[b]}")
                                for k, (a, b) in enumerate(pairs)]
        else:
            ax_adj.text(0.5, 0.5, "no adjacent follower pairs", transform=ax_adj.transAxes,
                        ha="center", va="center", color="0.4")
        agents = _Agents(d)
        agents.lines(ax_lead, t, np.linalg.norm(pos - lead[:, None, :], axis=-1))
        ax_lead.hlines(np.unique(np.round(np.linalg.norm(off, axis=-1), 9)), *span,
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
    for ax, handles in ((axes[0][-1], pair_handles), (axes[1][-1], _Agents(first).handles())):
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
    fig = _new_figure((12.0, 1.2 + 2.3 * len(rows)), title)
    axes = fig.subplots(len(rows), 2, squeeze=False, sharex="col")
    for k, (name, ds) in enumerate(datasets.items()):
        color = f"C{k % 10}"
        d = _subsample(ds, max_points)
        t = np.asarray(d["time"].values, dtype=float)
        err = _finite(d["formation_error"].transpose("time", "agent", "axis").values)
        norm = np.linalg.norm(err, axis=-1)
        ez = err[:, :, 2]
        if zoom is not None:
            tf = np.asarray(ds["time"].values, dtype=float)
            sel = np.flatnonzero((tf >= zoom[0]) & (tf <= zoom[1]))
            w = _subsample(ds[["formation_error"]].isel(time=sel), max_points)
            tz = np.asarray(w["time"].values, dtype=float)
            ez = _finite(w["formation_error"].sel(axis="z").transpose("time", "agent").values)
        else:
            tz = t
        if many:
            norm = np.nanmax(norm, axis=1, keepdims=True) if norm.size else norm[:, :1]
            ez = (ez[:, [int(np.argmax(np.nanmax(np.abs(ez), axis=0)))]]
                  if ez.size and np.isfinite(ez).any() else ez[:, :1])
        for r in range(len(rows)):
            axes[r, 0].plot(t, np.maximum(norm[:, r], 1e-6), color=color, lw=1.0,
                            label=_label(name, ds))
            if tz.size:
                axes[r, 1].plot(tz, ez[:, r], color=color, lw=1.0)
    for r, row_name in enumerate(rows):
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


# --- reproduce ------------------------------------------------------------------------------


def reproduce(
    out_dir: str | Path = "reproduction",
    *,
    scenarios: Sequence[str | Scenario] = DEFAULT_SCENARIOS,
    controllers: Sequence[str] | str | None = None,
    progress: Progress = True,
    command_line: str | None = None,
    animation: bool = True,
) -> Path:
    """Reproduce section VI: every scenario × controller, figures, tables, animation, report.

    Parameters
    ----------
    out_dir : path
        Output folder: one :func:`compare` folder per scenario and ``report.html``.
    scenarios : sequence
        Preset names (or Scenario objects); default paper scenario 1, the same with
        realistic actuator limits, paper scenario 2. Paper presets get the paper's zoom
        windows (:data:`PAPER_ZOOM`).
    controllers : sequence of str, str or None
        Default :func:`default_controllers` (the study controllers that are registered).
    progress : bool or callable
        Default a rich progress bar on stderr.
    command_line : str, optional
        Recorded in the report's provenance; default ``sys.argv``.
    animation : bool
        Write one animation per scenario (of the first controller).

    Returns
    -------
    pathlib.Path
        The path of ``report.html``.
    """
    from .report import write_report

    t_start = time.perf_counter()
    names = resolve_controllers(controllers)
    loaded = [s if isinstance(s, Scenario) else load_scenario(s) for s in scenarios]
    if not loaded:
        raise ValueError("no scenarios to reproduce")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    total = sum(_n_steps(len(names), True, animation) for _ in loaded) + 1
    bar = _Bar(total, "reproduce: starting") if progress is True else None
    report = bar if bar is not None else (progress if callable(progress) else None)
    try:
        comparisons = []
        for sc in loaded:
            zoom = PAPER_ZOOM.get(sc.name)
            if zoom is not None and not sc.duration_s > zoom[0]:
                zoom = None  # a shortened paper scenario: default window
            comparisons.append(compare(sc, names, out / sc.name, plots=True, progress=report,
                                       zoom=zoom, animation=animation))
        if command_line is None:
            command_line = " ".join(Path(sys.argv[0]).name if i == 0 else a
                                    for i, a in enumerate(sys.argv))
        path = write_report(
            comparisons, out / "report.html", command_line=command_line,
            elapsed_s=time.perf_counter() - t_start,
        )
        if report is not None:
            report("report.html written")
    finally:
        if bar is not None:
            bar.close()
    return path
