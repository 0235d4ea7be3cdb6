"""Ctrl-C and SIGTERM stop a long run promptly and keep what it computed.

These need the compiled loop to return to Python every ~0.1 s of wall time and ``simulate()``
to return an ``interrupted`` result on KeyboardInterrupt (issue 11 item 5, in the simulator).
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import pytest
import xarray as xr

LONG = "name: long\nduration_s: 20000\nrecord_period_s: 1.0\n"  # about a minute of loop


def _cli(*args, cwd):
    env = {**os.environ, "MPLBACKEND": "Agg"}
    return subprocess.Popen([sys.executable, "-m", "quadswarm", *args], cwd=cwd, env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


@pytest.mark.parametrize("signum,status", [(signal.SIGINT, 130), (signal.SIGTERM, 143)],
                         ids=["SIGINT", "SIGTERM"])
def test_signal_two_seconds_into_a_long_run(tmp_path, signum, status):
    (tmp_path / "long.yaml").write_text(LONG)
    warm = _cli("run", "paper-s1", "--duration", "0.01", "--no-plots", "--out", "warm",
                cwd=tmp_path)  # compiled core in the cache: the next run starts at once
    assert warm.wait(timeout=600) == 0, warm.stderr.read()
    p = _cli("run", "long.yaml", "--no-plots", "--out", "out", cwd=tmp_path)
    deadline = time.monotonic() + 120
    while not any(x.name.startswith(".out.") for x in tmp_path.iterdir()):  # run started
        assert p.poll() is None and time.monotonic() < deadline, p.stderr.read()
        time.sleep(0.05)
    time.sleep(2.0)
    t0 = time.monotonic()
    p.send_signal(signum)
    try:
        _, err = p.communicate(timeout=30)
    finally:
        p.kill()
    elapsed = time.monotonic() - t0
    assert p.returncode == status, err
    # the loop returns every ~0.1 s; the rest is writing the results and leaving the process
    # (1-2 s on a loaded 2-core machine); a loop that did not return would run ~a minute
    assert elapsed < 5.0, f"took {elapsed:.2f} s to stop"
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("quadswarm: interrupted: long / "), err
    out = tmp_path / "out"
    assert (out / "INCOMPLETE").is_file()
    assert json.loads((out / "metrics.json").read_text())["status"] == "interrupted"
    with xr.open_dataset(out / "timeseries.nc") as ds:
        assert ds.attrs["status"] == "interrupted"
        assert 1.0 <= float(ds.time[-1]) < 20000.0
    assert not [x for x in tmp_path.iterdir() if x.name.startswith(".")]


@pytest.mark.parametrize("signum,status", [(signal.SIGINT, 130), (signal.SIGTERM, 143)],
                         ids=["SIGINT", "SIGTERM"])
def test_a_signal_while_the_package_imports_is_one_line(tmp_path, signum, status):
    """The console script's first lines (quadswarm_entry) handle the signals before the seconds
    of importing numpy, scipy, xarray and numba: no traceback of the import."""
    p = subprocess.Popen([sys.executable, "-c", "import quadswarm_entry; quadswarm_entry.main()",
                          "run", "paper-s1", "--out", "out"], cwd=tmp_path,
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    time.sleep(0.3)  # importing takes seconds
    p.send_signal(signum)
    _, err = p.communicate(timeout=60)
    assert p.returncode == status
    assert err.strip().splitlines() == [
        f"quadswarm: interrupted: {signal.Signals(signum).name} while starting"]
    assert not list(tmp_path.iterdir())


def test_a_signal_after_the_command_is_done_leaves_its_status(tmp_path):
    p = subprocess.Popen([sys.executable, "-m", "quadswarm", "scenarios"], cwd=tmp_path,
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    p.stdout.readline()  # the command is done once it prints (its list at once)
    time.sleep(0.2)
    p.send_signal(signal.SIGINT)
    p.communicate(timeout=60)
    assert p.returncode == 0
