"""The sample cycle, written once: read -> supervise -> control -> check -> actuate (DESIGN.md section 2).

:func:`drive` runs a plan of phases over any :class:`~passivearm.sim.protocols.ArmIO`: at each
sample instant it waits for the clock, switches the brakes at a phase's first sample, reads the
encoders, and hands the reading to the run's :class:`ControlCycle` (the controller computer's
side: the reading checked, the observer, the supervisor, the phase's controller, the command
checked); then it writes the torque. :func:`~passivearm.sim.simulate` drives it over a
:class:`~passivearm.sim.SimulatedArm`, :func:`passivearm.safety.run_loop` over the hardware's
drivers (or the same simulated arm): one sequence, so the controller that runs on the arm is the
one that was simulated (``tests/test_cycle.py`` holds the drivers together sample by sample).

Every early end is a :class:`~passivearm.sim.stops.Stop`; the driver's caller then engages
every brake and cuts the motors (:func:`safe_stop`).
"""

from __future__ import annotations

import dataclasses
import math
import signal
from typing import Any, NamedTuple

import numpy as np

from .. import _checks
from .._signals import Interrupted
from ..errors import ConfigurationError, DynamicSingularityError
from ..models.base import Arm
from ..supervisor import FaultRecord, Supervisor
from .plant import model_step
from .protocols import ArmIO, BasicController, Controller
from .stops import SAFE_STATE, ArmStopped, Stop, StopKind, fault_stop, stop_reason
from .watchdog import NO_WATCHDOG, WatchdogTripped, monotonic


@dataclasses.dataclass(frozen=True)
class Phase:
    """One mode of a run: a controller, the brake command, and how long it lasts.

    Attributes
    ----------
    duration : float
        [s], a whole number of samples.
    controller : Controller
        The phase's controller (:class:`~passivearm.sim.protocols.Controller`).
    brakes : tuple of bool
        Brake engaged per passive joint during the phase.
    label : str
        Name shown on plots and in the report.
    until : callable, optional
        ``until(elapsed, q, qd) -> bool`` on the time since the phase began [s] and the measured
        state, at each sample: the phase ends early, at that sample instant, when it returns True
        (e.g. the passive joint has settled).
    clock : float, optional
        The time the phase's controller sees at the phase's first sample [s] (its references
        are timed from it); default the run's time. A plan whose phases may end early (``until``)
        sets it on the phases after them, whose start in the run is not known in advance.
    """

    duration: float
    controller: Controller
    brakes: tuple
    label: str = ""
    until: object = None
    clock: float | None = None

    def __post_init__(self):
        object.__setattr__(self, "duration", _checks.finite_scalar(self.duration, "phase duration", nonnegative=True))
        if not (_checks.conforms(self.controller, Controller) or _checks.conforms(self.controller, BasicController)):
            raise ConfigurationError(f"phase {self.label!r}: the controller must have arm, dt, reference_names, "
                                     f"initial_state, step and desired (passivearm.sim.protocols.Controller)")
        if isinstance(self.brakes, (str, bytes)) or not hasattr(self.brakes, "__iter__"):
            raise ConfigurationError(f"a phase's brakes are one True/False per passive joint, got {self.brakes!r}")
        brakes = tuple(self.brakes)
        if not all(type(b) in (bool, np.bool_) for b in brakes):
            raise ConfigurationError(f"a phase's brakes are one True/False per passive joint, got {self.brakes!r}")
        object.__setattr__(self, "brakes", tuple(bool(b) for b in brakes))
        if not isinstance(self.label, str):
            raise TypeError(f"a phase's label is text, got {self.label!r}")
        if self.until is not None and not callable(self.until):
            raise TypeError(f"a phase's until is None or until(elapsed, q, qd) -> bool, got {self.until!r}")
        if self.clock is not None:
            object.__setattr__(self, "clock", _checks.finite_scalar(self.clock, "phase clock"))


#: The most samples a run may have (about 23 days at 2 ms; its record would not fit in memory).
MAX_SAMPLES = 10**9


def whole_steps(duration: float, dt: float, what: str = "duration") -> int:
    """Number of samples in ``duration``, which must be a whole multiple of ``dt`` (to 1e-9 relative).

    Parameters
    ----------
    duration, dt : float
        [s].
    what : str
        The quantity's name, for the message.

    Returns
    -------
    int

    Raises
    ------
    ConfigurationError
        A negative or non-finite duration, or one that is not a whole multiple of dt.
    """
    duration = _checks.finite_scalar(duration, what, nonnegative=True)
    dt = _checks.finite_scalar(dt, "dt", positive=True)
    if not duration / dt < MAX_SAMPLES:
        raise ConfigurationError(f"{what} {duration} s is more than {MAX_SAMPLES:.0e} samples of dt = {dt} s")
    steps = round(duration / dt)
    if abs(steps * dt - duration) > 1e-9 * max(1.0, duration):
        raise ConfigurationError(f"{what} {duration} s is not a whole number of samples of dt = {dt} s")
    return steps


class _Basic(Controller):
    """A controller of one's own that lacks some of :class:`Controller`'s methods (``measure``,
    ``mode``, ``compiled_form``): the defaults stand in for those (see BasicController)."""

    def __init__(self, controller):
        self.inner = controller
        self.arm, self.dt, self.reference_names = controller.arm, controller.dt, tuple(controller.reference_names)
        for name in ("measure", "mode"):  # the ones it has are its own
            own = getattr(controller, name, None)
            if callable(own):
                setattr(self, name, own)

    def initial_state(self, t, q, qd):
        return self.inner.initial_state(t, q, qd)

    def step(self, state, t, q, qd):
        return self.inner.step(state, t, q, qd)

    def desired(self, state, t):
        return self.inner.desired(state, t)


def brake_command(brakes, count: int, what: str) -> tuple:
    """A brake command as a tuple of ``count`` bools, or ConfigurationError naming ``what``.

    Entries must be bools (NumPy's too) or the integers 0 and 1; ``("n", "o")`` or ``(0.5,)`` is
    refused rather than read as a truth value.
    """
    try:
        entries = tuple(brakes)
    except TypeError:
        raise ConfigurationError(f"{what}: brakes must be a sequence of {count} bools, got {brakes!r}") from None
    if len(entries) != count:
        raise ConfigurationError(f"{what}: brakes needs one entry per passive joint ({count}), got {len(entries)}")
    for value in entries:
        if not (isinstance(value, (bool, np.bool_)) or (isinstance(value, (int, np.integer)) and value in (0, 1))):
            raise ConfigurationError(f"{what}: a brake command is True (engaged) or False, got {value!r}")
    return tuple(bool(v) for v in entries)


def plan_of(phases, arm: Arm, dt: float) -> list:
    """The run's phases checked against the arm and the period, with their sample counts.

    Parameters
    ----------
    phases : sequence of Phase
    arm : Arm
    dt : float
        [s], positive and finite.

    Returns
    -------
    list of (int, Phase)
        The brake commands as tuples of bool, a controller without ``measure``/``mode`` adapted.

    Raises
    ------
    ConfigurationError
        No phases, a bad period, brake command, controller, or duration.
    """
    if isinstance(dt, bool) or not isinstance(dt, (int, float)) or not (math.isfinite(dt) and dt > 0):
        raise ConfigurationError(f"dt must be positive and finite [s], got {dt!r}")
    try:
        phases = list(phases)
    except TypeError:
        raise ConfigurationError(f"phases must be a sequence of Phase, got {type(phases).__name__}") from None
    if not phases:
        raise ConfigurationError("a run needs at least one phase")
    plan = []
    for phase in phases:
        if not isinstance(phase, Phase):
            raise ConfigurationError(f"phases must be Phase objects, got {type(phase).__name__}")
        what = f"phase {phase.label!r}"
        controller = phase.controller
        if not _checks.conforms(controller, Controller):
            if not _checks.conforms(controller, BasicController):
                raise ConfigurationError(f"{what}: the controller must have arm, dt, reference_names, initial_state, "
                                         f"step and desired (passivearm.sim.protocols.Controller)")
            controller = _Basic(controller)
        if abs(controller.dt - dt) > 1e-12:
            raise ConfigurationError(f"{what}: the controller samples at {controller.dt} s, the loop at {dt} s")
        brakes = brake_command(phase.brakes, len(arm.passive), what)
        steps = whole_steps(phase.duration, dt, f"{what} duration")
        plan.append((steps, dataclasses.replace(phase, controller=controller, brakes=brakes)))
    return plan


class Command(NamedTuple):
    """What the cycle decided at one sample: the torque to write and what the record keeps."""

    tau: list
    state: Any
    measure: float


class ControlCycle:
    """The controller computer's side of each sample: the stages between the read and the write.

    Not thread-safe: one per run.

    Parameters
    ----------
    arm : Arm
        The controller's model (joint counts, the motors' efforts).
    dt : float
        The period [s].
    supervisor : Supervisor or None
        Checks the readings and the commands (None: unsupervised).
    observer : VelocityObserver or None
        Velocities from the model-based observer instead of those read.
    period_tolerance : float or None
        The largest lateness of a sample as a fraction of the period (hardware clocks).
    """

    def __init__(self, arm: Arm, dt: float, supervisor: Supervisor | None = None, observer=None,
                 period_tolerance: float | None = None):
        self.arm, self.dt = arm, float(dt)
        self.supervisor, self.observer = supervisor, observer
        self.late_limit = None if period_tolerance is None else period_tolerance * self.dt
        self._effort = arm.limits.effort[list(arm.active)].tolist()
        self._mode = None

    def begin_phase(self) -> None:
        """A mode switch: the supervisor watches the new controlled set afresh."""
        if self.supervisor is not None:
            self.supervisor.reset_phase()
        self._mode = None

    def read(self, t: float, reading, brakes, lateness: float):
        """The reading checked (copied, shape, type), the observer's velocities, the supervisor's checks.

        Returns
        -------
        (q, qd) of (n,) ndarray, or Stop
        """
        q, qd, problem = _reading(reading, self.arm.n)
        if problem is not None:
            return fault_stop(FaultRecord(float(t), "bad reading", None, math.nan, problem))
        if self.observer is not None:
            qd = self.observer.update(q)[1]
        if self.late_limit is not None and lateness > self.late_limit:
            return fault_stop(FaultRecord(float(t), "period overrun", None, lateness,
                                          f"the sample started {lateness * 1e3:.2f} ms late (more than "
                                          f"{self.late_limit * 1e3:.2f} ms, {self.late_limit / self.dt:g} of the period)"))
        if self.supervisor is not None:
            fault = self.supervisor.check_reading(t, q, qd, brakes)
            if fault:
                return fault_stop(fault)
        return q, qd

    def start(self, controller: Controller, t: float, q, qd):
        """The phase's controller state, or a Stop if it cannot start."""
        try:
            return controller.initial_state(t, q, qd)
        except (ValueError, ArithmeticError) as exc:
            return Stop(StopKind.CONTROLLER, stop_reason(f"the controller could not start at t = {t:.3f} s ({exc})"))

    def control(self, controller: Controller, state, t: float, q, qd, clock: float | None = None):
        """The controller's step at ``clock`` (default ``t``, the run's time) and the checks of its command.

        Returns
        -------
        Command or Stop
        """
        try:
            tau, state = controller.step(state, t if clock is None else clock, q, qd)
        except DynamicSingularityError as exc:
            where = np.round(np.asarray(exc.q if exc.q else q, dtype=float), 4).tolist()
            return Stop(StopKind.SINGULAR, stop_reason(f"at a dynamic singular point at t = {t:.3f} s, q = {where} rad "
                                                       f"(singularity measure {exc.measure:.2g})"))
        except (ValueError, ArithmeticError) as exc:  # a reading the controller cannot use (unsupervised)
            return Stop(StopKind.CONTROLLER, stop_reason(f"the controller failed at t = {t:.3f} s ({exc})"))
        measure = controller.measure(state)
        if self.supervisor is not None:
            mode = controller.mode(state)
            if mode != self._mode:  # a switching controller changed its controlled set
                self.supervisor.reset_phase()
                self._mode = mode
            fault = self.supervisor.check_command(t, tau, measure)
            if fault:
                return fault_stop(fault)
        try:
            tau = [float(v) for v in tau]
        except (TypeError, ValueError):
            return Stop(StopKind.CONTROLLER, stop_reason(f"the controller asked a torque that is not numbers at "
                                                         f"t = {t:.3f} s ({tau!r})"))
        if len(tau) != self.arm.r:
            return Stop(StopKind.CONTROLLER, stop_reason(f"the controller asked {len(tau)} torques at t = {t:.3f} s, "
                                                         f"the arm has {self.arm.r} motors"))
        if not math.isfinite(sum(tau)):  # never to the drives, supervised or not
            return Stop(StopKind.CONTROLLER, stop_reason(f"the controller asked a non-finite torque at t = {t:.3f} s "
                                                         f"({tau})"))
        return Command(tau, state, measure)

    def commanded(self, tau: list, brakes) -> None:
        """After the write: the observer and the supervisor's model learn the command (at the efforts)."""
        if self.observer is None and self.supervisor is None:
            return
        clamped = [min(max(v, -e), e) for v, e in zip(tau, self._effort)]
        if self.observer is not None:
            self.observer.hold(clamped, brakes)
        if self.supervisor is not None:
            self.supervisor.advance_model(clamped, brakes)


def _reading(reading, n: int):
    """``(q, qd, problem)``: copies of a reading as float arrays, or the problem with it."""
    try:
        q, qd = reading
        return _checks.shaped(q, n, "the reading q").copy(), _checks.shaped(qd, n, "the reading qd").copy(), None
    except ConfigurationError as exc:
        return None, None, str(exc)
    except (TypeError, ValueError):
        return None, None, f"the driver's read() gave {type(reading).__name__}, not (q, qd)"


class Recorder:
    """What a driver keeps of each sample (subclassed by the simulator, which also knows the truth)."""

    def begin(self, t: float, phase: Phase) -> None:
        """A phase begins at ``t`` [s]."""

    def sample(self, t, q, qd, command: Command, phase: int, brakes, ref, lateness) -> None:
        """One sample that ran: the reading, the command, the phase, its reference, the lateness."""


class Outcome(NamedTuple):
    """How :func:`drive` ended: the stop (None when every phase ran), the samples run, the last
    phase's index, controller and controller state, and that controller's time less the run's [s]."""

    stop: Stop | None
    samples: int
    phase: int
    controller: Any
    state: Any
    shift: float = 0.0


def drive(io: ArmIO, cycle: ControlCycle, plan: list, recorder: Recorder, watchdog=NO_WATCHDOG) -> Outcome:
    """Run ``plan`` over ``io``, one sample every ``cycle.dt`` from the clock's time at the call.

    Never raises for what happens during the run: an exception from the driver, a stop the arm
    raises (:class:`~passivearm.sim.stops.ArmStopped`), a clock fault, a call the ``watchdog``
    (:class:`~passivearm.sim.watchdog.Watchdog`) found hung, Ctrl-C or a signal the caller turned
    into :class:`Interrupted` is the returned Stop. The caller makes the arm safe (:func:`safe_stop`).
    """
    k, p, controller, state, dt, shift, dog = 0, 0, None, None, cycle.dt, 0.0, watchdog
    try:
        clock = LoopClock(io, dt, dog)
        start = clock.start
        for p, (steps, phase) in enumerate(plan):
            cycle.begin_phase()
            recorder.begin(k * dt, phase)
            controller, state, phase_start, names = phase.controller, None, k * dt, phase.controller.reference_names
            shift = 0.0 if phase.clock is None else phase.clock - k * dt  # the controller's time less the run's
            for step in range(steps):
                t = k * dt
                lateness = clock.wait(start + t)
                if step == 0:  # brakes switch at the phase's first sample instant, before it is read
                    dog.enter("set_brakes()")
                    io.set_brakes(phase.brakes)
                dog.enter("read()")
                raw = io.read()
                dog.enter("the controller")
                reading = cycle.read(t, raw, phase.brakes, lateness)
                if isinstance(reading, Stop):
                    return Outcome(reading, k, p, controller, state)
                if step == 0:
                    state = cycle.start(controller, t + shift, *reading)
                    if isinstance(state, Stop):
                        return Outcome(state, k, p, controller, None)
                elif phase.until is not None and phase.until(t - phase_start, *reading):
                    break  # the phase's end test (e.g. a passive joint settled): next phase at this instant
                ref = controller.desired(state, t + shift) if names else None
                command = cycle.control(controller, state, t, *reading, clock=t + shift)
                if isinstance(command, Stop):
                    return Outcome(command, k, p, controller, state)
                dog.enter("write_torques()")
                io.write_torques(command.tau)
                dog.enter("the controller")
                cycle.commanded(command.tau, phase.brakes)
                recorder.sample(t, *reading, command, p, phase.brakes, ref, lateness)
                state = command.state
                k += 1
        clock.wait(start + k * dt)
        dog.idle()
        return Outcome(None, k, p, controller, state, shift)
    except WatchdogTripped as exc:
        return Outcome(_hung(exc, k * dt), k, p, controller, state)
    except ClockError as exc:
        return Outcome(Stop(StopKind.DRIVER, stop_reason(f"{exc} at t = {k * dt:.3f} s"), lateness=exc.lateness), k, p,
                       controller, state)
    except (KeyboardInterrupt, Interrupted) as exc:
        stop = interrupted(exc, f"at t = {k * dt:.3f} s")
        if dog.hang is not None:  # the signal ended a hung call: both are the record's
            hung = _hung(dog.tripped(), k * dt)
            stop = dataclasses.replace(stop, reason=f"{hung.reason.removesuffix(f'; {SAFE_STATE}')}; then {stop.reason}")
        return Outcome(stop, k, p, controller, state)
    except Exception as exc:  # whatever fails, the arm must end braked
        if dog.hang is not None:  # a hung call that ended in an exception: the hang is what happened
            return Outcome(_hung(dog.tripped(), k * dt), k, p, controller, state)
        if isinstance(exc, ArmStopped):
            return Outcome(Stop(exc.kind, stop_reason(exc.what)), k, p, controller, state)
        return Outcome(Stop(StopKind.DRIVER, stop_reason(f"{type(exc).__name__} at t = {k * dt:.3f} s: {exc}")), k, p,
                       controller, state)


def _hung(exc: WatchdogTripped, t: float) -> Stop:
    """The stop of a call the watchdog found hung at run time ``t`` [s]."""
    hint = " (the driver's clock may have stalled)" if exc.hang.call == "wait_until()" else ""
    return Stop(StopKind.WATCHDOG, stop_reason(f"at t = {t:.3f} s {exc.what()}{hint}"), hang=exc.hang)


def interrupted(exc: BaseException, when: str) -> Stop:
    """The stop of Ctrl-C (``KeyboardInterrupt``) or a termination signal (:class:`Interrupted`), with its number."""
    signum = exc.signum if isinstance(exc, Interrupted) else int(signal.SIGINT)
    what = "interrupted" if isinstance(exc, KeyboardInterrupt) else f"interrupted by {exc.name}"
    return Stop(StopKind.INTERRUPTED, stop_reason(f"{what} {when}"), signal=signum)


#: The latest a sample may start, in periods, supervised or not: the samples a later one would
#: have to catch up on would run back to back, with no time between them.
MAX_LATE_PERIODS = 5.0


class LoopClock:
    """The driver's clock as the loop keeps it: the run's start, each sample's wait and lateness,
    and clock faults named as they are -- a clock that went back, one that stalled, one that
    jumped forward, a loop that fell behind its clock -- measured against the computer's own
    clock (:data:`passivearm.sim.watchdog.monotonic`).

    Parameters
    ----------
    io : ArmIO
    dt : float
        The period [s].
    watchdog : Watchdog or Unwatched
        Told of each wait and clock reading.
    """

    def __init__(self, io: ArmIO, dt: float, watchdog=NO_WATCHDOG):
        self.io, self.dt, self.dog = io, dt, watchdog
        self.late_limit = MAX_LATE_PERIODS * dt
        watchdog.enter("now()")
        self.start = self.last = _now(io.now())
        self.wall = monotonic()

    def wait(self, scheduled: float) -> float:
        """Wait for a sample instant; how late it started [s]. A clock fault is a ClockError."""
        dog, last = self.dog, self.last
        dog.enter("wait_until()", scheduled - last if scheduled > last else 0.0)
        self.io.wait_until(scheduled)
        dog.enter("now()")
        now = self.io.now()
        if type(now) is not float or not now - now == 0.0:  # the usual float checked in one line, else in full
            now = _now(now)
        wall, before = monotonic(), self.wall
        self.last, self.wall = now, wall
        if now < scheduled - 1e-9 * (scheduled if scheduled > 1.0 else 1.0):
            if now < last:
                raise ClockError(f"the clock went back by {last - now:.6f} s: it read {last:.6f} s, then {now:.6f} s "
                                 f"(waiting for {scheduled:.6f} s)")
            if now == last and wall - before > self.dt:
                raise ClockError(f"the clock stalled: it read {now:.6f} s twice, {(wall - before) * 1e3:.1f} ms apart "
                                 f"on the computer's clock (waiting for {scheduled:.6f} s)")
            raise ClockError(f"wait_until({scheduled:.6f}) returned at {now:.6f} s, before the instant it was given")
        late = now - scheduled if now > scheduled else 0.0
        if late > self.late_limit:
            advanced, elapsed = now - last, wall - before
            if advanced - elapsed > self.dt:
                raise ClockError(f"the clock jumped forward by {advanced - elapsed:.3f} s (it advanced {advanced:.3f} s "
                                 f"while the computer's clock advanced {elapsed:.3f} s)", late)
            raise ClockError(f"the sample started {late * 1e3:.1f} ms late ({late / self.dt:.1f} periods): the loop fell "
                             f"behind its clock, and the samples it missed would run back to back", late)
        return late


def _now(now) -> float:
    """A clock reading as a finite float, or ClockError."""
    if isinstance(now, bool) or not isinstance(now, (int, float, np.floating, np.integer)) or not math.isfinite(now):
        raise ClockError(f"the clock reads {now!r}")
    return float(now)


class ClockError(RuntimeError):
    """The driver's clock is not finite, went back, stalled or jumped forward; ``lateness`` is how
    late the sample it stopped started [s], where it started late."""

    def __init__(self, what: str, lateness: float | None = None):
        super().__init__(what)
        self.lateness = lateness


def safe_stop(io: ArmIO, arm: Arm) -> list:
    """Motors off and every brake engaged, each attempted (twice) even if the other fails.

    Parameters
    ----------
    io : ArmIO
    arm : Arm
        Its motor and brake counts.

    Returns
    -------
    list of str
        What failed (empty when both commands went through).
    """
    failures = []
    for call, value in ((io.write_torques, [0.0] * arm.r), (io.set_brakes, (True,) * len(arm.passive))):
        for attempt in range(2):  # a bus that failed once may answer the second time
            try:
                call(value)
                break
            except BaseException as exc:  # noqa: BLE001 - the other command must still be tried, the record kept
                if attempt:
                    failures.append(f"{call.__name__} failed in the stop ({type(exc).__name__}: {exc})")
    return failures


def supervisor_for(arm: Arm, dt: float, supervision) -> Supervisor | None:
    """The supervisor of a run on ``arm`` (the controller's model), None without ``supervision``:
    where the arm has dry friction its prediction steps the model as the native plant does
    (:func:`~passivearm.sim.plant.model_step`), so friction that sticks is not a model mismatch."""
    if supervision is None:
        return None
    return Supervisor(arm, dt, supervision, step=model_step(arm, dt) if np.any(arm.coulomb) else None)
