"""The tree engine (sim/compiled_tree.py): a whole run of a stock URDF arm in one kernel gives the
Python loop's run -- trajectory, readings, torques, measure, reference, stop -- to 1e-12."""

import numpy as np
import pytest
from tolerances import ROUND_OFF

import passivearm as pa
from passivearm.control import BrakeLockedController, OperationalController, triple_pole_gains
from passivearm.coordinates import coordinates
from passivearm.models.rotations import exp3, relative_angle
from passivearm.plan import Quintic, RotationQuintic, TaskReference, plan_ptp, ptp_errors
from passivearm.safety import run_loop
from passivearm.sim import ActuatorModel, Phase, SensorModel, SimulatedArm, make_plant, simulate
from passivearm.supervisor import Supervision

UR5_START = np.array([0.0, -1.2, 1.2, -np.pi / 2, -np.pi / 2, 0.0])
TASK = ("x", "y", "z", "q:wrist_1_joint", "q:wrist_2_joint")


@pytest.fixture(scope="module")
def ur5(robots):
    return pa.load_urdf(robots.urdf("ur5"), passive=["wrist_3_joint"], tip="tool0")


def move(arm, start, shift, duration=1.0, *, tol=1e-3, torque_limit=None):
    """A quintic of the task coordinates by ``shift``, wrist 3 free (the benchmark's move)."""
    values = coordinates(arm, TASK).value(arm, start)
    reference = Quintic(values.tolist(), (values + shift).tolist(), duration)
    return OperationalController(arm, TASK, reference, triple_pole_gains(8.0), tol=tol, torque_limit=torque_limit)


#: The logged value of a rotation row's reference, log3(R_ref), near a half turn: Pinocchio's log3
#: there divides by sin(theta), and a last-bit difference of its C++ arithmetic (fused
#: multiply-adds) grows to 2e-11 rad at pi - 4e-3 (tests/test_orientation.py). The control uses
#: log3(R_ref R^T), a small rotation, where the two agree to round-off.
LOGGED_ROTATION = 1e-10


def assert_same(python, engine):
    """Every recorded series of the two runs agrees to round-off, the stop word for word."""
    assert python.q.shape == engine.q.shape, (python.q.shape, engine.q.shape)
    for field in ("q", "qd", "tau", "tau_applied", "q_measured", "singularity"):
        # Torques of 100 N m and more agree to round-off relative to their size (summation orders of
        # the compiled and NumPy products differ in the last bits).
        rtol = ROUND_OFF if field.startswith("tau") else 0.0
        np.testing.assert_allclose(getattr(engine, field), getattr(python, field), rtol=rtol, atol=ROUND_OFF,
                                   equal_nan=True, err_msg=field)
    assert python.reference.keys() == engine.reference.keys()
    for name in python.reference:
        atol = LOGGED_ROTATION if name in ("rx", "ry", "rz") else ROUND_OFF
        np.testing.assert_allclose(engine.reference[name], python.reference[name], atol=atol, equal_nan=True)
    np.testing.assert_array_equal(engine.brakes, python.brakes)
    np.testing.assert_array_equal(engine.brakes_actual, python.brakes_actual)
    assert engine.phases == python.phases
    assert (engine.stopped, engine.stop_kind) == (python.stopped, python.stop_kind)


def both(arm, phases, start, plant_arm=None, supervision=None, **options):
    runs = [simulate(make_plant(plant_arm or arm), phases, start, supervision=supervision, compiled=compiled, **options)
            for compiled in (False, True)]
    assert_same(*runs)
    assert [f.detail for f in runs[1].faults] == [f.detail for f in runs[0].faults]
    return runs[1]


def test_a_stock_ur5_move_is_the_python_run(ur5):
    run = both(ur5, [Phase(1.0, move(ur5, UR5_START, [0.0, 0.1, 0.0, 0.0, 0.0]), (False,), "move")], UR5_START)
    assert run.stopped is None and len(run.t) == 501
    # The tip went where it was sent (the law is exact on the model the plant integrates).
    assert abs(run.coordinates["y"][-1] - run.coordinates["y"][0] - 0.1) < 1e-4


def test_realistic_sensing_and_a_heavier_plant_are_the_python_run(ur5):
    sensors = SensorModel(counts_per_rev=(800_000.0,) * 5 + (8192.0,), velocity="difference", velocity_cutoff_hz=40.0)
    phases = [Phase(1.0, move(ur5, UR5_START, [0.05, 0.0, -0.05, 0.0, 0.0], torque_limit=100.0), (False,))]
    run = both(ur5, phases, UR5_START, plant_arm=ur5.with_payload(0.5), sensors=sensors,
               actuator=ActuatorModel(torque_limit=150.0, torque_noise=0.05), seed=3)
    assert run.stopped is None
    assert not np.array_equal(run.tau, run.tau_applied)  # the torque noise was applied


def test_white_position_noise_is_the_python_run(ur5):
    # Noise on the encoders and on the torques, drawn from the run's generator in the Python loop's
    # order (a reading's position noise, then the command's torque noise), supervised.
    sensors = SensorModel(counts_per_rev=(800_000.0,) * 6, position_noise=(2e-5,) * 5 + (1e-4,), velocity="difference",
                          velocity_cutoff_hz=40.0)
    phases = [Phase(0.6, move(ur5, UR5_START, [0.0, 0.05, 0.0, 0.0, 0.0], torque_limit=150.0), (False,))]
    run = both(ur5, phases, UR5_START, sensors=sensors, actuator=ActuatorModel(torque_noise=0.05), seed=11,
               supervision=Supervision())
    assert run.stopped is None
    assert np.std(run.q_measured[:-1, 5] - run.q[:-1, 5]) > 5e-5  # the noise reached the readings


def test_brake_locked_then_released_with_an_impact_is_the_python_run(ur5):
    # Wrist 3 spun up by the coupling, then braked while moving (a plastic impact), the actives
    # brought to a goal with it locked.
    spin = move(ur5, UR5_START, [0.0, 0.05, 0.0, 0.3, 0.0], duration=0.5)
    goal = UR5_START[list(ur5.active)] + 0.05
    locked = BrakeLockedController(ur5, gains=triple_pole_gains(10.0), goal=goal, duration=0.5)
    phases = [Phase(0.3, spin, (False,), "spin"), Phase(0.6, locked, (True,), "locked")]
    run = both(ur5, phases, UR5_START)
    assert run.stopped is None and run.brakes[-1].all()
    assert abs(run.qd[149, 5]) > 1e-3 and run.qd[150, 5] == 0.0  # moving before the brake, still from its sample


def test_a_stock_ur5_ptp_plan_is_the_python_run(robots):
    arm = pa.load_urdf(robots.urdf("ur5"), passive=["wrist_2_joint"], tip="tool0")
    plan = plan_ptp(arm, [0.0, -1.2, 1.2, 0.0, 0.0, 0.0], [0.3, -1.0, 1.0, 0.0, 0.8, 0.0])
    start = np.array([0.0, -1.2, 1.2, 0.0, 0.0, 0.0])
    run = both(arm, plan.phases(), start)  # compiled=True: the tree engine takes the whole plan, or refuses
    assert run.stopped is None and run.brakes[-1].all()
    assert np.abs(run.q[-1] - plan.goal).max() < 1e-3  # the plan reached its goal, braked


def test_sequential_release_is_the_python_run(examples_dir):
    # Two passive joints, one motor: each released in turn while the other is held (the law's
    # held rows dropped), each release timed from its own start (phase clocks after settling tests).
    arm = pa.load_urdf(examples_dir / "underactuated3.urdf", passive=["p2", "p3"], tip="tool", friction={"a1": 0.5},
                       allow_underactuated=True)
    q0 = np.array([0.0, 0.5, -0.4])
    plan = plan_ptp(arm, q0, [1.0, -0.3, 0.6])
    held = [phase.controller.held for phase in plan.phases() if getattr(phase.controller, "held", ())]
    assert held == [(2,), (1,)]
    run = both(arm, plan.phases(), q0, supervision=Supervision())
    assert run.stopped is None and run.brakes[-1].all()
    assert np.max(np.abs(run.q[-1] - [1.0, -0.3, 0.6])) < 1e-5


def test_an_optimal_swing_of_a_gravity_loaded_elbow_is_the_python_run(robots):
    # The stock UR5 with its elbow passive: plan_ptp's optimal swing (a joint trajectory with
    # accelerations piecewise linear between knots, tracked through the coupling), then the brakes.
    arm = pa.load_urdf(robots.urdf("ur5"), passive=["elbow_joint"], tip="tool0")
    start = np.array([0.0, -1.2, 1.2, 0.0, 0.0, 0.0])
    plan = plan_ptp(arm, start, [0.3, -1.0, 1.0, 0.0, 0.8, 0.0])
    assert plan.optimal is not None
    run = both(arm, plan.phases(), start, supervision=Supervision())
    errors = ptp_errors(plan, run)
    assert run.stopped is None and errors["brakes_on"] and errors["passive_error"] < 1e-3, errors


def test_stops_are_the_python_run_word_for_word(ur5):
    # Into limits of the file moved in for the test: the tip's 10 cm rise takes the shoulder lift
    # from -1.2 to -1.217 rad and the elbow to 0.34 rad/s.
    up = [0.0, 0.0, 0.1, 0.0, 0.0]
    for limits, words in (({"shoulder_lift_joint": {"lower": -1.21}}, "shoulder_lift_joint left its position limits"),
                          ({"elbow_joint": {"velocity": 0.3}}, "elbow_joint exceeded its velocity limit 0.3")):
        tight = ur5.with_limits(limits)
        stopped = both(tight, [Phase(1.0, move(tight, UR5_START, up), (False,))], UR5_START)
        assert stopped.stop_kind == "limit" and words in stopped.stopped, stopped.stopped
        assert stopped.brakes[-1].all() and not np.any(stopped.tau[-1]) and len(stopped.t) < 501
    # A singularity threshold no state meets: the law refuses the first sample.
    singular = both(ur5, [Phase(0.2, move(ur5, UR5_START, [0.0] * 5, tol=0.99), (False,))], UR5_START)
    assert singular.stop_kind == "singular" and len(singular.t) == 1


def test_supervised_runs_are_the_python_run_clean_and_stopped_by_each_monitor(ur5):
    up = [0.0, 0.05, 0.05, 0.0, 0.0]
    clean = both(ur5, [Phase(1.0, move(ur5, UR5_START, up), (False,))], UR5_START, supervision=Supervision())
    assert clean.stopped is None and not clean.faults
    # The plant carries 3 kg the model does not know: off the model's prediction.
    mismatch = both(ur5, [Phase(1.0, move(ur5, UR5_START, up), (False,))], UR5_START, plant_arm=ur5.with_payload(3.0),
                    supervision=Supervision(model_tolerance=1e-4, model_relative=0.0))
    # A shoulder motor of 20 N m cannot hold the arm against gravity: saturated.
    weak = ur5.with_limits({"shoulder_lift_joint": {"effort": 20.0}})
    saturated = both(weak, [Phase(1.0, move(weak, UR5_START, up), (False,))], UR5_START,
                     supervision=Supervision(saturation_time=0.05))
    # Without a step tolerance, the jump check (a reading that moves further than a joint can).
    jumpy = ur5.with_limits({"elbow_joint": {"velocity": 0.05}})
    jump = both(jumpy, [Phase(1.0, move(jumpy, UR5_START, up), (False,))], UR5_START,
                supervision=Supervision(step_tolerance=None, jump_factor=0.1))
    kinds = [run.faults[0].kind for run in (mismatch, saturated, jump)]
    assert kinds == ["model mismatch", "torque saturated", "jump"], kinds
    assert all(run.stop_kind == "fault" and run.brakes[-1].all() for run in (mismatch, saturated, jump))


def test_orientation_moves_are_the_python_run(ur5):
    # The tip 5 cm in y while it tilts 0.2 rad about the base's y axis (a RotationQuintic), then
    # the same move holding the start orientation (a fixed rotation): x, y, z, rx, ry controlled.
    names = ("x", "y", "z", "rx", "ry")
    R0, p0 = ur5.tip_rotation(UR5_START), ur5.tip_position(UR5_START)
    position = Quintic(p0.tolist(), (p0 + [0.0, 0.05, 0.0]).tolist(), 1.0)
    for rotation in (RotationQuintic(R0, exp3([0.0, 0.2, 0.0]) @ R0, 1.0), R0):
        reference = TaskReference(names, scalar=position, rotation=rotation)
        controller = OperationalController(ur5, names, reference, triple_pole_gains(8.0), tol=1e-3)
        assert controller.compiled_form() is not None
        run = both(ur5, [Phase(1.0, controller, (False,))], UR5_START, supervision=Supervision())
        assert run.stopped is None
        reached = ur5.tip_rotation(run.q[-1])
        goal = rotation.rotation_at(1.0)[0] if hasattr(rotation, "rotation_at") else R0
        assert relative_angle(reached, goal) < 1e-3


@pytest.mark.parametrize("supervision", [None, Supervision()], ids=["unsupervised", "supervised"])
def test_the_velocity_observer_is_the_python_run(ur5, supervision):
    # The model-based observer (sim/observer.py) on 8192-count encoders, the plant 0.5 kg heavier
    # than the model it predicts with.
    sensors = SensorModel(counts_per_rev=(8192.0,) * 6, velocity="observer")
    phases = [Phase(0.8, move(ur5, UR5_START, [0.0, 0.05, 0.05, 0.0, 0.0]), (False,))]
    run = both(ur5, phases, UR5_START, plant_arm=ur5.with_payload(0.5), sensors=sensors, supervision=supervision)
    assert run.stopped is None
    assert np.max(np.abs(run.q_measured - run.q)) > 1e-5  # the readings are the encoders', not the state


INJECTED = ["nan:wrist_3_joint@0.2", "dropout=0.1:elbow_joint@0.2", "freeze:elbow_joint@0.1",
            "spike=0.05:elbow_joint@0.2", "bias=0.03:wrist_3_joint@0.2", "weak-motor=0.5:shoulder_lift_joint@0.1",
            "dead-motor:elbow_joint@0.1"]


@pytest.mark.parametrize("fault", INJECTED)
def test_injected_faults_are_the_python_run(ur5, fault):
    phases = [Phase(0.6, move(ur5, UR5_START, [0.0, 0.05, 0.05, 0.0, 0.0]), (False,))]
    run = both(ur5, phases, UR5_START, supervision=Supervision(), faults=[fault])
    assert run.stop_kind == "fault" and run.faults and run.brakes[-1].all(), (fault, run.stopped)


@pytest.mark.parametrize("fault", ["brake-stuck-off:wrist_3_joint@0.1", "brake-stuck-on:wrist_3_joint@0.1"])
def test_stuck_brakes_are_the_python_run(ur5, fault):
    # Wrist 3 braked, then released for a move that swings it: a brake stuck off lets it move while
    # braked (the supervisor's brake creep), one stuck on holds it when released (off the model).
    spin = move(ur5, UR5_START, [0.0, 0.05, 0.0, 0.3, 0.0], duration=0.5)
    hold = BrakeLockedController(ur5, gains=triple_pole_gains(10.0), goal=UR5_START[list(ur5.active)], duration=0.3)
    phases = [Phase(0.3, spin, (False,), "swing"), Phase(0.4, hold, (True,), "hold")]
    supervision = Supervision()
    if "on" in fault:  # the swing moves wrist 3 by a few mrad: a tight model tolerance sees it held
        phases, supervision = phases[::-1], Supervision(model_tolerance=1e-4)
    run = both(ur5, phases, UR5_START, supervision=supervision, faults=[fault])
    assert run.stop_kind == "fault" and run.brakes[-1].all(), run.stopped
    assert run.faults[0].kind == ("braked joint moved" if "off" in fault else "model mismatch"), run.faults[0]
    assert not run.brakes_actual[-1].all() if "off" in fault else run.brakes_actual[-1].all()


@pytest.mark.parametrize("supervision", [None, Supervision()], ids=["unsupervised", "supervised"])
def test_a_slipping_brake_is_the_python_run(ur5, supervision):
    # Wrist 3 braked while the arm swings (brake-locked, the coupling loading the brake), its
    # brake holding 0.002 N m from 0.1 s on: it slips (the plant's general loop: grip, kinetic
    # torque, slip stopping), and supervised the brake creep finds it.
    swing = BrakeLockedController(ur5, gains=triple_pole_gains(10.0), goal=UR5_START[list(ur5.active)] + 0.3,
                                  duration=0.5)
    phases = [Phase(0.6, swing, (True,), "swing braked")]
    faults = ["brake-slip=0.002:wrist_3_joint@0.1"]
    run = both(ur5, phases, UR5_START, supervision=supervision, faults=faults)
    # The hardware loop over the simulated arm (the Python cycle) reads and commands the same.
    record = run_loop(SimulatedArm(make_plant(ur5), UR5_START, faults=faults), ur5, phases, supervision=supervision)
    rows = len(record.t)
    assert rows == len(run.t) - 1 and record.stopped == run.stopped
    np.testing.assert_allclose(record.q_measured, run.q_measured[:rows], rtol=0, atol=ROUND_OFF)
    np.testing.assert_allclose(record.tau, run.tau[:rows], rtol=ROUND_OFF, atol=ROUND_OFF)
    if supervision is None:
        assert run.stopped is None and np.ptp(run.q[:, 5]) > 1e-4, np.ptp(run.q[:, 5])  # it slipped
    else:
        assert run.stop_kind == "fault" and run.faults[0].kind == "braked joint moved", run.stopped


def test_a_fault_under_realistic_sensing_unsupervised_is_the_python_run(ur5):
    sensors = SensorModel(counts_per_rev=(800_000.0,) * 5 + (8192.0,), velocity="difference", velocity_cutoff_hz=40.0)
    phases = [Phase(0.6, move(ur5, UR5_START, [0.0, 0.05, 0.05, 0.0, 0.0]), (False,))]
    run = both(ur5, phases, UR5_START, sensors=sensors, faults=["bias=0.002:wrist_3_joint@0.2"], seed=2)
    assert run.stopped is None and np.any(np.abs(run.q_measured[-1] - run.q[-1]) > 1e-3)


def test_runs_the_tree_engine_cannot_serve_take_the_python_loop(ur5):
    phase = Phase(0.1, move(ur5, UR5_START, [0.0] * 5), (False,))
    refused = 0
    friction = pa.load_urdf(ur5.source, passive=["wrist_3_joint"], tip="tool0", coulomb={"wrist_3_joint": 0.01})
    on_friction = Phase(0.1, move(friction, UR5_START, [0.0] * 5), (False,))
    for options, phases in (({}, [on_friction]), ({"supervision": None, "actuator": ActuatorModel(dac_bits=12, dac_range=150.0)}, [phase]),
                            ({"supervision": None, "actuator": ActuatorModel(delay=0.5)}, [phase])):
        plant_arm = phases[0].controller.arm
        with pytest.raises(pa.ConfigurationError, match="no compiled form"):
            simulate(make_plant(plant_arm), phases, UR5_START, compiled=True, **options)
        assert simulate(make_plant(plant_arm), phases, UR5_START, **options).q.shape == (51, 6)
        refused += 1
    # Rotation rows on a scalar reference (a step of rotation-vector components) are not compiled.
    rotation = OperationalController(ur5, ("x", "y", "z", "rx", "ry"), pa.references.Step([0.0] * 5),
                                     triple_pole_gains(8.0))
    assert rotation.compiled_form() is None and refused == 3
