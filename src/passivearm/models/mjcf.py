"""Arms described in MJCF (MuJoCo's format, MuJoCo Menagerie's): the rigid-body tree as MuJoCo
compiles it, rebuilt as a Pinocchio model.

MuJoCo compiles the file -- defaults, ``inertiafromgeom``, the root body's pose, ``ref`` angles --
and this module reads the compiled model (``mujoco.MjModel``), not the XML: every body's pose in
its parent, its mass, centre of mass and principal inertia, every joint's anchor and axis. The
chain from the world to the tip body becomes the arm; bodies hanging off the chain (fingers, a
camera mount) ride rigidly on the chain body they hang from, at their joints' reference
positions, and bodies attached to the world elsewhere (a table, a target) are not part of the arm.
Joint ranges, damping, ``frictionloss`` and armature come from the joints; efforts from the
actuators that drive them (``forcerange``, else ``ctrlrange`` times ``gear`` of a motor).
"""

from __future__ import annotations

import math
import os
import re

import numpy as np
import pinocchio as pin

from .. import _checks
from ..errors import ConfigurationError, ModelError
from .base import check_passive_count
from .limits import JointLimits

#: MuJoCo's joint types (mjtJoint).
_FREE, _BALL, _SLIDE, _HINGE = 0, 1, 2, 3
#: MuJoCo's object types used here (mjtObj) and actuator transmission to a joint (mjtTrn).
_OBJ_BODY, _OBJ_SITE, _TRN_JOINT = 1, 6, 0


def is_mjcf(path) -> bool:
    """Whether the file's root element is ``<mujoco>`` (read from its first kilobytes).

    Parameters
    ----------
    path : str or path-like

    Returns
    -------
    bool
    """
    try:
        with open(path, "rb") as handle:
            head = handle.read(4096).decode("utf-8", errors="replace")
    except OSError:
        return False
    body = re.sub(r"<\?.*?\?>|<!--.*?-->", "", head, flags=re.S)
    return body.lstrip().startswith("<mujoco")


def _se3(position, quaternion) -> pin.SE3:
    w, x, y, z = (float(v) for v in quaternion)
    return pin.SE3(pin.Quaternion(w, x, y, z).normalized().toRotationMatrix(), np.asarray(position, dtype=float))


def _inertia(mj, body: int) -> pin.Inertia:
    """The body's inertia in its own frame (MuJoCo gives it principal, in the inertial frame)."""
    R = _se3(np.zeros(3), mj.body_iquat[body]).rotation
    return pin.Inertia(float(mj.body_mass[body]), np.array(mj.body_ipos[body], dtype=float),
                       R @ np.diag(mj.body_inertia[body]) @ R.T)


def _chain_bodies(mj, tip_body: int) -> list:
    chain, body = [], tip_body
    while body != 0:
        chain.append(body)
        body = int(mj.body_parentid[body])
    return chain[::-1]


def _efforts(mj, joint_ids) -> list:
    """Per joint, the largest actuator force on it [N m or N] (inf where no actuator bounds it)."""
    efforts = {j: math.inf for j in joint_ids}
    for a in range(mj.nu):
        if mj.actuator_trntype[a] != _TRN_JOINT or int(mj.actuator_trnid[a, 0]) not in efforts:
            continue
        j = int(mj.actuator_trnid[a, 0])
        if mj.actuator_forcelimited[a]:
            efforts[j] = float(np.max(np.abs(mj.actuator_forcerange[a])))
        elif mj.actuator_ctrllimited[a] and mj.actuator_biastype[a] == 0:  # a motor: force = gear * ctrl
            efforts[j] = float(np.max(np.abs(mj.actuator_ctrlrange[a])) * abs(mj.actuator_gear[a, 0]))
    return [efforts[j] for j in joint_ids]


def load_mjcf(path, passive, tip: str, *, friction=None, coulomb=None, armature=None, gravity=None,
              lock=None, limits=None, allow_underactuated: bool = False, dynamics: str = "compiled"):
    """Load an arm from an MJCF file: the chain from the world to ``tip`` as MuJoCo compiles it.

    Parameters
    ----------
    path : str or path-like
        The MJCF file; its meshes must be where it says (MuJoCo derives inertias from them).
    passive : sequence of str
        The joints without an actuator (their brakes hold them when engaged).
    tip : str
        A body or site name: the tip whose position and orientation the coordinates read.
    friction, coulomb, armature : dict, optional
        ``{joint: value}`` overriding the file's ``damping`` [N m s/rad], ``frictionloss`` [N m]
        and ``armature`` [kg m^2].
    gravity : (3,) array_like, optional
        [m/s^2] (default the file's ``<option gravity>``).
    lock : dict, optional
        ``{joint: position}`` [rad or m] of hinges and slides to hold fixed: off the chain
        (fingers) instead of at their reference positions, or on it (the joint then leaves the
        arm, its body welded at that position), as ``load_urdf``'s ``lock``.
    limits : dict, optional
        ``{joint: {"lower": ..., "upper": ..., "velocity": ..., "effort": ...}}`` overrides.
    allow_underactuated : bool
        Allow more passive joints than actuators.
    dynamics : {"compiled", "pinocchio"}
        As :func:`passivearm.load_urdf`.

    Returns
    -------
    PinocchioArm

    Raises
    ------
    ModelError
        Not an MJCF file MuJoCo compiles, an unknown tip, a chain joint that is not a hinge or a
        slide, a joint without inertia.
    """
    import mujoco

    from .urdf import PinocchioArm, _check_inertia, _nonnegative_map

    if not isinstance(path, (str, bytes, os.PathLike)):
        raise TypeError(f"path must be a file name, got {type(path).__name__}")
    path = os.fspath(path)
    if os.path.isdir(path):
        raise ModelError(f"{path}: a folder, not an MJCF file")
    if not os.path.isfile(path):
        raise FileNotFoundError(f"MJCF file not found: {path}")
    try:
        mj = mujoco.MjModel.from_xml_path(path)
    except ValueError as exc:
        raise ModelError(f"{path}: MuJoCo could not compile it ({str(exc).strip().splitlines()[0]})") from None
    if not isinstance(tip, str):
        raise ModelError(f"tip must be a body or site name, got {tip!r}")
    body_id = mujoco.mj_name2id(mj, _OBJ_BODY, tip)
    site_id = mujoco.mj_name2id(mj, _OBJ_SITE, tip)
    if body_id <= 0 and site_id < 0:
        bodies = [mujoco.mj_id2name(mj, _OBJ_BODY, b) for b in range(1, mj.nbody)]
        raise ModelError(f"{path}: unknown tip {tip!r}; the bodies are {bodies}")
    tip_body = body_id if body_id > 0 else int(mj.site_bodyid[site_id])
    chain = _chain_bodies(mj, tip_body)
    on_chain = set(chain)
    lock = _locks(mj, path, lock)

    model = pin.Model()
    model.name = os.path.basename(path)
    frame_of = {0: (0, pin.SE3.Identity())}  # body -> (Pinocchio joint, the body frame in that joint's frame)
    joint_ids = []
    for body in range(1, mj.nbody):
        parent = int(mj.body_parentid[body])
        if parent not in frame_of:
            continue  # below a body that is not part of the arm
        if body not in on_chain and not _rides_on_chain(mj, body, on_chain):
            continue  # attached to the world away from the arm (a table, a target)
        joint, in_joint = frame_of[parent]
        placement = in_joint * _se3(mj.body_pos[body], mj.body_quat[body])
        joints = [j for j in range(mj.njnt) if mj.jnt_bodyid[j] == body]
        if body in on_chain and joints and mujoco.mj_id2name(mj, 3, joints[0]) not in lock:
            if len(joints) > 1:
                raise ModelError(f"{path}: body {_body_name(mj, body)!r} on the chain to {tip!r} "
                                 f"has {len(joints)} joints; one joint a body is supported")
            j = joints[0]
            name = mujoco.mj_id2name(mj, 3, j)
            kind = int(mj.jnt_type[j])
            if kind not in (_HINGE, _SLIDE):
                raise ModelError(f"{path}: joint {name!r} on the chain to {tip!r} is a {['free', 'ball'][kind]} "
                                 f"joint; the arm's joints must be hinges or slides")
            axis = np.array(mj.jnt_axis[j], dtype=float)
            anchor = pin.SE3(np.eye(3), np.array(mj.jnt_pos[j], dtype=float))
            reference = float(mj.qpos0[mj.jnt_qposadr[j]])
            if kind == _HINGE:
                offset = pin.SE3(pin.AngleAxis(-reference, axis / np.linalg.norm(axis)).matrix(), np.zeros(3))
                joint_model = pin.JointModelRevoluteUnaligned(axis)
            else:
                offset = pin.SE3(np.eye(3), -reference * axis)
                joint_model = pin.JointModelPrismaticUnaligned(axis)
            new = model.addJoint(joint, joint_model, placement * anchor * offset, name)
            joint_ids.append(j)
            joint, in_joint = new, anchor.inverse()
        else:  # welded: no joint, or a joint held (off the chain: at its reference, or where lock says)
            in_joint = placement
            for j in joints:
                name = mujoco.mj_id2name(mj, 3, j)
                if name in lock and int(mj.jnt_type[j]) in (_HINGE, _SLIDE):
                    in_joint = in_joint * _displaced(mj, j, lock[name] - float(mj.qpos0[mj.jnt_qposadr[j]]))
        model.appendBodyToJoint(joint, _inertia(mj, body), in_joint)
        model.addFrame(pin.Frame(_body_name(mj, body), joint, in_joint, pin.FrameType.BODY))
        for site in range(mj.nsite):
            if mj.site_bodyid[site] == body:
                site_name = mujoco.mj_id2name(mj, _OBJ_SITE, site)
                if site_name:
                    model.addFrame(pin.Frame(site_name, joint, in_joint * _se3(mj.site_pos[site], mj.site_quat[site]),
                                             pin.FrameType.OP_FRAME))
        frame_of[body] = (joint, in_joint)
    if not joint_ids:
        raise ModelError(f"{path}: no joint on the chain from the world to {tip!r}")
    joints = [mujoco.mj_id2name(mj, 3, j) for j in joint_ids]
    if isinstance(passive, str):
        passive = [passive]
    indices = []
    for name in passive:
        if name not in joints:
            raise ModelError(f"unknown passive joint {name!r}; the arm's joints (world to {tip!r}) are {joints}")
        indices.append(joints.index(name))
    if len(set(indices)) != len(indices):
        raise ModelError(f"passive joints listed twice: {list(passive)}")
    if not allow_underactuated:
        check_passive_count(len(joints), indices)
    dofs = [int(mj.jnt_dofadr[j]) for j in joint_ids]
    model.armature = _nonnegative_map(armature, joints, "armature", default=[float(mj.dof_armature[d]) for d in dofs])
    viscous = _nonnegative_map(friction, joints, "friction", default=[float(mj.dof_damping[d]) for d in dofs])
    dry = _nonnegative_map(coulomb, joints, "coulomb", default=[float(mj.dof_frictionloss[d]) for d in dofs])
    lower = [float(mj.jnt_range[j, 0]) if mj.jnt_limited[j] else -math.inf for j in joint_ids]
    upper = [float(mj.jnt_range[j, 1]) if mj.jnt_limited[j] else math.inf for j in joint_ids]
    joint_limits = JointLimits(lower, upper, [math.inf] * len(joints), _efforts(mj, joint_ids)).replace(joints, limits)
    try:
        g = _checks.vector(mj.opt.gravity if gravity is None else gravity, 3, "gravity")
    except ConfigurationError:
        raise ModelError(f"gravity must be 3 finite real numbers [m/s^2], got {gravity!r}") from None
    model.gravity = pin.Motion(np.concatenate([g, np.zeros(3)]))
    _check_inertia(model, joints, joint_limits, path)
    held = {mujoco.mj_id2name(mj, 3, j): float(mj.qpos0[mj.jnt_qposadr[j]]) for j in range(mj.njnt)
            if int(mj.jnt_type[j]) in (_HINGE, _SLIDE) and j not in joint_ids
            and (_rides_on_chain(mj, int(mj.jnt_bodyid[j]), on_chain) or int(mj.jnt_bodyid[j]) in on_chain)}
    held.update(lock)
    return PinocchioArm(model, passive=indices, tip=tip, friction=viscous, source=path, limits=joint_limits,
                        coulomb=dry, locked=held, dynamics=dynamics)


def _body_name(mj, body: int) -> str:
    """The body's name, or ``body<index>`` for a body the file leaves unnamed (MuJoCo allows it)."""
    import mujoco

    return mujoco.mj_id2name(mj, _OBJ_BODY, body) or f"body{body}"


def _locks(mj, path: str, lock) -> dict:
    """``lock`` checked: hinges and slides of the file, finite positions."""
    import mujoco

    lock = dict(lock or {})
    for name, value in lock.items():
        j = mujoco.mj_name2id(mj, 3, name) if isinstance(name, str) else -1
        if j < 0 or int(mj.jnt_type[j]) not in (_HINGE, _SLIDE):
            movable = [mujoco.mj_id2name(mj, 3, k) for k in range(mj.njnt) if int(mj.jnt_type[k]) in (_HINGE, _SLIDE)]
            raise ModelError(f"lock: {name!r} is not a hinge or slide joint of {path}; they are {movable}")
        if type(value) not in _checks.REAL_SCALARS or not math.isfinite(value):
            raise ModelError(f"lock[{name!r}] must be a finite number [rad or m], got {value!r}")
    return {name: float(value) for name, value in lock.items()}


def _displaced(mj, joint: int, by: float) -> pin.SE3:
    """A body's frame moved by its joint ``by`` from the joint's reference (about or along its
    axis, through its anchor), in the body's own frame."""
    axis = np.array(mj.jnt_axis[joint], dtype=float)
    axis = axis / np.linalg.norm(axis)
    anchor = pin.SE3(np.eye(3), np.array(mj.jnt_pos[joint], dtype=float))
    if int(mj.jnt_type[joint]) == _HINGE:
        motion = pin.SE3(pin.AngleAxis(by, axis).matrix(), np.zeros(3))
    else:
        motion = pin.SE3(np.eye(3), by * axis)
    return anchor * motion * anchor.inverse()


def _rides_on_chain(mj, body: int, on_chain: set) -> bool:
    """Whether ``body`` hangs (through bodies off the chain) from a body of the chain."""
    while body != 0:
        body = int(mj.body_parentid[body])
        if body in on_chain:
            return True
    return False
