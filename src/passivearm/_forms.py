"""The compiled engine's vocabulary: what a reference, a controller, a phase's end test and a plant
hand to the whole-run kernel (:mod:`passivearm.sim.compiled`), as named records. The kernel's
integer codes are written here once; references, controllers, the point-to-point plan and the
native plant build these records (their ``compiled_form()``), the kernel's input assembly reads them.
"""

from __future__ import annotations

import dataclasses
import enum

#: How a compiled run ended, the kernels' return code: still running at its last sample, at a
#: dynamic singular point, a non-finite torque, the motion diverged, a reading it cannot use, a
#: fault the supervisor found, the true state out of the arm's limits (the tree engine).
RUNNING, SINGULAR, NONFINITE_TORQUE, DIVERGED, BAD_READING, FAULT, LIMIT = range(7)


class ReferenceKind(enum.IntEnum):
    """The references the kernel computes, each by the reference's own float function."""

    STEP = 0
    TRIANGLE = 1
    QUINTIC = 2
    VELOCITY_RAMP = 3
    #: A quintic to a goal from where the joint is when its phase starts (brake-locked, no reference given).
    QUINTIC_TO_GOAL = 4
    #: One row of an orientation reference (:class:`passivearm.references.RotationQuintic`, or a fixed
    #: rotation): ``(axis, w (3), T, t0, R0 (9, row-major))``, ``R(t) = exp3(s(u) w) R0``.
    ROTATION = 5
    #: One joint of a motion with accelerations piecewise linear between knots
    #: (:class:`passivearm.plan.optimal.JointTrajectory`): ``(0, t0, K)`` and its table, the knot
    #: times, positions, velocities and accelerations (K + 1 each).
    TRAJECTORY = 6


class ControllerKind(enum.IntEnum):
    """The controllers the kernel runs."""

    OPERATIONAL = 0
    BRAKE_LOCKED = 1


#: The most parameters a compiled reference has (an orientation row's axis, w, T, t0 and R0).
REFERENCE_PARAMETERS = 15


@dataclasses.dataclass(frozen=True)
class ReferenceForm:
    """A one-coordinate reference as the kernel computes it: its kind and float parameters (and,
    for a trajectory, its table of knots)."""

    kind: ReferenceKind
    parameters: tuple
    table: tuple = ()

    def __post_init__(self):
        if len(self.parameters) > REFERENCE_PARAMETERS:
            raise ValueError(f"a compiled reference has at most {REFERENCE_PARAMETERS} parameters, "
                             f"got {len(self.parameters)}")


@dataclasses.dataclass(frozen=True)
class ControllerForm:
    """A controller as the kernel runs it.

    Attributes
    ----------
    kind : ControllerKind
    constants : tuple of float
        The model's ``(A, B, k, L, D1, D2)`` (the seed's eq. 17).
    row : tuple of float
        The controlled coordinate's weights.
    gains : tuple of float
        ``(Kp, Kv, Ki)``.
    tol : float
        The law's singularity threshold.
    limit : float
        The motor's torque limit [N m] (inf: none).
    reference : ReferenceForm
    zero_row : float
        The law's zero-row length.
    """

    kind: ControllerKind
    constants: tuple
    row: tuple
    gains: tuple
    tol: float
    limit: float
    reference: ReferenceForm
    zero_row: float


@dataclasses.dataclass(frozen=True)
class SettledForm:
    """A phase that ends once ``joint`` is within ``position_tol`` of ``goal`` and slower than
    ``velocity_tol`` after ``t_end`` (the point-to-point planner's test)."""

    joint: int
    goal: float
    t_end: float
    position_tol: float
    velocity_tol: float

    def row(self) -> tuple:
        """The kernel's row: ``(1, joint, goal, t_end, position_tol, velocity_tol)``."""
        return (1.0, float(self.joint), self.goal, self.t_end, self.position_tol, self.velocity_tol)


#: The kernel's row of a phase without an end test.
NO_END_TEST = (0.0,) * 6


@dataclasses.dataclass(frozen=True)
class PlantForm:
    """The native plant on its closed-form path, as the kernel integrates it.

    Attributes
    ----------
    constants : tuple of float
        The true arm's ``(A, B, k, L, D1, D2)``.
    substeps : int
        RK4 steps per sample.
    coulomb : float
        The passive joint's Coulomb friction [N m].
    smoothing : float
        Its smoothing velocity [rad/s].
    effort : float
        The motor's limit [N m].
    """

    constants: tuple
    substeps: int
    coulomb: float
    smoothing: float
    effort: float


@dataclasses.dataclass(frozen=True)
class TreeControllerForm:
    """A controller on a URDF arm's compiled tree dynamics (:mod:`passivearm.models.tree`) as the
    tree kernel (:mod:`passivearm.sim.compiled_tree`) runs it.

    Attributes
    ----------
    kind : ControllerKind
    tree : tuple of ndarray
        The controller's model ``(P, I)`` (:func:`passivearm.models.tree.tree_arrays`).
    S, E : ndarray
        The controlled coordinates' selections (:class:`passivearm.coordinates.CoordinateSet`;
        zeros for a brake-locked controller).
    spec : ndarray of int64
        The coupling law's layout (:mod:`passivearm._law`; the brake-locked controller's is unused).
    zero_rows : tuple of float
        The law's linear and angular zero-row lengths.
    gains : tuple of float
        ``(Kp, Kv, Ki)``.
    tol : float
        The law's singularity threshold.
    limits : tuple of float
        Per motor, the torque limit [N m or N] (inf: none).
    references : tuple of ReferenceForm
        One per coordinate (a brake-locked controller's goal: ``QUINTIC_TO_GOAL`` ``(goal, duration)``).
    held : tuple of int
        The passive joints the controller keeps braked (sequential release).
    """

    kind: ControllerKind
    tree: tuple
    S: object
    E: object
    spec: object
    zero_rows: tuple
    gains: tuple
    tol: float
    limits: tuple
    references: tuple
    held: tuple = ()


@dataclasses.dataclass(frozen=True)
class TreePlantForm:
    """The native plant on a URDF arm's compiled tree dynamics, every brake holding.

    Attributes
    ----------
    tree : tuple of ndarray
        The true arm's ``(P, I)``.
    substeps : int
        RK4 steps per sample.
    coulomb : ndarray
        Per joint, the Coulomb friction [N m or N].
    smoothing : float
        Its smoothing velocity [rad/s].
    effort : ndarray
        Per motor, its limit [N m or N].
    active, passive : ndarray of int64
        The joints with motors and with brakes.
    """

    tree: tuple
    substeps: int
    coulomb: object
    smoothing: float
    effort: object
    active: object
    passive: object
