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
    assert ds["control"].dims == ("time", "agent", "input")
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
        assert np.all(ds["control"].sel(input="thrust").isel(time=0).values > 0)
