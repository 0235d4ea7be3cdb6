"""What the imperfections of docs/faults.md cost in the compiled loop, measured in one run.

Usage::

    python bench/imperfections.py            # about 2 minutes on 2 cores once compiled
    python bench/imperfections.py --repeats 7
    python bench/imperfections.py --baseline c99ac22   # also paper-s1 with that revision

Prints a Markdown table of loop wall times (best of ``--repeats``, the runs of the cases
interleaved so that a change of the machine's load hits them alike): paper-s1 as it is, and
with every imperfection switched on but without effect (the modelled path, the same numbers),
then paper-s2 and each fault preset, with the ratio to its reference. With ``--baseline REV``
paper-s1 is also timed with that git revision's source tree (in a subprocess, interleaved with
this one's).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
from revision import describe, extract  # bench/ is on sys.path when run as a script

import quadswarm as qs

ZERO = {
    "network": {"loss": {"model": "gilbert-elliott", "rate": 0.0, "mean_burst_length": 3.0},
                "delay": {"periods": 0, "jitter_periods": 0},
                "schedule": [{"from_s": 30.0, "graph": "chain", "pinning": [1.0, 0.0, 0.0]}],
                "dropouts": {"rate_per_s": 0.0, "mean_outage_s": 1.0}},
    "sensors": {"position": {"sigma": 0.0}},
    "faults": {"rotors": [{"agent": 1, "rotor": 1, "from_s": 10.0, "effectiveness": 1.0}],
               "agents_lost": [{"agent": 3, "at_s": 1000.0}]},
    "ground": {"height_m": -0.04},
}
"""Every imperfection on, none with an effect (tests/test_imperfections.py: the same run)."""

PRESETS = ("paper-s2-rotor-fault", "paper-s2-packet-loss", "paper-s2-delay", "paper-s2-noise",
           "paper-s2-switching", "paper-s2-agent-loss")


CHILD = """
import json, quadswarm as qs
qs.run("paper-s1", duration_s=0.01)
print(json.dumps(qs.run("paper-s1").wall_time_s))
"""


def baseline(src: Path) -> float:
    """paper-s1's loop wall time with the package in ``src`` (a fresh process)."""
    env = {**os.environ, "PYTHONPATH": src}
    out = subprocess.run([sys.executable, "-c", CHILD], check=True, capture_output=True,
                         text=True, env=env, cwd=src)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5, help="runs per case (best is kept)")
    ap.add_argument("--baseline", help="git revision to time paper-s1 with (e.g. c99ac22)")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        base = extract(args.baseline, Path(tmp)) if args.baseline else None
        best = measure(args.repeats, base)
    print(f"\nquadswarm {qs.__version__} ({describe()}), Python {platform.python_version()}, "
          f"{platform.machine()}, {os.cpu_count()} cores, best of {args.repeats}\n")
    print("| case (100 s at 1 ms) | loop wall time | ratio |\n|---|---|---|")
    for name, t in best.items():
        ref = best["paper-s1" if name.startswith("paper-s1") else "paper-s2"]
        print(f"| {name} | {t:.3f} s | {t / ref:.2f} |")


def measure(repeats: int, base: Path | None) -> dict[str, float]:
    """Best loop wall time [s] of each case, and of paper-s1 with ``base`` (a src tree)."""
    s1 = qs.load_scenario("paper-s1")
    cases = {"paper-s1": s1, "paper-s1, every imperfection on without effect":
             s1.with_changes(**ZERO), "paper-s2": qs.load_scenario("paper-s2")}
    cases |= {p: qs.load_scenario(p) for p in PRESETS}
    for sc in cases.values():  # compile or load outside the timing
        qs.run(sc, duration_s=0.01)
    best = {name: np.inf for name in cases}
    key = "paper-s1, the baseline revision"
    if base is not None:
        best[key] = np.inf
        baseline(base)  # its compile, outside the timing
    for _ in range(repeats):
        for name, sc in cases.items():
            best[name] = min(best[name], qs.run(sc).wall_time_s)
        if base is not None:
            best[key] = min(best[key], baseline(base))
    return best


if __name__ == "__main__":
    main()
