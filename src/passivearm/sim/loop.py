"""The digital control loop: sample, measure, compute, hold the torque, integrate (DESIGN.md section 2)."""

from __future__ import annotations

import dataclasses
import math
from math import isfinite as _isfinite

import numpy as np

from .. import _checks
from ..errors import ConfigurationError, DynamicSingularityError
from ..models.base import Arm
from ..supervisor import Supervision, Supervisor
from .compiled import DIVERGED, NONFINITE_TORQUE, RUNNING, SINGULAR, compiled_run, run_compiled
from .faults import FaultSchedule
from .plant import PlantState
from .protocols import Controller, Plant
from .result import SimulationResult
from .sensors import IDEAL_ACTUATOR, IDEAL_SENSORS, ActuatorModel, Sensing, SensorModel

DEFAULT_DT = 0.002  # the seed's 2 ms sampling (section 5.2)
#: The longest run one result holds (memory stays bounded: about 1 kB a sample for a 6-joint arm).
MAX_SAMPLES = 2_000_000
#: How often a run reports its progress [samples].
PROGRESS_EVERY = 500
#: The supervisor's thresholds of every run unless told otherwise.
DEFAULT_SUPERVISION = Supervision()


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
    """

    duration: float
    controller: Controller
    brakes: tuple
    label: str = ""
    until: object = None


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
    if not math.isfinite(duration) or duration < 0:
        raise ConfigurationError(f"{what} must be finite and non-negative [s], got {duration}")
    steps = round(duration / dt)
    if abs(steps * dt - duration) > 1e-9 * max(1.0, duration):
        raise ConfigurationError(f"{what} {duration} s is not a whole number of samples of dt = {dt} s")
    return steps


#: Relative slack on the limits before a run is stopped (round-off at a limit is not a violation).
LIMIT_SLACK = 1e-9


def _limit_violation(arm: Arm, state, t: float, position: bool, velocity: bool):
    """The stop reason if the true state is outside the arm's position or velocity limits, else None."""
    limits = arm.limits
    if position:
        j = limits.outside(state.q, tol=LIMIT_SLACK * np.maximum(1.0, np.abs(state.q)))
        if j is not None:
            return (f"joint {arm.joints[j]} left its position limits [{limits.lower[j]:.4g}, {limits.upper[j]:.4g}] "
                    f"at t = {t:.3f} s (q = {state.q[j]:.4g}); brakes engaged, motors off")
    if velocity:
        bad = np.flatnonzero(np.abs(state.qd) > limits.velocity * (1.0 + LIMIT_SLACK))
        if bad.size:
            j = int(bad[0])
            return (f"joint {arm.joints[j]} exceeded its velocity limit {limits.velocity[j]:.4g} at t = {t:.3f} s "
                    f"(qd = {state.qd[j]:.4g}); brakes engaged, motors off")
    return None


def _within_limits(q: list, qd: list, lower: list, upper: list, velocity: list) -> bool:
    """Whether positions and velocities are inside the limits with :data:`LIMIT_SLACK` (what
    :func:`_limit_violation` checks, on floats: at n ~ 6 each NumPy call costs more than the test)."""
    for x, lo, hi in zip(q, lower, upper):
        slack = LIMIT_SLACK * (x if x > 1.0 else -x if x < -1.0 else 1.0)
        if x < lo - slack or x > hi + slack:
            return False
    for v, top in zip(qd, velocity):
        if v > top * (1.0 + LIMIT_SLACK) or -v > top * (1.0 + LIMIT_SLACK):
            return False
    return True


def simulate(plant, phases, q0, qd0=None, *, dt: float = DEFAULT_DT, sensors: SensorModel = IDEAL_SENSORS,
             actuator: ActuatorModel = IDEAL_ACTUATOR, seed=None, faults=(),
             supervision: Supervision | None = DEFAULT_SUPERVISION, progress=None,
             compiled: bool | None = None) -> SimulationResult:
    """Run ``phases`` in order on ``plant`` from ``(q0, qd0)`` with a sampled controller.

    Each sample: the sensors read the true state (through any injected ``faults``), the
    supervisor checks the readings, the phase's controller computes the torque, the supervisor
    checks it, the actuator applies it, and the plant integrates one period with the torque held
    (zero-order hold). Brake commands and controller resets (integral included) happen at phase
    starts, which are sample instants.

    A run stops early -- every brake engaged and the motors off on that same sample, the result
    saying why in ``stopped`` and, for a detected fault, ``faults`` -- at a dynamic singular
    point, on a fault the supervisor detects, when the true state leaves the arm's position or
    velocity limits, or when it stops being finite. It never raises for what happens during the
    run.

    Parameters
    ----------
    plant : Plant
        :class:`~passivearm.sim.protocols.Plant` (``make_plant``).
    phases : sequence of Phase
    q0, qd0 : (n,) array_like
        Initial joint positions [rad] and velocities [rad/s] (default at rest).
    dt : float
        Sample period [s] (default 0.002, the seed's).
    sensors, actuator : SensorModel, ActuatorModel
        Default ideal.
    seed : int or None
        Seed of the sensor/actuator noise.
    faults : sequence of Fault or str
        Faults to inject (:mod:`passivearm.sim.faults`), e.g. ``["nan:psi@0.5"]``.
    supervision : Supervision or None
        Thresholds of the supervisor (default :class:`~passivearm.supervisor.Supervision`);
        ``None`` runs unsupervised (the law's singularity guard and the plant's limits still stop).
    progress : callable, optional
        ``progress(done, total)`` every 500 samples (a progress bar), and at the end.
    compiled : bool or None
        The compiled engine (:mod:`passivearm.sim.compiled`): None uses it where every part of the
        run has a compiled form (same trajectory as the Python loop), False never, True requires it.

    Returns
    -------
    SimulationResult

    Raises
    ------
    ConfigurationError
        Bad input: phases, shapes, a start outside the limits, faults that do not fit the arm.
    """
    if not isinstance(plant, Plant):
        raise ConfigurationError(f"plant must be a passivearm plant (make_plant), got {type(plant).__name__}")
    arm = plant.arm
    if not phases:
        raise ConfigurationError("a run needs at least one phase")
    if not (math.isfinite(dt) and dt > 0):
        raise ConfigurationError(f"dt must be positive and finite [s], got {dt}")
    q0 = _checks.vector(q0, arm.n, "q0")
    qd0 = np.zeros(arm.n) if qd0 is None else _checks.vector(qd0, arm.n, "qd0")
    limits = arm.limits
    outside = limits.outside(q0)
    if outside is not None:
        raise ConfigurationError(f"q0: joint {arm.joints[outside]} starts at {q0[outside]:.6g}, outside its position "
                                 f"limits [{limits.lower[outside]:.6g}, {limits.upper[outside]:.6g}]")
    effort = limits.effort[list(arm.active)]
    active = list(arm.active)
    delay = float(actuator.delay)
    ripple = actuator.ripple > 0.0  # the motors' angles are read for the ripple only
    previous = [0.0] * len(active)  # the torque at the motors before the first sample
    if delay and plant.engine != "native":
        raise ConfigurationError("a computation delay (ActuatorModel.delay) needs the native engine")
    effort_list = effort.tolist()
    clamp = bool(np.isfinite(effort).any())
    watch_position = bool(np.isfinite(limits.lower).any() or np.isfinite(limits.upper).any())
    watch_velocity = bool(np.isfinite(limits.velocity).any())
    bounds = (limits.lower.tolist() if watch_position else [-math.inf] * arm.n,
              limits.upper.tolist() if watch_position else [math.inf] * arm.n,
              limits.velocity.tolist() if watch_velocity else [math.inf] * arm.n)
    plan = []
    for phase in phases:
        if len(phase.brakes) != len(arm.passive):
            raise ConfigurationError(f"phase {phase.label!r}: brakes needs one entry per passive joint ({len(arm.passive)})")
        if not isinstance(phase.controller, Controller):
            raise ConfigurationError(f"phase {phase.label!r}: the controller must have arm, dt, reference_names, "
                                     f"initial_state, step and desired (passivearm.sim.protocols.Controller)")
        controller_dt = phase.controller.dt
        if abs(controller_dt - dt) > 1e-12:
            raise ConfigurationError(f"phase {phase.label!r}: the controller samples at {controller_dt} s, the loop at {dt} s")
        plan.append((whole_steps(phase.duration, dt, f"phase {phase.label!r} duration"), phase))
    total = sum(steps for steps, _ in plan)
    if total > MAX_SAMPLES:
        raise ConfigurationError(f"a run of {total} samples ({total * dt:g} s at dt = {dt:g} s) is longer than the "
                                 f"{MAX_SAMPLES} samples one result holds; split it into shorter runs")
    schedule = FaultSchedule(faults, arm)
    model = plan[0][1].controller.arm or arm  # the supervisor predicts with the controller's model
    supervisor = None if supervision is None else Supervisor(model, dt, supervision)

    sensing = Sensing(sensors, actuator, arm.n, dt, seed, model)
    ref_names = []
    for _, phase in plan:
        for name in phase.controller.reference_names:
            if name not in ref_names:
                ref_names.append(name)
    Q, QD, TAU, APPLIED, BRAKES, ACTUAL, MEASURE, REFS, QM = [], [], [], [], [], [], [], [], []
    phase_marks = []
    stopped, stop_kind, detected = None, None, []
    actual = schedule.brakes(0.0, plan[0][1].brakes)
    last_holding = schedule.holding(0.0)
    plant.set_holding_torques(last_holding)
    state = plant.reset(q0, qd0, actual)
    read = getattr(plant, "readings", None)  # a plant may read some joints elsewhere (a drive's motor encoder)

    def readings(state):
        return read(state) if read is not None else (state.q, state.qd)
    fast = None
    if compiled is not False:
        fast = compiled_run(plant, plan, state.q, state.qd, dt, sensors, actuator, sensing, schedule, supervisor)
        if fast is None and compiled:
            raise ConfigurationError("compiled=True, but a part of this run has no compiled form (one phase with "
                                     "the brakes released, an operational controller on the seed's arm with a step or "
                                     "triangle reference, the native plant, no supervisor, no faults)")
    if fast is not None:  # every part has a compiled form: the whole run in one kernel
        return _compiled_result(plant, plan, fast, dt, ref_names, progress)
    k = 0
    r = len(arm.active)
    nan = math.nan
    phase_names = [tuple(phase.controller.reference_names) for _, phase in plan]

    def record(state, tau, applied, brakes, actual, measure, ref, reading):
        QM.append(reading)
        Q.append(state.q)
        QD.append(state.qd)
        TAU.append(tau)
        APPLIED.append(applied)
        BRAKES.append(brakes)
        ACTUAL.append(actual)
        MEASURE.append(measure)
        REFS.append(ref)

    def reference_of(controller, cstate, t):
        return (phase_index, controller.desired(cstate, t)) if phase_names[phase_index] else None

    def stop_on(fault):
        detected.append(fault)
        kind = "singular" if fault.kind == "singular point crossed" else "fault"
        return kind, f"{fault}; brakes engaged, motors off"

    phase_index = -1
    last_controller, last_cstate = None, None
    for steps, phase in plan:
        phase_index += 1
        t = k * dt
        phase_marks.append((t, phase.label))
        controller, cstate = phase.controller, None
        # The brake command changes at the phase's first sample instant, before it is measured.
        now = schedule.brakes(t, phase.brakes)
        if now != actual:
            state = plant.switch_brakes(state, now)
            actual = now
        q_m, qd_m = sensing.measure(*readings(state), t, schedule)
        if supervisor is not None:
            supervisor.reset_phase()
            fault = supervisor.check_reading(t, q_m, qd_m, phase.brakes)
            if fault:
                stop_kind, stopped = stop_on(fault)
                break
        try:
            cstate = controller.initial_state(t, q_m, qd_m)
        except (ValueError, ArithmeticError) as exc:
            stop_kind, stopped = "controller", f"the controller could not start at t = {t:.3f} s ({exc}); brakes engaged, motors off"
            break
        until, phase_start = phase.until, t
        set_key = getattr(cstate, "active", None)
        for step in range(steps):
            if step:
                q_m, qd_m = sensing.measure(*readings(state), t, schedule)
                if supervisor is not None:
                    fault = supervisor.check_reading(t, q_m, qd_m, phase.brakes)
                    if fault:
                        stop_kind, stopped = stop_on(fault)
                        break
                if until is not None and until(t - phase_start, q_m, qd_m):
                    break
            ref = reference_of(controller, cstate, t)
            try:
                tau, cstate = controller.step(cstate, t, q_m, qd_m)
            except DynamicSingularityError as exc:
                stop_kind = "singular"
                stopped = (f"at a dynamic singular point at t = {t:.3f} s, q = {np.round(state.q, 4).tolist()} rad "
                           f"(singularity measure {exc.measure:.2g}); brakes engaged, motors off")
                break
            except (ValueError, ArithmeticError) as exc:  # a reading the controller cannot use (unsupervised)
                stop_kind, stopped = "controller", f"the controller failed at t = {t:.3f} s ({exc}); brakes engaged, motors off"
                break
            measure = getattr(cstate, "measure", nan)
            if supervisor is not None:
                key = getattr(cstate, "active", None)
                if key != set_key:  # a switching controller changed its controlled set
                    supervisor.reset_phase()
                    set_key = key
                fault = supervisor.check_command(t, tau, measure)
                if fault:
                    stop_kind, stopped = stop_on(fault)
                    break
            if not _isfinite(sum(float(v) for v in tau)):
                stop_kind = "controller"
                stopped = (f"the controller asked a non-finite torque at t = {t:.3f} s ({list(tau)}); "
                           f"brakes engaged, motors off")
                break
            intended = sensing.actuate(tau, state.q[active] if ripple else None)
            if clamp:  # the motors give at most their effort (the plant clamps the same way)
                intended = [min(max(float(v), -e), e) for v, e in zip(intended, effort_list)]
            # What the motors give (a motor fault changes it); the supervisor knows only `intended`.
            applied = schedule.torques(t, intended) if schedule else list(intended)
            if schedule:  # a brake fault changes what the brakes do (no work on a run without faults)
                now = schedule.brakes(t, phase.brakes)
                holding = schedule.holding(t)
                if holding != last_holding:  # a brake starts to slip: the plant learns its holding torque once
                    plant.set_holding_torques(holding)
                    last_holding = holding
                    state = plant.switch_brakes(state, now)
                elif now != actual:
                    state = plant.switch_brakes(state, now)
                actual = now
            record(state, list(tau), list(applied), phase.brakes, actual, measure, ref, q_m)
            if sensing.observer is not None:  # the observer predicts with the command the motors were given
                sensing.hold([min(max(float(v), -e), e) for v, e in zip(tau, effort_list)], phase.brakes)
            if supervisor is not None:
                supervisor.advance_model(intended, phase.brakes)
            try:
                if delay:  # the previous torque holds until the new one arrives, delay * dt later
                    held_over = plant.advance(state, previous, delay * dt, actual)
                    after = plant.advance(held_over, applied, dt - delay * dt, actual)
                else:
                    after = plant.advance(state, applied, dt, actual)
                previous = applied
                q_list, qd_list = after.q.tolist(), after.qd.tolist()
                finite = _isfinite(sum(q_list) + sum(qd_list))
            except (ValueError, OverflowError, ArithmeticError):  # math.cos(inf) and kin: the state blew up
                finite = False
            if not finite:
                stop_kind = "diverged"
                stopped = (f"the motion diverged after t = {t:.3f} s from q = {np.round(state.q, 4).tolist()} rad "
                           f"(no torque limit?); brakes engaged, motors off")
                for series in (Q, QD, TAU, APPLIED, BRAKES, ACTUAL, MEASURE, REFS, QM):
                    series.pop()
                break
            state = after
            k += 1
            t = k * dt
            if progress is not None and k % PROGRESS_EVERY == 0:
                progress(k, total)
            if (watch_position or watch_velocity) and not _within_limits(q_list, qd_list, *bounds):
                stopped = _limit_violation(arm, state, t, watch_position, watch_velocity)
                if stopped:
                    stop_kind = "limit"
                    break
        last_controller, last_cstate = controller, cstate
        if stopped:
            break
    # The final sample: its state, and the torque the controller would hold next.
    t = k * dt
    final_brakes = tuple(True for _ in arm.passive) if stopped else plan[-1][1].brakes
    if stopped:
        actual = schedule.brakes(t, final_brakes)
        state = plant.switch_brakes(state, actual)
        tau, measure, ref, q_m = [0.0] * r, nan, None, np.full(arm.n, nan)
    else:
        q_m, qd_m = sensing.measure(*readings(state), t, schedule)
        ref = reference_of(last_controller, last_cstate, t)
        try:
            tau, after = last_controller.step(last_cstate, t, q_m, qd_m)
            measure = getattr(after, "measure", nan)
        except (ValueError, ArithmeticError) as exc:
            tau, measure = [0.0] * r, getattr(exc, "measure", nan)
    record(state, list(tau), [0.0] * r if stopped else list(tau), final_brakes, actual, measure, ref, q_m)

    if progress is not None:
        progress(total, total)
    REF = {name: [] for name in ref_names}
    for entry in REFS:
        values = dict(zip(phase_names[entry[0]], entry[1])) if entry is not None else {}
        for name in ref_names:
            REF[name].append(values.get(name, nan))
    return _result(arm, dt, Q, QD, TAU, APPLIED, BRAKES, ACTUAL, MEASURE, REF, phase_marks, stopped, stop_kind, detected,
                   QM)


def _result(arm, dt, Q, QD, TAU, APPLIED, BRAKES, ACTUAL, MEASURE, REF, phase_marks, stopped, stop_kind, detected, QM):
    """The run's :class:`SimulationResult` from its recorded rows (Python loop and compiled engine alike)."""
    q = np.array(Q)
    tip, orientation = arm.tip_series(q)
    q_measured = np.array(QM, dtype=float).reshape(q.shape)
    if np.array_equal(q_measured, q):  # exact sensing: what the encoders read is the state
        measured = tip
    else:
        read = np.isfinite(q_measured).all(axis=1)
        seen = arm.tip_series(np.where(read[:, None], q_measured, q))[0]
        measured = {name: np.where(read, values, np.nan) for name, values in seen.items()}
    rows, r = len(Q), len(arm.active)
    return SimulationResult(
        joints=arm.joints, active=arm.active, passive=arm.passive,
        t=np.arange(rows) * dt, q=q, qd=np.array(QD), tau=np.array(TAU, dtype=float).reshape(rows, r),
        brakes=np.array(BRAKES, dtype=bool).reshape(rows, len(arm.passive)),
        coordinates=tip, reference={name: np.array(v) for name, v in REF.items()},
        singularity=np.array(MEASURE, dtype=float), phases=tuple(phase_marks), stopped=stopped, dt=dt,
        stop_kind=stop_kind,
        orientation=orientation, tau_applied=np.array(APPLIED, dtype=float).reshape(rows, r),
        brakes_actual=np.array(ACTUAL, dtype=bool).reshape(rows, len(arm.passive)), faults=tuple(detected),
        q_measured=q_measured, measured=measured,
    )


def _compiled_result(plant, plan, fast: dict, dt: float, ref_names, progress) -> SimulationResult:
    """Run the compiled engine and record its run as the Python loop would."""
    arm = plant.arm
    k, code, t, measure, (Q, QD, TAU, APPLIED, MEASURE, REF, PHASE, STARTS, QM) = run_compiled(fast)
    rows = k + 1
    Q, QD, TAU, APPLIED, MEASURE, PHASE = Q[:rows], QD[:rows], TAU[:rows], APPLIED[:rows], MEASURE[:rows], PHASE[:rows]
    QM = QM[:rows]
    per_phase = np.array([bool(phase.brakes[0]) for _, phase in plan])
    BRAKES = per_phase[PHASE][:, None].copy()
    if code == RUNNING:
        BRAKES[k] = plan[-1][1].brakes  # the final sample: the last phase's command
    names = [tuple(phase.controller.reference_names) for _, phase in plan]
    REFS = {name: np.full(rows, math.nan) for name in ref_names}
    for p, phase_names in enumerate(names):
        mine = PHASE == p
        for name in phase_names:
            REFS[name][mine] = REF[:rows][mine]
    stopped, stop_kind = None, None
    if code != RUNNING:
        q = Q[k].copy()
        stop_kind = {SINGULAR: "singular", DIVERGED: "diverged"}.get(code, "controller")
        stopped = {
            SINGULAR: (f"at a dynamic singular point at t = {t:.3f} s, q = {np.round(q, 4).tolist()} rad "
                       f"(singularity measure {measure:.2g}); brakes engaged, motors off"),
            NONFINITE_TORQUE: (f"the controller asked a non-finite torque at t = {t:.3f} s ({[float(TAU[k])]}); "
                               f"brakes engaged, motors off"),
            DIVERGED: (f"the motion diverged after t = {t:.3f} s from q = {np.round(q, 4).tolist()} rad "
                       f"(no torque limit?); brakes engaged, motors off"),
        }.get(code, f"the controller failed at t = {t:.3f} s (a reading or an acceleration that is not finite); "
                    f"brakes engaged, motors off")
        engaged = tuple(True for _ in arm.passive)
        was = tuple(bool(v) for v in BRAKES[k])
        state = plant.switch_brakes(PlantState(q, QD[k].copy(), was), engaged)
        Q[k], QD[k], TAU[k], APPLIED[k], MEASURE[k], QM[k] = state.q, state.qd, 0.0, 0.0, math.nan, math.nan
        for series in REFS.values():
            series[k] = math.nan
        BRAKES[k] = True
    if progress is not None:
        total = sum(steps for steps, _ in plan)
        progress(total, total)
    marks = tuple((float(start), phase.label) for start, (_, phase) in zip(STARTS, plan) if math.isfinite(start))
    return _result(arm, dt, Q, QD, TAU[:, None], APPLIED[:, None], BRAKES, BRAKES, MEASURE, REFS, marks, stopped,
                   stop_kind, [], QM)
