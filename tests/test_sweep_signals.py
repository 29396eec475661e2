"""Signals to a real sweep, as kill, timeout, systemd or a batch scheduler send them: the command
ends within seconds with one line and its signal's status, no process of its tree is left, the
finished chunks are kept and --resume gives exactly the uninterrupted rows. After SIGKILL the
parent cannot clean up: its workers notice and exit by themselves."""

import concurrent.futures
import os
import signal
import subprocess
import sys
import threading
import time

import pandas as pd
import pytest

from passivearm._pool import finished
from passivearm._signals import Interrupted, signals_raise
from passivearm.experiments.sweep import SweepSpec, sweep

#: How long a signalled sweep may take to end, and its processes to be gone [s].
ENDS_WITHIN, GONE_WITHIN = 10.0, 5.0
#: The hardware scenario (the Python loop, about 0.1 s a run here): the pool is at work when signalled.
ARGS = ["sweep", "step", "--controlled", "y", "--hardware", "--duration", "0.1", "--runs", "40", "--seed", "5",
        "--vary", "payload=0:0.5", "--processes", "--chunk-size", "1"]
SPEC = SweepSpec("step", {"payload": (0.0, 0.5)}, runs=40, seed=5,
                 settings={"controlled": "y", "variant": "hardware", "duration": 0.1})


def _start(out, *extra):
    return subprocess.Popen([sys.executable, "-m", "passivearm", *ARGS, *extra, "--out", str(out)],
                            env={**os.environ, "MPLBACKEND": "Agg"}, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            text=True, start_new_session=True)


def _tree(root: int) -> set:
    """The pids of ``root``'s descendants now (from /proc)."""
    parents = {}
    for entry in os.listdir("/proc"):
        if entry.isdigit():
            try:
                with open(f"/proc/{entry}/stat") as stat:
                    parents[int(entry)] = int(stat.read().rsplit(")", 1)[1].split()[1])
            except (OSError, IndexError, ValueError):
                continue
    found, frontier = set(), {root}
    while frontier:
        frontier = {pid for pid, parent in parents.items() if parent in frontier} - found
        found |= frontier
    return found


def _alive(pids) -> set:
    alive = set()
    for pid in pids:
        try:
            with open(f"/proc/{pid}/stat") as stat:
                if stat.read().rsplit(")", 1)[1].split()[0] != "Z":
                    alive.add(pid)
        except OSError:
            pass
    return alive


def _wait_for_chunks(out, count: int = 2):
    deadline = time.monotonic() + 120
    while len(list((out / "chunks").glob("chunk-*.parquet"))) < count and time.monotonic() < deadline:
        time.sleep(0.05)


def _gone(pids) -> bool:
    deadline = time.monotonic() + GONE_WITHIN
    while _alive(pids) and time.monotonic() < deadline:
        time.sleep(0.1)
    return not _alive(pids)


@pytest.mark.slow
@pytest.mark.parametrize("how, status", [("SIGINT", 130), ("group SIGINT", 130), ("SIGTERM", 143), ("SIGHUP", 129),
                                         ("SIGINT twice", 130)])
def test_a_signal_ends_a_process_pool_sweep_at_once_and_keeps_its_chunks(tmp_path, how, status):
    out = tmp_path / "sweep"
    process = _start(out)
    _wait_for_chunks(out)
    tree = _tree(process.pid)
    assert len(tree) >= 2, "the pool's workers should be running"
    name = how.split()[-1] if how != "SIGINT twice" else "SIGINT"
    sent = time.monotonic()
    if how.startswith("group"):
        os.killpg(process.pid, getattr(signal, name))
    else:
        os.kill(process.pid, getattr(signal, name))
        if how == "SIGINT twice":
            time.sleep(0.3)
            if process.poll() is None:
                os.kill(process.pid, signal.SIGINT)
    stderr = process.communicate(timeout=60)[1]
    took = time.monotonic() - sent
    assert process.returncode == status, (process.returncode, stderr)
    assert took < ENDS_WITHIN, f"{how}: ended after {took:.1f} s"
    lines = [line for line in stderr.strip().split("\n") if line]
    assert len(lines) == 1 and lines[0].startswith("passivearm: interrupted") and "--resume" in lines[0], stderr
    assert _gone(tree), f"{how}: processes left: {_alive(tree)}"
    kept = len(list((out / "chunks").glob("chunk-*.parquet")))
    assert 1 <= kept < 40
    if how == "SIGTERM":  # resuming gives exactly the rows of the uninterrupted sweep
        finished = subprocess.run([sys.executable, "-m", "passivearm", *ARGS, "--resume", "--out", str(out)],
                                  env={**os.environ, "MPLBACKEND": "Agg"}, capture_output=True, text=True)
        assert finished.returncode == 0, finished.stderr
        pd.testing.assert_frame_equal(pd.read_parquet(out / "sweep.parquet"), sweep(SPEC, engine="processes"))


@pytest.mark.slow
def test_after_sigkill_the_workers_exit_by_themselves(tmp_path):
    out = tmp_path / "sweep"
    process = _start(out)
    _wait_for_chunks(out)
    tree = _tree(process.pid)
    assert len(tree) >= 2
    os.kill(process.pid, signal.SIGKILL)
    process.communicate(timeout=30)
    assert process.returncode == -signal.SIGKILL
    assert _gone(tree), f"workers left after their parent was killed: {_alive(tree)}"


@pytest.mark.slow
def test_sigint_to_a_dask_sweep_prints_one_line(tmp_path):
    out = tmp_path / "sweep"
    args = [a for a in ARGS if a != "--processes"]
    process = subprocess.Popen([sys.executable, "-m", "passivearm", *args, "--workers", "2", "--out", str(out)],
                               env={**os.environ, "MPLBACKEND": "Agg"}, stdout=subprocess.DEVNULL,
                               stderr=subprocess.PIPE, text=True, start_new_session=True)
    _wait_for_chunks(out)
    tree = _tree(process.pid)
    sent = time.monotonic()
    os.killpg(process.pid, signal.SIGINT)  # Ctrl-C: to the process group
    stderr = process.communicate(timeout=60)[1]
    assert process.returncode == 130 and time.monotonic() - sent < ENDS_WITHIN, (process.returncode, stderr)
    lines = [line for line in stderr.strip().split("\n") if line]
    assert len(lines) == 1 and lines[0].startswith("passivearm: interrupted"), stderr
    assert _gone(tree), f"processes left: {_alive(tree)}"


def test_resume_runs_again_a_chunk_that_is_not_its_own(tmp_path):
    """A chunk replaced by a copy of another (100 run indices duplicated and 100 missing, exit 0
    before) fails its digest: a warning names the file and its runs are run again; temporaries a
    killed command left are removed."""
    out = tmp_path / "sweep"
    spec = SweepSpec("step", {"payload": (0.0, 0.5)}, runs=6, seed=5, settings={"controlled": "y", "duration": 0.2})
    sweep(spec, out, engine="serial", chunk_size=2)
    chunks = sorted((out / "chunks").glob("chunk-*.parquet"))
    chunks[1].write_bytes(chunks[0].read_bytes())
    (out / ".sweep.partial-abc123.csv").write_text("half a table")
    with pytest.warns(UserWarning, match=r"chunk-000001.parquet: .*do not match its digest.*runs 2..3 again"):
        table = sweep(spec, out, engine="serial", chunk_size=2, resume=True)
    assert not (out / ".sweep.partial-abc123.csv").exists()
    pd.testing.assert_frame_equal(table, sweep(spec, engine="serial"))


class _SignalsItselfWhenFinalized:
    """Sends a signal to its own process from ``__del__``: the handler runs inside the finalizer,
    and Python prints and drops the exception it raises there."""

    def __init__(self, signum):
        self.signum = signum

    def __del__(self):
        os.kill(os.getpid(), self.signum)
        for _ in range(10_000):  # the handler runs at one of these instructions
            pass


@pytest.mark.filterwarnings("ignore::pytest.PytestUnraisableExceptionWarning")  # the dropped exception
@pytest.mark.parametrize("signum, interruption", [(signal.SIGINT, KeyboardInterrupt), (signal.SIGTERM, Interrupted)])
def test_a_signal_whose_exception_a_finalizer_dropped_still_ends_a_wait_for_workers(signum, interruption):
    """A Ctrl-C that lands in a finalizer (a Dask future's ``__del__``) was lost, and with the
    workers it killed the sweep waited for ever; the wait for futures now sees the signal."""
    never = concurrent.futures.Future()  # a task of a killed worker (finished after 5 s: no hang if this fails)
    threading.Timer(5.0, never.set_result, (None,)).start()
    with signals_raise() as received:
        _SignalsItselfWhenFinalized(signum)  # collected here, its exception dropped
        assert received.first == signum  # the signal came, and nothing was raised
        with pytest.raises(interruption):
            next(finished([never]))


def test_outside_a_signal_block_the_wait_for_workers_only_waits():
    ready = concurrent.futures.Future()
    ready.set_result(3)
    assert [future.result() for future in finished([ready])] == [3]
