"""What a controller step in lanes could save: ABRINFTSMC's outer loop on records against lanes.

Usage::

    python bench/soa_step.py [--agents 3 24 96 1000] [--rounds 3]

A measurement for the lane kernel of issue 13, not used by the package. It times the outer
loop of ABRINFTSMC's step (eqs 22-32 and 40: the surfaces e2, σ, s per axis, their 12 powers
per agent, the rates α e + β sig(e), the agent's own part of f and the forward-Euler advance
of the integrals and adaptive gains) for N agents, with the package's own building blocks
(``quadswarm.smc``: ``sig_term``, ``power_term``, ``evaluate_lanes``, ``power_rate_from``,
``reaching_law_from``, ``adaptive_gain_rates_from``), in two layouts:

* **records**, as the package does it now: per-agent work and state records (a numpy
  structured array, one record per agent, each field a (3,) array), loops agent by agent
  and axis by axis; the powers gathered into a lane scratch, agent i's 12 columns together;
* **lanes**: every field a (3, N) array, loops axis by axis over all agents (contiguous, what
  LLVM vectorizes); the powers gathered term by term, all agents' sig(e2) of axis x in one run
  of columns, and so on.

Both evaluate the same powers with the same function, so the difference is the layout of
everything around them. Best of ``--rounds``, nanoseconds per agent and step; the results of
the two layouts are compared (they must agree to rounding). Prints Markdown.
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np
from numba import njit
from revision import print_table  # bench/ is on sys.path when run as a script

from quadswarm._jit import FASTMATH
from quadswarm.controllers.base import lane_width
from quadswarm.smc import (
    adaptive_gain_rates_from,
    evaluate_lanes,
    power_rate_from,
    power_term,
    reaching_law_from,
    sig_term,
)

FIELDS3 = ("e1", "de1", "nu_ref", "lead_acc", "vel", "e2", "sigma", "s", "rate1", "rate2",
           "own", "outer_power", "i1", "i2", "k1", "k2")
RECORD = np.dtype([("deg", float)] + [(f, float, 3) for f in FIELDS3])
OPTIONS = {"fastmath": FASTMATH, "error_model": "numpy", "nogil": True}
# gains of section VI (per axis the same here), λ and ε of the smooth sig
K_XI, A1, B1, A2, B2, LAM, EPS, G1, G2, PERIOD = 1.5, 0.0025, 0.0013, 1.2, 4.0, 0.2, 0.1, \
    0.05, 0.05, 0.001


@njit(**OPTIONS)
def step_records(w, lanes, steps):
    n = w.shape[0]
    for _ in range(steps):
        for i in range(n):
            r, terms = w[i], lanes[:, 12 * i:12 * (i + 1)]
            for a in range(3):
                e2 = r.vel[a] - (r.nu_ref[a] - K_XI * r.e1[a]) / r.deg
                sg = e2 + r.i1[a]
                s = sg + r.i2[a]
                r.e2[a], r.sigma[a], r.s[a] = e2, sg, s
                sig_term(e2, LAM, EPS, terms, a)
                sig_term(sg, LAM, EPS, terms, 3 + a)
                sig_term(s, LAM, EPS, terms, 6 + a)
                power_term(abs(s), LAM + 1.0, terms, 9 + a)
        evaluate_lanes(lanes)
        for i in range(n):
            r, sig = w[i], lanes[0, 12 * i:12 * (i + 1)]
            for a in range(3):
                r1 = power_rate_from(r.e2[a], A1, B1, sig[a])
                r2 = power_rate_from(r.sigma[a], A2, B2, sig[3 + a])
                r.rate1[a], r.rate2[a], r.outer_power[a] = r1, r2, sig[9 + a]
                r.own[a] = ((r.lead_acc[a] - K_XI * r.de1[a]) / r.deg - r1 - r2
                            + reaching_law_from(r.s[a], r.k1[a], r.k2[a], sig[6 + a]))
        for i in range(n):
            r = w[i]
            for a in range(3):
                r.i1[a] += PERIOD * r.rate1[a]
                r.i2[a] += PERIOD * r.rate2[a]
                dk1, dk2 = adaptive_gain_rates_from(r.s[a], r.outer_power[a], G1, G2, 0.0,
                                                    r.k1[a], r.k2[a], 2.0, 1.67)
                r.k1[a] += PERIOD * dk1
                r.k2[a] += PERIOD * dk2


@njit(**OPTIONS)
def step_lanes(f, deg, lanes, steps):
    # f: (len(FIELDS3), 3, N), the fields in FIELDS3's order
    e1, de1, nu_ref, lead_acc, vel, e2v, sgv, sv = f[0], f[1], f[2], f[3], f[4], f[5], f[6], f[7]
    rate1, rate2, own, outer_power, i1, i2, k1, k2 = (f[8], f[9], f[10], f[11], f[12], f[13],
                                                      f[14], f[15])
    n = deg.shape[0]
    for _ in range(steps):
        for a in range(3):
            for i in range(n):
                e2 = vel[a, i] - (nu_ref[a, i] - K_XI * e1[a, i]) / deg[i]
                sg = e2 + i1[a, i]
                s = sg + i2[a, i]
                e2v[a, i], sgv[a, i], sv[a, i] = e2, sg, s
                sig_term(e2, LAM, EPS, lanes, (0 + a) * n + i)
                sig_term(sg, LAM, EPS, lanes, (3 + a) * n + i)
                sig_term(s, LAM, EPS, lanes, (6 + a) * n + i)
                power_term(abs(s), LAM + 1.0, lanes, (9 + a) * n + i)
        evaluate_lanes(lanes)
        sig = lanes[0]
        for a in range(3):
            for i in range(n):
                r1 = power_rate_from(e2v[a, i], A1, B1, sig[a * n + i])
                r2 = power_rate_from(sgv[a, i], A2, B2, sig[(3 + a) * n + i])
                rate1[a, i], rate2[a, i], outer_power[a, i] = r1, r2, sig[(9 + a) * n + i]
                own[a, i] = ((lead_acc[a, i] - K_XI * de1[a, i]) / deg[i] - r1 - r2
                             + reaching_law_from(sv[a, i], k1[a, i], k2[a, i],
                                                 sig[(6 + a) * n + i]))
        for a in range(3):
            for i in range(n):
                i1[a, i] += PERIOD * rate1[a, i]
                i2[a, i] += PERIOD * rate2[a, i]
                dk1, dk2 = adaptive_gain_rates_from(sv[a, i], outer_power[a, i], G1, G2, 0.0,
                                                    k1[a, i], k2[a, i], 2.0, 1.67)
                k1[a, i] += PERIOD * dk1
                k2[a, i] += PERIOD * dk2


def inputs(n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The same random inputs in both layouts: records (N,), fields (16, 3, N), degrees."""
    rng = np.random.default_rng(n)
    fields = rng.normal(0.0, 0.5, (len(FIELDS3), 3, n))
    fields[FIELDS3.index("k1")], fields[FIELDS3.index("k2")] = 2.0, 1.67
    deg = rng.integers(1, 4, n).astype(float)
    rec = np.zeros(n, RECORD)
    rec["deg"] = deg
    for k, name in enumerate(FIELDS3):
        rec[name] = fields[k].T
    return rec, fields, deg


def best_ns(fn, n: int, steps: int, rounds: int) -> float:
    fn(1)
    times = []
    for _ in range(rounds):
        t0 = time.perf_counter()
        fn(steps)
        times.append(time.perf_counter() - t0)
    return min(times) * 1e9 / (steps * n)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--agents", type=int, nargs="+", default=[3, 24, 96, 1000])
    ap.add_argument("--rounds", type=int, default=3)
    a = ap.parse_args()
    rows = []
    for n in a.agents:
        steps = max(200, 2_000_000 // n)
        rec, fields, deg = inputs(n)
        rec_lanes = np.zeros((3, lane_width(12, n)))
        soa_lanes = np.zeros((3, lane_width(12, n)))
        t_rec = best_ns(lambda s, rec=rec, lz=rec_lanes: step_records(rec, lz, s), n, steps,
                        a.rounds)
        t_soa = best_ns(lambda s, f=fields, d=deg, lz=soa_lanes: step_lanes(f, d, lz, s), n,
                        steps, a.rounds)
        # the same number of steps from the same start: compare the adaptive gains
        rec2, fields2, deg2 = inputs(n)
        step_records(rec2, np.zeros_like(rec_lanes), 50)
        step_lanes(fields2, deg2, np.zeros_like(soa_lanes), 50)
        gap = np.abs(rec2["k2"].T - fields2[FIELDS3.index("k2")]).max()
        rows.append(f"| {n} | {t_rec:.1f} | {t_soa:.1f} | {t_soa / t_rec:.2f} | {gap:.1e} |")
    print_table(f"python bench/soa_step.py --agents {' '.join(map(str, a.agents))} --rounds "
                f"{a.rounds}", ("agents", "records [ns per agent-step]",
                                "lanes [ns per agent-step]", "ratio",
                                "largest difference of k̂2 after 50 steps"), rows)
    print(f"\nload {os.getloadavg()[0]:.1f} at the end")


if __name__ == "__main__":
    main()
