"""``docs/sweeps.md`` against the code: every spec field documented once with its default, and
every YAML block of the page a spec that loads."""

from __future__ import annotations

import re
from importlib import resources
from pathlib import Path

import pytest
import yaml

from quadswarm.sweep import load_spec
from quadswarm.sweep.spec import Distribution, GridRange, KeepRule, SweepSpec
from tests.test_docs import _documented_value, _plain, _rows, _same, _sections

DOC = Path(__file__).resolve().parents[1] / "docs" / "sweeps.md"
TEXT = DOC.read_text(encoding="utf-8")
SECTIONS = _sections(TEXT)


@pytest.mark.parametrize("model", [SweepSpec, Distribution, GridRange, KeepRule],
                         ids=lambda m: m.__name__)
def test_every_spec_field_is_documented_with_its_default(model):
    rows = [row for heading, body in SECTIONS if f"`{model.__name__}`" in heading
            for row in _rows(body)]
    fields = [row["field"] for row in rows]
    assert sorted(fields) == sorted(model.model_fields), f"{model.__name__}: {fields}"
    for row in rows:
        info = model.model_fields[row["field"]]
        if info.is_required():
            assert "required" in row["default"], row
            continue
        doc = _documented_value(row["default"], f"{model.__name__}.{row['field']}")
        assert _same(doc, _plain(info.get_default(call_default_factory=True))), row


@pytest.mark.parametrize("k", range(len(re.findall(r"^```yaml\n", TEXT, re.M))))
def test_yaml_blocks_are_specs_that_load(k, tmp_path):
    block = re.findall(r"^```yaml\n(.*?)^```", TEXT, re.S | re.M)[k]
    path = tmp_path / "spec.yaml"
    path.write_text(block)
    study = load_spec(path)
    assert study.n_runs >= 1
    data = yaml.safe_load(block)
    for entry in (resources.files("quadswarm.sweep") / "studies").iterdir():
        shipped = yaml.safe_load(entry.read_text())
        if data.get("seed") == shipped["seed"]:  # a block showing a shipped study is current
            for key, value in data.items():
                assert key == "description" or value == shipped[key], (entry.name, key)
