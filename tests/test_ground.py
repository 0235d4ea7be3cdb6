"""The ground plane against its definition (docs/faults.md): a vehicle at rest stays at rest
while its thrust is below its weight and takes off as soon as it exceeds it; friction stops a
slide after v²/(2 μ g); a touchdown above the crash speed is a crash, below it a landing."""

import math

import numpy as np
import pytest

import quadswarm as qs
from quadswarm.config import ScenarioError
from quadswarm.vehicle import QuadParams

from .helpers import open_loop

G = 9.81
WEIGHT = QuadParams.dji_f450().mass_kg * G
GROUND = {"height_m": 0.5, "friction": 0.5, "crash_speed_mps": 3.0}


def _on_ground(duration, thrust, z0=0.5, velocity=(0.0, 0.0, 0.0), torques=(0.0, 0.0, 0.0),
               **ground):
    sc = open_loop(duration, 0.001, inputs=(thrust, *torques), z0=z0, record_period_s=0.01)
    data = sc.model_dump() | {"ground": GROUND | ground}
    data["initial"] = {"positions_m": [[1.0, 2.0, z0]], "velocities_mps": [list(velocity)]}
    return qs.run(qs.Scenario.model_validate(data))


@pytest.mark.parametrize("fraction", [0.0, 0.5, 0.99])
def test_at_rest_it_stays_at_rest_while_thrust_is_below_its_weight(fraction):
    result = _on_ground(3.0, fraction * WEIGHT, torques=(0.01, -0.01, 0.002))
    ds = result.dataset
    assert result.ok
    state = np.concatenate([ds.position.values[:, 0], ds.velocity.values[:, 0],
                            ds.attitude.values[:, 0], ds.attitude_rate.values[:, 0]], axis=1)
    np.testing.assert_array_equal(state, np.broadcast_to(state[0], state.shape))
    assert ds.ground_contact.values.min() == 1


def test_it_takes_off_when_thrust_exceeds_its_weight():
    ds = _on_ground(2.0, 1.1 * WEIGHT).dataset
    t, z = ds.time.values, ds.position.sel(agent=1, axis="z").values
    np.testing.assert_allclose(z, 0.5 + 0.5 * (0.1 * G) * t**2, atol=1e-12)
    assert ds.ground_contact.values[1:].max() == 0


def test_friction_stops_a_slide():
    v0, mu = 2.0, 0.5
    ds = _on_ground(2.0, 0.0, velocity=(v0, 0.0, 0.0)).dataset
    t = ds.time.values
    vx = ds.velocity.sel(agent=1, axis="x").values
    stop = v0 / (mu * G)
    sliding = t < stop - 0.01
    np.testing.assert_allclose(vx[sliding], v0 - mu * G * t[sliding], atol=mu * G * 1e-3)
    assert np.all(vx[t > stop + 0.01] == 0.0)  # stopped, and no creep or reversal after
    x = ds.position.sel(agent=1, axis="x").values
    assert x[-1] - 1.0 == pytest.approx(v0**2 / (2 * mu * G), rel=5e-3)
    assert np.all(x[t > stop + 0.01] == x[-1])


def test_an_impact_above_the_crash_speed_is_a_crash():
    result = _on_ground(2.0, 0.0, z0=2.5)  # falls 2 m: 6.3 m/s
    assert result.status == "diverged"
    assert "crash: ground impact" in result.message and "more than 3 m/s" in result.message
    speed = float(result.message.split("speed (")[1].split(" m/s")[0])
    assert speed == pytest.approx(math.sqrt(2 * G * 2.0), abs=G * 0.001)  # within one step
    t_hit = math.sqrt(2 * 2.0 / G)
    assert float(result.message.split("t = ")[1].split(" s")[0]) == pytest.approx(t_hit,
                                                                                 abs=2e-3)


def test_starting_on_the_ground_moving_down_is_an_impact():
    result = _on_ground(0.1, 0.0, velocity=(0.0, 0.0, -10.0))
    assert result.status == "diverged" and "crash: ground impact" in result.message
    assert "at t = 0.0010 s" in result.message  # its first step is the touchdown


def test_a_gentle_touchdown_is_a_landing():
    result = _on_ground(2.0, 0.0, z0=0.7)  # falls 0.2 m: 1.98 m/s
    ds = result.dataset
    assert result.ok
    assert float(ds.ground_impact_speed[0]) == pytest.approx(math.sqrt(2 * G * 0.2), abs=0.02)
    assert ds.position.sel(agent=1, axis="z").values[-1] == 0.5
    assert ds.ground_contact.values[-1, 0] == 1


def test_the_ground_must_be_above_the_crash_altitude_and_below_the_start():
    data = open_loop(0.1, 0.001).model_dump() | {"ground": GROUND, "safety": {"ground_z_m": 0.6}}
    with pytest.raises(ScenarioError, match="ground_z_m = 0.6 m must be below"):
        qs.build_setup(qs.Scenario.model_validate(data))
    with pytest.raises(ScenarioError, match=r"follower\(s\) 1 start below the ground"):
        _on_ground(0.1, 0.0, z0=0.2)
