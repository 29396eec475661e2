"""One sample cycle: the hardware loop over the simulated arm is the simulation, sample for sample.

``run_loop(SimulatedArm(plant, q0, sensors=, actuator=, seed=, faults=), arm, phases)`` and
``simulate(plant, phases, q0, sensors=, actuator=, seed=, faults=)`` drive the same stages
(sim/cycle.py) over the same simulated arm: what each reads and commands must agree to round-off,
and they must stop on the same sample for the same reason. Cases: every fault kind, the actuator's
computation delay, DAC and ripple, the compliant-drive and stick-slip plants, the observer, every
named variant, MuJoCo, and the stock UR5 with a fault.
"""

import math

import numpy as np
import pytest

import passivearm as pa
from passivearm.control import BrakeLockedController, OperationalController, triple_pole_gains
from passivearm.coordinates import coordinates
from passivearm.experiments import VARIANTS, make_ptp_plan, seed_start
from passivearm.plan import Quintic, Step
from passivearm.safety import SimulatedArm, run_loop
from passivearm.sim import ActuatorModel, Phase, SensorModel, make_plant, simulate
from passivearm.sim.faults import FAULT_KINDS, SENSOR_FAULTS
from passivearm.sim.loop import DEFAULT_SUPERVISION

#: Readings and torques of the two drivers [rad, N m]: the same floating-point operations.
PARITY = 1e-12
DT = 0.002


def assert_same_run(make, phases, q0, *, model=None, dt=DT, supervision=DEFAULT_SUPERVISION, compiled=False,
                    **options):
    """simulate (on the Python loop, or with ``compiled`` the compiled engine) and
    run_loop(SimulatedArm) on fresh plants from ``make()``: same readings, torques, stop.

    Returns the simulation's result and how many samples were compared."""
    model = model or phases[0].controller.arm
    simulated = simulate(make(), phases, q0, dt=dt, compiled=compiled, supervision=supervision, **options)
    io = Watched(make(), q0, dt=dt, model=model, **options)
    record = run_loop(io, model, phases, dt=dt, supervision=supervision)
    # simulate's last row is its final sample (or the stop's); run_loop records the samples it ran.
    rows = len(simulated.t) - 1
    assert len(record.t) in (rows, rows + 1), (len(record.t), rows)
    np.testing.assert_allclose(record.q_measured[:rows], simulated.q_measured[:rows], rtol=0, atol=PARITY)
    np.testing.assert_allclose(record.tau[:rows], simulated.tau[:rows], rtol=0, atol=PARITY)
    np.testing.assert_array_equal(record.brakes[:rows], simulated.brakes[:rows])
    assert record.stopped == simulated.stopped
    assert record.stop_kind == simulated.stop_kind
    assert [f.kind for f in record.faults] == [f.kind for f in simulated.faults]
    assert io.last_commands[-2:] == [("tau", [0.0] * model.r), ("brakes", (True,) * len(model.passive))]
    return simulated, rows


class Watched(SimulatedArm):
    """The simulated arm, noting the last commands the loop gave it (the stop's, at the end)."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.last_commands = []

    def write_torques(self, tau):
        self.last_commands = self.last_commands[-1:] + [("tau", list(tau))]
        super().write_torques(tau)

    def set_brakes(self, engaged):
        self.last_commands = self.last_commands[-1:] + [("brakes", tuple(engaged))]
        super().set_brakes(engaged)


def _ptp():
    plan = make_ptp_plan(None)
    return plan, plan.phases()


#: A time inside the PTP plan's released period, and one inside its first braked period [s].
RELEASED, BRAKED = 0.5, 0.1


@pytest.mark.parametrize("kind", FAULT_KINDS)
def test_every_fault_kind_is_the_same_run_on_both_drivers(kind):
    plan, phases = _ptp()
    when = BRAKED if kind in ("brake-stuck-off", "brake-slip") else RELEASED
    value = "=0.05" if kind == "brake-slip" else ""
    simulated, rows = assert_same_run(lambda: make_plant(plan.arm), phases, plan.q0,
                                      faults=[f"{kind}{value}@{when}"])
    assert rows > 0
    if kind in SENSOR_FAULTS + ("dead-motor", "brake-stuck-off"):
        assert simulated.stopped, f"{kind}: the supervisor should stop the run"


def test_a_slipping_brake_slips_in_the_hardware_loop_too():
    """ψ braked and pushed (phi moves fast under a brake that holds 0.05 N m): it slips on both drivers."""
    arm = pa.TwoLinkArm()
    q0 = seed_start(arm)
    controller = BrakeLockedController(arm, Quintic([q0[0]], [q0[0] + 0.8], 0.4), triple_pole_gains(20.0), dt=DT)
    phases = [Phase(0.6, controller, (True,), "phi moves, psi braked")]
    simulated, rows = assert_same_run(lambda: make_plant(arm), phases, q0, faults=["brake-slip=0.05:psi@0"],
                                      supervision=None)
    slip = np.abs(simulated.q[:, 1] - q0[1]).max()
    assert slip > 1e-2, f"psi should slip under a 0.05 N m brake, moved {slip:.3g} rad"


@pytest.mark.parametrize("actuator", [ActuatorModel(delay=0.5), ActuatorModel(torque_limit=20.0, dac_bits=10),
                                      ActuatorModel(ripple=0.05, ripple_cycles=400.0),
                                      ActuatorModel(torque_limit=20.0, torque_noise=0.02)],
                         ids=["delay", "dac", "ripple", "noise"])
def test_the_actuator_model_is_the_same_on_both_drivers(actuator):
    arm = pa.TwoLinkArm()
    phases = [Phase(1.0, OperationalController(arm, ("y",), Step([0.05]), triple_pole_gains(10.0), tol=0.02),
                    (False,))]
    simulated, rows = assert_same_run(lambda: make_plant(arm), phases, seed_start(arm), actuator=actuator, seed=3)
    assert rows == 500 and simulated.stopped is None


@pytest.mark.parametrize("name", sorted(VARIANTS))
def test_every_named_variant_is_the_same_on_both_drivers(name):
    """ideal, realistic, observer and hardware (compliant drive with lost motion, stick-slip, DAC,
    ripple): the hardware loop reads the drive's motor encoder as the simulator does."""
    variant = VARIANTS[name]
    model = variant.seed_arm()
    controller = OperationalController(model, ("y",), Step([0.05]), triple_pole_gains(10.0),
                                       torque_limit=variant.actuator.torque_limit, tol=0.02)
    phases = [Phase(1.0, controller, (False,), "y")]
    simulated, rows = assert_same_run(lambda: variant.plant(variant.seed_arm()), phases, seed_start(model),
                                      sensors=variant.sensors, actuator=variant.actuator, seed=7)
    assert simulated.stopped is None, simulated.stopped  # no false model mismatch on the drive's plant
    assert rows == 500


def test_the_hardware_variant_with_a_fault_on_both_drivers():
    variant = VARIANTS["hardware"]
    model = variant.seed_arm()
    controller = OperationalController(model, ("y",), Step([0.05]), triple_pole_gains(10.0),
                                       torque_limit=variant.actuator.torque_limit, tol=0.02)
    simulated, _ = assert_same_run(lambda: variant.plant(variant.seed_arm()), [Phase(1.0, controller, (False,))],
                                   seed_start(model), sensors=variant.sensors, actuator=variant.actuator, seed=7,
                                   faults=["bias=0.05:psi@0.3"])
    assert simulated.faults and simulated.faults[0].joint == "psi"


def test_mujoco_is_the_same_on_both_drivers():
    arm = pa.TwoLinkArm(effort=20.0)
    phases = [Phase(0.5, OperationalController(arm, ("x",), Step([0.45]), triple_pole_gains(10.0), tol=0.02),
                    (False,))]
    simulated, rows = assert_same_run(lambda: make_plant(arm, engine="mujoco"), phases, seed_start(arm))
    assert rows == 250


@pytest.mark.parametrize("compiled", [False, True], ids=["python cycle", "tree engine"])
def test_the_stock_ur5_with_a_fault_on_both_drivers(robots, compiled):
    """run_loop over SimulatedArm (the Python cycle) against simulate on the Python cycle and on the
    tree engine (sim/compiled_tree.py): the same readings, torques and stop."""
    arm = pa.load_urdf(robots.urdf("ur5"), passive=["wrist_2_joint"], tip="tool0")
    start = np.array([0.0, -1.2, 1.2, 0.0, 0.0, 0.0])
    controlled = ("x", "y", "z", "q:wrist_1_joint", "q:wrist_3_joint")
    values = coordinates(arm, controlled).value(arm, start)
    goal = values + np.array([0.03, -0.02, 0.02, 0.0, 0.0])
    controller = OperationalController(arm, controlled, Quintic(values, goal, 0.4), triple_pole_gains(8.0), tol=1e-3)
    phases = [Phase(0.4, controller, (False,), "tip")]
    simulated, rows = assert_same_run(lambda: make_plant(arm), phases, start, faults=["bias=0.03:wrist_2_joint@0.2"],
                                      compiled=compiled)
    observed, observed_rows = assert_same_run(lambda: make_plant(arm), phases, start, compiled=compiled,
                                              sensors=SensorModel(counts_per_rev=(8192.0,) * 6, velocity="observer"))
    assert observed.stopped is None and observed_rows == 200
    assert simulated.stop_kind == "fault" and rows == 100
    assert math.isclose(simulated.t[-1], 0.2)


@pytest.mark.parametrize("faults", [(), ("freeze:j2@0.2",)], ids=["clean", "frozen encoder"])
def test_the_hardware_loop_is_simulate_on_an_arm_whose_supervisor_steps_its_dry_friction(light_link, faults):
    """A light link with dry friction (the supervisor predicts with ``model_step``): run_loop over
    SimulatedArm is simulate sample for sample, clean (not stopped) and with a frozen encoder
    (the same fault at the same sample, brakes engaged and motors off)."""
    from passivearm.sim.faults import parse_fault

    arm, phases = light_link
    simulated, rows = assert_same_run(lambda: make_plant(arm), phases, np.zeros(3), model=arm,
                                      faults=[parse_fault(text) for text in faults])
    assert (simulated.stop_kind == "fault") == bool(faults) and rows > 100


@pytest.mark.parametrize("faults", [(), ("freeze:psi@0.1",), ("bias=0.03:phi@0.1",), ("dead-motor:phi@0.1",)],
                         ids=["clean", "frozen encoder", "biased encoder", "dead motor"])
def test_the_hardware_loop_is_the_compiled_simulation_of_the_seed_arm(faults):
    """simulate takes the seed's supervised realistic step, faults injected, to the compiled engine;
    run_loop over SimulatedArm runs the Python cycle: the same readings, torques and stop."""
    from passivearm.experiments import REALISTIC

    arm = pa.TwoLinkArm()
    controller = OperationalController(arm, ("y",), Step([0.05]), triple_pole_gains(10.0), tol=0.02)
    simulated, rows = assert_same_run(lambda: make_plant(arm), [Phase(1.0, controller, (False,))], seed_start(arm),
                                      compiled=True, sensors=REALISTIC.sensors, actuator=REALISTIC.actuator, seed=3,
                                      faults=list(faults))
    assert (simulated.stop_kind == "fault") == bool(faults) and rows >= 50


def test_a_controller_of_ones_own_keeps_its_measure_without_the_optional_methods():
    """A duck-typed controller with ``measure`` but not ``compiled_form`` (nor ``mode``) is adapted:
    the run records its own singularity measure, not the default NaN."""
    arm = pa.TwoLinkArm()

    class Own:
        dt, reference_names = DT, ()

        def __init__(self):
            self.arm = arm

        def initial_state(self, t, q, qd):
            return 0

        def step(self, state, t, q, qd):
            return [0.0], state + 1

        def desired(self, state, t):
            return []

        def measure(self, state):
            return 0.25 + state

    result = simulate(make_plant(arm), [Phase(0.01, Own(), (True,))], seed_start(arm), supervision=None)
    np.testing.assert_array_equal(result.singularity[:-1], 0.25 + np.arange(1, 6))
