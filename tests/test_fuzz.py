"""Arbitrary input to the public functions and the command line: only the documented errors
(ValueError subclasses, TypeError, FileNotFoundError), never another exception or a crash; and
what a call returns is checked as a result (finite, of its documented shape, the physics it
claims), so that a silent NaN or a wrong answer fails as an exception would."""

import math

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from tolerances import SOLVE

import passivearm as pa
from passivearm.control import triple_pole_gains
from passivearm.models.limits import JointLimits
from passivearm.models.rotations import rotation_from_quaternion, rotation_from_rpy, rotation_matrix
from passivearm.plan import Quintic, RotationQuintic
from passivearm.sim.faults import FAULT_KINDS, parse_fault

DOCUMENTED = (ValueError, TypeError, FileNotFoundError)
FUZZ = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])

numbers = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.integers(-10**12, 10**12),
                    st.sampled_from([0.0, -0.0, 1e308, -1e-308]))
anything = st.one_of(numbers, st.text(max_size=5), st.none(), st.booleans(), st.lists(numbers, max_size=4))
vectors = st.one_of(st.lists(numbers, min_size=0, max_size=4), anything)
#: Vectors that are often valid states of the seed's arm, so that returned results are met too.
states = st.one_of(st.lists(st.floats(-3.0, 3.0), min_size=2, max_size=2), vectors)
names = st.one_of(st.sampled_from(["x", "y", "z", "rx", "ry", "rz", "q:phi", "q:psi", "q:nope", "", "X"]),
                  st.text(max_size=6))


def documented(call):
    """``call()``'s result, or None where it raised a documented error."""
    try:
        return call()
    except DOCUMENTED as exc:
        assert str(exc), f"{type(exc).__name__} with no message"  # a refusal names its cause
        return None


def finite(value, shape) -> np.ndarray:
    array = np.asarray(value, dtype=float)
    assert array.shape == shape and np.isfinite(array).all(), value
    return array


@FUZZ
@given(q=states, qd=states, acc=st.one_of(st.lists(st.floats(-50.0, 50.0), min_size=1, max_size=1), vectors),
       controlled=st.one_of(st.sampled_from([["y"], ["x"], ["q:phi"], ["q:psi"]]), st.lists(names, max_size=3)))
def test_coupling_law_takes_anything(q, qd, acc, controlled):
    """A torque returned is finite and gives the controlled coordinate the acceleration asked for
    (eq. 14: applied, with the passive joint's torque zero); a measure is finite and at most 1."""
    arm = pa.TwoLinkArm()
    tau = documented(lambda: pa.coupling_torque(arm, q, qd, acc, controlled=controlled))
    if tau is not None:
        finite(tau, (1,))
        qdd = arm.forward_dynamics(np.asarray(q, float), np.asarray(qd, float), [tau[0], 0.0])
        coords = pa.coordinates(arm, controlled)
        reached = (coords.jacobian(arm.tip_spatial_jacobian(np.asarray(q, float))) @ qdd
                   + coords.jdot_qd(arm.tip_spatial_jdot_qd(np.asarray(q, float), np.asarray(qd, float))))
        scale = 1.0 + abs(float(acc[0])) + float(np.abs(qd).max()) ** 2 + abs(tau[0])
        assert abs(reached[0] - float(acc[0])) <= 1e3 * SOLVE * scale
    measure = documented(lambda: pa.dynamic_singularity(arm, q, controlled=controlled))
    if measure is not None:
        assert math.isfinite(measure) and abs(measure) <= 1.0 + 1e-12


@FUZZ
@given(values=st.dictionaries(st.sampled_from(["m1", "m2", "L", "D1", "JM", "payload", "D2", "effort"]), anything))
def test_the_seed_arm_takes_anything(values):
    """An arm made is a physical one: its mass matrix at a posture is symmetric positive definite."""
    arm = documented(lambda: pa.TwoLinkArm(**values))
    if arm is not None:
        M = finite(arm.mass_matrix([0.3, 1.1]), (2, 2))
        np.testing.assert_allclose(M, M.T, rtol=0, atol=1e-12 * np.abs(M).max())
        assert np.linalg.eigvalsh(M).min() > 0


@FUZZ
@given(text=st.one_of(st.text(max_size=20), st.from_regex(r"[a-z\-]{1,16}(=[-0-9.e]{0,5})?(:[a-z]{0,4})?@[-0-9.e]{0,6}",
                                                           fullmatch=True), anything))
def test_fault_texts_take_anything(text):
    """A fault parsed is one of the kinds, at a finite time >= 0, its kind the text's own."""
    fault = documented(lambda: parse_fault(text))
    if fault is not None:
        assert fault.kind in FAULT_KINDS and text.startswith(fault.kind)
        assert math.isfinite(fault.time) and fault.time >= 0
        assert fault.value is None or math.isfinite(fault.value)


@FUZZ
@given(m=st.one_of(st.lists(st.lists(numbers, max_size=4), max_size=4), anything), quat=st.lists(numbers, min_size=4,
       max_size=4), rpy=st.lists(numbers, min_size=3, max_size=3))
def test_rotations_take_anything(m, quat, rpy):
    """A rotation returned is one: R^T R = I, det R = 1."""
    for rotation in (documented(lambda: rotation_matrix(m)), documented(lambda: rotation_from_quaternion(*quat)),
                     documented(lambda: rotation_from_rpy(*rpy))):
        if rotation is not None:
            R = finite(rotation, (3, 3))
            np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-9)
            assert abs(np.linalg.det(R) - 1.0) < 1e-9
    reference = documented(lambda: RotationQuintic(np.eye(3), m, 1.0))
    if reference is not None:  # its goal is a rotation
        np.testing.assert_allclose(reference.goal @ reference.goal.T, np.eye(3), atol=1e-9)


@FUZZ
@given(start=vectors, goal=vectors, duration=anything)
def test_references_and_limits_take_anything(start, goal, duration):
    """A quintic starts at its start and ends at its goal at rest; limits keep lower <= upper;
    gains are positive."""
    quintic = documented(lambda: Quintic(start, goal, duration))
    if quintic is not None:
        (p0, v0, _), (p1, v1, _) = quintic.at(0.0), quintic.at(quintic.duration)
        np.testing.assert_allclose(p0, quintic.start, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(p1, quintic.goal, rtol=1e-9, atol=1e-9 * (1 + np.abs(quintic.goal).max()))
        with np.errstate(over="ignore"):  # a goal 1e308 from its start: the mean velocity overflows
            speed = float(np.abs(np.subtract(quintic.goal, quintic.start)).max() / quintic.duration)
        assert np.allclose(v0, 0) and np.allclose(v1, 0, atol=1e-9 * (1 + min(speed, 1e300)))
    limits = documented(lambda: JointLimits(start, goal, [1.0], [1.0]))
    if limits is not None:
        assert np.all(limits.lower <= limits.upper)
    gains = documented(lambda: triple_pole_gains(duration))
    if gains is not None:
        assert all(math.isfinite(k) and k > 0 for k in (gains.Kp, gains.Kv, gains.Ki))


@FUZZ
@given(path=st.one_of(st.text(max_size=12), st.just("/nonexistent/arm.urdf")), passive=st.lists(names, max_size=2),
       tip=names)
def test_load_urdf_takes_anything(path, passive, tip):
    """No text names a loadable arm here: every call is refused, naming its cause."""
    assert documented(lambda: pa.load_urdf(path, passive=passive, tip=tip)) is None
