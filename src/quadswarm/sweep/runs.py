"""The runs of a study: each one defined by (study, run index) alone, computed in batches.

Randomness: run ``r`` (controller ``c``, cell ``g``, sample ``s``) has one
``numpy.random.Generator``, seeded with ``SeedSequence(spec.seed, spawn_key=(s,))`` when the
spec is ``paired`` (every controller and grid cell sees the same draws for sample ``s``: common
random numbers) or ``spawn_key=(r,)`` otherwise. It draws, in this order, the run's scenario
seed (an integer in ``[0, 2**63)``, so it fits a NetCDF int64 attribute) and then each ``vary``
entry in spec order. Nothing depends on chunking, worker count or order of execution.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Iterator, Sequence
from typing import Any

import numpy as np
import xarray as xr

from ..api import run_metrics
from ..config import Scenario, ScenarioError, build_setup
from ..dotted import apply_changes, get_path, set_path
from ..simulator import SimulationResult, SimulationSetup, simulate_batch
from ..tidy import run_row
from .spec import Distribution, Study, SweepError

__all__ = ["RunPlan", "check_study", "compute_runs", "plan_run"]

SEED_BOUND = 2**63


@dataclasses.dataclass
class RunPlan:
    """One run: its place in the study, its seed, the values it sets and its scenario (or
    why it has none)."""

    run: int
    sample: int
    cell: int
    controller: str
    seed: int
    values: dict[str, Any]
    scenario: Scenario | None
    error: str = ""

    def columns(self) -> dict[str, Any]:
        """The identifying columns of its table row."""
        out = {"run": self.run, "sample": self.sample, "seed": self.seed,
               "controller": self.controller, "cell": self.cell}
        for path, value in self.values.items():
            out |= value_columns(path, value)
        return out


def generator(study: Study, run: int) -> np.random.Generator:
    """The run's one random generator (see the module docstring)."""
    _, _, sample = study.locate(run)
    key = sample if study.spec.paired else run
    return np.random.default_rng(np.random.SeedSequence(study.spec.seed, spawn_key=(key,)))


def plan_run(study: Study, run: int, n_agents: dict[int, int] | None = None) -> RunPlan:
    """The run's seed, draws and scenario; a value the scenario refuses gives a plan with
    ``error`` set (the run becomes an ``invalid`` row, the sweep goes on).

    ``n_agents`` caches the number of followers per grid cell (for ``per_agent`` draws).
    """
    controller, cell, sample = study.locate(run)
    rng = generator(study, run)
    seed = int(rng.integers(SEED_BOUND))
    grid = study.cells[cell]
    values = dict(grid)
    changes = dict(grid)
    try:
        data = apply_changes(study.base.model_dump(), grid)
        n = _agents(study, cell, changes, n_agents)
        for path, dist in study.spec.vary.items():
            drawn = dist.draw(rng, n)
            values[path] = drawn
            changes[path] = _applied(dist, drawn, data, path)
            set_path(data, path, changes[path])
        sc = study.base.with_changes(changes, seed=seed)  # strict, as a scenario file
    except ValueError as exc:  # ScenarioError included
        return RunPlan(run, sample, cell, controller, seed, values, None, _one_line(exc))
    return RunPlan(run, sample, cell, controller, seed, values, sc)


def _agents(study: Study, cell: int, grid: dict[str, Any], cache: dict[int, int] | None) -> int:
    if cache is not None and cell in cache:
        return cache[cell]
    if not any(d.per_agent for d in study.spec.vary.values()):
        return 0
    n = build_setup(study.base.with_changes(grid)).formation.n_agents
    if cache is not None:
        cache[cell] = n
    return n


def _applied(dist: Distribution, drawn: Any, data: dict[str, Any], path: str) -> Any:
    """The field's new value: the draw itself, or the base value shifted, scaled or rotated."""
    if dist.apply == "set":
        return drawn
    base = get_path(data, path)
    if base is None:
        raise ValueError(f"{path}: apply {dist.apply} needs a value in the base scenario")
    b, d = np.asarray(base, dtype=float), np.asarray(drawn, dtype=float)
    if dist.apply == "add":
        return _broadcast(b, b + d, path)
    if dist.apply == "scale":
        return _broadcast(b, b * d, path)
    if b.ndim == 0 or b.shape[-1] < 2:
        raise ValueError(f"{path}: rotate_z_deg needs vectors (x, y, ...)")
    c, s = np.cos(np.radians(d)), np.sin(np.radians(d))
    out = b.copy()
    out[..., 0] = c * b[..., 0] - s * b[..., 1]
    out[..., 1] = s * b[..., 0] + c * b[..., 1]
    return out.tolist()


def _broadcast(base: np.ndarray, value: np.ndarray, path: str) -> list | float:
    if value.shape != base.shape:
        raise ValueError(f"{path}: a draw of shape {value.shape[len(base.shape):] or ()} does "
                         f"not fit the base value of shape {base.shape}")
    return value.tolist()


def value_columns(path: str, value: Any) -> dict[str, Any]:
    """Table columns of a varied value: ``path`` for a scalar, ``path[i]``/``path[i,j]`` for
    the entries of a list; other values (strings, mappings) as they are."""
    if isinstance(value, list):
        arr = np.asarray(value, dtype=object)
        if arr.dtype == object and all(isinstance(v, int | float) for v in arr.flat):
            return {f"{path}[{','.join(map(str, i))}]": float(arr[i])
                    for i in np.ndindex(arr.shape)}
        return {path: str(value)}
    if isinstance(value, bool | str) or value is None:
        return {path: value}
    if isinstance(value, int | float):
        return {path: float(value)}
    return {path: str(value)}


def _one_line(exc: Exception) -> str:
    return " ".join(str(exc).split())


# --- computing -----------------------------------------------------------------------------


def compute_runs(study: Study, runs: Sequence[int], keep_datasets: bool = False,
                 threads: int | None = None,
                 ) -> tuple[list[dict[str, Any]], dict[int, xr.Dataset], float]:
    """Simulate ``runs`` of ``study``: one call of the batched compiled core per group of runs
    of one structure (controller, formation, timing, ...), on ``threads`` threads (default:
    the cores this process may use).

    Returns
    -------
    rows : list of dict
        One table row per run, in the order of ``runs``.
    datasets : dict
        Run index → dataset, only with ``keep_datasets``.
    wall_s : float
        Wall-clock time of the whole call [s].
    """
    t0 = time.perf_counter()
    cache: dict[int, int] = {}
    plans = [plan_run(study, r, cache) for r in runs]
    rows: dict[int, dict[str, Any]] = {}
    groups: dict[Any, list[tuple[RunPlan, SimulationSetup]]] = {}
    for p in plans:
        try:
            setup = build_setup(p.scenario, p.controller) if p.scenario else None
        except ScenarioError as exc:
            p.error, setup = str(exc), None
        if setup is None:
            rows[p.run] = p.columns() | run_row(None, "invalid", p.error)
        else:
            groups.setdefault(structure(setup), []).append((p, setup))
    datasets: dict[int, xr.Dataset] = {}
    for group in groups.values():
        for (p, _), sim in zip(group, _simulate([s for _, s in group], threads), strict=True):
            rows[p.run] = p.columns() | run_row(_metrics(p.scenario, sim), sim.status,
                                                sim.message)
            if keep_datasets:
                datasets[p.run] = sim.dataset
    return [rows[r] for r in runs], datasets, time.perf_counter() - t0


def _simulate(setups: list[SimulationSetup], threads: int | None) -> list[SimulationResult]:
    """One batched call; runs the core refuses to batch together go one by one (the grouping
    key is what :func:`quadswarm.simulator.stack` checks, so this is only a safety net)."""
    try:
        return simulate_batch(setups, threads=threads)
    except ValueError:
        if len(setups) == 1:
            raise
        return [r for s in setups for r in simulate_batch([s], threads=threads)]


def _metrics(sc: Scenario, sim: SimulationResult) -> dict[str, Any] | None:
    try:
        return run_metrics(sc, sim)
    except ValueError:  # e.g. no recorded sample
        return None


def structure(setup: SimulationSetup) -> tuple:
    """A key equal for setups that one batched call can run together: the controller
    implementation, the timing, the type of every bundle (the state layout is one) and the
    shape and dtype of every input array (their values may differ from run to run)."""
    return (setup.controller.tag, setup.inputs.timing, setup.x0.shape,
            tuple(_layout(setup.inputs)))


def _layout(bundle: tuple) -> Iterator[tuple]:
    for name, value in zip(bundle._fields, bundle, strict=True):
        if name == "timing":
            continue
        if isinstance(value, tuple):
            yield (type(value),)  # a type the loop compiles for (e.g. the state layout)
            yield from _layout(value)
        else:
            array = np.asarray(value)
            yield array.shape, array.dtype


def first_flights(study: Study) -> list[tuple[Scenario, str]]:
    """(scenario, controller) of the first run of each controller (grid cell 0), for
    :func:`quadswarm.warmup.compile_loops`; a run whose plan fails is left out."""
    flights = []
    for c, controller in enumerate(study.controllers):
        plan = plan_run(study, c * study.n_cells * study.spec.runs)
        if plan.scenario is not None:
            flights.append((plan.scenario, controller))
    return flights


def check_study(study: Study) -> None:
    """Plan and build the first run of every controller and grid cell, so that a value the
    scenario refuses is one :class:`SweepError` line before any run starts."""
    for c, controller in enumerate(study.controllers):
        for cell in range(study.n_cells):
            run = (c * study.n_cells + cell) * study.spec.runs
            plan = plan_run(study, run)
            where = f"{study.source}: run {run} ({controller}, grid cell {cell})"
            if plan.error:
                raise SweepError(f"{where}: {plan.error}")
            try:
                build_setup(plan.scenario, controller)
            except ScenarioError as exc:
                raise SweepError(f"{where}: {exc}") from None
