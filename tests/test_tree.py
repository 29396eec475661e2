"""The compiled tree dynamics (models/tree.py) against Pinocchio, on the stock arms of
example-robot-data and on arms with sliding joints, armature, friction and a payload.

Pinocchio is the reference: ``dynamics="pinocchio"`` answers every quantity by Pinocchio's own
algorithms (crba, nle, rnea, aba, frame kinematics); the compiled arm by its recursions in the base
frame. Two implementations of one model: round-off apart.
"""

import numpy as np
import pinocchio as pin
import pytest
from tolerances import ROUND_OFF, SOLVE

import passivearm as pa
from passivearm.models import tree

STOCK = {  # example-robot-data, with their own passive joint and tip (tests/test_real_arms.py)
    "ur5": ("wrist_2_joint", "tool0"),
    "panda": ("panda_joint7", "panda_hand"),
    "kinova": ("j2s6s200_joint_6", "j2s6s200_end_effector"),
}

SLIDERS = """<robot name="sliders"><link name="base"/>
  <link name="l1"><inertial><origin xyz="0.1 0.02 0.3" rpy="0.2 0.1 0"/><mass value="3"/>
    <inertia ixx="0.02" ixy="0.001" ixz="0" iyy="0.03" iyz="0.002" izz="0.025"/></inertial></link>
  <link name="l2"><inertial><origin xyz="0 0.1 0"/><mass value="1.5"/>
    <inertia ixx="0.01" ixy="0" ixz="0.001" iyy="0.012" iyz="0" izz="0.011"/></inertial></link>
  <link name="l3"><inertial><origin xyz="0.05 0 0.02"/><mass value="0.8"/>
    <inertia ixx="0.004" ixy="0" ixz="0" iyy="0.005" iyz="0" izz="0.003"/></inertial></link>
  <link name="l4"><inertial><origin xyz="0 0 0.05"/><mass value="0.4"/>
    <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial></link>
  <link name="tool"/>
  <joint name="lift" type="prismatic"><parent link="base"/><child link="l1"/><axis xyz="0 0 1"/>
    <limit lower="0" upper="1" effort="100" velocity="1"/></joint>
  <joint name="turn" type="revolute"><parent link="l1"/><child link="l2"/><origin xyz="0 0 0.3" rpy="0.3 0 0.5"/>
    <axis xyz="0.6 0 0.8"/><limit lower="-3" upper="3" effort="50" velocity="2"/></joint>
  <joint name="reach" type="prismatic"><parent link="l2"/><child link="l3"/><origin xyz="0 0.2 0"/>
    <axis xyz="0 1 0"/><limit lower="0" upper="0.5" effort="50" velocity="1"/></joint>
  <joint name="wrist" type="continuous"><parent link="l3"/><child link="l4"/><origin xyz="0.1 0 0" rpy="0 1.2 0"/>
    <axis xyz="1 0 0"/></joint>
  <joint name="flange" type="fixed"><parent link="l4"/><child link="tool"/><origin xyz="0.02 0.01 0.08"/></joint>
</robot>"""


def _arms(robots, tmp_path_factory):
    """(name, compiled arm, Pinocchio arm): the stock arms (friction and armature added on their
    first joints, a payload on one), and the sliders under a tilted gravity."""
    cases = []
    for name, (passive, tip) in STOCK.items():
        arm = pa.load_urdf(robots.urdf(name), passive=[passive], tip=tip)
        first, second = arm.joints[:2]
        arm = pa.load_urdf(robots.urdf(name), passive=[passive], tip=tip, friction={first: 0.4, second: 0.2},
                           armature={second: 0.3})
        if name == "panda":
            arm = arm.with_payload(0.7)
        cases.append((name, arm, arm.with_dynamics("pinocchio")))
    path = tmp_path_factory.mktemp("tree") / "sliders.urdf"
    path.write_text(SLIDERS)
    arm = pa.load_urdf(path, passive=["reach", "wrist"], tip="tool", gravity=(0.5, -1.0, -9.7),
                       friction={"turn": 0.1}, armature={"lift": 0.2})
    cases.append(("sliders", arm, arm.with_dynamics("pinocchio")))
    return cases


@pytest.fixture(scope="module")
def arms(robots, tmp_path_factory):
    return _arms(robots, tmp_path_factory)


def test_every_test_arm_is_compiled_and_its_reference_is_not(arms):
    assert [name for name, arm, reference in arms] == ["ur5", "panda", "kinova", "sliders"]
    for _, arm, reference in arms:
        assert arm.dynamics == "compiled" and arm.tree is not None
        assert reference.dynamics == "pinocchio" and reference.tree is None


def test_terms_tip_and_dynamics_agree_with_pinocchio(arms, rng):
    for name, arm, reference in arms:
        scale = max(1.0, float(np.abs(reference.mass_matrix(np.zeros(arm.n))).max()))
        for _ in range(20):
            q, qd = rng.uniform(-2.0, 2.0, arm.n), rng.normal(0.0, 1.5, arm.n)
            mine, theirs = arm.terms(q, qd), reference.terms(q, qd)
            for field, a, b in zip(mine._fields, mine, theirs):
                np.testing.assert_allclose(a, b, atol=ROUND_OFF * 10 * max(1.0, np.abs(b).max()), rtol=0,
                                           err_msg=f"{name}: {field}")
            position, rotation, jacobian = arm.tip_state(q)
            np.testing.assert_allclose(position, reference.tip_position(q), atol=ROUND_OFF)
            np.testing.assert_allclose(rotation, reference.tip_rotation(q), atol=ROUND_OFF)
            np.testing.assert_allclose(jacobian, reference.tip_spatial_jacobian(q), atol=ROUND_OFF)
            np.testing.assert_allclose(arm.tip_spatial_jdot_qd(q, qd), reference.tip_spatial_jdot_qd(q, qd),
                                       atol=ROUND_OFF * 100)
            np.testing.assert_allclose(arm.mass_matrix(q), reference.mass_matrix(q), atol=ROUND_OFF * scale)
            np.testing.assert_allclose(arm.bias(q, qd), reference.bias(q, qd), atol=ROUND_OFF * 100)


def test_inverse_dynamics_is_pinocchios_rnea_and_forward_dynamics_inverts_it(arms, rng):
    """Apply torques and look at the accelerations: the compiled forward dynamics gives back the
    accelerations whose torques Pinocchio's rnea computed, held joints included."""
    for name, arm, reference in arms:
        model = arm.pinocchio_model
        data = model.createData()
        P, I = arm.tree.arrays[:2]
        for _ in range(10):
            q, qd, qdd = rng.uniform(-2, 2, arm.n), rng.normal(size=arm.n), rng.normal(size=arm.n)
            tau = pin.rnea(model, data, q, qd, qdd) + arm.friction * qd  # armature included by Pinocchio
            np.testing.assert_allclose(tree.inverse_dynamics(*arm.tree.arrays, q, qd, qdd), tau,
                                       atol=ROUND_OFF * 100, err_msg=name)
            np.testing.assert_allclose(arm.forward_dynamics(q, qd, tau), qdd, atol=SOLVE, err_msg=name)
            np.testing.assert_allclose(arm.forward_dynamics(q, qd, tau), reference.forward_dynamics(q, qd, tau),
                                       atol=SOLVE, err_msg=name)
            held = (arm.passive[0],)
            still = qd.copy()
            still[list(held)] = 0.0
            np.testing.assert_allclose(arm.forward_dynamics(q, still, tau, held),
                                       reference.forward_dynamics(q, still, tau, held), atol=SOLVE, err_msg=name)
            assert arm.forward_dynamics(q, still, tau, held)[held[0]] == 0.0
        assert P.shape == (arm.n * tree.JOINT_SIZE + tree.TAIL_SIZE,) and I[0] == arm.n


def test_the_compiled_rk4_sample_is_the_python_rk4_on_the_same_dynamics(arms, rng):
    """``tree.advance`` (the plant's sample with every brake holding) against
    ``sim.integrate.rk4_step`` on the Pinocchio arm, Coulomb friction and a held joint included."""
    from passivearm.sim.integrate import rk4_step

    for name, arm, reference in arms:
        q, qd, u = rng.uniform(-1, 1, arm.n), rng.normal(size=arm.n), rng.normal(size=arm.n)
        coulomb = np.zeros(arm.n)
        coulomb[0] = 0.5
        held = (arm.passive[0],)
        qd[list(held)] = 0.0
        free = np.ones(arm.n, dtype=np.int64)
        free[list(held)] = 0
        active = np.arange(arm.n, dtype=np.int64)  # every joint takes its torque, none clamped
        got = tree.advance(*arm.tree.arrays, q, qd, u, active, np.full(arm.n, np.inf), coulomb, 1e-3, 0.001, 2, free)
        want_q, want_qd = q, qd
        for _ in range(2):
            want_q, want_qd = rk4_step(reference, want_q, want_qd, 0.001, held,
                                       lambda v, u=u, coulomb=coulomb: u - coulomb * np.tanh(v / 1e-3))
        np.testing.assert_allclose(got[0], want_q, atol=ROUND_OFF, err_msg=name)
        np.testing.assert_allclose(got[1], want_qd, atol=SOLVE, err_msg=name)
        assert got[1][held[0]] == 0.0


def test_every_stock_arm_is_compiled_and_agrees_with_pinocchio(robots, rng):
    """All 65 arms of example-robot-data (tests/test_real_arms.py), to their deepest link: the
    compiled terms and forward dynamics against Pinocchio's at random states."""
    from test_real_arms import load_every_stock_arm

    loaded, _ = load_every_stock_arm(robots)
    for key, arm in loaded.items():
        assert arm.dynamics == "compiled", key
        reference = arm.with_dynamics("pinocchio")
        for _ in range(3):
            q, qd, u = rng.uniform(-1.5, 1.5, arm.n), rng.normal(size=arm.n), rng.normal(size=arm.n)
            mine, theirs = arm.terms(q, qd), reference.terms(q, qd)
            for field, a, b in zip(mine._fields, mine, theirs):
                np.testing.assert_allclose(a, b, atol=ROUND_OFF * 100 * max(1.0, np.abs(b).max()), rtol=0,
                                           err_msg=f"{key}: {field}")
            want = reference.forward_dynamics(q, qd, u)
            np.testing.assert_allclose(arm.forward_dynamics(q, qd, u), want, atol=SOLVE * max(1.0, np.abs(want).max()),
                                       err_msg=key)


def test_a_branched_tree_with_unaligned_and_sliding_joints_agrees_with_pinocchio(rng):
    """load_urdf gives chains; the recursions are written for trees. A model with two branches off
    one joint, unaligned turning and sliding axes and random inertias, the tip on one branch."""
    model = pin.Model()
    model.gravity = pin.Motion(np.array([0.3, -0.2, -9.81, 0.0, 0.0, 0.0]))

    def add(parent, joint, name):
        placement = pin.SE3(pin.exp3(rng.normal(size=3)), rng.normal(0.0, 0.3, 3))
        index = model.addJoint(parent, joint, placement, name)
        model.appendBodyToJoint(index, pin.Inertia.Random(), pin.SE3.Identity())
        return index

    def axis():
        a = rng.normal(size=3)
        return a / np.linalg.norm(a)

    # Depth first, as Pinocchio's own crba needs (its subtrees are ranges of joints).
    trunk = add(0, pin.JointModelRZ(), "trunk")
    left = add(trunk, pin.JointModelRevoluteUnaligned(axis()), "left")
    tip_joint = add(left, pin.JointModelRX(), "left_wrist")
    right = add(trunk, pin.JointModelPrismaticUnaligned(axis()), "right")
    add(right, pin.JointModelPY(), "right_slide")
    model.addFrame(pin.Frame("tip", tip_joint, pin.SE3(np.eye(3), np.array([0.1, 0.0, 0.05])), pin.FrameType.OP_FRAME))
    model.armature = np.array([0.1, 0.0, 0.2, 0.0, 0.05])
    arm = pa.PinocchioArm(model, passive=[4], tip="tip", friction=[0.1, 0.2, 0.0, 0.3, 0.0])
    reference = arm.with_dynamics("pinocchio")
    assert arm.dynamics == "compiled" and list(model.parents) == [0, 0, 1, 2, 1, 4]
    for _ in range(10):
        q, qd, u = rng.uniform(-2, 2, 5), rng.normal(size=5), rng.normal(size=5)
        for a, b in zip(arm.terms(q, qd), reference.terms(q, qd)):
            np.testing.assert_allclose(a, b, atol=ROUND_OFF * 100)
        assert np.all(arm.mass_matrix(q)[np.ix_([1, 2], [3, 4])] == 0.0)  # the branches do not couple
        np.testing.assert_allclose(arm.forward_dynamics(q, qd, u), reference.forward_dynamics(q, qd, u), atol=SOLVE)
        still = qd.copy()
        still[[1, 3]] = 0.0
        np.testing.assert_allclose(arm.forward_dynamics(q, still, u, (1, 3)),
                                   reference.forward_dynamics(q, still, u, (1, 3)), atol=SOLVE)


def test_a_model_with_a_joint_the_kernels_do_not_know_falls_back_to_pinocchio():
    """A spherical joint (not something load_urdf gives, but a model a user may build): no tree."""
    model = pin.Model()
    joint = model.addJoint(0, pin.JointModelSpherical(), pin.SE3.Identity(), "ball")
    model.appendBodyToJoint(joint, pin.Inertia.Random(), pin.SE3.Identity())
    model.addFrame(pin.Frame("tip", joint, pin.SE3.Identity(), pin.FrameType.OP_FRAME))
    assert tree.tree_arrays(model, model.getFrameId("tip"), np.zeros(model.nv)) is None


def test_dynamics_must_be_named(tmp_path):
    from passivearm.models.chain import EXAMPLE_ARMS

    path = tmp_path / "planar3.urdf"
    path.write_text(EXAMPLE_ARMS["planar3.urdf"])
    with pytest.raises(pa.ModelError, match="dynamics must be 'compiled' or 'pinocchio'"):
        pa.load_urdf(path, passive=["elbow"], tip="tool", dynamics="fast")


def test_a_closed_loop_on_the_stock_ur5_is_the_same_run_on_either_dynamics(robots):
    """The operational controller moves the tip 5 cm in y with wrist 3 free, then holds with its
    brake on while the motors keep the tip: the run on the compiled dynamics (plant, law, readout)
    and the run with every quantity a Pinocchio call are the same run."""
    from passivearm.control import OperationalController, triple_pole_gains
    from passivearm.coordinates import coordinates
    from passivearm.plan import Quintic
    from passivearm.sim import Phase, make_plant, simulate

    arm = pa.load_urdf(robots.urdf("ur5"), passive=["wrist_3_joint"], tip="tool0", coulomb={"shoulder_pan_joint": 0.5})
    start = np.array([0.0, -1.2, 1.2, -np.pi / 2, -np.pi / 2, 0.0])
    task = ("x", "y", "z", "q:wrist_1_joint", "q:wrist_2_joint")
    values = coordinates(arm, task).value(arm, start)
    runs = []
    for model in (arm, arm.with_dynamics("pinocchio")):
        move = Quintic(values.tolist(), (values + [0, 0.05, 0, 0, 0]).tolist(), 0.4)
        phases = [Phase(0.4, OperationalController(model, task, move, triple_pole_gains(8.0), tol=1e-3), (False,)),
                  Phase(0.2, OperationalController(model, task, move, triple_pole_gains(8.0), tol=1e-3), (True,))]
        runs.append(simulate(make_plant(model), phases, start, supervision=None))
    compiled, reference = runs
    assert compiled.stopped is None and reference.stopped is None
    np.testing.assert_allclose(compiled.q, reference.q, atol=1e-9)
    np.testing.assert_allclose(compiled.tau, reference.tau, atol=1e-6)
    assert abs(compiled.coordinates["y"][-1] - (values[1] + 0.05)) < 1e-3  # it got there
    np.testing.assert_allclose(compiled.coordinates["y"], reference.coordinates["y"], atol=1e-9)
    assert np.all(compiled.qd[compiled.t > 0.41][:, 5] == 0.0)  # wrist 3 held still by its brake
