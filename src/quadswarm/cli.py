"""Command-line interface: ``quadswarm scenarios``, ``controllers``, ``run``, ``compare``,
``reproduce``, ``sweep``.

Bad input (unknown scenario or controller, malformed YAML, an invalid value, an existing
output directory without ``--force``) gives one line on stderr and exit status 2. A run that
diverges still writes its results, says so on stderr and exits with status 1. In ``compare``
and ``reproduce`` a diverged run is one of the results (its table rows say so): each is noted
on stderr and the exit status stays 0.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Annotated

import typer

from .config import ScenarioError, list_presets

app = typer.Typer(
    add_completion=False, no_args_is_help=True, pretty_exceptions_enable=False,
    help="Simulate and control quadcopter formations (Ccari et al. 2024 and beyond).",
)


class UsageError(Exception):
    """Bad input from the user: reported as one line."""


def _fail(message: str, code: int = 2) -> None:
    typer.echo(f"quadswarm: error: {message}", err=True)
    raise typer.Exit(code)


def _factor(x: float) -> str:
    """A real-time factor for people: 368x, 1.26x."""
    return f"{x:,.0f}x" if x >= 100 else f"{x:.3g}x"


def _prepare_out(out: Path, force: bool) -> None:
    if out.exists() and not out.is_dir():
        raise UsageError(f"output path {out} exists and is not a directory")
    if out.exists() and any(out.iterdir()) and not force:
        raise UsageError(f"output directory {out} already exists and is not empty "
                         "(use --force to overwrite its files)")


@app.command()
def scenarios() -> None:
    """List the preset scenarios, one line each."""
    presets = list_presets()
    width = max(map(len, presets))
    for name, description in presets.items():
        typer.echo(f"{name:<{width}}  {description}")


@app.command()
def controllers() -> None:
    """List the registered controllers, one line each."""
    from .controllers import REGISTRY

    width = max(map(len, REGISTRY))
    for name, spec in REGISTRY.items():
        typer.echo(f"{name:<{width}}  {spec.summary}")


@app.command("run")
def run_command(
    scenario: Annotated[str, typer.Argument(help="preset name or path to a scenario YAML")],
    controller: Annotated[str | None, typer.Option(help="controller name")] = None,
    out: Annotated[Path | None, typer.Option(help="output directory")] = None,
    duration: Annotated[float | None, typer.Option(help="override duration [s]")] = None,
    seed: Annotated[int | None, typer.Option(help="override the random seed")] = None,
    force: Annotated[bool, typer.Option(help="overwrite files in an existing --out")] = False,
    plots: Annotated[bool, typer.Option(help="write PNG figures")] = True,
) -> None:
    """Fly SCENARIO and write timeseries.nc, metrics.json, scenario.yaml and figures."""
    from .api import run, write_run
    from .config import load_scenario

    try:
        sc = load_scenario(scenario)
        changes = {k: v for k, v in (("duration_s", duration), ("seed", seed)) if v is not None}
        if changes:
            sc = sc.with_changes(**changes)
        name = controller or sc.controller
        out_dir = out or Path("runs") / f"{sc.name}-{name}"
        _prepare_out(out_dir, force)
        result = run(sc, controller=name)
    except (ScenarioError, UsageError, ValueError) as exc:
        _fail(str(exc))
    write_run(result, out_dir, plots=plots)
    typer.echo(
        f"{sc.name} / {result.controller}: {result.status} ({result.message}); simulation "
        f"wall time {result.wall_time_s:.3f} s, {_factor(result.real_time_factor)} real time; "
        f"results in {out_dir}"
    )
    if not result.ok:
        typer.echo(f"quadswarm: run diverged: {result.message}", err=True)
        raise typer.Exit(1)


@app.command("compare")
def compare_command(
    scenario: Annotated[str, typer.Argument(help="preset name or path to a scenario YAML")],
    controllers: Annotated[str | None, typer.Option(
        help="comma-separated controller names; default the study controllers that are "
             "registered (abrinftsmc, pcfsmc, drfc, pid)")] = None,
    out: Annotated[Path | None, typer.Option(
        help="output directory; default comparisons/<scenario>")] = None,
    force: Annotated[bool, typer.Option(help="overwrite files in an existing --out")] = False,
    plots: Annotated[bool, typer.Option(help="write PNG figures")] = True,
) -> None:
    """Fly SCENARIO with every controller (the same seed, plant and disturbances) and write
    the runs, the settling-time and RMSE tables (CSV, Markdown, LaTeX) and the comparison
    figures."""
    from .config import load_scenario
    from .study import compare, resolve_controllers

    try:
        sc = load_scenario(scenario)
        names = resolve_controllers(controllers)
        out_dir = out or Path("comparisons") / sc.name
        _prepare_out(out_dir, force)
        result = compare(sc, names, out_dir, plots=plots, progress=True)
    except (ScenarioError, UsageError, ValueError) as exc:
        _fail(str(exc))
    for name, r in result.runs.items():
        typer.echo(f"{sc.name} / {name}: {r.status} ({r.message}); simulation wall time "
                   f"{r.wall_time_s:.3f} s; results in {out_dir / name}")
    typer.echo(f"tables: {', '.join(f'{k}.{{csv,md,tex}}' for k in result.tables)} in {out_dir}")
    if result.figures:
        typer.echo(f"comparison figures: {', '.join(p.name for p in result.figures.values())}"
                   f" in {out_dir}")
    _note_diverged(result)


@app.command("reproduce")
def reproduce_command(
    out: Annotated[Path, typer.Option(help="output directory")] = Path("reproduction"),
    force: Annotated[bool, typer.Option(help="overwrite files in an existing --out")] = False,
) -> None:
    """Reproduce the paper's section VI: paper-s1, paper-s1-limited and paper-s2 with every
    study controller; all figures, tables, an animation and a self-contained report.html."""
    from .study import DEFAULT_SCENARIOS, reproduce

    try:
        _prepare_out(out, force)
        report = reproduce(out, scenarios=DEFAULT_SCENARIOS, progress=True,
                           command_line="quadswarm " + " ".join(sys.argv[1:]))
    except (ScenarioError, UsageError, ValueError) as exc:
        _fail(str(exc))
    for name in DEFAULT_SCENARIOS:
        typer.echo(f"{name}: runs, tables and figures in {out / name}")
    typer.echo(f"report: {report}")
    for name in DEFAULT_SCENARIOS:
        summary = json.loads((out / name / "comparison.json").read_text())
        for ctrl, r in summary["runs"].items():
            if r["status"] != "ok":
                typer.echo(f"quadswarm: note: {name} / {ctrl}: {r['message']}", err=True)


@app.command("sweep")
def sweep_command(
    spec: Annotated[str, typer.Argument(help="shipped study name or path to a sweep spec YAML")],
    out: Annotated[Path | None, typer.Option(
        help="output directory; default sweeps/<study name>")] = None,
    runs: Annotated[int | None, typer.Option(
        help="runs per controller and grid cell (overrides the spec)")] = None,
    workers: Annotated[int | None, typer.Option(
        help="worker processes of the embedded Dask LocalCluster; default one per core")] = None,
    scheduler: Annotated[str | None, typer.Option(
        help="address of an existing Dask scheduler (tcp://host:port) to run on")] = None,
    chunk_size: Annotated[int | None, typer.Option(
        help="runs per chunk (one batched call each; overrides the spec)")] = None,
    resume: Annotated[bool, typer.Option(
        help="continue the sweep in --out: compute only its missing chunks")] = False,
) -> None:
    """Run a robustness sweep (docs/sweeps.md) on Dask and write its Parquet table, summary,
    figures and sweep.html; --resume continues an interrupted one."""
    from .sweep.command import main

    raise typer.Exit(main(spec, out, runs=runs, workers=workers, scheduler=scheduler,
                          chunk_size=chunk_size, resume=resume))


def _note_diverged(result) -> None:
    for name, r in result.runs.items():
        if not r.ok:
            typer.echo(f"quadswarm: note: {result.scenario.name} / {name}: {r.message}", err=True)


def main() -> None:  # pragma: no cover - console entry point
    """Console entry point."""
    app()


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
