"""ABRINFTSMC's own properties (beyond the contract): its caps are active on paper-s1's start,
and anti-windup holds the adaptive gains exactly while the commands are limited."""

from __future__ import annotations

import numpy as np
import pytest

from quadswarm.config import build_setup, load_scenario
from quadswarm.controllers import REGISTRY
from quadswarm.simulator import simulate


@pytest.fixture(scope="module")
def scenario():
    return load_scenario("paper-s1").with_changes(duration_s=0.5)


def _abrinftsmc(scenario, **options):
    return simulate(build_setup(
        scenario.with_changes(controller_options={"abrinftsmc": options}), "abrinftsmc"))


def test_caps_are_reached_on_the_paper_s1_start(scenario):
    """paper-s1's start asks for about 71 N and 159 N m: a 30 N cap is reached, not only
    respected (so the contract's bound check is not vacuous for this controller)."""
    capped = _abrinftsmc(scenario, thrust_max_N=30.0).dataset["thrust"]
    assert float(capped.max()) == pytest.approx(30.0)
    assert float(_abrinftsmc(scenario).dataset["thrust"].max()) > 60.0


def test_anti_windup_is_off_by_default_and_inert_without_limits(scenario):
    o = REGISTRY["abrinftsmc"].validated_options()
    assert not o.anti_windup and o.thrust_max_N is None and o.torque_max_Nm is None
    default = _abrinftsmc(scenario).dataset
    off = _abrinftsmc(scenario, anti_windup=False, thrust_max_N=None, torque_max_Nm=None).dataset
    for var in ("position", "thrust", "torque", "controller_state"):
        np.testing.assert_array_equal(default[var].values, off[var].values)
    # with every guard and cap off nothing is ever limited, so anti-windup changes nothing
    free = {"vertical_accel_floor_mps2": None, "tilt_max_deg": None}
    a = _abrinftsmc(scenario, **free).dataset
    b = _abrinftsmc(scenario, anti_windup=True, **free).dataset
    for var in ("position", "thrust", "torque", "controller_state"):
        np.testing.assert_array_equal(a[var].values, b[var].values)


def test_anti_windup_holds_the_adaptive_gains_while_saturated(scenario):
    """At paper-s1's start every agent's eq 33 command is tilt-limited and thrust-capped and
    its roll and pitch torques are clipped (yaw is not): with anti-windup those gains of eq 40
    stay at k̂(0) while the yaw ones advance; without it they all grow. Under the paper's
    information model: under leader-estimate agent 3 holds its position, unsaturated, until
    its first leader estimate arrives two hops later, and its gains move (by 2e-8)."""
    limits = {"tilt_max_deg": 35.0, "thrust_max_N": 36.0, "torque_max_Nm": 2.8,
              "formation_reference": "consensus", "neighbour_acceleration": "solve"}
    short = scenario.with_changes(duration_s=0.05, record_period_s=0.001)
    first = {"time": slice(0, 10)}
    held = _abrinftsmc(short, anti_windup=True, **limits).dataset["controller_state"].isel(first)
    free = _abrinftsmc(short, **limits).dataset["controller_state"].isel(first)
    saturated = [f"k{k}_{a}" for k in (1, 2) for a in ("x", "y", "z", "phi", "theta")]
    yaw = ["k1_psi", "k2_psi"]
    k0 = held.isel(time=0)
    assert np.all(held.sel(controller_var=saturated) == k0.sel(controller_var=saturated))
    assert np.all(held.isel(time=-1).sel(controller_var=yaw) > k0.sel(controller_var=yaw))
    grown = ["k1_x", "k1_y", "k1_phi", "k1_theta"]
    assert np.all(free.isel(time=-1).sel(controller_var=grown) > k0.sel(controller_var=grown))
