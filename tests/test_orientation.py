"""Tip orientation as operational coordinates: rx, ry, rz (issue: orientation), checked by physics."""

import math

import mujoco
import numpy as np
import pinocchio as pin
import pytest
from tolerances import EXACT, FINITE_DIFFERENCE, ROUND_OFF, ROUND_TRIP, SETTLED, SOLVE

import passivearm as pa
from passivearm.control import OperationalController, triple_pole_gains
from passivearm.experiments import move_scenario
from passivearm.models.mujoco_model import mujoco_model
from passivearm.models.rotations import (
    exp3,
    log3,
    relative_angle,
    rotation_from_quaternion,
    rotation_from_rpy,
    rotation_matrix,
)
from passivearm.plan import Quintic, RotationQuintic, Step, TaskReference
from passivearm.sim import Phase, SimulationResult, make_plant, simulate

#: Relative accuracy of achieved against requested accelerations.
ACC_RTOL = 1e-8
#: The tool-axis task: largest tilt of the tool axis after settling [rad] (issue: 1 mrad).
TOOL_AXIS_TOL = 1e-3

UR5_TOOL_DOWN = np.array([0.0, -1.2, 1.2, -np.pi / 2, -np.pi / 2, 0.0])  # tool0's z axis = (0, 0, -1)
TOOL_TASK = ("x", "y", "z", "rx", "ry")


@pytest.fixture(scope="module")
def ur5(robots):
    """The stock UR5, wrist_3 passive, motors unlimited (the law's tests ask for any acceleration)."""
    arm = pa.load_urdf(robots.urdf("ur5"), passive=["wrist_3_joint"], tip="tool0")
    return pa.load_urdf(robots.urdf("ur5"), passive=["wrist_3_joint"], tip="tool0",
                        limits={j: {"effort": math.inf} for j in arm.joints})


def spatial_acceleration(arm, q, qd, qdd):
    """[linear; angular] acceleration of the tip (base frame) from the joint accelerations."""
    return arm.tip_spatial_jacobian(q) @ qdd + arm.tip_spatial_jdot_qd(q, qd)


def test_requested_angular_accelerations_under_pinocchio_forward_dynamics_and_mujoco(ur5, rng):
    model = mujoco_model(ur5)
    data = mujoco.MjData(model)
    site = model.site("tip").id
    checked = 0
    for _ in range(50):
        q = UR5_TOOL_DOWN + rng.normal(0.0, 0.4, 6)
        qd, acc = rng.normal(size=6), rng.normal(size=5)
        try:
            tau = pa.coupling_torque(ur5, q, qd, acc, controlled=TOOL_TASK)
        except pa.DynamicSingularityError:
            continue
        u = np.zeros(6)
        u[list(ur5.active)] = tau
        qdd = pin.aba(ur5.pinocchio_model, ur5.pinocchio_model.createData(), q, qd, u)
        got = spatial_acceleration(ur5, q, qd, qdd)
        np.testing.assert_allclose(got[[0, 1, 2, 3, 4]], acc, rtol=ACC_RTOL, atol=ACC_RTOL)
        # MuJoCo's own site acceleration (its cacc carries gravity as a base acceleration of +g).
        data.qpos[:], data.qvel[:], data.ctrl[:] = q, qd, u
        mujoco.mj_forward(model, data)
        mujoco.mj_rnePostConstraint(model, data)
        res = np.zeros(6)
        mujoco.mj_objectAcceleration(model, data, mujoco.mjtObj.mjOBJ_SITE, site, res, 0)
        np.testing.assert_allclose(res[:2], acc[3:], rtol=ROUND_TRIP, atol=ROUND_TRIP)  # angular x, y
        np.testing.assert_allclose(res[3:] - [0.0, 0.0, 9.81], acc[:3], rtol=ROUND_TRIP, atol=ROUND_TRIP)
        checked += 1
    assert checked >= 40


def test_rz_of_the_seed_arm_is_its_absolute_angle_and_matches_the_closed_form(seed_arm, rng):
    # rz = phi + psi (eq. 18's second link angle), omega_z = dphi + dpsi, no Jdot term.
    assert pa.coordinates(seed_arm, ("rz",)).value(seed_arm, [2.0, 2.0])[0] == 4.0  # not wrapped
    checked = 0
    for _ in range(20):
        q, qd, a = rng.uniform(-3, 3, 2), rng.normal(size=2), float(rng.normal())
        psi = q[1]
        if abs(math.cos(psi)) < 0.05:
            continue
        M = seed_arm.mass_matrix(q)
        b = seed_arm.bias(q, qd)
        # Passive row M21 qdd1 + M22 qdd2 + b2 = 0 with qdd1 + qdd2 = a (eq. 4b with rz controlled).
        qdd1 = -(b[1] + M[1, 1] * a) / (M[1, 0] - M[1, 1])
        qdd2 = a - qdd1
        expected = M[0, 0] * qdd1 + M[0, 1] * qdd2 + b[0]
        got = pa.coupling_torque(seed_arm, q, qd, [a], controlled=("rz",))[0]
        assert got == pytest.approx(expected, rel=SOLVE, abs=SOLVE)
        checked += 1
    assert checked >= 15
    # The same on the seed arm's URDF, through Pinocchio's angular rows.
    urdf_arm = pa.load_urdf(_seed_urdf(), passive=["psi"], tip="tool",
                            friction={"phi": 2.2}, armature={"phi": 0.24}, gravity=(0, 0, -9.81))
    q, qd = np.array([0.4, 1.1]), np.array([0.3, -0.7])
    np.testing.assert_allclose(pa.coupling_torque(urdf_arm, q, qd, [0.8], controlled=("rz",)),
                               pa.coupling_torque(seed_arm, q, qd, [0.8], controlled=("rz",)), rtol=SOLVE)


def _seed_urdf():
    import pathlib

    return pathlib.Path(__file__).resolve().parents[1] / "examples" / "two_link.urdf"


def test_singular_points_of_sets_with_rotations_are_detected(seed_arm, ur5):
    # Seed arm, rz controlled: det[M_P; J_rz] = M21 - M22 = k cos(psi): singular exactly at psi = pi/2.
    assert abs(pa.dynamic_singularity(seed_arm, [0.3, math.pi / 2], controlled=("rz",))) < 1e-15
    assert pa.dynamic_singularity(seed_arm, [0.3, 1.5], ("rz",)) * pa.dynamic_singularity(seed_arm, [0.3, 1.65], ("rz",)) < 0
    with pytest.raises(pa.DynamicSingularityError):
        pa.coupling_torque(seed_arm, [0.3, math.pi / 2], [0.0, 0.0], [1.0], controlled=("rz",))
    # UR5 with the mixed set x, y, z, rx, ry: a sign change of the measure along wrist_2, found and
    # bisected to a point the law refuses.
    q = UR5_TOOL_DOWN.copy()
    angles = np.linspace(-math.pi, math.pi, 121)
    measures = []
    for angle in angles:
        q[4] = angle
        measures.append(pa.dynamic_singularity(ur5, q, controlled=TOOL_TASK))
    flips = np.flatnonzero(np.sign(measures[:-1]) != np.sign(measures[1:]))
    assert flips.size >= 1
    lo, hi = angles[flips[0]], angles[flips[0] + 1]
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        q[4] = mid
        if np.sign(pa.dynamic_singularity(ur5, q, controlled=TOOL_TASK)) == np.sign(measures[flips[0]]):
            lo = mid
        else:
            hi = mid
    q[4] = 0.5 * (lo + hi)
    assert abs(pa.dynamic_singularity(ur5, q, controlled=TOOL_TASK)) < 1e-9
    with pytest.raises(pa.DynamicSingularityError):
        pa.coupling_torque(ur5, q, np.zeros(6), np.zeros(5), controlled=TOOL_TASK)


#: A spherical wrist (yaw, pitch, roll about one point) carrying a tool link: the feedback on
#: SO(3) itself, on an arm whose law stays regular along the whole 150-degree rotation (the
#: passive-joint case is the UR5 tool-axis test below).
WRIST = """<?xml version="1.0"?>
<robot name="wrist">
  <link name="base"/>
  <link name="l1"><inertial><mass value="1.0"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
  <link name="l2"><inertial><mass value="0.8"/><inertia ixx="0.008" ixy="0" ixz="0" iyy="0.008" iyz="0" izz="0.008"/></inertial></link>
  <link name="l3"><inertial><origin xyz="0.05 0 0"/><mass value="0.6"/><inertia ixx="0.004" ixy="0" ixz="0" iyy="0.006" iyz="0" izz="0.006"/></inertial></link>
  <link name="tool"/>
  <link name="pendulum"><inertial><origin xyz="0.1 0 0"/><mass value="0.3"/><inertia ixx="0.0002" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.001"/></inertial></link>
  <joint name="yaw" type="continuous"><parent link="base"/><child link="l1"/><axis xyz="0 0 1"/></joint>
  <joint name="pitch" type="continuous"><parent link="l1"/><child link="l2"/><axis xyz="0 1 0"/></joint>
  <joint name="roll" type="continuous"><parent link="l2"/><child link="l3"/><axis xyz="1 0 0"/></joint>
  <joint name="tool_link" type="fixed"><parent link="l3"/><child link="pendulum"/><origin xyz="0.1 0 0"/></joint>
  <joint name="tool_joint" type="fixed"><parent link="pendulum"/><child link="tool"/><origin xyz="0.2 0 0"/></joint>
</robot>
"""


def test_rotation_feedback_converges_from_150_degrees_without_flipping(tmp_path):
    path = tmp_path / "wrist.urdf"
    path.write_text(WRIST)
    arm = pa.load_urdf(path, passive=[], tip="tool", gravity=(0, 0, 0))
    q0 = np.array([0.2, 0.3, -0.4])
    R0 = arm.tip_rotation(q0)
    axis = np.array([1.0, 2.0, 0.5]) / np.linalg.norm([1.0, 2.0, 0.5])
    R_ref = exp3(math.radians(150.0) * axis) @ R0
    names = ("rx", "ry", "rz")
    controller = OperationalController(arm, names, TaskReference(names, rotation=R_ref), triple_pole_gains(3.0),
                                       tol=1e-4)
    result = simulate(make_plant(arm), [Phase(8.0, controller, ())], q0)
    assert result.stopped is None
    errors = np.array([relative_angle(R_ref, arm.tip_rotation(q)) for q in result.q])
    assert errors[0] == pytest.approx(math.radians(150.0))
    assert errors.max() <= errors[0] + 1e-9  # never the long way round (no flip through pi)
    assert errors[-1] < 1e-6
    # The error rotation keeps its axis: the short path about the axis of the initial error.
    middle = int(np.argmin(np.abs(errors - math.radians(75.0))))
    e = log3(R_ref @ arm.tip_rotation(result.q[middle]).T)
    assert np.dot(e / np.linalg.norm(e), axis) > 0.99


def test_the_tool_axis_stays_vertical_while_the_tip_moves_on_both_engines(robots):
    arm = pa.load_urdf(robots.urdf("ur5"), passive=["wrist_3_joint"], tip="tool0")
    goal = arm.tip_position(UR5_TOOL_DOWN) + np.array([0.0, 0.1, 0.0])
    runs = {}
    for engine in ("native", "mujoco"):
        move = move_scenario(arm, TOOL_TASK, goal, start=UR5_TOOL_DOWN, duration=1.0, hold=1.0, engine=engine)
        result = move.result
        assert result.stopped is None
        axis = np.array([arm.tip_rotation(q)[:, 2] for q in result.q])
        tilt = np.arctan2(np.hypot(axis[:, 0], axis[:, 1]), -axis[:, 2])
        assert tilt[result.t >= 1.5].max() < TOOL_AXIS_TOL
        np.testing.assert_allclose(result.coordinates["y"][-1], goal[1], atol=SETTLED)
        assert np.ptp(result.q[:, 5]) > 0.1  # the passive wrist turned, free
        runs[engine] = result
    np.testing.assert_allclose(runs["mujoco"].q, runs["native"].q, atol=FINITE_DIFFERENCE)


def test_planar_arm_controls_x_y_and_its_absolute_angle(examples_dir):
    arm = pa.load_urdf(examples_dir / "planar4.urdf", passive=["elbow"], tip="tool")
    q0 = np.array([0.3, 1.0, -0.6, -0.4])
    assert pa.coordinates(arm, ("rz",)).value(arm, q0)[0] == pytest.approx(q0.sum())  # planar: rz = sum of angles
    move = move_scenario(arm, ("x", "y", "rz"), (0.55, 0.45, 0.6), start=q0, duration=2.0, hold=0.5)
    assert move.result.stopped is None
    final = move.result.q[-1]
    assert final.sum() == pytest.approx(0.6, abs=SETTLED)
    np.testing.assert_allclose(arm.tip_position(final)[:2], [0.55, 0.45], atol=SETTLED)


def test_results_with_orientation_round_trip_through_csv(tmp_path, examples_dir):
    arm = pa.load_urdf(examples_dir / "planar4.urdf", passive=["elbow"], tip="tool")
    move = move_scenario(arm, ("x", "y", "rz"), (0.6, 0.5, 0.35), start=[0.3, 1.0, -0.6, -0.4], duration=0.4, hold=0.0)
    path = move.result.to_csv(tmp_path / "run.csv")
    header = path.read_text().splitlines()[0].split(",")
    at = header.index("singularity")
    assert header[at:at + 4] == ["singularity", "rx", "ry", "rz"] and "ref_rz" in header
    assert header[at + 4:] == ["applied_shoulder", "applied_wrist", "applied_hand", "brake_actual_elbow"]
    back = SimulationResult.from_csv(path)
    np.testing.assert_allclose(back.coordinate("rz"), move.result.coordinate("rz"))
    np.testing.assert_allclose(back.reference["rz"], move.result.reference["rz"])


def test_rotation_references_interpolate_on_so3_with_consistent_rates():
    R0, R1 = rotation_from_rpy(0.1, -0.4, 0.3), rotation_from_rpy(1.2, 0.5, -0.9)
    ref = RotationQuintic(R0, R1, 2.0, t0=0.5)
    np.testing.assert_allclose(ref.rotation_at(0.0)[0], R0, atol=EXACT)
    np.testing.assert_allclose(ref.rotation_at(3.0)[0], R1, atol=ROUND_OFF)
    h = 1e-6
    for t in (0.8, 1.5, 2.2):
        R, w, dw = ref.rotation_at(t)
        numeric = log3(ref.rotation_at(t + h)[0] @ ref.rotation_at(t - h)[0].T) / (2 * h)  # omega, base frame
        np.testing.assert_allclose(w, numeric, atol=ROUND_TRIP)
        np.testing.assert_allclose(dw, (ref.rotation_at(t + h)[1] - ref.rotation_at(t - h)[1]) / (2 * h), atol=FINITE_DIFFERENCE)
    mixed = TaskReference(("x", "ry", "q:j"), scalar=Quintic([0.0, 1.0], [1.0, 2.0], 1.0), rotation=ref)
    values, rates, _ = mixed.at(1.5)
    assert values[0] == Quintic([0.0, 1.0], [1.0, 2.0], 1.0).at(1.5)[0][0]
    assert rates[1] == pytest.approx(ref.rotation_at(1.5)[1][1])


@pytest.mark.parametrize("make, fragment", [
    (lambda: rotation_matrix([[1, 0, 0], [0, 1, 0], [0, 0, 2]], "orientation"), "orientation is not orthonormal"),
    (lambda: rotation_matrix(np.diag([1.0, 1.0, -1.0]), "orientation"), "reflection"),
    (lambda: rotation_matrix(np.full((3, 3), np.nan), "orientation"), "orientation must be finite"),
    (lambda: rotation_matrix(np.eye(2), "orientation"), "3x3"),
    (lambda: rotation_from_quaternion(0, 0, 0, 0), "quaternion is zero"),
    (lambda: rotation_from_quaternion(1, 0, math.nan, 0), "quaternion must be finite"),
    (lambda: rotation_from_rpy(0, math.inf, 0), "rpy must be finite"),
    (lambda: TaskReference(("x", "rz"), scalar=Step([0.1])), "need an orientation reference"),
])
def test_an_orientation_that_is_not_a_rotation_is_refused(make, fragment):
    with pytest.raises(pa.ConfigurationError, match=fragment):
        make()


def test_coordinate_names_and_counts_are_checked(ur5, seed_arm):
    with pytest.raises(pa.CoordinateError, match="unknown operational coordinate 'rw'"):
        pa.coordinates(ur5, ("x", "rw"))
    with pytest.raises(pa.CoordinateError, match="has 6 coordinates, but the arm has r = 5"):
        pa.coupling_torque(ur5, UR5_TOOL_DOWN, np.zeros(6), np.zeros(6), controlled=("x", "y", "z", "rx", "ry", "rz"))
    with pytest.raises(pa.ConfigurationError, match="orientation goal needs rx, ry or rz"):
        move_scenario(ur5, ("x", "y", "z", "q:wrist_1_joint", "q:wrist_2_joint"), [0.5, 0.1, 0.4, 0.0, 0.0],
                      start=UR5_TOOL_DOWN, orientation=np.eye(3))
    assert pa.coordinate_names(seed_arm)[:6] == ("x", "y", "z", "rx", "ry", "rz")


def test_the_compiled_log3_and_exp3_are_pinocchios():
    """models.rotations.log3_of / exp3_of (the tree engine's) against pin.log3 / pin.exp3: random
    rotations, small ones, ones near a half turn and the half turns about each axis."""
    from passivearm.models.rotations import exp3_of, log3_of

    rng = np.random.default_rng(7)
    directions = rng.normal(size=(700, 3))
    directions /= np.linalg.norm(directions, axis=1)[:, None]
    angles = np.concatenate((rng.uniform(0.0, np.pi, 400), 10.0 ** rng.uniform(-12, -3, 100),
                             np.pi - 10.0 ** rng.uniform(-9, -1, 200)))
    vectors = list(directions * angles[:, None]) + [np.zeros(3)] + [np.pi * axis for axis in np.eye(3)]
    out, R = np.zeros(3), np.zeros((3, 3))
    worst = {"nominal": 0.0, "near pi": 0.0, "exp3": 0.0}
    for v in vectors:
        exp3_of(*v, R)
        worst["exp3"] = max(worst["exp3"], float(np.abs(R - pin.exp3(v)).max()))
        reference = pin.exp3(v)
        log3_of(reference, out)
        key = "near pi" if np.linalg.norm(v) > np.pi - 0.05 else "nominal"
        worst[key] = max(worst[key], float(np.abs(out - pin.log3(reference)).max()))
    assert worst["exp3"] <= ROUND_OFF and worst["nominal"] <= ROUND_OFF, worst
    # Near a half turn log3 divides by sin(theta): last-bit differences of Pinocchio's C++ grow there.
    assert worst["near pi"] < 1e-10, worst
