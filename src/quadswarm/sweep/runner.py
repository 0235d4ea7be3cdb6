"""Running a study on Dask: chunks of runs out to the workers, finished chunks into the store.

By default a ``dask.distributed.LocalCluster`` is started on this machine: one worker process
per core (``workers`` to choose) with one task thread each. A task runs its batch on
``cores // (task threads of all workers on its host)`` threads of the compiled core (at least
one; :func:`quadswarm.simulator.simulate_batch`), so that worker processes and batch threads
together never oversubscribe a host's cores. With ``scheduler="tcp://host:port"`` the same
study goes to an existing cluster, with the same rule on each of its hosts.

Every task is one chunk: its runs are planned from (study, run index), grouped by structure and
simulated with one call of :func:`quadswarm.simulator.simulate_batch` per group; the rows come
back to this process, which writes the chunk file. Interrupting (Ctrl-C, SIGTERM) cancels the
outstanding chunks; every chunk already written stays, and ``resume`` computes the rest.
"""

from __future__ import annotations

import contextlib
import itertools
import logging
import signal
import threading
import time
from collections.abc import Iterator
from typing import Any
from urllib.parse import urlsplit

from ..errors import QuadswarmError, deferred_signals, on_signal
from ..simulator import available_cores
from .runs import compute_runs
from .spec import Study, SweepError
from .store import Store

__all__ = ["SweepFailed", "run_chunks"]


class SweepFailed(QuadswarmError):
    """Some chunks could not be computed (their runs raised, or killed their workers); every
    other chunk is saved (exit status 1)."""

    exit_status = 1


def chunk_task(study: Study, k: int, host_threads: dict[str, int]) -> tuple[list, dict]:
    """One chunk on a worker: (rows, info with wall time, worker address and threads)."""
    address, threads = _share(host_threads)
    rows, _, wall = compute_runs(study, study.chunk(k), threads=threads)
    return rows, {"wall_s": wall, "worker": address, "threads": threads, "runs": len(rows)}


def _share(host_threads: dict[str, int]) -> tuple[str, int | None]:
    """(this worker's address, the batch threads of one task: this host's share of its
    cores); ``("in-process", None)`` outside a worker (all cores)."""
    from distributed import get_worker

    try:
        worker = get_worker()
    except ValueError:  # not on a worker
        return "in-process", None
    host = urlsplit(worker.address).hostname or ""
    sharing = host_threads.get(host, worker.state.nthreads)
    return worker.address, max(1, available_cores() // max(sharing, 1))


@contextlib.contextmanager
def _client(workers: int | None, scheduler: str | None) -> Iterator[Any]:
    from distributed import Client, LocalCluster

    if scheduler:
        try:
            client = Client(scheduler, timeout="20s")
        except (OSError, TimeoutError, ValueError) as exc:
            raise SweepError(f"cannot reach the Dask scheduler at {scheduler}: "
                             f"{str(exc).splitlines()[0]}") from None
        with client:
            yield client
        return
    cluster = None
    try:
        with deferred_signals():  # an interrupt waits: a half-started cluster cannot close
            # CRITICAL: a worker whose heartbeat meets the scheduler closing (Ctrl-C, SIGTERM)
            # logs an ERROR with a traceback; a task's own error comes back through its future
            cluster = LocalCluster(
                n_workers=workers or available_cores(), threads_per_worker=1, processes=True,
                dashboard_address=None, silence_logs=logging.CRITICAL)
        with Client(cluster) as client:
            yield client
    except RuntimeError as exc:
        if cluster is not None:
            raise
        raise SweepError(f"cannot start a Dask LocalCluster ({exc}); in a script, call "
                         "qs.sweep under 'if __name__ == \"__main__\":' (its worker "
                         "processes import the main module)") from None  # typically
    finally:
        if cluster is not None:
            cluster.close(timeout=30)


def _host_threads(client: Any) -> dict[str, int]:
    out: dict[str, int] = {}
    for address, w in client.scheduler_info(n_workers=-1)["workers"].items():
        host = urlsplit(address).hostname or ""
        out[host] = out.get(host, 0) + int(w.get("nthreads", 1))
    return out


@contextlib.contextmanager
def _interruptible() -> Iterator[None]:
    """Within the block, SIGINT and SIGTERM stop the sweep with
    :class:`~quadswarm.errors.Interrupted` (main thread only; the handlers before are restored
    after)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)


IN_FLIGHT = 4
"""Chunks submitted ahead per worker thread: the cluster stays busy, and a study of millions
of runs does not hold a future for each of its chunks."""


def run_chunks(study: Study, store: Store, todo: list[int], *, workers: int | None = None,
               scheduler: str | None = None, progress: Any = None) -> dict[str, Any]:
    """Compute chunks ``todo`` on Dask and write each into ``store`` as it finishes.

    ``progress(runs, diverged)`` is called after each chunk. Returns the session record for
    the manifest; raises :class:`SweepFailed` (after writing every chunk that finished) when
    some chunks failed, and :class:`~quadswarm.errors.Interrupted` on Ctrl-C or SIGTERM.
    """
    t0 = time.perf_counter()
    failed: dict[int, str] = {}
    session: dict[str, Any] = {"chunks": len(todo), "scheduler": scheduler or "LocalCluster"}
    if not todo:
        return session | {"wall_s": 0.0}
    saved: list[int] = []
    try:
        _run(study, store, todo, workers, scheduler, progress, session, saved, failed)
    except BaseException as exc:  # the chunks saved so far are a session of the manifest too
        if saved:
            ended = "interrupted" if isinstance(exc, KeyboardInterrupt) else "stopped"
            store.add_session(session | {"chunks": len(saved), "ended": ended,
                                         "wall_s": round(time.perf_counter() - t0, 3)})
        raise
    session["wall_s"] = round(time.perf_counter() - t0, 3)
    if failed:
        store.add_session(session | {"chunks": len(saved), "ended": "some chunks failed"})
        k, why = sorted(failed.items())[0]
        raise SweepFailed(f"{len(failed)} of {len(todo)} chunks failed (chunk {k}: {why}); "
                          "the others are saved, --resume retries the failed ones")
    return session


def _run(study: Study, store: Store, todo: list[int], workers: int | None,
         scheduler: str | None, progress: Any, session: dict[str, Any], saved: list[int],
         failed: dict[int, str]) -> None:
    """The body of :func:`run_chunks`: ``session`` gets the cluster, ``saved`` each chunk
    written, ``failed`` each chunk's error."""
    from distributed import as_completed

    with _interruptible(), _client(workers, scheduler) as client:
        threads = _host_threads(client)
        session |= {"workers": len(client.scheduler_info(n_workers=-1)["workers"]),
                    "worker_threads": sum(threads.values())}
        tag = f"{study.spec_hash()[:10]}-{study.spec.chunk_size}"  # what chunk k's runs are

        def submit(k: int) -> Any:
            return client.submit(chunk_task, study, k, threads, key=f"sweep-{tag}-chunk-{k}",
                                 pure=False, retries=1)

        waiting = iter(todo)  # at most IN_FLIGHT chunks per worker thread are submitted
        window = IN_FLIGHT * max(1, session["worker_threads"])
        futures = {submit(k): k for k in itertools.islice(waiting, window)}
        try:
            finished = as_completed(list(futures))
            for future in finished:
                k = futures.pop(future)
                if (following := next(waiting, None)) is not None:
                    futures[nxt := submit(following)] = following
                    finished.add(nxt)
                try:
                    rows, info = future.result()
                except Exception as exc:  # noqa: BLE001 - a chunk's failure is reported
                    failed[k] = f"{type(exc).__name__}: {str(exc).splitlines()[0]}"
                    continue
                try:
                    store.write_chunk(k, rows, info)
                except SweepError as exc:  # the rows of another chunking of this spec
                    failed[k] = str(exc)
                    continue
                saved.append(k)
                if progress is not None:
                    progress(len(rows), sum(r["status"] == "diverged" for r in rows))
        finally:
            client.cancel(list(futures))
