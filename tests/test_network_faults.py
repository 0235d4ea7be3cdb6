"""The network's delivery model against its definitions (docs/faults.md): packet loss (Bernoulli
and Gilbert-Elliott: rate and burst length of long realizations), delay and jitter (what
arrives, when, in order), scheduled graphs, edge drop-outs, lost agents."""

import math

import numpy as np
import pytest

import quadswarm as qs
from quadswarm.config import ScenarioError

from .helpers import PROBE, drifting


def _losses(ds: qs.RunResult) -> np.ndarray:
    """(T - 1, E) whether the packet of each control instant c ≥ 1 was lost (no delay: the
    held packet is older than this instant exactly when this instant's packet was lost)."""
    return ds.dataset.packet_age.values[1:] > 0


def _bursts(lost: np.ndarray) -> np.ndarray:
    """Lengths of the runs of consecutive losses of every edge (columns of ``lost``)."""
    out = []
    for column in lost.T:
        d = np.diff(np.concatenate([[0], column.astype(int), [0]]))
        out.append(np.flatnonzero(d == -1) - np.flatnonzero(d == 1))
    return np.concatenate(out)


# 4 followers on a complete graph (12 edges), 50 000 control instants of 10 ms: 600 000 packets
LONG = {"duration_s": 500.0, "dt_s": 0.01, "n": 4, "controller": "open-loop"}


@pytest.fixture(scope="module")
def gilbert():
    return qs.run(drifting(**LONG, network={"loss": {
        "model": "gilbert-elliott", "rate": 0.3, "mean_burst_length": 5.0}}))


def test_gilbert_elliott_loss_rate_and_burst_length(gilbert):
    rate, burst = 0.3, 5.0
    lost = _losses(gilbert)
    n = lost.size
    # the two-state chain: P(g→b) = r/((1−r)L), P(b→g) = 1/L, second eigenvalue λ = 1 − both;
    # the sample mean of n states has variance r (1 − r) (1 + λ)/(1 − λ) / n
    lam = 1 - rate / ((1 - rate) * burst) - 1 / burst
    sd_rate = math.sqrt(rate * (1 - rate) * (1 + lam) / (1 - lam) / n)
    assert abs(lost.mean() - rate) < 5 * sd_rate, (lost.mean(), sd_rate)
    bursts = _bursts(lost)
    sd_burst = math.sqrt(burst * (burst - 1) / bursts.size)  # geometric with mean L
    assert abs(bursts.mean() - burst) < 5 * sd_burst, (bursts.mean(), sd_burst)
    # geometric bursts: P(length = 1) = 1/L
    assert abs(np.mean(bursts == 1) - 1 / burst) < 5 * math.sqrt(0.16 / bursts.size)
    assert 12 == lost.shape[1]  # every edge has its own chain
    per_edge = lost.mean(axis=0)
    assert np.all(np.abs(per_edge - rate) < 5 * sd_rate * math.sqrt(12))


def test_bernoulli_losses_are_independent():
    p = 0.3
    result = qs.run(drifting(**LONG, network={"loss": {"model": "bernoulli", "rate": p}}))
    lost = _losses(result)
    assert abs(lost.mean() - p) < 5 * math.sqrt(p * (1 - p) / lost.size)
    bursts = _bursts(lost)
    mean = 1 / (1 - p)  # geometric bursts of mean 1/(1 − p): no memory
    assert abs(bursts.mean() - mean) < 5 * math.sqrt(p / (1 - p) ** 2 / bursts.size)
    # no correlation from one instant to the next
    a = lost[:-1].ravel().astype(float)
    b = lost[1:].ravel().astype(float)
    assert abs(np.corrcoef(a, b)[0, 1]) < 5 / math.sqrt(a.size)


def _probe(result: qs.RunResult, name: str) -> np.ndarray:
    """(T, N) a recorded probe entry, shifted so that row c is what the probe saw at control
    instant c (the record of c + 1 holds the state written at c)."""
    v = result.dataset.controller_state.sel(controller_var=name).values
    return v[1:]


@pytest.mark.parametrize("jitter", [0, 4])
def test_delivered_packets_are_the_senders_measurements_of_their_send_instant(jitter):
    delay = 7
    result = qs.run(drifting(1.0, network={"delay": {"periods": delay,
                                                     "jitter_periods": jitter}}))
    ds = result.dataset
    pos = ds.position.values  # (T, N, 3): the truth, which is what the sender measures here
    age = ds.packet_age.values[:-1]  # (C, E) at control instants 0 … C − 1
    c = np.arange(age.shape[0])[:, None]
    sent = c - age
    late = c[:, 0] >= delay + jitter
    assert age[late].min() >= delay and age[late].max() <= delay + jitter
    if jitter:
        assert set(np.unique(age[late])) == set(range(delay, delay + jitter + 1))
    else:
        assert np.all(age[late] == delay)
        assert np.all(age[~late] == c[~late])  # before the first arrival: the start packet
    assert np.all(np.diff(sent, axis=0) >= 0), "in-order delivery: never an older packet"
    # what the receiver got over each edge is the sender's position at the send instant
    receivers, senders = ds.edge_receiver.values - 1, ds.edge_sender.values - 1
    for e, (i, j) in enumerate(zip(receivers, senders, strict=True)):
        slot = e - int(np.searchsorted(receivers, i))  # its rank among i's edges
        got = np.stack([_probe(result, f"rx_pos_{slot}_{a}")[:, i] for a in range(3)], axis=1)
        rows = np.arange(got.shape[0])
        np.testing.assert_array_equal(got, pos[sent[rows, e], j])
        assert np.array_equal(_probe(result, f"rx_age_{slot}")[:, i], age[rows, e])


def test_switching_schedule_in_effect_from_its_times_and_repeating():
    schedule = [{"from_s": 0.2, "adjacency": [[0, 1, 0], [0, 0, 1], [0, 0, 0]],
                 "pinning": [0.0, 0.0, 1.0]},
                {"from_s": 0.3, "graph": "complete", "pinned_agents": [2]}]
    result = qs.run(drifting(1.0, network={"schedule": schedule, "cycle_s": 0.5}))
    ds = result.dataset
    t = ds.time.values
    pin, w = ds.pinning_active.values, ds.edge_weight_active.values
    a = np.zeros((t.size, 3, 3))
    a[:, ds.edge_receiver.values - 1, ds.edge_sender.values - 1] = w
    assert ds.sizes["edge"] == 6  # the union of the three graphs: every ordered pair
    chain = np.eye(3, k=-1)
    t, pin, a = t[:-1], pin[:-1], a[:-1]  # the last record repeats the last control instant
    phase = np.where((t % 0.5) < 0.2 - 1e-9, 0, np.where((t % 0.5) < 0.3 - 1e-9, 1, 2))
    want = [(chain, [1, 0, 0]), (chain.T, [0, 0, 1]), (np.ones((3, 3)) - np.eye(3), [0, 1, 0])]
    for k in range(3):
        rows = phase == k
        assert rows.sum() > 50
        np.testing.assert_array_equal(a[rows], np.broadcast_to(want[k][0], a[rows].shape))
        np.testing.assert_array_equal(pin[rows], np.broadcast_to(want[k][1], pin[rows].shape))
    # the controller sees the weights and pinning in effect
    np.testing.assert_array_equal(_probe(result, "pinning"), pin)


def test_a_scheduled_graph_must_reach_every_follower():
    bad = [{"from_s": 1.0, "adjacency": [[0, 0, 0], [0, 0, 0], [0, 1, 0]], "pinning": [1, 0, 0]}]
    with pytest.raises(ScenarioError, match=r"network.schedule\[0\]: follower\(s\) 2"):
        qs.build_setup(drifting(1.0, network={"schedule": bad}))


@pytest.mark.parametrize("network,msg", [
    ({"schedule": [{"from_s": 0.001, "graph": "complete"}, {"from_s": 0.002, "graph": "chain"}]},
     r"schedule\[0\] and \[1\] start at the same control instant"),  # both at 0.01 s
    ({"schedule": [{"from_s": 0.0, "graph": "complete"}, {"from_s": 0.02, "graph": "chain"}],
      "cycle_s": 0.035}, "cycle_s = 0.035 s must be a whole multiple"),
    ({"schedule": [{"from_s": 0.0, "graph": "complete"}, {"from_s": 0.015, "graph": "chain"}],
      "cycle_s": 0.02}, r"schedule\[1\] starts at the control instant 2, not before"),
])
def test_a_schedule_rounded_to_control_instants_keeps_every_graph(network, msg):
    sc = drifting(1.0, network=network).with_changes(control_period_s=0.01)
    with pytest.raises(ScenarioError, match=msg):
        qs.build_setup(sc)


def test_edge_dropouts_match_their_rate_and_mean_outage():
    rate, outage = 0.5, 0.4  # per second, seconds
    dropouts = {"dropouts": {"rate_per_s": rate, "mean_outage_s": outage}}
    full = qs.run(drifting(**LONG, network=dropouts)).dataset  # complete graph, 12 edges
    down = full.packet_age.values[1:] > 0  # no loss, no delay: nothing arrives only when down
    stationary = rate * outage / (1 + rate * outage)
    n_out = _bursts(down).size
    assert abs(down.mean() - stationary) < 5 * stationary / math.sqrt(n_out)
    outages = _bursts(down) * 0.01  # s
    assert abs(outages.mean() - outage) < 5 * outage / math.sqrt(outages.size)
    # a link that is down is out of the sums (a_ij = 0) while its receiver has other sources
    w = full.edge_weight_active.values[1:]
    assert np.all(w[~down] == 1) and 0.9 * down.sum() < np.sum(w[down] == 0) <= down.sum()
    # on the paper's chain every follower has a single source: when it is down the follower
    # keeps it (with the last packet it got) instead of dividing by d_i = 0
    chain = qs.run(drifting(**{**LONG, "n": 3}, network=dropouts)).dataset
    assert np.all(chain.edge_weight_active.values > 0)
    assert (chain.packet_age.values > 0).mean() > 0.5 * stationary


def test_lost_agent_falls_and_its_receivers_listen_to_the_leader():
    result = qs.run(drifting(1.0, faults={"agents_lost": [{"agent": 2, "at_s": 0.3}]}))
    ds = result.dataset
    t = ds.time.values
    after = t >= 0.3 - 1e-9
    assert result.ok
    np.testing.assert_array_equal(ds.agent_active.values[:, 1], np.where(after, 0, 1))
    np.testing.assert_array_equal(ds.loss_time.values[[0, 2]], [np.nan, np.nan])
    assert ds.loss_time.values[1] == pytest.approx(0.3)
    # zero thrust from the loss instant on: a free fall
    z = ds.position.sel(agent=2, axis="z").values
    tau = t[after] - 0.3
    np.testing.assert_allclose(z[after], 3.0 - 0.5 * 9.81 * tau**2, atol=1e-9)
    np.testing.assert_array_equal(ds.thrust.values[after, 1], 0.0)
    # its receiver (3) drops the edge and is pinned instead (repin); 2 sends nothing
    pin = ds.pinning_active.values
    np.testing.assert_array_equal(pin[after], np.broadcast_to([1, 0, 1], pin[after].shape))
    np.testing.assert_array_equal(pin[~after], np.broadcast_to([1, 0, 0], pin[~after].shape))
    edge_32 = list(zip(ds.edge_receiver.values, ds.edge_sender.values, strict=True)).index((3, 2))
    assert np.all(ds.edge_weight_active.values[after, edge_32] == 0)
    ages = ds.packet_age.values[after, edge_32][:-1]  # (the last record repeats the last instant)
    assert np.all(np.diff(ages) == 1)  # nothing new arrives
    # the metrics cover the remaining followers and say so
    m = result.metrics
    assert m["agents"] == ["1", "3"] and m["agents_lost"] == {"2": pytest.approx(0.3)}
    assert set(m["rmse_m"]) == {"1", "3"}


def test_losing_a_relay_with_drop_is_refused():
    sc = drifting(1.0, faults={"agents_lost": [{"agent": 2, "at_s": 0.3, "neighbours": "drop"}]})
    with pytest.raises(ScenarioError, match=r"follower\(s\) 3 lose every path"):
        qs.build_setup(sc)


def test_a_lost_agent_that_lands_comes_down_and_stops_its_rotors():
    ground = {"height_m": 0.0, "friction": 0.6, "crash_speed_mps": 3.0}
    sc = drifting(8.0, ground=ground,
                  faults={"agents_lost": [{"agent": 3, "at_s": 1.0, "fate": "land",
                                           "land_speed_mps": 0.8}]})
    ds = qs.run(sc).dataset
    vz = ds.velocity.sel(agent=3, axis="z").values
    t = ds.time.values
    assert float(ds.ground_impact_speed[2]) < 1.0  # a landing, no crash
    on = ds.ground_contact.values[:, 2] == 1
    assert on[-1] and t[np.argmax(on)] > 3.0  # it took its time from 3 m
    descending = (t > 2.5) & ~on
    assert np.all(np.abs(vz[descending] + 0.8) < 0.2)  # nominal mass = true mass here
    np.testing.assert_array_equal(ds.thrust.values[on, 2], 0.0)


def test_lost_agents_need_a_ground_to_land_on():
    sc = drifting(1.0, faults={"agents_lost": [{"agent": 3, "at_s": 0.5, "fate": "land"}]})
    with pytest.raises(ScenarioError, match="fate 'land' needs a ground"):
        qs.build_setup(sc)


def test_the_perfect_network_has_no_network_records():
    ds = qs.run(drifting(0.1, controller=PROBE)).dataset
    assert "packet_age" not in ds and "edge_weight_active" not in ds
