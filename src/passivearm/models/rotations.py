"""Rotations at the interface: checked rotation matrices from matrices, quaternions or roll-pitch-yaw,
and SO(3)'s exponential and logarithm (Pinocchio's ``exp3`` / ``log3``)."""

from __future__ import annotations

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

