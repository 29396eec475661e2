"""Closed-loop simulation: the seed's step responses, brakes, the digital loop, engines, results."""


import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.linalg import expm
from tolerances import END_OF_RUN, INTEGRATOR, ROUND_OFF, ROUND_TRIP, SOLVE, TRIPLE_ROOT

import passivearm as pa
from passivearm.control import (
    BrakeLockedController,
    OperationalController,
    TorqueSequence,
    pole_placement_gains,
    triple_pole_gains,
)
from passivearm.experiments import REALISTIC, seed_start, step_scenario, track_scenario
from passivearm.plan import Quintic, Step
from passivearm.sim import (
    ActuatorModel,
    NativePlant,
    Phase,
    SensorModel,
    SimulatedArm,
    impact_velocities,
    make_plant,
    read_csv,
    simulate,
)

DT = 0.002


def test_triple_pole_gains_place_a_triple_root():
    # Seed section 5.2: Kv = 3 lam, Kp = 3 lam^2, Ki = lam^3 <=> (s + lam)^3.
    g = triple_pole_gains(10.0)
    assert (g.Kv, g.Kp, g.Ki) == (30.0, 300.0, 1000.0)
    np.testing.assert_allclose(np.sort_complex(g.poles), [-10, -10, -10], atol=TRIPLE_ROOT)


def test_pole_placement_recovers_its_poles():
    poles = [-4.0, -6.0 + 3.0j, -6.0 - 3.0j]
    np.testing.assert_allclose(np.sort_complex(pole_placement_gains(poles).poles), np.sort_complex(poles), atol=SOLVE)
    with pytest.raises(ValueError, match="left half-plane"):
        pole_placement_gains([-1.0, -2.0, 0.5])
    with pytest.raises(ValueError, match="conjugate"):
        pole_placement_gains([-1.0, -2.0 + 1j, -3.0])
    with pytest.raises(ValueError, match="positive"):
        triple_pole_gains(-1.0)


@pytest.mark.parametrize("controlled, target", [("y", 0.05), ("x", 0.45)])
def test_seed_step_settles_below_a_hundredth_of_a_millimetre_within_two_seconds(controlled, target):
    # Seed Fig. 5: y -> 0.05 m and x -> 0.45 m from x = 0.4 m, y = 0 at rest, ideal model.
    run = step_scenario(controlled, target, duration=2.5)
    y = run.result.coordinate(controlled)
    after = run.result.t >= 2.0
    assert np.max(np.abs(y[after] - target)) < 1e-5
    assert run.result.stopped is None


@pytest.mark.parametrize("controlled, target", [("y", 0.05), ("x", 0.45)])
def test_unmodelled_payload_still_converges_with_a_larger_transient(controlled, target):
    # Seed section 5.4: 0.5 kg at the tip, controller unaware; the integral term removes the error,
    # the transient grows, and the compensating coordinate leaves its pre-simulated path.
    ideal = step_scenario(controlled, target, duration=4.0)
    heavy = step_scenario(controlled, target, duration=4.0, payload=0.5)
    assert heavy.metrics.final_error < 1e-5
    error_ideal = np.abs(ideal.result.coordinate(controlled) - target)
    error_heavy = np.abs(heavy.result.coordinate(controlled) - target)
    assert heavy.metrics.overshoot > ideal.metrics.overshoot
    assert np.max(np.abs(error_heavy - error_ideal)) > 1e-4
    assert heavy.compensating_deviation > 1e-3


def test_closed_loop_error_obeys_eq16(seed_arm):
    # With an exact model the error e = y_d - y obeys e''' + Kv e'' + Kp e' + Ki e = 0 (eq. 16), so
    # the sampled response follows the continuous solution up to the 2 ms zero-order hold.
    g = triple_pole_gains(10.0)
    q0 = seed_start(seed_arm)
    run = step_scenario("y", 0.05, duration=1.5)
    A = np.array([[0, 1, 0], [0, 0, 1], [-g.Ki, -g.Kp, -g.Kv]])  # state (int e, e, e')
    e = np.array([(expm(A * t) @ [0.0, 0.05, 0.0])[1] for t in run.result.t])
    np.testing.assert_allclose(0.05 - run.result.coordinate("y"), e, atol=0.01 * 0.05)
    assert seed_arm.tip_position(q0)[0] == pytest.approx(0.4)


def test_compensating_coordinate_drifts_after_the_controlled_one_settles():
    # Seed section 4: the compensating coordinate is not controlled; it keeps moving by the
    # coupled (zero) dynamics while y holds still.
    run = step_scenario("y", 0.05, duration=3.0)
    t, x, y = run.result.t, run.result.coordinate("x"), run.result.coordinate("y")
    late = t >= 1.5
    assert np.ptp(y[late]) < 1e-5
    assert np.ptp(x[late]) > 5e-3


def test_brake_locking_keeps_the_passive_joint_exactly_still(seed_arm):
    q0 = seed_start(seed_arm)
    reference = Quintic([q0[0]], [q0[0] + 0.8], 1.0)
    controller = BrakeLockedController(seed_arm, reference, triple_pole_gains(15.0))
    for plant in (make_plant(seed_arm), NativePlant(seed_arm, holding_torque=1e6)):
        result = simulate(plant, [Phase(1.5, controller, (True,), "braked")], q0)
        assert np.all(result.q[:, 1] == q0[1])  # bit for bit
        assert np.all(result.qd[:, 1] == 0.0)
        assert result.q[-1, 0] == pytest.approx(q0[0] + 0.8, abs=END_OF_RUN)


def test_brake_locking_on_a_urdf_arm(spatial6):
    q0 = np.array([0.1, 0.4, -0.3, 0.2, 0.5, 0.0])
    active = list(spatial6.active)
    reference = Quintic(q0[active], q0[active] + 0.3, 0.8)
    result = simulate(make_plant(spatial6), [Phase(1.0, BrakeLockedController(spatial6, reference, triple_pole_gains(12.0)),
                                                   (True, True), "braked")], q0)
    assert np.all(result.q[:, list(spatial6.passive)] == q0[list(spatial6.passive)])
    np.testing.assert_allclose(result.q[-1, active], q0[active] + 0.3, atol=2e-3)


def test_engaging_a_moving_joint_conserves_the_free_joints_momentum(seed_arm, spatial6, rng):
    for arm in (seed_arm, spatial6):
        for _ in range(10):
            q, qd = rng.uniform(-2, 2, arm.n), rng.normal(size=arm.n)
            held = list(arm.passive)
            after = impact_velocities(arm, q, qd, held)
            free = list(arm.active)
            M = arm.mass_matrix(q)
            assert np.all(after[held] == 0.0)
            np.testing.assert_allclose((M @ after)[free], (M @ qd)[free], rtol=SOLVE, atol=ROUND_OFF)
            # A plastic impact loses kinetic energy.
            assert after @ M @ after <= qd @ M @ qd + 1e-12
    plant = make_plant(seed_arm)
    state = plant.reset([0.3, 0.7], [1.0, -2.0], (False,))
    engaged = plant.switch_brakes(state, (True,))
    np.testing.assert_allclose(engaged.qd, impact_velocities(seed_arm, [0.3, 0.7], [1.0, -2.0], [1]))


#: The free 3R pendulum swings past its URDF's +-pi and 10 rad/s: lift them for the energy test.
UNLIMITED_PLANAR3 = {j: {"lower": -math.inf, "upper": math.inf, "velocity": math.inf}
                     for j in ("shoulder", "elbow", "wrist")}


def test_energy_is_conserved_without_friction_or_input(planar3):
    frictionless = pa.TwoLinkArm(D1=0.0)
    cases = [(frictionless, [0.3, 1.0], [2.0, -3.0]),
             (pa.load_urdf(planar3.source, passive=["elbow"], tip="tool", limits=UNLIMITED_PLANAR3),
              [0.3, 1.0, -0.5], [1.0, -1.0, 2.0])]
    for arm, q0, qd0 in cases:
        zero = TorqueSequence(np.zeros((1, arm.r)), dt=DT)
        result = simulate(make_plant(arm, substeps=4), [Phase(2.0, zero, (False,) * len(arm.passive))], q0, qd0)
        assert result.stopped is None
        energy = [arm.kinetic_energy(q, qd) + arm.potential_energy(q) for q, qd in zip(result.q, result.qd)]
        assert np.ptp(energy) < 1e-8 * max(1.0, abs(energy[0]))


def test_zero_order_hold_is_exact(seed_arm, rng):
    # One sample of the native plant equals the exact solution of eq. (1) with the torque held.
    plant = make_plant(seed_arm, substeps=4)
    for _ in range(5):
        q, qd, tau = rng.uniform(-2, 2, 2), rng.normal(size=2), rng.normal(size=1)
        state = plant.advance(plant.reset(q, qd, (False,)), tau, DT, (False,))

        def f(t, x):
            return np.concatenate([x[2:], seed_arm.forward_dynamics(x[:2], x[2:], [tau[0], 0.0])])

        exact = solve_ivp(f, (0, DT), np.concatenate([q, qd]), rtol=1e-12, atol=1e-14).y[:, -1]
        np.testing.assert_allclose(np.concatenate([state.q, state.qd]), exact, atol=INTEGRATOR)
    # In a run the torque changes only at sample instants: the CSV row holds it over [t, t + dt).
    run = step_scenario("y", 0.05, duration=0.2)
    assert run.result.tau.shape == (101, 1) and np.all(np.diff(run.result.t) == pytest.approx(DT))


def test_integration_step_must_divide_the_sample_period(seed_arm):
    assert make_plant(seed_arm, integration_step=0.0005).substeps == 4
    with pytest.raises(ValueError, match="does not divide"):
        make_plant(seed_arm, integration_step=0.0007)
    with pytest.raises(ValueError, match="whole number of samples"):
        simulate(make_plant(seed_arm), [Phase(0.0031, TorqueSequence([[0.0]], dt=DT), (False,))], [0.1, 0.2])


@pytest.mark.parametrize("arm_name", ["seed", "planar3"])
def test_native_and_mujoco_agree_on_the_same_torque_sequence(arm_name, planar3):
    arm = pa.TwoLinkArm() if arm_name == "seed" else planar3
    rng = np.random.default_rng(3)
    tau = 0.3 * np.cumsum(rng.normal(size=(400, arm.r)), axis=0) / 20.0
    q0 = np.array([-0.84, 1.68]) if arm_name == "seed" else np.array([0.3, 0.6, -0.4])
    # The 3R arm swings freely under gravity, a chaotic double pendulum: compare a shorter stretch.
    free_time = 0.4 if arm_name == "seed" else 0.2
    phases = [Phase(0.4, TorqueSequence(tau, dt=DT), (True,) * len(arm.passive), "braked"),
              Phase(free_time, TorqueSequence(tau, dt=DT), (False,) * len(arm.passive), "free")]
    native = simulate(make_plant(arm, substeps=4), phases, q0)
    mj = simulate(make_plant(arm, engine="mujoco"), phases, q0)
    free = native.t >= 0.4
    # Braked: MuJoCo's equality constraint is soft, so its held joint creeps by micro-radians.
    np.testing.assert_allclose(mj.q[~free], native.q[~free], atol=2e-5)
    np.testing.assert_allclose(mj.q[free], native.q[free], atol=2e-4)


def test_mujoco_engine_runs_the_seed_step():
    native = step_scenario("y", 0.05, duration=1.0)
    mj = step_scenario("y", 0.05, duration=1.0, engine="mujoco")
    np.testing.assert_allclose(mj.result.coordinate("y"), native.result.coordinate("y"), atol=ROUND_TRIP)


def test_recorded_csv_reproduces_the_run_when_its_torques_are_replayed(tmp_path):
    run = step_scenario("x", 0.45, duration=1.0, payload=0.5)
    path = run.result.to_csv(tmp_path / "trajectory.csv")
    columns = read_csv(path)
    header = list(columns)
    assert header[:7] == ["t", "q_phi", "q_psi", "dq_phi", "dq_psi", "tau_phi", "brake_psi"]
    assert {"x", "y"} <= set(header)
    np.testing.assert_allclose(columns["t"], np.arange(len(columns["t"])) * DT)
    plant = make_plant(pa.TwoLinkArm(payload=0.5, effort=math.inf))  # the ideal run's unlimited motor
    replay = simulate(plant, [Phase(1.0, TorqueSequence(columns["tau_phi"][:, None], dt=DT), (False,))],
                      [columns["q_phi"][0], columns["q_psi"][0]])
    np.testing.assert_allclose(replay.q[:, 0], columns["q_phi"], atol=ROUND_OFF)
    np.testing.assert_allclose(replay.q[:, 1], columns["q_psi"], atol=ROUND_OFF)


def test_csv_is_written_atomically(tmp_path):
    run = step_scenario("y", 0.05, duration=0.1)
    target = tmp_path / "out" / "trajectory.csv"
    run.result.to_csv(target)
    assert [p.name for p in target.parent.iterdir()] == ["trajectory.csv"]


def test_finite_holding_torque_slips(seed_arm):
    # A strong acceleration of phi needs a large reaction at the braked psi: a weak brake slips.
    q0 = seed_start(seed_arm)
    push = TorqueSequence(np.full((1, 1), 8.0), dt=DT)
    strong = simulate(NativePlant(seed_arm, holding_torque=100.0), [Phase(0.2, push, (True,))], q0)
    weak = simulate(NativePlant(seed_arm, holding_torque=0.05), [Phase(0.2, push, (True,))], q0)
    assert np.all(strong.q[:, 1] == q0[1])
    assert abs(weak.q[-1, 1] - q0[1]) > 1e-3


def test_realistic_sensing_is_quantized_and_seeded():
    sensors = SensorModel(counts_per_rev=(1000.0, 500.0), velocity="difference", velocity_cutoff_hz=50.0)
    a = step_scenario("y", 0.05, duration=0.5, variant=REALISTIC, seed=1)
    b = step_scenario("y", 0.05, duration=0.5, variant=REALISTIC, seed=1)
    c = step_scenario("y", 0.05, duration=0.5, variant=REALISTIC, seed=2)
    assert np.array_equal(a.result.q, b.result.q)
    assert not np.array_equal(a.result.q, c.result.q)
    from passivearm.sim.sensors import Sensing
    sensing = Sensing(sensors, ActuatorModel(), 2, DT, seed=0)
    q_m, _ = sensing.measure(np.array([0.1234567, -0.7654321]), np.zeros(2))
    np.testing.assert_allclose(np.round(q_m / (2 * np.pi / np.array([1000.0, 500.0]))),
                               q_m / (2 * np.pi / np.array([1000.0, 500.0])), atol=SOLVE)
    # Realistic runs still converge, to encoder-limited accuracy (~0.2 mm per passive count).
    run = step_scenario("y", 0.05, duration=3.0, variant=REALISTIC)
    assert run.metrics.final_error < 2e-4


def test_torque_limit_saturates_and_freezes_the_integral(seed_arm):
    q0 = seed_start(seed_arm)
    controller = OperationalController(seed_arm, ("y",), Step([0.05]), triple_pole_gains(10.0), torque_limit=5.0)
    state = controller.initial_state(0.0, q0, [0, 0])
    tau, state = controller.step(state, 0.0, q0, [0.0, 0.0])
    assert tau == [5.0] and state.saturated and state.integral == (0.0,)
    result = simulate(make_plant(seed_arm), [Phase(3.0, controller, (False,))], q0)
    assert np.max(np.abs(result.tau)) <= 5.0
    assert abs(result.coordinate("y")[-1] - 0.05) < 1e-4


def test_a_run_meeting_a_dynamic_singular_point_stops_cleanly(tmp_path):
    # From the seed's start, a step of y to 0.1 m drives the arm into a dynamic singular point.
    run = step_scenario("y", 0.1, duration=3.0)
    assert run.result.stopped and "dynamic singular point" in run.result.stopped
    assert run.result.brakes[-1].all()
    assert run.result.t[-1] < 3.0
    assert np.all(np.isfinite(run.result.q))
    run.result.to_csv(tmp_path / "t.csv")
    assert (tmp_path / "t.csv").exists()


def test_tracking_follows_the_triangle_except_after_the_corners():
    # Seed Fig. 6: the response follows the constant-velocity reference except just after the
    # velocity jumps.
    run = track_scenario("y", duration=3.6)
    assert run.metrics.max_error < 5e-3
    t, error = run.result.t, np.abs(run.result.coordinate("y") - run.result.reference["y"])
    corners = [0.2, 1.2, 2.2]  # start, turn, stop of the reference
    peak = [np.max(error[(t > c) & (t < c + 0.3)]) for c in corners]
    assert min(peak) > 1e-3  # the velocity jumps show
    assert np.max(error[(t > 1.0) & (t < 1.2)]) < 0.3 * peak[0]  # and decay before the turn
    assert np.max(error[t > 3.3]) < 2e-5


def test_urdf_example_script_reaches_its_tip_goal_on_both_engines(examples_dir, tmp_path):
    import importlib.util

    spec = importlib.util.spec_from_file_location("urdf_cartesian", examples_dir / "urdf_cartesian.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    outcome = module.main(str(tmp_path / "plot.png"))
    assert outcome["stopped"] is None
    assert outcome["error"] < 1e-5 and outcome["engines"] < 1e-6
    assert (tmp_path / "plot.png").stat().st_size > 10_000


def test_robustness_sweep_over_payload_and_mass_scale(tmp_path):
    from passivearm.experiments import robustness_sweep, write_robustness_csv

    rows = robustness_sweep("y", payloads=(0.0, 0.5, 1.0), scales=(1.0, 1.2), duration=2.5)
    assert len(rows) == 6 and not any(r.stopped for r in rows)
    exact = next(r for r in rows if r.scale == 1.0 and r.payload == 0.0)
    assert exact.extra_transient == 0.0 and exact.compensating_deviation == 0.0
    # The PID's integral removes every model error here (seed section 5.4)...
    assert max(r.final_error for r in rows) < 1e-5
    # ...but the transient grows with the error: more payload, larger deviation from the model's response.
    nominal = sorted((r for r in rows if r.scale == 1.0), key=lambda r: r.payload)
    assert nominal[0].extra_transient < nominal[1].extra_transient < nominal[2].extra_transient
    path = write_robustness_csv(rows, tmp_path / "robustness.csv")
    assert path.read_text().splitlines()[0].startswith("payload,scale,stopped,final_error")


def test_scaled_plant_must_be_physical():
    with pytest.raises(ValueError, match="scale"):
        step_scenario("y", 0.05, scale=-1.0)


def test_results_plot_themselves_with_labelled_axes():
    run = step_scenario("y", 0.05, duration=0.5)
    ax = run.result.plot()
    assert ax.get_xlabel() == "time t [s]" and "[m]" in ax.get_ylabel()
    labels = [line.get_label() for line in ax.get_lines()]
    assert "y (measured)" in labels and "y reference" in labels
    reference = [line for line in ax.get_lines() if line.get_label() == "y reference"][0]
    assert reference.get_linestyle() == ":"  # dotted reference, solid response, as in the seed


def test_a_run_reads_back_from_its_csv(tmp_path):
    from passivearm.sim import SimulationResult

    run = step_scenario("y", 0.05, duration=0.4, payload=0.5)
    path = run.result.to_csv(tmp_path / "trajectory.csv")
    back = SimulationResult.from_csv(path)
    assert back.joints == run.result.joints and back.active == run.result.active and back.passive == run.result.passive
    for name in ("t", "q", "qd", "tau", "brakes", "singularity"):
        np.testing.assert_array_equal(getattr(back, name), getattr(run.result, name))
    np.testing.assert_array_equal(back.reference["y"], run.result.reference["y"])
    assert back.dt == pytest.approx(DT)


def test_the_simulated_arms_float_limit_check_agrees_with_the_array_one(rng, seed_urdf):
    """The simulated arm tests the limits on floats each sample: it must agree with the limits'
    own array check (Limits.outside with the same slack), at the slack's edge too."""
    from passivearm.sim.simulated_arm import LIMIT_SLACK
    from passivearm.sim.stops import ArmStopped

    arm = seed_urdf.with_limits({"phi": {"lower": -1.0, "upper": 2.0, "velocity": 3.0}})
    limits = arm.limits
    io = SimulatedArm(make_plant(arm), [0.0, 0.0])
    stopped = 0
    edges = [-1.0, 2.0, -1.0 - 2.1 * LIMIT_SLACK, 2.0 + 2.1 * LIMIT_SLACK, -1.0 - 0.5 * LIMIT_SLACK, 2.0 * (1 + 0.5 * LIMIT_SLACK)]
    for k in range(400):
        q = rng.uniform(-1.5, 2.5, 2) if k >= len(edges) else np.array([edges[k], 0.0])
        qd = rng.uniform(-4.0, 4.0, 2) if k % 3 else np.array([3.0 * (1 + 0.5 * LIMIT_SLACK), 0.0])
        inside = (limits.outside(q, tol=LIMIT_SLACK * np.maximum(1.0, np.abs(q))) is None
                  and not np.any(np.abs(qd) > limits.velocity * (1.0 + LIMIT_SLACK)))
        try:
            io._check_limits(q.tolist(), qd.tolist())
        except ArmStopped as exc:
            assert not inside and exc.kind == "limit"
            stopped += 1
        else:
            assert inside
    assert 0 < stopped < 400


def test_a_quintic_answers_each_instant_afresh():
    """Quintic.at keeps the last instant (a loop asks twice a sample): asking other instants in
    between gives each its own values."""
    fresh = Quintic([0.0, 1.0], [2.0, -1.0], 1.5)
    for t in (0.3, 0.7, 0.3, 0.3, 1.2, 0.7, 2.0, -1.0, 0.3):
        expected = Quintic([0.0, 1.0], [2.0, -1.0], 1.5).at(t)
        assert fresh.at(t) == expected
