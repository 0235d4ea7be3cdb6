"""``docs/scenarios.md`` and ``examples/`` against the code.

- Every field of every pydantic model reachable from :class:`quadswarm.config.Scenario`, of every
  registered controller's options model and of :class:`quadswarm.vehicle.QuadParams` has one
  table row in the section of ``docs/scenarios.md`` whose heading names the model (in
  backticks), with the code's default (baseline gains may read ``tuned``); no row documents a
  field that does not exist.
- The variants' option defaults, the registered-controller list and the preset tables match.
- Every YAML file in ``examples/`` and every ```yaml block of the page loads and builds.

Fast: nothing here runs a simulation (building a setup is enough).
"""

from __future__ import annotations

import math
import re
import types
import typing
from collections import defaultdict
from dataclasses import fields
from pathlib import Path

import numpy as np
import pytest
import yaml
from pydantic import BaseModel

from quadswarm.config import Scenario, build_setup, list_presets, load_scenario
from quadswarm.controllers import REGISTRY
from quadswarm.disturbances import paper_gusts
from quadswarm.trajectory import SumOfSines
from quadswarm.vehicle import QuadParams

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "scenarios.md"
EXAMPLES = ROOT / "examples"
TEXT = DOC.read_text(encoding="utf-8")
REL_TOL = 1e-4  # documented defaults may be rounded to 5 significant digits


# --- reading the page -----------------------------------------------------------------------


def _sections(text: str) -> list[tuple[str, list[str]]]:
    """(heading, body lines) for every markdown heading outside fenced code blocks."""
    out: list[tuple[str, list[str]]] = [("", [])]
    fenced = False
    for line in text.splitlines():
        if line.startswith("```"):
            fenced = not fenced
        elif not fenced and re.match(r"#{1,6} ", line):
            out.append((line.lstrip("#").strip(), []))
            continue
        out[-1][1].append(line)
    return out


SECTIONS = _sections(TEXT)


def _cells(line: str) -> list[str]:
    """Cells of a table row; ``\\|`` is an escaped pipe inside a cell."""
    inner = line.strip().removeprefix("|").removesuffix("|")
    return [c.strip().replace("\\|", "|") for c in re.split(r"(?<!\\)\|", inner)]


def _rows(lines: list[str]) -> list[dict[str, str]]:
    """Rows of every table in ``lines`` whose first cell is one backticked name, keyed by the
    lower-cased header; the first cell is under ``"field"`` without its backticks."""
    rows = []
    header: list[str] | None = None
    for prev, line in zip([""] + lines, lines, strict=False):
        if not line.startswith("|"):
            header = None
            continue
        if re.fullmatch(r"\|(\s*:?-+:?\s*\|)+", line.strip()):
            header = [c.lower() for c in _cells(prev)]
            continue
        if header is None:
            continue
        cells = _cells(line)
        m = re.fullmatch(r"`([^`]+)`", cells[0])
        if m:
            row = dict(zip(header, cells, strict=False))
            row["field"] = m.group(1)
            rows.append(row)
    return rows


def _section_rows(name: str) -> list[dict[str, str]]:
    """Table rows of every section whose heading names ``name`` in backticks."""
    bodies = [body for heading, body in SECTIONS if f"`{name}`" in heading]
    assert bodies, (f"docs/scenarios.md has no section for `{name}`: add a heading that names "
                    f"it in backticks, with a table of its fields")
    return [row for body in bodies for row in _rows(body)]


def _first_code(cell: str) -> str | None:
    m = re.search(r"`([^`]*)`", cell)
    return m.group(1) if m else None


def _plain(value):
    """Python value as YAML would load it (tuples as lists, models as dicts)."""
    if isinstance(value, BaseModel):
        return value.model_dump(mode="json")
    if isinstance(value, tuple | list):
        return [_plain(v) for v in value]
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    return value


def _same(doc, code) -> bool:
    if isinstance(doc, bool) or isinstance(code, bool):
        return doc is code
    if isinstance(doc, int | float) and isinstance(code, int | float):
        return math.isclose(doc, code, rel_tol=REL_TOL, abs_tol=1e-15)
    if isinstance(doc, list) and isinstance(code, list):
        return len(doc) == len(code) and all(_same(a, b) for a, b in zip(doc, code, strict=True))
    if isinstance(doc, dict) and isinstance(code, dict):
        return doc.keys() == code.keys() and all(_same(doc[k], code[k]) for k in doc)
    return doc == code


def _documented_value(cell: str, what: str):
    code = _first_code(cell)
    assert code is not None, f"{what}: give the value as YAML in backticks, got {cell!r}"
    return yaml.safe_load(code)


# --- the models the page must document ------------------------------------------------------


def _nested_models(annotation) -> list[type[BaseModel]]:
    """Pydantic models inside a type annotation (Optional, list, dict, tuple, Annotated)."""
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return [annotation]
    return [m for arg in typing.get_args(annotation) for m in _nested_models(arg)]


def _reachable(root: type[BaseModel]) -> list[type[BaseModel]]:
    seen: list[type[BaseModel]] = []
    todo = [root]
    while todo:
        model = todo.pop(0)
        if model in seen:
            continue
        seen.append(model)
        for info in model.model_fields.values():
            todo.extend(_nested_models(info.annotation))
    return seen


SCENARIO_MODELS = _reachable(Scenario)
OPTION_MODELS = list({spec.options_model: None for spec in REGISTRY.values()})


def _check_model_table(model: type[BaseModel], tuned_ok: bool = False) -> None:
    """One row per field with the code's default; ``tuned_ok``: a default cell that reads
    ``tuned`` (a gain chosen by ``tools/tune_baselines.py``) is not compared."""
    rows = _section_rows(model.__name__)
    documented = defaultdict(list)
    for row in rows:
        documented[row["field"]].append(row)
    name = model.__name__
    missing = [f for f in model.model_fields if f not in documented]
    assert not missing, f"fields of {name} not documented in docs/scenarios.md: {missing}"
    stale = [f for f in documented if f not in model.model_fields]
    assert not stale, f"docs/scenarios.md documents fields {name} does not have: {stale}"
    for field, info in model.model_fields.items():
        assert len(documented[field]) == 1, f"{name}.{field} has several rows"
        row = documented[field][0]
        assert "default" in row, f"{name}: the table needs a 'default' column"
        cell = row["default"]
        if info.is_required():
            assert "required" in cell, f"{name}.{field} is required: say so, got {cell!r}"
            continue
        default = info.get_default(call_default_factory=True)
        if isinstance(default, BaseModel):  # a whole sub-section
            continue
        if tuned_ok and cell == "tuned":
            continue
        doc = _documented_value(cell, f"{name}.{field} default")
        assert _same(doc, _plain(default)), (
            f"{name}.{field}: docs/scenarios.md says default {doc!r}, the code has {default!r}")


@pytest.mark.parametrize("model", SCENARIO_MODELS, ids=lambda m: m.__name__)
def test_every_scenario_field_is_documented(model):
    _check_model_table(model)


@pytest.mark.parametrize("model", OPTION_MODELS, ids=lambda m: m.__name__)
def test_every_controller_option_is_documented(model):
    _check_model_table(model, tuned_ok=True)


def test_the_walk_finds_the_scenario_sections():
    names = {m.__name__ for m in SCENARIO_MODELS}
    assert {"Scenario", "VehicleConfig", "UncertaintyConfig", "FormationConfig",
            "InitialConfig", "LeaderConfig", "AxisSignal", "SineTerm", "DisturbanceConfig",
            "GustConfig", "WindConfig", "DrydenConfig", "SafetyConfig",
            "MetricsConfig"} <= names


def test_every_field_name_appears_in_backticks():
    names = {f for m in SCENARIO_MODELS + OPTION_MODELS for f in m.model_fields}
    absent = sorted(n for n in names if f"`{n}`" not in TEXT)
    assert not absent, f"not mentioned in docs/scenarios.md: {absent}"


def test_vehicle_overrides_table_matches_the_preset():
    preset = QuadParams.dji_f450()
    rows = {row["field"]: row for row in _section_rows("QuadParams")}
    names = [f.name for f in fields(QuadParams) if f.name != "assumed"]
    assert sorted(rows) == sorted(names), "the QuadParams table must list exactly its fields"
    for name in names:
        row = rows[name]
        doc = _documented_value(row["default"], f"QuadParams.{name}")
        assert _same(doc, _plain(getattr(preset, name))), f"dji_f450 {name}: doc says {doc!r}"
        says_assumed = "assumed" in row["meaning / source"].lower()
        assert says_assumed == (name in preset.assumed), (
            f"QuadParams.{name}: the doc must call it assumed exactly when dji_f450 does")


def test_variant_defaults_are_documented():
    for spec in REGISTRY.values():
        if not spec.option_defaults:
            continue
        rows = {row["field"]: row for row in _section_rows(spec.name)}
        assert sorted(rows) == sorted(spec.option_defaults), (
            f"section `{spec.name}` must list exactly its changed defaults")
        base = spec.options_model()
        for key, value in spec.option_defaults.items():
            doc = _documented_value(rows[key]["default"], f"{spec.name}.{key}")
            assert _same(doc, _plain(value)), f"{spec.name}.{key}: doc {doc!r}, code {value!r}"
            if "instead of" in rows[key]:
                was = _documented_value(rows[key]["instead of"], f"{spec.name}.{key} base")
                assert _same(was, _plain(getattr(base, key)))


def test_registered_controllers_are_listed():
    rows = {row["field"]: row for heading, body in SECTIONS
            if heading == "Registered controllers" for row in _rows(body)}
    builtin = {name: spec for name, spec in REGISTRY.items() if not spec.source}  # not a file's
    assert sorted(rows) == sorted(builtin), "the registered-controller table is out of date"
    for name, spec in builtin.items():
        assert _first_code(rows[name]["options model"]) == spec.options_model.__name__


@pytest.mark.parametrize("preset", ["paper-s1", "paper-s2"])
def test_preset_tables_match_the_presets(preset):
    assert preset in list_presets()
    resolved = load_scenario(preset).model_dump(mode="json")
    rows = _section_rows(preset)
    assert rows, f"no table for preset {preset}"
    for row in rows:
        value = resolved
        for key in row["field"].split("."):
            value = value[key]
        doc = _documented_value(row["value"], f"{preset} {row['field']}")
        assert _same(doc, value), f"{preset} {row['field']}: doc says {doc!r}, preset has {value!r}"


# --- examples and YAML blocks ---------------------------------------------------------------

EXAMPLE_FILES = sorted(EXAMPLES.glob("*.yaml"))
YAML_BLOCKS = re.findall(r"^```yaml\n(.*?)^```", TEXT, re.S | re.M)


def _builds(sc: Scenario) -> None:
    setup = build_setup(sc)
    setup.steps()  # the timing fields are whole multiples of dt_s
    assert setup.x0.shape == (setup.formation.n_agents, 12)


def test_there_are_examples():
    assert {p.name for p in EXAMPLE_FILES} >= {"full-example.yaml", "hexagon.yaml"}
    assert len(YAML_BLOCKS) >= 3


@pytest.mark.parametrize("path", EXAMPLE_FILES, ids=lambda p: p.name)
def test_example_loads_and_builds(path):
    sc = load_scenario(path)
    _builds(sc)
    if "name" not in yaml.safe_load(path.read_text(encoding="utf-8")):
        assert sc.name == path.stem


@pytest.mark.parametrize("k", range(len(YAML_BLOCKS)))
def test_yaml_block_is_a_scenario(k):
    data = yaml.safe_load(YAML_BLOCKS[k])
    assert isinstance(data, dict), "a ```yaml block must be a scenario mapping"
    _builds(Scenario.model_validate(data))


@pytest.mark.parametrize("name", ["full-example.yaml", "hexagon.yaml"])
def test_examples_are_shown_verbatim(name):
    text = (EXAMPLES / name).read_text(encoding="utf-8")
    assert any(block.strip() == text.strip() for block in YAML_BLOCKS), (
        f"docs/scenarios.md must show examples/{name} verbatim in a ```yaml block")


def _visit(annotation, value, seen: dict) -> None:
    """Record which fields of which models a raw YAML value sets."""
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        if isinstance(value, dict):
            seen[annotation] |= set(value)
            for key, item in value.items():
                if key in annotation.model_fields:
                    _visit(annotation.model_fields[key].annotation, item, seen)
        return
    origin, args = typing.get_origin(annotation), typing.get_args(annotation)
    if origin is list and isinstance(value, list):
        for item in value:
            _visit(args[0], item, seen)
    elif origin is dict and isinstance(value, dict):
        for item in value.values():
            _visit(args[1], item, seen)
    elif origin in (typing.Union, types.UnionType, typing.Annotated):
        for arg in args:
            _visit(arg, value, seen)


def test_full_example_sets_every_field():
    """Every field is set, or (for alternatives that exclude each other) shown commented out."""
    text = (EXAMPLES / "full-example.yaml").read_text(encoding="utf-8")
    raw = yaml.safe_load(text)
    seen: dict = defaultdict(set)
    _visit(Scenario, raw, seen)
    for model in SCENARIO_MODELS:
        missing = {f for f in set(model.model_fields) - seen[model]
                   if not re.search(rf"^\s*# {f}:", text, re.M)}
        assert not missing, f"examples/full-example.yaml does not set {model.__name__} {missing}"
    options = raw["controller_options"][raw["controller"]]
    model = REGISTRY[raw["controller"]].options_model
    assert set(options) == set(model.model_fields)
    defaults = model()
    for key, value in options.items():  # "all options, at their defaults"
        assert _same(_plain(value), _plain(getattr(defaults, key))), key


def test_full_example_gusts_are_eq62():
    setup = build_setup(load_scenario(EXAMPLES / "full-example.yaml"))
    g, paper = setup.inputs.disturbances.gusts, paper_gusts()
    ours = SumOfSines(g.base, g.terms)
    for t in np.linspace(0.0, 100.0, 41):
        np.testing.assert_allclose(ours.evaluate(t), paper.evaluate(t), atol=1e-12)


def test_hexagon_example_is_a_hexagon_on_a_ring():
    setup = build_setup(load_scenario(EXAMPLES / "hexagon.yaml"))
    f = setup.formation
    assert f.n_agents == 6
    ring = np.roll(np.eye(6), 1, axis=1)
    np.testing.assert_array_equal(f.adjacency, ring + ring.T)
    sides = np.linalg.norm(f.offsets_m - np.roll(f.offsets_m, -1, axis=0), axis=1)
    np.testing.assert_allclose(sides, 2.0)
    assert load_scenario(EXAMPLES / "hexagon.yaml").leader.type == "sinusoids"
