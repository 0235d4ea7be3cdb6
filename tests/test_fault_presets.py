"""The presets of docs/faults.md: each runs to its end with ABRINFTSMC, the formation held
(RMSE of the formation error after the transient below 0.2 m for every remaining follower),
with its imperfection really there; docs/faults.md has every controller for each of them."""

import importlib.util
import re
from pathlib import Path

import numpy as np
import pytest

import quadswarm as qs

ROOT = Path(__file__).resolve().parents[1]
DOC = ROOT / "docs" / "faults.md"
TOOL = ROOT / "tools" / "faults_table.py"
PRESETS = ("paper-s2-rotor-fault", "paper-s2-packet-loss", "paper-s2-delay", "paper-s2-noise",
           "paper-s2-switching", "paper-s2-agent-loss", "takeoff-6")


def _rmse_after_transient(result: qs.RunResult) -> float:
    """The largest over the remaining followers of the RMS of |e_i| after the transient."""
    m = result.metrics
    return max(float(np.sqrt(sum(v**2 for v in axes.values())))
               for axes in m["rmse_after_transient_m"].values())


@pytest.fixture(scope="module", params=PRESETS)
def flown(request):
    return request.param, qs.run(request.param)


def test_preset_is_held_by_abrinftsmc(flown):
    name, result = flown
    assert result.status == "ok", result.message
    assert result.controller == "abrinftsmc"
    assert _rmse_after_transient(result) < 0.2


def test_preset_has_its_imperfection(flown):
    name, result = flown
    ds, t = result.dataset, result.dataset.time.values
    if name == "paper-s2-rotor-fault":
        eta = ds.rotor_effectiveness.sel(agent=1, rotor=1).values
        assert np.all(eta[t < 40 - 1e-9] == 1) and np.all(eta[t >= 40] == 0.7)
        assert np.all(ds.rotor_effectiveness.sel(rotor=[2, 3, 4]).values == 1)
    elif name == "paper-s2-packet-loss":
        assert abs((ds.packet_age.values[1:] > 0).mean() - 0.3) < 0.05
    elif name == "paper-s2-delay":
        assert np.all(ds.packet_age.values[t >= 0.05] == 50)
    elif name == "paper-s2-noise":
        error = (ds.measured_position - ds.position).values
        assert abs(error.std() - 0.02) < 1e-3
    elif name == "paper-s2-switching":
        pinned = ds.pinning_active.values.argmax(axis=1) + 1
        for start, agent in [(5, 1), (15, 3), (25, 2), (35, 1), (45, 3), (55, 2)]:
            assert pinned[np.searchsorted(t, start)] == agent
    elif name == "paper-s2-agent-loss":
        assert result.metrics["agents"] == ["1", "2"]
        assert result.metrics["agents_lost"] == {"3": 50.0}
        assert ds.position.sel(agent=3, axis="z").values[-1] == 0.0  # it fell to the ground
    elif name == "takeoff-6":
        assert np.all(ds.ground_contact.values[0] == 1)  # they start on the ground
        assert np.all(ds.position.sel(axis="z").values[0] == 0.0)
        assert ds.ground_contact.values[t > 5].max() == 0  # and fly


def _tool():
    spec = importlib.util.spec_from_file_location("faults_table", TOOL)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_faults_doc_shows_every_controller_for_every_preset():
    text = DOC.read_text(encoding="utf-8")
    tool = _tool()
    assert set(PRESETS) <= set(tool.PRESETS)
    for preset in tool.PRESETS:
        section = text.split(f"### `{preset}`", 1)
        assert len(section) == 2, f"docs/faults.md has no table for {preset}"
        body = section[1].split("\n### ", 1)[0]
        rows = re.findall(r"^\| ([^|]+?) \| (ok|diverged[^|]*) \|", body, re.M)
        assert [r[0] for r in rows] == [label for label, _, _ in tool.CONTROLLERS]
        held = dict(rows)["abrinftsmc"]
        assert held == "ok", f"docs/faults.md: abrinftsmc on {preset}: {held}"
