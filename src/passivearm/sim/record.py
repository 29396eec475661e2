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
from .result import SimulationResult, timing_of

#: How often a run reports its progress [samples].
PROGRESS_EVERY = 500
#: The rows a record written to a file keeps in memory between writes (about 8 s at 2 ms).
BLOCK_ROWS = 4096


class RunRecord(Recorder):
    """The rows of one run, sample by sample, into arrays allocated before the first sample (the
    readings stand for the state: hardware).

    In memory (``path`` None) the record holds every row of the run (``total`` samples and a final
    row). Written to ``path`` it holds :data:`BLOCK_ROWS` rows and appends each full block to the
    CSV file (the schema of :meth:`SimulationResult.to_csv`, written under a temporary name and
    renamed when the run ends), so that a run of any length takes the same memory; its result
    then holds the last one or two blocks, its ``timing`` the whole run's.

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
        n, r, b = arm.n, arm.r, len(arm.passive)
        self.path = None if path is None else pathlib.Path(path)
        capacity = total + 1 if path is None else BLOCK_ROWS
        self.Q, self.QD, self.QM = (np.empty((capacity, n)) for _ in range(3))
        self.TAU, self.APPLIED = np.empty((capacity, r)), np.empty((capacity, r))
        self.BRAKES, self.ACTUAL = np.empty((capacity, b), dtype=bool), np.empty((capacity, b), dtype=bool)
        self.MEASURE, self.LATE = np.empty(capacity), np.empty(capacity)
        self.REF = np.full((capacity, len(self.columns)), math.nan)
        self.k = 0  # rows held
        self.first = 0  # the run's index of the first row held
        self._stream = None
        self._late = [0, 0.0, 0.0, 0]  # samples, sum, max, overruns of the rows already written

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
        """Append one row (copied into the record's arrays)."""
        k = self.k
        if k == len(self.Q):
            self._write_block()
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
        run_timing = None
        if self.path is not None:
            held = self.LATE[:self.k]
            samples, total, worst, overruns = self._late
            run_timing = timing_of(held, self.dt, stop_late, (samples, total, worst, overruns))
            self._write_block(final=True)
        detected = () if stop is None or stop.fault is None else (stop.fault,)
        return self._held(self.k, marks=self.marks, stopped=None if stop is None else stop.reason,
                          stop_kind=None if stop is None else stop.kind.value, detected=detected,
                          lateness=self.LATE[:self.k].copy() if timed else None, signal=signal,
                          stop_lateness=stop_late, run_timing=run_timing, recorded_to=self.path)

    def _held(self, rows: int, *, marks=(), stopped=None, stop_kind=None, detected=(), **more) -> SimulationResult:
        """The first ``rows`` rows held, as a result."""
        return result_of(self.arm, self.dt, self.Q[:rows], self.QD[:rows], self.TAU[:rows], self.APPLIED[:rows],
                         self.BRAKES[:rows], self.ACTUAL[:rows], self.MEASURE[:rows],
                         {name: self.REF[:rows, i] for i, name in enumerate(self.columns)}, marks, stopped, stop_kind,
                         detected, self.QM[:rows], first=self.first, **more)

    def _write_block(self, final: bool = False) -> None:
        """Append rows to the file: all those held at the end (``final``, then the file is renamed
        into place), else the older half, the newer half kept in memory as the result's window."""
        k = self.k
        rows = k if final else k - BLOCK_ROWS // 2
        if self._stream is None:
            self._open()
        block = self._held(rows)
        self._writer.writerows([repr(v) for v in row] for row in block.table().tolist())
        if final:
            self._stream.close()
            self._stream = None
            _atomic.complete(self._partial, self.path)
            return
        late = self.LATE[:rows]
        samples, total, worst, overruns = self._late
        self._late = [samples + rows, total + float(late.sum()), max(worst, float(late.max()) if rows else 0.0),
                      overruns + int(np.sum(late >= self.dt))]
        for series in (self.Q, self.QD, self.QM, self.TAU, self.APPLIED, self.BRAKES, self.ACTUAL, self.MEASURE,
                       self.LATE, self.REF):
            series[:k - rows] = series[rows:k]
        self.REF[k - rows:] = math.nan
        self.first += rows
        self.k = k - rows

    def _open(self) -> None:
        """The file under its temporary name, its header written."""
        import csv

        header = self._held(0).columns
        self._partial = _atomic.partial_name(self.path)
        self._stream = open(self._partial, "w", newline="")
        self._writer = csv.writer(self._stream)
        self._writer.writerow(header)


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
