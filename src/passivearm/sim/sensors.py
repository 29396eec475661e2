"""Sensing and actuation between the plant and the controller: encoders, velocity estimation,
noise, torque noise and limits. Each model is optional and seeded; ``IDEAL`` passes the true state."""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from .. import _checks
from ..errors import ConfigurationError
from ..models.base import Arm
from .observer import DEFAULT_OBSERVER, ObserverSettings, VelocityObserver, encoder_quanta, measurement_std

#: How :class:`SensorModel` gets velocities.
VELOCITY_MODES = ("exact", "difference", "observer")


@dataclasses.dataclass(frozen=True)
class SensorModel:
    """What the controller sees of the arm.

    Attributes
    ----------
    counts_per_rev : tuple of float or None
        Encoder resolution per joint [counts/rev]; ``None`` is exact. A prismatic joint would use
        counts per metre in the same slot.
    position_noise : tuple of float or None
        Standard deviation of white measurement noise per joint [rad], added before quantization.
    velocity : str
        ``"exact"`` (the true velocity), ``"difference"`` (backward difference of the measured
        positions over one sample, as a digital controller computes it) or ``"observer"`` (the
        model-based Kalman observer of :mod:`passivearm.sim.observer`, predicting with the
        controller's model and the torques commanded).
    velocity_cutoff_hz : float or None
        First-order low-pass on the differenced velocity [Hz]; ``None`` for none.
    observer : ObserverSettings or None
        Tuning of the observer (``velocity="observer"``; default ``ObserverSettings()``).
    """

    counts_per_rev: tuple | None = None
    position_noise: tuple | None = None
    velocity: str = "exact"
    velocity_cutoff_hz: float | None = None
    observer: ObserverSettings | None = None

    def __post_init__(self):
        if self.velocity not in VELOCITY_MODES:
            raise ConfigurationError(f"velocity must be one of {', '.join(map(repr, VELOCITY_MODES))}, got {self.velocity!r}")
        if self.observer is not None and self.velocity != "observer":
            raise ConfigurationError("observer settings go with velocity='observer'")
        if self.velocity == "observer" and self.velocity_cutoff_hz is not None:
            raise ConfigurationError("velocity_cutoff_hz filters differenced velocities; the observer has its own tuning")
        for name in ("counts_per_rev", "position_noise"):
            value = getattr(self, name)
            if value is not None:
                value = tuple(_checks.real_array(value, name, ndim=1).tolist())
                if not value:
                    raise ConfigurationError(f"{name} needs one value per joint, got none")
                if any(v < 0 for v in value):
                    raise ConfigurationError(f"{name} must be finite and non-negative, got {value}")
                object.__setattr__(self, name, value)
        if self.velocity_cutoff_hz is not None:
            _checks.finite_scalar(self.velocity_cutoff_hz, "velocity_cutoff_hz", positive=True, infinite=True)
        if self.velocity_cutoff_hz is not None and not self.velocity_cutoff_hz > 0:
            raise ConfigurationError(f"velocity_cutoff_hz must be positive, got {self.velocity_cutoff_hz}")

    @property
    def ideal(self) -> bool:
        """Whether the readings are the true state (no quantization, noise or filtering)."""
        return self.counts_per_rev is None and self.position_noise is None and self.velocity == "exact"


@dataclasses.dataclass(frozen=True)
class ActuatorModel:
    """What the motors do with the commanded torque.

    Attributes
    ----------
    torque_limit : float or None
        Symmetric saturation of each active joint [N m].
    torque_noise : float
        Standard deviation of white torque noise per sample [N m] (amplifier noise).
    dac_bits : int or None
        Torque quantization: the command goes through a DAC of this many bits spanning
        ``[-dac_range, dac_range]`` (steps of ``2 dac_range / 2^bits``); None: no quantization.
    dac_range : float or None
        Full scale of the DAC [N m] (default ``torque_limit``).
    ripple : float
        Amplitude of position-dependent torque ripple [N m]: the motor gives
        ``tau + ripple sin(ripple_cycles q)`` at joint angle ``q`` (cogging, commutation).
    ripple_cycles : float
        Ripple periods per joint revolution (a ratio-100 drive with an 8-pole motor: 400).
    delay : float
        Computation delay as a fraction of a sample, in [0, 1): the new torque reaches the motor
        ``delay * dt`` after the sample instant; until then the previous one holds.
    """

    torque_limit: float | None = None
    torque_noise: float = 0.0
    dac_bits: int | None = None
    dac_range: float | None = None
    ripple: float = 0.0
    ripple_cycles: float = 0.0
    delay: float = 0.0

    def __post_init__(self):
        for name in ("torque_limit", "dac_range"):
            _checks.optional_scalar(getattr(self, name), name)
        for name in ("torque_noise", "ripple", "ripple_cycles", "delay"):
            _checks.finite_scalar(getattr(self, name), name)
        if self.dac_bits is not None:
            _checks.integer(self.dac_bits, "dac_bits", low=1)
        if self.torque_limit is not None and not (math.isfinite(self.torque_limit) and self.torque_limit > 0):
            raise ConfigurationError(f"torque_limit must be positive and finite [N m], got {self.torque_limit}")
        if not (math.isfinite(self.torque_noise) and self.torque_noise >= 0):
            raise ConfigurationError(f"torque_noise must be finite and non-negative [N m], got {self.torque_noise}")
        if self.dac_bits is not None:
            if isinstance(self.dac_bits, bool) or int(self.dac_bits) != self.dac_bits or not 1 <= self.dac_bits <= 32:
                raise ConfigurationError(f"dac_bits must be a whole number from 1 to 32, got {self.dac_bits!r}")
            scale = self.dac_range if self.dac_range is not None else self.torque_limit
            if scale is None or not (math.isfinite(scale) and scale > 0):
                raise ConfigurationError("dac_bits needs a positive full scale: dac_range or torque_limit [N m]")
        elif self.dac_range is not None:
            raise ConfigurationError("dac_range goes with dac_bits")
        for name in ("ripple", "ripple_cycles"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ConfigurationError(f"{name} must be finite and non-negative, got {value}")
        if not (math.isfinite(self.delay) and 0.0 <= self.delay < 1.0):
            raise ConfigurationError(f"delay must be a fraction of a sample in [0, 1), got {self.delay}")

    @property
    def standard(self) -> bool:
        """Whether only the torque limit and white noise are in use (what the compiled engine models)."""
        return self.dac_bits is None and self.ripple == 0.0 and self.delay == 0.0

    @property
    def ideal(self) -> bool:
        """Whether the model changes nothing (the command is the torque)."""
        return self.torque_limit is None and self.torque_noise == 0.0 and self.standard


#: The sensors' arithmetic on floats, one encoder at a time: :class:`Sensing` calls these, and the
#: compiled engines compile the same functions in (numba's ``register_jitable``).
FLOAT_SENSING = ("quantized_of", "differenced_of")


def quantized_of(value, quantum):
    """An encoder's reading of ``value``: the nearest whole count of ``quantum`` (0: exact).

    Parameters
    ----------
    value, quantum : float
        [rad or m].

    Returns
    -------
    float
    """
    return np.round(value / quantum) * quantum if quantum > 0.0 else value


def differenced_of(value, previous, velocity, alpha, dt, started, filtered):
    """The velocity by backward difference of two readings, low-passed.

    Parameters
    ----------
    value, previous : float
        The reading now and the previous one [rad or m].
    velocity : float
        The previous velocity (the low-pass's state).
    alpha : float
        The low-pass's weight of the new difference (NaN: no low-pass).
    dt : float
        [s].
    started : bool
        Whether there is a previous reading (a digital controller starts from rest).
    filtered : bool
        Whether there is a previous velocity to low-pass from.

    Returns
    -------
    float
    """
    v = (value - previous) / dt if started else 0.0
    if alpha == alpha and filtered:
        v = velocity + alpha * (v - velocity)
    return v


class Sensing:
    """Runs a :class:`SensorModel` and an :class:`ActuatorModel` for one simulation (holds the rng)."""

    def __init__(self, sensors: SensorModel, actuator: ActuatorModel, n: int, dt: float, seed, model: Arm | None = None):
        self.sensors, self.actuator = sensors, actuator
        self.dt = dt
        self.rng = np.random.default_rng(seed)
        if sensors.counts_per_rev is not None and len(sensors.counts_per_rev) != n:
            raise ConfigurationError(f"counts_per_rev needs {n} entries (one per joint), got {len(sensors.counts_per_rev)}")
        if sensors.position_noise is not None and len(sensors.position_noise) != n:
            raise ConfigurationError(f"position_noise needs {n} entries (one per joint), got {len(sensors.position_noise)}")
        self.quantum = None
        revolute = model.revolute if model is not None else (True,) * n
        if sensors.counts_per_rev is not None:
            self.quantum = encoder_quanta(sensors.counts_per_rev, revolute)
        self.alpha = None
        if sensors.velocity_cutoff_hz is not None:
            tau = 1.0 / (2 * math.pi * sensors.velocity_cutoff_hz)
            self.alpha = dt / (tau + dt)
        self.previous = None
        self.velocity = None
        self.observer = None
        if sensors.velocity == "observer":
            if model is None or model.n != n:
                raise ConfigurationError("velocity='observer' needs the controller's model of the arm")
            std = measurement_std(sensors.counts_per_rev, sensors.position_noise, n, revolute)
            self.observer = VelocityObserver(model, dt, std, sensors.observer or DEFAULT_OBSERVER)

    def hold(self, tau, brakes) -> None:
        """The torque commanded for the coming sample and the brake command (what the observer
        predicts with; nothing without one).

        Parameters
        ----------
        tau : (r,) array_like
            Commanded active-joint torques [N m or N].
        brakes : sequence of bool
            Brake command per passive joint.
        """
        if self.observer is not None:
            limit = self.actuator.torque_limit
            if limit is not None:
                tau = np.clip(np.asarray(tau, dtype=float), -limit, limit)
            self.observer.hold(tau, brakes)

    def measure(self, q: np.ndarray, qd: np.ndarray, t: float = 0.0, faults=None):
        """Measured (q, qd) from the true state, advancing the velocity estimator by one sample.

        ``faults`` (a :class:`~passivearm.sim.faults.FaultSchedule`) acts on the encoder readings
        at ``t``, before the velocity estimate.
        """
        if self.sensors.ideal and not faults:
            return q, qd
        q_m = q
        if self.sensors.position_noise is not None:
            q_m = q_m + self.rng.normal(0.0, self.sensors.position_noise)
        if self.quantum is not None:
            q_m = np.array([quantized_of(v, quantum) for v, quantum in zip(q_m.tolist(), self.quantum.tolist())])
        if faults:
            q_m, affected = faults.read(t, q_m)
        else:
            affected = {}
        if self.observer is not None:
            return q_m, self.observer.update(q_m)[1]
        if self.sensors.velocity == "exact":
            if affected:
                qd = np.array(qd, dtype=float)
                for j, kind in affected.items():
                    qd[j] = math.nan if kind == "nan" else 0.0
            return q_m, qd
        started, filtered = self.previous is not None, self.velocity is not None
        previous = self.previous.tolist() if started else [0.0] * len(q_m)
        last = self.velocity.tolist() if filtered else [0.0] * len(q_m)
        alpha = math.nan if self.alpha is None else self.alpha
        velocity = np.array([differenced_of(v, p, w, alpha, self.dt, started, filtered)
                             for v, p, w in zip(q_m.tolist(), previous, last)])  # from rest at the first
        self.previous, self.velocity = q_m, velocity
        return q_m, velocity

    def actuate(self, tau: list, q_active=None) -> list:
        """Applied torque from the commanded one: the DAC's quantization, noise, ripple at the
        active joints' angles ``q_active`` [rad], then saturation."""
        if self.actuator.ideal:
            return tau
        model = self.actuator
        applied = np.asarray(tau, dtype=float)
        if model.dac_bits is not None:
            scale = model.dac_range if model.dac_range is not None else model.torque_limit
            step = 2.0 * scale / 2 ** int(model.dac_bits)
            applied = np.clip(np.round(applied / step) * step, -scale, scale)
        if model.torque_noise > 0:
            applied = applied + self.rng.normal(0.0, model.torque_noise, applied.shape)
        if model.ripple and q_active is not None:
            applied = applied + model.ripple * np.sin(model.ripple_cycles * np.asarray(q_active, dtype=float))
        if model.torque_limit is not None:
            applied = np.clip(applied, -model.torque_limit, model.torque_limit)
        return applied.tolist()


IDEAL_SENSORS = SensorModel()
IDEAL_ACTUATOR = ActuatorModel()

#: The "realistic" assumptions, stated next to the seed's hardware in the guide (Reproduce the paper):
#: an active-joint encoder of 2000 lines x 4 (quadrature) on the motor behind a 1:100 harmonic
#: drive (800 000 counts/rev at the joint), a 2048-line x 4 encoder on the passive joint
#: (8192 counts/rev), velocities by backward difference low-passed at 40 Hz, 0.02 N m of
#: white torque noise and a 20 N m torque limit.
REALISTIC_COUNTS = (800_000.0, 8192.0)
REALISTIC_SENSORS = SensorModel(counts_per_rev=REALISTIC_COUNTS, velocity="difference", velocity_cutoff_hz=40.0)
REALISTIC_ACTUATOR = ActuatorModel(torque_limit=20.0, torque_noise=0.02)
#: The realistic encoders with the model-based velocity observer instead of differences.
OBSERVER_SENSORS = SensorModel(counts_per_rev=REALISTIC_COUNTS, velocity="observer")
#: Unmodelled Coulomb friction of the passive joint in the realistic plant [N m].
REALISTIC_PASSIVE_COULOMB = 0.01
