"""MuJoCo models of passivearm arms: an independent physics engine to validate against and run on.

A :class:`TwoLinkArm` becomes an MJCF model of two uniform rods (``armature`` = J_M and
``damping`` = D1 on joint 1, a point mass at the tip for the payload). A :class:`PinocchioArm`
is loaded from its URDF by MuJoCo's own parser, with its armature, friction and gravity copied.
Joint names are kept, so ``model.joint(name)`` finds every joint of the arm.
"""

from __future__ import annotations

import numpy as np
import mujoco

from ..errors import ModelError
from .base import Arm
from .two_link import TwoLinkArm
from .urdf import PinocchioArm, _normalised_urdf

_TIP_SITE = "tip"


def _two_link_mjcf(arm: TwoLinkArm, timestep: float) -> str:
    L = arm.L
    # Thin uniform rods: inertia m L^2 / 12 about the joint axes through the centre of mass;
    # the (irrelevant) axial inertia is tiny but positive so MuJoCo accepts the body.
    def rod(m):
        i = m * L * L / 12.0
        return f'<inertial pos="{L / 2!r} 0 0" mass="{m!r}" diaginertia="{i * 1e-6!r} {i!r} {i!r}"/>'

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
    <motor name="phi" joint="phi" gear="1"/>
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
        brake.solref = [2.0 * timestep, 1.0]  # as stiff as MuJoCo advises for this step
        brake.solimp = [0.999, 0.9999, 0.001, 0.5, 2.0]  # impedance near 1: little static give


def _add_payload(spec: mujoco.MjSpec, arm: PinocchioArm) -> None:
    """Carry ``with_payload``'s point mass into MuJoCo: the link moved by the tip's joint gets the
    combined inertia that Pinocchio holds for that joint (mass, centre of mass, inertia)."""
    import pinocchio as pin

    model = arm.pinocchio_model
    joint = model.frames[model.getFrameId(arm.tip)].parentJoint
    links = [f.name for f in model.frames
             if f.type == pin.FrameType.BODY and f.parentJoint == joint and f.placement.isIdentity()]
    body = next((spec.body(name) for name in links if spec.body(name) is not None), None)
    if body is None:
        raise ModelError(f"no MuJoCo body for the link moved by joint {model.names[joint]!r} to carry the payload")
    inertia = model.inertias[joint]
    I = inertia.inertia
    body.explicitinertial = True
    body.mass = float(inertia.mass)
    body.ipos = inertia.lever.copy()
    body.iquat = [1.0, 0.0, 0.0, 0.0]
    body.fullinertia = [I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]]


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
        with open(arm.source, encoding="utf-8") as handle:
            text, _ = _normalised_urdf(handle.read(), arm.source)
        try:
            spec = mujoco.MjSpec.from_string(text)
            spec.compile()
        except ValueError as exc:
            raise ModelError(f"{arm.source}: MuJoCo could not load the URDF ({exc})") from None
        spec.option.timestep = timestep
        spec.option.integrator = mujoco.mjtIntegrator.mjINT_RK4
        spec.option.gravity = arm.gravity
        for name in arm.joints:
            motor = spec.add_actuator()
            motor.name = name
            motor.target = name
            motor.trntype = mujoco.mjtTrn.mjTRN_JOINT
            motor.gear[0] = 1.0
        if brakes:
            _add_brakes(spec, arm, timestep)
        if arm.payload:
            _add_payload(spec, arm)
        compiled = spec.compile()
        armature = arm.pinocchio_model.armature
        for index, name in enumerate(arm.joints):
            dof = compiled.joint(name).dofadr[0]
            compiled.dof_armature[dof] = float(armature[index])
            compiled.dof_damping[dof] = float(arm.friction[index])
        return compiled
    raise ModelError(f"no MuJoCo model for {type(arm).__name__}; use TwoLinkArm or load_urdf")


def mujoco_terms(model: mujoco.MjModel, data: mujoco.MjData, q, qd):
    """``M`` and ``b`` (bias including joint damping) from MuJoCo at one state."""
    data.qpos[:] = q
    data.qvel[:] = qd
    mujoco.mj_forward(model, data)
    M = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, M)
    return M, data.qfrc_bias - data.qfrc_passive
