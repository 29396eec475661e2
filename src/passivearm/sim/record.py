"""What a driver of the sample cycle keeps: rows, and the :class:`SimulationResult` built from them.

A simulated run and a hardware run record the same rows into the same result type, so a hardware
log and a simulation read, plot and compare the same way. On hardware the readings are all there
is of the state; the simulator also records the true state, the torque the motors gave and what
the brakes did.
"""

from __future__ import annotations

import math
import pathlib

import numpy as np

from .. import _atomic
from .cycle import Recorder
from .result import SimulationResult, timing_of, write_rows
from .stops import StopKind

#: How often a run reports its progress [samples].
PROGRESS_EVERY = 500
#: The rows a record written to a file keeps in memory between writes (about 8 s at 2 ms).
BLOCK_ROWS = 4096


class RunRecord(Recorder):
    """The rows of one run, sample by sample, into one array allocated before the first sample (the
    readings stand for the state: hardware).

    In memory (``path`` None) the record holds every row of the run (``total`` samples and a final
    row). Written to ``path`` it holds :data:`BLOCK_ROWS` rows; each time they fill, the older half
    goes as raw numbers to a spool file next to ``path``, written by a thread of its own, so that
    the loop never formats text nor waits on the disk and a run of any length takes the same
    memory. When the run ends the spool becomes the CSV file (the schema of
    :meth:`SimulationResult.to_csv`, under a temporary name, renamed when complete); the result
    then holds the last rows, its ``timing`` the whole run's.

    Parameters
    ----------
    arm : Arm
        The model whose joints and tip the result names.
    dt : float
        [s].
    plan : list of (int, Phase)
    progress : callable, optional
        ``progress(done, total)`` every :data:`PROGRESS_EVERY` samples and at the end.
    total : int
        The run's samples.
    path : str or pathlib.Path, optional
        The CSV file the rows go to as the run goes.
    """

    def __init__(self, arm, dt: float, plan, progress=None, total: int = 0, path=None):
        self.arm, self.dt, self.progress, self.total = arm, float(dt), progress, total
        self.names = [tuple(phase.controller.reference_names) for _, phase in plan]
        self.columns = list(dict.fromkeys(name for phase in self.names for name in phase))
        self._where = [[self.columns.index(name) for name in phase] for phase in self.names]
        self.last_brakes = plan[-1][1].brakes
        self.marks = []
        self.path = None if path is None else pathlib.Path(path)
        capacity = total + 1 if path is None else BLOCK_ROWS
        n, r, b = arm.n, arm.r, len(arm.passive)
        widths = (n, n, n, r, r, b, b, 1, 1)
        self.rows = np.empty((capacity, sum(widths)))  # each row's numbers side by side, but the references
        edges = np.cumsum((0, *widths))
        (self.Q, self.QD, self.QM, self.TAU, self.APPLIED, self.BRAKES, self.ACTUAL, measure,
         late) = (self.rows[:, a:z] for a, z in zip(edges[:-1], edges[1:]))
        self.MEASURE, self.LATE = measure[:, 0], late[:, 0]
        self.REF = np.full((capacity, len(self.columns)), math.nan)  # a phase without the coordinate: NaN
        self.k = 0  # rows held
        self.first = 0  # the run's index of the first row held
        self._spool = None
        self._late = [0, 0.0, 0.0, 0]  # samples, sum, max, overruns of the rows already spooled

    def begin(self, t, phase) -> None:
        self.marks.append((t, phase.label))

    def truth(self, q, qd, tau, brakes):
        """``(q, qd, applied, actual brakes)`` to record beside the reading: on hardware the reading
        and the command are all there is."""
        return q, qd, tau, brakes

    def sample(self, t, q, qd, command, phase, brakes, ref, lateness) -> None:
        q_true, qd_true, applied, actual = self.truth(q, qd, command.tau, brakes)
        self.row(q_true, qd_true, command.tau, applied, brakes, actual, command.measure,
                 None if ref is None else (phase, ref), q, lateness)
        if self.progress is not None:
            done = self.first + self.k
            if done % PROGRESS_EVERY == 0:
                self.progress(done, self.total)

    def row(self, q, qd, tau, applied, brakes, actual, measure, ref, q_m, lateness: float = 0.0) -> None:
        """Append one row (copied into the record's array)."""
        k = self.k
        if k == len(self.rows):
            self._spool_older_half()
            k = self.k
        self.Q[k], self.QD[k], self.QM[k] = q, qd, q_m
        self.TAU[k], self.APPLIED[k] = tau, applied
        self.BRAKES[k], self.ACTUAL[k] = brakes, actual
        self.MEASURE[k], self.LATE[k] = measure, lateness
        if ref is not None:
            self.REF[k, self._where[ref[0]]] = ref[1]
        self.k = k + 1

    def truncate(self, rows: int) -> None:
        """Keep the run's first ``rows`` rows (of those still held)."""
        self.k = min(self.k, max(0, rows - self.first))

    def result(self, stop, *, signal: int | None = None, timed: bool = False) -> SimulationResult:
        """The run as a :class:`SimulationResult` (``timed``: with each sample's lateness); written to
        a file, the file is completed and the result holds the rows still in memory."""
        if self.progress is not None:
            self.progress(self.total, self.total)
        stop_late = None if stop is None else stop.lateness
        stopped, kind = (None, None) if stop is None else (stop.reason, stop.kind.value)
        run_timing, recorded_to = None, self.path
        if self.path is not None:
            run_timing = timing_of(self.LATE[:self.k], self.dt, stop_late, tuple(self._late))
            try:
                self._write_file()
            except OSError as exc:  # a full or failed disk: the run is not a success, its last rows are kept
                recorded_to = None
                failed = f"the record could not be written to {self.path} ({exc}): the result holds its last rows"
                stopped, kind = (failed, StopKind.DRIVER.value) if stop is None else (f"{stop.reason}; {failed}", kind)
        detected = () if stop is None or stop.fault is None else (stop.fault,)
        return self._held(self.k, marks=self.marks, stopped=stopped, stop_kind=kind, detected=detected,
                          lateness=self.LATE[:self.k].copy() if timed else None, signal=signal,
                          stop_lateness=stop_late, run_timing=run_timing, recorded_to=recorded_to)

    def _held(self, rows: int, *, marks=(), stopped=None, stop_kind=None, detected=(), **more) -> SimulationResult:
        """The first ``rows`` rows held, as a result."""
        return self._result_of(self.rows[:rows], self.REF[:rows], self.first, marks, stopped, stop_kind, detected,
                               **more)

    def _result_of(self, rows, REF, first: int, marks=(), stopped=None, stop_kind=None, detected=(), **more):
        """A result of ``rows`` (in the record's layout) and their references, the first of them the run's
        ``first``."""
        n, r, b = self.arm.n, self.arm.r, len(self.arm.passive)
        Q, QD, QM, TAU, APPLIED, BRAKES, ACTUAL, MEASURE, _ = np.split(rows, np.cumsum((n, n, n, r, r, b, b, 1)), axis=1)
        return result_of(self.arm, self.dt, Q, QD, TAU, APPLIED, BRAKES, ACTUAL, MEASURE[:, 0],
                         {name: REF[:, i] for i, name in enumerate(self.columns)}, marks, stopped, stop_kind,
                         detected, QM, first=first, **more)

    def _spool_older_half(self) -> None:
        """Hand the older half of the rows held to the spool (a copy), keep the newer half."""
        rows, k = self.k - BLOCK_ROWS // 2, self.k
        if self._spool is None:
            self._spool = _Spool(_atomic.partial_name(self.path.with_suffix(".spool")))
        self._spool.put(np.hstack((self.rows[:rows], self.REF[:rows])))
        late = self.LATE[:rows]
        samples, total, worst, overruns = self._late
        self._late = [samples + rows, total + float(late.sum()), max(worst, float(late.max())),
                      overruns + int(np.count_nonzero(late >= self.dt))]
        self.rows[:k - rows], self.REF[:k - rows] = self.rows[rows:k], self.REF[rows:k]
        self.REF[k - rows:] = math.nan
        self.first += rows
        self.k = k - rows

    def _write_file(self) -> None:
        """The CSV file from the spooled rows and those held, under a temporary name, then renamed."""
        partial, first, width = _atomic.partial_name(self.path), 0, self.rows.shape[1]
        spool, self._spool = self._spool, None
        try:
            with open(partial, "w", newline="") as stream:
                if spool is not None:
                    for block in _blocks(spool.close(), width + self.REF.shape[1]):
                        write_rows(stream, self._result_of(block[:, :width], block[:, width:], first), first == 0)
                        first += len(block)
                write_rows(stream, self._held(self.k), first == 0)
            _atomic.complete(partial, self.path)
        finally:
            partial.unlink(missing_ok=True)
            if spool is not None:
                spool.path.unlink(missing_ok=True)


#: The rows converted from the spool to CSV at a time.
CONVERT_ROWS = 65536


def _blocks(path: pathlib.Path, width: int):
    """The spool's rows, :data:`CONVERT_ROWS` at a time."""
    rows = np.memmap(path, dtype=float, mode="r").reshape(-1, width) if path.stat().st_size else np.empty((0, width))
    for start in range(0, len(rows), CONVERT_ROWS):
        yield np.array(rows[start:start + CONVERT_ROWS])
    del rows


class _Spool:
    """Blocks of raw rows appended to a file by a thread of its own: the loop hands a block over and
    goes on (a write that fails is raised at the next block or at the close)."""

    def __init__(self, path: pathlib.Path):
        import queue
        import threading

        self.path, self.error = path, None
        self._stream = open(path, "wb")
        self._blocks = queue.SimpleQueue()
        self._thread = threading.Thread(target=self._write, name="passivearm-record", daemon=True)
        self._thread.start()

    def put(self, block: np.ndarray) -> None:
        if self.error is not None:
            raise self.error
        self._blocks.put(block)

    def _write(self) -> None:
        while (block := self._blocks.get()) is not None:
            if self.error is None:
                try:
                    self._stream.write(memoryview(block).cast("B"))
                except OSError as error:
                    self.error = error

    def close(self) -> pathlib.Path:
        """Every block written, the file closed; its path."""
        self._blocks.put(None)
        self._thread.join()
        self._stream.close()
        if self.error is not None:
            raise self.error
        return self.path


def result_of(arm, dt, Q, QD, TAU, APPLIED, BRAKES, ACTUAL, MEASURE, REF, phase_marks, stopped, stop_kind, detected,
              QM, *, lateness=None, signal=None, first: int = 0, stop_lateness=None, run_timing=None,
              recorded_to=None) -> SimulationResult:
    """The run's :class:`SimulationResult` from its recorded rows (every driver and the compiled engine)."""
    n, r, b = arm.n, arm.r, len(arm.passive)
    q = np.array(Q, dtype=float).reshape(-1, n)
    rows = len(q)
    tip, orientation = arm.tip_series(q)
    q_measured = np.array(QM, dtype=float).reshape(q.shape)
    if np.array_equal(q_measured, q):  # exact sensing: what the encoders read is the state
        measured = tip
    else:
        read = np.isfinite(q_measured).all(axis=1)
        seen = arm.tip_series(np.where(read[:, None], q_measured, q))[0]
        measured = {name: np.where(read, values, np.nan) for name, values in seen.items()}
    return SimulationResult(
        joints=arm.joints, active=arm.active, passive=arm.passive,
        t=np.arange(first, first + rows) * dt, q=q, qd=np.array(QD, dtype=float).reshape(-1, n),
        tau=np.array(TAU, dtype=float).reshape(rows, r), brakes=np.array(BRAKES, dtype=bool).reshape(rows, b),
        coordinates=tip, reference={name: np.array(v, dtype=float) for name, v in REF.items()},
        singularity=np.array(MEASURE, dtype=float).reshape(rows), phases=tuple(phase_marks), stopped=stopped, dt=dt,
        stop_kind=stop_kind, orientation=orientation, tau_applied=np.array(APPLIED, dtype=float).reshape(rows, r),
        brakes_actual=np.array(ACTUAL, dtype=bool).reshape(rows, b), faults=tuple(detected),
        q_measured=q_measured, measured=measured, lateness=lateness, signal=signal, stop_lateness=stop_lateness,
        run_timing=run_timing, recorded_to=recorded_to,
    )
