"""A whole run of the seed's arm as one compiled kernel (numba): the fast engine behind :func:`simulate`.

:func:`~passivearm.sim.simulate` hands a run to this engine when every part of it has a compiled
form: phases whose controllers are operational (one coordinate: step, triangle or quintic
reference) or brake-locked (velocity ramp, or a quintic to a goal from where the joint is) on a
model with closed-form kernels (:attr:`~passivearm.models.Arm.kernels`), optionally ending when a
joint has settled (the point-to-point planner's test); the native plant on its closed-form path
(brakes that hold, engaging a moving joint an impact); the standard sensor and actuator models
(white position noise, encoder quantization, velocity by backward difference and a first-order
low-pass or by the model-based observer, torque noise and saturation); injected sensor and motor faults and stuck brakes (a brake that slips takes the Python loop); the supervisor's monitors (:mod:`passivearm.supervisor`) on a
model without dry friction or stiff damping, or none (``supervision=None``). The run is then the
same sequence of floating-point operations as the Python loop (which stays the reference:
``tests/test_compiled.py`` compares the two), the seed arm's equations being the very functions of
:mod:`passivearm.models.two_link` the Python path calls, and the noise drawn from the run's
generator before the kernel starts, consumed in the order the loop draws it.

Everything else takes the Python loop.
"""

from __future__ import annotations

import math
import threading

import numpy as np

from .. import _forms, _numba_cache, coupling, references, supervisor
from .._forms import BAD_READING as BAD_READING
from .._forms import DIVERGED as DIVERGED
from .._forms import FAULT as FAULT
from .._forms import NO_END_TEST, REFERENCE_PARAMETERS, ControllerForm, ControllerKind, PlantForm, ReferenceKind
from .._forms import NONFINITE_TORQUE as NONFINITE_TORQUE
from .._forms import RUNNING as RUNNING
from .._forms import SINGULAR as SINGULAR
from ..models import two_link
from ..supervisor import FaultRecord, fault_detail
from . import faults, observer, sensors

#: The faults the compiled supervisor finds, by the code ``FAULT_INFO[0]`` holds, with how many of
#: ``FAULT_INFO[3:]`` their sentence takes (:func:`passivearm.supervisor.fault_detail`).
FAULT_KINDS = (("non-finite reading", 2), ("jump", 1), ("braked joint moved", 0), ("model mismatch", 3),
               ("non-finite torque", 0), ("torque saturated", 1), ("singular point crossed", 1), ("position limit", 0),
               ("velocity limit", 0))
F_READING, F_JUMP, F_CREEP, F_MODEL, F_TORQUE, F_SATURATED, F_CROSSED, F_POSITION, F_VELOCITY = range(9)
#: The injected faults the kernel applies, by code (:data:`passivearm.sim.faults.FAULT_KINDS`; a
#: brake fault takes the Python loop): sensor faults up to ``FK_BIAS``, then motor faults.
INJECTED = faults.FAULT_KINDS[:7]
FK_NAN, FK_DROPOUT, FK_FREEZE, FK_SPIKE, FK_BIAS, FK_WEAK, FK_DEAD = (faults.NAN, faults.DROPOUT, faults.FREEZE, faults.SPIKE,
                                                                       faults.BIAS, faults.WEAK_MOTOR, faults.DEAD_MOTOR)

_KERNEL = None
_KERNEL_LOCK = threading.Lock()


def _kernel():
    """The compiled kernel (numba compiles it on first use and caches it on disk).

    The seed arm's equations are not written here: the kernel calls the float functions of
    :mod:`passivearm.models.two_link` (``FLOAT_KERNELS``), which numba compiles in as they are
    (``register_jitable``), the same functions the Python path calls.
    """
    global _KERNEL
    with _KERNEL_LOCK:  # threads of a sweep may ask at once: compile (and clear a stale cache) once
        if _KERNEL is None:
            _KERNEL = _compile()
    return _KERNEL


def _compile():
    import numba  # a heavy dependency: imported when a run first asks for the compiled engine

    register_float_functions()
    _drop_stale_cache()
    return numba.njit(cache=True, nogil=True)(_run)


_REGISTERED = []
_REGISTER_LOCK = threading.Lock()


def register_float_functions(*more) -> None:
    """Make the float functions the kernels share compilable in them, once per process (numba's
    ``register_jitable``): each stage's arithmetic as the Python cycle calls it -- the seed arm's
    equations, the references' time laws, eq. (15), the sensors, the injected faults, the observer,
    the supervisor's monitors -- the kernels' shared helpers, and ``more`` (a kernel's own)."""
    from numba.extending import register_jitable

    stages = ((two_link, two_link.FLOAT_KERNELS), (references, references.FLOAT_REFERENCES),
              (sensors, sensors.FLOAT_SENSING), (faults, faults.FLOAT_FAULTS), (observer, observer.FLOAT_OBSERVER),
              (supervisor, supervisor.FLOAT_MONITORS), (coupling, ("commanded_acceleration_of", "passive_rcond_of")))
    with _REGISTER_LOCK:
        shared = [getattr(module, name) for module, names in stages for name in names]
        shared += [_reference, read_faults, _stuck, _engaged]
        for function in (*shared, *more):
            if function not in _REGISTERED:
                register_jitable(function)
                _REGISTERED.append(function)


def clock_known(plan, index: int, start: int, dt: float) -> bool:
    """Whether the controller of ``plan[index]`` sees the run's time: the phase has no clock of its
    own, or one at its planned start (``start`` samples) with no phase before it that may end early."""
    phase = plan[index][1]
    if phase.clock is None:
        return True
    return (not any(earlier.until is not None for _, earlier in plan[:index])
            and abs(phase.clock - start * dt) <= 1e-9 * max(1.0, abs(phase.clock)))


def _drop_stale_cache() -> None:
    """Remove numba's cached kernel when the equations it compiles in (``models/two_link.py``,
    ``references.py``) or this file have changed."""
    _numba_cache.drop_stale(__file__, (__file__, two_link.__file__, references.__file__, _forms.__file__,
                                       supervisor.__file__, coupling.__file__, sensors.__file__, faults.__file__,
                                       observer.__file__))


#: The kernel's codes, plain integers numba compiles in (named in :mod:`passivearm._forms`).
STEP, TRIANGLE, QUINTIC = int(ReferenceKind.STEP), int(ReferenceKind.TRIANGLE), int(ReferenceKind.QUINTIC)
VELOCITY_RAMP, QUINTIC_TO_GOAL = int(ReferenceKind.VELOCITY_RAMP), int(ReferenceKind.QUINTIC_TO_GOAL)
OPERATIONAL, BRAKE_LOCKED = int(ControllerKind.OPERATIONAL), int(ControllerKind.BRAKE_LOCKED)


def read_faults(f_kind, f_joint, f_time, f_size, frozen, begun, t, qm, affected):
    """The sensor faults in force at ``t`` on the readings ``qm`` (:meth:`FaultSchedule.read
    <passivearm.sim.faults.FaultSchedule.read>`, fault by fault by its own float function);
    ``affected[j]`` 1 for an encoder whose exact velocity reads NaN, 2 for one that reads zero."""
    for f in range(f_kind.shape[0]):
        if t + 1e-12 < f_time[f] or f_kind[f] > FK_BIAS:
            continue
        j = f_joint[f]
        qm[j], channel, frozen[f], begun[f] = faults.faulty_reading_of(f_kind[f], qm[j], f_size[f], frozen[f], begun[f])
        if channel:
            affected[j] = channel


def _stuck(on, t, b_kind, b_time):
    """What the brake does at ``t`` for the command ``on``: a stuck brake (``b_kind`` 1 on, 0 off)
    from its time on (:meth:`passivearm.sim.faults.FaultSchedule.brakes`)."""
    for f in range(b_kind.shape[0]):
        if not t + 1e-12 < b_time[f]:
            on = b_kind[f] == 1
    return on


def _engaged(A, B, k, D1, D2, psi, dphi, dpsi, held, engage):
    """The velocities after the brake goes from ``held`` to ``engage`` (the native plant's
    ``switch_brakes``): engaging the moving joint is a plastic impact that keeps the free joint's
    momentum; releasing it changes nothing."""
    if engage and not held and dpsi != 0.0:
        M11, M12 = two_link.terms_of(A, B, k, 0.0, D1, D2, 0.0, psi, 0.0, 0.0)[:2]
        return (M11 * dphi + M12 * dpsi) / M11, 0.0
    if engage and not held:
        return dphi, 0.0
    return dphi, dpsi


def _reference(kind, r, t):
    """(value, velocity, acceleration) of a compiled reference at ``t``: the references' own float
    functions (:data:`passivearm.references.FLOAT_REFERENCES`)."""
    if kind == STEP:
        return r[0], 0.0, 0.0
    if kind == TRIANGLE:
        return references.triangle_of(r[0], r[1], r[2], r[3], t)
    if kind == VELOCITY_RAMP:
        return references.velocity_ramp_of(r[0], r[1], r[2], r[3], t)
    # QUINTIC (and QUINTIC_TO_GOAL once its start is known): r = a0, a1, a3, a4, a5, T, t0, goal, start, v0
    return references.quintic_of(r[0], r[1], r[2], r[3], r[4], r[5], r[6], r[7], r[8], r[9], t)


def _run(model, plant, kinds, phase_steps, brakes, ref_kinds, refs, rows, gains, tols, limits, untils, q0, qd0, dt,
         substeps, quantum, velocity_mode, alpha, stream, position_sigma, position_noise, torque_sigma, act_limit, effort,
         coulomb, smoothing, zero_rows,
         sup, sup_step, f_kind, f_joint, f_time, f_size, b_kind, b_time, obs_gains, obs_disturbance, Q, QD, TAU,
         APPLIED, MEASURE, REF, PHASE, STARTS, QM, ACTUAL, FAULT_INFO):
    """The loop of :func:`passivearm.sim.simulate` for the supported parts (see the module docstring).

    ``untils[p]`` is ``(on, joint, goal, t_end, position_tol, velocity_tol)`` of phase ``p``'s
    settling test. Writes rows 0..k of the output arrays and the start time of each phase begun
    (``STARTS``, NaN for the others); returns ``(k, stop code, t, measure)``, ``k`` the index of the
    last recorded sample (the final one when the run did not stop).

    With ``sup[0]`` the supervisor's monitors run as :class:`passivearm.supervisor.Supervisor`'s do
    (``sup``: on, step tolerance, brake creep, model window in samples, model tolerance, relative
    tolerance, saturation time, crossing, the motor's effort; NaN or 0 for a check switched off;
    ``sup_step`` the most a reading may move in one sample without a step tolerance); a fault found
    returns :data:`FAULT` with ``FAULT_INFO`` = (kind code, joint, value, numbers...).
    ``f_kind``, ``f_joint``, ``f_time``, ``f_size`` are the injected faults (codes of
    :data:`INJECTED`), applied as :class:`passivearm.sim.faults.FaultSchedule` applies them.
    ``velocity_mode`` 2 is the velocity observer (``obs_gains`` (2, 3) its Kalman gains,
    ``obs_disturbance`` whether it estimates the disturbance).
    """
    A, B, kk, L, D1, D2 = model[0], model[1], model[2], model[3], model[4], model[5]
    pA, pB, pk, pD1, pD2 = plant[0], plant[1], plant[2], plant[4], plant[5]
    nan = math.nan
    phi, psi, dphi, dpsi = q0[0], q0[1], qd0[0], qd0[1]
    held = _stuck(brakes[0] != 0, 0.0, b_kind, b_time)  # what the brake does (a stuck one is not its command)
    stuck = b_kind.shape[0] > 0
    have_previous = False  # the velocity estimator's state (Sensing)
    have_velocity = False
    prev0, prev1, vel0, vel1 = 0.0, 0.0, 0.0, 0.0
    qm0, qm1, qdm0, qdm1 = phi, psi, dphi, dpsi
    h = dt / substeps
    k = 0
    draws = 0
    last = 0
    ref = np.zeros(REFERENCE_PARAMETERS)
    observing, obrake, otorque = False, True, 0.0  # the velocity observer's state
    oq0, oq1, oqd0, oqd1, od0, od1 = 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    integral = 0.0
    phase_start = 0.0
    # -- the supervisor's state (passivearm.supervisor: its monitors) --
    supervised = sup[0] != 0.0
    step_tol, creep, window, model_tol, model_rel = sup[1], sup[2], int(sup[3]), sup[4], sup[5]
    sat_time, crossing_on, sat_effort = sup[6], sup[7] != 0.0, sup[8]
    s_prev = False  # the previous reading (ReadingChecks, ModelPrediction.advance)
    sp0, sp1, spd0, spd1 = 0.0, 0.0, 0.0, 0.0
    sa0, sa1 = 0.0, 0.0  # the model's acceleration over the last sample
    anchor_on, anchor = False, 0.0  # BrakeCreep
    pred_on, since = False, 0  # ModelPrediction
    pr0, pr1, prd0, prd1, sy0, sy1 = 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    saturated, cross = 0.0, nan  # Saturation, SingularCrossing
    n_faults = len(f_kind)
    frozen, begun = np.zeros(n_faults), np.zeros(n_faults, dtype=np.bool_)  # a freeze's reading; a spike given
    pair, channels = np.zeros(2), np.zeros(2, dtype=np.int64)
    for p in range(len(kinds) + 1):
        final = p == len(kinds)
        if final:
            p = last
        t = k * dt
        if not final:
            STARTS[p] = t
            engage = _stuck(brakes[p] != 0, t, b_kind, b_time)  # set_brakes, through a stuck brake
            dphi, dpsi = _engaged(pA, pB, pk, pD1, pD2, psi, dphi, dpsi, held, engage)
            held = engage
        steps = 0 if final else phase_steps[p]
        for step in range(steps + 1):
            if final and step > 0:
                break
            if not final and step == steps:
                break
            ACTUAL[k] = held
            # -- measure (Sensing.measure, the sensor faults of FaultSchedule.read) --
            if velocity_mode < 0 and n_faults == 0:  # ideal sensors: the true state
                qm0, qm1, qdm0, qdm1 = phi, psi, dphi, dpsi
            else:
                qm0, qm1 = phi, psi
                if position_noise:  # Sensing.measure's white position noise
                    qm0, qm1 = qm0 + (0.0 + position_sigma[0] * stream[draws]), qm1 + (
                        0.0 + position_sigma[1] * stream[draws + 1])
                    draws += 2
                qm0, qm1 = sensors.quantized_of(qm0, quantum[0]), sensors.quantized_of(qm1, quantum[1])
                pair[0], pair[1], channels[0], channels[1] = qm0, qm1, 0, 0
                read_faults(f_kind, f_joint, f_time, f_size, frozen, begun, t, pair, channels)
                qm0, qm1, affected0, affected1 = pair[0], pair[1], channels[0], channels[1]
                if velocity_mode <= 0:
                    qdm0, qdm1 = dphi, dpsi
                    if affected0:
                        qdm0 = nan if affected0 == 1 else 0.0
                    if affected1:
                        qdm1 = nan if affected1 == 1 else 0.0
                elif velocity_mode == 1:
                    v0 = sensors.differenced_of(qm0, prev0, vel0, alpha, dt, have_previous, have_velocity)
                    v1 = sensors.differenced_of(qm1, prev1, vel1, alpha, dt, have_previous, have_velocity)
                    prev0, prev1, vel0, vel1 = qm0, qm1, v0, v1
                    have_previous, have_velocity = True, True
                    qdm0, qdm1 = v0, v1
                elif not observing:  # VelocityObserver.update: the first reading starts it, at rest
                    oq0, oq1, oqd0, oqd1, od0, od1, qdm0, qdm1 = qm0, qm1, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
                    observing = True
                else:  # predict with the model under the torque held, correct with the reading
                    ov0, ov1 = oqd0, 0.0 if obrake else oqd1
                    a0, a1 = two_link.accelerations_of(A, B, kk, D1, D2, oq1, ov0, ov1, otorque, 0.0, obrake)
                    a0, a1 = a0 + od0, 0.0 if obrake else a1 + od1
                    oq0, oqd0, od0, qdm0 = observer.observed_of(oq0, ov0, od0, a0, qm0, obs_gains[0], obs_disturbance, False,
                                                                 dt)
                    oq1, oqd1, od1, qdm1 = observer.observed_of(oq1, ov1, od1, a1, qm1, obs_gains[1], obs_disturbance, obrake,
                                                                 dt)
            if supervised and not final:  # -- Supervisor.check_reading --
                fk, fj, fv, fx1, fx2, fx3 = -1, -1, nan, nan, nan, nan
                if not math.isfinite(((0.0 + qm0) + qm1) + ((0.0 + qdm0) + qdm1)):
                    fk, fj, fx1, fx2 = F_READING, 0, qm0, qdm0
                    if math.isfinite(qm0) and math.isfinite(qdm0):
                        fj, fx1, fx2 = 1, qm1, qdm1
                    fv = fx1 if not math.isfinite(fx1) else fx2
                elif s_prev and step_tol != step_tol:  # no step tolerance: the jump a joint cannot make
                    if abs(qm0 - sp0) > sup_step[0]:
                        fk, fj, fv, fx1 = F_JUMP, 0, abs(qm0 - sp0), sup_step[0]
                    elif abs(qm1 - sp1) > sup_step[1]:
                        fk, fj, fv, fx1 = F_JUMP, 1, abs(qm1 - sp1), sup_step[1]
                elif s_prev:  # the step the previous reading, its velocity and the model's acceleration explain
                    u0 = supervisor.unexplained_of(qm0, sp0, spd0, sa0, dt)
                    u1 = supervisor.unexplained_of(qm1, sp1, spd1, sa1, dt)
                    if u0 > step_tol:
                        fk, fj, fv, fx1 = F_JUMP, 0, u0, qm0 - sp0
                    elif u1 > step_tol:
                        fk, fj, fv, fx1 = F_JUMP, 1, u1, qm1 - sp1
                if fk < 0:  # (the seed arm states no position or velocity limits: those checks watch nothing)
                    if brakes[p] == 0:  # the brake commanded (a brake that does otherwise is the fault)
                        anchor_on = False
                    else:
                        if not anchor_on:
                            anchor, anchor_on = qm1, True
                        if supervisor.creep_of(qm1, anchor, creep):
                            fk, fj, fv = F_CREEP, 1, qm1 - anchor
                    if fk < 0 and window > 0 and model_tol == model_tol:
                        if not pred_on or since >= window:
                            pr0, pr1, prd0, prd1, sy0, sy1, since, pred_on = qm0, qm1, qdm0, qdm1, qm0, qm1, 0, True
                        elif supervisor.off_prediction_of(qm0, pr0, sy0, model_tol, model_rel):
                            fk, fj, fv, fx1, fx2, fx3 = F_MODEL, 0, qm0 - pr0, qm0, since * dt, pr0
                        elif supervisor.off_prediction_of(qm1, pr1, sy1, model_tol, model_rel):
                            fk, fj, fv, fx1, fx2, fx3 = F_MODEL, 1, qm1 - pr1, qm1, since * dt, pr1
                    s_prev, sp0, sp1, spd0, spd1 = True, qm0, qm1, qdm0, qdm1
                if fk >= 0:
                    Q[k, 0], Q[k, 1], QD[k, 0], QD[k, 1], PHASE[k] = phi, psi, dphi, dpsi, p
                    FAULT_INFO[0], FAULT_INFO[1], FAULT_INFO[2] = fk, fj, fv
                    FAULT_INFO[3], FAULT_INFO[4], FAULT_INFO[5] = fx1, fx2, fx3
                    return k, FAULT, t, nan
            if step == 0 and not final:
                saturated, cross = 0.0, nan  # Supervisor.reset_phase: a new controlled set
                # -- the controller's initial state (phase start) --
                integral = 0.0
                for i in range(REFERENCE_PARAMETERS):
                    ref[i] = refs[p, i]
                if ref_kinds[p] == QUINTIC_TO_GOAL:  # BrakeLockedController(goal=...): from the measured joint
                    g, T = refs[p, 0], refs[p, 1]
                    ref[0], ref[1], ref[2], ref[3], ref[4] = references.quintic_coefficients(qm0, g, qdm0, T)
                    ref[5], ref[6], ref[7], ref[8], ref[9] = T, t, g, qm0, qdm0
                phase_start = t
            elif not final and untils[p, 0] != 0.0 and t - phase_start >= untils[p, 3]:
                j = int(untils[p, 1])
                qj, qdj = (qm0, qdm0) if j == 0 else (qm1, qdm1)
                if abs(qj - untils[p, 2]) <= untils[p, 4] and abs(qdj) <= untils[p, 5]:
                    break  # settled: the next phase starts at this sample
            kind = QUINTIC if ref_kinds[p] == QUINTIC_TO_GOAL else ref_kinds[p]
            y_ref, yd_ref, ydd_ref = _reference(kind, ref, t)
            REF[k], PHASE[k] = y_ref, p
            Q[k, 0], Q[k, 1], QD[k, 0], QD[k, 1] = phi, psi, dphi, dpsi
            QM[k, 0], QM[k, 1] = qm0, qm1
            Kp, Kv, Ki = gains[p, 0], gains[p, 1], gains[p, 2]
            limit = limits[p]
            if kinds[p] == OPERATIONAL:
                sx, sy, sr, e0, e1 = rows[p, 0], rows[p, 1], rows[p, 2], rows[p, 3], rows[p, 4]
                value, rate = two_link.coordinate_of(L, sx, sy, sr, e0, e1, qm0, qm1, qdm0, qdm1)
                error = y_ref - value
                a = coupling.commanded_acceleration_of(ydd_ref, yd_ref, rate, error, integral, Kp, Kv, Ki)
                if not math.isfinite(qm0 + qm1 + qdm0 + qdm1 + a):
                    if final:
                        TAU[k], APPLIED[k], MEASURE[k] = 0.0, 0.0, nan
                        return k, RUNNING, t, nan
                    return k, BAD_READING, t, nan
                tau, _, _, measure = two_link.direct_form_of(A, B, kk, L, D1, D2, sx, sy, sr, e0, e1,
                                                             qm0, qm1, qdm0, qdm1, a, zero_rows[p])
                if not abs(measure) >= tols[p]:
                    if final:  # the last sample records no torque
                        TAU[k], APPLIED[k], MEASURE[k] = 0.0, 0.0, measure
                        return k, RUNNING, t, measure
                    return k, SINGULAR, t, measure
            else:  # BrakeLockedController: computed torque on phi with psi locked
                measure = nan
                error = y_ref - qm0
                a = coupling.commanded_acceleration_of(ydd_ref, yd_ref, qdm0, error, integral, Kp, Kv, Ki)
                M11 = two_link.terms_of(A, B, kk, L, D1, D2, 0.0, qm1, 0.0, 0.0)[0]
                b1 = two_link.terms_of(A, B, kk, L, D1, D2, 0.0, qm1, qdm0, 0.0)[3]
                tau = M11 * a + b1
            clipped = max(-limit, min(limit, tau))
            if clipped == tau:  # not saturated: the integral runs (anti-windup)
                integral = integral + error * dt
            tau = clipped
            TAU[k], MEASURE[k] = tau, measure
            if final:
                APPLIED[k] = tau
                return k, RUNNING, t, measure
            if supervised:  # -- Supervisor.check_command --
                fk, fv, fx1 = -1, nan, nan
                if not math.isfinite(tau):
                    fk, fv = F_TORQUE, tau
                elif sat_time == sat_time and math.isfinite(sat_effort):
                    if supervisor.at_limit_of(tau, sat_effort):
                        saturated += dt
                        if saturated > sat_time:
                            fk, fv, fx1 = F_SATURATED, saturated, sat_effort
                    else:
                        saturated = 0.0
                if fk < 0 and crossing_on and math.isfinite(measure):
                    previous, cross = cross, measure
                    if supervisor.crossed_of(previous, measure):
                        fk, fv, fx1 = F_CROSSED, measure, previous
                elif fk < 0 and not math.isfinite(measure):
                    cross = nan
                if fk >= 0:
                    FAULT_INFO[0], FAULT_INFO[1], FAULT_INFO[2], FAULT_INFO[3] = fk, -1 if fk == F_CROSSED else 0, fv, fx1
                    return k, FAULT, t, measure
                # -- Supervisor.advance_model: the model one sample on under the command at its effort --
                commanded = brakes[p] != 0
                sa0, sa1 = two_link.accelerations_of(A, B, kk, D1, D2, qm1, qdm0, 0.0 if commanded else qdm1,
                                                     min(max(tau, -sat_effort), sat_effort), 0.0, commanded)
                if pred_on:  # semi-implicit Euler
                    pr0, prd0 = supervisor.predicted_of(pr0, prd0, sa0 * dt, dt, False)
                    pr1, prd1 = supervisor.predicted_of(pr1, prd1, sa1 * dt, dt, commanded)
                    since += 1
            if not math.isfinite(tau):
                return k, NONFINITE_TORQUE, t, measure
            if velocity_mode == 2:  # Sensing.hold: the observer predicts with the command at the efforts
                otorque, obrake = min(max(min(max(tau, -effort), effort), -act_limit), act_limit), brakes[p] != 0
            # -- the actuator (Sensing.actuate), the motor's effort (loop and plant clamp alike) --
            if torque_sigma > 0.0:  # Sensing.actuate's noise
                tau_noisy, draws = tau + (0.0 + torque_sigma * stream[draws]), draws + 1
            else:
                tau_noisy = tau + 0.0
            applied = min(max(tau_noisy, -act_limit), act_limit)
            applied = min(max(applied, -effort), effort)
            for f in range(n_faults):  # the motor faults of FaultSchedule.torques
                if f_kind[f] >= FK_WEAK and not t + 1e-12 < f_time[f]:
                    applied = faults.faulty_torque_of(f_kind[f], applied, f_size[f])
            APPLIED[k] = applied
            if stuck:  # write_torques: a stuck brake acts from its time on
                engage = _stuck(brakes[p] != 0, t, b_kind, b_time)
                dphi, dpsi = _engaged(pA, pB, pk, pD1, pD2, psi, dphi, dpsi, held, engage)
                held = engage
                ACTUAL[k] = held
            # -- the plant (NativePlant's fast path on the true arm) --
            p0, p1, w0, w1 = two_link.advance_of(pA, pB, pk, pD1, pD2, phi, psi, dphi, dpsi,
                                                 min(max(applied, -effort), effort), h, substeps, held, coulomb,
                                                 smoothing)
            if not math.isfinite(p0 + p1 + w0 + w1):
                return k, DIVERGED, t, measure
            phi, psi, dphi, dpsi = p0, p1, w0, w1
            k += 1
            t = k * dt
        last = p
    return k, RUNNING, k * dt, nan


def compiled_run(plant, plan, q0, qd0, dt, sensors, actuator, sensing, schedule, supervisor):
    """The kernel's inputs for this run, or None where a part has no compiled form.

    Parameters
    ----------
    plant : Plant
    plan : list of (int, Phase)
        The run's phases with their sample counts.
    q0, qd0 : (n,) ndarray
        The state after the plant's reset [rad, rad/s].
    dt : float
        [s].
    sensors : SensorModel
    actuator : ActuatorModel
    sensing : Sensing
        The run's sensing (its generator draws the torque noise).
    schedule : FaultSchedule
    supervisor : Supervisor or None

    Returns
    -------
    dict or None
    """
    if not actuator.standard:
        return None
    injected = injected_faults(schedule, supervisor, stuck=True)
    if injected is None:
        return None
    del injected["b_index"]  # the one brake
    plant_form = plant.compiled_form()
    if not isinstance(plant_form, PlantForm):
        return None
    forms, untils, start = [], [], 0
    for index, (steps, phase) in enumerate(plan):
        if not clock_known(plan, index, start, dt):
            return None  # its start in the run is known only as the run goes
        start += steps
        controller = phase.controller.compiled_form()
        until = None
        if phase.until is not None:
            test = getattr(phase.until, "compiled_form", None)
            until = test() if test is not None else None
            if until is None:
                return None
        if not isinstance(controller, ControllerForm) or len(phase.brakes) != 1:
            return None
        forms.append(controller)
        untils.append(NO_END_TEST if until is None else until.row())
    if len({f.constants for f in forms}) != 1:
        return None  # one model for the whole run (the supervisor-free loop would allow more; the kernel does not)
    sup = _supervision(supervisor, forms[0].constants)
    if sup is None:
        return None
    total = sum(steps for steps, _ in plan)
    measured = sensing_inputs(sensors, actuator, sensing, 2, 1, total + len(plan) + 1, total)
    measured.update(observer_inputs(sensing, 2))
    observer = sensing.observer
    if observer is not None and _constants(observer.model.kernels) != forms[0].constants:
        return None  # the observer predicts with another model than the controllers'
    refs = np.zeros((len(forms), REFERENCE_PARAMETERS))
    for p, form in enumerate(forms):
        refs[p, :len(form.reference.parameters)] = form.reference.parameters
    return dict(
        model=np.array(forms[0].constants), plant=np.array(plant_form.constants),
        kinds=np.array([int(f.kind) for f in forms], dtype=np.int64),
        phase_steps=np.array([steps for steps, _ in plan], dtype=np.int64),
        brakes=np.array([int(bool(phase.brakes[0])) for _, phase in plan], dtype=np.int64),
        ref_kinds=np.array([int(f.reference.kind) for f in forms], dtype=np.int64), refs=refs,
        rows=np.array([f.row for f in forms], dtype=float), gains=np.array([f.gains for f in forms], dtype=float),
        tols=np.array([f.tol for f in forms], dtype=float), limits=np.array([f.limit for f in forms], dtype=float),
        untils=np.array(untils, dtype=float), q0=np.array(q0, dtype=float), qd0=np.array(qd0, dtype=float),
        dt=float(dt), substeps=int(plant_form.substeps), **measured, effort=plant_form.effort, coulomb=plant_form.coulomb, smoothing=plant_form.smoothing,
        zero_rows=np.array([f.zero_row for f in forms], dtype=float), total=total, **sup, **injected)


#: The brake faults a kernel may take (a brake that slips needs the plant's general loop).
STUCK = ("brake-stuck-off", "brake-stuck-on")


def injected_faults(schedule, supervisor, *, stuck: bool = False, slip: bool = False) -> dict | None:
    """The kernels' form of a run's injected faults (``f_kind`` codes of :data:`INJECTED`,
    ``f_joint``, ``f_time``, ``f_size``; with ``stuck``, the stuck brakes as ``b_kind`` 1 on or 0
    off, ``b_index`` among the passive joints, ``b_time``; with ``slip``, the slipping brakes as
    ``s_index``, ``s_time``, ``s_size`` their holding torque), or None where the Python loop must
    run them: another brake fault, or a NaN reading unsupervised (the controller refuses it in its
    own words)."""
    injected = [(INJECTED.index(fault.kind), j, fault.time, fault.size) for fault, j in schedule.faults
                if fault.kind in INJECTED]
    brakes = [(STUCK.index(fault.kind), schedule.arm.passive.index(j), fault.time) for fault, j in schedule.faults
              if stuck and fault.kind in STUCK]
    slips = [(schedule.arm.passive.index(j), fault.time, fault.size) for fault, j in schedule.faults
             if slip and fault.kind == "brake-slip"]
    if len(injected) + len(brakes) + len(slips) != len(schedule.faults):
        return None
    if supervisor is None and any(code == FK_NAN for code, *_ in injected):
        return None
    faults = dict(f_kind=np.array([f[0] for f in injected], dtype=np.int64),
                  f_joint=np.array([f[1] for f in injected], dtype=np.int64),
                  f_time=np.array([f[2] for f in injected], dtype=float),
                  f_size=np.array([f[3] for f in injected], dtype=float), schedule=schedule)
    if slip:
        faults.update(s_index=np.array([f[0] for f in slips], dtype=np.int64),
                      s_time=np.array([f[1] for f in slips], dtype=float),
                      s_size=np.array([f[2] for f in slips], dtype=float))
    if stuck:
        faults.update(b_kind=np.array([f[0] for f in brakes], dtype=np.int64),
                      b_index=np.array([f[1] for f in brakes], dtype=np.int64),
                      b_time=np.array([f[2] for f in brakes], dtype=float))
    return faults


def observer_inputs(sensing, n: int) -> dict:
    """The kernels' form of the run's velocity observer: ``obs_gains`` (n, 3) its Kalman gains (zero
    without one), ``obs_disturbance`` whether it estimates the disturbance, and ``velocity_mode`` 2
    when there is one."""
    gains, observer = np.zeros((n, 3)), sensing.observer
    if observer is None:
        return dict(obs_gains=gains, obs_disturbance=False)
    gains[:, :observer.gains.shape[1]] = observer.gains
    return dict(obs_gains=gains, obs_disturbance=bool(observer.settings.disturbance), velocity_mode=2)


def sensing_inputs(sensors, actuator, sensing, n: int, r: int, reads: int, writes: int) -> dict:
    """The kernels' form of the standard sensor and actuator models on ``n`` joints and ``r``
    motors: ``velocity_mode`` (-1 ideal, 0 exact, 1 backward difference), ``quantum`` (n,),
    ``alpha`` (the low-pass, NaN for none), ``act_limit`` the actuator's saturation, and the noise:
    ``position_sigma`` (n,) and ``torque_sigma`` (0: none) over ``stream``, the run's generator's
    standard normals drawn ahead for at most ``reads`` readings and ``writes`` commands, consumed in
    the order the Python loop draws them (a reading's position noise, a command's torque noise)."""
    if sensors.ideal:
        velocity_mode, quantum, alpha = -1, np.zeros(n), math.nan
    else:
        velocity_mode = 0 if sensors.velocity == "exact" else 1
        quantum = np.zeros(n) if sensing.quantum is None else np.array(sensing.quantum, dtype=float)
        alpha = math.nan if sensing.alpha is None else float(sensing.alpha)
    position = np.zeros(n) if sensors.position_noise is None else np.array(sensors.position_noise, dtype=float)
    torque = float(actuator.torque_noise) if not actuator.ideal else 0.0
    count = (reads * n if sensors.position_noise is not None else 0) + (writes * r if torque > 0 else 0)
    # Generator.normal(0, sigma) is 0 + sigma * the next standard normal: the same stream, drawn ahead.
    stream = sensing.rng.standard_normal(max(1, count))
    return dict(velocity_mode=velocity_mode, quantum=quantum, alpha=alpha, stream=stream, position_sigma=position,
                position_noise=sensors.position_noise is not None, torque_sigma=torque,
                act_limit=math.inf if actuator.torque_limit is None else float(actuator.torque_limit))


def _constants(kernels):
    """The seed arm's ``(A, B, k, L, D1, D2)`` of a model's kernels, or None for another model."""
    if not isinstance(kernels, two_link.TwoLinkKernels):
        return None
    return (kernels.A, kernels.B, kernels.k, kernels.L, kernels.D1, kernels.D2)


def _supervision(supervisor, constants) -> dict | None:
    """The kernel's form of the run's supervisor (its monitors' thresholds and the model), or None
    where the kernel's supervisor is not the same: a model other than the seed arm the controllers
    use, or one whose prediction needs dry friction or stiff damping (the Python loop then runs)."""
    inf = math.inf
    if supervisor is None:
        off = np.array(NO_MONITORS + (inf,))
        return dict(sup=off, sup_step=np.full(2, inf), supervisor=None)
    arm, model, checks = supervisor.arm, supervisor.model, supervisor.readings
    kernels = arm.kernels
    if (model.step is not None or model.coulomb is not None or _constants(kernels) != constants
            or model.damping is not None
            or np.isfinite(np.concatenate((checks.lower, checks.upper, checks.velocity))).any()):
        return None
    sup = np.append(monitor_thresholds(supervisor), float(arm.limits.effort[arm.active[0]]))
    return dict(sup=sup, sup_step=np.array(checks.max_step, dtype=float), supervisor=supervisor)


#: The kernels' thresholds of a run without a supervisor (``sup[0]`` 0: every monitor off).
NO_MONITORS = (0.0, math.nan, math.nan, 0.0, math.nan, 0.0, math.nan, 0.0)


def monitor_thresholds(supervisor) -> np.ndarray:
    """The kernels' ``sup`` of a supervisor: on, step tolerance, brake creep, model window in
    samples, model tolerance, relative tolerance, saturation time, crossing (NaN or 0 for a check
    switched off)."""
    config, model = supervisor.config, supervisor.model
    optional = [math.nan if v is None else float(v) for v in (config.step_tolerance, config.brake_creep,
                                                             config.model_tolerance, config.saturation_time)]
    return np.array([1.0, optional[0], optional[1], float(model.window or 0), optional[2], float(config.model_relative),
                     optional[3], float(bool(config.crossing))])


def run_compiled(inputs: dict) -> tuple:
    """Run the kernel on the inputs of :func:`compiled_run`.

    Parameters
    ----------
    inputs : dict

    Returns
    -------
    k : int
        Index of the last row written.
    code : int
        :data:`RUNNING` or the stop code.
    t : float
        Time of the stop [s].
    measure : float
        Singularity measure at the stop.
    rows : tuple of ndarray
        ``Q``, ``QD`` (N + 1, 2), ``TAU``, ``APPLIED`` (N + 1, 1), ``MEASURE`` (N + 1,), ``REF``
        (N + 1, 1), ``PHASE`` (N + 1,) the phase of each row, ``STARTS`` the start time of each phase (NaN if not begun),
        ``QM`` (N + 1, 2) the encoders' readings, ``FAULT_INFO`` (6,) a fault found (:func:`fault_of`),
        ``ACTUAL`` (N + 1, 1) what the brake did (a stuck one is not its command).
    """
    n = inputs["total"] + 1
    Q, QD = np.zeros((n, 2)), np.zeros((n, 2))
    TAU, APPLIED, MEASURE, REF = np.zeros(n), np.zeros(n), np.full(n, math.nan), np.full(n, math.nan)
    PHASE, STARTS = np.zeros(n, dtype=np.int64), np.full(len(inputs["kinds"]), math.nan)
    QM, FAULT_INFO = np.full((n, 2), math.nan), np.full(6, math.nan)
    ACTUAL = np.zeros(n, dtype=np.bool_)
    names = ("model", "plant", "kinds", "phase_steps", "brakes", "ref_kinds", "refs", "rows", "gains", "tols",
             "limits", "untils", "q0", "qd0", "dt", "substeps", "quantum", "velocity_mode", "alpha", "stream",
             "position_sigma", "position_noise", "torque_sigma",
             "act_limit", "effort", "coulomb", "smoothing", "zero_rows", "sup", "sup_step", "f_kind", "f_joint",
             "f_time", "f_size", "b_kind", "b_time", "obs_gains", "obs_disturbance")
    k, code, t, measure = _kernel()(*(inputs[name] for name in names), Q, QD, TAU, APPLIED, MEASURE, REF, PHASE, STARTS,
                                    QM, ACTUAL, FAULT_INFO)
    return int(k), int(code), float(t), float(measure), (Q, QD, TAU[:, None], APPLIED[:, None], MEASURE, REF[:, None],
                                                         PHASE, STARTS, QM, FAULT_INFO, ACTUAL[:, None])


def fault_of(inputs: dict, t: float, info) -> FaultRecord:
    """The supervisor's record of the fault the kernel found (``FAULT_INFO``), worded as the Python
    supervisor words it (:func:`passivearm.supervisor.fault_detail`)."""
    supervisor = inputs["supervisor"]
    kind, count = FAULT_KINDS[int(info[0])]
    j = None if info[1] < 0 else int(info[1])
    value, numbers = float(info[2]), [float(v) for v in info[3:3 + count]]
    detail = fault_detail(kind, supervisor.arm, supervisor.config, j, value, *numbers)
    return FaultRecord(float(t), kind, None if j is None else supervisor.arm.joints[j], value, detail)
