"""Inverse kinematics for Cartesian goals: closed form for the 2-link arm, numerical otherwise."""

from __future__ import annotations

import numpy as np

from .. import _checks
from .._words import ELBOWS as ELBOWS
from ..coordinates import coordinates
from ..errors import ConfigurationError, UnreachableError
from ..models.base import Arm


def inverse_kinematics(arm: Arm, target, *, elbow: str = "down", names=("x", "y"), q0=None, tol: float = 1e-10) -> np.ndarray:
    """Joint positions that put the coordinates ``names`` at ``target``.

    For :class:`TwoLinkArm` the closed form of eq. (18): ``elbow="down"`` gives ``psi > 0``
    (the elbow lies clockwise of the base-to-tip line; at the seed's start x = 0.4 m, y = 0 it
    is below the x axis), ``elbow="up"`` gives ``psi < 0``. For other arms a damped least-squares
    solve from ``q0`` (default: zeros) on the named coordinates; redundant joints stay close to
    ``q0``.

    Parameters
    ----------
    arm : Arm
        The model.
    target : sequence of float
        Values of ``names`` [m or rad].
    elbow : {"down", "up"}
        The branch of the closed form (ignored by the numerical solve).
    names : sequence of str
        The coordinates to place (default the tip's x and y).
    q0 : (n,) array_like, optional
        Start of the numerical solve and the posture redundant joints stay near (default zeros).
    tol : float
        Residual the numerical solve must reach [m or rad].

    Returns
    -------
    q : (n,) ndarray
        Joint positions [rad or m].

    Raises
    ------
    UnreachableError
        If the target is outside the workspace (or the numerical solve does not reach it).
    """
    _checks.arm(arm)
    tol = _checks.finite_scalar(tol, "tol", positive=True)
    if elbow not in ELBOWS:
        raise ConfigurationError(f"elbow must be one of {list(ELBOWS)}, got {elbow!r}")
    names = (names,) if isinstance(names, str) else tuple(names)
    target = _checks.vector(target, len(names), "target")
    closed = arm.closed_form_ik(names, target, elbow)  # the seed's arm: eq. (18) by the cosine rule
    if closed is not None:
        return closed
    coords = coordinates(arm, names)
    start = np.zeros(arm.n) if q0 is None else _checks.vector(q0, arm.n, "q0")
    from scipy.optimize import least_squares  # loaded for the arms without a closed form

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
