"""The lane layout of the plant (quadswarm.lanes) against the row layout it replaces."""

from __future__ import annotations

import re

import numba
import numpy as np
import pytest

import quadswarm as qs
from quadswarm import _jit, disturbances, lanes, simulator
from quadswarm.disturbances import agent_disturbance
from quadswarm.vehicle import ATT, VEL, QuadParams, body_constants, plant_derivative

from .helpers import libm_calls


@numba.njit(error_model="numpy")
def _rows(x, u, omega_r, accel, params, out):
    for i in range(x.shape[0]):
        plant_derivative(x[i], u[i], omega_r[i], accel[:, i], params[i], out[i])


def _agents(n, rng):
    """n agents with different parameters, both friction forms, random states and inputs."""
    base = QuadParams.dji_f450()
    params = np.stack([
        base.with_overrides(mass_kg=base.mass_kg * rng.uniform(0.7, 1.3)).plant_record(
            friction_odd=bool(i % 2)) for i in range(n)])
    x = rng.normal(size=(n, 12)) * np.r_[[1.0] * 6, [0.5] * 3, [3.0] * 3]
    u = np.column_stack([rng.uniform(5, 40, n), rng.normal(size=(n, 3))])
    return params, x, u, rng.normal(size=n) * 300.0, rng.normal(size=(6, n))


def _lanes(params, x, u, omega_r, accel):
    w = lanes.lane_work(params)
    inputs = np.ascontiguousarray(np.vstack([u.T, omega_r]))  # C order, as in the loop
    out = np.empty((12, x.shape[0]))
    lanes.plant_lanes(np.ascontiguousarray(x.T), inputs, accel, w.body, out)
    return out.T


def test_plant_lanes_equals_the_row_layout_agent_by_agent():
    rng = np.random.default_rng(7)
    params, x, u, omega_r, accel = _agents(37, rng)  # not a multiple of any vector width
    rows = np.empty_like(x)
    _rows(x, u, omega_r, accel, params, rows)
    got = _lanes(params, x, u, omega_r, accel)
    # the same operations in the same order; only sin and cos round differently (<= 2 ulp)
    np.testing.assert_allclose(got, rows, rtol=1e-14, atol=1e-12)
    assert not np.array_equal(params["friction_odd"], np.zeros(37, bool))


def test_hover_is_an_equilibrium_in_lanes():
    params = np.stack([QuadParams.dji_f450().plant_record()] * 5)
    x = np.zeros((5, 12))
    x[:, 2] = np.arange(5.0)  # at any height
    m, g = params["mass_kg"], params["gravity_mps2"]
    u = np.column_stack([m * g, np.zeros((5, 3))])
    out = _lanes(params, x, u, np.zeros(5), np.zeros((6, 5)))
    np.testing.assert_allclose(out, 0.0, atol=4e-15)  # (m g) / m - g rounds
    # and free fall without thrust: z'' = -g exactly, nothing else moves
    out = _lanes(params, x, np.zeros((5, 4)), np.zeros(5), np.zeros((6, 5)))
    np.testing.assert_array_equal(out[:, VEL + 2], -g)
    assert np.all(np.delete(out, VEL + 2, axis=1) == 0.0)


@pytest.mark.parametrize("preset", ["paper-s1", "paper-s2"])
def test_lanes_and_rows_fly_the_same_whole_run(preset):
    scenario = qs.load_scenario(preset)
    rows = qs.run(scenario)
    lane = qs.run(scenario.with_changes(state_layout="lanes"))
    assert rows.status == lane.status == "ok"
    for name, tol in (("position", 1e-9), ("attitude", 1e-9), ("thrust", 1e-6)):
        a, b = rows.dataset[name].values, lane.dataset[name].values
        np.testing.assert_allclose(b, a, rtol=0, atol=tol, err_msg=name)


def test_the_layout_is_validated():
    with pytest.raises(ValueError, match="state_layout"):
        qs.load_scenario("paper-s1").with_changes(state_layout="columns")


PACKED = re.compile(r"\bv(?:mul|add|sub|fmadd\w*|div|blendv|cmp\w*)pd\s+.*%[yz]mm")


def _host_has_avx2() -> bool:
    import llvmlite.binding as llvm
    return bool(llvm.get_host_cpu_features().get("avx2", False))


@pytest.mark.skipif(not _host_has_avx2(), reason="the CPU has no AVX2: nothing to vectorize to")
@pytest.mark.skipif(_jit.LIBM, reason="QUADSWARM_LIBM=1: sin and cos are libm's")
def test_the_plant_loop_over_lanes_is_vectorized():
    fresh = numba.njit(error_model="numpy")(lanes.plant_lanes.py_func)  # cached code has no IR
    params, x, u, omega_r, accel = _agents(16, np.random.default_rng(0))
    w = lanes.lane_work(params)
    fresh(np.ascontiguousarray(x.T), np.ascontiguousarray(np.vstack([u.T, omega_r])), accel, w.body,
          np.empty((12, 16)))
    signature = fresh.signatures[0]
    assert re.search(r"<(4|8) x double>", fresh.inspect_llvm(signature))
    asm = fresh.inspect_asm(signature)
    assert sum(bool(PACKED.search(line)) for line in asm.splitlines()) >= 50
    assert not libm_calls(asm), "libm in the lane loop"


def test_transposes_are_inverse():
    x = np.arange(36.0).reshape(3, 12)
    xs, back = np.empty((12, 3)), np.empty((3, 12))
    _transpose(x, xs, back)
    np.testing.assert_array_equal(xs, x.T)
    np.testing.assert_array_equal(back, x)


@numba.njit
def _transpose(x, xs, back):
    lanes.to_lanes(x, xs)
    lanes.from_lanes(xs, back)


@numba.njit
def _body_of(params, i):
    return body_constants(params[i])


def test_the_loop_scratch_is_made_for_its_layout():
    # simulator.loop_work (in Python): the layout's scratch by its type; the lane layout's
    # body constants, the one part of it that is not scratch, are what the compiled plant
    # reads of each agent's record (both friction forms, different masses)
    sc = qs.load_scenario("paper-s1")
    for layout, kind in (("rows", lanes.RowTrig), ("lanes", lanes.LaneWork)):
        setup = qs.build_setup(sc.with_changes(state_layout=layout))
        work = simulator.loop_work(setup.controller, setup.inputs).layout
        assert isinstance(work, kind), layout
        assert (work.sin.shape == (9,)) if layout == "rows" else (work.k.shape == (4, 12, 3))
    params = _agents(5, np.random.default_rng(1))[0]
    body = lanes.lane_work(params).body
    assert body.shape == (len(_body_of(params, 0)), 5)
    for i in range(5):
        np.testing.assert_array_equal(body[:, i], _body_of(params, i))
    assert len(set(body[0])) == 5 and set(body[-2]) == {0.0, 1.0}  # masses, friction forms


def test_the_row_layout_takes_sines_and_cosines_in_one_vectorized_loop():
    x = np.random.default_rng(2).uniform(-4.0, 4.0, (16, 12))
    trig = lanes.RowTrig(np.empty(48), np.empty(48), np.empty(48))
    fresh = numba.njit(error_model="numpy")(lanes.attitude_trig.py_func)  # cached: no IR
    fresh(x, trig)
    angles = x[:, ATT:ATT + 3].ravel()  # agent by agent: φ, θ, ψ
    np.testing.assert_allclose(trig.sin, np.sin(angles), rtol=0, atol=1e-15)
    np.testing.assert_allclose(trig.cos, np.cos(angles), rtol=0, atol=1e-15)
    if _host_has_avx2() and not _jit.LIBM:
        asm = fresh.inspect_asm(fresh.signatures[0])
        assert sum(bool(PACKED.search(line)) for line in asm.splitlines()) >= 20
        assert not libm_calls(asm), "libm in the loop"


def test_a_batch_does_not_mix_layouts():
    sc = qs.load_scenario("paper-s1").with_changes(duration_s=1.0)
    a, b = qs.build_setup(sc), qs.build_setup(sc.with_changes(state_layout="lanes"))
    with pytest.raises(ValueError, match="plant.layout .Lanes vs Rows.*one scenario structure"):
        qs.simulate_batch([a, b])


def _wind_cases(n, rng):
    """Disturbances of ``n`` agents with random gust gains, in both wind modes: one series
    stream per agent (each agent interpolates its own) and 2 streams shared by the agents
    (tabulated in the time-only row)."""
    sc = qs.load_scenario("paper-s2")
    dist = qs.build_setup(sc).inputs.disturbances
    gusts = dist.gusts._replace(gain=rng.uniform(0.5, 2.0, (n, 6)))
    own = dist.wind._replace(series=rng.normal(size=(50, n, 3)), dt_s=0.1,
                             stream=np.arange(n, dtype=np.int64))
    shared = dist.wind._replace(series=rng.normal(size=(50, 2, 3)), dt_s=0.1,
                                stream=np.arange(n, dtype=np.int64) % 2)
    return [dist._replace(gusts=gusts, wind=w) for w in (own, shared)]


@numba.njit(error_model="numpy", fastmath=_jit.FASTMATH)
def _agents_one_by_one(t, xs, dist, shared, out):
    row = np.empty(6)
    for i in range(xs.shape[1]):
        agent_disturbance(t, i, np.ascontiguousarray(xs[:, i]), dist, shared, row)
        out[:, i] = row


@pytest.mark.parametrize("t", [-0.05, 0.0, 1.234, 4.85, 4.9, 99.0])  # from 4.9 s on: held
def test_disturbances_in_lanes_equal_them_agent_by_agent(t):
    rng = np.random.default_rng(3)
    n = 21
    for dist in _wind_cases(n, rng):
        streams = disturbances.tabulated_streams(dist.wind)
        shared = rng.normal(size=disturbances.TIME_ONLY_WIDTH + 3 * streams)
        if streams:  # the tabulated winds are those of the series at t
            for s in range(streams):
                at = disturbances.TIME_ONLY_WIDTH + 3 * s
                disturbances.wind_at(dist.wind.series, dist.wind.dt_s, t, s,
                                     shared[at:at + 3])
        xs = rng.normal(size=(12, n)) * 3.0
        want, got, wind = np.empty((6, n)), np.empty((6, n)), np.empty((3, n))
        _agents_one_by_one(t, xs, dist, shared, want)
        lanes.disturbance_lanes(t, xs, dist, shared, wind, got)
        np.testing.assert_allclose(got, want, rtol=1e-15, atol=1e-15)
        # the wind: the agent's stream at t (linear, extrapolated before the first sample,
        # held after the last), plus the discrete gusts' wind
        series = dist.wind.series[:, dist.wind.stream]  # (samples, N, 3)
        pos = min(t / dist.wind.dt_s, series.shape[0] - 1)
        k = min(int(pos), series.shape[0] - 2)
        expect = (1 - (pos - k)) * series[k] + (pos - k) * series[k + 1]
        np.testing.assert_allclose(wind.T, expect + shared[12:15], rtol=0, atol=1e-13)
        # the accelerations: the gusts times each agent's gain plus the direct ones (eq 62),
        # minus the drag K_d r|r| of eq 64 on the velocity relative to that wind
        accel = shared[:6, None] * dist.gusts.gain.T + shared[6:12, None]
        rel = xs[VEL:VEL + 3] - wind
        accel[:3] -= dist.wind.drag_per_m[:, None] * rel * np.abs(rel)
        np.testing.assert_allclose(got, accel, rtol=1e-14, atol=1e-14)


@pytest.mark.skipif(not _host_has_avx2(), reason="the CPU has no AVX2: nothing to vectorize to")
def test_the_disturbance_loop_over_lanes_is_vectorized():
    rng = np.random.default_rng(4)
    dist = _wind_cases(16, rng)[1]
    fresh = numba.njit(error_model="numpy", fastmath=_jit.FASTMATH)(
        lanes.disturbance_lanes.py_func)
    fresh(1.0, rng.normal(size=(12, 16)), dist, rng.normal(size=21), np.empty((3, 16)),
          np.empty((6, 16)))
    asm = fresh.inspect_asm(fresh.signatures[0])
    assert sum(bool(PACKED.search(line)) for line in asm.splitlines()) >= 10
