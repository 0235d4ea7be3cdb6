"""Baseline controllers (pcfsmc, drfc, pid): building blocks, nominal stabilization, and the
steady altitude error that a heavier vehicle leaves without integral action."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numba
import numpy as np
import pytest
from scipy.optimize import brentq

from quadswarm import _jit, smc
from quadswarm.config import ScenarioError, build_setup, load_scenario
from quadswarm.controllers import get_controller, pcfsmc
from quadswarm.controllers.common import cap_thrust
from quadswarm.controllers.pcfsmc import fixed_time_surface, predicted_reaching_rate
from quadswarm.metrics import compute_metrics
from quadswarm.simulator import simulate

from . import pcfsmc_scalar as scalar

BASELINES = ("pcfsmc", "drfc", "pid")
DURATION_S = 15.0
TRANSIENT_S = 8.0
G = 9.81


def _case(uncertainty: dict | None = None):
    """paper-s1 shortened, no gusts and no modeling-uncertainty terms."""
    return load_scenario("paper-s1").with_changes(
        duration_s=DURATION_S, uncertainty=uncertainty or {}, disturbances={},
        vehicle={"drag": False, "gyroscopic": False, "friction": False})


@pytest.fixture(scope="module")
def nominal_runs():
    sc = _case()
    return {name: simulate(build_setup(sc, controller=name)) for name in BASELINES}


@pytest.fixture(scope="module")
def heavy_runs():
    sc = _case({"mass": 0.2, "inertia": 0.2})
    return {name: simulate(build_setup(sc, controller=name)) for name in BASELINES}


# --- building blocks ---------------------------------------------------------------------------


@pytest.mark.parametrize("p, eps", [(0.7, 0.05), (0.55, 0.01), (0.9, 0.2)])
def test_surface_patch_is_c1_and_nonsingular(p, eps):
    a1, a2, q = 1.3, 0.7, 1.4
    lo = fixed_time_surface(eps * (1 - 1e-9), 0.0, a1, a2, p, q, eps)
    hi = fixed_time_surface(eps * (1 + 1e-9), 0.0, a1, a2, p, q, eps)
    assert lo[0] == pytest.approx(hi[0], rel=1e-7)  # value continuous at |e1| = ε
    assert lo[1] == pytest.approx(hi[1], rel=1e-6)  # slope continuous at |e1| = ε
    s0, ds0 = fixed_time_surface(0.0, 0.3, a1, a2, p, q, eps)
    assert s0 == 0.3
    assert ds0 == pytest.approx(a1 * (2 - p) * eps ** (p - 1))  # finite at e1 = 0
    for e in (0.3, 2.0, -1.5):  # outside the patch: the fixed-time surface itself
        s, ds = fixed_time_surface(e, 0.1, a1, a2, p, q, eps)
        expect = 0.1 + a1 * math.copysign(abs(e) ** p, e) + a2 * math.copysign(abs(e) ** q, e)
        assert s == pytest.approx(expect)
        assert ds == pytest.approx(a1 * p * abs(e) ** (p - 1) + a2 * q * abs(e) ** (q - 1))
        assert fixed_time_surface(-e, -0.1, a1, a2, p, q, eps)[0] == pytest.approx(-s)


def test_predicted_reaching_never_crosses_the_manifold():
    k1, k2, a, b, h = 3.0, 2.0, 0.7, 1.3, 0.1
    for s in np.concatenate([-np.logspace(-8, 2, 60), np.logspace(-8, 2, 60)]):
        rate = predicted_reaching_rate(s, k1, k2, a, b, h)
        nxt = s + h * rate
        assert abs(nxt) <= abs(s) * (1 + 1e-12)
        assert nxt * s >= -1e-15 * s * s  # it stops at zero (to rounding), no overshoot
        law = -(k1 * math.copysign(abs(s) ** a, s) + k2 * math.copysign(abs(s) ** b, s))
        assert rate == pytest.approx(law if h * abs(law) <= abs(s) else -s / h)
    assert predicted_reaching_rate(0.0, k1, k2, a, b, h) == 0.0


@numba.njit(error_model="numpy", fastmath=_jit.FASTMATH)
def _gathered_pcfsmc(e1, e2, a1, a2, p, q, eps, k1, k2, a, b, h):
    """The PCFSMC step's two rounds of gathered powers, three axes at a time."""
    l1, l2 = pcfsmc.patch_coefficients(p, eps)
    terms = np.empty((3, pcfsmc.TERMS))
    out = np.empty((3, e1.size))
    for start in range(0, e1.size, 3):
        for a_ in range(3):
            pcfsmc.fixed_time_terms(a_, e1[start + a_], p, q, terms)
        smc.evaluate_terms(terms)
        for a_ in range(3):
            k = start + a_
            out[0, k], out[1, k] = pcfsmc.fixed_time_surface_from(
                e1[k], e2[k], a1, a2, p, q, eps, l1, l2, terms[0, a_], terms[0, 3 + a_])
        for a_ in range(3):
            pcfsmc.reaching_terms(a_, out[0, start + a_], a, b, terms)
        smc.evaluate_terms(terms)
        for a_ in range(3):
            k = start + a_
            out[2, k] = pcfsmc.predicted_reaching_rate_from(out[0, k], k1, k2, h, terms[0, a_],
                                                            terms[0, 3 + a_])
    return out


def test_the_steps_gathered_powers_give_the_scalar_surface_and_reaching_rate():
    # what PCFSMC's step computes (powers gathered per round, elementary.power, derivatives
    # from the powers) against the scalar building blocks (libm's **), across the patch edge
    rng = np.random.default_rng(5)
    eps = 0.05
    e1 = np.concatenate([rng.normal(0, 1, 300), rng.normal(0, eps, 300),
                         eps * np.array([1.0, -1.0, 1 - 1e-12, 1 + 1e-12, 0.0, 1e-300]),
                         [5e-324, -5e-324, 1e-310], 10.0 ** rng.uniform(-8, 3, 87)])
    e2 = rng.normal(0, 1, e1.size)
    args = (1.3, 0.7, 0.7, 1.4, eps)
    reach = (3.0, 2.0, 0.7, 1.3, 0.02)
    got = _gathered_pcfsmc(e1, e2, *args, *reach)
    # the reference: the same law written one power at a time (tests/pcfsmc_scalar.py)
    pairs = list(zip(e1, e2, strict=True))
    want = np.array([[*scalar.surface(x, y, *args)] for x, y in pairs]).T
    rates = [scalar.reaching(s, *reach) for s in want[0]]
    assert np.allclose(want.T, [[*fixed_time_surface(x, y, *args)] for x, y in pairs],
                       rtol=1e-14, atol=1e-300)  # and the module's scalar form agrees
    assert np.allclose(rates, [predicted_reaching_rate(s, *reach) for s in want[0]],
                       rtol=1e-14, atol=1e-300)
    np.testing.assert_allclose(got[:2], want, rtol=1e-13, atol=1e-300)
    np.testing.assert_allclose(got[2], rates, rtol=1e-12, atol=1e-300)
    assert got[1][e1 == 0.0].tolist() == [pytest.approx(1.3 * (2 - 0.7) * eps ** -0.3)]


STEP_SCRIPT = """
import json, sys
import numpy as np
import quadswarm as qs
gathered = qs.run("paper-s1", "pcfsmc", duration_s=3.0)
scalar = qs.run("paper-s1", sys.argv[1], duration_s=3.0)
e = np.abs(gathered.dataset.consensus_error.values)
print(json.dumps({n: float(np.abs(gathered.dataset[n] - scalar.dataset[n]).max())
                  for n in ("position", "attitude", "torque", "controller_state")}
                 | {"e_min": float(e[1:].min()), "e_max": float(e.max())}))
"""


def test_the_gathered_step_flies_as_the_scalar_step():
    # PCFSMC's step (powers gathered, elementary.power, derivatives from the powers, l1 and
    # l2 from the params) against the same law written one power at a time with ``**``
    # (tests/pcfsmc_scalar.py), on the pure-Python path (no compile): 3 s of paper-s1, in
    # which the consensus errors go from 3.5 m into the patch below ε = 0.05 m
    reference = f"{Path(__file__).with_name('pcfsmc_scalar.py')}:SCALAR"
    env = {**os.environ, "NUMBA_DISABLE_JIT": "1"}
    out = subprocess.run([sys.executable, "-c", STEP_SCRIPT, reference], env=env,
                         capture_output=True, text=True, check=True, timeout=600)
    got = json.loads(out.stdout.strip().splitlines()[-1])
    assert got["e_min"] < 0.05 < got["e_max"], got  # both sides of the patch edge
    assert got["position"] < 1e-12 and got["attitude"] < 1e-12, got
    assert got["torque"] < 1e-9 and got["controller_state"] < 1e-9, got


def test_a_patch_too_narrow_for_doubles_is_a_scenario_error():
    sc = load_scenario("paper-s1").with_changes(
        controller_options={"pcfsmc": {"patch_eta_rad": 1e-240}})
    with pytest.raises(ScenarioError, match="patch_eta_rad = 1e-240 is too small"):
        build_setup(sc, controller="pcfsmc")


def test_thrust_cap_keeps_the_thrust_direction():
    f = np.array([3.0, -2.0, 15.0])
    m = 1.5
    uz = m * math.sqrt(3.0**2 + 2.0**2 + (15.0 + G) ** 2)
    before = np.array([f[0], f[1], f[2] + G])
    capped, hit = cap_thrust(uz, f, G, 30.0, m)
    assert hit and capped == 30.0
    after = np.array([f[0], f[1], f[2] + G])
    assert m * np.linalg.norm(after) == pytest.approx(30.0)
    assert np.cross(before, after) == pytest.approx(np.zeros(3), abs=1e-12)
    same, hit = cap_thrust(10.0, f, G, math.inf, m)  # +inf: no cap
    assert same == 10.0 and not hit


# --- closed loop -------------------------------------------------------------------------------


@pytest.mark.parametrize("name, tolerance_m", [("pcfsmc", 1e-3), ("drfc", 1e-3), ("pid", 2e-2)])
def test_nominal_case_is_stabilized(nominal_runs, name, tolerance_m):
    r = nominal_runs[name]
    assert r.status == "ok", r.message
    err = r.dataset["formation_error"].sel(time=slice(TRANSIENT_S, None))
    assert float(abs(err).max()) < tolerance_m
    m = compute_metrics(r.dataset, transient_s=TRANSIENT_S)
    settling = [v for row in m["settling_time_s"].values() for v in row.values()]
    assert None not in settling and max(settling) < TRANSIENT_S
    assert m["adjacent_distance_m"]["max_abs_error_after_transient"] < tolerance_m
    assert m["peak"]["thrust_N"] < 72.0  # no more than ABRINFTSMC's own peak on this case


@pytest.mark.parametrize("name", BASELINES)
def test_caps_are_reached_on_the_paper_s1_start(name):
    """paper-s1's start asks for more than 30 N from every baseline: the cap is reached (the
    contract test only checks that it is respected)."""
    sc = load_scenario("paper-s1").with_changes(
        duration_s=0.5, controller_options={name: {"thrust_max_N": 30.0}})
    thrust = simulate(build_setup(sc, name)).dataset["thrust"]
    assert float(thrust.max()) == pytest.approx(30.0)


def _steady_z(run) -> tuple[np.ndarray, float]:
    ez = run.dataset["formation_error"].sel(axis="z", time=slice(DURATION_S - 5.0, None))
    return ez.mean("time").values, float(ez.std("time").max())


def _needed_vertical_accel(mass_error: float) -> float:
    """f_z a nominal-mass controller must command to hover a vehicle (1 + Δ) times heavier."""
    return G * mass_error


def test_drfc_keeps_the_predicted_altitude_offset(heavy_runs):
    r = heavy_runs["drfc"]
    assert r.status == "ok", r.message
    mean, spread = _steady_z(r)
    o = get_controller("drfc").validated_options()
    # inside the boundary layer f_z = −(k + K/Φ) s at rest, s = c e1 (all agents: the
    # neighbours' accelerations are fed forward, so each sits at the pinned agent's offset)
    gain = o.k + o.switching_gain / o.boundary_layer
    expect = -_needed_vertical_accel(0.2) / (o.c * gain)
    assert expect < -0.02
    assert mean == pytest.approx(np.full(3, expect), rel=0.03)
    assert spread < 1e-3  # steady, not an oscillation


def test_pcfsmc_keeps_the_predicted_altitude_offset(heavy_runs):
    r = heavy_runs["pcfsmc"]
    assert r.status == "ok", r.message
    mean, spread = _steady_z(r)
    o = get_controller("pcfsmc").validated_options()
    need = _needed_vertical_accel(0.2)
    s = brentq(lambda v: o.k1 * v**o.a + o.k2 * v**o.b - need, 0.0, 100.0)
    assert o.horizon_s * need < s  # the horizon bound is not what sets the offset here
    e = brentq(lambda v: fixed_time_surface(v, 0.0, o.alpha1, o.alpha2, o.p, o.q,
                                            o.patch_m)[0] - s, 0.0, 100.0)
    assert e > 0.02
    assert mean == pytest.approx(np.full(3, -e), rel=0.03)
    assert spread < 1e-3


def test_pid_integral_removes_the_altitude_offset(heavy_runs):
    mean, _ = _steady_z(heavy_runs["pid"])
    drfc_mean, _ = _steady_z(heavy_runs["drfc"])
    assert heavy_runs["pid"].status == "ok"
    assert np.all(np.abs(mean) < 0.02)
    assert np.all(np.abs(mean) < 0.1 * np.abs(drfc_mean))
