"""References for the controlled coordinates: ``at(t) -> (positions, velocities, accelerations)``.

Each returns three lists of floats with one entry per coordinate [m, m/s, m/s^2 or rad ...].
"""

from __future__ import annotations

import dataclasses

import numpy as np

from .. import _checks
from ..errors import ConfigurationError


def _values(value) -> tuple:
    array = np.atleast_1d(np.asarray(value, dtype=float))
    if array.ndim != 1 or not np.all(np.isfinite(array)):
        raise ConfigurationError(f"reference values must be finite numbers, got {value!r}")
    return tuple(array.tolist())


@dataclasses.dataclass(frozen=True)
class Step:
    """A constant set-point from t = 0 on (the seed's Fig. 5): zero desired velocity and acceleration."""

    target: tuple

    def __post_init__(self):
        object.__setattr__(self, "target", _values(self.target))

    def at(self, t: float):
        zero = [0.0] * len(self.target)
        return list(self.target), zero, list(zero)


@dataclasses.dataclass(frozen=True)
class Triangle:
    """Constant velocity ``speed`` from ``start`` for ``rise`` seconds, then back at ``-speed`` (Fig. 6).

    Starts at ``t0``, holds ``start`` before and after. The velocity jumps at the corners, as in
    the seed ("abrupt change in velocity ... at the beginning and at the moment the direction
    changes"); the desired acceleration is zero except at those instants.
    """

    start: tuple
    speed: tuple
    rise: float
    t0: float = 0.0

    def __post_init__(self):
        object.__setattr__(self, "start", _values(self.start))
        object.__setattr__(self, "speed", _values(self.speed))
        if len(self.speed) != len(self.start):
            raise ConfigurationError("Triangle: start and speed must have the same length")
        object.__setattr__(self, "rise", _checks.finite_scalar(self.rise, "rise", positive=True))
        object.__setattr__(self, "t0", _checks.finite_scalar(self.t0, "t0"))

    def at(self, t: float):
        s = t - self.t0
        if s <= 0.0 or s >= 2.0 * self.rise:
            return list(self.start), [0.0] * len(self.start), [0.0] * len(self.start)
        if s < self.rise:
            return [a + v * s for a, v in zip(self.start, self.speed)], list(self.speed), [0.0] * len(self.start)
        back = 2.0 * self.rise - s
        return [a + v * back for a, v in zip(self.start, self.speed)], [-v for v in self.speed], [0.0] * len(self.start)


@dataclasses.dataclass(frozen=True)
class Ramp:
    """Constant velocity ``speed`` from ``start`` beginning at ``t0`` and going on (the seed's Fig. 7)."""

    start: tuple
    speed: tuple
    t0: float = 0.0

    def __post_init__(self):
        object.__setattr__(self, "start", _values(self.start))
        object.__setattr__(self, "speed", _values(self.speed))
        object.__setattr__(self, "t0", _checks.finite_scalar(self.t0, "t0"))

    def at(self, t: float):
        s = max(0.0, t - self.t0)
        speed = list(self.speed) if t > self.t0 else [0.0] * len(self.speed)
        return [a + v * s for a, v in zip(self.start, self.speed)], speed, [0.0] * len(self.start)


@dataclasses.dataclass(frozen=True)
class Quintic:
    """Rest-to-rest quintic from ``start`` to ``goal`` over ``duration`` beginning at ``t0``.

    Zero velocity and acceleration at both ends: s(u) = 10u^3 - 15u^4 + 6u^5, u = (t - t0)/T.
    """

    start: tuple
    goal: tuple
    duration: float
    t0: float = 0.0

    def __post_init__(self):
        object.__setattr__(self, "start", _values(self.start))
        object.__setattr__(self, "goal", _values(self.goal))
        if len(self.goal) != len(self.start):
            raise ConfigurationError("Quintic: start and goal must have the same length")
        object.__setattr__(self, "duration", _checks.finite_scalar(self.duration, "duration", positive=True))
        object.__setattr__(self, "t0", _checks.finite_scalar(self.t0, "t0"))

    def at(self, t: float):
        T = self.duration
        u = min(1.0, max(0.0, (t - self.t0) / T))
        s = u * u * u * (10.0 + u * (-15.0 + 6.0 * u))
        ds = 30.0 * u * u * (1.0 - u) ** 2 / T
        dds = 60.0 * u * (1.0 - u) * (1.0 - 2.0 * u) / (T * T)
        delta = [g - a for a, g in zip(self.start, self.goal)]
        return [a + d * s for a, d in zip(self.start, delta)], [d * ds for d in delta], [d * dds for d in delta]

    def peak_acceleration(self) -> float:
        """Largest |desired acceleration| over the move [units/s^2]: 10 / sqrt(3) |delta| / T^2."""
        delta = max(abs(g - a) for a, g in zip(self.start, self.goal))
        return 10.0 / np.sqrt(3.0) * delta / self.duration**2
