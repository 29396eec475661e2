"""Running a controller on an arm, simulated or real, so that every way out engages the brakes.

:class:`ArmIO` is what the loop needs of an arm: read the encoders, write torques, set brakes, a
clock. :func:`run_loop` runs phases (controller + brake command, as :func:`passivearm.sim.simulate`
takes them) at a fixed period over any ``ArmIO``, with the :class:`~passivearm.supervisor.Supervisor`
checking every sample. A fault, an exception anywhere, or Ctrl-C ends the run the same way: every
brake engaged, the motors at zero torque, and the record of what happened until then returned.
:class:`SimulatedArm` puts the simulator behind the same interface, so that the code that will
drive the hardware is the code that was tested.
"""

from __future__ import annotations

import contextlib
import dataclasses
import gc
import warnings

import numpy as np

from . import _checks
from ._signals import Interrupted, signals_raise
from .errors import ConfigurationError
from .models.base import Arm
from .sim.cycle import ControlCycle, drive, interrupted, plan_of, safe_stop, supervisor_for
from .sim.loop import DEFAULT_DT, DEFAULT_SUPERVISION, check_length
from .sim.observer import VelocityObserver
from .sim.protocols import ArmIO
from .sim.record import RunRecord
from .sim.result import SimulationResult
from .sim.simulated_arm import SimulatedArm
from .sim.stops import SAFE_STATE, Stop, StopKind
from .sim.watchdog import NO_WATCHDOG, Watchdog
from .supervisor import FaultRecord, Supervision, Supervisor

__all__ = ["ArmIO", "FaultRecord", "LoopRecord", "SafetyWarning", "SimulatedArm", "Supervision", "Supervisor", "run_loop"]

#: The record of a :func:`run_loop` run: a :class:`~passivearm.sim.SimulationResult` of the readings
#: (with ``lateness`` and ``timing``), so a hardware log and a simulation compare the same way.
LoopRecord = SimulationResult



class SafetyWarning(UserWarning):
    """What a run on hardware should know before it starts (a driver without ``emergency_stop``)."""


def run_loop(io: ArmIO, arm: Arm, phases, *, dt: float = DEFAULT_DT,
             supervision: Supervision | None = DEFAULT_SUPERVISION, observer: VelocityObserver | None = None,
             record_to=None) -> SimulationResult:
    """Run ``phases`` at a fixed period ``dt`` over ``io`` with a supervisor; always end braked.

    The sample cycle is the simulator's (:func:`passivearm.sim.cycle.drive`): over
    ``SimulatedArm(plant, q0, ...)`` this is, sample for sample, ``simulate(plant, phases, q0, ...)``.
    Every way out -- the end, a fault, a singular point, a driver call that raised or hung, a
    wrong reading, a clock fault (back, stalled, jumped forward, a sample more than
    :data:`~passivearm.sim.cycle.MAX_LATE_PERIODS` periods late), Ctrl-C, SIGTERM or SIGHUP --
    writes zero torque and then engages every brake (each attempted even if the other fails), and
    returns the record; exit with ``128 + record.signal`` after a signal (as ``passivearm`` does).
    A call that runs ``supervision.watchdog`` periods past its due makes the watchdog
    (:mod:`passivearm.sim.watchdog`) call ``io.emergency_stop()`` from its own thread; a driver
    without one is warned of at start (:class:`SafetyWarning`). The garbage collector is kept out.

    Parameters
    ----------
    io : ArmIO
        The arm (hardware drivers or :class:`SimulatedArm`).
    arm : Arm
        The controller's model (joint order, limits for the supervisor).
    phases : sequence of passivearm.sim.Phase
        Controller, brake command and duration of each mode, as for ``simulate`` (checked before
        the first sample).
    dt : float
        Loop period [s].
    supervision : Supervision or None
        The supervisor's thresholds (``period_tolerance``, ``watchdog`` for the loop's timing and
        hung calls); None runs without them (the clock's faults still stop the run).
    observer : VelocityObserver, optional
        Velocities from the model-based observer (:mod:`passivearm.sim.observer`) instead of
        those ``io.read`` gives: it is told every torque written and brake command. The record
        holds the observer's velocities.
    record_to : str or pathlib.Path, optional
        A CSV file (the schema of :meth:`SimulationResult.to_csv`) written as the run goes, renamed
        into place when it ends: memory stays bounded, and the record returned holds the last few
        thousand samples (its ``timing`` the whole run's). Without it a run may have at most
        :data:`~passivearm.sim.loop.MAX_SAMPLES` samples.

    Returns
    -------
    SimulationResult
        The readings, torques and brake commands of every sample run, each sample's lateness
        (``timing``); ``stopped`` is None only for a run that did what was asked, and says so when
        the stop itself failed (which of the torque and the brakes is then not known to be safe).
    """
    if not _checks.conforms(io, ArmIO):
        raise ConfigurationError(f"io must provide read, write_torques, set_brakes, now and wait_until; got {type(io).__name__}")
    if not isinstance(arm, Arm):
        raise ConfigurationError(f"arm must be the controller's model (an Arm), got {type(arm).__name__}")
    plan = plan_of(phases, arm, dt)
    total = sum(steps for steps, _ in plan)
    if record_to is None:
        check_length(total, dt, "; or record it to a file as it runs (run_loop(record_to=...))")
    _restart(observer)
    supervisor = supervisor_for(arm, dt, supervision)
    cycle = ControlCycle(arm, dt, supervisor, observer, None if supervision is None else supervision.period_tolerance)
    record = RunRecord(arm, dt, plan, total=total, path=record_to)
    prime(plan, arm)
    emergency_stop, watchdog = _watchdog_for(io, supervision, dt)
    stop, failures = None, []
    with signals_raise() as received, watchdog as dog, _collector_off():
        try:
            stop = drive(io, cycle, plan, record, dog).stop
        except (KeyboardInterrupt, Interrupted) as exc:  # a signal in the instant the loop returned
            stop = interrupted(exc, "at the end of the run")
        finally:
            received.hold()  # a signal now waits: the stop must not be cut short
            failures = safe_stop(io, arm)
            if failures and emergency_stop is not None:
                failures = _last_resort(emergency_stop, failures)
    number = stop.signal if stop is not None and stop.signal is not None else received.first
    if failures:
        what = stop.reason.removesuffix(f"; {SAFE_STATE}") if stop is not None else "the run ended"
        stop = dataclasses.replace(stop or Stop(StopKind.DRIVER, ""), reason=f"{what}; {stop_failed(failures)}")
    return record.result(stop, signal=number, timed=True)


def _restart(observer) -> None:
    """A run's observer checked and started afresh (None: no observer)."""
    if observer is not None:
        if not isinstance(observer, VelocityObserver):
            raise ConfigurationError(f"observer must be a VelocityObserver, got {type(observer).__name__}")
        observer.restart()


def prime(plan, arm: Arm) -> None:
    """Each phase's controller run once on the model at its home posture before the first sample,
    its result dropped (a controller's step is a query: it changes nothing), so that what it
    loads or compiles on first use (the law's kernels, a reference's tables) costs nothing at the
    phase's start on the arm -- where a brake is released and a stall is the watchdog's."""
    q, qd = arm.limits.home(), np.zeros(arm.n)
    for _, phase in plan:
        controller = phase.controller
        try:
            state = controller.initial_state(0.0, q, qd)
            controller.desired(state, 0.0)
            controller.step(state, 0.0, q, qd)
        except Exception:  # noqa: BLE001 - a posture this controller cannot serve is the run's to meet, not the priming's
            continue


def _watchdog_for(io, supervision, dt: float):
    """``(emergency_stop or None, the run's watchdog as a context manager)``; a driver without an
    emergency stop is warned of (a simulated arm is not watched: its clock is not the computer's)."""
    emergency_stop = getattr(io, "emergency_stop", None)  # optional (ArmIO)
    emergency_stop = emergency_stop if callable(emergency_stop) else None
    simulated = getattr(io, "simulated", False) is True
    if not simulated and emergency_stop is None:
        warnings.warn(f"{type(io).__name__} has no emergency_stop(): nothing can stop the arm while a driver call "
                      f"hangs (a hardware watchdog must: the drives' communication timeout)", SafetyWarning,
                      stacklevel=3)
    if supervision is None or supervision.watchdog is None or simulated:
        return emergency_stop, contextlib.nullcontext(NO_WATCHDOG)
    return emergency_stop, Watchdog(emergency_stop, supervision.watchdog * dt)


@contextlib.contextmanager
def _collector_off():
    """The garbage collector kept out of the block (a collection pauses the loop for milliseconds;
    nothing the loop allocates per sample forms reference cycles), restored on every way out."""
    collecting = gc.isenabled()
    gc.collect()
    gc.disable()
    try:
        yield
    finally:
        if collecting:
            gc.enable()


def _last_resort(emergency_stop, failures: list) -> list:
    """The driver's emergency stop after a safe stop that failed: the failures, or none once it went through."""
    try:
        emergency_stop()
    except BaseException as exc:  # noqa: BLE001 - the record keeps what failed
        return [*failures, f"emergency_stop failed too ({type(exc).__name__}: {exc})"]
    return []


def stop_failed(failures: list) -> str:
    """What a stop that failed leaves the arm in, for people: which of the motors and the brakes
    is known to be safe (``failures`` as :func:`~passivearm.sim.cycle.safe_stop` gives them)."""
    torque = not any(line.startswith("write_torques") for line in failures)
    brakes = not any(line.startswith("set_brakes") for line in failures)
    state = ", ".join(("motors off" if torque else "the motors may still hold their last torque",
                       "brakes engaged" if brakes else "the brakes may not be engaged"))
    return f"the stop failed: {'; '.join(failures)}; {state}"
