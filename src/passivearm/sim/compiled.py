"""A whole run of the seed's arm as one compiled kernel (numba): the fast engine behind :func:`simulate`.

:func:`~passivearm.sim.simulate` hands a run to this engine when every part of it has a compiled
form: one phase with the brakes released and an operational controller whose model has
closed-form kernels (:attr:`~passivearm.models.Arm.kernels`) and a step or triangle reference;
the native plant on its closed-form fast path; the standard sensor and actuator models
(encoder quantization, velocity by backward difference and a first-order low-pass, torque noise
and saturation); no injected faults, no supervisor (``supervision=None``) and no progress
callback. The run is then the same sequence of floating-point operations as the Python loop
(which stays the reference: ``tests/test_compiled.py`` compares the two), including the torque
noise, drawn from the run's generator before the kernel starts, in the order the loop draws it.

Everything else takes the Python loop.
"""

from __future__ import annotations

import math

import numpy as np

#: Stop codes of the kernel.
RUNNING, SINGULAR, NONFINITE_TORQUE, DIVERGED, BAD_READING = 0, 1, 2, 3, 4

_KERNEL = None


def _kernel():
    """The compiled kernel (numba compiles it on first use and caches it on disk)."""
    global _KERNEL
    if _KERNEL is None:
        import numba  # a heavy dependency: imported when a run first asks for the compiled engine

        global _accelerations
        _accelerations = numba.njit(cache=True, nogil=True)(_accelerations_of)
        _KERNEL = numba.njit(cache=True, nogil=True)(_run)
    return _KERNEL


def _accelerations_of(c, psi, dphi, dpsi, u1, u2, held):
    """Joint accelerations of the free or braked arm (:meth:`TwoLinkKernels.accelerations`)."""
    A, B, k, D1, D2 = c[0], c[1], c[2], c[4], c[5]
    cs, sn = math.cos(psi), math.sin(psi)
    r1 = u1 + k * sn * dpsi * (2.0 * dphi + dpsi) - D1 * dphi
    M11 = A + 2.0 * k * cs
    if held:
        return r1 / M11, 0.0
    r2 = u2 - k * sn * dphi * dphi - D2 * dpsi
    M12 = B + k * cs
    det = M11 * B - M12 * M12
    return (B * r1 - M12 * r2) / det, (M11 * r2 - M12 * r1) / det


_accelerations = _accelerations_of  # replaced by its compiled version in _kernel()


def _run(model, plant, row, gains, tol, ctl_limit, ref_kind, ref, q0, qd0, steps, dt, substeps, quantum,
         velocity_mode, alpha, noise, act_limit, effort, coulomb, smoothing, zero_row,
         Q, QD, TAU, APPLIED, MEASURE, REF):
    """The loop of :func:`passivearm.sim.simulate` for the supported parts (see the module docstring).

    Writes rows 0..k of the output arrays and returns ``(k, stop code, t, measure)``; ``k`` is the
    index of the last recorded sample (the final one when the run did not stop).
    """
    sx, sy, sr, e0, e1 = row[0], row[1], row[2], row[3], row[4]
    Kp, Kv, Ki = gains[0], gains[1], gains[2]
    L = model[3]
    nan = math.nan
    phi, psi, dphi, dpsi = q0[0], q0[1], qd0[0], qd0[1]
    # sensing state
    have_previous = False
    have_velocity = False
    prev0, prev1, vel0, vel1 = 0.0, 0.0, 0.0, 0.0
    integral = 0.0
    h = dt / substeps
    k = 0
    for step in range(steps + 1):
        final = step == steps
        t = k * dt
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
                if alpha == alpha:  # a low-pass (alpha is NaN without one)
                    if have_velocity:
                        v0, v1 = vel0 + alpha * (v0 - vel0), vel1 + alpha * (v1 - vel1)
                prev0, prev1, vel0, vel1 = qm0, qm1, v0, v1
                have_previous, have_velocity = True, True
                qdm0, qdm1 = v0, v1
        # -- the reference (Step, Triangle) --
        if ref_kind == 0:
            y_ref, yd_ref, ydd_ref = ref[0], 0.0, 0.0
        else:
            start, speed, rise, t0 = ref[0], ref[1], ref[2], ref[3]
            s = t - t0
            if s <= 0.0 or s >= 2.0 * rise:
                y_ref, yd_ref, ydd_ref = start, 0.0, 0.0
            elif s < rise:
                y_ref, yd_ref, ydd_ref = start + speed * s, speed, 0.0
            else:
                back = 2.0 * rise - s
                y_ref, yd_ref, ydd_ref = start + speed * back, -speed, 0.0
        REF[k] = y_ref
        # -- the controller (pid_coupling_step with the closed-form kernels) --
        c1, s1, c12, s12 = math.cos(qm0), math.sin(qm0), math.cos(qm0 + qm1), math.sin(qm0 + qm1)
        x, y = L * (c1 + c12), L * (s1 + s12)
        w = qdm0 + qdm1
        xd, ydot = -L * (s1 * qdm0 + s12 * w), L * (c1 * qdm0 + c12 * w)
        value = sx * x + sy * y + sr * (qm0 + qm1) + e0 * qm0 + e1 * qm1
        rate = sx * xd + sy * ydot + sr * w + e0 * qdm0 + e1 * qdm1
        error = y_ref - value
        a = ydd_ref + Kv * (yd_ref - rate) + Kp * error + Ki * integral
        if not math.isfinite(qm0 + qm1 + qdm0 + qdm1 + a):
            Q[k, 0], Q[k, 1], QD[k, 0], QD[k, 1] = phi, psi, dphi, dpsi
            return k, BAD_READING, t, nan
        # the direct form (TwoLinkKernels.direct_form)
        A, B, kk, D1, D2 = model[0], model[1], model[2], model[4], model[5]
        cs, sn = math.cos(qm1), math.sin(qm1)
        M12 = B + kk * cs
        j0 = L * (sy * (c1 + c12) - sx * (s1 + s12)) + sr + e0
        j1 = L * (sy * c12 - sx * s12) + sr + e1
        det = M12 * j1 - B * j0
        norm = math.hypot(j0, j1)
        measure = det / (math.hypot(M12, B) * norm) if norm > zero_row else 0.0
        if not abs(measure) >= tol:
            if final:
                TAU[k], APPLIED[k], MEASURE[k] = 0.0, 0.0, measure
                Q[k, 0], Q[k, 1], QD[k, 0], QD[k, 1] = phi, psi, dphi, dpsi
                return k, RUNNING, t, measure
            Q[k, 0], Q[k, 1], QD[k, 0], QD[k, 1] = phi, psi, dphi, dpsi
            return k, SINGULAR, t, measure
        b2 = kk * sn * qdm0 * qdm0 + D2 * qdm1
        r2 = a + L * (sx * (c1 * qdm0 * qdm0 + c12 * w * w) + sy * (s1 * qdm0 * qdm0 + s12 * w * w))
        qdd0 = -(b2 * j1 + B * r2) / det
        qdd1 = (M12 * r2 + j0 * b2) / det
        tau = (A + 2.0 * kk * cs) * qdd0 + M12 * qdd1 - kk * sn * qdm1 * (2.0 * qdm0 + qdm1) + D1 * qdm0
        clipped = max(-ctl_limit, min(ctl_limit, tau))
        saturated = clipped != tau
        tau = clipped
        if not saturated:
            integral = integral + error * dt
        Q[k, 0], Q[k, 1], QD[k, 0], QD[k, 1] = phi, psi, dphi, dpsi
        TAU[k], MEASURE[k] = tau, measure
        if final:
            APPLIED[k] = tau
            return k, RUNNING, t, measure
        if not math.isfinite(tau):
            return k, NONFINITE_TORQUE, t, measure
        # -- the actuator (Sensing.actuate), the motor's effort, the plant's clamp --
        applied = tau + noise[step]
        applied = min(max(applied, -act_limit), act_limit)
        applied = min(max(applied, -effort), effort)
        APPLIED[k] = applied
        u1 = min(max(applied, -effort), effort)
        # -- the plant (TwoLinkKernels.advance on the true arm) --
        p0, p1, v0_, v1_ = phi, psi, dphi, dpsi
        for _ in range(substeps):
            u2 = -coulomb * math.tanh(v1_ / smoothing) if coulomb else 0.0
            a1p, a1s = _accelerations(plant, p1, v0_, v1_, u1, u2, False)
            v2p, v2s = v0_ + 0.5 * h * a1p, v1_ + 0.5 * h * a1s
            u2 = -coulomb * math.tanh(v2s / smoothing) if coulomb else 0.0
            a2p, a2s = _accelerations(plant, p1 + 0.5 * h * v1_, v2p, v2s, u1, u2, False)
            v3p, v3s = v0_ + 0.5 * h * a2p, v1_ + 0.5 * h * a2s
            u2 = -coulomb * math.tanh(v3s / smoothing) if coulomb else 0.0
            a3p, a3s = _accelerations(plant, p1 + 0.5 * h * v2s, v3p, v3s, u1, u2, False)
            v4p, v4s = v0_ + h * a3p, v1_ + h * a3s
            u2 = -coulomb * math.tanh(v4s / smoothing) if coulomb else 0.0
            a4p, a4s = _accelerations(plant, p1 + h * v3s, v4p, v4s, u1, u2, False)
            p0 += h / 6.0 * (v0_ + 2.0 * v2p + 2.0 * v3p + v4p)
            p1 += h / 6.0 * (v1_ + 2.0 * v2s + 2.0 * v3s + v4s)
            v0_ += h / 6.0 * (a1p + 2.0 * a2p + 2.0 * a3p + a4p)
            v1_ = v1_ + h / 6.0 * (a1s + 2.0 * a2s + 2.0 * a3s + a4s)
        if not math.isfinite(p0 + p1 + v0_ + v1_):
            return k, DIVERGED, t, measure
        phi, psi, dphi, dpsi = p0, p1, v0_, v1_
        k += 1
    return k, RUNNING, k * dt, nan


def compiled_run(plant, plan, q0, qd0, dt, sensors, actuator, sensing, schedule, supervisor):
    """The kernel's inputs for this run, or None where a part has no compiled form.

    Parameters
    ----------
    plant : Plant
    plan : list of (int, Phase)
        The run's phases with their sample counts.
    q0, qd0 : (n,) ndarray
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
    if supervisor is not None or schedule or len(plan) != 1:
        return None
    steps, phase = plan[0]
    if tuple(phase.brakes) != (False,) or phase.until is not None:
        return None
    plant_form = plant.compiled_form() if hasattr(plant, "compiled_form") else None
    form = getattr(phase.controller, "compiled_form", None)  # an optional capability of controllers
    controller = form() if form is not None else None
    if plant_form is None or controller is None or sensors.position_noise is not None:
        return None
    if sensors.ideal:
        velocity_mode, quantum, alpha = -1, (0.0, 0.0), math.nan
    else:
        velocity_mode = 0 if sensors.velocity == "exact" else 1
        quantum = (0.0, 0.0) if sensing.quantum is None else tuple(float(v) for v in sensing.quantum)
        alpha = math.nan if sensing.alpha is None else float(sensing.alpha)
    noise = np.zeros(steps)
    if not actuator.ideal and actuator.torque_noise > 0:
        # The Python loop draws rng.normal(0, sigma, (1,)) once a sample: the same stream, drawn ahead.
        noise = sensing.rng.normal(0.0, actuator.torque_noise, (steps, 1))[:, 0].copy()
    act_limit = math.inf if actuator.torque_limit is None else float(actuator.torque_limit)
    kind, params = controller["reference"]
    return dict(model=np.array(controller["constants"]), plant=np.array(plant_form["constants"]),
                row=np.array(controller["row"]), gains=np.array(controller["gains"]), tol=controller["tol"],
                ctl_limit=controller["limit"], ref_kind=int(kind), ref=np.array(params + (0.0,) * (4 - len(params))),
                q0=np.array(q0, dtype=float), qd0=np.array(qd0, dtype=float), steps=int(steps), dt=float(dt),
                substeps=int(plant_form["substeps"]), quantum=np.array(quantum), velocity_mode=velocity_mode,
                alpha=alpha, noise=noise, act_limit=act_limit, effort=plant_form["effort"],
                coulomb=plant_form["coulomb"], smoothing=plant_form["smoothing"], zero_row=float(controller["zero_row"]))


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
        ``Q``, ``QD`` (N + 1, 2), ``TAU``, ``APPLIED``, ``MEASURE``, ``REF`` (N + 1,).
    """
    n = inputs["steps"] + 1
    Q, QD = np.zeros((n, 2)), np.zeros((n, 2))
    TAU, APPLIED, MEASURE, REF = np.zeros(n), np.zeros(n), np.full(n, math.nan), np.full(n, math.nan)
    k, code, t, measure = _kernel()(
        inputs["model"], inputs["plant"], inputs["row"], inputs["gains"], inputs["tol"], inputs["ctl_limit"],
        inputs["ref_kind"], inputs["ref"], inputs["q0"], inputs["qd0"], inputs["steps"], inputs["dt"],
        inputs["substeps"], inputs["quantum"], inputs["velocity_mode"], inputs["alpha"], inputs["noise"],
        inputs["act_limit"], inputs["effort"], inputs["coulomb"], inputs["smoothing"], inputs["zero_row"],
        Q, QD, TAU, APPLIED, MEASURE, REF)
    return int(k), int(code), float(t), float(measure), (Q, QD, TAU, APPLIED, MEASURE, REF)
