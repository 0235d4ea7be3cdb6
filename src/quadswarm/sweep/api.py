"""``qs.sweep(spec, out)``: validate, run the missing chunks on Dask, write the outputs, and
return the table (one row per run)."""

from __future__ import annotations

import tempfile
from pathlib import Path

import pandas as pd

from ..errors import InputError, whole_number
from ..warmup import compile_loops
from .runs import check_study, first_flights
from .spec import Study, SweepError, load_spec

__all__ = ["sweep"]


def sweep(spec: str | Path | Study, out: str | Path | None = None, *, runs: int | None = None,
          workers: int | None = None, scheduler: str | None = None, resume: bool = False,
          chunk_size: int | None = None, progress: bool = False) -> pd.DataFrame:
    """Run a sweep study and return its table (one row per run, sorted by run index).

    Parameters
    ----------
    spec : str, Path or Study
        A shipped study name (``paper-s2-robustness``, ``wind-mass-map``), a spec file, or a
        :class:`~quadswarm.sweep.spec.Study` from :func:`~quadswarm.sweep.load_spec`.
    out : path, optional
        Output directory (``runs/`` Parquet dataset, ``manifest.json``, ``summary.csv``/``.md``,
        ``figures/``, ``kept/``, ``sweep.html``); must be empty or absent unless ``resume``.
        Without it the table is computed in a temporary directory and only returned.
    runs, chunk_size : int, optional
        Override the spec's runs per controller and grid cell, and its chunk size.
    workers : int, optional
        Worker processes of the embedded LocalCluster (default: one per core). Before it
        starts, the loops of the controllers' first runs that the compile cache lacks are
        compiled in as many processes at once (:func:`quadswarm.warmup.compile_loops`), so
        that the workers load them instead of each compiling them.
    scheduler : str, optional
        Address of an existing Dask scheduler (``tcp://host:port``) instead of a LocalCluster.
    resume : bool
        Continue the sweep in ``out``: compute only its missing chunks; refuses a changed spec.
    progress : bool
        Show a progress bar on stderr (runs done, runs/s, ETA, diverged runs).

    Raises
    ------
    SweepError
        Bad spec or output directory (one line), before any run starts.
    SweepFailed
        Some chunks failed; every other chunk is saved.
    Interrupted
        Ctrl-C or SIGTERM (a ``KeyboardInterrupt``); every finished chunk is saved and
        ``resume=True`` computes the rest.
    """
    if isinstance(spec, Study):
        if runs is not None or chunk_size is not None:
            raise SweepError("give runs and chunk_size to load_spec, not with a Study")
        study = spec
    else:
        study = load_spec(spec, runs, chunk_size)
    if workers is not None:
        try:
            whole_number(workers, "workers")
        except InputError as exc:
            raise SweepError(str(exc)) from None
    if scheduler is not None and not (isinstance(scheduler, str) and scheduler.strip()):
        raise SweepError(f"scheduler must be an address such as tcp://host:8786, got "
                         f"{scheduler!r}")
    if resume and out is None:
        raise SweepError("resume needs the output directory (out) of the sweep to continue")
    check_study(study)
    if out is None:
        with tempfile.TemporaryDirectory(prefix="quadswarm-sweep-") as tmp:
            return _sweep(study, Path(tmp), workers, scheduler, False, progress, outputs=False)
    return _sweep(study, Path(out), workers, scheduler, resume, progress, outputs=True)


def _sweep(study: Study, out: Path, workers: int | None, scheduler: str | None, resume: bool,
           progress: bool, outputs: bool) -> pd.DataFrame:
    from .outputs import write_outputs  # matplotlib, rich and dask: only when sweeping
    from .progress import progress_bar
    from .runner import run_chunks
    from .store import Store

    store = Store(out)
    new = not store.manifest_path.is_file()
    study, done = store.open(study, resume)
    todo = [k for k in range(study.n_chunks) if k not in done]
    try:
        if todo and scheduler is None:  # a LocalCluster here shares this process's cache
            compile_loops(first_flights(study), jobs=workers)
        with progress_bar(progress, study, store, done) as advance:
            session = run_chunks(study, store, todo, workers=workers, scheduler=scheduler,
                                 progress=advance)
    except BaseException:
        if new:  # no cluster, or stopped before a chunk: leave out as it was
            store.discard()
        raise
    store.add_session(session)
    table = store.read()
    if outputs:
        write_outputs(study, store, table, store.manifest()["sessions"])
    return table
