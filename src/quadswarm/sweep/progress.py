"""The sweep's progress bar on stderr: runs done, runs per second, ETA and diverged runs."""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterator
from typing import Any

from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    Progress,
    ProgressColumn,
    TextColumn,
    TimeRemainingColumn,
)
from rich.text import Text

from ..errors import stderr_console
from .spec import Study

__all__ = ["progress_bar"]


class _Rate(ProgressColumn):
    def render(self, task) -> Text:
        speed = task.finished_speed or task.speed
        return Text(f"{speed:.2f} runs/s" if speed else "… runs/s")


@contextlib.contextmanager
def progress_bar(enabled: bool, study: Study, store: Any,
                 done: set[int]) -> Iterator[Callable[[int, int], None] | None]:
    """A bar for ``study`` with the runs of the chunks ``done`` counted (from ``store``);
    yields ``advance(runs, diverged)``, or ``None`` when not ``enabled``."""
    if not enabled:
        yield None
        return
    before = store.read() if done else None
    diverged = int((before["status"] == "diverged").sum()) if before is not None else 0
    columns = (TextColumn("[bold]{task.description}"), BarColumn(), MofNCompleteColumn(),
               TextColumn("runs"), _Rate(), TimeRemainingColumn(),
               TextColumn("{task.fields[diverged]} diverged"))
    with Progress(*columns, console=stderr_console()) as bar:
        task = bar.add_task(study.spec.name, total=study.n_runs,
                            completed=0 if before is None else len(before), diverged=diverged)

        def advance(n: int, n_diverged: int) -> None:
            count = bar.tasks[task].fields["diverged"] + n_diverged
            bar.update(task, advance=n, diverged=count)

        yield advance
