"""Rotor faults against their definition (docs/faults.md): after a loss of effectiveness a rotor
gives η κ Ω² (η ramped from 1 to its factor), a stuck rotor turns at its speed, with and
without the rotor-speed limits; before the fault nothing changes."""

import numpy as np
import pytest

import quadswarm as qs
from quadswarm.vehicle import QuadParams, mixer_matrix

from .helpers import open_loop

M = mixer_matrix(QuadParams.dji_f450())
INPUTS = (17.0, 0.01, -0.02, 0.003)  # a little above hover, small torques: rotor speeds differ


def _run(fault: dict, limits: bool = False) -> qs.RunResult:
    sc = open_loop(1.5, 0.001, inputs=INPUTS, record_period_s=0.001, actuator_limits=limits)
    return qs.run(sc.model_copy(update={"faults": qs.Scenario.model_validate(
        {"faults": {"rotors": [fault]}}).faults}))


def _applied(ds) -> np.ndarray:
    return np.concatenate([ds.thrust.values[:, 0:1], ds.torque.values[:, 0]], axis=1)


@pytest.mark.parametrize("limits", [False, True])
def test_loss_of_effectiveness_scales_the_rotor_thrust(limits):
    fault = {"agent": 1, "rotor": 1, "from_s": 0.5, "effectiveness": 0.7, "ramp_s": 0.4}
    ds = _run(fault, limits).dataset
    t, w, u = ds.time.values, ds.rotor_speed.values[:, 0], _applied(ds)
    eta = np.ones((t.size, 4))
    eta[:, 0] = 1 - 0.3 * np.clip((t - 0.5) / 0.4, 0, 1)
    eta[-1] = eta[-2]  # the last record holds the inputs of the last control instant
    np.testing.assert_allclose(ds.rotor_effectiveness.values[:, 0], eta, atol=1e-12)
    # every instant: the applied inputs are M (η ∘ Ω²) of the rotor speeds asked for
    np.testing.assert_allclose(u, (M @ (eta * w**2).T).T, rtol=1e-12, atol=1e-12)
    before = t < 0.5
    np.testing.assert_allclose(u[before], np.broadcast_to(INPUTS, u[before].shape), atol=1e-12)
    # the rotors turn as commanded (the controller does not know): rotor 1 thrust 70 % of it
    late = t > 0.9
    kt = QuadParams.dji_f450().thrust_coeff
    assert np.allclose(u[late, 0], kt * (0.7 * w[late, 0] ** 2 + (w[late, 1:] ** 2).sum(1)))
    np.testing.assert_allclose(w[late], np.broadcast_to(w[0], w[late].shape), rtol=1e-12)


@pytest.mark.parametrize("limits", [False, True])
def test_a_stuck_rotor_turns_at_its_speed(limits):
    fault = {"agent": 1, "rotor": 2, "from_s": 0.5, "kind": "stuck", "stuck_speed_radps": 300.0}
    ds = _run(fault, limits).dataset
    t, w, u = ds.time.values, ds.rotor_speed.values[:, 0], _applied(ds)
    after = t >= 0.5
    np.testing.assert_array_equal(w[after, 1], 300.0)
    np.testing.assert_allclose(u[after], (M @ (w[after] ** 2).T).T, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(w[after][:, [0, 2, 3]],
                               np.broadcast_to(w[0, [0, 2, 3]], (after.sum(), 3)), rtol=1e-12)
    assert u[after, 0].max() < INPUTS[0] - 1.0  # 300 rad/s gives far less than its share
    np.testing.assert_array_equal(ds.rotor_effectiveness.values[:, 0, 1], 1.0)


@pytest.mark.parametrize("limits, speed", [(True, 1000.001), (False, 1e101)])
def test_a_stuck_rotor_faster_than_the_rotors_can_turn_is_refused(limits, speed):
    fault = {"agent": 1, "rotor": 2, "from_s": 0.5, "kind": "stuck", "stuck_speed_radps": speed}
    with pytest.raises(qs.ScenarioError, match=r"faults.rotors\[0\].stuck_speed_radps = .* is "
                       "above"):
        _run(fault, limits)


def test_a_fault_on_another_agent_or_later_changes_nothing():
    healthy = qs.run(open_loop(1.0, 0.001, inputs=INPUTS)).dataset
    later = _run({"agent": 1, "rotor": 3, "from_s": 5.0, "effectiveness": 0.2}).dataset
    for var in ("position", "attitude", "thrust", "torque", "rotor_speed"):
        np.testing.assert_array_equal(later[var].values[: healthy.sizes["time"]],
                                      healthy[var].values)
