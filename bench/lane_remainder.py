"""Loops over few lanes: the plant and the RK4 step with and without a vectorized remainder.

Usage::

    python bench/lane_remainder.py [--rounds 3]

LLVM gives the plant's loop over lanes (``lanes.plant_lanes``) a main vector body of 32 lanes
and leaves what remains to scalar code, so a loop over 24 lanes (a pack of 8 runs of 3 agents)
never reaches vector code. LLVM's ``-epilogue-vectorization-force-VF=8`` vectorizes that
remainder 8 lanes at a time. Each variant runs in its own child process with a compile cache
of its own: ``as set`` (the package's options, without it) and ``with`` (it set after
import). The children take turns for ``--rounds`` rounds; best of the rounds. Each times, in
compiled loops (no call from Python per repetition):

* ``plant_lanes`` alone over 3 … 1000 lanes, nanoseconds per lane and call;
* one RK4 step of a pack of 8 paper-s2 runs (24 agents) in rows (``simulator.rk4_step``) and in
  lanes (``simulator.rk4_step_lanes``), nanoseconds per agent-step;
* with ``--runs R`` (default 32), R paper-s2 runs of 10 s on one thread, packed 8 at a time, in
  rows and in lanes (the whole loop), nanoseconds per agent-step.

Prints Markdown.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile

CHILD = r"""
import json, sys, time
import llvmlite.binding as llvm
import numba, numpy as np
import quadswarm._jit
if sys.argv[1] == "with":
    llvm.set_option("bench", "-epilogue-vectorization-force-VF=8")
from quadswarm import lanes, packing, simulator as sim
from quadswarm.config import build_setup, load_scenario
from quadswarm.disturbances import shared_block
from quadswarm.vehicle import QuadParams

@numba.njit
def plant(steps, xs, inputs, accel, body, dx):
    for _ in range(steps):
        lanes.plant_lanes(xs, inputs, accel, body, dx)

@numba.njit
def rows(steps, x, u, omr, params, dist, shared, k, xt, scratch, trig):
    for s in range(steps):
        sim.rk4_step(lanes.Rows(), s, 1e-3, x, u, omr, params, dist, shared, k, xt, scratch,
                     trig)

@numba.njit
def in_lanes(steps, x, u, omr, params, dist, shared, k, xt, scratch, lw):
    for s in range(steps):
        sim.rk4_step_lanes(lanes.Lanes(), s, 1e-3, x, u, omr, params, dist, shared, k, xt,
                           scratch, lw)

def best(f, args, steps):
    f(10, *args)
    t = float("inf")
    for _ in range(3):
        t0 = time.perf_counter()
        f(steps, *args)
        t = min(t, time.perf_counter() - t0)
    return t / steps

out, rng = {}, np.random.default_rng(0)
for n in (3, 8, 16, 24, 32, 64, 1000):
    params = np.stack([QuadParams.dji_f450().plant_record()] * n)
    xs = np.ascontiguousarray((rng.normal(size=(n, 12)) * 0.3).T)
    args = (xs, np.ones((5, n)), np.zeros((6, n)), lanes.lane_work(params).body,
            np.empty((12, n)))
    out[f"plant {n}"] = best(plant, args, max(200, 1_000_000 // n)) / n * 1e9
setups = [build_setup(load_scenario("paper-s2").with_changes(seed=s)) for s in range(8)]
inputs = packing.pack_inputs([s.inputs for s in setups])
params, dist = inputs.plant.params, inputs.disturbances
n = params.shape[0]
x = np.zeros((n, 12))
x[:, 2], x[:, 3:6], x[:, 6:9] = 1.0, rng.normal(size=(n, 3)) * 0.5, rng.normal(size=(n, 3)) * 0.05
u = np.zeros((n, 4))
u[:, 0] = params["mass_kg"] * 9.81
shared = np.zeros((3, shared_block(dist).table.shape[2]))
common = (u, np.zeros(n), params, dist, shared, np.empty((4, n, 12)), np.empty((n, 12)),
          np.zeros((3, 6)))
out["rk4 rows"] = best(rows, (x.copy(), *common, lanes.row_trig(n)), 20000) / n * 1e9
out["rk4 lanes"] = best(in_lanes, (x.copy(), *common, lanes.lane_work(params)), 20000) / n * 1e9
runs = int(sys.argv[2])
for layout in ("rows", "lanes") if runs else ():
    sc = load_scenario("paper-s2").with_changes(duration_s=10.0, state_layout=layout)
    batch = [build_setup(sc.with_changes(seed=s)) for s in range(runs)]
    sim.simulate_batch(batch[:2], threads=1)
    t = float("inf")
    for _ in range(3):
        t0 = time.perf_counter()
        sim.simulate_batch(batch, threads=1)
        t = min(t, time.perf_counter() - t0)
    out[f"batch {layout}"] = t / (runs * batch[0].x0.shape[0] * batch[0].steps()[0]) * 1e9
print(json.dumps(out))
"""

VARIANTS = ("as set", "with")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--runs", type=int, default=32)
    a = ap.parse_args()
    best: dict[str, dict[str, float]] = {v: {} for v in VARIANTS}
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(a.rounds):
            for v in VARIANTS:
                env = dict(os.environ, QUADSWARM_CACHE_DIR=os.path.join(tmp, v.replace(" ", "-")))
                done = subprocess.run([sys.executable, "-c", CHILD, v, str(a.runs)], env=env,
                                      capture_output=True, text=True)
                if done.returncode != 0:
                    sys.exit(f"the child '{v}' failed:\n{done.stderr}")
                for key, t in json.loads(done.stdout.strip().splitlines()[-1]).items():
                    best[v][key] = min(best[v].get(key, float("inf")), t)
    print(f"`python bench/lane_remainder.py --rounds {a.rounds} --runs {a.runs}`: Python "
          f"{platform.python_version()}, {platform.machine()}, load {os.getloadavg()[0]:.1f} "
          "at the end\n")
    print("| what | ns, remainder scalar (as set) | ns, remainder in vectors (with) | ratio |")
    print("|---|---|---|---|")
    for key in best[VARIANTS[0]]:
        off, on = best["as set"][key], best["with"][key]
        kind, detail = key.split()
        what = {"plant": f"plant over {detail} lanes, per lane",
                "rk4": f"RK4 step of 8 packed paper-s2 runs in {detail}, per agent-step",
                "batch": f"{a.runs} paper-s2 runs of 10 s, one thread, {detail}, per agent-step",
                }[kind]
        print(f"| {what} | {off:.1f} | {on:.1f} | {on / off:.2f} |")


if __name__ == "__main__":
    main()
