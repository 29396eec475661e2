"""Optimal coupled motions for passive joints that carry gravity (plan/optimal.py).

The cases (issue 23's): the stock UR5 with its elbow passive (tip tool0, gravity on), from
(0, -1.2, 1.2, 0, 0, 0) to (0.3, -1.0, 1.0, 0, 0.8, 0); the stock Panda with joint 4 (its elbow)
passive, from (0, 0.9, 0, -1.7, 0, 1.571, 0.785) -- 14.7 N m of gravity on the elbow -- to
(0.4, 0.8, 0, -2.5, 0.3, 1.8, 0.785). The seed's three periods refuse both (holding the elbow
still through the coupling needs the shoulder to reach its velocity limit within a quarter of a
second); the elbow swinging like a pendulum reaches the goal within every limit.
"""

import csv
import math

import numpy as np
import pytest
from tolerances import ROUND_OFF

import passivearm as pa
from passivearm.cli import main
from passivearm.errors import ConfigurationError
from passivearm.plan import JointTrajectory, plan_optimal_ptp, plan_periods, plan_ptp, ptp_errors
from passivearm.plan.optimal import inverse_dynamics_function
from passivearm.safety import run_loop
from passivearm.sim import SimulatedArm, make_plant, simulate

START = [0.0, -1.2, 1.2, 0.0, 0.0, 0.0]
GOAL = [0.3, -1.0, 1.0, 0.0, 0.8, 0.0]
#: robot, passive joint, tip, start, goal.
CASES = {
    "ur5": ("ur5", "elbow_joint", "tool0", START, GOAL),
    "panda": ("panda", "panda_joint4", "panda_hand", [0.0, 0.9, 0.0, -1.7, 0.0, 1.571, 0.785],
              [0.4, 0.8, 0.0, -2.5, 0.3, 1.8, 0.785]),
}
#: The passive joint's error when its brake engages [rad] (issue 23's bound).
ENGAGE = 1e-3


def _ur5(robots, **kwargs):
    return pa.load_urdf(robots.urdf("ur5"), passive=["elbow_joint"], tip="tool0", **kwargs)


def _arm(robots, case):
    robot, passive, tip, _, _ = CASES[case]
    return pa.load_urdf(robots.urdf(robot), passive=[passive], tip=tip)


@pytest.fixture(scope="module", params=list(CASES))
def swing(request, robots):
    """(case, arm, plan): ``plan_ptp`` with no planner named -- the three periods refuse, the optimal plan serves."""
    arm = _arm(robots, request.param)
    _, _, _, start, goal = CASES[request.param]
    with pytest.raises(ConfigurationError, match="no feasible timing for period"):
        plan_periods(arm, start, goal)
    return request.param, arm, plan_ptp(arm, start, goal)


@pytest.mark.parametrize("name, passive, tip", [("ur5", "elbow_joint", "tool0"), ("panda", "panda_joint4", "panda_hand"),
                                                ("kinova", "j2s6s200_joint_6", "j2s6s200_end_effector")])
def test_the_optimizers_dynamics_are_pinocchios(robots, rng, name, passive, tip):
    """The CasADi transcription of Newton-Euler against the arm's own M a + b (Pinocchio's crba
    and nle plus viscous friction and armature), and its torques through Pinocchio's aba back to a."""
    arm = pa.load_urdf(robots.urdf(name), passive=[passive], tip=tip)
    first, second = arm.joints[0], arm.joints[1]
    arm = pa.load_urdf(robots.urdf(name), passive=[passive], tip=tip, friction={first: 0.7, second: 0.2},
                       armature={first: 0.3, passive: 0.05})
    f = inverse_dynamics_function(arm)
    reference = arm.with_dynamics("pinocchio")
    for _ in range(10):
        q, v, a = rng.uniform(-1.5, 1.5, (3, arm.n))
        tau = np.asarray(f(q, v, a)).ravel()
        expected = reference.mass_matrix(q) @ a + reference.bias(q, v)
        np.testing.assert_allclose(tau, expected, rtol=0, atol=ROUND_OFF * max(1.0, np.abs(expected).max()))
        np.testing.assert_allclose(reference.forward_dynamics(q, v, tau), a, rtol=0, atol=1e-8)
    assert not np.allclose(np.asarray(f(q, v, np.zeros(arm.n))).ravel(), 0.0)


def test_the_trajectory_is_the_integral_of_its_piecewise_linear_accelerations(rng):
    times = np.linspace(0.0, 1.0, 6)
    a = rng.normal(size=(6, 2))
    q, v = np.zeros((6, 2)), np.zeros((6, 2))
    for k in range(5):  # exact integration of a linear acceleration over each interval
        h = times[k + 1] - times[k]
        v[k + 1] = v[k] + h * (a[k] + a[k + 1]) / 2
        q[k + 1] = q[k] + h * v[k] + h * h * (a[k] / 3 + a[k + 1] / 6)
    motion = JointTrajectory(times, q, v, a, t0=0.5).of([1])
    for t in np.linspace(0.51, 1.49, 37):  # derivatives by central differences
        x, xd, xdd = (np.array(part) for part in motion.at(t))
        step = 1e-6
        np.testing.assert_allclose((np.array(motion.at(t + step)[0]) - np.array(motion.at(t - step)[0])) / (2 * step),
                                   xd, atol=1e-7)
        np.testing.assert_allclose((np.array(motion.at(t + step)[1]) - np.array(motion.at(t - step)[1])) / (2 * step),
                                   xdd, atol=1e-6)
    np.testing.assert_allclose(motion.at(0.5 + 0.6)[0], q[3, [1]], atol=1e-15)  # at a knot, the knot
    assert motion.at(9.0) == (q[-1, [1]].tolist(), [0.0], [0.0])  # after the motion: at rest at its end


def test_the_swing_reaches_the_goal_within_every_limit(swing):
    case, arm, plan = swing
    p = arm.passive[0]
    assert plan.optimal is not None and plan.optimal.duration < 2.0  # the prototype's 1.11-1.32 s (UR5), 1.2 s (Panda)
    assert plan.optimal.solves == 2  # one fixed-duration solve, one free-final-time solve from it
    trajectory = plan.trajectory
    # The plan itself: rest to rest, passive rows torque-free at the knots, inside the limits.
    f = inverse_dynamics_function(arm)
    tau = np.array([np.asarray(f(q, v, a)).ravel() for q, v, a in zip(trajectory.q, trajectory.v, trajectory.a)])
    assert np.abs(tau[:, p]).max() < 1e-6 and np.abs(trajectory.v[[0, -1]]).max() < 1e-9
    assert abs(trajectory.a[-1, p]) < 1e-9  # the passive joint ends unaccelerated
    # Between knots too (the reference the controller tracks, on a fine grid): velocities inside the limits.
    fine = np.array([trajectory.state(t)[1] for t in np.linspace(0.0, trajectory.duration, 4001)])
    assert np.all(np.abs(fine) <= arm.limits.velocity * 0.92 + 1e-9)
    swing_of = trajectory.q[:, p]
    if case == "ur5":
        assert swing_of.max() > 1.8  # the elbow swings down and back, not straight from 1.2 to 1.0
    else:  # the elbow falls through its hanging posture: gravity's torque on it changes sign
        gravity = [arm.bias(q, np.zeros(arm.n))[p] for q in trajectory.q]
        assert max(gravity) > 10.0 and min(gravity) < -1.0
    result = simulate(make_plant(arm), plan.phases(), plan.q0)
    _assert_kept(arm, plan, result)
    # The hardware loop over the simulated arm (the Python cycle) runs the same swing, sample for
    # sample, as the simulation (the tree engine): torques of up to 130 N m to 1e-12 of their size.
    record = run_loop(SimulatedArm(make_plant(arm), plan.q0), arm, plan.phases())
    rows = len(record.t)
    assert record.stopped is None and rows == len(result.t) - 1
    np.testing.assert_allclose(record.q, result.q_measured[:rows], rtol=0, atol=1e-12)
    np.testing.assert_allclose(record.tau, result.tau[:rows], rtol=1e-12, atol=1e-12)


def test_the_swing_holds_with_the_plants_masses_one_percent_off(swing):
    _, arm, plan = swing
    for factor in (1.01, 0.99):
        result = simulate(make_plant(arm.scaled(factor)), plan.phases(), plan.q0)
        _assert_kept(arm, plan, result)


def test_the_swing_runs_on_mujoco_as_on_the_native_engine(swing):
    """Both engines, the supervisor on: the same swing, the brake engaging within 1 mrad."""
    _, arm, plan = swing
    mujoco = simulate(make_plant(arm, engine="mujoco"), plan.phases(), plan.q0)
    native = simulate(make_plant(arm), plan.phases(), plan.q0)
    _assert_kept(arm, plan, mujoco)
    rows = min(len(mujoco.t), len(native.t))  # the settle test may end period (ii) a sample apart
    swing_rows = int(plan.trajectory.duration / plan.dt)
    assert rows > swing_rows and np.abs(mujoco.q[:swing_rows] - native.q[:swing_rows]).max() < 1e-3


def _assert_kept(arm, plan, result):
    p = arm.passive[0]
    assert result.stopped is None, result.stopped
    engaged = int(np.argmax(result.brakes[:, 0]))  # the sample the passive joint's brake engages
    assert engaged > 0 and abs(result.q[engaged, p] - plan.goal[p]) <= ENGAGE
    assert ptp_errors(plan, result)["passive_error"] <= ENGAGE
    limits = arm.limits
    assert np.all(result.q >= limits.lower) and np.all(result.q <= limits.upper)
    assert np.all(np.abs(result.qd) <= limits.velocity)
    assert np.all(np.abs(result.tau_applied) <= limits.effort[list(arm.active)])


@pytest.mark.slow
@pytest.mark.parametrize("case", list(CASES))
def test_passivearm_ptp_with_no_planner_flag_swings_the_elbow(robots, case, tmp_path, capsys):
    """The command's own path, end to end: the three periods refuse, it falls back to the optimal
    swing, runs it and writes its files."""
    robot, passive, tip, start, goal = CASES[case]
    args = ["ptp", "--urdf", str(robots.urdf(robot)), "--passive", passive, "--tip", tip,
            "--start", *map(str, start), "--goal", *map(str, goal), "--out", str(tmp_path)]
    assert main(args) == 0
    out = capsys.readouterr().out
    assert "optimal swing" in out and "local optimum" in out
    with open(tmp_path / "trajectory.csv") as stream:
        rows = list(csv.DictReader(stream))
    engaged = next(row for row in rows if float(row[f"brake_{passive}"]) == 1.0)
    assert abs(float(engaged[f"q_{passive}"]) - goal[_arm(robots, case).joint_index(passive)]) <= ENGAGE
    arm = _arm(robots, case)
    for j, name in enumerate(arm.joints):
        assert max(abs(float(row[f"dq_{name}"])) for row in rows) <= arm.limits.velocity[j]
    for name in ("ptp.png", "run.png", "stick.png"):
        assert (tmp_path / name).stat().st_size > 10_000


def test_refusals_in_numbers(robots, capsys, tmp_path):
    arm = _ur5(robots)
    narrow = arm.with_limits({"shoulder_lift_joint": {"lower": -2.0, "upper": -0.5}})
    behind = list(GOAL)
    behind[1] = -3.5  # nor any whole turn away lies in [-2, -0.5]
    with pytest.raises(ConfigurationError, match=r"shoulder_lift_joint \(.*\) is outside its position limits \[-2, -0.5\]"):
        plan_optimal_ptp(narrow, START, behind)
    with pytest.raises(ConfigurationError, match=r"no rest-to-rest motion of at most 0.4 s .*elbow_joint"):
        plan_optimal_ptp(arm, START, GOAL, max_duration=0.4)
    with pytest.raises(ConfigurationError, match="objective must be one of"):
        plan_optimal_ptp(arm, START, GOAL, objective="fast")
    # The seed's horizontal arm has no gravity to swing against, and no tree: exit 2, one line.
    assert main(["ptp", "--planner", "optimal", "--out", str(tmp_path)]) == 2
    assert "--planner optimal needs a URDF arm" in capsys.readouterr().err
    assert math.isfinite(arm.limits.upper[1])


def test_the_pendulum_period_of_a_passive_rod_is_its_closed_form(tmp_path):
    """A thin rod of length L on a passive joint under gravity: G = m g L / 2 at any angle (from
    the torque and its slope), M_pp = m L^2 / 3, period 2 pi sqrt(2 L / (3 g))."""
    from passivearm.models.chain import serial_chain_urdf
    from passivearm.plan.optimal import _pendulum_period

    length, mass = 0.5, 1.3
    path = tmp_path / "pendulum.urdf"
    path.write_text(serial_chain_urdf("pendulum", [("yaw", "0 0 1", "0 0 0", 0.0, 0.2),
                                                   ("swing", "0 1 0", "0 0 0", length, mass)], radius=0.0))
    arm = pa.load_urdf(path, passive=["swing"], tip="tool", gravity=(0, 0, -9.81))
    expected = 2 * math.pi * math.sqrt(2 * length / (3 * 9.81))
    for angle in (0.0, 0.7, -2.0):
        assert _pendulum_period(arm, np.array([0.3, angle])) == pytest.approx(expected, rel=1e-5)


@pytest.mark.parametrize("heading, expected", [(0.85, "bisection"), (0.88, "near")])
def test_when_the_free_final_time_solve_fails_the_search_still_ends_feasible_and_within_tolerance(planar3, heading,
                                                                                                  expected):
    """The fallback of the minimum-time search, on an oracle whose motions exist from 0.9 s: the
    free solve fails heading to ``heading``; a fixed solve just above it, then bisection."""
    from passivearm.plan.optimal import TIME_TOLERANCE, _shortest

    calls = []

    def attempt(T, guess, shortest=None, max_iterations=None):
        calls.append((T, shortest))
        if shortest is not None:
            return False, guess, heading
        return T >= 0.9, guess, T

    motion = (np.zeros((5, 3)), np.ones((5, 3)), np.ones((5, 3)))  # (q, v, a) at the knots: rescaled, not solved
    T, _ = _shortest(planar3, np.zeros(3), np.full(3, 0.1), 1.6, motion, 0.0, attempt)
    assert T >= 0.9 and T <= 0.9 / (1 - TIME_TOLERANCE)  # feasible, and at most the tolerance above the minimum
    assert calls[0] == (1.6, pytest.approx(max(0.16, 0.1 / planar3.limits.velocity.min())))
    assert calls[1][0] == pytest.approx(heading * (1 + TIME_TOLERANCE))
    if expected == "near":
        assert T == pytest.approx(heading * (1 + TIME_TOLERANCE)) and len(calls) == 2
    else:
        assert len(calls) > 3


def test_sequential_release_swings_the_group_the_three_periods_cannot_position(examples_dir):
    """More passive joints than motors: the vertical planar 3R arm with its elbow and wrist passive
    and one motor at the shoulder (velocity limits 2.5 rad/s). Released first, the elbow feels
    2.45 N m of gravity, and holding it still needs the shoulder at its limit within 0.22 s: that
    group swings (the wrist braked), then the wrist is positioned by the three periods."""
    arm = pa.load_urdf(examples_dir / "planar3.urdf", passive=["elbow", "wrist"], tip="tool", allow_underactuated=True)
    arm = arm.with_limits({j: {"velocity": 2.5} for j in arm.joints})
    q0, goal = np.array([0.3, 0.5, 0.2]), np.array([0.5, 0.2, -0.2])
    with pytest.raises(ConfigurationError, match=r"group \['elbow'\].*elbow 2.45 N m of gravity"):
        plan_ptp(arm, q0, goal, planner="periods")
    plan = plan_ptp(arm, q0, goal)
    releases = [p for p in plan.periods if p.label.startswith("(ii)")]
    assert [p.brakes for p in releases] == [(False, True), (True, False)]  # one brake released at a time
    assert "optimal swing" in releases[0].label and "optimal" not in releases[1].label
    assert plan.optimal is not None and plan.trajectory is not None
    assert np.abs(plan.trajectory.q[:, 2] - q0[2]).max() == 0.0  # the braked wrist stays in the plan
    for factor in (1.0, 1.01, 0.99):
        result = simulate(make_plant(arm.scaled(factor)), plan.phases(), q0)
        assert result.stopped is None, result.stopped
        errors = ptp_errors(plan, result)
        assert errors["passive_error"] <= ENGAGE and errors["brakes_on"]
        assert np.all(np.abs(result.qd) <= arm.limits.velocity)
        swinging = result.t < releases[0].duration
        assert np.ptp(result.q[swinging, 2]) < 1e-12  # the wrist's brake holds it through the swing
