"""compare(): the fair protocol, the files it writes, and the CLI's bad-input cases."""

import importlib
import json
import os
import subprocess
import sys
import warnings

import numpy as np
import pandas as pd
import pytest

from quadswarm.config import load_scenario
from quadswarm.results import MARKER
from quadswarm.study import compare, default_controllers, resolve_controllers

CONTROLLERS = ["abrinftsmc", "abrinftsmc-literal"]  # the second diverges at t ≈ 1.6 s


def cli(*args, cwd=None):
    env = {**os.environ, "MPLBACKEND": "Agg"}
    return subprocess.run([sys.executable, "-m", "quadswarm.cli", *args], capture_output=True,
                          text=True, cwd=cwd, env=env, timeout=600)


@pytest.fixture(scope="module")
def comparison(tmp_path_factory):
    out = tmp_path_factory.mktemp("cmp") / "s1"
    steps = []
    sc = load_scenario("paper-s1").with_changes(duration_s=3)
    return compare(sc, CONTROLLERS, out, plots=True, progress=steps.append), steps


def test_compare_writes_runs_tables_and_figures(comparison):
    c, steps = comparison
    out = c.out_dir
    assert c.controllers == CONTROLLERS
    for name in CONTROLLERS:
        for f in ("timeseries.nc", "metrics.json", "scenario.yaml", "positions.png",
                  "velocities.png", "attitudes.png", "controls.png"):
            assert (out / name / f).is_file(), f"{name}/{f}"
        assert not (out / name / "formation_errors.png").exists()  # a column of compare_errors
    assert (out / "tables.csv").is_file() and (out / "tables.parquet").is_file()
    for stem in ("settling_time", "rmse", "rmse_after_transient"):
        for ext in ("csv", "md", "tex"):
            assert (out / f"{stem}.{ext}").stat().st_size > 0
    for key in ("formation", "errors", "distances", "overlay"):
        assert c.figures[key] == out / f"compare_{key}.png"
        assert c.figures[key].stat().st_size > 10_000
    summary = json.loads((out / "comparison.json").read_text())
    assert summary["runs"]["abrinftsmc-literal"]["status"] == "diverged"
    assert not [p for p in out.rglob(".*") if p.name != MARKER]  # no temporary files left
    assert len(steps) == 2 * len(CONTROLLERS) + 2  # runs, writes, tables, figures


def test_diverged_run_is_an_explicit_row(comparison):
    c, _ = comparison
    lines = (c.out_dir / "settling_time.csv").read_text().splitlines()
    literal = next(line for line in lines if line.startswith("abrinftsmc-literal,"))
    assert literal.startswith("abrinftsmc-literal,diverged at t = 1.")
    tidy = pd.read_csv(c.out_dir / "tables.csv")
    lit = tidy[tidy.controller == "abrinftsmc-literal"]
    assert (lit.status == "diverged").all() and lit.value.isna().all()
    assert (lit.diverged_at_s > 1.0).all() and not lit.settled.any()
    for path in c.out_dir.glob("*.csv"):
        frame = pd.read_csv(path)
        for col in frame.columns:
            if col.startswith("e_") or col in ("value", "diverged_at_s"):
                assert pd.api.types.is_float_dtype(frame[col]), (path.name, col)
    assert "diverged at t = " in (c.out_dir / "rmse.md").read_text()
    for f in c.out_dir.glob("*.*"):
        if f.suffix in (".csv", ".md", ".tex"):
            assert "nan" not in f.read_text().lower(), f.name


def test_fair_protocol_same_scenario(comparison):
    c, _ = comparison
    a, b = (c.runs[n].dataset for n in CONTROLLERS)
    assert a.attrs["seed"] == b.attrs["seed"] and a.attrs["dt_s"] == b.attrs["dt_s"]
    strip = [line for line in a.attrs["scenario_yaml"].splitlines()
             if not line.startswith("controller:")]
    assert strip == [line for line in b.attrs["scenario_yaml"].splitlines()
                     if not line.startswith("controller:")]
    np.testing.assert_array_equal(a.position.isel(time=0), b.position.isel(time=0))
    n = min(a.sizes["time"], b.sizes["time"])
    np.testing.assert_array_equal(a.leader_position.isel(time=slice(0, n)),
                                  b.leader_position.isel(time=slice(0, n)))


def test_resolve_controllers():
    assert resolve_controllers("abrinftsmc, abrinftsmc,pid") == ("abrinftsmc", "pid")
    assert set(default_controllers()) <= {"abrinftsmc", "pcfsmc", "drfc", "pid"}
    assert default_controllers()[0] == "abrinftsmc"
    with pytest.raises(ValueError, match="unknown controller 'nope'"):
        resolve_controllers(["abrinftsmc", "nope"])
    with pytest.raises(ValueError, match="no controllers"):
        resolve_controllers("")


def test_figures_in_worker_processes_equal_those_drawn_here(comparison, tmp_path):
    from quadswarm.study.compare import draw_figures, fly

    c, _ = comparison
    sc = c.scenario
    here = fly(sc, ["abrinftsmc"], tmp_path / "here")
    there = fly(sc, ["abrinftsmc"], tmp_path / "there")
    draw_figures([here], animation=False, jobs=1)
    draw_figures([there], animation=False, jobs=2)
    assert set(here.figures) == set(there.figures) == {"formation", "errors", "distances",
                                                         "overlay"}
    for key, path in here.figures.items():
        assert path.read_bytes() == there.figures[key].read_bytes(), key


def test_runs_that_diverge_at_the_start_still_get_every_figure(tmp_path):
    # a leader circling at 1e308 m: non-finite at t = 0, one record, values no axis can show
    from quadswarm.study.compare import draw_figures, fly

    sc = load_scenario("paper-s1").with_changes(duration_s=0.01, **{"leader.radius_m": 1e308})
    c = fly(sc, ["abrinftsmc"], tmp_path / "far")
    assert c.runs["abrinftsmc"].status == "diverged"
    with warnings.catch_warnings():
        warnings.filterwarnings("error", "figure")  # none left out
        draw_figures([c], animation=False, jobs=1)
    assert set(c.figures) == {"formation", "errors", "distances", "overlay"}
    assert {p.name for p in c.run_figures["abrinftsmc"]} >= {"positions.png", "controls.png"}


def test_a_figure_that_fails_is_a_warning_and_the_others_are_drawn(comparison, tmp_path,
                                                                    monkeypatch):
    module = importlib.import_module("quadswarm.study.compare")  # not the function compare

    def broken(*args, **kwargs):
        raise ValueError("Data cannot be log-scaled")

    here = module.fly(comparison[0].scenario, ["abrinftsmc"], tmp_path / "here")
    monkeypatch.setattr(module, "fig_compare_errors", broken)
    with pytest.warns(RuntimeWarning, match=r"figure not drawn: compare_errors \(ValueError"):
        module.draw_figures([here], animation=False, jobs=1)
    assert set(here.figures) == {"formation", "distances", "overlay"}
    # a worker process's warnings come back with its output, to be given again here
    out, caught = module._call((warnings.warn, ("from a worker", UserWarning)))
    assert out is None and caught == [("from a worker", UserWarning)]


def test_compare_rejects_a_bad_zoom(tmp_path):
    with pytest.raises(ValueError, match="zoom"):
        compare("paper-s1", ["abrinftsmc"], tmp_path, zoom=(5.0, 1.0))


@pytest.mark.parametrize("args,msg", [
    (("compare", "paper-s1", "--controllers", "abrinftsmc,nope"), "unknown controller 'nope'"),
    (("compare", "no-such-scenario"), "unknown scenario"),
    (("compare", "paper-s1", "--controllers", ","), "no controllers"),
])
def test_cli_compare_bad_input(args, msg, tmp_path):
    r = cli(*args, "--out", str(tmp_path / "out"), cwd=tmp_path)
    assert r.returncode == 2, r.stderr
    assert msg in r.stderr and "Traceback" not in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1
    assert r.stderr.startswith("quadswarm: error: ")
    assert not (tmp_path / "out").exists()


def test_cli_existing_out_needs_force(tmp_path):
    out = tmp_path / "taken"
    out.mkdir()
    (out / "keep.txt").write_text("precious")
    for args in (("compare", "paper-s1", "--controllers", "abrinftsmc", "--out", str(out)),
                 ("reproduce", "--out", str(out))):
        r = cli(*args)
        assert r.returncode == 2 and "--force" in r.stderr and "Traceback" not in r.stderr
        assert len(r.stderr.strip().splitlines()) == 1
    assert (out / "keep.txt").read_text() == "precious"
    assert sorted(p.name for p in out.iterdir()) == ["keep.txt"]


def test_cli_compare_runs_and_says_where(tmp_path):
    out = tmp_path / "cmp"
    r = cli("compare", "paper-s1", "--controllers", "abrinftsmc", "--out", str(out),
            "--no-plots", "--duration", "1.5", "--seed", "11")
    assert r.returncode == 0, r.stderr
    assert str(out) in r.stdout and "settling_time" in r.stdout
    assert (out / "abrinftsmc" / "metrics.json").is_file()
    assert (out / "rmse.tex").is_file() and not list(out.glob("*.png"))
    metrics = json.loads((out / "abrinftsmc" / "metrics.json").read_text())
    assert metrics["seed"] == 11 and metrics["duration_s"] == pytest.approx(1.5)


def test_cli_reproduce_selected_scenarios_without_plots(tmp_path):
    out = tmp_path / "rep"
    r = cli("reproduce", "--scenarios", "paper-s1-limited", "--no-plots", "--jobs", "1",
            "--out", str(out))
    assert r.returncode == 0, r.stderr
    assert sorted(p.name for p in out.iterdir() if p.is_dir()) == ["paper-s1-limited"]
    assert (out / "report.html").is_file() and not list(out.rglob("*.png"))
    tidy = pd.read_parquet(out / "tables.parquet")
    assert set(tidy.scenario) == {"paper-s1-limited"} and tidy.value.dtype == float
    r = cli("reproduce", "--scenarios", "no-such", "--out", str(tmp_path / "x"))
    assert r.returncode == 2 and "unknown scenario" in r.stderr
