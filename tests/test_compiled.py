"""The compiled engine (issue 12): a whole run of the seed's arm in one kernel gives the Python
loop's run -- trajectory, torques, measure, reference, stop -- to 1e-12 (here: bit for bit)."""

import numpy as np
import pytest
from tolerances import ROUND_OFF

import passivearm as pa
from passivearm.control import OperationalController, triple_pole_gains
from passivearm.experiments import IDEAL, REALISTIC
from passivearm.experiments.scenarios import seed_start
from passivearm.references import Quintic, Ramp, Step, Triangle
from passivearm.sim import IDEAL_ACTUATOR, IDEAL_SENSORS, ActuatorModel, Phase, SensorModel, make_plant, simulate
from passivearm.supervisor import Supervision

MODEL = pa.TwoLinkArm(effort=20.0)


def both(plant_arm, controlled, reference, duration, *, realistic, seed=0, coulomb=0.0):
    sensors, actuator = (REALISTIC.sensors, REALISTIC.actuator) if realistic else (IDEAL_SENSORS, IDEAL_ACTUATOR)
    runs = []
    for compiled in (False, True):
        controller = OperationalController(MODEL, (controlled,), reference, triple_pole_gains(10.0),
                                           torque_limit=20.0, tol=0.02)
        plant = make_plant(plant_arm, passive_coulomb=coulomb)
        runs.append(simulate(plant, [Phase(duration, controller, (False,), "run")], seed_start(MODEL),
                             sensors=sensors, actuator=actuator, seed=seed, supervision=None, compiled=compiled))
    return runs


CASES = {
    "ideal step of y": (MODEL, "y", Step([0.05]), 3.0, False, 0.0),
    "realistic step of x, plant with 0.5 kg": (MODEL.with_payload(0.5), "x", Step([0.45]), 3.0, True, 0.01),
    "realistic step of y, heavier plant": (MODEL.with_payload(0.2).scaled(1.1), "y", Step([0.05]), 2.0, True, 0.01),
    "realistic triangle of y": (MODEL, "y", Triangle([0.0], [0.05], 1.0, t0=0.2), 3.0, True, 0.01),
    "y into a dynamic singular point": (MODEL, "y", Step([0.2]), 1.5, False, 0.0),
    "realistic quintic of x": (MODEL.with_payload(0.1), "x", Quintic([0.4], [0.45], 1.0, t0=0.1), 2.0, True, 0.01),
}


@pytest.mark.parametrize("case", list(CASES))
def test_the_compiled_run_is_the_python_run(case):
    plant_arm, controlled, reference, duration, realistic, coulomb = CASES[case]
    python, compiled = both(plant_arm, controlled, reference, duration, realistic=realistic, seed=4, coulomb=coulomb)
    assert python.q.shape == compiled.q.shape
    for field in ("q", "qd", "tau", "tau_applied"):
        np.testing.assert_allclose(getattr(compiled, field), getattr(python, field), rtol=0, atol=ROUND_OFF, err_msg=field)
    np.testing.assert_allclose(compiled.singularity, python.singularity, rtol=0, atol=ROUND_OFF, equal_nan=True)
    np.testing.assert_allclose(compiled.reference[controlled], python.reference[controlled], atol=ROUND_OFF,
                               equal_nan=True)
    np.testing.assert_array_equal(compiled.brakes, python.brakes)
    np.testing.assert_allclose(compiled.q_measured, python.q_measured, rtol=0, atol=ROUND_OFF, equal_nan=True)
    assert (compiled.stopped, compiled.stop_kind) == (python.stopped, python.stop_kind)
    if case == "y into a dynamic singular point":
        assert python.stop_kind == "singular" and len(python.t) < 751 and python.brakes[-1].all()


def test_the_engine_takes_only_runs_it_can_serve():
    arm = MODEL
    controller = OperationalController(arm, ("y",), Step([0.05]), triple_pole_gains(10.0), tol=0.02)
    phase = Phase(0.1, controller, (False,))
    delayed = ActuatorModel(delay=0.5)  # a computation delay: the plant integrates two parts of a sample
    refused = 0
    simulate(make_plant(arm), [phase], seed_start(arm), compiled=True)  # supervised (the default): compiled
    for kwargs, phases in [({"supervision": None, "faults": ["brake-slip=0.1:psi@0.05"]}, [phase]),
                           ({"supervision": None, "actuator": delayed}, [phase]),
                           ({"supervision": None}, [Phase(0.1, OperationalController(
                               arm, ("y",), Ramp([0.0], [0.01]), triple_pole_gains(10.0)), (False,))])]:
        with pytest.raises(pa.ConfigurationError, match="no compiled form"):
            simulate(make_plant(arm), phases, seed_start(arm), compiled=True, **kwargs)
        simulate(make_plant(arm), phases, seed_start(arm), **kwargs)  # the Python loop serves it
        refused += 1
    assert refused == 3
    urdf = pa.load_urdf(_two_link_urdf(), passive=["psi"], tip="tool", friction={"phi": 2.2}, armature={"phi": 0.24},
                        gravity=(0, 0, 0))
    on_urdf = OperationalController(urdf, ("y",), Step([0.05]), triple_pole_gains(10.0), tol=0.02)
    # The same arm from a URDF is the tree engine's (sim/compiled_tree.py): supervised or not, it
    # runs compiled, the Python loop's run to round-off.
    for supervision in (None, Supervision()):
        runs = [simulate(make_plant(urdf), [Phase(0.1, on_urdf, (False,))], seed_start(MODEL), supervision=supervision,
                         compiled=compiled) for compiled in (False, True)]
        np.testing.assert_allclose(runs[1].q, runs[0].q, rtol=0, atol=ROUND_OFF)


@pytest.mark.parametrize("realistic", [False, True])
def test_a_compiled_point_to_point_move_is_the_python_one(realistic):
    """The seed's three periods: brakes on and a velocity ramp, release and q:psi along a quintic until
    psi settles, brake (an impact) and phi to its goal until it settles; on a plant with 0.3 kg."""
    from passivearm.experiments import make_ptp_plan

    variant = REALISTIC if realistic else IDEAL
    plan = make_ptp_plan(variant=variant)
    runs = []
    for compiled in (False, True):
        plant = make_plant(plan.arm.with_payload(0.3), passive_coulomb=variant.passive_coulomb)
        runs.append(simulate(plant, plan.phases(), plan.q0, sensors=variant.sensors, actuator=variant.actuator,
                             seed=11, supervision=None, compiled=compiled))
    python, compiled = runs
    assert python.q.shape == compiled.q.shape and len(python.phases) == 3
    assert compiled.phases == python.phases  # each period ended at the same sample (the settling tests)
    for field in ("q", "qd", "tau", "tau_applied"):
        np.testing.assert_allclose(getattr(compiled, field), getattr(python, field), rtol=0, atol=ROUND_OFF, err_msg=field)
    for name in python.reference:
        np.testing.assert_allclose(compiled.reference[name], python.reference[name], atol=ROUND_OFF, equal_nan=True)
    np.testing.assert_array_equal(compiled.brakes, python.brakes)
    assert python.stopped is None and compiled.stopped is None and python.brakes[-1].all()


def _two_link_urdf():
    import pathlib

    return pathlib.Path(__file__).resolve().parents[1] / "examples" / "two_link.urdf"


def test_the_encoders_read_the_state_in_whole_counts_and_the_measured_tip_follows():
    """What the realistic encoders read is the true angle rounded to a count (800 000 and 8192 per
    turn); the measured tip is eq. (18) of the readings; with exact sensing it is the true tip."""
    counts = np.array(REALISTIC.sensors.counts_per_rev)
    quantum = 2 * np.pi / counts
    for realistic in (False, True):
        for compiled in (False, True):
            run = both(MODEL, "x", Step([0.45]), 1.0, realistic=realistic, seed=2)[int(compiled)]
            if realistic:
                np.testing.assert_allclose(run.q_measured, np.round(run.q / quantum) * quantum, rtol=0, atol=1e-15)
                assert np.abs(run.q_measured - run.q).max() > 1e-4  # the passive encoder's counts show
            else:
                np.testing.assert_array_equal(run.q_measured, run.q)
            L = MODEL.L
            phi, psi = run.q_measured[:, 0], run.q_measured[:, 1]
            np.testing.assert_allclose(run.measured["x"], L * (np.cos(phi) + np.cos(phi + psi)), atol=ROUND_OFF)


def test_a_cached_kernel_is_dropped_when_a_source_it_compiles_in_changes(tmp_path):
    """numba keys its cache on the kernel's own file; passivearm._numba_cache also watches the
    files whose functions are compiled in (the fused law compiles models/tree.py in)."""
    from passivearm import _numba_cache

    module, other = tmp_path / "kernel.py", tmp_path / "helpers.py"
    module.write_text("# kernel\n")
    other.write_text("# helpers, version 1\n")
    cache = tmp_path / "__pycache__"
    _numba_cache.drop_stale(str(module), (module, other))  # first use: a stamp, nothing to drop
    (cache / "kernel.run-3.py311.nbi").write_text("index")
    (cache / "kernel.run-3.py311.1.nbc").write_text("code")
    (cache / "other.run-3.py311.nbi").write_text("another module's")
    _numba_cache.drop_stale(str(module), (module, other))  # unchanged: the cache stays
    assert sorted(p.name for p in cache.glob("*.nb[ic]")) == ["kernel.run-3.py311.1.nbc", "kernel.run-3.py311.nbi",
                                                              "other.run-3.py311.nbi"]
    other.write_text("# helpers, version 2\n")
    _numba_cache.drop_stale(str(module), (module, other))  # a compiled-in source changed: this module's kernels go
    assert sorted(p.name for p in cache.glob("*.nb[ic]")) == ["other.run-3.py311.nbi"]


def _supervised_pair(plant_arm, reference, duration, supervision, *, controlled="y", realistic=True, tol=0.02,
                     model=MODEL):
    """The same supervised run on the Python loop and on the compiled engine."""
    from passivearm.supervisor import Supervision

    sensors, actuator = (REALISTIC.sensors, REALISTIC.actuator) if realistic else (IDEAL_SENSORS, IDEAL_ACTUATOR)
    runs = []
    for compiled in (False, True):
        controller = OperationalController(model, (controlled,), reference, triple_pole_gains(10.0), tol=tol)
        runs.append(simulate(make_plant(plant_arm), [Phase(duration, controller, (False,), "run")], seed_start(MODEL),
                             sensors=sensors, actuator=actuator, seed=5, compiled=compiled,
                             supervision=Supervision(**supervision)))
    return runs


#: Supervised runs of the seed's arm, each ending as its name says (or not at all): the compiled
#: supervisor's monitors against the Python supervisor's (issue 20).
SUPERVISED = {
    "clean, realistic, 0.2 kg unmodelled": (MODEL.with_payload(0.2), Step([0.05]), 3.0, {}, {}, None),
    "a singular point crossed between samples": (MODEL, Step([0.2]), 1.5, {}, dict(tol=1e-12, realistic=False),
                                                 "singular point crossed"),
    "a torque held at its limit": (MODEL, Step([0.05]), 1.0, dict(saturation_time=0.02),
                                   dict(model=pa.TwoLinkArm(effort=3.0)), "torque saturated"),
    "a plant the model does not predict": (MODEL.with_payload(2.0), Step([0.05]), 2.0,
                                           dict(model_tolerance=2e-3, model_relative=0.0), {}, "model mismatch"),
    "a reading step the model does not explain": (MODEL, Step([0.05]), 1.0, dict(step_tolerance=2e-4), {}, "jump"),
    "jumps without a step tolerance": (MODEL.with_payload(0.2), Step([0.05]), 1.0,
                                       dict(step_tolerance=None, max_speed=0.1, jump_factor=1.0), {}, "jump"),
}


@pytest.mark.parametrize("case", list(SUPERVISED))
def test_the_compiled_supervisor_is_the_python_supervisor(case):
    plant_arm, reference, duration, supervision, options, kind = SUPERVISED[case]
    python, compiled = _supervised_pair(plant_arm, reference, duration, supervision, **options)
    assert python.q.shape == compiled.q.shape
    for field in ("q", "qd", "tau", "tau_applied"):
        np.testing.assert_allclose(getattr(compiled, field), getattr(python, field), rtol=0, atol=ROUND_OFF, err_msg=field)
    np.testing.assert_allclose(compiled.singularity, python.singularity, rtol=0, atol=ROUND_OFF, equal_nan=True)
    np.testing.assert_allclose(compiled.q_measured, python.q_measured, rtol=0, atol=ROUND_OFF, equal_nan=True)
    np.testing.assert_array_equal(compiled.brakes, python.brakes)
    assert (compiled.stopped, compiled.stop_kind) == (python.stopped, python.stop_kind)
    assert compiled.faults == python.faults
    if kind is None:
        assert python.stopped is None and not python.faults
    else:
        assert python.faults[0].kind == kind and python.brakes[-1].all() and len(python.t) < round(duration / 0.002) + 1


def test_a_supervised_point_to_point_move_is_compiled_and_the_python_one():
    """The seed's three periods, supervised (the default): brakes switch, the braked joint is
    watched for creep, the model predicts across the impact of period (iii)."""
    from passivearm.experiments import make_ptp_plan

    plan = make_ptp_plan(variant=REALISTIC)
    runs = []
    for compiled in (False, True):
        plant = make_plant(plan.arm.with_payload(0.3), passive_coulomb=REALISTIC.passive_coulomb)
        runs.append(simulate(plant, plan.phases(), plan.q0, sensors=REALISTIC.sensors, actuator=REALISTIC.actuator,
                             seed=11, compiled=compiled))
    python, compiled = runs
    assert python.stopped is None and len(python.phases) == 3 and compiled.phases == python.phases
    for field in ("q", "qd", "tau", "tau_applied"):
        np.testing.assert_allclose(getattr(compiled, field), getattr(python, field), rtol=0, atol=ROUND_OFF, err_msg=field)


#: Every fault the kernel injects, on the supervised seed step (ideal and realistic sensing): the
#: compiled run is the Python run, to its stop and fault record. Brake faults take the Python loop.
INJECTED_CASES = ["nan:psi@0.1", "dropout=0.1:psi@0.1", "freeze:psi@0.1", "spike=0.05:psi@0.1", "bias=0.03:phi@0.1",
                  "weak-motor=0.2:phi@0.1", "dead-motor:phi@0.1", "freeze:phi@0.1"]


@pytest.mark.parametrize("realistic", [False, True])
@pytest.mark.parametrize("fault", INJECTED_CASES)
def test_an_injected_fault_is_compiled_and_stops_as_the_python_run(fault, realistic):
    from passivearm.sim.compiled import INJECTED

    sensors, actuator = (REALISTIC.sensors, REALISTIC.actuator) if realistic else (IDEAL_SENSORS, IDEAL_ACTUATOR)
    runs = []
    for compiled in (False, True):
        controller = OperationalController(MODEL, ("y",), Step([0.05]), triple_pole_gains(10.0), tol=0.02)
        runs.append(simulate(make_plant(MODEL.with_payload(0.2)), [Phase(1.5, controller, (False,))], seed_start(MODEL),
                             sensors=sensors, actuator=actuator, seed=2, faults=[fault], compiled=compiled))
    python, compiled = runs
    assert fault.split("=")[0].split(":")[0] in INJECTED
    assert python.q.shape == compiled.q.shape
    for field in ("q", "qd", "tau", "tau_applied"):
        np.testing.assert_allclose(getattr(compiled, field), getattr(python, field), rtol=0, atol=ROUND_OFF, err_msg=field)
    np.testing.assert_allclose(compiled.q_measured, python.q_measured, rtol=0, atol=ROUND_OFF, equal_nan=True)
    assert (compiled.stopped, compiled.stop_kind) == (python.stopped, python.stop_kind)
    assert [(f.t, f.kind, f.joint, f.detail) for f in compiled.faults] == [(f.t, f.kind, f.joint, f.detail)
                                                                           for f in python.faults]
    np.testing.assert_array_equal([f.value for f in compiled.faults], [f.value for f in python.faults])  # NaN too
    assert python.stop_kind == "fault" and python.brakes[-1].all() and python.t[-1] >= 0.1 - 1e-9


def test_unsupervised_faults_end_as_the_python_run():
    """Without the supervisor a NaN reading is the controller's to refuse, in its own words: that
    run keeps the Python loop; the other faults run compiled to the same end."""
    ends = []
    for fault in ("nan:psi@0.1", "dead-motor:phi@0.1", "spike=0.05:psi@0.1", "freeze:psi@0.1"):
        runs = []
        for compiled in (False, None):
            controller = OperationalController(MODEL, ("y",), Step([0.05]), triple_pole_gains(10.0), tol=0.02)
            runs.append(simulate(make_plant(MODEL), [Phase(0.5, controller, (False,))], seed_start(MODEL),
                                 faults=[fault], supervision=None, compiled=compiled))
        python, chosen = runs
        assert chosen.stopped == python.stopped and chosen.q.shape == python.q.shape, fault
        np.testing.assert_allclose(chosen.q, python.q, rtol=0, atol=ROUND_OFF)
        ends.append(python.stopped)
    assert ends[0].startswith("the controller failed at t = 0.100 s (q must be finite") and ends[1:] == [None] * 3


def test_a_slipping_brake_keeps_the_python_loop():
    controller = OperationalController(MODEL, ("y",), Step([0.05]), triple_pole_gains(10.0), tol=0.02)
    with pytest.raises(pa.ConfigurationError, match="no compiled form"):
        simulate(make_plant(MODEL), [Phase(0.2, controller, (True,))], seed_start(MODEL),
                 faults=["brake-slip=0.1:psi@0.1"], compiled=True)


@pytest.mark.parametrize("supervision", [None, Supervision()], ids=["unsupervised", "supervised"])
def test_the_velocity_observer_runs_in_the_kernel(supervision):
    """The seed's realistic encoders read through the model-based observer (sim/observer.py), on a
    plant 0.3 kg heavier than the model: the compiled run is the Python loop's."""
    from passivearm.sim import OBSERVER_SENSORS

    runs = []
    for compiled in (False, True):
        controller = OperationalController(MODEL, ("y",), Step([0.05]), triple_pole_gains(10.0), torque_limit=20.0,
                                           tol=0.02)
        runs.append(simulate(make_plant(MODEL.with_payload(0.3)), [Phase(2.0, controller, (False,))], seed_start(MODEL),
                             sensors=OBSERVER_SENSORS, actuator=REALISTIC.actuator, seed=5, supervision=supervision,
                             compiled=compiled))
    python, kernel = runs
    assert python.stopped is None and len(python.t) == 1001
    for field in ("q", "qd", "tau", "tau_applied", "q_measured"):
        np.testing.assert_allclose(getattr(kernel, field), getattr(python, field), rtol=0, atol=ROUND_OFF, err_msg=field)
    np.testing.assert_allclose(kernel.singularity, python.singularity, rtol=0, atol=ROUND_OFF, equal_nan=True)
    assert (kernel.stopped, kernel.stop_kind) == (python.stopped, python.stop_kind)


@pytest.mark.parametrize("fault", ["brake-stuck-off:psi@0.1", "brake-stuck-on:psi@0.1"])
def test_stuck_brakes_run_in_the_kernel(fault):
    """psi braked while phi spins up (the seed's period (i)), then released for a y step: a brake
    stuck off lets psi move while braked (brake creep), one stuck on holds it when released (off
    the model's prediction). The kernel's run, stop and record of what the brake did are the
    Python loop's."""
    from passivearm.control import BrakeLockedController
    from passivearm.references import VelocityRamp

    arm = MODEL
    spin = BrakeLockedController(arm, VelocityRamp([seed_start(arm)[0]], [1.0], 0.2), triple_pole_gains(10.0))
    step = OperationalController(arm, ("y",), Step([0.05]), triple_pole_gains(10.0), tol=0.02)
    phases = [Phase(0.3, spin, (True,)), Phase(1.0, step, (False,))]
    python, kernel = (simulate(make_plant(arm), phases, seed_start(arm), faults=[fault], compiled=compiled)
                      for compiled in (False, True))
    for field in ("q", "qd", "tau", "tau_applied", "q_measured"):
        np.testing.assert_allclose(getattr(kernel, field), getattr(python, field), rtol=0, atol=ROUND_OFF,
                                   equal_nan=True, err_msg=field)
    np.testing.assert_array_equal(kernel.brakes_actual, python.brakes_actual)
    np.testing.assert_array_equal(kernel.brakes, python.brakes)
    assert (kernel.stopped, kernel.stop_kind) == (python.stopped, python.stop_kind)
    expected = "braked joint moved" if "off" in fault else "model mismatch"
    assert kernel.stop_kind == "fault" and kernel.faults[0].kind == expected
    assert kernel.brakes_actual[-1, 0] == ("on" in fault)  # a brake stuck off stays off in the stop


def test_white_position_noise_runs_in_the_kernel():
    """Position noise on both encoders and torque noise, drawn ahead from the run's generator in the
    Python loop's order: the same run, supervised."""
    sensors = SensorModel(counts_per_rev=(800_000.0, 8192.0), position_noise=(1e-5, 1e-4), velocity="difference",
                          velocity_cutoff_hz=40.0)
    runs = []
    for compiled in (False, True):
        controller = OperationalController(MODEL, ("y",), Step([0.05]), triple_pole_gains(10.0), torque_limit=20.0,
                                           tol=0.02)
        runs.append(simulate(make_plant(MODEL), [Phase(1.0, controller, (False,))], seed_start(MODEL), sensors=sensors,
                             actuator=REALISTIC.actuator, seed=9, compiled=compiled))
    python, kernel = runs
    for field in ("q", "qd", "tau", "tau_applied", "q_measured"):
        np.testing.assert_allclose(getattr(kernel, field), getattr(python, field), rtol=0, atol=ROUND_OFF, err_msg=field)
    assert (kernel.stopped, kernel.stop_kind) == (python.stopped, python.stop_kind)
    assert np.std(kernel.q_measured[:-1, 1] - kernel.q[:-1, 1]) > 5e-5
