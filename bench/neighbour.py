"""Does a busy neighbour CPU slow a run down? paper-s1 on CPU 0, with CPU 1 idle, running an
integer loop, or running a vectorized floating-point loop, in turns.

Usage::

    python bench/neighbour.py [--rounds 8] [--scenario paper-s1]

Linux only (CPU affinity), at least two CPUs. Each round times the scenario three times
(``quadswarm.run``: setup, loop and metrics, what a user waits for) in each of the three
conditions; the neighbour is a child process pinned to CPU 1 that spins for the round. If the
two virtual CPUs shared nothing, the three columns would agree within the machine's noise; a
slowdown under the floating-point neighbour only says they share the host's vector units (two
threads of one physical core), which caps what a batch gains from its second thread.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import time

from revision import machine  # bench/ is on sys.path when run as a script

SPIN = r"""
import sys, time
import numba
import numpy as np
kind, seconds = sys.argv[1], float(sys.argv[2])
end = time.time() + seconds

@numba.njit(fastmath=True)
def vector_fp(a, b, n):
    for _ in range(n):
        for i in range(a.size):
            a[i] = a[i] * b[i] + 1e-9
    return a[0]

@numba.njit
def integer(n):
    x = 1
    for _ in range(n):
        x = (x * 1103515245 + 12345) & 0x7FFFFFFF
    return x

a, b = np.ones(512), np.full(512, 0.999)
while time.time() < end:
    vector_fp(a, b, 200_000) if kind == "fp" else integer(50_000_000)
"""
CONDITIONS = ("idle", "integer", "fp")


def time_run(scenario: str) -> float:
    """Best of three wall times [s] of one run of ``scenario``."""
    import quadswarm as qs

    best = float("inf")
    for _ in range(3):
        t0 = time.perf_counter()
        qs.run(scenario)
        best = min(best, time.perf_counter() - t0)
    return best


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=8)
    ap.add_argument("--scenario", default="paper-s1")
    a = ap.parse_args()
    if not hasattr(os, "sched_setaffinity") or (os.cpu_count() or 1) < 2:
        sys.exit("bench/neighbour.py needs Linux and at least two CPUs")
    import quadswarm as qs

    os.sched_setaffinity(0, {0})
    qs.run(a.scenario, duration_s=1.0)  # compile or load the loop before timing
    times: dict[str, list[float]] = {c: [] for c in CONDITIONS}
    for _ in range(a.rounds):
        for condition in CONDITIONS:
            spinner = None
            if condition != "idle":
                kind = "fp" if condition == "fp" else "int"
                spinner = subprocess.Popen(
                    [sys.executable, "-c", SPIN, kind, "120"],
                    preexec_fn=lambda: os.sched_setaffinity(0, {1}))  # noqa: PLW1509
                time.sleep(3)  # its compile done, the loop spinning
            try:
                times[condition].append(time_run(a.scenario))
            finally:
                if spinner is not None:
                    spinner.kill()
                    spinner.wait()
    print(f"`python bench/neighbour.py --rounds {a.rounds} --scenario {a.scenario}`, "
          f"{machine()}\n")
    print("| CPU 1 | median of the rounds' best [s] | against idle | rounds' best [s] |")
    print("|---|---|---|---|")
    idle = statistics.median(times["idle"])
    for condition in CONDITIONS:
        m = statistics.median(times[condition])
        print(f"| {condition} | {m:.3f} | {m / idle:.2f} | "
              f"{' '.join(f'{t:.3f}' for t in times[condition])} |")


if __name__ == "__main__":
    main()
