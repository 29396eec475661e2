"""Fault injection: sensor, motor and brake faults scheduled in time, for testing supervision
before the arm does.

A fault is written ``KIND[=VALUE][:JOINT]@T`` (``nan:psi@0.5``, ``bias=0.01:psi@0.2``,
``weak-motor=0.3:phi@1``): from ``T`` seconds on (a spike: at the first sample at or after
``T`` only), on joint ``JOINT`` (default: the first passive joint for sensor and brake faults,
the first active joint for motor faults).

========================  ======================================================  ============
kind                      what happens                                            VALUE
========================  ======================================================  ============
``nan``                   the encoder reads NaN                                   --
``dropout``               the encoder reads a constant                            [rad], 0
``freeze``                the encoder keeps its last reading                      --
``spike``                 one reading is off by VALUE                             [rad], 0.5
``bias``                  every reading is off by VALUE                           [rad], 0.05
``weak-motor``            the motor gives VALUE times the commanded torque        0..1, 0.5
``dead-motor``            the motor gives no torque                               --
``brake-stuck-off``       the brake does not engage when commanded                --
``brake-stuck-on``        the brake does not release when commanded               --
``brake-slip``            the brake holds at most VALUE, then slips               [N m], 0.5
========================  ======================================================  ============

Sensor faults act on the encoder reading before the velocity estimate (a differenced velocity
sees them; with exact velocities, the faulty joint's velocity reads NaN, 0 while dropped or
frozen, and true otherwise).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from .._words import BRAKE_FAULTS as BRAKE_FAULTS
from .._words import FAULT_KINDS as FAULT_KINDS
from .._words import MOTOR_FAULTS as MOTOR_FAULTS
from .._words import SENSOR_FAULTS as SENSOR_FAULTS
from ..errors import ConfigurationError

#: Default VALUE of the kinds that take one.
DEFAULT_VALUES = {"dropout": 0.0, "spike": 0.5, "bias": 0.05, "weak-motor": 0.5, "brake-slip": 0.5}


#: The sensor and motor faults' arithmetic on floats, one fault at a time, by code (the kind's index
#: in :data:`FAULT_KINDS`): :class:`FaultSchedule` calls these, and the compiled engines compile the
#: same functions in (numba's ``register_jitable``).
FLOAT_FAULTS = ("faulty_reading_of", "faulty_torque_of")
NAN, DROPOUT, FREEZE, SPIKE, BIAS, WEAK_MOTOR, DEAD_MOTOR = range(7)


def faulty_reading_of(code, value, size, frozen, begun):
    """A sensor fault on one encoder's reading.

    Parameters
    ----------
    code : int
        :data:`NAN`, :data:`DROPOUT`, :data:`FREEZE`, :data:`SPIKE` or :data:`BIAS`.
    value : float
        The reading [rad or m].
    size : float
        The fault's value (:attr:`Fault.size`).
    frozen : float
        A freeze's reading, once it has begun.
    begun : bool
        Whether a freeze has begun, or a spike been given.

    Returns
    -------
    reading : float
    affected : int
        What an exact velocity channel of that encoder reads: 0 the true velocity, 1 NaN, 2 zero.
    frozen : float
    begun : bool
    """
    if code == NAN:
        return math.nan, 1, frozen, begun
    if code == DROPOUT:
        return size, 2, frozen, begun
    if code == FREEZE:
        if not begun:
            frozen, begun = value, True
        return frozen, 2, frozen, begun
    if code == SPIKE:
        if begun:
            return value, 0, frozen, begun
        return value + size, 0, frozen, True
    return value + size, 0, frozen, begun


def faulty_torque_of(code, tau, size):
    """A motor fault on the torque the motor gives.

    Parameters
    ----------
    code : int
        :data:`WEAK_MOTOR` or :data:`DEAD_MOTOR`.
    tau : float
        The torque commanded [N m or N].
    size : float
        The fraction a weak motor gives.

    Returns
    -------
    float
    """
    return tau * (0.0 if code == DEAD_MOTOR else size)


@dataclasses.dataclass(frozen=True)
class Fault:
    """One scheduled fault.

    Attributes
    ----------
    kind : str
        One of :data:`FAULT_KINDS`.
    time : float
        When it begins [s].
    joint : str or None
        The joint it affects (None: the default joint for its kind).
    value : float or None
        Its size (see the module docstring; None: the default).
    """

    kind: str
    time: float
    joint: str | None = None
    value: float | None = None

    def __post_init__(self):
        if self.kind not in FAULT_KINDS:
            raise ConfigurationError(f"unknown fault kind {self.kind!r}; valid kinds are {list(FAULT_KINDS)}")
        try:
            time = float(self.time)
        except (TypeError, ValueError):
            raise ConfigurationError(f"fault time must be a number [s], got {self.time!r}") from None
        if not (math.isfinite(time) and time >= 0.0):
            raise ConfigurationError(f"fault time must be finite and non-negative [s], got {self.time!r}")
        object.__setattr__(self, "time", time)
        if self.value is not None:
            if self.kind not in DEFAULT_VALUES:
                raise ConfigurationError(f"fault {self.kind!r} takes no value, got {self.value!r}")
            try:
                value = float(self.value)
            except (TypeError, ValueError):
                raise ConfigurationError(f"fault {self.kind!r}: value must be a number, got {self.value!r}") from None
            if not math.isfinite(value):
                raise ConfigurationError(f"fault {self.kind!r}: value must be finite, got {value}")
            if self.kind == "weak-motor" and not 0.0 <= value < 1.0:
                raise ConfigurationError(f"weak-motor: the fraction of torque given must be in [0, 1), got {value}")
            if self.kind == "brake-slip" and not value >= 0.0:
                raise ConfigurationError(f"brake-slip: the holding torque must be non-negative [N m], got {value}")
            object.__setattr__(self, "value", value)

    @property
    def size(self) -> float:
        """The value in force (the default where none was given; NaN for kinds without one)."""
        return self.value if self.value is not None else DEFAULT_VALUES.get(self.kind, math.nan)

    def __str__(self) -> str:
        value = f"={self.value:g}" if self.value is not None else ""
        joint = f":{self.joint}" if self.joint else ""
        return f"{self.kind}{value}{joint}@{self.time:g}"


def parse_fault(text: str) -> Fault:
    """``KIND[=VALUE][:JOINT]@T`` as a :class:`Fault`.

    Raises
    ------
    ConfigurationError
        A malformed text, an unknown kind, a bad value or time.
    """
    if not isinstance(text, str) or text.count("@") != 1:
        raise ConfigurationError(f"a fault is KIND[=VALUE][:JOINT]@T (e.g. nan:psi@0.5), got {text!r}")
    left, time = text.split("@")
    kind, _, joint = left.partition(":")
    kind, equals, value = kind.partition("=")
    if equals and not value:
        raise ConfigurationError(f"fault {text!r}: a value after '=' is missing")
    try:
        time = float(time)
        value = float(value) if equals else None
    except ValueError:
        raise ConfigurationError(f"fault {text!r}: time and value must be numbers") from None
    return Fault(kind, time, joint or None, value)


class FaultSchedule:
    """The faults of one run, resolved against an arm, applied sample by sample by the loop.

    Parameters
    ----------
    faults : sequence of Fault or str
    arm : Arm
        The simulated arm (joint names and which joints are passive).
    """

    def __init__(self, faults, arm):
        self.faults = []
        for fault in faults:
            fault = parse_fault(fault) if isinstance(fault, str) else fault
            if not isinstance(fault, Fault):
                raise ConfigurationError(f"faults must be Fault objects or 'KIND[=VALUE][:JOINT]@T' texts, got {fault!r}")
            if fault.joint is None:
                pool = arm.active if fault.kind in MOTOR_FAULTS else arm.passive
                if not pool:
                    raise ConfigurationError(f"fault {fault}: the arm has no {'active' if fault.kind in MOTOR_FAULTS else 'passive'} joint")
                index = pool[0]
            else:
                index = arm.joint_index(fault.joint)
            if fault.kind in MOTOR_FAULTS and index not in arm.active:
                raise ConfigurationError(f"fault {fault}: joint {arm.joints[index]} has no motor")
            if fault.kind in BRAKE_FAULTS and index not in arm.passive:
                raise ConfigurationError(f"fault {fault}: joint {arm.joints[index]} has no brake")
            self.faults.append((fault, index))
        self.arm = arm
        self.codes = [FAULT_KINDS.index(fault.kind) for fault, _ in self.faults]
        self._frozen = [0.0] * len(self.faults)  # a freeze's reading
        self._begun = [False] * len(self.faults)  # a freeze begun, a spike given

    def __bool__(self) -> bool:
        return bool(self.faults)

    def read(self, t: float, q: np.ndarray) -> tuple[np.ndarray, set]:
        """The encoder readings at ``t`` from the true (or quantized) positions, and the joints whose
        velocity reading is affected: ``{index: "nan" | "zero"}`` for an exact velocity channel."""
        affected = {}
        if not self.faults:
            return q, affected
        q = np.array(q, dtype=float)
        for k, ((fault, j), code) in enumerate(zip(self.faults, self.codes)):
            if t + 1e-12 < fault.time or code > BIAS:
                continue
            q[j], channel, self._frozen[k], self._begun[k] = faulty_reading_of(code, float(q[j]), fault.size,
                                                                               self._frozen[k], self._begun[k])
            if channel:
                affected[j] = "nan" if channel == 1 else "zero"
        return q, affected

    def torques(self, t: float, tau) -> list:
        """The torques the motors give at ``t`` (order of ``arm.active``)."""
        tau = list(tau)
        active = list(self.arm.active)
        for (fault, j), code in zip(self.faults, self.codes):
            if t + 1e-12 >= fault.time and code in (WEAK_MOTOR, DEAD_MOTOR):
                i = active.index(j)
                tau[i] = faulty_torque_of(code, tau[i], fault.size)
        return tau

    def brakes(self, t: float, command) -> tuple:
        """The brakes' actual state at ``t`` for the command (order of ``arm.passive``)."""
        actual = list(command)
        passive = list(self.arm.passive)
        for fault, j in self.faults:
            if t + 1e-12 < fault.time:
                continue
            if fault.kind == "brake-stuck-off":
                actual[passive.index(j)] = False
            elif fault.kind == "brake-stuck-on":
                actual[passive.index(j)] = True
        return tuple(actual)

    def holding(self, t: float) -> dict:
        """``{passive position: holding torque [N m]}`` of the brakes that slip at ``t``."""
        passive = list(self.arm.passive)
        return {passive.index(j): fault.size for fault, j in self.faults
                if fault.kind == "brake-slip" and t + 1e-12 >= fault.time}
