"""Joint limits of an arm: one record that every planner, controller and plant reads."""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from ..errors import ModelError

_FIELDS = ("lower", "upper", "velocity", "effort")


@dataclasses.dataclass(frozen=True, eq=False)
class JointLimits:
    """Position, velocity and effort limits per joint, in the order of ``arm.joints``.

    Attributes
    ----------
    lower, upper : (n,) ndarray
        Position limits [rad or m]; ``-inf`` / ``inf`` where the joint is unbounded (URDF
        ``continuous`` joints).
    velocity : (n,) ndarray
        Largest speed [rad/s or m/s]; ``inf`` where none is stated.
    effort : (n,) ndarray
        Largest torque or force of the joint's actuator [N m or N]; ``inf`` where none is
        stated. For a passive joint it describes the joint and is not used.

    The arrays are read-only. Build one with :meth:`unbounded` and :meth:`replace`.
    """

    lower: np.ndarray
    upper: np.ndarray
    velocity: np.ndarray
    effort: np.ndarray

    def __post_init__(self):
        arrays = {}
        for name in _FIELDS:
            value = np.array(getattr(self, name), dtype=float)
            if value.ndim != 1:
                raise ModelError(f"limits.{name} must be one value per joint, got shape {value.shape}")
            if np.isnan(value).any():
                raise ModelError(f"limits.{name} must not be NaN, got {value.tolist()}")
            value.flags.writeable = False
            arrays[name] = value
            object.__setattr__(self, name, value)
        n = len(arrays["lower"])
        if any(len(v) != n for v in arrays.values()):
            raise ModelError("limits: lower, upper, velocity and effort need one value per joint each")
        if np.any(arrays["lower"] >= arrays["upper"]):
            bad = int(np.argmax(arrays["lower"] >= arrays["upper"]))
            raise ModelError(f"limits of joint {bad}: lower {arrays['lower'][bad]} must be below upper {arrays['upper'][bad]}")
        for name in ("velocity", "effort"):
            if np.any(arrays[name] <= 0.0):
                bad = int(np.argmax(arrays[name] <= 0.0))
                raise ModelError(f"limits.{name} of joint {bad} must be positive, got {arrays[name][bad]}")

    @classmethod
    def unbounded(cls, n: int) -> JointLimits:
        """Limits that never bind, for ``n`` joints."""
        return cls(np.full(n, -math.inf), np.full(n, math.inf), np.full(n, math.inf), np.full(n, math.inf))

    def replace(self, joints, overrides) -> JointLimits:
        """A copy with ``overrides = {joint: {"lower": .., "upper": .., "velocity": .., "effort": ..}}`` applied.

        Parameters
        ----------
        joints : sequence of str
            The joint names, in the order of the arrays.
        overrides : dict of str to dict of str to float
            Per joint, any of the four fields.

        Raises
        ------
        ModelError
            An unknown joint or field, a value that is not a number.
        """
        arrays = {name: getattr(self, name).copy() for name in _FIELDS}
        joints = list(joints)
        for joint, fields in dict(overrides or {}).items():
            if joint not in joints:
                raise ModelError(f"limits: unknown joint {joint!r}; the arm's joints are {joints}")
            if not isinstance(fields, dict):
                raise ModelError(f"limits[{joint!r}] must be a dict of {list(_FIELDS)}, got {fields!r}")
            for field, value in fields.items():
                if field not in _FIELDS:
                    raise ModelError(f"limits[{joint!r}]: unknown field {field!r}; valid fields are {list(_FIELDS)}")
                try:
                    arrays[field][joints.index(joint)] = float(value)
                except (TypeError, ValueError):
                    raise ModelError(f"limits[{joint!r}][{field!r}] must be a number, got {value!r}") from None
        return JointLimits(**arrays)

    def home(self) -> np.ndarray:
        """A default start posture [rad or m], shape (n,): zero where the limits allow it, else the
        middle of the joint's range (a Panda's joint 4 lives in [-3.07, -0.07] rad)."""
        bounded = np.isfinite(self.lower) & np.isfinite(self.upper)
        middle = np.where(bounded, 0.5 * (np.where(bounded, self.lower, 0.0) + np.where(bounded, self.upper, 0.0)), 0.0)
        inside = (self.lower <= 0.0) & (0.0 <= self.upper)
        one_sided = np.where(np.isfinite(self.lower), self.lower, self.upper)  # a half-bounded joint: at its bound
        return np.where(inside, 0.0, np.where(bounded, middle, one_sided))

    def outside(self, q, *, tol=0.0):
        """Index of the first joint of ``q`` outside ``[lower - tol, upper + tol]``, or None
        (``tol``: one value or one per joint)."""
        q = np.asarray(q, dtype=float)
        bad = np.flatnonzero((q < self.lower - tol) | (q > self.upper + tol))
        return int(bad[0]) if bad.size else None
