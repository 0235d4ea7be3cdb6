"""The Python API in three lines::

    import quadswarm as qs
    result = qs.run("paper-s1", controller="abrinftsmc")
    print(result.metrics["rmse_after_transient_m"]); result.dataset.position.plot.line(x="time")

:func:`run` loads (if needed), builds and simulates a scenario and computes its metrics;
:func:`write_run` stores a result as ``timeseries.nc``, ``metrics.json``, ``scenario.yaml`` and
PNG figures.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import xarray as xr

from .config import Scenario, build_setup, load_scenario
from .metrics import compute_metrics
from .results import write_json, write_netcdf, write_text
from .simulator import simulate

__all__ = ["RunResult", "run", "write_run"]


@dataclass
class RunResult:
    """A finished run: dataset (``docs/timeseries.md``), metrics (``metrics.json`` schema)."""

    scenario: Scenario
    controller: str
    dataset: xr.Dataset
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
    sc = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
    if changes:
        sc = sc.with_changes(**changes)
    setup = build_setup(sc, controller)
    sim = simulate(setup)
    mc = sc.metrics
    metrics = compute_metrics(
        sim.dataset, transient_s=mc.transient_s, wall_time_s=sim.wall_time_s,
        band_fraction=mc.settling_band, abs_floor_m=mc.settling_floor_m,
        reference=mc.settling_reference,
    )
    return RunResult(sc, setup.controller.name, sim.dataset, metrics, sim.status, sim.message,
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
