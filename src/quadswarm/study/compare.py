"""Controller comparisons on one scenario.

:func:`compare` flies several controllers on the *identical* scenario, the fair protocol of the
paper's comparison: the same seed, plant, parameter uncertainty, disturbance realization,
sampling and duration (each run is :func:`quadswarm.run` of the same :class:`Scenario`, only
the controller name differs). It writes::

    out_dir/
      <controller>/                   one folder per run (quadswarm.write_run + its histories)
      tables.{csv,parquet}            every table value, tidy: one row per controller, agent,
                                      axis and metric, numeric, with a ``settled`` flag
      settling_time.{csv,md,tex}      paper Tables 2 / 4
      rmse.{csv,md,tex}               paper Tables 3 / 5, whole run
      rmse_after_transient.{csv,md,tex}
      compare_formation.png           3-D and top view per controller (figs 7-9, 18-20)
      compare_errors.png              formation errors with zoomed inset (figs 10a-12a, 21a-23a)
      compare_distances.png           adjacent / leader distances (figs 10b-12b, 21b-23b)
      compare_overlay.png             all controllers on one axis: |e_i| and e_z per agent
      animation.gif                   (``animation=True``) every controller side by side, 3-D
      comparison.json                 statuses, timings, files, provenance

A run that diverges is part of the result, not an error: its folder is written, its table rows
say "diverged at t = … s" and the figures show its truncated history.
"""

from __future__ import annotations

import multiprocessing
import os
import signal
import threading
import time
import warnings
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import xarray as xr

from ..api import RunResult, run, write_run
from ..config import Scenario, load_scenario
from ..errors import Interrupted, deferred_signals, last_signal, stderr_console
from ..plotting import drawn_or_warn, plot_run, save_png
from ..results import package_version, write_json
from ..warmup import compile_loops
from .claims import STUDY_CONTROLLERS
from .figures import (
    fig_compare_distances,
    fig_compare_errors,
    fig_compare_formation,
    fig_compare_overlay,
)
from .tables import Table, status_text, tables_for, tidy_frame, write_table, write_tidy

__all__ = [
    "ComparisonResult",
    "Progress",
    "compare",
    "default_controllers",
    "draw_figures",
    "figure_jobs",
    "finish",
    "fly",
    "resolve_controllers",
]

FIGURE_DPI = 90
"""Resolution of the comparison figures."""

RUN_FIGURE_DPI = 72
"""Resolution of every run's figure set (there are many of them in the report)."""

Progress = bool | Callable[[str], None] | None
"""``None``/``False``: silent; ``True``: a rich progress bar on stderr; a callable: called
with a short description after each completed step."""


def default_controllers() -> tuple[str, ...]:
    """Those of :data:`STUDY_CONTROLLERS` that are registered now."""
    from ..controllers import REGISTRY

    return tuple(c for c in STUDY_CONTROLLERS if c in REGISTRY)


def resolve_controllers(controllers: Sequence[str] | str | None) -> tuple[str, ...]:
    """Validated controller names, in order, without duplicates.

    ``None``: :func:`default_controllers`; a string is split at commas. A controller from a
    file (``path.py:NAME``) is loaded and named by its own name. Raises :class:`ValueError`
    (one line, listing the known names) for an unknown name or an empty list, and for two
    controllers of one name (two files): the runs are named by it, and only one would fly.
    """
    from ..controllers import get_controller

    if controllers is None:
        names = list(default_controllers())
    elif isinstance(controllers, str):
        names = [c.strip() for c in controllers.split(",") if c.strip()]
    else:
        names = [str(c).strip() for c in controllers]
    if not names:
        raise ValueError("no controllers to compare")
    out: dict[str, str] = {}  # name -> where it comes from ("" built in)
    for name in names:
        spec = get_controller(name)  # ValueError for an unknown name; a file: its name
        if out.setdefault(spec.name, spec.source) != spec.source:  # flown by name: only one
            raise ValueError(f"{name}: its controller is named {spec.name!r}, like that of "
                             f"{out[spec.name] or 'the package'}; give one of them another name")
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
        from rich.progress import (
            BarColumn,
            MofNCompleteColumn,
            Progress,
            TextColumn,
            TimeElapsedColumn,
        )

        self._progress = Progress(
            TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(),
            TimeElapsedColumn(), console=stderr_console(), transient=False,
        )
        self._task = self._progress.add_task(description, total=total)
        self._progress.start()

    def __call__(self, text: str) -> None:
        self._progress.update(self._task, advance=1, description=text)

    def close(self) -> None:
        self._progress.stop()


def _n_steps(n_controllers: int, plots: bool, animation: bool) -> int:
    # per controller: simulate, write; then tables; figures; animation
    return 2 * n_controllers + 1 + int(plots) + int(plots and animation)


def _reporter(progress: Progress, total: int, description: str):
    """(callable, bar to close or None) for a ``progress`` argument."""
    if progress is True:
        bar = _Bar(total, description)
        return bar, bar
    if callable(progress):
        return progress, None
    return (lambda _text: None), None


# --- figures in worker processes --------------------------------------------------------------

RUN_FIGURES = ("positions", "velocities", "attitudes", "controls")
"""The figures of every run in a comparison (the formation, error and distance views of each
run are the columns of the comparison figures); ``wind`` is drawn for the first run only (every
run flies the same wind realization)."""


def _load(path: Path) -> xr.Dataset:
    with xr.open_dataset(path) as ds:
        return ds.load()


def _draw_run(nc: Path, out: Path, zoom, figures: Sequence[str]) -> list[Path]:
    return plot_run(_load(nc), out, zoom=zoom, dpi=RUN_FIGURE_DPI, figures=figures)


def _draw_comparison(key: str, ncs: Mapping[str, Path], target: Path, zoom,
                     title: str) -> Path:
    datasets = {name: _load(nc) for name, nc in ncs.items()}
    make = {
        "formation": lambda: fig_compare_formation(datasets, title_prefix=title),
        "errors": lambda: fig_compare_errors(datasets, zoom, title_prefix=title),
        "distances": lambda: fig_compare_distances(datasets, title_prefix=title),
        "overlay": lambda: fig_compare_overlay(datasets, zoom, title_prefix=title),
    }[key]
    return drawn_or_warn(f"compare_{key}", lambda: save_png(make(), target, FIGURE_DPI))


def _draw_animation(ncs: Mapping[str, Path], out: Path) -> list[Path]:
    from .animation import write_animation

    return drawn_or_warn("the animation", lambda: write_animation(
        {name: _load(nc) for name, nc in ncs.items()}, out)) or []


def figure_jobs(c: ComparisonResult, animation: bool) -> list[tuple[str, Callable, tuple]]:
    """The figure drawings of a comparison as ``(key, top-level function, arguments)``: each
    one reads the runs' ``timeseries.nc`` and writes its files, so it can run in any process.
    Keys: ``run:<controller>``, ``figure:<kind>``, ``animation``."""
    ncs = {name: c.out_dir / name / "timeseries.nc" for name in c.runs}
    jobs: list[tuple[str, Callable, tuple]] = []
    for k, name in enumerate(c.runs):
        figs = RUN_FIGURES + (("wind",) if k == 0 else ())
        jobs.append((f"run:{name}", _draw_run,
                     (ncs[name], c.out_dir / name, _clip(c.zoom, c.runs[name].dataset), figs)))
    for key in ("formation", "errors", "distances", "overlay"):
        jobs.append((f"figure:{key}", _draw_comparison,
                     (key, ncs, c.out_dir / f"compare_{key}.png", c.zoom, c.scenario.name)))
    if animation:
        jobs.append(("animation", _draw_animation, (ncs, c.out_dir)))
    return jobs


def draw_figures(comparisons: Sequence[ComparisonResult], *, animation: bool,
                 jobs: int | None = None, report: Callable[[str], None] | None = None) -> None:
    """Draw every figure of ``comparisons`` in ``jobs`` worker processes (default: one per
    CPU; ``1``: in this process) and record the files in each result."""
    tasks = [(c, *job) for c in comparisons for job in figure_jobs(c, animation)]
    n = jobs or os.cpu_count() or 1
    t0 = time.perf_counter()
    calls = [(fn, args) for _, _, fn, args in tasks]
    done = [_call(call) for call in calls] if n == 1 else _map_in_processes(
        _call, calls, min(n, len(tasks)))
    elapsed = time.perf_counter() - t0
    for message, category in dict.fromkeys(w for _, caught in done for w in caught):
        warnings.warn(message, category, stacklevel=2)  # the workers' own, here, once each
    for (c, key, _, _), (out, _) in zip(tasks, done, strict=True):
        kind, _, name = key.partition(":")
        if kind == "run":
            c.run_figures[name] = list(out)
            c.files += out
        elif kind == "figure":
            if out is not None:
                c.figures[name] = out
                c.files.append(out)
        elif out:
            c.animation = out[0]
            c.files += out
    for c in comparisons:
        c.timings_s["plots"] = elapsed / len(comparisons)
        if report is not None:
            report(f"{c.scenario.name}: figures written")
            if animation:
                report(f"{c.scenario.name}: animation written")


def _map_in_processes(fn: Callable, items: Sequence[Any], processes: int) -> list[Any]:
    """``[fn(x) for x in items]`` in ``processes`` worker processes (spawned: no fork of a
    threaded parent).

    The workers ignore SIGINT and SIGTERM from their start (they inherit SIG_IGN): the
    terminal's Ctrl-C reaches the whole process group, and workers that died of it mid-import
    printed tracebacks, broke the pool (another traceback, from its management thread) or left
    it waiting for ever. This process takes the signal and, on any exception, kills them.
    """
    pool = ProcessPoolExecutor(max_workers=processes,
                               mp_context=multiprocessing.get_context("spawn"))
    try:
        with deferred_signals():  # not lost meanwhile: taken when the block ends
            main = threading.current_thread() is threading.main_thread()
            ignored = {s: signal.signal(s, signal.SIG_IGN) for s in (signal.SIGINT,
                                                                       signal.SIGTERM) if main}
            try:
                futures = [pool.submit(fn, x) for x in items]  # the workers start here
            finally:
                for s, handler in ignored.items():
                    signal.signal(s, handler)
        return [f.result() for f in futures]
    except BaseException:
        for process in list(getattr(pool, "_processes", {}).values()):  # no public way
            process.kill()
        raise
    finally:
        pool.shutdown(wait=True)  # prompt once they are gone: the pool is then broken


def _call(job: tuple[Callable, tuple]) -> tuple[Any, list[tuple[str, type[Warning]]]]:
    """Run a drawing job; (its output, the warnings it gave as (message, category)), so that
    a worker process's warnings reach the parent, and the command line's one-line report."""
    fn, args = job
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        out = fn(*args)
    return out, [(str(w.message), w.category) for w in caught]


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
    jobs: int | None = None,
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
        Window [s] of the formation-error insets; default ``(transient_s, duration_s)`` as in
        ``quadswarm run`` (none when the run is not longer than the transient).
    animation : bool
        Also write ``animation.gif`` (and ``.mp4`` where ffmpeg exists): every controller side
        by side in 3-D.
    jobs : int, optional
        Worker processes compiling the controllers' loops that the compile cache lacks
        (:func:`quadswarm.warmup.compile_loops`) and drawing the figures (default one per CPU;
        1: everything in this process).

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
    report, bar = _reporter(progress, _n_steps(len(names), plots, animation),
                            f"{sc.name}: starting")
    try:
        compile_loops([(sc, name) for name in names], jobs=jobs)
        result = fly(sc, names, out_dir, zoom=zoom, report=report)
        if plots:
            draw_figures([result], animation=animation, jobs=jobs, report=report)
    finally:
        if bar is not None:
            bar.close()
    return finish(result, t_start)


def finish(c: ComparisonResult, t_start: float) -> ComparisonResult:
    """Record the total wall time since ``t_start`` and write ``comparison.json``."""
    c.timings_s["total"] = time.perf_counter() - t_start
    c.files.append(write_json(_summary(c), c.out_dir / "comparison.json"))
    return c


def fly(sc: Scenario, names: Sequence[str], out_dir: str | Path, *,
        zoom: tuple[float, float] | None = None,
        report: Callable[[str], None] = lambda _text: None) -> ComparisonResult:
    """The first half of :func:`compare`: simulate, write the runs and the tables (no figures,
    no ``comparison.json``)."""
    zoom = _zoom(sc, zoom)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    timings = dict.fromkeys(("simulate", "write", "plots", "tables"), 0.0)
    runs: dict[str, RunResult] = {}
    files: list[Path] = []
    for name in names:
        t0 = time.perf_counter()
        result = run(sc, controller=name)
        timings["simulate"] += time.perf_counter() - t0
        runs[name] = result
        report(f"{sc.name} / {name}: simulated ({result.status})")
        t0 = time.perf_counter()
        files += write_run(result, out / name, plots=False, force=True)
        timings["write"] += time.perf_counter() - t0
        report(f"{sc.name} / {name}: written")
        if result.status == "interrupted":  # its history is written; no tables, no figures
            raise Interrupted(f"{sc.name} / {name}: {result.message}", last_signal())
    t0 = time.perf_counter()
    tables = tables_for({name: r.metrics for name, r in runs.items()}, sc.name)
    for stem, table in tables.items():
        files += write_table(table, out, stem)
    files += write_tidy(tidy_frame(tables, sc.name), out)
    timings["tables"] = time.perf_counter() - t0
    report(f"{sc.name}: tables written")
    return ComparisonResult(sc, out, runs, tables, zoom, files=files, timings_s=timings)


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
