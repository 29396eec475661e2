"""Harmonic drives as two masses: the motor, a compliant gear with lost motion, the link.

Between the motor and its joint a :class:`Drive` puts a torsional spring (stiffness ``K`` and
damping ``C``, referred to the joint) with a dead band of total width ``lost_motion`` (backlash and
the flexspline's hysteresis, lumped). With the motor angle ``phi`` in joint units (the motor's
angle divided by the ratio ``N``):

    J_r phidd = u - tau_s - D_m phid,             J_r = N^2 J_m  (the motor's inertia, reflected)
    M(q) qdd + b(q, qd) = tau_s  (at the joint),  tau_s = K dz(phi - q) + C (phid - qd)

where ``dz`` is zero inside the band and ``x -+ lost_motion / 2`` outside. The encoder sits on the
motor, as on the seed's arm: the joint angle the controller reads is ``phi``, not ``q``. As
``K -> inf`` with no lost motion the model becomes the rigid arm with ``J_r`` and ``D_m`` added to
the joint (``tests/test_hardware_realism.py`` checks the limit). The rigid model the controller
holds keeps its own ``J_M`` and ``D1``: give the plant an arm without them (the seed's arm:
``TwoLinkArm(JM=0, D1=0)``) and put them in the drive.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from ..errors import ConfigurationError

#: One arcminute [rad] (lost motion is usually quoted in arcminutes).
ARCMIN = math.pi / (180.0 * 60.0)


@dataclasses.dataclass(frozen=True)
class Drive:
    """A compliant gear between a motor and its joint (all referred to the joint side).

    Parameters
    ----------
    stiffness : float
        Torsional stiffness ``K`` [N m/rad].
    motor_inertia : float
        Reflected motor inertia ``J_r = N^2 J_m`` [kg m^2] (the seed's ``J_M`` = 0.24).
    motor_damping : float
        Viscous friction of the motor ``D_m`` [N m s/rad] (the seed's ``D1`` = 2.2).
    damping : float
        Damping of the gear's spring ``C`` [N m s/rad].
    lost_motion : float
        Total width of the dead band [rad] (``3 * ARCMIN`` for 3 arcminutes).

    Raises
    ------
    ConfigurationError
        A stiffness or motor inertia that is not positive and finite, or a negative value.
    """

    stiffness: float
    motor_inertia: float
    motor_damping: float = 0.0
    damping: float = 0.0
    lost_motion: float = 0.0

    def __post_init__(self):
        for name in ("stiffness", "motor_inertia", "motor_damping", "damping", "lost_motion"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value < 0:
                raise ConfigurationError(f"Drive: {name} must be a finite non-negative number, got {value!r}")
            object.__setattr__(self, name, float(value))
        if self.stiffness <= 0 or self.motor_inertia <= 0:
            raise ConfigurationError("Drive: stiffness and motor_inertia must be positive")

    def spring(self, twist: float, rate: float) -> float:
        """Torque the gear transmits to the joint.

        Parameters
        ----------
        twist : float
            ``phi - q``, the motor's angle (joint units) less the joint's [rad].
        rate : float
            Its rate [rad/s].

        Returns
        -------
        float
            [N m]; zero inside the lost-motion band.
        """
        half = 0.5 * self.lost_motion
        if twist > half:
            elastic = twist - half
        elif twist < -half:
            elastic = twist + half
        else:
            return 0.0  # inside the band: the teeth are apart, neither spring nor damper acts
        return self.stiffness * elastic + self.damping * rate


def drives_of(arm, drives) -> dict:
    """``{active joint index: Drive}`` from ``{joint name or index: Drive}``.

    Parameters
    ----------
    arm : Arm
    drives : dict

    Returns
    -------
    dict of int to Drive

    Raises
    ------
    ConfigurationError
        A passive or unknown joint, or a value that is not a :class:`Drive`.
    """
    out = {}
    for key, value in dict(drives or {}).items():
        index = arm.joint_index(key) if isinstance(key, str) else int(key)
        if index not in arm.active:
            raise ConfigurationError(f"a drive needs an active joint; {arm.joints[index]!r} is passive")
        if not isinstance(value, Drive):
            raise ConfigurationError(f"the drive of {key!r} must be a Drive, got {value!r}")
        out[index] = value
    return out


def advance_drives(arm, q, qd, phi, phid, u, dt: float, substeps: int, held, drives: dict, coulomb_torques):
    """One sample of the arm with its drives (classical RK4 on the link and motor states).

    Parameters
    ----------
    arm : Arm
        The link side (without the motors' inertia and friction).
    q, qd : (n,) ndarray
        Link state [rad, rad/s].
    phi, phid : (k,) ndarray
        Motor angles and velocities in joint units, in the order of ``drives``.
    u : (n,) ndarray
        Motor torques at the joints with drives, joint torques elsewhere [N m].
    dt : float
        [s].
    substeps : int
    held : tuple of int
        Joints held by brakes.
    drives : dict of int to Drive
    coulomb_torques : callable
        ``coulomb_torques(u, qd) -> u`` with the plant's smoothed Coulomb friction.

    Returns
    -------
    q, qd, phi, phid : ndarray
    """
    joints = list(drives)
    models = [drives[j] for j in joints]
    h = dt / substeps

    def f(q_, qd_, phi_, phid_):
        link = coulomb_torques(u, qd_).copy()
        motor = np.empty(len(joints))
        for i, (j, drive) in enumerate(zip(joints, models)):
            spring = drive.spring(phi_[i] - q_[j], phid_[i] - qd_[j])
            link[j] = spring
            motor[i] = (u[j] - spring - drive.motor_damping * phid_[i]) / drive.motor_inertia
        if held:
            qd_ = qd_.copy()
            qd_[list(held)] = 0.0
        return qd_, arm.forward_dynamics(q_, qd_, link, held), phid_, motor

    for _ in range(substeps):
        a = f(q, qd, phi, phid)
        b = f(q + 0.5 * h * a[0], qd + 0.5 * h * a[1], phi + 0.5 * h * a[2], phid + 0.5 * h * a[3])
        c = f(q + 0.5 * h * b[0], qd + 0.5 * h * b[1], phi + 0.5 * h * b[2], phid + 0.5 * h * b[3])
        d = f(q + h * c[0], qd + h * c[1], phi + h * c[2], phid + h * c[3])
        q = q + h / 6.0 * (a[0] + 2.0 * b[0] + 2.0 * c[0] + d[0])
        qd = qd + h / 6.0 * (a[1] + 2.0 * b[1] + 2.0 * c[1] + d[1])
        phi = phi + h / 6.0 * (a[2] + 2.0 * b[2] + 2.0 * c[2] + d[2])
        phid = phid + h / 6.0 * (a[3] + 2.0 * b[3] + 2.0 * c[3] + d[3])
        if held:
            qd = qd.copy()
            qd[list(held)] = 0.0
    return q, qd, phi, phid


class DrivenArm:
    """The arm and its drives' motors as one mechanical system, for the stick-slip integrator.

    Coordinates ``x = [q; phi]``: the ``n`` link joints, then one motor angle per drive (joint
    units). The inertia is block-diagonal, ``diag(M(q), J_r)``; the gears' spring and damper and
    the motors' viscous friction are state-dependent forces, so they sit in the bias:

        b_x = [b(q, qd) - tau_s at the driven joints;  tau_s + D_m phid],

    and ``M_x xdd + b_x = u_x`` with ``u_x`` the joint torques of joints without a drive and the
    motor torques. Held coordinates (brakes, stuck friction, a stuck motor) have zero
    acceleration; the others move by the reduced dynamics, as :meth:`Arm.forward_dynamics`.

    Parameters
    ----------
    arm : Arm
        The link side (without the motors' inertia and friction).
    drives : dict of int to Drive
    """

    def __init__(self, arm, drives: dict):
        self.arm = arm
        self.joints = list(drives)
        self.models = [drives[j] for j in self.joints]
        self.links = arm.n
        self.n = arm.n + len(self.joints)
        self.inertia = np.array([d.motor_inertia for d in self.models])
        self.damping = np.array([d.motor_damping for d in self.models])
        self._pairs = [(j, self.links + i, d) for i, (j, d) in enumerate(zip(self.joints, self.models))]

    def _springs(self, x, xd) -> np.ndarray:
        return np.array([d.spring(float(x[m] - x[j]), float(xd[m] - xd[j])) for j, m, d in self._pairs])

    def mass_matrix(self, x) -> np.ndarray:
        """``diag(M(q), J_r)``.

        Parameters
        ----------
        x : (n + k,) ndarray

        Returns
        -------
        (n + k, n + k) ndarray
        """
        n = self.links
        M = np.zeros((self.n, self.n))
        M[:n, :n] = self.arm.mass_matrix(x[:n])
        M[n:, n:] = np.diag(self.inertia)
        return M

    def bias(self, x, xd) -> np.ndarray:
        """``b_x`` of the class docstring.

        Parameters
        ----------
        x, xd : (n + k,) ndarray

        Returns
        -------
        (n + k,) ndarray
        """
        n = self.links
        springs = self._springs(x, xd)
        b = np.empty(self.n)
        b[:n] = self.arm.bias(x[:n], xd[:n])
        b[self.joints] -= springs
        b[n:] = springs + self.damping * xd[n:]
        return b

    def forward_dynamics(self, x, xd, u, held=()) -> np.ndarray:
        """Accelerations of every coordinate, ``held`` ones still (see the class docstring).

        Parameters
        ----------
        x, xd, u : (n + k,) ndarray
        held : sequence of int

        Returns
        -------
        (n + k,) ndarray
        """
        n = self.links
        springs = self._springs(x, xd)
        link = u[:n].copy()
        link[self.joints] += springs
        xdd = np.empty(self.n)
        xdd[:n] = self.arm.forward_dynamics(x[:n], xd[:n], link, tuple(j for j in held if j < n) if held else ())
        xdd[n:] = (u[n:] - springs - self.damping * xd[n:]) / self.inertia
        for j in held:
            xdd[j] = 0.0
        return xdd
