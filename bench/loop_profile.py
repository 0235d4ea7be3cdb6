"""Where the simulation loop's time goes, by compiled function: a ``perf`` profile of its code.

Usage::

    python bench/loop_profile.py [--frequency 5000] [--repeats 20] [CASE ...]

CASE is a preset (``paper-s1``: its whole flight), ``PRESET:SECONDS``, or
``batch:RUNS:SECONDS`` (that many paper-s2 runs with ±30 % mass and inertia draws on all
cores, metrics only), each optionally with ``+LAYOUT`` (``batch:64:20+lanes``: the
scenario's ``state_layout``); default ``paper-s1 batch:64:20``. Needs Linux ``perf`` (and the
permission to sample one's own processes).

The loop is one compiled function (``simulator.run_range``) with the rest inlined into it,
and perf cannot name code that numba made at run time. So a child process runs each case
once (compiling it or loading it from the cache), keeps the machine code of every compiled
loop (the ELF object numba links) and where it was loaded, then runs the case ``--repeats``
times under ``perf record``. The parent maps every sample that fell into a loop's code to the
symbol of the object around it: the loop's own body (``run_range``), or one of the functions
LLVM left as calls (the powers in lanes, the RK4 step, the controller's step, ...). It prints
a Markdown table per case: each function's share of the loop's samples and its CPU time per
agent-step (samples / frequency / agent-steps, the first flight's agent-steps counted too: perf
samples it as well), then the loop's share of all samples of the
process. The figures are the machine's own cost model: with both cores busy (a batch) each
agent-step costs more than on one.
"""

from __future__ import annotations

import argparse
import bisect
import collections
import json
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

from perf_functions import dotted  # bench/ is on sys.path when run as a script
from revision import ROOT, describe, print_table

CHILD = r"""
import json, sys
import numba.core.codegen as codegen
import quadswarm as qs
from quadswarm import simulator
from quadswarm.config import build_setup

kept = {}
original = codegen.CPUCodeLibrary._set_compiled_object


def keep(self, value):  # the object loaded from the cache; numba drops it once linked
    kept[id(self)] = value
    original(self, value)


codegen.CPUCodeLibrary._set_compiled_object = keep
DRAWS = {"random_mass": [-0.3, 0.3], "random_inertia": [-0.3, 0.3]}
case, repeats, where = sys.argv[1], int(sys.argv[2]), sys.argv[3]
spec, _, layout = case.partition("+")
laid = {"state_layout": layout} if layout else {}
name, *rest = spec.split(":")
scenario = qs.load_scenario("paper-s2" if name == "batch" else name)
agents = build_setup(scenario).x0.shape[0]


def fly():
    if name == "batch":
        runs, seconds = int(rest[0]), float(rest[1])
        b = qs.run_batch("paper-s2", range(runs), keep_datasets=False, duration_s=seconds,
                         uncertainty=DRAWS, **laid)
        steps = runs * int(round(seconds / scenario.dt_s)) * agents
        return float(b.metrics["wall_time_s"].sum()), steps
    changes = {"duration_s": float(rest[0])} if rest else {}
    r = qs.run(scenario, **changes, **laid)
    return r.wall_time_s, int(round(r.scenario.duration_s / r.scenario.dt_s)) * agents


_, warm_steps = fly()  # compiles or loads the loop; perf samples this flight too
loops = []
for k, cres in enumerate(simulator.run_range.overloads.values()):
    lib = cres.library
    obj = kept.get(id(lib)) or lib._get_compiled_object()
    path = f"{where}/loop-{k}.o"
    with open(path, "wb") as f:
        f.write(obj)
    loops.append({"object": path, "symbol": cres.fndesc.llvm_func_name,
                  "address": lib.get_pointer_to_function(cres.fndesc.llvm_func_name)})
with open(f"{where}/loops.json", "w") as f:
    json.dump(loops, f)
print("ready", flush=True)
wall = steps = 0
for _ in range(repeats):
    w, s = fly()
    wall, steps = wall + w, steps + s
with open(f"{where}/timing.json", "w") as f:
    json.dump({"loop_wall_s": wall, "agent_steps": steps, "sampled_agent_steps":
               steps + warm_steps}, f)
"""


def short(symbol: str) -> str:
    """The last two parts of a numba symbol's dotted name (``simulator.rk4_step``), the
    ``<locals>`` of an overload's implementation left out."""
    parts = [p for p in dotted(symbol).split(".") if not p.startswith("_3clocals_3e")]
    return ".".join(parts[-2:])


def symbols(obj: str, anchor: str) -> tuple[int, list[tuple[int, int, str]]]:
    """(offset of ``anchor`` in its section, [(offset, size, name)] of the functions in that
    section), from ``readelf -sW``."""
    table = subprocess.run(["readelf", "-sW", obj], capture_output=True, text=True,
                           check=True).stdout
    rows = []
    for line in table.splitlines():
        cols = line.split()
        if len(cols) == 8 and cols[3] == "FUNC" and cols[6].isdigit():
            rows.append((cols[6], int(cols[1], 16), int(cols[2]), cols[7]))
    section = next(r[0] for r in rows if r[3] == anchor)
    start = next(r[1] for r in rows if r[3] == anchor)
    return start, sorted((o, s, n) for sec, o, s, n in rows if sec == section and s > 0)


def profile(case: str, repeats: int, frequency: int, work: Path) -> tuple[dict, int, int, dict]:
    """Run ``case`` under perf; (samples by function, samples in loops, all samples, timing)."""
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src")}
    data = work / "perf.data"
    done = subprocess.run(["perf", "record", "-q", "-F", str(frequency), "-o", str(data), "--",
                           sys.executable, "-c", CHILD, case, str(repeats), str(work)],
                          env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    if done.returncode or not (work / "timing.json").exists():
        sys.exit(f"{case}: perf record or the child failed (perf_event_paranoid may forbid "
                 f"sampling):\n{done.stderr[-2000:]}")
    ips = subprocess.run(["perf", "script", "-i", str(data), "-F", "ip"], capture_output=True,
                         text=True, check=True).stdout.split()
    ranges = []
    for loop in json.loads((work / "loops.json").read_text()):
        start, funcs = symbols(loop["object"], loop["symbol"])
        base = loop["address"] - start
        ranges.extend((base + o, base + o + s, short(n)) for o, s, n in funcs)
    ranges.sort()
    lows = [r[0] for r in ranges]
    counts: collections.Counter[str] = collections.Counter()
    for text in ips:
        ip = int(text, 16)
        k = bisect.bisect_right(lows, ip) - 1
        if k >= 0 and ip < ranges[k][1]:
            counts[ranges[k][2]] += 1
    timing = json.loads((work / "timing.json").read_text())
    return counts, sum(counts.values()), len(ips), timing


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("cases", nargs="*", default=["paper-s1", "batch:64:20"])
    parser.add_argument("--frequency", type=int, default=5000, help="samples a second")
    parser.add_argument("--repeats", type=int, default=20, help="runs of a case sampled")
    parser.add_argument("--top", type=int, default=14, help="functions listed per case")
    args = parser.parse_args()
    missing = [tool for tool in ("perf", "readelf") if shutil.which(tool) is None]
    if missing:
        sys.exit(f"bench/loop_profile.py needs {' and '.join(missing)} on PATH")
    command = "python bench/loop_profile.py " + " ".join(
        [f"--frequency {args.frequency} --repeats {args.repeats}", *args.cases])
    for case in args.cases:
        with tempfile.TemporaryDirectory(prefix="quadswarm-profile-") as tmp:
            counts, in_loops, total, timing = profile(case, args.repeats, args.frequency,
                                                      Path(tmp))
        if not in_loops:
            sys.exit(f"{case}: no sample fell into the loop's code")
        ns = 1e9 / args.frequency / timing["sampled_agent_steps"]
        rows = [f"| `{name}` | {100 * c / in_loops:.1f} % | {c * ns:.0f} |"
                for name, c in counts.most_common(args.top)]
        rest = in_loops - sum(c for _, c in counts.most_common(args.top))
        if rest:
            rows.append(f"| (the others) | {100 * rest / in_loops:.1f} % | {rest * ns:.0f} |")
        rows.append(f"| **the loop** | {100 * in_loops / total:.1f} % of the process's "
                    f"samples | {in_loops * ns:.0f} |")
        print(f"{case} on {describe()}, loop wall time {timing['loop_wall_s']:.3f} s over "
              f"{timing['agent_steps']} agent-steps:")
        print_table(command, ("compiled function", "share of the loop's samples",
                              "CPU ns per agent-step"), rows)
        print()


if __name__ == "__main__":
    main()
