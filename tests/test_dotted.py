"""Dotted paths: nested set/get, and Scenario.with_changes with them."""

import pytest

from quadswarm.config import ScenarioError, load_scenario
from quadswarm.dotted import apply_changes, get_path, set_path, split_path


def test_split_path_makes_numbers_indices():
    assert split_path("initial.positions_m.0.2") == ["initial", "positions_m", 0, 2]
    for bad in ("", "a..b", ".a", "a."):
        with pytest.raises(ValueError, match="not a dotted path"):
            split_path(bad)


def test_set_and_get_nested_values_and_list_entries():
    data = {"a": {"b": 1.0}, "xs": [[1, 2], [3, 4]], "off": None}
    set_path(data, "a.b", 2.0)
    set_path(data, "xs.1.0", 30)
    set_path(data, "off.on", True)  # a None section becomes a mapping
    assert data == {"a": {"b": 2.0}, "xs": [[1, 2], [30, 4]], "off": {"on": True}}
    assert get_path(data, "xs.1") == [30, 4]
    with pytest.raises(ValueError, match="index 5 out of range"):
        set_path(data, "xs.5", 0)
    with pytest.raises(ValueError, match="is a value, not a section"):
        set_path(data, "a.b.c", 0)
    with pytest.raises(ValueError, match="no field 'z'"):
        get_path(data, "a.z")


def test_apply_changes_leaves_the_input_alone():
    data = {"a": {"b": [1, 2]}}
    out = apply_changes(data, {"a.b.0": 5})
    assert out == {"a": {"b": [5, 2]}} and data == {"a": {"b": [1, 2]}}


def test_with_changes_accepts_dotted_paths():
    sc = load_scenario("paper-s2")
    changed = sc.with_changes({"disturbances.wind.dryden.w20_mps": 12.0,
                               "initial.positions_m.1.0": 0.5}, duration_s=5.0)
    assert changed.disturbances.wind.dryden.w20_mps == 12.0
    assert changed.initial.positions_m[1] == (0.5, -2.0, 0.01)
    assert changed.duration_s == 5.0
    # everything else untouched, and the original unchanged
    assert changed.disturbances.wind.mean_mps == sc.disturbances.wind.mean_mps
    assert sc.disturbances.wind.dryden.w20_mps == 8.0


def test_with_changes_switches_a_section_on():
    sc = load_scenario("paper-s1")  # no wind
    assert sc.disturbances.wind is None
    windy = sc.with_changes({"disturbances.wind.dryden.w20_mps": 4.0})
    assert windy.disturbances.wind.dryden.w20_mps == 4.0


@pytest.mark.parametrize("changes,msg", [
    ({"disturbances.wind.dryden.w21_mps": 1.0}, "w21_mps: Extra inputs are not permitted"),
    ({"disturbances.wind.dryden.w20_mps": -1.0}, "greater than or equal to 0"),
    ({"initial.positions_m.7.0": 1.0}, "index 7 out of range"),
    ({"duration_s.x": 1.0}, "duration_s is a value"),
    ({"initial.positions_m.١": [5, 5, 0]}, r"a list; index it with a number from 0 to 2"),
    ({"initial.positions_m.-1": [5, 5, 0]}, r"a list; index it with a number from 0 to 2"),
    ({"formation.offsets_m.1": [0, 0, 0]}, r"offsets_m is not set \(null\): it has no item"),
    ([("seed", 1)], "changes must be a mapping of dotted paths to values, got list"),
])
def test_with_changes_refuses_bad_paths_in_one_line(changes, msg):
    with pytest.raises(ScenarioError, match=msg) as info:
        load_scenario("paper-s2").with_changes(changes)
    assert "\n" not in str(info.value)


def test_a_field_given_twice_is_refused():
    with pytest.raises(ScenarioError, match="seed: given twice"):
        load_scenario("paper-s2").with_changes({"seed": 1}, seed=2)
