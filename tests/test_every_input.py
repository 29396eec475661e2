"""Every public callable of passivearm, one bad argument at a time.

Each callable has a valid example call below (``CALLS``); the tests check that the list covers
every public name (a new function without an example fails), then replace one argument of the
example by a value of a bad class -- non-finite, huge, tiny, empty, wrong shape, wrong type -- drawn
by Hypothesis. An invalid value (NaN, inf, text for a number, an array of complex, bools, dates
or strings, the wrong length or rank, None where None means nothing) must be refused with a
documented error: a ``ValueError`` subclass naming the problem, or ``TypeError``. An extreme but
well-formed value (1e308, 5e-324, 0, -1) may be refused the same way or answered; an answer's
numbers are finite. Nothing else -- no ``IndexError``, ``ZeroDivisionError``, ``KeyError``, a
numba typing error, an ``OverflowError`` or a silent NaN.
"""

from __future__ import annotations

import dataclasses
import importlib
import inspect
import math
import pkgutil

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import passivearm as pa
from passivearm import safety
from passivearm.analysis import metrics, operations, singularity
from passivearm.analysis import sweeps as analysis_sweeps
from passivearm.control import adaptive, controllers, gains, switching
from passivearm.experiments import move, ptp, robustness, scenarios, switching_adaptive
from passivearm.models import rotations
from passivearm.plan import ik, planners, switch_planner
from passivearm.plan import ptp as ptp_plan
from passivearm.references import Quintic, Ramp, RotationQuintic, Step, TaskReference, Triangle, VelocityRamp
from passivearm.sim import cycle, drives, friction, loop, observer, plant, result, sensors, simulated_arm
from passivearm.supervisor import Supervision, Supervisor
from passivearm.viz import plots
from passivearm.viz import switching_adaptive as viz_beyond

sweeps = importlib.import_module("passivearm.experiments.sweep")  # the module (the package exports the function)

DOCUMENTED = (ValueError, TypeError)

#: Public names that take no argument a user passes: records the package returns (built from
#: what a computation wrote), protocols, enums and the abstract base.
RECORDS = {
    "analysis.metrics.StepMetrics", "analysis.metrics.TrackingMetrics", "analysis.singularity.JointSingularityMap",
    "analysis.singularity.SingularityMap", "analysis.sweeps.Repeatability", "control.controllers.PIDState",
    "coupling.CoupledMotion", "models.base.Terms", "models.base.Arm", "experiments.move.MoveRun",
    "experiments.ptp.PTPRun", "experiments.robustness.RobustnessRow", "experiments.scenarios.ScenarioRun",
    "plan.optimal.JointTrajectory", "plan.optimal.OptimalSearch", "plan.switch_planner.SwitchPlan",
    "plan.ptp.PTPPeriod", "plan.ptp.PTPPlan", "sim.plant.PlantState", "sim.protocols.ArmIO",
    "sim.result.SimulationResult", "sim.stops.StopKind", "supervisor.FaultRecord", "coordinates.CoordinateSet",
    "models.urdf.PinocchioArm", "control.switching.Segment", "experiments.maps.MapRun",
}
#: Public names whose bad input other tests sweep with their own strategies (a slow solver).
ELSEWHERE = {
    "plan.optimal.optimal_motion": "test_the_optimal_planner_refuses_invalid_arguments_before_solving (one solve takes seconds)",
    "plan.optimal.plan_optimal_ptp": "test_the_optimal_planner_refuses_invalid_arguments_before_solving",
}


def public_names() -> set:
    names = set()
    modules = ["passivearm"] + [m.name for m in pkgutil.walk_packages(pa.__path__, "passivearm.")
                                if not m.name.rsplit(".", 1)[-1].startswith("_")]
    for module_name in modules:
        module = importlib.import_module(module_name)
        for name in getattr(module, "__all__", ()):
            obj = getattr(module, name)
            if not callable(obj) or (isinstance(obj, type) and issubclass(obj, BaseException)):
                continue
            names.add(f"{obj.__module__}.{obj.__qualname__}".removeprefix("passivearm."))
    return names


class Ctx:
    """The valid objects the example calls are built of (built once)."""

    def __init__(self, planar3, tmp):
        self.seed = pa.TwoLinkArm()
        self.urdf = planar3
        self.gains = gains.triple_pole_gains(10.0)
        self.ref = Quintic((0.0,), (0.05,), 0.2)
        self.controller = controllers.OperationalController(self.seed, ("y",), self.ref, self.gains)
        self.phase = cycle.Phase(0.04, self.controller, (False,))
        self.plant = plant.make_plant(self.seed)
        self.run = scenarios.step_scenario("y", 0.05, duration=0.1)
        self.result = self.run.result
        self.csv = tmp / "run.csv"
        self.result.to_csv(self.csv)
        self.plan = ptp.make_ptp_plan()
        self.smap = singularity.singularity_map(self.seed, resolution=5)
        self.jmap = singularity.joint_singularity_map(self.seed, ("y",), ("phi", "psi"), resolution=5)
        self.estimator = adaptive.PayloadEstimator(self.seed)
        self.rows = robustness.robustness_sweep(payloads=(0.0,), scales=(1.0,), duration=0.1)
        self.study = analysis_sweeps.repeatability(_passive_errors, 4, workers=1)
        self.tmp = tmp
        self.urdf_text = pa.serial_chain_urdf("c", [("j0", "0 0 1", "0 0 0", 0.3, 1.0), ("j1", "0 0 1", "0 0 0", 0.3, 1.0)])
        self.urdf_path = tmp / "c.urdf"
        self.urdf_path.write_text(self.urdf_text)
        self.table = sweeps.sweep(sweeps.SweepSpec("step", {"payload": (0.0, 0.5)}, runs=2, seed=0,
                                                   settings={"controlled": "y", "duration": 0.1}), engine="serial")
        self.switching = switching_adaptive.switching_scenario(hold=0.05)
        self.adaptive = switching_adaptive.adaptive_scenario(duration=0.2)


def _passive_errors(seed: int) -> np.ndarray:
    """A repeatability run: the passive error of a seeded random walk [rad]."""
    return np.random.default_rng(seed).normal(size=1) * 1e-4


def calls(c: Ctx) -> dict:
    """name -> (callable, keyword arguments of a valid call)."""
    seed, urdf, q2, qd2 = c.seed, c.urdf, [0.3, 1.2], [0.1, -0.2]
    q3 = [0.4, 0.9, -0.6]

    return {
        # the law and the models
        "coupling.coupling_torque": (pa.coupling_torque, dict(arm=seed, q=q2, qd=qd2, acc=[1.0], controlled=("y",), tol=1e-6)),
        "coupling.coupled_motion": (pa.coupled_motion, dict(arm=urdf, q=q3, qd=[0.1, 0.2, 0.3], acc=[0.5, -1.0],
                                                             controlled=("x", "z"), tol=1e-6)),
        "coupling.dynamic_singularity": (pa.dynamic_singularity, dict(arm=urdf, q=q3, controlled=("x", "z"))),
        "coupling.eq14_torque": (pa.eq14_torque, dict(arm=seed, q=q2, qd=qd2, acc=[1.0], controlled=("y",),
                                                       compensating=("x",))),
        "coupling.compensating_accelerations": (pa.compensating_accelerations, dict(
            arm=seed, q=q2, qd=qd2, acc=[1.0], controlled=("y",), compensating=("x",), tol=1e-6)),
        "coupling.CouplingLaw": (pa.CouplingLaw, dict(arm=urdf, controlled=("x", "z"))),
        "coordinates.coordinates": (pa.coordinates, dict(arm=urdf, names=("x", "z"))),
        "coordinates.coordinate_names": (pa.coordinate_names, dict(arm=urdf)),
        "plan.ik.inverse_kinematics": (ik.inverse_kinematics, dict(arm=seed, target=[0.4, 0.1], tol=1e-10)),
        "models.two_link.TwoLinkArm": (pa.TwoLinkArm, dict(m1=2.0, m2=1.0, L=0.3, D1=2.2, JM=0.24, payload=0.0, D2=0.0,
                                                             effort=20.0)),
        "models.urdf.load_urdf": (pa.load_urdf, dict(path=c.urdf_path, passive=["j1"], tip="tool",
                                                       friction={"j0": 0.5}, gravity=(0.0, 0.0, -9.81))),
        "models.load.load_arm": (pa.load_arm, dict(path=c.urdf_path, passive=["j1"], tip="tool", friction={"j0": 0.5},
                                                   gravity=(0.0, 0.0, -9.81), balance_inertia=False)),
        "models.chain.serial_chain_urdf": (pa.serial_chain_urdf, dict(name="c", links=[("j0", "0 0 1", "0 0 0", 0.3, 1.0)],
                                                                         radius=0.02)),
        "models.rotations.exp3": (rotations.exp3, dict(w=[0.1, 0.2, 0.3])),
        "models.rotations.log3": (rotations.log3, dict(R=np.eye(3))),
        "models.rotations.relative_angle": (rotations.relative_angle, dict(R_a=np.eye(3), R_b=rotations.exp3([0, 0, 0.2]))),
        "models.rotations.rotation_angle": (rotations.rotation_angle, dict(R=rotations.exp3([0, 0, 0.2]))),
        "models.rotations.rotation_from_quaternion": (rotations.rotation_from_quaternion, dict(w=1.0, x=0.0, y=0.0, z=0.0)),
        "models.rotations.rotation_from_rpy": (rotations.rotation_from_rpy, dict(roll=0.1, pitch=0.2, yaw=0.3)),
        "models.rotations.rotation_matrix": (rotations.rotation_matrix, dict(value=np.eye(3))),
        # control
        "control.gains.Gains": (gains.Gains, dict(Kv=30.0, Kp=300.0, Ki=1000.0)),
        "control.gains.triple_pole_gains": (gains.triple_pole_gains, dict(lam=10.0)),
        "control.gains.pole_placement_gains": (gains.pole_placement_gains, dict(poles=[-8.0, -10.0, -12.0])),
        "control.controllers.OperationalController": (controllers.OperationalController, dict(
            arm=seed, controlled=("y",), reference=c.ref, gains=c.gains, dt=0.002, torque_limit=20.0, tol=1e-6)),
        "control.controllers.BrakeLockedController": (controllers.BrakeLockedController, dict(
            arm=seed, gains=c.gains, goal=[0.5], duration=1.0, dt=0.002, torque_limit=20.0)),
        "control.controllers.TorqueSequence": (controllers.TorqueSequence, dict(tau=[[0.1], [0.2]], dt=0.002)),
        "control.switching.SequenceController": (switching.SequenceController, dict(
            arm=seed, segments=[switching.Segment(("y",), (0.05,), 1.0)], gains=c.gains, dt=0.002, arrive=0.8)),
        "control.switching.SwitchingController": (switching.SwitchingController, dict(
            arm=seed, primary=("y",), reference=c.ref, candidates=[("q:psi",)], gains=c.gains, dt=0.002,
            switch_below=0.08, return_above=0.15, blend_time=0.3, dwell=0.1)),
        "control.adaptive.AdaptiveController": (adaptive.AdaptiveController, dict(
            model=seed, controlled=("y",), reference=c.ref, gains=c.gains, dt=0.002, resolution=1e-3, min_updates=10)),
        "control.adaptive.PayloadEstimator": (adaptive.PayloadEstimator, dict(
            model=seed, dt=0.002, forgetting=0.999, cutoff_hz=20.0, excitation=1e-3, max_payload=5.0,
            initial_covariance=1e6)),
        "control.adaptive.payload_regressor": (adaptive.payload_regressor, dict(arm=seed, q=q2, qd=qd2, qdd=[0.5, 0.1])),
        "control.adaptive.estimate_history": (adaptive.estimate_history, dict(estimator=c.estimator, result=c.result)),
        # references
        "references.Quintic": (Quintic, dict(start=(0.0,), goal=(0.05,), duration=1.0, t0=0.0)),
        "references.Ramp": (Ramp, dict(start=(0.0,), speed=(0.1,), t0=0.0)),
        "references.RotationQuintic": (RotationQuintic, dict(start=np.eye(3), goal=rotations.exp3([0, 0, 0.3]),
                                                              duration=1.0, t0=0.0)),
        "references.Step": (Step, dict(target=(0.05,))),
        "references.TaskReference": (TaskReference, dict(names=("y",), scalar=c.ref)),
        "references.Triangle": (Triangle, dict(start=(0.0,), speed=(0.1,), rise=1.0, t0=0.0)),
        "references.VelocityRamp": (VelocityRamp, dict(start=(0.0,), velocity=(0.1,), duration=1.0, t0=0.0)),
        # simulation
        "sim.loop.simulate": (loop.simulate, dict(plant=c.plant, phases=[c.phase], q0=q2, qd0=[0.0, 0.0], dt=0.002,
                                                   seed=1)),
        "sim.simulated_arm.SimulatedArm": (simulated_arm.SimulatedArm, dict(plant=c.plant, q0=q2, qd0=[0.0, 0.0],
                                                                             dt=0.002, seed=1)),
        "safety.run_loop": (lambda **kw: safety.run_loop(simulated_arm.SimulatedArm(c.plant, q2, dt=kw.pop("dt")), **kw),
                            dict(arm=seed, phases=[c.phase], dt=0.002)),
        "sim.plant.model_step": (plant.model_step, dict(arm=urdf, dt=0.002)),
        "sim.plant.make_plant": (plant.make_plant, dict(arm=seed, engine="native", dt=0.002, substeps=2,
                                                         passive_coulomb=0.0, holding_torque=math.inf)),
        "sim.plant.NativePlant": (plant.NativePlant, dict(arm=seed, substeps=2, passive_coulomb=0.0)),
        "sim.plant.MujocoPlant": (plant.MujocoPlant, dict(arm=seed, substeps=4, dt=0.002, passive_coulomb=0.0)),
        "sim.plant.impact_velocities": (plant.impact_velocities, dict(arm=seed, q=q2, qd=qd2, held=[1])),
        "sim.cycle.Phase": (cycle.Phase, dict(duration=0.1, controller=c.controller, brakes=(False,), label="move")),
        "sim.cycle.whole_steps": (cycle.whole_steps, dict(duration=0.1, dt=0.002)),
        "sim.drives.Drive": (drives.Drive, dict(stiffness=1e4, motor_inertia=1e-3, motor_damping=0.0, damping=0.0,
                                                 lost_motion=0.0)),
        "sim.friction.StickSlip": (friction.StickSlip, dict(static=0.05, kinetic=0.03, stribeck=0.01)),
        "sim.observer.ObserverSettings": (observer.ObserverSettings, dict(acceleration_noise=0.2, disturbance_rate=10.0)),
        "sim.observer.VelocityObserver": (observer.VelocityObserver, dict(model=seed, dt=0.002, measurement_std=[1e-5, 1e-4])),
        "sim.sensors.SensorModel": (sensors.SensorModel, dict(counts_per_rev=(8e5, 8192.0), velocity="difference",
                                                               velocity_cutoff_hz=40.0)),
        "sim.sensors.ActuatorModel": (sensors.ActuatorModel, dict(torque_limit=20.0, torque_noise=0.02, dac_bits=12,
                                                                   dac_range=20.0, ripple=0.01, ripple_cycles=2.0,
                                                                   delay=0.001)),
        "sim.result.read_csv": (result.read_csv, dict(path=c.csv)),
        "supervisor.Supervision": (Supervision, dict(max_speed=50.0, jump_factor=2.0, step_tolerance=0.01,
                                                     brake_creep=0.002, model_window=0.1, model_tolerance=0.02)),
        "supervisor.Supervisor": (Supervisor, dict(arm=seed, dt=0.002)),
        # planning
        "plan.planners.plan_ptp": (planners.plan_ptp, dict(arm=seed, q0=[0.0, 0.5], goal=[0.3, 0.9], planner="periods",
                                                            lam=12.0, dt=0.002, guard=0.02)),
        "plan.ptp.plan_periods": (ptp_plan.plan_periods, dict(arm=seed, q0=[0.0, 0.5], goal=[0.3, 0.9], lam=12.0,
                                                              dt=0.002, guard=0.02, accel_time=0.2, settle_time=1.5)),
        "plan.ptp.goal_from_tip": (ptp_plan.goal_from_tip, dict(arm=seed, xy=[0.4, 0.1])),
        "plan.ptp.wrap_goal": (ptp_plan.wrap_goal, dict(arm=seed, q=q2, goal=[0.5, 1.0])),
        "plan.ptp.ptp_errors": (ptp_plan.ptp_errors, dict(plan=c.plan, result=c.result)),
        "plan.switch_planner.plan_switching": (switch_planner.plan_switching, dict(
            arm=seed, q0=list(scenarios.seed_start(seed)), primary=("y",), goal=(0.05,), move_time=0.4, first_time=0.2,
            points=5)),
        # experiments
        "experiments.scenarios.step_scenario": (scenarios.step_scenario, dict(controlled="y", target=0.05, duration=0.1,
                                                                              lam=10.0, payload=0.0, scale=1.0, seed=0)),
        "experiments.scenarios.track_scenario": (scenarios.track_scenario, dict(controlled="y", amplitude=0.05, rise=0.05,
                                                                                duration=0.1, lam=10.0, payload=0.0)),
        "experiments.scenarios.ramp_scenario": (scenarios.ramp_scenario, dict(speed=0.1, accel_time=0.05, track_time=0.05,
                                                                              lam=10.0)),
        "experiments.scenarios.seed_start": (scenarios.seed_start, dict(arm=seed, elbow="down")),
        "experiments.scenarios.variant_for": (scenarios.variant_for, dict(arm=seed, variant=scenarios.VARIANTS["ideal"])),
        "experiments.scenarios.Variant": (scenarios.Variant, dict(name="mine", sensors=sensors.SensorModel(),
                                                                  actuator=sensors.ActuatorModel(), passive_coulomb=0.0,
                                                                  effort=20.0)),
        "experiments.move.move_scenario": (move.move_scenario, dict(arm=seed, controlled=("y",), goal=[0.02],
                                                                    start=list(scenarios.seed_start(seed)), duration=0.2,
                                                                    hold=0.05, lam=8.0, guard=0.001)),
        "experiments.ptp.make_ptp_plan": (ptp.make_ptp_plan, dict(goal=[0.3, 0.9], lam=12.0)),
        "experiments.ptp.make_arm_ptp_plan": (ptp.make_arm_ptp_plan, dict(arm=seed, q0=[0.0, 0.5], goal=[0.3, 0.9],
                                                                          lam=12.0, planner="periods")),
        "experiments.ptp.run_plan": (ptp.run_plan, dict(plan=c.plan, payload=0.0, seed=0)),
        "experiments.robustness.robustness_sweep": (robustness.robustness_sweep, dict(
            controlled="y", target=0.05, payloads=(0.0,), scales=(1.0,), duration=0.1, lam=10.0)),
        "experiments.robustness.robustness_table": (robustness.robustness_table, dict(rows=c.rows)),
        "experiments.robustness.write_robustness_csv": (robustness.write_robustness_csv, dict(rows=c.rows,
                                                                                               path=c.tmp / "r.csv")),
        "experiments.robustness.write_robustness": (robustness.write_robustness, dict(rows=c.rows, out=c.tmp,
                                                                                       controlled="y")),
        "experiments.ptp.write_repeatability": (ptp.write_repeatability, dict(study=c.study, path=c.tmp / "rep.png",
                                                                               title="four runs")),
        "experiments.scenarios.coupling_summary": (scenarios.coupling_summary, dict(x=0.4, y=0.0, elbow="down",
                                                                                     payload=0.0, acceleration=1.0)),
        "experiments.maps.map_study": (importlib.import_module("passivearm.experiments.maps").map_study, dict(
            arm=seed, controlled=("y",), joints=("phi", "psi"), resolution=5, elbow="down", payload=0.1)),
        "progress.progress_bar": (pa.progress_bar, dict(label="runs", unit="run")),
        "models.load.ArmFile": (pa.ArmFile, dict(path=c.urdf_path, passive=["j1"], tip="tool", options={"effort": 5.0})),
        "experiments.sweep.spec.SweepSpec": (sweeps.SweepSpec, dict(scenario="step", vary={"payload": (0.0, 0.5)}, runs=2,
                                                               seed=0, settings={"controlled": "y", "duration": 0.1})),
        # analysis
        "analysis.metrics.max_deviation": (metrics.max_deviation, dict(a=[0.1, 0.2], b=[0.1, 0.25])),
        "analysis.metrics.step_metrics": (metrics.step_metrics, dict(result=c.result, name="y", target=0.05, window=0.05)),
        "analysis.metrics.tracking_metrics": (metrics.tracking_metrics, dict(result=c.result, name="y", start_time=0.0)),
        "analysis.operations.direct_form_multiplications": (operations.direct_form_multiplications, dict(n=6, r=4)),
        "analysis.operations.eq14_multiplications": (operations.eq14_multiplications, dict(n=6, r=4)),
        "analysis.operations.literal_eq14_multiplications": (operations.literal_eq14_multiplications, dict(n=6, r=4)),
        "analysis.singularity.joint_singularity_map": (singularity.joint_singularity_map, dict(
            arm=seed, controlled=("y",), joints=("phi", "psi"), span=3.0, resolution=5)),
        "analysis.singularity.singularity_map": (singularity.singularity_map, dict(arm=seed, resolution=5, elbow="down")),
        "analysis.singularity.two_link_measure": (singularity.two_link_measure, dict(arm=seed, phi=[0.1, 0.2],
                                                                                     psi=[1.0, 1.2], controlled="y")),
        "experiments.sweep.sweep": (sweeps.sweep, dict(spec=sweeps.SweepSpec("step", {"payload": (0.0, 0.5)}, runs=2,
                                                                       settings={"controlled": "y", "duration": 0.1}),
                                                  engine="serial", chunk_size=1, table_format="parquet")),
        "analysis.sweeps.repeatability": (analysis_sweeps.repeatability, dict(run_function=_passive_errors, runs=2,
                                                                              workers=1, first_seed=0)),
        "experiments.ptp.ptp_repeatability": (ptp.ptp_repeatability, dict(plan=c.plan, runs=2, workers=1)),
        # figures
        "viz.plots.animate": (plots.animate, dict(arm=seed, result=c.result, path=c.tmp / "a.gif", fps=15, title="t")),
        "viz.plots.arm_figure": (plots.arm_figure, dict(arm=seed, result=c.result, every=0.05, title="t")),
        "viz.plots.hardware_figure": (plots.hardware_figure, dict(
            steps={"step_y": {"realistic_spread": {"measured_error": {"values": [1e-4, 2e-4]}},
                              "hardware": {"measured_errors": [3e-4]}}}, paper={"step_y": 1e-3})),
        "viz.plots.joint_singularity_figure": (plots.joint_singularity_figure, dict(jmap=c.jmap, title="t")),
        "viz.plots.operation_count_figure": (plots.operation_count_figure, dict(
            table=[{"n": n, "seed_formula": operations.eq14_multiplications(n, 2),
                    "literal_eq14": operations.literal_eq14_multiplications(n, 2),
                    "direct_form": operations.direct_form_multiplications(n, 2)} for n in (3, 4)])),
        "sim.response.plot_response": (plots.plot_response, dict(result=c.result, names=("y",))),
        "viz.plots.ptp_figure": (plots.ptp_figure, dict(result=c.result, plan=c.plan, title="t")),
        "viz.plots.repeatability_figure": (plots.repeatability_figure, dict(errors=[1e-4, 2e-4, -1e-4], paper_std=1e-4,
                                                                            paper_error=1e-4)),
        "viz.plots.robustness_figure": (plots.robustness_figure, dict(rows=c.rows, controlled="y")),
        "viz.plots.run_figure": (plots.run_figure, dict(result=c.result, arm=seed, title="t", guard=0.02)),
        "viz.plots.save": (lambda fig, path: plots.save(fig(), path), dict(fig=lambda: plots.plot_response(c.result).figure,
                                                                            path=c.tmp / "f.png")),
        "viz.plots.singularity_figure": (plots.singularity_figure, dict(smap=c.smap, start=q2, title="t")),
        "viz.plots.step_figure": (plots.step_figure, dict(result=c.result, controlled="y", compensating="x", title="t",
                                                          target=0.05)),
        "viz.plots.stick_diagram": (plots.stick_diagram, dict(arm=seed, result=c.result, every=0.05)),
        "viz.plots.sweep_figure": (plots.sweep_figure, dict(table=c.table, metric="final_error", parameters=("payload",),
                                                            scale=1.0, unit="m")),
        "viz.switching_adaptive.adaptive_figure": (viz_beyond.adaptive_figure, dict(run=c.adaptive)),
        "viz.switching_adaptive.switching_figure": (viz_beyond.switching_figure, dict(run=c.switching, guard=0.02)),
        "experiments.switching_adaptive.switching_scenario": (switching_adaptive.switching_scenario, dict(
            goal=0.2, lam=10.0, torque_limit=20.0, hold=0.05)),
        "experiments.switching_adaptive.adaptive_scenario": (switching_adaptive.adaptive_scenario, dict(
            controlled="y", target=0.05, payload=0.5, duration=0.2, lam=10.0, seed=0)),
    }


#: Values of no class a number, a vector or a name may take.
NOT_REAL = [("nan", math.nan), ("inf", math.inf), ("-inf", -math.inf), ("text", "abc"), ("complex", complex(1.0, 1.0)),
            ("date", np.datetime64("2026-12-19")), ("object", object())]
#: Parameters of free text (any string is valid).
TEXT = {"title", "label", "unit", "overlay_label", "name"}


def invalid_values(argument, value) -> list:
    """Labelled bad values of the class of ``value`` (the example's valid argument): each refused."""
    if isinstance(value, bool):
        return [("text", "yes"), ("None", None), ("fraction", 2.5), ("nan", math.nan)]
    if isinstance(value, (int, float, np.floating)):
        return NOT_REAL + [("None", None), ("pair", [float(value), float(value)])]
    if isinstance(value, str):
        return ([] if argument in TEXT else [("empty", ""), ("unknown", "\x00nope")]) + [
            ("None", None), ("number", 3.0), ("list", ["a"])]
    if _is_vector(value):
        v = np.asarray(value, dtype=float)
        return [("nan", np.full(v.shape, math.nan)), ("inf", np.full(v.shape, math.inf)), ("complex", np.zeros(v.shape, complex)),
                ("bool", np.zeros(v.shape, bool)), ("text", np.full(v.shape, "a")), ("date", np.zeros(v.shape, "datetime64[D]")),
                ("longer", np.zeros(v.shape[:-1] + (v.shape[-1] + 1,))), ("empty", np.zeros((0,) * v.ndim)),
                ("higher rank", np.zeros(v.shape + (2,))), ("None", None), ("word", "abc"),
                ("scalar", 3.0 if v.size != 1 else "x")]
    return [("None", None), ("text", "abc"), ("number", 3.5), ("object", object())]


def extreme_values(value) -> list:
    """Well-formed values at the ends of the number line: refused or answered finitely."""
    if isinstance(value, (bool, str)):
        return []
    if isinstance(value, (int, np.integer)):
        return [("zero", 0), ("negative", -1)]
    if isinstance(value, (float, np.floating)):
        return [("zero", 0.0), ("-zero", -0.0), ("negative", -1.0), ("huge", 1e308), ("-huge", -1e308), ("tiny", 5e-324)]
    if _is_vector(value):
        v = np.asarray(value, dtype=float)
        return [(label, np.full(v.shape, x)) for label, x in (("zero", 0.0), ("huge", 1e308), ("-huge", -1e308),
                                                               ("tiny", 5e-324))] + [("large", v * 1e154)]
    return []


#: (callable, argument, label) answered on purpose, with the reason.
ANSWERED = {
    ("references.Step", "target", "longer"): "a step of two coordinates",
    ("sim.observer.VelocityObserver", "measurement_std", "scalar"): "one noise for every joint",
    ("sim.plant.impact_velocities", "held", "longer"): "a joint held twice is held",
    ("sim.plant.impact_velocities", "held", "empty"): "nothing held: the velocities as they are",
    ("sim.plant.make_plant", "holding_torque", "inf"): "brakes that never slip (the default)",
    ("models.two_link.TwoLinkArm", "effort", "inf"): "an unlimited motor",
    ("sim.sensors.SensorModel", "velocity_cutoff_hz", "inf"): "no filter",
    ("experiments.scenarios.Variant", "effort", "inf"): "an unlimited motor",
    ("control.controllers.OperationalController", "torque_limit", "inf"): "no torque limit",
    ("control.controllers.BrakeLockedController", "torque_limit", "inf"): "no torque limit",
    ("control.controllers.OperationalController", "tol", "inf"): "refuse every state (a dry run of the refusal)",
    ("control.controllers.TorqueSequence", "tau", "longer"): "torques of two active joints",
    ("experiments.scenarios.step_scenario", "seed", "None"): "fresh noise",
    ("experiments.ptp.run_plan", "seed", "None"): "fresh noise",
    ("experiments.switching_adaptive.adaptive_scenario", "seed", "None"): "fresh noise",
    ("experiments.switching_adaptive.switching_scenario", "torque_limit", "inf"): "no torque limit",
    ("experiments.switching_adaptive.switching_scenario", "torque_limit", "None"): "the arm's effort",
    ("experiments.robustness.write_robustness_csv", "path", "text"): "a file named abc in the current folder",
    ("experiments.robustness.write_robustness", "out", "text"): "a folder named abc in the current folder",
    ("experiments.ptp.write_repeatability", "path", "text"): "a file named abc in the current folder",
    ("experiments.ptp.write_repeatability", "title", "None"): "the default title",
    ("models.load.ArmFile", "path", "text"): "a file named abc: FileNotFoundError when loaded (the file-reader test)",
    ("models.load.ArmFile", "tip", "unknown"): "a frame checked when the file is loaded (ArmFile is data; load() refuses it)",
    ("models.urdf.load_urdf", "path", "text"): "a file named abc: FileNotFoundError if missing (the file-reader test)",
    ("models.load.load_arm", "path", "text"): "a file named abc: FileNotFoundError if missing (the file-reader test)",
    ("sim.result.read_csv", "path", "text"): "a file named abc: FileNotFoundError if missing (the file-reader test)",
    ("experiments.robustness.robustness_sweep", "payloads", "longer"): "a payload twice",
    ("sim.sensors.SensorModel", "counts_per_rev", "longer"): "encoders of a 3-joint arm (the arm is not known here)",
    ("viz.plots.repeatability_figure", "errors", "longer"): "four runs",
    ("viz.plots.repeatability_figure", "errors", "higher rank"): "(N, k): k passive joints",
}


def _is_vector(value) -> bool:
    if isinstance(value, (list, tuple, np.ndarray)) and len(value) and not isinstance(value, str):
        try:
            array = np.asarray(value)
        except ValueError:
            return False
        return array.dtype.kind in "fi" and array.ndim >= 1
    return False


def _none_allowed(function, name) -> bool:
    """Whether None is a documented value of the argument: its default, or ``X | None`` in its annotation."""
    try:
        parameter = inspect.signature(function).parameters.get(name)
    except (TypeError, ValueError):
        return False
    return parameter is not None and (parameter.default is None or "None" in str(parameter.annotation))


#: Record fields whose documented value includes inf ("never").
INFINITE_FIELDS = {"settling_time"}


def _finite(answer, depth=0) -> bool:
    """Every float of the answer (arrays, tuples, dataclass fields, one level deep) is finite, or NaN
    where the answer documents "not measured" (a record field)."""
    if isinstance(answer, (float, np.floating)):
        return not math.isinf(answer)
    if isinstance(answer, np.ndarray) and answer.dtype.kind == "f":
        return not np.isinf(answer).any()
    if depth == 0 and isinstance(answer, (tuple, list)):
        return all(_finite(item, 1) for item in answer)
    if depth == 0 and dataclasses.is_dataclass(answer) and not isinstance(answer, type):
        return all(_finite(getattr(answer, field.name), 1) for field in dataclasses.fields(answer)
                   if field.name not in INFINITE_FIELDS)
    return True


@pytest.fixture(scope="module", autouse=True)
def _in_a_scratch_folder(tmp_path_factory):
    """A bad path is a relative name ("abc") and MuJoCo logs a bad model to MUJOCO_LOG.TXT: both
    land in the current folder, which is a scratch one here, never the checkout."""
    with pytest.MonkeyPatch.context() as patch:
        patch.chdir(tmp_path_factory.mktemp("cwd"))
        yield


@pytest.fixture(scope="module")
def examples(planar3, tmp_path_factory):
    return calls(Ctx(planar3, tmp_path_factory.mktemp("every")))


def test_every_public_callable_has_an_example_call(examples):
    listed = public_names() - RECORDS - set(ELSEWHERE)
    missing = sorted(listed - set(examples))
    assert not missing, f"public callables without an example call in CALLS: {missing}"
    print(f"{len(listed)} public callables, {len(RECORDS)} records, {len(ELSEWHERE)} swept elsewhere")


def test_every_example_call_is_valid(examples):
    """The baseline: each example runs as given (a bad value below is then the only thing wrong)."""
    failed = {}
    for name, (function, kwargs) in examples.items():
        try:
            function(**kwargs)
        except Exception as exc:  # noqa: BLE001 - every failing example is listed at once
            failed[name] = f"{type(exc).__name__}: {exc}"
    assert not failed, failed
    print(f"{len(examples)} example calls ran")


def _cases(examples, kind):
    cases = []
    for name, (function, kwargs) in sorted(examples.items()):
        for argument, value in kwargs.items():
            values = invalid_values(argument, value) if kind == "invalid" else extreme_values(value)
            for label, bad in values:
                if kind == "invalid" and ((name, argument, label) in ANSWERED
                                          or (bad is None and _none_allowed(function, argument))):
                    continue
                cases.append((name, argument, label))
    return cases


def _bad(examples, name, argument, label, kind):
    value = examples[name][1][argument]
    values = invalid_values(argument, value) if kind == "invalid" else extreme_values(value)
    return dict(values)[label]


FUZZ = settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow,
                                                                          HealthCheck.function_scoped_fixture])


@FUZZ
@given(data=st.data())
def test_an_invalid_argument_is_refused_with_a_documented_error(examples, data):
    name, argument, label = data.draw(st.sampled_from(_cases(examples, "invalid")), label="case")
    function, kwargs = examples[name]
    with pytest.raises(DOCUMENTED):
        function(**{**kwargs, argument: _bad(examples, name, argument, label, "invalid")})
        print(f"{name}({argument}: {label}) was answered")


@FUZZ
@given(data=st.data())
def test_an_extreme_argument_is_refused_or_answered_finitely(examples, data):
    name, argument, label = data.draw(st.sampled_from(_cases(examples, "extreme")), label="case")
    function, kwargs = examples[name]
    try:
        answer = function(**{**kwargs, argument: _bad(examples, name, argument, label, "extreme")})
    except DOCUMENTED:
        return
    assert _finite(answer), f"{name}({argument}: {label}) answered {answer!r}"


def test_the_optimal_planner_refuses_invalid_arguments_before_solving(seed_urdf):
    """Every invalid value of every argument of the optimal planners, exhaustively: refused as bad
    input (a documented error that is not IPOPT's "no motion"), never an OverflowError or a solve."""
    from passivearm.plan.optimal import optimal_motion, plan_optimal_ptp

    checked = 0
    for function in (optimal_motion, plan_optimal_ptp):
        kwargs = dict(arm=seed_urdf, q0=[0.0, 0.5], goal=[0.3, 0.9], duration=1.0, max_duration=2.0, knots=10,
                      velocity_margin=0.08, torque_margin=0.1, acceleration_limit=50.0)
        for argument, value in kwargs.items():
            for label, bad in invalid_values(argument, value):
                if bad is None and _none_allowed(function, argument):
                    continue
                with pytest.raises(DOCUMENTED) as info:
                    function(**{**kwargs, argument: bad})
                assert "IPOPT" not in str(info.value), (function.__name__, argument, label, str(info.value))
                checked += 1
    assert checked > 100
    print(f"{checked} invalid arguments refused before solving")


# -- every command --------------------------------------------------------------------------------

#: A quick valid invocation of every command; "refusal only" commands take minutes when valid.
EXAMPLES = __import__("pathlib").Path(__file__).resolve().parents[1] / "examples"
COMMANDS = {
    "coupling": [],
    "step": ["--controlled", "y", "--target", "0.05", "--duration", "0.05"],
    "track": ["--controlled", "y", "--duration", "0.05", "--rise", "0.02"],
    "ptp": ["--runs", "1"],
    "move": ["--urdf", str(EXAMPLES / "two_link.urdf"), "--passive", "psi", "--tip", "tool", "--controlled", "y",
             "--to", "0.02", "--duration", "0.2", "--hold", "0.05"],
    "robustness": ["--payloads", "0", "--scales", "1", "--duration", "0.1"],
    "sweep": ["step", "--runs", "2", "--duration", "0.1", "--serial", "--vary", "payload=0:0.5"],
    "adapt": ["--duration", "0.2"],
    "singularity-map": ["--resolution", "5"],
    "switch": ["--goal-y", "0.2"],
    "reproduce": ["--quick", "--quiet"],
    "bench": ["coupling"],
}
#: Commands whose valid runs take seconds to minutes: only values they must refuse are given.
REFUSAL_ONLY = {"switch", "reproduce", "bench"}
#: Option values of every bad class (what a shell passes: text).
BAD_TEXT = ["nan", "inf", "-inf", "abc", "", "1e400", "-1", "0", "1e308", "5e-324", "3", "x,y", "-0", "2.5"]
REFUSED_TEXT = ["nan", "inf", "abc", "", "1e400"]


def _options():
    import argparse

    from passivearm.cli import build_parser

    parser = build_parser()
    commands = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction)).choices
    return {name: [a.option_strings[-1] for a in sub._actions
                   if a.option_strings and a.nargs != 0 and a.dest not in ("help", "out")]
            for name, sub in commands.items()}


def test_every_command_has_a_quick_example():
    assert set(_options()) == set(COMMANDS), "a command without an example invocation in COMMANDS"


def _command_cases():
    cases = []
    for command, options in sorted(_options().items()):
        values = REFUSED_TEXT if command in REFUSAL_ONLY else BAD_TEXT
        cases += [(command, option, value) for option in options for value in values]
    return cases


@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow,
                                                                   HealthCheck.function_scoped_fixture])
@given(case=st.sampled_from(_command_cases()))
def test_every_option_of_every_command_takes_bad_text(case, tmp_path_factory, capsys):
    """One option of a quick valid invocation replaced by a bad value: exit 0 (a value it takes),
    2 (refused) or 3 (a run that stopped), and if not 0 one line on stderr, never a traceback."""
    from passivearm.cli import main

    command, option, value = case
    argv = list(COMMANDS[command])
    if option in argv:
        argv[argv.index(option) + 1] = value
    else:
        argv += [option, value]
    if command not in ("coupling", "bench"):
        argv += ["--out", str(tmp_path_factory.mktemp("cli"))]
    status = main([command, *argv])
    err = capsys.readouterr().err
    assert status in (0, 2, 3), (argv, status, err)
    if command in REFUSAL_ONLY:
        assert status == 2, (argv, status, err)
    if status:
        lines = err.strip().splitlines()
        assert len(lines) == 1 and "Traceback" not in err, (argv, err)


# -- every file reader ----------------------------------------------------------------------------

def _broken_files(good: bytes, png: bytes) -> dict:
    return {"empty": b"", "truncated": good[: len(good) // 2], "binary": png[:5000], "json": b'{"a": 1}\n',
            "nul": b"\x00" * 100, "latin-1": "é".encode("latin-1") * 50}


#: Three hinges in a plane, the middle one passive in the tests (an MJCF file of the planar3 kind).
PLANAR_MJCF = """<mujoco model="planar3"><worldbody>
<body name="l1"><joint name="shoulder" axis="0 1 0"/><geom type="capsule" fromto="0 0 0 0.4 0 0" size="0.03"/>
<body name="l2" pos="0.4 0 0"><joint name="elbow" axis="0 1 0"/><geom type="capsule" fromto="0 0 0 0.3 0 0" size="0.03"/>
<body name="l3" pos="0.3 0 0"><joint name="wrist" axis="0 1 0"/><geom type="capsule" fromto="0 0 0 0.2 0 0" size="0.02"/>
<site name="tool" pos="0.2 0 0"/></body></body></body></worldbody></mujoco>"""


def test_every_file_reader_refuses_truncated_empty_foreign_and_folder_inputs(tmp_path, examples_dir):
    """load_urdf, load_arm (xacro, MJCF), read_csv and SimulationResult.from_csv on broken copies of a good file, a folder
    and a missing file: a documented error naming the file (FileNotFoundError for the missing one)."""
    run = scenarios.step_scenario("y", 0.05, duration=0.1).result
    run.to_csv(tmp_path / "run.csv")
    xacro, mjcf = tmp_path / "planar3.urdf.xacro", tmp_path / "planar3.xml"
    xacro.write_text((examples_dir / "planar3.urdf").read_text().replace(
        "<robot ", '<robot xmlns:xacro="http://www.ros.org/wiki/xacro" ', 1).replace(
        '<robot xmlns:xacro="http://www.ros.org/wiki/xacro" name="planar3">',
        '<robot xmlns:xacro="http://www.ros.org/wiki/xacro" name="planar3"><xacro:arg name="lower" default="-3"/>', 1))
    mjcf.write_text(PLANAR_MJCF)
    png = next((examples_dir.parent / "docs").glob("*.png")).read_bytes()
    readers = {
        "load_urdf": (examples_dir / "planar3.urdf", lambda p: pa.load_urdf(p, passive=["elbow"], tip="tool")),
        "load_arm xacro": (xacro, lambda p: pa.load_arm(p, passive=["elbow"], tip="tool", xacro_args={"lower": "-2"})),
        "load_arm mjcf": (mjcf, lambda p: pa.load_arm(p, passive=["elbow"], tip="tool")),
        "read_csv": (tmp_path / "run.csv", result.read_csv),
        "from_csv": (tmp_path / "run.csv", result.SimulationResult.from_csv),
    }
    for name, (good, read) in readers.items():
        read(good)  # the good file reads
        for label, data in _broken_files(good.read_bytes(), png).items():
            path = tmp_path / f"{name}-{label}{good.suffix}"
            path.write_bytes(data)
            with pytest.raises(DOCUMENTED) as info:
                read(path)
            assert str(path) in str(info.value), (name, label, str(info.value))
        folder = tmp_path / f"{name}-folder"
        folder.mkdir()
        with pytest.raises(DOCUMENTED, match="a folder"):
            read(folder)
        with pytest.raises(FileNotFoundError):
            read(tmp_path / "missing" / good.name)
