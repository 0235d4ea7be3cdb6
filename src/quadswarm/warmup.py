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
controller that is not one of the package's own (from a user's file or registered from
Python: compiled by its flight, which reports a compile error), without a shared cache (a
private one, :func:`quadswarm._jit.cache_dir`) and without compilation
(``NUMBA_DISABLE_JIT=1``). A worker that fails for any reason, or cannot be started, leaves its
loops to the flights, which compile them as they would have without it; workers end with this
process (an interrupt ends them at once; a worker whose parent is gone exits by itself).
"""

from __future__ import annotations

import logging
import os
import pickle
import signal
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Iterable

import numba

from . import _jit
from .config import Scenario, build_setup
from .controllers import BUILTIN_TAGS
from .simulator import available_cores, compile_loop, loop_is_cached, loop_signature

__all__ = ["compile_loops"]

log = logging.getLogger("quadswarm")


def compile_loops(flights: Iterable[tuple[Scenario, str]], jobs: int | None = None) -> list[str]:
    """Compile the loops that these flights need and the cache lacks, in up to ``jobs``
    processes at once (this one and workers; default and at most: one per core this process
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
        The controllers whose loops were handed out so (one per loop, in the order of
        ``flights``); empty where nothing ran in workers. A loop whose worker failed is
        compiled by its flight.
    """
    cores = available_cores()
    jobs = cores if jobs is None else min(jobs, cores)
    if jobs < 2 or not _shared_cache():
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


def _shared_cache() -> bool:
    """Whether loops compiled in other processes can reach this one: compiled code, in the
    cache the environment asks for (not a private fallback)."""
    return not numba.config.DISABLE_JIT and _jit.cache_dir() == _jit.configured_cache_dir()


def _missing(flights: Iterable[tuple[Scenario, str]]) -> list[tuple[Scenario, str]]:
    """One flight per loop that is neither compiled here nor cached, of the package's own
    controllers (a worker knows no other)."""
    seen, missing = set(), []
    for sc, name in flights:
        try:
            setup = build_setup(sc, name)
        except Exception:  # noqa: BLE001 - a bad flight is reported when it is flown
            continue
        if BUILTIN_TAGS.get(name) != setup.controller.tag:  # a worker knows only these
            continue
        sig = loop_signature(setup)
        if sig not in seen:
            seen.add(sig)
            if not loop_is_cached(setup):
                missing.append((sc, name))
    return missing


_BOOT = ("import signal; signal.signal(signal.SIGINT, signal.SIG_IGN); "
         "import pickle, sys; sys.path[:] = pickle.load(sys.stdin.buffer); "
         "from quadswarm.warmup import _worker; _worker()")
"""A worker's command: Ctrl-C ignored from the start (the parent handles it and ends the
worker; a worker still importing printed a traceback), the parent's import path (so that it
imports this very package: the cache is keyed by the sources), then the share."""


def _compile_at_once(shares: list[list[tuple[Scenario, str]]]) -> None:
    """Compile the first share of flights in this process and each other share in a worker
    process of its own, side by side; return when all are done. An interrupt (or any error)
    here ends the workers at once and is raised on.

    This process takes a share (rather than waiting) so that its loops are at hand even where
    the workers' cannot reach it (a cache that turned out full: each process then keeps its
    code in memory). A worker is a fresh interpreter (``-P``: not the current folder first)
    that takes this process's import path and its share as pickles on stdin; unlike
    multiprocessing's spawn it does not import the caller's main module again, so a script
    without an ``if __name__ == "__main__"`` guard is safe. Workers run in a process group of
    their own, so Ctrl-C at the terminal reaches this process only.
    """
    own, workers = list(shares[0]), []
    try:
        for share in shares[1:]:
            worker = _start_worker(share)
            if worker is None:
                own += share
            else:
                workers.append(worker)
        _compile_share(own)
        for p, _ in workers:
            p.wait()
    finally:
        for p, _ in workers:  # all killed first, then waited for
            if p.poll() is None:
                p.kill()
        for p, err in workers:
            p.wait()
            if p.returncode:
                err.seek(0)
                tail = err.read()[-2000:].decode(errors="replace").strip()
                log.debug("quadswarm: a compile worker ended with status %s; its loops "
                          "compile in their flights. %s", p.returncode, tail)
            err.close()


def _start_worker(share: list[tuple[Scenario, str]]):
    """(process, its stderr file) working on ``share``; None where it cannot be started."""
    err = tempfile.TemporaryFile()
    group = {"process_group": 0} if os.name == "posix" else {}
    try:
        p = subprocess.Popen([sys.executable, "-P", *_interpreter_flags(), "-c", _BOOT],
                             stdin=subprocess.PIPE, stdout=subprocess.DEVNULL, stderr=err,
                             **group)
    except (OSError, ValueError):
        err.close()
        return None
    try:
        p.stdin.write(pickle.dumps(sys.path))
        p.stdin.write(pickle.dumps((os.getpid(), _package_file(), share)))
    except OSError:  # the worker died at once: its exit status says so
        pass
    finally:
        try:
            p.stdin.close()
        except OSError:
            pass
    return p, err


def _interpreter_flags() -> list[str]:
    """This interpreter's flags (``-O``, ``-E``, ...), for a worker to run as it does (the
    helper multiprocessing uses; none where it is missing)."""
    return getattr(subprocess, "_args_from_interpreter_flags", list)()


def _package_file() -> str:
    """The file of the package imported here (a worker checks it imported the same one)."""
    import quadswarm

    return os.path.abspath(quadswarm.__file__)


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
    cache; exit status 1 if any failed, 2 if it imported another quadswarm than its parent.
    It exits when its parent is gone (checked every second)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent handles Ctrl-C and ends us
    parent, expected, share = pickle.load(sys.stdin.buffer)
    if _package_file() != expected:
        raise SystemExit(2)
    threading.Thread(target=_exit_with, args=(parent,), daemon=True).start()
    if not _compile_share(share):
        raise SystemExit(1)


def _exit_with(parent: int) -> None:
    while os.getppid() == parent:
        time.sleep(1.0)
    os._exit(3)
