"""PID gains for the error dynamics of eq. (16): e''' + Kv e'' + Kp e' + Ki e = 0 (per coordinate)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from ..errors import ConfigurationError


@dataclasses.dataclass(frozen=True)
class Gains:
    """Diagonal PID gains of eq. (15), the same for every controlled coordinate.

    Attributes
    ----------
    Kv : float
        Velocity gain [1/s].
    Kp : float
        Position gain [1/s^2].
    Ki : float
        Integral gain [1/s^3].
    """

    Kv: float
    Kp: float
    Ki: float

    def __post_init__(self):
        for name in ("Kv", "Kp", "Ki"):
            value = float(getattr(self, name))
            if not math.isfinite(value) or value < 0.0:
                raise ConfigurationError(f"gain {name} must be finite and non-negative, got {value}")
            object.__setattr__(self, name, value)

    @property
    def poles(self) -> np.ndarray:
        """Roots of s^3 + Kv s^2 + Kp s + Ki, the closed-loop poles of eq. (16) [1/s]."""
        return np.roots([1.0, self.Kv, self.Kp, self.Ki])


def triple_pole_gains(lam: float) -> Gains:
    """The seed's choice (section 5.2): a triple pole at s = -lam, Kv = 3 lam, Kp = 3 lam^2, Ki = lam^3.

    Parameters
    ----------
    lam : float
        Pole magnitude [1/s], positive.

    Returns
    -------
    Gains
    """
    lam = float(lam)
    if not math.isfinite(lam) or lam <= 0.0:
        raise ConfigurationError(f"the pole magnitude lam must be positive and finite [1/s], got {lam}")
    if lam * lam * lam == 0.0:  # Ki underflows: an integral gain of zero is not the seed's triple pole
        raise ConfigurationError(f"the pole magnitude lam = {lam:g} 1/s is too small: lam^3 underflows double precision")
    return Gains(3.0 * lam, 3.0 * lam * lam, lam * lam * lam)  # a product overflows to inf, which Gains refuses


def pole_placement_gains(poles) -> Gains:
    """Gains that place the three poles of eq. (16) at ``poles`` (a real or conjugate set).

    Parameters
    ----------
    poles : sequence of 3 complex
        Closed-loop poles [1/s].

    Returns
    -------
    Gains

    Raises
    ------
    ConfigurationError
        If not three poles, a pole is not in the open left half-plane, or complex poles do not
        come in conjugate pairs.
    """
    poles = np.asarray(poles, dtype=complex)
    if poles.shape != (3,):
        raise ConfigurationError(f"eq. (16) has three poles per coordinate, got {poles.shape[0] if poles.ndim else 1}")
    if not np.all(np.isfinite(poles)) or np.any(poles.real >= 0.0):
        raise ConfigurationError(f"all poles must lie in the open left half-plane, got {poles.tolist()}")
    coefficients = np.poly(poles)
    if np.max(np.abs(coefficients.imag)) > 1e-9 * np.max(np.abs(coefficients)):
        raise ConfigurationError(f"complex poles must come in conjugate pairs, got {poles.tolist()}")
    _, Kv, Kp, Ki = coefficients.real
    return Gains(Kv, Kp, Ki)
