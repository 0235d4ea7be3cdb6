"""Where a step of the simulation loop goes: each part of it alone, nanoseconds per agent.

Usage::

    python bench/loop_parts.py [--scenario paper-s1] [--calls 100000] [--rounds 3]

Builds the scenario's bundles as ``quadswarm.simulate`` does and times, in one compiled
function and in turn (best of ``--rounds``), ``--calls`` calls of each part of
``simulator.run_loop`` on the initial state: the broadcast and the controller's step (once per
control period), the mixer, the row-layout RK4 step (called as the loop calls it) and the lane
one, the divergence check and the leader's path (once per plant step); and, for scale, the
sig^λ power terms alone (ABRINFTSMC evaluates 24 per agent and control step: four per axis of
each loop, eqs 26, 38-40), one at a time from libm, and the same powers as the step evaluates
them, gathered in its lane scratch (``smc.evaluate_lanes``, twice: the outer and the inner
loop). The figures are per agent and call; a plant step costs the sum of its parts, a control
step adds the controller's. Then the whole loop (``quadswarm.run``, loop wall time, best of
``--rounds``) over ``--seconds`` of flight as the scenario is, without its disturbances, with
the controller sampled every 10 ms, and in the lane layout. Prints two Markdown tables.
"""

from __future__ import annotations

import argparse
import time

import numba
import numpy as np
from revision import machine  # bench/ is on sys.path when run as a script

import quadswarm as qs
from quadswarm import _jit, disturbances, lanes, simulator
from quadswarm.config import build_setup, load_scenario
from quadswarm.controllers import Command, controller_step
from quadswarm.graph import broadcast
from quadswarm.smc import adaptive_gain_rates, evaluate_lanes, power_rate, reaching_law
from quadswarm.vehicle import apply_mixer

PARTS = ("broadcast (per control step)", "controller step (per control step)",
         "mixer (per control step)", "RK4 step, rows (4 stages, disturbances included)",
         "RK4 step, lanes", "divergence check",
         "time-only signals (gusts, leader path; tabulated, per step)",
         "the gathered powers, both loops (two calls of evaluate_lanes, per control step)",
         "24 sig^λ power terms from libm, one at a time (for scale)")


@numba.njit(error_model="numpy")
def _part(tag, inputs, live, work, n, which, lw):  # noqa: C901 - one branch per part
    numba.literally(tag)
    tm, plant = simulator.select(inputs.timing, 0), simulator.select(inputs.plant, 0)
    ctrl, network = simulator.select(inputs.controller, 0), simulator.select(inputs.network, 0)
    path, dist = simulator.select(inputs.leader, 0), simulator.select(inputs.disturbances, 0)
    safety, delivery = simulator.select(inputs.safety, 0), simulator.select(inputs.delivery, 0)
    s = simulator.select(live, 0)
    x, dt, na = s.x, tm.dt_s, s.x.shape[0]
    x0 = x.copy()
    # the loop's scratch as simulator.loop_work makes it
    xt, k, leader, scratch, block, lead, _, tilt, lane_columns, layout = simulator.select(work, 0)
    cmd = Command(s.u_cmd, s.att, s.accel, s.leader_estimate, s.leader_estimate_valid)
    simulator.tabulate(0, 1, dt, path, dist, block, lead)
    simulator.leader_at(lead, 0, leader)
    shared = block.table[0]  # the first step's time-only disturbances, as the loop reads them
    acc = 0.0
    for it in range(n):
        if which == 0:
            broadcast(network, delivery, s.links, s.lost, x, cmd, it)
        elif which == 1:
            controller_step(tag, 0.0, dt, x, leader, network, ctrl.nominal, ctrl.params[0],
                            ctrl.state, ctrl.work, cmd, lane_columns)
        elif which == 2:
            for i in range(na):
                s.omega_r[i] = apply_mixer(s.u_cmd[i], plant.mixer, plant.mixer_inv,
                                           plant.rotor_speed_max_radps, plant.limited, s.u[i],
                                           s.omega[i])
        elif which == 3:  # as the loop calls it (the row layout)
            x[:] = x0
            simulator.rk4_advance(plant.layout, 0, dt, x, s.u, s.omega_r, plant.params, dist,
                                  shared, k, xt, scratch, layout)
        elif which == 4:
            x[:] = x0
            simulator.rk4_step_lanes(plant.layout, 0, dt, x, s.u, s.omega_r, plant.params,
                                     dist, shared, k, xt, scratch, lw)
        elif which == 5:
            acc += simulator.check_state(x, leader[0], safety, s.lost, tilt)[0]
        elif which == 6:  # as the loop does: a block every BLOCK_STEPS steps
            j = it % disturbances.BLOCK_STEPS
            if j == 0:
                simulator.tabulate(it, disturbances.BLOCK_STEPS, dt, path, dist, block, lead)
            simulator.leader_at(lead, j, leader)
            acc += block.table[j, 1, 0]
        elif which == 7:  # bases and exponents as ABRINFTSMC's (smooth sig, |s|^(λ+1))
            if it == 0:
                for c in range(lane_columns.shape[1]):
                    lane_columns[1, c] = 0.01 + (c % 97) * 0.02
                    lane_columns[2, c] = 1.2 if c % 12 >= 9 else -0.4
            for _ in range(2):  # evaluate_lanes replaces the factors: back to 1 each time
                lane_columns[0, :] = 1.0
                evaluate_lanes(lane_columns)
            acc += lane_columns[0, 0]
        else:  # the power terms of one agent's two loops: 6 axes x (2 rates, reach, gain)
            for i in range(na):
                for a in range(6):
                    e = x[i, a] + 1e-3 * it
                    acc += power_rate(e, 1.0, 1.0, 0.2, 0.1) + power_rate(-e, 1.0, 1.0, 0.2, 0.1)
                    acc += reaching_law(e, 1.0, 1.0, 0.2, 0.1)
                    acc += adaptive_gain_rates(e, 1.0, 1.0, 0.2, 0.0, 1.0, 1.0, 1.0, 1.0)[1]
    return acc


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="paper-s1")
    ap.add_argument("--calls", type=int, default=100_000)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--seconds", type=float, default=20.0, help="flight of the whole-loop runs")
    a = ap.parse_args()
    sc = load_scenario(a.scenario)
    setup = build_setup(sc, sc.controller)
    tag = setup.controller.tag
    lw = lanes.lane_work(setup.inputs.plant.params)

    def bundles():
        return (simulator.stack([setup.inputs]), simulator.stack([simulator._live_state(setup)]),
                simulator.stack([simulator.loop_work(setup.controller, setup.inputs)]))

    _part(tag, *bundles(), 1, 0, lw)
    fn = _jit.specialization(_part, tag, *bundles(), 1, 0, lw)
    n_agents = setup.x0.shape[0]
    best = [np.inf] * len(PARTS)
    for _ in range(a.rounds):
        for which in range(len(PARTS)):
            args = bundles()  # a fresh controller state for every part
            t0 = time.perf_counter()
            fn(tag, *args, a.calls, which, lw)
            best[which] = min(best[which], (time.perf_counter() - t0) / a.calls / n_agents)
    print(f"`python bench/loop_parts.py --scenario {a.scenario}`: {setup.controller.name}, "
          f"{n_agents} agents; numba {numba.__version__}, {machine()}; best of {a.rounds}\n")
    print("| part of the loop | ns per agent and call |\n|---|---|")
    for name, t in zip(PARTS, best, strict=True):
        print(f"| {name} | {t * 1e9:.0f} |")
    variants = {"as it is": sc, "without disturbances": sc.with_changes(disturbances={}),
                "controller every 10 ms": sc.with_changes(control_period_s=0.01),
                "in the lane layout": sc.with_changes(state_layout="lanes")}
    loop = dict.fromkeys(variants, np.inf)
    for _ in range(a.rounds):
        for name, variant in variants.items():
            r = qs.run(variant, duration_s=a.seconds)
            loop[name] = min(loop[name], r.wall_time_s)
    agent_steps = n_agents * round(a.seconds / sc.dt_s)
    print(f"\n| whole loop, {a.seconds:g} s of flight | loop wall time [s] | ns per agent-step |"
          "\n|---|---|---|")
    for name, t in loop.items():
        print(f"| {name} | {t:.3f} | {t / agent_steps * 1e9:.0f} |")


if __name__ == "__main__":
    main()
