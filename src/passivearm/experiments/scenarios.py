"""The seed's experiments as data: set-ups of section 5 and the ideal/realistic variants."""

from __future__ import annotations

import dataclasses
import math
import pathlib

import numpy as np

from .. import _checks
from .._defaults import DEFAULT_DT
from .._words import START_XY as START_XY  # the seed's start posture for the Cartesian experiments (section 5.2) [m]
from ..analysis.metrics import FINAL_WINDOW, max_deviation, step_metrics, tracking_metrics
from ..control import OperationalController, triple_pole_gains
from ..errors import ConfigurationError, UnreachableError
from ..models.two_link import TwoLinkArm
from ..plan import Step, Triangle, inverse_kinematics
from ..sim import (
    ARCMIN,
    IDEAL_ACTUATOR,
    IDEAL_SENSORS,
    OBSERVER_SENSORS,
    REALISTIC_ACTUATOR,
    REALISTIC_PASSIVE_COULOMB,
    REALISTIC_SENSORS,
    ActuatorModel,
    Drive,
    Phase,
    SensorModel,
    SimulationResult,
    StickSlip,
    make_plant,
    simulate,
)
from ..sim.loop import DEFAULT_SUPERVISION

#: Default pole magnitude of the triple pole [1/s] (the seed does not give its value).
DEFAULT_LAMBDA = 10.0
DT = DEFAULT_DT
#: The seed's runs stop (brakes on) when |singularity measure| falls below this: near a dynamic
#: singular point the torque grows like 1 / measure, long before the law becomes undefined.
SINGULARITY_GUARD = 0.02


@dataclasses.dataclass(frozen=True)
class Variant:
    """A named set of sensing/actuation assumptions with the plant's unmodelled friction.

    Attributes
    ----------
    name : str
    sensors : SensorModel
    actuator : ActuatorModel
    passive_coulomb : float
        Unmodelled Coulomb friction of the plant's passive joint [N m].
    effort : float
        The motor's torque limit in the plant [N m].
    stick_slip : tuple of (str, StickSlip)
        Friction that sticks, per joint name (:mod:`passivearm.sim.friction`); empty: none.
    drives : tuple of (str, float, float, float)
        Compliant drives ``(joint, stiffness [N m/rad], damping [N m s/rad], lost motion [rad])``
        (:mod:`passivearm.sim.drives`); the motor's inertia and friction are the arm's own for that
        joint (:meth:`Arm.without_motor`), moved behind the gear. Arms that cannot say which part
        is the motor keep the rigid joint.
    """

    name: str
    sensors: SensorModel
    actuator: ActuatorModel
    passive_coulomb: float
    #: The seed arm's motor limit [N m] in this variant: unlimited in the ideal one.
    effort: float = math.inf
    stick_slip: tuple = ()
    drives: tuple = ()

    def __post_init__(self):
        if not isinstance(self.name, str):
            raise TypeError(f"a variant's name is text, got {self.name!r}")
        _checks.instance(self.sensors, SensorModel, "sensors")
        _checks.instance(self.actuator, ActuatorModel, "actuator")
        object.__setattr__(self, "passive_coulomb",
                           _checks.finite_scalar(self.passive_coulomb, "passive_coulomb", nonnegative=True))
        object.__setattr__(self, "effort", _checks.finite_scalar(self.effort, "effort", positive=True, infinite=True))

    def plant(self, arm, engine: str = "native"):
        """This variant's plant of ``arm``: its unmodelled friction and compliant drives on the chosen engine
        (drives on the native engine only).

        Parameters
        ----------
        arm : Arm
            The true arm.
        engine : {"native", "mujoco"}

        Returns
        -------
        Plant
        """
        stick = {name: model for name, model in self.stick_slip if name in arm.joints} or None
        drives = {}
        for name, stiffness, damping, lost_motion in self.drives:
            split = arm.without_motor(name) if name in arm.joints and engine == "native" else None
            if split is not None:
                arm, inertia, friction = split
                drives[name] = Drive(stiffness=stiffness, motor_inertia=inertia, motor_damping=friction,
                                     damping=damping, lost_motion=lost_motion)
        return make_plant(arm, engine=engine, dt=DT, passive_coulomb=self.passive_coulomb, stick_slip=stick,
                          drives=drives or None)

    def seed_arm(self, payload: float = 0.0) -> TwoLinkArm:
        """The seed's arm (Table 1) with this variant's motor and a tip payload.

        Parameters
        ----------
        payload : float
            [kg].

        Returns
        -------
        TwoLinkArm
        """
        return TwoLinkArm(payload=payload, effort=self.effort)


IDEAL = Variant("ideal", IDEAL_SENSORS, IDEAL_ACTUATOR, 0.0)
REALISTIC = Variant("realistic", REALISTIC_SENSORS, REALISTIC_ACTUATOR, REALISTIC_PASSIVE_COULOMB,
                    REALISTIC_ACTUATOR.torque_limit)
#: The realistic variant with velocities from the model-based observer (:mod:`passivearm.sim.observer`).
OBSERVER = dataclasses.replace(REALISTIC, name="observer", sensors=OBSERVER_SENSORS)

#: The calibrated hardware scenario of the seed's arm: one set of physically plausible values,
#: each with its reasoning in :data:`HARDWARE_ASSUMPTIONS`. None of them was fitted to the
#: seed's figures; they are the values a designer would guess from the arm's parts.
HARDWARE_COUNTS = (200_000.0, 4000.0)
HARDWARE_SENSORS = SensorModel(counts_per_rev=HARDWARE_COUNTS, velocity="difference", velocity_cutoff_hz=40.0)
HARDWARE_ACTUATOR = ActuatorModel(torque_limit=20.0, torque_noise=0.02, dac_bits=12, ripple=0.05, ripple_cycles=400.0,
                                  delay=0.5)
HARDWARE_STICK_SLIP = (("phi", StickSlip(static=1.3, kinetic=1.0)), ("psi", StickSlip(static=0.015, kinetic=0.01)))
#: phi's harmonic drive: (joint, stiffness [N m/rad], damping [N m s/rad], lost motion [rad]).
HARDWARE_DRIVES = (("phi", 2.5e4, 5.0, 1.0 * ARCMIN),)
HARDWARE = Variant("hardware", HARDWARE_SENSORS, HARDWARE_ACTUATOR, 0.0, 20.0, HARDWARE_STICK_SLIP, HARDWARE_DRIVES)
#: Each hardware value and why (the guide and the report print these).
HARDWARE_ASSUMPTIONS = {
    "active encoder": "500 lines x 4 (quadrature) on the motor behind the 1:100 harmonic drive: 200 000 counts/rev at "
                      "the joint (a typical incremental encoder of a 1990 servo motor; assumption)",
    "passive encoder": "1000 lines x 4 = 4000 counts/rev on psi (assumption: the seed gives no resolution; one count "
                       "moves the tip by about 0.47 mm)",
    "velocity": "backward difference of the counts, low-passed at 40 Hz, as the realistic variant",
    "harmonic drive": "phi's motor (the seed's J_M = 0.24 kg m^2 and D1 = 2.2 N m s/rad) behind a gear of stiffness "
                      "2.5e4 N m/rad (a size-20 harmonic drive's low-torque stiffness; assumption), damping 5 N m s/rad "
                      "(about 3 % of critical; assumption) and 1 arcminute of lost motion (the catalogue's hysteresis "
                      "loss); the encoder reads the motor",
    "active friction": "stick-slip on phi's motor, breakaway 1.3 N m, sliding 1.0 N m, on top of D1 (a ratio-100 "
                       "harmonic drive with a brushed motor: a few percent of its rated torque; assumption)",
    "passive friction": "stick-slip on psi, breakaway 0.015 N m, sliding 0.01 N m (bearing and released-brake drag; "
                        "above 0.03 N m the x step meets a dynamic singular point, which bounds it)",
    "torque ripple": "0.05 N m at 400 periods per joint revolution (an 8-pole brushed motor behind 1:100; assumption)",
    "DAC": "12 bits over +-20 N m (steps of 0.0098 N m), the converters of the time",
    "delay": "half a sample (1 ms): eq. (14) on the seed's i80386 + 80387 takes a good part of the 2 ms period",
    "torque noise": "0.02 N m white per sample, as the realistic variant",
}
VARIANTS = {"ideal": IDEAL, "realistic": REALISTIC, "observer": OBSERVER, "hardware": HARDWARE}
#: The variants whose runs the compiled engines take (the hardware scenario's drives and stick-slip
#: friction keep the Python cycle).
COMPILED_VARIANTS = ("ideal", "realistic", "observer")


def _scenario_numbers(**numbers) -> None:
    """A scenario's times and gains: finite and positive (a payload, non-negative)."""
    for name, value in numbers.items():
        _checks.finite_scalar(value, name, nonnegative=name in ("payload", "hold"), positive=name not in ("payload", "hold"))
        if name in ("duration", "track_time") and value < DEFAULT_DT:
            raise ConfigurationError(f"{name} must be at least one sample ({DEFAULT_DT} s), got {value}")


def variant_for(arm, variant: Variant) -> Variant:
    """``variant`` sized for ``arm``: the realistic encoders per joint (active joints as the seed's
    phi, passive joints as its psi), the motors limited by the arm's own efforts (not the seed's
    20 N m), a DAC over the largest of them; ideal stays ideal.

    Parameters
    ----------
    arm : Arm
    variant : Variant

    Returns
    -------
    Variant
    """
    _checks.arm(arm)
    _checks.instance(variant, Variant, "variant")
    counts = variant.sensors.counts_per_rev
    if counts is None or len(counts) == arm.n:
        return variant
    active, passive = counts
    per_joint = tuple(passive if i in arm.passive else active for i in range(arm.n))
    # The variant's torque limit (and DAC scale) is the seed's 20 N m motor: another arm's motors
    # are limited by its own efforts (the loop and the plant clamp there); a DAC spans the largest.
    actuator = variant.actuator
    efforts = [e for e in arm.limits.effort[list(arm.active)].tolist() if math.isfinite(e)]
    dac = {"dac_bits": None, "dac_range": None}
    if actuator.dac_bits is not None and efforts:
        dac = {"dac_bits": actuator.dac_bits, "dac_range": max(efforts)}
    actuator = dataclasses.replace(actuator, torque_limit=None, **dac)
    return dataclasses.replace(variant, sensors=dataclasses.replace(variant.sensors, counts_per_rev=per_joint),
                               actuator=actuator, effort=math.inf)


@dataclasses.dataclass(frozen=True)
class ScenarioRun:
    """One scenario's run and what it shows.

    Attributes
    ----------
    label : str
    controlled, compensating : str
    result : SimulationResult
    metrics : StepMetrics or TrackingMetrics
    compensating_deviation : float or None
        For runs with an unmodelled payload: largest deviation [m] of the compensating coordinate
        from its pre-simulation with the controller's own model (the seed's section 5.4).
    predicted : SimulationResult or None
        That pre-simulation (the same run on the controller's model).
    """

    label: str
    controlled: str
    compensating: str
    result: SimulationResult
    metrics: object
    compensating_deviation: float | None = None
    predicted: SimulationResult | None = None

    @property
    def controlled_deviation(self) -> float | None:
        """Largest deviation [m] of the controlled coordinate from the pre-simulation: the extra transient."""
        if self.predicted is None:
            return None
        return max_deviation(self.result.coordinate(self.controlled), self.predicted.coordinate(self.controlled))

    def summary(self) -> list[str]:
        """The run in lines for people: samples, start, why it stopped (if it did), its metrics, and
        with an unmodelled payload how far it leaves the model's response (seed section 5.4).

        Returns
        -------
        list of str
        """
        result = self.result
        q0 = result.q[0]
        lines = [f"{self.label}: {len(result.t) - 1} samples of {result.dt * 1e3:g} ms, {self.controlled} controlled, "
                 f"{self.compensating} compensating",
                 f"  start x = {result.coordinates['x'][0]:.3f} m, y = {result.coordinates['y'][0]:.3f} m at rest, "
                 f"elbow {'down' if q0[1] > 0 else 'up'} (phi = {q0[0]:+.4f}, psi = {q0[1]:+.4f} rad)"]
        if result.stopped:
            lines.append(f"STOPPED: {result.stopped}")
        if self.metrics is not None:
            for key, value in self.metrics.as_dict().items():
                unit = METRIC_UNITS.get(key, "")
                lines.append(f"  {key:>16}: {value:.6g} {unit}" if value is not None else f"  {key:>16}: never")
        if self.predicted is not None and self.metrics is not None:
            nominal = step_metrics(self.predicted, self.controlled, float(result.reference[self.controlled][0]))
            lines.append(f"  the unmodelled payload enlarges the transient: {self.controlled} leaves the model's "
                         f"response by up to {self.controlled_deviation * 1e3:.3f} mm; overshoot "
                         f"{self.metrics.overshoot * 1e3:.3f} mm against {nominal.overshoot * 1e3:.3f} mm without it")
        if self.compensating_deviation is not None:
            lines.append(f"  compensating {self.compensating} deviates from its pre-simulation by up to "
                         f"{self.compensating_deviation * 1e3:.3f} mm (the unmodelled payload, seed section 5.4)")
        return lines

    def write(self, out, figure: str = "run.png", *, gif: bool = False) -> list:
        """Write the run into the folder ``out``: ``trajectory.csv``, the response as ``figure`` and
        with ``gif`` an animation, ``motion.gif``.

        Parameters
        ----------
        out : str or pathlib.Path
            An existing folder.
        figure : str
            The response figure's file name.
        gif : bool
            Also write the animation.

        Returns
        -------
        list of pathlib.Path
            The files written.
        """
        from ..viz import animate, save, step_figure

        out = pathlib.Path(out)
        written = [self.result.to_csv(out / "trajectory.csv"),
                   save(step_figure(self.result, self.controlled, self.compensating, title=self.label), out / figure)]
        if gif:
            written.append(animate(TwoLinkArm(), self.result, out / "motion.gif", title=self.label))
        return written


#: Units of the step and tracking metrics, for people.
METRIC_UNITS = {"final_error": "m", "settling_time": "s", "overshoot": "m", "max_abs_torque": "N m", "rms_error": "m",
                "max_error": "m"}


def other(name: str) -> str:
    """The compensating Cartesian coordinate of the 2-DOF arm."""
    if name not in ("x", "y"):
        raise ConfigurationError(f"the seed's experiments control 'x' or 'y', got {name!r}")
    return "y" if name == "x" else "x"


def seed_start(arm: TwoLinkArm, elbow: str = "down"):
    """Joint positions of the seed's start posture x = 0.4 m, y = 0.

    Parameters
    ----------
    arm : TwoLinkArm
    elbow : {"down", "up"}

    Returns
    -------
    (2,) ndarray
        [rad].
    """
    _checks.arm(arm)
    return inverse_kinematics(arm, START_XY, elbow=elbow)


def _check_target(arm: TwoLinkArm, controlled: str, target: float) -> float:
    target = _checks.finite_scalar(target, "target")
    if abs(target) >= 2.0 * arm.L:
        raise UnreachableError(f"target {controlled} = {target:g} m is outside the workspace (|{controlled}| < {2 * arm.L:g} m)")
    return target


def _run(controlled, reference, *, duration, lam, payload, variant, engine, elbow, seed, label, scale=1.0, faults=(),
         progress=None, supervision=DEFAULT_SUPERVISION):
    model = variant.seed_arm()
    plant_arm = variant.seed_arm(payload).scaled(scale) if scale != 1.0 else variant.seed_arm(payload)
    q0 = seed_start(model, elbow)
    controller = OperationalController(model, (controlled,), reference, triple_pole_gains(lam), dt=DT,
                                       torque_limit=variant.actuator.torque_limit, tol=SINGULARITY_GUARD)
    plant = variant.plant(plant_arm, engine)
    phase = Phase(duration, controller, (False,), f"{controlled} controlled")
    return simulate(plant, [phase], q0, dt=DT, sensors=variant.sensors, actuator=variant.actuator, seed=seed,
                    faults=faults, progress=progress, supervision=supervision)


def step_scenario(controlled: str, target: float, *, duration: float = 3.0, lam: float = DEFAULT_LAMBDA,
                  payload: float = 0.0, scale: float = 1.0, variant: Variant = IDEAL, engine: str = "native",
                  elbow: str = "down", seed: int = 0, faults=(), progress=None,
                  supervision=DEFAULT_SUPERVISION, window: float = FINAL_WINDOW) -> ScenarioRun:
    """The seed's Fig. 5 (and section 5.4 with ``payload``): a step of one Cartesian coordinate from rest at x = 0.4 m, y = 0.

    ``payload`` [kg] and ``scale`` (masses, inertia and friction of the plant times this) make the
    simulated arm differ from the controller's model, Table 1. ``faults`` are injected into the
    run (:mod:`passivearm.sim.faults`).

    Parameters
    ----------
    controlled : {"x", "y"}
        The controlled coordinate (the other compensates).
    target : float
        Its set-point [m].
    duration : float
        Length of the run [s].
    lam : float
        Triple pole of the PID loop [1/s].
    variant : Variant
        Sensing and actuation assumptions (``IDEAL`` or ``REALISTIC``).
    engine : {"native", "mujoco"}
        The simulator.
    elbow : {"down", "up"}
        The start posture's branch.
    seed : int
        Seed of the sensor and actuator noise.
    payload : float
        Unmodelled tip mass of the plant [kg].
    scale : float
        Plant masses, inertia and friction times this.
    faults : sequence of Fault
        Injected into the run (:mod:`passivearm.sim.faults`).
    progress : callable, optional
        ``progress(done, total)`` in samples.
    supervision : Supervision or None
        The supervisor's thresholds (default on); None runs unsupervised, which lets the compiled
        engine take the run (:mod:`passivearm.sim.compiled`).

    window : float
        The final window the error after convergence is averaged over [s].

    Returns
    -------
    ScenarioRun
    """
    _scenario_numbers(duration=duration, lam=lam, payload=payload, scale=scale, window=window)
    compensating = other(controlled)
    target = _check_target(TwoLinkArm(), controlled, target)
    if not (math.isfinite(scale) and scale > 0):
        raise ConfigurationError(f"scale must be a positive number, got {scale}")
    kwargs = dict(duration=duration, lam=lam, variant=variant, engine=engine, elbow=elbow, seed=seed, supervision=supervision,
                  label=f"step {controlled}")
    result = _run(controlled, Step([target]), payload=payload, scale=scale, faults=faults, progress=progress, **kwargs)
    deviation, predicted = None, None
    if payload or scale != 1.0:
        predicted = _run(controlled, Step([target]), payload=0.0, **kwargs)
        deviation = max_deviation(result.coordinate(compensating), predicted.coordinate(compensating))
    metrics = step_metrics(result, controlled, target, window=window) if not result.stopped else None
    return ScenarioRun(f"step {controlled} -> {target:g} m", controlled, compensating, result, metrics, deviation,
                       predicted)


def track_scenario(controlled: str, *, amplitude: float = 0.05, rise: float = 1.0, duration: float = 3.0,
                   lam: float = DEFAULT_LAMBDA, payload: float = 0.0, variant: Variant = IDEAL, engine: str = "native",
                   elbow: str = "down", seed: int = 0, faults=(), progress=None,
                   supervision=DEFAULT_SUPERVISION) -> ScenarioRun:
    """The seed's Fig. 6: the controlled coordinate rises at constant velocity for ``rise`` seconds, then returns.

    Parameters
    ----------
    controlled : {"x", "y"}
        The controlled coordinate.
    amplitude : float
        Height of the triangle [m].
    rise : float
        Time to its top [s].
    duration : float
        Length of the run [s].
    lam : float
        Triple pole of the PID loop [1/s].
    variant : Variant
        Sensing and actuation assumptions (``IDEAL`` or ``REALISTIC``).
    engine : {"native", "mujoco"}
        The simulator.
    elbow : {"down", "up"}
        The start posture's branch.
    seed : int
        Seed of the sensor and actuator noise.
    payload : float
        Unmodelled tip mass of the plant [kg].
    faults : sequence of Fault
        Injected into the run (:mod:`passivearm.sim.faults`).
    progress : callable, optional
        ``progress(done, total)`` in samples.
    supervision : Supervision or None
        The supervisor's thresholds (default on); None runs unsupervised, which lets the compiled
        engine take the run (:mod:`passivearm.sim.compiled`).

    Returns
    -------
    ScenarioRun
    """
    _scenario_numbers(duration=duration, lam=lam, payload=payload, amplitude=amplitude, rise=rise)
    compensating = other(controlled)
    start = START_XY[0] if controlled == "x" else START_XY[1]
    _check_target(TwoLinkArm(), controlled, start + amplitude)
    reference = Triangle([start], [amplitude / rise], rise, t0=0.2)
    result = _run(controlled, reference, duration=duration, lam=lam, payload=payload, variant=variant,
                  engine=engine, elbow=elbow, seed=seed, label=f"track {controlled}", faults=faults, progress=progress,
                  supervision=supervision)
    metrics = tracking_metrics(result, controlled) if not result.stopped else None
    return ScenarioRun(f"triangle tracking of {controlled}", controlled, compensating, result, metrics)


def ramp_scenario(*, speed: float = 0.1, accel_time: float = 0.3, track_time: float = 1.2, lam: float = DEFAULT_LAMBDA,
                  variant: Variant = IDEAL, engine: str = "native", elbow: str = "down", seed: int = 0) -> ScenarioRun:
    """The seed's Fig. 7: y rises at constant velocity; the initial acceleration is done with the
    passive joint braked (phi is ramped to the speed that gives the tip ``speed`` in y), then the
    brake is released and y tracks the ramp through dynamic coupling.

    Parameters
    ----------
    speed : float
        Tip velocity in y [m/s].
    accel_time : float
        Length of the braked acceleration [s].
    track_time : float
        Length of the tracking after the release [s].
    lam : float
        Triple pole of the PID loop [1/s].
    variant : Variant
        Sensing and actuation assumptions (``IDEAL`` or ``REALISTIC``).
    engine : {"native", "mujoco"}
        The simulator.
    elbow : {"down", "up"}
        The start posture's branch.
    seed : int
        Seed of the sensor and actuator noise.

    Returns
    -------
    ScenarioRun
    """
    _scenario_numbers(speed=speed, accel_time=accel_time, track_time=track_time, lam=lam)
    from ..control import BrakeLockedController
    from ..plan import Ramp, VelocityRamp

    model = variant.seed_arm()
    q0 = seed_start(model, elbow)
    L = model.L

    def dy_dphi(phi):  # with psi held, y = L sin(phi) + L sin(phi + psi0)
        return L * (math.cos(phi) + math.cos(phi + q0[1]))

    omega = speed / dy_dphi(q0[0])
    for _ in range(50):  # the phi speed that gives the tip y speed at the moment of release
        ramp = VelocityRamp([q0[0]], [omega], accel_time)
        omega = speed / dy_dphi(ramp.at(accel_time)[0][0])
    ramp = VelocityRamp([q0[0]], [omega], accel_time)
    phi_release = ramp.at(accel_time)[0][0]
    y_release = L * (math.sin(phi_release) + math.sin(phi_release + q0[1]))
    gains = triple_pole_gains(lam)
    limit = variant.actuator.torque_limit
    accelerate = BrakeLockedController(model, ramp, gains, dt=DT, torque_limit=limit)
    track = OperationalController(model, ("y",), Ramp([y_release], [speed], t0=accel_time), gains, dt=DT,
                                  torque_limit=limit, tol=SINGULARITY_GUARD)
    plant = variant.plant(model, engine)
    phases = [Phase(accel_time, accelerate, (True,), "psi braked: initial acceleration"),
              Phase(track_time, track, (False,), "released: y tracks the ramp")]
    result = simulate(plant, phases, q0, dt=DT, sensors=variant.sensors, actuator=variant.actuator, seed=seed)
    metrics = tracking_metrics(result, "y", start_time=accel_time) if "y" in result.reference else None
    return ScenarioRun(f"constant-velocity y, {speed:g} m/s", "y", "x", result, metrics)


def coupling_summary(x: float = START_XY[0], y: float = START_XY[1], *, elbow: str = "down", payload: float = 0.0,
                     acceleration: float = 1.0) -> list[str]:
    """The seed arm at rest with its tip at (``x``, ``y``), in lines for people: its posture, and for
    y and x controlled the coupling torque that gives the controlled coordinate ``acceleration``
    [m/s^2] (the seed's eq. 14) and the singularity measure (det M2 H1, section 4).

    Parameters
    ----------
    x, y : float
        The tip [m] (default the seed's start, x = 0.4 m, y = 0).
    elbow : {"down", "up"}
        The posture's elbow.
    payload : float
        Tip payload [kg].
    acceleration : float
        The controlled coordinate's desired acceleration [m/s^2].

    Returns
    -------
    list of str
    """
    from ..coupling import coupling_torque, dynamic_singularity

    arm = TwoLinkArm(payload=payload)
    q = inverse_kinematics(arm, (x, y), elbow=elbow)
    acceleration = _checks.finite_scalar(acceleration, "acceleration")
    lines = [f"seed arm (Table 1), payload {arm.payload:g} kg, at x = {x:g} m, y = {y:g} m, at rest",
             f"elbow {elbow}: phi = {q[0]:+.6f} rad, psi = {q[1]:+.6f} rad",
             f"{'controlled':>10}  {f'tau for {acceleration:g} m/s^2 [N m]':>22}  {'singularity measure':>20}"]
    for name in ("y", "x"):
        tau = coupling_torque(arm, q, np.zeros(2), [acceleration], controlled=(name,))[0]
        lines.append(f"{name:>10}  {tau:>22.6f}  {dynamic_singularity(arm, q, controlled=(name,)):>20.6f}")
    return lines
