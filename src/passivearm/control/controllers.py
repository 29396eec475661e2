"""Controllers: pure functions of (their own state, time, measured state) -> (torque, new state).

Every controller has ``initial_state(t, q, qd)`` and ``step(state, t, q, qd) -> (tau, state)``;
``tau`` has one entry per active joint, in the order of ``arm.active``. The simulator, not the
controller, logs. The state is an immutable tuple, so a step has no side effects.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from .. import _checks
from .._defaults import DEFAULT_DT
from .._forms import ControllerForm, ControllerKind, ReferenceForm, ReferenceKind, TreeControllerForm
from ..coordinates import coordinate_state, coordinates
from ..coupling import SINGULARITY_TOL, CouplingLaw, commanded_acceleration_of, torque_and_measure
from ..errors import ConfigurationError
from ..models.base import Arm
from ..models.rotations import log3
from ..references import Quintic
from ..sim.protocols import Controller
from .gains import Gains


class PIDState(NamedTuple):
    """State of a PID controller on the controlled coordinates.

    Attributes
    ----------
    integral : tuple of float
        Running integral of ``y_d - y`` [m s or rad s], one per coordinate; reset on each mode switch.
    measure : float
        Singularity measure at the last step (nan before the first).
    saturated : bool
        Whether the last torque was clipped by the torque limit.
    """

    integral: tuple
    measure: float
    saturated: bool


def torque_limits(torque_limit, arm: Arm):
    """Per active joint, the torque limit a controller clips to, or None for no limit.

    ``None`` takes the active joints' ``arm.limits.effort``; a number or one per active joint
    overrides it (``inf`` for no limit on that joint).
    """
    r = arm.r
    if torque_limit is None:
        limit = arm.limits.effort[list(arm.active)]
    else:
        try:
            raw = np.asarray(torque_limit)
            if raw.dtype.kind not in _checks.REAL_KINDS:
                raise ValueError
            limit = np.broadcast_to(raw.astype(float), (r,)).copy()
        except (TypeError, ValueError):
            raise ConfigurationError(f"torque_limit must be one value or {r} (one per active joint), "
                                     f"got {torque_limit!r}") from None
    if np.any(np.isnan(limit)) or np.any(limit <= 0.0):
        raise ConfigurationError(f"torque_limit must be positive [N m], got {torque_limit!r}")
    if not np.isfinite(limit).any():
        return None
    return tuple(limit.tolist())


def _limits(torque_limit, r: int) -> tuple:
    """Per motor, the limit a controller clips to (inf: none), for the compiled engine."""
    return (math.inf,) * r if torque_limit is None else tuple(float(v) for v in torque_limit)


def check_parts(reference=None, gains=None, tol=None) -> None:
    """TypeError for a reference without ``at(t)`` or gains that are not :class:`Gains`;
    ConfigurationError for a singularity threshold that is not a number >= 0 (shared by the controllers).

    Parameters
    ----------
    reference : object with ``at(t)``, optional
    gains : Gains, optional
    tol : float, optional
    """
    if reference is not None and not callable(getattr(reference, "at", None)):
        raise TypeError(f"reference must have at(t) (Step, Quintic, TaskReference, ...), got {type(reference).__name__}")
    if gains is not None and not isinstance(gains, Gains):
        raise TypeError(f"gains must be Gains (triple_pole_gains(lam), ...), got {type(gains).__name__}")
    if tol is not None and not (_checks.is_real(tol) and tol >= 0.0):
        raise ConfigurationError(f"tol must be a number >= 0, got {tol!r}")


def _saturate(tau: list, limit) -> tuple[list, bool]:
    if limit is None:
        return tau, False
    clipped = [max(-lim, min(lim, value)) for value, lim in zip(tau, limit)]
    return clipped, clipped != tau


def _rotation_errors(arm: Arm, coords, reference, t: float, q, errors: list) -> list:
    """Errors of the rotation rows as components of ``log3(R_ref R^T)`` (base frame).

    The rotation from the tip's orientation to the reference, as a rotation vector: no Euler
    angles, no singularity short of half a turn, and the short way round (at most pi).
    """
    R_ref = reference.rotation_at(t)[0]
    e = log3(np.asarray(R_ref) @ arm.tip_rotation(np.asarray(q, dtype=float)).T)
    errors = list(errors)
    for row, axis in coords.rotation_rows:
        errors[row] = float(e[axis])
    return errors


def pid_coupling_step(arm: Arm, coords, reference, integral: tuple, gains: Gains, dt: float, t: float, q, qd, *,
                      torque_limit=None, tol: float = SINGULARITY_TOL, held=(), law: CouplingLaw | None = None):
    """One sample of eqs. (13)-(15): PID on ``coords`` along ``reference``, then the coupling law.

    Rotation rows (``"rx"``, ``"ry"``, ``"rz"``) with an orientation reference (one that has
    ``rotation_at``, e.g. :class:`passivearm.plan.TaskReference`) take as error the components of
    ``log3(R_ref R^T)`` and as rate error ``omega_ref - omega``; without one (a planar arm's
    ``"rz"`` as an angle) they are scalars like the others.

    Returns ``(tau, integral, measure, saturated)``; the integral of ``y_d - y`` is frozen while
    the torque saturates (anti-windup).
    """
    y, yd = coordinate_state(arm, coords, q, qd)
    y_ref, yd_ref, ydd_ref = reference.at(t)
    errors = [r - v for r, v in zip(y_ref, y)]
    if coords.rotation_rows and hasattr(reference, "rotation_at"):
        errors = _rotation_errors(arm, coords, reference, t, q, errors)
    # Eq. (15): ydd_d' = ydd_d + Kv (yd_d - yd) + Kp (y_d - y) + Ki int(y_d - y).
    Kp, Kv, Ki = gains.Kp, gains.Kv, gains.Ki
    acc = [commanded_acceleration_of(a, vr, v, e, i, Kp, Kv, Ki) for a, vr, v, e, i in zip(ydd_ref, yd_ref, yd, errors,
                                                                                          integral)]
    if law is not None:  # the controller's own law: no layout lookup per step
        tau, measure = law.torque_and_measure(q, qd, acc, tol)
    else:
        tau, measure = torque_and_measure(arm, q, qd, acc, coords.names, tol, held)
    tau, saturated = _saturate(tau, torque_limit)
    if not saturated:
        integral = tuple(i + e * dt for i, e in zip(integral, errors))
    return tau, integral, measure, saturated


class OperationalController(Controller):
    """The seed's controller, eqs. (13)-(15): PID on r controlled coordinates through the coupling law.

    With joint coordinates (``controlled=("q:psi",)``) it is the joint-space law of eqs. (5)-(7).

    Parameters
    ----------
    arm : Arm
        The controller's model of the arm (it may differ from the simulated plant).
    controlled : sequence of str
        The r controlled coordinates.
    reference : object with ``at(t) -> (y_d, yd_d, ydd_d)``
        Desired positions, velocities, accelerations of the controlled coordinates.
    gains : Gains
        PID gains (e.g. :func:`triple_pole_gains`).
    dt : float
        Sample period [s], for the integral.
    torque_limit : float or (r,) array_like, optional
        Actuator limit [N m]. The integral is frozen while the torque saturates (anti-windup).
    tol : float
        Singularity threshold of the coupling law.
    held : sequence of int
        Passive joints kept braked while this controller runs (sequential release).
    """

    def __init__(self, arm: Arm, controlled, reference, gains: Gains, *, dt: float = DEFAULT_DT,
                 torque_limit=None, tol: float = SINGULARITY_TOL, held=()):
        check_parts(reference, gains, tol)
        if reference is None or gains is None or tol is None:
            raise TypeError("OperationalController needs a reference, gains and a tol")
        _checks.arm(arm)
        self.arm = arm
        self.coords = coordinates(arm, controlled)
        self.controlled = self.coords.names
        self.held = tuple(sorted(held))
        if len(self.controlled) != arm.r:
            raise ConfigurationError(f"controlled={list(self.controlled)} must name r = {arm.r} coordinates")
        self.reference = reference
        self.gains = gains
        self.dt = _checks.finite_scalar(dt, "dt", positive=True)
        self.torque_limit = torque_limits(torque_limit, arm)
        self.tol = tol
        self.reference_names = self.controlled
        self.law = CouplingLaw(arm, self.controlled, held=self.held)

    def initial_state(self, t: float, q, qd) -> PIDState:
        return PIDState((0.0,) * len(self.controlled), math.nan, False)

    def compiled_form(self):
        """What the compiled engine (:mod:`passivearm.sim.compiled`) needs of this controller, or None.

        Returns
        -------
        ControllerForm or TreeControllerForm or None
            On the seed's arm (closed-form kernels) a :class:`ControllerForm`: one coordinate, no
            joint held, a reference with a compiled form (a step, a triangle, a quintic). On an
            arm with compiled tree dynamics (URDF arms) a :class:`TreeControllerForm`: joints
            held or not, such a reference for every position or joint coordinate and an orientation
            reference for the rotation rows (a :class:`~passivearm.plan.TaskReference`). Else None.
        """
        kernels = self.arm.kernels
        if kernels is None:
            return self._tree_form()
        form = getattr(self.reference, "compiled_form", None)  # an optional capability of references
        reference = form() if form is not None else None
        if self.held or len(self.controlled) != 1 or reference is None:
            return None
        limit = math.inf if self.torque_limit is None else float(self.torque_limit[0])
        return ControllerForm(ControllerKind.OPERATIONAL, (kernels.A, kernels.B, kernels.k, kernels.L, kernels.D1,
                                                           kernels.D2), tuple(self.coords.rows[0]),
                              (self.gains.Kp, self.gains.Kv, self.gains.Ki), float(self.tol), limit, reference,
                              self.law.layout.zero_row)

    def _tree_form(self):
        layout = self.law.tree_layout
        forms = getattr(self.reference, "compiled_forms", None)  # an optional capability of references
        references = forms() if forms is not None else ()
        if layout is None or layout.tree is None or not self.law.compiled:
            return None
        rotation = {row for row, _ in self.coords.rotation_rows}
        if len(references) != len(self.controlled) or any(
                (form.kind == ReferenceKind.ROTATION) != (row in rotation) for row, form in enumerate(references)):
            return None  # rotation rows follow an orientation reference (log3 of R_ref R^T), the others not
        return TreeControllerForm(ControllerKind.OPERATIONAL, layout.tree[:2], self.coords.S, self.coords.E, layout.spec,
                                  tuple(layout.tree[-2:]), (self.gains.Kp, self.gains.Kv, self.gains.Ki), float(self.tol),
                                  _limits(self.torque_limit, self.arm.r), references, self.held)

    def measure(self, state) -> float:  # documented by Controller.measure
        return state.measure

    def desired(self, state: PIDState, t: float) -> list:
        """Desired values of ``reference_names`` at ``t`` (for the record).

        Parameters
        ----------
        state
            The controller's state.
        t : float
            Time [s].

        Returns
        -------
        list of float
            [m or rad].
        """
        return self.reference.at(t)[0]

    def step(self, state: PIDState, t: float, q, qd):
        tau, integral, measure, saturated = pid_coupling_step(
            self.arm, self.coords, self.reference, state.integral, self.gains, self.dt, t, q, qd,
            torque_limit=self.torque_limit, tol=self.tol, held=self.held, law=self.law)
        return tau, PIDState(integral, measure, saturated)


class BrakeLockedState(NamedTuple):
    """State of :class:`BrakeLockedController`: the PID integral and the reference in use."""

    integral: tuple
    measure: float
    saturated: bool
    reference: object


class BrakeLockedController(Controller):
    """Computed torque on the active joints while the passive joints are held by their brakes.

    With the passive joints locked (their velocity and acceleration zero) the active joints form a
    fully actuated subsystem, ``M_AA qdd_A + b_A = tau``; this controller makes ``q_A`` follow a
    reference with PID error dynamics (eq. 16 in joint space).

    Parameters
    ----------
    arm : Arm
        The controller's model.
    reference : object with ``at(t) -> (q_d, qd_d, qdd_d)``, optional
        Desired positions/velocities/accelerations of the active joints (order of ``arm.active``).
    goal : (r,) array_like, optional
        Instead of ``reference``: move from wherever the joints are when the controller starts
        (position and velocity) to ``goal`` at rest, along a quintic of ``duration`` seconds.
    duration : float
        Length of that quintic [s].
    gains : Gains
    dt : float
        Sample period [s].
    torque_limit : optional
        As for :class:`OperationalController`.
    """

    def __init__(self, arm: Arm, reference=None, gains: Gains = None, *, goal=None, duration: float | None = None,
                 dt: float = DEFAULT_DT, torque_limit=None):
        if (reference is None) == (goal is None):
            raise ConfigurationError("give BrakeLockedController a reference or a goal, not both")
        if gains is None:
            raise ConfigurationError("BrakeLockedController needs gains")
        check_parts(reference, gains)
        _checks.arm(arm)
        self.arm = arm
        self.reference = reference
        self.goal = None if goal is None else _checks.vector(goal, arm.r, "goal")
        self.duration = None if goal is None else _checks.finite_scalar(duration, "duration", positive=True)
        self.gains = gains
        self.dt = _checks.finite_scalar(dt, "dt", positive=True)
        self.torque_limit = torque_limits(torque_limit, arm)
        self._active = list(arm.active)
        self.reference_names = tuple(f"q:{arm.joints[j]}" for j in self._active)

    def initial_state(self, t: float, q, qd) -> BrakeLockedState:
        reference = self.reference
        if reference is None:

            A = self._active
            reference = Quintic(np.asarray(q, float)[A], self.goal, self.duration, t0=t,
                                start_velocity=np.asarray(qd, float)[A])
        return BrakeLockedState((0.0,) * len(self._active), math.nan, False, reference)

    def compiled_form(self):
        """What the compiled engine (:mod:`passivearm.sim.compiled`) needs of this controller, or None.

        Returns
        -------
        ControllerForm or TreeControllerForm or None
            As :meth:`OperationalController.compiled_form`; the reference is its compiled form (a
            velocity ramp, say) or ``QUINTIC_TO_GOAL`` ``(goal, duration)`` for a quintic to
            ``goal`` from where the joint is when the phase starts. None unless the model has
            closed-form kernels (one active joint) or compiled tree dynamics, and the reference
            has a compiled form.
        """
        kernels = self.arm.kernels
        if kernels is None:
            return self._tree_form()
        if len(self._active) != 1:
            return None
        if self.reference is None:
            reference = ReferenceForm(ReferenceKind.QUINTIC_TO_GOAL, (float(self.goal[0]), float(self.duration)))
        else:
            form = getattr(self.reference, "compiled_form", None)  # an optional capability of references
            reference = form() if form is not None else None
            if reference is None:
                return None
        limit = math.inf if self.torque_limit is None else float(self.torque_limit[0])
        return ControllerForm(ControllerKind.BRAKE_LOCKED, (kernels.A, kernels.B, kernels.k, kernels.L, kernels.D1,
                                                            kernels.D2), (0.0, 0.0, 0.0, 1.0, 0.0),
                              (self.gains.Kp, self.gains.Kv, self.gains.Ki), 0.0, limit, reference, 0.0)

    def _tree_form(self):
        tree, r = self.arm.tree, self.arm.r
        if tree is None:
            return None
        if self.reference is None:
            references = tuple(ReferenceForm(ReferenceKind.QUINTIC_TO_GOAL, (float(g), float(self.duration)))
                               for g in self.goal)
        else:
            forms = getattr(self.reference, "compiled_forms", None)  # an optional capability of references
            references = forms() if forms is not None else ()
            if len(references) != r:
                return None
        n = self.arm.n
        return TreeControllerForm(ControllerKind.BRAKE_LOCKED, tree.arrays[:2], np.zeros((r, 6)), np.zeros((r, n)),
                                  np.zeros(3 + n + r, dtype=np.int64), (0.0, 0.0),
                                  (self.gains.Kp, self.gains.Kv, self.gains.Ki), 0.0,
                                  _limits(self.torque_limit, r), references)

    def desired(self, state: BrakeLockedState, t: float) -> list:
        return state.reference.at(t)[0]

    def step(self, state: BrakeLockedState, t: float, q, qd):
        q = np.asarray(q, dtype=float)
        qd_locked = np.array(qd, dtype=float)
        qd_locked[list(self.arm.passive)] = 0.0
        A = self._active
        q_ref, qd_ref, qdd_ref = (np.asarray(v, dtype=float) for v in state.reference.at(t))
        errors = q_ref - q[A]
        g = self.gains
        integral = np.asarray(state.integral)
        acc = np.array([commanded_acceleration_of(a, vr, v, e, i, g.Kp, g.Kv, g.Ki) for a, vr, v, e, i in
                        zip(qdd_ref.tolist(), qd_ref.tolist(), qd_locked[A].tolist(), errors.tolist(), integral.tolist())])
        M = self.arm.mass_matrix(q)
        b = self.arm.bias(q, qd_locked)
        tau, saturated = _saturate((M[np.ix_(A, A)] @ acc + b[A]).tolist(), self.torque_limit)
        if not saturated:
            integral = integral + errors * self.dt
        return tau, BrakeLockedState(tuple(integral.tolist()), math.nan, saturated, state.reference)


class TorqueSequence(Controller):
    """Open-loop replay of recorded torques: sample k applies ``tau[k]`` (for replaying a CSV).

    Parameters
    ----------
    tau : (N, r) array_like
        Torques per sample [N m or N]; after the last sample the last row is held.
    dt : float
        Sample period [s].
    """

    arm = None  # a replay has no model of the arm
    reference_names = ()

    def __init__(self, tau, *, dt: float):
        self.tau = _checks.real_array(tau, "tau", ndim=2)
        if not self.tau.size:
            raise ConfigurationError("tau must hold at least one sample")
        self.dt = _checks.finite_scalar(dt, "dt", positive=True)

    def desired(self, state: int, t: float) -> list:
        return []

    def initial_state(self, t: float, q, qd):
        return int(round(t / self.dt))

    def step(self, state: int, t: float, q, qd):
        index = min(state, len(self.tau) - 1)
        return self.tau[index].tolist(), state + 1
