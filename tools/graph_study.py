"""The graph study of docs/graphs.md: on which communication graphs each controller flies,
under each information model.

Usage::

    python tools/graph_study.py                  # the whole study: docs/graphs.md, its figure
    python tools/graph_study.py --quick --out D  # N <= 6 only, everything into D (smoke test)

Graph families (``FAMILIES``): one-way and two-way chains, one-way and two-way rings, a
two-way star, a random recursive tree (one-way, parent to child) and a random digraph with a
spanning tree (that tree plus N extra random edges, random weights in [0.5, 1.5]), for N in
``SIZES`` and 1, ceil(sqrt N) and N pinned agents (agent 1 and others evenly spread in agent
order; all N only up to N = 12). Every cell flies the paper-s2 conditions for ``DURATION_S``
(figure-eight leader, +30 % mass and inertia, Dryden turbulence with W20 = 8 m/s and a mean
wind of (3, 2, 0) m/s, an independent realization per agent), starting on the ground below
the formation slots (2 m grid) with a random horizontal spread of ±0.5 m, with the
controllers and information models of ``PLAN``.

A run succeeds when it ends with status ok and its worst per-axis RMSE of the formation error
after ``TRANSIENT_S`` is below ``SUCCESS_RMSE_M`` (the formation holds; the baselines without
integral action keep their 0.3-0.7 m altitude offsets there). The script writes
``graph_study.csv`` (one row per run) and ``graph_study_agents.csv`` (per agent: hops from the
leader, RMSE) into ``--out`` (default ``graph-study``), and the tables between the markers of
``docs/graphs.md`` and the figure ``docs/img/graph-study.png``; with ``--quick`` the tables
and figure go into ``--out`` too (``graphs-tables.md``, ``graph-study.png``).
"""

from __future__ import annotations

import argparse
import csv
import math
import time
import warnings
from collections import defaultdict
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import quadswarm as qs  # noqa: E402
from quadswarm.config import ScenarioError, build_setup  # noqa: E402
from quadswarm.controllers.common import graph_conditioning  # noqa: E402
from quadswarm.errors import ScenarioWarning  # noqa: E402
from quadswarm.simulator import simulate_batch  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
SIZES = (2, 3, 6, 12, 24, 50)
QUICK_SIZES = (2, 3, 6)
DURATION_S = 12.0
TRANSIENT_S = 6.0
SUCCESS_RMSE_M = 1.0
CONTROLLERS = ("abrinftsmc", "pcfsmc", "drfc", "pid")
MODELS = {
    "leader-estimate": {"formation_reference": "leader-estimate"},
    "consensus-delayed": {"formation_reference": "consensus", "neighbour_acceleration": "delayed"},
    "consensus-solve": {"formation_reference": "consensus", "neighbour_acceleration": "solve"},
}
LITERAL = ("abrinftsmc-literal", "literal")  # its own options: consensus, delayed
PLAN = ([("abrinftsmc", m, o) for m, o in MODELS.items()]
        + [(c, m, MODELS[m]) for c in CONTROLLERS[1:] for m in ("leader-estimate",
                                                                 "consensus-delayed")]
        + [(*LITERAL, {})])
"""(controller, model, options) of every cell: the idealized solve only for ABRINFTSMC (it
was its default), the two implementable models for every controller, the literal reading."""
BEGIN, END = "<!-- graph-study:begin -->", "<!-- graph-study:end -->"


# --- graph families ----------------------------------------------------------------------------


def _chain(n: int, rng: np.random.Generator) -> np.ndarray:
    return np.eye(n, k=-1)


def _ring(n: int, rng: np.random.Generator) -> np.ndarray:
    return np.roll(np.eye(n), -1, axis=1) if n > 2 else _chain(n, rng)


def _two_way(family):
    def build(n: int, rng: np.random.Generator) -> np.ndarray:
        a = family(n, rng)
        return np.minimum(a + a.T, 1.0)
    return build


def _star(n: int, rng: np.random.Generator) -> np.ndarray:
    a = np.zeros((n, n))
    a[1:, 0] = a[0, 1:] = 1.0
    return a


def _tree(n: int, rng: np.random.Generator) -> np.ndarray:
    a = np.zeros((n, n))
    for i in range(1, n):  # random recursive tree: agent i listens to an earlier agent
        a[i, rng.integers(0, i)] = 1.0
    return a


def _random_digraph(n: int, rng: np.random.Generator) -> np.ndarray:
    a = _tree(n, rng)
    free = [(i, j) for i in range(n) for j in range(n) if i != j and a[i, j] == 0.0]
    for k in rng.choice(len(free), size=min(n, len(free)), replace=False):
        a[free[k]] = 1.0
    return a * rng.uniform(0.5, 1.5, a.shape)


FAMILIES = {
    "chain, one-way": _chain,
    "chain, two-way": _two_way(_chain),
    "ring, one-way": _ring,
    "ring, two-way": _two_way(_ring),
    "star, two-way": _star,
    "tree, one-way": _tree,
    "random digraph": _random_digraph,
}


def pinned_counts(n: int) -> list[int]:
    """1, ceil(sqrt N) and, up to N = 12, N pinned agents (all pinned: L + B = L + I, as
    easy as every all-pinned graph below it, and a third of the study's cost above)."""
    return sorted({1, math.ceil(math.sqrt(n))} | ({n} if n <= 12 else set()))


def pinning(n: int, k: int) -> np.ndarray:
    """b: agent 1 and k − 1 others evenly spread in agent order, weight 1."""
    b = np.zeros(n)
    b[np.round(np.linspace(0, n - 1, k)).astype(int) if k > 1 else [0]] = 1.0
    return b


# --- one cell: graph numbers, scenarios, runs ------------------------------------------------


def graphs(sizes):
    """(family, N, adjacency) of every family and size, each graph drawn from its own seeded
    generator."""
    for f, (family, make) in enumerate(FAMILIES.items()):
        for n in sizes:
            yield family, n, make(n, np.random.default_rng(1000 * f + n))


_BASE = qs.load_scenario("paper-s2")


def scenario(adjacency: np.ndarray, b: np.ndarray, controller: str, options: dict,
             seed: int) -> qs.Scenario:
    """The paper-s2 conditions on this graph (see the module docstring)."""
    n = adjacency.shape[0]
    return _BASE.with_changes(
        name="graph-study", duration_s=DURATION_S, seed=seed,
        formation={"shape": "grid", "n_agents": n, "spacing_m": 2.0, "graph": "custom",
                   "adjacency": adjacency.tolist(), "pinning": b.tolist()},
        initial={"altitude_m": 0.01, "random_spread_m": 0.5},
        disturbances={"wind": {"mean_mps": [3.0, 2.0, 0.0], "dryden": {"w20_mps": 8.0},
                               "drag_per_m": 0.04, "shared": False}},
        controller=controller, controller_options={controller: options} if options else {},
        metrics={"transient_s": TRANSIENT_S})


def outcome(result) -> tuple[str, float | None, np.ndarray | None]:
    """(status text, worst per-axis RMSE after the transient [m], per-agent 3-D RMSE [m])."""
    if not result.ok:
        return result.message.split(";")[0], None, None
    late = result.dataset.formation_error.sel(time=slice(TRANSIENT_S, None)).values
    per_axis = np.sqrt(np.mean(late**2, axis=0))  # (agent, axis)
    return "ok", float(per_axis.max()), np.sqrt((per_axis**2).sum(axis=1))


def run_study(sizes, threads: int) -> tuple[list[dict], list[dict]]:
    """Every cell (family, N, pinned agents) × :data:`PLAN`; returns (run rows, agent rows).
    The runs of one family and size are batched by controller implementation."""
    runs, agents = [], []
    seed = 0
    for family, n, a in graphs(sizes):
        setups, keys, hops = [], [], {}
        for k in pinned_counts(n):
            b = pinning(n, k)
            g = graph_conditioning(a, b)
            hops[k] = g.hops
            seed += 1
            for controller, model, options in PLAN:
                key = {"family": family, "n": n, "pinned": k, "controller": controller,
                       "model": model, "lambda_min": g.lambda_min, "condition": g.condition,
                       "max_hops": int(g.hops.max()), "jacobi_radius": g.jacobi_radius,
                       "mu_min": g.mu_min}
                with warnings.catch_warnings(record=True) as caught:
                    warnings.simplefilter("always", ScenarioWarning)
                    try:
                        setup = build_setup(scenario(a, b, controller, options, seed))
                    except ScenarioError as exc:
                        setup = None
                        key.update(status="refused: " + str(exc).split(": ", 1)[-1],
                                   rmse_m=None)
                key["warned"] = "; ".join(str(w.message) for w in caught
                                          if issubclass(w.category, ScenarioWarning))
                if setup is None:
                    runs.append({**key, "success": False})
                else:
                    setups.append(setup)
                    keys.append(key)
        _run_grouped(setups, keys, threads)
        for key in keys:
            per_agent = key.pop("_per_agent", None)
            key["success"] = key["status"] == "ok" and key["rmse_m"] < SUCCESS_RMSE_M
            runs.append(key)
            if per_agent is not None:
                for i, (h, r) in enumerate(zip(hops[key["pinned"]], per_agent, strict=True)):
                    agents.append({"family": family, "n": n, "pinned": key["pinned"],
                                   "controller": key["controller"], "model": key["model"],
                                   "agent": i + 1, "hops": int(h), "rmse_m": float(r)})
        done = [r for r in runs if r["family"] == family and r["n"] == n]
        print(f"{family:15s} N={n:2d}  {sum(r['success'] for r in done)}/{len(done)} "
              f"succeeded", flush=True)
    return runs, agents


def _run_grouped(setups, keys, threads: int) -> None:
    """Run the cell's setups batched by controller implementation, on ``threads`` threads."""
    groups = defaultdict(list)
    for k, s in enumerate(setups):
        groups[s.controller.tag].append(k)
    for members in groups.values():
        results = simulate_batch([setups[k] for k in members], threads=threads)
        for k, r in zip(members, results, strict=True):
            status, rmse, per_agent = outcome(r)
            keys[k].update(status=status, rmse_m=rmse, _per_agent=per_agent)


# --- tables and figure ------------------------------------------------------------------------


def _cell(row: dict) -> str:
    if row["status"] == "ok":
        mark = "" if row["success"] else " ✗"
        return f"{row['rmse_m'] * 1e3:.3g}{mark}"
    return "refused" if row["status"].startswith("refused") else "div."


def tables(runs: list[dict], sizes) -> str:
    """The Markdown of docs/graphs.md's generated block."""
    out = []
    combos = [(c, m) for c, m, _ in PLAN]
    out.append("### Success rate by λ_min(L + B)\n")
    bins = [(0.0, 0.01), (0.01, 0.05), (0.05, 0.2), (0.2, 1.0), (1.0, math.inf)]
    out.append("| controller | information model | "
               + " | ".join(f"λ_min in [{lo:g}, {hi:g})" for lo, hi in bins) + " | all |")
    out.append("|---|---|" + "---|" * (len(bins) + 1))
    for c, m in combos:
        sel = [r for r in runs if r["controller"] == c and r["model"] == m]
        cells_ = []
        for lo, hi in bins + [(-math.inf, math.inf)]:
            inside = [r for r in sel if lo <= r["lambda_min"] < hi]
            ok = sum(r["success"] for r in inside)
            cells_.append(f"{ok}/{len(inside)}" if inside else "–")
        out.append(f"| `{c}` | {m} | " + " | ".join(cells_) + " |")
    out.append("")
    for model in list(MODELS) + [LITERAL[1]]:
        ctrls = [c for c, m, _ in PLAN if m == model]
        out.append(f"### Worst RMSE after {TRANSIENT_S:g} s [mm], information model: {model}\n")
        out.append("| graph | N | pinned | λ_min(L + B) | cond(L + B) | max hops | "
                   + " | ".join(f"`{c}`" for c in ctrls) + " |")
        out.append("|---|---|---|---|---|---|" + "---|" * len(ctrls))
        by_cell = defaultdict(dict)
        for r in runs:
            if r["model"] == model:
                by_cell[(r["family"], r["n"], r["pinned"])][r["controller"]] = r
        for (family, n, k), row in by_cell.items():
            any_row = next(iter(row.values()))
            out.append(f"| {family} | {n} | {k} | {any_row['lambda_min']:.3g} | "
                       f"{any_row['condition']:.3g} | {any_row['max_hops']} | "
                       + " | ".join(_cell(row[c]) if c in row else "–" for c in ctrls) + " |")
        out.append("")
    out.append(f"Sizes N = {', '.join(map(str, sizes))}; \"div.\" = diverged, \"refused\" = the "
               "build refused the scenario, ✗ = flew but with an RMSE of "
               f"{SUCCESS_RMSE_M * 1e3:g} mm or more.")
    return "\n".join(out) + "\n"


def figure(runs: list[dict], agents: list[dict], path: Path) -> None:
    """Success and RMSE against λ_min(L + B), and RMSE against hops from the leader."""
    fig, axes = plt.subplots(1, len(MODELS) + 1, figsize=(4.2 * (len(MODELS) + 1), 3.8),
                             dpi=90)
    colors = dict(zip(CONTROLLERS, ("C0", "C1", "C2", "C3"), strict=True))
    for ax, model in zip(axes, MODELS, strict=False):
        for c in CONTROLLERS:
            sel = [r for r in runs if r["controller"] == c and r["model"] == model]
            ok = [r for r in sel if r["status"] == "ok"]
            bad = [r for r in sel if r["status"] != "ok"]
            ax.scatter([r["lambda_min"] for r in ok], [r["rmse_m"] for r in ok], s=14,
                       color=colors[c], label=c, alpha=0.8)
            ax.scatter([r["lambda_min"] for r in bad], [3.0] * len(bad), s=22, marker="x",
                       color=colors[c], alpha=0.8)
        ax.axhline(SUCCESS_RMSE_M, color="k", lw=0.6, ls="--")
        ax.set(xscale="log", yscale="log", xlabel="λ_min(L + B)", title=model,
               ylim=(5e-4, 6.0))
        ax.text(0.02, 0.97, "× diverged or refused (drawn at 3 m)", transform=ax.transAxes,
                fontsize=7, va="top")
    axes[0].set_ylabel(f"worst RMSE after {TRANSIENT_S:g} s [m]")
    axes[0].legend(fontsize=7, loc="center left")
    ax = axes[-1]
    for model, marker in zip(MODELS, ("o", "s", "^"), strict=False):
        sel = [a for a in agents if a["model"] == model and a["controller"] == "abrinftsmc"]
        hops = sorted({a["hops"] for a in sel})
        med = [np.median([a["rmse_m"] for a in sel if a["hops"] == h]) for h in hops]
        ax.plot(hops, med, marker=marker, ms=4, label=model)
    ax.set(yscale="log", xlabel="hops from the leader", ylabel="median RMSE per agent [m]",
           title="abrinftsmc, runs that flew")
    ax.legend(fontsize=7)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)


def write_block(doc: Path, block: str) -> None:
    """Replace the text between the markers of ``doc`` by ``block`` (atomically)."""
    text = doc.read_text(encoding="utf-8")
    head, rest = text.split(BEGIN, 1)
    _, tail = rest.split(END, 1)
    tmp = doc.with_suffix(".tmp")
    tmp.write_text(f"{head}{BEGIN}\n{block}{END}{tail}", encoding="utf-8")
    tmp.replace(doc)


def _write_csv(path: Path, rows: list[dict]) -> None:
    if not rows:
        return
    tmp = path.with_suffix(".tmp")
    with tmp.open("w", newline="", encoding="utf-8") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    tmp.replace(path)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("graph-study"))
    ap.add_argument("--quick", action="store_true", help="N <= 6 only (a smoke test)")
    ap.add_argument("--threads", type=int, default=2)
    args = ap.parse_args()
    sizes = QUICK_SIZES if args.quick else SIZES
    start = time.perf_counter()
    runs, agents = run_study(sizes, args.threads)
    wall = time.perf_counter() - start
    args.out.mkdir(parents=True, exist_ok=True)
    _write_csv(args.out / "graph_study.csv", runs)
    _write_csv(args.out / "graph_study_agents.csv", agents)
    block = tables(runs, sizes) + (f"\n{len(runs)} runs of {DURATION_S:g} s in {wall / 60:.1f} "
                                   "min of wall time.\n")
    if args.quick:
        (args.out / "graphs-tables.md").write_text(block, encoding="utf-8")
        figure(runs, agents, args.out / "graph-study.png")
    else:
        write_block(ROOT / "docs" / "graphs.md", block)
        figure(runs, agents, ROOT / "docs" / "img" / "graph-study.png")
    print(f"{len(runs)} runs in {wall / 60:.1f} min")


if __name__ == "__main__":
    main()
