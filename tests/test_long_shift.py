"""The hardware loop through a long shift and the inputs people have: CSV files as spreadsheets
write them, the arm's methods on non-finite input, commands that tidy up (issue: the long shift)."""

from __future__ import annotations

import numpy as np
import pytest

import passivearm as pa
from passivearm.errors import ConfigurationError
from passivearm.sim import SimulationResult
from passivearm.sim.record import result_of


def _run(rows: int = 5):
    arm = pa.TwoLinkArm()
    q = np.column_stack([np.linspace(0, 0.1, rows), np.linspace(0, -0.1, rows)])
    return result_of(arm, 0.002, q, np.zeros((rows, 2)), np.ones((rows, 1)), np.ones((rows, 1)),
                     np.array([[True], [False]] * (rows // 2) + [[True]] * (rows % 2)), np.ones((rows, 1), dtype=bool),
                     np.zeros(rows), {}, [], None, None, (), q)


def test_a_csv_as_a_spreadsheet_writes_it_reads_back(tmp_path):
    """A UTF-8 byte-order mark and blank lines at the end (what spreadsheet programs save) read as the file."""
    run = _run()
    path = run.to_csv(tmp_path / "run.csv")
    text = path.read_text()
    (tmp_path / "bom.csv").write_bytes(b"\xef\xbb\xbf" + text.encode() + b"\n\n")
    back = SimulationResult.from_csv(tmp_path / "bom.csv")
    assert back.joints == run.joints
    np.testing.assert_array_equal(back.q, run.q)
    np.testing.assert_array_equal(back.brakes, run.brakes)
    assert back.dt == pytest.approx(0.002)


@pytest.mark.parametrize("edit, message", [
    (lambda rows: rows.__setitem__(3, "nan" + rows[3][rows[3].index(","):]), r"data row 3 has t = nan"),
    (lambda rows: rows.__setitem__(3, rows[2].split(",")[0] + rows[3][rows[3].index(","):]), r"data row 3 has the same t"),
    (lambda rows: rows.__setitem__(3, "-1.0" + rows[3][rows[3].index(","):]), r"data row 3 has a t before"),
])
def test_times_that_do_not_increase_are_refused_naming_the_row(tmp_path, edit, message):
    rows = _run().to_csv(tmp_path / "run.csv").read_text().splitlines()
    edit(rows)
    (tmp_path / "bad.csv").write_text("\n".join(rows) + "\n")
    with pytest.raises(ConfigurationError, match=message):
        SimulationResult.from_csv(tmp_path / "bad.csv")


def test_a_column_named_twice_and_a_brake_that_is_not_0_or_1_are_refused_naming_the_column(tmp_path):
    rows = _run().to_csv(tmp_path / "run.csv").read_text().splitlines()
    header = rows[0].split(",")
    twice = [header[0], header[1], header[1]] + header[3:]
    (tmp_path / "twice.csv").write_text("\n".join([",".join(twice)] + rows[1:]) + "\n")
    with pytest.raises(ConfigurationError, match=r"\['q_phi'\] appear more than once"):
        SimulationResult.from_csv(tmp_path / "twice.csv")
    brake = header.index("brake_psi")
    for value in ("0.5", "nan", "2"):
        cells = rows[2].split(",")
        cells[brake] = value
        (tmp_path / "brake.csv").write_text("\n".join(rows[:2] + [",".join(cells)] + rows[3:]) + "\n")
        with pytest.raises(ConfigurationError, match=r"column 'brake_psi' holds .* in data row 2"):
            SimulationResult.from_csv(tmp_path / "brake.csv")


def test_a_long_csv_reads_without_a_python_object_per_value(tmp_path):
    """200 000 rows: the columns come back as the arrays written, and reading them allocates about
    the table's own size (a float list per row would take several times more)."""
    import tracemalloc

    rows, columns = 200_000, 8
    table = np.random.default_rng(3).normal(size=(rows, columns))
    table[:, 0] = np.arange(rows) * 0.002
    path = tmp_path / "long.csv"
    np.savetxt(path, table, delimiter=",", header=",".join(["t"] + [f"c{i}" for i in range(1, columns)]), comments="")
    tracemalloc.start()
    columns_read = pa.sim.read_csv(path)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    np.testing.assert_allclose(np.column_stack(list(columns_read.values())), table, rtol=1e-15)
    assert peak < 3 * table.nbytes, (peak, table.nbytes)


@pytest.mark.parametrize("dynamics", ["compiled", "pinocchio"])
def test_the_arm_methods_refuse_non_finite_input(examples_dir, dynamics):
    """NaN or inf into mass_matrix, bias, tip_position or forward_dynamics is refused naming the
    argument (they returned NaN, and the seed arm's tip_position a bare 'math domain error')."""
    arms = [pa.TwoLinkArm(), pa.load_urdf(examples_dir / "spatial6.urdf", passive=["j2"], tip="tool",
                                          dynamics=dynamics)]
    checked = 0
    for arm in arms:
        zero = np.zeros(arm.n)
        calls = {"mass_matrix": lambda q, qd, u, arm=arm: arm.mass_matrix(q),
                 "bias": lambda q, qd, u, arm=arm: arm.bias(q, qd),
                 "tip_position": lambda q, qd, u, arm=arm: arm.tip_position(q),
                 "forward_dynamics": lambda q, qd, u, arm=arm: arm.forward_dynamics(q, qd, u)}
        for name, call in calls.items():
            assert np.isfinite(call(zero, zero, zero)).all()
            for argument in ("q", "qd", "u"):
                if (name in ("mass_matrix", "tip_position") and argument != "q") or (name == "bias" and argument == "u"):
                    continue
                for bad in (np.nan, np.inf, -np.inf):
                    values = {"q": zero.copy(), "qd": zero.copy(), "u": zero.copy()}
                    values[argument][0] = bad
                    with pytest.raises(ConfigurationError, match=rf"^{argument} must be finite"):
                        call(values["q"], values["qd"], values["u"])
                    checked += 1
    assert checked == 2 * 3 * (1 + 2 + 1 + 3)


def test_joint_space_control_of_a_fifty_joint_chain_is_not_refused(tmp_path):
    """Joint control of a 50-link chain's 25 active joints is never singular (det A = det M_PP > 0),
    but its Hadamard ratio underflows (1e-80) and its row-normalised A has cond 3e6: the law refused
    it as a dynamic singular point. The conditioning is now judged against the arm's own passive
    inertia's; the torques give the requested accelerations (Pinocchio's ABA), on the law and over
    a simulated move."""
    from passivearm.models.chain import serial_chain_urdf

    n = 50
    path = tmp_path / "chain.urdf"
    path.write_text(serial_chain_urdf("chain", [(f"j{i}", "0 0 1", "0 0 0", 0.3, 1.0) for i in range(n)]))
    arm = pa.load_urdf(path, passive=[f"j{i}" for i in range(1, n, 2)], tip="tool", allow_underactuated=True)
    names = tuple(f"q:{arm.joints[j]}" for j in arm.active)
    rng = np.random.default_rng(7)
    for q in (np.zeros(n), rng.uniform(-1, 1, n)):
        qd, acc = rng.normal(size=n), rng.normal(size=arm.r)
        assert abs(pa.dynamic_singularity(arm, q, names)) < 1e-60
        tau = pa.coupling_torque(arm, q, qd, acc, controlled=names)
        u = np.zeros(n)
        u[list(arm.active)] = tau
        qdd = arm.forward_dynamics(q, qd, u)
        np.testing.assert_allclose(qdd[list(arm.active)], acc, atol=1e-7)
        np.testing.assert_allclose(qdd[list(arm.passive)], pa.coupled_motion(arm, q, qd, acc, names).qdd[list(arm.passive)],
                                   atol=1e-7)
    from passivearm.experiments.move import move_scenario

    result = move_scenario(arm, names, np.full(arm.r, 0.05), start=np.zeros(n), duration=0.2, hold=0.1).result
    assert result.stopped is None, result.stopped
    np.testing.assert_allclose(result.q[-1, list(arm.active)], 0.05, atol=1e-3)


def test_a_command_removes_a_killed_commands_temporaries_and_no_folder_of_its_own_is_left_on_bad_input(tmp_path):
    """A step killed while writing its CSV left ``.trajectory.partial-XXXX.csv``: the next command
    into the folder removes it (files of one's own stay). Bad input with a new nested ``--out
    a/b/c`` leaves none of a, b, c (it removed c only)."""
    from passivearm.cli import main

    out = tmp_path / "run"
    out.mkdir()
    left = out / ".trajectory.partial-k3j9x2qz.csv"
    left.write_text("t,q_phi\n0,")
    mine = out / "notes.txt"
    mine.write_text("my notes")
    assert main(["step", "--controlled", "y", "--target", "0.05", "--duration", "0.1", "--out", str(out)]) == 0
    assert not left.exists() and mine.read_text() == "my notes" and (out / "trajectory.csv").is_file()
    assert not list(out.glob(".*partial*"))
    nested = tmp_path / "a" / "b" / "c"
    assert main(["step", "--controlled", "y", "--target", "nan", "--out", str(nested)]) == 2
    assert not (tmp_path / "a").exists()
    (tmp_path / "kept").mkdir()
    assert main(["step", "--controlled", "q", "--out", str(tmp_path / "kept" / "x" / "y")]) == 2
    assert (tmp_path / "kept").is_dir() and not (tmp_path / "kept" / "x").exists()


@pytest.mark.parametrize("faults", [(), ("nan:psi@0.9",)], ids=["to the end", "stopped by a fault"])
def test_a_run_recorded_to_a_file_as_it_goes_writes_the_in_memory_record(tmp_path, monkeypatch, faults):
    """The seed's PTP plan (brakes switched between phases) over the simulated arm, its record
    written to a CSV file in blocks of 64 rows (4 096 normally): the file is byte for byte the
    in-memory record's to_csv, the result holds the last rows with their times, and its timing is
    the whole run's; no temporary file is left."""
    from passivearm.experiments import make_ptp_plan
    from passivearm.safety import SimulatedArm, run_loop
    from passivearm.sim import make_plant, record

    monkeypatch.setattr(record, "BLOCK_ROWS", 64)
    plan = make_ptp_plan(None)

    def run(**to):
        io = SimulatedArm(make_plant(plan.arm), plan.q0, faults=faults)
        return run_loop(io, plan.arm, plan.phases(), **to)

    memory, path = run(), tmp_path / "shift" / "log.csv"
    disk = run(record_to=path)
    assert disk.recorded_to == path and memory.recorded_to is None
    assert path.read_text() == memory.to_csv(tmp_path / "memory.csv").read_text()
    assert 32 <= len(disk.t) <= 64 and len(memory.t) > 6 * 64
    np.testing.assert_array_equal(disk.t, memory.t[-len(disk.t):])
    np.testing.assert_array_equal(disk.q, memory.q[-len(disk.t):])
    assert disk.timing == memory.timing and disk.stopped == memory.stopped
    assert (memory.stopped is None) == (not faults)
    assert sorted(p.name for p in path.parent.iterdir()) == ["log.csv"]


def test_an_in_memory_record_has_the_simulators_cap():
    from passivearm.control import OperationalController, triple_pole_gains
    from passivearm.plan import Step
    from passivearm.safety import SimulatedArm, run_loop
    from passivearm.sim import Phase, make_plant
    from passivearm.sim.loop import MAX_SAMPLES

    arm = pa.TwoLinkArm()
    controller = OperationalController(arm, ("y",), Step([0.05]), triple_pole_gains(10.0))
    long = [Phase((MAX_SAMPLES + 1) * 0.002, controller, (False,))]
    io = SimulatedArm(make_plant(arm), [0.0, 1.0])
    with pytest.raises(ConfigurationError, match=r"2000001 samples .* longer than the 2000000 samples one result "
                                                 r"holds; .* record it to a file"):
        run_loop(io, arm, long)
    with pytest.raises(ConfigurationError, match=r"longer than the 2000000 samples one result holds"):
        pa.sim.simulate(make_plant(arm), long, [0.0, 1.0])


def test_a_disk_that_fails_during_a_recorded_run_ends_it_braked_and_says_so(tmp_path, monkeypatch):
    """The spool's writes fail (a full disk) during the seed's PTP plan recorded in blocks of 64:
    the loop stops at the next block, the arm braked; the result says the record could not be
    written, holds the last rows, names no file, and no file or temporary is left."""
    import errno

    from passivearm.experiments import make_ptp_plan
    from passivearm.safety import SimulatedArm, run_loop
    from passivearm.sim import make_plant, record

    def full(self):  # the spool's thread: every write fails
        while self._blocks.get() is not None:
            self.error = OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(record, "BLOCK_ROWS", 64)
    monkeypatch.setattr(record._Spool, "_write", full)
    plan = make_ptp_plan(None)
    io = SimulatedArm(make_plant(plan.arm), plan.q0)
    path = tmp_path / "shift" / "log.csv"
    result = run_loop(io, plan.arm, plan.phases(), record_to=path)
    assert result.stop_kind == "driver" and "No space left on device" in result.stopped
    assert "the record could not be written to" in result.stopped and result.recorded_to is None
    assert io.brakes == (True,) and io.applied == [0.0]
    assert 0 < len(result.t) <= 64 and result.t[-1] < 1.0  # stopped a block or two in, not at the end (3.4 s)
    assert sorted(p.name for p in path.parent.iterdir()) == []
