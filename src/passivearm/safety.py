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

import dataclasses

from . import _checks
from ._signals import Interrupted, signals_raise
from .errors import ConfigurationError
from .models.base import Arm
from .sim.cycle import ControlCycle, drive, interrupted, plan_of, safe_stop, supervisor_for
from .sim.loop import DEFAULT_DT, DEFAULT_SUPERVISION
from .sim.observer import VelocityObserver
from .sim.protocols import ArmIO
from .sim.record import RunRecord
from .sim.result import SimulationResult
from .sim.simulated_arm import SimulatedArm
from .sim.stops import SAFE_STATE, Stop, StopKind
from .supervisor import FaultRecord, Supervision, Supervisor

__all__ = ["ArmIO", "FaultRecord", "LoopRecord", "SimulatedArm", "Supervision", "Supervisor", "run_loop"]

#: The record of a :func:`run_loop` run: a :class:`~passivearm.sim.SimulationResult` of the readings
#: (with ``lateness`` and ``timing``), so a hardware log and a simulation compare the same way.
LoopRecord = SimulationResult



def run_loop(io: ArmIO, arm: Arm, phases, *, dt: float = DEFAULT_DT,
             supervision: Supervision | None = DEFAULT_SUPERVISION, observer: VelocityObserver | None = None) -> SimulationResult:
    """Run ``phases`` at a fixed period ``dt`` over ``io`` with a supervisor; always end braked.

    The sample cycle is the simulator's (:func:`passivearm.sim.cycle.drive`): over
    ``SimulatedArm(plant, q0, sensors=, actuator=, seed=, faults=)`` this is, sample for sample,
    ``simulate(plant, phases, q0, sensors=, actuator=, seed=, faults=)``. Every way out -- the
    end, a fault, a singular point, an exception in a driver call, a wrong reading (shape, type),
    a clock that is not finite or goes back, Ctrl-C, SIGTERM or SIGHUP -- writes zero torque and
    then engages every brake (each attempted even if the other fails), and returns the record.
    A termination signal is reported in ``record.signal``: exit with ``128 + record.signal``
    after it (as ``passivearm`` does), so that a scheduler sees the run ended as it asked.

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
        The supervisor's thresholds (``period_tolerance`` for the loop's own timing).
    observer : VelocityObserver, optional
        Velocities from the model-based observer (:mod:`passivearm.sim.observer`) instead of
        those ``io.read`` gives: it is told every torque written and brake command. The record
        holds the observer's velocities.

    Returns
    -------
    SimulationResult
        The readings, torques and brake commands of every sample run, each sample's lateness
        (``timing``); ``stopped`` is None only for a run that did what was asked, and says so when
        the stop itself failed (the brakes may then not be engaged).
    """
    if not _checks.conforms(io, ArmIO):
        raise ConfigurationError(f"io must provide read, write_torques, set_brakes, now and wait_until; got {type(io).__name__}")
    if not isinstance(arm, Arm):
        raise ConfigurationError(f"arm must be the controller's model (an Arm), got {type(arm).__name__}")
    plan = plan_of(phases, arm, dt)
    if observer is not None:
        if not isinstance(observer, VelocityObserver):
            raise ConfigurationError(f"observer must be a VelocityObserver, got {type(observer).__name__}")
        observer.restart()
    supervisor = supervisor_for(arm, dt, supervision)
    cycle = ControlCycle(arm, dt, supervisor, observer, None if supervision is None else supervision.period_tolerance)
    record = RunRecord(arm, dt, plan)
    stop, failures = None, []
    with signals_raise() as received:
        try:
            stop = drive(io, cycle, plan, record).stop
        except (KeyboardInterrupt, Interrupted) as exc:  # a signal in the instant the loop returned
            stop = interrupted(exc, "at the end of the run")
        finally:
            received.hold()  # a signal now waits: the stop must not be cut short
            failures = safe_stop(io, arm)
    number = stop.signal if stop is not None and stop.signal is not None else received.first
    if failures:
        what = stop.reason.removesuffix(f"; {SAFE_STATE}") if stop is not None else "the run ended"
        stop = dataclasses.replace(stop or Stop(StopKind.DRIVER, ""),
                                   reason=f"{what}; the stop failed: {'; '.join(failures)}; the brakes may not be engaged")
    return record.result(stop, signal=number, timed=True)
