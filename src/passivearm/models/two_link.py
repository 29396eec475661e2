"""The seed's two-link horizontal arm in closed form (eqs. 17-19, Table 1)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from ..errors import ModelError, UnreachableError
from .base import Arm, Terms
from .limits import JointLimits


@dataclasses.dataclass(frozen=True)
class TwoLinkArm(Arm):
    """Two-link horizontal arm: joint 1 ``phi`` active, joint 2 ``psi`` passive.

    Both links are uniform rods of length ``L``; the motor adds inertia ``JM`` and viscous
    friction ``D1`` to joint 1. ``payload`` is a point mass at the tip, added exactly to ``M``
    and ``h``; with ``payload=0`` the model is the seed's eq. (17), the tip eq. (18) and its
    Jacobian eq. (19). The arm moves in the horizontal plane, so there is no gravity term.

    Parameters
    ----------
    m1, m2 : float
        Link masses [kg] (Table 1: 2.0 and 1.0).
    L : float
        Length of both links [m] (Table 1: 0.3).
    D1 : float
        Viscous friction of the actuator [N m s/rad] (Table 1: 2.2).
    JM : float
        Moment of inertia of the actuator [kg m^2] (Table 1: 0.24).
    payload : float
        Point mass at the tip [kg].
    D2 : float
        Viscous friction of the passive joint [N m s/rad]; zero in the seed.
    effort : float
        Torque limit of the motor [N m] (``inf`` for an unlimited one). The seed gives none;
        20 N m is our assumption for its harmonic-drive motor (README, realistic variant).

    Examples
    --------
    >>> arm = TwoLinkArm()
    >>> arm.joints, arm.passive, arm.active
    (('phi', 'psi'), (1,), (0,))
    """

    m1: float = 2.0
    m2: float = 1.0
    L: float = 0.3
    D1: float = 2.2
    JM: float = 0.24
    payload: float = 0.0
    D2: float = 0.0
    effort: float = 20.0

    joints = ("phi", "psi")
    passive = (1,)

    def __post_init__(self):
        for name in ("m1", "m2", "L", "D1", "JM", "payload", "D2", "effort"):
            value = getattr(self, name)
            try:
                value = float(value)
            except (TypeError, ValueError):
                raise ModelError(f"TwoLinkArm: {name} must be a number, got {value!r}") from None
            if name == "effort" and not value > 0.0:
                raise ModelError(f"TwoLinkArm: effort must be positive [N m], got {value}")
            if not math.isfinite(value) and name != "effort":
                raise ModelError(f"TwoLinkArm: {name} must be finite, got {value}")
            if name in ("m1", "m2", "L") and value <= 0.0:
                raise ModelError(f"TwoLinkArm: {name} must be positive, got {value}")
            if value < 0.0:
                raise ModelError(f"TwoLinkArm: {name} must be non-negative, got {value}")
            object.__setattr__(self, name, value)
        L2 = self.L * self.L
        # M11 = A + 2 k cos(psi), M12 = B + k cos(psi), M22 = B; h uses the same k (eq. 17 + tip mass).
        object.__setattr__(self, "_A", L2 * (self.m1 / 3 + 4 * self.m2 / 3 + 2 * self.payload) + self.JM)
        object.__setattr__(self, "_B", L2 * (self.m2 / 3 + self.payload))
        object.__setattr__(self, "_k", L2 * (self.m2 / 2 + self.payload))
        object.__setattr__(self, "_consts", (self._A, self._B, self._k, self.L, self.D1, self.D2))

    @property
    def constants(self) -> tuple[float, float, float, float, float, float]:
        """``(A, B, k, L, D1, D2)`` of eq. (17) with the tip payload: ``M11 = A + 2 k cos(psi)``,
        ``M12 = B + k cos(psi)``, ``M22 = B``, ``h`` with the same ``k``. The inlined scalar kernels
        (the coupling law's, the native plant's) read them here."""
        return self._consts

    @property
    def limits(self) -> JointLimits:
        """No position or velocity limits (the seed's joints turn freely); the motor's ``effort`` on phi."""
        inf = math.inf
        return JointLimits((-inf, -inf), (inf, inf), (inf, inf), (self.effort, inf))

    # -- scalar kernel: the fast path used by the coupling law and the native simulator ---------
    def scalar_terms(self, phi: float, psi: float, dphi: float, dpsi: float):
        """All terms as floats: ``(M11, M12, M22, b1, b2, J00, J01, J10, J11, jx, jy)``.

        ``J`` is eq. (19) and ``(jx, jy)`` is ``Jdot qd`` of the tip.
        """
        k = self._k
        c, s = math.cos(psi), math.sin(psi)
        M12 = self._B + k * c
        b1 = -k * s * dpsi * (2.0 * dphi + dpsi) + self.D1 * dphi
        b2 = k * s * dphi * dphi + self.D2 * dpsi
        L = self.L
        c1, s1 = math.cos(phi), math.sin(phi)
        c12, s12 = math.cos(phi + psi), math.sin(phi + psi)
        w = dphi + dpsi
        return (
            self._A + 2.0 * k * c, M12, self._B, b1, b2,
            -L * (s1 + s12), -L * s12, L * (c1 + c12), L * c12,
            -L * (c1 * dphi * dphi + c12 * w * w), -L * (s1 * dphi * dphi + s12 * w * w),
        )

    # -- the Arm interface -------------------------------------------------------------------
    def mass_matrix(self, q) -> np.ndarray:
        c = math.cos(float(q[1]))
        M12 = self._B + self._k * c
        return np.array([[self._A + 2.0 * self._k * c, M12], [M12, self._B]])

    def bias(self, q, qd) -> np.ndarray:
        s = math.sin(float(q[1]))
        dphi, dpsi = float(qd[0]), float(qd[1])
        return np.array([
            -self._k * s * dpsi * (2.0 * dphi + dpsi) + self.D1 * dphi,
            self._k * s * dphi * dphi + self.D2 * dpsi,
        ])

    def tip_position(self, q) -> np.ndarray:
        phi, psi = float(q[0]), float(q[1])
        L = self.L
        return np.array([L * math.cos(phi) + L * math.cos(phi + psi), L * math.sin(phi) + L * math.sin(phi + psi), 0.0])

    def tip_rotation(self, q) -> np.ndarray:
        """Rotation about z by the link 2 angle ``phi + psi`` (the arm is planar)."""
        angle = float(q[0]) + float(q[1])
        c, s = math.cos(angle), math.sin(angle)
        return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])

    def tip_rotation_vector(self, q) -> np.ndarray:
        """``(0, 0, phi + psi)``: ``"rz"`` is the tip's absolute angle exactly, not wrapped."""
        return np.array([0.0, 0.0, float(q[0]) + float(q[1])])

    def tip_spatial_jacobian(self, q) -> np.ndarray:
        t = self.scalar_terms(float(q[0]), float(q[1]), 0.0, 0.0)
        return np.array([[t[5], t[6]], [t[7], t[8]], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [1.0, 1.0]])

    def tip_spatial_jdot_qd(self, q, qd) -> np.ndarray:
        t = self.scalar_terms(float(q[0]), float(q[1]), float(qd[0]), float(qd[1]))
        return np.array([t[9], t[10], 0.0, 0.0, 0.0, 0.0])

    def terms(self, q, qd):
        t = self.scalar_terms(float(q[0]), float(q[1]), float(qd[0]), float(qd[1]))
        return Terms(
            np.array([[t[0], t[1]], [t[1], t[2]]]), np.array([t[3], t[4]]),
            np.array([[t[5], t[6]], [t[7], t[8]], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [1.0, 1.0]]),
            np.array([t[9], t[10], 0.0, 0.0, 0.0, 0.0]),
        )

    def closed_form_ik(self, names, target, elbow: str = "down"):
        """The tip at ``target = (x, y)`` [m] by eq. (18) and the cosine rule, for ``names == ("x", "y")``;
        None for other sets. ``elbow="down"`` gives psi > 0, ``"up"`` psi < 0.

        Raises
        ------
        UnreachableError
            A target farther from the base than 2 L.
        """
        if tuple(names) != ("x", "y"):
            return None
        x, y = float(target[0]), float(target[1])
        L = self.L
        c = (x * x + y * y - 2.0 * L * L) / (2.0 * L * L)
        if not -1.0 <= c <= 1.0:
            raise UnreachableError(
                f"target (x={x:g}, y={y:g}) m is outside the workspace: the distance from the base "
                f"must lie in [0, {2 * L:g}] m, got {math.hypot(x, y):.4g} m"
            )
        psi = math.acos(c) * (1.0 if elbow == "down" else -1.0)
        phi = math.atan2(y, x) - math.atan2(L * math.sin(psi), L + L * math.cos(psi))
        return np.array([phi, psi])

    def tip_series(self, q) -> tuple[dict, dict]:
        """Tip x, y and rz over a run, vectorised by eq. (18): ``({"x", "y"}, {"rz"})``, each (N,)."""
        q = np.asarray(q, dtype=float)
        L = self.L
        phi, psi = q[:, 0], q[:, 1]
        return ({"x": L * (np.cos(phi) + np.cos(phi + psi)), "y": L * (np.sin(phi) + np.sin(phi + psi))},
                {"rz": phi + psi})

    def singularity_measures(self, phi, psi, controlled: str) -> np.ndarray:
        """Singularity measure (Hadamard ratio of [M_P; J_C], as :func:`passivearm.dynamic_singularity`)
        for ``controlled`` in ``("x", "y", "q:phi", "q:psi")``, on arrays of angles [rad] (eqs. 17, 19).

        Raises
        ------
        ModelError
            Another coordinate name.
        """
        phi, psi = np.broadcast_arrays(np.asarray(phi, dtype=float), np.asarray(psi, dtype=float))
        L = self.L
        M12 = self._B + self._k * np.cos(psi)
        M22 = np.full_like(M12, self._B)
        if controlled == "x":
            j0, j1 = -L * (np.sin(phi) + np.sin(phi + psi)), -L * np.sin(phi + psi)
        elif controlled == "y":
            j0, j1 = L * (np.cos(phi) + np.cos(phi + psi)), L * np.cos(phi + psi)
        elif controlled == "q:phi":
            j0, j1 = np.ones_like(phi), np.zeros_like(phi)
        elif controlled == "q:psi":
            j0, j1 = np.zeros_like(phi), np.ones_like(phi)
        else:
            raise ModelError(f"controlled must be one of 'x', 'y', 'q:phi', 'q:psi', got {controlled!r}")
        det = M12 * j1 - M22 * j0
        row = np.hypot(j0, j1)
        scale = np.hypot(M12, M22) * row
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(row > 1e-12 * L, det / scale, 0.0)  # as passivearm.coupling's zero-row test

    def joint_positions(self, q) -> np.ndarray:
        """Base, elbow (joint psi) and tip [m], shape (3, 3), by eq. (18)."""
        phi = float(q[0])
        L = self.L
        elbow = (L * math.cos(phi), L * math.sin(phi), 0.0)
        return np.array([(0.0, 0.0, 0.0), elbow, self.tip_position(q)])

    def potential_energy(self, q) -> float:
        return 0.0

    def with_payload(self, mass: float) -> TwoLinkArm:
        return dataclasses.replace(self, payload=self.payload + float(mass))

    def scaled(self, factor: float) -> TwoLinkArm:
        """A copy with masses, inertia and friction multiplied by ``factor`` (a model-error study)."""
        return dataclasses.replace(
            self, m1=self.m1 * factor, m2=self.m2 * factor, JM=self.JM * factor,
            D1=self.D1 * factor, D2=self.D2 * factor, payload=self.payload * factor,
        )

    def forward_dynamics(self, q, qd, u, held=()) -> np.ndarray:
        M11, M12, M22, b1, b2 = self.scalar_terms(float(q[0]), float(q[1]), float(qd[0]), float(qd[1]))[:5]
        r1, r2 = float(u[0]) - b1, float(u[1]) - b2
        if not held:
            det = M11 * M22 - M12 * M12
            return np.array([(M22 * r1 - M12 * r2) / det, (M11 * r2 - M12 * r1) / det])
        if len(held) == 2:
            return np.zeros(2)
        if held[0] == 1:
            return np.array([r1 / M11, 0.0])
        return np.array([0.0, r2 / M22])
