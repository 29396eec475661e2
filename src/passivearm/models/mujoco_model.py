"""MuJoCo models of passivearm arms: an independent physics engine to validate against and run on.

A :class:`TwoLinkArm` becomes an MJCF model of two uniform rods (``armature`` = J_M and
``damping`` = D1 on joint 1, a point mass at the tip for the payload). A :class:`PinocchioArm`
becomes the same bodies, inertias, joints, limits, friction and torque limits as its Pinocchio
model (no meshes).
Joint names are kept, so ``model.joint(name)`` finds every joint of the arm.
"""

from __future__ import annotations

import math
import re
import warnings

import lazy_loader
import numpy as np
import pinocchio as pin

from ..errors import ModelError
from .base import Arm
from .two_link import TwoLinkArm
from .urdf import PinocchioArm

mujoco = lazy_loader.load("mujoco")  # loaded when a MuJoCo model is built

_TIP_SITE = "tip"

#: Viscous damping is integrated implicitly (``implicitfast``) when its fastest decay rate times
#: an integration step exceeds this (RK4 alone is stable to 2.79 and accurate well below it).
DAMPING_STEPS = 1.0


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


def damping_rate(arm: Arm) -> float:
    """The fastest decay rate [1/s] of the arm's viscous damping alone at its home posture: the
    largest eigenvalue of ``M^-1 Gamma`` (0 without per-joint damping). An explicit integrator
    (RK4) needs its step times this well below 2.8."""
    gamma = getattr(arm, "friction", None)
    if gamma is None or not np.any(gamma):
        return 0.0
    import scipy.linalg

    return float(scipy.linalg.eigvalsh(np.diag(np.asarray(gamma, dtype=float)), arm.mass_matrix(arm.limits.home()))[-1])


def stiff_damping(arm: Arm, step: float):
    """The arm's viscous damping ``Gamma`` (n,) where it is too stiff for an RK4 step of ``step``
    seconds (:func:`damping_rate` times ``step`` beyond ``DAMPING_STEPS``), else None: what the
    native plant, the supervisor's prediction and the MuJoCo model take implicitly."""
    return np.asarray(arm.friction, dtype=float) if damping_rate(arm) * step > DAMPING_STEPS else None


def _integrator(arm: Arm, timestep: float):
    """RK4, or ``implicitfast`` where the damping is stiff at this step (as the native engine)."""
    if stiff_damping(arm, timestep) is not None:
        return mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    return mujoco.mjtIntegrator.mjINT_RK4


def _child_link(model: pin.Model, index: int) -> str:
    """The URDF link (or MJCF body) a Pinocchio joint moves: the first body frame on it."""
    for frame in model.frames:
        if frame.parentJoint == index and frame.type == pin.FrameType.BODY:
            return frame.name
    return model.names[index]


def _principal(inertia: pin.Inertia) -> np.ndarray:
    return np.linalg.eigvalsh(inertia.inertia)


def balance_inertia(arm: PinocchioArm) -> tuple[PinocchioArm, dict]:
    """The arm with MuJoCo's ``balanceinertia`` remedy applied to its links: where a link's
    principal moments break the triangle inequality ``A + B >= C`` (no rigid body has such
    moments, and MuJoCo refuses them), they become what MuJoCo's compiler makes of them; every
    other parameter is kept. The same arm then runs on both engines.

    Parameters
    ----------
    arm : PinocchioArm

    Returns
    -------
    PinocchioArm, dict
        The arm, and ``{link: (moments before, moments after)}`` [kg m^2] of each link changed.
    """
    if not isinstance(arm, PinocchioArm):
        raise ModelError(f"balance_inertia takes a URDF or MJCF arm, got {type(arm).__name__}")
    spec = _pinocchio_spec(arm, 0.001)
    spec.compiler.balanceinertia = True
    compiled = _compile(spec, arm)
    model = arm.pinocchio_model.copy()
    changes = {}
    for index in range(1, model.njoints):
        inertia = model.inertias[index]
        body = compiled.body(f"body_{model.names[index]}")
        before, after = _principal(inertia), np.sort(np.array(body.inertia))
        if inertia.mass <= 0.0 or np.allclose(before, after, rtol=1e-9, atol=1e-15):
            continue
        rotation = np.empty(9)
        mujoco.mju_quat2Mat(rotation, body.iquat)
        R = rotation.reshape(3, 3)
        model.inertias[index] = pin.Inertia(inertia.mass, inertia.lever.copy(), R @ np.diag(body.inertia) @ R.T)
        changes[_child_link(model, index)] = (tuple(float(v) for v in before), tuple(float(v) for v in after))
    return arm.with_model(model), changes


def _compile(spec: mujoco.MjSpec, arm: PinocchioArm) -> mujoco.MjModel:
    """``spec.compile()``, its refusal a ModelError naming the URDF link and, for inertias that
    break the triangle inequality, the remedy and what it would change."""
    try:
        return spec.compile()
    except ValueError as exc:
        text = str(exc)
        model = arm.pinocchio_model
        body = re.search(r"Element name 'body_([^']+)'", text)
        if "A + B >= C" not in text or body is None or body.group(1) not in model.names:
            raise ModelError(f"{arm.source}: MuJoCo could not compile the arm ({text})") from None
        index = model.getJointId(body.group(1))
        moments = ", ".join(f"{v:.3g}" for v in _principal(model.inertias[index]))
        _, changes = balance_inertia(arm)
        fixed = "; ".join(f"{link} ({', '.join(f'{v:.3g}' for v in b)}) -> ({', '.join(f'{v:.3g}' for v in a)})"
                          for link, (b, a) in changes.items())
        raise ModelError(f"{arm.source}: link {_child_link(model, index)}'s principal moments of inertia ({moments}) "
                         f"kg m^2 break the triangle inequality A + B >= C, which MuJoCo refuses (the native engine "
                         f"runs them as they are); load the arm with balance_inertia=True (--balance-inertia) for "
                         f"MuJoCo's balanceinertia on both engines: {fixed} kg m^2") from None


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
    spec.option.integrator = _integrator(arm, timestep)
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
    _add_motors(spec, arm)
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
        return _compile(spec, arm)
    raise ModelError(f"no MuJoCo model for {type(arm).__name__}; use TwoLinkArm or load_urdf")


#: Relative agreement of the user's MJCF, as compiled, with the arm's mass matrix for the plant
#: to run the file: beyond it the arm is not the file's (a payload, scaled parameters).
FILE_AGREEMENT = 1e-8


def file_model(arm: Arm, *, timestep: float = 0.0005, brakes: bool = False) -> mujoco.MjModel | None:
    """The user's own MJCF file as MuJoCo compiles it, ready to run the arm: its meshes, geoms and
    inertias as shipped; its actuators replaced by a motor on every chain joint (force ranges at
    the arm's efforts); joints off the chain (fingers) held at their reference positions by joint
    equalities; contacts off (the native engine has none); the arm's gravity, damping, Coulomb
    friction and armature (the file's unless overridden at loading); RK4, or ``implicitfast``
    where the damping is stiff; brakes as in :func:`mujoco_model`.

    Parameters
    ----------
    arm : PinocchioArm
        An arm loaded from an MJCF file (:func:`passivearm.models.mjcf.load_mjcf`).
    timestep : float
        [s].
    brakes : bool

    Returns
    -------
    mujoco.MjModel or None
        None where the arm is not an MJCF file's, the file does not compile here (its meshes
        missing: a warning says so), or the compiled file is not the arm (a payload added,
        parameters scaled: its mass matrix differs by more than ``FILE_AGREEMENT``).
    """
    from .mjcf import is_mjcf

    if not isinstance(arm, PinocchioArm) or not is_mjcf(arm.source):
        return None
    try:
        spec = mujoco.MjSpec.from_file(str(arm.source))
    except ValueError as exc:
        return _mesh_free(arm, exc)
    for actuator in list(spec.actuators):
        spec.delete(actuator)
    spec.option.timestep = timestep
    spec.option.integrator = _integrator(arm, timestep)
    spec.option.gravity = arm.gravity
    spec.option.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT
    chain = set(arm.joints)
    for joint in spec.joints:
        if joint.name not in chain and joint.type in (mujoco.mjtJoint.mjJNT_HINGE, mujoco.mjtJoint.mjJNT_SLIDE):
            hold = spec.add_equality()
            hold.type = mujoco.mjtEq.mjEQ_JOINT
            hold.name = f"held_{joint.name}"
            hold.name1 = joint.name
            hold.data[0] = 0.0  # MuJoCo's joint equality holds q - qpos0 at data[0]: at its reference
            hold.solref = list(stiff_solref(timestep))
            hold.solimp = list(STIFF_SOLIMP)
    _add_motors(spec, arm)
    if brakes:
        _add_brakes(spec, arm, timestep)
    try:
        model = spec.compile()
    except ValueError as exc:  # a mesh or texture not on disk here
        return _mesh_free(arm, exc)
    for name, value in arm.locked.items():  # held where the arm holds them (lock=), as q - qpos0
        if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_EQUALITY, f"held_{name}") >= 0:
            model.eq_data[model.equality(f"held_{name}").id][0] = value - model.qpos0[model.joint(name).qposadr[0]]
    dofs = [int(model.joint(name).dofadr[0]) for name in arm.joints]
    model.dof_damping[dofs] = arm.friction
    model.dof_frictionloss[dofs] = arm.coulomb
    model.dof_armature[dofs] = arm.pinocchio_model.armature
    data = mujoco.MjData(model)
    for q in (arm.limits.home(), np.clip(arm.limits.home() + 0.3, arm.limits.lower, arm.limits.upper)):
        data.qpos[:] = model.qpos0
        for name, value in arm.locked.items():
            data.qpos[model.joint(name).qposadr[0]] = value
        data.qpos[[int(model.joint(name).qposadr[0]) for name in arm.joints]] = q
        mujoco.mj_forward(model, data)
        M = np.zeros((model.nv, model.nv))
        mujoco.mj_fullM(model, data, M)
        expected = arm.mass_matrix(q)
        if not np.allclose(M[np.ix_(dofs, dofs)], expected, rtol=FILE_AGREEMENT, atol=FILE_AGREEMENT * np.abs(expected).max()):
            return None
    return model


def _mesh_free(arm: Arm, exc: Exception) -> None:
    warnings.warn(f"{arm.source}: MuJoCo cannot compile the file here ({' '.join(str(exc).split())}); the MuJoCo "
                  f"engine runs the mesh-free model built from the arm", stacklevel=3)


def _add_motors(spec: mujoco.MjSpec, arm: Arm) -> None:
    """A motor on every joint of the arm, named as it, force-limited at the active joints' efforts."""
    limits = arm.limits
    for k, name in enumerate(arm.joints):
        motor = spec.add_actuator()
        motor.name = name
        motor.target = name
        motor.trntype = mujoco.mjtTrn.mjTRN_JOINT
        motor.gear[0] = 1.0
        if np.isfinite(limits.effort[k]) and k in arm.active:
            motor.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
            motor.forcerange = [-float(limits.effort[k]), float(limits.effort[k])]


def mujoco_terms(model: mujoco.MjModel, data: mujoco.MjData, q, qd):
    """``M`` and ``b`` (bias including joint damping) from MuJoCo at one state."""
    data.qpos[:] = q
    data.qvel[:] = qd
    mujoco.mj_forward(model, data)
    M = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, M)
    return M, data.qfrc_bias - data.qfrc_passive
