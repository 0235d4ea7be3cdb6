"""A large team against the 3-agent batch case, per agent-step, in both state layouts.

Usage::

    python bench/team_scaling.py [--agents 1000] [--runs 64] [--seconds 10] [--rounds 3]
                                 [--sizes 64,256,1024,2025] [--only-sizes]

Issue 13's target: the cost per agent-step of a run of ``--agents`` agents (``grid-1000``, a
4-neighbour lattice, 10 s at 1 ms) within 1.2× of the 3-agent batch case (``--runs``
paper-s2 runs of the same flight time, ±30 % mass and inertia, on one thread and packed as by
default: a single run is one thread's work too). Both are flown in turn, round after round,
in rows and in lanes, and each figure is the best of its ``--rounds`` rounds (the loop's
wall time), so that neither side is favoured by the machine's noise. With ``--sizes``, then
the same lattice at each of those team sizes in rows for 2 s (best of the rounds, in turn):
the cost per agent-step against the team's size (``--only-sizes``: that table alone). Prints
Markdown.
"""

from __future__ import annotations

import argparse

from revision import machine  # bench/ is on sys.path when run as a script
from run_benchmarks import load_mc_scenario

import quadswarm as qs
from quadswarm.config import build_setup
from quadswarm.simulator import simulate, simulate_batch

LAYOUTS = ("rows", "lanes")


def lattice_team(n: int, **changes) -> qs.Scenario:
    """``grid-1000``'s lattice with ``n`` agents, and ``changes``."""
    grid = qs.load_scenario("grid-1000")
    return grid.with_changes(formation={**grid.formation.model_dump(), "n_agents": n},
                             **changes)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--agents", type=int, default=1000)
    ap.add_argument("--runs", type=int, default=64)
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--sizes", default="", help="comma-separated team sizes (default none)")
    ap.add_argument("--only-sizes", action="store_true",
                    help="only the team sizes' table, not the team against the batch")
    args = ap.parse_args()
    if args.only_sizes and not args.sizes:
        ap.error("--only-sizes needs --sizes")
    if args.only_sizes:
        simulate(build_setup(lattice_team(64, duration_s=0.01)))  # compile or load the loop
        return sizes_table([int(v) for v in args.sizes.split(",")], args.rounds)
    grid = lattice_team(args.agents, duration_s=args.seconds)
    mc = load_mc_scenario().with_changes(duration_s=args.seconds)
    team, batch = {}, {}
    for layout in LAYOUTS:
        team[layout] = build_setup(grid.with_changes(state_layout=layout))
        batch[layout] = [build_setup(mc.with_changes(seed=s, state_layout=layout))
                         for s in range(args.runs)]
        simulate(build_setup(grid.with_changes(state_layout=layout, duration_s=0.01)))
        simulate_batch(batch[layout][:2], threads=1)  # compile or load both loops
    best = {}
    for r in range(args.rounds):
        for layout in LAYOUTS:
            t_team = simulate(team[layout]).wall_time_s
            t_batch = sum(res.wall_time_s for res in simulate_batch(batch[layout], threads=1))
            for key, t in (((layout, "team"), t_team), ((layout, "batch"), t_batch)):
                best[key] = min(best.get(key, t), t)
            print(f"round {r + 1}, {layout}: team {t_team:.2f} s, batch {t_batch:.2f} s",
                  flush=True)
    steps = round(args.seconds / grid.dt_s)
    agents = {"team": args.agents, "batch": 3 * args.runs}
    per = {key: t / (agents[key[1]] * steps) * 1e9 for key, t in best.items()}  # ns
    print(f"\n{machine()}\n\n| layout | {args.agents} agents [ns per agent-step] | 3-agent batch, "
          f"{args.runs} runs, one thread [ns] | ratio |\n|---|---|---|---|")
    for layout in LAYOUTS:
        team_ns, batch_ns = per[layout, "team"], per[layout, "batch"]
        print(f"| {layout} | {team_ns:.0f} | {batch_ns:.0f} | {team_ns / batch_ns:.2f} |")
    print(f"\n{args.agents} agents in lanes against the batch in rows (the default): "
          f"{per['lanes', 'team'] / per['rows', 'batch']:.2f}")
    if args.sizes:
        sizes_table([int(v) for v in args.sizes.split(",")], args.rounds)


def sizes_table(sizes: list[int], rounds: int) -> None:
    """Print the cost per agent-step of the lattice at each team size (rows, 2 s)."""
    setups = {n: build_setup(lattice_team(n, duration_s=2.0, state_layout="rows"))
              for n in sizes}
    best: dict[int, float] = {}
    for _ in range(rounds):
        for n, setup in setups.items():
            ns = simulate(setup).wall_time_s / (n * setup.steps()[0]) * 1e9
            best[n] = min(best.get(n, ns), ns)
    print("\n| agents | ns per agent-step | against the smallest |\n|---|---|---|")
    for n in sizes:
        print(f"| {n} | {best[n]:.0f} | {best[n] / best[sizes[0]]:.2f} |")


if __name__ == "__main__":
    main()
