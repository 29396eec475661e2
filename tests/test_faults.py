"""Safe on faults: every injected fault kind, on both engines, ends stopped with the brakes engaged
on the sample the fault became detectable, with the right reason; the CLI exits 3."""

import re

import numpy as np
import pytest

from passivearm.cli import main
from passivearm.experiments import make_ptp_plan, run_plan, step_scenario
from passivearm.sim import read_csv
from passivearm.sim.faults import FAULT_KINDS, Fault, parse_fault
from passivearm.supervisor import Supervision

#: kind -> (fault text, scenario, detection kind, earliest and latest detection time [s]).
#: Sensor and motor faults during the seed's y step (psi released); brake faults in its PTP.
MATRIX = {
    "nan": ("nan:psi@0.5", "step", "non-finite reading", 0.5, 0.5),
    "dropout": ("dropout:psi@0.5", "step", "jump", 0.5, 0.5),
    "spike": ("spike:psi@0.5", "step", "jump", 0.5, 0.5),
    "bias": ("bias:psi@0.3", "step", "jump", 0.3, 0.3),
    "freeze": ("freeze:psi@0.1", "step", "model mismatch", 0.1, 0.25),
    "weak-motor": ("weak-motor:phi@0.1", "step", "model mismatch", 0.1, 0.4),
    "dead-motor": ("dead-motor:phi@0.1", "step", "model mismatch", 0.1, 0.4),
    "brake-stuck-off": ("brake-stuck-off:psi@0", "ptp", "braked joint moved", 0.0, 0.2),
    "brake-stuck-on": ("brake-stuck-on:psi@0", "ptp", "model mismatch", 0.2, 0.4),
    "brake-slip": ("brake-slip=0.05:psi@0", "ptp", "braked joint moved", 0.0, 0.2),
}


def test_the_matrix_covers_every_fault_kind():
    assert sorted(MATRIX) == sorted(FAULT_KINDS)


def _run(scenario, fault, engine):
    if scenario == "step":
        return step_scenario("y", 0.05, duration=1.5, engine=engine, faults=[fault]).result
    return run_plan(make_ptp_plan(None), engine=engine, faults=[fault]).result


@pytest.mark.parametrize("engine", ["native", "mujoco"])
@pytest.mark.parametrize("kind", sorted(MATRIX))
def test_each_fault_stops_the_run_with_the_brakes_engaged(kind, engine, tmp_path):
    text, scenario, detection, earliest, latest = MATRIX[kind]
    result = _run(scenario, text, engine)
    assert result.stopped and result.faults, f"{kind} on {engine} was not detected"
    fault = result.faults[0]
    assert fault.kind == detection
    assert result.stop_kind == ("singular" if detection == "singular point crossed" else "fault")
    assert earliest - 1e-9 <= fault.t <= latest + 1e-9
    # Stopped on that sample: the last row is the fault's instant, brakes commanded on, motors off.
    assert result.t[-1] == pytest.approx(fault.t)
    assert result.brakes[-1].all() and not np.any(result.tau[-1]) and not np.any(result.tau_applied[-1])
    columns = read_csv(result.to_csv(tmp_path / "run.csv"))
    for name, values in columns.items():
        if not (name.startswith("ref_") or name == "singularity"):  # NaN there means "not controlled"
            assert np.isfinite(values).all(), f"{name} has NaN after {kind} on {engine}"


def test_the_csv_records_what_happened_not_what_was_commanded(tmp_path):
    result = _run("ptp", "brake-stuck-off:psi@0", "native")
    assert result.brakes[0].all() and not result.brakes_actual[0].any()  # commanded on, actually off
    weak = step_scenario("y", 0.05, duration=0.2, faults=["weak-motor=0.25:phi@0.05"]).result
    after = weak.t >= 0.05
    np.testing.assert_allclose(weak.tau_applied[after][:-1], 0.25 * weak.tau[after][:-1])


def test_a_singular_point_crossed_between_samples_stops_at_the_crossing():
    # x -> 0.5999 m: the stretched arm (x = 0.6 m) is singular for x control; the measure changes
    # sign between two samples long before any sample lands on the singular point.
    for engine in ("native", "mujoco"):
        result = step_scenario("x", 0.5999, duration=1.0, engine=engine).result
        assert result.faults and result.faults[0].kind == "singular point crossed"
        assert result.stop_kind == "singular"  # what the planners read: a crossing is a singular stop
        measure = result.singularity[np.isfinite(result.singularity)]
        assert measure[-1] < 0 and abs(result.faults[0].value) > 0.1  # a clear change of sign, not a zero
        assert result.brakes[-1].all()


def test_the_native_and_mujoco_engines_stop_the_same_way():
    for text in ("nan:psi@0.5", "dead-motor:phi@0.1"):
        native, mj = (step_scenario("y", 0.05, duration=1.0, engine=e, faults=[text]).result for e in ("native", "mujoco"))
        assert native.faults[0].kind == mj.faults[0].kind
        assert native.faults[0].t == pytest.approx(mj.faults[0].t, abs=0.01)


def test_clean_runs_raise_no_false_alarm():
    from passivearm.experiments import REALISTIC

    for run in (step_scenario("y", 0.05, variant=REALISTIC), step_scenario("x", 0.45, payload=0.5, variant=REALISTIC),
                step_scenario("y", 0.05, scale=1.2)):
        assert run.result.stopped is None and not run.result.faults
    assert run_plan(make_ptp_plan(None, variant=REALISTIC), variant=REALISTIC, seed=3).result.stopped is None


@pytest.mark.parametrize("text, fragment", [
    ("nan:psi", "KIND[=VALUE][:JOINT]@T"),
    ("melt:psi@1", "unknown fault kind 'melt'"),
    ("nan:psi@-1", "non-negative"),
    ("nan=3:psi@1", "takes no value"),
    ("weak-motor=1.5:phi@1", "in [0, 1)"),
    ("bias=:psi@1", "value after '=' is missing"),
    ("bias=x:psi@1", "must be numbers"),
])
def test_malformed_faults_are_refused(text, fragment):
    with pytest.raises(ValueError, match=re.escape(fragment)):
        parse_fault(text)


def test_faults_must_fit_the_arm():
    with pytest.raises(ValueError, match="has no motor"):
        step_scenario("y", 0.05, duration=0.1, faults=[Fault("dead-motor", 0.0, "psi")])
    with pytest.raises(ValueError, match="unknown joint 'wrist'"):
        step_scenario("y", 0.05, duration=0.1, faults=["nan:wrist@0"])
    with pytest.raises(ValueError, match="Supervision.model_window"):
        Supervision(model_window=-1.0)


def test_cli_fault_runs_exit_3_with_the_reason_and_keep_their_files(tmp_path, capsys):
    assert main(["step", "--controlled", "y", "--target", "0.05", "--fault", "nan:psi@0.5", "--out", str(tmp_path)]) == 3
    captured = capsys.readouterr()
    assert captured.err.count("\n") == 1 and "non-finite reading (psi)" in captured.err
    assert (tmp_path / "trajectory.csv").exists()
    assert main(["ptp", "--fault", "brake-stuck-on:psi@0", "--engine", "mujoco", "--out", str(tmp_path)]) == 3
    assert "model mismatch" in capsys.readouterr().err
    assert main(["step", "--controlled", "y", "--target", "0.05", "--fault", "melt@1", "--out", str(tmp_path)]) == 2
    assert "unknown fault kind 'melt'" in capsys.readouterr().err


class _NaNAfter:
    """A controller whose torque turns NaN at ``t_bad`` (a bug in a user's controller)."""

    def __init__(self, inner, t_bad):
        self.inner, self.t_bad = inner, t_bad
        self.reference_names = inner.reference_names
        self.arm, self.dt = inner.arm, inner.dt

    def initial_state(self, t, q, qd):
        return self.inner.initial_state(t, q, qd)

    def desired(self, state, t):
        return self.inner.desired(state, t)

    def step(self, state, t, q, qd):
        tau, state = self.inner.step(state, t, q, qd)
        return ([float("nan")] * len(tau) if t >= self.t_bad - 1e-12 else tau), state


@pytest.mark.parametrize("supervised", [True, False])
def test_a_nan_torque_stops_both_engines_the_same_way_and_never_reaches_the_csv(supervised, tmp_path):
    import passivearm as pa
    from passivearm.control import OperationalController, triple_pole_gains
    from passivearm.experiments import seed_start
    from passivearm.plan import Step
    from passivearm.sim import Phase, make_plant, simulate

    arm = pa.TwoLinkArm()
    outcomes = []
    for engine in ("native", "mujoco"):
        controller = _NaNAfter(OperationalController(arm, ("y",), Step([0.05]), triple_pole_gains(10.0), tol=0.02), 0.3)
        options = {} if supervised else {"supervision": None}
        result = simulate(make_plant(arm, engine=engine), [Phase(1.0, controller, (False,))], seed_start(arm), **options)
        assert result.stopped and result.t[-1] == pytest.approx(0.3)
        assert result.brakes[-1].all() and np.isfinite(result.tau).all() and np.isfinite(result.tau_applied).all()
        columns = read_csv(result.to_csv(tmp_path / f"{engine}.csv"))
        assert all(np.isfinite(v).all() for k, v in columns.items() if not (k.startswith("ref_") or k == "singularity"))
        outcomes.append(result.stopped.split(":")[0] if supervised else result.stopped.split(" at t")[0])
    assert outcomes[0] == outcomes[1]


def test_dry_friction_that_sticks_within_a_sample_is_not_a_model_mismatch_and_a_frozen_encoder_still_is(light_link):
    """A light link with dry friction (0.02 N m on 4.2e-5 kg m^2: 480 rad/s^2) driven by a square
    wave reverses within a sample. The supervisor's model steps as the native plant does
    (``model_step``: stick-slip exact), so the clean run is not stopped; the forward dynamics at the
    reading alone (``step=None``, what the prediction was) predicts j2 off by 47 mrad and calls it
    a model mismatch at 0.26 s. A frozen encoder on the same joint is still found."""
    from passivearm.sim import make_plant, model_step, simulate
    from passivearm.supervisor import Supervisor

    arm, phases = light_link
    clean = simulate(make_plant(arm), phases, np.zeros(3))
    frozen = simulate(make_plant(arm), phases, np.zeros(3), faults=[parse_fault("freeze:j2@0.2")])
    assert clean.stopped is None and np.ptp(clean.q[:, 2]) > 0.02  # it moved, and was not stopped
    assert frozen.stop_kind == "fault" and "model mismatch (j2)" in frozen.stopped and 0.2 < frozen.t[-1] < 0.25

    def watched(step):
        """The clean run's readings through a supervisor, as the loop feeds it: the first fault's time."""
        supervisor = Supervisor(arm, 0.002, Supervision(), step=step)
        for k in range(len(clean.t) - 1):
            fault = supervisor.check_reading(clean.t[k], clean.q[k], clean.qd[k], (True,))
            if fault is not None:
                return fault
            supervisor.advance_model(clean.tau[k], (True,))
        return None

    assert watched(model_step(arm)) is None
    explicit = watched(None)
    assert explicit is not None and explicit.kind == "model mismatch" and explicit.joint == "j2"
