"""What each agent knows: a controller computes agent i's command only from agent i's own
measured state, the packets received over agent i's incoming edges, the leader's state if
agent i is pinned, and agent i's own nominal model and controller state.

Checked by poisoning: one control step of every formation controller is evaluated once on
clean inputs and then, for every agent i, on inputs in which everything agent i may not know
is NaN (the other agents' states, nominal models, controller states and scratch, the packets
of edges into other agents, the offsets of agents that are not its neighbours, and the
leader's state when agent i is not pinned). Agent i's command, broadcast and new controller
state must come out the same, bit for bit. The idealized ``neighbour_acceleration: solve``
reads every agent's commanded f, and the test shows that it does.
"""

from __future__ import annotations

import numpy as np
import pytest

from quadswarm.config import build_setup, load_scenario
from quadswarm.controllers import REGISTRY, Command
from quadswarm.controllers.common import CommonOptions

N = 5
# a_ij (receiver i listens to sender j), 1-based in the comments: 1 <- 5 (a pinned agent with a
# neighbour), 2 <- 1, 2 <-> 3 (two-way), 4 <- 2, 4 <- 3, 5 <- 4 (weight 0.5)
ADJACENCY = np.zeros((N, N))
for i, j, w in ((0, 4, 1.0), (1, 0, 1.0), (1, 2, 1.0), (2, 1, 1.0), (3, 1, 1.0), (3, 2, 1.0),
                (4, 3, 0.5)):
    ADJACENCY[i, j] = w
PINNING = [1.0, 0.0, 0.0, 0.0, 0.0]
FORMATION = sorted(n for n, s in REGISTRY.items() if issubclass(s.options_model, CommonOptions))
LOCAL_MODELS = {
    "leader-estimate": {"formation_reference": "leader-estimate"},
    "consensus-delayed": {"formation_reference": "consensus", "neighbour_acceleration": "delayed"},
    "consensus-zero": {"formation_reference": "consensus", "neighbour_acceleration": "zero"},
}


def _setup(name: str, options: dict):
    sc = load_scenario("paper-s1").with_changes(
        formation={"shape": "grid", "n_agents": N, "spacing_m": 2.0, "graph": "custom",
                   "adjacency": ADJACENCY.tolist(), "pinning": PINNING},
        initial={"altitude_m": 0.01}, controller_options={name: options})
    return build_setup(sc, controller=name)


def _inputs(setup, rng):
    """Clean, varied inputs of one control step: agents in flight, packets with valid leader
    estimates of different ages, controller states with non-trivial values."""
    ctrl, net = setup.inputs.controller, setup.inputs.network
    sensed = setup.x0 + rng.normal(0.0, 0.3, setup.x0.shape)
    sensed[:, 2] += 3.0
    leader = rng.normal(0.0, 1.0, (3, 3))
    rx = net.rx.copy()
    for name in ("pos", "vel", "accel", "leader"):
        rx[name] = rng.normal(0.0, 1.0, rx[name].shape)
    rx["leader_valid"] = rng.random(rx.shape) < 0.8
    rx["age"] = rng.integers(0, 3, rx.shape)
    state = ctrl.state.copy()
    flat = state.view(np.float64).reshape(N, -1)
    flat += rng.normal(0.0, 0.1, flat.shape)
    state["leader_est_valid"] = (rng.random(N) < 0.7).astype(float)
    work = rng.normal(0.0, 1.0, (N, ctrl.work.dtype.itemsize // 8)).view(ctrl.work.dtype)[:, 0]
    lanes = rng.normal(0.0, 1.0, setup.controller.lane_scratch(N).shape)
    network = net._replace(rx=rx)
    return sensed, leader, network, ctrl.nominal.copy(), ctrl.params[0], state, (work, lanes)


def _step(setup, sensed, leader, network, nominal, p, state, work):
    """One step on copies (``work``: the scratch records and the lane scratch); returns
    (command, new state) as plain arrays."""
    cmd = Command(np.full((N, 4), np.nan), np.full((N, 3), np.nan), np.full((N, 3), np.nan),
                  np.full((N, 3, 3), np.nan), np.full(N, np.nan))
    cs, wk, lanes = state.copy(), work[0].copy(), work[1].copy()
    extra = (lanes,) if setup.controller.takes_lanes else ()
    setup.controller.step(0.5, setup.control_period_s, sensed.copy(), leader.copy(), network,
                          nominal.copy(), p, cs, wk, cmd, *extra)
    return cmd, cs.view(np.float64).reshape(N, -1)


def _poisoned(i, sensed, leader, network, nominal, state, work):
    """The inputs with everything agent i may not know set to NaN."""
    others = np.arange(N) != i
    sensed, leader, nominal = sensed.copy(), leader.copy(), nominal.copy()
    state, work = state.copy(), (work[0].copy(), np.full_like(work[1], np.nan))
    sensed[others] = np.nan
    if PINNING[i] == 0.0:
        leader[:] = np.nan
    nominal.view(np.float64).reshape(N, -1)[others] = np.nan
    state.view(np.float64).reshape(N, -1)[others] = np.nan
    work[0].view(np.float64).reshape(N, -1)[:] = np.nan  # scratch: written before it is read
    rx = network.rx.copy()
    ptr = network.ptr
    mine = np.zeros(rx.shape, bool)
    mine[ptr[i]:ptr[i + 1]] = True
    for name in ("pos", "vel", "accel", "leader"):
        rx[name][~mine] = np.nan
    rx["leader_valid"][~mine] = True  # a NaN estimate that would be used if it were read
    known = np.zeros(N, bool)
    known[i] = True
    known[network.idx[ptr[i]:ptr[i + 1]]] = True  # δ_ij of its neighbours is its own plan
    offsets = network.offsets_m.copy()
    offsets[~known] = np.nan
    return sensed, leader, network._replace(rx=rx, offsets_m=offsets), nominal, state, work


def _agent_outputs(cmd, state, i):
    return [cmd.u[i], cmd.att[i], cmd.accel[i], cmd.leader_estimate[i],
            cmd.leader_estimate_valid[i:i + 1], state[i]]


@pytest.mark.parametrize("model", sorted(LOCAL_MODELS))
@pytest.mark.parametrize("name", FORMATION)
def test_each_agent_uses_only_what_it_knows(name, model):
    setup = _setup(name, LOCAL_MODELS[model])
    sensed, leader, network, nominal, p, state, work = _inputs(setup, np.random.default_rng(3))
    cmd, new_state = _step(setup, sensed, leader, network, nominal, p, state, work)
    for i in range(N):
        reference = _agent_outputs(cmd, new_state, i)
        assert all(np.all(np.isfinite(v)) for v in reference[:3])
        s, ld, net, nom, st, wk = _poisoned(i, sensed, leader, network, nominal, state, work)
        got = _agent_outputs(*_step(setup, s, ld, net, nom, p, st, wk), i)
        for ref, value in zip(reference, got, strict=True):
            np.testing.assert_array_equal(value, ref, err_msg=f"{name}, {model}: agent {i + 1}")


@pytest.mark.parametrize("name", FORMATION)
def test_the_idealized_solve_reads_agents_it_has_no_link_to(name):
    setup = _setup(name, {"formation_reference": "consensus", "neighbour_acceleration": "solve"})
    sensed, leader, network, nominal, p, state, work = _inputs(setup, np.random.default_rng(3))
    i = 4  # agent 5 listens to agent 4 only; the solve couples it to all the others
    s, ld, net, nom, st, wk = _poisoned(i, sensed, leader, network, nominal, state, work)
    cmd, _ = _step(setup, s, ld, net, nom, p, st, wk)
    assert np.all(np.isnan(cmd.accel[i]))


def test_leader_estimate_is_broadcast_only_under_leader_estimate():
    for model, valid in (("leader-estimate", 1.0), ("consensus-delayed", 0.0)):
        setup = _setup("abrinftsmc", LOCAL_MODELS[model])
        sensed, leader, network, nominal, p, state, work = _inputs(setup,
                                                                   np.random.default_rng(4))
        cmd, _ = _step(setup, sensed, leader, network, nominal, p, state, work)
        assert cmd.leader_estimate_valid[0] == valid  # the pinned agent
