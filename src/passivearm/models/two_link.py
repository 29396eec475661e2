"""The seed's two-link horizontal arm in closed form (eqs. 17-19, Table 1)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from .._checks import finite_shaped
from ..errors import ModelError, UnreachableError
from .base import Arm, Terms
from .limits import JointLimits

#: The seed arm's equations on floats, one source for both engines: :class:`TwoLinkKernels` calls
#: these functions in Python, and :mod:`passivearm.sim.compiled` compiles the very same functions
#: (numba's ``register_jitable``) into its whole-run kernel. ``A, B, k`` are eq. (17)'s constants
#: with the tip payload (``M11 = A + 2 k cos psi``, ``M12 = B + k cos psi``, ``M22 = B`` [kg m^2]);
#: ``D1, D2`` viscous friction [N m s/rad]; a coordinate row is its weights ``(sx, sy, sr, e0, e1)``.
FLOAT_KERNELS = ("terms_of", "coordinate_of", "direct_form_of", "accelerations_of", "advance_of")


def terms_of(A, B, k, L, D1, D2, phi, psi, dphi, dpsi):
    """All terms of eqs. (17)-(19) as floats.

    Parameters
    ----------
    A, B, k, L, D1, D2 : float
        The arm's constants (eq. 17).
    phi, psi, dphi, dpsi : float
        The state [rad, rad/s].

    Returns
    -------
    tuple of 11 float
        ``(M11, M12, M22, b1, b2, J00, J01, J10, J11, jx, jy)``: inertia [kg m^2], bias [N m], the
        tip Jacobian of eq. (19) [m/rad] and the tip's ``Jdot qd`` [m/s^2].
    """
    c, s = math.cos(psi), math.sin(psi)
    c1, s1 = math.cos(phi), math.sin(phi)
    c12, s12 = math.cos(phi + psi), math.sin(phi + psi)
    w = dphi + dpsi
    return (
        A + 2.0 * k * c, B + k * c, B,
        -k * s * dpsi * (2.0 * dphi + dpsi) + D1 * dphi, k * s * dphi * dphi + D2 * dpsi,
        -L * (s1 + s12), -L * s12, L * (c1 + c12), L * c12,
        -L * (c1 * dphi * dphi + c12 * w * w), -L * (s1 * dphi * dphi + s12 * w * w),
    )


def coordinate_of(L, sx, sy, sr, e0, e1, phi, psi, dphi, dpsi):
    """Value [m or rad] and rate of one coordinate (eqs. 18-19; ``rz = phi + psi``).

    Parameters
    ----------
    L : float
        Link length [m].
    sx, sy, sr, e0, e1 : float
        The coordinate's weights on x, y, rz, phi and psi.
    phi, psi, dphi, dpsi : float
        Joint angles [rad] and velocities [rad/s].

    Returns
    -------
    value, rate : float
    """
    c1, s1, c12, s12 = math.cos(phi), math.sin(phi), math.cos(phi + psi), math.sin(phi + psi)
    x, y = L * (c1 + c12), L * (s1 + s12)
    w = dphi + dpsi
    xd, yd = -L * (s1 * dphi + s12 * w), L * (c1 * dphi + c12 * w)
    return (sx * x + sy * y + sr * (phi + psi) + e0 * phi + e1 * psi,
            sx * xd + sy * yd + sr * w + e0 * dphi + e1 * dpsi)


def direct_form_of(A, B, k, L, D1, D2, sx, sy, sr, e0, e1, phi, psi, dphi, dpsi, a, zero_row):
    """The coupling law for one controlled coordinate with psi passive (eqs. 12-14 in direct form).

    Parameters
    ----------
    A, B, k, L, D1, D2 : float
        The arm's constants (eq. 17).
    sx, sy, sr, e0, e1 : float
        The controlled coordinate's weights.
    phi, psi, dphi, dpsi : float
        The state [rad, rad/s].
    a : float
        Desired acceleration of the coordinate [m/s^2 or rad/s^2].
    zero_row : float
        A controlled row shorter than this is a coordinate that does not move (measure 0).

    Returns
    -------
    tau, qdd_phi, qdd_psi, measure : float
        NaN accelerations and torque where the measure (Hadamard ratio of ``[M_P; J_C]``) is 0.
    """
    c, s = math.cos(psi), math.sin(psi)
    c1, s1 = math.cos(phi), math.sin(phi)
    c12, s12 = math.cos(phi + psi), math.sin(phi + psi)
    M12 = B + k * c
    # Controlled row J_C (eq. 19, rz = phi + psi) and passive row [M12, M22 = B].
    j0 = L * (sy * (c1 + c12) - sx * (s1 + s12)) + sr + e0
    j1 = L * (sy * c12 - sx * s12) + sr + e1
    det = M12 * j1 - B * j0
    norm = math.hypot(j0, j1)
    scale = math.hypot(M12, B) * norm
    measure = det / scale if norm > zero_row and scale > 0.0 else 0.0
    if measure == 0.0:
        return math.nan, math.nan, math.nan, 0.0
    w = dphi + dpsi
    b2 = k * s * dphi * dphi + D2 * dpsi
    r2 = a + L * (sx * (c1 * dphi * dphi + c12 * w * w) + sy * (s1 * dphi * dphi + s12 * w * w))
    qdd0 = -(b2 * j1 + B * r2) / det
    qdd1 = (M12 * r2 + j0 * b2) / det
    tau = (A + 2.0 * k * c) * qdd0 + M12 * qdd1 - k * s * dpsi * (2.0 * dphi + dpsi) + D1 * dphi
    return tau, qdd0, qdd1, measure


def accelerations_of(A, B, k, D1, D2, psi, dphi, dpsi, u1, u2, held):
    """Joint accelerations of eq. (1) under torques ``(u1, u2)`` [N m]; psi braked if ``held``.

    Parameters
    ----------
    A, B, k, D1, D2 : float
        The arm's constants (eq. 17).
    psi, dphi, dpsi : float
        The state [rad, rad/s] (phi does not enter M or b).
    u1, u2 : float
        Joint torques [N m].
    held : bool

    Returns
    -------
    qdd_phi, qdd_psi : float
        [rad/s^2]; ``qdd_psi`` is 0 when held.
    """
    c, s = math.cos(psi), math.sin(psi)
    r1 = u1 + k * s * dpsi * (2.0 * dphi + dpsi) - D1 * dphi
    M11 = A + 2.0 * k * c
    if held:
        return r1 / M11, 0.0
    r2 = u2 - k * s * dphi * dphi - D2 * dpsi
    M12 = B + k * c
    det = M11 * B - M12 * M12
    return (B * r1 - M12 * r2) / det, (M11 * r2 - M12 * r1) / det


def advance_of(A, B, k, D1, D2, phi, psi, dphi, dpsi, u1, h, substeps, held, coulomb, smoothing):
    """``substeps`` classical RK4 steps of length ``h`` [s] with the motor torque ``u1`` held.

    Parameters
    ----------
    A, B, k, D1, D2 : float
        The arm's constants (eq. 17).
    phi, psi, dphi, dpsi : float
        The state [rad, rad/s].
    u1 : float
        Motor torque [N m].
    h : float
        Step [s].
    substeps : int
    held : bool
        psi braked.
    coulomb : float
        Coulomb friction on psi [N m], as ``-coulomb tanh(dpsi / smoothing)``.
    smoothing : float
        [rad/s].

    Returns
    -------
    phi, psi, dphi, dpsi : float
    """
    for _ in range(substeps):
        a1p, a1s = accelerations_of(A, B, k, D1, D2, psi, dphi, dpsi, u1,
                                    -coulomb * math.tanh(dpsi / smoothing) if coulomb else 0.0, held)
        v2p, v2s = dphi + 0.5 * h * a1p, dpsi + 0.5 * h * a1s
        a2p, a2s = accelerations_of(A, B, k, D1, D2, psi + 0.5 * h * dpsi, v2p, v2s, u1,
                                    -coulomb * math.tanh(v2s / smoothing) if coulomb else 0.0, held)
        v3p, v3s = dphi + 0.5 * h * a2p, dpsi + 0.5 * h * a2s
        a3p, a3s = accelerations_of(A, B, k, D1, D2, psi + 0.5 * h * v2s, v3p, v3s, u1,
                                    -coulomb * math.tanh(v3s / smoothing) if coulomb else 0.0, held)
        v4p, v4s = dphi + h * a3p, dpsi + h * a3s
        a4p, a4s = accelerations_of(A, B, k, D1, D2, psi + h * v3s, v4p, v4s, u1,
                                    -coulomb * math.tanh(v4s / smoothing) if coulomb else 0.0, held)
        phi += h / 6.0 * (dphi + 2.0 * v2p + 2.0 * v3p + v4p)
        psi += h / 6.0 * (dpsi + 2.0 * v2s + 2.0 * v3s + v4s)
        dphi += h / 6.0 * (a1p + 2.0 * a2p + 2.0 * a3p + a4p)
        dpsi = 0.0 if held else dpsi + h / 6.0 * (a1s + 2.0 * a2s + 2.0 * a3s + a4s)
    return phi, psi, dphi, dpsi


class TwoLinkKernels:
    """The seed's arm on floats: eqs. (17)-(19) with the tip payload, written once for every hot path.

    The closed-form arm hands this object out as :attr:`TwoLinkArm.kernels` (the
    :class:`~passivearm.models.base.ScalarKernels` interface); the coupling law, the coordinate
    readout of the control loop, the native plant's integrator and the workspace map call it
    instead of going through NumPy on two-element arrays. Constants (eq. 17 with a tip mass):
    ``M11 = A + 2 k cos(psi)``, ``M12 = B + k cos(psi)``, ``M22 = B``; ``h`` uses the same ``k``.

    A coordinate row is given by its weights ``(sx, sy, sr, e0, e1)``: the coordinate's Jacobian
    row is ``sx J[0] + sy J[1] + sr [1, 1] + [e0, e1]`` (x, y, rz = phi + psi, and the joints).
    """

    __slots__ = ("A", "B", "k", "L", "D1", "D2")

    def __init__(self, A: float, B: float, k: float, L: float, D1: float, D2: float):
        self.A, self.B, self.k, self.L, self.D1, self.D2 = A, B, k, L, D1, D2

    def terms(self, phi: float, psi: float, dphi: float, dpsi: float) -> tuple:
        """All terms as floats: ``(M11, M12, M22, b1, b2, J00, J01, J10, J11, jx, jy)``;
        ``J`` is eq. (19) and ``(jx, jy)`` is ``Jdot qd`` of the tip [m/s^2] (:func:`terms_of`)."""
        return terms_of(self.A, self.B, self.k, self.L, self.D1, self.D2, phi, psi, dphi, dpsi)

    def accelerations(self, psi: float, dphi: float, dpsi: float, u1: float, u2: float, held: bool) -> tuple[float, float]:
        """Joint accelerations of eq. (1) under torques ``(u1, u2)`` [N m]; ``held``: psi braked
        (then its acceleration is zero). phi itself does not enter ``M`` or ``b`` (:func:`accelerations_of`)."""
        return accelerations_of(self.A, self.B, self.k, self.D1, self.D2, psi, dphi, dpsi, u1, u2, held)

    def coordinate_state(self, rows, phi: float, psi: float, dphi: float, dpsi: float) -> tuple[list, list]:
        """Values [m or rad] and velocities of the coordinates with weight ``rows`` (:func:`coordinate_of`)."""
        values, rates = [], []
        for sx, sy, sr, e0, e1 in rows:
            value, rate = coordinate_of(self.L, sx, sy, sr, e0, e1, phi, psi, dphi, dpsi)
            values.append(value)
            rates.append(rate)
        return values, rates

    def direct_form(self, row, phi: float, psi: float, dphi: float, dpsi: float, a: float,
                    zero_row: float) -> tuple[float, float, float, float]:
        """The coupling law for one controlled coordinate (weights ``row``) with psi passive:
        ``(tau, qdd_phi, qdd_psi, measure)`` (:func:`direct_form_of`). ``measure`` is the Hadamard
        ratio of ``[M_P; J_C]`` (0 where the controlled row is shorter than ``zero_row``: the
        coordinate does not move); where it is 0 the accelerations are not finite and the caller refuses."""
        sx, sy, sr, e0, e1 = row
        return direct_form_of(self.A, self.B, self.k, self.L, self.D1, self.D2, sx, sy, sr, e0, e1,
                              phi, psi, dphi, dpsi, a, zero_row)

    def advance(self, phi: float, psi: float, dphi: float, dpsi: float, u1: float, h: float, substeps: int,
                held: bool, coulomb: float = 0.0, smoothing: float = 1e-3) -> tuple[float, float, float, float]:
        """``substeps`` classical RK4 steps of length ``h`` [s] with the motor torque ``u1`` [N m]
        held; psi braked if ``held``; Coulomb friction ``coulomb`` [N m] on psi as
        ``-coulomb tanh(dpsi / smoothing)``. Returns ``(phi, psi, dphi, dpsi)`` (:func:`advance_of`)."""
        return advance_of(self.A, self.B, self.k, self.D1, self.D2, phi, psi, dphi, dpsi, u1, h, substeps, held,
                          coulomb, smoothing)

    def singularity_measures(self, phi, psi, controlled: str) -> np.ndarray:
        """Singularity measure (as :meth:`direct_form`'s) for ``controlled`` in ``("x", "y", "q:phi",
        "q:psi")``, on arrays of angles [rad], vectorised (eqs. 17, 19).

        Raises
        ------
        ModelError
            Another coordinate name.
        """
        phi, psi = np.broadcast_arrays(np.asarray(phi, dtype=float), np.asarray(psi, dtype=float))
        L = self.L
        M12 = self.B + self.k * np.cos(psi)
        M22 = np.full_like(M12, self.B)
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
        20 N m is our assumption for its harmonic-drive motor (the guide, realistic variant).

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
        if not L2 * min(self.m1, self.m2) > 1e-300:  # below, the inertias underflow to zero
            raise ModelError(f"TwoLinkArm: L = {self.L:g} m with m1 = {self.m1:g}, m2 = {self.m2:g} kg gives link "
                             f"inertias that underflow double precision; use SI units of a real arm")
        # Eq. (17) with the tip mass: M11 = A + 2 k cos(psi), M12 = B + k cos(psi), M22 = B.
        A = L2 * (self.m1 / 3 + 4 * self.m2 / 3 + 2 * self.payload) + self.JM
        B, k = L2 * (self.m2 / 3 + self.payload), L2 * (self.m2 / 2 + self.payload)
        if not math.isfinite(A + 2 * k + self.D1 + self.D2):  # M11 at psi = 0 is the largest entry
            raise ModelError(f"TwoLinkArm: m1 = {self.m1:g}, m2 = {self.m2:g}, payload = {self.payload:g} kg, "
                             f"L = {self.L:g} m, JM = {self.JM:g} kg m^2 give a mass matrix that overflows double "
                             f"precision; use SI units of a real arm")
        object.__setattr__(self, "_kernels", TwoLinkKernels(A, B, k, self.L, self.D1, self.D2))
        inf = math.inf  # no position or velocity limits (the seed's joints turn freely); the motor's effort
        object.__setattr__(self, "_limits", JointLimits((-inf, -inf), (inf, inf), (inf, inf), (self.effort, inf)))

    @property
    def kernels(self) -> TwoLinkKernels:
        """The closed-form kernels on floats (eqs. 17-19) that the hot paths call."""
        return self._kernels

    @property
    def constants(self) -> tuple[float, float, float, float, float, float]:
        """``(A, B, k, L, D1, D2)`` of eq. (17) with the tip payload: ``M11 = A + 2 k cos(psi)``,
        ``M12 = B + k cos(psi)``, ``M22 = B``, ``h`` with the same ``k``."""
        kern = self._kernels
        return kern.A, kern.B, kern.k, kern.L, kern.D1, kern.D2

    @property
    def limits(self) -> JointLimits:
        """No position or velocity limits (the seed's joints turn freely); the motor's ``effort`` on phi."""
        return self._limits

    def scalar_terms(self, phi: float, psi: float, dphi: float, dpsi: float):
        """All terms of eqs. (17)-(19) as floats (:meth:`TwoLinkKernels.terms`).

        Parameters
        ----------
        phi, psi : float
            Joint angles [rad].
        dphi, dpsi : float
            Joint velocities [rad/s].

        Returns
        -------
        tuple of 11 float
            ``(M11, M12, M22, b1, b2, J00, J01, J10, J11, jx, jy)``: inertia [kg m^2], bias [N m],
            tip Jacobian eq. (19) [m/rad] and tip ``Jdot qd`` [m/s^2].
        """
        return self._kernels.terms(phi, psi, dphi, dpsi)

    # -- the Arm interface -------------------------------------------------------------------
    def mass_matrix(self, q) -> np.ndarray:
        q = finite_shaped(q, 2, "q")
        M11, M12, M22 = self._kernels.terms(0.0, float(q[1]), 0.0, 0.0)[:3]
        return np.array([[M11, M12], [M12, M22]])

    def bias(self, q, qd) -> np.ndarray:
        q, qd = finite_shaped(q, 2, "q"), finite_shaped(qd, 2, "qd")
        return np.array(self._kernels.terms(0.0, float(q[1]), float(qd[0]), float(qd[1]))[3:5])

    def tip_position(self, q) -> np.ndarray:
        q = finite_shaped(q, 2, "q")
        phi, psi = float(q[0]), float(q[1])
        L = self.L
        return np.array([L * math.cos(phi) + L * math.cos(phi + psi), L * math.sin(phi) + L * math.sin(phi + psi), 0.0])

    def tip_rotation(self, q) -> np.ndarray:
        """Rotation about z by the link 2 angle ``phi + psi`` (the arm is planar).

        Parameters
        ----------
        q : (n,) array_like
            Joint positions [rad or m], in the order of ``joints``.

        Returns
        -------
        R : (3, 3) ndarray
        """
        q = finite_shaped(q, 2, "q")
        angle = float(q[0]) + float(q[1])
        c, s = math.cos(angle), math.sin(angle)
        return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])

    def tip_rotation_vector(self, q) -> np.ndarray:
        """``(0, 0, phi + psi)``: ``"rz"`` is the tip's absolute angle exactly, not wrapped.

        Parameters
        ----------
        q : (n,) array_like
            Joint positions [rad or m], in the order of ``joints``.

        Returns
        -------
        (3,) ndarray
            [rad].
        """
        q = finite_shaped(q, 2, "q")
        return np.array([0.0, 0.0, float(q[0]) + float(q[1])])

    def tip_spatial_jacobian(self, q) -> np.ndarray:
        q = finite_shaped(q, 2, "q")
        t = self.scalar_terms(float(q[0]), float(q[1]), 0.0, 0.0)
        return np.array([[t[5], t[6]], [t[7], t[8]], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [1.0, 1.0]])

    def tip_spatial_jdot_qd(self, q, qd) -> np.ndarray:
        q, qd = finite_shaped(q, 2, "q"), finite_shaped(qd, 2, "qd")
        t = self.scalar_terms(float(q[0]), float(q[1]), float(qd[0]), float(qd[1]))
        return np.array([t[9], t[10], 0.0, 0.0, 0.0, 0.0])

    def terms(self, q, qd):
        q, qd = finite_shaped(q, 2, "q"), finite_shaped(qd, 2, "qd")
        t = self.scalar_terms(float(q[0]), float(q[1]), float(qd[0]), float(qd[1]))
        return Terms(
            np.array([[t[0], t[1]], [t[1], t[2]]]), np.array([t[3], t[4]]),
            np.array([[t[5], t[6]], [t[7], t[8]], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [1.0, 1.0]]),
            np.array([t[9], t[10], 0.0, 0.0, 0.0, 0.0]),
        )

    def closed_form_ik(self, names, target, elbow: str = "down"):
        """The tip at ``target = (x, y)`` by eq. (18) and the cosine rule.

        Parameters
        ----------
        names : tuple of str
            Only ``("x", "y")`` has a closed form.
        target : (2,) sequence of float
            Tip position [m].
        elbow : {"down", "up"}
            ``"down"`` gives psi > 0, ``"up"`` psi < 0.

        Returns
        -------
        (2,) ndarray or None
            ``(phi, psi)`` [rad]; None for other coordinate sets.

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
        """Tip x, y and rz over a run, vectorised by eq. (18).

        Parameters
        ----------
        q : (N, 2) array_like
            Joint angles per sample [rad].

        Returns
        -------
        position : dict of str to (N,) ndarray
            ``"x"``, ``"y"`` [m].
        orientation : dict of str to (N,) ndarray
            ``"rz"`` = phi + psi [rad].
        """
        q = np.asarray(q, dtype=float)
        L = self.L
        phi, psi = q[:, 0], q[:, 1]
        return ({"x": L * (np.cos(phi) + np.cos(phi + psi)), "y": L * (np.sin(phi) + np.sin(phi + psi))},
                {"rz": phi + psi})

    def singularity_measures(self, phi, psi, controlled: str) -> np.ndarray:
        """Singularity measure on arrays of angles, vectorised (eqs. 17, 19).

        The Hadamard ratio of ``[M_P; J_C]``, as :func:`passivearm.dynamic_singularity` gives it per state.

        Parameters
        ----------
        phi, psi : array_like
            Joint angles [rad] (broadcast together).
        controlled : {"x", "y", "q:phi", "q:psi"}
            The one controlled coordinate.

        Returns
        -------
        ndarray
            Signed measure in [-1, 1], shape of the broadcast angles.

        Raises
        ------
        ModelError
            Another coordinate name.
        """
        return self._kernels.singularity_measures(phi, psi, controlled)

    def joint_positions(self, q) -> np.ndarray:
        """Base, elbow (joint psi) and tip by eq. (18).

        Parameters
        ----------
        q : (n,) array_like
            Joint positions [rad or m], in the order of ``joints``.

        Returns
        -------
        (3, 3) ndarray
            [m].
        """
        phi = float(q[0])
        L = self.L
        elbow = (L * math.cos(phi), L * math.sin(phi), 0.0)
        return np.array([(0.0, 0.0, 0.0), elbow, self.tip_position(q)])

    def potential_energy(self, q) -> float:
        return 0.0

    def with_payload(self, mass: float) -> TwoLinkArm:
        return dataclasses.replace(self, payload=self.payload + float(mass))

    def without_motor(self, joint: str):
        """phi's motor is ``J_M`` and ``D1`` (Table 1): the arm without them, and the two.

        Parameters
        ----------
        joint : str
            ``"phi"`` (the active joint).

        Returns
        -------
        (TwoLinkArm, float, float) or None
        """
        if joint != "phi":
            return None
        return dataclasses.replace(self, JM=0.0, D1=0.0), float(self.JM), float(self.D1)

    def scaled(self, factor: float) -> TwoLinkArm:
        """A copy with masses, inertia and friction multiplied by ``factor`` (a model-error study).

        Parameters
        ----------
        factor : float
            Scale of m1, m2, JM, D1, D2 and the payload.

        Returns
        -------
        TwoLinkArm
        """
        return dataclasses.replace(
            self, m1=self.m1 * factor, m2=self.m2 * factor, JM=self.JM * factor,
            D1=self.D1 * factor, D2=self.D2 * factor, payload=self.payload * factor,
        )

    def forward_dynamics(self, q, qd, u, held=()) -> np.ndarray:
        q, qd, u = finite_shaped(q, 2, "q"), finite_shaped(qd, 2, "qd"), finite_shaped(u, 2, "u")
        if not held or tuple(held) == (1,):
            return np.array(self._kernels.accelerations(float(q[1]), float(qd[0]), float(qd[1]), float(u[0]),
                                                        float(u[1]), bool(held)))
        if len(held) == 2:
            return np.zeros(2)
        M11, M12, M22, b1, b2 = self._kernels.terms(0.0, float(q[1]), float(qd[0]), float(qd[1]))[:5]
        return np.array([0.0, (float(u[1]) - b2) / M22])
