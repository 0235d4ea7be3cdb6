"""The imperfections together: switched on with zero effect they change nothing (paper-s1 and
paper-s2 exactly); seeded ones are reproducible bit for bit, whatever the chunks and batches."""

import numpy as np
import pytest

import quadswarm as qs
from quadswarm.config import build_setup
from quadswarm.simulator import simulate, simulate_batch

ZERO = {
    "network": {"loss": {"model": "gilbert-elliott", "rate": 0.0, "mean_burst_length": 3.0},
                "delay": {"periods": 0, "jitter_periods": 0},
                "schedule": [{"from_s": 30.0, "graph": "chain", "pinning": [1.0, 0.0, 0.0]}],
                "cycle_s": 60.0, "dropouts": {"rate_per_s": 0.0, "mean_outage_s": 1.0}},
    "sensors": {"position": {"sigma": 0.0, "bias": 0.0}, "rate": {"sigma": [0, 0, 0]}},
    "faults": {"rotors": [{"agent": 1, "rotor": 1, "from_s": 10.0, "effectiveness": 1.0,
                           "ramp_s": 5.0}],
               "agents_lost": [{"agent": 3, "at_s": 1000.0}]},
    "ground": {"height_m": -0.04, "friction": 0.6, "crash_speed_mps": 3.0},
}
"""Every imperfection on, each with no effect (the ground below where the agents ever go)."""

SEEDED = {
    "network": {"loss": {"model": "gilbert-elliott", "rate": 0.2, "mean_burst_length": 4.0},
                "delay": {"periods": 3, "jitter_periods": 5},
                "dropouts": {"rate_per_s": 1.0, "mean_outage_s": 0.05}},
    "sensors": {"position": {"sigma": 0.01}, "attitude": {"sigma": 0.002, "bias": 0.001}},
    "faults": {"rotors": [{"agent": 2, "rotor": 3, "from_s": 1.0, "effectiveness": 0.8}]},
}
RECORDED = ("position", "velocity", "attitude", "attitude_rate", "thrust", "torque",
            "rotor_speed", "controller_state", "desired_attitude", "wind")


@pytest.mark.parametrize("preset", ["paper-s1", "paper-s2"])
def test_imperfections_without_effect_reproduce_the_paper_runs_exactly(preset):
    plain = qs.run(preset).dataset
    zero = qs.run(preset, **ZERO).dataset
    for var in plain.data_vars:
        np.testing.assert_array_equal(zero[var].values, plain[var].values, err_msg=var)
    # the imperfections were modelled (their records exist) and did nothing
    assert {"packet_age", "measured_position", "rotor_effectiveness", "agent_active",
            "ground_contact"} <= set(zero.data_vars)
    assert zero.packet_age.values.max() == 0
    assert np.all(zero.agent_active.values == 1) and np.all(zero.rotor_effectiveness == 1)


@pytest.fixture(scope="module")
def seeded():
    return qs.load_scenario("paper-s2").model_copy(update={"duration_s": 3.0}).with_changes(
        **SEEDED)


def test_seeded_imperfections_are_reproducible_bit_for_bit(seeded):
    a, b = qs.run(seeded).dataset, qs.run(seeded).dataset
    for var in (*RECORDED, "packet_age", "measured_position", "measured_attitude"):
        np.testing.assert_array_equal(a[var].values, b[var].values, err_msg=var)
    other = qs.run(seeded, seed=3).dataset
    assert not np.array_equal(a.packet_age.values, other.packet_age.values)
    assert not np.array_equal(a.measured_position - a.position,
                              other.measured_position - other.position)


def test_seeded_imperfections_do_not_depend_on_chunks_or_batches(seeded):
    setup = build_setup(seeded)
    whole = simulate(setup, chunk_s=60.0).dataset
    pieces = simulate(setup, chunk_s=1e-9).dataset  # 16-step chunks
    batch = simulate_batch([build_setup(seeded.with_changes(seed=s)) for s in (7, 2)],
                           threads=2)[1].dataset
    for var in (*RECORDED, "packet_age", "edge_weight_active", "measured_position"):
        np.testing.assert_array_equal(whole[var].values, pieces[var].values, err_msg=var)
        np.testing.assert_array_equal(whole[var].values, batch[var].values, err_msg=var)


def test_the_key_is_drawn_last(seeded):
    """The generator's key comes after every other draw: the wind of a seed is the same with
    or without imperfections."""
    plain = build_setup(qs.load_scenario("paper-s2").with_changes(duration_s=3.0))
    faulty = build_setup(seeded)
    np.testing.assert_array_equal(plain.inputs.disturbances.wind.series,
                                  faulty.inputs.disturbances.wind.series)
    key = faulty.inputs.delivery.key[0]
    assert key != 0 and np.all(faulty.inputs.delivery.key == key)  # every edge's
    assert np.all(faulty.inputs.sensors.key == key)  # every agent's
