"""Shorten ``perf report --sort sym`` to one line per function: share and dotted name.

Usage::

    perf report -i perf.data --no-children --sort sym | python bench/perf_functions.py [--top 14]

numba's symbols carry the whole mangled signature of their specialization (thousands of
characters for the simulation loop); this keeps the share and the function's dotted name
(``quadswarm.simulator.rk4_step``) of the first ``--top`` functions; the rest is dropped.
"""

from __future__ import annotations

import argparse
import re
import sys

LINE = re.compile(r"\s*([\d.]+%)\s+\[.\]\s+(\S+)")


def dotted(symbol: str) -> str:
    """The dotted name of an Itanium-mangled ``_ZN<len><name>...`` symbol (else as it is)."""
    if not symbol.startswith("_ZN"):
        return symbol
    rest, parts = symbol[3:], []
    while rest[:1].isdigit():
        digits = re.match(r"\d+", rest).group()
        size = int(digits)
        parts.append(rest[len(digits):len(digits) + size])
        rest = rest[len(digits) + size:]
    return ".".join(parts) or symbol


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--top", type=int, default=14, help="lines to print")
    args = ap.parse_args()
    shown = 0
    for line in sys.stdin:
        m = LINE.match(line)
        if m and shown < args.top:
            print(f"{m.group(1):>7} {dotted(m.group(2))}")
            shown += 1


if __name__ == "__main__":
    main()
