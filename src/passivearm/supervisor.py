"""The supervisor: checks every sample of a run and, on a fault, engages every brake and cuts the
motors on that same sample. The same object serves the simulator and the hardware loop
(:mod:`passivearm.safety`).

An arm with passive joints is dangerous in a way a fully actuated one is not: when control
fails, the passive joints swing free unless their brakes engage. Each sample the supervisor
checks, against thresholds with documented defaults (:class:`Supervision`):

* readings that are not finite;
* readings that jump further than the joint can move in one sample (a dropout, a glitch);
* readings outside the joint's position or velocity limits;
* a braked joint that moves (brake slip or failure);
* the motion against the controller's model: from the readings of a short window ago, the model
  driven by the torques applied since predicts where every joint is now; a joint far from its
  prediction means a frozen encoder, a biased one, a brake that does not release or does not
  hold, or a motor weaker than assumed;
* torques that are not finite, or saturated for longer than a set time;
* the dynamic singularity measure changing sign between two samples (a singular point crossed
  between the instants the law looked);
* (on hardware) the loop's period overrun.

A detected fault is a :class:`FaultRecord`: time, kind, joint, value.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from . import _checks
from .errors import ConfigurationError
from .models.base import Arm, implicit_damping_step
from .models.mujoco_model import stiff_damping

#: A joint slower than this [rad/s] may stick under Coulomb friction in the supervisor's model.
STICK_SPEED = 1e-2


@dataclasses.dataclass(frozen=True)
class FaultRecord:
    """A fault the supervisor detected.

    Attributes
    ----------
    t : float
        Sample instant [s].
    kind : str
        ``"non-finite reading"``, ``"jump"``, ``"position limit"``, ``"velocity limit"``,
        ``"braked joint moved"``, ``"model mismatch"``, ``"non-finite torque"``,
        ``"torque saturated"``, ``"singular point crossed"``, ``"period overrun"``.
    joint : str or None
        The joint, where one is to blame.
    value : float
        The offending value (reading [rad], jump [rad], distance from the model [rad], time [s]...).
    detail : str
        One sentence for people.
    """

    t: float
    kind: str
    joint: str | None
    value: float
    detail: str

    def __str__(self) -> str:
        return f"fault at t = {self.t:.3f} s: {self.kind}{f' ({self.joint})' if self.joint else ''}: {self.detail}"


@dataclasses.dataclass(frozen=True)
class Supervision:
    """Thresholds of the supervisor (all in SI units; ``None`` switches a check off).

    Attributes
    ----------
    max_speed : float
        Speed assumed for joints whose limits state none [rad/s or m/s] (for the jump check).
    jump_factor : float
        Without ``step_tolerance``: a reading may move at most ``jump_factor * speed * dt`` in one
        sample (twice the joint's fastest by default).
    step_tolerance : float or None
        A reading may move at most this much [rad] more in one sample than its previous reading,
        velocity and the model's acceleration under the commanded torque explain (default 0.01:
        a step in the reading, such as a bias, a dropout or a spike).
    brake_creep : float or None
        How far a braked joint may move from where its brake engaged [rad] (default 2e-3,
        above a few encoder counts and MuJoCo's soft brakes).
    model_window : float or None
        Length of the model prediction [s] (default 0.1).
    model_tolerance : float or None
        Largest distance of a joint from the model's prediction [rad] (default 0.02), plus
        ``model_relative`` times the joint's predicted travel over the window.
    model_relative : float
        The share of the predicted travel a joint may miss (default 0.5: model errors such as an
        unmodelled payload pass; a frozen encoder or a stuck brake misses all of it).
    saturation_time : float or None
        Longest time a torque may stay at its limit [s] (default 0.5).
    crossing : bool
        Stop when the singularity measure changes sign between samples (default True).
    limit_margin : float
        Readings may pass the position limits by this much before it is a fault [rad] (default 1e-3).
    period_tolerance : float or None
        On hardware, the largest overrun of the loop period as a fraction of it (default 0.5).
    watchdog : float or None
        On hardware, how long a driver call or the loop's own computation may run past its due
        before the watchdog makes the arm safe from its own thread, in periods (default 5: 10 ms
        at 2 ms; :mod:`passivearm.sim.watchdog`). None: no watchdog.
    """

    max_speed: float = 50.0
    jump_factor: float = 2.0
    step_tolerance: float | None = 0.01
    brake_creep: float | None = 2e-3
    model_window: float | None = 0.1
    model_tolerance: float | None = 0.02
    model_relative: float = 0.5
    saturation_time: float | None = 0.5
    crossing: bool = True
    limit_margin: float = 1e-3
    period_tolerance: float | None = 0.5
    watchdog: float | None = 5.0

    def __post_init__(self):
        for name in ("max_speed", "jump_factor", "step_tolerance", "brake_creep", "model_window", "model_tolerance", "model_relative",
                     "saturation_time", "limit_margin", "period_tolerance", "watchdog"):
            value = getattr(self, name)
            if value is None:
                continue
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value < 0:
                raise ConfigurationError(f"Supervision.{name} must be a finite non-negative number or None, got {value!r}")
        if self.max_speed <= 0 or self.jump_factor <= 0:
            raise ConfigurationError("Supervision.max_speed and jump_factor must be positive")


#: The monitors' arithmetic on floats, one joint at a time: the Python monitors below call these and
#: the compiled engine compiles them in as they are (numba's ``register_jitable``), so both
#: supervise with the same floating-point operations.
FLOAT_MONITORS = ("unexplained_of", "creep_of", "off_prediction_of", "predicted_of", "stepped_of", "at_limit_of",
                  "crossed_of")


def unexplained_of(v, p, w, a, dt):
    """How far a reading is from where the previous reading, its velocity and the model's
    acceleration put it one sample later (the step check).

    Parameters
    ----------
    v, p : float
        The reading now and the previous one [rad or m].
    w, a : float
        The previous reading's velocity and the model's acceleration over the sample.
    dt : float
        The sample period [s].

    Returns
    -------
    float
        [rad or m].
    """
    return abs(v - (p + dt * w + 0.5 * dt * dt * a))


def creep_of(v, anchor, creep):
    """Whether a braked joint has crept: its reading ``v`` is further than ``creep`` from
    ``anchor``, the reading where its brake engaged.

    Parameters
    ----------
    v, anchor, creep : float
        [rad or m]; ``creep`` NaN never creeps.

    Returns
    -------
    bool
    """
    return abs(v - anchor) > creep


def off_prediction_of(v, p, start, tolerance, relative):
    """Whether a reading has left the model's prediction: further from it than ``tolerance`` plus
    ``relative`` times the prediction's travel from the reading it began from.

    Parameters
    ----------
    v, p, start : float
        The reading, the prediction and the reading the prediction began from [rad or m].
    tolerance : float
        [rad or m].
    relative : float
        The share of the predicted travel a reading may miss.

    Returns
    -------
    bool
    """
    return abs(v - p) > tolerance + relative * abs(p - start)


def predicted_of(p, w, gained, dt, held):
    """The prediction one sample on by semi-implicit Euler; a held joint stops.

    Parameters
    ----------
    p, w : float
        The predicted position [rad or m] and velocity.
    gained : float
        The model's change of velocity over the sample.
    dt : float
        [s].
    held : bool

    Returns
    -------
    position, velocity : float
    """
    w = 0.0 if held else w + gained
    return p + dt * w, w


def stepped_of(p, w, a, gained, dt, held):
    """The prediction one sample on as the plant's step took it (its displacement beyond the
    velocity as ``dt^2/2 a``, its change of velocity ``gained``); a held joint stops.

    Parameters
    ----------
    p, w : float
        The predicted position [rad or m] and velocity.
    a : float
        The step's displacement beyond the velocity, as an acceleration.
    gained : float
        The step's change of velocity.
    dt : float
        [s].
    held : bool

    Returns
    -------
    position, velocity : float
    """
    return p + dt * w + 0.5 * dt * dt * a, 0.0 if held else w + gained


def at_limit_of(value, effort):
    """Whether a torque is at its motor's limit (to 1e-9 of it).

    Parameters
    ----------
    value, effort : float
        The torque and the limit [N m or N].

    Returns
    -------
    bool
    """
    return abs(value) >= effort * (1.0 - 1e-9)


def crossed_of(previous, measure):
    """Whether the singularity measure changed sign between two samples.

    Parameters
    ----------
    previous, measure : float
        The measure at the previous sample (NaN: none) and now.

    Returns
    -------
    bool
    """
    return math.isfinite(previous) and previous * measure < 0.0


def fault_detail(kind: str, arm: Arm, supervision: Supervision, j, value: float, *numbers: float) -> str:
    """The sentence for people of a fault the monitors found (written once: the Python monitors and
    the compiled engine's supervisor both word their faults here).

    Parameters
    ----------
    kind : str
        A :class:`FaultRecord` kind.
    arm : Arm
        The supervised arm (its joint names and limits).
    supervision : Supervision
    j : int or None
        The joint's index.
    value : float
        The record's value.
    *numbers : float
        What the sentence also says, by kind: a non-finite reading its position and velocity; a
        jump the most one sample allows (without ``step_tolerance``) or how far the reading moved
        (with it); a model mismatch the reading, the seconds predicted and the prediction; a
        saturated torque its limit; a crossing the previous measure.

    Returns
    -------
    str
    """
    name = "" if j is None else arm.joints[j]
    if kind == "non-finite reading":
        return f"the encoder of {name} reads {numbers[0]} rad, velocity {numbers[1]}"
    if kind == "jump" and supervision.step_tolerance is None:
        return f"the reading of {name} jumped {value:.4g} rad in one sample (at most {numbers[0]:.3g} possible): " \
               f"dropout or glitch"
    if kind == "jump":
        return (f"the reading of {name} moved {numbers[0]:+.4g} rad in one sample, {value:.4g} rad more than its "
                f"velocity and the model's acceleration explain: a step in the reading (bias, dropout, glitch)")
    if kind == "position limit":
        return f"{name} reads {value:.4g}, outside [{arm.limits.lower[j]:.4g}, {arm.limits.upper[j]:.4g}]"
    if kind == "velocity limit":
        return f"{name} moves at {value:.4g}, beyond its limit {arm.limits.velocity[j]:.4g}"
    if kind == "braked joint moved":
        return (f"{name} moved {value:+.4g} rad with its brake engaged (more than {supervision.brake_creep:g}): "
                f"brake slipping or not engaged")
    if kind == "model mismatch":
        return (f"{name} reads {numbers[0]:.4g} rad where the model, driven by the applied torques for "
                f"{numbers[1]:.3f} s, predicts {numbers[2]:.4g}: a frozen or biased encoder, a brake that does not "
                f"release or hold, or a motor weaker than assumed")
    if kind == "non-finite torque":
        return f"the controller asked {value} N m of {name}"
    if kind == "torque saturated":
        return (f"{name} has been at its torque limit {numbers[0]:.4g} N m for {value:.3f} s (more than "
                f"{supervision.saturation_time:g})")
    if kind == "singular point crossed":
        return (f"the singularity measure changed sign between samples ({numbers[0]:.3g} to {value:.3g}): a dynamic "
                f"singular point was crossed")
    raise ConfigurationError(f"no monitor finds a fault of kind {kind!r}")


class BrakeCreep:
    """Monitor: a braked joint that moves more than ``creep`` from where its brake engaged.

    Parameters
    ----------
    passive : sequence of int
        The passive joints (one brake each), in the order of the brake commands.
    creep : float or None
        [rad or m]; None watches nothing.
    """

    def __init__(self, passive, creep: float | None):
        self.passive, self.creep = list(passive), creep
        self.anchor = {}  # brake position -> reading where it engaged

    def check(self, q, brakes):
        """``(joint, distance)`` of the first braked joint past the creep, else None.

        Parameters
        ----------
        q : (n,) ndarray
            The reading.
        brakes : sequence of bool
            The brake command.

        Returns
        -------
        tuple or None
        """
        for index, (j, on) in enumerate(zip(self.passive, brakes)):
            if not on:
                self.anchor.pop(index, None)
                continue
            anchor = self.anchor.setdefault(index, q[j])
            if creep_of(q[j], anchor, math.nan if self.creep is None else self.creep):
                return j, q[j] - anchor
        return None


class Saturation:
    """Monitor: a torque at its limit for longer than ``limit_time``.

    Parameters
    ----------
    effort : (r,) array_like
        The active joints' limits [N m or N].
    dt : float
        [s].
    limit_time : float or None
        [s]; None watches nothing.
    """

    def __init__(self, effort, dt: float, limit_time: float | None):
        self.effort = [float(e) for e in effort]
        self.dt, self.limit_time = float(dt), limit_time
        self.active = limit_time is not None and any(math.isfinite(e) for e in self.effort)
        self.saturated = 0.0  # how long a torque has been at its limit [s]

    def check(self, values: list):
        """The index of the most saturated torque once the time is exceeded, else None.

        Parameters
        ----------
        values : list of float
            The torques commanded [N m or N].

        Returns
        -------
        int or None
        """
        if not self.active:
            return None
        if any(at_limit_of(v, e) for v, e in zip(values, self.effort)):
            self.saturated += self.dt
            if self.saturated > self.limit_time:
                return int(np.argmax(np.abs(values) / np.asarray(self.effort)))
        else:
            self.saturated = 0.0
        return None

    def reset(self) -> None:
        """A new phase: no saturation so far."""
        self.saturated = 0.0


class SingularCrossing:
    """Monitor: the law's singularity measure changing sign between two samples (a dynamic
    singular point crossed between the instants the law looked).

    Parameters
    ----------
    enabled : bool
    """

    def __init__(self, enabled: bool):
        self.enabled = enabled
        self.measure = math.nan

    def check(self, measure: float):
        """The previous measure when the sign changed, else None.

        Parameters
        ----------
        measure : float

        Returns
        -------
        float or None
        """
        if not (self.enabled and math.isfinite(measure)):
            if not math.isfinite(measure):
                self.measure = math.nan
            return None
        previous, self.measure = self.measure, measure
        return previous if crossed_of(previous, measure) else None

    def reset(self) -> None:
        """A new controlled set: its measure starts afresh."""
        self.measure = math.nan


class ReadingChecks:
    """Monitor: readings no sound encoder gives. Not finite; a jump further than the joint can move
    in one sample (or, with ``step_tolerance``, a step that the previous reading's velocity and the
    model's acceleration do not explain); outside the position or the velocity limits.

    Parameters
    ----------
    arm : Arm
        Its limits.
    dt : float
        [s].
    supervision : Supervision
    """

    def __init__(self, arm: Arm, dt: float, supervision: Supervision):
        self.arm, self.dt, self.tolerance = arm, dt, supervision.step_tolerance
        limits = arm.limits
        speed = np.where(np.isfinite(limits.velocity), limits.velocity, supervision.max_speed)
        self.max_step = supervision.jump_factor * speed * dt
        self.lower, self.upper = limits.lower - supervision.limit_margin, limits.upper + supervision.limit_margin
        self.velocity = limits.velocity * (1.0 + 0.05)  # a differenced reading overshoots a little
        self._watch_position = bool(np.isfinite(self.lower).any() or np.isfinite(self.upper).any())
        self._watch_velocity = bool(np.isfinite(self.velocity).any())
        self._lower_list, self._upper_list = self.lower.tolist(), self.upper.tolist()
        self._velocity_list = self.velocity.tolist()

    def check(self, q, qd, previous=None, acceleration=None):
        """``(kind, joint, value, *numbers)`` of the first implausible reading (the arguments of
        :func:`fault_detail` after the arm and the thresholds), else None.

        Parameters
        ----------
        q, qd : (n,) ndarray
            The reading [rad or m] and its velocity.
        previous : ((n,) ndarray, (n,) ndarray), optional
            The previous sample's reading and velocity.
        acceleration : (n,) array_like, optional
            The model's acceleration over the last sample (the step check; default zero).

        Returns
        -------
        tuple or None
        """
        if not math.isfinite(sum(q.tolist()) + sum(qd.tolist())):  # cheap for a few joints
            j = int(np.flatnonzero(~(np.isfinite(q) & np.isfinite(qd)))[0])
            return "non-finite reading", j, q[j] if not np.isfinite(q[j]) else qd[j], q[j], qd[j]
        if previous is not None and self.tolerance is None:
            jump = np.abs(q - previous[0])
            over = np.flatnonzero(jump > self.max_step)
            if over.size:
                j = int(over[0])
                return "jump", j, jump[j], self.max_step[j]
        ql = q.tolist()
        if previous is not None and self.tolerance is not None:
            # One sample on from the previous reading with the model's acceleration under the
            # torque commanded then: what a sound encoder can read now. (Floats: a few joints.)
            acceleration = [0.0] * len(ql) if acceleration is None else list(acceleration)
            dt, tolerance = self.dt, self.tolerance
            for j, (v, p, w, a) in enumerate(zip(ql, previous[0].tolist(), previous[1].tolist(), acceleration)):
                unexplained = unexplained_of(v, p, w, a, dt)
                if unexplained > tolerance:
                    return "jump", j, unexplained, v - p
        if self._watch_position and any(v < lo or v > hi for v, lo, hi in zip(ql, self._lower_list, self._upper_list)):
            j = int(np.argmax((q < self.lower) | (q > self.upper)))
            return "position limit", j, q[j]
        if self._watch_velocity and any(abs(v) > top for v, top in zip(qd.tolist(), self._velocity_list)):
            j = int(np.argmax(np.abs(qd) > self.velocity))
            return "velocity limit", j, qd[j]
        return None


class ModelPrediction:
    """Monitor: the motion against the controller's model. From the reading of a window ago, the
    model driven by the torques applied since predicts where every joint is now; a joint further
    from its prediction than ``model_tolerance`` (plus ``model_relative`` of how far the
    prediction moved) is a frozen or biased encoder, a brake that does not release or hold, or a
    motor weaker than assumed. It also gives the sample's model acceleration (:attr:`acceleration`)
    to :class:`ReadingChecks`' step check.

    One model evaluation a sample, at the latest reading: the forward dynamics there (Coulomb
    friction with stiction, stiff damping implicit over the sample), or with ``step`` the sample as
    the plant integrates it. The window's prediction integrates it (semi-implicit Euler on the
    forward dynamics, good to a fraction of a window; with ``step``, the step's change of velocity
    and its displacement beyond the reading's velocity, exact while the readings are the model's).

    Parameters
    ----------
    arm : Arm
        The controller's model.
    dt : float
        [s].
    supervision : Supervision
    step : callable, optional
        ``step(q, qd, tau, brakes) -> (q, qd)`` (:func:`passivearm.sim.model_step`).

    Attributes
    ----------
    prediction : (list, list) or None
        The positions and velocities the model predicts for the next reading.
    since : int
        Samples the prediction has run since it started from a reading.
    acceleration : (n,) ndarray
        The model's acceleration over the last sample.
    coulomb : (n,) ndarray or None
        The model's dry friction [N m], None without any.
    damping : optional
        The stiff damping predicted implicitly over a sample (``stiff_damping``), None if none.
    """

    def __init__(self, arm: Arm, dt: float, supervision: Supervision, step=None):
        self.arm, self.dt, self.step = arm, dt, step
        self.tolerance, self.relative = supervision.model_tolerance, supervision.model_relative
        self.window = None if supervision.model_window is None else max(1, round(supervision.model_window / dt))
        self.coulomb = arm.coulomb if np.any(arm.coulomb) else None
        # Damping stiffer than a sample (a light link behind a file's damping) is predicted
        # implicitly over the sample, as the native plant integrates it; else explicitly.
        self.damping = stiff_damping(arm, dt)
        self._active, self._passive = list(arm.active), list(arm.passive)
        self.acceleration = np.zeros(arm.n)  # the last sample's, for the step check
        self.acceleration_list = [0.0] * arm.n
        self.prediction = None  # (q, qd) of the model now, as lists
        self._synced = None     # the reading the prediction started from
        self.since = 0          # samples since then

    def check(self, q, qd):
        """``(joint, reading - prediction, seconds predicted, prediction)`` of the first joint off
        its prediction, else None; a new window starts from ``q, qd`` when the last one is over.

        Parameters
        ----------
        q, qd : (n,) ndarray
            The reading.

        Returns
        -------
        tuple or None
        """
        if self.window is None or self.tolerance is None:
            return None
        ql = q.tolist()
        if self.prediction is None or self.since >= self.window:
            self.prediction, self.since, self._synced = (ql, qd.tolist()), 0, ql
            return None
        for j, (v, p, start) in enumerate(zip(ql, self.prediction[0], self._synced)):
            if off_prediction_of(v, p, start, self.tolerance, self.relative):
                return j, v - p, self.since * self.dt, p
        return None

    def advance(self, previous, tau, brakes) -> None:
        """The model one sample on from the reading ``previous`` (``(q, qd)``) under the torques
        ``tau`` commanded with the brakes ``brakes`` (call after the step).

        Parameters
        ----------
        previous : ((n,) ndarray, (n,) ndarray)
        tau : (r,) array_like
            [N m or N].
        brakes : sequence of bool
        """
        held = tuple(j for j, on in zip(self._passive, brakes) if on)
        dt = self.dt
        if self.step is None:
            u = np.zeros(self.arm.n)
            u[self._active] = tau
            qdd = self._accelerations(*previous, u, held)
            change = None if qdd is None else (qdd, qdd * dt)
        else:
            change = self._sample(previous, tau, brakes)
            if change is not None:  # the step check's q + dt qd + dt^2/2 a is then the step's q
                change = (change[0] * (2.0 / (dt * dt)), change[1])
        if change is None:
            self.acceleration, self.acceleration_list = np.zeros(self.arm.n), [0.0] * self.arm.n
            self.prediction = None
            return
        self.acceleration, gained = change  # the sample's acceleration, its change of velocity
        self.acceleration_list = self.acceleration.tolist()
        if self.prediction is None or self.window is None:
            return
        rows = zip(*self.prediction, self.acceleration_list, gained.tolist())
        if self.step is None:  # semi-implicit Euler
            rows = [predicted_of(p, w, g, dt, j in held) for j, (p, w, _, g) in enumerate(rows)]
        else:
            rows = [stepped_of(p, w, a, g, dt, j in held) for j, (p, w, a, g) in enumerate(rows)]
        self.prediction = ([p for p, _ in rows], [w for _, w in rows])
        self.since += 1

    def _sample(self, previous, tau, brakes):
        """One sample of the model from ``previous`` as ``step`` takes it (the native plant's own
        integration: stick-slip friction exact, stiff damping implicit): its displacement beyond
        the reading's velocity and its change of velocity, or None if it fails."""
        q, qd = previous
        try:
            q1, qd1 = self.step(q, qd, np.asarray(tau, dtype=float), tuple(bool(b) for b in brakes))
            beyond = np.asarray(q1, dtype=float) - q - self.dt * qd
            gained = np.asarray(qd1, dtype=float) - qd
        except (ValueError, ArithmeticError, np.linalg.LinAlgError):
            return None
        return (beyond, gained) if np.all(np.isfinite(beyond)) and np.all(np.isfinite(gained)) else None

    def _accelerations(self, q, qd, u, held):
        """The model's joint accelerations (its Coulomb friction included), or None if it fails.

        Coulomb friction with stiction: a joint nearly still (below ``STICK_SPEED``) whose
        friction can hold the force on it is held like a braked one; the others feel the
        friction against their motion. (A smooth friction law would be too stiff for a 2 ms step.)
        """
        if held:
            qd = qd.copy()
            qd[list(held)] = 0.0
        try:
            if self.coulomb is None:
                return self._forward(q, qd, u, held)
            moving = np.abs(qd) > STICK_SPEED
            friction = np.where(moving, -self.coulomb * np.sign(qd), 0.0)
            candidates = [j for j in range(self.arm.n) if self.coulomb[j] > 0 and not moving[j] and j not in held]
            if candidates:
                trial = tuple(sorted(set(held) | set(candidates)))
                qdd = self._forward(q, qd, u + friction, trial)
                reaction = self.arm.mass_matrix(q) @ qdd + self.arm.bias(q, qd) - (u + friction)
                stuck = [j for j in candidates if abs(reaction[j]) <= self.coulomb[j]]
                for j in candidates:
                    if j not in stuck:  # breaks away: friction against the force that moves it
                        friction[j] = self.coulomb[j] * np.sign(reaction[j])
                held = tuple(sorted(set(held) | set(stuck)))
            return self._forward(q, qd, u + friction, held)
        except (ValueError, ArithmeticError, np.linalg.LinAlgError):
            return None

    def _forward(self, q, qd, u, held):
        """The model's accelerations over the next sample: the arm's forward dynamics, or with stiff
        damping the mean acceleration of one step implicit in it (``implicit_damping_step``)."""
        if self.damping is None:
            return self.arm.forward_dynamics(q, qd, u, held)
        q, qd = np.asarray(q, dtype=float), np.asarray(qd, dtype=float)
        _, after = implicit_damping_step(self.arm, q, qd, self.dt, held, lambda _: u, self.damping)
        return (after - qd) / self.dt


class Supervisor:
    """Watches one run sample by sample (see the module docstring) through its monitors:
    :class:`ReadingChecks`, :class:`BrakeCreep`, :class:`ModelPrediction`, :class:`Saturation`
    and :class:`SingularCrossing`. Not thread-safe: one per run.

    Parameters
    ----------
    arm : Arm
        The controller's model (limits, dynamics for the prediction).
    dt : float
        Sample period [s].
    supervision : Supervision
        Thresholds.
    step : callable, optional
        ``step(q, qd, tau, brakes) -> (q, qd)``: one sample of the model from a reading, as the
        plant integrates it (:func:`passivearm.sim.model_step`). Without it the prediction takes
        the model's forward dynamics at the reading for the whole sample, which does not resolve
        dry friction that sticks within a sample on a light joint.
    """

    def __init__(self, arm: Arm, dt: float, supervision: Supervision | None = None, *, step=None):
        if step is not None and not callable(step):
            raise ConfigurationError(f"step must be callable, step(q, qd, tau, brakes) -> (q, qd); got {step!r}")
        supervision = Supervision() if supervision is None else supervision
        _checks.arm(arm)
        _checks.instance(supervision, Supervision, "supervision")
        dt = _checks.period(dt)
        self.arm, self.dt, self.config = arm, dt, supervision
        self._effort = arm.limits.effort[list(arm.active)]
        self.previous = None  # the last reading and velocity
        self.readings = ReadingChecks(arm, dt, supervision)
        self.brake_creep = BrakeCreep(arm.passive, supervision.brake_creep)
        self.model = ModelPrediction(arm, dt, supervision, step)
        self.saturation = Saturation(self._effort.tolist(), dt, supervision.saturation_time)
        self.crossing = SingularCrossing(supervision.crossing)

    def _fault(self, t, kind, joint, value, *numbers) -> FaultRecord:
        """The record of a fault the monitors found, worded by :func:`fault_detail`."""
        detail = fault_detail(kind, self.arm, self.config, joint, value, *numbers)
        return FaultRecord(float(t), kind, None if joint is None else self.arm.joints[joint], float(value), detail)

    def check_reading(self, t: float, q, qd, brakes) -> FaultRecord | None:
        """Checks of the readings at ``t`` (before the controller runs).

        Parameters
        ----------
        t : float
            [s].
        q, qd : (n,) array_like
            Readings [rad or m] and velocities.
        brakes : sequence of bool
            The brakes commanded.

        Returns
        -------
        FaultRecord or None
        """
        q, qd = np.asarray(q, dtype=float), np.asarray(qd, dtype=float)
        found = self.readings.check(q, qd, self.previous, self.model.acceleration_list)
        if found is not None:
            return self._fault(t, *found)
        fault = self._check_brakes(t, q, brakes) or self._check_model(t, q, qd)
        self.previous = (q.copy(), qd.copy())
        return fault

    def _check_brakes(self, t, q, brakes):
        moved = self.brake_creep.check(q, brakes)
        if moved is None:
            return None
        return self._fault(t, "braked joint moved", *moved)

    def _check_model(self, t, q, qd):
        off = self.model.check(q, qd)
        if off is None:
            return None
        j, distance, seconds, predicted = off
        return self._fault(t, "model mismatch", j, distance, q[j], seconds, predicted)

    def advance_model(self, tau, brakes) -> None:
        """Move the model's predictions one sample on with the torques commanded (call after the
        step; :meth:`ModelPrediction.advance`). A reading that stays where the commanded torques
        would move the model, or that moves where they would not, separates from the prediction.

        Parameters
        ----------
        tau : (r,) array_like
            The torques commanded [N m or N].
        brakes : sequence of bool
            The brake command.
        """
        if self.previous is not None:
            self.model.advance(self.previous, tau, brakes)

    def check_command(self, t: float, tau, measure: float) -> FaultRecord | None:
        """Checks of the controller's output at ``t``: torques and the singularity measure.

        Parameters
        ----------
        t : float
            [s].
        tau : (r,) array_like
            [N m or N].
        measure : float
            The law's singularity measure.

        Returns
        -------
        FaultRecord or None
        """
        values = [float(v) for v in tau]
        if not math.isfinite(sum(values)):
            tau = np.asarray(values)
            bad = np.flatnonzero(~np.isfinite(tau))
            return self._fault(t, "non-finite torque", self.arm.active[int(bad[0])], tau[bad[0]])
        k = self.saturation.check(values)
        if k is not None:
            return self._fault(t, "torque saturated", self.arm.active[k], self.saturation.saturated, self._effort[k])
        previous = self.crossing.check(measure)
        if previous is not None:
            return self._fault(t, "singular point crossed", None, measure, previous)
        return None

    def reset_phase(self) -> None:
        """At a mode switch the measure of a new controlled set starts afresh."""
        self.crossing.reset()
        self.saturation.reset()
