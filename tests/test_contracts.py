"""Contracts: every controller and plant in the registries meets its protocol, on every kind of arm
(closed form, URDF, with payload); a controller step is pure (the same result twice)."""

import numpy as np
import pytest
from tolerances import ROUND_TRIP

import passivearm as pa
from passivearm.control import (
    AdaptiveController,
    BrakeLockedController,
    OperationalController,
    SequenceController,
    SwitchingController,
    TorqueSequence,
    triple_pole_gains,
)
from passivearm.control.switching import Segment
from passivearm.experiments import seed_start
from passivearm.plan import Quintic, Step
from passivearm.sim import make_plant
from passivearm.sim.protocols import Controller, Plant

GAINS = triple_pole_gains(10.0)


def arms(examples_dir):
    planar = pa.load_urdf(examples_dir / "planar3.urdf", passive=["elbow"], tip="tool", gravity=(0, 0, 0))
    return {
        "closed form": (pa.TwoLinkArm(), seed_start(pa.TwoLinkArm()), ("y",)),
        "URDF": (planar, np.array([0.3, 0.9, -0.6]), ("x", "z")),
        "URDF with payload": (planar.with_payload(0.2), np.array([0.3, 0.9, -0.6]), ("x", "z")),
    }


def controllers(arm, q0, names):
    y0 = pa.coordinates(arm, names).value(arm, q0)
    target = y0 + 0.01
    made = {
        "operational": OperationalController(arm, names, Quintic(y0, target, 0.5), GAINS),
        "brake-locked": BrakeLockedController(arm, goal=q0[list(arm.active)] + 0.05, duration=0.5, gains=GAINS),
        "replay": TorqueSequence(np.zeros((3, arm.r)), dt=0.002),
        "sequence": SequenceController(arm, [Segment(tuple(names), tuple(target), 0.5)], GAINS),
        "switching": SwitchingController(arm, tuple(names), Step(list(target)), [tuple(names)], GAINS),
        "adaptive": AdaptiveController(arm, names, Step(list(target)), GAINS),
    }
    return made


@pytest.mark.parametrize("kind", ["closed form", "URDF", "URDF with payload"])
def test_every_controller_meets_the_protocol_and_is_pure(examples_dir, kind):
    arm, q0, names = arms(examples_dir)[kind]
    for name, controller in controllers(arm, q0, names).items():
        assert isinstance(controller, Controller), name
        assert controller.dt == 0.002 and isinstance(controller.reference_names, tuple)
        qd = np.zeros(arm.n)
        state = controller.initial_state(0.0, q0, qd)
        first = controller.step(state, 0.01, q0, qd)
        second = controller.step(state, 0.01, q0, qd)  # the same state and reading: the same output
        tau = np.asarray(first[0], dtype=float)
        assert tau.shape == (arm.r,) and np.isfinite(tau).all(), name
        np.testing.assert_array_equal(tau, np.asarray(second[0], dtype=float))
        assert len(controller.desired(state, 0.01)) == len(controller.reference_names)


@pytest.mark.parametrize("engine", ["native", "mujoco"])
def test_every_plant_meets_the_protocol(examples_dir, engine):
    for kind, (arm, q0, _) in arms(examples_dir).items():
        plant = make_plant(arm, engine=engine)
        assert isinstance(plant, Plant) and plant.engine == engine, kind
        state = plant.reset(q0, np.zeros(arm.n), (True,) * len(arm.passive))
        after = plant.advance(state, np.zeros(arm.r), 0.002, (True,) * len(arm.passive))
        assert np.isfinite(after.q).all() and after.q.shape == (arm.n,)


def test_the_loop_refuses_objects_that_are_not_controllers_or_plants():
    from passivearm.sim import Phase, simulate

    arm = pa.TwoLinkArm()
    with pytest.raises(ValueError, match="the controller must have arm, dt, reference_names"):
        simulate(make_plant(arm), [Phase(0.01, object(), (False,))], seed_start(arm))
    with pytest.raises(ValueError, match="plant must be a passivearm plant"):
        simulate(object(), [Phase(0.01, TorqueSequence([[0.0]], dt=0.002), (False,))], seed_start(arm))


#: Closed-form kernels and Pinocchio's recursive algorithms agree to round-off on the seed's arm.
KERNEL_TOL = 1e-10


def test_closed_form_kernels_equal_the_generic_path_on_pinocchio(seed_urdf, rng):
    """The ScalarKernels contract: every kernel of the seed's arm gives what the generic NumPy path
    gives on the same arm loaded from URDF (coordinates, law, integrator, singularity measure)."""
    from passivearm.sim.plant import NativePlant

    closed = pa.TwoLinkArm(effort=np.inf)
    kernels = closed.kernels
    assert seed_urdf.kernels is None  # the URDF arm takes the generic path throughout
    for _ in range(20):
        q, qd = rng.uniform(-np.pi, np.pi, 2), rng.uniform(-2, 2, 2)
        for names in (("x",), ("y",), ("rz",), ("q:psi",)):
            coords = pa.coordinates(closed, names)
            values, rates = kernels.coordinate_state(coords.rows, *q, *qd)
            generic = pa.coordinates(seed_urdf, names)
            difference = np.subtract(values, generic.value(seed_urdf, q))
            if names == ("rz",):  # the closed form's rz = phi + psi is unwrapped, log3's is in [-pi, pi]
                difference = np.angle(np.exp(1j * difference))
            np.testing.assert_allclose(difference, 0.0, atol=KERNEL_TOL)
            np.testing.assert_allclose(rates, generic.velocity(seed_urdf, q, qd), atol=KERNEL_TOL)
            a = rng.uniform(-1, 1)
            tau, qdd0, qdd1, measure = kernels.direct_form(coords.rows[0], *q, *qd, a, 1e-12 * 0.6)
            reference = pa.coupled_motion(seed_urdf, q, qd, [a], names, tol=0.0)
            np.testing.assert_allclose([tau, qdd0, qdd1], [*reference.tau, *reference.qdd], rtol=ROUND_TRIP, atol=KERNEL_TOL)
            assert measure == pytest.approx(reference.measure, abs=KERNEL_TOL)
            if names[0] in ("x", "y"):
                grid = kernels.singularity_measures(np.array([q[0]]), np.array([q[1]]), names[0])[0]
                assert grid == pytest.approx(pa.dynamic_singularity(seed_urdf, q, names), abs=KERNEL_TOL)
        for held in (False, True):
            u1 = rng.uniform(-3, 3)
            start = qd * [1.0, 0.0 if held else 1.0]
            fast = kernels.advance(*q, *start, u1, 0.001, 2, held)
            plant = NativePlant(seed_urdf)
            state = plant.reset(q, start, (held,))
            slow = plant.advance(state, [u1], 0.002, (held,))
            np.testing.assert_allclose(fast, [*slow.q, *slow.qd], atol=KERNEL_TOL)
