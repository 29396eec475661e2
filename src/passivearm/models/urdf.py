"""Arms from URDF on Pinocchio: any serial chain of revolute/prismatic joints, any tip frame."""

from __future__ import annotations

import math
import os
import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin

from ..errors import ModelError
from .base import Arm, Terms, check_passive_count

_SUPPORTED = {"revolute", "continuous", "prismatic", "fixed"}
_WIDE_LIMIT = "1e9"


def _normalised_urdf(text: str, source: str) -> tuple[str, list[tuple[str, str]]]:
    """Check the joint types and turn ``continuous`` joints into wide-range ``revolute`` ones.

    Pinocchio represents a continuous joint by (cos, sin), so ``nq != nv``; the coupling law
    works on angles, so a continuous joint becomes a revolute one with unreachable limits.
    Returns the rewritten XML and the (name, type) of every joint in file order.
    """
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        raise ModelError(f"{source}: not valid URDF XML ({exc})") from None
    if root.tag != "robot":
        raise ModelError(f"{source}: the root element is <{root.tag}>, expected <robot>")
    found = []
    for joint in root.iter("joint"):
        name, kind = joint.get("name"), joint.get("type")
        if kind not in _SUPPORTED:
            raise ModelError(
                f"{source}: joint {name!r} has type {kind!r}; supported types are {sorted(_SUPPORTED)}"
            )
        if joint.find("mimic") is not None:
            raise ModelError(f"{source}: joint {name!r} is a mimic joint, which the coupling law cannot use")
        if kind == "continuous":
            joint.set("type", "revolute")
            limit = joint.find("limit")
            if limit is None:
                limit = ET.SubElement(joint, "limit", effort="0", velocity="0")
            limit.set("lower", "-" + _WIDE_LIMIT)
            limit.set("upper", _WIDE_LIMIT)
        found.append((name, kind))
    return ET.tostring(root, encoding="unicode"), found


def _nonnegative_map(values, joints, what: str) -> np.ndarray:
    out = np.zeros(len(joints))
    for name, value in dict(values or {}).items():
        if name not in joints:
            raise ModelError(f"{what}: unknown joint {name!r}; the arm's joints are {list(joints)}")
        value = float(value)
        if not math.isfinite(value) or value < 0.0:
            raise ModelError(f"{what}[{name!r}] must be finite and non-negative, got {value}")
        out[joints.index(name)] = value
    return out


class PinocchioArm(Arm):
    """An arm whose rigid-body dynamics come from Pinocchio (see :func:`load_urdf`).

    ``Gamma`` is the diagonal ``friction`` map; ``armature`` is added to the diagonal of ``M``
    by Pinocchio itself. The Pinocchio ``Data`` is private scratch space: one arm serves one
    thread.
    """

    def __init__(self, model: pin.Model, *, passive, tip: str, friction, source: str = "<model>", payload: float = 0.0):
        self.payload = float(payload)
        self._model = model
        self._data = model.createData()
        self.source = source
        self.joints = tuple(model.names[1:])
        self._revolute = tuple("P" not in joint.shortname().replace("JointModel", "")[:1] for joint in model.joints[1:])
        self.passive = tuple(sorted(passive))
        self.tip = tip
        self._tip_id = model.getFrameId(tip)
        self._friction = np.asarray(friction, dtype=float)
        self._has_friction = bool(np.any(self._friction))
        self._zero = np.zeros(model.nv)
        self._gravity = np.array(model.gravity.linear)
        M = pin.crba(model, self._data, pin.neutral(model) + 0.3)
        self._crba_full = bool(np.allclose(M, M.T))

    @property
    def revolute(self) -> tuple[bool, ...]:
        return self._revolute

    @property
    def pinocchio_model(self) -> pin.Model:
        """The underlying Pinocchio model (a copy would be safer to change)."""
        return self._model

    @property
    def gravity(self) -> np.ndarray:
        """Gravity vector in the base frame [m/s^2]."""
        return self._gravity.copy()

    @property
    def friction(self) -> np.ndarray:
        """Viscous friction per joint [N m s/rad or N s/m]."""
        return self._friction.copy()

    def _full(self, M: np.ndarray) -> np.ndarray:
        if self._crba_full:
            return M if M.flags.owndata else M.copy()
        upper = np.triu(M)
        return upper + np.triu(upper, 1).T

    def mass_matrix(self, q) -> np.ndarray:
        return self._full(pin.crba(self._model, self._data, np.asarray(q, dtype=float)))

    def bias(self, q, qd) -> np.ndarray:
        qd = np.asarray(qd, dtype=float)
        return pin.nle(self._model, self._data, np.asarray(q, dtype=float), qd) + self._friction * qd

    def tip_position(self, q) -> np.ndarray:
        pin.framesForwardKinematics(self._model, self._data, np.asarray(q, dtype=float))
        return self._data.oMf[self._tip_id].translation.copy()

    def tip_jacobian(self, q) -> np.ndarray:
        J = pin.computeFrameJacobian(
            self._model, self._data, np.asarray(q, dtype=float), self._tip_id, pin.LOCAL_WORLD_ALIGNED
        )
        return J[:3].copy()

    def tip_jdot_qd(self, q, qd) -> np.ndarray:
        pin.forwardKinematics(self._model, self._data, np.asarray(q, dtype=float), np.asarray(qd, dtype=float), self._zero)
        acc = pin.getFrameClassicalAcceleration(self._model, self._data, self._tip_id, pin.LOCAL_WORLD_ALIGNED)
        return acc.linear.copy()

    def terms(self, q, qd) -> Terms:
        model, data = self._model, self._data
        # The passes the law needs and no more: crba and nle return fresh arrays (Pinocchio copies
        # out of Data); one forward kinematics with zero acceleration gives both the placements
        # for the Jacobian and the bias acceleration that is Jdot qd.
        M = pin.crba(model, data, q)
        if not self._crba_full:
            M = self._full(M)
        b = pin.nle(model, data, q, qd)
        if self._has_friction:
            b += self._friction * qd
        pin.forwardKinematics(model, data, q, qd, self._zero)
        Jdqd = pin.getFrameClassicalAcceleration(model, data, self._tip_id, pin.LOCAL_WORLD_ALIGNED).linear
        pin.computeJointJacobians(model, data)
        J = pin.getFrameJacobian(model, data, self._tip_id, pin.LOCAL_WORLD_ALIGNED)[:3]
        return Terms(M, b, J, Jdqd)

    def potential_energy(self, q) -> float:
        return float(pin.computePotentialEnergy(self._model, self._data, np.asarray(q, dtype=float)))

    def forward_dynamics(self, q, qd, u, held=()) -> np.ndarray:
        if held:
            return super().forward_dynamics(q, qd, u, held)
        q, qd = np.asarray(q, dtype=float), np.asarray(qd, dtype=float)
        tau = np.asarray(u, dtype=float) - self._friction * qd
        return pin.aba(self._model, self._data, q, qd, tau).copy()

    def with_payload(self, mass: float) -> "PinocchioArm":
        mass = float(mass)
        if not math.isfinite(mass) or mass < 0.0:
            raise ModelError(f"payload mass must be finite and non-negative, got {mass}")
        model = self._model.copy()
        frame = model.frames[self._tip_id]
        point = pin.Inertia(mass, frame.placement.translation.copy(), np.zeros((3, 3)))
        joint = frame.parentJoint if hasattr(frame, "parentJoint") else frame.parent
        model.inertias[joint] = model.inertias[joint] + point
        return PinocchioArm(model, passive=self.passive, tip=self.tip, friction=self._friction, source=self.source,
                            payload=self.payload + mass)

    def __repr__(self) -> str:
        return f"PinocchioArm({self.source!r}, joints={self.joints}, passive={self.passive}, tip={self.tip!r})"


def load_urdf(
    path,
    passive,
    tip: str,
    *,
    friction=None,
    armature=None,
    gravity=(0.0, 0.0, -9.81),
    allow_underactuated: bool = False,
) -> PinocchioArm:
    """Load a serial URDF arm on Pinocchio.

    Parameters
    ----------
    path : str or os.PathLike
        URDF file. Revolute, continuous, prismatic and fixed joints are accepted; fixed joints
        are merged by Pinocchio, and continuous joints become revolute joints without limits.
    passive : sequence of str
        Names of the passive joints (brake and encoder, no actuator).
    tip : str
        Any frame of the model (a link, a fixed joint, a joint) whose origin is the tip.
    friction : dict of str to float, optional
        Viscous friction ``Gamma`` per joint [N m s/rad or N s/m].
    armature : dict of str to float, optional
        Reflected rotor inertia per joint [kg m^2 or kg], added to the diagonal of ``M``.
    gravity : (3,) array_like
        Gravity in the base frame [m/s^2].
    allow_underactuated : bool
        Accept more passive joints than actuators (r < n/2). Such an arm can only be moved by
        releasing brakes a group at a time (seed, end of section 2.2).

    Raises
    ------
    FileNotFoundError
        If ``path`` does not exist.
    ModelError
        Unknown joint or frame names, unsupported joint types, r < n/2, bad parameters.
    """
    path = os.fspath(path)
    if not os.path.isfile(path):
        raise FileNotFoundError(f"URDF file not found: {path}")
    with open(path, encoding="utf-8") as handle:
        text, _ = _normalised_urdf(handle.read(), path)
    try:
        model = pin.buildModelFromXML(text)
    except (RuntimeError, ValueError) as exc:
        raise ModelError(f"{path}: Pinocchio could not build a model ({exc})") from None
    for joint in model.joints[1:]:
        if joint.nq != 1 or joint.nv != 1:
            raise ModelError(f"{path}: joint {joint.shortname()} has nq={joint.nq}, nv={joint.nv}; only 1-DOF joints are supported")
    joints = list(model.names[1:])
    if isinstance(passive, str):
        passive = [passive]
    indices = []
    for name in passive:
        if name not in joints:
            raise ModelError(f"unknown passive joint {name!r}; the arm's joints are {joints}")
        indices.append(joints.index(name))
    if len(set(indices)) != len(indices):
        raise ModelError(f"passive joints listed twice: {list(passive)}")
    if not allow_underactuated:
        check_passive_count(len(joints), indices)
    if not isinstance(tip, str) or not model.existFrame(tip):
        frames = [frame.name for frame in model.frames]
        raise ModelError(f"unknown tip frame {tip!r}; the model's frames are {frames}")
    model.armature = _nonnegative_map(armature, joints, "armature")
    friction = _nonnegative_map(friction, joints, "friction")
    g = np.asarray(gravity, dtype=float)
    if g.shape != (3,) or not np.isfinite(g).all():
        raise ModelError(f"gravity must be 3 finite numbers [m/s^2], got {gravity!r}")
    model.gravity = pin.Motion(np.concatenate([g, np.zeros(3)]))
    return PinocchioArm(model, passive=indices, tip=tip, friction=friction, source=path)
