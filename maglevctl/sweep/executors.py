"""Where the samples run: in this process, in a pool of processes, or on a Dask cluster.

Each executor is a generator ``(job, samples, ...) -> (index, row or exception)`` in
completion order; the caller sorts. Every worker builds a :class:`worker.Worker` once, before
its first sample (a pool initializer; a dask ``WorkerPlugin``, whose setup runs in a thread so
the worker's event loop stays free), so the program is compiled and the loop loaded once per
worker, not once per sample. Rows do not depend on the executor: a sample's row is a pure
function of the job and the sample (the tests compare serial, processes and a 2-worker
LocalCluster). Closing the generator (an interruption) cancels what has not started.
"""

from __future__ import annotations

import os
from typing import Iterable, Iterator

from maglevctl.sweep.worker import Job, Sample, SweepError, Worker

EXECUTORS = ("serial", "processes", "dask")

Outcome = tuple[int, "dict | BaseException"]


def default_workers() -> int:
    return os.cpu_count() or 1


def serial(job: Job, samples: Iterable[Sample], stream=None) -> Iterator[Outcome]:
    """In this process, one after another; ``stream``: the client's build, reused."""
    w = Worker(job, stream)
    for s in samples:
        try:
            yield s.index, w.run(s)
        except Exception as exc:  # a sample that fails is reported, the others still run
            yield s.index, exc


# ---------------------------------------------------------------------------------------
# processes


_POOL_WORKER: Worker | BaseException | None = None


def _pool_init(job: Job) -> None:
    """Pool initializer: build the worker once; Ctrl-C goes to the client alone."""
    import signal

    global _POOL_WORKER
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        _POOL_WORKER = Worker(job)
    except Exception as exc:  # raised again by every task, so the client reports it cleanly
        _POOL_WORKER = exc


def _pool_run(sample: Sample) -> dict:
    if isinstance(_POOL_WORKER, BaseException):
        raise _POOL_WORKER
    assert _POOL_WORKER is not None
    return _POOL_WORKER.run(sample)


def processes(job: Job, samples: Iterable[Sample], workers: int | None = None) -> Iterator[Outcome]:
    """A pool of ``workers`` processes (default: one per core), started with ``spawn``: a
    fork would copy this process's threads and numba state."""
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor, as_completed

    pool = ProcessPoolExecutor(max_workers=workers or default_workers(), mp_context=multiprocessing.get_context("spawn"),
                               initializer=_pool_init, initargs=(job,))
    try:
        futures = {pool.submit(_pool_run, s): s.index for s in samples}
        for f in as_completed(futures):
            exc = f.exception()
            yield futures[f], exc if exc is not None else f.result()
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


# ---------------------------------------------------------------------------------------
# dask


def _plugin_class():
    from distributed.diagnostics.plugin import WorkerPlugin

    class SweepPlugin(WorkerPlugin):
        """Builds the job's Worker once per dask worker, off the worker's event loop."""

        def __init__(self, job: Job):
            self.job = job
            self.state: Worker | None = None

        async def setup(self, worker):
            import asyncio

            self.state = await asyncio.to_thread(Worker, self.job)

        def teardown(self, worker):
            self.state = None

    return SweepPlugin


def plugin_name(job: Job) -> str:
    return f"maglevctl-sweep-{job.token}"


def _dask_run(name: str, sample: Sample) -> dict:
    from distributed import get_worker

    state = get_worker().plugins[name].state
    if state is None:
        raise SweepError(f"the sweep's worker plugin {name} is not set up on this worker")
    return state.run(sample)


def dask(job: Job, samples: Iterable[Sample], workers: int | None = None,
         address: str | None = None) -> Iterator[Outcome]:
    """On the scheduler at ``address``; without one, on a LocalCluster of ``workers``
    single-threaded worker processes on the loopback interface (default: one per core)."""
    import logging

    from distributed import Client, LocalCluster, as_completed

    cluster = None
    if address:
        try:
            client = Client(address, timeout="20s")
        except OSError as exc:  # includes the connect timeout
            raise SweepError(f"cannot reach the dask scheduler at {address}: {exc}") from None
    else:
        cluster = LocalCluster(n_workers=workers or default_workers(), threads_per_worker=1, processes=True,
                               host="127.0.0.1", dashboard_address=None, silence_logs=logging.ERROR)
        client = Client(cluster)
    name = plugin_name(job)
    try:
        try:
            client.register_plugin(_plugin_class()(job), name=name)
        except SweepError:
            raise
        except Exception as exc:  # pragma: no cover - a worker that cannot even import us
            raise SweepError(f"the dask workers could not set up the sweep: {exc}") from None
        futures = {client.submit(_dask_run, name, s, key=f"{name}-{s.index}", pure=False): s.index for s in samples}
        try:
            for f in as_completed(futures):
                exc = f.exception()
                yield futures[f], exc if exc is not None else f.result()
        finally:
            client.cancel(list(futures))
    finally:
        if cluster is None:
            try:
                client.unregister_worker_plugin(name)
            except Exception:  # the scheduler went away: nothing left to clean
                pass
        client.close()
        if cluster is not None:
            cluster.close()
