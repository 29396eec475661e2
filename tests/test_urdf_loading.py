"""Loading URDFs as ROS tooling writes them, and refusing broken ones with a ModelError, never a crash."""

import math
import subprocess
import sys
import textwrap

import numpy as np
import pytest
from tolerances import EXACT

import passivearm as pa
from passivearm.models.chain import serial_chain_urdf

THREE = [("j1", "0 0 1", "0 0 0", 0.3, 2.0), ("j2", "0 1 0", "0 0 0", 0.3, 1.0), ("j3", "0 1 0", "0 0 0", 0.2, 0.5)]


def write(tmp_path, text, name="arm.urdf"):
    path = tmp_path / name
    path.write_text(text)
    return path


def with_extra(text: str, extra: str) -> str:
    return text.replace("</robot>", extra + "\n</robot>")


ROS_EXTRAS = """
  <transmission name="j1_trans"><type>transmission_interface/SimpleTransmission</type>
    <joint name="j1"><hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface></joint>
    <actuator name="j1_motor"><mechanicalReduction>1</mechanicalReduction></actuator></transmission>
  <gazebo reference="link1"><material>Gazebo/Grey</material></gazebo>
  <ros2_control name="arm" type="system"><joint name="j2"><command_interface name="effort"/></joint></ros2_control>
  <link name="finger"><inertial><mass value="0.1"/><inertia ixx="1e-5" ixy="0" ixz="0" iyy="1e-5" iyz="0" izz="1e-5"/>
    </inertial><visual><geometry><mesh filename="package://nowhere/finger.stl"/></geometry></visual></link>
  <joint name="finger_joint" type="prismatic"><parent link="link3"/><child link="finger"/>
    <axis xyz="0 1 0"/><limit lower="0" upper="0.04" effort="10" velocity="0.1"/><mimic joint="j3"/></joint>
"""


def test_ros_blocks_meshes_and_an_off_chain_mimic_finger_do_not_stop_the_load(tmp_path):
    path = write(tmp_path, with_extra(serial_chain_urdf("arm", THREE), ROS_EXTRAS))
    arm = pa.load_urdf(path, passive=["j2"], tip="tool", lock={"finger_joint": 0.02})
    assert arm.joints == ("j1", "j2", "j3") and arm.locked == {"finger_joint": 0.02}
    plain = pa.load_urdf(write(tmp_path, serial_chain_urdf("arm", THREE), "plain.urdf"), passive=["j2"], tip="tool")
    q = np.array([0.2, 0.4, -0.3])
    # The locked finger's 0.1 kg stays in the model: the arm is heavier than without it.
    assert arm.mass_matrix(q)[0, 0] > plain.mass_matrix(q)[0, 0]
    from passivearm.models.mujoco_model import mujoco_model

    assert mujoco_model(arm).njnt == 3  # no mesh file is ever opened


def test_a_mimic_joint_on_the_chain_is_refused_and_can_be_locked(tmp_path):
    text = serial_chain_urdf("arm", THREE).replace('<joint name="j3" type="revolute">',
                                                   '<joint name="j3" type="revolute"><mimic joint="j2"/>')
    path = write(tmp_path, text)
    with pytest.raises(pa.ModelError, match="'j3' on the chain to 'tool' is a mimic joint"):
        pa.load_urdf(path, passive=["j2"], tip="tool")
    assert pa.load_urdf(path, passive=["j2"], tip="tool", lock={"j3": 0.0}).joints == ("j1", "j2")


def test_a_name_shared_by_a_link_and_a_joint_means_the_link(tmp_path):
    # The tool link renamed "j3", like the joint that moves the last link (Pinocchio alone refuses
    # such a model: "Several frames match the filter").
    text = serial_chain_urdf("arm", THREE).replace('<link name="tool"/>', '<link name="j3"/>').replace(
        '<child link="tool"/>', '<child link="j3"/>')
    arm = pa.load_urdf(write(tmp_path, text), passive=["j2"], tip="j3")
    reference = pa.load_urdf(write(tmp_path, serial_chain_urdf("arm", THREE), "ref.urdf"), passive=["j2"], tip="tool")
    q = np.array([0.1, 0.5, -0.4])
    np.testing.assert_allclose(arm.tip_position(q), reference.tip_position(q), atol=EXACT)  # the link, not joint j3


def test_continuous_joints_and_unstated_limits_are_unbounded(tmp_path):
    arm = pa.load_urdf(write(tmp_path, serial_chain_urdf("arm", THREE, joint_type="continuous")), passive=["j2"],
                       tip="tool")
    assert np.all(np.isinf(arm.limits.lower)) and np.all(np.isinf(arm.limits.effort))
    text = serial_chain_urdf("arm", THREE).replace('lower="-3.14159" upper="3.14159" effort="100" velocity="10"',
                                                   'lower="0" upper="0" effort="0" velocity="0"')
    arm = pa.load_urdf(write(tmp_path, text, "zero.urdf"), passive=["j2"], tip="tool")
    assert np.all(np.isinf(arm.limits.upper)) and np.all(np.isinf(arm.limits.velocity))
    assert arm.limits.home().tolist() == [0.0, 0.0, 0.0]


def test_urdf_dynamics_become_viscous_and_coulomb_friction_both_overridable(tmp_path):
    text = serial_chain_urdf("arm", THREE).replace(
        '<axis xyz="0 1 0"/><limit', '<axis xyz="0 1 0"/><dynamics damping="0.4" friction="0.07"/><limit', 1)
    path = write(tmp_path, text)
    arm = pa.load_urdf(path, passive=["j2"], tip="tool")
    assert arm.friction.tolist() == [0.0, 0.4, 0.0] and arm.coulomb.tolist() == [0.0, 0.07, 0.0]
    q, qd = np.array([0.1, 0.2, 0.3]), np.array([0.0, 1.0, 0.0])
    # The law's model keeps the viscous part only: b(q, qd) - b(q, 0) at rest speed 1 holds 0.4.
    viscous_free = pa.load_urdf(path, passive=["j2"], tip="tool", friction={"j2": 0.0})
    assert arm.bias(q, qd)[1] - viscous_free.bias(q, qd)[1] == pytest.approx(0.4)
    overridden = pa.load_urdf(path, passive=["j2"], tip="tool", coulomb={"j2": 0.0, "j3": 0.2})
    assert overridden.coulomb.tolist() == [0.0, 0.0, 0.2]


BROKEN = {
    "a link with two parents (a kinematic loop)": (
        '<joint name="loop" type="revolute"><parent link="base"/><child link="link3"/><axis xyz="0 0 1"/>'
        '<limit lower="-1" upper="1" effort="1" velocity="1"/></joint>', "link 'link3' has two parents"),
    "a negative mass": ('<link name="bad"><inertial><mass value="-1"/></inertial></link>'
                        '<joint name="fix_bad" type="fixed"><parent link="link3"/><child link="bad"/></joint>',
                        "link 'bad' has mass -1.0"),
    "a NaN mass": ('<link name="bad"><inertial><mass value="nan"/></inertial></link>'
                   '<joint name="fix_bad" type="fixed"><parent link="link3"/><child link="bad"/></joint>',
                   "link 'bad' <mass>: value is NaN"),
    "an inertia that is not positive semi-definite": (
        '<link name="bad"><inertial><mass value="1"/><inertia ixx="0.1" ixy="0.5" ixz="0" iyy="0.1" iyz="0" izz="0.1"/>'
        '</inertial></link><joint name="fix_bad" type="fixed"><parent link="link3"/><child link="bad"/></joint>',
        "link 'bad' has an inertia that is not positive semi-definite"),
    "a joint to an undefined link": ('<joint name="dangling" type="fixed"><parent link="link3"/><child link="ghost"/>'
                                     '</joint>', "child link 'ghost', which is not defined"),
    "a lower limit above the upper one": ('', "lower 2.0 is above upper 1.0"),
}


@pytest.mark.parametrize("case", sorted(BROKEN))
def test_a_broken_urdf_is_a_model_error_naming_the_element_never_a_crash(tmp_path, case):
    extra, fragment = BROKEN[case]
    text = with_extra(serial_chain_urdf("arm", THREE), extra)
    if case == "a lower limit above the upper one":
        text = text.replace('lower="-3.14159" upper="3.14159"', 'lower="2" upper="1"', 1)
    path = write(tmp_path, text)
    # In a child process: a crash (Pinocchio segfaults on some malformed trees) would show as a
    # signal, not as the ModelError that must come back.
    script = textwrap.dedent(f"""
        import passivearm as pa
        try:
            pa.load_urdf({str(path)!r}, passive=["j2"], tip="tool")
        except pa.ModelError as exc:
            print("ModelError:", exc)
    """)
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stdout.startswith("ModelError:") and fragment in done.stdout


def test_tiny_negative_inertia_eigenvalues_are_rounding_and_are_projected(tmp_path):
    # tiago.urdf's antenna: ixy larger than ixx and iyy, all ~1e-8 kg m^2 (eigenvalue -3.5e-8).
    extra = ('<link name="antenna"><inertial><mass value="0.001"/><inertia ixx="2.4e-8" ixy="6.1e-8" ixz="1.2e-8" '
             'iyy="2.8e-8" iyz="7.7e-9" izz="3.8e-8"/></inertial></link>'
             '<joint name="fix_antenna" type="fixed"><parent link="link3"/><child link="antenna"/></joint>')
    arm = pa.load_urdf(write(tmp_path, with_extra(serial_chain_urdf("arm", THREE), extra)), passive=["j2"], tip="tool")
    assert np.all(np.linalg.eigvalsh(arm.mass_matrix([0.1, 0.2, 0.3])) > 0)


def test_limits_overrides_are_checked():
    limits = pa.models.limits.JointLimits.unbounded(2)
    with pytest.raises(pa.ModelError, match="unknown field 'force'"):
        limits.replace(["a", "b"], {"a": {"force": 1.0}})
    with pytest.raises(pa.ModelError, match="unknown joint 'c'"):
        limits.replace(["a", "b"], {"c": {"effort": 1.0}})
    with pytest.raises(pa.ModelError, match="effort of joint 0 must be positive"):
        limits.replace(["a", "b"], {"a": {"effort": -1.0}})
    assert limits.replace(["a", "b"], {"b": {"upper": 1.0}}).upper.tolist() == [math.inf, 1.0]
    # The seed's arm: its motor's 20 N m (the realistic variant's assumption) and no other limits.
    assert pa.TwoLinkArm().limits.effort.tolist() == [20.0, math.inf]
    assert pa.TwoLinkArm(effort=math.inf).limits.effort[0] == math.inf
