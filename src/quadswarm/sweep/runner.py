"""Running a study on Dask: chunks of runs out to the workers, finished chunks into the store.

By default a ``dask.distributed.LocalCluster`` is started on this machine: one worker process
per core (``workers`` to choose), one task thread each, and numba's parallel loop limited to
``cores // workers`` threads per worker (``NUMBA_NUM_THREADS``), so that worker processes and
numba threads together never oversubscribe the cores. With ``scheduler="tcp://host:port"`` the
same study goes to an existing cluster; each task then limits numba to
``cores // (task threads of all workers on its host)`` threads.

Every task is one chunk: its runs are planned from (study, run index), grouped by structure and
simulated with one call of :func:`quadswarm.simulator.simulate_batch` per group; the rows come
back to this process, which writes the chunk file. Interrupting (Ctrl-C, SIGTERM) cancels the
outstanding chunks; every chunk already written stays, and ``resume`` computes the rest.
"""

from __future__ import annotations

import contextlib
import logging
import os
import signal
import threading
import time
from collections.abc import Iterator
from typing import Any
from urllib.parse import urlsplit

from .runs import compute_runs
from .spec import Study, SweepError
from .store import Store

__all__ = ["SweepFailed", "run_chunks"]


class SweepFailed(RuntimeError):
    """Some chunks could not be computed (their runs raised, or killed their workers)."""


def chunk_task(study: Study, k: int, host_threads: dict[str, int]) -> tuple[list, dict]:
    """One chunk on a worker: (rows, info with wall time and worker address)."""
    address = _limit_numba(host_threads)
    rows, _, wall = compute_runs(study, study.chunk(k))
    return rows, {"wall_s": wall, "worker": address, "runs": len(rows)}


def _limit_numba(host_threads: dict[str, int]) -> str:
    """Limit numba's threads in this task to this host's share of the cores."""
    import numba
    from distributed import get_worker

    try:
        worker = get_worker()
    except ValueError:  # not on a worker
        return "in-process"
    host = urlsplit(worker.address).hostname or ""
    sharing = host_threads.get(host, worker.state.nthreads)
    n = max(1, min(numba.config.NUMBA_NUM_THREADS, (os.cpu_count() or 1) // max(sharing, 1)))
    numba.set_num_threads(n)
    return worker.address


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
    cores = os.cpu_count() or 1
    n = workers or cores
    try:
        cluster = LocalCluster(
            n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None,
            silence_logs=logging.ERROR, env={"NUMBA_NUM_THREADS": str(max(1, cores // n))})
    except RuntimeError as exc:  # typically a script without a __main__ guard
        raise SweepError(f"cannot start a Dask LocalCluster ({exc}); in a script, call "
                         "qs.sweep under 'if __name__ == \"__main__\":' (its worker "
                         "processes import the main module)") from None
    try:
        with Client(cluster) as client:
            yield client
    finally:
        cluster.close(timeout=30)


def _host_threads(client: Any) -> dict[str, int]:
    out: dict[str, int] = {}
    for address, w in client.scheduler_info(n_workers=-1)["workers"].items():
        host = urlsplit(address).hostname or ""
        out[host] = out.get(host, 0) + int(w.get("nthreads", 1))
    return out


@contextlib.contextmanager
def _sigterm_interrupts() -> Iterator[None]:
    """Within the block, SIGTERM stops the sweep like Ctrl-C (main thread only)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum, frame):  # noqa: ARG001 - signal handler signature
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGTERM, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def run_chunks(study: Study, store: Store, todo: list[int], *, workers: int | None = None,
               scheduler: str | None = None, progress: Any = None) -> dict[str, Any]:
    """Compute chunks ``todo`` on Dask and write each into ``store`` as it finishes.

    ``progress(runs, diverged)`` is called after each chunk. Returns the session record for
    the manifest; raises :class:`SweepFailed` (after writing every chunk that finished) when
    some chunks failed, and ``KeyboardInterrupt`` on Ctrl-C or SIGTERM.
    """
    from distributed import as_completed

    t0 = time.perf_counter()
    failed: dict[int, str] = {}
    session: dict[str, Any] = {"chunks": len(todo), "scheduler": scheduler or "LocalCluster"}
    if not todo:
        return session | {"wall_s": 0.0}
    with _sigterm_interrupts(), _client(workers, scheduler) as client:
        threads = _host_threads(client)
        session |= {"workers": len(client.scheduler_info(n_workers=-1)["workers"]),
                    "worker_threads": sum(threads.values())}
        tag = study.spec_hash()[:10]
        futures = {client.submit(chunk_task, study, k, threads, key=f"sweep-{tag}-chunk-{k}",
                                 pure=False, retries=1): k for k in todo}
        try:
            for future in as_completed(futures):
                k = futures[future]
                try:
                    rows, info = future.result()
                except Exception as exc:  # noqa: BLE001 - a chunk's failure is reported
                    failed[k] = f"{type(exc).__name__}: {str(exc).splitlines()[0]}"
                    continue
                store.write_chunk(k, rows, info)
                if progress is not None:
                    progress(len(rows), sum(r["status"] == "diverged" for r in rows))
        finally:
            client.cancel(list(futures))
    session["wall_s"] = round(time.perf_counter() - t0, 3)
    if failed:
        k, why = sorted(failed.items())[0]
        raise SweepFailed(f"{len(failed)} of {len(todo)} chunks failed (chunk {k}: {why}); "
                          "the others are saved, --resume retries the failed ones")
    return session
