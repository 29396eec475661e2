"""The coupling law of the seed (eqs. 12-14), computed in its direct form.

With the brakes released, the passive rows of eq. (1) carry zero torque and the controlled
coordinates must have the desired accelerations. The joint accelerations therefore solve

    [ M_P ] qdd = [ -b_P              ]
    [ J_C ]       [ acc - (Jdot qd)_C ]

and the active torques follow from the active rows, ``tau = M_A qdd + b_A``. This equals the
seed's eq. (14) wherever ``J`` is regular (``det[M_P; J_C] = det(M2 H1) det J``), needs no
``J^-1``, no compensating coordinates and only the r controlled rows of the Jacobian. Joint-space
control (eqs. 5-6) is the case of joint coordinates, ``controlled=("q:psi",)``.
"""

from __future__ import annotations

import math
import weakref
from math import hypot as _hypot
from math import isfinite as _isfinite
from math import prod as _prod
from typing import NamedTuple

import numpy as np
from scipy.linalg.lapack import dgesv, dgetrf, dgetrs

from . import _checks
from .coordinates import CoordinateSet, coordinates
from .errors import ConfigurationError, CoordinateError, DynamicSingularityError
from .models.base import Arm

__all__ = [
    "SINGULARITY_TOL",
    "CouplingLaw",
    "CoupledMotion",
    "coupling_torque",
    "coupled_motion",
    "dynamic_singularity",
    "compensating_accelerations",
    "eq14_torque",
]

_ndarray = np.ndarray
_REAL = _checks.REAL_SCALARS
_array = np.array

#: Whether the compiled kernel of the direct form (:mod:`passivearm._law`, numba) serves by
#: default; ``CouplingLaw(compiled=False)`` takes the NumPy path (same results to round-off).
HAVE_COMPILED = True
_LAW = None


def _law():
    """:mod:`passivearm._law`, imported on first use (numba compiles or loads it then)."""
    global _LAW
    if _LAW is None:
        from . import _law as law

        _LAW = law
    return _LAW

#: Default threshold on the singularity measure under which the law refuses to compute. The
#: Hadamard ratio shrinks geometrically with the size of ``[M_P; J_C]`` even where the system is
#: well conditioned (3e-7 for joint-space control of a 10-joint planar chain whose row-normalized
#: matrix has condition number 1e3); above 2 x 2 a state under it is refused only if that
#: matrix's reciprocal condition number is under it too (for 2 x 2 the one implies the other).
SINGULARITY_TOL = 1e-6


def commanded_acceleration_of(a, v_ref, v, error, integral, Kp, Kv, Ki):
    """Eq. (15) for one coordinate: the acceleration the law is asked for,
    ``ydd_d + Kv (yd_d - yd) + Kp (y_d - y) + Ki int(y_d - y)`` (the controllers call it on floats,
    and the compiled engines compile the same function in).

    Parameters
    ----------
    a, v_ref, v : float
        The reference's acceleration, its velocity and the measured velocity.
    error, integral : float
        ``y_d - y`` and its running integral.
    Kp, Kv, Ki : float
        The PID gains.

    Returns
    -------
    float
    """
    return a + Kv * (v_ref - v) + Kp * error + Ki * integral


class CoupledMotion(NamedTuple):
    """The outcome of the coupling law at one state.

    Attributes
    ----------
    tau : (r,) ndarray
        Active joint torques, in the order of ``arm.active`` [N m or N].
    qdd : (n,) ndarray
        Joint accelerations they produce [rad/s^2 or m/s^2].
    measure : float
        The singularity measure of :func:`dynamic_singularity` at this state.
    """

    tau: np.ndarray
    qdd: np.ndarray
    measure: float


class _Layout(NamedTuple):
    coords: CoordinateSet
    passive: np.ndarray
    active: np.ndarray
    kernels: object  # the arm's closed-form ScalarKernels when they serve this set (r = 1), else None
    G: np.ndarray  # (n, n + 6) selection: A = G [M; J_tip] + E, passive rows then controlled rows
    E: np.ndarray | None  # (n, n) the constant joint-coordinate rows of A (None if there are none)
    R: np.ndarray  # (n, n + 6 + r): right side = R [b; Jdot qd; acc]
    tip_rows: tuple  # (row of A, shortest length) of each tip coordinate: shorter = it does not move
    zero_row: float  # a linear tip row of A shorter than this [m] is a coordinate that does not move
    B: np.ndarray  # scratch: [M; J_tip]
    w: np.ndarray  # scratch: [b; Jdot qd; acc]
    spec: np.ndarray  # the layout for the compiled kernel: n, k, r, passive, rows, active (int64)
    tree: tuple | None  # the fused kernel's leading arguments on an arm with compiled tree dynamics, else None
    qdd: np.ndarray  # scratch: the fused kernel's accelerations


def _make_layout(arm: Arm, names: tuple) -> _Layout:
    _checks.arm(arm)
    coords = coordinates(arm, names)
    if len(coords) != arm.r:
        raise CoordinateError(
            f"controlled={list(coords.names)} has {len(coords)} coordinates, but the arm has "
            f"r = {arm.r} actuators; exactly r coordinates can be controlled"
        )
    kernels = arm.kernels if len(coords) == 1 and arm.n == 2 else None
    n, k = arm.n, len(arm.passive)
    G = np.zeros((n, n + 6))
    G[np.arange(k), list(arm.passive)] = 1.0
    G[k:, n:] = coords.S
    E = np.zeros((n, n))
    E[k:] = coords.E
    R = np.zeros((n, n + 6 + len(coords)))
    R[:, : n + 6] = -G
    R[k:, n + 6:] = np.eye(len(coords))
    linear = coords.S[:, :3].any(axis=1)
    zero_row = 0.0
    if linear.any():
        # The arm's length scale: the longest tip Jacobian row over a few postures.
        rng = np.random.default_rng(0)
        postures = [np.zeros(n)] + [rng.uniform(-np.pi, np.pi, n) for _ in range(4)]
        longest = max(float(np.max(np.linalg.norm(arm.tip_jacobian(p), axis=1))) for p in postures)
        zero_row = _ZERO_ROW * longest
    # Angular rows are dimensionless (unit axes): their zero is _ZERO_ROW itself.
    tip_rows = tuple((k + i, zero_row if linear[i] else _ZERO_ROW) for i in range(len(coords)) if coords.S[i].any())
    rows = [int(np.nonzero(coords.S[i])[0][0]) if coords.S[i].any() else 6 + int(np.nonzero(coords.E[i])[0][0])
            for i in range(len(coords))]
    spec = np.array([n, k, len(coords), *arm.passive, *rows, *arm.active], dtype=np.int64)
    tree = None if arm.tree is None else (*arm.tree.arrays, spec, zero_row, _ZERO_ROW)
    return _Layout(coords, np.array(arm.passive, dtype=int), np.array(arm.active, dtype=int), kernels,
                   G, E if E.any() else None, R, tip_rows, zero_row,
                   np.empty((n + 6, n)), np.empty(n + 6 + len(coords)), spec, tree, np.empty(n))


#: Layouts of the one-call functions, per arm by ``id`` (a finalizer drops an arm's entry when the
#: arm goes away, before its id can be reused). Not a WeakKeyDictionary: that hashes the arm (a
#: frozen dataclass hashes all its fields) and makes a weak reference on every call, which doubled
#: the cost of ``coupling_torque`` on the seed's arm. Controllers hold a :class:`CouplingLaw` and
#: look nothing up per step.
_LAYOUTS: dict[int, dict] = {}


def _tol(tol) -> None:
    """A singularity threshold is a number >= 0 (a negative or -inf one would refuse nothing)."""
    if not (type(tol) is float and tol >= 0.0) and not (_checks.is_real(tol) and tol >= 0.0):
        raise ConfigurationError(f"tol must be a number >= 0, got {tol!r}")


def _layout(arm: Arm, controlled) -> _Layout:
    names = (controlled,) if isinstance(controlled, str) else tuple(controlled)
    per_arm = _LAYOUTS.get(id(arm))
    if per_arm is None:
        try:
            weakref.finalize(arm, _LAYOUTS.pop, id(arm), None)
        except TypeError:  # an arm that cannot be weakly referenced: no cache
            return _make_layout(arm, names)
        per_arm = _LAYOUTS[id(arm)] = {}
    layout = per_arm.get(names)
    if layout is None:
        layout = per_arm[names] = _make_layout(arm, names)
    return layout


class CouplingLaw:
    """The coupling law of one arm for one controlled set: the layout is its model, the scratch its
    own data (Pinocchio's Model/Data split); the arm is not changed.

    Parameters
    ----------
    arm : Arm
        The model.
    controlled : sequence of str
        The controlled coordinates (r of them, or as many as the free joints allow with ``held``).
    held : sequence of int
        Passive joints kept braked (sequential release).
    compiled : bool or None
        Use the compiled kernel of the direct form (:mod:`passivearm._law`) on n-joint arms, fused
        with the arm's terms where it has compiled tree dynamics (default: yes); False takes the
        NumPy path.

    Raises
    ------
    CoordinateError
        Unknown names or the wrong number of them.

    Examples
    --------
    >>> import passivearm as pa
    >>> arm = pa.TwoLinkArm()
    >>> law = CouplingLaw(arm, ("y",))
    >>> q = pa.inverse_kinematics(arm, (0.4, 0.0))
    >>> law.torque(q, [0.0, 0.0], [1.0]).shape
    (1,)
    """

    def __init__(self, arm: Arm, controlled, *, held=(), compiled: bool | None = None):
        names = (controlled,) if isinstance(controlled, str) else tuple(controlled)
        self.arm = arm
        self.held = tuple(sorted(int(j) for j in held))
        self.compiled = HAVE_COMPILED if compiled is None else bool(compiled)
        self.layout = _make_layout(arm, names) if not self.held else None
        if self.held:
            self._names = names
            _held_layout(arm, names, self.held)  # checks names and brakes now
        else:
            self._names = self.layout.coords.names

    @property
    def controlled(self) -> tuple:
        """The controlled coordinates."""
        return self._names

    @property
    def tree_layout(self):
        """The layout of the controlled set with no joint held (the compiled engines' zero rows and
        fused-kernel arguments; :mod:`passivearm.sim.compiled_tree` drops the held joints' rows itself)."""
        return self.layout if self.layout is not None else _layout(self.arm, self._names)

    def motion(self, q, qd, acc, *, tol: float = SINGULARITY_TOL) -> CoupledMotion:
        """Torques, joint accelerations and singularity measure at one state (see :func:`coupled_motion`).

        Parameters
        ----------
        q, qd : (n,) array_like
            Joint positions [rad or m] and velocities, order of ``arm.joints``.
        acc : (r,) array_like
            Desired accelerations of the controlled coordinates [m/s^2 or rad/s^2].
        tol : float
            The law refuses states whose |singularity measure| is below ``tol``.

        Returns
        -------
        CoupledMotion

        Raises
        ------
        DynamicSingularityError
            At or near a dynamic singular point.
        CoordinateError, ConfigurationError
            Bad names, shapes or non-finite input.
        """
        _tol(tol)
        if self.held:
            return _held_motion(self.arm, q, qd, acc, self._names, self.held, tol)
        return _motion(self.arm, self.layout, q, qd, acc, tol, self.compiled)

    def torque(self, q, qd, acc, *, tol: float = SINGULARITY_TOL) -> np.ndarray:
        """Active torques (see :func:`coupling_torque`).

        Parameters
        ----------
        q, qd : (n,) array_like
            Joint positions [rad or m] and velocities, order of ``arm.joints``.
        acc : (r,) array_like
            Desired accelerations of the controlled coordinates [m/s^2 or rad/s^2].
        tol : float
            The law refuses states whose |singularity measure| is below ``tol``.

        Returns
        -------
        tau : (r,) ndarray
            In the order of ``arm.active`` [N m or N].

        Raises
        ------
        DynamicSingularityError
            At or near a dynamic singular point.
        CoordinateError, ConfigurationError
            Bad names, shapes or non-finite input.
        """
        _tol(tol)
        return _finite(_torque(self.arm, self.layout, self._names, self.held, q, qd, acc, tol, self.compiled), qd, acc)

    def torque_and_measure(self, q, qd, acc, tol: float = SINGULARITY_TOL) -> tuple[list, float]:
        """Torques as floats and the singularity measure: the control loop's entry.

        Parameters
        ----------
        q, qd : (n,) array_like
            Joint positions [rad or m] and velocities, order of ``arm.joints``.
        acc : (r,) array_like
            Desired accelerations of the controlled coordinates [m/s^2 or rad/s^2].
        tol : float
            The law refuses states whose |singularity measure| is below ``tol``.

        Returns
        -------
        tau : list of float
            [N m or N].
        measure : float

        Raises
        ------
        DynamicSingularityError
            At or near a dynamic singular point.
        CoordinateError, ConfigurationError
            Bad names, shapes or non-finite input.
        """
        _tol(tol)
        return _torque_and_measure(self.arm, self.layout, self._names, self.held, q, qd, acc, tol, self.compiled)


def _tree_law(arm: Arm, layout: _Layout, q, qd, acc, tol: float, tau: np.ndarray) -> float:
    """The fused kernel on a compiled tree arm: writes ``tau`` and ``layout.qdd``, returns the
    measure; raises for bad input (checked only when the kernel refuses it) or a singular state."""
    law = _LAW or _law()
    if type(acc) is list:  # the control loop's accelerations (floats); anything odd fails below and is checked
        acc = _array(acc)
    try:
        measure = law.tree_motion(*layout.tree, q, qd, acc, tau, layout.qdd)
    except TypeError:  # not contiguous float64 arrays (lists, other dtypes, views): checked, converted, again
        n = len(layout.qdd)
        q, qd, acc = (np.ascontiguousarray(v) for v in _checks.fast_state(q, qd, acc, n, len(tau)))
        measure = law.tree_motion(*layout.tree, q, qd, acc, tau, layout.qdd)
    if not abs(measure) >= tol:
        _checks.fast_state(q, qd, acc, len(layout.qdd), len(tau))  # raises for a wrong shape or a non-finite input
        if _refused(measure, lambda: _system(arm, layout, q), tol,
                    lambda: passive_rcond_of(arm.mass_matrix(q), layout.passive)):
            raise _singular(measure, q, layout.coords.names)
    return measure


def _torque(arm, layout, names, held, q, qd, acc, tol, compiled) -> np.ndarray:
    """The torques by the cheapest form: the seed's arm in scalars, the fused kernel on a compiled
    tree arm, else the direct form."""
    if not held and layout.kernels is not None:
        return _array((_scalar(arm, q, qd, acc, layout, tol)[0],))
    if not held and compiled and layout.tree is not None:
        tau = np.empty(len(layout.active))
        _tree_law(arm, layout, q, qd, acc, tol, tau)
        return tau
    if held:
        return _held_motion(arm, q, qd, acc, names, held, tol).tau
    return _motion(arm, layout, q, qd, acc, tol, compiled).tau


def _torque_and_measure(arm, layout, names, held, q, qd, acc, tol, compiled) -> tuple[list, float]:
    """:func:`_torque` as a list of floats, with the singularity measure."""
    if not held and layout.kernels is not None:
        result = _scalar(arm, q, qd, acc, layout, tol)
        return [result[0]], result[3]
    if not held and compiled and layout.tree is not None:
        tau = np.empty(len(layout.active))
        measure = _tree_law(arm, layout, q, qd, acc, tol, tau)
        return tau.tolist(), measure
    motion = _held_motion(arm, q, qd, acc, names, held, tol) if held else _motion(arm, layout, q, qd, acc, tol, compiled)
    return motion.tau.tolist(), motion.measure


def _held_layout(arm: Arm, controlled, held):
    layout = _layout(arm, controlled)
    if any(j not in arm.passive for j in held):
        raise ConfigurationError(f"held={list(held)}: only passive joints {list(arm.passive)} have brakes")
    return layout


#: A tip row of J_C shorter than this fraction of the arm's longest tip Jacobian row is taken as
#: zero: the coordinate does not move (z of a planar arm), however the round-off makes it look.
_ZERO_ROW = 1e-12


def _measure(A: np.ndarray, tip_rows, det: float) -> float:
    """Hadamard ratio det(A) / prod ||A_i|| of A = [M_P; J_C]; 0 if a tip row is shorter than its
    threshold (``tip_rows`` holds (row, threshold) pairs), i.e. its coordinate does not move.

    Small arrays: Python arithmetic on tolist() beats NumPy's per-call overhead here.
    """
    norms = [_hypot(*row) for row in A.tolist()]
    for i, shortest in tip_rows:
        if norms[i] <= shortest:
            return 0.0
    scale = _prod(norms)
    return det / scale if scale > 0.0 else 0.0


def passive_rcond_of(M, free_passive):
    """The reciprocal condition number of the released passive joints' inertia block
    ``M[P, P]`` with its diagonal scaled to 1 (1 for one joint): how ill-conditioned the coupling
    is by the arm's own make, whatever the controlled coordinates. A long chain's is small
    (5e-7 for 25 passive joints of a 50-link chain) and never zero (``M`` is positive definite).
    Loops and ``np.linalg`` only: the tree kernel compiles it in."""
    k = free_passive.shape[0]
    if k <= 1:
        return 1.0
    block = np.empty((k, k))
    for i in range(k):
        for j in range(k):
            block[i, j] = M[free_passive[i], free_passive[j]] / np.sqrt(M[free_passive[i], free_passive[i]]
                                                                        * M[free_passive[j], free_passive[j]])
    return 1.0 / np.linalg.cond(block)


def _refused(measure: float, A, tol: float, reference=1.0) -> bool:
    """Whether the law refuses a state of singularity measure ``measure`` (:data:`SINGULARITY_TOL`):
    ``|measure| < tol`` and, for a system above 2 x 2, the reciprocal condition number of ``A``
    with its rows normalized under ``tol`` times ``reference``, the reciprocal condition number
    the arm's passive inertia has by itself (:func:`passive_rcond_of`; 1 for one passive joint), so
    that a long chain that is well conditioned for its kind is served. ``A`` and ``reference`` may
    be callables giving them (computed only in this rare case). A measure of 0 (a tip coordinate
    that does not move) or NaN is always refused."""
    if abs(measure) >= tol:
        return False
    if not measure or not _isfinite(measure):
        return True
    A = A() if callable(A) else A
    if len(A) <= 2:  # unit rows: 1 / cond = s_min / s_max <= s_min <= s_min s_max = |measure|
        return True
    rows = A / np.linalg.norm(A, axis=1)[:, None]
    reference = reference() if callable(reference) else reference
    return not 1.0 / np.linalg.cond(rows) >= tol * reference


def _system(arm: Arm, layout: _Layout, q) -> np.ndarray:
    """``A = [M_P; J_C]`` of the direct form at ``q`` (the same matrix :func:`dynamic_singularity` measures)."""
    A = layout.G @ np.concatenate((arm.mass_matrix(q), arm.tip_spatial_jacobian(q)))
    return A + layout.E if layout.E is not None else A


def _lu_det(lu: np.ndarray, piv: np.ndarray) -> float:
    """Determinant from LAPACK's LU factors (0-based pivots)."""
    det = _prod(lu.diagonal().tolist())
    if sum(1 for i, p in enumerate(piv.tolist()) if p != i) % 2:
        det = -det
    return det


def _lu(A: np.ndarray):
    lu, piv, info = dgetrf(A)
    return lu, piv, _lu_det(lu, piv)


def _singular(measure: float, q, names) -> DynamicSingularityError:
    return DynamicSingularityError(
        f"dynamic singular point for controlled={list(names)} at q={np.round(np.asarray(q, float), 6).tolist()}: "
        f"singularity measure {measure:.3g}; the passive rows cannot be solved for these coordinates",
        measure=measure, q=q,
    )


def _scalar(arm: Arm, q, qd, acc, layout: _Layout, tol: float):
    """The direct form by the arm's closed-form kernels (the seed's arm: eqs. 17-19 on floats).

    This is the inner loop of every 2-DOF simulation: the inputs are read as they come (lists,
    tuples or arrays) and checked by one finite test. Returns ``(tau, qdd_0, qdd_1, measure)``.
    """
    try:
        if type(q) is _ndarray and type(qd) is _ndarray and type(acc) is _ndarray:
            (phi, psi), (dphi, dpsi), (a,) = q.tolist(), qd.tolist(), acc.tolist()
        else:
            (phi, psi), (dphi, dpsi), (a,) = q, qd, acc
        # Only real numbers: booleans are not angles (float(True) is 1.0), nor complex values or dates.
        ok = (type(phi) in _REAL and type(psi) in _REAL and type(dphi) in _REAL and type(dpsi) in _REAL
              and type(a) in _REAL)
        phi, psi, dphi, dpsi, a = float(phi), float(psi), float(dphi), float(dpsi), float(a)
        ok = ok and _isfinite(phi + psi + dphi + dpsi + a)
    except (TypeError, ValueError):
        ok = False
    if not ok:
        _check_state(arm, q, qd, acc, 1)
        if _isfinite(float(acc[0]) if len(acc) == 1 else math.nan):
            raise ConfigurationError(f"the state q = {list(q)}, qd = {list(qd)}, acc = {list(acc)} overflows double "
                                     f"precision (a sum of its values is infinite)")
        raise ConfigurationError(f"acc must have 1 finite entry, got {acc!r}")
    result = layout.kernels.direct_form(layout.coords.rows[0], phi, psi, dphi, dpsi, a, layout.zero_row)
    if not abs(result[3]) >= tol:
        raise _singular(result[3], (phi, psi), layout.coords.names)
    return result


def _check_state(arm: Arm, q, qd, acc, r: int):
    return (
        _checks.vector(q, arm.n, "q"),
        _checks.vector(qd, arm.n, "qd"),
        _checks.vector(acc, r, "acc"),
    )


def _held_motion(arm: Arm, q, qd, acc, controlled, held, tol: float) -> CoupledMotion:
    """The law with the passive joints ``held`` braked (sequential release, seed section 2.2).

    A held joint has zero velocity and acceleration and an unknown brake torque, so its row of
    eq. (1) drops out; the unknowns are the free joints' accelerations:

        [ M[P_free, F] ] qdd_F = [ -b_P_free          ]
        [ J_C[:, F]    ]         [ acc - (Jdot qd)_C  ]
    """
    held = sorted(set(int(j) for j in held))
    layout = _held_layout(arm, controlled, held)  # checks the names and r, and gives the zero-row scale
    coords = layout.coords
    free = [i for i in range(arm.n) if i not in held]
    free_passive = [j for j in arm.passive if j not in held]
    q, qd, acc = _check_state(arm, q, qd, acc, len(coords))
    qd = qd.copy()
    qd[held] = 0.0  # a braked joint does not move
    M, b, J, Jdqd = arm.terms(q, qd)
    A = np.vstack([M[np.ix_(free_passive, free)], coords.jacobian(J)[:, free]])
    rhs = np.concatenate([-b[free_passive], acc - coords.jdot_qd(Jdqd)])
    lu, piv, det = _lu(A)
    tip_rows = [(i - len(arm.passive) + len(free_passive), shortest) for i, shortest in layout.tip_rows]
    measure = _measure(A, tip_rows, det)
    if _refused(measure, A, tol, lambda: passive_rcond_of(M, np.array(free_passive, dtype=np.int64))):
        raise _singular(measure, q, coords.names)
    qdd = np.zeros(arm.n)
    qdd[free] = dgetrs(lu, piv, rhs)[0]
    return CoupledMotion((M @ qdd + b)[list(arm.active)], qdd, measure)


def coupled_motion(arm: Arm, q, qd, acc, controlled=("y",), *, tol: float = SINGULARITY_TOL, held=()) -> CoupledMotion:
    """Torques, joint accelerations and singularity measure of the coupling law.

    ``held`` lists passive joints whose brakes
    are engaged (their rows drop out; sequential release of the seed's section 2.2).

    Parameters
    ----------
    arm : Arm
        The model.
    q, qd : (n,) array_like
        Joint positions [rad or m] and velocities, order of ``arm.joints``.
    acc : (r,) array_like
        Desired accelerations of the controlled coordinates [m/s^2 or rad/s^2].
    tol : float
        The law refuses states whose |singularity measure| is below ``tol``.
    controlled : sequence of str
        The controlled coordinates (see :func:`coupling_torque`).
    held : sequence of int
        Passive joints held by their brakes.

    Returns
    -------
    CoupledMotion
    """
    _tol(tol)
    if held:
        motion = _held_motion(arm, q, qd, acc, controlled, held, tol)
    else:
        motion = _motion(arm, _layout(arm, controlled), q, qd, acc, tol, HAVE_COMPILED)
    _finite(motion.tau, qd, acc)
    _finite(motion.qdd, qd, acc)
    return motion


def _motion(arm: Arm, layout: _Layout, q, qd, acc, tol: float, compiled: bool) -> CoupledMotion:
    """The direct form with a given layout (its scratch arrays are used)."""
    if layout.kernels is not None:
        tau, qdd0, qdd1, measure = _scalar(arm, q, qd, acc, layout, tol)
        return CoupledMotion(np.array([tau]), np.array([qdd0, qdd1]), measure)
    if compiled and layout.tree is not None:
        tau = np.empty(len(layout.active))
        measure = _tree_law(arm, layout, q, qd, acc, tol, tau)
        return CoupledMotion(tau, layout.qdd.copy(), measure)
    B, w = layout.B, layout.w
    n = len(B) - 6
    r = len(w) - n - 6
    if not (compiled and _checks.fast_types(q, qd, acc, n, r)):
        q, qd, acc = _checks.fast_state(q, qd, acc, n, r)
    if compiled:
        # Float64 arrays of the right shapes here; their finiteness is checked on the way out: a
        # non-finite input makes the measure or tau non-finite, and only then are the inputs
        # examined (for the message).
        tau, qdd = np.empty(r), np.empty(n)
        M, b, J, Jdqd = arm.terms(q, qd)
        measure = (_LAW or _law()).direct_form(M, b, J, Jdqd, acc, layout.spec, layout.zero_row, _ZERO_ROW, tau, qdd)
        if not (abs(measure) >= tol and _isfinite(sum(tau.tolist()))):
            _checks.fast_state(q, qd, acc, n, r)  # raises for a non-finite input
            if _refused(measure, lambda: _system(arm, layout, q), tol, lambda: passive_rcond_of(M, layout.passive)):
                raise _singular(measure, q, layout.coords.names)
        return CoupledMotion(tau, qdd, measure)
    M, b, J, Jdqd = arm.terms(q, qd)
    # Few NumPy calls into scratch buffers: at n ~ 6 each call costs more than its arithmetic.
    B[:n] = M
    B[n:] = J
    A = layout.G @ B
    if layout.E is not None:
        A += layout.E
    w[:n] = b
    w[n:n + 6] = Jdqd
    w[n + 6:] = acc
    lu, piv, qdd, _ = dgesv(A, layout.R @ w)
    measure = _measure(A, layout.tip_rows, _lu_det(lu, piv))
    if _refused(measure, A, tol, lambda: passive_rcond_of(M, layout.passive)):
        raise _singular(measure, q, layout.coords.names)
    return CoupledMotion((M @ qdd + b)[layout.active], qdd, measure)


def torque_and_measure(arm: Arm, q, qd, acc, controlled, tol: float = SINGULARITY_TOL, held=()) -> tuple[list, float]:
    """``(tau as a list of floats, singularity measure)``: the control loop's entry to the law."""
    _tol(tol)
    layout = None if held else _layout(arm, controlled)
    return _torque_and_measure(arm, layout, controlled, held, q, qd, acc, tol, HAVE_COMPILED)


def coupling_torque(arm: Arm, q, qd, acc, controlled=("y",), *, tol: float = SINGULARITY_TOL, held=()) -> np.ndarray:
    """Active torques that give the controlled coordinates the accelerations ``acc`` (eq. 14).

    Parameters
    ----------
    arm : Arm
        The model (n joints, r actuators).
    q, qd : (n,) array_like
        Joint positions [rad or m] and velocities, all joints, order of ``arm.joints``.
    acc : (r,) array_like
        Desired accelerations of the controlled coordinates, in the order of ``controlled``
        [m/s^2 or rad/s^2].
    controlled : sequence of str
        Exactly r coordinate names: ``"x"``, ``"y"``, ``"z"``, ``"rx"``, ``"ry"``, ``"rz"`` or
        ``"q:<joint>"``, in any mix; the accelerations of ``"rx"``, ``"ry"``, ``"rz"`` are the
        components of the tip's angular acceleration in the base frame [rad/s^2].
    tol : float
        The law refuses states whose :func:`dynamic_singularity` magnitude is below ``tol``.
    held : sequence of int
        Passive joints held by their brakes (sequential release); then as many coordinates as
        there are free joints minus free passive joints are controlled.

    Returns
    -------
    tau : (r,) ndarray
        Torques of the active joints, in the order of ``arm.active`` [N m or N].

    Raises
    ------
    DynamicSingularityError
        At or numerically near a dynamic singular point (carries ``.measure``).
    CoordinateError, ConfigurationError
        Unknown coordinate, wrong number of coordinates, wrong shapes, non-finite input.

    Examples
    --------
    >>> import passivearm as pa
    >>> arm = pa.TwoLinkArm()
    >>> q = pa.inverse_kinematics(arm, (0.4, 0.0), elbow="down")
    >>> pa.coupling_torque(arm, q, [0.0, 0.0], [1.0], controlled=("y",)).shape
    (1,)
    """
    _tol(tol)
    layout = _layout(arm, controlled)  # checks the names also when joints are held
    if not held and layout.kernels is not None:  # the seed's arm on floats: one finite test of the float
        tau = _scalar(arm, q, qd, acc, layout, tol)[0]
        return _array((tau,)) if tau - tau == 0.0 else _finite(_array((tau,)), qd, acc)
    return _finite(_torque(arm, None if held else layout, controlled, held, q, qd, acc, tol, HAVE_COMPILED), qd, acc)


def _finite(result: np.ndarray, qd, acc) -> np.ndarray:
    """``result``, or ConfigurationError where finite input overflowed (|qd| of 1e155 squares past
    double precision): a request the law cannot serve, never a silent NaN. The sum of a few floats
    is finite exactly when each is, but where it overflows: that case is checked in full."""
    total = sum(result.tolist())
    if total - total == 0.0 or np.isfinite(result).all():
        return result
    raise ConfigurationError(f"the result is not finite ({np.asarray(result).tolist()}): the input overflows double "
                             f"precision (largest |qd| {np.max(np.abs(np.asarray(qd, dtype=float))):.3g}, largest "
                             f"|acc| {np.max(np.abs(np.asarray(acc, dtype=float)), initial=0.0):.3g})")


def dynamic_singularity(arm: Arm, q, controlled=("y",)) -> float:
    """Scale-free dynamic singularity measure of the controlled set at ``q``.

    Returns the Hadamard ratio of ``A = [M_P; J_C]``,

        s = det(A) / prod_i ||A_i||,      -1 <= s <= 1,

    which does not depend on the units of the coordinates or of the inertias (each row's scale
    cancels). ``s = 0`` exactly where ``det A = det(M2 H1) det J = 0``: where ``J`` is regular,
    at the seed's dynamic singular points (section 5.3); ``|s| = 1`` when the rows are
    orthogonal. The sign flips across a singular curve, which is what a map contours.
    Each row is normalized on its own, so the value (not its zeros) changes when the base frame is
    rotated about an axis that mixes two controlled tip coordinates; it also falls to zero where
    the controlled rows of J lose rank (the law cannot serve there either).

    Parameters
    ----------
    arm : Arm
    q : (n,) array_like
        Joint positions [rad or m].
    controlled : sequence of str
        The controlled coordinates.

    Returns
    -------
    float
        In [-1, 1].
    """
    layout = _layout(arm, controlled)
    q = _checks.vector(q, arm.n, "q")
    if layout.kernels is not None:
        if not _isfinite(float(q[0]) + float(q[1])):
            raise ConfigurationError(f"q = {q.tolist()}: the angles overflow double precision (their sum is infinite)")
        return layout.kernels.direct_form(layout.coords.rows[0], float(q[0]), float(q[1]), 0.0, 0.0, 0.0,
                                          layout.zero_row)[3]
    A = _system(arm, layout, q)
    return _measure(A, layout.tip_rows, _lu(A)[2])


def compensating_accelerations(arm: Arm, q, qd, acc, controlled, compensating, *, tol: float = SINGULARITY_TOL) -> np.ndarray:
    """Accelerations of the compensating coordinates that the law produces (eq. 13).

    ``xdd = J_X qdd + (Jdot qd)_X`` with ``qdd`` from the direct form; ``compensating`` are
    any coordinate names (n - r of them for the seed's square case, but any number works).

    Parameters
    ----------
    arm : Arm
        The model.
    q, qd : (n,) array_like
        Joint positions [rad or m] and velocities, order of ``arm.joints``.
    acc : (r,) array_like
        Desired accelerations of the controlled coordinates [m/s^2 or rad/s^2].
    tol : float
        The law refuses states whose |singularity measure| is below ``tol``.
    controlled : sequence of str
        The controlled coordinates (see :func:`coupling_torque`).
    compensating : sequence of str
        The coordinates whose accelerations are asked for.

    Returns
    -------
    (k,) ndarray
        [m/s^2 or rad/s^2].
    """
    _tol(tol)
    motion = coupled_motion(arm, q, qd, acc, controlled, tol=tol)
    X = coordinates(arm, compensating)
    terms = arm.terms(np.asarray(q, dtype=float), np.asarray(qd, dtype=float))
    return _finite(X.jacobian(terms.J) @ motion.qdd + X.jdot_qd(terms.Jdqd), qd, acc)


def eq14_torque(arm: Arm, q, qd, acc, controlled, compensating) -> np.ndarray:
    """A literal NumPy transcription of the seed's eq. (14) with ``H = J^-1``.

    For reference and tests only: it needs a square operational space, ``p = [x; y]`` with
    ``compensating`` (x, n - r names) and ``controlled`` (y, r names), and fails where ``J``
    is singular. Use :func:`coupling_torque` instead.

    Parameters
    ----------
    arm : Arm
    q, qd : (n,) array_like
    acc : (r,) array_like
        Desired accelerations of ``controlled``.
    controlled : sequence of str
        The r controlled coordinates (y).
    compensating : sequence of str
        The n - r compensating coordinates (x).

    Returns
    -------
    tau : (r,) ndarray
        [N m or N].
    """
    _checks.arm(arm)
    q, qd, acc = _checks.vector(q, arm.n, "q"), _checks.vector(qd, arm.n, "qd"), _checks.vector(acc, arm.r, "acc")
    X, Y = coordinates(arm, compensating), coordinates(arm, controlled)
    if len(X) + len(Y) != arm.n or len(Y) != arm.r:
        raise ConfigurationError(
            f"eq. (14) needs r = {arm.r} controlled and n - r = {arm.n - arm.r} compensating coordinates"
        )
    M, b, Jtip, Jdqd_tip = arm.terms(q, qd)
    J = np.vstack([X.jacobian(Jtip), Y.jacobian(Jtip)])
    Jdqd = np.concatenate([X.jdot_qd(Jdqd_tip), Y.jdot_qd(Jdqd_tip)])
    H = np.linalg.inv(J)
    k = arm.n - arm.r
    H1, H2 = H[:, :k], H[:, k:]
    active, passive = list(arm.active), list(arm.passive)
    M1, M2 = M[active], M[passive]
    b1, b2 = b[active], b[passive]
    G = M1 @ H1 @ np.linalg.inv(M2 @ H1)
    return _finite((M1 - G @ M2) @ (H2 @ acc - H @ Jdqd) + b1 - G @ b2, qd, acc)
