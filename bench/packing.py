"""Runs side by side against one by one: a batch of paper-s2 runs, both ways, in turn.

Usage::

    python bench/packing.py [--runs 64] [--seconds 20] [--rounds 3] [--threads N] [--pack P]
                            [--scenario paper-s2]

Builds ``--runs`` setups of ``--scenario`` (default paper-s2: ±30 % mass and inertia, each seed
its own Dryden wind; paper-s2-noise, paper-s2-packet-loss, … add an imperfection) over
``--seconds`` of flight and flies them with :func:`quadswarm.simulate_batch` packed
(``--pack``, default :func:`quadswarm.packing.runs_per_pack`) and one by one (``pack=1``, the
loop as it was), the two in turn for ``--rounds`` rounds on ``--threads`` threads (default
all cores). Prints the loop's wall time of each, nanoseconds per agent-step and core, their
ratio, and whether every run's positions are the same bit for bit, as a Markdown table.
"""

from __future__ import annotations

import argparse
import platform

import numpy as np

import quadswarm as qs
from quadswarm import packing
from quadswarm.config import build_setup, load_scenario
from quadswarm.simulator import available_cores, simulate_batch


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=64)
    ap.add_argument("--seconds", type=float, default=20.0)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--threads", type=int, default=None)
    ap.add_argument("--pack", type=int, default=None)
    ap.add_argument("--scenario", default="paper-s2")
    args = ap.parse_args()
    threads = args.threads or available_cores()
    sc = load_scenario(args.scenario).with_changes(duration_s=args.seconds)
    setups = [build_setup(sc.with_changes(seed=s)) for s in range(args.runs)]
    m = packing.runs_per_pack(setups, threads, args.pack)
    simulate_batch(setups[:2], threads=1)  # compile or load the loop
    steps = args.runs * setups[0].x0.shape[0] * setups[0].steps()[0]
    print(f"quadswarm {qs.__version__}, Python {platform.python_version()}, {platform.machine()}, "
          f"{available_cores()} cores; {args.runs} {args.scenario} runs of {args.seconds:g} s, "
          f"{m} side by side, {threads} threads\n")
    print("| round | one by one [s] | side by side [s] | ns per agent-step and core, one by one "
          "/ side by side | ratio | positions |")
    print("|---|---|---|---|---|---|")
    for r in range(args.rounds):
        alone = simulate_batch(setups, threads=threads, pack=1)
        packed = simulate_batch(setups, threads=threads, pack=args.pack)
        ta, tp = (res[0].wall_time_s * args.runs for res in (alone, packed))
        same = all(np.array_equal(a.dataset.position, b.dataset.position)
                   for a, b in zip(alone, packed, strict=True))
        per = [t * threads / steps * 1e9 for t in (ta, tp)]
        print(f"| {r + 1} | {ta:.3f} | {tp:.3f} | {per[0]:.0f} / {per[1]:.0f} | {tp / ta:.3f} | "
              f"{'bit for bit' if same else 'DIFFER'} |", flush=True)


if __name__ == "__main__":
    main()
