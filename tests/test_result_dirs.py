"""Result directories are whole or clearly not: staged_directory, atomic_path, --force."""

from __future__ import annotations

import gc
import json
import os
import signal
import subprocess
import sys
import textwrap
import time

import pytest
import xarray as xr

from quadswarm import api, cli
from quadswarm.errors import (
    InputError,
    Interrupted,
    StorageError,
    deferred_signals,
    install_signal_handlers,
)
from quadswarm.results import (
    INCOMPLETE,
    MARKER,
    atomic_path,
    is_incomplete,
    staged_directory,
    write_text,
)


@pytest.fixture
def handlers():
    """Install the command line's signal handlers; restore the previous ones afterwards."""
    old = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    hook = sys.unraisablehook
    install_signal_handlers()
    yield
    for s, h in old.items():
        signal.signal(s, h)
    sys.unraisablehook = hook


def _hidden(folder):
    """Hidden entries other than the result marker: temporaries left behind."""
    return sorted(p.name for p in folder.iterdir() if p.name.startswith(".") and p.name != MARKER)


def _old_run(folder):
    """A directory as an earlier command left it (with the marker of a quadswarm result)."""
    folder.mkdir()
    (folder / MARKER).write_text("written by quadswarm\n")
    (folder / "wind.png").write_text("figure of another scenario")
    (folder / "pcfsmc").mkdir()
    (folder / "pcfsmc" / "metrics.json").write_text("{}")


def test_success_replaces_the_directory_as_a_whole(tmp_path):
    out = tmp_path / "run"
    _old_run(out)
    with pytest.raises(InputError, match="--force"):
        with staged_directory(out):
            pass
    with staged_directory(out, force=True) as stage:
        assert stage.parent == out.parent and stage.name.startswith(".run.")
        write_text("new", stage / "metrics.json")
        assert (out / "wind.png").exists()  # the old directory stays until the end
    assert sorted(p.name for p in out.iterdir()) == [MARKER, "metrics.json"]
    assert _hidden(tmp_path) == []


def test_an_error_leaves_the_old_directory_untouched(tmp_path):
    out = tmp_path / "run"
    _old_run(out)
    with pytest.raises(RuntimeError):
        with staged_directory(out, force=True) as stage:
            write_text("half", stage / "metrics.json")
            raise RuntimeError("figure failed")
    assert sorted(p.name for p in out.iterdir()) == [MARKER, "pcfsmc", "wind.png"]
    assert _hidden(tmp_path) == []


def test_an_interrupt_keeps_what_was_written_marked_incomplete(tmp_path):
    out = tmp_path / "run"
    with pytest.raises(KeyboardInterrupt):
        with staged_directory(out) as stage:
            write_text("data", stage / "timeseries.nc")
            raise KeyboardInterrupt
    assert is_incomplete(out) and (out / "timeseries.nc").read_text() == "data"
    assert "interrupted" in (out / INCOMPLETE).read_text()
    # interrupted before writing anything: the old directory stays as it was
    with pytest.raises(KeyboardInterrupt):
        with staged_directory(out, force=True):
            raise KeyboardInterrupt
    assert sorted(p.name for p in out.iterdir()) == [MARKER, INCOMPLETE, "timeseries.nc"]
    assert _hidden(tmp_path) == []


def test_force_never_removes_a_directory_quadswarm_did_not_write(tmp_path):
    project = tmp_path / "project"
    project.mkdir()
    (project / "notes.txt").write_text("precious")
    with pytest.raises(InputError, match=f"not written by quadswarm .*{MARKER}"):
        with staged_directory(project, force=True) as stage:
            write_text("new", stage / "metrics.json")
    assert sorted(p.name for p in project.iterdir()) == ["notes.txt"]
    assert _hidden(tmp_path) == []


def test_a_directory_filled_meanwhile_is_kept_and_the_results_go_beside_it(tmp_path):
    (tmp_path / "b-2").mkdir()  # taken: the next free name is used
    for name, force in (("a", False), ("b", True)):  # something writes into --out meanwhile
        out = tmp_path / name
        with pytest.raises(InputError, match=r"filled while this command ran.* results are in "
                           rf".*{name}-{2 + force}$"):
            with staged_directory(out, force=force) as stage:
                write_text("new", stage / "metrics.json")
                out.mkdir()
                (out / "keep.txt").write_text("precious")
        assert sorted(p.name for p in out.iterdir()) == ["keep.txt"]
        kept = tmp_path / f"{name}-{2 + force}"
        assert sorted(p.name for p in kept.iterdir()) == [MARKER, "metrics.json"]
    assert _hidden(tmp_path) == []


def test_an_output_path_that_is_not_utf8_is_refused_before_any_work(tmp_path):
    out = tmp_path / "bad\udcff"  # the byte 0xff in a file name, as Python decodes it
    with pytest.raises(InputError, match="not valid UTF-8"):
        with staged_directory(out):
            raise AssertionError("the block must not run")
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("change,msg", [
    (lambda r: (None, "out"), "result must be a RunResult"),
    (lambda r: ("paper-s1", "out"), "result must be a RunResult"),
    (lambda r: (r, None), "out_dir must be a path"),
    (lambda r: (r.dataset.attrs.pop("scenario_yaml") and r, "out"), "lacks what a run writes"),
])
def test_write_run_checks_its_arguments_before_writing(tmp_path, monkeypatch, change, msg):
    monkeypatch.chdir(tmp_path)
    result = api.run("paper-s1", duration_s=0.05)
    with pytest.raises(InputError, match=msg):
        api.write_run(*change(result), plots=False)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("scenario", [None, {"name": "x"}, 3, ""])
def test_run_says_what_a_scenario_may_be(scenario):
    with pytest.raises(InputError, match="scenario must be a Scenario, a preset name or a YAML "
                       "path, got"):
        api.run(scenario)


def test_atomic_path_leaves_no_temporary(tmp_path):
    target = tmp_path / "a.txt"
    target.write_text("old")
    with pytest.raises(ValueError):
        with atomic_path(target) as tmp:
            tmp.write_text("half")
            raise ValueError
    assert target.read_text() == "old" and _hidden(tmp_path) == []


def test_a_file_on_the_path_is_one_storage_error(tmp_path):
    (tmp_path / "notes.txt").write_text("x")
    with pytest.raises(StorageError, match="cannot create .*notes.txt/run: a folder on its "
                       "path is a file") as info:
        with staged_directory(tmp_path / "notes.txt" / "run"):
            pass
    assert isinstance(info.value, OSError) and info.value.exit_status == 74


def test_a_full_disk_names_the_final_path(tmp_path, monkeypatch):
    import errno

    out = tmp_path / "run"

    def full(*_a, **_k):
        raise OSError(errno.ENOSPC, "No space left on device")

    with pytest.raises(StorageError) as info:
        with staged_directory(out) as stage:
            with atomic_path(stage / "timeseries.nc") as tmp:
                monkeypatch.setattr(os, "replace", full)
                tmp.write_text("x")
    monkeypatch.undo()
    assert str(info.value) == (f"cannot write {out}/timeseries.nc: the disk is full: free "
                               "space or write elsewhere")
    assert not out.exists() and _hidden(tmp_path) == []


def test_signals_are_held_back_while_temporaries_move(handlers):
    with pytest.raises(Interrupted) as info:
        with deferred_signals():
            os.kill(os.getpid(), signal.SIGTERM)
            time.sleep(0.05)
            reached = True  # the signal did not cut the block short
    assert reached and info.value.exit_status == 143


def test_a_signal_during_a_garbage_collection_callback_is_not_lost(handlers, capsys):
    # Python drops an exception raised in a gc callback (it prints "Exception ignored in"):
    # a SIGTERM handled there once let a Dask sweep run to its end. It must come again.
    calls = []

    def callback(phase, info):
        if phase == "start" and not calls:
            calls.append(phase)
            os.kill(os.getpid(), signal.SIGTERM)  # handled here, inside the callback
            time.sleep(0.01)

    gc.callbacks.append(callback)
    try:
        with pytest.raises(Interrupted) as info:
            gc.collect()
            deadline = time.monotonic() + 5.0
            while time.monotonic() < deadline:  # the redelivered signal arrives in here
                time.sleep(0.01)
    finally:
        gc.callbacks.remove(callback)
    assert calls and info.value.exit_status == 143
    assert "Exception ignored" not in capsys.readouterr().err  # and nothing was printed


def test_other_unraisable_exceptions_still_reach_the_previous_hook(handlers):
    seen = []
    sys.unraisablehook = seen.append
    install_signal_handlers()  # over a hook of the user's: kept as the one to pass on to

    class Broken:
        def __del__(self):
            raise ValueError("from a finalizer")

    Broken()
    gc.collect()
    assert [type(u.exc_value) for u in seen] == [ValueError]
    # once interrupted, a finalizer of what the interrupt cut short fails: noise, dropped
    from quadswarm import errors

    errors._received.append(signal.SIGINT)
    Broken()
    gc.collect()
    assert [type(u.exc_value) for u in seen] == [ValueError]


def test_sigterm_while_writing_leaves_no_temporary(tmp_path):
    script = textwrap.dedent(f"""
        import time
        from pathlib import Path
        from quadswarm.errors import install_signal_handlers
        from quadswarm.results import atomic_path, staged_directory, write_text
        install_signal_handlers()
        with staged_directory(Path({str(tmp_path / 'run')!r})) as stage:
            write_text("data", stage / "metrics.json")
            with atomic_path(stage / "timeseries.nc") as tmp:
                tmp.write_text("half")
                print("writing", flush=True)
                time.sleep(60)
    """)
    p = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True)
    assert p.stdout.readline().strip() == "writing"
    p.send_signal(signal.SIGTERM)
    p.wait(timeout=30)
    out = tmp_path / "run"
    assert sorted(x.name for x in out.iterdir()) == [MARKER, INCOMPLETE, "metrics.json"]
    assert _hidden(tmp_path) == [] and _hidden(out) == []


def test_write_run_refuses_an_occupied_directory_and_replaces_it_with_force(tmp_path):
    result = api.run("paper-s1", duration_s=0.5)
    out = tmp_path / "run"
    _old_run(out)
    with pytest.raises(InputError, match="already exists and is not empty"):
        api.write_run(result, out, plots=False)
    files = api.write_run(result, out, plots=False, force=True)
    assert sorted(p.name for p in out.iterdir()) == [MARKER, "metrics.json", "scenario.yaml",
                                                     "timeseries.nc"]
    assert sorted(files) == sorted(p for p in out.iterdir() if p.name != MARKER)


# --- the command line and the interrupted-run contract ---------------------------------------


def _main(argv, monkeypatch, tmp_path):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("MPLBACKEND", "Agg")
    old = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        return cli.main(argv)
    finally:
        for s, h in old.items():
            signal.signal(s, h)


def test_cli_force_leaves_no_stale_files(tmp_path, monkeypatch, capsys):
    _old_run(tmp_path / "out")
    status = _main(["run", "paper-s1", "--duration", "0.5", "--no-plots", "--out", "out",
                    "--force"], monkeypatch, tmp_path)
    assert status == 0, capsys.readouterr().err
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == [
        MARKER, "metrics.json", "scenario.yaml", "timeseries.nc"]
    assert _hidden(tmp_path) == []


def _interrupted_simulate(real):
    """A simulate() that behaves as the interruptible loop promises: history so far kept,
    status ``interrupted``."""
    def simulate(setup):
        sim = real(setup)
        sim.status = sim.dataset.attrs["status"] = "interrupted"
        sim.message = sim.dataset.attrs["message"] = "interrupted at t = 0.5 s"
        return sim
    return simulate


def test_cli_writes_an_interrupted_run_marked_incomplete(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(api, "simulate", _interrupted_simulate(api.simulate))
    status = _main(["run", "paper-s1", "--duration", "0.5", "--out", "out"], monkeypatch,
                   tmp_path)
    err = capsys.readouterr().err.strip().splitlines()
    assert status == 130 and len(err) == 1
    assert err[0].startswith("quadswarm: interrupted: paper-s1 / abrinftsmc: interrupted at")
    out = tmp_path / "out"
    assert is_incomplete(out) and not list(out.glob("*.png"))
    assert json.loads((out / "metrics.json").read_text())["status"] == "interrupted"
    with xr.open_dataset(out / "timeseries.nc") as ds:
        assert ds.attrs["status"] == "interrupted" and ds.sizes["time"] == 51


def test_cli_compare_stops_after_an_interrupted_run(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(api, "simulate", _interrupted_simulate(api.simulate))
    status = _main(["compare", "paper-s1", "--controllers", "abrinftsmc,pid", "--no-plots",
                    "--out", "out"], monkeypatch, tmp_path)
    err = capsys.readouterr().err
    assert status == 130, err
    out = tmp_path / "out"
    assert is_incomplete(out) and is_incomplete(out / "abrinftsmc")
    assert not (out / "pid").exists()  # the second run did not start


def test_cli_interrupt_before_anything_was_computed(tmp_path, monkeypatch, capsys):
    def interrupted(_setup):
        raise KeyboardInterrupt

    monkeypatch.setattr(api, "simulate", interrupted)
    _old_run(tmp_path / "out")
    status = _main(["run", "paper-s1", "--out", "out", "--force"], monkeypatch, tmp_path)
    err = capsys.readouterr().err.strip().splitlines()
    assert status == 130 and err == ["quadswarm: interrupted: interrupted; out: left as it was"]
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == [MARKER, "pcfsmc", "wind.png"]
    assert _hidden(tmp_path) == []


def test_the_largest_seed_is_stored_exactly(tmp_path):
    from quadswarm.config import MAX_SEED

    result = api.run("paper-s1", duration_s=0.05, seed=MAX_SEED)
    api.write_run(result, tmp_path / "run", plots=False)
    with xr.open_dataset(tmp_path / "run" / "timeseries.nc") as ds:
        assert int(ds.attrs["seed"]) == MAX_SEED and ds.attrs["seed"].dtype == "int64"
    assert json.loads((tmp_path / "run" / "metrics.json").read_text())["seed"] == MAX_SEED


def test_a_file_size_limit_is_named_as_such(tmp_path):
    import resource

    def limit() -> None:  # ulimit -f 200 (Python ignores SIGXFSZ: the write fails instead)
        resource.setrlimit(resource.RLIMIT_FSIZE, (200 * 1024, 200 * 1024))

    r = subprocess.run([sys.executable, "-m", "quadswarm", "run", "paper-s1", "--duration", "20",
                        "--no-plots", "--out", "out"], cwd=tmp_path, capture_output=True,
                       text=True, preexec_fn=limit, timeout=600,
                       env={**os.environ, "MPLBACKEND": "Agg"})
    assert r.returncode == 74, r.stderr
    assert r.stderr.strip().splitlines()[-1] == (
        "quadswarm: error: cannot write out/timeseries.nc: larger than this process may write "
        "(its file-size limit, ulimit -f)")
    assert list(tmp_path.iterdir()) == []
