"""quadswarm.warmup: the loops a study needs, compiled in worker processes at once.

What is checked: which loops go to the workers (one per loop the cache lacks, the package's
own controllers only), that the flights then load what the workers compiled instead of
compiling it again, that an interrupt ends the workers at once, and that a worker whose parent
is gone exits.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from dataclasses import replace

import pytest

from quadswarm import controllers, warmup
from quadswarm.config import load_scenario

from .helpers import open_loop


@pytest.fixture
def shares(monkeypatch):
    """The shares handed out (this process's first; nothing compiled), on two cores with a
    shared cache, every loop counted missing."""
    handed: list = []
    monkeypatch.setattr(warmup, "available_cores", lambda: 2)
    monkeypatch.setattr(warmup, "_shared_cache", lambda: True)
    monkeypatch.setattr(warmup, "loop_is_cached", lambda setup: False)
    monkeypatch.setattr(warmup, "_compile_at_once", handed.extend)
    return handed


def test_each_missing_loop_goes_to_one_process_in_turn(shares):
    s1, s2 = load_scenario("paper-s1"), load_scenario("paper-s2")
    flights = [(s1, "abrinftsmc"), (s1, "abrinftsmc-literal"),  # one step: one loop
               (s2, "abrinftsmc"),  # another scenario of the same shapes: the same loop
               (s1, "pcfsmc"), (s1, "no-such-controller"), (s1, "drfc")]
    names = warmup.compile_loops(flights, jobs=8)  # at most one process per core
    assert names == ["abrinftsmc", "pcfsmc", "drfc"]
    assert [[name for _, name in share] for share in shares] == [["abrinftsmc", "drfc"],
                                                                 ["pcfsmc"]]


def test_nothing_goes_to_workers_where_it_cannot_pay(shares, monkeypatch):
    s1 = load_scenario("paper-s1")
    two = [(s1, "abrinftsmc"), (s1, "pcfsmc")]
    assert warmup.compile_loops(two, jobs=1) == []
    assert warmup.compile_loops([(s1, "abrinftsmc"), (s1, "abrinftsmc-literal")], jobs=2) == []
    # a controller registered from Python under another name: a worker would not know it
    copy = controllers.register(replace(controllers.REGISTRY["pcfsmc"], name="pcfsmc-copy"))
    try:
        assert warmup.compile_loops([(s1, "abrinftsmc"), (s1, copy.name)], jobs=2) == []
    finally:
        del controllers.REGISTRY[copy.name]
    assert shares == []
    monkeypatch.setattr(warmup, "available_cores", lambda: 1)
    assert warmup.compile_loops(two) == [] and warmup.compile_loops(two, jobs=2) == []
    monkeypatch.setattr(warmup, "available_cores", lambda: 2)
    monkeypatch.setattr(warmup, "_shared_cache", lambda: False)  # e.g. a private cache
    assert warmup.compile_loops(two) == []
    assert shares == []
    monkeypatch.setattr(warmup, "_shared_cache", lambda: True)
    assert warmup.compile_loops(two) == ["abrinftsmc", "pcfsmc"]  # the control: it would


def test_the_flights_load_what_the_workers_compiled(tmp_path):
    """A fresh cache: two loops (one controller, the two state layouts) are missing, this process
    and a worker compile them, and the runs that follow compile nothing (the loop's compile
    notice): the worker's loop reached the cache."""
    probe = tmp_path / "free-fall.yaml"
    probe.write_text(open_loop(0.2, 0.001, record_period_s=0.1).to_yaml())
    script = """
import io, json, logging
import quadswarm as qs
from quadswarm import config, simulator, warmup
sc = qs.load_scenario(PROBE)
log = io.StringIO()
logging.getLogger("quadswarm").addHandler(logging.StreamHandler(log))
logging.getLogger("quadswarm").setLevel(logging.INFO)
flights = [(sc, "open-loop"), (sc.with_changes(state_layout="lanes"), "open-loop")]
cached = lambda: [simulator.loop_is_cached(config.build_setup(s, n)) for s, n in flights]
before = cached()
compiled = warmup.compile_loops(flights, jobs=2)
after, announced = cached(), log.getvalue()
log.truncate(0)
z = [float(qs.run(s, controller=n).dataset.position.values[-1, 0, 2]) for s, n in flights]
print(json.dumps({"before": before, "compiled": compiled, "after": after, "z": z,
                  "again": warmup.compile_loops(flights, jobs=2), "announced": announced,
                  "log": log.getvalue()}))
""".replace("PROBE", repr(str(probe)))
    env = {**os.environ, "QUADSWARM_CACHE_DIR": str(tmp_path / "cache"), "NUMBA_DISABLE_JIT": "0"}
    out = subprocess.run([sys.executable, "-c", script], env=env, capture_output=True, text=True,
                         timeout=900)
    assert out.returncode == 0, out.stderr
    r = json.loads(out.stdout.strip().splitlines()[-1])
    assert r["before"] == [False, False]
    assert r["compiled"] == ["open-loop", "open-loop"]
    assert r["announced"].startswith(
        "quadswarm: compiling 2 simulation loops (controllers 'open-loop') in 2 processes")
    assert "compiling the simulation loop for" not in r["announced"]  # one line says it all
    assert r["after"] == [True, True]
    assert "compiling the simulation loop for" not in r["log"], r["log"]
    assert r["again"] == []
    assert r["z"] == pytest.approx([10.0 - 0.5 * 9.81 * 0.2**2] * 2, abs=1e-9)  # free fall


@pytest.mark.skipif(not hasattr(signal, "SIGALRM"), reason="needs SIGALRM (POSIX)")
def test_an_interrupt_ends_the_workers_at_once(tmp_path, monkeypatch):
    monkeypatch.setenv("QUADSWARM_CACHE_DIR", str(tmp_path / "cache"))  # a long compile each
    started: list[subprocess.Popen] = []
    popen = subprocess.Popen

    def recorded(*args, **kwargs):
        started.append(popen(*args, **kwargs))
        return started[-1]

    def interrupt(signum, frame):
        raise KeyboardInterrupt

    monkeypatch.setattr(warmup.subprocess, "Popen", recorded)
    sc = load_scenario("paper-s1")
    previous = signal.signal(signal.SIGALRM, interrupt)
    signal.setitimer(signal.ITIMER_REAL, 3.0)
    t0 = time.monotonic()
    try:
        with pytest.raises(KeyboardInterrupt):
            warmup._compile_at_once([[], [(sc, "abrinftsmc")], [(sc, "pcfsmc")]])
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0.0)
        signal.signal(signal.SIGALRM, previous)
    assert time.monotonic() - t0 < 15.0
    assert [p.returncode for p in started] == [-signal.SIGKILL] * 2  # killed while compiling


@pytest.mark.skipif(sys.platform != "linux", reason="reads /proc")
def test_a_worker_whose_parent_is_gone_exits(tmp_path):
    """The parent killed (SIGKILL: no cleanup of its own) while its worker compiles: the
    worker exits within a few seconds instead of compiling on as an orphan."""
    script = """
import os, sys
from quadswarm import warmup
from quadswarm.config import load_scenario
w = warmup._start_worker([(load_scenario("paper-s1"), "pcfsmc")])
print(w[0].pid, flush=True)
os.kill(os.getpid(), 9)
"""
    env = {**os.environ, "QUADSWARM_CACHE_DIR": str(tmp_path / "cache")}
    out = subprocess.run([sys.executable, "-c", script], env=env, capture_output=True,
                         text=True, timeout=120)
    assert out.stdout.strip().isdigit(), out.stderr
    pid = int(out.stdout)
    deadline = time.monotonic() + 30.0
    while time.monotonic() < deadline and _alive(pid):
        time.sleep(0.2)
    assert not _alive(pid)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    with open(f"/proc/{pid}/stat") as f:  # a zombie (ended, not yet reaped) is gone
        return f.read().split(")")[-1].split()[0] != "Z"
