"""Optimal point-to-point motions for passive joints that carry gravity (CasADi + IPOPT).

The seed's three periods (:mod:`passivearm.plan.ptp`) hold the released passive joints still
through the coupling while the others move; against gravity (an upright arm's elbow) that needs
drive accelerations no real velocity limit allows. A motion still exists: the passive joint swings
like a pendulum, driven by the coupling, and comes to rest at its goal. This module finds it.

**Transcription** (direct collocation in inverse dynamics): positions ``q``, velocities ``v`` and
accelerations ``a`` of every joint at ``K + 1`` knots over a fixed duration ``T``, the
accelerations piecewise linear in time (so ``v`` is piecewise quadratic and ``q`` cubic, exactly
integrated between knots). At every knot and interval midpoint the passive rows of the inverse
dynamics ``M(q) a + b(q, v)`` (gravity, viscous friction and armature included) are zero -- the
passive joints are unactuated -- and the active rows stay within the efforts less
``torque_margin``. Positions stay within their limits and velocities within theirs less
``velocity_margin`` on the whole motion, not only at the knots: between knots each is a polynomial
whose Bernstein control points (constrained too) bound it.

The motion starts at rest at ``q0`` and ends at rest at the goal with the passive joints
unaccelerated (so their brakes engage without impact and without a race against gravity). The
rigid-body dynamics are a CasADi transcription of the recursive Newton-Euler algorithm written
from the arm's own tree (``Arm.tree``; checked against Pinocchio's ``rnea`` in the tests): the
``pin`` wheels carry no ``pinocchio.casadi``.

**Minimum time** takes two solves: a fixed-duration solve from a cold guess (the active joints on
quintics, the passive ones swinging freely; its duration the longer of what the velocity limits
and the passive joints' pendulum period ask), then a free-final-time solve warm-started from that
motion. Started cold, free-final-time IPOPT wanders on this problem; started from a feasible
motion it converges (on the stock UR5 and Panda in 60-120 iterations). Where it does not, a
bisection over fixed-duration solves, each warm-started from the last motion found, takes over.
The result is a local optimum: IPOPT finds the swing nearest its initial guess, and another swing
(the pendulum the other way round) may be faster.

**Execution** (:func:`plan_optimal_ptp` returns a :class:`~passivearm.plan.PTPPlan`): the release
period is the joint-space coupling law (eqs. 5-7) tracking the optimal motion of the passive
joints and the other active joints with PID, the drive joints -- chosen by the coupling's margin
along the plan -- compensating; the brakes engage at the plan's end once the passive joints have
settled, then the active joints finish as in period (iii). The plan is verified by pre-simulation
on the controller's model before it is returned.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import time

import numpy as np

from .. import _checks
from .._defaults import DEFAULT_DT, PTP_LAMBDA
from .._forms import ReferenceForm, ReferenceKind
from ..control import OperationalController, triple_pole_gains
from ..control.controllers import torque_limits
from ..coupling import coupled_motion
from ..errors import ConfigurationError
from ..models import tree as tree_layout
from ..models.base import Arm
from ..sim.loop import Phase
from .ptp import PTPPeriod, PTPPlan, Settled, _check_holdable, _check_torque, _final_period, _presimulate, wrap_goal
from .references import Quintic

#: The objectives of :func:`plan_optimal_ptp`.
OBJECTIVES = ("time", "effort")
#: Collocation intervals of a plan (25 keeps the stock UR5's and Panda's swings within 1 mrad at the brake).
KNOTS = 25
#: Relative width of the minimum-time bracket at which the bisection stops.
TIME_TOLERANCE = 0.04
#: How far inside the position limits the plan keeps [rad or m].
POSITION_MARGIN = 1e-3
#: IPOPT iterations of one fixed-duration solve before it counts as finding no motion.
MAX_ITERATIONS = 250
#: IPOPT iterations of one warm-started bisection solve (found motions take 20-60).
BISECTION_ITERATIONS = 100


# --- the dynamics as CasADi expressions --------------------------------------------------------

def _skew(w):
    import casadi as ca

    return ca.vertcat(ca.horzcat(0, -w[2], w[1]), ca.horzcat(w[2], 0, -w[0]), ca.horzcat(-w[1], w[0], 0))


def inverse_dynamics_function(arm: Arm):
    """``tau = M(q) a + b(q, v)`` of ``arm`` as a CasADi function (recursive Newton-Euler).

    Written from the arm's rigid-body tree (:attr:`Arm.tree`: joint axes and placements, link
    inertias, armature, viscous friction, gravity), the same data the compiled dynamics read.

    Parameters
    ----------
    arm : Arm
        An arm with a tree (``load_urdf``).

    Returns
    -------
    casadi.Function
        ``f(q, v, a) -> tau``, each (n,) [rad, rad/s, rad/s^2 -> N m].

    Raises
    ------
    ConfigurationError
        An arm without a rigid-body tree.
    """
    import casadi as ca

    if arm.tree is None:
        raise ConfigurationError("optimal motions need an arm with a rigid-body tree (pa.load_urdf); "
                                 f"{type(arm).__name__} has none")
    P, I = arm.tree.arrays[:2]
    n, size = int(I[0]), tree_layout.JOINT_SIZE
    parents, kinds = I[2:2 + n], I[2 + n:2 + 2 * n]
    gravity = P[n * size + tree_layout.GRAVITY: n * size + tree_layout.GRAVITY + 3]
    q, v, a = ca.SX.sym("q", n), ca.SX.sym("v", n), ca.SX.sym("a", n)
    frames, velocities, accelerations, forces = [], [], [], []
    for k in range(n):
        block = P[k * size:(k + 1) * size]
        axis = block[tree_layout.AXIS:tree_layout.AXIS + 3]
        R0 = block[tree_layout.ROTATION:tree_layout.ROTATION + 9].reshape(3, 3)
        p0 = block[tree_layout.TRANSLATION:tree_layout.TRANSLATION + 3]
        revolute = kinds[k] == tree_layout.REVOLUTE
        if revolute:  # Rodrigues: exp([axis] q)
            K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
            R = ca.DM(R0) @ (ca.DM.eye(3) + ca.sin(q[k]) * ca.DM(K) + (1 - ca.cos(q[k])) * ca.DM(K @ K))
            p = ca.DM(p0)
            s_w, s_v = ca.DM(axis), ca.DM.zeros(3)
        else:
            R = ca.DM(R0)
            p = ca.DM(p0) + ca.DM(R0 @ axis) * q[k]
            s_w, s_v = ca.DM.zeros(3), ca.DM(axis)
        E = R.T  # parent coordinates -> this joint's
        parent = int(parents[k])
        if parent < 0:
            w_p, u_p = ca.DM.zeros(3), ca.DM.zeros(3)
            dw_p, du_p = ca.DM.zeros(3), ca.DM(-gravity)  # the base accelerates up at g: gravity on every link
        else:
            (w_p, u_p), (dw_p, du_p) = velocities[parent], accelerations[parent]
        w = E @ w_p + s_w * v[k]
        u = E @ (u_p - ca.cross(p, w_p)) + s_v * v[k]
        dw = E @ dw_p + s_w * a[k] + ca.cross(w, s_w * v[k])
        du = E @ (du_p - ca.cross(p, dw_p)) + s_v * a[k] + ca.cross(w, s_v * v[k]) + ca.cross(u, s_w * v[k])
        mass = float(block[tree_layout.MASS])
        c = ca.DM(block[tree_layout.COM:tree_layout.COM + 3])
        Ic = ca.DM(block[tree_layout.INERTIA:tree_layout.INERTIA + 9].reshape(3, 3))

        def momentum(w_, u_, mass=mass, c=c, Ic=Ic):
            linear = mass * (u_ + ca.cross(w_, c))
            return Ic @ w_ + ca.cross(c, linear), linear

        h_w, h_u = momentum(w, u)
        f_w, f_u = momentum(dw, du)
        # f = I a + v x* (I v)
        f_w = f_w + ca.cross(w, h_w) + ca.cross(u, h_u)
        f_u = f_u + ca.cross(w, h_u)
        frames.append((E, p, s_w, s_v, block[tree_layout.ARMATURE], block[tree_layout.FRICTION]))
        velocities.append((w, u))
        accelerations.append((dw, du))
        forces.append([f_w, f_u])
    tau = [None] * n
    for k in reversed(range(n)):
        E, p, s_w, s_v, armature, friction = frames[k]
        f_w, f_u = forces[k]
        tau[k] = ca.dot(s_w, f_w) + ca.dot(s_v, f_u) + armature * a[k] + friction * v[k]
        parent = int(parents[k])
        if parent >= 0:  # the parent carries this link's force, in its own coordinates
            back_u = E.T @ f_u
            forces[parent][0] = forces[parent][0] + E.T @ f_w + ca.cross(p, back_u)
            forces[parent][1] = forces[parent][1] + back_u
    return ca.Function("inverse_dynamics", [q, v, a], [ca.vertcat(*tau)], ["q", "v", "a"], ["tau"])


# --- the motion ----------------------------------------------------------------------------------

@dataclasses.dataclass(frozen=True)
class JointTrajectory:
    """A joint motion with accelerations piecewise linear between knots (what the optimizer plans).

    Attributes
    ----------
    times : (K + 1,) ndarray
        Knot instants from the motion's start [s].
    q, v, a : (K + 1, n) ndarray
        Positions [rad or m], velocities and accelerations at the knots.
    t0 : float
        When the motion starts in the run [s].
    joints : tuple of int
        The joints :meth:`at` gives (default all).
    """

    times: np.ndarray
    q: np.ndarray
    v: np.ndarray
    a: np.ndarray
    t0: float = 0.0
    joints: tuple = ()

    @property
    def duration(self) -> float:
        """Length of the motion [s]."""
        return float(self.times[-1])

    def of(self, joints) -> JointTrajectory:
        """The same motion, :meth:`at` giving ``joints`` (indices) only.

        Parameters
        ----------
        joints : sequence of int

        Returns
        -------
        JointTrajectory
        """
        return dataclasses.replace(self, joints=tuple(int(j) for j in joints))

    def state(self, t: float):
        """``(q, v, a)`` of every joint at ``t`` (run time) [rad, rad/s, rad/s^2]; at rest at the end after it.

        Parameters
        ----------
        t : float
            [s].

        Returns
        -------
        q, v, a : (n,) ndarray
        """
        s = t - self.t0
        if s <= 0.0:
            return self.q[0].copy(), self.v[0].copy(), self.a[0].copy()
        if s >= self.duration:
            return self.q[-1].copy(), np.zeros_like(self.v[-1]), np.zeros_like(self.a[-1])
        k = min(int(np.searchsorted(self.times, s, side="right")) - 1, len(self.times) - 2)
        h, x = self.times[k + 1] - self.times[k], s - self.times[k]
        a0, a1 = self.a[k], self.a[k + 1]
        jerk = (a1 - a0) / h
        return (self.q[k] + self.v[k] * x + 0.5 * a0 * x * x + jerk * x ** 3 / 6.0,
                self.v[k] + a0 * x + 0.5 * jerk * x * x, a0 + jerk * x)

    def compiled_forms(self) -> tuple:
        """The compiled engine's form of each chosen joint (the tree kernel's).

        Returns
        -------
        tuple of ReferenceForm
        """
        joints = list(self.joints) if self.joints else list(range(self.q.shape[1]))
        knots = len(self.times) - 1
        return tuple(ReferenceForm(ReferenceKind.TRAJECTORY, (0.0, float(self.t0), float(knots)),
                                   tuple(np.concatenate((self.times, self.q[:, j], self.v[:, j], self.a[:, j])).tolist()))
                     for j in joints)

    def at(self, t: float):
        """The reference of the chosen joints at ``t`` (as :class:`~passivearm.plan.Quintic` gives it).

        Parameters
        ----------
        t : float
            [s].

        Returns
        -------
        values, velocities, accelerations : list of float
        """
        q, v, a = self.state(t)
        joints = list(self.joints) if self.joints else list(range(q.size))
        return q[joints].tolist(), v[joints].tolist(), a[joints].tolist()


@dataclasses.dataclass(frozen=True)
class OptimalSearch:
    """How the optimal motion was found.

    Attributes
    ----------
    objective : str
    duration : float
        The motion's length [s].
    solves : int
        Fixed-duration IPOPT solves.
    iterations : int
        IPOPT iterations over all of them.
    seconds : float
        Wall time of the search [s].
    tried : tuple of (float, bool)
        Each solve's duration [s] (for the free-final-time solve, the one it ended at) and whether
        a motion was found.
    """

    objective: str
    duration: float
    solves: int
    iterations: int
    seconds: float
    tried: tuple


class _IterationCap:
    """An IPOPT iteration callback that stops a solve after ``limit`` iterations (set per solve:
    the solver itself, built once, keeps one ``max_iter``)."""

    def __init__(self, opti):
        import casadi as ca

        sizes = {"x": opti.nx, "lam_x": opti.nx, "g": opti.ng, "lam_g": opti.ng, "lam_p": opti.np, "f": 1}
        cap = self

        class Callback(ca.Callback):
            def __init__(self):
                ca.Callback.__init__(self)
                self.construct("iteration_cap", {})

            def get_n_in(self):
                return ca.nlpsol_n_out()

            def get_n_out(self):
                return 1

            def get_name_in(self, i):
                return ca.nlpsol_out(i)

            def get_name_out(self, i):
                return "stop"

            def get_sparsity_in(self, i):
                return ca.Sparsity.dense(sizes[ca.nlpsol_out(i)], 1)

            def eval(self, arg):
                cap.count += 1
                return [1 if cap.count > cap.limit else 0]

        self.count, self.limit = 0, MAX_ITERATIONS
        self.callback = Callback()


class _Transcription:
    """The problem on ``knots`` intervals, built once and solved for several durations: a fixed
    duration (``low == high``) or the shortest in ``[low, high]`` (``time_weight > 0``)."""

    def __init__(self, arm: Arm, q0, goal, knots: int, velocity_margin: float, torque_margin: float,
                 acceleration_limit, effort, objective: str, held=()):
        import casadi as ca

        self.arm, self.knots, self.objective, self.held = arm, knots, objective, tuple(held)
        self.q0, self.goal = q0, goal = np.asarray(q0, dtype=float), np.asarray(goal, dtype=float)
        n, K = arm.n, knots
        f = inverse_dynamics_function(arm)
        opti = ca.Opti()
        self.opti = opti
        # The free joints' knots are the variables; a held (braked) joint is a constant row at its start.
        self.free = [j for j in range(n) if j not in self.held]
        self.released = [j for j in arm.passive if j not in self.held]
        m = len(self.free)
        self.Qf, self.Vf, self.Af = opti.variable(m, K + 1), opti.variable(m, K + 1), opti.variable(m, K + 1)
        self.T = opti.variable()
        self.low, self.high, self.time_weight = opti.parameter(), opti.parameter(), opti.parameter()
        opti.subject_to(opti.bounded(self.low, self.T, self.high))
        h = self.T / K
        Qf, Vf, Af = self.Qf, self.Vf, self.Af
        opti.subject_to(Qf[:, 1:] == Qf[:, :-1] + h * Vf[:, :-1] + h * h * (Af[:, :-1] / 3 + Af[:, 1:] / 6))
        opti.subject_to(Vf[:, 1:] == Vf[:, :-1] + h * (Af[:, :-1] + Af[:, 1:]) / 2)

        def rows(free, still):
            return ca.vertcat(*[free[self.free.index(j), :] if j in self.free else ca.MX(np.full((1, K + 1), still(j)))
                                for j in range(n)])

        self.Q = rows(Qf, lambda j: float(q0[j]))
        self.V, self.A = rows(Vf, lambda j: 0.0), rows(Af, lambda j: 0.0)
        Q, V, A = self.Q, self.V, self.A
        a0, a1 = A[:, :-1], A[:, 1:]
        Qm = Q[:, :-1] + h / 2 * V[:, :-1] + h * h * (a0 / 8 + (a1 - a0) / 48)
        Vm = V[:, :-1] + h / 2 * a0 + h * (a1 - a0) / 8
        Am = (a0 + a1) / 2
        tau, tau_m = f.map(K + 1)(Q, V, A), f.map(K)(Qm, Vm, Am)
        # Between knots v is quadratic and q cubic: their Bernstein control points bound them
        # (convex hull), so the limits hold on the whole motion, not only where it is sampled.
        v_inner = V[:, :-1] + h / 2 * a0
        q_inner = (Q[:, :-1] + h / 3 * V[:, :-1], Q[:, 1:] - h / 3 * V[:, 1:])
        passive, active = self.released, list(arm.active)
        limits = arm.limits
        # Constraints in units of each joint's effort (IPOPT converges far better on O(1) rows).
        scale = _torque_scales(arm, effort)
        # With no more motors than released passive joints (a pendubot; sequential release by one
        # motor) the motors' accelerations are all taken by the passive rows at the knots: rows at
        # the midpoints too would over-determine the motion.
        midpoints = len(active) > len(passive)
        for j in passive:
            opti.subject_to(tau[j, :] / scale[j] == 0)
            if midpoints:
                opti.subject_to(tau_m[j, :] / scale[j] == 0)
        self.effort = np.asarray(effort, dtype=float) * (1.0 - torque_margin)
        for i, j in enumerate(active):
            if math.isfinite(self.effort[i]):
                bound = self.effort[i] / scale[j]
                for row in (tau[j, :], tau_m[j, :]):
                    opti.subject_to(opti.bounded(-bound, row / scale[j], bound))
        for j in self.free:
            top = limits.velocity[j] * (1.0 - velocity_margin)
            if math.isfinite(top):
                for row in (V[j, :], v_inner[j, :]):
                    opti.subject_to(opti.bounded(-top, row, top))
            lo, hi = limits.lower[j] + POSITION_MARGIN, limits.upper[j] - POSITION_MARGIN
            for row in (Q[j, :], q_inner[0][j, :], q_inner[1][j, :]):
                if math.isfinite(lo):
                    opti.subject_to(row >= lo)
                if math.isfinite(hi):
                    opti.subject_to(row <= hi)
            if acceleration_limit is not None:
                opti.subject_to(opti.bounded(-acceleration_limit, A[j, :], acceleration_limit))
        opti.subject_to(Qf[:, 0] == q0[self.free])
        opti.subject_to(Vf[:, 0] == 0)
        opti.subject_to(Qf[:, K] == goal[self.free])
        opti.subject_to(Vf[:, K] == 0)
        for j in passive:  # the passive joints end unaccelerated: their brakes engage without a race
            opti.subject_to(A[j, K] == 0)
        effort_cost = sum(ca.sumsqr(tau[j, :] / scale[j]) for j in active) / (K + 1)
        smooth = ca.sumsqr(a1 - a0) / K
        opti.minimize(effort_cost + 1e-4 * smooth + self.time_weight * self.T)
        self.cap = _IterationCap(opti)
        opti.solver("ipopt", {"print_time": False, "expand": True, "iteration_callback": self.cap.callback},
                    {"print_level": 0, "max_iter": MAX_ITERATIONS, "sb": "yes", "tol": 1e-8, "constr_viol_tol": 1e-9,
                     "acceptable_iter": 0, "mu_strategy": "adaptive", "hessian_approximation": "limited-memory"})
        self.tau_function = f

    def initial_guess(self, duration: float):
        """The active joints on rest-to-rest quintics and the passive joints as the dynamics move
        them (released at rest, integrated by RK4): a motion whose passive rows are zero, though
        it misses the passive goal. IPOPT starts the first solve from it."""
        arm, K = self.arm, self.knots
        quintic = Quintic(self.q0, self.goal, duration)
        q, v, a = (np.array(part) for part in zip(*(quintic.at(t) for t in np.linspace(0.0, duration, K + 1))))
        passive = self.released
        if not passive:
            return q, v, a
        substeps, h = 8, duration / K / 8
        x, xd = self.q0[passive].copy(), np.zeros(len(passive))

        def passive_acceleration(t, x, xd):
            state_q, state_v, state_a = (np.array(part) for part in quintic.at(t))
            state_a[passive] = 0.0
            state_q[passive], state_v[passive] = x, xd
            M = arm.mass_matrix(state_q)
            rest = M[passive] @ state_a + arm.bias(state_q, state_v)[passive]
            return np.linalg.solve(M[np.ix_(passive, passive)], -rest)

        for k in range(K + 1):
            t = k * duration / K
            q[k, passive], v[k, passive] = x, xd
            a[k, passive] = passive_acceleration(t, x, xd)
            for i in range(substeps):  # RK4 to the next knot
                tau = t + i * h
                k1v, k1a = xd, passive_acceleration(tau, x, xd)
                k2v, k2a = xd + h / 2 * k1a, passive_acceleration(tau + h / 2, x + h / 2 * k1v, xd + h / 2 * k1a)
                k3v, k3a = xd + h / 2 * k2a, passive_acceleration(tau + h / 2, x + h / 2 * k2v, xd + h / 2 * k2a)
                k4v, k4a = xd + h * k3a, passive_acceleration(tau + h, x + h * k3v, xd + h * k3a)
                x = x + h / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)
                xd = xd + h / 6 * (k1a + 2 * k2a + 2 * k3a + k4a)
        return q, v, a

    def solve(self, duration, guess, *, shortest: float | None = None, max_iterations: int = MAX_ITERATIONS):
        """``(found, (q, v, a) at the knots, iterations, T)``: a motion of ``duration`` seconds, or
        with ``shortest`` the shortest motion of ``shortest`` to ``duration`` seconds, IPOPT
        started from ``guess`` (a motion of ``duration``) and stopped after ``max_iterations``."""
        q, v, a = guess
        opti = self.opti
        opti.set_value(self.low, duration if shortest is None else shortest)
        opti.set_value(self.high, duration)
        # Time in units of the longest duration against effort in units of the efforts: the
        # weight makes a 0.1 % shorter motion worth more than any effort the rows allow.
        opti.set_value(self.time_weight, 0.0 if shortest is None else 1e3 / duration)
        opti.set_initial(self.T, duration)
        opti.set_initial(self.Qf, q[:, self.free].T)
        opti.set_initial(self.Vf, v[:, self.free].T)
        opti.set_initial(self.Af, a[:, self.free].T)
        self.cap.count, self.cap.limit = 0, max_iterations
        try:
            solution = opti.solve()
            values = solution.value
            stats = solution.stats()
            found = stats["return_status"] in ("Solve_Succeeded", "Solved_To_Acceptable_Level")
        except RuntimeError:  # IPOPT gave up, or the cap stopped it
            values, stats, found = opti.debug.value, opti.stats(), False
        self.last_status = stats.get("return_status")
        result = (np.asarray(values(self.Q)).T, np.asarray(values(self.V)).T, np.asarray(values(self.A)).T)
        return found, result, int(stats.get("iter_count", 0)), float(values(self.T))


def _torque_scales(arm: Arm, effort) -> np.ndarray:
    """Per joint, the torque that is "one" in the optimizer's rows: the active joints' limits,
    the passive joints' URDF effort where finite (else the largest active one, else 1 N m)."""
    scale = np.ones(arm.n)
    active = list(arm.active)
    finite = [float(e) for e in effort if math.isfinite(e) and e > 0]
    fallback = max(finite) if finite else 1.0
    for j in range(arm.n):
        e = effort[active.index(j)] if j in active else arm.limits.effort[j]
        scale[j] = float(e) if math.isfinite(e) and e > 0 else fallback
    return scale


#: The most knots of a transcription (each adds a Pinocchio-in-CasADi dynamics evaluation).
MAX_KNOTS = 2000


def optimal_motion(arm: Arm, q0, goal, *, objective: str = "time", duration: float | None = None,
                   max_duration: float = 10.0, knots: int = KNOTS, velocity_margin: float = 0.08,
                   torque_margin: float = 0.10, acceleration_limit: float | None = None, torque_limit=None,
                   held=()):
    """The rest-to-rest joint motion from ``q0`` to ``goal`` with the passive joints unactuated.

    Parameters
    ----------
    arm : Arm
        An arm with a rigid-body tree (``load_urdf``).
    q0, goal : (n,) array_like
        Start and goal at rest [rad or m].
    objective : {"time", "effort"}
        ``"time"``: the shortest motion up to ``max_duration`` (bisection; a local optimum);
        ``"effort"``: the least squared torque (relative to the efforts) over ``duration``.
    duration : float, optional
        The motion's length for ``"effort"`` [s]; for ``"time"`` the longest allowed (default
        ``max_duration``).
    max_duration : float
        [s].
    knots : int
        Collocation intervals.
    velocity_margin, torque_margin : float
        Shares of the velocity limits and efforts kept in reserve (for the feedback).
    acceleration_limit : float, optional
        Largest |acceleration| of any joint [rad/s^2].
    torque_limit : float or (r,) array_like, optional
        The motors' limits [N m] (default the efforts).
    held : sequence of int
        Passive joints whose brakes stay engaged (sequential release): still at ``q0``, their
        goal must be their start.

    Returns
    -------
    trajectory : JointTrajectory
    search : OptimalSearch

    Raises
    ------
    ConfigurationError
        Bad input, or no motion within the duration bounds that keeps every limit (in numbers).
    """
    if objective not in OBJECTIVES:
        raise ConfigurationError(f"objective must be one of {list(OBJECTIVES)}, got {objective!r}")
    _checks.arm(arm)
    knots = _checks.integer(knots, "knots", low=4)
    if knots > MAX_KNOTS:
        raise ConfigurationError(f"knots must be at most {MAX_KNOTS}, got {knots}")
    _checks.finite_scalar(max_duration, "max_duration", positive=True)
    for name, value in (("velocity_margin", velocity_margin), ("torque_margin", torque_margin)):
        if not 0.0 <= _checks.finite_scalar(value, name) < 1.0:
            raise ConfigurationError(f"{name} must be in [0, 1), got {value}")
    if acceleration_limit is not None:
        acceleration_limit = _checks.finite_scalar(acceleration_limit, "acceleration_limit", positive=True)
    longest = _checks.finite_scalar(duration if duration is not None else max_duration, "duration", positive=True)
    if objective == "effort" and duration is None:
        raise ConfigurationError("objective='effort' needs a duration [s]")
    q0, goal = _checks.vector(q0, arm.n, "q0"), _checks.vector(goal, arm.n, "goal")
    held = _held(arm, held, q0, goal)
    effort = torque_limits(torque_limit, arm)
    problem = _Transcription(arm, q0, goal, knots, velocity_margin, torque_margin, acceleration_limit, effort,
                             objective, held)
    started, tried, iterations = time.perf_counter(), [], 0

    def attempt(T, guess, **options):
        nonlocal iterations
        found, values, count, reached = problem.solve(T, guess, **options)
        iterations += count
        tried.append((reached if found else float(T), bool(found)))
        return found, values, reached

    if objective == "effort":
        found, best, T = attempt(longest, problem.initial_guess(longest))
        if not found:
            raise ConfigurationError(f"no rest-to-rest motion of {longest:g} s with the passive joints unactuated "
                                     f"keeps every position, velocity and effort limit (margins "
                                     f"{velocity_margin:g}, {torque_margin:g})")
    else:
        T, best, lower = _first_feasible(arm, q0, goal, longest, attempt, problem)
        T, best = _shortest(arm, q0, goal, T, best, lower, attempt)
    search = OptimalSearch(objective, float(T), len(tried), iterations, time.perf_counter() - started, tuple(tried))
    return JointTrajectory(np.linspace(0.0, T, knots + 1), *best), search


def _first_feasible(arm, q0, goal, longest, attempt, problem):
    """The first duration with a motion, growing from a guess; and the longest tried without one.

    The guess is the longer of the velocity limits' (a quintic's peak speed is 1.875 times its
    mean; twice that leaves the passive joints room to swing) and the passive joints' pendulum
    period under gravity at the start (they swing at least once)."""
    released = problem.released
    T = min(longest, max(0.5, 2.0 * 1.875 * _fastest(arm, q0, goal), _pendulum_period(arm, q0, released)))
    lower = 0.0
    while True:
        found, values, _ = attempt(T, problem.initial_guess(T))
        if found:
            return T, values, lower
        lower = T
        if T >= longest:
            raise ConfigurationError(
                f"no rest-to-rest motion of at most {longest:g} s with the passive joints "
                f"{[arm.joints[j] for j in released]} unactuated keeps every position, velocity and effort limit "
                f"(IPOPT found none at {T:.3g} s)")
        T = min(longest, 1.5 * T)


def _fastest(arm: Arm, q0, goal) -> float:
    """The shortest rest-to-rest duration the velocity limits allow [s]: no joint averages more
    than its limit."""
    speed = np.where(np.isfinite(arm.limits.velocity), arm.limits.velocity, np.inf)
    return float(np.max(np.abs(goal - q0) / speed))


def _pendulum_period(arm: Arm, q, passive=None) -> float:
    """The longest small-swing period of the (released) passive joints as pendulums at ``q`` [s]:
    gravity's torque on joint p as ``G sin(q_p + c)``, ``G`` from its value and slope, over ``M_pp``."""
    rest, periods = np.zeros(arm.n), [0.0]
    for p in arm.passive if passive is None else passive:
        step = 1e-6
        moved = np.array(q, dtype=float)
        moved[p] += step
        g = arm.bias(q, rest)[p]
        amplitude = math.hypot(g, (arm.bias(moved, rest)[p] - g) / step)
        inertia = arm.mass_matrix(q)[p, p]
        if amplitude > 0 and inertia > 0:
            periods.append(2.0 * math.pi * math.sqrt(inertia / amplitude))
    return max(periods)


def _shortest(arm, q0, goal, T, best, lower, attempt):
    """The shortest motion near ``best`` (a motion of ``T`` seconds): one free-final-time solve
    started from it, its duration between the velocity limits' bound and ``T``; if IPOPT does
    not converge there, a bisection over fixed-duration solves, each warm-started from the last
    motion found, to :data:`TIME_TOLERANCE`."""
    bound = max(0.1 * T, _fastest(arm, q0, goal))
    found, values, shortest = attempt(T, best, shortest=bound)
    if found:
        return shortest, values
    lower = max(lower, 0.5 * T)
    near = shortest * (1.0 + TIME_TOLERANCE)  # where the free solve was heading: most likely a motion just above
    if near < T:
        found, values, _ = attempt(near, _rescaled(values, shortest, near), max_iterations=BISECTION_ITERATIONS)
        if found:
            T, best, lower = near, values, max(lower, shortest)
    while (T - lower) > TIME_TOLERANCE * T:
        middle = 0.5 * (T + lower)
        found, values, _ = attempt(middle, _rescaled(best, T, middle), max_iterations=BISECTION_ITERATIONS)
        if found:
            T, best = middle, values
        else:
            lower = middle
    return T, best


def _held(arm: Arm, held, q0, goal) -> tuple:
    """``held`` as sorted passive-joint indices, or ConfigurationError: passive joints, not all of
    them, each with its goal at its start."""
    try:
        indices = tuple(sorted({int(j) for j in held}))
    except (TypeError, ValueError):
        raise ConfigurationError(f"held lists passive joint indices, got {held!r}") from None
    if any(j not in arm.passive for j in indices) or len(indices) >= max(1, len(arm.passive)):
        raise ConfigurationError(f"held must list some of the passive joints {list(arm.passive)} (not all), got "
                                 f"{list(indices)}")
    moved = [arm.joints[j] for j in indices if abs(goal[j] - q0[j]) > 1e-12]
    if moved:
        raise ConfigurationError(f"held joints stay where they are: the goal moves {moved}")
    return indices


def _rescaled(values, T_from: float, T_to: float):
    """A motion of ``T_from`` stretched in time to ``T_to`` (the warm start of the next solve)."""
    q, v, a = values
    ratio = T_from / T_to
    return q, v * ratio, a * ratio * ratio


def _drive_of(arm: Arm, trajectory: JointTrajectory, drive, guard: float, held=()):
    """The drive joints (one per released passive joint) with the largest smallest |singularity
    measure| of the joint-space law along the plan, and that margin; or ConfigurationError."""
    passive, active = [j for j in arm.passive if j not in held], list(arm.active)
    if drive is not None:
        candidates = [_drive_indices(arm, drive, len(passive))]
    else:
        candidates = list(itertools.combinations(active, len(passive)))
    best = None
    for drivers in candidates:
        psi = passive + [j for j in active if j not in drivers]
        names = tuple(f"q:{arm.joints[j]}" for j in psi)
        margin = min(abs(coupled_motion(arm, q, v, np.zeros(arm.r), names, tol=0.0, held=held).measure)
                     for q, v in zip(trajectory.q, trajectory.v))
        if best is None or margin > best[0]:
            best = (margin, drivers, psi, names)
    margin, drivers, psi, names = best
    if margin < guard:
        raise ConfigurationError(f"the optimal motion passes within {margin:.3g} of a dynamic singular point of the "
                                 f"joint-space law for every drive (guard {guard:g}); it cannot be tracked")
    return drivers, psi, names, margin


def _drive_indices(arm: Arm, drive, count: int | None = None) -> tuple:
    """The drive joints' indices, or ConfigurationError: one active joint per released passive joint
    (the first ``count`` of ``drive``; default every passive joint)."""
    count = len(arm.passive) if count is None else count
    indices = tuple(arm.joint_index(name) for name in drive)
    if any(j not in arm.active for j in indices) or len(indices) < count or (count == len(arm.passive)
                                                                             and len(indices) != count):
        raise ConfigurationError(f"drive must name {count} active joint(s), one per released passive joint; got "
                                 f"{list(drive)} (active: {[arm.joints[j] for j in arm.active]})")
    return indices[:count]


def plan_optimal_ptp(arm: Arm, q0, goal, *, objective: str = "time", duration: float | None = None,
                     max_duration: float = 10.0, knots: int = KNOTS, velocity_margin: float = 0.08,
                     torque_margin: float = 0.10, acceleration_limit: float | None = None, drive=None,
                     lam: float = PTP_LAMBDA, dt: float = DEFAULT_DT, torque_limit=None, guard: float = 0.02,
                     settle_time: float = 0.1, final_time: float | None = None, position_tol=1e-4,
                     velocity_tol: float = 1e-3, engage_tol: float = 1e-3) -> PTPPlan:
    """A point-to-point plan whose release period is the optimal coupled motion (see the module docstring).

    Parameters
    ----------
    arm : Arm
        The controller's model, with a rigid-body tree (``load_urdf``); at most as many passive
        joints as motors.
    q0, goal : (n,) array_like
        Start and goal at rest [rad or m] (a revolute goal may move by whole turns, as for
        :func:`~passivearm.plan.plan_ptp`).
    objective, duration, max_duration, knots, velocity_margin, torque_margin, acceleration_limit
        As for :func:`optimal_motion`.
    drive : sequence of str, optional
        The active joints that compensate (one per passive joint); default the set with the
        largest coupling margin along the plan.
    lam : float
        Triple pole of the PID on the tracked joints [1/s].
    dt : float
        Control period [s].
    torque_limit : float or (r,) array_like, optional
        The motors' limits [N m] (default the efforts).
    guard : float
        Smallest |singularity measure| allowed along the plan and the run.
    settle_time : float
        Longest wait after the motion for the passive joints to settle before the brakes engage [s]
        (short: holding a passive joint still against gravity runs the drive away).
    final_time : float, optional
        Length of period (iii) [s] (default the shortest of a few that keeps the limits).
    position_tol, velocity_tol : float
        The brakes engage once every passive joint is this close to its goal [rad or m] and this
        slow [rad/s], or at the end of ``settle_time``.
    engage_tol : float
        Largest passive error at the brakes in the pre-simulation for the plan to be returned
        [rad or m].

    Returns
    -------
    PTPPlan
        Periods (ii) (the tracked optimal motion, brakes released) and (iii); ``optimal`` holds the
        search, ``trajectory`` the motion.

    Raises
    ------
    ConfigurationError
        Bad input; a start or goal the brakes and motors cannot hold; no motion within the
        duration bounds; a plan whose pre-simulation leaves a limit or misses the goal (in numbers).
    """
    _checks.arm(arm)
    q0 = _checks.start(arm, q0)
    goal = wrap_goal(arm, q0, _checks.vector(goal, arm.n, "goal"))
    if not arm.passive:
        raise ConfigurationError("the arm has no passive joint: there is nothing to swing")
    if len(arm.passive) > arm.r:
        raise ConfigurationError(f"{len(arm.passive)} passive joints and {arm.r} motors: the optimal plan releases "
                                 f"every brake at once and needs a motor per passive joint; use planner='periods' "
                                 f"(sequential release)")
    limit = torque_limits(torque_limit, arm)
    _check_holdable(arm, q0, goal, limit)
    gains = triple_pole_gains(lam)
    release, end, search, trajectory = optimal_release(
        arm, q0, goal, objective=objective, duration=duration, max_duration=max_duration, knots=knots,
        velocity_margin=velocity_margin, torque_margin=torque_margin, acceleration_limit=acceleration_limit,
        drive=drive, lam=lam, dt=dt, torque_limit=limit, guard=guard, settle_time=settle_time,
        position_tol=position_tol, velocity_tol=velocity_tol, engage_tol=engage_tol)
    tolerance = tuple(np.broadcast_to(np.asarray(position_tol, dtype=float), (arm.n,)).tolist())
    final = _final_period(arm, end[0], goal, gains, dt, limit, final_time, 1.5, tolerance, velocity_tol, end[1])
    return PTPPlan(arm, q0, goal, (release, final), dt, optimal=search, trajectory=trajectory)


def optimal_release(arm: Arm, q, goal, *, held=(), objective: str = "time", duration: float | None = None,
                    max_duration: float = 10.0, knots: int = KNOTS, velocity_margin: float = 0.08,
                    torque_margin: float = 0.10, acceleration_limit: float | None = None, drive=None,
                    lam: float = PTP_LAMBDA, dt: float = DEFAULT_DT, torque_limit=None, guard: float = 0.02,
                    settle_time: float = 0.1, position_tol=1e-4, velocity_tol: float = 1e-3, engage_tol: float = 1e-3):
    """Period (ii) of a release, the passive joints not in ``held`` swinging on the optimal motion
    from rest at ``q`` to ``goal`` (the held ones braked where they are), checked by pre-simulation.

    Parameters
    ----------
    arm : Arm
    q, goal : (n,) ndarray
        Start (at rest) and goal [rad or m]; ``goal`` of a held joint is ignored (it stays).
    held : sequence of int
        Passive joints braked through the period (sequential release).
    objective, duration, max_duration, knots, velocity_margin, torque_margin, acceleration_limit
        As for :func:`optimal_motion`.
    drive, lam, dt, torque_limit, guard, settle_time, position_tol, velocity_tol, engage_tol
        As for :func:`plan_optimal_ptp` (``drive``: its first names, one per released joint).

    Returns
    -------
    period : PTPPeriod
        Timed from its own start (``clock`` 0).
    end : ((n,) ndarray, (n,) ndarray)
        Where the pre-simulation ends: positions [rad or m] and velocities (the drive joints may
        still move when the passive ones have settled).
    search : OptimalSearch
    trajectory : JointTrajectory

    Raises
    ------
    ConfigurationError
        As :func:`plan_optimal_ptp`.
    """
    _checks.arm(arm)
    q = _checks.vector(q, arm.n, "q")
    target = _checks.vector(goal, arm.n, "goal").copy()
    held = _held(arm, held, q, q)  # the indices checked; a held joint's goal is where it is
    target[list(held)] = q[list(held)]
    released = [j for j in arm.passive if j not in held]
    limit = torque_limits(torque_limit, arm)
    if drive is not None:
        _drive_indices(arm, drive, len(released))  # refused before the search, not after it
    trajectory, search = optimal_motion(arm, q, target, objective=objective, duration=duration,
                                        max_duration=max_duration, knots=knots, velocity_margin=velocity_margin,
                                        torque_margin=torque_margin, acceleration_limit=acceleration_limit,
                                        torque_limit=limit, held=held)
    drivers, psi, names, margin = _drive_of(arm, trajectory, drive, guard, held)
    controller = OperationalController(arm, names, trajectory.of(psi), triple_pole_gains(lam), dt=dt,
                                       torque_limit=limit, tol=guard, held=held)
    tolerance = tuple(np.broadcast_to(np.asarray(position_tol, dtype=float), (arm.n,)).tolist())
    until = Settled(tuple(released), tuple(target[released].tolist()), trajectory.duration, tolerance, velocity_tol)
    length = math.ceil((trajectory.duration + settle_time) / dt - 1e-9) * dt
    label = (f"(ii) release {', '.join(arm.joints[j] for j in released)}: optimal swing in "
             f"{trajectory.duration:.3f} s, driven by {', '.join(arm.joints[j] for j in drivers)}")
    brakes = tuple(j in held for j in arm.passive)
    release = PTPPeriod(label, length, brakes, names, clock=0.0, _controller=controller, _until=until)
    result = _presimulate(arm, [Phase(release.duration, controller, brakes, label, until, 0.0)], q, dt)
    where = f"(the optimal motion of {trajectory.duration:.3f} s, drive {', '.join(arm.joints[j] for j in drivers)})"
    if result.stopped:
        raise ConfigurationError(f"refused: on the controller's model the tracked motion stops {result.stopped} {where}")
    reason = _check_torque(arm, result.tau, limit, f"tracking the motion {where}")
    if reason:
        raise ConfigurationError(f"refused: {reason}")
    miss = float(np.max(np.abs(result.q[-1, released] - target[released])))
    if miss > engage_tol:
        raise ConfigurationError(f"refused: on the controller's model the passive joints end {miss * 1e3:.3g} mrad from "
                                 f"their goal when the brakes engage (at most {engage_tol * 1e3:g}) {where}")
    seen = result.singularity[np.isfinite(result.singularity)]
    release = dataclasses.replace(release, predicted_min_singularity=float(np.min(np.abs(seen))) if seen.size else margin,
                                  predicted_peak_torque=float(np.max(np.abs(result.tau))))
    return release, (result.q[-1].copy(), result.qd[-1].copy()), search, trajectory
