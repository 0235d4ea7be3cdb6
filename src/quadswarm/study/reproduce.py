"""The reproduction of the paper's section VI: every scenario x controller and one report."""

from __future__ import annotations

import sys
import time
from collections.abc import Sequence
from pathlib import Path

from ..config import Scenario, load_scenario
from .claims import DEFAULT_SCENARIOS, PAPER_ZOOM
from .compare import Progress, _Bar, _n_steps, compare, resolve_controllers

__all__ = ["reproduce"]


def reproduce(
    out_dir: str | Path = "reproduction",
    *,
    scenarios: Sequence[str | Scenario] = DEFAULT_SCENARIOS,
    controllers: Sequence[str] | str | None = None,
    progress: Progress = True,
    command_line: str | None = None,
    animation: bool = True,
) -> Path:
    """Reproduce section VI: every scenario × controller, figures, tables, animation, report.

    Parameters
    ----------
    out_dir : path
        Output folder: one :func:`compare` folder per scenario and ``report.html``.
    scenarios : sequence
        Preset names (or Scenario objects); default paper scenario 1, the same with
        realistic actuator limits, paper scenario 2. Paper presets get the paper's zoom
        windows (:data:`PAPER_ZOOM`).
    controllers : sequence of str, str or None
        Default :func:`default_controllers` (the study controllers that are registered).
    progress : bool or callable
        Default a rich progress bar on stderr.
    command_line : str, optional
        Recorded in the report's provenance; default ``sys.argv``.
    animation : bool
        Write one animation per scenario (of the first controller).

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
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    total = sum(_n_steps(len(names), True, animation) for _ in loaded) + 1
    bar = _Bar(total, "reproduce: starting") if progress is True else None
    report = bar if bar is not None else (progress if callable(progress) else None)
    try:
        comparisons = []
        for sc in loaded:
            zoom = PAPER_ZOOM.get(sc.name)
            if zoom is not None and not sc.duration_s > zoom[0]:
                zoom = None  # a shortened paper scenario: default window
            comparisons.append(compare(sc, names, out / sc.name, plots=True, progress=report,
                                       zoom=zoom, animation=animation))
        if command_line is None:
            command_line = " ".join(Path(sys.argv[0]).name if i == 0 else a
                                    for i, a in enumerate(sys.argv))
        path = write_report(
            comparisons, out / "report.html", command_line=command_line,
            elapsed_s=time.perf_counter() - t_start,
        )
        if report is not None:
            report("report.html written")
    finally:
        if bar is not None:
            bar.close()
    return path
