"""One process pool, with one shutdown policy, for every pool the package runs (sweeps,
repeatability studies, ``reproduce``).

- Its workers are started at once, with ``/dev/null`` as their standard error (their errors come
  back through their futures; what a worker cut off by a sibling's death prints must not reach a
  command's one-line stderr), SIGINT ignored (the parent decides: Ctrl-C to the process group
  reaches them too), and a parent-death check: ``PR_SET_PDEATHSIG`` on Linux and a thread that
  polls the parent's pid, so a worker whose parent was killed (SIGKILL: the parent cannot clean
  up) exits on its own within a second.
- Leaving the ``with`` block by an exception -- ``KeyboardInterrupt``, a termination signal
  (:mod:`passivearm._signals`), a dead worker, any error -- kills the workers at once and
  cancels what had not started: nothing waits for running tasks to finish.
"""

from __future__ import annotations

import concurrent.futures
import contextlib
import multiprocessing
import os
import queue
import signal
import sys
import threading
import time

from ._signals import check

#: How often a worker checks that its parent is alive [s].
PARENT_POLL = 0.25


@contextlib.contextmanager
def stderr_to_devnull():
    """File descriptor 2 on ``/dev/null`` for the block: child processes started in it inherit it
    (what they print as they start, die or stop is not the command's one-line stderr).

    Yields
    ------
    None
    """
    saved, null = os.dup(2), os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(null, 2)
        yield
    finally:
        os.dup2(saved, 2)
        os.close(saved)
        os.close(null)


class WorkerDied(RuntimeError):
    """A worker process of a :class:`WorkerPool` died (killed, out of memory)."""


#: How often a wait for futures looks for a signal whose exception was dropped [s].
SIGNAL_POLL = 0.1


def finished(futures):
    """Futures as they finish -- ``concurrent.futures`` or Dask ones (anything with
    ``add_done_callback``) -- checking for a received signal between waits
    (:func:`passivearm._signals.check`): a Ctrl-C is never lost while workers that it killed
    leave the futures pending for ever.

    Parameters
    ----------
    futures : iterable of Future

    Yields
    ------
    Future
        Done.
    """
    pending = list(futures)
    done = queue.SimpleQueue()
    for future in pending:
        future.add_done_callback(done.put)
    for _ in pending:
        yield _next(done)


def _next(done: queue.SimpleQueue):
    while True:
        check()
        try:
            return done.get(timeout=SIGNAL_POLL)
        except queue.Empty:
            continue


def _watch_parent(parent: int) -> None:
    while True:
        if os.getppid() != parent:
            os._exit(1)
        time.sleep(PARENT_POLL)


def _start_worker(parent: int, initializer, initargs) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if sys.platform.startswith("linux"):
        try:
            import ctypes

            ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
        except OSError:
            pass
    if os.getppid() != parent:  # the parent died before the line above took effect
        os._exit(1)
    threading.Thread(target=_watch_parent, args=(parent,), daemon=True).start()
    if initializer is not None:
        initializer(*initargs)


def _started() -> bool:
    return True


class WorkerPool:
    """A started pool of ``count`` worker processes under the package's policy (module docstring).

    Parameters
    ----------
    count : int
        Workers.
    method : {"spawn", "fork", "forkserver"}
        How they start (``fork`` for functions a user defined in ``__main__``).
    initializer : callable, optional
        Run in each worker after the package's own start-up, with ``initargs``.
    initargs : tuple

    Examples
    --------
    >>> with WorkerPool(1) as pool:
    ...     [future.result() for future in pool.completed([pool.submit(abs, -2)])]
    [2]
    """

    def __init__(self, count: int, *, method: str = "spawn", initializer=None, initargs=()):
        context = multiprocessing.get_context(method)
        before = set(multiprocessing.active_children())
        self._executor = None
        try:
            with stderr_to_devnull():
                self._executor = concurrent.futures.ProcessPoolExecutor(
                    max_workers=count, mp_context=context, initializer=_start_worker,
                    initargs=(os.getpid(), initializer, tuple(initargs)))
                started = [self._executor.submit(_started) for _ in range(count)]  # one worker per waiting task
                for future in started:
                    future.result()
        except BaseException:
            self.processes = [p for p in multiprocessing.active_children() if p not in before]
            self.stop()
            raise
        self.processes = [p for p in multiprocessing.active_children() if p not in before]

    def submit(self, function, *args) -> concurrent.futures.Future:
        """Run ``function(*args)`` in a worker.

        Parameters
        ----------
        function : callable
            Picklable.
        *args

        Returns
        -------
        concurrent.futures.Future
        """
        return self._executor.submit(function, *args)

    def completed(self, futures):
        """The futures as they finish (a dead worker raises :class:`WorkerDied`).

        Parameters
        ----------
        futures : iterable of Future

        Yields
        ------
        Future
            Done; its ``result()`` is ready.
        """
        for future in finished(futures):
            if isinstance(future.exception(), concurrent.futures.process.BrokenProcessPool):
                raise WorkerDied(f"a worker process died ({future.exception()})")
            yield future

    def stop(self) -> None:
        """Kill every worker now and cancel what has not started (nothing waits for a running task)."""
        for process in getattr(self, "processes", ()):
            try:
                process.kill()
            except (OSError, ValueError):
                pass
        # The executor's manager thread, taken before shutdown() forgets it: a second shutdown(wait=True)
        # finds none to wait for.
        manager = getattr(self._executor, "_executor_manager_thread", None)
        if self._executor is not None:
            self._executor.shutdown(wait=False, cancel_futures=True)
        for process in getattr(self, "processes", ()):
            process.join(1.0)
        if manager is not None:
            # Wait for it (quick: its workers are gone). Left running, it closes its wake-up pipe
            # while the interpreter's exit hook writes to it, and the exit prints "Exception
            # ignored ... Bad file descriptor" after the command's one line (CPython 3.11).
            manager.join(5.0)

    def __enter__(self) -> WorkerPool:
        return self

    def __exit__(self, kind, value, traceback) -> None:
        if kind is None:
            self._executor.shutdown(wait=True)
        else:
            self.stop()
