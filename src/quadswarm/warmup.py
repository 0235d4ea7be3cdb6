"""Compiling the simulation loops of several controllers at once, in worker processes.

numba compiles one function at a time in a process, and the first compile of a controller's
loop takes 30-60 s on a two-core machine (``docs/performance.md``). A study that flies several
controllers in a fresh environment (``quadswarm compare``, ``quadswarm reproduce``) would wait
for them one after the other. :func:`compile_loops` compiles the loops that the compile cache
lacks side by side, in this process and worker processes, at most one per core, into the
cache that this process uses (:mod:`quadswarm._jit`: processes that share the cache never
invalidate each other's entries, and add them to one index under a lock). The flights then
load the loops from there.

It changes only when the compiling happens, never what is computed: a loop is the same
machine code whichever process compiles it. Nothing runs in workers where it would not pay or
could not work: with one core or ``jobs=1``, when fewer than two loops are missing, for a
controller from a user's file (compiled by the flight itself, so that a compile error is
reported there), without a shared cache (a private one, :func:`quadswarm._jit.cache_dir`) and
without compilation (``NUMBA_DISABLE_JIT=1``). A worker that fails for any reason leaves its
loop to the flight, which compiles it as it would have without the workers.
"""

from __future__ import annotations

import contextlib
import logging
import os
import pickle
import signal
import subprocess
import sys
from collections.abc import Iterable
from pathlib import Path

import numba

from . import _jit
from .config import Scenario, build_setup
from .simulator import available_cores, compile_loop, loop_is_cached, loop_signature

__all__ = ["compile_loops"]

log = logging.getLogger("quadswarm")


def compile_loops(flights: Iterable[tuple[Scenario, str]], jobs: int | None = None) -> list[str]:
    """Compile the loops that these flights need and the cache lacks, in up to ``jobs``
    processes at once (this one and ``jobs`` − 1 workers; default: one per core this process
    may use).

    Parameters
    ----------
    flights : iterable of (Scenario, str)
        The scenarios and controller names that will be flown (duplicates and flights that
        share a loop count once; an invalid flight is skipped: it reports itself when flown).
    jobs : int, optional
        At most this many processes; ``1``: no worker.

    Returns
    -------
    list of str
        The controllers whose loops were compiled so (one per loop, in the order of
        ``flights``); empty where nothing ran in workers.
    """
    jobs = available_cores() if jobs is None else jobs
    if jobs < 2 or numba.config.DISABLE_JIT or _jit.cache_dir() != _jit.configured_cache_dir():
        return []
    missing = _missing(flights)
    if len(missing) < 2:
        return []
    n = min(jobs, len(missing))
    names = [name for _, name in missing]
    log.info("quadswarm: compiling %d simulation loops (controllers %s) in %d processes at "
             "once (once: the machine code is cached in %s)", len(missing),
             ", ".join(map(repr, dict.fromkeys(names))), n, _jit.cache_dir())
    _compile_at_once([missing[w::n] for w in range(n)])
    return names


def _missing(flights: Iterable[tuple[Scenario, str]]) -> list[tuple[Scenario, str]]:
    """One flight per loop that is neither compiled here nor cached, of the package's own
    controllers."""
    seen, missing = set(), []
    for sc, name in flights:
        try:
            setup = build_setup(sc, name)
        except Exception:  # noqa: BLE001 - a bad flight is reported when it is flown
            continue
        if setup.controller.source:  # a user's file: its compile errors belong to its flight
            continue
        sig = loop_signature(setup)
        if sig not in seen:
            seen.add(sig)
            if not loop_is_cached(setup):
                missing.append((sc, name))
    return missing


def _compile_at_once(shares: list[list[tuple[Scenario, str]]]) -> None:
    """Compile the first share of flights in this process and each other share in a worker
    process of its own, side by side; return when all are done. An interrupt (or any error)
    here ends the workers at once and is raised on.

    This process takes a share (rather than waiting) so that its loops are at hand even where
    the workers' cannot reach it (a cache that turned out full: each process then keeps its
    code in memory). A worker is a fresh interpreter that imports this very package (its
    folder first on ``PYTHONPATH``: the cache is keyed by the sources) and reads its share as
    a pickle on stdin; unlike multiprocessing's spawn it does not import the caller's main
    module again, so a script without an ``if __name__ == "__main__"`` guard is safe.
    """
    root = str(Path(__file__).resolve().parent.parent)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(
        [root, *filter(None, os.environ.get("PYTHONPATH", "").split(os.pathsep))])}
    command = [sys.executable, "-c", "from quadswarm.warmup import _worker; _worker()"]
    workers: list[subprocess.Popen] = []
    try:
        for share in shares[1:]:
            p = subprocess.Popen(command, stdin=subprocess.PIPE, stdout=subprocess.DEVNULL,
                                 stderr=subprocess.DEVNULL, env=env)
            workers.append(p)
            with contextlib.suppress(OSError):  # a worker that died at once: its exit status
                p.stdin.write(pickle.dumps(share))
                p.stdin.close()
        _compile_share(shares[0])
        for p in workers:
            p.wait()
    finally:
        for p in workers:
            if p.poll() is None:
                p.kill()
                p.wait()
    failed = [p.returncode for p in workers if p.returncode != 0]
    if failed:
        log.debug("quadswarm: %d compile workers ended with an error (%s); their loops compile "
                  "in this process", len(failed), failed)


def _compile_share(share: list[tuple[Scenario, str]]) -> bool:
    """Compile each flight's loop of ``share``; False if any failed (its flight compiles it
    again and says why)."""
    ok = True
    for sc, name in share:
        try:
            compile_loop(build_setup(sc, name), notice=False)  # compile_loops announced it
        except Exception:  # noqa: BLE001 - reported by the flight
            ok = False
    return ok


def _worker() -> None:
    """A worker process: compile the loops of the pickled share on stdin into the shared
    cache; exit status 1 if any failed."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C reaches the parent, which ends us
    if not _compile_share(pickle.loads(sys.stdin.buffer.read())):
        raise SystemExit(1)
