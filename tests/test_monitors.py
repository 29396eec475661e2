"""The supervisor's monitors, each alone (issue 20): readings no sound encoder gives, a brake that
creeps, the motion against the model, a torque held at its limit, a singular point crossed.
Each is fed what a run gives it (the native plant's readings under known torques) and checked
against the physics: a clean motion raises nothing, the fault it watches for is found."""

import numpy as np
import pytest

import passivearm as pa
from passivearm.sim import make_plant, model_step
from passivearm.supervisor import (
    BrakeCreep,
    ModelPrediction,
    ReadingChecks,
    Saturation,
    SingularCrossing,
    Supervision,
    Supervisor,
)

DT = 0.002


def _driven(arm, tau, samples: int, q0, brakes=(False,)):
    """The native plant's readings under constant ``tau`` from rest at ``q0``: (q, qd) per sample."""
    plant = make_plant(arm)
    state = plant.reset(np.asarray(q0, dtype=float), np.zeros(arm.n), brakes)
    readings = []
    for _ in range(samples):
        readings.append(plant.readings(state))
        state = plant.advance(state, np.asarray(tau, dtype=float), DT, brakes)
    return readings


def test_reading_checks_pass_a_driven_arm_and_name_each_implausible_reading():
    arm = pa.TwoLinkArm()
    checks = ReadingChecks(arm, DT, Supervision(step_tolerance=None))
    readings = _driven(arm, [1.0], 200, [0.3, 1.2])
    for previous, (q, qd) in zip(readings, readings[1:]):
        assert checks.check(q, qd, previous) is None
    q, qd = readings[-1]
    assert checks.check(np.array([q[0], np.nan]), qd)[:2] == ("non-finite reading", 1)
    jumped = checks.check(q + [0.0, 0.5], qd, readings[-1])  # 0.5 rad in 2 ms: 250 rad/s
    assert jumped[:2] == ("jump", 1) and jumped[2] == pytest.approx(0.5)


def test_the_step_check_takes_the_models_acceleration_and_finds_a_step_of_a_few_mrad():
    """One sample on from the previous reading with the model's acceleration (eq. (1) under the
    torque commanded) is where a sound encoder reads; a 5 mrad bias added at once is 5 mrad more."""
    arm = pa.TwoLinkArm()
    checks = ReadingChecks(arm, DT, Supervision(step_tolerance=2e-3))
    model = ModelPrediction(arm, DT, Supervision(), step=model_step(arm, DT))
    readings = _driven(arm, [3.0], 100, [0.3, 1.2])
    for previous, (q, qd) in zip(readings, readings[1:]):
        model.advance(previous, [3.0], (False,))
        assert checks.check(q, qd, previous, model.acceleration_list) is None
    previous, (q, qd) = readings[-2], readings[-1]
    biased = checks.check(q + [0.0, 5e-3], qd, previous, model.acceleration_list)
    assert biased[:2] == ("jump", 1) and biased[2] == pytest.approx(5e-3, abs=1e-6)


def test_reading_checks_know_the_position_and_velocity_limits(planar3):
    checks = ReadingChecks(planar3, DT, Supervision())
    limits = planar3.limits
    inside = planar3.limits.home()
    assert checks.check(inside, np.zeros(3)) is None
    outside = inside.copy()
    outside[0] = limits.upper[0] + 0.01
    assert checks.check(outside, np.zeros(3))[:2] == ("position limit", 0)
    fast = np.zeros(3)
    fast[2] = 1.1 * limits.velocity[2]
    assert checks.check(inside, fast)[:2] == ("velocity limit", 2)


def test_brake_creep_holds_the_anchor_of_an_engaged_brake_and_forgets_a_released_one():
    creep = BrakeCreep([1], 2e-3)
    q = np.array([0.3, 1.2])
    assert creep.check(q, (True,)) is None  # engaged here: the anchor
    assert creep.check(q + [0.5, 1.5e-3], (True,)) is None  # the active joint moves, the braked one creeps a little
    assert creep.check(q + [0.0, 2.5e-3], (True,)) == (1, pytest.approx(2.5e-3))
    assert creep.check(q + [0.0, 0.3], (False,)) is None  # released: it may move
    assert creep.check(q + [0.0, 0.3], (True,)) is None  # engaged again: a new anchor


def test_the_model_prediction_follows_the_plant_and_parts_from_a_frozen_encoder():
    """Driven by the torques applied, the model predicts the plant's readings (with the plant's own
    step, exactly: the same integration); a reading frozen while the torque moves the arm leaves
    the prediction within the window."""
    arm = pa.TwoLinkArm()
    supervision = Supervision(model_window=0.1, model_tolerance=0.02)
    for step, tolerance in ((model_step(arm, DT), 1e-12), (None, 2e-3)):
        model = ModelPrediction(arm, DT, supervision, step=step)
        readings = _driven(arm, [2.0], 300, [0.3, 1.2])
        worst = 0.0
        for q, qd in readings:
            if model.prediction is not None and model.since:  # the window's prediction against the plant
                worst = max(worst, float(np.max(np.abs(np.asarray(model.prediction[0]) - q))))
            assert model.check(q, qd) is None
            model.advance((q, qd), [2.0], (False,))
        assert worst <= tolerance, (step, worst)
        assert np.ptp([q[1] for q, _ in readings]) > 0.05  # the passive joint moved (coupling)
    # Frozen at the start while 20 N m drives phi: the prediction (psi first, swung by the coupling)
    # travels further than the tolerance plus half its travel within the 0.1 s window; the reading stays.
    model = ModelPrediction(arm, DT, supervision, step=model_step(arm, DT))
    frozen, found = readings[0], None
    for _ in range(50):
        found = model.check(*frozen)
        if found is not None:
            break
        model.advance(frozen, [20.0], (False,))
    assert found is not None and found[0] in (0, 1) and 0 < found[2] < 0.1


def test_saturation_counts_time_at_the_limit_and_a_new_phase_starts_afresh():
    saturation = Saturation([5.0, 3.0], DT, 0.01)
    assert all(saturation.check([5.0, 0.0]) is None for _ in range(5))  # 10 ms at the limit: not more
    assert saturation.check([5.0, 0.0]) == 0
    saturation.reset()
    assert saturation.check([4.9, 3.0]) is None and saturation.saturated == pytest.approx(DT)
    assert saturation.check([0.0, 0.0]) is None and saturation.saturated == 0.0
    assert Saturation([np.inf], DT, 0.01).check([1e9]) is None  # no limit: nothing to watch


def test_singular_crossing_is_a_sign_change_between_two_finite_measures():
    crossing = SingularCrossing(True)
    assert crossing.check(0.3) is None and crossing.check(0.1) is None
    assert crossing.check(-0.05) == pytest.approx(0.1)
    assert crossing.check(float("nan")) is None and crossing.check(0.2) is None  # NaN: starts afresh
    assert SingularCrossing(False).check(-1.0) is None


def test_the_supervisor_is_its_monitors():
    """What the supervisor says is what its monitors find, in their order, with the joint's name."""
    arm = pa.TwoLinkArm()
    supervisor = Supervisor(arm, DT, Supervision(step_tolerance=None))
    assert isinstance(supervisor.readings, ReadingChecks) and isinstance(supervisor.model, ModelPrediction)
    q = np.array([0.3, 1.2])
    assert supervisor.check_reading(0.0, q, np.zeros(2), (True,)) is None
    fault = supervisor.check_reading(DT, q + [0.0, 0.5], np.zeros(2), (True,))
    assert (fault.kind, fault.joint, fault.value) == ("jump", "psi", pytest.approx(0.5))
    fault = supervisor.check_reading(DT, q + [0.0, 3e-3], np.zeros(2), (True,))
    assert (fault.kind, fault.joint) == ("braked joint moved", "psi")
