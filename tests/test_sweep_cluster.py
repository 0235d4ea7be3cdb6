"""Sweeps on real Dask clusters: a LocalCluster, an external ``dask scheduler`` with ``dask
worker`` processes, 1 vs 2 workers and other chunk sizes give one and the same table; a sweep
killed with SIGKILL resumes to exactly the uninterrupted table; a changed spec is refused."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import xarray as xr
import yaml

import quadswarm as qs
from quadswarm.sweep import SweepError, load_spec, read_table
from quadswarm.sweep.store import Store

# 40 runs per controller (2 x 2 grid cells x 10 samples), 2 s flights; a 2-degree tilt limit
# drawn for about one run in four makes those runs diverge
SPEC = {
    "name": "cluster-test",
    "base": "paper-s2",
    "changes": {"duration_s": 2.0, "record_period_s": 0.1, "metrics.transient_s": 1.0},
    "controllers": ["abrinftsmc", "drfc"],
    "runs": 10,
    "seed": 11,
    "chunk_size": 8,
    "grid": {"disturbances.wind.dryden.w20_mps": [2.0, 12.0], "uncertainty.mass": [-0.2, 0.3]},
    "vary": {
        "disturbances.wind.mean_mps": {"uniform": [-180, 180], "apply": "rotate_z_deg"},
        "uncertainty.per_agent_mass": {"uniform": [-0.3, 0.3], "per_agent": True},
        "initial.positions_m": {"uniform": [[-0.5, -0.5, 0], [0.5, 0.5, 0]],
                                "per_agent": True, "apply": "add"},
        "safety.tilt_limit_deg": {"choice": [90.0, 90.0, 90.0, 2.0]},
    },
    "keep": [{"worst": 1, "by": "rmse_after_transient_m"}, {"runs": [3]}],
}
ENV = {**os.environ, "MPLBACKEND": "Agg"}
DASK = str(Path(sys.executable).with_name("dask"))
"""The ``dask`` command of this environment (it need not be on PATH)."""


@pytest.fixture(scope="module")
def spec_file(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("spec") / "cluster-test.yaml"
    path.write_text(yaml.safe_dump(SPEC))
    return path


@pytest.fixture(scope="module")
def reference(spec_file, tmp_path_factory) -> tuple[pd.DataFrame, Path]:
    """The sweep on a LocalCluster of 2 workers, uninterrupted."""
    out = tmp_path_factory.mktemp("ref") / "sweep"
    return qs.sweep(spec_file, out, workers=2), out


def cli(*args: str, **kwargs) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "quadswarm.cli", "sweep", *args],
                          capture_output=True, text=True, env=ENV, timeout=600, **kwargs)




def test_local_cluster_table_has_every_run_once(reference):
    table, _ = reference
    assert list(table["run"]) == list(range(80))
    assert (table.groupby("controller").size() == 40).all()
    diverged = table[table["status"] == "diverged"]
    assert len(diverged) and (table["status"] == "ok").sum()  # the sweep went on
    assert (diverged["safety.tilt_limit_deg"] == 2.0).all()
    assert diverged["diverged_at_s"].between(0, 2.0).all()
    assert diverged["diverged_agent"].isin([1, 2, 3]).all()
    ok = table[table["status"] == "ok"]
    assert np.isfinite(ok["rmse_after_transient_m"]).all() and ok["message"].str.len().min()
    # paired draws: both controllers flew the same 40 (cell, sample) draws
    a, d = (table[table["controller"] == c].reset_index(drop=True)
            for c in ("abrinftsmc", "drfc"))
    pd.testing.assert_series_equal(a["seed"], d["seed"])
    assert table["seed"].between(0, 2**63 - 1).all()


def test_outputs_are_written(reference, spec_file):
    table, out = reference
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["spec_hash"] == load_spec(spec_file).spec_hash()
    assert manifest["n_runs"] == 80 and manifest["sessions"][0]["workers"] == 2
    assert sorted(p.name for p in (out / "runs").iterdir()) == [
        f"chunk-{k:06d}.parquet" for k in range(10)]
    summary = pd.read_csv(out / "summary.csv")
    assert {"divergence_rate", "divergence_ci95_low", "divergence_ci95_high",
            "rmse_after_transient_m.median", "rmse_after_transient_m.p95",
            "settling_time_s.worst"} <= set(summary.columns)
    assert len(summary) == 2 * (4 + 1)  # per controller: 4 cells and the pooled row
    assert "Wilson" in (out / "summary.md").read_text()
    for name in ("ecdf_settling", "ecdf_rmse", "heatmap_success", "heatmap_rmse",
                 "worst_abrinftsmc_formation_errors", "worst_drfc_formation_errors"):
        assert (out / "figures" / f"{name}.png").stat().st_size > 5000
    page = (out / "sweep.html").read_text()
    assert page.count("data:image/png;base64,") == 6
    assert "src=\"http" not in page and "<link" not in page  # self-contained


def test_kept_runs_store_their_time_series_and_reproduce_their_rows(reference):
    table, out = reference
    kept = sorted(int(p.name.removeprefix("run-")) for p in (out / "kept").iterdir())
    completed = table[table["status"] == "ok"]
    worst = [int(completed.loc[completed[completed["controller"] == c]
                               ["rmse_after_transient_m"].idxmax(), "run"])
             for c in ("abrinftsmc", "drfc")]
    assert kept == sorted({*worst, 3})
    ds = xr.open_dataset(out / "kept" / f"run-{worst[0]:06d}" / "timeseries.nc")
    row = table.set_index("run").loc[worst[0]]
    assert ds.attrs["seed"] == row["seed"]  # an int64 attribute
    metrics = qs.compute_metrics(ds, transient_s=1.0)
    rmse = [float(np.linalg.norm(list(metrics["rmse_after_transient_m"][a].values())))
            for a in ("1", "2", "3")]
    assert max(rmse) == row["rmse_after_transient_m"]
    ds.close()


def test_external_scheduler_and_workers_give_the_identical_table(reference, spec_file,
                                                                 tmp_path):
    scheduler_file = tmp_path / "scheduler.json"
    procs = [subprocess.Popen([DASK, "scheduler", "--scheduler-file", str(scheduler_file),
                               "--port", "0", "--no-dashboard", "--host", "127.0.0.1"],
                              env=ENV, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                              start_new_session=True)]
    try:
        deadline = time.monotonic() + 60
        while not scheduler_file.exists() and time.monotonic() < deadline:
            time.sleep(0.2)
        address = json.loads(scheduler_file.read_text())["address"]
        procs.append(subprocess.Popen(
            [DASK, "worker", address, "--nworkers", "2", "--nthreads", "1",
             "--no-dashboard", "--host", "127.0.0.1"],
            env=ENV, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
            start_new_session=True))
        r = cli(str(spec_file), "--out", str(tmp_path / "ext"), "--scheduler", address)
        assert r.returncode == 0, r.stderr
    finally:
        for p in reversed(procs):
            os.killpg(p.pid, signal.SIGTERM)
            p.wait(timeout=60)
    external = read_table(tmp_path / "ext")
    pd.testing.assert_frame_equal(external, reference[0])
    manifest = json.loads((tmp_path / "ext" / "manifest.json").read_text())
    assert manifest["sessions"][0]["scheduler"] == address


def test_one_worker_and_other_chunk_sizes_give_the_identical_table(reference, spec_file):
    one = qs.sweep(load_spec(spec_file, chunk_size=7), workers=1)
    pd.testing.assert_frame_equal(one, reference[0])


def test_sigkill_mid_sweep_then_resume_gives_exactly_the_uninterrupted_table(
        reference, spec_file, tmp_path):
    out = tmp_path / "killed"
    args = [str(spec_file), "--out", str(out), "--workers", "2", "--chunk-size", "2"]
    proc = subprocess.Popen([sys.executable, "-m", "quadswarm.cli", "sweep", *args], env=ENV,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline and proc.poll() is None:
        if len(list((out / "runs").glob("chunk-*.parquet"))) >= 2:
            break
        time.sleep(0.02)
    os.killpg(proc.pid, signal.SIGKILL)  # the whole group: the CLI and its Dask workers
    proc.wait(timeout=60)
    study = load_spec(spec_file, chunk_size=2)
    done = Store(out).done()
    assert 2 <= len(done) < study.n_chunks, "the kill came too late to test resuming"
    before = {k: Store(out).chunk_path(k).stat().st_mtime_ns for k in done}
    r = cli(*args, "--resume")
    assert r.returncode == 0, r.stderr
    resumed = read_table(out)
    assert resumed["run"].is_unique and set(resumed["run"]) == set(range(80))
    pd.testing.assert_frame_equal(resumed, reference[0])
    # the finished chunks were kept, not computed again
    assert all(Store(out).chunk_path(k).stat().st_mtime_ns == t for k, t in before.items())
    sessions = json.loads((out / "manifest.json").read_text())["sessions"]
    assert [s["chunks"] for s in sessions] == [study.n_chunks - len(done)]


def test_sigterm_stops_the_sweep_keeping_every_finished_chunk(spec_file, tmp_path):
    out = tmp_path / "terminated"
    proc = subprocess.Popen(
        [sys.executable, "-m", "quadswarm.cli", "sweep", str(spec_file), "--out", str(out),
         "--workers", "2", "--chunk-size", "2"], env=ENV, stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE, text=True, start_new_session=True)
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline and proc.poll() is None:
        if list((out / "runs").glob("chunk-*.parquet")):
            break
        time.sleep(0.02)
    proc.send_signal(signal.SIGTERM)  # the command only, as a job scheduler would
    _, stderr = proc.communicate(timeout=120)
    assert proc.returncode == 128 + signal.SIGTERM, stderr
    study = load_spec(spec_file, chunk_size=2)
    done = Store(out).done()
    assert 1 <= len(done) < study.n_chunks
    last = stderr.strip().splitlines()[-1]
    assert last.startswith("quadswarm: interrupted: ") and "Traceback" not in stderr
    assert f"{len(done)} of {study.n_chunks} chunks are saved" in last
    assert not list((out / "runs").glob(".*"))  # no temporary file left behind
    rows = read_table(out)
    assert len(rows) == 2 * len(done) and rows["run"].is_unique
    sessions = json.loads((out / "manifest.json").read_text())["sessions"]
    assert [(s["chunks"], s["ended"]) for s in sessions] == [(len(done), "interrupted")]
    assert not _group_alive(proc.pid, wait_s=30), "worker processes outlived the command"


def _group_alive(pgid: int, wait_s: float) -> bool:
    """Whether processes of group ``pgid`` are still there after ``wait_s`` (then: killed)."""
    deadline = time.monotonic() + wait_s
    while time.monotonic() < deadline:
        try:
            os.killpg(pgid, 0)
        except ProcessLookupError:
            return False
        time.sleep(0.2)
    os.killpg(pgid, signal.SIGKILL)
    return True


def test_resume_refuses_a_changed_spec_and_a_plain_rerun_refuses_to_overwrite(
        reference, spec_file, tmp_path):
    _, out = reference
    with pytest.raises(SweepError, match="holds a sweep already"):
        qs.sweep(spec_file, out)
    changed = tmp_path / "changed.yaml"
    changed.write_text(yaml.safe_dump({**SPEC, "seed": 12}))
    with pytest.raises(SweepError, match="the spec changed since this sweep was started"):
        qs.sweep(changed, out, resume=True)
    with pytest.raises(SweepError, match="the spec changed"):
        qs.sweep(spec_file, out, resume=True, runs=11)


def _copy(reference, tmp_path) -> Path:
    import shutil

    out = tmp_path / "copy"
    shutil.copytree(reference[1], out)
    return out


def test_a_chunk_with_a_damaged_page_is_computed_again(reference, spec_file, tmp_path):
    import pyarrow.parquet as pq

    out = _copy(reference, tmp_path)
    path = Store(out).chunk_path(3)
    column = pq.read_metadata(path).row_group(0).column(
        pq.read_schema(path).names.index("rmse_after_transient_m"))
    data = bytearray(path.read_bytes())
    start = column.dictionary_page_offset or column.data_page_offset
    data[start + column.total_compressed_size - 1] ^= 0x01  # the last page's last byte
    path.write_bytes(bytes(data))  # the footer is intact: only the page's checksum tells
    assert 3 not in Store(out).done()
    pd.testing.assert_frame_equal(qs.sweep(spec_file, out, resume=True, workers=1),
                                  reference[0])


def test_resume_refuses_another_version_and_a_damaged_manifest(reference, spec_file, tmp_path):
    out = _copy(reference, tmp_path)
    manifest = json.loads((out / "manifest.json").read_text())
    for changed, msg in (({**manifest, "quadswarm_version": "0.0.1"}, "started with quadswarm "
                          "0.0.1"), ([manifest], "not a quadswarm-sweep/1 manifest"),
                         ({k: v for k, v in manifest.items() if k != "chunk_size"},
                          r"damaged manifest \(chunk_size"),
                         ({**manifest, "n_runs": 6}, "the spec changed")):
        (out / "manifest.json").write_text(json.dumps(changed))
        with pytest.raises(SweepError, match=msg):
            qs.sweep(spec_file, out, resume=True)


def test_resume_where_there_is_no_sweep_starts_nothing(spec_file, tmp_path):
    for out in (tmp_path / "typo", tmp_path / "empty"):
        if out.name == "empty":
            out.mkdir()
        with pytest.raises(SweepError, match="nothing to resume"):
            qs.sweep(spec_file, out, resume=True)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["empty"]
    assert not any((tmp_path / "empty").iterdir())


def test_a_chunk_with_the_rows_of_other_runs_is_not_saved(reference, tmp_path):
    out = _copy(reference, tmp_path)
    rows = read_table(out).iloc[0:8].to_dict("records")  # chunk 0's rows
    with pytest.raises(SweepError, match="rows of other runs"):
        Store(out).write_chunk(1, rows, {})


def test_a_sweep_that_cannot_start_leaves_no_output(spec_file, tmp_path):
    out = tmp_path / "never"
    with pytest.raises(SweepError, match="scheduler"):
        qs.sweep(spec_file, out, scheduler="garbage")
    assert not out.exists()
