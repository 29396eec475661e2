"""``plan_ptp``: the point-to-point planner by name -- the seed's three periods, the optimal
coupled motion for passive joints that carry gravity, or the first of them that can serve."""

from __future__ import annotations

from functools import partial

from .. import _checks
from .._defaults import DEFAULT_DT, PTP_LAMBDA
from .._words import PLANNERS as PLANNERS  # the planners of plan_ptp
from ..errors import ConfigurationError, DynamicSingularityError
from ..models.base import Arm
from .optimal import optimal_release, plan_optimal_ptp
from .ptp import CRUISE_VELOCITIES, MOVE_DURATIONS, PTPPlan, plan_periods


def plan_ptp(arm: Arm, q0, goal, *, planner: str = "auto", lam: float = PTP_LAMBDA, dt: float = DEFAULT_DT, torque_limit=None,
             guard: float = 0.02, accel_time: float = 0.2, settle_time: float = 1.5, final_time: float | None = None,
             position_tol=1e-7, velocity_tol: float = 1e-6, drive=None, durations=MOVE_DURATIONS,
             cruise_velocities=CRUISE_VELOCITIES) -> PTPPlan:
    """Plan a point-to-point move of ``arm`` from rest at ``q0`` to ``goal``.

    ``planner="periods"`` is the seed's three periods (:func:`~passivearm.plan.ptp.plan_periods`:
    the passive joints held still through the coupling while they are positioned, sequential
    release for more passive joints than motors). ``"optimal"`` is the optimal coupled motion
    (:func:`~passivearm.plan.plan_optimal_ptp`: the passive joints swing, for joints that carry
    gravity; needs an arm with a rigid-body tree). ``"auto"`` (the default) takes the three periods
    where they are feasible, else the optimal plan, and refuses with both reasons when neither
    serves. With more passive joints than motors the brakes are released one group at a time
    (sequential release): ``"optimal"`` swings every group, ``"auto"`` each group the three
    periods cannot position.

    Parameters
    ----------
    arm : Arm
    q0, goal : (n,) array_like
        Start and goal at rest [rad or m].
    planner : {"auto", "periods", "optimal"}
    lam, dt, torque_limit, guard, final_time, drive
        As for :func:`~passivearm.plan.ptp.plan_periods` (the optimal plan takes them too).
    accel_time, settle_time, position_tol, velocity_tol, durations, cruise_velocities
        The three periods' (see :func:`~passivearm.plan.ptp.plan_periods`); the optimal plan
        settles to at least 1e-4 rad and 1e-3 rad/s, within 0.1 s.

    Returns
    -------
    PTPPlan

    Raises
    ------
    ConfigurationError, DynamicSingularityError
        Bad input, an unknown planner, or a move no planner asked for can make (the reasons in numbers).
    """
    _checks.arm(arm)
    if planner not in PLANNERS:
        raise ConfigurationError(f"planner must be one of {list(PLANNERS)}, got {planner!r}")
    common = dict(lam=lam, dt=dt, torque_limit=torque_limit, guard=guard, final_time=final_time, drive=drive)
    sequential = len(arm.passive) > arm.r  # one group of brakes released at a time
    if planner == "optimal" and arm.tree is None:
        raise ConfigurationError(f"planner='optimal' needs an arm with a rigid-body tree (pa.load_urdf); "
                                 f"{type(arm).__name__} has none")
    swing = None
    if planner != "periods" and sequential and arm.tree is not None:
        swing = partial(_swing, arm, common, position_tol, velocity_tol)
    if planner == "optimal" and not sequential:
        return _optimal(arm, q0, goal, common, position_tol, velocity_tol)
    try:
        return plan_periods(arm, q0, goal, accel_time=accel_time, settle_time=settle_time, position_tol=position_tol,
                            velocity_tol=velocity_tol, durations=() if planner == "optimal" else durations,
                            cruise_velocities=cruise_velocities, swing=swing, **common)
    except (ConfigurationError, DynamicSingularityError) as refusal:
        if planner != "auto" or arm.tree is None or not arm.passive or sequential:
            raise
        try:
            return _optimal(arm, q0, goal, common, position_tol, velocity_tol)
        except ConfigurationError as other:
            raise ConfigurationError(f"{refusal}; the optimal planner: {other}") from None


def _swing(arm, common, position_tol, velocity_tol, q, goal, group, held):
    """A sequential release group's optimal swing (``plan_periods``' ``swing``)."""
    options = {k: v for k, v in common.items() if k != "final_time"}
    release, end, search, trajectory = optimal_release(arm, q, goal, held=held, position_tol=_loose(position_tol),
                                                       velocity_tol=max(1e-3, float(velocity_tol)), **options)
    return [release], end, search, trajectory


def _loose(position_tol) -> float:
    """The optimal swing's settle tolerance: at least 1e-4 rad."""
    return max(1e-4, float(max(_listed(position_tol))))


def _optimal(arm, q0, goal, common, position_tol, velocity_tol):
    return plan_optimal_ptp(arm, q0, goal, position_tol=_loose(position_tol),
                            velocity_tol=max(1e-3, float(velocity_tol)), **common)


def _listed(value):
    try:
        return list(value)
    except TypeError:
        return [value]
