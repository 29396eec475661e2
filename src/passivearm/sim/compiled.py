"""A whole run of the seed's arm as one compiled kernel (numba): the fast engine behind :func:`simulate`.

:func:`~passivearm.sim.simulate` hands a run to this engine when every part of it has a compiled
form: phases whose controllers are operational (one coordinate: step, triangle or quintic
reference) or brake-locked (velocity ramp, or a quintic to a goal from where the joint is) on a
model with closed-form kernels (:attr:`~passivearm.models.Arm.kernels`), optionally ending when a
joint has settled (the point-to-point planner's test); the native plant on its closed-form path
(brakes that hold, engaging a moving joint an impact); the standard sensor and actuator models
(encoder quantization, velocity by backward difference and a first-order low-pass, torque noise
and saturation); no injected faults, no supervisor (``supervision=None``). The run is then the
same sequence of floating-point operations as the Python loop (which stays the reference:
``tests/test_compiled.py`` compares the two), the seed arm's equations being the very functions of
:mod:`passivearm.models.two_link` the Python path calls, and the torque noise drawn from the run's
generator before the kernel starts, in the order the loop draws it.

Everything else takes the Python loop.
"""

from __future__ import annotations

import math
import threading

import numpy as np

from .. import _forms, _numba_cache, references
from .._forms import NO_END_TEST, REFERENCE_PARAMETERS, ControllerKind, ReferenceKind
from ..models import two_link

RUNNING, SINGULAR, NONFINITE_TORQUE, DIVERGED, BAD_READING = 0, 1, 2, 3, 4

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
    from numba.extending import register_jitable

    for name in two_link.FLOAT_KERNELS:
        register_jitable(getattr(two_link, name))
    for name in references.FLOAT_REFERENCES:
        register_jitable(getattr(references, name))
    register_jitable(_reference)
    _drop_stale_cache()
    return numba.njit(cache=True, nogil=True)(_run)


def _drop_stale_cache() -> None:
    """Remove numba's cached kernel when the equations it compiles in (``models/two_link.py``,
    ``references.py``) or this file have changed."""
    _numba_cache.drop_stale(__file__, (__file__, two_link.__file__, references.__file__, _forms.__file__))


#: The kernel's codes, plain integers numba compiles in (named in :mod:`passivearm._forms`).
STEP, TRIANGLE, QUINTIC = int(ReferenceKind.STEP), int(ReferenceKind.TRIANGLE), int(ReferenceKind.QUINTIC)
VELOCITY_RAMP, QUINTIC_TO_GOAL = int(ReferenceKind.VELOCITY_RAMP), int(ReferenceKind.QUINTIC_TO_GOAL)
OPERATIONAL, BRAKE_LOCKED = int(ControllerKind.OPERATIONAL), int(ControllerKind.BRAKE_LOCKED)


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
         substeps, quantum, velocity_mode, alpha, noise, act_limit, effort, coulomb, smoothing, zero_rows,
         Q, QD, TAU, APPLIED, MEASURE, REF, PHASE, STARTS, QM):
    """The loop of :func:`passivearm.sim.simulate` for the supported parts (see the module docstring).

    ``untils[p]`` is ``(on, joint, goal, t_end, position_tol, velocity_tol)`` of phase ``p``'s
    settling test. Writes rows 0..k of the output arrays and the start time of each phase begun
    (``STARTS``, NaN for the others); returns ``(k, stop code, t, measure)``, ``k`` the index of the
    last recorded sample (the final one when the run did not stop).
    """
    A, B, kk, L, D1, D2 = model[0], model[1], model[2], model[3], model[4], model[5]
    pA, pB, pk, pD1, pD2 = plant[0], plant[1], plant[2], plant[4], plant[5]
    nan = math.nan
    phi, psi, dphi, dpsi = q0[0], q0[1], qd0[0], qd0[1]
    held = brakes[0] != 0
    have_previous = False  # the velocity estimator's state (Sensing)
    have_velocity = False
    prev0, prev1, vel0, vel1 = 0.0, 0.0, 0.0, 0.0
    qm0, qm1, qdm0, qdm1 = phi, psi, dphi, dpsi
    h = dt / substeps
    k = 0
    draws = 0
    last = 0
    ref = np.zeros(10)
    integral = 0.0
    phase_start = 0.0
    for p in range(len(kinds) + 1):
        final = p == len(kinds)
        if final:
            p = last
        t = k * dt
        if not final:
            STARTS[p] = t
            engage = brakes[p] != 0
            if engage and not held and dpsi != 0.0:
                # A brake engaging a moving joint: a plastic impact that keeps the free joint's momentum.
                M11, M12 = two_link.terms_of(pA, pB, pk, 0.0, pD1, pD2, 0.0, psi, 0.0, 0.0)[:2]
                dphi, dpsi = (M11 * dphi + M12 * dpsi) / M11, 0.0
            elif engage and not held:
                dpsi = 0.0
            held = engage
        steps = 0 if final else phase_steps[p]
        for step in range(steps + 1):
            if final and step > 0:
                break
            if not final and step == steps:
                break
            # -- measure (Sensing.measure) --
            if velocity_mode < 0:  # ideal sensors: the true state
                qm0, qm1, qdm0, qdm1 = phi, psi, dphi, dpsi
            else:
                qm0, qm1 = phi, psi
                if quantum[0] > 0.0:
                    qm0 = np.round(qm0 / quantum[0]) * quantum[0]
                if quantum[1] > 0.0:
                    qm1 = np.round(qm1 / quantum[1]) * quantum[1]
                if velocity_mode == 0:
                    qdm0, qdm1 = dphi, dpsi
                else:
                    if not have_previous:
                        v0, v1 = 0.0, 0.0
                    else:
                        v0, v1 = (qm0 - prev0) / dt, (qm1 - prev1) / dt
                    if alpha == alpha and have_velocity:  # a low-pass (alpha is NaN without one)
                        v0, v1 = vel0 + alpha * (v0 - vel0), vel1 + alpha * (v1 - vel1)
                    prev0, prev1, vel0, vel1 = qm0, qm1, v0, v1
                    have_previous, have_velocity = True, True
                    qdm0, qdm1 = v0, v1
            if step == 0 and not final:
                # -- the controller's initial state (phase start) --
                integral = 0.0
                for i in range(10):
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
                a = ydd_ref + Kv * (yd_ref - rate) + Kp * error + Ki * integral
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
                a = ydd_ref + Kv * (yd_ref - qdm0) + Kp * error + Ki * integral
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
            if not math.isfinite(tau):
                return k, NONFINITE_TORQUE, t, measure
            # -- the actuator (Sensing.actuate), the motor's effort (loop and plant clamp alike) --
            applied = min(max(tau + noise[draws], -act_limit), act_limit)
            draws += 1
            applied = min(max(applied, -effort), effort)
            APPLIED[k] = applied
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
    if (supervisor is not None or schedule or sensors.position_noise is not None or not actuator.standard
            or sensors.velocity == "observer"):
        return None
    plant_form = plant.compiled_form() if hasattr(plant, "compiled_form") else None
    if plant_form is None:
        return None
    forms, untils = [], []
    for index, (_, phase) in enumerate(plan):
        if phase.clock is not None and any(earlier.until is not None for _, earlier in plan[:index]):
            return None  # its start in the run is known only as the run goes
        form = getattr(phase.controller, "compiled_form", None)  # an optional capability of controllers
        controller = form() if form is not None else None
        until = None
        if phase.until is not None:
            test = getattr(phase.until, "compiled_form", None)
            until = test() if test is not None else None
            if until is None:
                return None
        if controller is None or len(phase.brakes) != 1:
            return None
        forms.append(controller)
        untils.append(NO_END_TEST if until is None else until.row())
    if len({f.constants for f in forms}) != 1:
        return None  # one model for the whole run (the supervisor-free loop would allow more; the kernel does not)
    if sensors.ideal:
        velocity_mode, quantum, alpha = -1, (0.0, 0.0), math.nan
    else:
        velocity_mode = 0 if sensors.velocity == "exact" else 1
        quantum = (0.0, 0.0) if sensing.quantum is None else tuple(float(v) for v in sensing.quantum)
        alpha = math.nan if sensing.alpha is None else float(sensing.alpha)
    total = sum(steps for steps, _ in plan)
    noise = np.zeros(max(1, total))
    if not actuator.ideal and actuator.torque_noise > 0:
        # The Python loop draws rng.normal(0, sigma, (1,)) once a sample: the same stream, drawn ahead.
        noise = sensing.rng.normal(0.0, actuator.torque_noise, (max(1, total), 1))[:, 0].copy()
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
        dt=float(dt), substeps=int(plant_form.substeps), quantum=np.array(quantum), velocity_mode=velocity_mode,
        alpha=alpha, noise=noise, act_limit=math.inf if actuator.torque_limit is None else float(actuator.torque_limit),
        effort=plant_form.effort, coulomb=plant_form.coulomb, smoothing=plant_form.smoothing,
        zero_rows=np.array([f.zero_row for f in forms], dtype=float), total=total)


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
        ``Q``, ``QD`` (N + 1, 2), ``TAU``, ``APPLIED``, ``MEASURE``, ``REF`` (N + 1,), ``PHASE``
        (N + 1,) the phase of each row, ``STARTS`` the start time of each phase (NaN if not begun),
        ``QM`` (N + 1, 2) the encoders' readings.
    """
    n = inputs["total"] + 1
    Q, QD = np.zeros((n, 2)), np.zeros((n, 2))
    TAU, APPLIED, MEASURE, REF = np.zeros(n), np.zeros(n), np.full(n, math.nan), np.full(n, math.nan)
    PHASE, STARTS = np.zeros(n, dtype=np.int64), np.full(len(inputs["kinds"]), math.nan)
    QM = np.full((n, 2), math.nan)
    names = ("model", "plant", "kinds", "phase_steps", "brakes", "ref_kinds", "refs", "rows", "gains", "tols",
             "limits", "untils", "q0", "qd0", "dt", "substeps", "quantum", "velocity_mode", "alpha", "noise",
             "act_limit", "effort", "coulomb", "smoothing", "zero_rows")
    k, code, t, measure = _kernel()(*(inputs[name] for name in names), Q, QD, TAU, APPLIED, MEASURE, REF, PHASE, STARTS,
                                    QM)
    return int(k), int(code), float(t), float(measure), (Q, QD, TAU, APPLIED, MEASURE, REF, PHASE, STARTS, QM)
