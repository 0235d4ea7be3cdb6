"""A large team against the 3-agent batch case, per agent-step, in both state layouts.

Usage::

    python bench/team_scaling.py [--agents 1000] [--runs 64] [--seconds 10] [--rounds 3]
                                 [--sizes 64,256,1024,2025]

Issue 13's target: the cost per agent-step of a run of ``--agents`` agents (``grid-1000``, a
4-neighbour lattice, 10 s at 1 ms) within 1.2× of the 3-agent batch case (``--runs``
paper-s2 runs of the same flight time, ±30 % mass and inertia, on one thread and packed as by
default: a single run is one thread's work too). Both are flown in turn, round after round,
in rows and in lanes, and each figure is the best of its ``--rounds`` rounds (the loop's
wall time), so that neither side is favoured by the machine's noise. With ``--sizes``, then
the same lattice at each of those team sizes in rows for 2 s (best of the rounds, in turn):
the cost per agent-step against the team's size. Prints Markdown.
"""

from __future__ import annotations

import argparse

import quadswarm as qs
from quadswarm.config import build_setup
from quadswarm.simulator import simulate, simulate_batch

LAYOUTS = ("rows", "lanes")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--agents", type=int, default=1000)
    ap.add_argument("--runs", type=int, default=64)
    ap.add_argument("--seconds", type=float, default=10.0)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--sizes", default="", help="comma-separated team sizes (default none)")
    args = ap.parse_args()
    grid = qs.load_scenario("grid-1000")
    grid = grid.with_changes(formation={**grid.formation.model_dump(), "n_agents": args.agents},
                             duration_s=args.seconds)
    mc = qs.load_scenario("paper-s2").with_changes(
        duration_s=args.seconds, record_period_s=0.1,
        uncertainty={"random_mass": [-0.3, 0.3], "random_inertia": [-0.3, 0.3]})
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
    print(f"\n| layout | {args.agents} agents [ns per agent-step] | 3-agent batch, "
          f"{args.runs} runs, one thread [ns] | ratio |\n|---|---|---|---|")
    for layout in LAYOUTS:
        per_team = best[layout, "team"] / (args.agents * steps) * 1e9
        per_batch = best[layout, "batch"] / (3 * args.runs * steps) * 1e9
        print(f"| {layout} | {per_team:.0f} | {per_batch:.0f} | {per_team / per_batch:.2f} |")
    rows_batch = best["rows", "batch"] / (3 * args.runs * steps) * 1e9
    lanes_team = best["lanes", "team"] / (args.agents * steps) * 1e9
    print(f"\n{args.agents} agents in lanes against the batch in rows (the default): "
          f"{lanes_team / rows_batch:.2f}")
    if args.sizes:
        sizes_table(grid, [int(v) for v in args.sizes.split(",")], args.rounds)


def sizes_table(grid: qs.Scenario, sizes: list[int], rounds: int) -> None:
    """Print the cost per agent-step of the lattice at each team size (rows, 2 s)."""
    setups = {n: build_setup(grid.with_changes(
        formation={**grid.formation.model_dump(), "n_agents": n}, duration_s=2.0,
        state_layout="rows")) for n in sizes}
    best: dict[int, float] = {}
    for _ in range(rounds):
        for n, setup in setups.items():
            per = simulate(setup).wall_time_s / (n * round(2.0 / grid.dt_s)) * 1e9
            best[n] = min(best.get(n, per), per)
    print("\n| agents | ns per agent-step | against the smallest |\n|---|---|---|")
    for n in sizes:
        print(f"| {n} | {best[n]:.0f} | {best[n] / best[sizes[0]]:.2f} |")


if __name__ == "__main__":
    main()
