"""Hardware realism (issue 14). Friction that sticks: a stuck joint is exactly still while the
torque needed to hold it is within its static level, breaks away above it with the kinetic level's
acceleration, and the integration converges with the number of sub-steps (a smoothed Coulomb law
does not). Drive electronics: DAC quantization, position-dependent ripple, computation delay."""

import math

import numpy as np
import pytest

import passivearm as pa
from passivearm.control import OperationalController, triple_pole_gains
from passivearm.experiments.scenarios import seed_start
from passivearm.references import Step
from passivearm.sim import Phase, StickSlip, make_plant, simulate

#: The seed's arm loaded from URDF (the generic n-joint integrator the friction model runs in).
ARM_TOL = 1e-12


@pytest.fixture(scope="module")
def arm():
    import pathlib

    path = pathlib.Path(__file__).resolve().parents[1] / "examples" / "two_link.urdf"
    return pa.load_urdf(path, passive=["psi"], tip="tool", friction={"phi": 2.2}, armature={"phi": 0.24},
                        gravity=(0, 0, 0))


def held_torque(arm, q, tau_phi):
    """The torque psi's friction must give to keep psi still while phi gets tau_phi (from rest)."""
    qd = np.zeros(2)
    qdd = arm.forward_dynamics(q, qd, [tau_phi, 0.0], held=(1,))
    return float((arm.mass_matrix(q) @ qdd + arm.bias(q, qd))[1])


def test_a_stuck_joint_stays_exactly_still_below_its_static_level_and_breaks_away_above(arm):
    q = np.array([0.2, 1.0])
    need = abs(held_torque(arm, q, 1.0))  # per N m on phi, what holding psi takes
    for static, moves in ((1.2 * need, False), (0.8 * need, True)):
        plant = make_plant(arm, stick_slip={"psi": StickSlip(static=static, kinetic=0.5 * static)})
        state = plant.reset(q, np.zeros(2), (False,))
        for _ in range(50):
            state = plant.advance(state, [1.0], 0.002, (False,))
        if moves:
            assert abs(state.q[1] - q[1]) > 1e-6 and 1 not in state.stuck
        else:
            assert state.q[1] == q[1] and state.qd[1] == 0.0 and 1 in state.stuck  # exactly, as a braked joint


def test_breakaway_accelerates_with_the_kinetic_level(arm):
    """Right after breakaway psi's acceleration is that of eq. (1) with -Fc opposing the motion."""
    q, tau = np.array([0.2, 1.0]), 1.0
    need = held_torque(arm, q, tau)
    friction = StickSlip(static=0.5 * abs(need), kinetic=0.25 * abs(need))
    plant = make_plant(arm, stick_slip={"psi": friction}, substeps=8)
    h = 1e-4
    after = plant.advance(plant.reset(q, np.zeros(2), (False,)), [tau], h, (False,))
    direction = -math.copysign(1.0, need)
    expected = arm.forward_dynamics(q, np.zeros(2), [tau, -friction.kinetic * direction])
    np.testing.assert_allclose(after.qd / h, expected, rtol=2e-3)


def test_the_energy_friction_takes_is_its_level_times_the_path_slid():
    """Power balance of dry friction: with no input and no viscous friction, dE/dt = -Fc |psi'|,
    so the energy lost is Fc times psi's total path (summed over samples, exact as long as psi
    does not turn round within one: it only stops where it sticks). Released at 3 rad/s with
    phi free, psi slides, sticks, and the arm turns on as a rigid body."""
    arm = pa.TwoLinkArm(D1=0.0, D2=0.0)
    from passivearm.control import TorqueSequence

    level = 0.2  # N m
    dt = 0.002
    steps = 400
    result = simulate(make_plant(arm, dt=dt, stick_slip={"psi": StickSlip(level, level)}),
                      [Phase(steps * dt, TorqueSequence([[0.0]] * steps, dt=dt), (False,))], np.array([0.3, 1.2]),
                      np.array([0.5, 3.0]), dt=dt, supervision=None)
    energy = np.array([arm.kinetic_energy(q, qd) for q, qd in zip(result.q, result.qd)])
    path = np.concatenate([[0.0], np.cumsum(np.abs(np.diff(result.q[:, 1])))])
    stuck = np.flatnonzero(result.qd[:, 1] == 0.0)
    assert stuck.size and stuck[0] < steps // 2  # it did stick, and stayed stuck to the end
    assert np.all(result.qd[stuck[0]:, 1] == 0.0)
    np.testing.assert_allclose(energy[0] - energy, level * path, atol=1e-9)
    assert energy[0] - energy[-1] > 0.01  # J: a balance of something, not of nothing


def test_stick_slip_converges_with_substeps_where_smoothed_coulomb_does_not(arm):
    """The seed's y step with 0.2 N m of kinetic (0.25 N m static) friction on psi, the issue's chatter
    case: the final states for 2, 4 and 8 sub-steps agree with 16 to far below an encoder count with
    stick-slip friction (RK4's order), while the smoothed Coulomb law moves by half a count."""
    def run(substeps, stick):
        controller = OperationalController(arm, ("y",), Step([0.05]), triple_pole_gains(10.0), tol=1e-3)
        options = {"stick_slip": {"psi": StickSlip(0.25, 0.2)}} if stick else {"passive_coulomb": 0.2}
        plant = make_plant(arm, substeps=substeps, **options)
        return simulate(plant, [Phase(1.5, controller, (False,))], seed_start(pa.TwoLinkArm()), supervision=None)

    runs = {n: run(n, True) for n in (2, 4, 8, 16)}
    assert all(r.stopped is None for r in runs.values())
    differences = [float(np.abs(runs[n].q - runs[16].q).max()) for n in (2, 4, 8)]
    count = 2 * math.pi / 8192  # one count of the passive encoder
    assert max(differences) < 1e-3 * count, differences
    assert differences[0] > differences[1] > differences[2]  # converging
    assert int((runs[16].qd[:, 1] == 0.0).sum()) > 100  # psi sticks, exactly still, for stretches of the run
    smoothed = {n: run(n, False) for n in (2, 16)}
    assert float(np.abs(smoothed[2].q - smoothed[16].q).max()) > 100 * max(differences)


def test_stick_slip_refuses_bad_levels_and_slipping_brakes(arm):
    with pytest.raises(pa.ConfigurationError, match="exceeds the static"):
        StickSlip(static=0.1, kinetic=0.2)
    with pytest.raises(pa.ConfigurationError, match="finite non-negative"):
        StickSlip(static=-1.0, kinetic=0.0)
    with pytest.raises(pa.ConfigurationError, match="not modelled"):
        make_plant(arm, stick_slip={"psi": StickSlip(0.1, 0.1)}, holding_torque=1.0)
    with pytest.raises(pa.ModelError, match="unknown joint"):
        make_plant(arm, stick_slip={"elbow": StickSlip(0.1, 0.1)})


def test_mujoco_takes_the_kinetic_level_and_ends_where_the_native_engine_does(arm):
    """MuJoCo's dry friction has one level: the kinetic one becomes frictionloss, with the friction
    constraint as stiff as the brakes (solref twice the step). Over the y step the two engines
    differ by half a milliradian in psi on the way (where sticking starts and ends; 7 mrad with
    MuJoCo's default solref), and the tip ends within 0.1 micrometre of each other's error
    (README: the difference stated)."""
    friction = StickSlip(0.25, 0.2)
    plant = make_plant(arm, engine="mujoco", stick_slip={"psi": friction})
    dof = plant.model.joint("psi").dofadr[0]
    assert plant.model.dof_frictionloss[dof] == friction.kinetic
    assert plant.model.dof_solref[dof][0] == pytest.approx(2 * plant.model.opt.timestep)
    runs = {}
    for engine in ("native", "mujoco"):
        controller = OperationalController(arm, ("y",), Step([0.05]), triple_pole_gains(10.0), tol=1e-3)
        runs[engine] = simulate(make_plant(arm, engine=engine, stick_slip={"psi": friction}),
                                [Phase(1.5, controller, (False,))], seed_start(pa.TwoLinkArm()), supervision=None)
    errors = {engine: abs(run.coordinates["y"][-1] - 0.05) for engine, run in runs.items()}
    assert errors["native"] > 1e-6 and errors["mujoco"] > 1e-6  # friction leaves a visible error on both
    assert abs(errors["native"] - errors["mujoco"]) < 1e-7
    assert np.max(np.abs(runs["native"].q[:, 1] - runs["mujoco"].q[:, 1])) < 1e-3  # rad


def test_a_coulomb_level_adds_to_both_levels_of_a_joints_stick_slip(arm):
    """passive_coulomb on a joint that also has stick-slip friction is more dry friction, not
    ignored: the plant is the one with both levels raised by it, on either engine."""
    def run(plant):
        controller = OperationalController(arm, ("y",), Step([0.05]), triple_pole_gains(10.0), tol=1e-3)
        return simulate(plant, [Phase(1.0, controller, (False,))], seed_start(pa.TwoLinkArm()), supervision=None)

    added = run(make_plant(arm, passive_coulomb=0.05, stick_slip={"psi": StickSlip(0.2, 0.15)}))
    raised = run(make_plant(arm, stick_slip={"psi": StickSlip(0.25, 0.2)}))
    np.testing.assert_array_equal(added.q, raised.q)
    assert not np.array_equal(added.q, run(make_plant(arm, stick_slip={"psi": StickSlip(0.2, 0.15)})).q)
    plant = make_plant(arm, engine="mujoco", passive_coulomb=0.05, stick_slip={"psi": StickSlip(0.2, 0.15)})
    assert plant.model.dof_frictionloss[plant.model.joint("psi").dofadr[0]] == pytest.approx(0.2, abs=ARM_TOL)


def _one_sample(actuator, tau, q0=(0.2, 1.0)):
    """The torque the motor gets over one sample of a replay, and the state after."""
    from passivearm.control import TorqueSequence

    arm = pa.TwoLinkArm(effort=math.inf)
    result = simulate(make_plant(arm), [Phase(0.004, TorqueSequence([[tau], [tau]], dt=0.002), (False,))],
                      np.array(q0), actuator=actuator, supervision=None, compiled=False)
    return result


def test_the_dac_gives_whole_steps_of_its_full_scale():
    from passivearm.sim import ActuatorModel

    actuator = ActuatorModel(torque_limit=20.0, dac_bits=12)
    step = 40.0 / 2**12
    result = _one_sample(actuator, 1.2345)
    applied = result.tau_applied[:-1, 0]
    np.testing.assert_allclose(applied, np.round(1.2345 / step) * step, rtol=0, atol=1e-15)
    assert abs(applied[0] - 1.2345) <= step / 2


def test_ripple_adds_its_sine_of_the_joint_angle():
    from passivearm.sim import ActuatorModel

    actuator = ActuatorModel(ripple=0.05, ripple_cycles=400.0)
    result = _one_sample(actuator, 1.0)
    expected = 1.0 + 0.05 * np.sin(400.0 * result.q[:-1, 0])
    np.testing.assert_allclose(result.tau_applied[:-1, 0], expected, rtol=0, atol=1e-15)


def test_a_computation_delay_holds_the_previous_torque_for_that_fraction_of_the_sample():
    """With delay d the first sample integrates zero torque for d dt, then the new torque."""
    from passivearm.sim import ActuatorModel

    arm = pa.TwoLinkArm(effort=math.inf)
    delayed = _one_sample(ActuatorModel(delay=0.25), 2.0)
    plant = make_plant(arm)
    state = plant.reset(np.array([0.2, 1.0]), np.zeros(2), (False,))
    by_hand = plant.advance(plant.advance(state, [0.0], 0.0005, (False,)), [2.0], 0.0015, (False,))
    np.testing.assert_allclose(delayed.q[1], by_hand.q, rtol=0, atol=1e-15)
    prompt = _one_sample(ActuatorModel(), 2.0)
    assert abs(prompt.q[1, 0] - delayed.q[1, 0]) > 1e-9  # the delay shows
    with pytest.raises(pa.ConfigurationError, match="fraction of a sample"):
        ActuatorModel(delay=1.0)
    with pytest.raises(pa.ConfigurationError, match="full scale"):
        ActuatorModel(dac_bits=12)


def _step_with(plant, duration=0.6):
    controller = OperationalController(pa.TwoLinkArm(), ("y",), Step([0.05]), triple_pole_gains(10.0), tol=1e-3)
    return simulate(plant, [Phase(duration, controller, (False,))], seed_start(pa.TwoLinkArm()), supervision=None,
                    compiled=False)


def test_a_stiff_drive_without_lost_motion_is_the_rigid_arm_in_the_limit():
    """Two masses, motor (J_M = 0.24, D1 = 2.2 on the motor side) and links, joined by a gear of
    stiffness K: the seed's y step approaches the rigid arm's as K grows (error ~ 1/K). (K = 1e6
    N m/rad is left out: the gear's resonance, about 450 Hz, then sits near the 500 Hz sampling and
    the held torque excites it.)"""
    from passivearm.sim import Drive

    rigid = _step_with(make_plant(pa.TwoLinkArm(), substeps=20))
    links = pa.TwoLinkArm(JM=0.0, D1=0.0)
    gaps = []
    for stiffness in (1e4, 1e5, 1e7):
        drive = Drive(stiffness=stiffness, motor_inertia=0.24, motor_damping=2.2, damping=0.02 * math.sqrt(stiffness))
        run = _step_with(make_plant(links, substeps=20, drives={"phi": drive}))
        assert run.stopped is None
        gaps.append(float(np.abs(run.q - rigid.q).max()))
    assert gaps[0] > 3 * gaps[1] > 9 * gaps[2], gaps
    assert gaps[2] < 1e-5


def test_the_encoder_reads_the_motor_and_the_gear_twists_by_the_torque_over_its_stiffness():
    from passivearm.sim import Drive

    drive = Drive(stiffness=2e4, motor_inertia=0.24, motor_damping=2.2, damping=3.0)
    plant = make_plant(pa.TwoLinkArm(JM=0.0, D1=0.0), substeps=10, drives={"phi": drive})
    run = _step_with(plant, 1.0)
    twist = run.q_measured[:, 0] - run.q[:, 0]  # ideal sensors: the reading is the motor's angle
    assert np.abs(twist).max() > 1e-5
    # At the end, nearly at rest, the gear carries the joint's (small) torque: twist = torque / K.
    assert abs(twist[-1]) < 20.0 / drive.stiffness


def test_lost_motion_is_a_dead_band_of_the_gear():
    from passivearm.sim import ARCMIN, Drive

    drive = Drive(stiffness=1e4, motor_inertia=0.2, lost_motion=2 * ARCMIN)
    half = ARCMIN
    assert drive.spring(0.999 * half, 1.0) == 0.0 and drive.spring(-0.999 * half, -1.0) == 0.0
    assert drive.spring(half + 1e-4, 0.0) == pytest.approx(1e4 * 1e-4)
    assert drive.spring(-half - 1e-4, 0.0) == pytest.approx(-1e4 * 1e-4)
    with pytest.raises(pa.ConfigurationError, match="passive"):
        make_plant(pa.TwoLinkArm(), drives={"psi": drive})
    with pytest.raises(pa.ConfigurationError, match="native engine"):
        make_plant(pa.TwoLinkArm(), engine="mujoco", drives={"phi": drive})


def test_drives_and_stick_slip_on_one_plant():
    """Links and motors as one system under stick-slip friction (sim.drives.DrivenArm): without
    friction it is the drive-only plant; a driven joint's friction acts on its motor, which stays
    exactly still while the command is below its breakaway level and turns above it; and the
    result converges with the sub-steps, as the rigid stick-slip does."""
    from passivearm.sim import ARCMIN, Drive
    from passivearm.sim.drives import DrivenArm

    links = pa.TwoLinkArm(JM=0.0, D1=0.0)
    drive = Drive(stiffness=2e4, motor_inertia=0.24, motor_damping=2.2, damping=3.0, lost_motion=2 * ARCMIN)
    # (Compared without lost motion: entering and leaving the dead band is a kink the two
    # integrators step across differently. psi starts at rest, so it starts stuck and breaks away
    # a few nanoseconds in, as the gear's torque builds: the steps split there, hence RK4-sized
    # differences, 1.4e-7 rad at 4 sub-steps and 8.5e-9 at 16.)
    tight = Drive(stiffness=2e4, motor_inertia=0.24, motor_damping=2.2, damping=3.0)
    plain = _step_with(make_plant(links, substeps=4, drives={"phi": tight}))
    frictionless = _step_with(make_plant(links, substeps=4, drives={"phi": tight}, stick_slip={"psi": StickSlip(0, 0)}))
    np.testing.assert_allclose(frictionless.q, plain.q, rtol=0, atol=1e-6)
    np.testing.assert_allclose(frictionless.q_measured, plain.q_measured, rtol=0, atol=1e-6)
    # The stacked system's dynamics: M_x xdd + b_x = u_x with the held coordinates' reactions.
    system = DrivenArm(links, {0: drive})
    x, xd, u = np.array([0.3, 1.2, 0.31]), np.array([0.2, -0.4, 0.5]), np.array([0.0, 0.0, 1.5])
    xdd = system.forward_dynamics(x, xd, u)
    np.testing.assert_allclose(system.mass_matrix(x) @ xdd + system.bias(x, xd), u, rtol=0, atol=1e-12)
    # Motor-side stick-slip: below breakaway the motor (and what its encoder reads) does not move.
    plant = make_plant(links, drives={"phi": drive}, stick_slip={"phi": StickSlip(1.0, 0.8)})
    state = plant.reset(np.array([0.3, 1.2]), np.zeros(2), (True,))
    for _ in range(50):
        state = plant.advance(state, [0.9], 0.002, (True,))
    assert state.motor[0][0] == 0.3 and state.motor[1][0] == 0.0 and 2 in state.stuck
    for _ in range(50):
        state = plant.advance(state, [1.2], 0.002, (True,))
    assert state.motor[0][0] > 0.3 and 2 not in state.stuck
    # Converges with the sub-steps (events located by bisection, not by the step).
    sticky = {"psi": StickSlip(0.02, 0.015), "phi": StickSlip(1.3, 1.0)}
    ends = [_step_with(make_plant(links, substeps=s, drives={"phi": drive}, stick_slip=sticky)).q[-1] for s in (2, 4, 8)]
    assert np.abs(ends[1] - ends[2]).max() < 1e-6
