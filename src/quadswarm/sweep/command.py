"""The ``quadswarm sweep`` command's work (``quadswarm.cli`` only parses the options)."""

from __future__ import annotations

import sys
from pathlib import Path

from ..config import ScenarioError
from .api import sweep
from .spec import load_spec

__all__ = ["main"]


def _say(text: str) -> None:
    print(text, file=sys.stderr)


def main(spec: str, out: Path | None, *, runs: int | None, workers: int | None,
         scheduler: str | None, chunk_size: int | None, resume: bool) -> int:
    """Run the sweep; print one line per outcome; return the exit status (0 done, 1 some
    chunks failed or a file could not be written, 2 bad input, 130 interrupted)."""
    from .runner import SweepFailed
    from .store import Store

    study = None
    try:
        if workers is not None and scheduler:
            raise ScenarioError("--workers sizes the embedded LocalCluster; with --scheduler "
                                "the cluster's own workers run the sweep")
        study = load_spec(spec, runs, chunk_size)
        out = out or Path("sweeps") / study.spec.name
        table = sweep(study, out, workers=workers, scheduler=scheduler, resume=resume,
                      progress=True)
    except ScenarioError as exc:  # SweepError included
        _say(f"quadswarm: error: {exc}")
        return 2
    except SweepFailed as exc:
        _say(f"quadswarm: sweep incomplete: {exc}")
        return 1
    except OSError as exc:  # a read-only or full disk: the chunks written so far stay
        _say(f"quadswarm: error: cannot write the sweep's files: {exc}")
        return 1
    except KeyboardInterrupt:
        if study is None or out is None or not Store(out).manifest_path.is_file():
            _say("quadswarm: interrupted before the sweep started")
        else:
            done = len(Store(out).done())
            _say(f"quadswarm: interrupted: {done} of {study.n_chunks} chunks are saved in "
                 f"{out}; rerun with --resume to compute the rest")
        return 130
    counts = table["status"].value_counts()
    wall = sum(s.get("wall_s", 0.0) for s in Store(out).manifest()["sessions"])
    print(f"{study.spec.name}: {len(table)} runs ({counts.get('diverged', 0)} diverged, "
          f"{counts.get('invalid', 0)} invalid) in {wall:.1f} s of sweeping; table in "
          f"{out / 'runs'}, summary in {out / 'summary.md'}, page {out / 'sweep.html'}")
    return 0
