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
import math
from typing import Protocol, runtime_checkable

import numpy as np

from .errors import ConfigurationError, DynamicSingularityError
from .models.base import Arm
from .sim.faults import FaultSchedule
from .sim.loop import DEFAULT_DT, DEFAULT_SUPERVISION, whole_steps
from .sim.observer import VelocityObserver
from .sim.sensors import IDEAL_ACTUATOR, IDEAL_SENSORS, Sensing
from .supervisor import FaultRecord, Supervision, Supervisor

__all__ = ["ArmIO", "LoopRecord", "SimulatedArm", "Supervision", "Supervisor", "run_loop"]


@runtime_checkable
class ArmIO(Protocol):
    """The arm as the loop sees it (your drivers, or :class:`SimulatedArm`): implement these five methods."""

    def read(self) -> tuple[np.ndarray, np.ndarray]:
        """The encoders now.

        Returns
        -------
        q, qd : (n,) ndarray
            Positions [rad or m] and velocities, order of ``arm.joints``.
        """

    def write_torques(self, tau) -> None:
        """Command the motors.

        Parameters
        ----------
        tau : (r,) array_like
            Torques in the order of ``arm.active`` [N m or N]; always finite (the loop checks).
        """

    def set_brakes(self, engaged) -> None:
        """Command the brakes.

        Parameters
        ----------
        engaged : sequence of bool
            One per passive joint, order of ``arm.passive`` (True: engaged).
        """

    def now(self) -> float:
        """A monotonic clock.

        Returns
        -------
        float
            [s].
        """

    def wait_until(self, t: float) -> None:
        """Return at (or as soon as possible after) clock time ``t``.

        Parameters
        ----------
        t : float
            [s].
        """


@dataclasses.dataclass(frozen=True)
class LoopRecord:
    """What a run of :func:`run_loop` did, sample by sample, until it ended.

    Attributes
    ----------
    t : (N,) ndarray
        Scheduled sample instants from the start [s].
    q, qd : (N, n) ndarray
        Readings.
    tau : (N, r) ndarray
        Torques written.
    brakes : (N, n - r) ndarray of bool
        Brake commands.
    lateness : (N,) ndarray
        How late each sample started after its scheduled instant [s].
    stopped : str or None
        Why the run ended early (a fault, a singular point, an exception, an interruption).
    faults : tuple of FaultRecord
        Faults the supervisor detected.
    interrupted : bool
        Ended by Ctrl-C (KeyboardInterrupt).
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    tau: np.ndarray
    brakes: np.ndarray
    lateness: np.ndarray
    stopped: str | None
    faults: tuple
    interrupted: bool

    @property
    def timing(self) -> dict:
        """Loop timing: ``{"samples", "max_lateness", "mean_lateness", "overruns"}`` [s] (an
        overrun is a sample that started a whole period late or more)."""
        late = self.lateness
        period = float(self.t[1] - self.t[0]) if len(self.t) > 1 else math.nan
        return {"samples": int(len(late)), "max_lateness": float(late.max()) if late.size else 0.0,
                "mean_lateness": float(late.mean()) if late.size else 0.0,
                "overruns": int(np.sum(late >= period)) if late.size and math.isfinite(period) else 0}


def run_loop(io: ArmIO, arm: Arm, phases, *, dt: float = DEFAULT_DT,
             supervision: Supervision | None = DEFAULT_SUPERVISION, observer: VelocityObserver | None = None) -> LoopRecord:
    """Run ``phases`` at a fixed period ``dt`` over ``io`` with a supervisor; always end braked.

    Parameters
    ----------
    io : ArmIO
        The arm (hardware drivers or :class:`SimulatedArm`).
    arm : Arm
        The controller's model (joint order, limits for the supervisor).
    phases : sequence of passivearm.sim.Phase
        Controller, brake command and duration of each mode, as for ``simulate``.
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
    LoopRecord
        Everything until the end; ``stopped`` is None only for a run that did what was asked.
    """
    if not isinstance(io, ArmIO):
        raise ConfigurationError(f"io must provide read, write_torques, set_brakes, now and wait_until; got {type(io).__name__}")
    if not phases:
        raise ConfigurationError("a run needs at least one phase")
    if observer is not None:
        if not isinstance(observer, VelocityObserver):
            raise ConfigurationError(f"observer must be a VelocityObserver, got {type(observer).__name__}")
        observer.restart()
    plan = [(whole_steps(p.duration, dt, f"phase {p.label!r} duration"), p) for p in phases]
    supervisor = None if supervision is None else Supervisor(arm, dt, supervision)
    late_limit = None if supervision is None or supervision.period_tolerance is None else supervision.period_tolerance * dt
    T, Q, QD, TAU, BRAKES, LATE = [], [], [], [], [], []
    stopped, faults, interrupted = None, [], False
    zero = [0.0] * arm.r
    k = 0
    start = io.now()
    try:
        for steps, phase in plan:
            if supervisor is not None:
                supervisor.reset_phase()
            cstate, phase_start = None, k * dt
            for step in range(steps):
                scheduled = start + k * dt
                io.wait_until(scheduled)
                lateness = max(0.0, io.now() - scheduled)
                if step == 0:  # brakes switch at the phase's first sample instant
                    io.set_brakes(tuple(phase.brakes))
                t = k * dt
                q, qd = io.read()
                q, qd = np.asarray(q, dtype=float), np.asarray(qd, dtype=float)
                if observer is not None:
                    qd = observer.update(q)[1]
                if late_limit is not None and lateness > late_limit:
                    fault = FaultRecord(t, "period overrun", None, lateness,
                                        f"the sample started {lateness * 1e3:.2f} ms late (more than "
                                        f"{late_limit * 1e3:.2f} ms, {supervision.period_tolerance:g} of the period)")
                elif supervisor is not None:
                    fault = supervisor.check_reading(t, q, qd, phase.brakes)
                else:
                    fault = None
                if fault is None and cstate is None:
                    cstate = phase.controller.initial_state(t, q, qd)
                if fault is None and step and phase.until is not None and phase.until(t - phase_start, q, qd):
                    break  # the phase's end test (e.g. a passive joint settled): next phase
                if fault is None:
                    tau, cstate = phase.controller.step(cstate, t, q, qd)
                    if supervisor is not None:
                        fault = supervisor.check_command(t, tau, getattr(cstate, "measure", math.nan))
                if fault is not None:
                    faults.append(fault)
                    stopped = f"{fault}; brakes engaged, motors off"
                    break
                if not math.isfinite(sum(float(v) for v in tau)):  # never to the drives, supervised or not
                    stopped = (f"the controller asked a non-finite torque at t = {t:.3f} s ({list(tau)}); "
                               f"brakes engaged, motors off")
                    break
                io.write_torques(list(tau))
                if observer is not None:
                    observer.hold(tau, phase.brakes)
                if supervisor is not None:
                    supervisor.advance_model(tau, phase.brakes)
                T.append(t)
                Q.append(q)
                QD.append(qd)
                TAU.append(list(tau))
                BRAKES.append(tuple(phase.brakes))
                LATE.append(lateness)
                k += 1
            if stopped:
                break
    except DynamicSingularityError as exc:
        stopped = f"at a dynamic singular point at t = {k * dt:.3f} s ({exc}); brakes engaged, motors off"
    except KeyboardInterrupt:
        interrupted = True
        stopped = f"interrupted at t = {k * dt:.3f} s; brakes engaged, motors off"
    except Exception as exc:  # whatever fails, the arm must end braked
        stopped = f"{type(exc).__name__} at t = {k * dt:.3f} s: {exc}; brakes engaged, motors off"
    finally:
        _safe_stop(io, arm, zero)
    n, r, b = arm.n, arm.r, len(arm.passive)
    return LoopRecord(np.array(T, dtype=float), np.array(Q, dtype=float).reshape(-1, n),
                      np.array(QD, dtype=float).reshape(-1, n), np.array(TAU, dtype=float).reshape(-1, r),
                      np.array(BRAKES, dtype=bool).reshape(-1, b), np.array(LATE, dtype=float), stopped, tuple(faults),
                      interrupted)


def _safe_stop(io: ArmIO, arm: Arm, zero) -> None:
    """Motors off and every brake engaged, each attempted even if the other fails."""
    try:
        io.write_torques(zero)
    finally:
        io.set_brakes((True,) * len(arm.passive))


class SimulatedArm(ArmIO):
    """The simulator behind :class:`ArmIO`: a plant, sensors and faults on a simulated clock.

    ``wait_until(t)`` integrates the plant up to ``t`` with the torques last written (zero-order
    hold), so the loop runs as fast as the computer allows and exactly as on the real clock.

    Parameters
    ----------
    plant : NativePlant or MujocoPlant
    q0, qd0 : (n,) array_like
        Initial state [rad, rad/s].
    dt : float
        The plant's integration period [s] (the loop's).
    sensors, actuator, seed, faults
        As for :func:`passivearm.sim.simulate` (an observer in ``sensors`` predicts with the
        plant's own model; on hardware pass one to :func:`run_loop` instead).
    """

    def __init__(self, plant, q0, qd0=None, *, dt: float = DEFAULT_DT, sensors=IDEAL_SENSORS, actuator=IDEAL_ACTUATOR,
                 seed=None, faults=()):
        arm = plant.arm
        self.plant, self.dt = plant, float(dt)
        self.sensing = Sensing(sensors, actuator, arm.n, self.dt, seed, arm)
        self.faults = FaultSchedule(faults, arm)
        qd0 = np.zeros(arm.n) if qd0 is None else qd0
        self.brakes = (True,) * len(arm.passive)
        self.state = plant.reset(np.asarray(q0, dtype=float), np.asarray(qd0, dtype=float), self.brakes)
        self.tau = [0.0] * arm.r
        self.clock = 0.0
        self.written = []  # (time, torques) as the motors received them

    def read(self):
        return self.sensing.measure(self.state.q, self.state.qd, self.clock, self.faults)

    def write_torques(self, tau) -> None:
        self.sensing.hold(list(tau), self.brakes)  # a velocity observer predicts with the command
        applied = self.sensing.actuate(list(tau), self.state.q[list(self.plant.arm.active)])
        self.tau = self.faults.torques(self.clock, applied) if self.faults else list(applied)
        self.written.append((self.clock, list(self.tau)))

    def set_brakes(self, engaged) -> None:
        actual = self.faults.brakes(self.clock, tuple(bool(v) for v in engaged))
        self.brakes = actual
        self.state = self.plant.switch_brakes(self.state, actual)

    def now(self) -> float:
        return self.clock

    def wait_until(self, t: float) -> None:
        while self.clock + 0.5 * self.dt < t:
            self.state = self.plant.advance(self.state, self.tau, self.dt, self.brakes)
            self.clock += self.dt

