"""The ``quadswarm sweep`` command's work (``quadswarm.cli`` parses the options and reports
what goes wrong as one line, :mod:`quadswarm.errors`)."""

from __future__ import annotations

from pathlib import Path

from ..errors import Interrupted, last_signal
from .api import sweep
from .spec import SweepError, load_spec
from .store import Store

__all__ = ["main"]


def main(spec: str, out: Path | None, *, runs: int | None, workers: int | None,
         scheduler: str | None, chunk_size: int | None, resume: bool) -> str:
    """Run the sweep; returns the line that says what was done.

    Raises
    ------
    SweepError
        Bad spec, option or output directory, before any run starts (exit status 2).
    SweepFailed
        Some chunks failed; the others are saved (exit status 1).
    StorageError, OSError
        The file system refuses; the chunks written so far stay (exit status 74).
    Interrupted
        Ctrl-C or SIGTERM: says how many chunks are saved (exit status 130 or 143).
    """
    if workers is not None and scheduler:
        raise SweepError("--workers sizes the embedded LocalCluster; with --scheduler the "
                         "cluster's own workers run the sweep")
    study = load_spec(spec, runs, chunk_size)
    out = out or Path("sweeps") / study.spec.name
    store = Store(out)
    try:
        table = sweep(study, out, workers=workers, scheduler=scheduler, resume=resume,
                      progress=True)
    except KeyboardInterrupt as exc:
        signum = getattr(exc, "signum", last_signal())
        if not store.manifest_path.is_file():
            raise Interrupted(f"before the sweep started; {out}: left as it was",
                              signum) from None
        done, total = len(store.done()), store.manifest()["n_chunks"]
        rest = "write the outputs" if done == total else "compute the rest"
        raise Interrupted(f"{done} of {total} chunks are saved in {out}; rerun with --resume "
                          f"to {rest}", signum) from None
    counts = table["status"].value_counts()
    wall = sum(s.get("wall_s", 0.0) for s in store.manifest()["sessions"])
    return (f"{study.spec.name}: {len(table)} runs ({counts.get('diverged', 0)} diverged, "
            f"{counts.get('invalid', 0)} invalid) in {wall:.1f} s of sweeping; table in "
            f"{out / 'runs'}, summary in {out / 'summary.md'}, page {out / 'sweep.html'}")
