"""MJCF arms as their packages ship them (robosuite's robot models with meshes, Gymnasium's reacher
and pusher with inertias from geoms): the arm's dynamics are MuJoCo's own, compiled from the
file -- mass matrix, bias and tip pose against mj_fullM, qfrc_bias and the body's pose -- and its
limits, damping and armature are the file's."""

import mujoco
import numpy as np
import pytest
from tolerances import ROUND_OFF

import passivearm as pa

#: Relative agreement of the arm's M and bias with MuJoCo's (different recursions, one model).
AGREE = 1e-11


@pytest.fixture(scope="session")
def mjcf_robots(robot_files):
    for wheel in ("robosuite", "gymnasium"):
        robot_files.models_dir(wheel)
    return robot_files


def _mujoco_state(mj, data, arm, q, qd):
    ids = [mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_JOINT, name) for name in arm.joints]
    dofs = [int(mj.jnt_dofadr[j]) for j in ids]
    data.qpos[:] = mj.qpos0
    data.qvel[:] = 0.0
    data.qpos[[int(mj.jnt_qposadr[j]) for j in ids]] = q
    data.qvel[dofs] = qd
    mujoco.mj_forward(mj, data)
    return dofs


@pytest.mark.parametrize("name", ["panda", "ur5e", "iiwa", "kinova3", "jaco", "xarm7", "reacher", "pusher"])
def test_an_mjcf_arm_has_mujocos_own_dynamics(mjcf_robots, name, rng):
    _, _, tip, passive = mjcf_robots.ARMS[name]
    path = mjcf_robots.path(name)
    arm = pa.load_arm(path, passive=[passive], tip=tip, allow_underactuated=True)
    mj = mujoco.MjModel.from_xml_path(str(path))
    data = mujoco.MjData(mj)
    body = mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_BODY, tip)
    for _ in range(6):
        q = np.clip(rng.uniform(-1.2, 1.2, arm.n), arm.limits.lower, arm.limits.upper)
        qd = rng.normal(size=arm.n)
        dofs = _mujoco_state(mj, data, arm, q, qd)
        M = np.zeros((mj.nv, mj.nv))
        mujoco.mj_fullM(mj, data, M)
        M = M[np.ix_(dofs, dofs)]
        damping = np.asarray(mj.dof_damping)[dofs]
        bias = data.qfrc_bias[dofs] + damping * qd  # MuJoCo's bias leaves out joint damping; eq. (1)'s b has it
        np.testing.assert_allclose(arm.mass_matrix(q), M, rtol=0, atol=AGREE * np.abs(M).max())
        np.testing.assert_allclose(arm.bias(q, qd), bias, rtol=0, atol=AGREE * max(1.0, np.abs(bias).max()))
        np.testing.assert_allclose(arm.tip_position(q), data.xpos[body], atol=ROUND_OFF)
        np.testing.assert_allclose(arm.tip_rotation(q), data.xmat[body].reshape(3, 3), atol=ROUND_OFF)


def test_an_mjcf_arms_limits_damping_and_armature_are_the_files(mjcf_robots):
    arm = pa.load_arm(mjcf_robots.path("reacher"), passive=["joint1"], tip="fingertip", allow_underactuated=True)
    assert arm.joints == ("joint0", "joint1")  # the target's slide joints are not the arm's
    assert arm.limits.lower.tolist() == [-np.inf, -3.0] and arm.limits.upper.tolist() == [np.inf, 3.0]
    assert arm.limits.effort.tolist() == [200.0, 200.0]  # a motor: ctrlrange 1 times gear 200
    assert arm.friction.tolist() == [1.0, 1.0]  # <default><joint damping="1"/>
    mj = mujoco.MjModel.from_xml_path(str(mjcf_robots.path("reacher")))
    np.testing.assert_allclose(arm.gravity, mj.opt.gravity)
    q = np.array([0.3, -0.4])
    unit = pa.load_arm(mjcf_robots.path("reacher"), passive=["joint1"], tip="fingertip", allow_underactuated=True,
                       armature={"joint0": 0.0, "joint1": 0.0})
    np.testing.assert_allclose(arm.mass_matrix(q) - unit.mass_matrix(q), np.eye(2) * 1.0, atol=ROUND_OFF)  # armature="1"


def test_the_law_on_an_mjcf_arm_gives_the_requested_accelerations_in_mujoco(mjcf_robots, rng):
    """The coupling law's torques, applied in MuJoCo to the user's own MJCF model: the controlled
    tip coordinates accelerate as asked and the passive joint feels no torque."""
    path = mjcf_robots.path("panda")
    arm = pa.load_arm(path, passive=["joint6"], tip="right_hand")
    mj = mujoco.MjModel.from_xml_path(str(path))
    data = mujoco.MjData(mj)
    names = ("x", "y", "z", "rx", "ry", "q:joint7")  # (with rz instead, joint6 passive is singular everywhere)
    q = np.clip(rng.uniform(-0.8, 0.8, arm.n), arm.limits.lower, arm.limits.upper)
    q[3] = -1.5  # the elbow bent: clear of the stretched-out singular posture
    qd, acc = rng.normal(size=arm.n) * 0.3, rng.normal(size=6)
    assert abs(pa.dynamic_singularity(arm, q, names)) > 1e-3
    tau = pa.coupling_torque(arm, q, qd, acc, controlled=names)
    u = np.zeros(arm.n)
    u[list(arm.active)] = tau
    dofs = _mujoco_state(mj, data, arm, q, qd)
    data.qfrc_applied[:] = 0.0
    data.qfrc_applied[dofs] = u
    mj.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT | mujoco.mjtDisableBit.mjDSBL_ACTUATION
    mujoco.mj_forward(mj, data)
    qdd = data.qacc[dofs]
    coords = pa.coordinates(arm, names)
    reached = coords.jacobian(arm.tip_spatial_jacobian(q)) @ qdd + coords.jdot_qd(arm.tip_spatial_jdot_qd(q, qd))
    np.testing.assert_allclose(reached, acc, atol=1e-7 * max(1.0, np.abs(acc).max()))


def _coupled_move(arm, engine, start):
    """1 s of the active joints on a quintic by 0.1 rad, the passive joint free (moved by the coupling)."""
    from passivearm.control import OperationalController, triple_pole_gains
    from passivearm.plan import Quintic
    from passivearm.sim import Phase, make_plant, simulate

    active = list(arm.active)
    controlled = tuple(f"q:{arm.joints[j]}" for j in active)
    reference = Quintic(np.asarray(start)[active], np.asarray(start)[active] + 0.1, 1.0)
    controller = OperationalController(arm, controlled, reference, triple_pole_gains(10.0), tol=1e-3)
    plant = make_plant(arm, engine=engine)
    return simulate(plant, [Phase(1.0, controller, (False,))], start), plant


@pytest.mark.parametrize("name, agree", [("panda", 1e-10), ("reacher", 1e-10), ("ur5e", 2e-3)])
def test_the_mujoco_engine_runs_the_users_own_mjcf_and_agrees_with_the_native_one(mjcf_robots, name, agree):
    """The MuJoCo plant of an MJCF arm is the file itself as MuJoCo compiles it (its meshes, its
    ref angles, fingers and targets held), not a model rebuilt from the arm: over a 1 s coupled
    move the two engines agree to round-off (Panda, reacher: 2.2e-13 and 8.3e-16 rad measured).
    robosuite's UR5e carries frictionloss 0.01 N m on light wrists: exact stick-slip on the native
    engine, MuJoCo's soft constraint there (5.0e-4 rad measured)."""
    _, _, tip, passive = mjcf_robots.ARMS[name]
    arm = pa.load_arm(mjcf_robots.path(name), passive=[passive], tip=tip, allow_underactuated=True)
    start = np.clip(arm.limits.home() + 0.3, arm.limits.lower + 0.05, arm.limits.upper - 0.05)
    native, _ = _coupled_move(arm, "native", start)
    mujoco_run, plant = _coupled_move(arm, "mujoco", start)
    assert plant.model_source == "file" and plant.model.ngeom > 0  # the file's own geoms are in it
    assert native.stop_kind is None and mujoco_run.stop_kind is None, (native.stopped, mujoco_run.stopped)
    assert np.ptp(native.q[:, arm.passive[0]]) > 1e-5  # the passive joint moved: the comparison is of a motion
    assert np.max(np.abs(native.q - mujoco_run.q)) < agree


def test_an_mjcf_whose_meshes_are_missing_or_an_arm_not_the_files_runs_on_the_mesh_free_model(mjcf_robots, tmp_path):
    """The file copied without its meshes: MuJoCo cannot compile it, and the plant says so and runs
    the model built from the arm. An arm with a payload is not the file's: the same, silently."""
    from passivearm.sim import make_plant

    source = mjcf_robots.path("panda")
    copy = tmp_path / "robot.xml"
    copy.write_text(source.read_text())
    arm = pa.load_arm(source, passive=["joint6"], tip="right_hand")
    moved = arm.with_model(arm.pinocchio_model)
    moved.source = str(copy)
    with pytest.warns(UserWarning, match="cannot compile the file here .*mesh-free model"):
        assert make_plant(moved, engine="mujoco").model_source == "arm"
    assert make_plant(arm.with_payload(0.5), engine="mujoco").model_source == "arm"
    assert make_plant(arm, engine="mujoco").model_source == "file"


#: Three hinges in the x-z plane (the elbow with ref="0.2"), a finger hinged on the last link.
FINGERED = """<mujoco model="fingered"><worldbody>
<body name="l1"><joint name="shoulder" axis="0 1 0" damping="0.05"/><geom type="capsule" fromto="0 0 0 0.4 0 0" size="0.03"/>
<body name="l2" pos="0.4 0 0"><joint name="elbow" axis="0 1 0" ref="0.2"/><geom type="capsule" fromto="0 0 0 0.3 0 0" size="0.03"/>
<body name="l3" pos="0.3 0 0"><joint name="wrist" axis="0 1 0"/><geom type="capsule" fromto="0 0 0 0.2 0 0" size="0.02"/>
<site name="tool" pos="0.2 0 0"/>
<body name="finger" pos="0.2 0 0"><joint name="finger" axis="0 0 1"/><geom type="box" pos="0.05 0 0" size="0.05 0.01 0.01"/>
</body></body></body></body></worldbody></mujoco>"""


def _chain_terms(path, arm, q, qd, held: dict):
    """MuJoCo's M and bias of the arm's joints with the other hinges at ``held`` and at rest:
    the arm with those joints locked there."""
    mj = mujoco.MjModel.from_xml_path(str(path))
    data = mujoco.MjData(mj)
    data.qpos[:] = mj.qpos0
    for name, value in held.items():
        data.qpos[mj.joint(name).qposadr[0]] = value
    dofs = _mujoco_state_keep(mj, data, arm, q, qd)
    M = np.zeros((mj.nv, mj.nv))
    mujoco.mj_fullM(mj, data, M)
    return M[np.ix_(dofs, dofs)], data.qfrc_bias[dofs] + np.asarray(mj.dof_damping)[dofs] * qd


def _mujoco_state_keep(mj, data, arm, q, qd):
    ids = [mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_JOINT, name) for name in arm.joints]
    dofs = [int(mj.jnt_dofadr[j]) for j in ids]
    data.qvel[:] = 0.0
    data.qpos[[int(mj.jnt_qposadr[j]) for j in ids]] = q
    data.qvel[dofs] = qd
    mujoco.mj_forward(mj, data)
    return dofs


@pytest.mark.parametrize("lock, joints", [({}, ("shoulder", "elbow", "wrist")),
                                          ({"finger": 0.5}, ("shoulder", "elbow", "wrist")),
                                          ({"finger": 0.5, "elbow": 0.7}, ("shoulder", "wrist"))])
def test_an_mjcf_lock_holds_a_joint_where_it_says(tmp_path, rng, lock, joints):
    """``lock=`` on an MJCF arm, as on a URDF one: the finger (off the chain) held at 0.5 rad
    instead of its reference, the elbow (on the chain, ref 0.2) taken out at 0.7 rad. The arm is
    MuJoCo's model with those joints at those positions, to round-off."""
    path = tmp_path / "fingered.xml"
    path.write_text(FINGERED)
    arm = pa.load_arm(path, passive=[joints[-1]], tip="tool", lock=lock, allow_underactuated=True)
    assert arm.joints == joints and arm.locked["finger"] == lock.get("finger", 0.0)
    for _ in range(4):
        q, qd = rng.uniform(-1, 1, arm.n), rng.normal(size=arm.n)
        M, b = _chain_terms(path, arm, q, qd, {"finger": 0.0, **lock})
        np.testing.assert_allclose(arm.mass_matrix(q), M, rtol=AGREE, atol=AGREE * np.abs(M).max())
        np.testing.assert_allclose(arm.bias(q, qd), b, rtol=AGREE, atol=1e-12)


def test_the_users_mjcf_holds_its_locks_and_brakes_where_the_native_engine_does(tmp_path):
    """The file's own model on the MuJoCo engine, the finger locked at 0.5 rad and the elbow's ref
    at 0.2: the passive wrist swings free for 0.5 s, then its brake holds it for 0.5 s while the
    shoulder and elbow move on; both engines agree and the braked wrist stays put."""
    from passivearm.control import OperationalController, triple_pole_gains
    from passivearm.plan import Quintic
    from passivearm.sim import Phase, make_plant, simulate

    path = tmp_path / "fingered.xml"
    path.write_text(FINGERED)
    arm = pa.load_arm(path, passive=["wrist"], tip="tool", lock={"finger": 0.5}, allow_underactuated=True)
    start = np.array([0.3, 0.6, -0.4])
    runs = {}
    for engine in ("native", "mujoco"):
        free = OperationalController(arm, ("q:shoulder", "q:elbow"), Quintic([0.3, 0.6], [0.5, 0.9], 0.5),
                                     triple_pole_gains(10.0), tol=1e-3)
        held = OperationalController(arm, ("q:shoulder", "q:elbow"), Quintic([0.5, 0.9], [0.6, 1.1], 0.5),
                                     triple_pole_gains(10.0), tol=1e-3)
        plant = make_plant(arm, engine=engine)
        # (unsupervised: the brake engages on a moving wrist, a plastic impact that MuJoCo's soft
        # constraint resolves a little differently from the momentum formula, 5e-4 rad in the elbow,
        # which the supervisor's model check would call a mismatch)
        runs[engine] = simulate(plant, [Phase(0.5, free, (False,)), Phase(0.5, held, (True,))], start,
                                supervision=None)
        assert runs[engine].stop_kind is None, (engine, runs[engine].stopped)
    assert plant.model_source == "file"
    native, mj = runs["native"], runs["mujoco"]
    braked = native.t > 0.52
    assert np.ptp(native.q[~braked, 2]) > 1e-3 and np.ptp(native.q[braked, 2]) < 1e-12
    assert np.ptp(mj.q[braked, 2]) < 1e-5  # MuJoCo's brake is a stiff, not rigid, constraint
    swing = native.t <= 0.5
    assert np.max(np.abs(native.q[swing] - mj.q[swing])) < 1e-8  # the free swing: the integrators' round-off
    assert np.max(np.abs(native.q - mj.q)) < 2e-3  # after the impact


@pytest.mark.slow
def test_an_optimal_swing_of_the_ur5e_with_its_files_dry_friction_is_not_refused_as_a_model_mismatch(mjcf_robots):
    """robosuite's UR5e carries frictionloss 0.01 N m on every joint, wrists of about 1e-4 kg m^2.
    The elbow's minimum-time swing drives wrist 3 bang-bang; its pre-simulation was stopped at
    0.072 s by the supervisor ("wrist_3_joint reads 0.0017 rad where the model predicts -0.038"),
    a prediction that carried the friction through whole samples. With the plant's own stick-slip
    step the plan is made and runs with its brakes on at the end. The optimal motion does not model
    dry friction: the elbow ends 1.04 mrad from its goal (the default engage_tol, 1 mrad, refuses
    that plan in numbers)."""
    from passivearm.experiments import run_plan
    from passivearm.plan.optimal import plan_optimal_ptp

    arm = pa.load_arm(mjcf_robots.path("ur5e"), passive=["elbow_joint"], tip="right_hand")
    plan = plan_optimal_ptp(arm, [0.0, -1.2, 1.2, 0.0, 0.0, 0.0], [0.3, -1.0, 1.0, 0.0, 0.8, 0.0], engage_tol=2e-3)
    run = run_plan(plan)
    assert run.result.stopped is None and run.brakes_on
    assert run.passive_error < 2e-3


UNNAMED_BODY = """<mujoco model="unnamed">
  <worldbody>
    <body name="base" pos="0 0 0.1">
      <joint name="j0" type="hinge" axis="0 0 1"/>
      <geom type="capsule" fromto="0 0 0 0.3 0 0" size="0.03" mass="1.2"/>
      <body pos="0.3 0 0">
        <joint name="j1" type="hinge" axis="0 1 0"/>
        <geom type="capsule" fromto="0 0 0 0.25 0 0" size="0.025" mass="0.8"/>
        <body name="hand" pos="0.25 0 0">
          <joint name="j2" type="hinge" axis="0 1 0"/>
          <geom type="sphere" size="0.03" mass="0.3"/>
        </body>
      </body>
    </body>
  </worldbody>
</mujoco>
"""


def test_a_chain_through_an_unnamed_body_loads_with_mujocos_own_dynamics(tmp_path, rng):
    """MuJoCo allows a body without a name; on the chain to the tip it is the arm's (it was a
    Boost.Python traceback in load_arm): M, bias and the tip equal MuJoCo's of the same file."""
    path = tmp_path / "unnamed.xml"
    path.write_text(UNNAMED_BODY)
    arm = pa.load_arm(path, passive=["j1"], tip="hand")
    assert arm.joints == ("j0", "j1", "j2")
    mj = mujoco.MjModel.from_xml_path(str(path))
    data = mujoco.MjData(mj)
    hand = mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_BODY, "hand")
    for _ in range(4):
        q, qd = rng.uniform(-1.2, 1.2, 3), rng.normal(size=3)
        dofs = _mujoco_state(mj, data, arm, q, qd)
        M = np.zeros((mj.nv, mj.nv))
        mujoco.mj_fullM(mj, data, M)
        np.testing.assert_allclose(arm.mass_matrix(q), M[np.ix_(dofs, dofs)], rtol=0, atol=AGREE * np.abs(M).max())
        np.testing.assert_allclose(arm.bias(q, qd), data.qfrc_bias[dofs], rtol=0,
                                   atol=AGREE * max(1.0, np.abs(data.qfrc_bias).max()))
        np.testing.assert_allclose(arm.tip_position(q), data.xpos[hand], atol=ROUND_OFF)
