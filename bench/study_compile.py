"""A study's loops compiled in a fresh environment: one after another, against in worker
processes at once (quadswarm.warmup.compile_loops), in turn within one invocation.

Usage::

    python bench/study_compile.py [--controllers abrinftsmc,pcfsmc,drfc,pid] [--jobs 2]
                                  [--rounds 1]

Each measurement is a fresh process with its own empty compile cache that compiles the loops of
paper-s1 for the controllers (what `quadswarm reproduce` needs: its scenarios share them) and
then loads them all, as the flights do: "one after another" compiles them in that process
(`simulator.compile_loop`, what the flights did before), "at once" calls
`warmup.compile_loops` with ``--jobs`` workers first. Prints one Markdown table of wall times.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from revision import print_table  # bench/ is on sys.path when run as a script

SCRIPT = """
import sys, time
from quadswarm import config, simulator, warmup
names = sys.argv[2].split(",")
flights = [(config.load_scenario("paper-s1"), name) for name in names]
if sys.argv[1] == "at once":
    print("handed out:", ", ".join(warmup.compile_loops(flights, jobs=int(sys.argv[3]))))
for sc, name in flights:
    t0 = time.perf_counter()
    simulator.compile_loop(config.build_setup(sc, name))
    print(f"{name} {time.perf_counter() - t0:.1f} s")
"""


def measure(mode: str, names: str, jobs: int) -> tuple[float, str]:
    """(wall time [s], each loop's compile or load in the measuring process)."""
    with tempfile.TemporaryDirectory() as tmp:
        env = {**os.environ, "QUADSWARM_CACHE_DIR": str(Path(tmp) / "cache")}
        t0 = time.perf_counter()
        out = subprocess.run([sys.executable, "-c", SCRIPT, mode, names, str(jobs)], env=env,
                             capture_output=True, text=True)
        if out.returncode:
            sys.exit(f"{mode} failed:\n{out.stderr}")
        return time.perf_counter() - t0, ", ".join(out.stdout.split("\n")[:-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--controllers", default="abrinftsmc,pcfsmc,drfc,pid")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--rounds", type=int, default=1)
    a = ap.parse_args()
    rows = []
    for r in range(a.rounds):
        for mode in ("one after another", "at once"):
            wall, loops = measure(mode, a.controllers, a.jobs)
            rows.append(f"| {r + 1} | {mode} | {wall:.1f} | {loops} |")
    print_table(f"python bench/study_compile.py --controllers {a.controllers} --jobs {a.jobs}",
                ("round", "loops compiled", "wall time, import to all loaded [s]",
                 "then, loop by loop"), rows)


if __name__ == "__main__":
    main()
