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
from .._defaults import DEFAULT_DT, PTP_LAMBDA
from .._forms import SettledForm
from ..control import BrakeLockedController, OperationalController, triple_pole_gains
from ..control.controllers import torque_limits
from ..coupling import coupled_motion
from ..errors import ConfigurationError, DynamicSingularityError
from ..models.base import Arm
from ..sim.loop import Phase, simulate
from ..sim.plant import make_plant
from .ik import inverse_kinematics
from .references import Quintic, VelocityRamp

#: Candidate lengths of the coupled move of period (ii) [s], tried shortest first.
MOVE_DURATIONS = (0.6, 0.8, 1.0, 1.3, 1.7, 2.2, 3.0, 4.5, 6.0)
#: A drive joint that would reach its velocity limit within this time [s] just to hold the
#: released passive joints against gravity explains a refusal (and the message says so).
DEMAND_HORIZON = 1.0
#: Candidate cruise velocities of the drive joints at the start of period (ii) [rad/s], each
#: capped at half the joint's velocity limit.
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
    clock : float or None
        The time the period's controller sees at its first sample [s] (its references are timed
        in its release group's frame); None: the run's time.
    """

    label: str
    duration: float
    brakes: tuple
    controlled: tuple
    predicted_min_singularity: float = math.nan
    predicted_peak_torque: float = math.nan
    clock: float | None = None
    _controller: object = dataclasses.field(default=None, repr=False, compare=False)
    _until: object = dataclasses.field(default=None, repr=False, compare=False)


@dataclasses.dataclass(frozen=True)
class PTPPlan:
    """A checked point-to-point plan: its periods and the goal (see :func:`plan_ptp`).

    Attributes
    ----------
    arm : Arm
        The model the plan was checked on.
    q0, goal : (n,) ndarray
        Start and goal joint positions [rad or m].
    periods : tuple of PTPPeriod
        The periods in order.
    dt : float
        Control period [s].
    optimal : OptimalSearch or None
        How the release period's optimal motion was found (:func:`~passivearm.plan.plan_optimal_ptp`;
        None for the seed's three periods).
    trajectory : JointTrajectory or None
        That motion (every joint).
    """

    arm: Arm
    q0: np.ndarray
    goal: np.ndarray
    periods: tuple
    dt: float
    optimal: object = None
    trajectory: object = None

    @property
    def duration(self) -> float:
        """Total length of the periods [s] (each may end earlier once its joints settle)."""
        return sum(p.duration for p in self.periods)

    def summary(self, variant: str = "ideal") -> list[str]:
        """The plan in lines for people: start and goal, each period with its predicted singularity
        margin and peak torque, and how an optimal motion was found.

        Parameters
        ----------
        variant : str
            The sensing variant's name, shown in the first line.

        Returns
        -------
        list of str
        """
        joints = self.arm.joints
        lines = [f"plan from {', '.join(f'{j} = {v:+.4f}' for j, v in zip(joints, self.q0))} rad to "
                 f"{', '.join(f'{j} = {v:+.4f}' for j, v in zip(joints, self.goal))} rad ({variant}):"]
        for period in self.periods:
            extra = ""
            if math.isfinite(period.predicted_min_singularity):
                extra = (f"; predicted min |singularity| {period.predicted_min_singularity:.3f}, "
                         f"peak torque {period.predicted_peak_torque:.2f} N m")
            lines.append(f"  {period.label}: up to {period.duration:.2f} s{extra}")
        if self.optimal is not None:
            search = self.optimal
            kind = "minimum time, a local optimum" if search.objective == "time" else "least effort"
            lines.append(f"  optimal motion: {search.duration:.3f} s ({kind}); "
                         f"{search.solves} IPOPT solves, {search.iterations} iterations, {search.seconds:.1f} s")
        return lines

    def phases(self):
        """The plan as simulator phases (:class:`passivearm.sim.Phase`).

        Returns
        -------
        list of Phase
        """
        return [Phase(p.duration, p._controller, p.brakes, p.label, p._until, p.clock) for p in self.periods]


@dataclasses.dataclass(frozen=True)
class Settled:
    """Phase-end test: ``t_end`` seconds into the phase or later, the joints ``joints`` are within ``position_tol`` [rad] of
    ``goal`` and slower than ``velocity_tol`` [rad/s] (measured), so a brake engages without impact."""

    joints: tuple
    goal: tuple
    t_end: float
    position_tol: tuple  # per joint of the arm
    velocity_tol: float

    def compiled_form(self):
        """The compiled engine's form of this test (one joint), else None.

        Returns
        -------
        SettledForm or None
        """
        forms = self.compiled_forms()
        return forms[0] if len(forms) == 1 else None

    def compiled_forms(self):
        """The compiled engine's form of each joint's test (the tree kernel's: all of them must hold).

        Returns
        -------
        tuple of SettledForm
        """
        return tuple(SettledForm(j, float(g), float(self.t_end), float(self.position_tol[j]), float(self.velocity_tol))
                     for j, g in zip(self.joints, self.goal))

    def __call__(self, elapsed, q, qd) -> bool:
        if elapsed < self.t_end:
            return False
        return all(abs(q[j] - g) <= self.position_tol[j] and abs(qd[j]) <= self.velocity_tol
                   for j, g in zip(self.joints, self.goal))


def wrap_goal(arm: Arm, q, goal) -> np.ndarray:
    """The goal with each revolute joint moved by whole turns to the nearest equivalent of ``q``
    that lies within the joint's position limits.

    Parameters
    ----------
    arm : Arm
    q : (n,) array_like
        The start [rad or m].
    goal : (n,) array_like
        The goal as given.

    Returns
    -------
    (n,) ndarray

    Raises
    ------
    ConfigurationError
        A goal outside a joint's position limits, whatever whole turn is added.
    """
    _checks.arm(arm)
    q, goal = _checks.vector(q, arm.n, "q"), _checks.vector(goal, arm.n, "goal")
    goal = np.array(goal, dtype=float)
    limits = arm.limits
    for i in range(arm.n):
        lo, hi = limits.lower[i], limits.upper[i]
        if arm.revolute[i]:
            nearest = q[i] + math.remainder(goal[i] - q[i], 2 * math.pi)
            turns = [nearest + k * 2 * math.pi for k in (0, -1, 1, -2, 2)]
            inside = [v for v in turns if lo <= v <= hi]
            if inside:
                goal[i] = min(inside, key=lambda v: abs(v - q[i]))
                continue
        if not lo <= goal[i] <= hi:
            raise ConfigurationError(f"goal of joint {arm.joints[i]} ({goal[i]:.4g}) is outside its position limits "
                                     f"[{lo:.4g}, {hi:.4g}]")
    return goal


def _groups(arm: Arm):
    passive = list(arm.passive)
    return [tuple(passive[i:i + arm.r]) for i in range(0, len(passive), arm.r)]


def _presimulate(arm: Arm, phases, q0, dt, qd0=None):
    return simulate(make_plant(arm, dt=dt), phases, q0, qd0, dt=dt)


@dataclasses.dataclass(frozen=True)
class _Refusal:
    """Why a candidate fails: ``kind`` ("torque", "limit" or "singular") for the planner to rank,
    ``text`` in numbers for people."""

    kind: str
    text: str

    def __str__(self) -> str:
        return self.text


def _check_torque(arm: Arm, tau: np.ndarray, limit, what: str):
    """None if every active joint's |tau| stays within ``limit``; else the :class:`_Refusal`, in numbers."""
    if limit is None or not len(tau):
        return None
    peak = np.max(np.abs(tau), axis=0)
    over = np.flatnonzero(peak > np.asarray(limit) * 0.999)
    if not over.size:
        return None
    k = int(over[0])
    return _Refusal("torque", f"{what} needs {peak[k]:.4g} N m on {arm.joints[arm.active[k]]}, "
                              f"beyond its limit {limit[k]:.4g} N m")


#: Share of each joint's velocity limit a planned motion keeps in reserve: the run it was planned
#: for meets the limit only where the ideal pre-simulation did (a plan at 99.99 % of a limit was
#: stopped at it by its own run).
VELOCITY_MARGIN = 0.01


def _check_speed(arm: Arm, qd: np.ndarray, what: str):
    """None if every joint stays within its velocity limit less :data:`VELOCITY_MARGIN`; else why not."""
    if not len(qd):
        return None
    peak, top = np.max(np.abs(qd), axis=0), arm.limits.velocity * (1.0 - VELOCITY_MARGIN)
    over = np.flatnonzero(peak > top)
    if not over.size:
        return None
    j = int(over[0])
    return _Refusal("limit", f"{what} needs {peak[j]:.4g} rad/s on {arm.joints[j]}, beyond "
                             f"{100 * (1 - VELOCITY_MARGIN):g} % of its limit {arm.limits.velocity[j]:.4g}")


def _path_measures(arm, q, goal, psi, names, held, samples: int = 61) -> np.ndarray:
    """The singularity measure along the straight joint path of ``psi`` from ``q`` to ``goal`` (others at ``q``)."""

    measures = []
    for u in np.linspace(0.0, 1.0, samples):
        point = q.copy()
        point[psi] = q[psi] + u * (goal[psi] - q[psi])
        measures.append(coupled_motion(arm, point, np.zeros(arm.n), np.zeros(arm.r), names, tol=0.0, held=held).measure)
    return np.array(measures)


def _drive_candidates(arm: Arm, group, drive):
    """Sets of active joints that may drive ``group`` (its size each): ``drive`` if given, else every set."""
    import itertools

    active = list(arm.active)
    if drive is not None:
        indices = []
        for name in drive:
            j = arm.joint_index(name)
            if j not in active:
                raise ConfigurationError(f"drive joint {name!r} is passive; the active joints are "
                                         f"{[arm.joints[k] for k in active]}")
            indices.append(j)
        if len(indices) < len(group):
            raise ConfigurationError(f"drive needs at least {len(group)} active joint(s) for passive "
                                     f"{[arm.joints[j] for j in group]}, got {list(drive)}")
        return [tuple(indices[:len(group)])]
    return list(itertools.combinations(active, len(group)))


def plan_periods(arm: Arm, q0, goal, *, lam: float = PTP_LAMBDA, dt: float = DEFAULT_DT, torque_limit=None,
             guard: float = 0.02, accel_time: float = 0.2, settle_time: float = 1.5, final_time: float | None = None,
             position_tol=1e-7, velocity_tol: float = 1e-6, drive=None,
             durations=MOVE_DURATIONS, cruise_velocities=CRUISE_VELOCITIES, swing=None) -> PTPPlan:
    """Plan the three-period (or sequential-release) move of ``arm`` from rest at ``q0`` to ``goal``
    (``plan_ptp(..., planner="periods")``).

    In period (ii) the r coordinates psi are the released passive joints and r - g active joints
    (g passive joints released); the other g active joints *drive* them through the coupling. By
    default the planner tries every set of drive joints and keeps the one whose straight path
    stays farthest from dynamic singular points (largest smallest |singularity measure|).

    Every period is pre-simulated on ``arm`` (with its gravity, friction, position, velocity and
    effort limits); a candidate that leaves a limit is dropped, and the plan is refused with the
    reason -- in numbers -- when no candidate is left.

    Parameters
    ----------
    arm : Arm
        The controller's model (the plan is checked on it).
    q0, goal : (n,) array_like
        Start (at rest, brakes on) and goal joint positions [rad]; a revolute goal may be moved by
        whole turns to the equivalent nearest the start, where its position limits allow.
    lam : float
        Triple pole of every PID loop [1/s].
    torque_limit : float or (r,) array_like, optional
        Actuator limits [N m] per active joint; default the active joints' ``arm.limits.effort``.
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
        Length of period (iii) [s]; by default the shortest of a few that keeps the limits.
    drive : sequence of str, optional
        Names of the active joints that drive the passive ones (one per passive joint of a
        group); default chosen by the singularity margin.
    dt : float
        Control period [s].
    position_tol : float or (n,) array_like
        See ``settle_time`` [rad or m].
    velocity_tol : float
        See ``settle_time`` [rad/s or m/s].
    durations : sequence of float
        Candidate lengths of each period (ii) [s], tried shortest first.
    cruise_velocities : sequence of float
        Candidate velocities [rad/s] of the drive joints at the start of period (ii), in units of the
        velocity period (i) would give them (0: start from rest).
    swing : callable, optional
        ``swing(q, goal, group, held) -> (periods, (q_end, qd_end), search, trajectory)``: period (ii) of a
        release group for which no candidate serves, its passive joints swinging (``plan_ptp``
        passes :func:`~passivearm.plan.optimal.optimal_release`); the plan's ``optimal`` and
        ``trajectory`` are the first swing's.

    Returns
    -------
    PTPPlan

    Raises
    ------
    DynamicSingularityError
        No candidate timing/route keeps clear of dynamic singular points.
    ConfigurationError
        Bad input, a goal outside the position limits, or every candidate leaves a torque,
        velocity or position limit (the message names the joint and the numbers).
    """
    _checks.arm(arm)
    for name, value in (("lam", lam), ("guard", guard), ("settle_time", settle_time)):
        _checks.finite_scalar(value, name, positive=True)
    accel_time = _checks.finite_scalar(accel_time, "accel_time", nonnegative=True)
    dt = _checks.period(dt)

    q0 = _checks.start(arm, q0)
    goal = wrap_goal(arm, q0, _checks.vector(goal, arm.n, "goal"))
    limit = torque_limits(torque_limit, arm)
    _check_holdable(arm, q0, goal, limit)
    position_tol = tuple(np.broadcast_to(np.asarray(position_tol, dtype=float), (arm.n,)).tolist())
    gains = triple_pole_gains(lam)
    active = list(arm.active)
    periods, swung = [], []
    q = q0.copy()
    groups, qd = list(_groups(arm)), None
    for group in groups:
        held = tuple(j for j in arm.passive if j not in group)
        brakes = tuple(j in held for j in arm.passive)
        # Rank the drive sets by the singularity margin of their straight path.
        ranked = []
        for drivers in _drive_candidates(arm, group, drive):
            psi = list(group) + [j for j in active if j not in drivers]
            names = tuple(f"q:{arm.joints[j]}" for j in psi)
            margin = float(np.min(np.abs(_path_measures(arm, q, goal, psi, names, held))))
            ranked.append((margin, drivers, psi, names))
        ranked.sort(key=lambda item: -item[0])
        best, reasons, crossings = None, [], []
        for _margin, drivers, psi, names in ranked[:3]:
            others = list(drivers)
            try:
                route = _route(arm, q, goal, psi, names, held)
            except DynamicSingularityError as exc:
                reasons.append(_Refusal("singular", str(exc)))
                crossings.append(exc)
                continue
            for duration in durations:
                for cruise in cruise_velocities:
                    if cruise and not others:
                        continue
                    candidate = _candidate(arm, q, route, psi, others, names, held, brakes, gains, duration, cruise,
                                           accel_time, settle_time, dt, limit, guard, (position_tol, velocity_tol))
                    if isinstance(candidate, _Refusal):
                        reasons.append(candidate)
                        continue
                    if best is None or candidate[2] < best[2]:
                        best = candidate + (route,)
                if best is not None:
                    break
            if best is not None:
                break
        swing_refusal = ""
        if best is None and swing is not None:  # the group's passive joints swing instead of being held still
            try:
                new_periods, (q, qd), search, trajectory = swing(q, goal, group, held)
            except ConfigurationError as exc:
                swing_refusal = f"; the optimal swing: {exc}"
            else:
                periods.extend(new_periods)
                swung.append((search, trajectory))
                continue
        if best is None and crossings and len(crossings) == len(reasons) and not swing_refusal:
            raise crossings[0]  # every drive's every route crosses a singular point: say where
        if best is None:
            demand = _drive_demand(arm, q, group, ranked[0][1], held) if ranked else ""
            message = (f"no feasible timing for period (ii) of group {[arm.joints[j] for j in group]} "
                       f"(drive tried: {', '.join(arm.joints[j] for j in ranked[0][1]) if ranked else 'none'}): "
                       f"{demand}{_main_reason(reasons)}{swing_refusal}")
            if reasons and all(r.kind == "singular" for r in reasons) and not swing_refusal:
                raise DynamicSingularityError(message, measure=0.0, q=q)
            raise ConfigurationError(message)
        new_periods, (q, qd), _, goal = best
        periods.extend(new_periods)
    if len(groups) > 1:
        # Each group was planned from the one before at rest; the run takes them in sequence,
        # each period (ii) ending when its joints settle, the drive joints perhaps still moving.
        chain = _presimulate(arm, [Phase(p.duration, p._controller, p.brakes, p.label, p._until, p.clock)
                                   for p in periods], q0, dt)
        if chain.stopped:
            raise ConfigurationError(f"refused: the release groups in sequence stop on the controller's model: "
                                     f"{chain.stopped}")
        q, qd = chain.q[-1].copy(), chain.qd[-1].copy()
    periods.append(_final_period(arm, q, goal, gains, dt, limit, final_time, settle_time, position_tol, velocity_tol,
                                 qd))
    search, trajectory = swung[0] if swung else (None, None)
    return PTPPlan(arm, q0, goal, tuple(periods), dt, optimal=search, trajectory=trajectory)


def _check_holdable(arm: Arm, q0, goal, limit) -> None:
    """ConfigurationError unless the motors can hold the arm still at the start and the goal, brakes on."""
    for where, posture in (("the start", q0), ("the goal", goal)):
        reason = _check_torque(arm, arm.bias(posture, np.zeros(arm.n))[list(arm.active)][None, :], limit,
                               f"holding the arm still at {where} (brakes on) against gravity")
        if reason:
            raise ConfigurationError(f"refused: {reason}")


def _drive_demand(arm: Arm, q, group, drivers, held) -> str:
    """What holding the released ``group`` still at ``q`` asks of its drive joints, in numbers.

    With every other joint still, the passive rows ``M_PD qdd_D + b_P(q, 0) = 0`` give the drive
    accelerations that keep the passive joints from falling; at that acceleration a drive joint
    reaches its velocity limit after ``velocity / |qdd|`` seconds.
    """
    group, drivers = list(group), list(drivers)
    b = arm.bias(q, np.zeros(arm.n))[group]
    if not np.any(np.abs(b) > 1e-9):
        return ""
    M = arm.mass_matrix(q)
    try:
        qdd = np.linalg.solve(M[np.ix_(group, drivers)], -b)
    except np.linalg.LinAlgError:
        return ""
    held_torque = ", ".join(f"{arm.joints[j]} {abs(v):.3g} N m" for j, v in zip(group, b))
    parts, binding = [], False
    for j, a in zip(drivers, qdd):
        v = arm.limits.velocity[j]
        reach = ""
        if np.isfinite(v) and a:
            reach = f", reaching its velocity limit {v:.3g} rad/s within {v / abs(a):.2f} s"
            binding = binding or v / abs(a) < DEMAND_HORIZON
        parts.append(f"{arm.joints[j]} to accelerate at {abs(a):.3g} rad/s^2{reach}")
    if not binding:
        return ""
    return (f"released at rest, the passive joints feel {held_torque} of gravity; keeping them still through the "
            f"coupling needs {'; '.join(parts)}. One candidate: ")


def _main_reason(reasons) -> str:
    """The reason to report: a limit if any candidate hit one (the physical obstacle), else the first."""
    for kind in ("torque", "limit", "singular"):
        for reason in reasons:
            if reason.kind == kind:
                return reason.text
    return reasons[0].text if reasons else "no candidate"


def _final_period(arm, q, goal, gains, dt, limit, final_time, settle_time, position_tol, velocity_tol, qd=None):
    """Period (iii): brakes on, the active joints from ``q`` to their goals, pre-simulated within the limits."""
    active = list(arm.active)
    brakes_on = (True,) * len(arm.passive)
    distance = float(np.max(np.abs(goal[active] - q[active]))) if active else 0.0
    first = max(0.8, round(math.sqrt(10.0 / math.sqrt(3.0) * distance / 20.0) + 0.3, 1))
    lengths = [final_time] if final_time is not None else [first, 1.5 * first, 2.2 * first, 3.5 * first, 5.0 * first]
    reason = None
    for final in lengths:
        controller = BrakeLockedController(arm, goal=goal[active], duration=final, gains=gains, dt=dt, torque_limit=limit)
        until = Settled(tuple(active), tuple(goal[active].tolist()), final, position_tol, velocity_tol)
        period = PTPPeriod("(iii) brakes on: active joints to goal", final + settle_time, brakes_on,
                           tuple(f"q:{arm.joints[j]}" for j in active), _controller=controller, _until=until)
        result = _presimulate(arm, [Phase(final, controller, brakes_on, period.label)], q, dt, qd)
        reason = (_Refusal("limit", result.stopped) if result.stopped
                  else _check_torque(arm, result.tau, limit, f"period (iii) in {final:.2f} s")
                  or _check_speed(arm, result.qd, f"period (iii) in {final:.2f} s"))
        if reason is None:
            peak = float(np.max(np.abs(result.tau))) if result.tau.size else 0.0
            return dataclasses.replace(period, predicted_peak_torque=peak)
    raise ConfigurationError(f"no feasible timing for period (iii) (active joints to their goals): {reason}")


def _route(arm, q, goal, psi, names, held):
    """The goal itself, or a whole turn away for a revolute psi joint (within its limits), whose
    straight path keeps clear of singular points."""
    measures = _path_measures(arm, q, goal, psi, names, held, samples=181)
    crossing = _first_crossing(measures)
    if crossing is None:
        return goal
    limits = arm.limits
    for j in psi:
        if not arm.revolute[j]:
            continue
        for turn in (2 * math.pi, -2 * math.pi):
            other = goal.copy()
            other[j] += turn
            if not limits.lower[j] <= other[j] <= limits.upper[j]:
                continue
            if _first_crossing(_path_measures(arm, q, other, psi, names, held, samples=181)) is None:
                return other
    point = q.copy()
    point[psi] = q[psi] + crossing / 180.0 * (goal[psi] - q[psi])
    where = ", ".join(f"{arm.joints[j]} = {point[j]:.4f} rad" for j in psi)
    raise DynamicSingularityError(
        f"every route of {', '.join(names)} to the goal within the limits crosses a dynamic singular point "
        f"(at {where}); the joint-space law (eqs. 5-6) cannot pass it", measure=0.0, q=point)


def _first_crossing(measures: np.ndarray):
    """Index of the first sample at which the measure is zero or has changed sign, or None."""
    for k in range(1, len(measures)):
        if measures[k] == 0.0 or np.sign(measures[k]) != np.sign(measures[k - 1]):
            return k
    return None


def _candidate(arm, q, goal, psi, others, names, held, brakes, gains, duration, cruise, accel_time, settle_time,
               dt, torque_limit, guard, tolerances):
    """Periods (i) and (ii) of one group for one timing, checked by pre-simulation; or the reason it fails."""
    active = list(arm.active)
    brakes_on = (True,) * len(arm.passive)
    periods = []
    velocity = np.zeros(arm.r)
    if others and accel_time > 0:
        cap = 0.5 * arm.limits.velocity[others]
        velocity[[active.index(j) for j in others]] = np.clip(cruise, -cap, cap)
        ramp = VelocityRamp(q[active], velocity, accel_time)
        accel = BrakeLockedController(arm, ramp, gains, dt=dt, torque_limit=torque_limit)
        label = (f"(i) brakes on: initial acceleration to {', '.join(f'{v:+.3g}' for v in velocity if v)} rad/s"
                 if cruise else "(i) brakes on: hold")
        periods.append(PTPPeriod(label, accel_time, brakes_on, (), clock=0.0, _controller=accel))
    # Positions of psi at the start of (ii) follow from (i); pre-simulate to know them.
    t_start = accel_time if periods else 0.0
    start_q = q.copy()
    if periods:
        start_q[active] = np.asarray(ramp.at(accel_time)[0])
    reference = Quintic(start_q[psi], goal[psi], duration, t0=t_start)
    move = OperationalController(arm, names, reference, gains, dt=dt, torque_limit=torque_limit, tol=guard, held=held)
    drivers = ", ".join(arm.joints[j] for j in others)
    label = (f"(ii) release {', '.join(arm.joints[j] for j in arm.passive if j not in held)}: "
             f"{', '.join(names)} to goal" + (f", driven by {drivers}" if drivers else ""))
    until = Settled(tuple(psi), tuple(goal[psi].tolist()), duration, *tolerances)
    periods.append(PTPPeriod(label, duration + settle_time, brakes, names, clock=t_start, _controller=move,
                             _until=until))
    timing = f"(duration {duration} s, cruise {cruise:+g} rad/s, drive {drivers or 'none'})"
    try:
        result = _presimulate(arm, [Phase(p.duration, p._controller, p.brakes, p.label, p._until, p.clock)
                                    for p in periods], q, dt)
    except DynamicSingularityError as exc:
        return _Refusal("singular", f"{exc} {timing}")
    if result.stopped:
        return _Refusal("singular" if result.stop_kind == "singular" else "limit", f"{result.stopped} {timing}")
    reason = _check_torque(arm, result.tau, torque_limit, f"the move {timing}") or _check_speed(arm, result.qd,
                                                                                              f"the move {timing}")
    if reason is not None:
        return reason
    peak = float(np.max(np.abs(result.tau)))
    free = result.singularity[np.isfinite(result.singularity)]
    minimum = float(np.min(np.abs(free))) if free.size else math.nan
    periods[-1] = dataclasses.replace(periods[-1], predicted_min_singularity=minimum, predicted_peak_torque=peak)
    end = (result.q[-1].copy(), result.qd[-1].copy())  # period (iii) starts from this state, velocities too
    cost = float(result.t[-1]) + 1e-3 * peak
    return periods, end, cost


def ptp_errors(plan: PTPPlan, result) -> dict:
    """Final joint errors of a run of ``plan``.

    Parameters
    ----------
    plan : PTPPlan
    result : SimulationResult
        A run of ``plan.phases()``.

    Returns
    -------
    dict
        ``passive_error`` and ``active_error``: largest |q - goal| over those joints at the end [rad
        or m, revolute ones wrapped]; ``measured_passive_error``: the same from the encoders' last
        reading (NaN without one); ``errors`` (every joint) and ``measured_errors`` (the passive ones,
        from the reading): the signed errors; ``brakes_on``: whether every brake is engaged at the end.
    """
    _checks.instance(plan, PTPPlan, "plan")
    if not hasattr(result, "q") or not hasattr(result, "t"):
        raise TypeError(f"result must be a SimulationResult, got {type(result).__name__}")
    arm = plan.arm

    def errors_of(q):
        return np.array([math.remainder(q[i] - plan.goal[i], 2 * math.pi) if arm.revolute[i] else q[i] - plan.goal[i]
                         for i in range(arm.n)])

    error = errors_of(result.q[-1])
    reading = result.q_measured[-1] if result.q_measured is not None else np.full(arm.n, math.nan)
    seen = errors_of(reading)[list(arm.passive)]
    return {
        "passive_error": float(np.max(np.abs(error[list(arm.passive)]))),
        "measured_passive_error": float(np.max(np.abs(seen))) if np.isfinite(seen).all() else math.nan,
        "active_error": float(np.max(np.abs(error[list(arm.active)]))) if arm.active else 0.0,
        "errors": error,
        "measured_errors": seen,
        "brakes_on": bool(result.brakes[-1].all()),
    }


def goal_from_tip(arm: Arm, xy, *, elbow: str = "down") -> np.ndarray:
    """Joint goal for a Cartesian tip goal by inverse kinematics with the chosen elbow.

    Parameters
    ----------
    arm : Arm
    xy : (2,) sequence of float
        Tip goal (x, y) [m].
    elbow : {"down", "up"}
        The branch (closed-form arms).

    Returns
    -------
    (n,) ndarray
        [rad].
    """
    _checks.arm(arm)

    return inverse_kinematics(arm, xy, elbow=elbow)
