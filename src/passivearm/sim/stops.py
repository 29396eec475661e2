"""How a run ends early: one vocabulary for the simulator, the compiled engine and the hardware loop.

Every early end engages every brake and cuts the motors on the sample it is decided; its reason
for people is built here, once (:func:`stop_reason`), and its kind for programs is a
:class:`StopKind`.
"""

from __future__ import annotations

import dataclasses
import enum

#: What every stop did to the arm (the end of every reason).
SAFE_STATE = "brakes engaged, motors off"


class StopKind(enum.StrEnum):
    """What stopped a run (the value is what :attr:`SimulationResult.stop_kind` holds).

    ``SINGULAR`` a dynamic singular point (the law's guard, or the measure changed sign);
    ``FAULT`` a fault the supervisor detected; ``LIMIT`` the true state left a position or
    velocity limit (simulation); ``DIVERGED`` the simulated motion stopped being finite;
    ``CONTROLLER`` the controller could not give a finite torque; ``DRIVER`` the arm's driver
    (:class:`~passivearm.sim.protocols.ArmIO`) raised or its clock failed (went back, stalled,
    jumped forward); ``WATCHDOG`` a driver call or the loop's own computation hung past the
    watchdog's bound (:mod:`passivearm.sim.watchdog`); ``INTERRUPTED`` Ctrl-C or a termination
    signal.
    """

    SINGULAR = "singular"
    FAULT = "fault"
    LIMIT = "limit"
    DIVERGED = "diverged"
    CONTROLLER = "controller"
    DRIVER = "driver"
    INTERRUPTED = "interrupted"
    WATCHDOG = "watchdog"


def stop_reason(what: str) -> str:
    """The reason of a stop for people: what happened, then what the stop did to the arm.

    Parameters
    ----------
    what : str
        What happened, e.g. ``"the controller failed at t = 0.300 s (...)"``.

    Returns
    -------
    str
    """
    return f"{what}; {SAFE_STATE}"


@dataclasses.dataclass(frozen=True)
class Stop:
    """An early end of a run.

    Attributes
    ----------
    kind : StopKind
    reason : str
        For people (ends with :data:`SAFE_STATE`).
    fault : FaultRecord or None
        The supervisor's record, for a detected fault.
    signal : int or None
        The signal that interrupted the run (``SIGINT`` for Ctrl-C), for an interruption.
    lateness : float or None
        How late the sample the run stopped at started [s], for a stop on the loop's timing (a
        period overrun, a clock that jumped forward): that sample counts in the run's timing.
    hang : Hang or None
        The call the watchdog found hung (:class:`~passivearm.sim.watchdog.Hang`).
    """

    kind: StopKind
    reason: str
    fault: object = None
    signal: int | None = None
    lateness: float | None = None
    hang: object = None


def fault_stop(fault) -> Stop:
    """The stop of a fault the supervisor recorded (a :class:`~passivearm.supervisor.FaultRecord`):
    a singular point crossed between samples is a ``SINGULAR`` stop, any other fault a ``FAULT``
    one; its reason is the record's sentence (every driver and the compiled engine alike).

    Parameters
    ----------
    fault : FaultRecord

    Returns
    -------
    Stop
    """
    kind = StopKind.SINGULAR if fault.kind == "singular point crossed" else StopKind.FAULT
    return Stop(kind, stop_reason(str(fault)), fault, lateness=fault.value if fault.kind == "period overrun" else None)


class ArmStopped(Exception):
    """Raised by an :class:`~passivearm.sim.protocols.ArmIO` whose arm can no longer go on (the
    simulated motion diverged or left a limit; on hardware a drive that tripped): the loop stops
    with ``kind`` and ``what`` as it does for its own stops.

    Parameters
    ----------
    kind : StopKind
    what : str
        What happened (the loop appends :data:`SAFE_STATE`).
    """

    def __init__(self, kind: StopKind, what: str):
        super().__init__(what)
        self.kind, self.what = StopKind(kind), what
