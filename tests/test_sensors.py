"""Sensor noise and bias against their definition (docs/faults.md): the measurement minus the
truth has the bias as its mean and σ as its standard deviation, per channel and axis, no
correlation between instants; the controller and the packets carry the measurement, the plant
the truth."""

import math

import numpy as np
import pytest

import quadswarm as qs

from .helpers import drifting

SIGMA = {"position": [0.02, 0.01, 0.03], "velocity": 0.05, "attitude": 0.0087, "rate": 0.0175}
BIAS = {"position": [0.1, 0.0, -0.2], "velocity": 0.0, "attitude": [0.01, -0.01, 0.0],
        "rate": 0.002}
NAMES = {"position": "position", "velocity": "velocity", "attitude": "attitude",
         "rate": "attitude_rate"}


@pytest.fixture(scope="module")
def noisy():
    sensors = {k: {"sigma": SIGMA[k], "bias": BIAS[k]} for k in SIGMA}
    return qs.run(drifting(20.0, sensors=sensors))


@pytest.mark.parametrize("channel", list(SIGMA))
def test_noise_has_its_sigma_and_bias(noisy, channel):
    ds = noisy.dataset
    truth = ds[NAMES[channel]].values[:-1]  # the last record repeats the last instant
    error = (ds[f"measured_{NAMES[channel]}"].values[:-1] - truth).reshape(-1, 3)
    n = error.shape[0]
    sigma = np.broadcast_to(SIGMA[channel], 3)
    bias = np.broadcast_to(BIAS[channel], 3)
    assert np.all(np.abs(error.mean(0) - bias) < 5 * sigma / math.sqrt(n))
    assert np.all(np.abs(error.std(0) / sigma - 1) < 5 / math.sqrt(2 * n))
    per_instant = (ds[f"measured_{NAMES[channel]}"] - ds[NAMES[channel]]).values[:-1, 0, 0]
    r = np.corrcoef(per_instant[:-1], per_instant[1:])[0, 1]
    assert abs(r) < 5 / math.sqrt(per_instant.size)  # white: nothing carried over


def test_the_controller_and_the_packets_carry_the_measurement(noisy):
    ds = noisy.dataset
    measured = ds.measured_position.values[:-1]
    seen = np.stack([ds.controller_state.sel(controller_var=f"sensed_pos_{a}").values[1:]
                     for a in range(3)], axis=2)
    np.testing.assert_array_equal(seen, measured)  # the controller's `sensed`
    received = np.stack([ds.controller_state.sel(controller_var=f"rx_pos_0_{a}").values[1:, 1]
                         for a in range(3)], axis=1)  # follower 2 hears follower 1
    np.testing.assert_array_equal(received, measured[:, 0])
    truth = qs.run(drifting(20.0)).dataset  # the plant is the same with or without sensors
    np.testing.assert_array_equal(truth.position.values, ds.position.values)


def test_noise_is_independent_between_agents_and_channels(noisy):
    ds = noisy.dataset
    e = (ds.measured_position - ds.position).values[:-1]
    v = (ds.measured_velocity - ds.velocity).values[:-1]
    n = e.shape[0]
    for a, b in [(e[:, 0, 0], e[:, 1, 0]), (e[:, 0, 0], e[:, 0, 1]), (e[:, 0, 0], v[:, 0, 0])]:
        assert abs(np.corrcoef(a, b)[0, 1]) < 5 / math.sqrt(n)


@pytest.mark.parametrize("allocation", ["torque-priority", "thrust-priority"])
def test_noise_with_actuator_limits_climbs_only_where_the_torques_come_first(allocation):
    """docs/scenarios.md, vehicle.allocation: chattering torques that do not fit raise the thrust
    under torque priority (the formation climbs away); thrust priority keeps it at altitude."""
    sc = qs.Scenario.model_validate({
        "duration_s": 6.0, "controller": "pid", "disturbances": {"gusts": None},
        "vehicle": {"actuator_limits": True, "allocation": allocation},
        "sensors": {"velocity": {"sigma": 0.02}}})  # the defaults otherwise
    ds = qs.run(sc).dataset
    above = (ds.position.sel(axis="z") - ds.leader_position.sel(axis="z")).isel(time=-1)
    if allocation == "torque-priority":
        assert float(above.min()) > 20.0  # metres above the leader after 6 s
    else:
        assert float(abs(above).max()) < 0.1
