"""Machine arguments of every compiled function of the simulation loop, from its LLVM IR.

Usage::

    python bench/call_arguments.py [--controller abrinftsmc] [--min 20]

numba passes a bundle (a NamedTuple) as its flattened members and each array as 7 (1-D) to
11 (3-D) machine words; a call stores all of them, read or not. This compiles the loop for
paper-s1 into a private, empty compile cache (cached code has no IR to read, so it takes as
long as a first compile), then prints each function's argument count, most first, as a
Markdown table. A function LLVM inlined into its caller has no entry of its own.
"""

from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
import tempfile

CHILD = r"""
import re, sys
import quadswarm as qs
from quadswarm.simulator import run_range
qs.run("paper-s1", controller=sys.argv[1], duration_s=0.01)
ir = run_range.inspect_llvm(next(iter(run_range.signatures)))
for line in ir.splitlines():
    if line.startswith("define"):
        name = re.search(r"@(\S+?)\(", line).group(1)
        print(line.count(",") + 1, name)
"""


def _readable(mangled: str) -> str:
    """quadswarm.module.function from numba's mangled name (``_ZN9quadswarm9simulator...``)."""
    parts, rest = [], mangled.removeprefix("cfunc.").removeprefix("_ZN")
    while (m := re.match(r"(\d+)", rest)) and len(parts) < 4:
        n = int(m.group(1))
        parts.append(rest[len(m.group(1)):len(m.group(1)) + n])
        rest = rest[len(m.group(1)) + n:]
    return ".".join(parts) or mangled[:60]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--controller", default="abrinftsmc")
    parser.add_argument("--min", type=int, default=20, help="omit functions with fewer")
    a = parser.parse_args()
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "QUADSWARM_CACHE_DIR": cache, "NUMBA_DISABLE_JIT": "0"}
        out = subprocess.run([sys.executable, "-c", CHILD, a.controller], env=env,
                             capture_output=True, text=True, check=True).stdout
    rows = sorted(((int(n), name) for n, name in (line.split(" ", 1)
                                                   for line in out.splitlines())), reverse=True)
    print(f"paper-s1, controller {a.controller}\n")
    print("| function | machine arguments |\n|---|---|")
    for n, name in rows:
        if n >= a.min and not name.startswith(("cfunc.", "_ZN7cpython")):
            print(f"| {_readable(name)} | {n} |")


if __name__ == "__main__":
    main()
