"""Packs of different sizes, in rows and in lanes: a batch of paper-s2 runs flown in turn.

Usage::

    python bench/pack_sizes.py [--runs 128] [--seconds 10] [--threads N] [--rounds 4]
                               [--packs 8,32]

Builds ``--runs`` setups of paper-s2 (±30 % mass and inertia, each seed its own wind) over
``--seconds`` in each state layout and flies them with :func:`quadswarm.simulate_batch` in
packs of each size of ``--packs`` (``pack=``), every layout and size in turn for ``--rounds``
rounds on ``--threads`` threads (default all cores). Prints each round's wall times, then the
best of the rounds as nanoseconds per agent-step of one core and the ratios of each pack size
to the first, as Markdown.
"""

from __future__ import annotations

import argparse
import time

from quadswarm.config import build_setup, load_scenario
from quadswarm.simulator import available_cores, simulate_batch

LAYOUTS = ("rows", "lanes")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=128)
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--threads", type=int, default=None)
    ap.add_argument("--rounds", type=int, default=4)
    ap.add_argument("--packs", default="8,32")
    a = ap.parse_args()
    threads = a.threads or available_cores()
    packs = [int(p) for p in a.packs.split(",")]
    setups = {}
    for layout in LAYOUTS:
        sc = load_scenario("paper-s2").with_changes(duration_s=a.seconds, state_layout=layout)
        setups[layout] = [build_setup(sc.with_changes(seed=s)) for s in range(a.runs)]
        simulate_batch(setups[layout][:2], threads=1)  # compile or load the loop
    steps = a.runs * setups["rows"][0].x0.shape[0] * setups["rows"][0].steps()[0]
    cases = [(layout, p) for layout in LAYOUTS for p in packs]
    print(f"{a.runs} paper-s2 runs of {a.seconds:g} s on {threads} threads\n")
    print("| round | " + " | ".join(f"{lay}, packs of {p} [s]" for lay, p in cases) + " |")
    print("|---" * (len(cases) + 1) + "|")
    best = {}
    for r in range(a.rounds):
        cells = []
        for layout, p in cases:
            t = time.perf_counter()
            simulate_batch(setups[layout], threads=threads, pack=p)
            t = time.perf_counter() - t
            best[layout, p] = min(best.get((layout, p), float("inf")), t)
            cells.append(f"{t:.3f}")
        print(f"| {r + 1} | " + " | ".join(cells) + " |", flush=True)
    print("\n| layout | pack | best: ns per agent-step and core | against packs of "
          f"{packs[0]} |\n|---|---|---|---|")
    for layout, p in cases:
        ns = best[layout, p] * threads / steps * 1e9
        print(f"| {layout} | {p} | {ns:.0f} | {best[layout, p] / best[layout, packs[0]]:.3f} |")


if __name__ == "__main__":
    main()
