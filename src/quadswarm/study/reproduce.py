"""The reproduction of the paper's section VI: every scenario x controller and one report."""

from __future__ import annotations

import sys
import time
from collections.abc import Sequence
from pathlib import Path

import pandas as pd

from ..config import Scenario, load_scenario
from ..warmup import compile_loops
from .claims import DEFAULT_SCENARIOS
from .compare import (
    Progress,
    _n_steps,
    _reporter,
    draw_figures,
    finish,
    fly,
    resolve_controllers,
)
from .tables import tidy_frame, write_tidy

__all__ = ["reproduce"]


def reproduce(
    out_dir: str | Path = "reproduction",
    *,
    scenarios: Sequence[str | Scenario] = DEFAULT_SCENARIOS,
    controllers: Sequence[str] | str | None = None,
    progress: Progress = True,
    command_line: str | None = None,
    animation: bool = True,
    plots: bool = True,
    jobs: int | None = None,
) -> Path:
    """Reproduce section VI: every scenario × controller, figures, tables, animation, report.

    The loops of the controllers that the compile cache lacks are compiled in ``jobs``
    worker processes at once first (:func:`quadswarm.warmup.compile_loops`); the runs are
    simulated one after another in this process; the figures of all scenarios are then drawn
    in ``jobs`` worker processes at once.

    Parameters
    ----------
    out_dir : path
        Output folder: one :func:`compare` folder per scenario, ``tables.{csv,parquet}`` (the
        tidy tables of every scenario) and ``report.html``.
    scenarios : sequence
        Preset names (or Scenario objects); default paper scenario 1, the same with
        realistic actuator limits, paper scenario 2.
    controllers : sequence of str, str or None
        Default :func:`default_controllers` (the study controllers that are registered).
    progress : bool or callable
        Default a rich progress bar on stderr.
    command_line : str, optional
        Recorded in the report's provenance; default ``sys.argv``.
    animation : bool
        Write one animation per scenario (every controller side by side, 3-D).
    plots : bool
        Draw the figures and the animations (without: tables and report only).
    jobs : int, optional
        Worker processes compiling the loops and drawing the figures (default one per CPU;
        1: everything in this process).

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
    if len({sc.name for sc in loaded}) < len(loaded):
        raise ValueError("each scenario can be reproduced only once")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    total = sum(_n_steps(len(names), plots, animation) for _ in loaded) + 1
    report, bar = _reporter(progress, total, "reproduce: starting")
    try:
        compile_loops([(sc, name) for sc in loaded for name in names], jobs=jobs)
        comparisons = [fly(sc, names, out / sc.name, report=report) for sc in loaded]
        if plots:
            draw_figures(comparisons, animation=animation, jobs=jobs, report=report)
        for c in comparisons:
            finish(c, t_start)
        write_tidy(pd.concat([tidy_frame(c.tables, c.scenario.name) for c in comparisons],
                             ignore_index=True), out)
        if command_line is None:
            command_line = " ".join(Path(sys.argv[0]).name if i == 0 else a
                                    for i, a in enumerate(sys.argv))
        path = write_report(
            comparisons, out / "report.html", command_line=command_line,
            elapsed_s=time.perf_counter() - t_start,
        )
        report("report.html written")
    finally:
        if bar is not None:
            bar.close()
    return path
