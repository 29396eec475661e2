"""Simulation results: immutable time series that write CSV and plot themselves."""

from __future__ import annotations

import csv
import dataclasses
import pathlib

import numpy as np

from .._atomic import atomic_path
from ..errors import ConfigurationError
from .stops import StopKind

#: What can stop a run early (:attr:`SimulationResult.stop_kind`; :class:`~passivearm.sim.stops.StopKind`).
STOP_KINDS = tuple(kind.value for kind in StopKind)


@dataclasses.dataclass(frozen=True)
class SimulationResult:
    """Time series of one closed-loop run, sampled at the control instants.

    Row k is the state at ``t[k] = k dt`` and the torque held over ``[t[k], t[k] + dt)``.

    Attributes
    ----------
    joints : tuple of str
        Joint names, order of ``q``.
    active, passive : tuple of int
        Indices of the active and passive joints.
    t : (N,) ndarray
        Sample instants [s].
    q, qd : (N, n) ndarray
        True joint positions [rad] and velocities [rad/s].
    tau : (N, r) ndarray
        Applied active torques [N m], order of ``active``.
    brakes : (N, n - r) ndarray of bool
        Brake engaged (True) per passive joint.
    coordinates : dict of str to (N,) ndarray
        Operational coordinates of the true arm by name (``x``, ``y``, ...) [m].
    reference : dict of str to (N,) ndarray
        Desired values of the controlled coordinates by name (NaN where not controlled).
    singularity : (N,) ndarray
        Dynamic singularity measure of the controlled set seen by the controller (NaN while braked).
    phases : tuple of (float, str)
        Start time [s] and label of each phase (mode) of the run.
    stopped : str or None
        Why the run stopped early, for people, or None if it ran to the end.
    dt : float
        Sample period [s].
    orientation : dict of str to (N,) ndarray
        The tip's orientation as rotation-vector components ``rx``, ``ry``, ``rz`` of ``log3(R)``
        [rad] (on the seed's planar arm only ``rz`` = phi + psi, unwrapped). CSV columns after
        ``singularity``.
    tau_applied : (N, r) ndarray
        The torque the motors gave (after the actuator model, the effort limits and any motor
        fault) [N m]; ``tau`` is what the controller commanded. CSV ``applied_<joint>``.
    brakes_actual : (N, n - r) ndarray of bool
        What each brake actually did (a stuck brake differs from its command ``brakes``). CSV
        ``brake_actual_<joint>``.
    faults : tuple of FaultRecord
        The faults the supervisor detected (the run stops at the first).
    stop_kind : str or None
        What stopped the run, for programs (one of :data:`STOP_KINDS`; None if it ran to the end):
        ``"singular"`` a dynamic singular point (the law's guard, or the supervisor saw the
        measure change sign), ``"fault"`` another fault the supervisor detected, ``"limit"`` the
        true state left a position or velocity limit, ``"diverged"`` the motion stopped being
        finite, ``"controller"`` the controller could not give a finite torque.
    q_measured : (N, n) ndarray or None
        What the encoders read at each sample (the controller's input: quantized, noisy, faulty as
        the sensor model and faults make it) [rad or m]; NaN at a stop's last sample, which is not
        read. Not in the CSV.
    measured : dict of str to (N,) ndarray
        The tip's x, y (, z) computed from ``q_measured`` [m]: the error as the hardware's own
        encoders see it (the seed's measured values), beside the true one in ``coordinates``.
    lateness : (N,) ndarray or None
        A run on a clock (:func:`passivearm.safety.run_loop`): how late each sample started after
        its instant [s]. Such a run records what its encoders read as ``q`` and ``qd`` (the truth
        is not known on hardware), the torques written as ``tau`` and ``tau_applied``, and no
        final row after the last sample.
    signal : int or None
        The signal that interrupted the run (``signal.SIGINT`` for Ctrl-C, ``SIGTERM``,
        ``SIGHUP``); a program exits with ``128 + signal`` after it.
    stop_lateness : float or None
        A run on a clock that stopped for its timing (a period overrun, a clock that jumped
        forward): how late that last sample started [s] (it has no row; :attr:`timing` counts it).
    run_timing : dict or None
        A run recorded to a file as it went (``run_loop(record_to=)``): :attr:`timing` of the whole
        run, of which the result holds only the last samples.
    recorded_to : pathlib.Path or None
        That file (every row of the run, the CSV schema of :meth:`to_csv`).
    """

    joints: tuple
    active: tuple
    passive: tuple
    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    tau: np.ndarray
    brakes: np.ndarray
    coordinates: dict
    reference: dict
    singularity: np.ndarray
    phases: tuple
    stopped: str | None
    dt: float
    orientation: dict = dataclasses.field(default_factory=dict)
    tau_applied: np.ndarray | None = None
    brakes_actual: np.ndarray | None = None
    faults: tuple = ()
    stop_kind: str | None = None
    q_measured: np.ndarray | None = None
    measured: dict = dataclasses.field(default_factory=dict)
    lateness: np.ndarray | None = None
    signal: int | None = None
    stop_lateness: float | None = None
    run_timing: dict | None = None
    recorded_to: pathlib.Path | None = None

    def __post_init__(self):
        if self.stop_kind not in STOP_KINDS + (None,):
            raise ConfigurationError(f"stop_kind must be one of {list(STOP_KINDS)} or None, got {self.stop_kind!r}")
        if self.tau_applied is None:
            object.__setattr__(self, "tau_applied", np.array(self.tau, dtype=float))
        if self.brakes_actual is None:
            object.__setattr__(self, "brakes_actual", np.array(self.brakes, dtype=bool))
        for name in ("t", "q", "qd", "tau", "brakes", "singularity", "tau_applied", "brakes_actual"):
            getattr(self, name).flags.writeable = False
        if self.lateness is not None:
            self.lateness.flags.writeable = False

    @property
    def interrupted(self) -> bool:
        """Whether Ctrl-C or a termination signal ended the run."""
        return self.stop_kind == StopKind.INTERRUPTED.value

    @property
    def timing(self) -> dict:
        """A run on a clock: ``{"samples", "max_lateness", "mean_lateness", "overruns"}`` [s] (an
        overrun is a sample that started a whole period late or more; the sample a run stopped at
        for its timing counts as one); a simulation is never late."""
        if self.run_timing is not None:
            return dict(self.run_timing)
        return timing_of(self.lateness if self.lateness is not None else np.zeros(len(self.t)), self.dt,
                         self.stop_lateness)

    # -- CSV ---------------------------------------------------------------------------------
    @property
    def columns(self) -> list[str]:
        """CSV header: t, q_*, dq_* (every joint), tau_* (active), brake_* (passive), tip position
        coordinates, ref_*, singularity, then the tip orientation rx, ry, rz, the applied torques
        applied_* and the actual brake states brake_actual_*."""
        names = ["t"] + [f"q_{j}" for j in self.joints] + [f"dq_{j}" for j in self.joints]
        names += [f"tau_{self.joints[i]}" for i in self.active] + [f"brake_{self.joints[i]}" for i in self.passive]
        names += list(self.coordinates) + [f"ref_{name}" for name in self.reference] + ["singularity"]
        names += list(self.orientation)
        names += [f"applied_{self.joints[i]}" for i in self.active] + [f"brake_actual_{self.joints[i]}" for i in self.passive]
        return names

    def table(self) -> np.ndarray:
        """All columns as one float array.

        Returns
        -------
        (N, len(columns)) ndarray
        """
        parts = [self.t[:, None], self.q, self.qd, self.tau, self.brakes.astype(float)]
        parts += [v[:, None] for v in self.coordinates.values()] + [v[:, None] for v in self.reference.values()]
        parts.append(self.singularity[:, None])
        parts += [v[:, None] for v in self.orientation.values()]
        parts += [self.tau_applied, self.brakes_actual.astype(float)]
        return np.hstack(parts)

    def to_csv(self, path) -> pathlib.Path:
        """Write the run as CSV (schema of DESIGN.md section 3) atomically: a temporary file, then a rename.

        Parameters
        ----------
        path : str or pathlib.Path

        Returns
        -------
        pathlib.Path
            The file written.
        """
        path = pathlib.Path(path)
        with atomic_path(path) as temporary:
            with open(temporary, "w", newline="") as stream:
                write_rows(stream, self)
        return path

    @classmethod
    def from_csv(cls, path) -> SimulationResult:
        """Read a run written by :meth:`to_csv` back (phases and the stop reason are not in the file)."""
        columns = read_csv(path)
        names = list(columns)
        joints = tuple(name[2:] for name in names if name.startswith("q_"))
        if not joints or "t" not in columns:
            raise ConfigurationError(f"{path}: not a passivearm trajectory (no t and q_<joint> columns)")
        if not len(columns["t"]):
            raise ConfigurationError(f"{path}: a header and no rows: the trajectory has no sample")
        # A joint is active with a tau_<joint> column, passive with a brake_<joint> column (a joint
        # may itself be called actual_...: its columns are matched by the joint names, not prefixes).
        active = tuple(i for i, joint in enumerate(joints) if f"tau_{joint}" in columns)
        passive = tuple(i for i, joint in enumerate(joints) if f"brake_{joint}" in columns)
        missing = [f"dq_{joint}" for joint in joints if f"dq_{joint}" not in columns]
        if missing or len(active) + len(passive) != len(joints):
            unnamed = [joint for i, joint in enumerate(joints) if i not in active and i not in passive]
            raise ConfigurationError(f"{path}: missing column(s) {missing or [f'tau_ or brake_{j}' for j in unnamed]} "
                                     f"(every joint has q_, dq_ and tau_ or brake_ columns)")

        def stack(prefix, items):
            return np.column_stack([columns[f"{prefix}{joints[i]}"] for i in items]) if items else np.zeros((len(columns["t"]), 0))

        t = columns["t"]
        _check_times(path, t)
        for name in [f"brake_{joints[i]}" for i in passive] + [f"brake_actual_{joints[i]}" for i in passive]:
            values = columns.get(name)
            if values is not None and not np.isin(values, (0.0, 1.0)).all():
                row = int(np.flatnonzero(~np.isin(values, (0.0, 1.0)))[0])
                raise ConfigurationError(f"{path}: column {name!r} holds {float(values[row])} in data row {row + 1} "
                                         f"(t = {t[row]:g} s); a brake is 1 (engaged) or 0 (released)")
        coordinates = {name: columns[name] for name in ("x", "y", "z") if name in columns}
        orientation = {name: columns[name] for name in ("rx", "ry", "rz") if name in columns}
        reference = {name[4:]: columns[name] for name in names if name.startswith("ref_")}
        return cls(
            joints=joints, active=active, passive=passive, t=t,
            q=stack("q_", range(len(joints))), qd=stack("dq_", range(len(joints))), tau=stack("tau_", active),
            brakes=stack("brake_", passive).astype(bool), coordinates=coordinates, reference=reference,
            singularity=columns.get("singularity", np.full(len(t), np.nan)), phases=((0.0, ""),), stopped=None,
            dt=float(t[1] - t[0]) if len(t) > 1 else 0.0, orientation=orientation,
            tau_applied=stack("applied_", active) if all(f"applied_{joints[i]}" in columns for i in active) else None,
            brakes_actual=(stack("brake_actual_", passive).astype(bool)
                           if all(f"brake_actual_{joints[i]}" in columns for i in passive) else None),
        )

    # -- convenience -------------------------------------------------------------------------
    def coordinate(self, name: str) -> np.ndarray:
        """Time series of an operational coordinate by name (``x``, ``y``, ``q:<joint>``, ...).

        Parameters
        ----------
        name : str

        Returns
        -------
        (N,) ndarray
            [m or rad].

        Raises
        ------
        ConfigurationError
            A name the run did not record.
        """
        if name in self.coordinates:
            return self.coordinates[name]
        if name in self.orientation:
            return self.orientation[name]
        if name.startswith("q:") and name[2:] in self.joints:
            return self.q[:, self.joints.index(name[2:])]
        raise ConfigurationError(f"no coordinate {name!r} in this result; it has "
                                 f"{list(self.coordinates) + list(self.orientation)} and q:<joint>")

    def plot(self, names=None, *, ax=None):
        """Controlled coordinates (solid) against their references (dotted).

        Parameters
        ----------
        names, ax
            As :func:`~passivearm.sim.response.plot_response` takes them (default: the run's
            references, on a new figure).

        Returns
        -------
        matplotlib.axes.Axes
        """
        from .response import plot_response

        return plot_response(self, names, ax=ax)


def timing_of(lateness, dt: float, stop_lateness: float | None = None, before=(0, 0.0, 0.0, 0)) -> dict:
    """``{"samples", "max_lateness", "mean_lateness", "overruns"}`` of a run on a clock [s]: an
    overrun is a sample that started a whole period late or more, and the sample a run stopped at
    for its lateness (a period overrun, a clock that jumped) counts too, as a sample and an overrun.

    Parameters
    ----------
    lateness : (N,) array_like or None
        Each sample's lateness [s].
    dt : float
        The period [s].
    stop_lateness : float or None
        The lateness of the sample the run stopped at for its timing [s].
    before : (int, float, float, int)
        Samples, summed lateness, largest lateness and overruns of rows no longer held (a record
        written to a file as it goes).

    Returns
    -------
    dict
    """
    late = np.zeros(0) if lateness is None else np.asarray(lateness, dtype=float)
    samples, total, worst, overruns = before
    samples, total = samples + late.size, total + float(late.sum())
    worst = max(worst, float(late.max()) if late.size else 0.0)
    overruns += int(np.sum(late >= dt)) if dt > 0 else 0
    if stop_lateness is not None:
        samples, total, worst, overruns = samples + 1, total + stop_lateness, max(worst, stop_lateness), overruns + 1
    return {"samples": int(samples), "max_lateness": worst, "mean_lateness": total / samples if samples else 0.0,
            "overruns": int(overruns)}


def write_rows(stream, result: SimulationResult, header: bool = True) -> None:
    """Append ``result``'s rows to the open text ``stream`` as CSV, its header first (``header``): each
    value the shortest decimal that reads back as the same double (pyarrow's writer, no Python float
    per value)."""
    import pyarrow as pa
    import pyarrow.csv as pacsv

    if header:
        csv.writer(stream).writerow(result.columns)
    table = result.table()
    if not len(table):
        return
    sink = pa.BufferOutputStream()
    pacsv.write_csv(pa.table([pa.array(column) for column in table.T], names=[str(i) for i in range(table.shape[1])]),
                    sink, pacsv.WriteOptions(include_header=False))
    stream.write(sink.getvalue().to_pybytes().decode("ascii"))


def read_csv(path) -> dict[str, np.ndarray]:
    """Read a run's CSV back as columns by name.

    The file is parsed by pyarrow's CSV reader (no Python object per value: a long log reads at
    the cost of its arrays); a file it cannot parse is read again line by line to name the line
    and the column that is wrong. A UTF-8 byte-order mark (as spreadsheet programs write) and
    blank lines at the end are accepted.

    Parameters
    ----------
    path : str or pathlib.Path

    Returns
    -------
    dict of str to (N,) ndarray
        Columns by name.

    Raises
    ------
    FileNotFoundError
        No such file.
    ConfigurationError
        An empty file, a column named twice, a ragged row, or a value that is not a number (naming
        the file, row and column).
    """
    path = pathlib.Path(path)
    if path.is_dir():
        raise ConfigurationError(f"{path}: a folder, not a CSV file")
    header = _header(path)
    import pyarrow as pa
    import pyarrow.csv as pacsv

    types = {name: pa.float64() for name in header}
    try:
        table = pacsv.read_csv(path, read_options=pacsv.ReadOptions(column_names=header, skip_rows=1),
                               convert_options=pacsv.ConvertOptions(column_types=types, null_values=[],
                                                                    strings_can_be_null=False))
    except (pa.ArrowInvalid, UnicodeDecodeError):
        _locate_bad_value(path, header)  # raises, naming the line
        raise ConfigurationError(f"{path}: not a CSV table of numbers") from None
    if not table.num_rows:
        raise ConfigurationError(f"{path}: a header and no rows (a CSV of samples has at least one)")
    return {name: table.column(i).to_numpy() for i, name in enumerate(header)}


def _check_times(path, t: np.ndarray) -> None:
    """Sample instants that are finite and increase, or ConfigurationError naming the first row that is not."""
    finite = np.isfinite(t)
    if not finite.all():
        row = int(np.flatnonzero(~finite)[0])
        raise ConfigurationError(f"{path}: data row {row + 1} has t = {float(t[row])}; every sample needs a finite time [s]")
    steps = np.diff(t)
    if (steps <= 0).any():
        row = int(np.flatnonzero(steps <= 0)[0]) + 1
        what = "the same t as" if steps[row - 1] == 0 else "a t before that of"
        raise ConfigurationError(f"{path}: data row {row + 1} has {what} the row before it (t = {t[row]:g} s after "
                                 f"{t[row - 1]:g} s); sample instants must increase")


def _header(path: pathlib.Path) -> list[str]:
    """The header row of a CSV file (a UTF-8 byte-order mark dropped), each name once."""
    with open(path, newline="", encoding="utf-8-sig", errors="strict") as stream:
        try:
            header = next(csv.reader(stream), None)
        except UnicodeDecodeError:
            raise ConfigurationError(f"{path}: not a text (UTF-8) CSV file") from None
    if not header:
        raise ConfigurationError(f"{path}: empty file, no header row")
    twice = sorted({name for name in header if header.count(name) > 1})
    if twice:
        raise ConfigurationError(f"{path}: column(s) {twice} appear more than once in the header (which one holds "
                                 f"the data?)")
    return header


def _locate_bad_value(path: pathlib.Path, header: list[str]) -> None:
    """Read a file the fast reader refused line by line and raise naming the first bad line."""
    with open(path, newline="", encoding="utf-8-sig", errors="strict") as stream:
        reader = csv.reader(stream)
        next(reader, None)
        for number, row in _numbered(reader, path):
            if not row:
                continue
            if len(row) != len(header):
                raise ConfigurationError(f"{path}: line {number} has {len(row)} fields, the header {len(header)}")
            bad = next((i for i, v in enumerate(row) if not _is_number(v)), None)
            if bad is not None:
                raise ConfigurationError(f"{path}: line {number}, column {header[bad]!r}: {row[bad]!r} is not a "
                                         f"number")


def _numbered(reader, path):
    """The rows with their line numbers; a file that stops being UTF-8 text is refused at its line."""
    number = 1
    while True:
        number += 1
        try:
            row = next(reader)
        except StopIteration:
            return
        except UnicodeDecodeError:
            raise ConfigurationError(f"{path}: line {number} is not UTF-8 text") from None
        yield number, row


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True
