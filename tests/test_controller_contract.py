"""The contract every registered controller keeps (one short run of each, same scenario).

A new controller gets these checks by being added to ``quadswarm.controllers.REGISTRY``.
"""

from __future__ import annotations

import sys

import numpy as np
import pytest
from pydantic import ValidationError

from quadswarm.config import build_setup, load_scenario
from quadswarm.controllers import REGISTRY
from quadswarm.controllers.common import COMMON_PARAMS, COMMON_STATE, COMMON_WORK, CommonOptions
from quadswarm.simulator import simulate

NAMES = sorted(REGISTRY)
N_AGENTS = 3  # paper-s1


@pytest.fixture(scope="module")
def scenario():
    return load_scenario("paper-s1").with_changes(duration_s=0.5)


@pytest.fixture(scope="module")
def runs(scenario):
    return {name: simulate(build_setup(scenario, controller=name)) for name in NAMES}


def test_registry_is_consistent():
    assert {"abrinftsmc", "pcfsmc", "drfc", "pid", "open-loop"} <= set(REGISTRY)
    by_id: dict[int, object] = {}
    for name, spec in REGISTRY.items():
        assert spec.name == name
        assert spec.summary
        # one integer id per implementation (variants share id and build, not options)
        assert by_id.setdefault(spec.id, spec.build) is spec.build, name
        names = [n for n, _ in spec.recorded]
        assert len(set(names)) == len(names), name


@pytest.mark.parametrize("name", NAMES)
def test_options_reject_unknown_keys(name):
    spec = REGISTRY[name]
    assert spec.options_model.model_config.get("extra") == "forbid"
    spec.options()  # the defaults validate
    with pytest.raises(ValidationError):
        spec.options({"no_such_option": 1.0})


@pytest.mark.parametrize("name", NAMES)
def test_build_returns_declared_sizes(name, scenario):
    spec = REGISTRY[name]
    setup = build_setup(scenario, controller=name)
    params, state = spec.build(spec.options(), setup.x0, setup.control_period_s)
    assert params.ndim == 1 and state.ndim == 2
    assert state.shape[0] == N_AGENTS
    assert np.all(np.isfinite(params[~np.isnan(params)]))  # NaN only as an "off" marker
    assert np.all(np.isfinite(state))
    module = sys.modules[spec.build.__module__]
    if hasattr(module, "PARAMS"):
        assert params.size == module.PARAMS.size
    if hasattr(module, "STATE"):
        assert state.shape[1] == module.STATE.size
    if hasattr(module, "WORK"):
        assert spec.n_work == module.WORK.size
    assert all(0 <= k < state.shape[1] for _, k in spec.recorded)


@pytest.mark.parametrize("name", NAMES)
def test_short_run_shapes_and_finiteness(name, runs):
    spec = REGISTRY[name]
    r = runs[name]
    ds = r.dataset
    assert ds.attrs["controller"] == name
    assert ds.sizes["agent"] == N_AGENTS and ds.sizes["time"] >= 2
    for var in ("position", "velocity", "formation_error", "consensus_error"):
        assert ds[var].dims == ("time", "agent", "axis")
    assert ds["thrust"].dims == ("time", "agent")
    assert ds["torque"].dims == ("time", "agent", "angle")
    assert ds["desired_attitude"].dims == ("time", "agent", "angle")
    cs = ds["controller_state"]
    assert cs.dims == ("time", "agent", "controller_var")
    assert cs.sizes["controller_var"] == len(spec.recorded)
    assert [str(v) for v in ds["controller_var"].values] == [n for n, _ in spec.recorded]
    for var, da in ds.data_vars.items():
        if np.issubdtype(da.dtype, np.floating):
            assert np.all(np.isfinite(da.values)), f"{name}: {var} not finite"
    if name != "open-loop":
        # a feedback controller that is dispatched commands thrust from the first instant
        assert r.ok, r.message
        assert np.all(ds["thrust"].isel(time=0).values > 0)


# --- the shared blocks (controllers.common) ----------------------------------------------------

FORMATION = [name for name in NAMES if issubclass(REGISTRY[name].options_model, CommonOptions)]


def test_formation_controllers_share_the_common_blocks():
    """The compiled helpers of ``controllers.common`` read the common packed fields at fixed
    offsets: every formation controller's layouts must start with them."""
    assert {"abrinftsmc", "pcfsmc", "drfc", "pid"} <= set(FORMATION)
    for name in FORMATION:
        module = sys.modules[REGISTRY[name].build.__module__]
        for layout, common in ((module.PARAMS, COMMON_PARAMS), (module.STATE, COMMON_STATE),
                               (module.WORK, COMMON_WORK)):
            assert list(layout.offset)[: len(common)] == [f for f, _ in common], name
            assert all(layout.width[f] == k for f, k in common), name


@pytest.mark.parametrize("name", FORMATION)
def test_thrust_and_torque_caps_are_kept(name, scenario):
    """thrust_max_N and torque_max_Nm bound the commanded inputs (ideal actuators: applied =
    commanded); the caps are well below what paper-s1's start asks for (71 N, 159 N m)."""
    caps = {"thrust_max_N": 30.0, "torque_max_Nm": [1.0, 1.5, 0.2]}
    r = simulate(build_setup(scenario.with_changes(controller_options={name: caps}), name))
    thrust, torque = r.dataset["thrust"], r.dataset["torque"]
    assert float(thrust.max()) <= 30.0
    assert float(thrust.max()) == pytest.approx(30.0)  # the cap is reached
    for angle, cap in zip(("phi", "theta", "psi"), caps["torque_max_Nm"], strict=True):
        assert float(abs(torque.sel(angle=angle)).max()) <= cap


def _abrinftsmc(scenario, **options):
    return simulate(build_setup(
        scenario.with_changes(controller_options={"abrinftsmc": options}), "abrinftsmc"))


def test_anti_windup_is_off_by_default_and_inert_without_limits(scenario):
    o = REGISTRY["abrinftsmc"].options()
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
    stay at k̂(0) while the yaw ones advance; without it they all grow."""
    limits = {"tilt_max_deg": 35.0, "thrust_max_N": 36.0, "torque_max_Nm": 2.8}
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
