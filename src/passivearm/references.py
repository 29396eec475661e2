"""References for the controlled coordinates: ``at(t) -> (positions, velocities, accelerations)``.

Each returns three lists of floats with one entry per coordinate [m, m/s, m/s^2 or rad ...].
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from . import _checks
from ._forms import ReferenceForm, ReferenceKind
from .coordinates import ROTATION_NAMES
from .errors import ConfigurationError
from .models.rotations import exp3, log3, rotation_matrix


def _values(value, name: str = "reference values") -> tuple:
    """A non-empty tuple of finite real numbers (one number is one coordinate), or ConfigurationError."""
    try:
        raw = np.atleast_1d(np.asarray(value))
    except (TypeError, ValueError):
        raw = np.array([object()])
    if raw.dtype.kind not in _checks.REAL_KINDS or raw.ndim != 1 or raw.size == 0:
        raise ConfigurationError(f"{name} must be one or more real numbers, got {value!r}")
    array = raw.astype(float)
    if not np.all(np.isfinite(array)):
        raise ConfigurationError(f"{name} must be finite numbers, got {value!r}")
    return tuple(array.tolist())


def _single(forms: tuple):
    """The one coordinate's compiled form (the seed's kernel), or None for several."""
    return forms[0] if len(forms) == 1 else None


def _same_length(kind: str, first: str, second: str, a: tuple, b: tuple) -> None:
    if len(a) != len(b):
        raise ConfigurationError(f"{kind}: {first} and {second} must have the same length, got {len(a)} and {len(b)}")


#: The references' time laws on floats, one coordinate at a time: the classes below call them, and
#: the compiled engine (:mod:`passivearm.sim.compiled`) compiles the same functions into its kernel.
FLOAT_REFERENCES = ("triangle_of", "velocity_ramp_of", "quintic_coefficients", "quintic_of")


def triangle_of(start, speed, rise, t0, t):
    """Value, velocity and acceleration of a triangle (see :class:`Triangle`) for one coordinate.

    Parameters
    ----------
    start, speed, rise, t0 : float
        As :class:`Triangle` [m or rad, per s, s, s].
    t : float
        Time [s].

    Returns
    -------
    value, velocity, acceleration : float
    """
    s = t - t0
    if s <= 0.0 or s >= 2.0 * rise:
        return start, 0.0, 0.0
    if s < rise:
        return start + speed * s, speed, 0.0
    return start + speed * (2.0 * rise - s), -speed, 0.0


def velocity_ramp_of(start, velocity, T, t0, t):
    """Value, velocity and acceleration of a velocity ramp (see :class:`VelocityRamp`) for one coordinate.

    Parameters
    ----------
    start, velocity, T, t0 : float
        As :class:`VelocityRamp` (``T`` its duration) [m or rad, per s, s, s].
    t : float
        Time [s].

    Returns
    -------
    value, velocity, acceleration : float
    """
    s = t - t0
    u = min(1.0, max(0.0, s / T))
    blend = u * u * u * (10.0 + u * (-15.0 + 6.0 * u))
    integral = T * math.pow(u, 4.0) * (2.5 + u * (-3.0 + u))  # of the blend over [t0, t0 + u T]
    extra = max(0.0, s - T)
    slope = 30.0 * u * u * math.pow(1.0 - u, 2.0) / T
    return start + velocity * (integral + extra), velocity * blend, velocity * slope


def quintic_coefficients(start, goal, v0, T):
    """Coefficients ``(a0, a1, a3, a4, a5)`` of ``p(u) = a0 + a1 u + a3 u^3 + a4 u^4 + a5 u^5``
    with ``p(0) = start``, ``p'(0) = v0 T``, ``p''(0) = 0``, ``p(1) = goal``, ``p'(1) = p''(1) = 0``.

    Parameters
    ----------
    start, goal : float
        End values.
    v0 : float
        Start velocity [per s].
    T : float
        Duration [s].

    Returns
    -------
    tuple of 5 float
    """
    d, w = goal - start, v0 * T
    return start, w, 10 * d - 6 * w, -15 * d + 8 * w, 6 * d - 3 * w


def quintic_of(a0, a1, a3, a4, a5, T, t0, goal, start, v0, t):
    """Value, velocity and acceleration of a quintic (see :class:`Quintic`) for one coordinate.

    Parameters
    ----------
    a0, a1, a3, a4, a5 : float
        Its coefficients in ``u = (t - t0) / T``.
    T, t0 : float
        Duration and start [s].
    goal, start, v0 : float
        End values and start velocity.
    t : float
        Time [s].

    Returns
    -------
    value, velocity, acceleration : float
    """
    u = (t - t0) / T
    if u >= 1.0:
        return goal, 0.0, 0.0
    if u <= 0.0:
        return start, v0, 0.0
    return (a0 + u * (a1 + u * u * (a3 + u * (a4 + u * a5))),
            (a1 + u * u * (3 * a3 + u * (4 * a4 + 5 * u * a5))) / T,
            u * (6 * a3 + u * (12 * a4 + 20 * u * a5)) / (T * T))


def _columns(rows):
    """Per-coordinate ``(value, velocity, acceleration)`` triples as three lists."""
    columns = tuple(zip(*rows))
    return (list(columns[0]), list(columns[1]), list(columns[2])) if columns else ([], [], [])


@dataclasses.dataclass(frozen=True)
class Step:
    """A constant set-point from t = 0 on (the seed's Fig. 5): zero desired velocity and acceleration.

    Parameters
    ----------
    target : sequence of float
        The set-point [m or rad].
    """

    target: tuple

    def __post_init__(self):
        object.__setattr__(self, "target", _values(self.target, "target"))

    def compiled_form(self):
        """The compiled engine's form (one coordinate), else None.

        Returns
        -------
        ReferenceForm or None
        """
        return _single(self.compiled_forms())

    def compiled_forms(self):
        """The compiled engine's form of each coordinate (the tree kernel's).

        Returns
        -------
        tuple of ReferenceForm
        """
        return tuple(ReferenceForm(ReferenceKind.STEP, (float(v),)) for v in self.target)

    def at(self, t: float):
        """The reference at time ``t``.

        Parameters
        ----------
        t : float
            Time [s].

        Returns
        -------
        values, velocities, accelerations : list of float
            Desired coordinates [m or rad] and their first and second derivatives, one entry per
            coordinate.
        """
        zero = [0.0] * len(self.target)
        return list(self.target), zero, list(zero)


@dataclasses.dataclass(frozen=True)
class Triangle:
    """Constant velocity ``speed`` from ``start`` for ``rise`` seconds, then back at ``-speed`` (Fig. 6).

    Starts at ``t0``, holds ``start`` before and after. The velocity jumps at the corners, as in
    the seed ("abrupt change in velocity ... at the beginning and at the moment the direction
    changes"); the desired acceleration is zero except at those instants.

    Parameters
    ----------
    start : sequence of float
        Values held before and after [m or rad].
    speed : sequence of float
        Velocity of the way out [m/s or rad/s].
    rise : float
        Length of the way out [s].
    t0 : float
        Start time [s].
    """

    start: tuple
    speed: tuple
    rise: float
    t0: float = 0.0

    def __post_init__(self):
        object.__setattr__(self, "start", _values(self.start, "start"))
        object.__setattr__(self, "speed", _values(self.speed, "speed"))
        _same_length("Triangle", "start", "speed", self.start, self.speed)
        object.__setattr__(self, "rise", _checks.finite_scalar(self.rise, "rise", positive=True))
        object.__setattr__(self, "t0", _checks.finite_scalar(self.t0, "t0"))

    def compiled_form(self):
        """The compiled engine's form, ``(start, speed, rise, t0)`` (one coordinate), else None.

        Returns
        -------
        ReferenceForm or None
        """
        return _single(self.compiled_forms())

    def compiled_forms(self):
        """The compiled engine's form of each coordinate (the tree kernel's).

        Returns
        -------
        tuple of ReferenceForm
        """
        return tuple(ReferenceForm(ReferenceKind.TRIANGLE, (float(a), float(v), float(self.rise), float(self.t0)))
                     for a, v in zip(self.start, self.speed))

    def at(self, t: float):
        """The reference at time ``t``.

        Parameters
        ----------
        t : float
            Time [s].

        Returns
        -------
        values, velocities, accelerations : list of float
            Desired coordinates [m or rad] and their first and second derivatives, one entry per
            coordinate.
        """
        return _columns(triangle_of(a, v, self.rise, self.t0, t) for a, v in zip(self.start, self.speed))


@dataclasses.dataclass(frozen=True)
class Ramp:
    """Constant velocity ``speed`` from ``start`` beginning at ``t0`` and going on (the seed's Fig. 7).

    Parameters
    ----------
    start : sequence of float
        Values at ``t0`` [m or rad].
    speed : sequence of float
        Velocity [m/s or rad/s].
    t0 : float
        Start time [s].
    """

    start: tuple
    speed: tuple
    t0: float = 0.0

    def __post_init__(self):
        object.__setattr__(self, "start", _values(self.start, "start"))
        object.__setattr__(self, "speed", _values(self.speed, "speed"))
        _same_length("Ramp", "start", "speed", self.start, self.speed)
        object.__setattr__(self, "t0", _checks.finite_scalar(self.t0, "t0"))

    def at(self, t: float):
        """The reference at time ``t``.

        Parameters
        ----------
        t : float
            Time [s].

        Returns
        -------
        values, velocities, accelerations : list of float
            Desired coordinates [m or rad] and their first and second derivatives, one entry per
            coordinate.
        """
        s = max(0.0, t - self.t0)
        speed = list(self.speed) if t > self.t0 else [0.0] * len(self.speed)
        return [a + v * s for a, v in zip(self.start, self.speed)], speed, [0.0] * len(self.start)


@dataclasses.dataclass(frozen=True)
class Quintic:
    """Quintic from ``start`` to ``goal`` over ``duration`` beginning at ``t0``, holding after.

    Zero acceleration at both ends, zero velocity at the goal and ``start_velocity`` at the
    start (default rest to rest: s(u) = 10u^3 - 15u^4 + 6u^5, u = (t - t0)/T).

    Parameters
    ----------
    start, goal : sequence of float
        End values [m or rad].
    duration : float
        Length of the move [s].
    t0 : float
        Start time [s].
    start_velocity : sequence of float, optional
        Velocity at the start [m/s or rad/s] (default rest).
    """

    start: tuple
    goal: tuple
    duration: float
    t0: float = 0.0
    start_velocity: tuple | None = None

    def __post_init__(self):
        object.__setattr__(self, "start", _values(self.start, "start"))
        object.__setattr__(self, "goal", _values(self.goal, "goal"))
        _same_length("Quintic", "start", "goal", self.start, self.goal)
        object.__setattr__(self, "duration", _checks.finite_scalar(self.duration, "duration", positive=True))
        object.__setattr__(self, "t0", _checks.finite_scalar(self.t0, "t0"))
        v0 = (0.0,) * len(self.start) if self.start_velocity is None else _values(self.start_velocity)
        if len(v0) != len(self.start):
            raise ConfigurationError("Quintic: start_velocity must have one entry per coordinate")
        object.__setattr__(self, "start_velocity", v0)
        T = self.duration
        # p(u) = a0 + a1 u + a3 u^3 + a4 u^4 + a5 u^5 with p(0) = start, p'(0) = v0 T, p''(0) = 0,
        # p(1) = goal, p'(1) = p''(1) = 0.
        object.__setattr__(self, "_coefficients",
                           tuple(quintic_coefficients(a0, g, v, T) for a0, g, v in zip(self.start, self.goal, v0)))
        object.__setattr__(self, "_last", None)  # (t, reference at t): a loop asks twice a sample

    def compiled_form(self):
        """The compiled engine's form, ``(a0, a1, a3, a4, a5, T, t0, goal, start, v0)`` (one
        coordinate), else None.

        Returns
        -------
        ReferenceForm or None
        """
        return _single(self.compiled_forms())

    def compiled_forms(self):
        """The compiled engine's form of each coordinate (the tree kernel's).

        Returns
        -------
        tuple of ReferenceForm
        """
        return tuple(ReferenceForm(ReferenceKind.QUINTIC, tuple(float(v) for v in c) + (
            float(self.duration), float(self.t0), float(g), float(a), float(v0)))
            for c, g, a, v0 in zip(self._coefficients, self.goal, self.start, self.start_velocity))

    def at(self, t: float):
        """The reference at time ``t``.

        Parameters
        ----------
        t : float
            Time [s].

        Returns
        -------
        values, velocities, accelerations : list of float
            Desired coordinates [m or rad] and their first and second derivatives, one entry per
            coordinate.
        """
        last = self._last
        if last is not None and last[0] == t:
            return last[1]
        columns = _columns(quintic_of(*c, self.duration, self.t0, g, a, v, t)
                           for c, g, a, v in zip(self._coefficients, self.goal, self.start, self.start_velocity))
        object.__setattr__(self, "_last", (t, columns))  # one tuple: a reader on another thread sees all or none
        return columns


@dataclasses.dataclass(frozen=True)
class VelocityRamp:
    """From rest at ``start``, reach ``velocity`` smoothly over ``duration`` (then cruise).

    v(t) = velocity * s(u), s the quintic smoothstep; used for the seed's "initial acceleration
    with the passive joints braked" (period (i) of section 2.2, Fig. 7).

    Parameters
    ----------
    start : sequence of float
        Values at ``t0`` [m or rad].
    velocity : sequence of float
        Cruise velocity [m/s or rad/s].
    duration : float
        Length of the smooth rise to it [s].
    t0 : float
        Start time [s].
    """

    start: tuple
    velocity: tuple
    duration: float
    t0: float = 0.0

    def __post_init__(self):
        object.__setattr__(self, "start", _values(self.start, "start"))
        object.__setattr__(self, "velocity", _values(self.velocity, "velocity"))
        _same_length("VelocityRamp", "start", "velocity", self.start, self.velocity)
        object.__setattr__(self, "duration", _checks.finite_scalar(self.duration, "duration", positive=True))
        object.__setattr__(self, "t0", _checks.finite_scalar(self.t0, "t0"))

    def compiled_form(self):
        """The compiled engine's form, ``(start, velocity, T, t0)`` (one coordinate), else None.

        Returns
        -------
        ReferenceForm or None
        """
        return _single(self.compiled_forms())

    def compiled_forms(self):
        """The compiled engine's form of each coordinate (the tree kernel's).

        Returns
        -------
        tuple of ReferenceForm
        """
        return tuple(ReferenceForm(ReferenceKind.VELOCITY_RAMP, (float(a), float(v), float(self.duration),
                                                                 float(self.t0)))
                     for a, v in zip(self.start, self.velocity))

    def at(self, t: float):
        """The reference at time ``t``.

        Parameters
        ----------
        t : float
            Time [s].

        Returns
        -------
        values, velocities, accelerations : list of float
            Desired coordinates [m or rad] and their first and second derivatives, one entry per
            coordinate.
        """
        return _columns(velocity_ramp_of(a, v, self.duration, self.t0, t) for a, v in zip(self.start, self.velocity))


def _smoothstep(u: float) -> tuple[float, float, float]:
    """s(u) = 10u^3 - 15u^4 + 6u^5 and its first two derivatives in u, with u clipped to [0, 1]."""
    if u <= 0.0:
        return 0.0, 0.0, 0.0
    if u >= 1.0:
        return 1.0, 0.0, 0.0
    return (u * u * u * (10.0 + u * (-15.0 + 6.0 * u)), 30.0 * u * u * (1.0 - u) ** 2,
            60.0 * u * (1.0 - u) * (1.0 - 2.0 * u))


@dataclasses.dataclass(frozen=True, eq=False)
class RotationQuintic:
    """An orientation from ``start`` to ``goal``: SLERP with the quintic's smooth timing.

    ``R(t) = exp3(s(u) w) R0`` with ``w = log3(R1 R0^T)`` (the relative rotation, base frame),
    ``s(u) = 10u^3 - 15u^4 + 6u^5``, ``u = (t - t0) / duration``: a rotation about one fixed base
    axis by the shorter way (at most pi), at rest at both ends. Its angular velocity and
    acceleration are ``s' w / T`` and ``s'' w / T^2`` in the base frame.

    Parameters
    ----------
    start, goal : (3, 3) array_like
        Rotation matrices (checked: orthonormal, determinant +1).
    duration : float
        [s].
    t0 : float
        Start time [s].
    """

    start: np.ndarray
    goal: np.ndarray
    duration: float
    t0: float = 0.0

    def __post_init__(self):
        object.__setattr__(self, "start", rotation_matrix(self.start, "start orientation"))
        object.__setattr__(self, "goal", rotation_matrix(self.goal, "goal orientation"))
        object.__setattr__(self, "duration", _checks.finite_scalar(self.duration, "duration", positive=True))
        object.__setattr__(self, "t0", _checks.finite_scalar(self.t0, "t0"))
        object.__setattr__(self, "_w", log3(self.goal @ self.start.T))
        object.__setattr__(self, "_last", None)  # (t, reference at t): a loop asks three times a sample

    def compiled_forms(self, axes) -> tuple:
        """The compiled engine's form of the rotation rows about ``axes`` (0, 1, 2 for rx, ry, rz).

        Parameters
        ----------
        axes : sequence of int

        Returns
        -------
        tuple of ReferenceForm
        """
        return _rotation_forms(axes, self._w, self.duration, self.t0, self.start)

    def rotation_at(self, t: float):
        """The orientation reference at time ``t``, in the base frame.

        Parameters
        ----------
        t : float
            Time [s].

        Returns
        -------
        R_ref : (3, 3) ndarray
            Rotation matrix.
        omega_ref : (3,) ndarray
            Angular velocity [rad/s].
        omegadot_ref : (3,) ndarray
            Angular acceleration [rad/s^2].
        """

        last = self._last
        if last is not None and last[0] == t:
            return last[1]
        T = self.duration
        s, ds, dds = _smoothstep((t - self.t0) / T)
        result = (exp3(s * self._w) @ self.start, self._w * (ds / T), self._w * (dds / (T * T)))
        for array in result:  # shared by the callers of this instant: read-only
            array.flags.writeable = False
        object.__setattr__(self, "_last", (t, result))  # one tuple: a reader on another thread sees all or none
        return result


class TaskReference:
    """The reference of a mixed controlled set: tip position or joint rows and rotation rows.

    Rows named ``"rx"``, ``"ry"``, ``"rz"`` follow ``rotation`` (an orientation reference with
    ``rotation_at(t) -> (R, omega, omegadot)``, e.g. :class:`RotationQuintic`, or a fixed
    rotation matrix); the other rows follow ``scalar`` (any reference over them, in their order).
    ``at(t)`` gives every row in the order of ``names``: for a rotation row its value is the
    component of ``log3(R_ref)`` (for logging), its rate and acceleration those of omega. The
    controllers act on ``log3(R_ref R^T)`` for the rotation rows (:meth:`rotation_at`).

    Parameters
    ----------
    names : sequence of str
        The controlled coordinates.
    scalar : object with ``at(t)``, optional
        Reference of the non-rotation rows (required when there are any).
    rotation : RotationQuintic or (3, 3) array_like, optional
        Reference of the orientation (required when a rotation row is controlled).

    Raises
    ------
    ConfigurationError
        A reference missing for rows that need one, or given for none.
    """

    def __init__(self, names, *, scalar=None, rotation=None):
        if isinstance(names, str) or not all(isinstance(name, str) for name in names):
            raise ConfigurationError(f"names must be a sequence of coordinate names, got {names!r}")
        if scalar is not None and not callable(getattr(scalar, "at", None)):
            raise TypeError(f"scalar must be a reference with at(t) (Step, Quintic, ...), got {type(scalar).__name__}")
        self.names = tuple(names)
        self._rotation_rows = [(i, ROTATION_NAMES.index(n)) for i, n in enumerate(self.names) if n in ROTATION_NAMES]
        self._scalar_rows = [i for i, n in enumerate(self.names) if n not in ROTATION_NAMES]
        if self._scalar_rows and scalar is None:
            raise ConfigurationError(f"coordinates {[self.names[i] for i in self._scalar_rows]} need a scalar reference")
        if self._rotation_rows and rotation is None:
            raise ConfigurationError(f"coordinates {[self.names[i] for i, _ in self._rotation_rows]} need an "
                                     f"orientation reference (a rotation matrix, quaternion or roll-pitch-yaw)")
        if not self._rotation_rows and rotation is not None:
            raise ConfigurationError(f"an orientation reference was given, but none of {list(self.names)} is rx, ry or rz")
        if rotation is not None and not hasattr(rotation, "rotation_at"):
            fixed = rotation_matrix(rotation, "orientation")
            zero = np.zeros(3)
            rotation = _FixedRotation(fixed, zero)
        self.scalar, self.rotation = scalar, rotation

    def rotation_at(self, t: float):
        """The orientation reference at time ``t`` (its ``rotation`` reference's).

        Parameters
        ----------
        t : float
            Time [s].

        Returns
        -------
        R_ref : (3, 3) ndarray
        omega_ref : (3,) ndarray
            [rad/s].
        omegadot_ref : (3,) ndarray
            [rad/s^2].
        """
        return self.rotation.rotation_at(t)

    def compiled_forms(self) -> tuple:
        """The compiled engine's form of each row (the tree kernel's), or ``()`` where a part has none.

        Returns
        -------
        tuple of ReferenceForm
        """
        forms = [None] * len(self.names)
        if self._scalar_rows:
            scalar = getattr(self.scalar, "compiled_forms", None)  # an optional capability of references
            scalar = scalar() if scalar is not None else ()
            if len(scalar) != len(self._scalar_rows):
                return ()
            for i, form in zip(self._scalar_rows, scalar):
                forms[i] = form
        if self._rotation_rows:
            for (i, _), form in zip(self._rotation_rows, self.rotation.compiled_forms([a for _, a in self._rotation_rows])):
                forms[i] = form
        return tuple(forms)

    def at(self, t: float):
        """The reference at time ``t``.

        Parameters
        ----------
        t : float
            Time [s].

        Returns
        -------
        values, velocities, accelerations : list of float
            Desired coordinates [m or rad] and their first and second derivatives, one entry per
            coordinate.
        """
        count = len(self.names)
        positions, velocities, accelerations = [0.0] * count, [0.0] * count, [0.0] * count
        if self._scalar_rows:
            values = self.scalar.at(t)
            if len(values[0]) != len(self._scalar_rows):
                raise ConfigurationError(f"the scalar reference gives {len(values[0])} values for "
                                         f"{len(self._scalar_rows)} coordinates")
            for k, i in enumerate(self._scalar_rows):
                positions[i], velocities[i], accelerations[i] = values[0][k], values[1][k], values[2][k]
        if self._rotation_rows:
            R, w, dw = self.rotation.rotation_at(t)
            vector = log3(R)
            for i, axis in self._rotation_rows:
                positions[i], velocities[i], accelerations[i] = float(vector[axis]), float(w[axis]), float(dw[axis])
        return positions, velocities, accelerations


@dataclasses.dataclass(frozen=True, eq=False)
class _FixedRotation:
    matrix: np.ndarray
    zero: np.ndarray

    def rotation_at(self, t: float):
        return self.matrix, self.zero, self.zero

    def compiled_forms(self, axes) -> tuple:
        return _rotation_forms(axes, self.zero, 1.0, -math.inf, self.matrix)  # s(u) = 0 at every t: R = R0


def _rotation_forms(axes, w, duration: float, t0: float, start) -> tuple:
    """The rows' compiled forms of ``R(t) = exp3(s(u) w) R0`` (:data:`ReferenceKind.ROTATION`)."""
    tail = (*(float(v) for v in w), float(duration), float(t0), *(float(v) for v in np.ravel(start)))
    return tuple(ReferenceForm(ReferenceKind.ROTATION, (float(axis), *tail)) for axis in axes)
