"""Time `quadswarm reproduce` (first and later run) and measure its output, for this checkout
and, in the same invocation, for a baseline revision.

Usage::

    python bench/reproduce_timing.py --baseline c8d6448

Each tree runs `reproduce` twice with its own empty compilation cache: the first run includes
the numba compilation, the second is warm. Prints one Markdown table.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from revision import (  # bench/ is on sys.path when run as a script
    ROOT,
    describe,
    extract,
    print_table,
    tree_env,
)


def _size(path: Path) -> int:
    return sum(p.stat().st_size for p in path.rglob("*") if p.is_file())


def measure(src: Path, work: Path, label: str) -> list[str]:
    env = {**tree_env(src, work / "cache"), "MPLBACKEND": "Agg"}
    rows = []
    for attempt in ("first run", "later run"):
        out = work / f"out-{attempt.split()[0]}"
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-m", "quadswarm.cli", "reproduce", "--out", str(out)],
                       env=env, check=True, capture_output=True, cwd=work)
        wall = time.perf_counter() - t0
        report = (out / "report.html").stat().st_size
        rows.append(f"| {label} | {attempt} | {wall:.1f} | {report / 1e6:.1f} | "
                    f"{_size(out) / 1e6:.0f} |")
    return rows


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--baseline", help="git revision to compare with (e.g. c8d6448)")
    args = ap.parse_args()
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        if args.baseline:
            base = extract(args.baseline, tmp / "baseline")
            (tmp / "b").mkdir()
            rows += measure(base, tmp / "b", f"baseline {args.baseline}")
        (tmp / "c").mkdir()
        rev = describe()
        rows += measure(ROOT / "src", tmp / "c", f"this tree ({rev})")
    option = f" --baseline {args.baseline}" if args.baseline else ""
    print_table(f"python bench/reproduce_timing.py{option}",
                ("tree", "run", "wall time [s]", "report.html [MB]", "whole output [MB]"), rows)


if __name__ == "__main__":
    main()
