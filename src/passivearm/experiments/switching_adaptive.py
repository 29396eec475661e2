"""Beyond the seed: switching controlled coordinates around singular points, and learning the payload online."""

from __future__ import annotations

import dataclasses
import math
import pathlib

import numpy as np

from .._defaults import STEP_TARGETS
from ..analysis.metrics import max_deviation
from ..control import AdaptiveController, OperationalController, PayloadEstimator, triple_pole_gains
from ..models.two_link import TwoLinkArm
from ..plan import Quintic, Step, plan_switching
from ..sim import Phase, SimulationResult, make_plant, simulate
from ..viz import adaptive_figure, save, switching_figure
from .robustness import robustness_sweep, write_robustness
from .scenarios import (
    DEFAULT_LAMBDA,
    DT,
    IDEAL,
    SINGULARITY_GUARD,
    Variant,
    _check_target,
    _scenario_numbers,
    seed_start,
)

#: The switching scenario: y from 0 to this [m], from the seed's start, torque limit [N m].
SWITCH_GOAL_Y = 0.2
SWITCH_TORQUE_LIMIT = 20.0
SWITCH_CANDIDATES = (("q:psi",), ("q:phi",), ("x",))


@dataclasses.dataclass(frozen=True)
class SwitchingRun:
    """y alone against the planned switching sequence."""

    alone: SimulationResult
    switching: SimulationResult
    plan: object
    goal: float

    @property
    def switch_times(self) -> list:
        """Instants at which the controlled set changes [s] (segment starts, at sample instants)."""
        starts = np.cumsum([0.0] + [s.duration for s in self.plan.segments[:-1]])
        return starts[1:].tolist()

    def metrics(self) -> dict:
        y = self.switching.coordinate("y")
        return {
            "goal_y": self.goal,
            "y_alone_stopped": bool(self.alone.stopped),
            "y_alone_stop_time": float(self.alone.t[-1]) if self.alone.stopped else None,
            "y_alone_final_error": float(abs(self.alone.coordinate("y")[-1] - self.goal)),
            "switching_final_error": float(abs(y[-1] - self.goal)),
            "switching_stopped": bool(self.switching.stopped),
            "sequence": [list(s.controlled) for s in self.plan.segments],
            "targets": [list(s.target) for s in self.plan.segments],
            "switch_times": self.switch_times,
            "min_singularity_switching": float(np.nanmin(np.abs(self.switching.singularity))),
        }

    def summary(self) -> list[str]:
        """y alone against the switching sequence, in lines for people.

        Returns
        -------
        list of str
        """
        metrics = self.metrics()
        alone = (f"y alone: STOPPED {self.alone.stopped}" if self.alone.stopped else
                 f"y alone: reached y = {self.alone.coordinate('y')[-1]:.6f} m (no switching needed)")
        sequence = " -> ".join(f"{', '.join(s.controlled)} to {', '.join(f'{v:.4g}' for v in s.target)}"
                               for s in self.plan.segments)
        return [alone, f"planned sequence: {sequence}",
                f"switching instants [s]: {', '.join(f'{t:.3f}' for t in metrics['switch_times']) or 'none'}",
                f"switching: final |y - goal| = {metrics['switching_final_error']:.3g} m, "
                f"min |singularity measure| {metrics['min_singularity_switching']:.3f}"]

    def write(self, out) -> list:
        """Write ``trajectory.csv`` (the switching run) and ``switching.png`` (both runs) into the folder ``out``.

        Returns
        -------
        list of pathlib.Path
            The files written.
        """
        out = pathlib.Path(out)
        return [self.switching.to_csv(out / "trajectory.csv"),
                save(switching_figure(self, guard=SINGULARITY_GUARD), out / "switching.png")]


def switching_scenario(goal: float = SWITCH_GOAL_Y, *, candidates=SWITCH_CANDIDATES, lam: float = DEFAULT_LAMBDA,
                       torque_limit: float = SWITCH_TORQUE_LIMIT, hold: float = 0.5) -> SwitchingRun:
    """y to ``goal`` from x = 0.4 m, y = 0: y alone meets a dynamic singular point; the planned
    sequence of controlled sets reaches the goal."""
    arm = TwoLinkArm()
    goal = _check_target(arm, "y", goal)
    _scenario_numbers(lam=lam, hold=hold)
    q0 = seed_start(arm)
    gains = triple_pole_gains(lam)
    move = 2.0
    alone = OperationalController(arm, ("y",), Quintic([0.0], [goal], 0.8 * move), gains, dt=DT,
                                  torque_limit=torque_limit, tol=SINGULARITY_GUARD)
    plan = plan_switching(arm, q0, ("y",), [goal], candidates=candidates, lam=lam, dt=DT, torque_limit=torque_limit,
                          guard=SINGULARITY_GUARD, move_time=move)
    duration = plan.duration + hold
    alone_run = simulate(make_plant(arm, dt=DT), [Phase(duration, alone, (False,), "y alone")], q0, dt=DT)
    controller = plan.controller(arm, lam=lam, dt=DT, torque_limit=torque_limit, tol=SINGULARITY_GUARD)
    switching = simulate(make_plant(arm, dt=DT), [Phase(duration, controller, (False,), "switching sets")], q0, dt=DT)
    return SwitchingRun(alone_run, switching, plan, goal)


# -- online payload identification -------------------------------------------------------------

@dataclasses.dataclass(frozen=True)
class AdaptiveRun:
    controlled: str
    target: float
    payload: float
    fixed: SimulationResult
    adaptive: SimulationResult
    nominal: SimulationResult
    predicted_fixed: SimulationResult
    predicted_adaptive: SimulationResult
    estimates: np.ndarray

    def metrics(self) -> dict:
        c = self.controlled
        comp = "x" if c == "y" else "y"
        error = np.abs(self.estimates - self.payload)
        band = 0.05 * self.payload
        outside = np.nonzero(error > band)[0]
        converged = None if outside.size and outside[-1] == len(error) - 1 else float(
            self.adaptive.t[outside[-1] + 1] if outside.size else 0.0)
        transient_fixed = max_deviation(self.fixed.coordinate(c), self.nominal.coordinate(c))
        transient_adaptive = max_deviation(self.adaptive.coordinate(c), self.nominal.coordinate(c))
        deviation_fixed = max_deviation(self.fixed.coordinate(comp), self.predicted_fixed.coordinate(comp))
        deviation_adaptive = max_deviation(self.adaptive.coordinate(comp), self.predicted_adaptive.coordinate(comp))
        return {
            "true_payload": self.payload,
            "final_estimate": float(self.estimates[-1]),
            "final_estimate_error": float(abs(self.estimates[-1] - self.payload)),
            "convergence_time_5pct": converged,
            "controlled_transient_fixed": transient_fixed,
            "controlled_transient_adaptive": transient_adaptive,
            # With no payload the fixed model is exact: no transient to compare against (NaN).
            "controlled_transient_ratio": transient_adaptive / transient_fixed if transient_fixed else math.nan,
            "compensating_deviation_fixed": deviation_fixed,
            "compensating_deviation_adaptive": deviation_adaptive,
            "compensating_deviation_ratio": deviation_adaptive / deviation_fixed if deviation_fixed else math.nan,
        }

    def summary(self) -> list[str]:
        """The identification in lines for people: each metric, ``not converged`` where it has no value.

        Returns
        -------
        list of str
        """
        return [f"  {key:>32}: {value:.6g}" if value is not None else f"  {key:>32}: not converged"
                for key, value in self.metrics().items()]

    def write(self, out) -> list:
        """Write ``trajectory.csv`` (the adaptive run) and ``adaptive.png`` into the folder ``out``.

        Returns
        -------
        list of pathlib.Path
            The files written.
        """
        out = pathlib.Path(out)
        return [self.adaptive.to_csv(out / "trajectory.csv"), save(adaptive_figure(self), out / "adaptive.png")]


def adaptive_scenario(controlled: str = "y", target: float | None = None, *, payload: float = 0.5,
                      duration: float = 3.0, lam: float = DEFAULT_LAMBDA, variant: Variant = IDEAL,
                      seed: int = 0) -> AdaptiveRun:
    """Section 5.4's step with an unmodelled payload, fixed model against online identification.

    The compensating deviation compares each run with the pre-simulation of the model its
    controller ends with: the nominal model for the fixed controller, the identified payload for
    the adaptive one. The controlled transient is the largest deviation from the exact-model run.

    Parameters
    ----------
    controlled : {"y", "x"}
    target : float, optional
        Step target [m] (default 0.05 for y, 0.45 for x).
    payload : float
        The plant's unmodelled tip payload [kg].
    duration : float
        [s].
    lam : float
        Triple pole [1/s].
    variant : Variant
        Sensing and actuation of the three runs on the plant (``IDEAL``, ``REALISTIC``, or
        ``OBSERVER``: realistic with the model-based velocity observer); the pre-simulations are ideal.
    seed : int
        Noise seed.

    Returns
    -------
    AdaptiveRun
        ``estimates`` are what the adaptive controller identified from the readings it was given.
    """
    _scenario_numbers(duration=duration, lam=lam, payload=payload)
    target = STEP_TARGETS.get(controlled, STEP_TARGETS["x"]) if target is None else _check_target(TwoLinkArm(), controlled, target)
    model = variant.seed_arm()  # the ideal variant: an unlimited motor
    q0 = seed_start(model)
    gains = triple_pole_gains(lam)
    reference = Step([target])
    limit = variant.actuator.torque_limit
    plant = lambda: variant.plant(model.with_payload(payload))  # noqa: E731

    def run(controller, arm_plant, sensed=True):
        phases = [Phase(duration, controller, (False,), controller.__class__.__name__)]
        if not sensed:
            return simulate(arm_plant, phases, q0, dt=DT)
        return simulate(arm_plant, phases, q0, dt=DT, sensors=variant.sensors, actuator=variant.actuator, seed=seed)

    fixed_controller = OperationalController(model, (controlled,), reference, gains, dt=DT, torque_limit=limit)
    fixed = run(fixed_controller, plant())
    nominal = run(fixed_controller, make_plant(model, dt=DT), sensed=False)
    estimator = PayloadEstimator(model, dt=DT)
    adaptive_controller = AdaptiveController(model, (controlled,), reference, gains, estimator=estimator, dt=DT,
                                             torque_limit=limit)
    adaptive = run(adaptive_controller, plant())
    estimates = np.array(adaptive_controller.estimates)
    identified = model.with_payload(float(estimates[-1]))
    predicted_adaptive = run(OperationalController(identified, (controlled,), reference, gains, dt=DT, torque_limit=limit),
                             make_plant(identified, dt=DT), sensed=False)
    return AdaptiveRun(controlled, target, payload, fixed, adaptive, nominal, nominal, predicted_adaptive, estimates)


def _switching_task(out, config):
    run = switching_scenario()
    save(switching_figure(run, guard=SINGULARITY_GUARD), out / "switching.png")
    return "switching", run.metrics(), [("switching.png", "Beyond the seed: y alone (red) stops at a dynamic "
                                         "singular point; the planned sequence of controlled sets (switching "
                                         "instants dashed) reaches the goal.")]


def _adaptive_task(out, config):
    entry, figures = {}, []
    for controlled in ("y", "x"):
        run = adaptive_scenario(controlled, duration=2.5 if config.quick else 3.0)
        entry[controlled] = run.metrics()
        save(adaptive_figure(run), out / f"adaptive_{controlled}.png")
        figures.append((f"adaptive_{controlled}.png", f"Beyond the seed: the 0.5 kg payload identified online while "
                                                      f"{controlled} steps; the controlled coordinate's transient "
                                                      "and the compensating coordinate's deviation from its "
                                                      "pre-simulation shrink."))
    return "adaptive", entry, figures


def _robustness_task(out, config):
    rows = robustness_sweep("y", payloads=(0.0, 0.5, 1.0) if config.quick else (0.0, 0.25, 0.5, 1.0),
                            scales=(0.8, 1.0, 1.2), duration=2.5 if config.quick else 3.0)
    write_robustness(rows, out, controlled="y")
    entry = {"rows": [dataclasses.asdict(r) for r in rows],
             "max_final_error": max(r.final_error for r in rows),
             "max_extra_transient": max(r.extra_transient for r in rows)}
    return "robustness", entry, [("robustness.png", "Robustness: the step of y on plants with unmodelled payloads "
                                  "and scaled masses; the error still vanishes, the transient grows with the model error.")]


TASKS = (_switching_task, _adaptive_task, _robustness_task)
