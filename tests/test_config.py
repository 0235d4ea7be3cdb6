"""Scenario files: presets as the paper sets them, validation, building."""

import numpy as np
import pytest
import yaml

from quadswarm.config import ScenarioError, build_setup, list_presets, load_scenario
from quadswarm.errors import ScenarioWarning


def test_presets_listed_with_descriptions():
    presets = list_presets()
    assert {"paper-s1", "paper-s2", "hexagon-6"} <= set(presets)
    assert all(presets.values())


def test_paper_s1_as_the_paper_sets_it():
    sc = load_scenario("paper-s1")
    assert sc.uncertainty.mass == 0.2 and sc.uncertainty.inertia == 0.2
    assert sc.disturbances.gusts.on_s == 15.0 and sc.disturbances.wind is None
    setup = build_setup(sc)
    np.testing.assert_allclose(setup.x0[:, 0:3], [[-1, 3, 0.01], [-1, -1, 0.01], [1, -3, 0.01]])
    plant = setup.inputs.plant.params
    np.testing.assert_allclose(plant["mass_kg"], 1.963)  # m (1 + 20 %), eq 62 text
    np.testing.assert_allclose(plant["inertia_kgm2"], [[0.027, 0.029, 0.041]] * 3)
    np.testing.assert_allclose(setup.inputs.controller.nominal["mass_kg"], 1.963 / 1.2)
    np.testing.assert_allclose(setup.leader.evaluate(0.0)[0], [2.5, 0.0, 3.0])


def test_paper_s2_as_the_paper_sets_it():
    sc = load_scenario("paper-s2")
    setup = build_setup(sc)
    np.testing.assert_allclose(setup.inputs.plant.params["mass_kg"], 1.963 / 1.2 * 1.3)
    np.testing.assert_allclose(setup.x0[:, 0:3], [[-1, 4, 0.01], [0.01, -2, 0.01], [1, 1, 0.01]])
    p = setup.leader.evaluate(np.pi / 0.4 / 2)[0]  # eq 65: y = 2.5 sin(0.4 t)
    assert p[1] == pytest.approx(2.5)
    speed = np.linalg.norm(setup.inputs.disturbances.wind.series[:, 0, :], axis=1)
    assert 5.0 < speed.max() < 12.0  # "wind speeds that can reach 8 m/s" (Fig. 13)


@pytest.mark.parametrize("name", sorted(list_presets()))
def test_a_scenarios_yaml_is_pyyamls_safe_dump_and_loads_back(name, tmp_path):
    # to_yaml uses libyaml's emitter where PyYAML has it (config.YAML_DUMPER): a preset's text
    # is safe_dump's; a long string may be folded elsewhere, but the document is the same
    sc = load_scenario(name)
    assert sc.to_yaml() == yaml.safe_dump(sc.model_dump(mode="json"), sort_keys=False)
    odd = sc.with_changes(description="ünïcode ε λ – 'q' \"d\" # : " + "long " * 40)
    assert yaml.safe_load(odd.to_yaml()) == odd.model_dump(mode="json")
    (tmp_path / "odd.yaml").write_text(odd.to_yaml())
    assert load_scenario(tmp_path / "odd.yaml").model_dump() == odd.model_dump()


def test_file_path_and_preset_name_both_accepted(tmp_path):
    f = tmp_path / "mine.yaml"
    f.write_text(load_scenario("paper-s1").to_yaml())
    sc = load_scenario(str(f))
    assert sc.duration_s == 100.0 and sc.name == "paper-s1"


@pytest.mark.parametrize("text,msg", [
    ("duration_s: [1,\n", "malformed YAML at line"),
    ("- 1\n- 2\n", "mapping"),
    ("durationn_s: 3\n", "durationn_s: Extra inputs"),
    ("dt_s: 0\n", "dt_s: Input should be greater than 0"),
    ("controller: nope\n", "unknown controller 'nope'"),
    ("controller_options: {abrinftsmc: {k_xii: 1}}\n", "k_xii"),
    ("uncertainty: {random_mass: [0.3, 0.1]}\n", "low <= high"),
    ("leader: {type: sinusoids, axes: {x: {offset: 1}}}\n", "needs its z axis"),
])
def test_invalid_files_give_one_clear_line(tmp_path, text, msg):
    f = tmp_path / "bad.yaml"
    f.write_text(text)
    with pytest.raises(ScenarioError, match=msg) as info:
        load_scenario(str(f))
    assert "\n" not in str(info.value)


def test_build_errors_are_scenario_errors():
    sc = load_scenario("paper-s1").with_changes(
        initial={"positions_m": [[0, 0, 0]]})
    with pytest.raises(ScenarioError, match="needs 3 positions"):
        build_setup(sc)
    sc = load_scenario("paper-s1").with_changes(duration_s=1.0, record_period_s=0.0015)
    with pytest.raises(ValueError, match="whole multiple"):
        build_setup(sc).steps()


def test_unknown_scenario_lists_presets():
    with pytest.raises(ScenarioError, match="paper-s1"):
        load_scenario("no-such-scenario")


def test_force_units_divide_gusts_by_true_mass():
    sc = load_scenario("paper-s1")
    sc = sc.with_changes(disturbances={"gusts": {"units": "force"}})
    setup = build_setup(sc)
    gain = setup.inputs.disturbances.gusts.gain
    np.testing.assert_allclose(gain[:, 0], 1 / 1.963)
    np.testing.assert_allclose(gain[:, 3], 1 / 0.027)


def test_per_agent_and_random_uncertainty_reproducible():
    sc = load_scenario("paper-s1").with_changes(
        uncertainty={"per_agent_mass": [0.0, 0.1, 0.2], "random_inertia": [-0.3, 0.3]})
    a, b = build_setup(sc), build_setup(sc)
    pa, pb = a.inputs.plant.params, b.inputs.plant.params
    np.testing.assert_allclose(pa["mass_kg"], 1.963 / 1.2 * np.array([1.0, 1.1, 1.2]))
    np.testing.assert_array_equal(pa, pb)
    c = build_setup(sc.with_changes(seed=5))
    pc = c.inputs.plant.params
    assert not np.array_equal(pa["inertia_kgm2"][:, 0], pc["inertia_kgm2"][:, 0])


@pytest.mark.parametrize("change,msg", [
    ({"vehicle": {"overrides": {"mass_kg": [1.0]}}}, "mass_kg needs a number"),
    ({"vehicle": {"overrides": {"inertia_kgm2": 0.03}}}, "inertia_kgm2 needs a list of 3"),
    ({"vehicle": {"overrides": {"assumed": []}}}, "unknown vehicle parameter"),
    ({"formation": {"n_agents": 5}}, "n_agents is 5"),
    ({"record_period_s": 0.0015}, "whole multiple"),
    ({"formation": {"graph": "complete", "pinned_agents": []}}, "no directed path"),  # none
    ({"formation": {"shape": "custom", "offsets_m": [], "graph": "custom", "adjacency": []}},
     "at least one follower"),
])
def test_bad_values_caught_when_building(change, msg):
    sc = load_scenario("paper-s1").with_changes(**change)
    with pytest.raises(ScenarioError, match=msg):
        build_setup(sc)


@pytest.mark.parametrize("options,msg", [
    ({"k_xi": -1.0}, "k_xi must be > 0"),
    ({"beta2": [1.0, -2.0, 1.0]}, "beta2 must be >= 0"),
    ({"vertical_accel_floor_mps2": -1.0}, "must be > 0"),
])
def test_controller_option_ranges(tmp_path, options, msg):
    f = tmp_path / "s.yaml"
    f.write_text(yaml.safe_dump({"controller_options": {"abrinftsmc": options}}))
    with pytest.raises(ScenarioError, match=msg):
        load_scenario(str(f))


def test_unconverging_neighbour_solve_is_refused():
    # 100 followers on a ring, one pinned: Gauss-Seidel needs far more than 1000 sweeps
    sc = load_scenario("hexagon-6").with_changes(
        formation={"shape": "polygon", "n_agents": 100, "radius_m": 20.0, "graph": "ring"},
        initial={"altitude_m": 0.01},
        controller_options={"abrinftsmc": {"formation_reference": "consensus",
                                           "neighbour_acceleration": "solve"}})
    with pytest.raises(ScenarioError, match="does not converge on this graph"):
        build_setup(sc)
    opts = {"abrinftsmc": {"formation_reference": "consensus",
                           "neighbour_acceleration": "delayed"}}
    with pytest.warns(ScenarioWarning, match="mu_min"):  # the one-pass source builds
        build_setup(sc.with_changes(controller_options=opts))


def test_a_record_period_beyond_the_run_is_a_warning():
    sc = load_scenario("paper-s1")
    with pytest.warns(ScenarioWarning, match="only t = 0 is recorded"):
        sc.with_changes(duration_s=2.0, record_period_s=5.0)


def test_a_dryden_airspeed_near_zero_is_refused_with_its_path():
    with pytest.raises(ScenarioError, match="disturbances.wind.dryden.airspeed_mps: Input should "
                       "be greater than or equal to 0.001"):
        load_scenario("paper-s2").with_changes(
            {"disturbances.wind.dryden.airspeed_mps": 1e-300})
