"""Sweep figures: ECDFs of settling time and RMSE per controller, success rate and median RMSE
as heat maps over two grid axes, and the worst run's formation errors.

ECDFs are over the valid runs of each controller; a diverged run (and, for the settling time,
a run that never settled) counts as ``+inf``, so a curve levels off at the fraction of runs
that reached a value. Success means: completed without diverging.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np
import pandas as pd
import xarray as xr
from matplotlib.figure import Figure

from ..plotting import drawn_or_warn, fig_formation_errors, new_figure, save_png
from .spec import Study

__all__ = ["fig_ecdf", "fig_heatmap", "heatmap_axes", "worst_runs", "write_figures"]

DPI = 110
_LABELS = {"settling_time_s": "settling time (worst agent and axis) [s]",
           "rmse_after_transient_m": "RMSE after the transient (worst agent, 3-D) [m]"}


def _valid_runs(study: Study, table: pd.DataFrame) -> list[tuple[str, pd.DataFrame]]:
    """(controller, its rows that are not ``invalid``) for the controllers that have any."""
    out = [(c, table[(table["controller"] == c) & (table["status"] != "invalid")])
           for c in study.controllers]
    return [(c, rows) for c, rows in out if not rows.empty]


def fig_ecdf(study: Study, table: pd.DataFrame, metric: str) -> Figure:
    """Empirical CDF of a per-run metric, one line per controller."""
    title = f"{study.spec.name}: ECDF of the {_LABELS.get(metric, metric).split(' [')[0]}"
    fig = new_figure((7.0, 4.2), title)
    ax = fig.subplots()
    positive = False  # a log axis needs a value > 0 (a sweep shorter than the transient has none)
    for controller, rows in _valid_runs(study, table):
        v = rows[metric].to_numpy(dtype=float).copy()
        v[(rows["status"] == "diverged").to_numpy() | np.isnan(v)] = np.inf
        finite = np.sort(v[np.isfinite(v)])
        y = np.arange(finite.size + 1) / v.size
        lost = 100 * (1 - finite.size / v.size)
        label = f"{controller} ({v.size} runs; {lost:.1f} % diverged or not reached)"
        if finite.size:
            ax.step(np.r_[finite[:1], finite], y, where="post", label=label)
            positive = positive or bool(finite[-1] > 0.0)
        else:
            ax.plot([], [], label=label)
    ax.set_xlabel(_LABELS.get(metric, metric))
    ax.set_ylabel("fraction of runs")
    ax.set_ylim(0, 1.02)
    if metric.startswith("rmse") and positive:
        ax.set_xscale("log")
    ax.grid(True, linewidth=0.4, alpha=0.5)
    ax.legend(fontsize="small", loc="lower right")
    return fig


def heatmap_axes(study: Study) -> tuple[str, str] | None:
    """The two grid axes of the heat maps: the spec's ``heatmap``, else the first two."""
    if study.spec.heatmap is not None:
        return study.spec.heatmap
    paths = [p for p, _ in study.axes]
    return (paths[0], paths[1]) if len(paths) >= 2 else None


def _cell_values(study: Study, table: pd.DataFrame, pair: tuple[str, str]) -> pd.DataFrame:
    cells = study.cells
    out = table[["controller", "cell", "status", "rmse_after_transient_m"]].copy()
    for p in pair:
        out[p] = [_tick(cells[c][p]) for c in out["cell"]]
    return out[out["status"] != "invalid"]


def _tick(value: object) -> str:
    return f"{value:.6g}" if isinstance(value, float) else str(value)


def fig_heatmap(study: Study, table: pd.DataFrame, kind: str) -> Figure:
    """Success rate (``kind="success"``) or median RMSE after the transient of the runs that
    did not diverge (``kind="rmse"``) over two grid axes, one panel per controller; other grid
    axes are pooled."""
    pair = heatmap_axes(study)
    if pair is None:
        raise ValueError("heat maps need two grid axes")
    rows = _cell_values(study, table, pair)
    values = {p: [_tick(v) for v in dict(study.axes)[p]] for p in pair}
    n = len(study.controllers)
    what = "success rate" if kind == "success" else "median RMSE after the transient"
    fig = new_figure((4.2 * n + 1.0, 3.8), f"{study.spec.name}: {what}")
    axes = fig.subplots(1, n, squeeze=False)[0]
    shown = False  # any value to put on a colour scale
    for ax, controller in zip(axes, study.controllers, strict=True):
        grid = np.full((len(values[pair[1]]), len(values[pair[0]])), np.nan)
        mine = rows[rows["controller"] == controller]
        for (a, b), part in mine.groupby(list(pair)):
            i, j = values[pair[1]].index(b), values[pair[0]].index(a)
            if kind == "success":
                grid[i, j] = (part["status"] == "ok").mean()
            else:
                ok = part.loc[part["status"] == "ok", "rmse_after_transient_m"]
                grid[i, j] = ok.median() if len(ok) else np.nan
        shown |= bool(np.isfinite(grid).any())
        image = ax.imshow(grid, origin="lower", aspect="auto",
                          cmap="RdYlGn" if kind == "success" else "viridis_r",
                          vmin=0 if kind == "success" else None,
                          vmax=1 if kind == "success" else None)
        for (i, j), v in np.ndenumerate(grid):
            text = "–" if np.isnan(v) else (f"{100 * v:.0f}%" if kind == "success" else f"{v:.2g}")
            ax.text(j, i, text, ha="center", va="center", fontsize="x-small")
        ax.set_xticks(range(len(values[pair[0]])), values[pair[0]], fontsize="small")
        ax.set_yticks(range(len(values[pair[1]])), values[pair[1]], fontsize="small")
        ax.set_xlabel(pair[0], fontsize="small")
        ax.set_ylabel(pair[1], fontsize="small")
        ax.set_title(controller)
    if shown:  # else every cell says "–", and a scale would show made-up values
        fig.colorbar(image, ax=list(axes), shrink=0.9, label="success rate" if kind == "success"
                     else "median RMSE after transient [m]")
    return fig


def worst_runs(study: Study, table: pd.DataFrame) -> dict[str, int]:
    """Controller → its worst run: the earliest divergence if any diverged, else the largest
    ``worst_by`` metric."""
    out = {}
    for controller, rows in _valid_runs(study, table):
        diverged = rows[rows["status"] == "diverged"]
        if len(diverged):
            out[controller] = int(diverged.sort_values(["diverged_at_s", "run"]).iloc[0]["run"])
        else:
            by = rows[study.spec.worst_by].fillna(np.inf)
            out[controller] = int(rows.loc[by.idxmax(), "run"])
    return out


def write_figures(study: Study, table: pd.DataFrame, out: Path,
                  worst: dict[str, tuple[int, xr.Dataset]]) -> dict[str, Path]:
    """Write every figure into ``out`` (PNG); returns caption → path, of those drawn (one
    that cannot be drawn is a warning: :func:`~quadswarm.plotting.drawn_or_warn`)."""
    out.mkdir(parents=True, exist_ok=True)
    figs: dict[str, Path] = {}

    def add(caption: str, name: str, make: Callable[[], Figure]) -> None:
        path = drawn_or_warn(name, lambda: save_png(make(), out / f"{name}.png", dpi=DPI))
        if path is not None:
            figs[caption] = path

    for metric, name in (("settling_time_s", "ecdf_settling"),
                         ("rmse_after_transient_m", "ecdf_rmse")):
        add(f"ECDF of the {_LABELS[metric]}", name,
            lambda metric=metric: fig_ecdf(study, table, metric))
    if heatmap_axes(study) is not None:
        for kind in ("success", "rmse"):
            what = "Success rate" if kind == "success" else "Median RMSE after the transient"
            add(f"{what} over {' × '.join(heatmap_axes(study))}", f"heatmap_{kind}",
                lambda kind=kind: fig_heatmap(study, table, kind))
    for controller, (run, ds) in worst.items():
        status = table.loc[table["run"] == run, "status"].iloc[0]
        title = f"Worst run of {controller}: run {run} ({status})"
        end, transient = float(ds["time"][-1]), study.base.metrics.transient_s
        zoom = (transient, end) if end > transient else None  # the inset: after the transient
        add(title, f"worst_{controller}_formation_errors",
            lambda ds=ds, zoom=zoom, title=title: fig_formation_errors(ds, zoom, title=title))
    return figs
