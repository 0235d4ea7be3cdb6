"""What a power specialized for the gathered sig terms would save: nanoseconds a power.

Usage::

    python bench/power_variants.py [--columns 40] [--calls 100000] [--rounds 7]

Times the loop of ``smc.evaluate_terms`` (factor · base^exponent over the columns of a lane
scratch, vectorized) on the columns one ABRINFTSMC step of 3 agents gathers (36 of 40: sig^λ
of the smooth form, base x² + ε² and exponent (λ − 1)/2, and |s|^(λ+1)), with
``elementary.power`` and with two variants written here from its own kernels, which are not
in the package:

* ``moderate``: no split of the exponent (y log2 x rounded once; its error grows with
  |y log2 x|, about 3 + |y log2 x| units in the last place), the overflow clamps of the
  exponent and the 0, ∞ and NaN bases kept; y = 0 and y = 1 not exact.
* ``bare``: the same without the clamps and without the ∞ and NaN cases (only 0^y > 0 = 0):
  wrong beyond |y log2 x| ≈ 2000 and for non-finite bases.
* ``interleaved``: the package's power itself, the loop taking a column from each half of the
  scratch per iteration (two independent vector chains, should the loop be bound by the
  latency of one power rather than by throughput); the same results, bit for bit.

Each is the best of ``--rounds`` rounds of ``--calls`` calls, the variants in turn; the last
column is the largest relative difference from ``elementary.power``.
"""

from __future__ import annotations

import argparse
import time

import numba
import numpy as np
from revision import print_table  # bench/ is on sys.path when run as a script

from quadswarm import _jit, elementary, smc
from quadswarm.elementary import (
    _INF,
    _INV_LN2,
    _LN2,
    _NAN,
    _exp_reduced,
    _log1p_reduced,
    _log_reduce,
    _round,
    _scale,
)

OPTIONS = {"error_model": "numpy", "fastmath": _jit.FASTMATH}


@numba.njit(**OPTIONS, inline="always")
def moderate(x, y):
    kd, f = _log_reduce(x)
    t = y * (kd + _log1p_reduced(f) * _INV_LN2)
    tc = 1100.0 if t > 1100.0 else t
    tc = -1100.0 if tc < -1100.0 else tc
    nd, n = _round(tc)
    r = (t - nd) * _LN2
    r = r if abs(t) < 1100.0 else 0.0
    p = _scale(_exp_reduced(r), n)
    p = (0.0 if y > 0.0 else _INF) if x == 0.0 else p
    p = (_INF if y > 0.0 else 0.0) if x == _INF else p
    return p if x == x else _NAN


@numba.njit(**OPTIONS, inline="always")
def bare(x, y):
    kd, f = _log_reduce(x)
    t = y * (kd + _log1p_reduced(f) * _INV_LN2)
    nd, n = _round(t)
    p = _scale(_exp_reduced((t - nd) * _LN2), n)
    return 0.0 if x == 0.0 else p


@numba.njit(**OPTIONS, _nrt=False)
def with_package(terms):
    smc.evaluate_terms(terms)


@numba.njit(**OPTIONS, _nrt=False)
def with_moderate(terms):
    for k in range(terms.shape[1]):
        terms[0, k] = terms[0, k] * moderate(terms[1, k], terms[2, k])


@numba.njit(**OPTIONS, _nrt=False)
def with_bare(terms):
    for k in range(terms.shape[1]):
        terms[0, k] = terms[0, k] * bare(terms[1, k], terms[2, k])


@numba.njit(**OPTIONS, _nrt=False)
def with_interleaved(terms):
    half = terms.shape[1] // 2
    for k in range(half):
        a = terms[0, k] * elementary.power(terms[1, k], terms[2, k])
        b = terms[0, half + k] * elementary.power(terms[1, half + k], terms[2, half + k])
        terms[0, k], terms[0, half + k] = a, b
    for k in range(2 * half, terms.shape[1]):
        terms[0, k] = terms[0, k] * elementary.power(terms[1, k], terms[2, k])


@numba.njit(**OPTIONS)
def repeat(evaluate, fresh, terms, calls):
    for _ in range(calls):
        terms[:] = fresh
        evaluate(terms)


def columns(width: int, seed: int = 1) -> np.ndarray:
    """A lane scratch (3, width) as ABRINFTSMC's outer loop gathers it (λ = 0.2, ε = 0.1):
    every twelfth column from the tenth on |s|^(λ+1), the others the smooth sig^λ."""
    x = np.random.default_rng(seed).normal(0.0, 1.0, width)
    terms = np.empty((3, width))
    terms[0], terms[1], terms[2] = x, x * x + 0.01, -0.4
    terms[0, 9::12], terms[1, 9::12], terms[2, 9::12] = 1.0, np.abs(x[9::12]), 1.2
    return terms


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--columns", type=int, default=40)
    parser.add_argument("--calls", type=int, default=100_000)
    parser.add_argument("--rounds", type=int, default=7)
    args = parser.parse_args()
    fresh = columns(args.columns)
    terms = fresh.copy()
    variants = {"`elementary.power` (the package)": with_package, "moderate": with_moderate,
                "bare": with_bare, "interleaved": with_interleaved}
    reference = fresh.copy()
    with_package(reference)
    best, error = {}, {}
    for name, evaluate in variants.items():
        repeat(evaluate, fresh, terms, 10)
        out = fresh.copy()
        evaluate(out)
        error[name] = float(np.max(np.abs(out[0] - reference[0]) / np.abs(reference[0])))
        best[name] = np.inf
    for _ in range(args.rounds):
        for name, evaluate in variants.items():
            start = time.perf_counter()
            repeat(evaluate, fresh, terms, args.calls)
            seconds = time.perf_counter() - start
            best[name] = min(best[name], seconds / args.calls / args.columns * 1e9)
    rows = [f"| {name} | {best[name]:.2f} | {error[name]:.1e} |" for name in variants]
    print_table(f"python bench/power_variants.py --columns {args.columns} --rounds "
                f"{args.rounds}", ("power", "ns a power", "largest relative difference"), rows)


if __name__ == "__main__":
    main()
