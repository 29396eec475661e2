"""Real arms as their makers ship them: the URDFs of example-robot-data (fetched by the test set-up).

Every stock file is loaded unchanged (transmissions, gazebo blocks, meshes and grippers as
shipped). On the UR5, the Franka Panda and the Kinova arm: the law against Pinocchio's forward
dynamics, the native engine against MuJoCo with the URDF's limits and friction, a PTP under
gravity, and a refusal with its physical reason.
"""

import math

import numpy as np
import pinocchio as pin
import pytest

import passivearm as pa
from passivearm.control import OperationalController, triple_pole_gains
from passivearm.experiments import run_plan
from passivearm.models.mujoco_model import mujoco_model
from passivearm.plan import Quintic, plan_ptp
from passivearm.sim import Phase, make_plant, simulate

#: Relative accuracy of the law's achieved accelerations against Pinocchio's forward dynamics.
LAW_RTOL = 1e-8
#: Native and MuJoCo engines on a 1 s coupled move without Coulomb friction [rad].
ENGINES_ATOL = 1e-6

#: Per arm: passive joint, tip, a start posture at rest, a PTP goal that plans under gravity,
#: and a passive joint whose PTP is refused under gravity.
CASES = {
    "ur5": dict(passive="wrist_2_joint", tip="tool0", start=[0.0, -1.2, 1.2, 0.0, 0.0, 0.0],
                goal=[0.3, -1.0, 1.0, 0.0, 0.8, 0.0], refused="elbow_joint"),
    "panda": dict(passive="panda_joint7", tip="panda_hand", start=[0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785],
                  goal=[0.3, -0.6, 0.0, -2.2, 0.3, 1.9, 1.2], refused="panda_joint4"),
    "kinova": dict(passive="j2s6s200_joint_6", tip="j2s6s200_end_effector", start=[0.0, 2.9, 1.3, 0.0, 2.0, 0.0],
                   goal=[0.1, 2.9, 1.3, 0.0, 2.0, 0.1], refused="j2s6s200_joint_5"),
}

#: The stock files that do not describe an arm, and why each is refused.
NOT_ARMS = {
    "ur_description/urdf/ur3.urdf": "defines no links",  # an empty xacro stub
    "hector_description/robots/quadrotor_base.urdf": "no movable joint",
    "iris_description/robots/iris_simple.urdf": "no movable joint",
    "romeo_description/urdf/romeo_laas_small.urdf": "not positive semi-definite",  # link 'body': -0.0213 kg m^2
}


def load(robots, name, passive=None, **kwargs):
    case = CASES[name]
    return pa.load_urdf(robots.urdf(name), passive=[passive or case["passive"]], tip=case["tip"], **kwargs)


def load_every_stock_arm(robots) -> tuple[dict, dict]:
    """Every URDF of example-robot-data as an arm (no passive joint), to its deepest link whose
    chain loads: ``({file: arm}, {file: why it was refused})``."""
    loaded, refused = {}, {}
    for path in robots.all_urdfs():
        key = str(path.relative_to(robots.robots_dir()))
        try:
            model = pin.buildModelFromXML(pa.models.urdf._Tree(path.read_text(), key).text)
        except pa.ModelError as exc:
            refused[key] = str(exc)
            continue
        # The tip: the deepest link whose chain loads (a chain to a finger tip may hold a mimic joint).
        tips = sorted((f.name for f in model.frames if f.type == pin.FrameType.BODY),
                      key=lambda name: -len(pa.models.urdf._chain(model, model.getFrameId(name, pin.FrameType.BODY))))
        error = None
        for tip in tips:
            try:
                arm = pa.load_urdf(path, passive=[], tip=tip.removesuffix(pa.models.urdf.LINK_SUFFIX),
                                   allow_underactuated=True)
            except pa.ModelError as exc:
                error = exc
                continue
            loaded[key] = arm
            break
        else:
            refused[key] = str(error)
    return loaded, refused


def test_every_stock_urdf_loads_or_is_refused_with_a_model_error(robots):
    loaded, refused = load_every_stock_arm(robots)
    for arm in loaded.values():
        assert arm.n >= 1 and arm.limits.lower.shape == (arm.n,)
    assert len(robots.all_urdfs()) == 69
    assert sorted(refused) == sorted(NOT_ARMS)
    for key, why in NOT_ARMS.items():
        assert why in refused[key]
    assert len(loaded) == 69 - len(NOT_ARMS)


def test_stock_files_load_as_shipped_with_their_limits_and_friction(robots):
    ur5 = load(robots, "ur5")
    assert ur5.joints == ("shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint", "wrist_1_joint",
                          "wrist_2_joint", "wrist_3_joint")  # the <transmission> joints are not read
    # ur5_robot.urdf: <limit effort="150.0" lower="-3.14159265359" upper="3.14159265359" velocity="3.15"/>
    assert ur5.limits.lower[2] == pytest.approx(-math.pi) and ur5.limits.effort[2] == 150.0
    assert ur5.limits.velocity[2] == 3.15 and ur5.limits.effort[5] == 28.0
    panda = load(robots, "panda")
    # The gripper fingers (one a mimic joint) are off the chain to the hand: locked, mass kept.
    assert panda.locked == {"panda_finger_joint1": 0.0, "panda_finger_joint2": 0.0}
    assert panda.n == 7 and panda.limits.upper[3] == -0.0698  # joint 4: [-3.0718, -0.0698]
    np.testing.assert_allclose(panda.friction, 0.003)  # <dynamics damping="0.003" friction="0.0">
    full = pin.buildModelFromXML(pa.models.urdf._Tree(robots.urdf("panda").read_text(), "panda").text)
    assert sum(full.inertias[j].mass for j in range(full.njoints)) == pytest.approx(
        sum(panda.pinocchio_model.inertias[j].mass for j in range(panda.pinocchio_model.njoints)))
    kinova = load(robots, "kinova")
    assert kinova.limits.lower[1] > 0.8  # the default start of zeros would be outside the limits
    with pytest.raises(pa.ConfigurationError, match="outside its position limits"):
        simulate(make_plant(kinova), [Phase(0.01, _hold(kinova, np.zeros(6)), (True,))], np.zeros(6))
    # Locking a joint of the chain takes it out of the arm; limits and Coulomb friction override.
    five = pa.load_urdf(robots.urdf("ur5"), passive=["wrist_2_joint"], tip="tool0", lock={"wrist_3_joint": 0.5},
                        limits={"elbow_joint": {"effort": 40.0}}, coulomb={"wrist_2_joint": 0.05})
    assert five.n == 5 and five.locked == {"wrist_3_joint": 0.5}
    assert five.limits.effort[2] == 40.0 and five.coulomb[4] == 0.05


def _hold(arm, q):
    from passivearm.control import BrakeLockedController

    return BrakeLockedController(arm, goal=q[list(arm.active)], duration=0.5, gains=triple_pole_gains(10.0))


#: r controlled coordinates per arm: the tip position and joints that leave it free. (On the
#: Panda, joints 1-3 form a spherical shoulder: with joints 4-6 held they cannot change the tip's
#: distance from the shoulder, and x, y, z with q4..q6 is a dynamic singular set everywhere.)
CONTROLLED = {
    "ur5": ("x", "y", "z", "q:wrist_1_joint", "q:wrist_3_joint"),
    "panda": ("x", "y", "z", "q:panda_joint1", "q:panda_joint2", "q:panda_joint3"),
    "kinova": ("x", "y", "z", "q:j2s6s200_joint_4", "q:j2s6s200_joint_5"),
}


@pytest.mark.parametrize("name", sorted(CASES))
def test_the_law_gives_the_requested_accelerations_under_pinocchio_forward_dynamics(robots, name, rng):
    arm = load(robots, name)
    names = CONTROLLED[name]
    lower = np.where(np.isfinite(arm.limits.lower), arm.limits.lower, -math.pi)
    upper = np.where(np.isfinite(arm.limits.upper), arm.limits.upper, math.pi)
    checked = 0
    for _ in range(60):
        q, qd, acc = rng.uniform(lower, upper), rng.normal(size=arm.n), rng.normal(size=arm.r)
        try:
            tau = pa.coupling_torque(arm, q, qd, acc, controlled=names)
        except pa.DynamicSingularityError:
            continue
        u = np.zeros(arm.n)
        u[list(arm.active)] = tau  # the passive joint gets exactly zero torque
        qdd = pin.aba(arm.pinocchio_model, arm.pinocchio_model.createData(), q, qd, u - arm.friction * qd)
        coords = pa.coordinates(arm, names)
        got = coords.jacobian(arm.tip_spatial_jacobian(q)) @ qdd + coords.jdot_qd(arm.tip_spatial_jdot_qd(q, qd))
        np.testing.assert_allclose(got, acc, rtol=LAW_RTOL, atol=LAW_RTOL * np.abs(acc).max())
        checked += 1
    assert checked >= 40


def _coupled_move(arm, start, engine):
    """1 s: the passive joint and the other actives follow a quintic to start + 0.1 rad, one drive joint free."""
    plan = plan_ptp(arm, start, np.asarray(start) + 0.1)
    move = plan.periods[-2]  # (ii): its coordinates and drive chosen by the planner
    psi = [arm.joint_index(name[2:]) for name in move.controlled]
    goal = np.asarray(start)[psi] + 0.1
    controller = OperationalController(arm, move.controlled, Quintic(np.asarray(start)[psi], goal, 1.0),
                                       triple_pole_gains(10.0), tol=1e-3)
    return simulate(make_plant(arm, engine=engine), [Phase(1.0, controller, (False,))], start)


@pytest.mark.parametrize("name", sorted(CASES))
def test_native_and_mujoco_agree_with_the_urdf_limits_and_friction(robots, name):
    arm = load(robots, name)
    model = mujoco_model(arm)  # from the Pinocchio model: no mesh of the package is on disk here
    bounded = np.isfinite(arm.limits.upper)  # MuJoCo keeps a range of 0 for an unlimited joint
    np.testing.assert_allclose(model.jnt_range[bounded, 1], arm.limits.upper[bounded])
    assert list(model.jnt_limited) == bounded.tolist()
    np.testing.assert_allclose(model.actuator_forcerange[list(arm.active), 1], arm.limits.effort[list(arm.active)])
    np.testing.assert_allclose(model.dof_damping, arm.friction)
    start = CASES[name]["start"]
    native, mj = _coupled_move(arm, start, "native"), _coupled_move(arm, start, "mujoco")
    assert native.stopped is None and mj.stopped is None
    np.testing.assert_allclose(mj.q, native.q, atol=ENGINES_ATOL)


def test_mujoco_soft_dry_friction_differs_from_the_native_coulomb_law_by_a_stated_amount(robots):
    # 0.05 N m of Coulomb friction on the UR5's passive wrist: MuJoCo's frictionloss (a soft
    # constraint) against the native tanh(qd / 1e-3 rad/s) law. README: "Your own arm".
    arm = load(robots, "ur5", coulomb={"wrist_2_joint": 0.05})
    start = CASES["ur5"]["start"]
    native, mj = _coupled_move(arm, start, "native"), _coupled_move(arm, start, "mujoco")
    difference = float(np.max(np.abs(mj.q - native.q)))
    assert 1e-7 < difference < 2e-3


@pytest.mark.parametrize("name", sorted(CASES))
def test_ptp_under_gravity_reaches_the_goal_with_the_brakes_on(robots, name):
    arm = load(robots, name)
    case = CASES[name]
    plan = plan_ptp(arm, case["start"], case["goal"])
    run = run_plan(plan)
    assert run.result.stopped is None and run.brakes_on
    assert run.passive_error < 1e-4 and run.active_error < 1e-5
    effort = arm.limits.effort[list(arm.active)]
    assert np.all(np.abs(run.result.tau) <= effort * (1 + 1e-9))
    # The plan keeps a margin below the velocity limits, so its own ideal run keeps it too.
    from passivearm.plan.ptp import VELOCITY_MARGIN

    assert np.all(np.abs(run.result.qd) <= arm.limits.velocity * (1 - VELOCITY_MARGIN) * (1 + 1e-9))


@pytest.mark.parametrize("name", sorted(CASES))
def test_a_passive_joint_that_gravity_pulls_too_hard_is_refused_with_the_numbers(robots, name):
    """The seed's three periods hold the released joint still through the coupling: against this
    much gravity they are refused, in numbers (the optimal planner, tests/test_optimal.py, swings it)."""
    case = CASES[name]
    arm = load(robots, name, passive=case["refused"])
    with pytest.raises(pa.ConfigurationError) as info:
        plan_ptp(arm, case["start"], case["goal"], planner="periods")
    message = str(info.value)
    assert f"the passive joints feel {case['refused']}" in message and "N m of gravity" in message
    assert "reaching its velocity limit" in message


def test_a_run_that_leaves_the_position_limits_stops_with_the_brakes_engaged(robots):
    arm = load(robots, "panda")
    start = np.array(CASES["panda"]["start"])
    goal = start.copy()
    goal[3] = 0.2  # joint 4's upper limit is -0.0698 rad
    controller = OperationalController(arm, [f"q:{arm.joints[j]}" for j in arm.active],
                                       Quintic(start[list(arm.active)], goal[list(arm.active)], 4.0),
                                       triple_pole_gains(10.0))
    result = simulate(make_plant(arm), [Phase(4.0, controller, (True,))], start)
    assert "panda_joint4 left its position limits" in result.stopped and result.stop_kind == "limit"
    assert result.brakes[-1].all() and not np.any(result.tau[-1])
    assert result.q[-2, 3] <= arm.limits.upper[3] < result.q[-1, 3]


def _ur5_args(robots, *extra):
    return ["--urdf", str(robots.urdf("ur5")), "--passive", "wrist_2_joint", "--tip", "tool0", *extra]


def test_cli_ptp_on_the_stock_ur5_with_and_without_a_torque_limit_it_does_not_have(robots, tmp_path, capsys):
    from passivearm.cli import main

    start = ["--start", "0", "-1.2", "1.2", "0", "0", "0", "--goal", "0.3", "-1.0", "1.0", "0", "0.8", "0"]
    assert main(["ptp", *_ur5_args(robots, *start), "--drive", "shoulder_pan_joint", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "driven by shoulder_pan_joint" in out and "brakes on at the end" in out
    assert {p.name for p in tmp_path.iterdir()} == {"trajectory.csv", "ptp.png", "run.png", "stick.png", ".passivearm-files"}
    # Holding the UR5's shoulder against gravity takes about 31 N m: a 20 N m motor is refused, in numbers.
    assert main(["ptp", *_ur5_args(robots, *start), "--torque-limit", "20", "--out", str(tmp_path / "weak")]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "beyond its limit 20 N m" in err
    assert main(["ptp", *_ur5_args(robots, *start), "--drive", "wrist_2_joint", "--out", str(tmp_path / "x")]) == 2
    assert "drive joint 'wrist_2_joint' is passive" in capsys.readouterr().err


def test_cli_move_and_map_on_stock_arms_keep_to_their_limits(robots, tmp_path, capsys):
    from passivearm.cli import main

    panda = ["--urdf", str(robots.urdf("panda")), "--passive", "panda_joint7", "--tip", "panda_hand"]
    controlled = ["--controlled", *(f"q:panda_joint{k}" for k in range(1, 7))]
    # The default start is printed (joint 4 at mid-range: zero is outside [-3.07, -0.07]); a goal
    # of joint 4 beyond its limit is refused before it runs.
    argv = ["move", *panda, *controlled, "--to", "0", "0", "0", "0.2", "0", "1.6", "--duration", "4",
            "--out", str(tmp_path)]
    assert main(argv) == 2
    captured = capsys.readouterr()
    assert "panda_joint4 = -1.5708" in captured.out
    assert "refused" in captured.err and "panda_joint4 left its position limits" in captured.err
    assert main(["singularity-map", *_ur5_args(robots, "--lock", "wrist_3_joint=0.5"), "--controlled", "x", "y", "z",
                 "q:wrist_1_joint", "--joints", "shoulder_lift_joint", "elbow_joint", "--resolution", "9",
                 "--out", str(tmp_path)]) == 0
    assert (tmp_path / "singularity_map.png").exists()
    for resolution in ("2", "402"):
        assert main(["singularity-map", *_ur5_args(robots), "--controlled", "x", "y", "z", "q:wrist_1_joint",
                     "q:wrist_3_joint", "--joints", "shoulder_lift_joint", "elbow_joint",
                     "--resolution", resolution, "--out", str(tmp_path)]) == 2
        assert "resolution must be a whole number from 3 to 401" in capsys.readouterr().err
    assert main(["singularity-map", "--resolution", "5000", "--out", str(tmp_path)]) == 2
    assert "from 3 to 2001" in capsys.readouterr().err


@pytest.mark.parametrize("name", ["ur5", "panda"])
def test_realistic_ptp_on_a_stock_arm_uses_its_own_motors(robots, name):
    """The realistic sensing on a URDF arm: its encoders, but its own motors. The seed's 20 N m
    limit clipped a UR5 shoulder that needs far more against gravity, so the arm fell and left
    its velocity limits; with the arm's efforts it reaches the goal, brakes on."""
    from passivearm.experiments import REALISTIC, make_arm_ptp_plan

    arm = load(robots, name)
    case = CASES[name]
    plan = make_arm_ptp_plan(arm, np.array(case["start"]), case["goal"], variant=REALISTIC)
    run = run_plan(plan, variant=REALISTIC)
    assert run.result.stopped is None and run.brakes_on
    applied = np.abs(run.result.tau_applied)
    effort = arm.limits.effort[list(arm.active)]
    assert applied.max() > 20.0  # N m: more than the seed's motor gives
    assert np.all(applied <= effort * (1 + 1e-9))
    assert run.passive_error < 5e-3  # rad: a few counts of the 8192-count encoder


def test_an_arm_file_reloads_the_same_arm_from_its_settings_and_limits_every_other_motor(robots, monkeypatch):
    """ArmFile: what a sweep's workers reload (absolute paths, plain data) is the arm the command
    loaded; ``effort`` limits every motor that ``limits`` does not name."""
    import json
    import os

    monkeypatch.chdir(robots.urdf("ur5").parent)  # a relative path, as a user types it
    arm_file = pa.ArmFile(robots.urdf("ur5").name, ["wrist_2_joint"], "tool0",
                          {"effort": 20.0, "limits": {"shoulder_lift_joint": {"effort": 90.0}}, "lock": {}})
    settings, arm = json.loads(json.dumps(arm_file.settings())), arm_file.load()
    monkeypatch.chdir("/")  # a worker elsewhere
    assert os.path.isabs(settings["urdf"]) and settings["effort"] == 20.0
    again = pa.ArmFile.from_settings({**settings, "guard": 1e-3}).load()
    efforts = dict(zip(arm.joints, arm.limits.effort))
    motors = [arm.joints[j] for j in arm.active]
    assert len(motors) == 5 and all(efforts[m] == (90.0 if m == "shoulder_lift_joint" else 20.0) for m in motors)
    q = np.array([0.3, -1.0, 1.2, 0.1, 0.4, -0.2])
    np.testing.assert_allclose(again.mass_matrix(q), arm.mass_matrix(q), rtol=0, atol=1e-12)
    np.testing.assert_array_equal(again.limits.effort, arm.limits.effort)
    with pytest.raises(pa.ConfigurationError, match="unknown arm options"):
        pa.ArmFile("ur5.urdf", ["wrist_2_joint"], "tool0", {"efort": 20.0})
