"""The contract every registered controller keeps (docs/extending.md), checked for each one.

A controller gets these checks by being registered. They check the contract only — what a
step receives and must write, the declared layouts, the options, the registry's tags —, not
how well a controller flies: tuning properties belong to each controller's own tests.
"""

from __future__ import annotations

import dataclasses
import inspect

import numpy as np
import pytest
from pydantic import ValidationError

from quadswarm import resources
from quadswarm.config import build_setup, load_scenario
from quadswarm.controllers import (
    LANE_STEP_PARAMETERS,
    REGISTRY,
    STEP_PARAMETERS,
    Controller,
    ControllerError,
)
from quadswarm.controllers.base import pack_record, record_dtype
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


def test_registry_assigns_tags_by_implementation():
    assert {"abrinftsmc", "pcfsmc", "drfc", "pid", "open-loop"} <= set(REGISTRY)
    by_tag: dict[str, object] = {}
    for name in NAMES:  # the built-ins: other tests register controllers from files later
        spec = REGISTRY[name]
        assert spec.name == name and spec.summary
        # the package's own; a controller from a file (another test's) is tagged by its file
        assert spec.tag.startswith("file:" if spec.source else "builtin:")
        # one tag per step implementation; variants share it (and their layouts)
        assert by_tag.setdefault(spec.tag, spec.step) is spec.step, name
    assert REGISTRY["abrinftsmc-literal"].tag == REGISTRY["abrinftsmc"].tag
    assert len({REGISTRY[n].tag for n in ("abrinftsmc", "pcfsmc", "drfc", "pid")}) == 4


@pytest.mark.parametrize("name", NAMES)
def test_declaration_keeps_the_contract(name):
    spec = REGISTRY[name]
    spec.check()  # raises ControllerError naming what is wrong
    step = getattr(spec.step, "py_func", spec.step)
    want = LANE_STEP_PARAMETERS if spec.takes_lanes else STEP_PARAMETERS
    assert len(inspect.signature(step).parameters) == len(want) <= 12
    for dtype in (spec.state_dtype, spec.work_dtype):  # floats only
        assert all(dtype.fields[f][0].base == np.float64 for f in dtype.names)
    labels = spec.recorded_names
    assert len(set(labels)) == len(labels)


@pytest.mark.parametrize("name", NAMES)
def test_options_reject_unknown_keys(name):
    spec = REGISTRY[name]
    assert spec.options_model.model_config.get("extra") == "forbid"
    spec.validated_options()  # the defaults validate
    with pytest.raises(ValidationError):
        spec.validated_options({"no_such_option": 1.0})


@pytest.mark.parametrize("name", NAMES)
def test_build_fills_the_declared_records(name, scenario):
    spec = REGISTRY[name]
    setup = build_setup(scenario, controller=name)
    params, state = spec.instantiate(spec.validated_options(), setup.x0,
                                     setup.control_period_s)
    assert params.shape == () and params.dtype == spec.params_dtype
    assert state.shape == (N_AGENTS,) and state.dtype == spec.state_dtype
    for field in params.dtype.names:
        value = np.asarray(params[field], dtype=float)
        assert not np.any(np.isnan(value)), f"{name}: params.{field} is NaN"
    assert np.all(np.isfinite(state.view(np.float64)))
    offsets = spec.recorded_offsets()
    assert np.all((0 <= offsets) & (offsets < state.dtype.itemsize // 8))


@pytest.mark.parametrize("name", NAMES)
def test_step_fills_the_command_and_the_records(name, runs):
    spec = REGISTRY[name]
    ds = runs[name].dataset
    assert ds.attrs["controller"] == name
    assert ds.sizes["agent"] == N_AGENTS and ds.sizes["time"] >= 2
    for var in ("position", "velocity", "formation_error", "consensus_error"):
        assert ds[var].dims == ("time", "agent", "axis")
    assert ds["thrust"].dims == ("time", "agent")
    assert ds["torque"].dims == ("time", "agent", "angle")
    assert ds["desired_attitude"].dims == ("time", "agent", "angle")
    cs = ds["controller_state"]
    assert cs.sizes["controller_var"] == len(spec.recorded)
    assert [str(v) for v in ds["controller_var"].values] == spec.recorded_names
    for var, da in ds.data_vars.items():
        if np.issubdtype(da.dtype, np.floating):
            assert np.all(np.isfinite(da.values)), f"{name}: {var} not finite"


FORMATION = [name for name in NAMES if issubclass(REGISTRY[name].options_model, CommonOptions)]


def test_formation_controllers_declare_the_common_fields():
    """The shared helpers of ``controllers.common`` read these fields by name: a formation
    controller declares them first, with their kinds."""
    assert {"abrinftsmc", "pcfsmc", "drfc", "pid"} <= set(FORMATION)
    for name in FORMATION:
        spec = REGISTRY[name]
        for declared, common in ((spec.params, COMMON_PARAMS), (spec.state, COMMON_STATE),
                                 (spec.work, COMMON_WORK)):
            assert tuple(declared[: len(common)]) == tuple(common), name


@pytest.mark.parametrize("name", FORMATION)
def test_thrust_and_torque_caps_bound_the_commands(name, scenario):
    """thrust_max_N and torque_max_Nm of the common options bound the commanded inputs (ideal
    actuators: applied = commanded), whatever the controller."""
    caps = {"thrust_max_N": 30.0, "torque_max_Nm": [1.0, 1.5, 0.2]}
    r = simulate(build_setup(scenario.with_changes(controller_options={name: caps}), name))
    thrust, torque = r.dataset["thrust"], r.dataset["torque"]
    assert float(thrust.max()) <= 30.0
    for angle, cap in zip(("phi", "theta", "psi"), caps["torque_max_Nm"], strict=True):
        assert float(abs(torque.sel(angle=angle)).max()) <= cap


# --- the contract's own checks fail loudly ---------------------------------------------------


def _spec(**changes) -> Controller:
    base = REGISTRY["open-loop"]
    return Controller(**{**{f: getattr(base, f) for f in (
        "name", "summary", "options", "params", "state", "work", "build", "step",
        "recorded")}, "name": "probe", **changes})


def test_a_wrong_step_signature_is_refused():
    def step(t, x, p):
        pass

    with pytest.raises(ControllerError, match="step takes 3 parameters"):
        _spec(step=step).check()


def test_lanes_and_the_step_signature_agree():
    def step(t, period, sensed, leader, network, nominal, p, cs, work, cmd):
        pass

    def lane_step(t, period, sensed, leader, network, nominal, p, cs, work, cmd, lanes):
        pass

    _spec(step=step).check()
    _spec(step=lane_step, lanes=(2, 3)).check()
    with pytest.raises(ControllerError, match=r"declares lanes \(2, 3\), so the contract is 11"):
        _spec(step=step, lanes=(2, 3)).check()
    with pytest.raises(ControllerError, match="declares no lanes, so the contract is 10"):
        _spec(step=lane_step).check()
    for bad in ((0, 3), (2,), (2.0, 3), [2, 3], (True, 3)):
        with pytest.raises(ControllerError, match="lanes must be"):
            _spec(step=lane_step, lanes=bad).check()


@pytest.mark.parametrize("name", ["abrinftsmc", "pcfsmc"])
def test_the_memory_estimate_counts_the_lane_scratch(name, scenario, monkeypatch):
    spec = REGISTRY[name]
    n = 1000
    grid = scenario.with_changes(formation={"shape": "grid", "n_agents": n, "graph": "grid",
                                            "spacing_m": 3.0})
    with_lanes = resources.estimate(grid, name).parts["work arrays"]
    monkeypatch.setitem(REGISTRY, name, dataclasses.replace(spec, lanes=(0, 0)))
    without = resources.estimate(grid, name).parts["work arrays"]
    assert with_lanes - without == spec.lane_scratch(n).nbytes > 0


def test_a_recorded_entry_without_its_field_is_refused():
    with pytest.raises(ControllerError, match="names no state field"):
        _spec(state=(("a", 3),), recorded=[("b_x", "b", 0)]).check()
    with pytest.raises(ControllerError, match="outside field"):
        _spec(state=(("a", 3),), recorded=[("a_w", "a", 3)]).check()


def test_records_are_built_by_name():
    dtype = record_dtype((("k", 3), ("lam", float), ("on", bool)), "probe params")
    rec = pack_record(dtype, {"k": 2.0, "lam": 0.5, "on": True}, "probe params")
    assert rec["k"].tolist() == [2.0, 2.0, 2.0] and rec["on"]
    with pytest.raises(ControllerError, match="unknown field.*kk"):
        pack_record(dtype, {"kk": 1.0, "k": 1.0, "lam": 0.5, "on": True}, "probe params")
    with pytest.raises(ControllerError, match="no value for field.*lam"):
        pack_record(dtype, {"k": 1.0, "on": True}, "probe params")
    with pytest.raises(ControllerError, match="field 'k'"):
        pack_record(dtype, {"k": [1.0, 2.0], "lam": 0.5, "on": True}, "probe params")
    with pytest.raises(ControllerError, match="declared twice"):
        record_dtype((("a", 3), ("a", float)), "probe")
    with pytest.raises(ControllerError, match="kind"):
        record_dtype((("a", "x"),), "probe")
