"""Where the information models hold: the leader estimate's time constant against the
estimator itself, and the build's one-line warnings with the measured limits (docs/graphs.md)."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from quadswarm.config import build_setup, load_scenario
from quadswarm.controllers import Command
from quadswarm.controllers.common import (
    _GRAPH_NUMBERS,
    CONSENSUS_MU_LIMIT,
    ESTIMATE_TAU_LIMIT_S,
    leader_estimate_pass,
    leader_estimate_time_constant,
)
from quadswarm.graph import broadcast, links_state


def _two_way_chain(n: int) -> tuple[np.ndarray, np.ndarray]:
    a = np.eye(n, k=-1)
    b = np.zeros(n)
    b[0] = 1.0
    return np.minimum(a + a.T, 1.0), b


def _scenario(n: int, options: dict):
    a, b = _two_way_chain(n)
    return load_scenario("paper-s2").with_changes(
        formation={"shape": "grid", "n_agents": n, "spacing_m": 2.0, "graph": "custom",
                   "adjacency": a.tolist(), "pinning": b.tolist()},
        initial={"altitude_m": 0.01}, controller_options={"abrinftsmc": options})


def _graph_warnings(sc) -> list[str]:
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        build_setup(sc)
    return [str(w.message) for w in caught if str(w.message).startswith("graph:")]


@pytest.mark.parametrize("gain", [0.5, 0.9])
def test_estimate_time_constant_is_the_estimators_decay(gain):
    """The compiled estimator, iterated over a perfect network with a leader at rest and
    position errors only, loses its error at the rate −T/τ of leader_estimate_time_constant."""
    n, period = 12, 1e-3
    setup = build_setup(_scenario(n, {"leader_estimate_gain": gain}))
    net, ctrl = setup.inputs.network, setup.inputs.controller
    cs, work = ctrl.state.copy(), ctrl.work.copy()
    cs["leader_est"] = 0.0
    cs["leader_est"][:, 0, :] = np.random.default_rng(5).normal(0.0, 1.0, (n, 3))
    cs["leader_est_valid"] = 1.0
    cmd = Command(np.zeros((n, 4)), np.zeros((n, 3)), np.zeros((n, 3)),
                  cs["leader_est"].copy(), np.ones(n))
    sensed, leader = setup.x0.copy(), np.zeros((3, 3))
    delivery = setup.inputs.delivery  # off: the perfect network
    links, lost = links_state(delivery, net.idx.size), np.zeros(n, np.int64)
    norms = []
    for c in range(1500):
        broadcast(net, delivery, links, lost, sensed, cmd, c)
        leader_estimate_pass(period, sensed, leader, net, gain, cs, work, cmd)
        norms.append(np.linalg.norm(cs["leader_est"][:, 0, :]))
    measured = np.log(norms[-1] / norms[999]) / 500
    tau = leader_estimate_time_constant(setup.formation.adjacency, setup.formation.pinning,
                                        period, gain)
    assert measured == pytest.approx(-period / tau, rel=0.02)


def test_default_build_warns_where_the_estimate_is_too_slow():
    # two-way chain of 50, one pinned: τ = 3.9 s, where the study measured 1.39 m RMSE
    (msg,) = _graph_warnings(_scenario(50, {}))
    assert "3.89 s" in msg and f"{ESTIMATE_TAU_LIMIT_S:g} s" in msg


def test_consensus_build_warns_below_the_measured_mu_limit():
    (msg,) = _graph_warnings(load_scenario("chain-12-two-way").with_changes(
        controller_options={"abrinftsmc": {"formation_reference": "consensus"}}))
    assert "mu_min = 0.00856" in msg and f"{CONSENSUS_MU_LIMIT:g}" in msg


@pytest.mark.parametrize(("name", "options"), [
    ("chain-12-two-way", {}), ("paper-s2", {}), ("paper-s2", {"formation_reference": "consensus"}),
])
def test_no_warning_where_the_law_holds(name, options):
    sc = load_scenario(name).with_changes(controller_options={"abrinftsmc": options})
    assert _graph_warnings(sc) == []


def test_graph_numbers_follow_the_graph_not_the_array_object():
    """The kept time constant is keyed by the graph's values: the same array changed in place
    (a pin added) gives the new graph's number, the one a fresh computation gives."""
    a, b = _two_way_chain(12)
    tau_chain = leader_estimate_time_constant(a, b, 0.001, 0.5)
    b[6] = 1.0  # the same array object, now a second pinned agent
    tau_pinned = leader_estimate_time_constant(a, b, 0.001, 0.5)
    _GRAPH_NUMBERS.clear()
    assert tau_pinned == leader_estimate_time_constant(a, b, 0.001, 0.5)
    assert tau_pinned < tau_chain
    assert leader_estimate_time_constant(a, b, 0.001, 0.9) != tau_pinned  # another gain
