"""The vectorized kernel pieces against the scalar kernel, side by side in one invocation.

Usage::

    python bench/lanes.py --baseline 1110fe7            # the docs' table (about 15 minutes)
    python bench/lanes.py --quick                       # small sizes, a smoke check

Variants, each in its own child process (the ``QUADSWARM_LIBM`` switch is read at import),
the children in turn, round after round, best of the rounds:

* ``baseline``: the scalar kernel of a git revision (``--baseline``), as it was;
* ``rows``: this tree as installed, the plant in agent rows (the default);
* ``lanes``: the same with ``state_layout: lanes`` (the plant's RK4 stages in lanes, with
  ``quadswarm.elementary``'s sin and cos).

Each child times paper-s1 (3 agents, 100 s at 1 ms; loop wall time, best of ``--repeats``),
``grid-1000`` (1000 agents) for a few seconds, and a batch of paper-s2 runs with +-30 % mass
and inertia draws (metrics only, on all cores), and writes the positions of paper-s1 and
paper-s2 (100 s each), which the parent compares with the first variant's. Prints Markdown.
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
from revision import ROOT, describe, extract, machine  # bench/ is on sys.path when run as a script

CHILD = r"""
import json, sys, time
import numpy as np
import quadswarm as qs

a = json.loads(sys.argv[1])
extra = {"state_layout": a["layout"]} if a["layout"] != "rows" else {}
def scen(name, **kw):
    s = qs.load_scenario(name)
    return s.with_changes(**extra, **kw) if (extra or kw) else s
out = {}
s1 = scen("paper-s1")
qs.run(s1, duration_s=0.01)
out["s1"] = min(qs.run(s1).wall_time_s for _ in range(a["repeats"]))
g = qs.load_scenario("grid-1000")
big = scen("grid-1000", formation={**g.formation.model_dump(), "n_agents": a["agents"]})
qs.run(big, duration_s=0.01)
out["big"] = min(qs.run(big, duration_s=a["span"]).wall_time_s for _ in range(2))
mc = scen("paper-s2", record_period_s=0.1,
          uncertainty={"random_mass": [-0.3, 0.3], "random_inertia": [-0.3, 0.3]})
if a["runs"]:
    qs.run_batch(mc, [0, 1], duration_s=0.01)
    t0 = time.perf_counter()
    b = qs.run_batch(mc, range(a["runs"]), keep_datasets=False)
    out["mc"], out["mc_ok"] = time.perf_counter() - t0, int(b.ok.sum())
if a["positions"]:
    np.savez(a["positions"], **{n: qs.run(scen(n)).dataset["position"].values
                                for n in ("paper-s1", "paper-s2")})
print("RESULT " + json.dumps(out))
"""


def child(variant: dict, args: dict) -> dict:
    env = {**os.environ, "QUADSWARM_LIBM": variant["libm"]}
    if variant.get("src"):
        env["PYTHONPATH"] = variant["src"]
    done = subprocess.run([sys.executable, "-c", CHILD, json.dumps(args)], check=True,
                          capture_output=True, text=True, env=env,
                          cwd=variant.get("src") or ROOT)
    return json.loads(next(line[7:] for line in done.stdout.splitlines()
                           if line.startswith("RESULT ")))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--baseline", help="git revision of the scalar kernel to compare with")
    ap.add_argument("--quick", action="store_true", help="small sizes")
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--runs", type=int, default=None, help="paper-s2 batch size (default 100)")
    a = ap.parse_args()
    sizes = {"repeats": a.repeats, "agents": 200 if a.quick else 1000,
             "span": 0.5 if a.quick else 2.0,
             "runs": a.runs if a.runs is not None else (8 if a.quick else 100)}
    with tempfile.TemporaryDirectory() as tmp:
        variants = {}
        if a.baseline:
            src = extract(a.baseline, Path(tmp) / "baseline")
            variants[f"baseline {a.baseline}"] = {"libm": "0", "src": str(src), "layout": "rows"}
        variants["rows"] = {"libm": "0", "layout": "rows"}
        variants["lanes"] = {"libm": "0", "layout": "lanes"}
        best: dict[str, dict] = {v: {} for v in variants}
        for number, v in enumerate(variants.values()):
            v["positions"] = str(Path(tmp) / f"positions-{number}.npz")
        for rnd in range(a.rounds):
            for name, v in variants.items():
                pos = v["positions"] if rnd == 0 else ""  # written once, in the first round
                got = child(v, {**sizes, "layout": v["layout"], "positions": pos})
                for key, value in got.items():
                    old = best[name].get(key)
                    best[name][key] = value if old is None else min(old, value)
        ref_name = next(iter(variants))
        ref = np.load(variants[ref_name]["positions"])
        drift = {}
        for name, v in variants.items():
            other = np.load(v["positions"])
            drift[name] = max(float(np.nanmax(np.abs(ref[k] - other[k]))) for k in ref.files)
    report(best, drift, sizes, ref_name)


def report(best: dict, drift: dict, sizes: dict, ref_name: str) -> None:
    import numba

    first = next(iter(best.values()))
    print(f"\nthis tree {describe()}, Python {platform.python_version()}, numpy "
          f"{np.__version__}, numba {numba.__version__}, {machine()} at the end\n")
    steps_big = sizes["agents"] * sizes["span"] / 1e-3
    print("| variant | paper-s1 [s] | ns per agent-step, 3 agents | "
          f"{sizes['agents']} agents, ns per agent-step | "
          f"{sizes['runs']} paper-s2 runs [s] | largest position difference from "
          f"{ref_name} (paper-s1, paper-s2, 100 s) |\n|---|---|---|---|---|---|")
    for name, b in best.items():
        mc = f"{b['mc']:.1f} ({b['mc_ok']} ok)" if "mc" in b else "-"
        print(f"| {name} | {b['s1']:.3f} ({first['s1'] / b['s1']:.2f}x) | "
              f"{b['s1'] / 3e5 * 1e9:.0f} | {b['big'] / steps_big * 1e9:.0f} "
              f"({first['big'] / b['big']:.2f}x) | {mc} | {drift[name]:.1e} m |")


if __name__ == "__main__":
    main()
