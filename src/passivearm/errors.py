"""Exceptions of passivearm: every one is a ``ValueError`` subclass naming the problem."""

from __future__ import annotations

__all__ = [
    "PassiveArmError",
    "ModelError",
    "CoordinateError",
    "DynamicSingularityError",
    "ConfigurationError",
    "UnreachableError",
]


class PassiveArmError(ValueError):
    """Base class of all errors raised on bad input or an unservable request."""


class ModelError(PassiveArmError):
    """A model definition is not physical or not supported (parameters, URDF, joint names)."""


class CoordinateError(PassiveArmError):
    """An operational coordinate name is unknown or the controlled set is not usable."""


class ConfigurationError(PassiveArmError):
    """Arguments of a computation have the wrong shape, are not finite, or do not fit together."""


class UnreachableError(PassiveArmError):
    """A goal lies outside the workspace of the arm."""


class DynamicSingularityError(PassiveArmError):
    """The controlled coordinates cannot be driven here: det[M_P; J_C] is (numerically) zero.

    Attributes
    ----------
    measure : float
        The scale-free singularity measure at the offending state (see
        :func:`passivearm.dynamic_singularity`).
    q : tuple of float
        The joint positions at which it happened.
    """

    def __init__(self, message: str, *, measure: float, q=()):
        super().__init__(message)
        self.measure = float(measure)
        self.q = tuple(float(v) for v in q)
