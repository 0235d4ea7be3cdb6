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

import xarray as xr

from .config import Scenario, build_setup, load_scenario
from .metrics import compute_metrics
from .results import write_json, write_netcdf, write_text
from .simulator import SimulationResult, simulate, simulate_batch

__all__ = ["RunResult", "run", "run_batch", "write_run"]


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


def run_batch(scenario: Scenario | str | Path, seeds: Iterable[int],
              controller: str | None = None, *, chunk_size: int = 64,
              keep_datasets: bool = True, **changes: Any) -> list[RunResult]:
    """Simulate one scenario for many seeds as compiled batches on all cores.

    Each seed gives its own parametric-uncertainty draws, initial spread and wind (see the
    scenario's randomness contract); run for run the results equal :func:`run` with that
    seed. Runs are processed ``chunk_size`` at a time, so memory stays bounded; with
    ``keep_datasets=False`` only the metrics are kept (``dataset`` is ``None``), for large
    Monte Carlo studies.
    """
    sc = _scenario(scenario, changes)
    seeds = list(seeds)
    out: list[RunResult] = []
    for start in range(0, len(seeds), chunk_size):
        chunk = [sc.with_changes(seed=s) for s in seeds[start : start + chunk_size]]
        setups = [build_setup(c, controller) for c in chunk]
        for c, setup, sim in zip(chunk, setups, simulate_batch(setups), strict=True):
            result = _finish(c, setup.controller.name, sim)
            if not keep_datasets:
                result.dataset = None
            out.append(result)
    return out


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
