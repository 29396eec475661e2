"""Moves of any arm's r coordinates along a quintic with the passive joints free (``passivearm move``)."""

from __future__ import annotations

import dataclasses
import math
import pathlib

import numpy as np

from .. import _checks
from .._defaults import DEFAULT_DT
from ..control import OperationalController, triple_pole_gains
from ..coordinates import ROTATION_NAMES, coordinates
from ..errors import ConfigurationError, DynamicSingularityError
from ..models.base import Arm
from ..models.rotations import exp3, log3, rotation_matrix
from ..plan import Quintic, RotationQuintic, TaskReference
from ..sim import Phase, SimulationResult, make_plant, simulate
from ..sim.cycle import MAX_SAMPLES
from .scenarios import variant_for

DT = DEFAULT_DT


@dataclasses.dataclass(frozen=True)
class MoveRun:
    """A checked move and its run.

    Attributes
    ----------
    controlled : tuple of str
        The r controlled coordinates.
    start, goal : tuple of float
        Their values at the start and their goals [m or rad] (rotation rows: ``log3(R)`` components).
    predicted : SimulationResult
        The pre-simulation on the controller's model (exact sensing), which kept every limit.
    result : SimulationResult
        The run on the plant (the model with ``payload``, on ``engine``).
    orientation : (3, 3) ndarray or None
        The goal orientation, when rotation rows are controlled.
    """

    controlled: tuple
    start: tuple
    goal: tuple
    predicted: SimulationResult
    result: SimulationResult
    orientation: np.ndarray | None = None

    def final_errors(self, arm: Arm | None = None) -> dict:
        """|value - goal| of each controlled coordinate at the end of the run [m or rad].

        With ``arm`` given, a rotation row's error is that component of ``log3(R_goal R^T)``.

        Parameters
        ----------
        arm : Arm, optional
            The arm (needed for rotation rows).

        Returns
        -------
        dict of str to float
        """
        errors = {}
        for name, g in zip(self.controlled, self.goal):
            if name in ROTATION_NAMES and arm is not None and self.orientation is not None:
                e = log3(self.orientation @ arm.tip_rotation(self.result.q[-1]).T)
                errors[name] = abs(float(e[ROTATION_NAMES.index(name)]))
            else:
                errors[name] = abs(float(self.result.coordinate(name)[-1]) - g)
        return errors

    def summary(self, arm: Arm, engine: str = "native", duration: float | None = None) -> list[str]:
        """The move in lines for people: what moved where, each coordinate's final error, the
        smallest |singularity measure| the controller met and the largest torque.

        Parameters
        ----------
        arm : Arm
            The arm the move ran on.
        engine : str
            Its engine, for the first line.
        duration : float, optional
            The move's length [s] (default the run's, hold included).

        Returns
        -------
        list of str
        """
        result = self.result
        duration = float(result.t[-1]) if duration is None else duration
        lines = [f"{arm.source}: {', '.join(self.controlled)} from {np.round(self.start, 5).tolist()} to "
                 f"{list(self.goal)} in {duration:g} s, passive {', '.join(arm.joints[j] for j in arm.passive)} "
                 f"free ({engine})"]
        for name, error in self.final_errors(arm).items():
            lines.append(f"  {name}: final error {error:.3g} {'m' if name in ('x', 'y', 'z') else 'rad'}")
        seen = np.abs(result.singularity[np.isfinite(result.singularity)])
        lines.append(f"  min |singularity measure| {seen.min() if seen.size else math.nan:.3g}, "
                     f"max |tau| {np.max(np.abs(result.tau)):.3g} N m")
        return lines

    def write(self, out, arm: Arm, *, guard: float | None = None) -> list:
        """Write the move into the folder ``out``: ``trajectory.csv``, ``move.png`` (every joint,
        coordinate and torque, the singularity measure against ``guard``) and ``arm.png`` (the arm
        in 3D along the move).

        Parameters
        ----------
        out : str or pathlib.Path
            An existing folder.
        arm : Arm
            The arm the move ran on.
        guard : float, optional
            The controller's singularity guard, drawn on the measure.

        Returns
        -------
        list of pathlib.Path
            The files written.
        """
        from ..viz import arm_figure, run_figure, save

        out = pathlib.Path(out)
        title = f"{pathlib.Path(arm.source).name}: {', '.join(self.controlled)} controlled"
        return [self.result.to_csv(out / "trajectory.csv"),
                save(run_figure(self.result, arm, title=title, guard=guard), out / "move.png"),
                save(arm_figure(arm, self.result, every=0.1, title=title), out / "arm.png")]


def _saturation(arm: Arm, result: SimulationResult):
    """The first sample at which a motor gives its whole effort in ``result``, as a message, or None."""
    effort = arm.limits.effort[list(arm.active)]
    if not np.isfinite(effort).any():
        return None
    hit = np.argwhere(np.abs(result.tau) >= effort * (1.0 - 1e-9))
    if not hit.size:
        return None
    k, j = (int(v) for v in hit[0])
    joint = arm.joints[arm.active[j]]
    return (f"joint {joint} needs more than its effort limit {effort[j]:.4g} N m at t = {result.t[k]:.3f} s "
            f"(try a longer duration)")


def _move_inputs(arm: Arm, controlled, goal, start, orientation):
    """The checked inputs of a move: start, coordinates, their rotation and other names, a single
    rotation's angle goal, and the goal values of the others."""
    start = arm.limits.home() if start is None else _checks.vector(start, arm.n, "start")
    outside = arm.limits.outside(start)
    if outside is not None:
        limits = arm.limits
        raise ConfigurationError(f"start: joint {arm.joints[outside]} at {start[outside]:.6g} is outside its position "
                                 f"limits [{limits.lower[outside]:.6g}, {limits.upper[outside]:.6g}]")
    coords = coordinates(arm, controlled)
    if len(coords) != arm.r:
        raise ConfigurationError(f"controlled={list(coords.names)} must name r = {arm.r} coordinates (one per motor)")
    rotations = [name for name in coords.names if name in ROTATION_NAMES]
    scalars = [name for name in coords.names if name not in ROTATION_NAMES]
    angle_goal = None
    if (len(rotations) == 1 and orientation is None and np.ndim(goal) == 1 and len(goal) == len(coords)):
        # One rotation row given as a value (a planar arm's rz): turn about that base axis.
        row = coords.names.index(rotations[0])
        angle_goal = (ROTATION_NAMES.index(rotations[0]), _checks.finite_scalar(goal[row], f"goal of {rotations[0]}"))
        goal = [v for i, v in enumerate(goal) if i != row]
    if np.ndim(goal) != 1 or len(goal) != len(scalars):
        raise ConfigurationError(f"goal needs one value per controlled coordinate that is not a rotation {scalars}, "
                                 f"got {np.size(goal)}")
    goal = _checks.vector(goal, len(scalars), "goal")
    if orientation is not None and not rotations:
        raise ConfigurationError(f"an orientation goal needs rx, ry or rz among the controlled coordinates "
                                 f"{list(coords.names)}")
    return start, coords, rotations, scalars, angle_goal, goal


def check_move(arm: Arm, controlled, goal, *, start=None, orientation=None) -> None:
    """Check a move's input as :func:`move_scenario` does, without planning or running it.

    Parameters
    ----------
    arm : Arm
    controlled : sequence of str
        r coordinates.
    goal : sequence of float
        Goals of the coordinates that are not rotations [m or rad].
    start : (n,) array_like, optional
        Start at rest [rad or m].
    orientation : optional
        Goal orientation of the tip.

    Raises
    ------
    ConfigurationError, CoordinateError
        Input a move cannot take (the message names it).
    """
    _move_inputs(arm, controlled, goal, start, orientation)


def move_scenario(arm: Arm, controlled, goal, *, start=None, orientation=None, duration: float = 1.0,
                  hold: float = 0.5, lam: float = 8.0, guard: float = 1e-3, payload: float = 0.0,
                  engine: str = "native", torque_limit=None, faults=(), sensors=None, seed: int | None = 0,
                  variant=None) -> MoveRun:
    """Move ``controlled`` from rest at ``start`` to ``goal`` along a quintic, passive joints free.

    Controlled rotation rows (``"rx"``, ``"ry"``, ``"rz"``) follow the tip's orientation from the
    start to ``orientation`` along a SLERP with the same timing (:class:`RotationQuintic`), with
    feedback on ``log3(R_ref R^T)``: controlling ``"rx"`` and ``"ry"`` with the start orientation
    keeps the tool axis where it is while the tip moves.

    The move is pre-simulated on ``arm`` (the controller's model): one that leaves a position or
    velocity limit, saturates a motor at its effort or meets a dynamic singular point is refused
    before it runs. Then it runs on the plant, ``arm`` with an unmodelled tip ``payload``.

    Parameters
    ----------
    arm : Arm
        The controller's model.
    controlled : sequence of str
        r coordinates (``"x"``, ``"y"``, ``"z"``, ``"rx"``, ``"ry"``, ``"rz"``, ``"q:<joint>"``).
    goal : sequence of float
        Goals of the controlled rows that are not rotations, in their order [m or rad]. When a
        single rotation row is controlled it may have a value too (in its place): the tip then
        turns about that base axis until the coordinate reads it (exact for a planar arm's
        ``"rz"``, its absolute angle).
    orientation : (3, 3) array_like, optional
        Goal orientation of the tip when rotation rows are controlled (see
        :mod:`passivearm.models.rotations` for quaternions and roll-pitch-yaw); default the
        start orientation.
    start : (n,) array_like, optional
        Start posture at rest [rad]; default ``arm.limits.home()``.
    duration, hold : float
        Length of the quintic and the time held at the goal afterwards [s].
    lam : float
        Triple pole of the PID [1/s].
    guard : float
        Smallest |singularity measure| allowed.
    payload : float
        Unmodelled tip payload of the plant [kg].
    engine : str
        ``"native"`` or ``"mujoco"``.
    torque_limit : float or (r,) array_like, optional
        Default the active joints' effort.
    faults : sequence of Fault or str
        Faults injected into the run on the plant (not into the pre-simulation).
    sensors : SensorModel, optional
        The sensing of the run on the plant (default exact, or the variant's), e.g. encoders with
        the velocity observer (``SensorModel(counts_per_rev=..., velocity="observer")``).
    seed : int, optional
        Its noise seed (default 0, as every scenario: the same call, the same run; None draws a fresh one).
    variant : Variant, optional
        Sensing, actuation and unmodelled friction of the run on the plant (``REALISTIC``,
        ``OBSERVER``, ``HARDWARE``), sized for this arm (:func:`~passivearm.experiments.variant_for`:
        its own motors, the realistic encoders); ``sensors`` replaces its sensing if given.

    Returns
    -------
    MoveRun
        Its ``result.stopped`` says why the run on the plant stopped early, if it did.

    Raises
    ------
    ConfigurationError
        Bad input, a start outside the limits, or a move whose pre-simulation leaves a limit.
    DynamicSingularityError
        The pre-simulated move meets a dynamic singular point.
    """
    _checks.arm(arm)
    start, coords, rotations, scalars, angle_goal, goal = _move_inputs(arm, controlled, goal, start, orientation)
    duration = _checks.finite_scalar(duration, "duration", positive=True)
    hold = _checks.finite_scalar(hold, "hold", nonnegative=True)
    payload = _checks.finite_scalar(payload, "payload", nonnegative=True)
    values = coords.value(arm, start)
    scalar_start = [v for name, v in zip(coords.names, values) if name not in ROTATION_NAMES]
    if rotations:
        R0 = arm.tip_rotation(start)
        R1 = R0 if orientation is None else rotation_matrix(orientation, "orientation")
        if angle_goal is not None:
            axis, value = angle_goal
            turn = np.zeros(3)
            turn[axis] = value - float(arm.tip_rotation_vector(start)[axis])
            R1 = exp3(turn) @ R0
        reference = TaskReference(coords.names, scalar=Quintic(scalar_start, goal, duration) if scalars else None,
                                  rotation=RotationQuintic(R0, R1, duration))
        goal_values = reference.at(duration)[0]
    else:
        reference = Quintic(values, goal, duration)
        goal_values = goal.tolist()
    controller = OperationalController(arm, coords.names, reference, triple_pole_gains(lam),
                                       dt=DT, torque_limit=torque_limit, tol=guard)
    if not (duration + hold) / DT < MAX_SAMPLES:
        raise ConfigurationError(f"duration + hold ({duration + hold} s) is more than {MAX_SAMPLES:.0e} samples")
    length = math.ceil((duration + hold) / DT - 1e-9) * DT
    phases = [Phase(length, controller, (False,) * len(arm.passive), f"{', '.join(coords.names)} controlled")]
    predicted = simulate(make_plant(arm, dt=DT), phases, start, dt=DT)
    if predicted.stopped:
        if predicted.stop_kind == "singular":
            seen = np.abs(predicted.singularity[np.isfinite(predicted.singularity)])
            raise DynamicSingularityError(f"refused: on the controller's model the move stops {predicted.stopped}",
                                          measure=float(seen.min()) if seen.size else 0.0, q=predicted.q[-1])
        raise ConfigurationError(f"refused: on the controller's model the move stops: {predicted.stopped}")
    saturated = _saturation(arm, predicted)
    if saturated:
        raise ConfigurationError(f"refused: on the controller's model {saturated}")
    plant_arm = arm.with_payload(payload) if payload else arm
    sensing = {}
    plant = make_plant(plant_arm, engine=engine, dt=DT)
    if variant is not None:
        variant = variant_for(arm, variant)
        plant = variant.plant(plant_arm, engine)
        sensing = {"sensors": variant.sensors, "actuator": variant.actuator, "seed": seed}
    if sensors is not None:
        sensing.update(sensors=sensors, seed=seed)
    result = simulate(plant, phases, start, dt=DT, faults=faults, **sensing)
    return MoveRun(coords.names, tuple(values.tolist()), tuple(goal_values), predicted, result,
                   None if not rotations else R1)
