"""A model-based velocity observer: joint velocities from encoder counts and the torques applied.

Differencing quantized positions over one 2 ms sample turns one count of the seed's passive
encoder (8192 counts/rev) into 0.38 rad/s of velocity noise, which a low-pass then trades for lag.
The observer instead predicts each sample with the arm's coupled dynamics driven by the torque
the motors were given,

    qdd = M(q)^-1 (u - b(q, qd)) + d,

and corrects the prediction with the encoder reading through steady-state Kalman gains. ``d`` is a
per-joint acceleration disturbance (random walk) the filter estimates: what the model does not
know (an unmodelled payload, friction, drive torque error), so that velocities stay unbiased
under model error. Braked joints are held: their velocity is zero and their disturbance frozen.

Per joint the error dynamics over one sample are those of a constant-acceleration model,
``F = [[1, dt, dt^2/2], [0, 1, dt], [0, 0, 1]]``, measured through ``H = [1, 0, 0]`` with the
variance of the encoder's quantization (``quantum^2 / 12``) plus any white position noise; the
gains come from the discrete algebraic Riccati equation (``scipy.linalg.solve_discrete_are``).
The coupling enters the prediction; neglecting its sensitivity in the gains (a steady-state
extended Kalman filter) is what keeps the filter one model evaluation a sample.

Usable on hardware: :class:`VelocityObserver` needs only the model, the encoder resolution and the
torque and brake commands, which a controller has. In simulation choose it with
``SensorModel(velocity="observer")``; on an arm, pass it to :func:`passivearm.safety.run_loop`.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from .. import _checks
from ..errors import ConfigurationError
from ..models.base import Arm

#: Floor of the measurement standard deviation [rad] (an exact encoder is not a singular filter).
MIN_MEASUREMENT_STD = 1e-9


@dataclasses.dataclass(frozen=True)
class ObserverSettings:
    """Tuning of :class:`VelocityObserver` (the process noise of its Kalman gains).

    Attributes
    ----------
    acceleration_noise : float
        Standard deviation of the white acceleration error per sample [rad/s^2]: torque noise
        over inertia, about 0.02 N m / 0.1 kg m^2 = 0.2 on the seed's arm.
    disturbance_rate : float
        Standard deviation of the change of the disturbance acceleration per unit time
        [rad/s^3] (its random walk): how fast the model error may move. Larger tracks an
        unmodelled load faster and lets more encoder noise through.
    disturbance : bool
        Estimate the disturbance acceleration (False: a plain model-based filter of position and
        velocity, biased under model error).
    """

    acceleration_noise: float = 0.2
    disturbance_rate: float = 10.0
    disturbance: bool = True

    def __post_init__(self):
        for name in ("acceleration_noise", "disturbance_rate"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ConfigurationError(f"observer {name} must be finite and non-negative, got {value}")
        if self.acceleration_noise == 0 and (self.disturbance_rate == 0 or not self.disturbance):
            raise ConfigurationError("observer: acceleration_noise and disturbance_rate are both zero "
                                     "(the filter would never follow the readings)")


DEFAULT_OBSERVER = ObserverSettings()


#: The observer's arithmetic on floats, one joint at a time: :class:`VelocityObserver` calls it, and
#: the compiled engines compile the same function in (numba's ``register_jitable``).
FLOAT_OBSERVER = ("observed_of",)


def observed_of(q, v, d, a, y, gains, disturbance, held, dt):
    """One joint of :meth:`VelocityObserver.update` once the model's acceleration is known: the
    prediction from ``(q, v)`` corrected by the reading ``y`` (a lost one corrects nothing).

    Parameters
    ----------
    q, v, d : float
        The estimate's position [rad or m], velocity (zero for a held joint) and disturbance.
    a : float
        The model's acceleration with the disturbance (zero for a held joint).
    y : float
        The reading.
    gains : (2,) or (3,) array_like
        The joint's Kalman gains (:func:`kalman_gains`).
    disturbance : bool
        Whether the disturbance is estimated.
    held : bool
        The joint is braked: its velocity is zero and its disturbance frozen.
    dt : float
        [s].

    Returns
    -------
    q, v, d : float
        The new estimate.
    velocity : float
        The velocity read (NaN for a lost reading).
    """
    q_pred, qd_pred = q + dt * v + 0.5 * dt * dt * a, v + dt * a
    lost = not math.isfinite(y)
    innovation = 0.0 if lost else y - q_pred
    q, v = q_pred + gains[0] * innovation, qd_pred + gains[1] * innovation
    if disturbance and not held:
        d = d + gains[2] * innovation
    if held:
        v = 0.0
    return q, v, d, math.nan if lost else v


def kalman_gains(dt: float, measurement_std: float, settings: ObserverSettings = DEFAULT_OBSERVER) -> np.ndarray:
    """Steady-state Kalman gains of one joint's constant-acceleration error model.

    Parameters
    ----------
    dt : float
        Sample period [s].
    measurement_std : float
        Standard deviation of the position reading [rad or m].
    settings : ObserverSettings

    Returns
    -------
    (3,) or (2,) ndarray
        Gains on the innovation for position, velocity [1/s] and, with the disturbance,
        acceleration [1/s^2].
    """
    std = max(float(measurement_std), MIN_MEASUREMENT_STD)
    if settings.disturbance:
        F = np.array([[1.0, dt, 0.5 * dt * dt], [0.0, 1.0, dt], [0.0, 0.0, 1.0]])
        Q = np.diag([0.0, (settings.acceleration_noise * dt) ** 2, (settings.disturbance_rate * dt) ** 2])
    else:
        F = np.array([[1.0, dt], [0.0, 1.0]])
        Q = np.diag([0.0, (settings.acceleration_noise * dt) ** 2])
    H = np.zeros((1, len(F)))
    H[0, 0] = 1.0
    R = np.array([[std * std]])
    import scipy.linalg  # loaded when an observer is designed

    P = scipy.linalg.solve_discrete_are(F.T, H.T, Q, R)  # the a priori covariance
    return (P @ H.T / (H @ P @ H.T + R))[:, 0]


class VelocityObserver:
    """Positions and velocities from encoder readings and the torques held (module docstring).

    Parameters
    ----------
    model : Arm
        The controller's model (what the observer predicts with).
    dt : float
        Sample period [s].
    measurement_std : float or (n,) array_like
        Standard deviation of each joint's reading [rad or m] (see :func:`measurement_std`).
    settings : ObserverSettings
    """

    def __init__(self, model: Arm, dt: float, measurement_std, settings: ObserverSettings = DEFAULT_OBSERVER):
        if not isinstance(model, Arm):
            raise ConfigurationError(f"the observer needs an Arm model, got {type(model).__name__}")
        dt = _checks.period(dt)
        try:
            raw = np.asarray(measurement_std)
            if raw.dtype.kind not in _checks.REAL_KINDS or raw.ndim > 1:
                raise ValueError
            std = np.broadcast_to(raw.astype(float), (model.n,))
        except (TypeError, ValueError):
            raise ConfigurationError(f"measurement_std must be one real number or one per joint ({model.n}), "
                                     f"got {measurement_std!r}") from None
        if not np.all(np.isfinite(std)) or np.any(std < 0):
            raise ConfigurationError(f"measurement_std must be finite and non-negative, got {std.tolist()}")
        self.model, self.dt, self.settings = model, float(dt), settings
        self.gains = np.array([kalman_gains(dt, s, settings) for s in std])  # (n, 2 or 3)
        self.passive = list(model.passive)
        self.q = self.qd = self.disturbance = None
        self.torque = np.zeros(model.n)
        self.brakes = (True,) * len(self.passive)

    def restart(self) -> None:
        """Forget the estimate: the next reading starts the observer again, at rest."""
        self.q = self.qd = self.disturbance = None

    def reset(self, q, qd=None) -> None:
        """Start from a reading ``q`` (and a velocity, default at rest).

        Parameters
        ----------
        q : (n,) array_like
            [rad or m].
        qd : (n,) array_like, optional
            [rad/s or m/s].
        """
        self.q = _checks.vector(q, self.model.n, "q").copy()
        self.qd = np.zeros(self.model.n) if qd is None else _checks.vector(qd, self.model.n, "qd").copy()
        self.disturbance = np.zeros(self.model.n)

    def hold(self, tau, brakes) -> None:
        """The torques the motors hold over the coming sample and the brake command.

        Parameters
        ----------
        tau : (r,) array_like
            Active-joint torques, order of ``model.active`` [N m or N].
        brakes : sequence of bool
            One per passive joint (True: engaged).
        """
        self.torque = np.zeros(self.model.n)
        self.torque[list(self.model.active)] = np.asarray(tau, dtype=float)
        self.brakes = tuple(bool(b) for b in brakes)

    def update(self, q_measured) -> tuple[np.ndarray, np.ndarray]:
        """One sample: predict over the last period, correct with the reading.

        Parameters
        ----------
        q_measured : (n,) array_like
            The encoders now [rad or m].

        Returns
        -------
        q, qd : (n,) ndarray
            Estimated positions and velocities.
        """
        y = np.asarray(q_measured, dtype=float)
        if self.q is None:
            self.reset(y)
            return self.q.copy(), self.qd.copy()
        dt = self.dt
        held = [j for j, b in zip(self.passive, self.brakes) if b]
        qd = self.qd.copy()
        qd[held] = 0.0
        acceleration = self.model.forward_dynamics(self.q, qd, self.torque, held) + self.disturbance
        acceleration[held] = 0.0
        # A lost reading (NaN, inf) corrects nothing: that joint runs on its prediction, and its
        # velocity reads NaN so that whoever checks the readings sees which joint was lost.
        braked, estimate = set(held), self.settings.disturbance
        rows = [observed_of(q, v, d, a, reading, gains, estimate, j in braked, dt) for j, (q, v, d, a, reading, gains)
                in enumerate(zip(self.q.tolist(), qd.tolist(), self.disturbance.tolist(), acceleration.tolist(),
                                 y.tolist(), self.gains))]
        self.q, self.qd, self.disturbance, velocity = (np.array(column) for column in zip(*rows))
        return self.q.copy(), velocity


def encoder_quanta(counts, revolute) -> np.ndarray:
    """One count of each encoder: ``2 pi / counts`` [rad] on a revolute joint, ``1 / counts`` [m]
    on a prismatic one (counts per metre); 0 (exact) for a count of 0.

    Parameters
    ----------
    counts : sequence of float
        Counts per revolution (revolute) or per metre (prismatic), per joint.
    revolute : sequence of bool

    Returns
    -------
    (n,) ndarray
    """
    return np.array([(2 * math.pi if turns else 1.0) / c if c > 0 else 0.0 for c, turns in zip(counts, revolute)])


def measurement_std(counts_per_rev=None, position_noise=None, n: int | None = None, revolute=None) -> np.ndarray:
    """Standard deviation of each joint's reading: quantization ``quantum / sqrt(12)`` and noise.

    Parameters
    ----------
    counts_per_rev : sequence of float, optional
        Encoder counts per revolution per joint, per metre on prismatic ones (None: exact).
    position_noise : sequence of float, optional
        White noise per joint [rad or m].
    n : int, optional
        Number of joints (when neither is given).
    revolute : sequence of bool, optional
        Which joints turn (default all): a count is ``2 pi / counts`` there, ``1 / counts`` elsewhere.

    Returns
    -------
    (n,) ndarray
        [rad or m].
    """
    size = len(counts_per_rev) if counts_per_rev is not None else len(position_noise) if position_noise is not None else n
    var = np.zeros(size)
    if counts_per_rev is not None:
        var += encoder_quanta(counts_per_rev, revolute if revolute is not None else (True,) * size) ** 2 / 12.0
    if position_noise is not None:
        var += np.asarray(position_noise, dtype=float) ** 2
    return np.sqrt(var)
