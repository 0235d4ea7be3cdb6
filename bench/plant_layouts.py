"""The plant's derivative alone: agent rows against lanes, nanoseconds per agent and stage.

Usage::

    python bench/plant_layouts.py [--agents 1000] [--repeats 2000]

Times ``vehicle.plant_derivative`` called agent by agent (libm's sin and cos) and
``lanes.plant_lanes`` over the same states (vectorized, ``quadswarm.elementary.sincos``), in
turn within this one invocation, best of three rounds; checks that they agree.
"""

from __future__ import annotations

import argparse
import time

import numba
import numpy as np

from quadswarm import lanes
from quadswarm.vehicle import QuadParams, plant_derivative


@numba.njit(error_model="numpy")
def rows(x, u, omega_r, accel, params, out):
    for i in range(x.shape[0]):
        plant_derivative(x[i], u[i], omega_r[i], accel[:, i], params[i], out[i])


def per_agent(fn, args, n: int, repeats: int) -> float:
    fn(*args)
    t0 = time.perf_counter()
    for _ in range(repeats):
        fn(*args)
    return (time.perf_counter() - t0) / repeats / n * 1e9


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--agents", type=int, default=1000)
    ap.add_argument("--repeats", type=int, default=2000)
    a = ap.parse_args()
    n, rng = a.agents, np.random.default_rng(0)
    params = np.stack([QuadParams.dji_f450().plant_record()] * n)
    x = rng.normal(size=(n, 12)) * 0.3
    u, omega_r, accel = np.ones((n, 4)), np.ones(n), np.zeros((6, n))
    out_rows, out_lanes = np.empty((n, 12)), np.empty((12, n))
    work = lanes.lane_work(params)
    xs, inputs = np.ascontiguousarray(x.T), np.ascontiguousarray(np.vstack([u.T, omega_r]))
    best = {"rows": np.inf, "lanes": np.inf}
    for _ in range(3):
        best["rows"] = min(best["rows"], per_agent(
            rows, (x, u, omega_r, accel, params, out_rows), n, a.repeats))
        best["lanes"] = min(best["lanes"], per_agent(
            lanes.plant_lanes, (xs, inputs, accel, work.body, out_lanes), n, a.repeats))
    diff = float(np.abs(out_lanes.T - out_rows).max())
    print(f"{n} agents: rows {best['rows']:.1f} ns, lanes {best['lanes']:.1f} ns per agent and "
          f"stage ({best['rows'] / best['lanes']:.1f}x); largest difference {diff:.1e}")


if __name__ == "__main__":
    main()
