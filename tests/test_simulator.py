"""The closed loop: integrator order, exit statuses, the paper's scenarios, generality."""

import math
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

import quadswarm as qs
from quadswarm.config import build_setup, load_scenario
from quadswarm.simulator import simulate

from .helpers import open_loop


def test_free_fall_is_exact_for_rk4():
    res = simulate(build_setup(open_loop(1.0, 0.01, z0=10.0)))
    assert res.ok
    t = res.dataset.time.values
    z = res.dataset.position.sel(agent=1, axis="z").values
    np.testing.assert_allclose(z, 10.0 - 0.5 * 9.81 * t**2, atol=1e-10)


def test_hover_trim_holds_position():
    res = simulate(build_setup(open_loop(5.0, 0.001, hover_trim=True, record_period_s=0.1,
                                         drag=True, friction=True, gyroscopic=True)))
    pos = res.dataset.position.sel(agent=1).values
    np.testing.assert_allclose(pos - pos[0], 0.0, atol=1e-9)


def _final_state(dt):
    # smooth nonlinear case: thrust above trim, small torques, drag, friction, gyroscopic
    sc = open_loop(1.0, dt, inputs=(17.0, 0.004, -0.003, 0.002), drag=True, friction=True,
                   gyroscopic=True, record_period_s=0.05)
    ds = simulate(build_setup(sc)).dataset
    return np.concatenate([ds.position.values[-1].ravel(), ds.attitude.values[-1].ravel()])


def test_rk4_converges_with_fourth_order():
    ref = _final_state(0.05 / 64)
    errors = [np.abs(_final_state(dt) - ref).max() for dt in (0.05, 0.025, 0.0125)]
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all(orders > 3.7) and np.all(orders < 4.3), (errors, orders)


def test_crash_is_reported_with_time_and_agent_and_history_kept():
    sc = open_loop(3.0, 0.001, z0=1.0, record_period_s=0.01)
    res = simulate(build_setup(sc))
    assert res.status == "diverged"
    t_crash = math.sqrt(2 * (1.0 + 0.05) / 9.81)
    assert "agent 1" in res.message and "crash" in res.message
    t_msg = float(res.message.split("t = ")[1].split(" s")[0])
    assert t_msg == pytest.approx(t_crash, abs=2e-3)
    ds = res.dataset
    assert ds.time.values[-1] <= t_crash and ds.time.values[-1] > t_crash - 0.02
    assert np.all(np.isfinite(ds.position.values))


def test_tilt_beyond_limit_is_a_divergence():
    sc = open_loop(5.0, 0.001, inputs=(16.0, 0.5, 0.0, 0.0), record_period_s=0.01)
    res = simulate(build_setup(sc))
    assert res.status == "diverged" and "tilt" in res.message
    assert np.degrees(np.abs(res.dataset.attitude.sel(angle="phi").values)).max() < 91


def _assert_paper_claims(result, settle_s=10.0):
    m = result.metrics
    assert result.ok, result.message
    for agent, axes in m["settling_time_s"].items():
        for axis, value in axes.items():
            assert value is not None and value < settle_s, (agent, axis, value)
    worst_rmse = max(v for a in m["rmse_after_transient_m"].values() for v in a.values())
    assert worst_rmse < 0.01
    assert m["adjacent_distance_m"]["max_abs_error_after_transient"] < 0.02
    assert m["leader_distance_m"]["max_abs_error_after_transient"] < 0.02


@pytest.mark.parametrize("preset", ["paper-s1", "paper-s2"])
def test_paper_scenarios_converge(preset):
    result = qs.run(preset)
    _assert_paper_claims(result)
    assert result.metrics["adjacent_distance_m"]["target"] == pytest.approx(3.0)
    assert result.metrics["leader_distance_m"]["target"] == pytest.approx(math.sqrt(3))


def test_hexagon_ring_with_other_leader_converges():
    result = qs.run("hexagon-6")
    assert result.dataset.sizes["agent"] == 6
    assert len(result.metrics["adjacent_distance_m"]["final"]) == 6
    _assert_paper_claims(result)


def test_literal_reading_diverges_and_keeps_history():
    result = qs.run("paper-s1", controller="abrinftsmc-literal", duration_s=10.0)
    assert result.status == "diverged"
    t_end = float(result.dataset.time[-1])
    assert 0.5 < t_end < 5.0
    assert np.all(np.isfinite(result.dataset.position.values))
    assert result.metrics["status"] == "diverged"


def test_sampled_and_held_controller_agrees_with_every_step():
    fast = qs.run("paper-s1", duration_s=30.0)
    held = qs.run("paper-s1", duration_s=30.0, control_period_s=0.004)
    assert held.ok
    e_fast = fast.dataset.formation_error.sel(time=slice(20, None))
    e_held = held.dataset.formation_error.sel(time=slice(20, None))
    assert float(np.abs(e_held - e_fast).max()) < 2e-3


@pytest.mark.parametrize("source", ["delayed", "zero"])
def test_neighbour_acceleration_alternatives_also_converge(source):
    result = qs.run("paper-s1", duration_s=30.0, controller_options={
        "abrinftsmc": {"formation_reference": "consensus", "neighbour_acceleration": source}})
    _assert_paper_claims(result)


def test_adaptive_gains_recorded_and_non_decreasing():
    result = qs.run("paper-s1", duration_s=5.0)
    state = result.dataset.controller_state
    k = state.sel(controller_var=[v for v in state.controller_var.values if v[0] == "k"])
    assert k.sizes["controller_var"] == 12
    assert float(k.sel(controller_var="k1_x").isel(time=0)[0]) == pytest.approx(2.0)
    assert np.all(np.diff(k.values, axis=0) >= -1e-15)  # law 40 without leakage only grows


def test_same_seed_same_run_and_provenance():
    a = qs.run("paper-s2", duration_s=3.0)
    b = qs.run("paper-s2", duration_s=3.0)
    c = qs.run("paper-s2", duration_s=3.0, seed=99)
    np.testing.assert_array_equal(a.dataset.position.values, b.dataset.position.values)
    assert not np.array_equal(a.dataset.wind.values, c.dataset.wind.values)
    attrs = a.dataset.attrs
    assert attrs["seed"] == 2 and attrs["scenario"] == "paper-s2"
    assert attrs["quadswarm_version"] and "figure-eight" in attrs["scenario_yaml"]


# --- actuator limits: paper-s1-limited ----------------------------------------------------------


def _limited(duration_s: float, **abrinftsmc) -> qs.RunResult:
    sc = qs.load_scenario("paper-s1-limited")
    options = {**sc.controller_options["abrinftsmc"], **abrinftsmc}
    return qs.run(sc, duration_s=duration_s, controller_options={"abrinftsmc": options})


def test_limited_preset_flies_with_anti_windup():
    """paper-s1-limited's ABRINFTSMC options (caps + anti-windup) fly the rotor-limited F450:
    thrust within the 36 N it has, the formation as tight as unsaturated paper-s1."""
    result = _limited(30.0)
    assert qs.load_scenario("paper-s1-limited").controller_options["abrinftsmc"]["anti_windup"]
    _assert_paper_claims(result, settle_s=5.0)
    assert result.metrics["peak"]["thrust_N"] <= 36.0 + 1e-9
    assert result.metrics["peak"]["tilt_deg"] < 45.0


def test_limited_preset_diverges_without_anti_windup():
    result = _limited(5.0, anti_windup=False)
    assert result.status == "diverged" and "tilt" in result.message
    assert float(result.dataset.time[-1]) < 3.0


# --- chunks and interrupts ---------------------------------------------------------------------


@pytest.fixture(scope="module")
def windy_setup():
    return build_setup(load_scenario("paper-s2").with_changes(duration_s=3.0))


def test_results_do_not_depend_on_where_the_loop_returns(windy_setup):
    whole = simulate(windy_setup, chunk_s=60.0).dataset
    pieces = simulate(windy_setup, chunk_s=1e-9).dataset  # 16-step chunks
    for var in ("position", "attitude", "thrust", "torque", "wind", "controller_state"):
        np.testing.assert_array_equal(whole[var].values, pieces[var].values)


def test_an_interrupt_keeps_the_history_so_far(windy_setup):
    seen = []

    def progress(fraction):
        seen.append(fraction)
        if len(seen) == 20:
            raise KeyboardInterrupt

    r = simulate(windy_setup, chunk_s=1e-9, progress=progress)
    assert r.status == "interrupted" and not r.ok
    n = r.dataset.sizes["time"]
    assert 1 < n < windy_setup.n_records
    assert r.message.startswith("interrupted at t = ") and "history kept up to" in r.message
    full = simulate(windy_setup).dataset
    np.testing.assert_array_equal(r.dataset.position.values, full.position.values[:n])
    assert all(0 < f <= 1 for f in seen) and seen == sorted(seen)


INTERRUPTED = """
import signal, sys, time, quadswarm as qs
# SIGINT as a terminal gives it, whatever the test process's own disposition and mask were
signal.signal(signal.SIGINT, signal.default_int_handler)
signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})
from quadswarm.config import build_setup, load_scenario
from quadswarm.simulator import simulate
setup = build_setup(load_scenario("paper-s1").with_changes(duration_s=2000.0,
                                                           record_period_s=0.1))
started = []
def progress(fraction):
    if not started:
        started.append(time.perf_counter())
        print("running", flush=True)
r = simulate(setup, progress=progress)
print(r.status, float(r.dataset.time[-1]), time.monotonic(), time.perf_counter() - started[0],
      flush=True)
"""


def test_sigint_stops_a_long_run_promptly():
    """From the signal to simulate() returning (the process's exit not counted): the loop
    returns every ~0.1 s; under load the dataset of what was computed takes a few tenths more.
    A loop that did not return would run for minutes."""
    proc = subprocess.Popen([sys.executable, "-c", INTERRUPTED], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        assert proc.stdout.readline().strip() == "running"
        time.sleep(2.0)
        sent = time.monotonic()  # system-wide clock, the same in the child
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=30)
    finally:
        proc.kill()
    status, last, returned, ran = out.split()
    assert status == "interrupted", (f"the run ended {status!r} after {float(ran):.1f} s of "
                                     f"its loop, the signal sent 2 s in; stderr: {err}")
    assert 1.0 < float(last) < 2000.0
    waited = float(returned) - sent
    assert waited < 2.0, f"the run took {waited:.2f} s to stop"


def test_the_real_time_factor_counts_the_time_flown_not_the_last_record():
    # an agent of a hundred-thousandth of its mass flies away at once: diverged after 6 ms, its
    # history kept only at t = 0 (records every 10 ms); the loop flew 6 ms, not none
    r = qs.run("paper-s1", duration_s=0.05, **{"uncertainty.mass": -0.99999})
    assert r.status == "diverged" and r.message.startswith("diverged at t = 0.0060 s")
    assert float(r.dataset.time[-1]) == 0.0
    assert r.simulated_s == pytest.approx(0.006)
    assert r.real_time_factor == pytest.approx(0.006 / r.wall_time_s)
    done = qs.run("paper-s1", duration_s=0.05)
    assert done.simulated_s == pytest.approx(0.05)
