"""A large team's work after its loop: the consensus error of eq 19, sparse against dense.

Usage::

    python bench/consensus_error.py [--preset grid-1000] [--seconds 10] [--repeats 3]

Flies the preset (compiled loop, cached after the first time) and times, in this process,
what a run does with its records after the loop: the whole result (dataset and metrics) as
``quadswarm.run`` makes it, and within it the consensus error e1 = (L + B) e, once as the
package computes it (``results.stacked_consensus_error``, a sparse L + B) and once as the
dense (N, N) product it replaced (``numpy.einsum`` over the formation's ``laplacian`` and
``leader_matrix``), on the same formation errors; best of ``--repeats``. Prints Markdown.
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np

import quadswarm as qs
from quadswarm.config import build_setup
from quadswarm.results import stacked_consensus_error


def best(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--preset", default="grid-1000")
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--repeats", type=int, default=3)
    a = ap.parse_args()
    sc = qs.load_scenario(a.preset).with_changes(duration_s=a.seconds)
    qs.run(sc, duration_s=0.01)  # compile or load the loop
    t0 = time.perf_counter()
    run = qs.run(sc)
    total = time.perf_counter() - t0
    formation = build_setup(sc).formation
    err = run.dataset.formation_error.values
    dense_matrix = formation.laplacian + formation.leader_matrix
    sparse = best(lambda: stacked_consensus_error(formation, err), a.repeats)
    dense = best(lambda: np.einsum("ij,tjk->tik", dense_matrix, err), a.repeats)
    gap = np.abs(stacked_consensus_error(formation, err)
                 - np.einsum("ij,tjk->tik", dense_matrix, err)).max()
    n, samples = formation.n_agents, err.shape[0]
    print(f"`python bench/consensus_error.py --preset {a.preset} --seconds {a.seconds:g}`, "
          f"{n} agents, {samples} samples, load {os.getloadavg()[0]:.1f}\n")
    print("| what | time [s] |\n|---|---|")
    print(f"| the run, total | {total:.2f} |")
    print(f"| of which the loop | {run.wall_time_s:.2f} |")
    print(f"| of which after the loop (dataset, metrics) | {total - run.wall_time_s:.2f} |")
    print(f"| consensus error, sparse L + B (as computed) | {sparse:.4f} |")
    print(f"| consensus error, dense (N, N) einsum (before) | {dense:.4f} |")
    print(f"\nlargest difference between the two: {gap:.1e} m")


if __name__ == "__main__":
    main()
