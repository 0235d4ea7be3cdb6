"""Are the machine's cores independent? The same compiled work in one process, then in two.

Usage::

    python bench/cores.py

Times two loops, each in a fresh process alone and then in two processes at once: a loop of
``quadswarm.elementary.power`` over 4096 doubles (packed AVX arithmetic, in the L1 cache) and
a scalar chain of multiply-adds (latency-bound). If two virtual cores were one physical
core's two hardware threads, the vector loop would take far longer in two processes at once
than alone (they would share its arithmetic units); if the cores are independent, the times
are about the same. Prints a Markdown table.
"""

from __future__ import annotations

import json
import subprocess
import sys

CHILD = r"""
import json, time
import numpy as np
from numba import njit
from quadswarm import elementary
from quadswarm._jit import FASTMATH

@njit(fastmath=FASTMATH, nogil=True, error_model="numpy")
def vector(b, reps):
    acc = 0.0
    for _ in range(reps):
        for k in range(b.shape[0]):
            acc += elementary.power(b[k], -0.4)
    return acc

@njit(nogil=True)
def chain(n):
    x = 1.0
    for _ in range(n):
        x = x * 1.0000001 + 1e-9
    return x

b = np.random.default_rng(0).uniform(0.01, 2.0, 4096)
vector(b, 1), chain(10)
t = time.perf_counter(); vector(b, 20000); tv = time.perf_counter() - t
t = time.perf_counter(); chain(400_000_000); tc = time.perf_counter() - t
print(json.dumps([tv, tc]))
"""


def _children(count: int) -> list[list[float]]:
    procs = [subprocess.Popen([sys.executable, "-c", CHILD], stdout=subprocess.PIPE, text=True)
             for _ in range(count)]
    return [json.loads(p.communicate()[0]) for p in procs]


def main() -> None:
    alone = _children(1)[0]
    both = _children(2)
    print("| loop | alone [s] | two processes at once, each [s] |\n|---|---|---|")
    for k, name in enumerate(("vectorized power, 4096 doubles x 20000", "scalar multiply-add "
                              "chain, 4e8 steps")):
        print(f"| {name} | {alone[k]:.2f} | {', '.join(f'{t[k]:.2f}' for t in both)} |")


if __name__ == "__main__":
    main()
