"""What the compiled loop holds for one run: the size of each of its stacked bundles.

Usage::

    python bench/loop_memory.py [SCENARIO ...]

For each scenario (default: paper-s1, paper-s2, grid-1000), builds the loop's arguments for
one run as ``quadswarm.simulate`` does (``simulator._loop_args``: the inputs, the live state,
the records, the loop's scratch) and prints their sizes in KiB, one Markdown table. Nothing
is compiled or flown.
"""

from __future__ import annotations

import argparse

import numpy as np

import quadswarm as qs
from quadswarm import simulator


def nbytes(bundle: tuple) -> int:
    """Bytes of every array of a (nested) bundle."""
    return sum(nbytes(v) if isinstance(v, tuple) else np.asarray(v).nbytes for v in bundle)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenarios", nargs="*", default=["paper-s1", "paper-s2", "grid-1000"])
    a = ap.parse_args()
    print(f"`python bench/loop_memory.py {' '.join(a.scenarios)}`: KiB per run\n")
    print("| scenario | agents | inputs | live state | records | scratch (`LoopWork`) |")
    print("|---|---|---|---|---|---|")
    for name in a.scenarios:
        setup = qs.build_setup(qs.load_scenario(name))
        sizes = [nbytes(b) / 1024 for b in simulator._loop_args([setup])]
        print(f"| {name} | {setup.x0.shape[0]} | " + " | ".join(f"{s:.1f}" for s in sizes) + " |")


if __name__ == "__main__":
    main()
