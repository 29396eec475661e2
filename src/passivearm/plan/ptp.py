"""Point-to-point positioning with brakes: the seed's three-period algorithm (section 2.2).

(i)   brakes ON: the active joints that are not positioned in (ii) get their initial
      acceleration (a smooth ramp to a cruise velocity, possibly zero);
(ii)  brakes OFF: the r coordinates psi -- every released passive joint plus 2r - n active
      joints -- follow rest-to-rest quintics to their goals through dynamic coupling, under the
      joint-space law (eqs. 5-7) with PID, then hold while the passive velocity dies out;
(iii) brakes ON at (nominally) zero passive velocity, so no impact: the active joints move
      from where (ii) left them to their goals.

With more passive joints than actuators (r < n/2), period (ii) is repeated for groups of at most
r passive joints, the other brakes held (sequential release, end of section 2.2).

The planner pre-simulates each period (ii) on the controller's model and keeps the fastest
timing/route whose dynamic singularity measure stays above a guard and whose torque stays within
the limit; otherwise it refuses with the reason.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from .. import _checks
from ..control import BrakeLockedController, OperationalController, triple_pole_gains
from ..errors import ConfigurationError, DynamicSingularityError
from ..models.base import Arm
from .references import Quintic, VelocityRamp

#: Candidate lengths of the coupled move of period (ii) [s], tried shortest first.
MOVE_DURATIONS = (0.6, 0.8, 1.0, 1.3, 1.7, 2.2, 3.0)
#: Candidate cruise velocities of the other active joints at the start of period (ii) [rad/s].
CRUISE_VELOCITIES = (0.0, 1.0, -1.0)


@dataclasses.dataclass(frozen=True)
class PTPPeriod:
    """One period (mode) of a plan.

    Attributes
    ----------
    label : str
        ``"(i) ..."``, ``"(ii) ..."`` or ``"(iii) ..."``.
    duration : float
        [s].
    brakes : tuple of bool
        Per passive joint.
    controlled : tuple of str
        Joint coordinates driven in this period (``q:<joint>``).
    predicted_min_singularity : float
        Smallest |singularity measure| of the pre-simulation (nan for braked periods).
    predicted_peak_torque : float
        Largest |tau| of the pre-simulation [N m].
    """

    label: str
    duration: float
    brakes: tuple
    controlled: tuple
    predicted_min_singularity: float = math.nan
    predicted_peak_torque: float = math.nan
    _controller: object = dataclasses.field(default=None, repr=False, compare=False)
    _until: object = dataclasses.field(default=None, repr=False, compare=False)


@dataclasses.dataclass(frozen=True)
class PTPPlan:
    """A checked point-to-point plan: its periods and the goal (see :func:`plan_ptp`)."""

    arm: Arm
    q0: np.ndarray
    goal: np.ndarray
    periods: tuple
    dt: float

    @property
    def duration(self) -> float:
        return sum(p.duration for p in self.periods)

    def phases(self):
        """The plan as simulator phases (:class:`passivearm.sim.Phase`)."""
        from ..sim.loop import Phase

        return [Phase(p.duration, p._controller, p.brakes, p.label, p._until) for p in self.periods]


@dataclasses.dataclass(frozen=True)
class Settled:
    """Phase-end test: ``t_end`` seconds into the phase or later, the joints ``joints`` are within ``position_tol`` [rad] of
    ``goal`` and slower than ``velocity_tol`` [rad/s] (measured), so a brake engages without impact."""

    joints: tuple
    goal: tuple
    t_end: float
    position_tol: tuple  # per joint of the arm
    velocity_tol: float

    def __call__(self, elapsed, q, qd) -> bool:
        if elapsed < self.t_end:
            return False
        return all(abs(q[j] - g) <= self.position_tol[j] and abs(qd[j]) <= self.velocity_tol
                   for j, g in zip(self.joints, self.goal))


def wrap_goal(arm: Arm, q, goal) -> np.ndarray:
    """The goal with each revolute joint moved by whole turns to the nearest equivalent of ``q``."""
    goal = np.array(goal, dtype=float)
    for i in range(arm.n):
        if arm.revolute[i]:
            goal[i] = q[i] + math.remainder(goal[i] - q[i], 2 * math.pi)
    return goal


def _groups(arm: Arm):
    passive = list(arm.passive)
    return [tuple(passive[i:i + arm.r]) for i in range(0, len(passive), arm.r)]


def _presimulate(arm: Arm, phases, q0, dt):
    from ..sim.loop import simulate
    from ..sim.plant import make_plant

    return simulate(make_plant(arm, dt=dt), phases, q0, dt=dt)


def plan_ptp(arm: Arm, q0, goal, *, lam: float = 12.0, dt: float = 0.002, torque_limit: float | None = None,
             guard: float = 0.02, accel_time: float = 0.2, settle_time: float = 1.5, final_time: float | None = None,
             position_tol=1e-7, velocity_tol: float = 1e-6,
             durations=MOVE_DURATIONS, cruise_velocities=CRUISE_VELOCITIES) -> PTPPlan:
    """Plan the three-period (or sequential-release) move of ``arm`` from rest at ``q0`` to ``goal``.

    Parameters
    ----------
    arm : Arm
        The controller's model (the plan is checked on it).
    q0, goal : (n,) array_like
        Start (at rest, brakes on) and goal joint positions [rad]; revolute goals are taken modulo
        a full turn, nearest to the start.
    lam : float
        Triple pole of every PID loop [1/s].
    torque_limit : float, optional
        Actuator limit [N m] the pre-simulated torque must respect (and the controllers clip to).
    guard : float
        Smallest allowed |dynamic singularity measure| along each period (ii).
    accel_time : float
        Length of period (i) [s].
    settle_time : float
        Longest hold after each move [s]: a period ends, and its brakes engage, as soon as its
        joints are within ``position_tol`` [rad; one value or one per joint] of their goals and
        slower than ``velocity_tol`` [rad/s] as measured, so a brake engages at (nearly) zero
        passive velocity.
    final_time : float, optional
        Length of period (iii) [s]; by default sized from the distance left, at least 0.8 s.

    Raises
    ------
    DynamicSingularityError
        No candidate timing/route keeps clear of dynamic singular points.
    ConfigurationError
        Bad input, or every candidate exceeds the torque limit.
    """
    q0 = _checks.vector(q0, arm.n, "q0")
    goal = wrap_goal(arm, q0, _checks.vector(goal, arm.n, "goal"))
    position_tol = tuple(np.broadcast_to(np.asarray(position_tol, dtype=float), (arm.n,)).tolist())
    gains = triple_pole_gains(lam)
    groups = _groups(arm)
    active = list(arm.active)
    periods = []
    q = q0.copy()
    brakes_on = (True,) * len(arm.passive)
    for group in groups:
        # psi of this group: its passive joints plus (r - |group|) active joints positioned with them.
        companions = [j for j in reversed(active)][: arm.r - len(group)]
        psi = list(group) + companions
        others = [j for j in active if j not in companions]
        names = tuple(f"q:{arm.joints[j]}" for j in psi)
        held = tuple(j for j in arm.passive if j not in group)
        brakes = tuple(j in held for j in arm.passive)
        goal = _route(arm, q, goal, psi, names, held)
        best, reasons = None, []
        for duration in durations:
            for cruise in cruise_velocities:
                if cruise and not others:
                    continue
                candidate = _candidate(arm, q, goal, psi, others, names, held, brakes, gains, duration, cruise,
                                       accel_time, settle_time, dt, torque_limit, guard, (position_tol, velocity_tol))
                if isinstance(candidate, str):
                    reasons.append(candidate)
                    continue
                if best is None or candidate[2] < best[2]:
                    best = candidate
            if best is not None:
                break
        if best is None:
            singular = [r for r in reasons if "singular" in r]
            message = (f"no feasible timing for period (ii) of group {[arm.joints[j] for j in group]}: "
                       f"{singular[0] if singular else reasons[0]}")
            if singular:
                raise DynamicSingularityError(message, measure=0.0, q=q)
            raise ConfigurationError(message)
        new_periods, q, _ = best
        periods.extend(new_periods)
    # (iii): brakes on, the active joints go to their goals from where the coupled moves left them.
    distance = float(np.max(np.abs(goal[active] - q[active]))) if active else 0.0
    final = final_time if final_time is not None else max(0.8, round(math.sqrt(10.0 / math.sqrt(3.0) * distance / 20.0) + 0.3, 1))
    controller = BrakeLockedController(arm, goal=goal[active], duration=final, gains=gains, dt=dt, torque_limit=torque_limit)
    # Ends once the active joints have settled (checked from the period's own start).
    until = Settled(tuple(active), tuple(goal[active].tolist()), final, position_tol, velocity_tol)
    periods.append(PTPPeriod("(iii) brakes on: active joints to goal", final + settle_time, brakes_on,
                             tuple(f"q:{arm.joints[j]}" for j in active), _controller=controller, _until=until))
    return PTPPlan(arm, q0, goal, tuple(periods), dt)


def _path_crossing(arm, q, goal, psi, names, held):
    """Where the straight joint path of ``psi`` (other joints at ``q``) crosses a dynamic singular point, or None."""
    from ..coupling import coupled_motion

    samples = np.linspace(0.0, 1.0, 181)
    previous = None
    for u in samples:
        point = q.copy()
        point[psi] = q[psi] + u * (goal[psi] - q[psi])
        measure = coupled_motion(arm, point, np.zeros(arm.n), np.zeros(arm.r), names, tol=-1.0, held=held).measure
        if previous is not None and (measure == 0.0 or np.sign(measure) != np.sign(previous)):
            return point
        previous = measure
    return None


def _route(arm, q, goal, psi, names, held):
    """The goal itself, or a whole turn away for a revolute psi joint, whose path keeps clear of singular points."""
    crossing = _path_crossing(arm, q, goal, psi, names, held)
    if crossing is None:
        return goal
    for j in psi:
        if not arm.revolute[j]:
            continue
        for turn in (2 * math.pi, -2 * math.pi):
            other = goal.copy()
            other[j] += turn
            if _path_crossing(arm, q, other, psi, names, held) is None:
                return other
    where = ", ".join(f"{arm.joints[j]} = {crossing[j]:.4f} rad" for j in psi)
    raise DynamicSingularityError(
        f"every route of {', '.join(names)} to the goal crosses a dynamic singular point (at {where}); "
        f"the joint-space law (eqs. 5-6) cannot pass it", measure=0.0, q=crossing)


def _candidate(arm, q, goal, psi, others, names, held, brakes, gains, duration, cruise, accel_time, settle_time,
               dt, torque_limit, guard, tolerances):
    """Periods (i) and (ii) of one group for one timing, checked by pre-simulation; or the reason it fails."""
    active = list(arm.active)
    brakes_on = (True,) * len(arm.passive)
    periods = []
    velocity = np.zeros(arm.r)
    if others and accel_time > 0:
        velocity[[active.index(j) for j in others]] = cruise
        ramp = VelocityRamp(q[active], velocity, accel_time)
        accel = BrakeLockedController(arm, ramp, gains, dt=dt, torque_limit=torque_limit)
        label = f"(i) brakes on: initial acceleration to {cruise:+g} rad/s" if cruise else "(i) brakes on: hold"
        periods.append(PTPPeriod(label, accel_time, brakes_on, (), _controller=accel))
    # Positions of psi at the start of (ii) follow from (i); pre-simulate to know them.
    t_start = accel_time if periods else 0.0
    start_q = q.copy()
    if periods:
        start_q[active] = np.asarray(ramp.at(accel_time)[0])
    reference = Quintic(start_q[psi], goal[psi], duration, t0=t_start)
    move = OperationalController(arm, names, reference, gains, dt=dt, torque_limit=torque_limit, tol=guard, held=held)
    label = f"(ii) release {', '.join(arm.joints[j] for j in arm.passive if j not in held)}: {', '.join(names)} to goal"
    until = Settled(tuple(psi), tuple(goal[psi].tolist()), duration, *tolerances)
    periods.append(PTPPeriod(label, duration + settle_time, brakes, names, _controller=move, _until=until))
    try:
        from ..sim.loop import Phase

        result = _presimulate(arm, [Phase(p.duration, p._controller, p.brakes, p.label, p._until) for p in periods], q, dt)
    except DynamicSingularityError as exc:
        return f"singular: {exc}"
    if result.stopped:
        return f"singular: {result.stopped} (duration {duration} s, cruise {cruise:+g} rad/s)"
    peak = float(np.max(np.abs(result.tau)))
    if torque_limit is not None and peak > torque_limit * 0.999:
        return f"torque {peak:.3g} N m exceeds the limit {torque_limit:g} N m (duration {duration} s)"
    free = result.singularity[np.isfinite(result.singularity)]
    minimum = float(np.min(np.abs(free))) if free.size else math.nan
    periods[-1] = dataclasses.replace(periods[-1], predicted_min_singularity=minimum, predicted_peak_torque=peak)
    end = result.q[-1].copy()
    cost = float(result.t[-1]) + 1e-3 * peak
    return periods, end, cost


def ptp_errors(plan: PTPPlan, result) -> dict:
    """Final joint errors of a run of ``plan`` [rad]: passive, active, and whether all brakes are on."""
    arm = plan.arm
    error = np.array([math.remainder(result.q[-1, i] - plan.goal[i], 2 * math.pi) if arm.revolute[i]
                      else result.q[-1, i] - plan.goal[i] for i in range(arm.n)])
    return {
        "passive_error": float(np.max(np.abs(error[list(arm.passive)]))),
        "active_error": float(np.max(np.abs(error[list(arm.active)]))) if arm.active else 0.0,
        "errors": error,
        "brakes_on": bool(result.brakes[-1].all()),
    }


def goal_from_tip(arm: Arm, xy, *, elbow: str = "down") -> np.ndarray:
    """Joint goal for a Cartesian tip goal (x, y) [m] by inverse kinematics with the chosen elbow."""
    from .ik import inverse_kinematics

    return inverse_kinematics(arm, xy, elbow=elbow)
