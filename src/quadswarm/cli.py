"""Command-line interface: ``quadswarm scenarios``, ``controllers``, ``run``, ``compare``,
``reproduce``, ``sweep`` (also as ``python -m quadswarm``).

Everything that goes wrong is one line on stderr, ``quadswarm: error: ...`` (or
``quadswarm: interrupted: ...``), with the exit status of its kind (:mod:`quadswarm.errors`,
``docs/errors.md``): 2 for bad input (a usage error of the command line included) and for a
scenario too large for the memory, 74 when the file system refuses, 130 for Ctrl-C and 143
for SIGTERM, 70 for an internal error (a bug; ``QUADSWARM_DEBUG=1`` shows its traceback), 141
(128 + SIGPIPE, as the shell reports ``yes | head``) and nothing on stderr when the reader of
standard output has gone (``quadswarm scenarios | head -1``). A run
that diverges still writes its results, says so on stderr and exits with 1; in ``compare`` and
``reproduce`` a diverged run is one of the results (its table rows say so): each is noted on
stderr and the exit status stays 0.

Output directories are written whole or clearly not (:func:`quadswarm.results.staged_directory`):
into a temporary sibling that replaces ``--out`` at the end; ``--force`` replaces an existing
directory that quadswarm wrote (it holds a ``.quadswarm`` file) as a whole, never another. An
interrupted command leaves ``--out`` as it was, or (when something was computed) a directory
marked incomplete by an ``INCOMPLETE`` file; an interrupted ``run`` writes the history computed
so far with status ``interrupted``.
"""

from __future__ import annotations

import contextlib
import functools
import json
import logging
import os
import select
import signal
import sys
import warnings
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Annotated, Any

import typer

from .errors import (
    INTERNAL_STATUS,
    InputError,
    Interrupted,
    QuadswarmError,
    debug,
    install_signal_handlers,
    last_signal,
    storage_error,
)

app = typer.Typer(
    add_completion=False, no_args_is_help=True, pretty_exceptions_enable=False,
    rich_markup_mode=None,  # plain help: "[s]" stays visible, paragraphs wrap cleanly
    context_settings={"help_option_names": ["-h", "--help"], "max_content_width": 100},
)

_CLICK_ERROR = next(c for c in typer.BadParameter.__mro__ if c.__name__ == "ClickException")

BROKEN_PIPE_STATUS = 128 + signal.SIGPIPE
"""Exit status when the reader of standard output has gone (``| head``): 141, the shell's."""


def _stdout_gone(exc: BaseException) -> bool:
    """True when ``exc`` is a broken pipe and the reader of standard output has gone (the
    write end of a pipe without reader polls as an error; a broken socket elsewhere, as a
    Dask connection, leaves standard output as it was)."""
    if not isinstance(exc, BrokenPipeError):
        return False
    try:
        poller = select.poll()
        poller.register(sys.stdout.fileno(), select.POLLOUT)
        return any(events & (select.POLLERR | select.POLLHUP) for _, events in poller.poll(0))
    except (AttributeError, OSError, ValueError):  # no stdout, or no poll (Windows)
        return False


def _silence_stdout() -> None:
    """Point standard output at the null device, so that the interpreter's last flush of what
    could not be written prints nothing (Python's documented recipe for SIGPIPE)."""
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, sys.stdout.fileno())
    os.close(devnull)


def _notices_to_stderr() -> None:
    """The package's notices (a first compilation, an unusable cache) as lines on stderr."""
    logger = logging.getLogger("quadswarm")
    if not any(getattr(h, "quadswarm_cli", False) for h in logger.handlers):
        handler = logging.StreamHandler(sys.stderr)
        handler.setFormatter(logging.Formatter("%(message)s"))
        handler.quadswarm_cli = True
        logger.addHandler(handler)
        logger.setLevel(logging.INFO)
        logger.propagate = False


# --- one line for everything that goes wrong ------------------------------------------------


def describe(exc: BaseException) -> tuple[str, int]:
    """(one-line message, exit status) of an exception, as the command line reports it."""
    if isinstance(exc, Interrupted):
        message, status = str(exc), exc.exit_status
    elif isinstance(exc, KeyboardInterrupt):
        message, status = "interrupted", 128 + last_signal()
    elif isinstance(exc, QuadswarmError):
        message, status = str(exc), exc.exit_status
    elif isinstance(exc, ValueError):
        message, status = str(exc), 2
    elif isinstance(exc, OSError):
        error = storage_error(exc)
        message, status = str(error), error.exit_status
    elif isinstance(exc, MemoryError):
        message, status = ("out of memory: make the run smaller (raise record_period_s, "
                           "shorten duration_s, fewer agents) or set QUADSWARM_MEMORY_LIMIT "
                           "lower so that it is refused before it starts"), 2
    else:
        message = (f"internal error: {type(exc).__name__}: {exc} (a bug; please report it "
                   "with the command; QUADSWARM_DEBUG=1 shows the traceback)")
        status = INTERNAL_STATUS
    return " ".join(message.split()) or type(exc).__name__, status


def _guarded(command: Callable[..., Any]) -> Callable[..., Any]:
    """Run a command; report whatever it raises as one line with its exit status."""

    @functools.wraps(command)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        try:
            return command(*args, **kwargs)
        except (typer.Exit, typer.Abort, SystemExit):
            raise
        except BaseException as exc:
            if _stdout_gone(exc):  # "| head": the reader has what it wanted
                _silence_stdout()
                raise typer.Exit(BROKEN_PIPE_STATUS) from None
            if debug():
                raise
            message, status = describe(exc)
            kind = "interrupted" if isinstance(exc, KeyboardInterrupt) else "error"
            typer.echo(f"quadswarm: {kind}: {message}", err=True)
            raise typer.Exit(status) from None

    return wrapper


def _show_warning(message: Warning | str, category: type[Warning], *_args: Any,
                  **_kwargs: Any) -> None:
    from .errors import ScenarioWarning

    kind = "" if issubclass(category, ScenarioWarning) else f"{category.__name__}: "
    typer.echo(f"quadswarm: warning: {kind}{' '.join(str(message).split())}", err=True)


@contextlib.contextmanager
def _staged(out_dir: Path, force: bool) -> Iterator[Path]:
    """The staged ``--out`` of a command (see the module docstring); an interrupted run
    ends the command with :class:`Interrupted` once what it computed is in place."""
    from .api import stop_after_interrupt
    from .results import is_incomplete, mark_incomplete, staged_directory

    try:
        with stop_after_interrupt() as stopped, staged_directory(out_dir, force=force) as stage:
            yield stage
            if stopped:
                mark_incomplete(stage, stopped[-1])
    except KeyboardInterrupt as exc:
        signum = getattr(exc, "signum", last_signal())
        kept = ("what was computed is there, marked incomplete" if is_incomplete(out_dir)
                else "left as it was")
        raise Interrupted(f"{str(exc) or 'interrupted'}; {out_dir}: {kept}", signum) from None
    if stopped:
        raise Interrupted(f"{stopped[-1]}; what was computed is in {out_dir} (marked "
                          "incomplete)", last_signal())


def _factor(x: float) -> str:
    """A real-time factor for people: 368x, 1.26x."""
    return f"{x:,.0f}x" if x >= 100 else f"{x:.3g}x"


def _version(value: bool) -> None:
    if value:
        from .results import package_version

        typer.echo(f"quadswarm {package_version()}")
        raise typer.Exit()


# --- commands -------------------------------------------------------------------------------


@app.callback()
def _root(
    version: Annotated[bool, typer.Option(
        "--version", help="Print the version and exit.", is_eager=True,
        callback=_version)] = False,
) -> None:
    """Simulate and control quadcopter formations (Ccari et al. 2024 and beyond).

    Each command has its own help: quadswarm COMMAND -h. Bad input gives one line on stderr
    and exit status 2 (docs/errors.md lists every case).
    """
    _notices_to_stderr()


@app.command(short_help="List the preset scenarios.")
@_guarded
def scenarios() -> None:
    """List the preset scenarios, one line each."""
    from .config import list_presets

    presets = list_presets()
    width = max(map(len, presets))
    for name, description in presets.items():
        typer.echo(f"{name:<{width}}  {description}")


@app.command(short_help="List the registered controllers.")
@_guarded
def controllers() -> None:
    """List the registered controllers, one line each."""
    from .controllers import REGISTRY

    width = max(map(len, REGISTRY))
    for name, spec in REGISTRY.items():
        typer.echo(f"{name:<{width}}  {spec.summary}")


ScenarioArg = Annotated[str, typer.Argument(
    help="Preset name (quadswarm scenarios) or path to a scenario YAML file.",
    metavar="SCENARIO", show_default=False)]
ForceOpt = Annotated[bool, typer.Option(
    "--force", help="Replace an existing, non-empty --out as a whole (only one that quadswarm "
                    "wrote: it holds a .quadswarm file).")]
PlotsOpt = Annotated[bool, typer.Option(help="Write the PNG figures.")]
DurationOpt = Annotated[float | None, typer.Option(
    help="Simulated time [s]; default the scenario's duration_s.", metavar="SECONDS",
    show_default=False)]
SeedOpt = Annotated[int | None, typer.Option(
    help="Random seed (0 to 2^63 - 1); default the scenario's.", metavar="N",
    show_default=False)]
JobsOpt = Annotated[int | None, typer.Option(
    min=1, help="Processes compiling the loops and drawing the figures; default one per CPU.",
    metavar="N",
    show_default=False)]


@app.command("run", short_help="Fly one scenario with one controller.")
@_guarded
def run_command(
    scenario: ScenarioArg,
    controller: Annotated[str | None, typer.Option(
        help="Controller name (quadswarm controllers), or path/to/file.py:NAME for your own "
             "(docs/extending.md); default the scenario's.",
        metavar="NAME", show_default=False)] = None,
    out: Annotated[Path | None, typer.Option(
        help="Output directory; default runs/<scenario>-<controller>.",
        metavar="DIR", show_default=False)] = None,
    duration: DurationOpt = None,
    seed: SeedOpt = None,
    force: ForceOpt = False,
    plots: PlotsOpt = True,
) -> None:
    """Fly SCENARIO and write timeseries.nc, metrics.json, scenario.yaml and figures.

    Exit status 0 when the run ends, 1 when it diverges (its results are written), 130 on
    Ctrl-C (what was computed is written, marked incomplete).
    """
    from .api import run, write_run
    from .controllers import get_controller

    sc = _load(scenario, duration_s=duration, seed=seed)
    name = sc.controller if controller is None else controller
    spec = get_controller(name)  # before the output directory is named after it
    out_dir = out or Path("runs") / f"{sc.name}-{spec.name}"
    with _staged(out_dir, force) as stage:
        result = run(sc, controller=name)
        write_run(result, stage, plots=plots)
    typer.echo(
        f"{sc.name} / {result.controller}: {result.status} ({result.message}); simulation "
        f"wall time {result.wall_time_s:.3f} s, {_factor(result.real_time_factor)} real time; "
        f"results in {out_dir}"
    )
    if not result.ok:
        typer.echo(f"quadswarm: run diverged: {result.message}", err=True)
        raise typer.Exit(1)


@app.command("compare", short_help="Fly one scenario with several controllers; tables.")
@_guarded
def compare_command(
    scenario: ScenarioArg,
    controllers: Annotated[str | None, typer.Option(
        help="Comma-separated controller names; default the study controllers that are "
             "registered (abrinftsmc, pcfsmc, drfc, pid).", metavar="A,B,...",
        show_default=False)] = None,
    out: Annotated[Path | None, typer.Option(
        help="Output directory; default comparisons/<scenario>.", metavar="DIR",
        show_default=False)] = None,
    duration: DurationOpt = None,
    seed: SeedOpt = None,
    jobs: JobsOpt = None,
    force: ForceOpt = False,
    plots: PlotsOpt = True,
) -> None:
    """Fly SCENARIO with every controller (the same seed, plant and disturbances) and write
    the runs, the settling-time and RMSE tables (CSV, Markdown, LaTeX) and the comparison
    figures."""
    from .study import compare, resolve_controllers

    sc = _load(scenario, duration_s=duration, seed=seed)
    names = resolve_controllers(controllers)
    out_dir = out or Path("comparisons") / sc.name
    with _staged(out_dir, force) as stage:
        result = compare(sc, names, stage, plots=plots, progress=True, jobs=jobs)
    for name, r in result.runs.items():
        typer.echo(f"{sc.name} / {name}: {r.status} ({r.message}); simulation wall time "
                   f"{r.wall_time_s:.3f} s; results in {out_dir / name}")
    typer.echo(f"tables: {', '.join(f'{k}.{{csv,md,tex}}' for k in result.tables)} in {out_dir}")
    if result.figures:
        typer.echo(f"comparison figures: {', '.join(p.name for p in result.figures.values())}"
                   f" in {out_dir}")
    for name, r in result.runs.items():
        if not r.ok:
            typer.echo(f"quadswarm: note: {sc.name} / {name}: {r.message}", err=True)


@app.command("reproduce", short_help="The paper's whole study and report.html.")
@_guarded
def reproduce_command(
    out: Annotated[Path, typer.Option(help="Output directory.", metavar="DIR")] = Path(
        "reproduction"),
    scenarios: Annotated[str | None, typer.Option(
        help="Comma-separated scenarios; default paper-s1,paper-s1-limited,paper-s2.",
        metavar="A,B,...", show_default=False)] = None,
    jobs: JobsOpt = None,
    force: ForceOpt = False,
    plots: Annotated[bool, typer.Option(help="Write the PNG figures and the animations.")] = True,
) -> None:
    """Reproduce the paper's section VI: paper-s1, paper-s1-limited and paper-s2 with every
    study controller; all figures, tables, an animation and a self-contained report.html."""
    from .config import load_scenario
    from .study import DEFAULT_SCENARIOS, reproduce

    names = DEFAULT_SCENARIOS if scenarios is None else tuple(
        s.strip() for s in scenarios.split(",") if s.strip())
    with _staged(out, force) as stage:
        reproduce(stage, scenarios=names, progress=True, plots=plots, jobs=jobs,
                  command_line="quadswarm " + " ".join(sys.argv[1:]))
    names = [load_scenario(n).name for n in names]  # folder names
    for name in names:
        typer.echo(f"{name}: runs, tables{' and figures' if plots else ''} in {out / name}")
    typer.echo(f"report: {out / 'report.html'}")
    for name in names:
        summary = json.loads((out / name / "comparison.json").read_text())
        for ctrl, r in summary["runs"].items():
            if r["status"] != "ok":
                typer.echo(f"quadswarm: note: {name} / {ctrl}: {r['message']}", err=True)


@app.command("sweep", short_help="A robustness sweep on Dask: many runs, statistics.")
@_guarded
def sweep_command(
    spec: Annotated[str, typer.Argument(
        help="Shipped study name (paper-s2-robustness, wind-mass-map, ...) or path to a sweep "
             "spec YAML file (docs/sweeps.md).", metavar="SPEC", show_default=False)],
    out: Annotated[Path | None, typer.Option(
        help="Output directory; default sweeps/<study name>.", metavar="DIR",
        show_default=False)] = None,
    runs: Annotated[int | None, typer.Option(
        min=1, help="Runs per controller and grid cell; default the spec's.", metavar="N",
        show_default=False)] = None,
    workers: Annotated[int | None, typer.Option(
        min=1, help="Worker processes of the embedded Dask LocalCluster; default one per CPU.",
        metavar="N", show_default=False)] = None,
    scheduler: Annotated[str | None, typer.Option(
        help="Address of an existing Dask scheduler to run on instead.",
        metavar="tcp://HOST:PORT", show_default=False)] = None,
    chunk_size: Annotated[int | None, typer.Option(
        min=1, help="Runs per chunk (one batched call and one file each); default the spec's.",
        metavar="N", show_default=False)] = None,
    resume: Annotated[bool, typer.Option(
        "--resume", help="Continue the sweep in --out: compute only its missing chunks.")] = False,
) -> None:
    """Run the sweep SPEC on Dask and write its Parquet table (one row per run), summary,
    figures and sweep.html.

    Every finished chunk is a file written atomically: an interrupted sweep (Ctrl-C: exit
    status 130, SIGTERM: 143) keeps them, and --resume computes only what is missing
    (refusing a spec that changed). Exit status 1 when some chunks failed (the others are
    saved).
    """
    from .sweep.command import main

    typer.echo(main(spec, out, runs=runs, workers=workers, scheduler=scheduler,
                    chunk_size=chunk_size, resume=resume))


def _load(scenario: str, **changes: Any):
    """The scenario with the given top-level fields replaced (``None``: kept)."""
    from .config import load_scenario

    if not scenario:  # Path("") is ".", the current directory: "is a directory"
        raise InputError("SCENARIO is empty: give a preset name (quadswarm scenarios) or the "
                         "path of a scenario file")
    sc = load_scenario(scenario)
    changes = {k: v for k, v in changes.items() if v is not None}
    return sc.with_changes(**changes) if changes else sc


# --- entry point ----------------------------------------------------------------------------


def _command_path(argv: list[str] | None) -> str:
    """``quadswarm COMMAND`` of a command line whose usage error has no context (``--force=1``
    is reported by the parser, before a command's context exists), else ``quadswarm``."""
    args = sys.argv[1:] if argv is None else argv
    name = next((a for a in args if not a.startswith("-")), None)
    known = typer.main.get_command(app).commands
    return f"quadswarm {name}" if name in known else "quadswarm"


def main(argv: list[str] | None = None) -> int:
    """Console entry point (``quadswarm``, ``python -m quadswarm``): the exit status."""
    install_signal_handlers()
    warnings.showwarning = _show_warning
    try:
        status = app(args=argv, prog_name="quadswarm", standalone_mode=False)
    except _CLICK_ERROR as exc:  # usage: one line instead of click's box
        if type(exc).__name__ == "NoArgsIsHelpError":  # bare "quadswarm": the help
            exc.show()
            return exc.exit_code
        ctx = getattr(exc, "ctx", None)
        where = ctx.command_path if ctx is not None else _command_path(argv)
        typer.echo(f"quadswarm: error: {' '.join(exc.format_message().split())} (see: "
                   f"{where} -h)", err=True)
        return exc.exit_code
    except typer.Abort:
        typer.echo("quadswarm: interrupted", err=True)
        return 130
    except SystemExit:  # click ends "-h | head" so, after wrapping the streams to be quiet
        if type(sys.stdout).__name__.endswith("PacifyFlushWrapper"):
            return BROKEN_PIPE_STATUS
        raise
    except BaseException as exc:  # outside a command (typer itself, an import)
        if debug():
            raise
        message, status = describe(exc)
        typer.echo(f"quadswarm: error: {message}", err=True)
        return status
    return status if isinstance(status, int) else 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
