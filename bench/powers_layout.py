"""The gathered powers per agent record (the layout until 5bb1e04) against the lane scratch.

Usage::

    python bench/powers_layout.py [--agents 24] [--reps 20000] [--rounds 3]

Until the step contract had a lane scratch, ABRINFTSMC evaluated each agent's 12 power terms
(factor · base^exponent) in a loop over that agent's (3, 12) ``terms`` field of its work
record: one full 8-wide vector and half of a second. The lane scratch holds the same terms
for all agents, (3, W) with W = 12 N padded to a multiple of 8
(``controllers.base.lane_width``), evaluated by ``smc.evaluate_lanes``'s one loop, whose
vectors are all full. Both use ``elementary.power``; prints nanoseconds per (used) power of
each, in turn, as a Markdown table.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from numba import njit

from quadswarm._jit import FASTMATH
from quadswarm.controllers.base import lane_width
from quadswarm.smc import evaluate_terms

OPTIONS = {"fastmath": FASTMATH, "nogil": True, "error_model": "numpy"}


@njit(**OPTIONS)
def _records(work, reps):
    for r in range(reps):
        for i in range(work.shape[0]):  # the former smc.evaluate_all
            evaluate_terms(work[i].terms)
        for i in range(work.shape[0]):
            work[i].terms[0, 0] = 1.0 + 1e-9 * r  # keep the loop from being hoisted


@njit(**OPTIONS)
def _contiguous(terms, reps):
    for r in range(reps):
        evaluate_terms(terms)  # smc.evaluate_lanes's body
        terms[0, 0] = 1.0 + 1e-9 * r


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--agents", type=int, default=24)
    ap.add_argument("--reps", type=int, default=20000)
    ap.add_argument("--rounds", type=int, default=3)
    a = ap.parse_args()
    rng = np.random.default_rng(1)
    work = np.zeros(a.agents, np.dtype([("other", np.float64, (50,)),
                                        ("terms", np.float64, (3, 12))]))
    work["terms"][:, 0] = rng.normal(size=(a.agents, 12))
    work["terms"][:, 1] = rng.uniform(0.01, 2.0, (a.agents, 12))
    work["terms"][:, 2] = -0.4  # the smooth sig's exponent (λ − 1)/2 for λ = 0.2
    flat = np.zeros((3, lane_width(12, a.agents)))  # agent i's columns at 12 i, as the loop's
    flat[:, :12 * a.agents] = work["terms"].transpose(1, 0, 2).reshape(3, -1)
    _records(work, 1), _contiguous(flat, 1)
    count = a.agents * 12 * a.reps
    print(f"{a.agents} agents, 12 powers each\n\n| round | per agent record [ns/power] | "
          "lane scratch [ns/power] | ratio |\n|---|---|---|---|")
    for r in range(a.rounds):
        t = time.perf_counter()
        _records(work, a.reps)
        t_rec = (time.perf_counter() - t) / count * 1e9
        t = time.perf_counter()
        _contiguous(flat, a.reps)
        t_flat = (time.perf_counter() - t) / count * 1e9
        print(f"| {r + 1} | {t_rec:.2f} | {t_flat:.2f} | {t_flat / t_rec:.3f} |")


if __name__ == "__main__":
    main()
