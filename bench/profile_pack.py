"""A long packed batch to sample with ``perf``, with numba's functions named for it.

Usage::

    python bench/profile_pack.py [--seconds 1500] [--runs 8] [--layout rows|lanes] [--agents N] &
    # when it prints its process id:
    perf record -F 4000 -p PID -o perf.data -- sleep 8
    perf report -i perf.data --no-children --sort sym | python bench/perf_functions.py

Flies ``--runs`` paper-s2 runs (one pack of 8 by default) for ``--seconds`` of flight on one
thread, in the state layout ``--layout`` (default the scenario's, rows), all in one pack
(``pack=runs``); with ``--agents N``, one run of ``grid-1000``'s lattice of N agents instead
(1 Hz record), ``--seconds`` of flight. Before the long flight it writes
``/tmp/perf-PID.map``, the map in which ``perf`` looks up the names of JIT code: every
function the compiled loop's libraries define, at the address the JIT engine gives it, each
reaching up to the next one (perf needs a size; the last gets 4 KiB). Without the map perf
reports numba's code as anonymous ``[JIT]`` addresses. ``bench/perf_functions.py`` shortens
perf's report to one line per function.
"""

from __future__ import annotations

import argparse
import os
import time

from numba.core.registry import cpu_target
from team_scaling import lattice_team  # bench/ is on sys.path when run as a script

from quadswarm.config import build_setup, load_scenario
from quadswarm.simulator import simulate, simulate_batch


def write_perf_map() -> int:
    """Write /tmp/perf-PID.map for the JIT code loaded so far; returns how many functions."""
    engine = cpu_target.target_context.codegen()._engine
    found = []
    for name in engine._defined_symbols:
        try:
            address = engine.get_function_address(name)
        except Exception:  # noqa: BLE001 - a symbol that is not a function
            continue
        if address:
            found.append((address, name))
    found.sort()
    ends = [a for a, _ in found[1:]] + [found[-1][0] + 4096]
    with open(f"/tmp/perf-{os.getpid()}.map", "w") as out:
        for (address, name), end in zip(found, ends, strict=True):
            out.write(f"{address:x} {min(end - address, 1 << 20):x} {name}\n")
    return len(found)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=1500.0)
    ap.add_argument("--runs", type=int, default=8)
    ap.add_argument("--layout", choices=("rows", "lanes"), default="rows")
    ap.add_argument("--agents", type=int, default=0, help="a lattice team of N agents instead")
    args = ap.parse_args()
    if args.agents:
        return team(args)
    sc = load_scenario("paper-s2").with_changes(duration_s=args.seconds, record_period_s=1.0,
                                                state_layout=args.layout)
    setups = [build_setup(sc.with_changes(seed=s)) for s in range(args.runs)]
    warm = build_setup(sc.with_changes(duration_s=0.01))
    simulate_batch([warm, warm], threads=1)  # compile or load the loop (a pack: the same types)
    print(f"{write_perf_map()} functions mapped; process id {os.getpid()}", flush=True)
    t = time.perf_counter()
    simulate_batch(setups, threads=1, pack=args.runs)
    print(f"flown in {time.perf_counter() - t:.1f} s", flush=True)


def team(args: argparse.Namespace) -> None:
    """The long flight of one lattice team of ``args.agents`` agents."""
    sc = lattice_team(args.agents, duration_s=args.seconds, record_period_s=1.0,
                      state_layout=args.layout)
    simulate(build_setup(sc.with_changes(duration_s=0.01)))  # compile or load the loop
    setup = build_setup(sc)
    print(f"{write_perf_map()} functions mapped; process id {os.getpid()}", flush=True)
    wall = simulate(setup).wall_time_s
    steps = setup.steps()[0]
    print(f"flown in {wall:.1f} s: {wall / (steps * args.agents) * 1e9:.0f} ns per agent-step",
          flush=True)


if __name__ == "__main__":
    main()
