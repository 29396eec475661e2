"""The seed's point-to-point experiment (section 2.2, Fig. 2) and its 100-run repeatability study."""

from __future__ import annotations

import dataclasses
import functools
import math
import pathlib

import numpy as np

from .. import _checks
from .._defaults import PTP_LAMBDA
from ..analysis.sweeps import Repeatability, repeatability
from ..errors import ConfigurationError
from ..models.two_link import TwoLinkArm
from ..plan import PTPPlan, goal_from_tip, inverse_kinematics, plan_ptp, ptp_errors
from ..sim import SimulationResult, simulate
from ..sim.loop import DEFAULT_SUPERVISION
from ..sim.observer import encoder_quanta
from .scenarios import COMPILED_VARIANTS, DT, IDEAL, REALISTIC, Variant, seed_start, variant_for

#: The default PTP goal [rad] (phi, psi) from the seed's start posture (the seed gives no numbers).
PTP_GOAL = (0.5, 0.9)
#: Torque limit the planner respects [N m] (the realistic actuator's).
PTP_TORQUE_LIMIT = REALISTIC.actuator.torque_limit
#: The seed's point-to-point results on hardware (section 2.2) [rad]: largest passive error, repeatability (std).
PAPER_PTP_ERROR, PAPER_PTP_STD = 1.3e-3, 1.7e-4


@dataclasses.dataclass(frozen=True)
class PTPRun:
    """A planned and simulated point-to-point move.

    Attributes
    ----------
    plan : PTPPlan
    result : SimulationResult
    passive_error, active_error : float
        Largest final |q - goal| over the passive and the active joints [rad].
    brakes_on : bool
        Whether every brake is engaged at the end.
    measured_passive_error : float
        ``passive_error`` from the encoders' last reading [rad] (NaN without one).
    """

    plan: PTPPlan
    result: SimulationResult
    passive_error: float
    active_error: float
    brakes_on: bool
    measured_passive_error: float = math.nan

    def summary(self) -> list[str]:
        """The run's end in lines for people: why it stopped (if it did), the errors, the brakes.

        Returns
        -------
        list of str
        """
        lines = [f"STOPPED: {self.result.stopped}"] if self.result.stopped else []
        lines.append(f"  passive error {self.passive_error:.3g} rad, active error {self.active_error:.3g} rad, "
                     f"brakes {'on' if self.brakes_on else 'OFF'} at the end, t = {self.result.t[-1]:.3f} s")
        return lines

    def write(self, out, *, title: str = "point-to-point", spatial: bool = False, gif: bool = False) -> list:
        """Write the run into the folder ``out``: ``trajectory.csv``, ``ptp.png`` (joints against
        their goals, the periods marked), ``stick.png`` (the arm's motion), with ``spatial``
        ``run.png`` too (every joint and torque), and with ``gif`` ``motion.gif``.

        Parameters
        ----------
        out : str or pathlib.Path
            An existing folder.
        title : str
            The figures' title.
        spatial : bool
            Draw the arm in 3D and every joint (an arm of a file), not the planar stick diagram of
            the seed's Fig. 2.
        gif : bool
            Also write the animation.

        Returns
        -------
        list of pathlib.Path
            The files written.
        """
        import matplotlib.pyplot as plt

        from ..viz import animate, arm_figure, ptp_figure, run_figure, save, stick_diagram

        out, arm = pathlib.Path(out), self.plan.arm
        written = [self.result.to_csv(out / "trajectory.csv"), save(ptp_figure(self.result, self.plan, title=title),
                                                                    out / "ptp.png")]
        if spatial:
            written += [save(run_figure(self.result, arm, title=title), out / "run.png"),
                        save(arm_figure(arm, self.result, every=0.1, title=title), out / "stick.png")]
        else:
            fig, ax = plt.subplots(figsize=(5.8, 5.6), constrained_layout=True)
            stick_diagram(arm, self.result, every=0.08, ax=ax, title=f"{title} (seed Fig. 2)")
            written.append(save(fig, out / "stick.png"))
        if gif:
            written.append(animate(arm, self.result, out / "motion.gif", title=title))
        return written


def write_repeatability(study: Repeatability, path, *, title: str | None = None) -> pathlib.Path:
    """The repeatability study's figure, against the seed's hardware accuracy and spread (section 2.2).

    Parameters
    ----------
    study : Repeatability
    path : str or pathlib.Path
    title : str, optional

    Returns
    -------
    pathlib.Path
    """
    from ..viz import repeatability_figure, save

    _checks.instance(study, Repeatability, "study")
    title = f"final passive joint error over {study.runs} runs" if title is None else title
    return save(repeatability_figure(study.errors, paper_std=PAPER_PTP_STD, paper_error=PAPER_PTP_ERROR, title=title),
                path)


def _tolerances(variant: Variant, arm):
    """Settling tests of the plan: tight for exact sensing, one encoder count for real encoders."""
    counts = variant.sensors.counts_per_rev
    if counts is None:
        return 1e-7, 1e-6
    return tuple(1.01 * q for q in encoder_quanta(counts, arm.revolute).tolist()), 0.02


def make_ptp_plan(goal=None, *, goal_xy=None, elbow: str = "down", variant: Variant = IDEAL, lam: float = PTP_LAMBDA) -> PTPPlan:
    """Plan the seed arm's move from x = 0.4 m, y = 0 to a joint goal or (by IK) a tip goal.

    Parameters
    ----------
    goal : (2,) array_like, optional
        Joint goal (phi, psi) [rad]; or
    goal_xy : (2,) array_like, optional
        Tip goal (x, y) [m].
    elbow : {"down", "up"}
        Branch of the tip goal's inverse kinematics.
    variant : Variant
        Sensing (sets the settling tolerances).
    lam : float
        Triple pole of the joint loops [1/s].

    Returns
    -------
    PTPPlan
    """
    model = TwoLinkArm()
    q0 = seed_start(model)
    if goal_xy is not None:
        goal = goal_from_tip(model, goal_xy, elbow=elbow)
    if isinstance(goal, (list, tuple, np.ndarray)) and len(goal) != 2:
        raise ConfigurationError(f"the seed arm's goal needs PHI PSI, got {len(goal)} values")
    goal = PTP_GOAL if goal is None else goal
    position_tol, velocity_tol = _tolerances(variant, model)
    return plan_ptp(model, q0, goal, lam=lam, dt=DT, torque_limit=PTP_TORQUE_LIMIT,
                    position_tol=position_tol, velocity_tol=velocity_tol)


def make_arm_ptp_plan(arm, q0=None, goal=None, *, goal_xy=None, variant: Variant = IDEAL, lam: float = PTP_LAMBDA,
                      torque_limit=None, drive=None, planner: str = "auto") -> PTPPlan:
    """Plan a point-to-point move of any arm (a URDF arm, say) from rest at ``q0`` to ``goal``.

    Parameters
    ----------
    arm : Arm
    q0 : (n,) array_like, optional
        Start at rest [rad or m]; default ``arm.limits.home()`` (zero where the limits allow, else
        mid-range).
    goal : (n,) array_like, optional
        Goal joint positions; or
    goal_xy : (2,) array_like, optional
        The tip's goal ``(x, y)`` [m], solved by :func:`passivearm.inverse_kinematics` from ``q0``.
    variant : Variant
        Sensing and tolerances (ideal or realistic).
    lam : float
        Triple pole of the joint PD loops [rad/s].
    torque_limit : float, optional
        Defaults to the active joints' ``arm.limits.effort``.
    drive : sequence of str, optional
        The active joints that drive the passive ones (default: chosen by the planner, see
        :func:`plan_ptp`).
    planner : {"auto", "periods", "optimal"}
        :func:`~passivearm.plan.plan_ptp`'s planner (default the three periods where feasible,
        else the optimal coupled motion).

    Returns
    -------
    PTPPlan

    Raises
    ------
    ConfigurationError
        Neither or both of ``goal`` and ``goal_xy``, or a goal of the wrong length.
    PlanningError
        A move the arm cannot make (the reason in numbers).
    """
    _checks.arm(arm)
    q0 = arm.limits.home() if q0 is None else _checks.vector(q0, arm.n, "q0")
    if (goal is None) == (goal_xy is None):
        raise ConfigurationError("give the goal as joint positions (goal) or as the tip's x, y (goal_xy), one of them")
    if goal_xy is not None:
        goal = inverse_kinematics(arm, goal_xy, names=("x", "y"), q0=q0)
    if np.shape(goal) != (arm.n,):
        raise ConfigurationError(f"the goal needs {arm.n} joint values for {list(arm.joints)}, got {np.size(goal)}")
    goal = _checks.vector(goal, arm.n, "goal")
    position_tol, velocity_tol = _tolerances(variant_for(arm, variant), arm)
    return plan_ptp(arm, q0, goal, lam=lam, dt=DT, torque_limit=torque_limit, drive=drive,
                    position_tol=position_tol, velocity_tol=velocity_tol, planner=planner)


def run_plan(plan: PTPPlan, *, variant: Variant = IDEAL, payload: float = 0.0, engine: str = "native",
             seed: int = 0, faults=(), supervision=DEFAULT_SUPERVISION) -> PTPRun:
    """Simulate ``plan`` on its arm (with an unmodelled ``payload`` [kg] at the tip) under ``variant``,
    with ``faults`` injected.

    Parameters
    ----------
    plan : PTPPlan
    variant : Variant
    payload : float
        Unmodelled tip mass [kg].
    engine : {"native", "mujoco"}
    seed : int
        Noise seed.
    faults : sequence of Fault
    supervision : Supervision or None
        The supervisor's thresholds (default on); None lets the compiled engine run the move.

    Returns
    -------
    PTPRun
    """
    _checks.instance(plan, PTPPlan, "plan")
    payload = _checks.finite_scalar(payload, "payload", nonnegative=True)
    result = _simulate_plan(plan, variant, payload, engine, seed, faults, supervision)
    errors = ptp_errors(plan, result)
    return PTPRun(plan, result, errors["passive_error"], errors["active_error"], errors["brakes_on"],
                  errors["measured_passive_error"])


def _simulate_plan(plan: PTPPlan, variant: Variant, payload: float, engine: str, seed: int, faults, supervision):
    variant = variant_for(plan.arm, variant)
    arm = plan.arm.with_payload(payload) if payload else plan.arm
    plant = variant.plant(arm, engine)
    return simulate(plant, plan.phases(), plan.q0, dt=DT, sensors=variant.sensors, actuator=variant.actuator, seed=seed,
                    faults=faults, supervision=supervision)


def _passive_errors(plan: PTPPlan, variant: Variant, supervised: bool, seed: int) -> tuple:
    """The final passive errors of one run: true, and from the encoders' last reading [rad or m]."""
    result = _simulate_plan(plan, variant, 0.0, "native", seed, (), DEFAULT_SUPERVISION if supervised else None)
    errors = ptp_errors(plan, result)
    return errors["errors"][list(plan.arm.passive)], errors["measured_errors"]


def ptp_repeatability(plan: PTPPlan, *, runs: int = 100, variant: Variant = REALISTIC, workers: int | None = None,
                      progress=None, supervised: bool = False) -> Repeatability:
    """Run ``plan`` ``runs`` times with different noise seeds (the seed: 100 runs, std 1.7e-4 rad);
    ``progress(done, total)`` after each.

    The runs are fault-free, so by default they run unsupervised (the trajectories are the
    supervised ones wherever the supervisor would not have stopped a run). On the seed's arm with
    ideal, realistic or observer sensing, supervised or not, they take the compiled engine
    (:mod:`passivearm.sim.compiled`, milliseconds a run) in this process; other arms and variants
    take the Python loop on ``workers`` processes.

    Parameters
    ----------
    plan : PTPPlan
    runs : int
    variant : Variant
    workers : int, optional
        Processes for the Python loop (default the CPUs).
    progress : callable, optional
    supervised : bool
        Run the fault supervisor too.

    Returns
    -------
    Repeatability
    """
    _checks.instance(plan, PTPPlan, "plan")
    workers = workers if workers is None else _checks.integer(workers, "workers", low=1)
    if plan.arm.kernels is not None and variant.name in COMPILED_VARIANTS:
        workers = 1  # the compiled engine: a pool's start-up would cost more than the runs
    return repeatability(functools.partial(_passive_errors, plan, variant, supervised), runs, workers=workers,
                         progress=progress)
