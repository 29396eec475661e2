"""A whole run of a URDF arm as one compiled kernel (numba): the tree engine behind :func:`simulate`.

Each stage's arithmetic is the function the Python cycle calls for it, compiled in: the arm's
dynamics are :mod:`passivearm.models.tree`'s recursions, the coupling law :mod:`passivearm._law`'s
direct form on them, eq. (15) :func:`passivearm.coupling.commanded_acceleration_of`, the
references, sensors, injected faults, observer and the supervisor's monitors their modules' float
functions (:func:`passivearm.sim.compiled.register_float_functions` names them); the kernel
strings them together in the cycle's order (:mod:`passivearm.sim.cycle`).

:func:`~passivearm.sim.simulate` hands a run to this engine when every part of it has a compiled
form: phases whose controllers are operational (joints held or not; every position or joint
coordinate's reference a step, triangle, quintic, velocity ramp or an optimal swing's joint
trajectory, the rotation rows' an orientation reference) or brake-locked (such a reference, or a
quintic to a goal from where the joints are), optionally ending when joints have settled, each
phase's controller on its own clock; the native plant on compiled tree dynamics with every brake
holding (engaging a moving joint an impact; Coulomb and viscous friction; the position and
velocity limits watched); the standard sensor and actuator models (white position noise,
quantization, differences and a low-pass, or the velocity observer; torque noise, saturation);
injected sensor, motor and brake faults (a brake that slips: the plant's general loop); the
supervisor's monitors (:mod:`passivearm.supervisor`) on a model without dry friction or stiff
damping, or none. Everything else -- drives, stick-slip friction, the drive electronics, a
supervised model with dry friction, switching and adaptive controllers -- takes the Python cycle,
which stays the reference (``tests/test_compiled_tree.py`` holds the two together to 1e-12).
"""

from __future__ import annotations

import math
import threading

import numpy as np

from .. import _forms, _law, _numba_cache, coupling, references, supervisor
from .._forms import (
    LIMIT,  # the true state left the arm's position (``INFO[2] == 0``) or velocity (1) limits
    NO_END_TEST,
    REFERENCE_PARAMETERS,
    ControllerKind,
    ReferenceKind,
    TreeControllerForm,
    TreePlantForm,
)
from ..models import rotations, tree
from . import compiled, faults, observer, sensors
from .compiled import BAD_READING, DIVERGED, FAULT, NONFINITE_TORQUE, RUNNING, SINGULAR

OPERATIONAL, BRAKE_LOCKED = int(ControllerKind.OPERATIONAL), int(ControllerKind.BRAKE_LOCKED)
QUINTIC, QUINTIC_TO_GOAL = int(ReferenceKind.QUINTIC), int(ReferenceKind.QUINTIC_TO_GOAL)
ROTATION, TRAJECTORY = int(ReferenceKind.ROTATION), int(ReferenceKind.TRAJECTORY)

_KERNEL = None
_KERNEL_LOCK = threading.Lock()


def _kernel():
    """The compiled kernel (numba compiles it on first use and caches it on disk)."""
    global _KERNEL
    with _KERNEL_LOCK:
        if _KERNEL is None:
            import numba

            compiled.register_float_functions(*_HELPERS, rotations.log3_of, rotations.exp3_of, references._smoothstep)
            _numba_cache.drop_stale(__file__, (__file__, tree.__file__, _law.__file__, references.__file__,
                                               compiled.__file__, _forms.__file__, supervisor.__file__,
                                               rotations.__file__, coupling.__file__, sensors.__file__, faults.__file__,
                                               observer.__file__))
            _KERNEL = numba.njit(cache=True, nogil=True)(_run)
    return _KERNEL


def _refused(A, measure, tol, M, passive, held):
    """:func:`passivearm.coupling._refused` on the direct form's system ``A`` (n, n), its
    reference the released passive joints' inertia (``passive`` less the ``held`` ones) in ``M``."""
    if abs(measure) >= tol:
        return False
    if measure == 0.0 or not math.isfinite(measure):
        return True
    n = A.shape[0]
    if n <= 2:
        return True
    rows = np.empty((n, n))
    for i in range(n):
        norm = np.sqrt(np.sum(A[i] * A[i]))
        for j in range(n):
            rows[i, j] = A[i, j] / norm
    free, m = np.empty(passive.shape[0], dtype=np.int64), 0
    for i in range(passive.shape[0]):
        if not held[passive[i]]:
            free[m] = passive[i]
            m += 1
    return not 1.0 / np.linalg.cond(rows) >= tol * coupling.passive_rcond_of(M, free[:m])


def _system(M, J, spec, A):
    """``A = [M_P; J_C]`` of the direct form (as :func:`passivearm._law.direct_form` builds it)."""
    n, k, r = spec[0], spec[1], spec[2]
    for i in range(k):
        for j in range(n):
            A[i, j] = M[spec[3 + i], j]
    for i in range(r):
        row = spec[3 + k + i]
        for j in range(n):
            A[k + i, j] = J[row, j] if row < _law.TIP_ROWS else 0.0
        if row >= _law.TIP_ROWS:
            A[k + i, row - _law.TIP_ROWS] = 1.0


def _run(mP, mI, mR, mV, mX, mY, pP, pI, pR, pV, pX, pY, kinds, phase_steps, clocks, brakes, ref_kinds, refs, table, S,
         E, specs, helds, zero_rows, gains, tols, limits, untils, active, passive, effort, coulomb, smoothing, substeps, q0, qd0, dt,
         quantum, velocity_mode, alpha, stream, position_sigma, position_noise, torque_sigma, act_limit, lower, upper,
         fastest, sup, sup_step, sup_lower, sup_upper,
         sup_velocity, sup_effort, f_kind, f_joint, f_motor, f_time, f_size, b_kind, b_index, b_time, s_index, s_time,
         s_size, obs_gains,
         obs_disturbance, Q, QD, TAU, APPLIED, MEASURE, REF, PHASE,
         STARTS, QM, ACTUAL, INFO):
    """The loop of :func:`passivearm.sim.simulate` for the supported parts (see the module docstring).

    ``m*`` are the controller's model and ``p*`` the plant's arm (:class:`~passivearm.models.tree.CompiledTree`
    arrays, each with its own scratch). Per phase ``p``: ``kinds[p]``, ``phase_steps[p]``, ``clocks[p]``
    the time its controller sees at its first sample (NaN: the run's), ``brakes[p]``
    (per passive joint), per coordinate ``ref_kinds[p, i]`` and ``refs[p, i]`` (a trajectory's knots in
    ``table``), the coordinates'
    ``S[p]``, ``E[p]``, the law's ``specs[p]`` and ``zero_rows[p]``, ``helds[p]`` per joint 1 where the
    controller holds a passive joint (sequential release), ``gains[p]``, ``tols[p]``,
    ``limits[p]`` per motor and ``untils[p]`` the settling test (rows of
    :meth:`passivearm._forms.SettledForm.row`, every one of which must hold). Writes rows 0..k of the outputs and
    the start of each phase begun (``STARTS``); returns ``(k, stop code, t, measure)``; a limit
    stop leaves ``INFO`` = (joint, value, 0 position or 1 velocity).

    With ``sup[0]`` the supervisor's monitors run as :class:`passivearm.supervisor.Supervisor`'s do
    on the controller's model (``sup`` as in :func:`passivearm.sim.compiled._run`; ``sup_step``,
    ``sup_lower``, ``sup_upper``, ``sup_velocity`` per joint the reading checks' thresholds,
    ``sup_effort`` the model's motors); a fault found returns :data:`~passivearm.sim.compiled.FAULT`
    with ``INFO`` = (kind code, joint, value, numbers...). ``f_kind``, ``f_joint``, ``f_motor`` (a
    motor fault's position among the motors), ``f_time``, ``f_size`` are the injected faults
    (codes of :data:`~passivearm.sim.compiled.INJECTED`), ``b_kind`` (1 stuck on, 0 off), ``b_index``,
    ``b_time`` the stuck brakes, and ``ACTUAL`` records what the brakes did. ``velocity_mode`` 2 is the velocity
    observer (:class:`passivearm.sim.VelocityObserver` on the controller's model, ``obs_gains``
    (n, 3) its Kalman gains, ``obs_disturbance`` whether it estimates the disturbance).
    """
    n, r, npass = q0.shape[0], active.shape[0], passive.shape[0]
    nan = math.nan
    q, qd = q0.copy(), qd0.copy()
    held, wanted = np.zeros(npass, dtype=np.bool_), np.zeros(npass, dtype=np.bool_)  # the brakes' state
    free = np.ones(n, dtype=np.int64)
    _brakes_at(brakes[0], 0.0, b_kind, b_index, b_time, held)  # as the arm was reset
    grip = held.copy()  # the plant's grip: a brake that slips is engaged and not locked
    grips = np.full(npass, math.inf)  # the brakes' holding torques (a brake-slip fault lowers one)
    _slip_onset(0.0, s_index, s_time, s_size, grips)
    for i in range(npass):
        if held[i]:
            free[passive[i]] = 0
    qm, qdm, prev, vel = q.copy(), qd.copy(), np.zeros(n), np.zeros(n)
    have_previous, have_velocity = False, False
    ref, integral, errors = np.zeros((r, REFERENCE_PARAMETERS)), np.zeros(r), np.zeros(r)
    y_ref, yd_ref, ydd_ref = np.zeros(r), np.zeros(r), np.zeros(r)
    acc, tau, qdd, applied, locked = np.zeros(r), np.zeros(r), np.zeros(n), np.zeros(r), np.zeros(n)
    out, J, Jdqd, A = np.zeros((2, r)), np.zeros((6, n)), np.zeros(6), np.zeros((n, n))
    turn, R_ref, vector, still = np.zeros((3, 3)), np.zeros((3, 3)), np.zeros(3), np.zeros(n)
    observing, obrakes = False, np.ones(npass, dtype=np.bool_)  # the velocity observer's state
    oq, oqd, od, ov, otorque, ofree = np.zeros(n), np.zeros(n), np.zeros(n), np.zeros(n), np.zeros(n), np.ones(n, np.int64)
    n_faults, affected = f_kind.shape[0], np.zeros(n, dtype=np.int64)
    faulty = n_faults > 0 or b_kind.shape[0] > 0 or s_index.shape[0] > 0
    frozen, begun = np.zeros(n_faults), np.zeros(n_faults, dtype=np.bool_)  # a freeze's reading; a spike given
    h = dt / substeps
    k, draws, last, phase_start, shift = 0, 0, 0, 0.0, 0.0
    # -- the supervisor's state (passivearm.supervisor: its monitors) --
    supervised = sup[0] != 0.0
    step_tol, creep, window, model_tol, model_rel = sup[1], sup[2], int(sup[3]), sup[4], sup[5]
    sat_time, crossing_on = sup[6], sup[7] != 0.0
    sat_on = sat_time == sat_time and np.isfinite(sup_effort).any()
    s_prev = False  # the previous reading (ReadingChecks, ModelPrediction.advance)
    sp, spd, sa, u = np.zeros(n), np.zeros(n), np.zeros(n), np.zeros(n)
    anchor_on, anchor = np.zeros(npass, dtype=np.bool_), np.zeros(npass)  # BrakeCreep
    pred_on, since = False, 0  # ModelPrediction
    pr, prd, sy, model_free = np.zeros(n), np.zeros(n), np.zeros(n), np.ones(n, dtype=np.int64)
    saturated, cross = 0.0, nan  # Saturation, SingularCrossing
    phases = kinds.shape[0]
    holding = np.zeros(phases, dtype=np.int64)  # how many joints each phase's controller holds
    for p in range(phases):
        for j in range(n):
            holding[p] += helds[p, j]
    for p in range(phases + 1):
        final = p == phases
        if final:
            p = last
        t = k * dt
        if not final:
            STARTS[p] = t
            shift = clocks[p] - t if clocks[p] == clocks[p] else 0.0  # the controller's time less the run's
            _brakes_at(brakes[p], t, b_kind, b_index, b_time, wanted)  # set_brakes, through the brake faults
            if _slip_onset(t, s_index, s_time, s_size, grips) or _changed(held, wanted):
                qd = _switch(pP, pI, pR, pV, pX, pY, q, qd, passive, grip, wanted, free)
            held[:] = wanted
        steps = 0 if final else phase_steps[p]
        for step in range(steps + 1):
            if final and step > 0:
                break
            if not final and step == steps:
                break
            for i in range(npass):
                ACTUAL[k, i] = held[i]
            # -- read (Sensing.measure) --
            if velocity_mode < 0 and n_faults == 0:  # ideal sensors: the true state
                for j in range(n):
                    qm[j], qdm[j] = q[j], qd[j]
            else:
                for j in range(n):
                    value = q[j]
                    if position_noise:  # Sensing.measure's white position noise
                        value, draws = value + (0.0 + position_sigma[j] * stream[draws]), draws + 1
                    qm[j], affected[j] = sensors.quantized_of(value, quantum[j]), 0
                compiled.read_faults(f_kind, f_joint, f_time, f_size, frozen, begun, t, qm, affected)
                if velocity_mode <= 0:  # the exact velocity (a faulty encoder's: NaN or zero)
                    for j in range(n):
                        qdm[j] = qd[j] if affected[j] == 0 else (nan if affected[j] == 1 else 0.0)
                elif velocity_mode == 1:
                    for j in range(n):
                        v = sensors.differenced_of(qm[j], prev[j], vel[j], alpha, dt, have_previous, have_velocity)
                        prev[j], vel[j], qdm[j] = qm[j], v, v
                    have_previous, have_velocity = True, True
                elif not observing:  # VelocityObserver.update: the first reading starts it, at rest
                    for j in range(n):
                        oq[j], oqd[j], od[j], qdm[j] = qm[j], 0.0, 0.0, 0.0
                    observing = True
                else:  # predict with the model under the torque held, correct with the reading
                    for j in range(n):
                        ov[j], ofree[j] = oqd[j], 1
                    for i in range(npass):
                        if obrakes[i]:
                            ov[passive[i]], ofree[passive[i]] = 0.0, 0
                    predicted = tree.forward_dynamics(mP, mI, mR, mV, mX, mY, oq, ov, otorque, ofree)
                    for j in range(n):
                        a = predicted[j] + od[j] if ofree[j] else 0.0
                        oq[j], oqd[j], od[j], qdm[j] = observer.observed_of(oq[j], ov[j], od[j], a, qm[j], obs_gains[j],
                                                                           obs_disturbance, ofree[j] == 0, dt)
            if supervised and not final:  # -- Supervisor.check_reading --
                fault = _check_reading(qm, qdm, s_prev, sp, spd, sa, step_tol, sup_step, sup_lower, sup_upper,
                                       sup_velocity, dt, INFO)
                if not fault:  # BrakeCreep
                    for i in range(npass):
                        j = passive[i]
                        if brakes[p, i] == 0:
                            anchor_on[i] = False
                            continue
                        if not anchor_on[i]:
                            anchor[i], anchor_on[i] = qm[j], True
                        if supervisor.creep_of(qm[j], anchor[i], creep):
                            INFO[0], INFO[1], INFO[2], fault = compiled.F_CREEP, j, qm[j] - anchor[i], True
                            break
                if not fault and window > 0 and model_tol == model_tol:  # ModelPrediction.check
                    if not pred_on or since >= window:
                        for j in range(n):
                            pr[j], prd[j], sy[j] = qm[j], qdm[j], qm[j]
                        since, pred_on = 0, True
                    else:
                        for j in range(n):
                            if supervisor.off_prediction_of(qm[j], pr[j], sy[j], model_tol, model_rel):
                                INFO[0], INFO[1], INFO[2], INFO[3] = compiled.F_MODEL, j, qm[j] - pr[j], qm[j]
                                INFO[4], INFO[5], fault = since * dt, pr[j], True
                                break
                if fault:
                    for j in range(n):
                        Q[k, j], QD[k, j] = q[j], qd[j]
                    PHASE[k] = p
                    return k, FAULT, t, nan
                s_prev = True
                for j in range(n):
                    sp[j], spd[j] = qm[j], qdm[j]
            kind = kinds[p]
            if step == 0 and not final:  # -- the controller's initial state --
                saturated, cross = 0.0, nan  # Supervisor.reset_phase: a new controlled set
                for i in range(r):
                    integral[i] = 0.0
                    for c in range(REFERENCE_PARAMETERS):
                        ref[i, c] = refs[p, i, c]
                    if ref_kinds[p, i] == QUINTIC_TO_GOAL:  # from the measured joint
                        g, T, j = refs[p, i, 0], refs[p, i, 1], active[i]
                        a0, a1, a3, a4, a5 = references.quintic_coefficients(qm[j], g, qdm[j], T)
                        ref[i, 0], ref[i, 1], ref[i, 2], ref[i, 3], ref[i, 4] = a0, a1, a3, a4, a5
                        ref[i, 5], ref[i, 6], ref[i, 7], ref[i, 8], ref[i, 9] = T, t + shift, g, qm[j], qdm[j]
                phase_start = t
            elif not final and untils[p, 0, 0] != 0.0 and t - phase_start >= untils[p, 0, 3]:
                settled = True
                for c in range(untils.shape[1]):
                    row = untils[p, c]
                    if row[0] != 0.0:
                        j = int(row[1])
                        settled = settled and abs(qm[j] - row[2]) <= row[4] and abs(qdm[j]) <= row[5]
                if settled:
                    break  # settled: the next phase starts at this sample
            rotating = False
            for i in range(r):
                rk = QUINTIC if ref_kinds[p, i] == QUINTIC_TO_GOAL else ref_kinds[p, i]
                if rk == ROTATION:  # RotationQuintic.rotation_at and TaskReference.at: exp3(s w) R0, log3 of it
                    rotating = True
                    axis, T = int(ref[i, 0]), ref[i, 4]
                    s, ds, dds = references._smoothstep((t + shift - ref[i, 5]) / T)
                    rotations.exp3_of(s * ref[i, 1], s * ref[i, 2], s * ref[i, 3], turn)
                    for a in range(3):
                        for b in range(3):
                            total = 0.0
                            for c in range(3):
                                total += turn[a, c] * ref[i, 6 + 3 * c + b]
                            R_ref[a, b] = total
                    rotations.log3_of(R_ref, vector)
                    y_ref[i], yd_ref[i], ydd_ref[i] = vector[axis], ref[i, 1 + axis] * (ds / T), ref[i, 1 + axis] * (
                        dds / (T * T))
                elif rk == TRAJECTORY:
                    y_ref[i], yd_ref[i], ydd_ref[i] = _trajectory(table, int(ref[i, 3]), int(ref[i, 2]),
                                                                  t + shift - ref[i, 1])
                else:
                    y_ref[i], yd_ref[i], ydd_ref[i] = compiled._reference(rk, ref[i], t + shift)
                REF[k, i] = y_ref[i]
            PHASE[k] = p
            for j in range(n):
                Q[k, j], QD[k, j], QM[k, j] = q[j], qd[j], qm[j]
            Kp, Kv, Ki = gains[p, 0], gains[p, 1], gains[p, 2]
            # -- the controller's step --
            finite = 0.0
            for j in range(n):
                finite += qm[j] + qdm[j]
            if kind == OPERATIONAL:
                tree.coordinate_readout(mP, mI, mR, mV, S[p], E[p], qm, qdm, out)
                if rotating:  # the rotation rows' errors: log3(R_ref R^T), R the tip's (the readout's)
                    Rt = mV[8, 1:4]
                    for a in range(3):
                        for b in range(3):
                            total = 0.0
                            for c in range(3):
                                total += R_ref[a, c] * Rt[b, c]
                            turn[a, b] = total
                    rotations.log3_of(turn, vector)
                for i in range(r):
                    errors[i] = y_ref[i] - out[0, i]
                    if ref_kinds[p, i] == ROTATION:
                        errors[i] = vector[int(ref[i, 0])]
                    acc[i] = coupling.commanded_acceleration_of(ydd_ref[i], yd_ref[i], out[1, i], errors[i], integral[i], Kp,
                                                                Kv, Ki)
                    finite += acc[i]
                if not math.isfinite(finite):
                    if final:
                        for i in range(r):
                            TAU[k, i], APPLIED[k, i] = 0.0, 0.0
                        MEASURE[k] = nan
                        return k, RUNNING, t, nan
                    return k, BAD_READING, t, nan
                if holding[p]:  # sequential release: the held joints' rows drop out, their velocity zero
                    for j in range(n):
                        locked[j] = 0.0 if helds[p, j] else qdm[j]
                    tree.terms_into(mP, mI, mR, mV, mX, mY, qm, locked, J, Jdqd)
                    measure = _held_law(mY[:n], mY[2 * n + 1], J, Jdqd, S[p], E[p], acc, passive, active, helds[p],
                                        zero_rows[p], tau, A)
                else:
                    tree.terms_into(mP, mI, mR, mV, mX, mY, qm, qdm, J, Jdqd)
                    measure = _law.direct_form(mY[:n], mY[2 * n + 1], J, Jdqd, acc, specs[p], zero_rows[p, 0],
                                               zero_rows[p, 1], tau, qdd)
                system = A[:n - holding[p], :n - holding[p]]
                if not abs(measure) >= tols[p]:
                    if not holding[p]:
                        _system(mY[:n], J, specs[p], A)
                    if _refused(system, measure, tols[p], mY[:n], passive, helds[p]):
                        if final:  # the last sample records no torque
                            for i in range(r):
                                TAU[k, i], APPLIED[k, i] = 0.0, 0.0
                            MEASURE[k] = measure
                            return k, RUNNING, t, measure
                        return k, SINGULAR, t, measure
            else:  # BrakeLockedController: computed torque on the active joints, the passive ones locked
                measure = nan
                for j in range(n):
                    locked[j] = qdm[j]
                for i in range(npass):
                    locked[passive[i]] = 0.0
                for i in range(r):
                    j = active[i]
                    errors[i] = y_ref[i] - qm[j]
                    acc[i] = coupling.commanded_acceleration_of(ydd_ref[i], yd_ref[i], locked[j], errors[i], integral[i], Kp,
                                                                Kv, Ki)
                M = tree.mass_matrix(mP, mI, mR, mV, mX, mY, qm)
                b = tree.inverse_dynamics(mP, mI, mR, mV, mX, mY, qm, locked, still)
                for i in range(r):
                    total = 0.0
                    for c in range(r):
                        total += M[active[i], active[c]] * acc[c]
                    tau[i] = total + b[active[i]]
            clipped_any = False
            for i in range(r):
                value = tau[i]
                clipped = max(-limits[p, i], min(limits[p, i], value))
                if clipped != value:
                    clipped_any = True
                tau[i] = clipped
            if not clipped_any:  # the integral runs (anti-windup)
                for i in range(r):
                    integral[i] = integral[i] + errors[i] * dt
            total = 0.0
            for i in range(r):
                TAU[k, i] = tau[i]
                total += tau[i]
            MEASURE[k] = measure
            if final:
                for i in range(r):
                    APPLIED[k, i] = tau[i]
                return k, RUNNING, t, measure
            if supervised:  # -- Supervisor.check_command --
                fault = False
                if not math.isfinite(total):
                    for i in range(r):
                        if not math.isfinite(tau[i]):
                            INFO[0], INFO[1], INFO[2], fault = compiled.F_TORQUE, active[i], tau[i], True
                            break
                elif sat_on:
                    at_limit = False
                    for i in range(r):
                        at_limit = at_limit or supervisor.at_limit_of(tau[i], sup_effort[i])
                    if not at_limit:
                        saturated = 0.0
                    else:
                        saturated += dt
                        if saturated > sat_time:
                            worst, most = 0, -1.0
                            for i in range(r):
                                share = abs(tau[i]) / sup_effort[i]
                                if share > most:
                                    worst, most = i, share
                            INFO[0], INFO[1], INFO[2] = compiled.F_SATURATED, active[worst], saturated
                            INFO[3], fault = sup_effort[worst], True
                if not fault and crossing_on and math.isfinite(measure):
                    previous, cross = cross, measure
                    if supervisor.crossed_of(previous, measure):
                        INFO[0], INFO[1], INFO[2], INFO[3], fault = compiled.F_CROSSED, -1, measure, previous, True
                elif not fault and not math.isfinite(measure):
                    cross = nan
                if fault:
                    return k, FAULT, t, measure
                # -- Supervisor.advance_model: the model one sample on under the command at its effort --
                for j in range(n):
                    u[j], locked[j], model_free[j] = 0.0, spd[j], 1
                for i in range(r):
                    u[active[i]] = min(max(tau[i], -sup_effort[i]), sup_effort[i])
                for i in range(npass):
                    if brakes[p, i] != 0:
                        locked[passive[i]], model_free[passive[i]] = 0.0, 0
                accelerations = tree.forward_dynamics(mP, mI, mR, mV, mX, mY, sp, locked, u, model_free)
                for j in range(n):
                    sa[j] = accelerations[j]
                if pred_on:  # semi-implicit Euler
                    for j in range(n):
                        pr[j], prd[j] = supervisor.predicted_of(pr[j], prd[j], sa[j] * dt, dt, model_free[j] == 0)
                    since += 1
            if not math.isfinite(total):
                return k, NONFINITE_TORQUE, t, measure
            if velocity_mode == 2:  # Sensing.hold: the observer predicts with the command at the efforts
                for j in range(n):
                    otorque[j] = 0.0
                for i in range(r):
                    otorque[active[i]] = min(max(min(max(tau[i], -effort[i]), effort[i]), -act_limit), act_limit)
                for i in range(npass):
                    obrakes[i] = brakes[p, i] != 0
            # -- actuate (Sensing.actuate, the motors' effort) --
            for i in range(r):
                if torque_sigma > 0.0:  # Sensing.actuate's noise
                    value, draws = tau[i] + (0.0 + torque_sigma * stream[draws]), draws + 1
                else:
                    value = tau[i] + 0.0
                applied[i] = min(max(min(max(value, -act_limit), act_limit), -effort[i]), effort[i])
            for f in range(n_faults):  # the motor faults of FaultSchedule.torques
                if f_kind[f] >= compiled.FK_WEAK and not t + 1e-12 < f_time[f]:
                    applied[f_motor[f]] = faults.faulty_torque_of(f_kind[f], applied[f_motor[f]], f_size[f])
            for i in range(r):
                APPLIED[k, i] = applied[i]
            if faulty:  # write_torques: a brake fault acts from its time on
                _brakes_at(brakes[p], t, b_kind, b_index, b_time, wanted)
                if _slip_onset(t, s_index, s_time, s_size, grips) or _changed(held, wanted):
                    qd = _switch(pP, pI, pR, pV, pX, pY, q, qd, passive, grip, wanted, free)
                held[:] = wanted
                for i in range(npass):
                    ACTUAL[k, i] = held[i]
            # -- the plant (NativePlant's tree fast path on the true arm) --
            if np.isinf(grips).all():
                q_next, qd_next = tree.advance(pP, pI, pR, pV, pX, pY, q, qd, applied, active, effort, coulomb,
                                               smoothing, h, substeps, free)
            else:  # the general loop: which engaged brakes grip, kinetic torque on the ones that slip
                q_next, qd_next = _advance_slipping(pP, pI, pR, pV, pX, pY, q, qd, applied, active, passive, effort,
                                                    coulomb, smoothing, h, substeps, held, grip, grips, free)
            total = 0.0
            for j in range(n):
                total += q_next[j] + qd_next[j]
            if not math.isfinite(total):
                return k, DIVERGED, t, measure
            q, qd = q_next, qd_next
            k += 1
            t = k * dt
            for j in range(n):  # SimulatedArm's limits: the true state, with the slack
                slack = 1e-9 * max(1.0, abs(q[j]))
                if q[j] < lower[j] - slack or q[j] > upper[j] + slack or abs(qd[j]) > fastest[j]:
                    for c in range(n):
                        Q[k, c], QD[k, c] = q[c], qd[c]
                    for i in range(npass):
                        ACTUAL[k, i] = held[i]
                    PHASE[k] = p
                    for c in range(n):
                        x = q[c]
                        slack = 1e-9 * max(1.0, abs(x))
                        if x < lower[c] - slack or x > upper[c] + slack:
                            INFO[0], INFO[1], INFO[2] = c, x, 0.0
                            return k, LIMIT, t, measure
                    for c in range(n):
                        if abs(qd[c]) > fastest[c]:
                            INFO[0], INFO[1], INFO[2] = c, qd[c], 1.0
                            return k, LIMIT, t, measure
        last = p
    return k, RUNNING, k * dt, nan


def _trajectory(table, offset, knots, s):
    """:meth:`passivearm.plan.optimal.JointTrajectory.state` of one joint ``s`` seconds into the
    motion: its knots' times, positions, velocities and accelerations from ``table[offset:]``."""
    size = knots + 1
    times, q = table[offset:offset + size], table[offset + size:offset + 2 * size]
    v, a = table[offset + 2 * size:offset + 3 * size], table[offset + 3 * size:offset + 4 * size]
    if s <= 0.0:
        return q[0], v[0], a[0]
    if s >= times[knots]:
        return q[knots], 0.0, 0.0
    k = min(np.searchsorted(times, s, side="right") - 1, knots - 1)
    h, x = times[k + 1] - times[k], s - times[k]
    a0, a1 = a[k], a[k + 1]
    jerk = (a1 - a0) / h
    return (q[k] + v[k] * x + 0.5 * a0 * x * x + jerk * x ** 3 / 6.0, v[k] + a0 * x + 0.5 * jerk * x * x,
            a0 + jerk * x)


def _brakes_at(command, t, b_kind, b_index, b_time, out):
    """:meth:`passivearm.sim.faults.FaultSchedule.brakes`: what the brakes do at ``t`` for the
    ``command`` (one per passive joint), a stuck brake (``b_kind`` 1 on, 0 off) from its time on."""
    for i in range(command.shape[0]):
        out[i] = command[i] != 0
    for f in range(b_kind.shape[0]):
        if not t + 1e-12 < b_time[f]:
            out[b_index[f]] = b_kind[f] == 1


def _slip_onset(t, s_index, s_time, s_size, holding):
    """A brake-slip fault in force at ``t`` lowers its brake's holding torque: True when one changed
    (:meth:`passivearm.sim.faults.FaultSchedule.holding`, as the simulated arm tells the plant)."""
    changed = False
    for f in range(s_index.shape[0]):
        if not t + 1e-12 < s_time[f] and holding[s_index[f]] != s_size[f]:
            holding[s_index[f]], changed = s_size[f], True
    return changed


def _changed(held, wanted):
    """Whether a brake command differs from the brakes' state."""
    for i in range(held.shape[0]):
        if held[i] != wanted[i]:
            return True
    return False


def _slip_torques(u, coulomb, smoothing, qd, before, passive, slipping, holding, tau):
    """The plant's torques at a stage's velocities ``qd``, a slipping brake's kinetic torque against
    its motion (the direction of its velocity at the step's start, or within it from rest)."""
    tree._torques(u, coulomb, smoothing, qd, tau)
    for i in range(passive.shape[0]):
        if slipping[i]:
            j = passive[i]
            direction = np.sign(before[j])
            if direction == 0.0:
                direction = np.sign(qd[j])
            tau[j] = tau[j] - holding[i] * direction


def _slip_stage(P, I, R, V, X, Y, x, v, slip):
    """One RK4 stage's accelerations at ``(x, v)`` under the slipping brakes' torques (``slip``:
    the arguments of :func:`_slip_torques` but the velocities, then the free-joint mask)."""
    u, coulomb, smoothing, before, passive, slipping, holding, tau, free = slip
    _slip_torques(u, coulomb, smoothing, v, before, passive, slipping, holding, tau)
    return tree.forward_dynamics(P, I, R, V, X, Y, x, v, tau, free)


def _advance_slipping(P, I, R, V, X, Y, q, qd, command, active, passive, effort, coulomb, smoothing, h, substeps,
                      engaged, locked, holding, free):
    """:meth:`passivearm.sim.plant.NativePlant.advance`'s general loop: each RK4 sub-step (the
    stages of :func:`passivearm.sim.integrate.rk4_step`) after deciding which engaged brakes grip
    (the reaction they must give within the holding torque), a slipping brake's kinetic torque
    against the slip, and the slip stopped where the velocity changed sign. ``locked`` and ``free``
    are updated; returns fresh ``(q, qd)``."""
    n, npass = q.shape[0], passive.shape[0]
    q, qd = q.copy(), qd.copy()
    u, tau, before, still = np.zeros(n), np.zeros(n), np.zeros(n), np.zeros(n)
    for i in range(active.shape[0]):
        value, limit = command[i], effort[i]
        u[active[i]] = limit if value > limit else (-limit if value < -limit else value)
    braked, slipping = np.ones(n, dtype=np.int64), np.zeros(npass, dtype=np.bool_)
    x, v2, v3, xd = np.zeros(n), np.zeros(n), np.zeros(n), np.zeros(n)
    half, sixth = 0.5 * h, h / 6.0
    for _ in range(substeps):
        for i in range(npass):  # NativePlant._update_grip
            braked[passive[i]] = 0 if engaged[i] else 1
        for i in range(npass):
            j = passive[i]
            if not engaged[i]:
                locked[i] = False
            elif not locked[i] and qd[j] != 0.0:
                locked[i] = False  # still slipping
            else:
                tree._torques(u, coulomb, smoothing, qd, tau)
                qdd = tree.forward_dynamics(P, I, R, V, X, Y, q, qd, tau, braked)
                M = tree.mass_matrix(P, I, R, V, X, Y, q)
                b = tree.inverse_dynamics(P, I, R, V, X, Y, q, qd, still)
                reaction = b[j] - tau[j]
                for c in range(n):
                    reaction += M[j, c] * qdd[c]
                locked[i] = abs(reaction) <= holding[i]
        for j in range(n):
            free[j] = 1
        for i in range(npass):
            free[passive[i]] = 0 if locked[i] else 1
            slipping[i] = engaged[i] and not locked[i]
        for j in range(n):
            before[j] = qd[j]
        slip = (u, coulomb, smoothing, before, passive, slipping, holding, tau, free)
        k1 = _slip_stage(P, I, R, V, X, Y, q, qd, slip)
        for j in range(n):
            x[j], v2[j] = q[j] + half * qd[j], qd[j] + half * k1[j]
        k2 = _slip_stage(P, I, R, V, X, Y, x, v2, slip)
        for j in range(n):
            x[j], v3[j] = q[j] + half * v2[j], qd[j] + half * k2[j]
        k3 = _slip_stage(P, I, R, V, X, Y, x, v3, slip)
        for j in range(n):
            x[j], xd[j] = q[j] + h * v3[j], qd[j] + h * k3[j]
        k4 = _slip_stage(P, I, R, V, X, Y, x, xd, slip)
        for j in range(n):
            q[j] = q[j] + sixth * (qd[j] + 2.0 * v2[j] + 2.0 * v3[j] + xd[j])
            qd[j] = qd[j] + sixth * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j])
            if not free[j]:
                qd[j] = 0.0
        for i in range(npass):
            j = passive[i]
            if slipping[i] and before[j] != 0.0 and np.sign(qd[j]) != np.sign(before[j]):
                qd[j] = 0.0  # the slip stopped within the step
    return q, qd


def _switch(P, I, R, V, X, Y, q, qd, passive, held, wanted, free):
    """The plant's ``switch_brakes`` from ``held`` to ``wanted`` (both updated to it, ``free`` the
    joints left free): engaging a moving joint is a plastic impact that keeps the free joints'
    generalized momentum (:func:`passivearm.sim.plant.impact_velocities`). Returns the velocities."""
    n, npass = q.shape[0], passive.shape[0]
    newly, moving = False, False
    for i in range(npass):
        if wanted[i] and not held[i]:
            newly = True
        if wanted[i] and qd[passive[i]] != 0.0:
            moving = True
    for i in range(npass):
        held[i] = wanted[i]
        free[passive[i]] = 0 if held[i] else 1
    if not (newly and moving):
        return qd
    M = tree.mass_matrix(P, I, R, V, X, Y, q)
    count = 0
    for j in range(n):
        count += free[j]
    index = np.zeros(count, dtype=np.int64)
    c = 0
    for j in range(n):
        if free[j]:
            index[c] = j
            c += 1
    Mff, momentum = np.zeros((count, count)), np.zeros(count)
    for a in range(count):
        for b in range(count):
            Mff[a, b] = M[index[a], index[b]]
        momentum[a] = np.dot(M[index[a]], qd)
    after = np.linalg.solve(Mff, momentum) if count else np.zeros(0)
    qd = np.zeros(n)
    for a in range(count):
        qd[index[a]] = after[a]
    return qd


def _held_law(M, b, J, Jdqd, S, E, acc, passive, active, held, zero_rows, tau, A):
    """:func:`passivearm.coupling._held_motion` on the terms at the reading (their velocity zero at
    the ``held`` joints): the free joints' rows, ``[M[P_free, F]; (S J + E)[:, F]] qdd_F =
    [-b_P_free; acc - S Jdot qd]``, solved by LU with partial pivoting. Writes ``tau`` and returns
    the singularity measure (0 where a tip row does not move), and whether the law refuses it is
    the caller's; ``A`` (n, n) is scratch, its leading block left as the system."""
    n, r = M.shape[0], acc.shape[0]
    free = np.zeros(n, dtype=np.int64)
    m = 0
    for j in range(n):
        if not held[j]:
            free[m] = j
            m += 1
    rows, rhs = 0, np.zeros(m)
    for i in range(passive.shape[0]):
        j = passive[i]
        if held[j]:
            continue
        for c in range(m):
            A[rows, c] = M[j, free[c]]
        rhs[rows] = -b[j]
        rows += 1
    degenerate = False
    for i in range(r):
        length, moving, linear = 0.0, False, False
        for c in range(m):
            value = E[i, free[c]]
            for a in range(6):
                value += S[i, a] * J[a, free[c]]
            A[rows + i, c] = value
            length += value * value
        bias = 0.0
        for a in range(6):
            bias += S[i, a] * Jdqd[a]
            moving = moving or S[i, a] != 0.0
            linear = linear or (a < 3 and S[i, a] != 0.0)
        rhs[rows + i] = acc[i] - bias
        if moving and math.sqrt(length) <= (zero_rows[0] if linear else zero_rows[1]):
            degenerate = True
    scale = 1.0
    for i in range(m):
        total = 0.0
        for c in range(m):
            total += A[i, c] * A[i, c]
        scale *= math.sqrt(total)
    lu = A[:m, :m].copy()
    det = _law.eliminate(lu, rhs, m)
    measure = 0.0 if (degenerate or scale <= 0.0 or det == 0.0) else det / scale
    if measure != 0.0:
        solution = np.zeros(m)
        _law.back_substitute(lu, rhs, m, solution)
        qdd = np.zeros(n)
        for c in range(m):
            qdd[free[c]] = solution[c]
        for i in range(r):
            total = b[active[i]]
            for j in range(n):
                total += M[active[i], j] * qdd[j]
            tau[i] = total
    return measure


def _check_reading(qm, qdm, s_prev, sp, spd, sa, step_tol, sup_step, sup_lower, sup_upper, sup_velocity, dt, INFO):
    """:class:`passivearm.supervisor.ReadingChecks`' check: True with ``INFO`` written for the first
    implausible reading."""
    n = qm.shape[0]
    total = 0.0
    for j in range(n):
        total += qm[j] + qdm[j]
    if not math.isfinite(total):
        for j in range(n):
            if not (math.isfinite(qm[j]) and math.isfinite(qdm[j])):
                INFO[0], INFO[1], INFO[3], INFO[4] = compiled.F_READING, j, qm[j], qdm[j]
                INFO[2] = qm[j] if not math.isfinite(qm[j]) else qdm[j]
                return True
    if s_prev and step_tol != step_tol:  # no step tolerance: the jump a joint cannot make
        for j in range(n):
            jump = abs(qm[j] - sp[j])
            if jump > sup_step[j]:
                INFO[0], INFO[1], INFO[2], INFO[3] = compiled.F_JUMP, j, jump, sup_step[j]
                return True
    elif s_prev:  # the step the previous reading, its velocity and the model's acceleration explain
        for j in range(n):
            unexplained = supervisor.unexplained_of(qm[j], sp[j], spd[j], sa[j], dt)
            if unexplained > step_tol:
                INFO[0], INFO[1], INFO[2], INFO[3] = compiled.F_JUMP, j, unexplained, qm[j] - sp[j]
                return True
    for j in range(n):
        if qm[j] < sup_lower[j] or qm[j] > sup_upper[j]:
            INFO[0], INFO[1], INFO[2] = compiled.F_POSITION, j, qm[j]
            return True
    for j in range(n):
        if abs(qdm[j]) > sup_velocity[j]:
            INFO[0], INFO[1], INFO[2] = compiled.F_VELOCITY, j, qdm[j]
            return True
    return False


def _supervision(supervisor, model_tree, n: int, r: int) -> dict | None:
    """The kernel's form of the run's supervisor, or None where it is not the same: a model other
    than the controllers', or one whose prediction needs dry friction or stiff damping."""
    inf = math.inf
    if supervisor is None:
        return dict(sup=np.array(compiled.NO_MONITORS), sup_step=np.full(n, inf), sup_lower=np.full(n, -inf), sup_upper=np.full(n, inf),
                    sup_velocity=np.full(n, inf), sup_effort=np.full(r, inf), supervisor=None)
    arm, model, checks = supervisor.arm, supervisor.model, supervisor.readings
    if (arm.tree is None or arm.tree.arrays[0] is not model_tree[0] or model.step is not None
            or model.coulomb is not None or model.damping is not None):
        return None
    return dict(sup=compiled.monitor_thresholds(supervisor), sup_step=np.array(checks.max_step, dtype=float), sup_lower=np.array(checks.lower, dtype=float),
                sup_upper=np.array(checks.upper, dtype=float), sup_velocity=np.array(checks.velocity, dtype=float),
                sup_effort=np.array(arm.limits.effort[list(arm.active)], dtype=float), supervisor=supervisor)


#: The kernel's own helpers, compiled into it (numba's ``register_jitable``).
_HELPERS = (_refused, _system, _check_reading, _held_law, _brakes_at, _switch, _trajectory, _changed, _slip_onset,
            _slip_torques, _slip_stage, _advance_slipping)


def tree_run(plant, plan, q0, qd0, dt, sensors, actuator, sensing, schedule, supervisor):
    """The tree kernel's inputs for this run, or None where a part has no compiled form.

    Parameters
    ----------
    plant, plan, q0, qd0, dt, sensors, actuator, sensing, schedule, supervisor
        As :func:`passivearm.sim.compiled.compiled_run`.

    Returns
    -------
    dict or None
    """
    if not actuator.standard:
        return None
    faults = compiled.injected_faults(schedule, supervisor, stuck=True, slip=True)
    if faults is None:
        return None
    form = plant.compiled_form()
    if not isinstance(form, TreePlantForm):
        return None
    forms, untils = [], []
    for steps, phase in plan:
        if steps == 0:
            return None
        controller = phase.controller.compiled_form()
        if not isinstance(controller, TreeControllerForm):
            return None
        until = [NO_END_TEST] * plant.arm.n
        if phase.until is not None:
            tests = getattr(phase.until, "compiled_forms", None)  # an optional capability of end tests
            tests = tests() if tests is not None else ()
            if not tests or len(tests) > plant.arm.n:
                return None
            until[:len(tests)] = [test.row() for test in tests]
        forms.append(controller)
        untils.append(until)
    if len({id(f.tree[0]) for f in forms}) != 1:
        return None  # one model for the whole run
    arm = plant.arm
    n, r, total = arm.n, arm.r, sum(steps for steps, _ in plan)
    supervision = _supervision(supervisor, forms[0].tree, n, r)
    if supervision is None:
        return None
    measured = compiled.sensing_inputs(sensors, actuator, sensing, n, r, total + len(plan) + 1, total)
    measured.update(compiled.observer_inputs(sensing, n))
    observer = sensing.observer
    if observer is not None and (observer.model.tree is None or observer.model.tree.arrays[0] is not forms[0].tree[0]):
        return None  # the observer predicts with another model than the controllers'
    refs, tables = np.zeros((len(forms), r, REFERENCE_PARAMETERS)), [np.zeros(0)]
    offset = 0
    for p, f in enumerate(forms):
        for i, reference in enumerate(f.references):
            refs[p, i, :len(reference.parameters)] = reference.parameters
            if reference.table:  # a trajectory's knots: where its table starts in the run's
                refs[p, i, 3] = offset
                tables.append(np.array(reference.table, dtype=float))
                offset += len(reference.table)
    limits = arm.limits
    model = tree.CompiledTree(*forms[0].tree)
    truth = tree.CompiledTree(*form.tree)
    return dict(
        model=model.arrays, plant=truth.arrays, kinds=np.array([int(f.kind) for f in forms], dtype=np.int64),
        phase_steps=np.array([steps for steps, _ in plan], dtype=np.int64),
        clocks=np.array([math.nan if phase.clock is None else phase.clock for _, phase in plan], dtype=float),
        brakes=np.array([[int(b) for b in phase.brakes] for _, phase in plan], dtype=np.int64).reshape(len(plan), -1),
        ref_kinds=np.array([[int(ref.kind) for ref in f.references] for f in forms], dtype=np.int64), refs=refs,
        table=np.concatenate(tables),
        S=np.array([f.S for f in forms], dtype=float), E=np.array([f.E for f in forms], dtype=float),
        specs=np.array([f.spec for f in forms], dtype=np.int64),
        helds=np.array([[int(j in f.held) for j in range(n)] for f in forms], dtype=np.int64),
        zero_rows=np.array([f.zero_rows for f in forms], dtype=float),
        gains=np.array([f.gains for f in forms], dtype=float), tols=np.array([f.tol for f in forms], dtype=float),
        limits=np.array([f.limits for f in forms], dtype=float), untils=np.array(untils, dtype=float),
        active=form.active, passive=form.passive, effort=form.effort, coulomb=form.coulomb,
        smoothing=float(form.smoothing), substeps=int(form.substeps), q0=np.array(q0, dtype=float),
        qd0=np.array(qd0, dtype=float), dt=float(dt), **measured, lower=limits.lower.astype(float),
        upper=limits.upper.astype(float),
        fastest=limits.velocity.astype(float) * (1.0 + 1e-9), total=total, **supervision, **faults,
        f_motor=np.array([arm.active.index(j) if j in arm.active else -1 for j in faults["f_joint"]], dtype=np.int64))


def run_tree(inputs: dict) -> tuple:
    """Run the tree kernel on the inputs of :func:`tree_run`.

    Parameters
    ----------
    inputs : dict

    Returns
    -------
    k, code, t, measure
        As :func:`passivearm.sim.compiled.run_compiled` (``code`` may also be :data:`LIMIT`).
    rows : tuple of ndarray
        ``Q``, ``QD``, ``QM`` (N + 1, n), ``TAU``, ``APPLIED``, ``REF`` (N + 1, r), ``MEASURE``,
        ``PHASE`` (N + 1,), ``STARTS`` (phases,), ``INFO`` (6,) a fault or a limit, ``ACTUAL`` (N + 1,
        passive joints) what the brakes did (a stuck brake is not its command).
    """
    rows, n, r = inputs["total"] + 1, len(inputs["q0"]), len(inputs["active"])
    Q, QD, QM = np.zeros((rows, n)), np.zeros((rows, n)), np.full((rows, n), math.nan)
    TAU, APPLIED, REF = np.zeros((rows, r)), np.zeros((rows, r)), np.full((rows, r), math.nan)
    MEASURE, PHASE = np.full(rows, math.nan), np.zeros(rows, dtype=np.int64)
    STARTS, INFO = np.full(len(inputs["kinds"]), math.nan), np.full(6, math.nan)
    ACTUAL = np.zeros((rows, len(inputs["passive"])), dtype=np.bool_)
    names = ("kinds", "phase_steps", "clocks", "brakes", "ref_kinds", "refs", "table", "S", "E", "specs", "helds",
             "zero_rows", "gains", "tols", "limits", "untils", "active", "passive", "effort", "coulomb", "smoothing",
             "substeps", "q0", "qd0", "dt", "quantum", "velocity_mode", "alpha", "stream", "position_sigma",
             "position_noise", "torque_sigma", "act_limit", "lower", "upper", "fastest", "sup", "sup_step", "sup_lower",
             "sup_upper", "sup_velocity", "sup_effort", "f_kind", "f_joint", "f_motor", "f_time", "f_size", "b_kind",
             "b_index", "b_time", "s_index", "s_time", "s_size", "obs_gains", "obs_disturbance")
    k, code, t, measure = _kernel()(*inputs["model"], *inputs["plant"], *(inputs[name] for name in names), Q, QD, TAU,
                                    APPLIED, MEASURE, REF, PHASE, STARTS, QM, ACTUAL, INFO)
    return int(k), int(code), float(t), float(measure), (Q, QD, TAU, APPLIED, MEASURE, REF, PHASE, STARTS, QM, INFO,
                                                         ACTUAL)
