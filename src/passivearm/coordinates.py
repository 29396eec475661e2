"""Operational coordinates by name: ``"x"``, ``"y"``, ``"z"`` (tip position in the base frame)
and ``"q:<joint>"`` (a joint position).

A set of coordinates is linear in the tip quantities and the joint vector, so its Jacobian rows
and ``Jdot qd`` come from the arm's :class:`~passivearm.models.Terms` by two fixed selections:
``J_C = S_tip J_tip + E`` and ``(Jdot qd)_C = S_tip (Jdot qd)_tip``.
"""

from __future__ import annotations

import functools
import math

import numpy as np

from .errors import CoordinateError
from .models.base import Arm
from .models.two_link import TwoLinkArm

_TIP_AXES = {"x": 0, "y": 1, "z": 2}


def coordinate_names(arm: Arm) -> tuple[str, ...]:
    """All coordinate names this arm understands."""
    return tuple(_TIP_AXES) + tuple(f"q:{joint}" for joint in arm.joints)


class CoordinateSet:
    """An ordered set of operational coordinates of one arm (immutable; build with :func:`coordinates`).

    Attributes
    ----------
    names : tuple of str
        The coordinate names, in order.
    S : (k, 3) ndarray
        Selection of tip axes.
    E : (k, n) ndarray
        Selection of joints.
    """

    def __init__(self, arm: Arm, names: tuple[str, ...]):
        self.names = names
        self.S = np.zeros((len(names), 3))
        self.E = np.zeros((len(names), arm.n))
        for row, name in enumerate(names):
            if name in _TIP_AXES:
                self.S[row, _TIP_AXES[name]] = 1.0
            elif isinstance(name, str) and name.startswith("q:") and name[2:] in arm.joints:
                self.E[row, arm.joints.index(name[2:])] = 1.0
            else:
                raise CoordinateError(
                    f"unknown operational coordinate {name!r}; valid names are {list(coordinate_names(arm))}"
                )
        self.S.flags.writeable = False
        self.E.flags.writeable = False
        # Scalar weights for the 2-DOF fast path: J_C = sx J[0] + sy J[1] + E.
        self.scalar = tuple(self.S[:, :2].ravel().tolist() + self.E.ravel().tolist())
        if arm.n == 2:
            self.rows = tuple(tuple(self.S[i, :2].tolist() + self.E[i].tolist()) for i in range(len(names)))

    def __len__(self) -> int:
        return len(self.names)

    def __repr__(self) -> str:
        return f"CoordinateSet({self.names})"

    def jacobian(self, J_tip: np.ndarray) -> np.ndarray:
        """Rows of the coordinates' Jacobian, shape (k, n), from the tip Jacobian (3, n)."""
        return self.S @ J_tip + self.E

    def jdot_qd(self, Jdqd_tip: np.ndarray) -> np.ndarray:
        """``Jdot qd`` of the coordinates, shape (k,), from that of the tip (3,)."""
        return self.S @ Jdqd_tip

    def value(self, arm: Arm, q) -> np.ndarray:
        """Coordinate values at ``q`` [m or rad], shape (k,)."""
        q = np.asarray(q, dtype=float)
        return self.S @ arm.tip_position(q) + self.E @ q

    def velocity(self, arm: Arm, q, qd) -> np.ndarray:
        """Coordinate velocities ``J_C qd``, shape (k,)."""
        return self.jacobian(arm.tip_jacobian(q)) @ np.asarray(qd, dtype=float)


def coordinate_state(arm: Arm, coords: CoordinateSet, q, qd) -> tuple[list, list]:
    """Values and velocities of ``coords`` at ``(q, qd)`` as lists of floats (for control loops).

    The 2-DOF closed-form arm uses eq. (18)-(19) on floats; other arms go through NumPy.
    """
    if isinstance(arm, TwoLinkArm):
        phi, psi = (q.tolist() if type(q) is np.ndarray else [float(v) for v in q])
        dphi, dpsi = (qd.tolist() if type(qd) is np.ndarray else [float(v) for v in qd])
        L = arm.L
        c1, s1, c12, s12 = math.cos(phi), math.sin(phi), math.cos(phi + psi), math.sin(phi + psi)
        x, y = L * (c1 + c12), L * (s1 + s12)
        w = dphi + dpsi
        xd, yd = -L * (s1 * dphi + s12 * w), L * (c1 * dphi + c12 * w)
        values, rates = [], []
        for sx, sy, e0, e1 in coords.rows:
            values.append(sx * x + sy * y + e0 * phi + e1 * psi)
            rates.append(sx * xd + sy * yd + e0 * dphi + e1 * dpsi)
        return values, rates
    q = np.asarray(q, dtype=float)
    qd = np.asarray(qd, dtype=float)
    return coords.value(arm, q).tolist(), coords.velocity(arm, q, qd).tolist()


@functools.lru_cache(maxsize=512)
def _cached(arm: Arm, names: tuple) -> CoordinateSet:
    return CoordinateSet(arm, names)


def coordinates(arm: Arm, names) -> CoordinateSet:
    """The :class:`CoordinateSet` for ``names`` on ``arm`` (cached).

    Raises
    ------
    CoordinateError
        For an unknown name, a repeated name or an empty set.
    """
    if isinstance(names, str):
        names = (names,)
    names = tuple(names)
    if not names:
        raise CoordinateError("at least one operational coordinate is needed")
    if len(set(names)) != len(names):
        raise CoordinateError(f"operational coordinates listed twice: {list(names)}")
    try:
        return _cached(arm, names)
    except TypeError:  # an unhashable name or arm
        return CoordinateSet(arm, names)
