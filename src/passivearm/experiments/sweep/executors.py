"""Where the chunks run: threads, a process pool, a Dask cluster; the engine chosen by default."""

from __future__ import annotations

import concurrent.futures
import contextlib
import logging
import multiprocessing
import os
import threading

from ..._pool import WorkerDied, WorkerPool, finished, stderr_to_devnull
from ..._words import SweepStopped as SweepStopped
from .runners import compiled_runs, run_chunk
from .spec import SweepSpec


def auto_engine(spec: SweepSpec) -> str:
    """The engine ``"auto"`` stands for (module docstring).

    Parameters
    ----------
    spec : SweepSpec

    Returns
    -------
    str
    """
    if compiled_runs(spec):
        return "threads"
    return "processes" if spec.total >= 16 and (os.cpu_count() or 1) > 1 else "serial"


def _run_threads(spec, chunks, todo, workers, collect) -> None:
    stop = threading.Event()  # threads cannot be killed: on a signal each ends after its current run
    with concurrent.futures.ThreadPoolExecutor(max_workers=min(workers, len(todo))) as pool:
        futures = {pool.submit(run_chunk, spec, chunks[number], stop): number for number in todo}
        try:
            for future in finished(futures):
                collect(futures[future], future.result())
        except BaseException:
            stop.set()
            for future in futures:
                future.cancel()
            raise




def _run_pool(spec, chunks, todo, workers, collect) -> None:
    # spawn: the workers are this process's own children (with a fork server between, a killed
    # worker makes the server print a traceback of its own). A signal or a dead worker stops them
    # all at once (passivearm._pool); the finished chunks are on disk already.
    with WorkerPool(min(workers, len(todo))) as pool:
        futures = {pool.submit(run_chunk, spec, chunks[number]): number for number in todo}
        try:
            for future in pool.completed(futures):
                collect(futures[future], future.result())
        except WorkerDied as exc:
            raise SweepStopped(str(exc), 0) from None


def _run_dask(spec, chunks, todo, workers, scheduler, collect) -> None:
    with _quiet_dask():
        _run_on_dask(spec, chunks, todo, workers, scheduler, collect)


def _run_on_dask(spec, chunks, todo, workers, scheduler, collect) -> None:
    from dask.distributed import Client, LocalCluster

    cluster = None
    if scheduler is None:
        with stderr_to_devnull():  # the cluster's processes inherit it: no worker's traceback on a Ctrl-C
            cluster = LocalCluster(n_workers=min(workers, len(todo)), threads_per_worker=1, processes=True,
                                   host="127.0.0.1", dashboard_address=None, silence_logs=logging.CRITICAL)
    client = Client(scheduler or cluster)
    stopped = False
    try:
        futures = {client.submit(run_chunk, spec, chunks[number], pure=False): number for number in todo}
        for future in finished(futures):  # not Dask's as_completed: a signal must not be lost
            collect(futures[future], future.result())
    except BaseException:
        stopped = True
        if cluster is not None:  # our own cluster's processes are killed, not awaited (passivearm._pool's policy)
            for process in multiprocessing.active_children():
                process.kill()
            cluster.shutdown_on_close = False  # else Dask's exit handler waits 10 s for the killed workers
        raise
    finally:
        with stderr_to_devnull():
            for closing in (client, cluster):
                if closing is None:
                    continue
                try:  # best effort, bounded: a cluster whose workers were killed does not answer
                    closing.close(timeout=0.5 if stopped else 10)
                except Exception:  # noqa: BLE001 - the sweep's own outcome is what the caller gets
                    pass


@contextlib.contextmanager
def _quiet_dask():
    """Dask's loggers at CRITICAL while a sweep runs (their warnings are not the command's output)."""
    loggers = [logging.getLogger(name) for name in ("distributed", "tornado", "asyncio")]
    levels = [logger.level for logger in loggers]
    for logger in loggers:
        logger.setLevel(logging.CRITICAL)
    try:
        yield
    finally:
        for logger, level in zip(loggers, levels):
            logger.setLevel(level)
