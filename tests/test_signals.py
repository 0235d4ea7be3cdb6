"""Trajectories (eqs 63, 65), gusts (eq 62), discrete gusts, wind drag (eq 64), sliding-mode
blocks."""

import math

import numba
import numpy as np
import pytest

import quadswarm as qs
from quadswarm import _jit
from quadswarm.config import build_setup, load_scenario
from quadswarm.disturbances import (
    BLOCK_STEPS,
    drag,
    gusts_active,
    one_minus_cosine,
    shared_block,
    shared_disturbances,
    wind_at,
)
from quadswarm.smc import adaptive_gain_rates, reaching_law, saturation, sig
from quadswarm.trajectory import SumOfSines, circle, figure_eight, sum_of_sines, sum_of_sines_work

from .helpers import libm_calls
from .test_elementary import PACKED, _host_has_avx2


@pytest.mark.parametrize("traj", [circle(), figure_eight(),
                                  SumOfSines.from_axes([{"offset": 1, "rate": 0.3,
                                                         "terms": [(1, 2, 0.1), (0.5, 3, 1)]},
                                                        {}, {"terms": [(2, 0.5, 0)]}])])
def test_analytic_derivatives_match_finite_differences(traj):
    h = 1e-5
    for t in (0.0, 1.3, 17.0):
        p_m, p_0, p_p = (traj.evaluate(t + k * h) for k in (-1, 0, 1))
        np.testing.assert_allclose(p_0[1], (p_p[0] - p_m[0]) / (2 * h), atol=1e-6)
        np.testing.assert_allclose(p_0[2], (p_p[1] - p_m[1]) / (2 * h), atol=1e-6)


def test_paper_trajectories():
    for t in np.linspace(0, 30, 7):
        p = circle().evaluate(t)[0]
        assert p == pytest.approx([2.5 * math.cos(0.2 * t), 2.5 * math.sin(0.2 * t), 3.0])
        q = figure_eight().evaluate(t)[0]
        assert q == pytest.approx([2.5 * math.cos(0.2 * t), 2.5 * math.sin(0.4 * t), 3.0])


def _shared(dist, t):
    block = shared_block(dist)
    block.times[:3] = t
    block.active[0] = gusts_active(dist, t)
    shared_disturbances(1, dist.gusts, dist.discrete, dist.wind, block)
    out = block.table[0, 0]
    return out[:6], out[12:]


def test_gusts_eq62_switch_on_and_off():
    dist = build_setup(load_scenario("paper-s1")).inputs.disturbances
    assert not gusts_active(dist, 14.999) and gusts_active(dist, 15.0)
    assert np.all(_shared(dist, 14.999)[0] == 0)
    t = 20.0
    expected = [
        -1.6 * math.sin(0.1 * t) + 0.8 * math.sin(0.44 * t) + 0.16 * math.sin(1.75 * t)
        + 0.112 * math.sin(0.28 * t),
        math.sin(0.4 * t) + math.cos(0.7 * t), 0.8 * math.cos(0.7 * t),
        *[0.02 * math.cos(0.7 * t)] * 3,
    ]
    np.testing.assert_allclose(_shared(dist, t)[0], expected, atol=1e-12)
    off = build_setup(load_scenario("paper-s1").with_changes(
        disturbances={"gusts": {"on_s": 15.0, "off_s": 25.0}})).inputs.disturbances
    assert gusts_active(off, 24.999) and not gusts_active(off, 25.0)
    assert np.all(_shared(off, 25.0)[0] == 0)


@numba.njit(error_model="numpy", fastmath=_jit.FASTMATH)  # as the loop compiles it
def _sum_of_sines_into(base, terms, times, derivatives, work, out):
    sum_of_sines(base, terms, times, derivatives, work, out)


def _sum_of_sines(base, terms, times, derivatives):
    out = np.zeros((3, base.shape[0], times.size))  # the scratch made in Python, as the loop's
    _sum_of_sines_into(base, terms, times, derivatives, sum_of_sines_work(terms, times.size), out)
    return out


@pytest.mark.parametrize("derivatives", [False, True])
def test_the_loops_sum_of_sines_over_many_times_is_the_closed_form(derivatives):
    # the loop's form (all times at once, the sines in lanes) against the closed form with
    # libm: the gusts (their value only) and the figure-eight (value and two derivatives)
    gusts = build_setup(load_scenario("paper-s1")).inputs.disturbances.gusts
    path = gusts if not derivatives else figure_eight()
    times = np.concatenate([np.linspace(0.0, 100.0, 301), [1e4, 3.6e5]])
    got = _sum_of_sines(path.base, path.terms, times, derivatives)
    amp, w, phase = (path.terms[:, :, c][:, :, None] for c in range(3))
    arg = w * times + phase
    want = np.stack([path.base[:, :1] + path.base[:, 1:] * times + (amp * np.sin(arg)).sum(1),
                     path.base[:, 1:] + (amp * w * np.cos(arg)).sum(1),
                     -(amp * w * w * np.sin(arg)).sum(1)])
    rows = 3 if derivatives else 1
    # within a few units in the last place of each term's argument ω t + φ (rounded alike or
    # not, with a multiply-add fused or not) and of the sums
    tol = np.stack([(np.abs(amp * w**r) * (np.abs(arg) + 1.0)).sum(1) for r in range(3)])
    assert np.all(np.abs(got[:rows] - want[:rows]) <= 4e-16 * tol[:rows] + 1e-15)
    assert not derivatives or np.abs(got[1:]).max() > 0.1  # the derivatives were computed
    one = SumOfSines(path.base, path.terms).evaluate(times[7])  # the same code at one time
    np.testing.assert_allclose(got[:rows, :, 7], one[:rows], rtol=0.0, atol=1e-15)
    if _host_has_avx2() and not _jit.LIBM:
        asm = _sum_of_sines_into.inspect_asm(_sum_of_sines_into.signatures[-1])
        assert sum(bool(PACKED.search(line)) for line in asm.splitlines()) >= 20
        assert not libm_calls(asm), "libm in the sum of sines"


def _tabulated(inputs, first, count, dt=1e-3):
    from quadswarm.simulator import path_block, tabulate

    block, lead = shared_block(inputs.disturbances), path_block(inputs.leader)
    tabulate(first, count, dt, inputs.leader, inputs.disturbances, block, lead)
    return block.table[:count].copy(), lead.values[:, :, :count + 1].copy()


def test_tabulated_disturbances_do_not_depend_on_where_the_block_starts():
    # the loop tabulates the time-only disturbances BLOCK_STEPS steps at a time from wherever
    # it (re)starts: a step's rows (and the leader's path at its t_k) are the same bits in any
    # block, the gusts switch on at the step that starts at on_s (all three rows), and a
    # step's t_k+1 row is the next one's t_k
    sc = load_scenario("paper-s1").with_changes(disturbances={
        "gusts": {"on_s": 0.0305, "off_s": 0.0705},
        "discrete_gusts": [{"on_s": 0.02, "length_s": 0.05, "wind_mps": (1.0, -2.0, 0.5),
                            "accel_mps2": (0.1, 0.0, -0.2)}]})
    inputs = build_setup(sc).inputs
    dist = inputs.disturbances
    whole, path = _tabulated(inputs, 0, BLOCK_STEPS)
    for first in (1, 17, 31, 40):
        part, part_path = _tabulated(inputs, first, BLOCK_STEPS - first)
        np.testing.assert_array_equal(part, whole[first:])
        np.testing.assert_array_equal(part_path, path[:, :, first:])
    leader = SumOfSines(inputs.leader.base, inputs.leader.terms)
    np.testing.assert_allclose(path[:, :, 40], leader.evaluate(0.04), rtol=0.0, atol=1e-15)
    on = [bool(np.any(whole[j, :, :6])) for j in range(BLOCK_STEPS)]
    assert on == [31 <= j <= 70 for j in range(BLOCK_STEPS)]  # 0.0305 s <= j ms < 0.0705 s
    assert np.any(whole[25, :, 6:] != 0) and not np.any(whole[5, :, 6:])  # the 1-cosine gust
    for j in range(BLOCK_STEPS - 1):
        if on[j] == on[j + 1]:
            np.testing.assert_array_equal(whole[j, 2], whole[j + 1, 0])
    for j, row in ((31, 0), (45, 1), (63, 2)):
        t = 1e-3 * (j + 0.5 * row)
        np.testing.assert_array_equal(whole[j, row, :6], _shared(dist, t)[0])


@pytest.mark.parametrize("streams", ["shared", "own", "pack"])
def test_wind_streams_shared_by_several_agents_are_tabulated(streams):
    # one stream for all agents: its wind at every stage time is in the block's [15:18] (the
    # agents then read it there); the runs of a pack (quadswarm.packing): stream s at
    # [15 + 3 s : 18 + 3 s]; a stream per agent: nothing tabulated, each interpolates its own
    from quadswarm.disturbances import TIME_ONLY_WIDTH
    from quadswarm.packing import pack_inputs

    sc = load_scenario("paper-s2").with_changes(
        disturbances={"wind": {"mean_mps": (3.0, 2.0, 0.0), "dryden": {"w20_mps": 8.0},
                               "shared": streams != "own"}})
    inputs = build_setup(sc).inputs
    if streams == "pack":
        inputs = pack_inputs([inputs, build_setup(sc.with_changes(seed=5)).inputs])
    table, _ = _tabulated(inputs, 1000, BLOCK_STEPS)
    w = inputs.disturbances.wind
    if streams == "own":
        assert w.series.shape[1] == 3 and table.shape[2] == TIME_ONLY_WIDTH
        return
    n_streams = w.series.shape[1]
    assert n_streams == (2 if streams == "pack" else 1)
    assert table.shape[2] == TIME_ONLY_WIDTH + 3 * n_streams
    for s in range(n_streams):
        got = table[:, :, TIME_ONLY_WIDTH + 3 * s : TIME_ONLY_WIDTH + 3 * s + 3]
        want = np.empty_like(got)
        for j in range(BLOCK_STEPS):
            for r in range(3):
                wind_at(w.series, w.dt_s, 1e-3 * (1000 + j) + 0.5e-3 * r, s, want[j, r])
        np.testing.assert_allclose(got, want, rtol=0.0, atol=1e-14)
        assert np.abs(got).max() > 0.1  # a wind, not zeros
    if streams == "pack":
        assert not np.array_equal(table[:, :, 15:18], table[:, :, 18:21])  # two winds


def test_one_minus_cosine_profile():
    on, length = 2.0, 4.0
    assert one_minus_cosine(on, on, length) == 0.0
    assert one_minus_cosine(on + length, on, length) == 0.0
    assert one_minus_cosine(on + 0.5 * length, on, length) == pytest.approx(1.0)
    assert one_minus_cosine(1.0, on, length) == 0.0 == one_minus_cosine(7.0, on, length)
    t = np.linspace(on, on + length, 4001)
    f = np.array([one_minus_cosine(x, on, length) for x in t])
    assert np.trapezoid(f, t) == pytest.approx(0.5 * length, rel=1e-6)  # mean 1/2 over T
    slope = np.gradient(f, t)
    assert abs(slope[1]) < 1e-2 and abs(slope[-2]) < 1e-2  # it starts and ends smoothly


def _hovering(gust: dict, **disturbances):
    """paper-s1's agents holding a hover trim where they start, no drag terms but the
    wind's, with one discrete gust."""
    return load_scenario("paper-s1").with_changes(
        duration_s=1.0, record_period_s=0.001, uncertainty={}, controller="open-loop",
        controller_options={"open-loop": {"hover_trim": True}},
        vehicle={"drag": False, "gyroscopic": False, "friction": False},
        disturbances={"discrete_gusts": [gust], **disturbances})


def test_discrete_gust_as_wind_has_its_peak_and_duration():
    sc = _hovering({"on_s": 0.2, "length_s": 0.4, "wind_mps": [5.0, -2.0, 0.0]},
                   wind={"mean_mps": [1.0, 0.0, 0.0], "drag_per_m": 0.04})
    wind = qs.run(sc).dataset.wind.isel(agent=0)
    np.testing.assert_allclose(wind.sel(time=0.4).values, [6.0, -2.0, 0.0], atol=1e-12)
    before, after = wind.sel(time=slice(0.0, 0.2)), wind.sel(time=slice(0.6, None))
    np.testing.assert_allclose(before.values, [[1.0, 0.0, 0.0]] * before.sizes["time"])
    np.testing.assert_allclose(after.values, [[1.0, 0.0, 0.0]] * after.sizes["time"])
    inside = wind.sel(time=slice(0.2001, 0.5999)).sel(axis="x")
    assert np.all(inside.values > 1.0)


def test_discrete_gust_as_acceleration_gives_its_velocity_change():
    """A push a(t) = a_peak (1 − cos)/2 over T on a hovering vehicle without drag changes its
    velocity by a_peak T / 2 and nothing else."""
    sc = _hovering({"on_s": 0.1, "length_s": 0.5, "accel_mps2": [0.0, 2.0, 0.0]})
    ds = qs.run(sc).dataset
    v = ds.velocity.isel(agent=0)
    np.testing.assert_allclose(v.isel(time=-1).values, [0.0, 2.0 * 0.5 / 2, 0.0], atol=1e-9)
    np.testing.assert_allclose(v.sel(time=0.1).values, 0.0, atol=1e-12)


def test_quadratic_drag_eq64():
    velocity, wind = (1.0, -2.0, 0.0), (3.0, 0.0, 0.0)
    got = [drag(0.5, v - w, 0.04) for v, w in zip(velocity, wind, strict=True)]
    np.testing.assert_allclose(got, [0.5 + 0.04 * 4, 0.5 + 0.04 * 4, 0.5])  # along the wind


def test_wind_interpolation_and_hold():
    series = np.zeros((3, 2, 3))
    series[1, 1] = (2.0, 4.0, 6.0)
    out = np.zeros(3)
    wind_at(series, 0.5, 0.25, 1, out)
    np.testing.assert_allclose(out, (1.0, 2.0, 3.0))
    wind_at(series, 0.5, 99.0, 1, out)
    np.testing.assert_allclose(out, 0.0)


def test_sig_forms():
    assert sig(-8.0, 1 / 3, 0.0) == pytest.approx(-2.0)
    assert sig(0.0, 0.2, 0.0) == 0.0
    assert sig(5.0, 0.2, 0.1) == pytest.approx(5.0**0.2, rel=1e-3)  # far from zero: same
    slope = sig(1e-8, 0.2, 0.1) / 1e-8
    assert slope == pytest.approx(0.1 ** (0.2 - 1))  # finite gain at zero
    assert sig(-0.3, 0.2, 0.1) == -sig(0.3, 0.2, 0.1)  # odd


def test_reaching_adaptive_saturation():
    assert reaching_law(0.5, 2.0, 1.0, 0.5, 0.0) == pytest.approx(-(1.0 + 0.5**0.5))
    dk1, dk2 = adaptive_gain_rates(-0.5, 0.1, 0.2, 0.2, 0.0, 2, 1.67, 2, 1.67)
    assert dk1 == pytest.approx(0.1 * 0.25) and dk2 == pytest.approx(0.2 * 0.5**1.2)
    dk1, _ = adaptive_gain_rates(0.0, 0.1, 0.2, 0.2, 1.0, 3.0, 1.67, 2.0, 1.67)
    assert dk1 == pytest.approx(-1.0)  # leakage pulls back to the reference
    assert saturation(0.05, 0.1) == 0.5 and saturation(-3, 0.1) == -1 and saturation(2, 0) == 1
