"""A/B: this checkout (optionally with a patch applied) against a git revision, taking turns.

Usage::

    python bench/ab.py --baseline 87adaa5 [--patch bench/experiments/inline-rk4.patch]
                       [--rounds 4] [--repeats 6] [CASE ...]

CASE is a preset (``paper-s1``: its whole flight), ``PRESET:SECONDS`` (``grid-1000:1``), or
``batch:RUNS:SECONDS`` (that many paper-s2 runs with ±30 % mass and inertia draws on all cores,
metrics only; their loops' wall time), ``mc:RUNS:SECONDS`` (the same with a 10 Hz record, as
``bench/run_benchmarks.py``'s Monte Carlo: the wall time of the whole ``quadswarm.run_batch``
call, setups and metrics included), ``outside:RUNS:SECONDS`` (the same call less its loops'
time: milliseconds per run of setups, datasets and metrics), each optionally with
``@CONTROLLER`` (``paper-s1@pcfsmc``; default the preset's) and ``+LAYOUT``
(``paper-s2+lanes``: the scenario's ``state_layout``; the two in either order), or
``diverging:RUNS:SECONDS:EVERY[:AT]`` (that many paper-s2 runs on all cores, one in every EVERY
diverging: started 500 m away, so that it flies away at the first step, or with AT, a fraction
of the flight, given a NaN wind sample there; the loop's wall time, metrics only). Default:
``paper-s1 paper-s2``. Each tree runs in its own child processes with a compile cache of its
own (empty at the start), the trees in turn for ``--rounds`` rounds; each case keeps the best
time over the repeats and rounds. The parent prints, per case, both times, their ratio and the
largest position difference of the last runs (bit-identical trees give 0). On a shared machine
only ratios that repeat across invocations mean much.
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import tempfile
from pathlib import Path

import numpy as np
from revision import (  # bench/ is on sys.path when run as a script
    ROOT,
    describe,
    extract,
    machine,
    run_child,
)

CHILD = r"""
import json, sys
import numpy as np
import quadswarm as qs

DRAWS = {"random_mass": [-0.3, 0.3], "random_inertia": [-0.3, 0.3]}
repeats, out = int(sys.argv[1]), {}
qs.run("paper-s1", duration_s=0.01)
for case in sys.argv[2:]:
    spec, _, layout = case.partition("+")
    layout, _, late = layout.partition("@")  # +LAYOUT and @CONTROLLER in either order
    spec, _, controller = spec.partition("@")
    controller = controller or late
    name, *rest = spec.split(":")
    controller = controller or None
    laid = {"state_layout": layout} if layout else {}
    best = float("inf")
    if name == "diverging":
        from quadswarm.config import build_setup, load_scenario
        from quadswarm.simulator import simulate_batch
        runs, seconds, every = int(rest[0]), float(rest[1]), int(rest[2])
        at = float(rest[3]) if len(rest) > 3 else 0.0
        sc = load_scenario("paper-s2").with_changes(duration_s=seconds, **laid)
        setups = [build_setup(sc.with_changes(seed=s)) for s in range(runs)]
        for s in setups[::every]:
            if at > 0:
                series = s.inputs.disturbances.wind.series
                series[int(at * (series.shape[0] - 1))] = np.nan
            else:
                s.x0[0, 0] += 500.0
        for _ in range(max(1, repeats // 3)):
            res = simulate_batch(setups)
            best = min(best, res[0].wall_time_s * runs)
    elif name in ("mc", "outside"):  # the whole call a user waits for, or it less its loops
        import time
        runs, seconds = int(rest[0]), float(rest[1])
        for _ in range(max(1, repeats // 3)):
            t0 = time.perf_counter()
            b = qs.run_batch("paper-s2", range(runs), controller, keep_datasets=False,
                             duration_s=seconds, uncertainty=DRAWS, record_period_s=0.1, **laid)
            t = time.perf_counter() - t0
            if name == "outside":  # setups, datasets, metrics: milliseconds per run
                t = (t - float(b.metrics["wall_time_s"].sum())) / runs * 1e3
            best = min(best, t)
    elif name == "batch":
        runs, seconds = int(rest[0]), float(rest[1])
        for _ in range(max(1, repeats // 3)):
            b = qs.run_batch("paper-s2", range(runs), controller, keep_datasets=False,
                             duration_s=seconds, uncertainty=DRAWS, **laid)
            best = min(best, float(b.metrics["wall_time_s"].sum()))
    else:
        changes = {"duration_s": float(rest[0])} if rest else {}
        changes.update(laid)
        for _ in range(repeats):
            r = qs.run(name, controller, **changes)
            best = min(best, r.wall_time_s)
        np.save(f"position-{case.replace(':', '-').replace('@', '-').replace('+', '-')}.npy",
                r.dataset["position"].values)
    out[case] = best
print(json.dumps(out))
"""


def tree(revision: str | None, patch: Path | None, dest: Path) -> Path:
    """The ``src`` of ``revision`` (None: this checkout's files), ``patch`` applied."""
    if revision is not None:
        return extract(revision, dest)
    shutil.copytree(ROOT / "src", dest / "src", ignore=shutil.ignore_patterns("__pycache__"))
    if patch is not None:
        subprocess.run(["patch", "-s", "-p1", "-d", str(dest), "-i", str(patch.resolve())],
                       check=True)
    return dest / "src"


def child(src: Path, work: Path, repeats: int, cases: list[str]) -> dict[str, float]:
    return run_child(src, work / "cache", CHILD, str(repeats), *cases, cwd=work)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--baseline", required=True, help="git revision to compare with (A)")
    ap.add_argument("--patch", type=Path, help="patch applied to a copy of this checkout (B)")
    ap.add_argument("--rounds", type=int, default=4)
    ap.add_argument("--repeats", type=int, default=6)
    ap.add_argument("cases", nargs="*", default=["paper-s1", "paper-s2"])
    a = ap.parse_args()
    labels = (f"baseline {a.baseline}",
              f"this tree ({describe()})" + (f" + {a.patch.name}" if a.patch else ""))
    best: list[dict[str, float]] = [{}, {}]
    with tempfile.TemporaryDirectory() as tmp:
        work = [Path(tmp) / "a", Path(tmp) / "b"]
        srcs = [tree(a.baseline, None, work[0]), tree(None, a.patch, work[1])]
        for _ in range(a.rounds):
            for k in range(2):
                for case, t in child(srcs[k], work[k], a.repeats, a.cases).items():
                    best[k][case] = min(best[k].get(case, float("inf")), t)
        print(f"`python bench/ab.py --baseline {a.baseline}"
              + (f" --patch {a.patch}" if a.patch else "")
              + f" --rounds {a.rounds} --repeats {a.repeats} {' '.join(a.cases)}`, "
              f"{machine()} at the end\n")
        print(f"| case | A: {labels[0]} [s] | B: {labels[1]} [s] | B/A | largest position "
              "difference |\n|---|---|---|---|---|")
        for case in a.cases:
            diff = "(metrics only)"
            if not case.startswith(("batch", "diverging", "mc", "outside")):
                name = f"position-{case.replace(':', '-').replace('@', '-').replace('+', '-')}.npy"
                pa, pb = (np.load(w / name) for w in work)
                diff = f"{float(np.nanmax(np.abs(pa - pb))):.1e} m"
            ta, tb = best[0][case], best[1][case]
            print(f"| {case} | {ta:.3f} | {tb:.3f} | {tb / ta:.3f} | {diff} |")


if __name__ == "__main__":
    main()
