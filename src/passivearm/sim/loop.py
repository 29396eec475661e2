"""The digital control loop: sample, measure, compute, hold the torque, integrate (DESIGN.md section 2)."""

from __future__ import annotations

import dataclasses
import math
from math import isfinite as _isfinite

import numpy as np

from ..errors import ConfigurationError, DynamicSingularityError
from ..models.base import Arm
from ..models.two_link import TwoLinkArm
from .result import SimulationResult
from .sensors import IDEAL_ACTUATOR, IDEAL_SENSORS, ActuatorModel, Sensing, SensorModel

DEFAULT_DT = 0.002  # the seed's 2 ms sampling (section 5.2)


@dataclasses.dataclass(frozen=True)
class Phase:
    """One mode of a run: a controller, the brake command, and how long it lasts.

    Attributes
    ----------
    duration : float
        [s], a whole number of samples.
    controller : object
        ``initial_state(t, q, qd)`` and ``step(state, t, q, qd) -> (tau, state)``.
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
    controller: object
    brakes: tuple
    label: str = ""
    until: object = None


def whole_steps(duration: float, dt: float, what: str = "duration") -> int:
    """Number of samples in ``duration``, which must be a whole multiple of ``dt`` (to 1e-9 relative)."""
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
        slack = LIMIT_SLACK * np.maximum(1.0, np.abs(state.q))
        bad = np.flatnonzero((state.q < limits.lower - slack) | (state.q > limits.upper + slack))
        if bad.size:
            j = int(bad[0])
            return (f"joint {arm.joints[j]} left its position limits [{limits.lower[j]:.4g}, {limits.upper[j]:.4g}] "
                    f"at t = {t:.3f} s (q = {state.q[j]:.4g}); brakes engaged, motors off")
    if velocity:
        bad = np.flatnonzero(np.abs(state.qd) > limits.velocity * (1.0 + LIMIT_SLACK))
        if bad.size:
            j = int(bad[0])
            return (f"joint {arm.joints[j]} exceeded its velocity limit {limits.velocity[j]:.4g} at t = {t:.3f} s "
                    f"(qd = {state.qd[j]:.4g}); brakes engaged, motors off")
    return None


def _tip_series(arm: Arm, q: np.ndarray) -> tuple[dict, dict]:
    """Tip position coordinates and orientation (rotation-vector components) over the run."""
    if isinstance(arm, TwoLinkArm):
        L = arm.L
        phi, psi = q[:, 0], q[:, 1]
        return ({"x": L * (np.cos(phi) + np.cos(phi + psi)), "y": L * (np.sin(phi) + np.sin(phi + psi))},
                {"rz": phi + psi})
    tip = np.array([arm.tip_position(row) for row in q])
    rotation = np.array([arm.tip_rotation_vector(row) for row in q])
    return ({"x": tip[:, 0], "y": tip[:, 1], "z": tip[:, 2]},
            {"rx": rotation[:, 0], "ry": rotation[:, 1], "rz": rotation[:, 2]})


def simulate(plant, phases, q0, qd0=None, *, dt: float = DEFAULT_DT, sensors: SensorModel = IDEAL_SENSORS,
             actuator: ActuatorModel = IDEAL_ACTUATOR, seed=None) -> SimulationResult:
    """Run ``phases`` in order on ``plant`` from ``(q0, qd0)`` with a sampled controller.

    Each sample: the sensors read the true state, the phase's controller computes the torque, the
    actuator applies it, and the plant integrates one period with the torque held (zero-order
    hold). Brake commands and controller resets (integral included) happen at phase starts, which
    are sample instants. A dynamic singular point stops the run cleanly: every brake is engaged,
    the motors are switched off, and the result says where (``stopped``).

    Parameters
    ----------
    plant : NativePlant or MujocoPlant
    phases : sequence of Phase
    q0, qd0 : (n,) array_like
        Initial joint positions [rad] and velocities [rad/s] (default at rest).
    dt : float
        Sample period [s] (default 0.002, the seed's).
    sensors, actuator : SensorModel, ActuatorModel
        Default ideal.
    seed : int or None
        Seed of the sensor/actuator noise.
    """
    arm = plant.arm
    if not phases:
        raise ConfigurationError("a run needs at least one phase")
    if not (math.isfinite(dt) and dt > 0):
        raise ConfigurationError(f"dt must be positive and finite [s], got {dt}")
    q0 = np.array(q0, dtype=float)
    qd0 = np.zeros(arm.n) if qd0 is None else np.array(qd0, dtype=float)
    if q0.shape != (arm.n,) or qd0.shape != (arm.n,) or not (np.isfinite(q0).all() and np.isfinite(qd0).all()):
        raise ConfigurationError(f"q0 and qd0 must be {arm.n} finite numbers")
    limits = arm.limits
    outside = limits.outside(q0)
    if outside is not None:
        raise ConfigurationError(f"q0: joint {arm.joints[outside]} starts at {q0[outside]:.6g}, outside its position "
                                 f"limits [{limits.lower[outside]:.6g}, {limits.upper[outside]:.6g}]")
    effort = limits.effort[list(arm.active)]
    clamp = bool(np.isfinite(effort).any())
    watch_position = bool(np.isfinite(limits.lower).any() or np.isfinite(limits.upper).any())
    watch_velocity = bool(np.isfinite(limits.velocity).any())
    plan = []
    for phase in phases:
        if len(phase.brakes) != len(arm.passive):
            raise ConfigurationError(f"phase {phase.label!r}: brakes needs one entry per passive joint ({len(arm.passive)})")
        controller_dt = getattr(phase.controller, "dt", dt)
        if abs(controller_dt - dt) > 1e-12:
            raise ConfigurationError(f"phase {phase.label!r}: the controller samples at {controller_dt} s, the loop at {dt} s")
        plan.append((whole_steps(phase.duration, dt, f"phase {phase.label!r} duration"), phase))

    sensing = Sensing(sensors, actuator, arm.n, dt, seed)
    ref_names = []
    for _, phase in plan:
        for name in getattr(phase.controller, "reference_names", ()):
            if name not in ref_names:
                ref_names.append(name)
    Q, QD, TAU, BRAKES, MEASURE = [], [], [], [], []
    REF = {name: [] for name in ref_names}
    phase_marks = []
    stopped = None
    state = plant.reset(q0, qd0, plan[0][1].brakes)
    k = 0
    r = len(arm.active)
    nan = math.nan

    REFS = []  # per sample: (phase number, desired positions) for the reference columns

    def record(state, tau, brakes, measure, ref):
        Q.append(state.q)
        QD.append(state.qd)
        TAU.append(tau)
        BRAKES.append(brakes)
        MEASURE.append(measure)
        REFS.append(ref)

    def reference_of(controller, cstate, t):
        return (phase_index, controller.desired(cstate, t)) if phase_names[phase_index] else None

    phase_names = [tuple(getattr(phase.controller, "reference_names", ())) for _, phase in plan]
    phase_index = -1
    last_controller, last_cstate = None, None
    for steps, phase in plan:
        phase_index += 1
        t = k * dt
        phase_marks.append((t, phase.label))
        state = plant.switch_brakes(state, phase.brakes)
        controller = phase.controller
        q_m, qd_m = sensing.measure(state.q, state.qd)
        cstate = controller.initial_state(t, q_m, qd_m)
        until, phase_start = phase.until, t
        for step in range(steps):
            if step:
                q_m, qd_m = sensing.measure(state.q, state.qd)
                if until is not None and until(t - phase_start, q_m, qd_m):
                    break
            ref = reference_of(controller, cstate, t)
            try:
                tau, cstate = controller.step(cstate, t, q_m, qd_m)
            except DynamicSingularityError as exc:
                stopped = (f"at a dynamic singular point at t = {t:.3f} s, q = {np.round(state.q, 4).tolist()} rad "
                           f"(singularity measure {exc.measure:.2g}); brakes engaged, motors off")
                break
            applied = sensing.actuate(tau)
            if clamp:  # the motors give at most their effort (the plant clamps the same way)
                applied = np.clip(applied, -effort, effort)
            record(state, applied, phase.brakes, getattr(cstate, "measure", nan), ref)
            try:
                after = plant.advance(state, applied, dt, phase.brakes)
                finite = _isfinite(sum(after.q.tolist()) + sum(after.qd.tolist()))
            except (ValueError, OverflowError, ArithmeticError):  # math.cos(inf) and kin: the state blew up
                finite = False
            if not finite:
                stopped = (f"the motion diverged after t = {t:.3f} s from q = {np.round(state.q, 4).tolist()} rad "
                           f"(no torque limit?); brakes engaged, motors off")
                Q.pop(), QD.pop(), TAU.pop(), BRAKES.pop(), MEASURE.pop(), REFS.pop()
                break
            state = after
            k += 1
            t = k * dt
            if watch_position or watch_velocity:
                stopped = _limit_violation(arm, state, t, watch_position, watch_velocity)
                if stopped:
                    break
        last_controller, last_cstate = controller, cstate
        if stopped:
            break
    # The final sample: its state, and the torque the controller would hold next.
    t = k * dt
    final_brakes = tuple(True for _ in arm.passive) if stopped else plan[-1][1].brakes
    if stopped:
        state = plant.switch_brakes(state, final_brakes)
        tau, measure, ref = [0.0] * r, nan, None
    else:
        q_m, qd_m = sensing.measure(state.q, state.qd)
        ref = reference_of(last_controller, last_cstate, t)
        try:
            tau, after = last_controller.step(last_cstate, t, q_m, qd_m)
            measure = getattr(after, "measure", nan)
        except DynamicSingularityError as exc:
            tau, measure = [0.0] * r, exc.measure
    record(state, list(tau), final_brakes, measure, ref)

    for entry in REFS:
        values = dict(zip(phase_names[entry[0]], entry[1])) if entry is not None else {}
        for name in ref_names:
            REF[name].append(values.get(name, nan))
    q = np.array(Q)
    tip, orientation = _tip_series(arm, q)
    return SimulationResult(
        joints=arm.joints, active=arm.active, passive=arm.passive,
        t=np.arange(len(Q)) * dt, q=q, qd=np.array(QD), tau=np.array(TAU, dtype=float).reshape(len(Q), r),
        brakes=np.array(BRAKES, dtype=bool).reshape(len(Q), len(arm.passive)),
        coordinates=tip, reference={name: np.array(v) for name, v in REF.items()},
        singularity=np.array(MEASURE, dtype=float), phases=tuple(phase_marks), stopped=stopped, dt=dt,
        orientation=orientation,
    )
