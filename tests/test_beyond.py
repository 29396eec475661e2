"""Beyond the seed: switching controlled coordinates (section 5.3) and online payload identification (5.4)."""

import numpy as np
import pytest
from tolerances import END_OF_RUN, ROUND_OFF, SOLVE

import passivearm as pa
from passivearm.cli import main
from passivearm.control import (
    AdaptiveController,
    OperationalController,
    PayloadEstimator,
    SwitchingController,
    estimate_history,
    payload_regressor,
    triple_pole_gains,
)
from passivearm.experiments import seed_start
from passivearm.experiments.switching_adaptive import adaptive_scenario, switching_scenario
from passivearm.plan import Quintic, plan_switching
from passivearm.sim import Phase, make_plant, simulate

GUARD = 0.02


@pytest.fixture(scope="module")
def seed():
    arm = pa.TwoLinkArm()
    return arm, seed_start(arm)


def test_supervisor_switches_before_the_singular_point_and_back(seed):
    arm, q0 = seed
    gains = triple_pole_gains(10.0)
    reference = Quintic([0.0], [0.15], 1.5)
    alone = OperationalController(arm, ("y",), reference, gains, torque_limit=20.0, tol=GUARD)
    alone_run = simulate(make_plant(arm), [Phase(4.0, alone, (False,))], q0)
    assert alone_run.stopped and "singular" in alone_run.stopped  # y alone fails
    assert alone_run.stop_kind == "singular"

    supervisor = SwitchingController(arm, ("y",), reference, [("q:phi",)], gains, torque_limit=20.0, tol=GUARD,
                                     switch_below=0.08, return_above=0.15)
    states = []
    state = supervisor.initial_state(0.0, q0, np.zeros(2))
    plant = make_plant(arm)
    plant_state = plant.reset(q0, np.zeros(2), (False,))
    for k in range(2000):
        t = k * 0.002
        before = state
        tau, state = supervisor.step(state, t, plant_state.q, plant_state.qd)
        if state.active != before.active:
            # Bumpless: the new set's reference starts at its measured position and velocity.
            names = supervisor.sets[state.active]
            coords = pa.coordinates(arm, names)
            y, yd = pa.coordinates(arm, names).value(arm, plant_state.q), coords.velocity(arm, plant_state.q, plant_state.qd)
            p, v, _ = state.reference.at(t)
            assert p[0] == pytest.approx(y[0], abs=ROUND_OFF) and v[0] == pytest.approx(yd[0], abs=SOLVE)
            assert abs(before.measure) >= GUARD  # it switched well before the law would refuse
            states.append((t, state.active))
        plant_state = plant.advance(plant_state, tau, 0.002, (False,))
    switched_to = [active for _, active in states]
    assert switched_to[:2] == [1, 0]  # away from y, then back to y
    assert state.active == 0
    y_final = pa.coordinates(arm, ("y",)).value(arm, plant_state.q)[0]
    assert y_final == pytest.approx(0.15, abs=END_OF_RUN)


def test_integral_is_reset_at_each_switch(seed):
    arm, q0 = seed
    supervisor = SwitchingController(arm, ("y",), Quintic([0.0], [0.15], 1.5), [("q:phi",)], triple_pole_gains(10.0),
                                     torque_limit=20.0, tol=GUARD)
    state = supervisor.initial_state(0.0, q0, np.zeros(2))
    state = state._replace(integral=(0.123,))
    switched = supervisor._switch(state, 0.5, q0, np.zeros(2), 1)
    assert switched.integral == (0.0,) and switched.active == 1 and switched.switches[-1] == (0.5, 1)


@pytest.mark.slow
def test_planner_finds_a_sequence_where_y_alone_fails(seed):
    arm, q0 = seed
    run = switching_scenario(0.2)
    metrics = run.metrics()
    assert metrics["y_alone_stopped"]
    assert len(run.plan.segments) == 2 and run.plan.segments[-1].controlled == ("y",)
    assert metrics["switching_final_error"] < 1e-5 and not metrics["switching_stopped"]
    assert metrics["min_singularity_switching"] > GUARD
    # The executed run never used a set near its singular points.
    assert np.nanmin(np.abs(run.switching.singularity)) > GUARD
    assert run.switch_times == [1.0]


def test_planner_takes_the_direct_path_when_it_is_clear(seed):
    arm, q0 = seed
    plan = plan_switching(arm, q0, ("y",), [0.1], torque_limit=20.0)
    assert len(plan.segments) == 1 and plan.tried == 1


def test_planner_refuses_when_no_sequence_works(seed):
    arm, q0 = seed
    with pytest.raises(pa.DynamicSingularityError, match="no sequence"):
        plan_switching(arm, q0, ("y",), [0.3], candidates=[("x",)], torque_limit=20.0, points=5)


def test_payload_regressor_closed_form_equals_pinocchio(seed_urdf, rng):
    # The 2-DOF closed form (affine in the tip mass) against Pinocchio's joint-torque regressor.
    arm = pa.TwoLinkArm()
    for _ in range(10):
        q, qd, qdd = rng.normal(size=2), rng.normal(size=2), rng.normal(size=2)
        np.testing.assert_allclose(payload_regressor(arm, q, qd, qdd), payload_regressor(seed_urdf, q, qd, qdd), atol=ROUND_OFF)
        # And it is what a 0.7 kg payload adds to the torques of eq. (1).
        heavy = arm.with_payload(0.7)
        added = heavy.mass_matrix(q) @ qdd + heavy.bias(q, qd) - arm.mass_matrix(q) @ qdd - arm.bias(q, qd)
        np.testing.assert_allclose(0.7 * payload_regressor(arm, q, qd, qdd), added, atol=ROUND_OFF)


def test_payload_regressor_on_a_urdf_arm_matches_with_payload(planar3, rng):
    for _ in range(5):
        q, qd, qdd = rng.normal(size=3), rng.normal(size=3), rng.normal(size=3)
        heavy = planar3.with_payload(0.4)
        added = heavy.mass_matrix(q) @ qdd + heavy.bias(q, qd) - planar3.mass_matrix(q) @ qdd - planar3.bias(q, qd)
        np.testing.assert_allclose(0.4 * payload_regressor(planar3, q, qd, qdd), added, atol=SOLVE)


@pytest.mark.parametrize("rows", ["passive", "all"])
def test_estimator_converges_to_the_true_payload(seed, rows):
    arm, q0 = seed
    controller = OperationalController(arm, ("y",), Quintic([0.0], [0.05], 1.0), triple_pole_gains(10.0))
    result = simulate(make_plant(pa.TwoLinkArm(payload=0.5)), [Phase(1.5, controller, (False,))], q0)
    estimates = estimate_history(PayloadEstimator(arm, rows=rows), result)
    assert estimates[-1] == pytest.approx(0.5, abs=0.01)


def test_estimator_never_hands_out_a_non_physical_payload(seed):
    arm, q0 = seed
    estimator = PayloadEstimator(arm, max_payload=2.0)
    state = estimator.initial_state()._replace(estimate=-3.0)
    assert estimator.bounded(state) == 0.0
    assert estimator.bounded(state._replace(estimate=9.0)) == 2.0
    # At rest there is no excitation: the estimate does not move.
    for _ in range(50):
        state = estimator.update(state._replace(estimate=0.3), q0, np.zeros(2), np.zeros(2))
    assert state.estimate == 0.3 and state.updates == 0
    with pytest.raises(ValueError, match="forgetting"):
        PayloadEstimator(arm, forgetting=1.5)


@pytest.mark.parametrize("controlled", ["y", "x"])
def test_adaptive_control_shrinks_transient_and_compensating_deviation(controlled):
    run = adaptive_scenario(controlled)
    m = run.metrics()
    assert m["final_estimate_error"] < 0.01
    assert m["convergence_time_5pct"] is not None and m["convergence_time_5pct"] < 0.5
    assert m["controlled_transient_ratio"] < 0.7
    assert m["compensating_deviation_ratio"] < 0.5
    # The adaptive controller still reaches the target.
    assert abs(run.adaptive.coordinate(controlled)[-1] - run.target) < 1e-5


def test_adaptive_controller_on_a_urdf_arm(examples_dir):
    # The flat 3R arm with an unknown 0.3 kg payload: the adaptive controller's model takes it up
    # and its transient shrinks against the fixed model's.
    model = pa.load_urdf(examples_dir / "planar3.urdf", passive=["elbow"], tip="tool", gravity=(0, 0, 0))
    q0 = np.array([0.3, 0.9, -0.6])
    start = pa.coordinates(model, ("x", "z")).value(model, q0)
    reference = Quintic(start, start + 0.03, 0.8)
    gains = triple_pole_gains(8.0)
    plant = lambda: make_plant(model.with_payload(0.3))  # noqa: E731
    fixed = simulate(plant(), [Phase(1.2, OperationalController(model, ("x", "z"), reference, gains, tol=1e-3), (False,))], q0)
    nominal = simulate(make_plant(model), [Phase(1.2, OperationalController(model, ("x", "z"), reference, gains, tol=1e-3),
                                                 (False,))], q0)
    adaptive = simulate(plant(), [Phase(1.2, AdaptiveController(model, ("x", "z"), reference, gains, tol=1e-3), (False,))], q0)
    assert fixed.stopped is None and adaptive.stopped is None
    deviation = lambda r: max(np.max(np.abs(r.coordinates[c] - nominal.coordinates[c])) for c in ("x", "z"))  # noqa: E731
    assert deviation(adaptive) < 0.5 * deviation(fixed)
    with pytest.raises(ValueError, match="TwoLinkArm or a URDF arm"):
        AdaptiveController(object(), ("x",), reference, gains)


@pytest.mark.slow
def test_switch_and_adapt_commands(tmp_path, capsys):
    assert main(["switch", "--out", str(tmp_path / "s")]) == 0
    out = capsys.readouterr().out
    assert "y alone: STOPPED" in out and "switching instants" in out
    assert (tmp_path / "s" / "switching.png").exists()
    assert main(["adapt", "--controlled", "x", "--out", str(tmp_path / "a")]) == 0
    assert "compensating_deviation_ratio" in capsys.readouterr().out
    assert main(["switch", "--goal-y", "0.9", "--out", str(tmp_path / "s")]) == 2
    assert "outside the workspace" in capsys.readouterr().err


def test_estimator_identifies_a_payload_on_a_urdf_arm(examples_dir):
    # Pinocchio's joint-torque regressor behind the same estimator: the flat 3R arm, elbow passive,
    # x and y of the tip controlled, a 0.3 kg payload the controller does not know.
    model = pa.load_urdf(examples_dir / "planar3.urdf", passive=["elbow"], tip="tool", gravity=(0, 0, 0))
    q0 = np.array([0.3, 0.9, -0.6])
    plant = pa.load_urdf(examples_dir / "planar3.urdf", passive=["elbow"], tip="tool", gravity=(0, 0, 0))
    # planar3 moves in the x-z plane: control x and z.
    start = pa.coordinates(model, ("x", "z")).value(model, q0)
    reference = Quintic(start, start + 0.03, 0.8)
    controller = OperationalController(model, ("x", "z"), reference, triple_pole_gains(8.0), tol=1e-3)
    result = simulate(make_plant(plant.with_payload(0.3)), [Phase(1.2, controller, (False,))], q0)
    assert result.stopped is None
    estimates = estimate_history(PayloadEstimator(model), result)
    assert estimates[-1] == pytest.approx(0.3, abs=0.01)
