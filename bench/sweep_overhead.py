"""Overhead of ``quadswarm sweep`` on Dask against the same runs through the in-process batched
core, measured side by side in this one invocation.

Usage::

    python bench/sweep_overhead.py            # 1000 runs of paper-s2 (5 to 25 minutes on 2 cores)
    python bench/sweep_overhead.py --runs 64  # a smoke check

The study is ``paper-s2-robustness`` with ABRINFTSMC only (100 s flights, random W20, wind
direction, per-agent mass and inertia, initial positions). "In-process" computes its chunks
one after the other in this process (:func:`quadswarm.sweep.compute_runs`: one call of the
batched compiled core per chunk, on a thread per core), half of them before the Dask run and
half after (the machine is shared: a drift of its load weighs on both paths alike). "Dask" is
the whole ``qs.sweep`` call: LocalCluster start (one worker process per core, each task's batch
on one thread), every chunk as a task, each chunk written to Parquet, the table read back.
Both compute the same rows (checked). Prints a Markdown table for docs/sweeps.md.
"""

from __future__ import annotations

import argparse
import platform
import tempfile
import time
from importlib import resources
from pathlib import Path

import numba
import pandas as pd
import yaml

import quadswarm as qs
from quadswarm.simulator import available_cores
from quadswarm.sweep import compute_runs, load_spec


def study_file(runs: int, folder: Path) -> Path:
    text = (resources.files("quadswarm.sweep") / "studies" / "paper-s2-robustness.yaml").read_text()
    spec = yaml.safe_load(text) | {"name": "bench-paper-s2", "controllers": ["abrinftsmc"],
                                   "runs": runs, "keep": []}
    path = folder / "bench-paper-s2.yaml"
    path.write_text(yaml.safe_dump(spec))
    return path


def in_process(study, chunks) -> tuple[float, list[dict]]:
    """Wall time [s] and rows of ``chunks`` computed one after the other in this process."""
    t0 = time.perf_counter()
    rows = [row for k in chunks for row in compute_runs(study, study.chunk(k))[0]]
    return time.perf_counter() - t0, rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=1000, help="runs (default 1000)")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        study = load_spec(study_file(args.runs, Path(tmp)))
        compute_runs(study, [0, 1])  # load the compiled core outside the timings

        # A-B-A: half the in-process chunks before the Dask sweep and half after, so that a
        # drift of the machine's load (it is shared) weighs on both paths alike
        half = study.n_chunks // 2
        first, rows_a = in_process(study, range(half))
        t0 = time.perf_counter()
        table = qs.sweep(study)
        dask_wall = time.perf_counter() - t0
        second, rows_b = in_process(study, range(half, study.n_chunks))
    rows = rows_a + rows_b
    in_process_wall = first + second

    reference = pd.DataFrame(rows)
    reference["diverged_agent"] = reference["diverged_agent"].astype("Int64")
    same = reference[table.columns].equals(table)
    ok = int((table["status"] == "ok").sum())
    cores = available_cores()
    print(f"\nquadswarm {qs.__version__}, Python {platform.python_version()}, numba "
          f"{numba.__version__}, {platform.machine()}, {cores} cores; {study.n_runs} runs of "
          f"paper-s2 (100 s each), chunks of {study.spec.chunk_size}; {ok} ok; tables "
          f"identical: {same}\n")
    print("| path | wall time | runs/s |\n|---|---|---|")
    print(f"| in-process batched core ({cores} threads) | "
          f"{in_process_wall:.1f} s ({first:.1f} s before, {second:.1f} s after the Dask run) | "
          f"{study.n_runs / in_process_wall:.2f} |")
    print(f"| Dask LocalCluster ({cores} workers x 1 thread), whole qs.sweep call | "
          f"{dask_wall:.1f} s | {study.n_runs / dask_wall:.2f} |")
    print(f"\nDask / in-process: {dask_wall / in_process_wall:.3f}x (target <= 1.15x)")


if __name__ == "__main__":
    main()
