"""The Python API in three lines::

    import quadswarm as qs
    result = qs.run("paper-s1", controller="abrinftsmc")
    print(result.metrics["rmse_after_transient_m"]); result.dataset.position.plot.line(x="time")

:func:`run` loads (if needed), builds and simulates a scenario and computes its metrics;
:func:`write_run` stores a result as ``timeseries.nc``, ``metrics.json``, ``scenario.yaml`` and
PNG figures.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pandas as pd
import xarray as xr

from .config import Scenario, build_setup, load_scenario
from .metrics import compute_metrics
from .results import write_json, write_netcdf, write_text
from .simulator import SimulationResult, simulate, simulate_batch
from .tidy import run_row

__all__ = ["BatchResult", "RunResult", "run", "run_batch", "write_run"]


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

    @property
    def ok(self) -> bool:
        """True when the run reached its end without diverging."""
        return self.status == "ok"

    @property
    def real_time_factor(self) -> float:
        """Simulated seconds per wall-clock second of the simulation loop."""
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
    """
    sc = _scenario(scenario, changes)
    setup = build_setup(sc, controller)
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


def run_batch(scenario: Scenario | str | Path, seeds: Iterable[int],
              controller: str | None = None, *, chunk_size: int = 64,
              keep_datasets: bool = True, **changes: Any) -> BatchResult:
    """Simulate one scenario for many seeds as compiled batches on all cores.

    Each seed gives its own parametric-uncertainty draws, initial spread and wind (see the
    scenario's randomness contract); run for run the results equal :func:`run` with that
    seed. Runs are processed ``chunk_size`` at a time, so memory stays bounded; with
    ``keep_datasets=False`` only the metrics table is kept, for large Monte Carlo studies
    (``quadswarm sweep`` varies any field, on a Dask cluster).
    """
    sc = _scenario(scenario, changes)
    seeds = [int(s) for s in seeds]
    rows: list[dict[str, Any]] = []
    datasets: list[xr.Dataset] = []
    for start in range(0, len(seeds), chunk_size):
        chunk = [sc.with_changes(seed=s) for s in seeds[start : start + chunk_size]]
        setups = [build_setup(c, controller) for c in chunk]
        for c, setup, sim in zip(chunk, setups, simulate_batch(setups), strict=True):
            r = _finish(c, setup.controller.name, sim)
            rows.append({"seed": c.seed, "controller": r.controller,
                         **run_row(r.metrics, r.status, r.message),
                         "wall_time_s": r.wall_time_s})
            if keep_datasets:
                datasets.append(r.dataset)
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
    sc = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
    return sc.with_changes(**changes) if changes else sc


def _finish(sc: Scenario, controller: str, sim: SimulationResult) -> RunResult:
    mc = sc.metrics
    metrics = compute_metrics(
        sim.dataset, transient_s=mc.transient_s, wall_time_s=sim.wall_time_s,
        band_fraction=mc.settling_band, abs_floor_m=mc.settling_floor_m,
        reference=mc.settling_reference,
    )
    metrics["quadswarm_version"] = sim.dataset.attrs["quadswarm_version"]  # provenance
    return RunResult(sc, controller, sim.dataset, metrics, sim.status, sim.message,
                     sim.wall_time_s)


def write_run(result: RunResult, out_dir: str | Path, plots: bool = True) -> list[Path]:
    """Write a run into ``out_dir`` (created if needed); every file is written atomically."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written = [
        write_netcdf(result.dataset, out / "timeseries.nc"),
        write_json(result.metrics, out / "metrics.json"),
        write_text(result.dataset.attrs["scenario_yaml"], out / "scenario.yaml"),
    ]
    if plots:
        from .plotting import plot_run

        zoom = (result.scenario.metrics.transient_s, float(result.dataset.time[-1]))
        written += plot_run(result.dataset, out, zoom=zoom if zoom[1] > zoom[0] else None)
    return written
