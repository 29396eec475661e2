"""Arms from URDF on Pinocchio: the chain from the base to any tip frame of a URDF as its maker ships it."""

from __future__ import annotations

import math
import os
import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin

from .. import _checks
from .._checks import finite_shaped
from ..errors import ConfigurationError, ModelError
from .base import Arm, Terms, check_passive_count
from .limits import JointLimits

_CHAIN_TYPES = {"revolute", "continuous", "prismatic", "fixed"}
_ALL_TYPES = _CHAIN_TYPES | {"floating", "planar"}
# Top-level URDF elements that describe the kinematic tree; everything else (<transmission>,
# <gazebo>, <ros2_control>, vendor extensions) is ignored, and nested <joint> elements with it.
_KINEMATIC = {"link", "joint", "material"}
_WIDE_LIMIT = "1e9"
# kg m^2: a link inertia's eigenvalue this far below zero is rounding in the file (a 10 g mass 3 mm off its axis)
_INERTIA_ROUNDOFF = 1e-7
#: Suffix given to a link that shares its name with a joint (Pinocchio cannot reduce such a model).
LINK_SUFFIX = "#link"


def _float_attribute(element, name: str, default: float, where: str) -> float:
    text = element.get(name)
    if text is None:
        return default
    try:
        value = float(text)
    except ValueError:
        raise ModelError(f"{where}: {name}={text!r} is not a number") from None
    if math.isnan(value):
        raise ModelError(f"{where}: {name} is NaN")
    return value


def _check_inertial(link, source: str) -> None:
    """Mass finite and non-negative, inertia symmetric positive semi-definite.

    An inertia whose smallest eigenvalue is negative by less than ``_INERTIA_ROUNDOFF`` is taken
    as rounding in the file and replaced, in place, by its nearest positive semi-definite matrix.
    """
    inertial = link.find("inertial")
    if inertial is None:
        return
    where = f"{source}: link {link.get('name')!r}"
    mass_element = inertial.find("mass")
    mass = 0.0 if mass_element is None else _float_attribute(mass_element, "value", 0.0, where + " <mass>")
    if not math.isfinite(mass) or mass < 0.0:
        raise ModelError(f"{where} has mass {mass}; a mass must be finite and non-negative [kg]")
    element = inertial.find("inertia")
    if element is None:
        return
    keys = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
    values = {key: _float_attribute(element, key, 0.0, where + " <inertia>") for key in keys}
    if not all(math.isfinite(v) for v in values.values()):
        raise ModelError(f"{where} has a non-finite inertia {values}")
    I = np.array([[values["ixx"], values["ixy"], values["ixz"]],
                  [values["ixy"], values["iyy"], values["iyz"]],
                  [values["ixz"], values["iyz"], values["izz"]]])
    eigenvalues, vectors = np.linalg.eigh(I)
    if eigenvalues[0] >= 0.0:
        return
    if eigenvalues[0] < -_INERTIA_ROUNDOFF:
        raise ModelError(f"{where} has an inertia that is not positive semi-definite (smallest eigenvalue "
                         f"{eigenvalues[0]:.3g} kg m^2): {values}")
    I = vectors @ np.diag(np.clip(eigenvalues, 0.0, None)) @ vectors.T
    for key, (row, col) in zip(keys, ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2))):
        element.set(key, repr(float(I[row, col])))


class _Tree:
    """The kinematic tree of a URDF as its maker ships it, checked before Pinocchio sees it.

    Attributes
    ----------
    text : str
        The URDF reduced to its links and joints, continuous joints made revolute with
        unreachable limits (Pinocchio then has one coordinate per joint), no meshes.
    joints : dict of str to ET.Element
        The top-level joints by name, in file order.
    kinds : dict of str to str
        Their URDF types (``continuous`` as written, before the rewrite).
    """

    def __init__(self, text: str, source: str):
        try:
            root = ET.fromstring(text)
        except ET.ParseError as exc:
            raise ModelError(f"{source}: not valid URDF XML ({exc})") from None
        if root.tag != "robot":
            raise ModelError(f"{source}: the root element is <{root.tag}>, expected <robot>")
        root[:] = [child for child in root if child.tag in _KINEMATIC]  # one pass: remove() per child is quadratic
        links = {}
        for link in root.findall("link"):
            name = link.get("name")
            if not name:
                raise ModelError(f"{source}: a <link> has no name")
            if name in links:
                raise ModelError(f"{source}: link {name!r} is defined twice")
            _check_inertial(link, source)
            for geometry in link.findall("visual") + link.findall("collision"):
                link.remove(geometry)  # no dynamics depends on meshes
            links[name] = link
        self.joints, self.kinds, parent_of = {}, {}, {}
        for joint in root.findall("joint"):
            name, kind = joint.get("name"), joint.get("type")
            if not name:
                raise ModelError(f"{source}: a <joint> has no name")
            if name in self.joints:
                raise ModelError(f"{source}: joint {name!r} is defined twice")
            if kind not in _ALL_TYPES:
                raise ModelError(f"{source}: joint {name!r} has type {kind!r}; supported types are {sorted(_ALL_TYPES)}")
            parent, child = joint.find("parent"), joint.find("child")
            parent = None if parent is None else parent.get("link")
            child = None if child is None else child.get("link")
            for role, link in (("parent", parent), ("child", child)):
                if link not in links:
                    raise ModelError(f"{source}: joint {name!r} names {role} link {link!r}, which is not defined")
            if child in parent_of:
                raise ModelError(f"{source}: link {child!r} has two parents (joints {parent_of[child][0]!r} and "
                                 f"{name!r}); a kinematic loop cannot be loaded, only a tree")
            parent_of[child] = (name, parent)
            self.joints[name], self.kinds[name] = joint, kind
            if kind == "continuous":
                joint.set("type", "revolute")
                limit = joint.find("limit")
                if limit is None:
                    limit = ET.SubElement(joint, "limit", effort="0", velocity="0")
                limit.set("lower", "-" + _WIDE_LIMIT)
                limit.set("upper", _WIDE_LIMIT)
        if not links:
            raise ModelError(f"{source}: the URDF defines no links")
        self.renamed = {}
        for name in [link for link in links if link in self.joints]:
            self.renamed[name] = name + LINK_SUFFIX
            links[name].set("name", name + LINK_SUFFIX)
        if self.renamed:
            for joint in self.joints.values():
                for role in ("parent", "child"):
                    element = joint.find(role)
                    if element.get("link") in self.renamed:
                        element.set("link", self.renamed[element.get("link")])
        roots = [name for name in links if name not in parent_of]
        if len(roots) != 1:
            raise ModelError(f"{source}: the links must form one tree with one root; roots found: {roots or 'none'} "
                             f"(a kinematic loop or disconnected links)")
        grounded = set(roots)  # links whose walk up ends at the root: each link is walked once
        for child in parent_of:  # a cycle detached from the root shows as a walk that never ends there
            path, seen, link = [], set(), child
            while link not in grounded:
                if link in seen:
                    raise ModelError(f"{source}: links {sorted(seen)} form a kinematic loop")
                seen.add(link)
                path.append(link)
                link = parent_of[link][1]
            grounded.update(path)
        depth = _deepest(parent_of)
        if depth > MAX_DEPTH:
            raise ModelError(f"{source}: the links form a chain {depth} joints deep; at most {MAX_DEPTH} are loaded "
                             f"(Pinocchio's URDF parser recurses once a joint and would overflow its stack)")
        self.text = ET.tostring(root, encoding="unicode")

    def limit(self, joint: str) -> tuple[float, float, float, float]:
        """``(lower, upper, velocity, effort)`` of a joint as written; unbounded where not stated."""
        element, kind = self.joints[joint], self.kinds[joint]
        limit = element.find("limit")
        where = f"joint {joint!r} <limit>"
        if limit is None:
            return -math.inf, math.inf, math.inf, math.inf
        lower = _float_attribute(limit, "lower", 0.0, where)
        upper = _float_attribute(limit, "upper", 0.0, where)
        if kind == "continuous" or lower == upper:  # both omitted (URDF's default 0) or written as 0: no limit
            lower, upper = -math.inf, math.inf
        elif lower > upper:
            raise ModelError(f"{where}: lower {lower} is above upper {upper}")
        velocity = _float_attribute(limit, "velocity", math.inf, where)
        effort = _float_attribute(limit, "effort", math.inf, where)
        # URDF writers put 0 where they mean "not stated" (wheels, passive joints): no limit.
        return lower, upper, velocity if velocity > 0 else math.inf, effort if effort > 0 else math.inf

    def dynamics(self, joint: str) -> tuple[float, float]:
        """``(damping, friction)`` of ``<dynamics>``: viscous [N m s/rad] and Coulomb [N m]."""
        element = self.joints[joint].find("dynamics")
        if element is None:
            return 0.0, 0.0
        where = f"joint {joint!r} <dynamics>"
        values = _float_attribute(element, "damping", 0.0, where), _float_attribute(element, "friction", 0.0, where)
        if not all(math.isfinite(v) and v >= 0.0 for v in values):
            raise ModelError(f"{where}: damping and friction must be finite and non-negative, got {values}")
        return values


def _nonnegative_map(values, joints, what: str, default=None) -> np.ndarray:
    out = np.zeros(len(joints)) if default is None else np.array(default, dtype=float)
    for name, value in dict(values or {}).items():
        if name not in joints:
            raise ModelError(f"{what}: unknown joint {name!r}; the arm's joints are {list(joints)}")
        value = float(value)
        if not math.isfinite(value) or value < 0.0:
            raise ModelError(f"{what}[{name!r}] must be finite and non-negative, got {value}")
        out[joints.index(name)] = value
    return out


class PinocchioArm(Arm):
    """An arm whose rigid-body dynamics come from Pinocchio (build it with :func:`load_urdf`).

    ``Gamma`` is the diagonal viscous ``friction``; ``armature`` is added to the diagonal of ``M``
    by Pinocchio itself; ``coulomb`` is Coulomb friction that plants apply and the law's model
    leaves out (see :attr:`Arm.coulomb`). The Pinocchio ``Data`` is private scratch space: one
    arm serves one thread.

    Parameters
    ----------
    model : pinocchio.Model
        The reduced model (one single-DOF joint per ``q`` entry), gravity and armature set.
    passive : sequence of int
        Indices of the passive joints.
    tip : str
        Name of the tip frame in ``model``.
    friction : (n,) array_like
        Viscous friction per joint [N m s/rad or N s/m].
    source : str
        Where the model came from (a file name), for messages.
    payload : float
        Point mass at the tip [kg] already added to ``model``.
    limits : JointLimits, optional
        Position, velocity and effort limits (default: none).
    coulomb : (n,) array_like, optional
        Coulomb friction per joint [N m or N] (default: none).
    locked : dict, optional
        Joints locked out of the URDF's tree and their positions, for the record.
    dynamics : {"compiled", "pinocchio"}
        Where ``M``, ``b``, the tip's kinematics and the forward dynamics come from: the compiled
        recursions of :mod:`passivearm.models.tree` (the default; models with joints they do not
        know fall back to Pinocchio), or a Pinocchio call for each (the reference). Both agree to
        round-off (``tests/test_tree.py``).
    """

    def __init__(self, model: pin.Model, *, passive, tip: str, friction, source: str = "<model>", payload: float = 0.0,
                 limits: JointLimits | None = None, coulomb=None, locked=None, dynamics: str = "compiled"):
        self.payload = float(payload)
        self._model = model
        self._data = model.createData()
        self._regressor_data = None
        self.source = source
        self.joints = tuple(model.names[1:])
        self._revolute = tuple("P" not in joint.shortname().replace("JointModel", "")[:1] for joint in model.joints[1:])
        self.passive = tuple(sorted(passive))
        self.tip = tip
        self._tip_id = _frame_id(model, tip)
        self._friction = np.asarray(friction, dtype=float)
        self._coulomb = np.zeros(model.nv) if coulomb is None else np.asarray(coulomb, dtype=float)
        self._limits = limits if limits is not None else JointLimits.unbounded(model.nv)
        self._locked = dict(locked or {})
        self._has_friction = bool(np.any(self._friction))
        self._zero = np.zeros(model.nv)
        self._gravity = np.array(model.gravity.linear)
        M = pin.crba(model, self._data, pin.neutral(model) + 0.3)
        self._crba_full = bool(np.allclose(M, M.T))
        if dynamics not in ("compiled", "pinocchio"):
            raise ModelError(f"dynamics must be 'compiled' or 'pinocchio', got {dynamics!r}")
        self._tree = None
        if dynamics == "compiled":
            from . import tree  # numba: imported when a compiled arm is first made

            arrays = tree.tree_arrays(model, self._tip_id, self._friction)
            if arrays is not None:
                self._tree = tree.CompiledTree(*arrays)
                self._kernels = tree
                self._all_free = np.ones(model.nv, dtype=np.int64)

    @property
    def dynamics(self) -> str:
        """``"compiled"`` or ``"pinocchio"``: where the dynamics come from (see the class)."""
        return "pinocchio" if self._tree is None else "compiled"

    @property
    def tree(self):
        return self._tree

    def with_dynamics(self, dynamics: str) -> PinocchioArm:
        """The same arm with its dynamics from the compiled kernels or from Pinocchio (the model is shared).

        Parameters
        ----------
        dynamics : {"compiled", "pinocchio"}

        Returns
        -------
        PinocchioArm

        Raises
        ------
        ModelError
            Another name.
        """
        return PinocchioArm(self._model, passive=self.passive, tip=self.tip, friction=self._friction, source=self.source,
                            payload=self.payload, limits=self._limits, coulomb=self._coulomb, locked=self._locked,
                            dynamics=dynamics)

    @property
    def revolute(self) -> tuple[bool, ...]:
        return self._revolute

    @property
    def pinocchio_model(self) -> pin.Model:
        """The underlying Pinocchio model (a copy would be safer to change)."""
        return self._model

    @property
    def tip_frame_id(self) -> int:
        """Index of the tip frame in :attr:`pinocchio_model`."""
        return self._tip_id

    @property
    def gravity(self) -> np.ndarray:
        """Gravity vector in the base frame [m/s^2]."""
        return self._gravity.copy()

    @property
    def friction(self) -> np.ndarray:
        """Viscous friction per joint [N m s/rad or N s/m]."""
        return self._friction.copy()

    @property
    def coulomb(self) -> np.ndarray:
        return self._coulomb.copy()

    @property
    def limits(self) -> JointLimits:
        return self._limits

    @property
    def locked(self) -> dict:
        """Joints of the URDF that are not joints of the arm, and the positions they are locked at [rad or m]."""
        return dict(self._locked)

    def _full(self, M: np.ndarray) -> np.ndarray:
        if self._crba_full:
            return M if M.flags.owndata else M.copy()
        upper = np.triu(M)
        return upper + np.triu(upper, 1).T

    def mass_matrix(self, q) -> np.ndarray:
        q = finite_shaped(q, self.n, "q")
        if self._tree is not None:
            return self._kernels.mass_matrix(*self._tree.arrays, q)
        return self._full(pin.crba(self._model, self._data, q))

    def bias(self, q, qd) -> np.ndarray:
        q, qd = finite_shaped(q, self.n, "q"), finite_shaped(qd, self.n, "qd")
        if self._tree is not None:
            return self._kernels.inverse_dynamics(*self._tree.arrays, q, qd, self._zero)
        return pin.nle(self._model, self._data, q, qd) + self._friction * qd

    def tip_position(self, q) -> np.ndarray:
        if self._tree is not None:
            return self.tip_state(q)[0]
        pin.framesForwardKinematics(self._model, self._data, finite_shaped(q, self.n, "q"))
        return self._data.oMf[self._tip_id].translation.copy()

    def tip_rotation(self, q) -> np.ndarray:
        if self._tree is not None:
            return self.tip_state(q)[1]
        pin.framesForwardKinematics(self._model, self._data, finite_shaped(q, self.n, "q"))
        return self._data.oMf[self._tip_id].rotation.copy()

    def tip_spatial_jacobian(self, q) -> np.ndarray:
        if self._tree is not None:
            return self.tip_state(q)[2]
        J = pin.computeFrameJacobian(self._model, self._data, finite_shaped(q, self.n, "q"), self._tip_id,
                                     pin.LOCAL_WORLD_ALIGNED)
        return np.array(J).reshape(6, self._model.nv)  # a copy; (6, 1) for a one-joint arm (eigenpy gives (6,))

    def tip_state(self, q) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        if self._tree is None:
            return super().tip_state(q)
        P, I, R, V = self._tree.arrays[:4]
        return self._kernels.tip_state(P, I, R, V, finite_shaped(q, self.n, "q"))

    def tip_series(self, q) -> tuple[dict, dict]:
        if self._tree is None:
            return super().tip_series(q)
        P, I, R, V = self._tree.arrays[:4]
        q = np.ascontiguousarray(q, dtype=float)
        if q.ndim != 2 or q.shape[1] != self.n:
            raise ConfigurationError(f"q must have shape (N, {self.n}), got shape {q.shape}")
        positions, rotations = self._kernels.tip_poses(P, I, R, V, q)
        vectors = np.array([pin.log3(rotation) for rotation in rotations]).reshape(-1, 3)  # rotations of the FK
        return ({"x": positions[:, 0], "y": positions[:, 1], "z": positions[:, 2]},
                {"rx": vectors[:, 0], "ry": vectors[:, 1], "rz": vectors[:, 2]})

    def tip_spatial_jdot_qd(self, q, qd) -> np.ndarray:
        q, qd = finite_shaped(q, self.n, "q"), finite_shaped(qd, self.n, "qd")
        if self._tree is not None:
            return self.terms(q, qd).Jdqd
        pin.forwardKinematics(self._model, self._data, q, qd, self._zero)
        acc = pin.getFrameClassicalAcceleration(self._model, self._data, self._tip_id, pin.LOCAL_WORLD_ALIGNED)
        return np.concatenate([acc.linear, acc.angular])

    def terms(self, q, qd) -> Terms:
        q, qd = finite_shaped(q, self.n, "q"), finite_shaped(qd, self.n, "qd")
        if self._tree is not None:
            return Terms(*self._kernels.terms(*self._tree.arrays, q, qd))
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
        Jdqd = pin.getFrameClassicalAcceleration(model, data, self._tip_id, pin.LOCAL_WORLD_ALIGNED).vector
        pin.computeJointJacobians(model, data)
        J = pin.getFrameJacobian(model, data, self._tip_id, pin.LOCAL_WORLD_ALIGNED)
        if J.ndim == 1:  # eigenpy gives a one-joint arm's (6, 1) Jacobian as a (6,) vector
            J = J.reshape(6, 1)
        return Terms(M, b, J, Jdqd)

    def joint_positions(self, q) -> np.ndarray:
        """Base, every joint origin (base to tip) and the tip.

        Parameters
        ----------
        q : (n,) array_like
            Joint positions [rad or m], in the order of ``joints``.

        Returns
        -------
        (n + 2, 3) ndarray
            [m].
        """
        pin.framesForwardKinematics(self._model, self._data, np.asarray(q, dtype=float))
        joints = [self._data.oMi[j].translation for j in range(1, self._model.njoints)]
        return np.vstack([np.zeros(3), *joints, self._data.oMf[self._tip_id].translation])

    def payload_regressor(self, q, qd, qdd) -> np.ndarray:
        """Torques per kilogram of tip payload, from Pinocchio's joint-torque regressor.

        Parameters
        ----------
        q : (n,) array_like
            Joint positions [rad or m], in the order of ``joints``.
        qd : (n,) array_like
            Joint velocities [rad/s or m/s].
        qdd : (n,) array_like
            Joint accelerations [rad/s^2 or m/s^2].

        Returns
        -------
        (n,) ndarray
            [N m / kg or N / kg].
        """
        model = self._model
        if self._regressor_data is None:  # its own scratch (made on first use): self._data keeps its kinematics
            self._regressor_data = model.createData()
        frame = model.frames[self._tip_id]
        joint = frame.parentJoint
        unit = pin.Inertia(1.0, frame.placement.translation.copy(), np.zeros((3, 3))).toDynamicParameters()
        Y = pin.computeJointTorqueRegressor(model, self._regressor_data, np.asarray(q, dtype=float),
                                            np.asarray(qd, dtype=float), np.asarray(qdd, dtype=float))
        return Y[:, 10 * (joint - 1): 10 * joint] @ unit

    def potential_energy(self, q) -> float:
        return float(pin.computePotentialEnergy(self._model, self._data, np.asarray(q, dtype=float)))

    def forward_dynamics(self, q, qd, u, held=()) -> np.ndarray:
        q, qd, u = finite_shaped(q, self.n, "q"), finite_shaped(qd, self.n, "qd"), finite_shaped(u, self.n, "u")
        if self._tree is not None:
            free = self._all_free
            if held:
                free = free.copy()
                free[list(held)] = 0
            return self._kernels.forward_dynamics(*self._tree.arrays, q, qd, u, free)
        if held:
            return super().forward_dynamics(q, qd, u, held)
        tau = u - self._friction * qd
        return pin.aba(self._model, self._data, q, qd, tau).copy()

    def with_payload(self, mass: float) -> PinocchioArm:
        mass = float(mass)
        if not math.isfinite(mass) or mass < 0.0:
            raise ModelError(f"payload mass must be finite and non-negative, got {mass}")
        model = self._model.copy()
        frame = model.frames[self._tip_id]
        point = pin.Inertia(mass, frame.placement.translation.copy(), np.zeros((3, 3)))
        model.inertias[frame.parentJoint] = model.inertias[frame.parentJoint] + point
        return PinocchioArm(model, passive=self.passive, tip=self.tip, friction=self._friction, source=self.source,
                            payload=self.payload + mass, limits=self._limits, coulomb=self._coulomb,
                            locked=self._locked, dynamics=self.dynamics)

    def scaled(self, factor: float) -> PinocchioArm:
        """The same arm with every dynamic parameter times ``factor``: link masses and rotational
        inertias, armature, viscous friction and the payload (a model error of ``factor - 1``; the
        kinematics and limits as they are), as :meth:`TwoLinkArm.scaled` scales the seed's.

        Parameters
        ----------
        factor : float
            Positive.

        Returns
        -------
        PinocchioArm
        """
        factor = float(factor)
        if not (math.isfinite(factor) and factor > 0.0):
            raise ModelError(f"factor must be positive and finite, got {factor}")
        model = self._model.copy()
        for joint in range(1, model.njoints):
            inertia = model.inertias[joint]
            model.inertias[joint] = pin.Inertia(inertia.mass * factor, inertia.lever.copy(), inertia.inertia * factor)
        model.armature = model.armature * factor
        return PinocchioArm(model, passive=self.passive, tip=self.tip, friction=self._friction * factor,
                            source=self.source, payload=self.payload * factor, limits=self._limits,
                            coulomb=self._coulomb, locked=self._locked, dynamics=self.dynamics)

    def with_limits(self, overrides) -> PinocchioArm:
        """The same arm with some limits replaced (the model itself is shared, not copied).

        Parameters
        ----------
        overrides : dict
            ``{joint name: {"lower" | "upper" | "velocity" | "effort": value}}`` in SI units
            (:meth:`JointLimits.replace`).

        Returns
        -------
        PinocchioArm

        Raises
        ------
        ModelError
            An unknown joint or key, or a value out of range.
        """
        return PinocchioArm(self._model, passive=self.passive, tip=self.tip, friction=self._friction, source=self.source,
                            payload=self.payload, limits=self._limits.replace(self.joints, overrides),
                            coulomb=self._coulomb, locked=self._locked, dynamics=self.dynamics)

    def with_model(self, model: pin.Model) -> PinocchioArm:
        """The same arm (joints, tip, friction, limits, payload) on another Pinocchio model of the
        same joints, e.g. with some link inertias changed
        (:func:`passivearm.models.mujoco_model.balance_inertia`).

        Parameters
        ----------
        model : pinocchio.Model

        Returns
        -------
        PinocchioArm
        """
        if not isinstance(model, pin.Model) or tuple(model.names[1:]) != self.joints:
            raise ModelError(f"with_model needs a Pinocchio model of the joints {list(self.joints)}")
        return PinocchioArm(model, passive=self.passive, tip=self.tip, friction=self._friction, source=self.source,
                            payload=self.payload, limits=self._limits, coulomb=self._coulomb, locked=self._locked,
                            dynamics=self.dynamics)

    def __repr__(self) -> str:
        return f"PinocchioArm({self.source!r}, joints={self.joints}, passive={self.passive}, tip={self.tip!r})"


#: The deepest chain of joints a URDF may have (Pinocchio's parser crashes near 5,000).
MAX_DEPTH = 1000


def _deepest(parent_of: dict) -> int:
    """The largest number of joints from the root to a link (each link's depth computed once)."""
    depth = {}
    for link in parent_of:
        path = []
        while link in parent_of and link not in depth:
            path.append(link)
            link = parent_of[link][1]
        base = depth.get(link, 0)
        for offset, item in enumerate(reversed(path), start=1):
            depth[item] = base + offset
    return max(depth.values(), default=0)


def _frame_id(model: pin.Model, name: str) -> int:
    """The frame called ``name``; where a link and a joint share the name, the link's (BODY) frame."""
    matches = [i for i, frame in enumerate(model.frames) if frame.name == name]
    if not matches:
        raise ModelError(f"unknown tip frame {name!r}; the model's frames are {[f.name for f in model.frames]}")
    bodies = [i for i in matches if model.frames[i].type == pin.FrameType.BODY]
    return (bodies or matches)[0]


def _chain(model: pin.Model, frame: int) -> list[int]:
    """Joint indices from the base to the joint that moves ``frame``, base first."""
    joint, chain = model.frames[frame].parentJoint, []
    while joint > 0:
        chain.append(joint)
        joint = model.parents[joint]
    return chain[::-1]


def load_urdf(
    path,
    passive,
    tip: str,
    *,
    friction=None,
    coulomb=None,
    armature=None,
    gravity=(0.0, 0.0, -9.81),
    lock=None,
    limits=None,
    allow_underactuated: bool = False,
    dynamics: str = "compiled",
) -> PinocchioArm:
    """Load an arm from a URDF as its maker ships it, on Pinocchio.

    Only the top-level ``<link>`` and ``<joint>`` elements are read: ``<transmission>``,
    ``<gazebo>``, ``<ros2_control>`` and other extensions are ignored, and so are meshes (no
    dynamics depends on them). The arm is the chain of joints from the base to ``tip``; every
    other joint (grippers, fingers, mimic joints, other branches) is locked -- Pinocchio's
    reduced model -- at its ``lock`` value or at zero, its links' mass staying in the model.

    Parameters
    ----------
    path : str or os.PathLike
        URDF file. Revolute, continuous and prismatic joints may be joints of the arm; fixed
        joints are merged by Pinocchio; continuous joints become revolute joints without
        position limits.
    passive : sequence of str
        Names of the passive joints (brake and encoder, no actuator).
    tip : str
        Any frame of the model (a link, a fixed joint, a joint) whose origin is the tip. Where a
        link and a joint share the name, the link's frame is meant.
    friction : dict of str to float, optional
        Viscous friction ``Gamma`` per joint [N m s/rad or N s/m]; default the URDF's
        ``<dynamics damping>``.
    coulomb : dict of str to float, optional
        Coulomb friction per joint [N m or N]; default the URDF's ``<dynamics friction>``. The
        plants apply it; the coupling law's model leaves it out (it is not known that well).
    armature : dict of str to float, optional
        Reflected rotor inertia per joint [kg m^2 or kg], added to the diagonal of ``M``.
    gravity : (3,) array_like
        Gravity in the base frame [m/s^2].
    lock : dict of str to float, optional
        Positions [rad or m] at which to lock joints that are not joints of the arm (default
        zero). A joint of the chain may be locked too; it then leaves the arm.
    limits : dict of str to dict, optional
        ``{joint: {"lower": .., "upper": .., "velocity": .., "effort": ..}}``, overriding the
        URDF's ``<limit>`` (see :class:`~passivearm.models.limits.JointLimits`). A ``velocity``
        or ``effort`` of 0 in the URDF means "not stated" and becomes ``inf``.
    allow_underactuated : bool
        Accept more passive joints than actuators (r < n/2). Such an arm can only be moved by
        releasing brakes a group at a time (seed, end of section 2.2).
    dynamics : {"compiled", "pinocchio"}
        The compiled recursions of :mod:`passivearm.models.tree` (default) or Pinocchio's own
        calls for ``M``, ``b``, the tip and the forward dynamics (see :class:`PinocchioArm`).

    Returns
    -------
    PinocchioArm
        ``arm.joints`` lists the chain's joints only, base first; ``arm.locked`` the others.

    Raises
    ------
    FileNotFoundError
        If ``path`` does not exist.
    ModelError
        Unknown joint or frame names, unsupported joint types on the chain, mimic joints on the
        chain, a kinematic loop or a link with two parents, a non-finite or negative mass, an
        inertia that is not positive semi-definite, r < n/2, bad parameters.

    Examples
    --------
    >>> import pathlib, tempfile
    >>> from passivearm.models.chain import EXAMPLE_ARMS
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "planar3.urdf"
    >>> _ = path.write_text(EXAMPLE_ARMS["planar3.urdf"])
    >>> arm = load_urdf(path, passive=["elbow"], tip="tool")
    >>> arm.joints, arm.passive, arm.limits.effort.tolist()
    (('shoulder', 'elbow', 'wrist'), (1,), [100.0, 100.0, 100.0])
    """
    if not isinstance(path, (str, bytes, os.PathLike)):
        raise TypeError(f"path must be a file name, got {type(path).__name__}")
    path = os.fspath(path)
    if os.path.isdir(path):
        raise ModelError(f"{path}: a folder, not a URDF file")
    if not os.path.isfile(path):
        raise FileNotFoundError(f"URDF file not found: {path}")
    try:
        with open(path, encoding="utf-8") as handle:
            text = handle.read()
    except UnicodeDecodeError as exc:
        raise ModelError(f"{path}: not a text (UTF-8) URDF file (byte {exc.start})") from None
    from .xacro_files import is_xacro

    if is_xacro(path):
        raise ModelError(f"{path}: a xacro file, not a URDF; passivearm.load_arm expands it (xacro_args=, packages=)")
    return urdf_arm(text, path, passive, tip, friction=friction, coulomb=coulomb, armature=armature, gravity=gravity,
                    lock=lock, limits=limits, allow_underactuated=allow_underactuated, dynamics=dynamics)


def urdf_arm(text: str, path: str, passive, tip: str, *, friction=None, coulomb=None, armature=None,
             gravity=(0.0, 0.0, -9.81), lock=None, limits=None, allow_underactuated: bool = False,
             dynamics: str = "compiled") -> PinocchioArm:
    """:func:`load_urdf` of a URDF's text (an expanded xacro file, say); ``path`` names its source
    in messages and in ``arm.source``."""
    tree = _Tree(text, path)
    try:
        full = pin.buildModelFromXML(tree.text)
    except (RuntimeError, ValueError) as exc:
        raise ModelError(f"{path}: Pinocchio could not build a model ({exc})") from None
    if not isinstance(tip, str):
        raise ModelError(f"tip must be a frame name, got {tip!r}")
    tip_frame = tree.renamed.get(tip, tip)
    chain = _chain(full, _frame_id(full, tip_frame))
    lock = dict(lock or {})
    for name, value in lock.items():
        if name not in tree.joints or not full.existJointName(name):
            raise ModelError(f"lock: unknown joint {name!r}; the URDF's movable joints are {list(full.names[1:])}")
        if not (isinstance(value, (int, float)) and math.isfinite(value)):
            raise ModelError(f"lock[{name!r}] must be a finite number [rad or m], got {value!r}")
    arm_joints = [j for j in chain if full.names[j] not in lock]
    for j in arm_joints:
        name, kind = full.names[j], tree.kinds[full.names[j]]
        if kind not in _CHAIN_TYPES:
            raise ModelError(f"{path}: joint {name!r} on the chain to {tip!r} has type {kind!r}; the arm's joints must be "
                             f"revolute, continuous or prismatic (lock it to leave it out)")
        if tree.joints[name].find("mimic") is not None:
            raise ModelError(f"{path}: joint {name!r} on the chain to {tip!r} is a mimic joint, which the coupling law "
                             f"cannot use (lock it to leave it out)")
    if not arm_joints:
        raise ModelError(f"{path}: no movable joint on the chain from the base to {tip!r}")
    locked = {full.names[j]: float(lock.get(full.names[j], 0.0)) for j in range(1, full.njoints) if j not in arm_joints}
    reference = pin.neutral(full)
    for name, value in locked.items():
        joint = full.joints[full.getJointId(name)]
        if joint.nq == 1:
            reference[joint.idx_q] = value
        elif name in lock:
            raise ModelError(f"lock[{name!r}]: joint {name!r} has {joint.nq} coordinates; only 1-DOF joints take a value")
    to_lock = [full.getJointId(name) for name in locked]
    model = pin.buildReducedModel(full, to_lock, reference) if to_lock else full
    for joint in model.joints[1:]:
        if joint.nq != 1 or joint.nv != 1:
            raise ModelError(f"{path}: joint {joint.shortname()} has nq={joint.nq}, nv={joint.nv}; only 1-DOF joints are supported")
    joints = list(model.names[1:])
    if isinstance(passive, str):
        passive = [passive]
    indices = []
    for name in passive:
        if name not in joints:
            raise ModelError(f"unknown passive joint {name!r}; the arm's joints (base to {tip!r}) are {joints}")
        indices.append(joints.index(name))
    if len(set(indices)) != len(indices):
        raise ModelError(f"passive joints listed twice: {list(passive)}")
    if not allow_underactuated:
        check_passive_count(len(joints), indices)
    model.armature = _nonnegative_map(armature, joints, "armature")
    urdf_dynamics = [tree.dynamics(name) for name in joints]
    viscous = _nonnegative_map(friction, joints, "friction", default=[d for d, _ in urdf_dynamics])
    dry = _nonnegative_map(coulomb, joints, "coulomb", default=[c for _, c in urdf_dynamics])
    bounds = np.array([tree.limit(name) for name in joints]).T
    joint_limits = JointLimits(*bounds).replace(joints, limits)
    try:
        g = _checks.vector(gravity, 3, "gravity")
    except ConfigurationError:
        raise ModelError(f"gravity must be 3 finite real numbers [m/s^2], got {gravity!r}") from None
    model.gravity = pin.Motion(np.concatenate([g, np.zeros(3)]))
    _check_inertia(model, joints, joint_limits, path)
    return PinocchioArm(model, passive=indices, tip=tip_frame, friction=viscous, source=path, limits=joint_limits,
                        coulomb=dry, locked=locked, dynamics=dynamics)


#: A joint whose inertia (the diagonal of M, armature included) is below this share of the
#: largest joint's at every posture tried has nothing to move: its row of M is zero.
_NO_INERTIA = 1e-12


def _check_inertia(model: pin.Model, joints, limits: JointLimits, source: str) -> None:
    """ModelError unless every joint of the arm moves something with inertia: an arm without any
    (no ``<inertial>`` in the file) would make every state a dynamic singular point, and a joint
    about which nothing has inertia (point masses on its axis) a zero row of M, which the compiled
    dynamics give as round-off and Pinocchio as zero."""
    data = model.createData()
    rng = np.random.default_rng(0)
    postures = [np.clip(np.zeros(model.nq), limits.lower, limits.upper)]
    postures += [np.clip(rng.uniform(-1.5, 1.5, model.nq), limits.lower, limits.upper) for _ in range(2)]
    diagonal = np.max([np.diag(pin.crba(model, data, q)) for q in postures], axis=0)
    largest = float(np.max(diagonal)) if diagonal.size else 0.0
    if not largest > 0.0:
        raise ModelError(f"{source}: nothing on the arm's chain has inertia (no <inertial> with a mass or inertia); "
                         f"every state would be a dynamic singular point")
    empty = [name for name, value in zip(joints, diagonal) if value <= _NO_INERTIA * largest]
    if empty:
        raise ModelError(f"{source}: nothing has inertia about joint(s) {empty} (the links they move are massless, or "
                         f"point masses on their axes): their rows of M are zero; add <inertial> to those links or "
                         f"armature= on the joints")
