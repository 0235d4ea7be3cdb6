"""Runs side by side (quadswarm.packing): a batch flown as packs of runs gives each run's own
result, bit for bit, and packs only what may be packed."""

from __future__ import annotations

import dataclasses
from unittest import mock

import numpy as np
import pytest

from quadswarm import packing, simulator
from quadswarm.config import build_setup, load_scenario
from quadswarm.simulator import simulate_batch
from quadswarm.vehicle import POS, VEL


def _setups(name: str, seeds, duration_s: float = 3.0, **changes):
    sc = load_scenario(name).with_changes(duration_s=duration_s, **changes)
    return [build_setup(sc.with_changes(seed=s)) for s in seeds]


def _assert_same(packed, alone):
    for a, b in zip(packed, alone, strict=True):
        assert (a.status, a.message, a.steps) == (b.status, b.message, b.steps)
        x, y = a.dataset.copy(), b.dataset.copy()
        for ds in (x, y):  # when each was made
            del ds.attrs["created_utc"], ds.attrs["history"]
        assert x.identical(y)  # every record and attribute, bit for bit


@pytest.mark.parametrize("name", ["paper-s2", "paper-s1"])
def test_packed_runs_give_each_runs_own_result(name):
    # 5 runs with their own draws (and winds in paper-s2), 3 at a time: two packs, the
    # second filled up with a copy; paper-s1 past its gusts' switch-on at 15 s
    draws = {"random_mass": [-0.2, 0.2], "random_inertia": [-0.2, 0.2]}
    setups = (_setups(name, range(5), duration_s=16.0, uncertainty=draws) if name == "paper-s1"
              else _setups(name, range(5)))
    assert packing.runs_per_pack(setups, threads=1, pack=3) == 3
    packed = simulate_batch(setups, pack=3, threads=2)
    alone = simulate_batch(setups, pack=1, threads=2)
    assert len({float(r.dataset.position[-1, 0, 0]) for r in alone}) == 5  # the runs differ
    _assert_same(packed, alone)


@pytest.mark.parametrize(("name", "seconds", "variable"), [
    ("paper-s2-noise", 3.0, "measured_position"),  # each run its own noise (its key)
    ("paper-s2-packet-loss", 3.0, "packet_age"),  # and its own losses
    ("paper-s2-delay", 3.0, "packet_age"),
    ("paper-s2-switching", 12.0, "edge_weight_active"),  # past a switch of the graph
    ("paper-s2-rotor-fault", 40.5, "rotor_effectiveness"),  # past the fault's onset at 40 s
    ("paper-s2-agent-loss", 51.0, "agent_active")])  # agent 3 lost at 50 s
def test_packed_runs_with_imperfections_give_each_runs_own_result(name, seconds, variable):
    setups = _setups(name, [3, 4, 5], duration_s=seconds)
    packed = simulate_batch(setups, pack=3, threads=1)
    _assert_same(packed, simulate_batch(setups, pack=1, threads=1))
    values = [r.dataset[variable].values for r in packed]
    if name == "paper-s2-rotor-fault":  # the fault acts: rotor 1 of follower 1 at 70 %
        assert values[0][-1, 0, 0] == pytest.approx(0.7) and values[0][0, 0, 0] == 1.0
    elif name == "paper-s2-delay":  # the packets arrive late
        assert values[0].max() > 0
    elif name == "paper-s2-switching":  # the graph switches
        assert len(np.unique(values[0])) > 1
    elif name == "paper-s2-agent-loss":  # agent 3 is lost, and its loss time recorded
        assert values[0][-1].tolist() == [1, 1, 0]
        assert packed[0].dataset["loss_time"].values[2] == pytest.approx(50.0)
    else:  # the draws act, and differently in each run (their keys)
        assert len(np.unique(values[0])) > 1 and not np.array_equal(values[0], values[1])


def test_the_winds_of_a_pack_are_its_streams_in_run_order():
    a, b = _setups("paper-s2", [1, 2])
    same = packing.pack_inputs([a.inputs, a.inputs]).disturbances.wind
    two = packing.pack_inputs([a.inputs, b.inputs]).disturbances.wind
    for w in (same, two):  # as many streams in every pack, whatever the winds
        assert w.series.shape[1] == 2 and list(w.stream) == [0, 0, 0, 1, 1, 1]
    np.testing.assert_array_equal(two.series[:, 0], a.inputs.disturbances.wind.series[:, 0])
    np.testing.assert_array_equal(two.series[:, 1], b.inputs.disturbances.wind.series[:, 0])


def test_the_packed_graph_is_block_diagonal():
    a = _setups("paper-s2", [1])[0].inputs.network
    net = packing.pack_inputs([_setups("paper-s2", [1])[0].inputs] * 3).network
    n, e = a.pinning.size, a.idx.size
    assert net.ptr.size == 3 * n + 1 and net.idx.size == 3 * e
    for r in range(3):
        for i in range(n):
            k0, k1 = net.ptr[r * n + i], net.ptr[r * n + i + 1]
            np.testing.assert_array_equal(net.idx[k0:k1], a.idx[a.ptr[i]:a.ptr[i + 1]] + r * n)


def _diverging(setups, j, agent, change):
    """Setup j with the initial state of ``agent`` changed by ``change(row)``."""
    x0 = setups[j].x0.copy()
    change(x0[agent])
    setups[j] = dataclasses.replace(setups[j], x0=x0)


def _flights(setups, **kwargs):
    """simulate_batch's results and how many batches it flew (second flights included)."""
    with mock.patch.object(simulator, "simulate_batch", wraps=simulator.simulate_batch) as f:
        out = f(setups, **kwargs)
    return out, f.call_count


def test_a_diverging_run_keeps_its_result_and_its_pack_mates_fly_on():
    setups = _setups("paper-s1", range(4), duration_s=1.0)
    _diverging(setups, 2, 1, lambda row: row.__setitem__(VEL, np.nan))  # nan u at step 0
    packed, flights = _flights(setups, pack=4, threads=1)
    alone = simulate_batch(setups, pack=1, threads=1)
    assert [r.status for r in packed] == ["ok", "ok", "diverged", "ok"]
    assert "agent 2" in packed[2].message
    assert flights == 1  # three of four fly on
    _assert_same(packed, alone)


def test_a_pack_with_half_its_runs_diverged_early_is_flown_again():
    setups = _setups("paper-s1", range(8), duration_s=1.0)
    for j in (0, 2):  # pack 0-3: two of four fly away at the first step
        _diverging(setups, j, 1, lambda row: row.__setitem__(POS, row[POS] + 500.0))
    packed, flights = _flights(setups, pack=4, threads=1)
    assert [r.status for r in packed] == ["diverged", "ok", "diverged"] + ["ok"] * 5
    assert flights == 2  # runs 1 and 3, side by side again
    _assert_same(packed, simulate_batch(setups, pack=1, threads=1))


def test_progress_goes_on_through_the_second_flights_and_never_back():
    setups = _setups("paper-s1", range(8), duration_s=1.0)
    for j in (0, 2):  # runs 1 and 3 are flown again
        _diverging(setups, j, 1, lambda row: row.__setitem__(POS, row[POS] + 500.0))
    seen, before_second = [], []
    real = simulator.simulate_batch

    def flight(*args, **kwargs):
        before_second.append(len(seen))
        return real(*args, **kwargs)

    with mock.patch.object(simulator, "simulate_batch", side_effect=flight):
        simulator.simulate_batch(setups, pack=4, threads=1, chunk_s=1e-4, progress=seen.append)
    first = seen[: before_second[1]]  # what the first flight reported
    assert seen == sorted(seen) and len(set(seen)) == len(seen)  # only forward
    assert first and max(first) <= 6 / 8  # the share of the six runs not set aside
    assert len(seen) - len(first) >= 2  # the two runs flown again are seen to advance
    assert seen[-1] == 1.0


def test_runs_diverging_at_the_same_step_of_a_pack_each_get_their_own_exit():
    # runs 2 and 3 fly away at the first check, after run 1's nan input stopped nothing
    setups = _setups("paper-s1", range(5), duration_s=1.0)
    _diverging(setups, 1, 0, lambda row: row.__setitem__(VEL, np.nan))
    _diverging(setups, 2, 2, lambda row: row.__setitem__(POS, row[POS] + 500.0))
    _diverging(setups, 3, 0, lambda row: row.__setitem__(POS, row[POS] + 500.0))
    packed = simulate_batch(setups, pack=5, threads=1)
    alone = simulate_batch(setups, pack=1, threads=1)
    assert [r.status for r in packed] == ["ok", "diverged", "diverged", "diverged", "ok"]
    assert [r.steps for r in packed[1:4]] == [0, 1, 1]
    assert "agent 3: fly-away" in packed[2].message and "agent 1: fly-away" in packed[3].message
    _assert_same(packed, alone)


def test_runs_crashing_on_the_ground_in_one_step_of_a_pack_each_get_their_own_exit():
    # takeoff-6 on its ground: runs 1 and 2 touch down at 20 m/s in one step, 0 and 3 take off
    setups = _setups("takeoff-6", range(4), duration_s=0.5)

    def falling(row):
        row[POS + 2], row[VEL + 2] = 0.05, -20.0

    for j, agent in ((1, 4), (2, 0)):
        _diverging(setups, j, agent, falling)
    packed = simulate_batch(setups, pack=4, threads=1)
    assert [r.status for r in packed] == ["ok", "diverged", "diverged", "ok"]
    assert packed[1].steps == packed[2].steps and "ground impact" in packed[2].message
    _assert_same(packed, simulate_batch(setups, pack=1, threads=1))


def test_the_ground_leaves_a_run_that_ended_in_a_pack_as_it_was():
    # takeoff-6: run 1 flies away at the first step while its agent 3 is still falling onto
    # the ground (5 cm above it at 2.9 m/s, 17 ms from a touchdown): alone its run ends first,
    # and in the pack too
    setups = _setups("takeoff-6", range(3), duration_s=0.5)

    def falling(row):
        row[POS + 2], row[VEL + 2] = 0.05, -2.9

    _diverging(setups, 1, 2, falling)
    _diverging(setups, 1, 0, lambda row: row.__setitem__(POS, row[POS] + 500.0))
    _diverging(setups, 2, 2, falling)  # the same fall in a run that flies on: it touches down
    packed = simulate_batch(setups, pack=3, threads=1)
    assert [r.status for r in packed] == ["ok", "diverged", "ok"]
    assert packed[2].dataset["ground_impact_speed"].values[2] > 2.0  # no crash: below 3 m/s
    assert packed[1].dataset["ground_impact_speed"].values[2] == 0.0
    _assert_same(packed, simulate_batch(setups, pack=1, threads=1))


def test_runs_set_aside_are_interrupted_there_if_ctrl_c_comes_before_their_second_flight():
    setups = _setups("paper-s1", range(4), duration_s=1.0)
    for j in (0, 2):
        _diverging(setups, j, 1, lambda row: row.__setitem__(POS, row[POS] + 500.0))
    calls = []

    def second_flight_interrupted(*args, **kwargs):
        calls.append(1)
        if len(calls) > 1:
            raise KeyboardInterrupt
        return real(*args, **kwargs)

    real = simulator.simulate_batch
    with mock.patch.object(simulator, "simulate_batch", side_effect=second_flight_interrupted):
        out = simulator.simulate_batch(setups, pack=4, threads=1)
    assert len(calls) == 2
    assert [r.status for r in out] == ["diverged", "interrupted", "diverged", "interrupted"]
    assert 0 < out[1].steps < 1000 and out[1].message.startswith("interrupted at t = ")


def test_a_run_that_diverged_in_a_pack_keeps_its_agent_losses():
    # paper-s2-agent-loss loses agent 3 at 50 s: run 1 diverges after that (a NaN wind
    # sample at 52 s), so its lost agent keeps its flag and loss time; the others fly on
    setups = _setups("paper-s2-agent-loss", [1, 2, 3], duration_s=54.0)
    series = setups[1].inputs.disturbances.wind.series
    series[int(52.0 / setups[1].inputs.disturbances.wind.dt_s)] = np.nan
    packed = simulate_batch(setups, pack=3, threads=1)
    assert [r.status for r in packed] == ["ok", "diverged", "ok"]
    lost_at = packed[1].dataset["loss_time"].values
    assert np.isnan(lost_at[:2]).all() and lost_at[2] == pytest.approx(50.0)
    _assert_same(packed, simulate_batch(setups, pack=1, threads=1))


def test_a_pack_whose_runs_all_diverge_stops():
    setups = _setups("paper-s1", range(2), duration_s=1.0)
    for j in range(2):
        _diverging(setups, j, j, lambda row: row.__setitem__(POS, row[POS] + 500.0))
    packed = simulate_batch(setups, pack=2, threads=1)
    assert [(r.status, r.steps) for r in packed] == [("diverged", 1), ("diverged", 1)]
    _assert_same(packed, simulate_batch(setups, pack=1, threads=1))


def test_an_interrupted_pack_reports_every_run_interrupted():
    setups = _setups("paper-s1", range(3), duration_s=5.0)

    def interrupt(fraction):
        raise KeyboardInterrupt

    out = simulate_batch(setups, pack=3, threads=1, progress=interrupt)
    assert [r.status for r in out] == ["interrupted"] * 3
    steps = {r.steps for r in out}
    assert len(steps) == 1 and 0 < steps.pop() < 5000
    for r in out:
        assert r.dataset.position.shape[1] == 3 and np.isfinite(r.dataset.position).all()


def test_only_what_may_be_packed_is():
    base = _setups("paper-s2", [1, 2])
    assert packing.runs_per_pack(base, threads=1) == 2  # the positive control
    assert packing.runs_per_pack(base, threads=1, pack=1) == 1
    assert packing.runs_per_pack(base[:1], threads=1) == 1
    # a graph-wide solve is not distributed
    solve = _setups("paper-s2", [1, 2], controller_options={"abrinftsmc": {
        "formation_reference": "consensus", "neighbour_acceleration": "solve"}})
    assert packing.runs_per_pack(solve, threads=1) == 1
    # every imperfection may be packed
    for name in ("paper-s2-noise", "paper-s2-packet-loss", "paper-s2-delay",
                 "paper-s2-switching", "paper-s2-rotor-fault", "paper-s2-agent-loss",
                 "takeoff-6"):
        assert packing.runs_per_pack(_setups(name, [1, 2], duration_s=0.1), threads=1) == 2
    # more than half of PACKED_AGENTS fill a pack alone
    big = packing.PACKED_AGENTS // 2 + 1
    grid = _setups("grid-1000", [1, 2], duration_s=0.01, record_period_s=0.01,
                   **{"formation.n_agents": big})
    assert packing.runs_per_pack(grid, threads=1) == 1


def test_packs_are_filled_evenly_and_a_bad_size_is_refused():
    full = packing.PACKED_AGENTS // 3  # paper-s2's runs of three agents in a full pack
    runs = _setups("paper-s2", range(1), duration_s=0.01) * (full + 1)
    half = (full + 2) // 2  # two packs of half, not a full one + 1 (+ full - 1 copies)
    assert packing.runs_per_pack(runs, threads=1) == half
    assert packing.runs_per_pack(runs, threads=2) == half
    assert packing.runs_per_pack(runs[:full], threads=1) == full
    assert packing.runs_per_pack(runs[:full], threads=2) == full // 2  # a pack per thread
    nine = runs[:9]
    assert packing.runs_per_pack(nine, threads=1, pack=3) == 3
    assert packing.runs_per_pack(nine, threads=1, pack=100) == 9
    assert packing.runs_per_pack(nine, threads=1, pack=8) == 5  # two packs of 5, not 8 + 1
    for bad in (0, -2, 2.5, True, "8"):
        with pytest.raises(ValueError, match="pack must be"):
            simulate_batch(nine, pack=bad)
    # the lane layout aims at its own size, whose loops reach their vectors
    wide = packing.PACKED_LANES // 3
    lanes = _setups("paper-s2", range(1), duration_s=0.01, state_layout="lanes") * wide
    assert wide > full and packing.runs_per_pack(lanes, threads=1) == wide
    assert packing.runs_per_pack(lanes[:full + 1], threads=1) == full + 1


def test_runs_that_differ_in_a_shared_value_are_flown_one_by_one():
    a, b = _setups("paper-s2", [1, 2], duration_s=1.0)
    b = dataclasses.replace(b, inputs=b.inputs._replace(
        safety=b.inputs.safety._replace(flyaway_m=b.inputs.safety.flyaway_m / 2)))
    with pytest.raises(packing.Unpackable, match="safety.flyaway_m"):
        packing.pack_inputs([a.inputs, b.inputs])
    _assert_same(simulate_batch([a, b], pack=2), simulate_batch([a, b], pack=1))


def test_unpack_cuts_each_runs_part():
    setups = _setups("paper-s2", [1, 2, 3])
    from quadswarm.simulator import _live_state

    lives = [_live_state(s) for s in setups]
    live = packing.pack_live(lives)
    assert live.x.shape == (9, 12)
    for j, one in enumerate(lives):
        part = packing.unpack(live, 3, j, packing.LIVE_AXES)
        np.testing.assert_array_equal(part.x, one.x)
        np.testing.assert_array_equal(part.progress, one.progress)
        assert part.links.held.shape == one.links.held.shape


def test_a_batch_of_three_flies_two_packs_and_equals_the_runs_alone():
    # 2 cores: packs of 2, the second one run and its copy (one wind twice)
    import quadswarm as qs

    out = qs.run_batch("paper-s2", [1, 2, 3], duration_s=0.5, threads=2)
    for seed, ds in zip([1, 2, 3], out.dataset.transpose("run", ...).position, strict=True):
        alone = qs.run("paper-s2", duration_s=0.5, seed=seed).dataset.position
        np.testing.assert_array_equal(ds.values, alone.values)


def test_a_controller_from_a_file_is_packed_when_it_says_it_is_distributed():
    path = "examples/controllers/pd_position.py:PD"
    sc = load_scenario("paper-s2").with_changes(duration_s=2.0)
    setups = [build_setup(sc.with_changes(seed=s), path) for s in (1, 2, 3)]
    assert setups[0].controller.distributed is True
    assert packing.runs_per_pack(setups, threads=1) == 3
    _assert_same(simulate_batch(setups, pack=3), simulate_batch(setups, pack=1))
    undeclared = [dataclasses.replace(s, controller=dataclasses.replace(
        s.controller, distributed=False)) for s in setups]
    assert packing.runs_per_pack(undeclared, threads=1) == 1  # the default: one by one


LANE_CONTROLLER = """
import math
from quadswarm.controllers import Controller, ControllerOptions, jit
from quadswarm.vehicle import ATT, RATE, VEL


class Options(ControllerOptions):
    pass


@jit
def {name}(t, period, sensed, leader, network, nominal, p, cs, work, cmd{lanes}):
    n = sensed.shape[0]
    {scratch}
    if scratch.shape[0] != 2 or scratch.shape[1] != (3 * n + 7) // 8 * 8:
        cmd.u[:] = math.nan  # not the contract's (R, C N to a multiple of 8): it stops at once
        return
    for i in range(n):  # agent i's columns 3 i ... 3 i + 2: its attitude errors and rates
        for a in range(3):
            scratch[0, 3 * i + a] = -sensed[i, ATT + a]
            scratch[1, 3 * i + a] = sensed[i, RATE + a]
    for c in range(scratch.shape[1]):  # one loop over every agent's columns (and the padding)
        scratch[0, c] = 40.0 * scratch[0, c] - 12.0 * scratch[1, c]
    for i in range(n):
        climb = 2.0 - 2.0 * sensed[i, VEL + 2]  # twice the nominal weight at rest: climbs
        cmd.u[i, 0] = nominal[i].mass_kg * nominal[i].gravity_mps2 * climb
        for a in range(3):
            cmd.u[i, 1 + a] = nominal[i].inertia_kgm2[a] * scratch[0, 3 * i + a]


HOLD = Controller(name="hold", summary="attitude hold, climbing", options=Options,
                  params=(), state=(), work=(), build=lambda o, x0, period: ({{}}, {{}}),
                  step={name}, distributed=True{declared})
"""


def test_a_lane_scratch_holds_each_agents_columns_alone_and_in_a_pack(tmp_path):
    # the same hold law with its scratch in the contract's lanes, and with an array of its own
    with_lanes = tmp_path / "with_lanes.py"
    with_lanes.write_text(LANE_CONTROLLER.format(name="lane_step", lanes=", lanes",
                                                 scratch="scratch = lanes",
                                                 declared=", lanes=(2, 3)"))
    own = tmp_path / "own.py"
    own.write_text(LANE_CONTROLLER.format(name="own_step", lanes="",
                                          scratch="scratch = np.zeros((2, (3 * n + 7) // 8 * 8))",
                                          declared="").replace("import math",
                                                               "import math\nimport numpy as np"))
    sc = load_scenario("paper-s2").with_changes(duration_s=1.0)
    setups = [build_setup(sc.with_changes(seed=s), f"{with_lanes}:HOLD") for s in (1, 2, 3)]
    assert setups[0].controller.lane_scratch(3).shape == (2, 16)  # 9 columns and padding
    packed, alone = simulate_batch(setups, pack=3), simulate_batch(setups, pack=1)
    assert all(r.status == "ok" for r in alone)
    _assert_same(packed, alone)
    for seed, r in zip((1, 2, 3), alone, strict=True):
        theirs = simulator.simulate(build_setup(sc.with_changes(seed=seed), f"{own}:HOLD"))
        np.testing.assert_array_equal(r.dataset.position.values, theirs.dataset.position.values)


def test_an_interrupted_pack_with_a_diverged_run_reports_the_others_interrupted():
    setups = _setups("paper-s1", range(3), duration_s=2.0)
    _diverging(setups, 1, 0, lambda row: row.__setitem__(VEL, np.nan))  # diverges at step 0

    def interrupt(fraction):  # Ctrl-C after the first chunk
        raise KeyboardInterrupt

    out = simulate_batch(setups, pack=3, threads=1, progress=interrupt)
    assert [r.status for r in out] == ["interrupted", "diverged", "interrupted"]
    assert out[1].steps == 0 and "agent 1" in out[1].message
    assert out[0].steps == out[2].steps > 0  # they flew on past the divergence
    for r in (out[0], out[2]):
        assert r.message.startswith(f"interrupted at t = {r.steps * setups[0].dt_s:.4f} s")
        assert np.isfinite(r.dataset.position).all()


def test_a_batch_stops_after_the_chunk_in_which_any_run_was_interrupted(monkeypatch):
    # with packs, the run that saw Ctrl-C need not be the chunk's last one
    import quadswarm as qs
    from quadswarm import api

    calls = []

    def first_run_interrupted(setups, threads=None):
        calls.append(len(setups))
        out = simulate_batch(setups, threads=threads)
        out[0].status = "interrupted"
        return out

    monkeypatch.setattr(api, "simulate_batch", first_run_interrupted)
    out = qs.run_batch("paper-s1", [1, 2, 3, 4], duration_s=0.2, chunk_size=2)
    assert calls == [2] and list(out.metrics["status"]) == ["interrupted", "ok"]


def test_the_wall_time_of_a_packed_batch_is_shared_by_its_runs():
    setups = _setups("paper-s1", range(4), duration_s=1.0)
    _diverging(setups, 0, 2, lambda row: row.__setitem__(VEL, np.nan))
    out = simulate_batch(setups, pack=4, threads=1)
    assert [r.status for r in out] == ["diverged", "ok", "ok", "ok"]
    assert len({r.wall_time_s for r in out}) == 1 and out[0].wall_time_s > 0
