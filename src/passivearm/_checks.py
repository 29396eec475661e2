"""Small input checks shared by the library's boundaries."""

from __future__ import annotations

import math

import numpy as np

from .errors import ConfigurationError

#: NumPy kinds of real numbers: float, signed and unsigned integer (not bool, complex, text, time).
REAL_KINDS = "fiu"
#: The scalar types of real numbers: Python's int and float and NumPy's float and integer types
#: (not bool, complex, text, time).
REAL_SCALARS = frozenset({float, int} | {np.dtype(code).type for code in np.typecodes["AllFloat"] + np.typecodes["AllInteger"]
                                          if np.dtype(code).kind in REAL_KINDS})


def is_real(value) -> bool:
    """Whether ``value`` is one real number (a Python or NumPy int or float, or a 0-d real array)."""
    if type(value) in REAL_SCALARS:
        return True
    return isinstance(value, np.ndarray) and value.ndim == 0 and value.dtype.kind in REAL_KINDS


def vector(value, length: int, name: str) -> np.ndarray:
    """Return ``value`` as a finite float vector of ``length`` entries or raise ConfigurationError
    (complex, boolean, text, date and object values are refused, not converted)."""
    try:
        raw = np.asarray(value)
        if raw.dtype.kind not in REAL_KINDS:
            raise TypeError
        array = raw.astype(float)
    except (TypeError, ValueError):
        raise ConfigurationError(f"{name} must be a sequence of {length} real numbers, got {value!r}") from None
    if array.shape != (length,):
        raise ConfigurationError(f"{name} must have shape ({length},), got shape {array.shape}")
    if not np.isfinite(array).all():
        raise ConfigurationError(f"{name} must be finite, got {array.tolist()}")
    return array


def start(arm, q0, name: str = "q0") -> np.ndarray:
    """``q0`` as the arm's start posture: a finite vector of its joints inside their position
    limits, or ConfigurationError naming the joint (planners and the simulated arm alike)."""
    q0 = vector(q0, arm.n, name)
    limits = arm.limits
    outside = limits.outside(q0)
    if outside is not None:
        raise ConfigurationError(f"{name}: joint {arm.joints[outside]} starts at {q0[outside]:.6g}, outside its "
                                 f"position limits [{limits.lower[outside]:.6g}, {limits.upper[outside]:.6g}]")
    return q0


def flag(value, name: str) -> bool:
    """``value`` as a bool: True or False (NumPy's too), nothing else (a text "no" is truthy)."""
    if not isinstance(value, (bool, np.bool_)):
        raise ConfigurationError(f"{name} must be True or False, got {value!r}")
    return bool(value)


def finite_scalar(value, name: str, *, positive: bool = False, nonnegative: bool = False, infinite: bool = False) -> float:
    """Return ``value`` as a float, checking that it is a real number (not text, bool, complex or
    a date), finite (``infinite=True`` lets +inf through: "unlimited") and of the sign asked."""
    if not is_real(value):
        raise ConfigurationError(f"{name} must be a real number, got {value!r}")
    number = float(value)
    if not (math.isfinite(number) or (infinite and number == math.inf)):
        raise ConfigurationError(f"{name} must be finite, got {number}")
    if positive and number <= 0.0:
        raise ConfigurationError(f"{name} must be positive, got {number}")
    if nonnegative and number < 0.0:
        raise ConfigurationError(f"{name} must be non-negative, got {number}")
    return number


#: The sample periods a controller may run at [s].
PERIODS = (1e-6, 1.0)


def period(value, name: str = "dt") -> float:
    """A sample period: a real number from 1 us to 1 s, or ConfigurationError."""
    dt = finite_scalar(value, name, positive=True)
    if not PERIODS[0] <= dt <= PERIODS[1]:
        raise ConfigurationError(f"{name} must be a sample period from {PERIODS[0]:g} s to {PERIODS[1]:g} s, got {dt}")
    return dt


def optional_scalar(value, name: str, **kwargs) -> float | None:
    """``None``, or :func:`finite_scalar` of ``value``."""
    return None if value is None else finite_scalar(value, name, **kwargs)


def integer(value, name: str, *, low: int | None = None) -> int:
    """Return ``value`` as an int: an integral real number (3 or 3.0, not 3.5, True or "3"), at least ``low``."""
    if not is_real(value) or not math.isfinite(float(value)) or float(value) != int(value):
        raise ConfigurationError(f"{name} must be a whole number, got {value!r}")
    number = int(value)
    if low is not None and number < low:
        raise ConfigurationError(f"{name} must be at least {low}, got {number}")
    return number


def arm(value, name: str = "arm"):
    """``value`` if it is a :class:`passivearm.Arm`, else TypeError naming it (by its class's
    ancestry: this bottom module imports no model)."""
    if not any(kind.__name__ == "Arm" and kind.__module__ == "passivearm.models.base" for kind in type(value).__mro__):
        raise TypeError(f"{name} must be a passivearm Arm (TwoLinkArm, load_urdf(...)), got {type(value).__name__}")
    return value


def instance(value, kind, name: str):
    """``value`` if it is a ``kind``, else TypeError naming it and what it must be."""
    if not isinstance(value, kind):
        raise TypeError(f"{name} must be a {kind.__name__}, got {type(value).__name__}")
    return value


def real_array(value, name: str, *, ndim: int | None = None) -> np.ndarray:
    """``value`` as a finite float array (of ``ndim`` dimensions if given), or ConfigurationError."""
    try:
        raw = np.asarray(value)
    except (TypeError, ValueError):
        raise ConfigurationError(f"{name} must be an array of real numbers, got {value!r}") from None
    if raw.dtype.kind not in REAL_KINDS or (ndim is not None and raw.ndim != ndim):
        raise ConfigurationError(f"{name} must be a {ndim or ''}{'-d ' if ndim else ''}array of real numbers, got "
                                 f"{raw.dtype} values of shape {raw.shape}")
    array = raw.astype(float)
    if not np.isfinite(array).all():
        raise ConfigurationError(f"{name} must be finite")
    return array


def fast_types(q, qd, acc, n: int, r: int) -> bool:
    """Whether (q, qd, acc) are float64 arrays of shapes (n,), (n,), (r,) (finiteness not checked)."""
    return (type(q) is np.ndarray and type(qd) is np.ndarray and type(acc) is np.ndarray
            and q.dtype == np.float64 and qd.dtype == np.float64 and acc.dtype == np.float64
            and q.shape == (n,) and qd.shape == (n,) and acc.shape == (r,))


def _floats(value) -> np.ndarray:
    if type(value) is np.ndarray and value.dtype == np.float64:
        return value
    raw = np.asarray(value)
    if raw.dtype.kind not in REAL_KINDS:
        raise TypeError(f"not real numbers: {raw.dtype}")
    return raw.astype(float)


def fast_state(q, qd, acc, n: int, r: int):
    """(q, qd, acc) as float64 arrays (lists converted), checked with one finiteness test; falls
    back to :func:`vector` for the message."""
    try:
        q_, qd_, acc_ = _floats(q), _floats(qd), _floats(acc)
    except (TypeError, ValueError):
        return vector(q, n, "q"), vector(qd, n, "qd"), vector(acc, r, "acc")
    if (q_.shape == (n,) and qd_.shape == (n,) and acc_.shape == (r,)
            and math.isfinite(sum(q_.tolist()) + sum(qd_.tolist()) + sum(acc_.tolist()))):
        return q_, qd_, acc_
    return vector(q, n, "q"), vector(qd, n, "qd"), vector(acc, r, "acc")


_FLOAT = np.dtype(np.float64)  # NumPy's builtin dtypes are singletons: the identity test is the cheap one


def shaped(value, length: int, name: str) -> np.ndarray:
    """``value`` as a float vector of ``length`` entries (finiteness not checked), or
    ConfigurationError naming it: what a compiled kernel may be given (it reads past a short array)."""
    if type(value) is np.ndarray and value.dtype is _FLOAT and value.shape == (length,):
        return value
    try:
        array = np.asarray(value)
    except (TypeError, ValueError):
        raise ConfigurationError(f"{name} must be a sequence of {length} numbers, got {value!r}") from None
    if array.dtype.kind not in REAL_KINDS:
        raise ConfigurationError(f"{name} must hold real numbers, got {array.dtype} values")
    if array.shape != (length,):
        raise ConfigurationError(f"{name} must have shape ({length},), got shape {array.shape}")
    return array.astype(float)


def finite_shaped(value, length: int, name: str) -> np.ndarray:
    """``value`` as a finite float vector of ``length`` entries, or ConfigurationError naming it:
    what the arm's own methods take (NaN or inf in gives no silent NaN out)."""
    array = shaped(value, length, name)
    total = sum(array.tolist())  # one float sum: NaN or inf anywhere makes it non-finite
    if total - total != 0.0 and not np.isfinite(array).all():
        raise ConfigurationError(f"{name} must be finite, got {array.tolist()}")
    return array


def conforms(value, protocol) -> bool:
    """``isinstance(value, protocol)`` for a runtime-checkable Protocol, at once for a class that
    names the protocol among its bases (the check of every member takes tens of microseconds,
    paid at every run a sweep makes).

    Parameters
    ----------
    value : object
    protocol : type
        A ``typing.runtime_checkable`` Protocol.

    Returns
    -------
    bool
    """
    return protocol in type(value).__mro__ or isinstance(value, protocol)
