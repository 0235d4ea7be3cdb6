"""Speed benchmarks of the compiled core, each ratio measured within this one invocation.

Usage::

    python bench/run_benchmarks.py            # everything (a few minutes on 2 cores)
    python bench/run_benchmarks.py --quick    # smaller sizes, for a smoke check

Prints a Markdown table (paste it into docs/performance.md). The reference "pure-Python
path" is the very same functions run with ``NUMBA_DISABLE_JIT=1`` in a subprocess (there is
no second implementation of the math); it is timed over a shorter flight and compared per
simulated second.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time

import numpy as np
from revision import machine  # bench/ is on sys.path when run as a script

import quadswarm as qs

CHILD = """
import json, sys, time
t0 = time.perf_counter()
import quadswarm as qs
r = qs.run(sys.argv[1], duration_s=float(sys.argv[2]))
print(json.dumps({"wall": r.wall_time_s, "total": time.perf_counter() - t0,
                  "status": r.status}))
"""


def child(preset: str, duration: float, **env: str) -> dict:
    out = subprocess.run([sys.executable, "-c", CHILD, preset, str(duration)], check=True,
                         capture_output=True, text=True, env={**os.environ, **env})
    return json.loads(out.stdout.strip().splitlines()[-1])


def best_of(fn, repeats: int) -> float:
    return min(fn() for _ in range(repeats))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="smaller sizes")
    args = ap.parse_args()
    rows = []

    # 1. paper-s1, 3 agents, 100 s at 1 ms: compiled vs the pure-Python path of the same math
    qs.run("paper-s1", duration_s=0.01)  # load the cache / compile outside the timing
    compiled = best_of(lambda: qs.run("paper-s1").wall_time_s, 3)
    py_span = 1.0 if args.quick else 5.0
    pure = child("paper-s1", py_span, NUMBA_DISABLE_JIT="1")["wall"]
    pure_100 = pure * 100.0 / py_span
    rows.append(("paper-s1, 3 agents, 100 s at 1 ms, compiled", f"{compiled:.3f} s",
                 f"{100 / compiled:,.0f}x real time"))
    rows.append((f"same, pure-Python path (NUMBA_DISABLE_JIT=1, {py_span:g} s timed)",
                 f"{pure_100:.1f} s (extrapolated)",
                 f"{100 / pure_100:.2f}x real time; compiled is {pure_100 / compiled:,.0f}x "
                 "faster"))

    # 2. Monte Carlo: many runs of paper-s2 with +-30 % parameter draws, metrics only
    n_runs = 64 if args.quick else 1000
    mc = load_mc_scenario()
    qs.run_batch(mc, [0, 1], duration_s=0.01)  # compile the batch loop
    t0 = time.perf_counter()
    out = qs.run_batch(mc, range(n_runs), keep_datasets=False)
    wall = time.perf_counter() - t0
    ok = int(out.ok.sum())
    sim_only = float(out.metrics["wall_time_s"].sum())
    rows.append((f"{n_runs} runs of paper-s2 (100 s each, +-30 % draws, 10 Hz record), batched",
                 f"{wall:.1f} s total", f"{sim_only:.1f} s in the compiled loop; {ok} ok"))

    # the same Monte Carlo in the lane layout (not the default: its results differ from the
    # rows' by a few units in the last place, so a batch does not switch by itself)
    qs.run_batch(mc, [0, 1], duration_s=0.01, state_layout="lanes")
    t0 = time.perf_counter()
    out = qs.run_batch(mc, range(n_runs), keep_datasets=False, state_layout="lanes")
    wall = time.perf_counter() - t0
    rows.append(("same, `state_layout: lanes`", f"{wall:.1f} s total",
                 f"{float(out.metrics['wall_time_s'].sum()):.1f} s in the compiled loop; "
                 f"{int(out.ok.sum())} ok"))

    # 3. large team: 1000 agents for 10 s, cost per agent-step against the 3-agent cases: the
    # single run above, and a batch of 3-agent runs on one thread (packed as by default), the
    # issue's reference: a single run of 1000 agents is one thread's work too
    n_big = 200 if args.quick else 1000
    big = qs.load_scenario("grid-1000").with_changes(
        formation={**qs.load_scenario("grid-1000").formation.model_dump(), "n_agents": n_big})
    qs.run(big, duration_s=0.01)
    wall_big = best_of(lambda: qs.run(big).wall_time_s, 3)  # best of 3, as the batch below
    per_big = wall_big / (n_big * 10_000)
    per_small = compiled / (3 * 100_000)
    n_small = 16 if args.quick else 64
    per_batch = best_of(lambda: float(qs.run_batch(
        mc, range(n_small), keep_datasets=False, threads=1, duration_s=10.0
    ).metrics["wall_time_s"].sum()), 3) / (n_small * 3 * 10_000)
    rows.append((f"{n_big} agents (grid, 4-neighbour lattice), 10 s at 1 ms", f"{wall_big:.2f} s",
                 f"{per_big * 1e9:.0f} ns per agent-step = {per_big / per_batch:.2f}x the "
                 f"3-agent batch case ({per_batch * 1e9:.0f} ns: {n_small} paper-s2 runs of "
                 f"10 s on one thread), {per_big / per_small:.2f}x the 3-agent single run "
                 f"({per_small * 1e9:.0f} ns)"))
    rec_bytes = n_big * (12 + 4 + 3 + 4 + 3 + 12) * 8 * 101
    rows.append(("records of that run at 10 Hz", f"{rec_bytes / 2**20:.0f} MiB",
                 "memory ~ agents x record rate x duration, not x steps"))

    # 4. compile time: cold cache in a fresh directory, then a second process
    with tempfile.TemporaryDirectory() as cache:
        cold = child("paper-s1", 0.01, QUADSWARM_CACHE_DIR=cache)["total"]
        warm = child("paper-s1", 0.01, QUADSWARM_CACHE_DIR=cache)["total"]
    rows.append(("first process, empty cache (import + compile + 10 ms run)", f"{cold:.1f} s",
                 ""))
    rows.append(("second process, cache filled", f"{warm:.1f} s", "no recompilation"))

    print(f"\nquadswarm {qs.__version__}, Python {platform.python_version()}, numpy "
          f"{np.__version__}, {platform.machine()} {machine()}\n")
    print("| case | time | notes |\n|---|---|---|")
    for r in rows:
        print("| " + " | ".join(r) + " |")


def load_mc_scenario() -> qs.Scenario:
    """paper-s2 with per-run +-30 % mass and inertia draws and a 10 Hz record."""
    return qs.load_scenario("paper-s2").with_changes(
        record_period_s=0.1,
        uncertainty={"random_mass": [-0.3, 0.3], "random_inertia": [-0.3, 0.3]})


if __name__ == "__main__":
    main()
