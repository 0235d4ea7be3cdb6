"""The command line as a user meets it: outputs written, bad input in one line."""

import json
import os
import subprocess
import sys

import pytest
import xarray as xr

from quadswarm.results import MARKER


def cli(*args, cwd=None):
    env = {**os.environ, "MPLBACKEND": "Agg"}
    return subprocess.run([sys.executable, "-m", "quadswarm.cli", *args], capture_output=True,
                          text=True, cwd=cwd, env=env, timeout=600)


def test_scenarios_lists_presets():
    r = cli("scenarios")
    assert r.returncode == 0
    assert "paper-s1" in r.stdout and "paper-s2" in r.stdout


def test_run_writes_dataset_metrics_and_figures(tmp_path):
    out = tmp_path / "s1"
    r = cli("run", "paper-s1", "--controller", "abrinftsmc", "--out", str(out),
            "--duration", "20", "--seed", "4")
    assert r.returncode == 0, r.stderr
    assert "real time" in r.stdout
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["status"] == "ok" and metrics["seed"] == 4 and metrics["duration_s"] == 20.0
    assert set(metrics["settling_time_s"]) == {"1", "2", "3"}
    assert metrics["wall_time_s"] > 0 and metrics["quadswarm_version"]
    assert (out / "scenario.yaml").read_text().count("seed: 4") == 1
    ds = xr.open_dataset(out / "timeseries.nc")
    assert ds.attrs["seed"] == 4 and ds.attrs["controller"] == "abrinftsmc"
    assert {"position", "velocity", "attitude", "desired_attitude", "thrust", "torque",
            "rotor_speed",
            "formation_error", "wind", "controller_state"} <= set(ds.data_vars)
    ds.close()
    for png in ("positions", "velocities", "attitudes", "controls", "formation_3d",
                "formation_top", "formation_errors", "distances"):
        assert (out / f"{png}.png").stat().st_size > 1000
    assert not (out / "wind.png").exists()  # no wind in scenario 1
    assert [p.name for p in out.iterdir() if p.name.startswith(".")] == [MARKER]  # no temp files


def test_diverged_run_exits_1_and_keeps_results(tmp_path):
    out = tmp_path / "lit"
    r = cli("run", "paper-s1", "--controller", "abrinftsmc-literal", "--out", str(out),
            "--duration", "5", "--no-plots")
    assert r.returncode == 1
    assert "diverged at t =" in r.stderr
    assert json.loads((out / "metrics.json").read_text())["status"] == "diverged"


@pytest.mark.parametrize("args,msg", [
    (("run", "no-such"), "unknown scenario"),
    (("run", "paper-s1", "--controller", "nope"), "unknown controller"),
    (("run", "paper-s1", "--duration", "-3"), "greater than 0"),
])
def test_bad_input_one_line_no_traceback(args, msg, tmp_path):
    r = cli(*args, cwd=tmp_path)
    assert r.returncode == 2
    assert msg in r.stderr and "Traceback" not in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1


def test_malformed_yaml_and_existing_output(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("leader: {type: circle\n")
    r = cli("run", str(bad))
    assert r.returncode == 2 and "malformed YAML" in r.stderr and "Traceback" not in r.stderr
    out = tmp_path / "taken"
    out.mkdir()
    (out / "metrics.json").write_text("precious")
    r = cli("run", "paper-s1", "--out", str(out), "--duration", "1")
    assert r.returncode == 2 and "--force" in r.stderr
    assert (out / "metrics.json").read_text() == "precious"


def pym(*args):
    env = {**os.environ, "MPLBACKEND": "Agg", "COLUMNS": "100"}
    return subprocess.run([sys.executable, "-m", "quadswarm", *args], capture_output=True,
                          text=True, env=env, timeout=600)


def test_version_help_and_python_m():
    from quadswarm.results import package_version

    r = pym("--version")
    assert r.returncode == 0 and r.stdout.strip() == f"quadswarm {package_version()}"
    top = pym("-h")
    assert top.returncode == 0 and "--version" in top.stdout
    for command in ("run", "compare", "reproduce"):
        assert command in top.stdout
    h = pym("run", "-h")
    assert h.returncode == 0
    assert "Simulated time [s]" in h.stdout  # units survive (no markup swallows "[s]")
    assert "[default: plots]" in h.stdout and "runs/<scenario>-<controller>" in h.stdout
    assert "<bool>" not in h.stdout and "│" not in h.stdout
    assert max(map(len, h.stdout.splitlines())) <= 100
    assert "[default: reproduction]" in pym("reproduce", "--help").stdout


@pytest.mark.parametrize("args", [("run", "paper-s1", "--bogus"), ("run",), ("nope",)])
def test_usage_errors_are_one_line(args):
    r = pym(*args)
    assert r.returncode == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("quadswarm: error: "), r.stderr
    assert "-h)" in lines[0] and "│" not in r.stderr
