"""A batch's Python work per run, outside the compiled loop: this checkout against a baseline
revision, the trees in turn.

Usage::

    python bench/batch_setup.py --baseline 9b18904 [--rounds 2] [--seeds 32]

For 100 s of paper-s2 with ±30 % mass and inertia draws at a 10 Hz record, each tree (in its
own child process) times ``build_setup`` over ``--seeds`` seeds and the making of each run's
results (dataset, metrics) from simulated runs, best of 7. Prints one Markdown table.
"""

from __future__ import annotations

import argparse
import os
import tempfile
from pathlib import Path

from revision import (  # bench/ is on sys.path when run as a script
    ROOT,
    describe,
    extract,
    run_child,
)

CHILD = r"""
import json, sys, time
import quadswarm as qs
from quadswarm import api
from quadswarm.config import build_setup
from quadswarm.simulator import simulate_batch
n = int(sys.argv[1])
mc = qs.load_scenario("paper-s2").with_changes(
    record_period_s=0.1, uncertainty={"random_mass": [-0.3, 0.3], "random_inertia": [-0.3, 0.3]})
scs = [mc.with_changes(seed=s) for s in range(n)]
sims = simulate_batch([build_setup(c) for c in scs])
setup = results = float("inf")
for _ in range(7):
    t0 = time.perf_counter()
    for c in scs:
        build_setup(c)
    setup = min(setup, (time.perf_counter() - t0) / n)
    t0 = time.perf_counter()
    for c, s in zip(scs, sims):
        api._finish(c, "abrinftsmc", s)
    results = min(results, (time.perf_counter() - t0) / n)
print(json.dumps({"setup": setup, "results": results}))
"""


def child(src: Path, work: Path, seeds: int) -> dict[str, float]:
    return run_child(src, work / "cache", CHILD, str(seeds), cwd=work)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--baseline", required=True, help="git revision to compare with")
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--seeds", type=int, default=32)
    a = ap.parse_args()
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        work = [Path(tmp) / "a", Path(tmp) / "b"]
        for w in work:
            w.mkdir()
        srcs = [extract(a.baseline, work[0]), ROOT / "src"]
        labels = [f"baseline {a.baseline}", f"this tree ({describe()})"]
        for r in range(a.rounds):
            for k in range(2):
                got = child(srcs[k], work[k], a.seeds)
                rows.append(f"| {labels[k]}, round {r + 1} | {got['setup'] * 1e3:.2f} | "
                            f"{got['results'] * 1e3:.2f} |")
    print(f"`python bench/batch_setup.py --baseline {a.baseline} --rounds {a.rounds} "
          f"--seeds {a.seeds}`, load {os.getloadavg()[0]:.1f} at the end\n")
    print("| tree | build_setup [ms per run] | results [ms per run] |\n|---|---|---|")
    print("\n".join(rows))


if __name__ == "__main__":
    main()
