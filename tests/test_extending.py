"""docs/extending.md, run: your own controller from your own file, and the disturbance seam.

The controller file is copied into a temporary folder outside the package and flown by path,
through the command line, in fresh processes with a private compile cache: compiled once,
loaded from the cache by the next process, compiled again after an edit.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
import yaml

import quadswarm as qs
from quadswarm.config import ScenarioError, build_setup, load_scenario
from quadswarm.controllers import ControllerError, get_controller

ROOT = Path(__file__).resolve().parents[1]
DOC = (ROOT / "docs" / "extending.md").read_text()
EXAMPLE = ROOT / "examples" / "controllers" / "pd_position.py"
PYTHON_BLOCKS = re.findall(r"^```python\n(.*?)^```", DOC, re.S | re.M)
YAML_BLOCKS = re.findall(r"^```yaml\n(.*?)^```", DOC, re.S | re.M)


def test_the_documented_example_is_the_shipped_file():
    assert PYTHON_BLOCKS[0] == EXAMPLE.read_text()


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    return tmp_path_factory.mktemp("cache")


def _cli(args, cache, cwd):
    env = {**os.environ, "QUADSWARM_CACHE_DIR": str(cache), "NUMBA_DISABLE_JIT": "0"}
    return subprocess.run([sys.executable, "-m", "quadswarm.cli", *args], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=900)


def _fly(controller_file, out, cache):
    return _cli(["run", "paper-s1", "--controller", f"{controller_file}:PD", "--out", str(out),
                 "--duration", "3", "--no-plots"], cache, controller_file.parent)


def test_own_controller_from_a_file_compiles_once_and_again_after_an_edit(tmp_path, cache):
    mine = tmp_path / "elsewhere" / "pd_position.py"
    mine.parent.mkdir()
    shutil.copy(EXAMPLE, mine)
    first = _fly(mine, tmp_path / "a", cache)
    assert first.returncode == 0, first.stderr
    assert "compiling the simulation loop for controller 'pd-position'" in first.stderr
    assert str(cache) in first.stderr  # the notice says where the cache lives
    ds = xr.open_dataset(tmp_path / "a" / "timeseries.nc")
    assert ds.attrs["status"] == "ok" and ds.attrs["controller"] == "pd-position"
    assert [str(v) for v in ds.controller_var.values] == ["z_integral"]

    again = _fly(mine, tmp_path / "b", cache)
    assert again.returncode == 0, again.stderr
    assert "compiling" not in again.stderr  # loaded from the cache
    same = xr.open_dataset(tmp_path / "b" / "timeseries.nc")
    np.testing.assert_array_equal(ds.position.values, same.position.values)

    mine.write_text(mine.read_text().replace("Field(1.0, gt=0, description=\"position gain",
                                             "Field(1.5, gt=0, description=\"position gain"))
    edited = _fly(mine, tmp_path / "c", cache)
    assert edited.returncode == 0, edited.stderr
    assert "compiling the simulation loop for controller 'pd-position'" in edited.stderr
    changed = xr.open_dataset(tmp_path / "c" / "timeseries.nc")
    assert not np.array_equal(ds.position.values, changed.position.values)


BAD_FILES = {
    "untyped": (EXAMPLE.read_text().replace("neighbours = 0.0", "neighbours = 'none'"),
                "its step does not compile: "),
    "missing": (None, "cannot read the controller file"),
    "no_name": ("import math\n", "defines no 'PD'"),
    "not_a_controller": ("PD = 3\n", "PD is not a quadswarm.controllers.Controller (an int)"),
    "syntax": ("def (:\n", "cannot load it: SyntaxError"),
    "signature": (EXAMPLE.read_text().replace(
        "def step(t, period, sensed, leader, network, nominal, p, cs, work, cmd):",
        "def step(t, sensed, leader, network, nominal, p, cs, work, cmd):"),
        "step takes 9 parameters"),
    "does_not_compile": (EXAMPLE.read_text().replace("p.kd * w.de1[a]", "p.kq * w.de1[a]"),
                         "its step does not compile: it reads a record field 'kq'"),
    "returns": (EXAMPLE.read_text().replace(  # the loop would never release what it returned
        "                p.kp_att * error - p.kd_att * sensed[i, RATE + a])\n",
        "                p.kp_att * error - p.kd_att * sensed[i, RATE + a])\n    return cmd.u\n"),
        "its step returns array(float64, 2d, C): a step returns nothing"),
}


@pytest.mark.parametrize("case", sorted(BAD_FILES))
def test_a_bad_controller_file_gets_one_line_naming_it(case, tmp_path, cache):
    text, expected = BAD_FILES[case]
    path = tmp_path / f"{case}.py"
    if text is not None:
        path.write_text(text)
    r = _fly(path, tmp_path / "out", cache)
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    error = [line for line in lines if line.startswith("quadswarm: error:")]
    assert len(error) == 1 and "Traceback" not in r.stderr, r.stderr
    assert str(path) in error[0] and expected in error[0], error[0]


def test_the_scenario_file_names_its_controller_relative_to_itself(tmp_path):
    shutil.copy(EXAMPLE, tmp_path / "pd_position.py")
    scenario = next(b for b in YAML_BLOCKS if "pd_position.py:PD" in b)
    (tmp_path / "pd.yaml").write_text(scenario)
    sc = load_scenario(tmp_path / "pd.yaml")
    assert sc.controller == str(tmp_path / "pd_position.py:PD")
    setup = build_setup(sc)
    assert setup.controller.name == "pd-position"
    assert setup.controller_options.kp == 1.2 and setup.controller_options.kd == 2.0
    with pytest.raises(ScenarioError, match="kp"):
        build_setup(sc.with_changes(controller_options={"pd-position": {"kp": -1.0}}))


def test_a_saved_scenario_flies_its_controller_file_again_from_anywhere(tmp_path, monkeypatch):
    import hashlib

    (tmp_path / "ctrl").mkdir()
    shutil.copy(EXAMPLE, tmp_path / "ctrl" / "pd.py")
    monkeypatch.chdir(tmp_path)  # chosen relative to the working directory, as on a command line
    sc = qs.load_scenario("paper-s1").with_changes(
        duration_s=0.2, controller_options={"ctrl/pd.py:PD": {"kp": 1.1}})
    first = qs.run(sc, controller="ctrl/pd.py:PD")
    attrs = first.dataset.attrs
    assert attrs["controller_source"] == f"{tmp_path / 'ctrl' / 'pd.py'}:PD"
    digest = hashlib.sha256((tmp_path / "ctrl" / "pd.py").read_bytes()).hexdigest()
    assert digest.startswith(attrs["controller_source_sha256"])
    qs.write_run(first, "out", plots=False)
    monkeypatch.chdir(tmp_path / "out")  # elsewhere: a relative reference would name out/ctrl
    again = qs.run("scenario.yaml")
    assert again.controller == "pd-position"
    assert again.dataset.attrs["scenario_yaml"] == attrs["scenario_yaml"]
    xr.testing.assert_identical(again.dataset.position, first.dataset.position)


def test_a_step_of_yours_may_allocate_arrays(tmp_path, cache):
    # the loop itself is compiled without reference counting (_jit.jit_borrowing); a step
    # from a user's file keeps it, so that it may make arrays of its own
    text = EXAMPLE.read_text().replace("import math\n", "import math\n\nimport numpy as np\n")
    text = text.replace("    for i in range(sensed.shape[0]):\n        w = work[i]\n",
                        "    own = np.zeros((sensed.shape[0], 3))  # an array of its own\n"
                        "    for i in range(sensed.shape[0]):\n        w = work[i]\n"
                        "        own[i] = sensed[i, :3]\n", 1)
    assert text.count("np.zeros") == 1 and "own[i]" in text
    mine = tmp_path / "alloc" / "pd_position.py"
    mine.parent.mkdir()
    mine.write_text(text)
    r = _fly(mine, tmp_path / "a", cache)
    assert r.returncode == 0, r.stderr
    plain = _fly(EXAMPLE, tmp_path / "b", cache)
    assert plain.returncode == 0, plain.stderr
    with xr.open_dataset(tmp_path / "a" / "timeseries.nc") as a, \
            xr.open_dataset(tmp_path / "b" / "timeseries.nc") as b:
        np.testing.assert_array_equal(a.position.values, b.position.values)


def test_an_index_out_of_bounds_is_found_with_the_checks_on(tmp_path):
    # compiled code reads past an array's end without a word; QUADSWARM_BOUNDSCHECK=1 checks
    # every index, in a compile cache of its own (a filled cache would hand back unchecked code)
    (tmp_path / "reads.py").write_text(
        "import numpy as np\nfrom quadswarm import _jit\n\n\n@_jit.jit\ndef read(a, i):\n"
        "    return a[i]\n\n\ntry:\n    read(np.zeros(3), 7)\n    print('unchecked')\n"
        "except IndexError as e:\n    print('IndexError:', e)\n"
        "print(_jit.configured_cache_dir().name)\n")
    env = {**os.environ, "QUADSWARM_CACHE_DIR": str(tmp_path / "cache")}
    runs = {}
    for switch in ("0", "1"):
        out = subprocess.run([sys.executable, str(tmp_path / "reads.py")], capture_output=True,
                             text=True, env={**env, "QUADSWARM_BOUNDSCHECK": switch},
                             timeout=300)
        assert out.returncode == 0, out.stderr
        runs[switch] = out.stdout.split("\n")
    assert runs["1"][0] == "IndexError: index is out of bounds" and runs["0"][0] == "unchecked"
    assert runs["1"][1] != runs["0"][1]  # its own cache


def test_a_controller_that_commands_nan_is_named_as_the_cause(tmp_path):
    # the state is still finite when the command is not: the message says which one failed
    text = EXAMPLE.read_text()
    old = "        cmd.u[i, 0] = thrust\n"
    assert text.count(old) == 1
    mine = tmp_path / "nan_command.py"
    mine.write_text(text.replace(old, "        cmd.u[i, 0] = thrust if t < 0.05 else math.nan\n"))
    r = qs.run("paper-s1", controller=f"{mine}:PD", duration_s=0.2)
    assert r.status == "diverged"
    assert r.message.startswith("diverged at t = 0.0500 s: agent 1: non-finite command "
                                "(NaN/Inf) from the controller"), r.message
    assert np.isfinite(r.dataset.position.values).all()  # the plant never saw it


def test_an_index_out_of_bounds_names_your_controller(monkeypatch):
    # how the loop reports the IndexError of the checks: one line naming the file
    from quadswarm import simulator

    def checked_loop(*args):
        raise IndexError("index is out of bounds")

    monkeypatch.setattr(simulator, "_compiled", lambda spec, args, notice=True: checked_loop)
    with pytest.raises(ControllerError, match=r"pd_position.py:PD: an index out of bounds"):
        qs.run("paper-s1", controller=f"{EXAMPLE}:PD", duration_s=0.01)
    with pytest.raises(IndexError):  # in the package's own code it is a bug, reported as one
        qs.run("paper-s1", duration_s=0.01)


def test_the_api_takes_a_file_reference_and_checks_it():
    spec = get_controller(f"{EXAMPLE}:PD")
    assert spec.tag.startswith(f"file:{EXAMPLE}:PD:") and spec.source == f"{EXAMPLE}:PD"
    assert get_controller(str(EXAMPLE)) is not None  # the only Controller of the file
    with pytest.raises(ControllerError, match="known: "):
        get_controller("no-such-controller")
    with pytest.raises(ControllerError, match="non-empty"):
        get_controller("")


def test_the_documented_gust_scenario_shows_its_pulse():
    block = next(b for b in YAML_BLOCKS if "discrete_gusts" in b)
    assert yaml.safe_load(block) == yaml.safe_load((ROOT / "examples" /
                                                    "discrete-gust.yaml").read_text())
    sc = load_scenario(ROOT / "examples" / "discrete-gust.yaml").with_changes(
        controller="open-loop", controller_options={"open-loop": {"hover_trim": True}},
        uncertainty={}, duration_s=35.0, record_period_s=0.1)  # hovering, not flying
    r = qs.run(sc)
    assert r.ok, r.message
    wind = r.dataset.wind.sel(axis="x").isel(agent=0)
    assert float(wind.sel(time=29.9, method="nearest")) == pytest.approx(1.0)
    assert float(wind.sel(time=32.0, method="nearest")) == pytest.approx(7.0)
    assert float(wind.sel(time=34.1, method="nearest")) == pytest.approx(1.0)


def test_the_documented_seam_code_is_the_package_code():
    source = (ROOT / "src" / "quadswarm" / "disturbances.py").read_text()
    for block in PYTHON_BLOCKS[1:]:
        assert block in source, block.splitlines()[0]


def test_compare_takes_your_controller_beside_the_built_in_ones(tmp_path):
    from quadswarm.study import compare, resolve_controllers

    names = resolve_controllers(f"pid,{EXAMPLE}:PD")
    assert names == ("pid", "pd-position")
    sc = load_scenario("paper-s1").with_changes(duration_s=1.0)
    result = compare(sc, names, tmp_path / "cmp", plots=False)
    assert sorted(p.name for p in (tmp_path / "cmp").iterdir() if p.is_dir()) == [
        "pd-position", "pid"]
    assert all(r.ok for r in result.runs.values())
