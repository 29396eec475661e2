"""MuJoCo models of passivearm arms: an independent physics engine to validate against and run on.

A :class:`TwoLinkArm` becomes an MJCF model of two uniform rods (``armature`` = J_M and
``damping`` = D1 on joint 1, a point mass at the tip for the payload). A :class:`PinocchioArm`
becomes the same bodies, inertias, joints, limits, friction and torque limits as its Pinocchio
model (no meshes).
Joint names are kept, so ``model.joint(name)`` finds every joint of the arm.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pinocchio as pin

from ..errors import ModelError
from .base import Arm
from .two_link import TwoLinkArm
from .urdf import PinocchioArm

_TIP_SITE = "tip"


def _two_link_mjcf(arm: TwoLinkArm, timestep: float) -> str:
    L = arm.L
    # Thin uniform rods: inertia m L^2 / 12 about the joint axes through the centre of mass;
    # the (irrelevant) axial inertia is tiny but positive so MuJoCo accepts the body.
    def rod(m):
        i = m * L * L / 12.0
        return f'<inertial pos="{L / 2!r} 0 0" mass="{m!r}" diaginertia="{i * 1e-6!r} {i!r} {i!r}"/>'

    forcerange = f' forcerange="{-arm.effort!r} {arm.effort!r}"' if math.isfinite(arm.effort) else ""
    payload = ""
    if arm.payload > 0.0:
        payload = (
            f'<body name="payload" pos="{L!r} 0 0"><inertial pos="0 0 0" mass="{arm.payload!r}" '
            f'diaginertia="1e-12 1e-12 1e-12"/></body>'
        )
    return f"""
<mujoco model="passivearm_two_link">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="{timestep!r}" gravity="0 0 0" integrator="RK4"/>
  <worldbody>
    <body name="link1">
      <joint name="phi" type="hinge" axis="0 0 1" armature="{arm.JM!r}" damping="{arm.D1!r}"/>
      {rod(arm.m1)}
      <geom type="capsule" fromto="0 0 0 {L!r} 0 0" size="0.01" mass="0" contype="0" conaffinity="0"/>
      <body name="link2" pos="{L!r} 0 0">
        <joint name="psi" type="hinge" axis="0 0 1" damping="{arm.D2!r}"/>
        {rod(arm.m2)}
        <geom type="capsule" fromto="0 0 0 {L!r} 0 0" size="0.01" mass="0" contype="0" conaffinity="0"/>
        <site name="{_TIP_SITE}" pos="{L!r} 0 0"/>
        {payload}
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="phi" joint="phi" gear="1"{forcerange}/>
    <motor name="psi_brake_test" joint="psi" gear="1"/>
  </actuator>
</mujoco>
"""


def _add_brakes(spec: mujoco.MjSpec, arm: Arm, timestep: float) -> None:
    # One joint equality per passive joint (q_j = data[0]), inactive until a brake engages.
    for index in arm.passive:
        brake = spec.add_equality()
        brake.type = mujoco.mjtEq.mjEQ_JOINT
        brake.name = f"brake_{arm.joints[index]}"
        brake.name1 = arm.joints[index]
        brake.active = False
        brake.solref = list(stiff_solref(timestep))
        brake.solimp = list(STIFF_SOLIMP)


#: Impedance near 1: little give for a constraint that should hold (brakes, dry friction).
STIFF_SOLIMP = (0.999, 0.9999, 0.001, 0.5, 2.0)


def stiff_solref(timestep: float) -> tuple:
    """The stiffest reference MuJoCo advises for this step: time constant twice the step, critical damping.

    Parameters
    ----------
    timestep : float
        MuJoCo's integration step [s].

    Returns
    -------
    tuple of float
        ``(time constant [s], damping ratio)``.
    """
    return (2.0 * timestep, 1.0)


_AXES = {"X": (1.0, 0.0, 0.0), "Y": (0.0, 1.0, 0.0), "Z": (0.0, 0.0, 1.0)}
#: A massless link between two joints gets this much mass [kg] and inertia [kg m^2] in MuJoCo,
#: which refuses moving bodies without mass; far below anything that shows in the dynamics.
MASSLESS_MASS, MASSLESS_INERTIA = 1e-9, 1e-12


def _joint_kind(joint) -> tuple[bool, np.ndarray]:
    """(revolute?, axis in the joint frame) of a 1-DOF Pinocchio joint."""
    kind = joint.shortname().replace("JointModel", "")
    if kind in ("RX", "RY", "RZ", "PX", "PY", "PZ"):
        return kind[0] == "R", np.array(_AXES[kind[1]])
    if kind in ("RevoluteUnaligned", "PrismaticUnaligned"):
        return kind.startswith("R"), np.array(joint.extract().axis, dtype=float)
    raise ModelError(f"no MuJoCo joint for Pinocchio's {joint.shortname()}")


def _quat(rotation: np.ndarray) -> list:
    x, y, z, w = pin.Quaternion(rotation).coeffs()
    return [float(w), float(x), float(y), float(z)]


def _pinocchio_spec(arm: PinocchioArm, timestep: float) -> mujoco.MjSpec:
    """An MjSpec with exactly the Pinocchio model's bodies, inertias, joints, limits and friction.

    Built from the model the law uses (fixed joints merged, off-chain joints locked, the payload
    added), not from the URDF a second time: MuJoCo needs no mesh, and both engines integrate
    the same physical parameters with their own algorithms.
    """
    model = arm.pinocchio_model
    limits, coulomb, viscous = arm.limits, arm.coulomb, arm.friction
    spec = mujoco.MjSpec()
    spec.modelname = "passivearm_urdf"
    spec.compiler.degree = False  # joint ranges in radians
    spec.option.timestep = timestep
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_RK4
    spec.option.gravity = arm.gravity
    bodies = {0: spec.worldbody}
    for index in range(1, model.njoints):
        placement, inertia = model.jointPlacements[index], model.inertias[index]
        name = model.names[index]
        body = bodies[model.parents[index]].add_body(name=f"body_{name}", pos=placement.translation.tolist(),
                                                     quat=_quat(placement.rotation))
        body.explicitinertial = True
        massless = inertia.mass <= 0.0
        body.mass = MASSLESS_MASS if massless else float(inertia.mass)
        body.ipos = inertia.lever.tolist()
        body.iquat = [1.0, 0.0, 0.0, 0.0]
        I = inertia.inertia + np.eye(3) * (MASSLESS_INERTIA if massless else 0.0)
        body.fullinertia = [I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]]
        revolute, axis = _joint_kind(model.joints[index])
        joint = body.add_joint(name=name, type=mujoco.mjtJoint.mjJNT_HINGE if revolute else mujoco.mjtJoint.mjJNT_SLIDE,
                               axis=axis.tolist())
        k = index - 1
        joint.armature = float(model.armature[k])
        joint.damping = [float(viscous[k]), 0.0, 0.0]  # linear term only (MuJoCo 4 takes a polynomial)
        joint.frictionloss = float(coulomb[k])
        if np.isfinite(limits.lower[k]) or np.isfinite(limits.upper[k]):
            joint.limited = mujoco.mjtLimited.mjLIMITED_TRUE
            joint.range = [max(float(limits.lower[k]), -1e10), min(float(limits.upper[k]), 1e10)]
        else:
            joint.limited = mujoco.mjtLimited.mjLIMITED_FALSE
        bodies[index] = body
    frame = model.frames[arm.tip_frame_id]
    bodies[frame.parentJoint].add_site(name=_TIP_SITE, pos=frame.placement.translation.tolist(),
                                       quat=_quat(frame.placement.rotation))
    for k, name in enumerate(arm.joints):
        motor = spec.add_actuator()
        motor.name = name
        motor.target = name
        motor.trntype = mujoco.mjtTrn.mjTRN_JOINT
        motor.gear[0] = 1.0
        if np.isfinite(limits.effort[k]) and k in arm.active:
            motor.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
            motor.forcerange = [-float(limits.effort[k]), float(limits.effort[k])]
    return spec


def mujoco_model(arm: Arm, *, timestep: float = 0.0005, brakes: bool = False) -> mujoco.MjModel:
    """An ``mujoco.MjModel`` of ``arm`` with a motor on every joint (passive ones get zero).

    Parameters
    ----------
    arm : TwoLinkArm or PinocchioArm
    timestep : float
        MuJoCo's integration step [s] (RK4 integrator).
    brakes : bool
        Add an inactive joint-equality constraint ``brake_<joint>`` per passive joint, in the
        order of ``arm.passive``, for a simulator to switch on and off.
    """
    if isinstance(arm, TwoLinkArm):
        spec = mujoco.MjSpec.from_string(_two_link_mjcf(arm, timestep))
        if brakes:
            _add_brakes(spec, arm, timestep)
        return spec.compile()
    if isinstance(arm, PinocchioArm):
        spec = _pinocchio_spec(arm, timestep)
        if brakes:
            _add_brakes(spec, arm, timestep)
        try:
            return spec.compile()
        except ValueError as exc:
            raise ModelError(f"{arm.source}: MuJoCo could not compile the arm ({exc})") from None
    raise ModelError(f"no MuJoCo model for {type(arm).__name__}; use TwoLinkArm or load_urdf")


def mujoco_terms(model: mujoco.MjModel, data: mujoco.MjData, q, qd):
    """``M`` and ``b`` (bias including joint damping) from MuJoCo at one state."""
    data.qpos[:] = q
    data.qvel[:] = qd
    mujoco.mj_forward(model, data)
    M = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, M)
    return M, data.qfrc_bias - data.qfrc_passive
