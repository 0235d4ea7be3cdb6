"""Sweep specs, run planning and statistics, without a cluster (fast)."""

from __future__ import annotations

import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml

from quadswarm.sweep import (
    SweepError,
    compute_runs,
    list_studies,
    load_spec,
    plan_run,
    sweep,
)
from quadswarm.sweep.outputs import kept_runs
from quadswarm.sweep.runs import SEED_BOUND, check_study, first_flights
from quadswarm.sweep.stats import quantile, summarize, wilson_interval

BASE = {
    "base": "paper-s2",
    "changes": {"duration_s": 1.0, "record_period_s": 0.1, "metrics.transient_s": 0.5},
    "controllers": ["abrinftsmc", "drfc"],
    "runs": 4,
    "seed": 5,
}


def write_spec(tmp_path: Path, **fields) -> Path:
    path = tmp_path / "spec.yaml"
    path.write_text(yaml.safe_dump({**BASE, **fields}))
    return path


# --- specs ------------------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["paper-s2-robustness", "wind-mass-map-limited"])
def test_shipped_studies_pass_the_checks_before_running(name):
    # (wind-mass-map has the grid of wind-mass-map-limited without its controller options)
    assert name in list_studies() and list_studies()[name]
    check_study(load_spec(name))  # the first run of every controller and grid cell builds


def test_shipped_studies_are_the_issue_s_studies():
    s2 = load_spec("paper-s2-robustness")
    assert s2.spec.runs == 1000 and len(s2.controllers) >= 3 and s2.n_cells == 1
    grid = load_spec("wind-mass-map")
    assert grid.spec.runs == 20 and grid.n_cells >= 20
    values = dict(grid.axes)
    w20 = values["disturbances.wind.dryden.w20_mps"]
    assert min(w20) == 0.0 and max(w20) == 20.0
    assert math.isclose(min(values["uncertainty.mass"]), -0.3)
    assert math.isclose(max(values["uncertainty.mass"]), 0.5)


def test_runs_are_numbered_controller_cell_sample(tmp_path):
    study = load_spec(write_spec(tmp_path, grid={"uncertainty.mass": [0.0, 0.1, 0.2]}))
    assert study.n_runs == 2 * 3 * 4
    assert study.locate(0) == ("abrinftsmc", 0, 0)
    assert study.locate(5) == ("abrinftsmc", 1, 1)
    assert study.locate(12) == ("drfc", 0, 0)
    with pytest.raises(IndexError):
        study.locate(24)


def test_grid_ranges_include_both_ends(tmp_path):
    study = load_spec(write_spec(tmp_path, grid={
        "uncertainty.mass": {"start": -0.3, "stop": 0.5, "step": 0.2},
        "disturbances.wind.dryden.w20_mps": {"start": 0, "stop": 20, "num": 5}}))
    axes = dict(study.axes)
    np.testing.assert_allclose(axes["uncertainty.mass"], [-0.3, -0.1, 0.1, 0.3, 0.5])
    assert axes["disturbances.wind.dryden.w20_mps"] == (0.0, 5.0, 10.0, 15.0, 20.0)


@pytest.mark.parametrize("fields,msg", [
    ({"vary": {"disturbances.wind.drydn.w20_mps": {"uniform": [0, 1]}}},
     "unknown field 'drydn' in disturbances.wind"),
    ({"vary": {"uncertainty.mass": {"uniform": [0.3, -0.3]}}}, "negative width"),
    ({"vary": {"uncertainty.mass": {"normal": [0.0, -0.1]}}}, "negative width"),
    ({"vary": {"uncertainty.mass": {"log_uniform": [0.0, 0.1]}}}, "0 < low <= high"),
    ({"vary": {"uncertainty.mass": {"uniform": [0, 1], "normal": [0, 1]}}}, "exactly one of"),
    ({"grid": {"uncertainty.mass": []}}, "empty list"),
    ({"grid": {"uncertainty.mass": {"start": 1, "stop": 0, "num": 3}}}, "empty grid axis"),
    ({"grid": {"seed": [1, 2]}}, "cannot vary"),
    ({"vary": {"controller": {"choice": ["pid"]}}}, "cannot vary"),
    ({"grid": {"uncertainty.mass": [0.1]}, "vary": {"uncertainty.mass": {"uniform": [0, 1]}}},
     "more than one of"),
    ({"controllers": ["abrinftsmc", "nope"]}, "unknown controller 'nope'"),
    ({"keep": [{"worst": 3, "by": "beauty"}]}, "unknown metric 'beauty'"),
    ({"duration_s": 3}, "Extra inputs are not permitted"),
    ({"vary": {"uncertainty.mass": {"uniform": ["0", "0.2"]}}}, "must be numbers"),
    ({"vary": {"uncertainty.mass": {"uniform": [False, True]}}}, "must be numbers"),
    ({"vary": {"uncertainty.mass": {"uniform": [-1e308, 1e308]}}}, "width high - low overflows"),
    ({"grid": {"uncertainty.mass": {"start": 0, "stop": 1, "step": 1e-300}}},
     "1e\\+300 values on one grid axis"),
    ({"runs": 10**8}, "at most 100,000 cells and 10,000,000 runs"),
    ({"keep": [{"runs": [3, 99999]}]}, "keep: run 99999 is not in this study"),
])
def test_bad_specs_are_refused_in_one_line(tmp_path, fields, msg):
    with pytest.raises(SweepError, match=msg) as info:
        load_spec(write_spec(tmp_path, **fields))
    assert "\n" not in str(info.value)


def test_the_order_of_grid_axes_and_draws_is_part_of_the_spec_hash(tmp_path):
    grid = {"uncertainty.mass": [0.0, 0.3], "disturbances.wind.dryden.w20_mps": [0.0, 8.0]}
    vary = {"uncertainty.inertia": {"uniform": [0, 0.2]},
            "disturbances.wind.mean_mps": {"uniform": [-180, 180], "apply": "rotate_z_deg"}}
    hashes = set()
    for g in (grid, dict(reversed(grid.items()))):
        for v in (vary, dict(reversed(vary.items()))):
            path = tmp_path / "spec.yaml"
            path.write_text(yaml.safe_dump({**BASE, "grid": g, "vary": v}, sort_keys=False))
            hashes.add(load_spec(path).spec_hash())
    assert len(hashes) == 4  # the first axis varies slowest, the draws come in this order


@pytest.mark.parametrize("kwargs,msg", [
    ({"workers": True}, "workers must be a whole number"),
    ({"workers": 2.5}, "workers must be a whole number"),
    ({"scheduler": 5}, "scheduler must be an address"),
    ({"scheduler": " "}, "scheduler must be an address"),
    ({"resume": True}, "resume needs the output directory"),
])
def test_bad_sweep_arguments_are_refused_before_any_run(tmp_path, kwargs, msg):
    with pytest.raises(SweepError, match=msg):
        sweep(write_spec(tmp_path), **kwargs)
    assert list(tmp_path.iterdir()) == [tmp_path / "spec.yaml"]


def test_a_value_the_scenario_refuses_is_found_before_any_run(tmp_path):
    spec = write_spec(tmp_path, grid={"disturbances.wind.dryden.w20_mps": [5.0, -1.0]})
    with pytest.raises(SweepError, match="grid cell 1.*w20_mps.*greater than or equal to 0"):
        sweep(spec, tmp_path / "out")
    assert not (tmp_path / "out").exists()


CLI_CASES = {
    "unknown-path": {"vary": {"vehicle.mass_factr": {"uniform": [0.7, 1.3]}}},
    "negative-width": {"vary": {"disturbances.wind.dryden.w20_mps": {"uniform": [10, 2]}}},
    "empty-grid": {"grid": {"disturbances.wind.dryden.w20_mps": []}},
    "cannot-vary": {"vary": {"seed": {"choice": [1, 2]}}},
    "cannot-vary-a-label": {"grid": {"name": ["a", "b"]}},
}


@pytest.mark.parametrize("case", CLI_CASES)
def test_cli_bad_spec_one_line_exit_2_nothing_written(tmp_path, case):
    spec = write_spec(tmp_path, **CLI_CASES[case])
    out = tmp_path / "out"
    r = subprocess.run([sys.executable, "-m", "quadswarm.cli", "sweep", str(spec), "--out",
                        str(out)], capture_output=True, text=True, timeout=300,
                       env={**os.environ, "MPLBACKEND": "Agg"})
    assert r.returncode == 2, r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and r.stderr.startswith("quadswarm: error:")
    assert not out.exists()


# --- planning: each run from (spec, run index) alone ------------------------------------------

VARY = {
    "disturbances.wind.dryden.w20_mps": {"uniform": [0.0, 16.0]},
    "disturbances.wind.mean_mps": {"uniform": [-180, 180], "apply": "rotate_z_deg"},
    "uncertainty.per_agent_mass": {"uniform": [-0.3, 0.3], "per_agent": True},
    "initial.positions_m": {"normal": [[0, 0, 0], [0.2, 0.2, 0]], "per_agent": True,
                            "apply": "add"},
    "vehicle.overrides.mass_kg": {"log_uniform": [1.0, 2.0]},
    "formation.graph": {"choice": ["paper-chain", "complete"]},
}


def test_draws_follow_their_distributions(tmp_path):
    study = load_spec(write_spec(tmp_path, vary=VARY, runs=200, controllers=["abrinftsmc"]))
    base = study.base
    plans = [plan_run(study, r) for r in range(study.n_runs)]
    assert all(p.scenario is not None for p in plans)
    seeds = [p.seed for p in plans]
    assert len(set(seeds)) == len(seeds) and all(0 <= s < SEED_BOUND for s in seeds)
    w20 = np.array([p.scenario.disturbances.wind.dryden.w20_mps for p in plans])
    assert 0 <= w20.min() and w20.max() <= 16 and 6 < w20.mean() < 10
    speed = np.linalg.norm(base.disturbances.wind.mean_mps)
    for p in plans:  # a rotation keeps the mean wind speed and the vertical component
        mean = np.array(p.scenario.disturbances.wind.mean_mps)
        assert math.isclose(np.linalg.norm(mean), speed) and mean[2] == 0.0
        assert len(p.scenario.uncertainty.per_agent_mass) == 3
        shift = np.array(p.scenario.initial.positions_m) - np.array(base.initial.positions_m)
        np.testing.assert_allclose(shift[:, 2], 0.0, atol=1e-12)
        np.testing.assert_allclose(shift, np.array(p.values["initial.positions_m"]), atol=1e-12)
        assert 1.0 <= p.scenario.vehicle.overrides["mass_kg"] <= 2.0
    graphs = {p.scenario.formation.graph for p in plans}
    assert graphs == {"paper-chain", "complete"}


def test_a_run_is_defined_by_spec_and_index_alone(tmp_path):
    study = load_spec(write_spec(tmp_path, vary=VARY, runs=6))
    alone = plan_run(study, 9)
    in_order = [plan_run(study, r) for r in range(study.n_runs)][9]
    assert alone.seed == in_order.seed and alone.scenario == in_order.scenario
    # paired draws: sample 3 of abrinftsmc (run 3) and of drfc (run 9) see the same values
    assert plan_run(study, 3).values == alone.values and plan_run(study, 3).seed == alone.seed
    unpaired = load_spec(write_spec(tmp_path, vary=VARY, runs=6, paired=False))
    assert plan_run(unpaired, 3).seed != plan_run(unpaired, 9).seed
    other_seed = load_spec(write_spec(tmp_path, vary=VARY, runs=6, seed=6))
    assert plan_run(other_seed, 9).seed != alone.seed


def test_runs_of_different_structure_share_a_chunk(tmp_path):
    # a varied graph: the chunk splits into one batched call per graph; every row is complete
    study = load_spec(write_spec(tmp_path, vary={"formation.graph": VARY["formation.graph"]},
                                 runs=6, controllers=["abrinftsmc"]))
    rows, _, _ = compute_runs(study, range(6))
    assert [r["run"] for r in rows] == list(range(6))
    assert {r["formation.graph"] for r in rows} == {"paper-chain", "complete"}
    assert all(r["status"] == "ok" and np.isfinite(r["rmse_m"]) for r in rows)
    single = compute_runs(study, [4])[0][0]
    assert single == rows[4]


def test_a_diverging_run_is_a_row_and_an_invalid_draw_too(tmp_path):
    study = load_spec(write_spec(tmp_path, controllers=["abrinftsmc"], runs=6, vary={
        "safety.tilt_limit_deg": {"choice": [90.0, 1.0]},
        "disturbances.wind.dryden.w20_mps": {"normal": [1.0, 2.0]}}))
    rows, _, _ = compute_runs(study, range(study.n_runs))
    table = pd.DataFrame(rows)
    assert len(table) == 6 and set(table["run"]) == set(range(6))
    diverged = table[table["status"] == "diverged"]
    invalid = table[table["status"] == "invalid"]
    ok = table[table["status"] == "ok"]
    assert len(diverged) and len(ok) and len(invalid)  # this seed gives all three
    assert (diverged["safety.tilt_limit_deg"] == 1.0).all()
    assert (diverged["diverged_at_s"] > 0).all() and (diverged["diverged_at_s"] < 1.0).all()
    assert diverged["diverged_agent"].isin([1, 2, 3]).all()
    assert (ok["safety.tilt_limit_deg"] == 90.0).all()
    assert (invalid["disturbances.wind.dryden.w20_mps"] < 0).all()
    assert invalid["message"].str.contains("w20_mps").all()


# --- statistics ---------------------------------------------------------------------------------


def test_wilson_interval_known_values():
    # k = 0: the upper end is z^2 / (n + z^2); k = n mirrors it
    low, high = wilson_interval(0, 10)
    assert low == 0.0 and math.isclose(high, 1.959963984540054**2 / (10 + 1.959963984540054**2))
    assert wilson_interval(10, 10) == pytest.approx((1 - high, 1.0))
    low, high = wilson_interval(5, 10)
    assert math.isclose(low + high, 1.0) and math.isclose(high - 0.5, 0.5 - low)
    assert all(math.isnan(v) for v in wilson_interval(0, 0))


def test_wilson_interval_covers_95_percent():
    rng = np.random.default_rng(1)
    for p, n in ((0.02, 100), (0.3, 40)):
        k = rng.binomial(n, p, size=4000)
        covered = np.mean([lo <= p <= hi for lo, hi in (wilson_interval(int(x), n) for x in k)])
        assert 0.93 < covered < 0.975


def test_quantiles_are_observed_values_and_inf_is_safe():
    v = np.array([1.0, 2.0, np.inf, np.inf, np.nan])
    assert quantile(v, 0.5) == 2.0 and quantile(v, 0.95) == np.inf
    assert quantile(np.array([3.0, 1.0, 2.0]), 0.5) == 2.0


def test_summary_and_keep_rules(tmp_path):
    study = load_spec(write_spec(tmp_path, runs=3, grid={"uncertainty.mass": [0.0, 0.2]},
                                 keep=[{"worst": 1}, {"runs": [0]}]))
    table = pd.DataFrame({
        "run": range(12), "controller": ["abrinftsmc"] * 6 + ["drfc"] * 6,
        "cell": [0, 0, 0, 1, 1, 1] * 2,
        "status": ["ok", "diverged", "ok", "ok", "ok", "ok"] + ["ok"] * 6,
        "rmse_after_transient_m": [0.1, 9.0, 0.3, 0.2, 0.5, 0.4] + [1.0] * 5 + [2.0],
        "settling_time_s": [10.0, np.nan, np.inf, 5.0, 6.0, 7.0] + [1.0] * 6})
    summary = summarize(study, table).set_index(["controller", "cell"])
    pooled = summary.loc[("abrinftsmc", "all")]
    assert pooled["runs"] == 6 and pooled["diverged"] == 1
    assert pooled["divergence_rate"] == pytest.approx(1 / 6)
    assert (pooled["divergence_ci95_low"], pooled["divergence_ci95_high"]) == pytest.approx(
        wilson_interval(1, 6))
    cell0 = summary.loc[("abrinftsmc", 0)]
    assert cell0["rmse_after_transient_m.median"] == 0.1  # of the two runs that did not diverge
    assert cell0["rmse_after_transient_m.worst"] == 0.3
    assert cell0["settling_time_s.p95"] == np.inf
    # worst by RMSE among completed runs (not the diverged run 1), per controller, and run 0
    assert kept_runs(study, table) == [0, 4, 11]


@pytest.mark.parametrize("values", [[np.nan] * 3, [0.2, np.nan, 0.5]])
def test_the_rmse_ecdf_draws_with_no_value_to_put_on_a_log_axis(tmp_path, values):
    # a sweep shorter than the metrics' transient has no RMSE after it: the figure is still
    # drawn (on a linear axis), where a log axis made matplotlib refuse the whole output
    from quadswarm.plotting import save_png
    from quadswarm.sweep.figures import fig_ecdf

    study = load_spec(write_spec(tmp_path, runs=3, controllers=["abrinftsmc"]))
    table = pd.DataFrame({"run": range(3), "controller": ["abrinftsmc"] * 3, "cell": [0] * 3,
                          "status": ["ok"] * 3, "rmse_after_transient_m": values})
    fig = fig_ecdf(study, table, "rmse_after_transient_m")
    assert fig.axes[0].get_xscale() == ("linear" if np.isnan(values).all() else "log")
    assert save_png(fig, tmp_path / "ecdf.png").stat().st_size > 0


def test_runs_in_different_state_layouts_are_not_batched_together():
    # the layout holds no array, only a type the loop compiles for: it must split the chunk
    from quadswarm.config import build_setup, load_scenario
    from quadswarm.sweep.runs import structure

    scenario = load_scenario("paper-s1").with_changes(duration_s=1.0)
    rows, again = build_setup(scenario), build_setup(scenario.with_changes(seed=9))
    lanes = build_setup(scenario.with_changes(state_layout="lanes"))
    assert structure(rows) == structure(again)
    assert structure(rows) != structure(lanes)


def test_a_local_sweep_compiles_its_controllers_loops_first(tmp_path, monkeypatch):
    """Before a LocalCluster starts, the first run of each controller goes to
    warmup.compile_loops (its workers share this machine's cache); not for a remote scheduler
    (other hosts, other caches)."""
    from quadswarm.sweep import api, runner

    asked: list = []

    class Started(Exception):
        pass

    def run_chunks(*args, **kwargs):
        raise Started

    monkeypatch.setattr(api, "compile_loops",
                        lambda flights, jobs=None: asked.append(
                            ([name for _, name in flights], jobs)) or [])
    monkeypatch.setattr(runner, "run_chunks", run_chunks)
    spec = write_spec(tmp_path, grid={"uncertainty.mass": [0.0, 0.1]})
    with pytest.raises(Started):
        sweep(spec, tmp_path / "local", workers=2)
    assert asked == [(["abrinftsmc", "drfc"], 2)]
    with pytest.raises(Started):
        sweep(spec, tmp_path / "remote", scheduler="tcp://127.0.0.1:1")
    assert len(asked) == 1
    flights = first_flights(load_spec(spec))
    assert [sc.uncertainty.mass for sc, _ in flights] == [0.0, 0.0]  # grid cell 0 of each
