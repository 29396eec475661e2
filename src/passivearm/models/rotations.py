"""Rotations at the interface: checked rotation matrices from matrices, quaternions or roll-pitch-yaw,
and SO(3)'s exponential and logarithm (Pinocchio's ``exp3`` / ``log3``)."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from .. import _checks
from ..errors import ConfigurationError

#: How far from orthonormal (max |R^T R - I|) and from det +1 a given matrix may be.
ORTHONORMAL_TOL = 1e-6


def log3(R) -> np.ndarray:
    """The rotation vector (axis times angle, angle in [0, pi]) of a rotation matrix, shape (3,).

    Raises
    ------
    ConfigurationError
        Not a finite, real, orthonormal 3x3 matrix of determinant +1.
    """
    if type(R) is not np.ndarray or R.dtype != np.float64 or R.shape != (3, 3) or not _orthonormal(R):
        R = _checked(R, "R")  # the message; the control loop's own products take the test above
    return np.asarray(pin.log3(R), dtype=float).copy()


def exp3(w) -> np.ndarray:
    """The rotation matrix of a rotation vector ``w`` [rad], shape (3, 3).

    Raises
    ------
    ConfigurationError
        Not three finite real numbers.
    """
    return np.asarray(pin.exp3(_checks.vector(w, 3, "w")), dtype=float).copy()


def _orthonormal(R: np.ndarray) -> bool:
    """``R^T R = I`` to :data:`ORTHONORMAL_TOL` and ``det R > 0``, on floats (a control loop asks each sample)."""
    (a, b, c), (d, e, f), (g, h, i) = R.tolist()
    products = (a * a + d * d + g * g - 1.0, b * b + e * e + h * h - 1.0, c * c + f * f + i * i - 1.0,
                a * b + d * e + g * h, a * c + d * f + g * i, b * c + e * f + h * i)
    return (all(abs(p) <= ORTHONORMAL_TOL for p in products)  # NaN fails
            and a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g) > 0.0)




#: Pinocchio's ``TaylorSeriesExpansion<double>::precision<2>()`` and ``<3>()``: eps^(1/3), eps^(1/4).
_PRECISION_2, _PRECISION_3 = 2.220446049250313e-16 ** (1.0 / 3.0), 2.220446049250313e-16 ** 0.25
_EPS = 2.220446049250313e-16


def log3_of(R, out):
    """Pinocchio's ``log3`` (``src/spatial/log.hxx``, 3.x) on a float array, written where numba can
    compile it: the tree engine's (:mod:`passivearm.sim.compiled_tree`). Writes the rotation vector
    of ``R`` (3, 3) into ``out`` (3,) and returns the angle [rad]; ``tests/test_orientation.py``
    holds it to Pinocchio's own to round-off, the near-pi branch included.

    Parameters
    ----------
    R : (3, 3) ndarray
        A rotation matrix.
    out : (3,) ndarray

    Returns
    -------
    float
    """
    # renormalize_rotation_matrix: columns 0 and 1 normalized, 2 = 0 x 1, then 0 = 1 x 2.
    n0 = math.sqrt(R[0, 0] * R[0, 0] + R[1, 0] * R[1, 0] + R[2, 0] * R[2, 0])
    n1 = math.sqrt(R[0, 1] * R[0, 1] + R[1, 1] * R[1, 1] + R[2, 1] * R[2, 1])
    a0, a1, a2 = R[0, 0] / n0, R[1, 0] / n0, R[2, 0] / n0
    b0, b1, b2 = R[0, 1] / n1, R[1, 1] / n1, R[2, 1] / n1
    c0, c1, c2 = a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0
    a0, a1, a2 = b1 * c2 - b2 * c1, b2 * c0 - b0 * c2, b0 * c1 - b1 * c0
    m = ((a0, b0, c0), (a1, b1, c1), (a2, b2, c2))
    tr = a0 + b1 + c2
    cos_value = (tr - 1.0) / 2.0
    prec = _PRECISION_2
    if cos_value >= -1.0 + prec:  # nominal
        expansion = math.sqrt(2.0 * (1.0 - cos_value) + _EPS * _EPS)
        if tr <= 3.0 - prec:
            theta = math.acos(cos_value) if tr >= -1.0 + prec else math.pi - expansion
        else:
            theta = expansion
        v0, v1, v2 = 0.5 * (m[2][1] - m[1][2]), 0.5 * (m[0][2] - m[2][0]), 0.5 * (m[1][0] - m[0][1])
        if theta >= prec:
            t = theta / math.sin(theta)
        else:
            squared = v0 * v0 + v1 * v1 + v2 * v2
            t = 1.0 + squared / 6.0 + squared * squared * 3.0 / 40.0
        out[0], out[1], out[2] = t * v0, t * v1, t * v2
        return theta
    # Near pi: the axis from the largest of 2 R_ii - tr + 1 (compute_theta_axis).
    val0, val1, val2 = 2.0 * a0 - tr + 1.0, 2.0 * b1 - tr + 1.0, 2.0 * c2 - tr + 1.0
    if val0 >= val1:
        i0 = 0 if val0 >= val2 else 2
    else:
        i0 = 1 if val1 >= val2 else 2
    val = (val0, val1, val2)[i0]
    i1, i2 = (i0 + 1) % 3, (i0 + 2) % 3
    s = math.sqrt(val + _EPS + _EPS * _EPS) * (1.0 if m[i2][i1] >= m[i1][i2] else -1.0)
    axis = [0.0, 0.0, 0.0]
    axis[i0] = s / 2.0
    axis[i1] = 1.0 / (2.0 * s) * (m[i1][i0] + m[i0][i1])
    axis[i2] = 1.0 / (2.0 * s) * (m[i2][i0] + m[i0][i2])
    w = 1.0 / (2.0 * s) * (m[i2][i1] - m[i1][i2])
    norm = math.sqrt(axis[0] * axis[0] + axis[1] * axis[1] + axis[2] * axis[2])
    theta = 2.0 * math.atan2(norm, w)
    for k in range(3):
        out[k] = theta * (axis[k] / norm)
    return theta


def exp3_of(v0, v1, v2, out):
    """Pinocchio's ``exp3`` (``src/spatial/explog.hxx``) of the rotation vector ``(v0, v1, v2)``
    [rad] into ``out`` (3, 3), where numba can compile it (as :func:`log3_of`).

    Parameters
    ----------
    v0, v1, v2 : float
    out : (3, 3) ndarray
    """
    t2 = v0 * v0 + v1 * v1 + v2 * v2 + _EPS * _EPS
    t = math.sqrt(t2)
    st, ct = math.sin(t), math.cos(t)
    if t > _PRECISION_3:
        alpha_vxvx, alpha_vx = (1.0 - ct) / t2, st / t
    else:
        alpha_vxvx, alpha_vx, ct = 0.5 - t2 / 24.0, 1.0 - t2 / 6.0, 1.0 - t2 / 2.0
    v = (v0, v1, v2)
    for i in range(3):
        for j in range(3):
            out[i, j] = alpha_vxvx * v[i] * v[j]
    out[0, 1] -= alpha_vx * v2
    out[1, 0] += alpha_vx * v2
    out[0, 2] += alpha_vx * v1
    out[2, 0] -= alpha_vx * v1
    out[1, 2] -= alpha_vx * v0
    out[2, 1] += alpha_vx * v0
    for i in range(3):
        out[i, i] += ct


def _checked(value, name: str) -> np.ndarray:
    """``value`` as a finite real 3x3 orthonormal matrix of determinant +1, or ConfigurationError."""
    try:
        R = np.asarray(value)
        if R.dtype.kind not in _checks.REAL_KINDS:
            raise TypeError
        R = R.astype(float)
    except (TypeError, ValueError):
        raise ConfigurationError(f"{name} must be a 3x3 rotation matrix of real numbers, got {value!r}") from None
    if R.shape != (3, 3):
        raise ConfigurationError(f"{name} must be a 3x3 rotation matrix, got shape {R.shape}")
    if not np.isfinite(R).all():
        raise ConfigurationError(f"{name} must be finite, got {R.tolist()}")
    error = float(np.max(np.abs(R.T @ R - np.eye(3))))
    if error > ORTHONORMAL_TOL:
        raise ConfigurationError(f"{name} is not orthonormal (max |R^T R - I| = {error:.3g}); "
                                 f"give a rotation matrix, a quaternion or roll-pitch-yaw angles")
    if np.linalg.det(R) < 0.0:
        raise ConfigurationError(f"{name} has determinant -1: a reflection, not a rotation")
    return R


def rotation_matrix(value, name: str = "rotation") -> np.ndarray:
    """A checked 3x3 rotation matrix.

    Parameters
    ----------
    value : (3, 3) array_like
        Must be orthonormal with determinant +1 (to ``ORTHONORMAL_TOL``); it is re-orthonormalised.
    name : str
        The argument's name for messages.

    Raises
    ------
    ConfigurationError
        Not 3x3, not finite, not orthonormal, or a reflection.
    """
    R = _checked(value, name)
    U, _, Vt = np.linalg.svd(R)
    return U @ Vt


def rotation_from_quaternion(w, x, y, z, name: str = "quaternion") -> np.ndarray:
    """The rotation of the quaternion ``w + x i + y j + z k`` (scalar first, normalised here).

    Raises
    ------
    ConfigurationError
        A zero or non-finite quaternion.
    """
    if not all(_checks.is_real(v) for v in (w, x, y, z)):
        raise ConfigurationError(f"{name} must be four real numbers (w, x, y, z), got {(w, x, y, z)!r}")
    values = np.array([w, x, y, z], dtype=float)
    if not np.isfinite(values).all():
        raise ConfigurationError(f"{name} must be finite, got {values.tolist()}")
    largest = float(np.max(np.abs(values)))
    if largest < 1e-12:
        raise ConfigurationError(f"{name} is zero: it describes no rotation")
    values = values / largest  # scaled first: components near 1e308 do not overflow the norm
    w, x, y, z = values / np.linalg.norm(values)
    return np.array(pin.Quaternion(w, x, y, z).toRotationMatrix())


def rotation_from_rpy(roll, pitch, yaw, name: str = "rpy") -> np.ndarray:
    """``Rz(yaw) Ry(pitch) Rx(roll)``: URDF's roll-pitch-yaw [rad] about the fixed base axes."""
    if not all(_checks.is_real(v) for v in (roll, pitch, yaw)):
        raise ConfigurationError(f"{name} must be three real angles [rad], got {(roll, pitch, yaw)!r}")
    values = np.array([roll, pitch, yaw], dtype=float)
    if not np.isfinite(values).all():
        raise ConfigurationError(f"{name} must be finite, got {values.tolist()}")
    return np.array(pin.rpy.rpyToMatrix(*values))


def rotation_angle(R) -> float:
    """The angle of a rotation matrix [rad], in [0, pi]."""
    return float(np.linalg.norm(log3(R)))


def relative_angle(R_a, R_b) -> float:
    """The angle of the rotation from ``R_b`` to ``R_a`` [rad], ``|log3(R_a R_b^T)|``."""
    return rotation_angle(_checked(R_a, "R_a") @ _checked(R_b, "R_b").T)


__all__ = ["ORTHONORMAL_TOL", "exp3", "log3", "relative_angle", "rotation_angle", "rotation_from_quaternion",
           "rotation_from_rpy", "rotation_matrix"]

