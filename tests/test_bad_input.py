"""Bad input that used to get through: a documented error naming the problem, or a finite answer
-- never a silent NaN, a converted complex or boolean array, a traceback or a hang."""

import math
import os
import subprocess
import sys

import mujoco
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

import passivearm as pa
from passivearm.cli import MANIFEST, main
from passivearm.coupling import compensating_accelerations, coupled_motion, eq14_torque
from passivearm.errors import ConfigurationError, ModelError
from passivearm.sim import SimulationResult

FUZZ = settings(max_examples=80, deadline=None, suppress_health_check=[HealthCheck.too_slow,
                                                                         HealthCheck.function_scoped_fixture])
#: Array kinds that are not real numbers, and shapes that are not a joint vector.
ODD_DTYPES = [np.complex128, np.bool_, "U3", "datetime64[D]"]


def _arrays(n):
    """Arrays of any dtype and shape, and real vectors of any size and value (huge and tiny too)."""
    reals = hnp.arrays(np.float64, st.integers(0, n + 2), elements=st.floats(allow_nan=True, allow_infinity=True))
    odd = st.sampled_from(ODD_DTYPES).flatmap(lambda dtype: st.just(np.zeros(n, dtype=dtype)))
    shapes = hnp.arrays(np.float64, hnp.array_shapes(min_dims=0, max_dims=2, max_side=n + 1),
                        elements=st.floats(-1e3, 1e3))
    return st.one_of(reals, odd, shapes, st.none(), st.just(np.full(n, 1e156)))


def _finite_or_refused(call):
    """The call's answer is finite, or it raises a passivearm error (a ValueError subclass)."""
    try:
        result = call()
    except pa.PassiveArmError:
        return "refused"
    values = np.asarray(result.tau if hasattr(result, "tau") else result, dtype=float)
    assert np.isfinite(values).all(), f"a silent non-finite answer: {values}"
    return "answered"


@pytest.fixture(scope="module")
def arms(spatial6):
    return {"seed": (pa.TwoLinkArm(), ("y",)), "spatial6": (spatial6, ("x", "y", "z", "q:j4"))}


@pytest.mark.parametrize("name", ["seed", "spatial6"])
@FUZZ
@given(data=st.data())
def test_the_law_answers_finitely_or_refuses(arms, name, data):
    arm, controlled = arms[name]
    q = data.draw(st.one_of(_arrays(arm.n), st.just(np.full(arm.n, 0.3))))
    qd = data.draw(_arrays(arm.n))
    acc = data.draw(st.one_of(_arrays(arm.r), st.just(np.zeros(arm.r))))
    for call in (lambda: pa.coupling_torque(arm, q, qd, acc, controlled=controlled),
                 lambda: pa.CouplingLaw(arm, controlled).torque(q, qd, acc),
                 lambda: coupled_motion(arm, q, qd, acc, controlled=controlled),
                 lambda: pa.dynamic_singularity(arm, q, controlled=controlled)):
        _finite_or_refused(call)


@pytest.mark.parametrize("dtype", ODD_DTYPES)
def test_arrays_that_are_not_real_numbers_are_refused_not_converted(arms, dtype):
    for arm, controlled in arms.values():
        odd = np.zeros(arm.n, dtype=dtype)
        with pytest.raises(ConfigurationError, match="real numbers|shape"):
            pa.coupling_torque(arm, odd, np.zeros(arm.n), np.zeros(arm.r), controlled=controlled)
        with pytest.raises(ConfigurationError, match="real numbers|shape"):
            arm.mass_matrix(odd)


def test_velocities_that_overflow_are_refused_not_nan(arms):
    """|qd| of 1e156 squares past double precision: the law's answer would be NaN."""
    for arm, controlled in arms.values():
        q, huge, acc = np.full(arm.n, 0.3), np.full(arm.n, 1e156), np.zeros(arm.r)
        with pytest.raises(ConfigurationError, match="overflows double precision"):
            pa.coupling_torque(arm, q, huge, acc, controlled=controlled)
        with pytest.raises(ConfigurationError, match="overflows double precision"):
            coupled_motion(arm, q, huge, acc, controlled=controlled)
    arm = pa.TwoLinkArm()
    with pytest.raises(ConfigurationError, match="overflows double precision"):
        compensating_accelerations(arm, [0.1, 0.5], [1e156, 1e156], [0.0], ("y",), ("x",))


def test_eq14_checks_its_input():
    arm = pa.TwoLinkArm()
    with pytest.raises(ConfigurationError, match="q must be finite"):
        eq14_torque(arm, [math.nan, 0.5], [0, 0], [1.0], ("y",), ("x",))
    with pytest.raises(ConfigurationError, match=r"qd must have shape \(2,\)"):
        eq14_torque(arm, [0.1, 0.5], [0, 0, 0], [1.0], ("y",), ("x",))
    assert np.isfinite(eq14_torque(arm, [0.1, 0.5], [0, 0], [1.0], ("y",), ("x",))).all()


def test_a_seed_arm_whose_inertias_underflow_is_refused():
    with pytest.raises(ModelError, match="underflow"):
        pa.TwoLinkArm(L=1e-200)
    assert pa.TwoLinkArm(L=1e-3).L == 1e-3  # a small arm in SI units is fine


def test_from_csv_names_every_malformed_file(tmp_path):
    cases = {
        "empty.csv": ("", "empty file"),
        "header.csv": ("t,q_a,dq_a,tau_a\n", "a header and no rows"),
        "missing.csv": ("t,q_a,tau_a\n0,1,2\n", r"missing column\(s\) \['dq_a'\]"),
        "ragged.csv": ("t,q_a,dq_a,tau_a\n0,1,2\n", "line 2 has 3 fields"),
        "text.csv": ("t,q_a,dq_a,tau_a\n0,1,x,2\n", "line 2, column 'dq_a'"),
        "foreign.csv": ("a,b\n1,2\n", "not a passivearm trajectory"),
    }
    for name, (text, message) in cases.items():
        (tmp_path / name).write_text(text)
        with pytest.raises(ConfigurationError, match=message):
            SimulationResult.from_csv(tmp_path / name)
    (tmp_path / "binary.csv").write_bytes(b"t,q_a\n\xff\xfe\x00,1\n")
    with pytest.raises(ConfigurationError, match="UTF-8"):
        SimulationResult.from_csv(tmp_path / "binary.csv")
    with pytest.raises(ConfigurationError, match="a folder"):
        SimulationResult.from_csv(tmp_path)
    assert len(cases) == 6


def test_joint_names_round_trip_through_csv(tmp_path):
    """A passive joint called actual_elbow (its brake column brake_actual_elbow is not an actual-brake
    column), and a joint whose name starts like a spreadsheet formula: every header cell carries a
    prefix (q_, tau_, brake_...), so no cell starts with one."""
    from passivearm.sim.record import result_of

    class Named(pa.TwoLinkArm):
        @property
        def joints(self):
            return ("=cmd", "actual_elbow")

    arm = Named()
    rows = 3
    result = result_of(arm, 0.002, np.zeros((rows, 2)), np.zeros((rows, 2)), np.zeros((rows, 1)), np.zeros((rows, 1)),
                       np.ones((rows, 1), dtype=bool), np.ones((rows, 1), dtype=bool), np.zeros(rows), {}, [], None,
                       None, (), np.zeros((rows, 2)))
    path = result.to_csv(tmp_path / "run.csv")
    header = path.read_text().split("\n")[0].split(",")
    assert not [cell for cell in header if cell.startswith(("=", "+", "-", "@"))]  # no cell a spreadsheet runs
    back = SimulationResult.from_csv(path)
    assert back.joints == ("=cmd", "actual_elbow") and back.passive == (1,) and back.active == (0,)
    assert back.brakes.all() and back.brakes_actual.all()


@pytest.mark.parametrize("kind", ["fifo", "zero", "binary", "folder"])
def test_a_manifest_that_is_not_a_small_text_file_is_ignored(tmp_path, kind):
    """A FIFO hung the command after its work, a link to /dev/zero read until MemoryError, binary
    bytes ended in a traceback: each is now ignored (and a file or link is replaced by the new list)."""
    out = tmp_path / "out"
    out.mkdir()
    manifest = out / MANIFEST
    if kind == "fifo":
        os.mkfifo(manifest)
    elif kind == "zero":
        manifest.symlink_to("/dev/zero")
    elif kind == "binary":
        manifest.write_bytes(b"\xff\xfe\x00 not text")
    else:
        manifest.mkdir()
    done = subprocess.run([sys.executable, "-m", "passivearm", "step", "--controlled", "y", "--target", "0.05",
                           "--duration", "0.1", "--out", str(out)], capture_output=True, text=True, timeout=120,
                          env={**os.environ, "MPLBACKEND": "Agg"})
    assert "Traceback" not in done.stderr
    if kind == "folder":  # a folder where the list goes cannot be replaced: refused in one line
        assert done.returncode == 2 and len(done.stderr.strip().split("\n")) == 1, done.stderr
    else:
        assert done.returncode == 0, done.stderr
        assert manifest.is_file() and not manifest.is_symlink()
        assert set(manifest.read_text().split()) == {"trajectory.csv", "step.png"}


def test_an_output_folder_is_locked_while_a_command_writes_it(tmp_path, capsys):
    import fcntl

    out = tmp_path / "out"
    out.mkdir()
    held = os.open(out, os.O_RDONLY)
    try:
        fcntl.flock(held, fcntl.LOCK_EX | fcntl.LOCK_NB)  # another command is writing here
        assert main(["step", "--controlled", "y", "--target", "0.05", "--duration", "0.1", "--out", str(out)]) == 2
    finally:
        os.close(held)
    assert "another passivearm command is writing into" in capsys.readouterr().err
    assert main(["step", "--controlled", "y", "--target", "0.05", "--duration", "0.1", "--out", str(out)]) == 0


def test_an_empty_output_folder_name_is_refused(capsys):
    assert main(["step", "--controlled", "y", "--target", "0.05", "--out", ""]) == 2
    assert "--out is empty" in capsys.readouterr().err


def test_adapt_without_a_payload_runs(tmp_path, capsys):
    assert main(["adapt", "--payload", "0", "--out", str(tmp_path)]) == 0
    assert "controlled_transient_ratio: nan" in capsys.readouterr().out


def _chain_urdf(links: int, gazebo: int = 0) -> str:
    inertial = ('<inertial><origin xyz="0.1 0 0"/><mass value="1"/><inertia ixx="0.01" iyy="0.01" izz="0.01" '
                'ixy="0" ixz="0" iyz="0"/></inertial>')
    parts = ['<robot name="big">', f'<link name="l0">{inertial}</link>']
    for i in range(1, links + 1):
        parts.append(f'<link name="l{i}">{inertial}</link><joint name="j{i}" type="revolute"><parent link="l{i - 1}"/>'
                     f'<child link="l{i}"/><origin xyz="0.2 0 0"/><axis xyz="0 0 1"/>'
                     f'<limit lower="-3" upper="3" effort="50" velocity="3"/></joint>')
    parts += ['<gazebo reference="l1"><sensor name="s" type="ray"><plugin name="p" filename="x.so"/></sensor></gazebo>'] * gazebo
    return "".join(parts) + "</robot>"


def test_a_urdf_of_many_gazebo_blocks_loads(tmp_path):
    """Removing the non-kinematic elements one by one was quadratic (a 50 MB file of <gazebo>
    blocks took 49 s and 650 MB); one pass now. Here 200,000 blocks (31 MB)."""
    path = tmp_path / "gazebo.urdf"
    path.write_text(_chain_urdf(3, 200_000))
    arm = pa.load_urdf(path, passive=["j2"], tip="l3")
    assert arm.n == 3 and arm.passive == (1,) and path.stat().st_size > 20e6


def test_a_chain_too_deep_for_pinocchios_parser_is_refused_not_a_crash(tmp_path):
    """Pinocchio's URDF parser recurses once a joint: a 5,000-joint chain crashed the process."""
    path = tmp_path / "deep.urdf"
    path.write_text(_chain_urdf(5000))
    with pytest.raises(ModelError, match="5000 joints deep; at most 1000"):
        pa.load_urdf(path, passive=["j2"], tip="l3")


def _two_joint_urdf(first_link: str, second_link: str) -> str:
    return (f'<robot name="r"><link name="base"/>{first_link}{second_link}'
            '<joint name="j1" type="revolute"><parent link="base"/><child link="l1"/><axis xyz="0 0 1"/>'
            '<limit lower="-3" upper="3" effort="10" velocity="3"/></joint>'
            '<joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/><origin xyz="0.3 0 0"/>'
            '<axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="10" velocity="3"/></joint></robot>')


ROD = ('<link name="{0}"><inertial><origin xyz="0.15 0 0"/><mass value="1"/><inertia ixx="0.001" iyy="0.01" '
       'izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>')


@pytest.mark.parametrize("second, match", [
    ('<link name="l2"/>', r"nothing has inertia about joint\(s\) \['j2'\]"),  # no <inertial> on the last link
    ('<link name="l2"><inertial><mass value="2"/><inertia ixx="0" iyy="0" izz="0" ixy="0" ixz="0" iyz="0"/>'
     '</inertial></link>', r"about joint\(s\) \['j2'\]"),  # a point mass on j2's axis
])
def test_a_joint_about_which_nothing_has_inertia_is_refused_naming_it(tmp_path, second, match):
    path = tmp_path / "arm.urdf"
    path.write_text(_two_joint_urdf(ROD.format("l1"), second))
    for dynamics in ("compiled", "pinocchio"):  # the same verdict on both backends: refused at loading
        with pytest.raises(ModelError, match=match):
            pa.load_urdf(path, passive=["j2"], tip="l2", dynamics=dynamics)
    assert pa.load_urdf(path, passive=["j2"], tip="l2", armature={"j2": 0.01}).n == 2  # armature is inertia


def test_a_file_without_inertias_is_refused(tmp_path):
    path = tmp_path / "bare.urdf"
    path.write_text(_two_joint_urdf('<link name="l1"/>', '<link name="l2"/>'))
    with pytest.raises(ModelError, match="nothing on the arm's chain has inertia"):
        pa.load_urdf(path, passive=["j2"], tip="l2")


def _stiff_arm(tmp_path, dynamics):
    """Three links; the last is a light wrist (8e-5 kg m^2 about its axis); ``dynamics`` maps a
    joint to its ``<dynamics damping friction>``. Damping 1 N m s/rad there is a time constant of
    8.5e-5 s, Coulomb friction 1 N m smoothed over 1e-3 rad/s one of 8.5e-8 s, against 1 ms steps."""
    def joint(name, parent, child, x):
        damping, friction = dynamics.get(name, (0.0, 0.0))
        return (f'<joint name="{name}" type="revolute"><parent link="{parent}"/><child link="{child}"/>'
                f'<origin xyz="{x} 0 0"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="20" velocity="5"/>'
                f'<dynamics damping="{damping}" friction="{friction}"/></joint>')

    light = ('<link name="l3"><inertial><origin xyz="0.01 0 0"/><mass value="0.05"/><inertia ixx="1e-6" iyy="1e-6" '
             'izz="8e-5" ixy="0" ixz="0" iyz="0"/></inertial></link>')
    path = tmp_path / "stiff.urdf"
    path.write_text('<robot name="r"><link name="base"/>' + ROD.format("l1") + ROD.format("l2") + light
                    + joint("j1", "base", "l1", 0) + joint("j2", "l1", "l2", 0.3) + joint("j3", "l2", "l3", 0.3)
                    + "</robot>")
    return pa.load_urdf(path, passive=["j2"], tip="l3", gravity=(0, 0, 0))


def _stiff_run(arm, **plant):
    from passivearm.control import OperationalController, triple_pole_gains
    from passivearm.plan import Quintic
    from passivearm.sim import Phase, make_plant, simulate

    controller = OperationalController(arm, ("q:j2", "q:j3"), Quintic([0.5, 0.2], [0.6, 0.3], 1.0),
                                       triple_pole_gains(8.0), tol=1e-6)
    return simulate(make_plant(arm, **plant), [Phase(1.0, controller, (False,))], [0.1, 0.5, 0.2], supervision=None)


@pytest.mark.parametrize("dynamics", [{"j1": (1.0, 0.0), "j2": (1.0, 0.0), "j3": (1.0, 0.0)},
                                      {"j1": (0.0, 0.1), "j3": (0.0, 0.002)}],
                         ids=["damping", "coulomb"])
def test_friction_from_the_file_stiffer_than_the_step_is_integrated_stably(tmp_path, dynamics):
    """Damping whose time constant (8.5e-5 s) is a tenth of the 1 ms RK4 step, or Coulomb friction
    (4e-5 s smoothed, 0.002 N m on the wrist): explicit RK4 diverged within milliseconds and the move was refused with a
    limit's reason. Damping is now taken implicitly (MuJoCo's implicitfast), dry friction as exact
    stick-slip: the 1 s move agrees with the same move at a 32-times smaller step, where plain RK4
    is stable (step x decay rate 0.18)."""
    arm = _stiff_arm(tmp_path, dynamics)
    coarse, fine = _stiff_run(arm, substeps=2), _stiff_run(arm, substeps=64)
    assert coarse.stop_kind is None and fine.stop_kind is None, (coarse.stopped, fine.stopped)
    assert np.ptp(fine.q[:, 2]) > 0.05  # the wrist moved: the comparison is of a motion
    assert np.max(np.abs(coarse.q - fine.q)) < 2e-3  # rad (3.6e-4 measured with damping)
    assert np.max(np.abs(coarse.tau - fine.tau)) < 2e-2  # N m (4.0e-3 measured)


def test_a_supervised_stiff_damped_move_is_no_false_fault_and_the_hardware_loop_runs_it_alike(tmp_path):
    """The supervisor's model prediction takes the stiff damping implicitly over a sample, as the
    plant does: explicitly it predicted the wrist 0.054 rad off within 0.1 s and called a model
    mismatch. The hardware loop over SimulatedArm records the same run, sample for sample."""
    from passivearm.control import OperationalController, triple_pole_gains
    from passivearm.plan import Quintic
    from passivearm.safety import run_loop
    from passivearm.sim import Phase, SimulatedArm, make_plant, simulate

    arm = _stiff_arm(tmp_path, {"j1": (1.0, 0.0), "j2": (1.0, 0.0), "j3": (1.0, 0.0)})

    def phases():
        controller = OperationalController(arm, ("q:j2", "q:j3"), Quintic([0.5, 0.2], [0.6, 0.3], 1.0),
                                           triple_pole_gains(8.0), tol=1e-6)
        return [Phase(1.0, controller, (False,))]

    result = simulate(make_plant(arm), phases(), [0.1, 0.5, 0.2])  # supervised (the default)
    record = run_loop(SimulatedArm(make_plant(arm), [0.1, 0.5, 0.2]), arm, phases())
    assert result.stop_kind is None and record.stopped is None, (result.stopped, record.stopped)
    rows = len(record.t)
    assert rows == len(result.t) - 1
    np.testing.assert_allclose(record.q, result.q_measured[:rows], rtol=0, atol=1e-12)
    np.testing.assert_allclose(record.tau, result.tau[:rows], rtol=0, atol=1e-12)


def test_stiff_damping_beside_stick_slip_friction_is_implicit_too(tmp_path):
    """Stick-slip friction on the shoulder: the plant integrates event by event, and the wrist's
    stiff damping inside those segments is implicit too (robosuite's Jaco, frictionloss and
    damping on light wrists, diverged here); the move agrees with the 32-times-finer one."""
    from passivearm.sim.friction import StickSlip

    arm = _stiff_arm(tmp_path, {"j3": (1.0, 0.0)})
    coarse = _stiff_run(arm, stick_slip={"j1": StickSlip(0.2, 0.1)})
    fine = _stiff_run(arm, stick_slip={"j1": StickSlip(0.2, 0.1)}, substeps=64)
    assert coarse.stop_kind is None and fine.stop_kind is None, (coarse.stopped, fine.stopped)
    assert np.max(np.abs(coarse.q - fine.q)) < 2e-3


def test_damping_stiffer_than_the_step_beside_a_compliant_drive_is_reported_as_a_divergence_naming_the_joint(
        tmp_path):
    """With a compliant drive the plant integrates links and motors as one explicit system,
    damping included: the stiff wrist then diverges, and the run says so, with the joint and its
    time constant (it used to stop at a velocity limit, as if the motion were real)."""
    from passivearm.sim.drives import Drive

    arm = _stiff_arm(tmp_path, {"j3": (1.0, 0.0)})
    result = _stiff_run(arm, drives={"j1": Drive(stiffness=2e4, motor_inertia=0.05, motor_damping=0.1)})
    assert result.stop_kind == "diverged"
    assert "the stiffest joint is j3" in result.stopped and "time constant 8.5e-05 s" in result.stopped


def test_inertias_that_break_the_triangle_inequality_name_the_link_and_the_remedy_runs_on_both_engines(tmp_path):
    """The light wrist's moments (1e-6, 1e-6, 8e-5) kg m^2 are no rigid body's: MuJoCo refused
    them naming its own body ("body_j3"). The refusal names the URDF link and what MuJoCo's
    balanceinertia would make of them; load_arm(balance_inertia=True) applies it to the arm
    itself, says so, and then MuJoCo's M is the native M, and the stiff-damped move
    (implicitfast there, implicit here) agrees between the engines."""
    from passivearm.models.mujoco_model import mujoco_model, mujoco_terms
    from passivearm.sim import make_plant

    dynamics = {"j1": (1.0, 0.0), "j2": (1.0, 0.0), "j3": (1.0, 0.0)}
    arm = _stiff_arm(tmp_path, dynamics)
    with pytest.raises(ModelError, match=r"link l3's principal moments .*A \+ B >= C.*balance_inertia=True") as refused:
        make_plant(arm, engine="mujoco")
    assert "body_j3" not in str(refused.value) and "(2.73e-05, 2.73e-05, 2.73e-05)" in str(refused.value)
    with pytest.warns(UserWarning, match=r"link l3's principal moments .* to \(2.73e-05, 2.73e-05, 2.73e-05\)") as said:
        balanced = pa.load_arm(tmp_path / "stiff.urdf", passive=["j2"], tip="l3", gravity=(0, 0, 0),
                               balance_inertia=True)
    assert len(said) == 1  # l1 and l2 are rigid bodies' moments: kept
    model = mujoco_model(balanced)
    data = mujoco.MjData(model)
    rng = np.random.default_rng(0)
    for _ in range(5):
        q, qd = rng.uniform(-2, 2, 3), rng.uniform(-2, 2, 3)
        M, b = mujoco_terms(model, data, q, qd)
        np.testing.assert_allclose(M, balanced.mass_matrix(q), rtol=1e-10, atol=1e-15)
        np.testing.assert_allclose(b, balanced.bias(q, qd), rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(balanced.mass_matrix([0, 0, 0])[:2, :2] - arm.mass_matrix([0, 0, 0])[:2, :2],
                               -(8e-5 - 2.73333e-5) * np.ones((2, 2)), rtol=1e-4)  # only the wrist's izz changed
    native, mujoco_run = _stiff_run(balanced, substeps=2), _stiff_run(balanced, engine="mujoco")
    assert native.stop_kind is None and mujoco_run.stop_kind is None, (native.stopped, mujoco_run.stopped)
    assert np.max(np.abs(native.q - mujoco_run.q)) < 1e-3  # rad (1.8e-4 measured)


def test_balance_inertia_option_on_the_command_line(tmp_path, capsys):
    arm = _stiff_arm(tmp_path, {})
    argv = ["move", "--urdf", str(tmp_path / "stiff.urdf"), "--passive", "j2", "--tip", "l3", "--gravity", "0", "0",
            "0", "--controlled", "q:j2", "q:j3", "--to", "0.6", "0.3", "--start", "0.1", "0.5", "0.2",
            "--engine", "mujoco", "--out", str(tmp_path / "out")]
    assert arm.n == 3 and main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "link l3" in err[0] and "--balance-inertia" in err[0]
    assert main(argv + ["--balance-inertia"]) == 0
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [line for line in err if line.startswith("passivearm: warning: ")] and "link l3" in err[0]


def test_the_manifest_of_written_files_is_one_commands_not_a_global(tmp_path):
    """Library calls outside a command keep no list of what they wrote (it grew forever); inside
    a command the manifest holds that command's files only."""
    from passivearm import _atomic
    from passivearm.control import OperationalController, triple_pole_gains
    from passivearm.plan import Step
    from passivearm.sim import Phase, make_plant, simulate

    arm = pa.TwoLinkArm()
    controller = OperationalController(arm, ("y",), Step([0.05]), triple_pole_gains(10.0), tol=0.02)
    result = simulate(make_plant(arm), [Phase(0.01, controller, (False,))], [0.1, 0.5])
    for k in range(3):
        result.to_csv(tmp_path / f"run{k}.csv")
    assert not _atomic._MANIFESTS
    with _atomic.recording() as written:
        result.to_csv(tmp_path / "kept.csv")
    assert written == [(tmp_path / "kept.csv").resolve()]
