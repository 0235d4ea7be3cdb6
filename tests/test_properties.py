"""Property-based checks (hypothesis): random invalid values are always refused with one line
naming the field; random valid graphs and formations always build."""

from __future__ import annotations

import math

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from quadswarm.config import ScenarioError, build_formation, build_setup, load_scenario
from quadswarm.graph import GraphError

SETTINGS = settings(max_examples=60, deadline=None,
                    suppress_health_check=[HealthCheck.function_scoped_fixture])

# field path -> the kind of number it takes
NUMBERS = {
    ("duration_s",): "positive",
    ("dt_s",): "positive",
    ("record_period_s",): "positive",
    ("seed",): "seed",
    ("initial", "altitude_m"): "real",
    ("initial", "random_spread_m"): "non-negative",
    ("leader", "radius_m"): "real",
    ("leader", "omega_rad_s"): "real",
    ("formation", "min_separation_m"): "non-negative",
    ("disturbances", "wind", "drag_per_m"): "non-negative",
    ("disturbances", "wind", "sample_period_s"): "positive",
    ("disturbances", "gusts", "on_s"): "non-negative",
    ("safety", "flyaway_m"): "positive",
    ("metrics", "transient_s"): "non-negative",
    ("controller_options", "abrinftsmc", "k_xi"): "positive",
    ("controller_options", "abrinftsmc", "gamma1"): "non-negative",
    ("controller_options", "pid", "kp_pos"): "non-negative",
    ("controller_options", "open-loop", "inputs"): "four",
}

NOT_A_NUMBER = st.one_of(
    st.just(math.nan), st.just(math.inf), st.just(-math.inf), st.booleans(),
    st.text(min_size=1, max_size=8), st.none(), st.dictionaries(st.text(max_size=3),
                                                                  st.integers(), max_size=2),
    st.dates(),
)


def _invalid(kind: str):
    out_of_range = {
        "positive": st.floats(max_value=0.0, allow_nan=False, allow_infinity=False),
        "non-negative": st.floats(max_value=-1e-9, allow_nan=False, allow_infinity=False),
        "seed": st.one_of(st.integers(max_value=-1), st.integers(min_value=2**63)),
        "real": st.nothing(),
        "four": st.lists(st.floats(allow_nan=False, allow_infinity=False), max_size=3),
    }[kind]
    return st.one_of(NOT_A_NUMBER, out_of_range)


@st.composite
def invalid_fields(draw):
    path = draw(st.sampled_from(sorted(NUMBERS)))
    return path, draw(_invalid(NUMBERS[path]))


class _QuotedStrings(yaml.SafeDumper):
    """Writes every string quoted: a drawn text such as ``0E0`` stays a string (unquoted, YAML
    1.2 reads it as the number 0)."""


_QuotedStrings.add_representer(
    str, lambda dumper, text: dumper.represent_scalar("tag:yaml.org,2002:str", text, style="'"))


def _nested(path, value):
    data = {"disturbances": {"wind": {}, "gusts": {}}}
    node = data
    for key in path[:-1]:
        node = node.setdefault(key, {})
    node[path[-1]] = value
    return data


@SETTINGS
@given(invalid_fields())
def test_invalid_values_are_refused_with_one_line(tmp_path, case):
    path, value = case
    f = tmp_path / "bad.yaml"
    f.write_text(yaml.dump(_nested(path, value), Dumper=_QuotedStrings))
    with pytest.raises(ScenarioError) as info:
        load_scenario(f)
    message = str(info.value)
    assert "\n" not in message
    where = ".".join(path)  # a model-level check says "controller_options.x: k_xi must ..."
    assert where in message or (".".join(path[:-1]) + ": " + path[-1]) in message, message


@st.composite
def valid_formations(draw):
    """N followers, distinct offsets, a random graph in which every follower hears the leader
    through some path: a random spanning tree from the pinned followers plus random edges."""
    n = draw(st.integers(1, 25))
    pinned = sorted(draw(st.sets(st.integers(0, n - 1), min_size=1, max_size=n)))
    order = draw(st.permutations([i for i in range(n) if i not in pinned]))
    a = np.zeros((n, n))
    reached = list(pinned)
    weight = st.floats(0.1, 5.0)
    for i in order:  # each new follower listens to one already reached
        a[i, draw(st.sampled_from(reached))] = draw(weight)
        reached.append(i)
    for _ in range(draw(st.integers(0, 2 * n))):
        i, j = draw(st.integers(0, n - 1)), draw(st.integers(0, n - 1))
        if i != j:
            a[i, j] = draw(weight)
    b = np.zeros(n)
    b[pinned] = [draw(weight) for _ in pinned]
    grid = draw(st.lists(st.tuples(st.integers(-50, 50), st.integers(-50, 50),
                                   st.integers(0, 3)), min_size=n, max_size=n, unique=True))
    offsets = [[float(x), float(y), float(z)] for x, y, z in grid]  # 1 m apart at least
    return {"shape": "custom", "offsets_m": offsets, "graph": "custom",
            "adjacency": a.tolist(), "pinning": b.tolist()}


@SETTINGS
@given(valid_formations())
def test_valid_graphs_and_formations_build(tmp_path, formation):
    f = tmp_path / "ok.yaml"
    f.write_text(yaml.safe_dump({"formation": formation, "duration_s": 1.0,
                                 "controller_options": {
                                     "abrinftsmc": {"neighbour_acceleration": "delayed"}}}))
    sc = load_scenario(f)
    built = build_formation(sc.formation)
    n = len(formation["offsets_m"])
    assert built.n_agents == n
    np.testing.assert_allclose(built.laplacian.sum(axis=1), 0.0, atol=1e-12)
    np.testing.assert_array_equal(built.offsets_m, formation["offsets_m"])
    setup = build_setup(sc)
    assert setup.x0.shape == (n, 12) and np.all(np.isfinite(setup.x0))


@SETTINGS
@given(valid_formations(), st.data())
def test_cutting_a_follower_off_is_refused_naming_it(tmp_path, formation, data):
    n = len(formation["offsets_m"])
    k = data.draw(st.integers(0, n - 1))
    a = np.array(formation["adjacency"])
    a[k, :] = 0.0  # k hears no follower ...
    b = np.array(formation["pinning"])
    b[k] = 0.0  # ... and not the leader
    formation = {**formation, "adjacency": a.tolist(), "pinning": b.tolist()}
    if not b.any():  # no one hears the leader at all
        formation["pinning"][(k + 1) % n] = 1.0 if n > 1 else 0.0
    f = tmp_path / "cut.yaml"
    f.write_text(yaml.safe_dump({"formation": formation}))
    with pytest.raises((ScenarioError, GraphError)) as info:
        build_setup(load_scenario(f))
    message = str(info.value)
    assert "\n" not in message and "no directed path from the leader" in message
    assert str(k + 1) in message.split("follower(s) ")[1].split(" have")[0].split(", ")
