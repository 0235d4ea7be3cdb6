"""The gathered powers over M contiguous columns: what a scalar remainder costs.

Usage::

    python bench/lane_padding.py [--rounds 3]

Evaluates ``smc.evaluate_terms`` (the body of ``smc.evaluate_lanes``: factor · base^exponent,
``elementary.power``) over M columns in a compiled loop, for M from one agent's 12 columns to
96 agents' 1152, and prints nanoseconds per power as a Markdown table, one row per round.
LLVM vectorizes the loop 8 columns at a time and leaves the rest to scalar code, so a width
that is not a multiple of 8 pays for scalar powers: the reason the lane scratch is padded to
a multiple of ``controllers.base.LANE_ALIGN`` (36 columns of paper-s1's 3 agents → 40).
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from numba import njit

from quadswarm._jit import FASTMATH
from quadswarm.smc import evaluate_terms

WIDTHS = (12, 16, 18, 24, 36, 40, 72, 288, 1152)


@njit(fastmath=FASTMATH, error_model="numpy")
def _evaluate(terms, reps):
    acc = 0.0
    for _ in range(reps):
        for k in range(terms.shape[1]):  # the same bases every time
            terms[0, k] = 1.0
            terms[1, k] = 0.5 + 0.001 * k
        evaluate_terms(terms)
        acc += terms[0, 0]
    return acc


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=3)
    a = ap.parse_args()
    print("| round | " + " | ".join(f"{m} columns" for m in WIDTHS) + " |")
    print("|---" * (len(WIDTHS) + 1) + "|")
    for r in range(a.rounds):
        cells = []
        for m in WIDTHS:
            terms = np.zeros((3, m))
            terms[2] = -0.4  # the smooth sig's exponent (λ − 1)/2 for λ = 0.2
            _evaluate(terms, 10)
            reps = 2_000_000 // m
            t = time.perf_counter()
            _evaluate(terms, reps)
            cells.append(f"{(time.perf_counter() - t) / (reps * m) * 1e9:.2f}")
        print(f"| {r + 1} | " + " | ".join(cells) + " |", flush=True)


if __name__ == "__main__":
    main()
