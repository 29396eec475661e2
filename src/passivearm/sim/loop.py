"""The simulator: the sample cycle driven over a simulated arm, or the compiled engine (DESIGN.md section 2)."""

from __future__ import annotations

import math

import numpy as np

from .. import _checks
from .._defaults import DEFAULT_DT
from .._forms import DIVERGED, FAULT, LIMIT, NONFINITE_TORQUE, RUNNING, SINGULAR
from ..errors import ConfigurationError, DynamicSingularityError
from ..supervisor import Supervision
from .cycle import ControlCycle, Phase, drive, plan_of, safe_stop, supervisor_for, whole_steps
from .plant import PlantState
from .protocols import Plant
from .record import RunRecord, result_of
from .result import SimulationResult
from .sensors import IDEAL_ACTUATOR, IDEAL_SENSORS, ActuatorModel, SensorModel
from .simulated_arm import SimulatedArm, limit_reason, stiff_note
from .stops import Stop, StopKind, fault_stop, stop_reason

__all__ = ["DEFAULT_DT", "DEFAULT_SUPERVISION", "MAX_SAMPLES", "Phase", "simulate", "whole_steps"]

#: The longest run one result holds (memory stays bounded: about 1 kB a sample for a 6-joint arm).
MAX_SAMPLES = 2_000_000
#: The supervisor's thresholds of every run unless told otherwise.
DEFAULT_SUPERVISION = Supervision()


def simulate(plant, phases, q0, qd0=None, *, dt: float = DEFAULT_DT, sensors: SensorModel = IDEAL_SENSORS,
             actuator: ActuatorModel = IDEAL_ACTUATOR, seed=None, faults=(),
             supervision: Supervision | None = DEFAULT_SUPERVISION, progress=None,
             compiled: bool | None = None) -> SimulationResult:
    """Run ``phases`` in order on ``plant`` from ``(q0, qd0)`` with a sampled controller.

    The run is the sample cycle (:func:`passivearm.sim.cycle.drive`) over a
    :class:`~passivearm.sim.SimulatedArm` of the plant with these sensors, actuator, seed and
    faults: each sample the sensors read the true state (through any injected ``faults``), the
    supervisor checks the readings, the phase's controller computes the torque, the supervisor
    checks it, the actuator applies it, and the plant integrates one period with the torque held
    (zero-order hold). Brake commands and controller resets (integral included) happen at phase
    starts, which are sample instants. ``run_loop(SimulatedArm(...), ...)`` is the same run.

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
    if not _checks.conforms(plant, Plant):
        raise ConfigurationError(f"plant must be a passivearm plant (make_plant), got {type(plant).__name__}")
    arm = plant.arm
    plan = plan_of(phases, arm, dt)
    total = sum(steps for steps, _ in plan)
    check_length(total, dt)
    model = plan[0][1].controller.arm or arm  # the supervisor and an observer predict with the controller's model
    io = SimulatedArm(plant, q0, qd0, dt=dt, sensors=sensors, actuator=actuator, seed=seed, faults=faults,
                      brakes=plan[0][1].brakes, model=model)
    supervisor = supervisor_for(model, dt, supervision)
    engine = None
    if compiled is not False:
        engine = _engine(plant, plan, io, dt, sensors, actuator, supervisor)
        if engine is None and compiled:
            raise ConfigurationError("compiled=True, but a part of this run has no compiled form (passivearm.sim.compiled "
                                     "and passivearm.sim.compiled_tree say what runs compiled)")
    if engine is not None:  # every part has a compiled form: the whole run in one kernel
        return _compiled_result(plant, plan, *engine, dt, progress)
    record = _SimulationRecord(io, plan, progress, total)
    outcome = drive(io, ControlCycle(model, dt, supervisor), plan, record)
    record.final(outcome)
    return record.result(outcome.stop)


def check_length(total: int, dt: float, other: str = "") -> None:
    """ConfigurationError for a run of ``total`` samples that one in-memory result cannot hold
    (:data:`MAX_SAMPLES`); ``other`` names another way to run it."""
    if total > MAX_SAMPLES:
        raise ConfigurationError(f"a run of {total} samples ({total * dt:g} s at dt = {dt:g} s) is longer than the "
                                 f"{MAX_SAMPLES} samples one result holds; split it into shorter runs{other}")


class _SimulationRecord(RunRecord):
    """A simulated run's rows: the true state beside what the controller read and commanded, and a
    final row (after a stop, the state braked with the motors off; else the state at the end and
    the torque the controller would hold next)."""

    def __init__(self, io: SimulatedArm, plan, progress, total: int):
        super().__init__(io.arm, io.dt, plan, progress, total)
        self.io = io

    def truth(self, q, qd, tau, brakes):
        io = self.io
        return io.state.q, io.state.qd, io.applied, io.brakes

    def final(self, outcome) -> None:
        io, r, nan = self.io, self.arm.r, math.nan
        self.truncate(io.samples)  # a motion that diverged ends at the sample it started from
        if outcome.stop is not None:
            safe_stop(io, io.arm)
            zero = [0.0] * r
            self.row(io.state.q, io.state.qd, zero, zero, (True,) * len(io.arm.passive), io.brakes, nan, None,
                     np.full(io.arm.n, nan))
            return
        q_m, qd_m = (np.array(v, dtype=float) for v in io.read())
        t, controller = io.clock + outcome.shift, outcome.controller  # the time the phase's controller keeps
        ref = (outcome.phase, controller.desired(outcome.state, t)) if self.names[outcome.phase] else None
        try:
            tau, after = controller.step(outcome.state, t, q_m, qd_m)
            measure = controller.measure(after)
        except (ValueError, ArithmeticError) as exc:
            tau, measure = [0.0] * r, exc.measure if isinstance(exc, DynamicSingularityError) else nan
        self.row(io.state.q, io.state.qd, tau, tau, self.last_brakes, io.brakes, measure, ref, q_m)


def _engine(plant, plan, io, dt, sensors, actuator, supervisor):
    """``(run, inputs)`` of the compiled engine that serves this run (the seed arm's kernel or the
    tree kernel), or None."""
    from .compiled import compiled_run, run_compiled  # each kernel loads on the first run it serves

    given = (plant, plan, io.state.q, io.state.qd, dt, sensors, actuator, io.sensing, io.faults, supervisor)
    inputs = compiled_run(*given)
    if inputs is not None:
        return run_compiled, inputs
    from .compiled_tree import run_tree, tree_run

    inputs = tree_run(*given)
    return None if inputs is None else (run_tree, inputs)


def _compiled_result(plant, plan, run, fast: dict, dt: float, progress) -> SimulationResult:
    """Run a compiled engine and record its run as the Python loop would."""
    arm = plant.arm
    ref_names = list(dict.fromkeys(name for _, phase in plan for name in phase.controller.reference_names))
    k, code, t, measure, (Q, QD, TAU, APPLIED, MEASURE, REF, PHASE, STARTS, QM, INFO, *actual) = run(fast)
    rows = k + 1
    Q, QD, TAU, APPLIED, MEASURE, PHASE = Q[:rows], QD[:rows], TAU[:rows], APPLIED[:rows], MEASURE[:rows], PHASE[:rows]
    QM = QM[:rows]
    per_phase = np.array([phase.brakes for _, phase in plan], dtype=bool).reshape(len(plan), len(arm.passive))
    BRAKES = per_phase[PHASE].copy()
    if code == RUNNING:
        BRAKES[k] = plan[-1][1].brakes  # the final sample: the last phase's command
    ACTUAL = actual[0][:rows].copy() if actual else BRAKES.copy()  # what the brakes did (a stuck one differs)
    REFS = {name: np.full(rows, math.nan) for name in ref_names}
    for p, (_, phase) in enumerate(plan):
        mine = PHASE == p
        for i, name in enumerate(phase.controller.reference_names):
            REFS[name][mine] = REF[:rows, i][mine]
    stopped, stop_kind, detected = None, None, ()
    if code != RUNNING:
        stop = _stop(plant, code, k, t, measure, Q, QD, QM, TAU, INFO, fast, dt, ACTUAL)
        stopped, stop_kind, detected = stop.reason, stop.kind.value, (() if stop.fault is None else (stop.fault,))
        was = tuple(bool(v) for v in ACTUAL[k])
        engaged = fast["schedule"].brakes(k * dt, (True,) * len(arm.passive))  # the safe stop, through stuck brakes
        state = plant.switch_brakes(PlantState(Q[k].copy(), QD[k].copy(), was), engaged)
        Q[k], QD[k], TAU[k], APPLIED[k], MEASURE[k], QM[k] = state.q, state.qd, 0.0, 0.0, math.nan, math.nan
        for series in REFS.values():
            series[k] = math.nan
        BRAKES[k], ACTUAL[k] = True, engaged
    if progress is not None:
        total = sum(steps for steps, _ in plan)
        progress(total, total)
    marks = tuple((float(start), phase.label) for start, (_, phase) in zip(STARTS, plan) if math.isfinite(start))
    return result_of(arm, dt, Q, QD, TAU, APPLIED, BRAKES, ACTUAL, MEASURE, REFS, marks, stopped, stop_kind, detected, QM)


def _stop(plant, code: int, k: int, t: float, measure: float, Q, QD, QM, TAU, INFO, fast: dict, dt: float,
          BRAKES) -> Stop:
    """The stop a compiled run ended with, worded as the Python loop words it."""
    if code == FAULT:  # the supervisor's, as every driver stops on it
        from .compiled import fault_of

        return fault_stop(fault_of(fast, t, INFO))
    where = np.round(Q[k], 4).tolist()
    if code == LIMIT:  # the state after the sample left a limit (unless the integration was unstable before it)
        before = PlantState(Q[k - 1].copy(), QD[k - 1].copy(), tuple(bool(v) for v in BRAKES[k - 1]))
        stiff = stiff_note(plant, before, dt)
        if stiff is None:
            return Stop(StopKind.LIMIT, stop_reason(limit_reason(plant.arm, int(INFO[0]), float(INFO[1]),
                                                                 bool(INFO[2]), t)))
        return Stop(StopKind.DIVERGED, stop_reason(f"the motion diverged after t = {t - dt:.3f} s from q = "
                                                   f"{np.round(Q[k - 1], 4).tolist()} rad ({stiff})"))
    if code == DIVERGED:
        state = PlantState(Q[k].copy(), QD[k].copy(), tuple(bool(v) for v in BRAKES[k]))
        return Stop(StopKind.DIVERGED, stop_reason(f"the motion diverged after t = {t:.3f} s from q = {where} rad "
                                                   f"({stiff_note(plant, state, dt) or 'no torque limit?'})"))
    if code == SINGULAR:  # where the law refused: the reading it was given
        return Stop(StopKind.SINGULAR, stop_reason(f"at a dynamic singular point at t = {t:.3f} s, q = "
                                                   f"{np.round(QM[k], 4).tolist()} rad (singularity measure {measure:.2g})"))
    if code == NONFINITE_TORQUE:
        return Stop(StopKind.CONTROLLER, stop_reason(f"the controller asked a non-finite torque at t = {t:.3f} s "
                                                     f"({TAU[k].tolist()})"))
    return Stop(StopKind.CONTROLLER, stop_reason(f"the controller failed at t = {t:.3f} s (a reading or an acceleration "
                                                 f"that is not finite)"))
