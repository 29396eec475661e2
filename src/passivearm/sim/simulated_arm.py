"""The simulator behind the hardware interface: one :class:`~passivearm.sim.protocols.ArmIO`
that is everything :func:`~passivearm.sim.simulate` takes (plant, sensors, actuator, seed, faults).

:func:`~passivearm.sim.simulate` drives the sample cycle over this object, and
:func:`passivearm.safety.run_loop` drives the same cycle over it or over a real arm's drivers: the
controller, the supervisor and the order of every call are the ones that will run on the arm.
"""

from __future__ import annotations

import math

import numpy as np

from .. import _checks
from .._defaults import DEFAULT_DT
from ..errors import ConfigurationError
from .faults import FaultSchedule
from .protocols import ArmIO, Plant
from .sensors import IDEAL_ACTUATOR, IDEAL_SENSORS, Sensing
from .stops import ArmStopped, StopKind

#: Relative slack on the limits before a run is stopped (round-off at a limit is not a violation).
LIMIT_SLACK = 1e-9


class SimulatedArm(ArmIO):
    """A plant with its sensors, motors, brakes and faults on a simulated clock.

    ``read`` gives the encoders through the sensor model and the sensor faults (a joint with a
    compliant drive is read on its motor); ``write_torques`` puts the command through the
    actuator model (DAC, noise, ripple, saturation), the motors' effort and the motor faults;
    ``set_brakes`` through the brake faults, and a slipping brake holds at most its holding torque.
    ``wait_until(t)`` integrates the plant to ``t`` with the torque held (zero-order hold; with a
    computation delay the previous torque holds for ``delay * dt`` first), so the loop runs as
    fast as the computer allows and exactly as on the real clock. It raises
    :class:`~passivearm.sim.stops.ArmStopped` when the true state leaves the arm's position or
    velocity limits or stops being finite.

    Parameters
    ----------
    plant : Plant
        :func:`~passivearm.sim.make_plant`.
    q0, qd0 : (n,) array_like
        Initial state [rad, rad/s] (default at rest).
    dt : float
        The sample period [s] (the loop's).
    sensors, actuator : SensorModel, ActuatorModel
        As for :func:`~passivearm.sim.simulate` (default ideal).
    seed : int or None
        Seed of the sensor and actuator noise.
    faults : sequence of Fault or str
        Faults to inject (:mod:`passivearm.sim.faults`).
    brakes : sequence of bool or None
        The brakes at the start (default every brake engaged, as an arm is at power-up).
    model : Arm or None
        The controller's model, which a velocity observer in ``sensors`` predicts with (default
        the plant's own arm).

    Attributes
    ----------
    state : PlantState
        The true state now.
    command, brakes : tuple of bool
        The brake command and what the brakes do (a stuck brake differs).
    intended, applied : list of float
        The torque after the actuator model and the effort limits, and what the motors give
        (after motor faults) [N m or N].
    """

    #: Its clock is the simulation's (no watchdog on the computer's clock).
    simulated = True

    def __init__(self, plant, q0, qd0=None, *, dt: float = DEFAULT_DT, sensors=IDEAL_SENSORS, actuator=IDEAL_ACTUATOR,
                 seed=None, faults=(), brakes=None, model=None):
        if not _checks.conforms(plant, Plant):
            raise ConfigurationError(f"plant must be a passivearm plant (make_plant), got {type(plant).__name__}")
        arm = plant.arm
        self.plant, self.arm = plant, arm
        self.dt = _checks.period(dt)
        q0 = _checks.start(arm, q0)
        qd0 = np.zeros(arm.n) if qd0 is None else _checks.vector(qd0, arm.n, "qd0")
        limits = arm.limits
        if actuator.delay and plant.engine != "native":
            raise ConfigurationError("a computation delay (ActuatorModel.delay) needs the native engine")
        self.sensing = Sensing(sensors, actuator, arm.n, self.dt, seed, model or arm)
        self.faults = FaultSchedule(faults, arm)
        self._faulty, self._ideal = bool(self.faults), actuator.ideal
        self._active = list(arm.active)
        self._effort = limits.effort[self._active].tolist()
        self._clamp = any(math.isfinite(e) for e in self._effort)
        self._ripple = actuator.ripple > 0.0  # the motors' angles are read for the ripple only
        self._delay = float(actuator.delay) * self.dt
        self._lower, self._upper, self._velocity = limits.lower.tolist(), limits.upper.tolist(), limits.velocity.tolist()
        self._fastest = [top * (1.0 + LIMIT_SLACK) for top in self._velocity]
        self._watch = any(math.isfinite(v) for v in self._lower + self._upper + self._velocity)
        self.command = tuple(True for _ in arm.passive) if brakes is None else tuple(bool(b) for b in brakes)
        self.brakes = self.faults.brakes(0.0, self.command)
        self._holding = self.faults.holding(0.0)
        plant.set_holding_torques(self._holding)
        self.state = plant.reset(q0, qd0, self.brakes)
        self.intended = self.applied = self._previous = [0.0] * arm.r
        self._before = self.state
        self.samples = 0  # the clock is samples * dt: no drift over a long run
        self._stopped = False  # emergency_stop() latched

    @property
    def tau(self) -> list:
        """What the motors give now [N m or N] (``applied``)."""
        return self.applied

    @property
    def clock(self) -> float:
        """The simulated time [s]."""
        return self.samples * self.dt

    def read(self):
        return self.sensing.measure(*self.plant.readings(self.state), self.clock, self.faults)

    def write_torques(self, tau) -> None:
        tau = [0.0] * self.arm.r if self._stopped else [float(v) for v in tau]
        sensing = self.sensing
        if sensing.observer is not None:  # the observer predicts with the command the motors were given
            sensing.hold(self._clamped(tau), self.command)
        intended = tau if self._ideal else sensing.actuate(tau, self.state.q[self._active] if self._ripple else None)
        self.intended = self._clamped(intended) if self._clamp else list(intended)
        if self._faulty:
            t = self.clock
            self.applied = self.faults.torques(t, self.intended)
            self._switch(self.faults.brakes(t, self.command))  # a brake fault acts from its time on
        else:
            self.applied = self.intended

    def set_brakes(self, engaged) -> None:
        self.command = (True,) * len(self.arm.passive) if self._stopped else tuple(bool(b) for b in engaged)
        self._switch(self.faults.brakes(self.clock, self.command))

    def now(self) -> float:
        return self.clock

    def emergency_stop(self) -> None:
        """Zero torque and every brake engaged, latched for the rest of the run (what a drive's
        safe-torque-off and the brakes' relay do: a command that arrives after it is not obeyed)."""
        self._stopped = True
        self.write_torques([0.0] * self.arm.r)
        self.set_brakes((True,) * len(self.arm.passive))

    def wait_until(self, t: float) -> None:
        dt = self.dt
        while (self.samples + 0.5) * dt < t:
            self._advance()

    def _clamped(self, tau) -> list:
        return [min(max(float(v), -e), e) for v, e in zip(tau, self._effort)]

    def _switch(self, actual: tuple) -> None:
        holding = self.faults.holding(self.clock)
        if holding != self._holding:  # a brake starts to slip: the plant learns its holding torque once
            self.plant.set_holding_torques(holding)
            self._holding = holding
            self.state = self.plant.switch_brakes(self.state, actual)
        elif actual != self.brakes:
            self.state = self.plant.switch_brakes(self.state, actual)
        self.brakes = actual

    def _advance(self) -> None:
        """One sample of the plant with the torque held (the previous one for the delay first)."""
        state, t = self.state, self.clock
        try:
            if self._delay:
                state = self.plant.advance(state, self._previous, self._delay, self.brakes)
                after = self.plant.advance(state, self.applied, self.dt - self._delay, self.brakes)
            else:
                after = self.plant.advance(state, self.applied, self.dt, self.brakes)
            q, qd = after.q.tolist(), after.qd.tolist()
            finite = math.isfinite(sum(q) + sum(qd))
        except (ValueError, OverflowError, ArithmeticError):  # math.cos(inf) and kin: the state blew up
            finite = False
        if not finite:
            raise ArmStopped(StopKind.DIVERGED, f"the motion diverged after t = {t:.3f} s from q = "
                                                f"{np.round(self.state.q, 4).tolist()} rad ({self._why_diverged()})")
        self._previous = self.applied
        self._before, self.state = self.state, after  # the state before: what a divergence report starts from
        self.samples += 1
        if self._watch:
            self._check_limits(q, qd)

    def _stiff(self, state) -> str | None:
        return stiff_note(self.plant, state, self.dt)

    def _why_diverged(self) -> str:
        return self._stiff(self.state) or "no torque limit?"

    def _check_limits(self, q: list, qd: list) -> None:
        """Stop when the true state is outside the position or velocity limits (with :data:`LIMIT_SLACK`);
        a state that got there because the integration is unstable is a divergence, said so."""
        try:
            self._check_bounds(q, qd)
        except ArmStopped as stop:
            stiff = self._stiff(self._before)
            if stiff is None:
                raise
            raise ArmStopped(StopKind.DIVERGED, f"the motion diverged after t = {self.clock - self.dt:.3f} s from q = "
                                                f"{np.round(self._before.q, 4).tolist()} rad ({stiff})") from stop

    def _check_bounds(self, q: list, qd: list) -> None:
        if not (any(x < lo or x > hi for x, lo, hi in zip(q, self._lower, self._upper))
                or any(abs(v) > top for v, top in zip(qd, self._fastest))):
            return  # inside every limit (the slack below only lets more through); NaN is the plant's to find
        t = self.clock
        for j, (x, lo, hi) in enumerate(zip(q, self._lower, self._upper)):
            slack = LIMIT_SLACK * max(1.0, abs(x))
            if x < lo - slack or x > hi + slack:
                raise ArmStopped(StopKind.LIMIT, limit_reason(self.arm, j, x, False, t))
        for j, (v, top) in enumerate(zip(qd, self._velocity)):
            if abs(v) > top * (1.0 + LIMIT_SLACK):
                raise ArmStopped(StopKind.LIMIT, limit_reason(self.arm, j, v, True, t))


def limit_reason(arm, j: int, value: float, velocity: bool, t: float) -> str:
    """What a run stopped at a limit says: joint ``j`` of ``arm`` at ``value`` [rad, m or per s]
    outside its position limits (or over its velocity limit) at ``t`` [s]."""
    name, limits = arm.joints[j], arm.limits
    if velocity:
        return (f"joint {name} exceeded its velocity limit {limits.velocity[j]:.4g} at t = {t:.3f} s "
                f"(qd = {value:.4g})")
    return (f"joint {name} left its position limits [{limits.lower[j]:.4g}, {limits.upper[j]:.4g}] at t = {t:.3f} s "
            f"(q = {value:.4g})")


def stiff_note(plant, state, dt: float) -> str | None:
    """Why the integration cannot be trusted at ``state``, in numbers, or None: a friction whose
    time constant is below twice the integration step (RK4 is stable up to 2.8 steps a decay)."""
    try:
        j, tau, step = plant.stiffest(state, dt)
    except (ValueError, ArithmeticError, np.linalg.LinAlgError):
        return None
    if not tau < 2.0 * step:
        return None
    return (f"the stiffest joint is {plant.arm.joints[j]}: its friction's time constant {tau:.3g} s is below twice "
            f"the integration step {step:.3g} s; integrate with a smaller step (make_plant(substeps=) or "
            f"integration_step=) or check that link's inertia in the file")
