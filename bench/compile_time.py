"""First-run compile time: this checkout against a baseline revision, in one invocation.

Usage::

    python bench/compile_time.py --baseline c8d6448 [--controllers abrinftsmc,pid] [--rounds 2]

For each tree and controller, a fresh process with an empty compile cache flies paper-s1 for
10 ms (what the first ``quadswarm run`` of a fresh environment waits for, less the writing of
results), then a second process with the cache filled does the same. A batch of two runs
follows in the first process (the baseline compiled a second, parallel loop for it). With
``--rounds N`` the trees take turns N times (each round with fresh caches). Prints one
Markdown table. The machine is shared: only ratios within one invocation mean much.
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

from revision import (  # bench/ is on sys.path when run as a script
    ROOT,
    describe,
    extract,
    machine,
    run_child,
)

CHILD = """
import json, sys, time
t0 = time.perf_counter()
import quadswarm as qs
t1 = time.perf_counter()
qs.run("paper-s1", controller=sys.argv[1], duration_s=0.01)
t2 = time.perf_counter()
qs.run_batch("paper-s1", [1, 2], controller=sys.argv[1], duration_s=0.01)
t3 = time.perf_counter()
print(json.dumps({"import": t1 - t0, "run": t2 - t1, "batch": t3 - t2}))
"""


def child(src: Path, cache: Path, controller: str) -> dict:
    return run_child(src, cache, CHILD, controller, cwd=cache.parent)


def measure(src: Path, work: Path, label: str, controllers: list[str]) -> list[str]:
    rows = []
    for controller in controllers:
        cache = work / f"cache-{controller}"
        cache.mkdir(parents=True)
        first = child(src, cache, controller)
        later = child(src, cache, controller)
        rows.append(f"| {label} | {controller} | {first['import'] + first['run']:.1f} | "
                    f"{first['batch']:.1f} | {later['import'] + later['run']:.1f} |")
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--baseline", help="git revision to compare with (e.g. c8d6448)")
    ap.add_argument("--controllers", default="abrinftsmc,pid")
    ap.add_argument("--rounds", type=int, default=1, help="turns of the trees (default 1)")
    args = ap.parse_args()
    controllers = args.controllers.split(",")
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        trees = [(ROOT / "src", f"this tree ({describe()})")]
        if args.baseline:
            trees.insert(0, (extract(args.baseline, tmp / "baseline"), f"baseline {args.baseline}"))
        for r in range(args.rounds):
            for k, (src, label) in enumerate(trees):
                suffix = f", round {r + 1}" if args.rounds > 1 else ""
                rows += measure(src, tmp / f"{r}-{k}", label + suffix, controllers)
    option = f" --baseline {args.baseline}" if args.baseline else ""
    option += f" --rounds {args.rounds}" if args.rounds > 1 else ""
    print(f"`python bench/compile_time.py{option} --controllers {args.controllers}`, "
          f"{machine()}\n")
    print("| tree | controller | first process: import + first run [s] | then a first batch "
          "[s] | second process: import + run [s] |")
    print("|---|---|---|---|---|")
    print("\n".join(rows))


if __name__ == "__main__":
    main()
