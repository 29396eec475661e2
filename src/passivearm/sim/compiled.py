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

from ..models import two_link

#: Stop codes of the kernel.
RUNNING, SINGULAR, NONFINITE_TORQUE, DIVERGED, BAD_READING = 0, 1, 2, 3, 4

_KERNEL = None


def _kernel():
    """The compiled kernel (numba compiles it on first use and caches it on disk).

    The seed arm's equations are not written here: the kernel calls the float functions of
    :mod:`passivearm.models.two_link` (``FLOAT_KERNELS``), which numba compiles in as they are
    (``register_jitable``), the same functions the Python path calls.
    """
    global _KERNEL
    if _KERNEL is None:
        import numba  # a heavy dependency: imported when a run first asks for the compiled engine
        from numba.extending import register_jitable

        for name in two_link.FLOAT_KERNELS:
            register_jitable(getattr(two_link, name))
        _drop_stale_cache()
        _KERNEL = numba.njit(cache=True, nogil=True)(_run)
    return _KERNEL


def _drop_stale_cache() -> None:
    """Remove numba's cached kernel when the equations it compiles in have changed.

    numba keys its cache on this file alone; the float functions of ``models/two_link.py`` are
    compiled into the kernel too, so a digest of both sources decides whether the cache is current.
    """
    import hashlib
    import pathlib

    here = pathlib.Path(__file__)
    digest = hashlib.sha256(here.read_bytes() + pathlib.Path(two_link.__file__).read_bytes()).hexdigest()
    folder = here.parent / "__pycache__"
    stamp = folder / "compiled.sources"
    try:
        if stamp.exists() and stamp.read_text() == digest:
            return
        for cached in folder.glob("compiled.*.nb[ic]"):
            cached.unlink(missing_ok=True)
        folder.mkdir(exist_ok=True)
        stamp.write_text(digest)
    except OSError:  # a read-only install: numba keeps its cache elsewhere (and the sources do not change)
        pass


def _run(model, plant, row, gains, tol, ctl_limit, ref_kind, ref, q0, qd0, steps, dt, substeps, quantum,
         velocity_mode, alpha, noise, act_limit, effort, coulomb, smoothing, zero_row,
         Q, QD, TAU, APPLIED, MEASURE, REF):
    """The loop of :func:`passivearm.sim.simulate` for the supported parts (see the module docstring).

    Writes rows 0..k of the output arrays and returns ``(k, stop code, t, measure)``; ``k`` is the
    index of the last recorded sample (the final one when the run did not stop).
    """
    sx, sy, sr, e0, e1 = row[0], row[1], row[2], row[3], row[4]
    Kp, Kv, Ki = gains[0], gains[1], gains[2]
    A, B, kk, L, D1, D2 = model[0], model[1], model[2], model[3], model[4], model[5]
    pA, pB, pk, pD1, pD2 = plant[0], plant[1], plant[2], plant[4], plant[5]
    nan = math.nan
    phi, psi, dphi, dpsi = q0[0], q0[1], qd0[0], qd0[1]
    have_previous = False  # the velocity estimator's state (Sensing)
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
                if alpha == alpha and have_velocity:  # a low-pass (alpha is NaN without one)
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
                y_ref, yd_ref, ydd_ref = start + speed * (2.0 * rise - s), -speed, 0.0
        REF[k] = y_ref
        Q[k, 0], Q[k, 1], QD[k, 0], QD[k, 1] = phi, psi, dphi, dpsi
        # -- the controller (pid_coupling_step on the closed-form kernels) --
        value, rate = two_link.coordinate_of(L, sx, sy, sr, e0, e1, qm0, qm1, qdm0, qdm1)
        error = y_ref - value
        a = ydd_ref + Kv * (yd_ref - rate) + Kp * error + Ki * integral
        if not math.isfinite(qm0 + qm1 + qdm0 + qdm1 + a):
            return k, BAD_READING, t, nan
        tau, _, _, measure = two_link.direct_form_of(A, B, kk, L, D1, D2, sx, sy, sr, e0, e1, qm0, qm1, qdm0, qdm1,
                                                     a, zero_row)
        if not abs(measure) >= tol:
            if final:  # the last sample records no torque
                TAU[k], APPLIED[k], MEASURE[k] = 0.0, 0.0, measure
                return k, RUNNING, t, measure
            return k, SINGULAR, t, measure
        clipped = max(-ctl_limit, min(ctl_limit, tau))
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
        applied = min(max(tau + noise[step], -act_limit), act_limit)
        applied = min(max(applied, -effort), effort)
        APPLIED[k] = applied
        # -- the plant (NativePlant's fast path on the true arm) --
        p0, p1, w0, w1 = two_link.advance_of(pA, pB, pk, pD1, pD2, phi, psi, dphi, dpsi,
                                             min(max(applied, -effort), effort), h, substeps, False, coulomb, smoothing)
        if not math.isfinite(p0 + p1 + w0 + w1):
            return k, DIVERGED, t, measure
        phi, psi, dphi, dpsi = p0, p1, w0, w1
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
