"""Inverse kinematics for Cartesian goals: closed form for the 2-link arm, numerical otherwise."""

from __future__ import annotations

import math

import numpy as np
from scipy.optimize import least_squares

from .. import _checks
from ..coordinates import coordinates
from ..errors import ConfigurationError, UnreachableError
from ..models.base import Arm
from ..models.two_link import TwoLinkArm

ELBOWS = ("down", "up")


def inverse_kinematics(arm: Arm, target, *, elbow: str = "down", names=("x", "y"), q0=None, tol: float = 1e-10) -> np.ndarray:
    """Joint positions that put the coordinates ``names`` at ``target``.

    For :class:`TwoLinkArm` the closed form of eq. (18): ``elbow="down"`` gives ``psi > 0``
    (the elbow lies clockwise of the base-to-tip line; at the seed's start x = 0.4 m, y = 0 it
    is below the x axis), ``elbow="up"`` gives ``psi < 0``. For other arms a damped least-squares
    solve from ``q0`` (default: zeros) on the named coordinates; redundant joints stay close to
    ``q0``.

    Raises
    ------
    UnreachableError
        If the target is outside the workspace (or the numerical solve does not reach it).
    """
    if elbow not in ELBOWS:
        raise ConfigurationError(f"elbow must be one of {list(ELBOWS)}, got {elbow!r}")
    names = (names,) if isinstance(names, str) else tuple(names)
    target = _checks.vector(target, len(names), "target")
    if isinstance(arm, TwoLinkArm) and names == ("x", "y"):
        x, y = target
        L = arm.L
        c = (x * x + y * y - 2.0 * L * L) / (2.0 * L * L)
        if not -1.0 <= c <= 1.0:
            raise UnreachableError(
                f"target (x={x:g}, y={y:g}) m is outside the workspace: the distance from the base "
                f"must lie in [0, {2 * L:g}] m, got {math.hypot(x, y):.4g} m"
            )
        psi = math.acos(c) * (1.0 if elbow == "down" else -1.0)
        phi = math.atan2(y, x) - math.atan2(L * math.sin(psi), L + L * math.cos(psi))
        return np.array([phi, psi])
    coords = coordinates(arm, names)
    start = np.zeros(arm.n) if q0 is None else _checks.vector(q0, arm.n, "q0")
    result = least_squares(
        lambda q: coords.value(arm, q) - target,
        start,
        jac=lambda q: coords.jacobian(arm.tip_spatial_jacobian(q)),
        xtol=1e-14, ftol=1e-14, gtol=1e-14,
    )
    error = float(np.max(np.abs(coords.value(arm, result.x) - target)))
    if error > max(tol, 1e-9):
        raise UnreachableError(f"target {target.tolist()} for {list(names)} not reached (residual {error:.3g})")
    return result.x
