"""The Python API in three lines::

    import quadswarm as qs
    result = qs.run("paper-s1", controller="abrinftsmc")
    print(result.metrics["rmse_after_transient_m"]); result.dataset.position.plot.line(x="time")

:func:`run` loads (if needed), builds and simulates a scenario and computes its metrics;
:func:`write_run` stores a result as ``timeseries.nc``, ``metrics.json``, ``scenario.yaml`` and
PNG figures.

Errors are the documented types of :mod:`quadswarm.errors` (``docs/errors.md``): bad input
:class:`~quadswarm.errors.InputError` (a ``ValueError``; scenario errors are
:class:`~quadswarm.config.ScenarioError`), a scenario too large for the memory
:class:`~quadswarm.errors.ResourceError`, a refusing file system
:class:`~quadswarm.errors.StorageError` (an ``OSError``). A diverged run is not an error: its
result has status ``diverged``. An interrupted run (Ctrl-C while the compiled loop runs) has
status ``interrupted`` and keeps the history computed so far; inside
:func:`stop_after_interrupt` (the command line uses it) a later :func:`run` then raises
:class:`~quadswarm.errors.Interrupted` instead of starting, so a loop over runs (``compare``)
stops too.
"""

from __future__ import annotations

import contextlib
import math
import os
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pandas as pd
import xarray as xr

from .config import Scenario, ScenarioError, build_setup, load_scenario
from .controllers import get_controller
from .errors import InputError, Interrupted, whole_number
from .metrics import compute_metrics
from .resources import check_resources
from .results import mark_incomplete, staged_directory, write_json, write_netcdf, write_text
from .simulator import SimulationResult, simulate, simulate_batch
from .tidy import run_row

__all__ = ["BatchResult", "RunResult", "run", "run_batch", "run_metrics", "stop_after_interrupt",
           "write_run"]


@dataclass
class RunResult:
    """A finished run: dataset (``docs/timeseries.md``), metrics (``metrics.json`` schema)."""

    scenario: Scenario
    controller: str
    dataset: xr.Dataset | None
    metrics: dict[str, Any]
    status: str
    message: str
    wall_time_s: float
    simulated_s: float = math.nan
    """Simulated time the loop advanced [s]: the whole duration, or up to the divergence or
    the interrupt (NaN: not known; :attr:`real_time_factor` then takes the last record's)."""

    @property
    def ok(self) -> bool:
        """True when the run reached its end without diverging."""
        return self.status == "ok"

    @property
    def real_time_factor(self) -> float:
        """Simulated seconds per wall-clock second of the simulation loop (a run that diverged
        after 6 ms with its history kept up to t = 0 flew 6 ms, not none)."""
        simulated = self.simulated_s
        if math.isnan(simulated):
            simulated = float(self.dataset.time[-1]) if self.dataset.sizes["time"] else 0.0
        return simulated / self.wall_time_s if self.wall_time_s > 0 else float("inf")


def run(scenario: Scenario | str | Path, controller: str | None = None,
        **changes: Any) -> RunResult:
    """Simulate a scenario (object, preset name or YAML path) and compute its metrics.

    Parameters
    ----------
    scenario : Scenario, str or Path
        The scenario, or a preset name / file path for :func:`quadswarm.config.load_scenario`.
    controller : str, optional
        Controller name; default the scenario's.
    **changes
        Top-level scenario fields to replace, e.g. ``duration_s=10, seed=3``.

    Raises
    ------
    ScenarioError, ResourceError
        Bad scenario, unknown controller (``""`` included), a run too large for the memory.
    Interrupted
        Inside :func:`stop_after_interrupt`, after a run was interrupted.
    """
    _refuse_after_interrupt()
    sc = _scenario(scenario, changes)
    setup = build_setup(sc, _controller(sc, controller))
    return _finish(sc, setup.controller.name, simulate(setup))


@dataclass
class BatchResult:
    """Runs of one scenario over many seeds.

    Attributes
    ----------
    dataset : xarray.Dataset or None
        The runs' time series (``docs/timeseries.md``) stacked along a ``run`` dimension with
        coordinates ``run`` (0, 1, … in the order of the seeds) and ``seed``, and the per-run
        variables ``status`` and ``message``; a diverged run's samples after its end are NaN.
        ``None`` with ``keep_datasets=False``.
    metrics : pandas.DataFrame
        One row per run, indexed by ``run``: ``seed``, ``controller``, ``status``,
        ``message``, ``diverged_at_s``, ``diverged_agent``, the per-run summaries and every
        scalar metric (columns of :func:`quadswarm.tidy.run_row`), and ``wall_time_s``.
    """

    dataset: xr.Dataset | None
    metrics: pd.DataFrame

    @property
    def ok(self) -> pd.Series:
        """True for the runs that reached their end without diverging."""
        return self.metrics["status"] == "ok"


_interrupted: list[list[str]] = []  # one list per open stop_after_interrupt block


@contextlib.contextmanager
def stop_after_interrupt() -> Iterator[list[str]]:
    """Within the block, once a run was interrupted, later runs raise
    :class:`~quadswarm.errors.Interrupted` instead of starting.

    Yields the list of the block's interrupted runs (``"scenario / controller: message"``),
    filled as they happen.
    """
    _interrupted.append([])
    try:
        yield _interrupted[-1]
    finally:
        _interrupted.pop()


def _refuse_after_interrupt() -> None:
    if _interrupted and _interrupted[-1]:
        raise Interrupted(f"interrupted ({_interrupted[-1][-1]})")


def _controller(sc: Scenario, controller: str | None) -> str:
    """The controller's name: the given one (validated, ``""`` refused) or the scenario's."""
    name = sc.controller if controller is None else controller
    try:
        get_controller(name)
    except ValueError as exc:
        raise ScenarioError(str(exc)) from None
    return name


def _seeds(seeds: Iterable[int]) -> list[int]:
    """The seeds as ints: an iterable of whole numbers (a float such as 1.5 is refused, not
    truncated; their range is the scenario's ``seed`` field's)."""
    if isinstance(seeds, str | bytes) or not isinstance(seeds, Iterable):
        raise InputError(f"seeds must be an iterable of whole numbers, got {seeds!r}")
    out = [whole_number(s, "each seed", 0) for s in seeds]
    if not out:
        raise InputError("seeds is empty: give at least one seed")
    return out


def run_batch(scenario: Scenario | str | Path, seeds: Iterable[int],
              controller: str | None = None, *, chunk_size: int = 64,
              keep_datasets: bool = True, threads: int | None = None,
              **changes: Any) -> BatchResult:
    """Simulate one scenario for many seeds as compiled batches on ``threads`` threads
    (default: the cores this process may use).

    Each seed gives its own parametric-uncertainty draws, initial spread and wind (see the
    scenario's randomness contract); run for run the results equal :func:`run` with that
    seed. Runs are processed ``chunk_size`` at a time, so memory stays bounded; with
    ``keep_datasets=False`` only the metrics table is kept, for large Monte Carlo studies
    (``quadswarm sweep`` varies any field, on a Dask cluster). An interrupt (Ctrl-C) ends the
    batch: the runs of the chunk it stopped have status ``interrupted`` and keep what they
    computed, later seeds are not run.
    """
    _refuse_after_interrupt()
    sc = _scenario(scenario, changes)
    controller = _controller(sc, controller)
    seeds = _seeds(seeds)
    if not isinstance(keep_datasets, bool):  # "no" would count as true
        raise InputError(f"keep_datasets must be True or False, got {keep_datasets!r}")
    chunk_size = whole_number(chunk_size, "chunk_size")
    if threads is not None:
        threads = whole_number(threads, "threads")
    check_resources(sc, controller, runs=min(chunk_size, len(seeds)) or 1)
    rows: list[dict[str, Any]] = []
    datasets: list[xr.Dataset] = []
    for start in range(0, len(seeds), chunk_size):
        chunk = [sc.with_changes(seed=s) for s in seeds[start : start + chunk_size]]
        setups = [build_setup(c, controller) for c in chunk]
        for c, setup, sim in zip(chunk, setups, simulate_batch(setups, threads=threads),
                                  strict=True):
            r = _finish(c, setup.controller.name, sim)
            rows.append({"seed": c.seed, "controller": r.controller,
                         **run_row(r.metrics, r.status, r.message),
                         "wall_time_s": r.wall_time_s})
            if keep_datasets:
                datasets.append(r.dataset)
        if any(r["status"] == "interrupted" for r in rows[start:]):  # Ctrl-C: no further
            break  # chunk starts (any run of the chunk may be the one that saw it)
    table = pd.DataFrame(rows, index=pd.RangeIndex(len(rows), name="run"))
    return BatchResult(_stack(datasets, table) if keep_datasets and rows else None, table)


def _stack(datasets: list[xr.Dataset], table: pd.DataFrame) -> xr.Dataset:
    """Datasets along a new ``run`` dimension: every time series, and whatever else differs
    between runs; what all runs share is kept once, and so are the attributes they share."""
    first = datasets[0]
    stacked = [name for name, var in first.data_vars.items() if "time" in var.dims
               or any(not var.equals(d[name]) for d in datasets[1:])]
    ds = xr.concat(datasets, dim=pd.Index(table.index, name="run"), data_vars=stacked,
                   coords="minimal", compat="equals", join="outer",
                   combine_attrs="drop_conflicts")
    ds.attrs = {k: v for k, v in ds.attrs.items() if k not in ("seed", "status", "message")}
    return ds.assign_coords(seed=("run", table["seed"].to_numpy())).assign(
        status=("run", table["status"].to_numpy(dtype=str)),
        message=("run", table["message"].to_numpy(dtype=str)))


def _scenario(scenario: Scenario | str | Path, changes: dict[str, Any]) -> Scenario:
    if not isinstance(scenario, Scenario | str | Path) or not str(scenario).strip():
        raise ScenarioError(f"scenario must be a Scenario, a preset name or a YAML path, got "
                            f"{scenario!r}")
    sc = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
    return sc.with_changes(**changes) if changes else sc


def run_metrics(sc: Scenario, sim: SimulationResult) -> dict[str, Any]:
    """The metrics of a simulated run with its scenario's settings (``metrics`` section) and
    its provenance (``quadswarm_version``); ``ValueError`` when none can be computed (no
    recorded sample)."""
    mc = sc.metrics
    metrics = compute_metrics(
        sim.dataset, transient_s=mc.transient_s, wall_time_s=sim.wall_time_s,
        band_fraction=mc.settling_band, abs_floor_m=mc.settling_floor_m,
        reference=mc.settling_reference,
    )
    metrics["quadswarm_version"] = sim.dataset.attrs["quadswarm_version"]
    return metrics


def _finish(sc: Scenario, controller: str, sim: SimulationResult) -> RunResult:
    metrics = run_metrics(sc, sim)
    if sim.status == "interrupted" and _interrupted:
        _interrupted[-1].append(f"{sc.name} / {controller}: {sim.message}")
    return RunResult(sc, controller, sim.dataset, metrics, sim.status, sim.message,
                     sim.wall_time_s, min(sim.steps * sc.dt_s, sc.duration_s))


def write_run(result: RunResult, out_dir: str | Path, plots: bool = True, *,
              force: bool = False) -> list[Path]:
    """Write a run as the directory ``out_dir``, whole or not at all.

    The files are written into a temporary sibling that replaces ``out_dir`` at the end
    (:func:`quadswarm.results.staged_directory`). An interrupted run (status
    ``interrupted``) is written without figures and marked incomplete (an ``INCOMPLETE``
    file beside its data).

    Parameters
    ----------
    result : RunResult
        The run.
    out_dir : path
        The directory; it must be absent or empty unless ``force``.
    plots : bool
        Also draw the PNG figures.
    force : bool
        Replace an existing ``out_dir`` as a whole (none of its old files stays); only a
        directory that quadswarm wrote (:data:`quadswarm.results.MARKER`) is replaced.

    Returns
    -------
    list of pathlib.Path
        The files written, as paths inside ``out_dir``.

    Raises
    ------
    InputError
        ``out_dir`` is a file, or a non-empty directory without ``force`` or not written by
        quadswarm.
    StorageError
        The file system refuses (read-only, full, not a directory, permission).
    """
    if not isinstance(result, RunResult):
        raise InputError(f"result must be a RunResult (of quadswarm.run), got "
                         f"{type(result).__name__}")
    if not isinstance(out_dir, str | os.PathLike) or not str(out_dir).strip():
        raise InputError(f"out_dir must be a path, got {out_dir!r}")
    if "scenario_yaml" not in result.dataset.attrs or result.dataset.sizes.get("time", 0) < 1:
        raise InputError("result.dataset lacks what a run writes (its scenario_yaml attribute "
                         "or any time sample); write the result quadswarm.run returned")
    out = Path(out_dir)
    with staged_directory(out, force=force) as stage:
        written = [
            write_netcdf(result.dataset, stage / "timeseries.nc"),
            write_json(result.metrics, stage / "metrics.json"),
            write_text(result.dataset.attrs["scenario_yaml"], stage / "scenario.yaml"),
        ]
        if result.status == "interrupted":
            written.append(mark_incomplete(stage, result.message))
        elif plots:
            from .plotting import plot_run

            zoom = (result.scenario.metrics.transient_s, float(result.dataset.time[-1]))
            written += plot_run(result.dataset, stage, zoom=zoom if zoom[1] > zoom[0] else None)
    return [out / p.relative_to(stage) for p in written]
