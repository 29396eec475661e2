"""The command line: thin shell, exit status 2 and one line on stderr for bad input."""

import subprocess
import sys

import numpy as np
import pytest

import passivearm as pa
from passivearm.cli import main


def test_coupling_command_prints_the_law_at_the_seed_start(capsys):
    assert main(["coupling"]) == 0
    out = capsys.readouterr().out
    arm = pa.TwoLinkArm()
    q = pa.inverse_kinematics(arm, (0.4, 0.0), elbow="down")
    for name in ("x", "y"):
        tau = pa.coupling_torque(arm, q, [0.0, 0.0], [1.0], controlled=(name,))[0]
        s = pa.dynamic_singularity(arm, q, controlled=(name,))
        assert f"{tau:.6f}" in out and f"{s:.6f}" in out


@pytest.mark.parametrize("argv, fragment", [
    (["coupling", "--x", "1.0"], "outside the workspace"),
    (["coupling", "--elbow", "sideways"], "invalid choice"),
    (["coupling", "--payload", "-1"], "payload"),
    (["nonsense"], "invalid choice"),
    (["step", "--controlled", "y", "--target", "0.05", "--hardware", "--observer"], "give one"),
    (["sweep", "step", "--runs", "2", "--hardware", "--observer"], "give one"),
])
def test_bad_arguments_exit_2_with_one_line(capsys, argv, fragment):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert fragment in err
    assert len(err.strip().splitlines()) == 1
    assert "Traceback" not in err


def test_console_script_runs_as_a_module():
    result = subprocess.run([sys.executable, "-m", "passivearm", "coupling", "--x", "2"], capture_output=True, text=True)
    assert result.returncode == 2
    assert len(result.stderr.strip().splitlines()) == 1


def test_step_command_writes_csv_and_plot(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["step", "--controlled", "y", "--target", "0.05", "--duration", "2", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "final_error" in text and "settling_time" in text
    header = (out / "trajectory.csv").read_text().splitlines()[0].split(",")
    assert header[:7] == ["t", "q_phi", "q_psi", "dq_phi", "dq_psi", "tau_phi", "brake_psi"]
    assert (out / "step.png").stat().st_size > 10_000
    assert not [p for p in out.iterdir() if p.name.startswith(".") and p.name != ".passivearm-files"]


def test_track_command_realistic(tmp_path, capsys):
    assert main(["track", "--controlled", "x", "--realistic", "--out", str(tmp_path)]) == 0
    assert "rms_error" in capsys.readouterr().out
    assert (tmp_path / "track.png").exists()


@pytest.mark.parametrize("flag", ["--observer", "--hardware"])
def test_step_on_the_observer_and_the_hardware_scenario(tmp_path, capsys, flag):
    """The velocity observer and the calibrated hardware scenario from the command line; the
    hardware run reads coarser encoders, so its measured error is not the realistic run's."""
    assert main(["step", "--controlled", "x", "--target", "0.45", "--duration", "1.5", flag, "--out",
                 str(tmp_path / flag)]) == 0
    text = capsys.readouterr().out
    assert "measured_error" in text
    assert (tmp_path / flag / "step.png").exists()


def test_step_into_a_singular_point_stops_exits_3_and_still_writes(tmp_path, capsys):
    # A run that stopped early is not a success (DESIGN.md: exit status 3, the reason on stderr).
    assert main(["step", "--controlled", "y", "--target", "0.1", "--out", str(tmp_path)]) == 3
    captured = capsys.readouterr()
    assert "STOPPED" in captured.out
    assert captured.err.count("\n") == 1 and "dynamic singular point" in captured.err
    assert (tmp_path / "trajectory.csv").exists()


@pytest.mark.parametrize("argv, fragment", [
    (["step", "--controlled", "w", "--target", "0.05"], "invalid choice"),
    (["step", "--controlled", "y", "--target", "nan"], "finite"),
    (["step", "--controlled", "y", "--target", "0.9"], "outside the workspace"),
    (["step", "--controlled", "y", "--target", "0.05", "--duration", "-1"], "non-negative"),
    (["step", "--controlled", "y", "--target", "0.05", "--engine", "bullet"], "invalid choice"),
    (["step", "--controlled", "y"], "required"),
])
def test_step_bad_arguments(capsys, argv, fragment):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert fragment in err and len(err.strip().splitlines()) == 1


def test_unwritable_output_exits_2(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    assert main(["step", "--controlled", "y", "--target", "0.05", "--out", str(blocker / "sub")]) == 2
    assert "cannot write" in capsys.readouterr().err


def test_bench_command_prints_ratios(capsys):
    # Speed is reported, never asserted: this checks the command runs and says what it measured.
    assert main(["bench", "coupling"]) == 0
    out = capsys.readouterr().out
    assert "x faster (target >= 25x)" in out and "x their cost (target <= 2x)" in out


@pytest.mark.parametrize("sensing, tolerance", [([], 1e-5), (["--observer", "--seed", "3"], 1e-3)])
def test_move_command_on_a_urdf_arm(examples_dir, tmp_path, capsys, sensing, tolerance):
    """Exact sensing, and the realistic chain with the observer: 8192 counts/rev on the passive
    elbow (a count moves the tip about 0.2 mm), its unmodelled friction, gravity in the plane; the
    tip ends a few counts from its goal (0.48 mm in z; 0.63 mm with differenced velocities)."""
    argv = ["move", "--urdf", str(examples_dir / "planar3.urdf"), "--passive", "elbow", "--tip", "tool",
            "--controlled", "x", "z", "--to", "0.55", "-0.4", "--start", "0.3", "0.9", "-0.6",
            "--gravity", "0", "-9.81", "0", *sensing, "--out", str(tmp_path)]
    assert main(argv) == 0
    out = capsys.readouterr().out
    errors = [float(line.split("final error ")[1].split()[0]) for line in out.splitlines() if "final error" in line]
    assert len(errors) == 2 and max(errors) < tolerance
    assert (tmp_path / "move.png").exists() and (tmp_path / "trajectory.csv").exists()


def test_dynamics_option_runs_the_pinocchio_reference_to_the_same_result(examples_dir, tmp_path, capsys):
    """``--dynamics pinocchio`` makes every quantity a Pinocchio call: the same move, the same
    trajectory to round-off; another name exits 2 in one line."""
    import pandas as pd

    argv = ["move", "--urdf", str(examples_dir / "planar3.urdf"), "--passive", "elbow", "--tip", "tool",
            "--controlled", "x", "z", "--to", "0.55", "-0.4", "--start", "0.3", "0.9", "-0.6",
            "--gravity", "0", "-9.81", "0"]
    tables = []
    for dynamics in ("compiled", "pinocchio"):
        assert main(argv + ["--dynamics", dynamics, "--out", str(tmp_path / dynamics)]) == 0
        tables.append(pd.read_csv(tmp_path / dynamics / "trajectory.csv"))
    capsys.readouterr()
    joints = [c for c in tables[0].columns if c.startswith("q_")]
    assert joints and len(tables[0]) == len(tables[1])
    np.testing.assert_allclose(tables[0][joints].to_numpy(), tables[1][joints].to_numpy(), atol=1e-9)
    assert main(argv + ["--dynamics", "fast", "--out", str(tmp_path / "fast")]) == 2
    err = capsys.readouterr().err
    assert "--dynamics" in err and len(err.strip().splitlines()) == 1


def test_torque_limit_one_value_binds_every_motor_and_a_pair_overrides_it(examples_dir, tmp_path, capsys):
    # Without gravity in the arm's plane, the move asks far more than 0.05 N m of the shoulder
    # and less than that of the wrist: one value for all motors makes the model saturate the
    # shoulder (refused, exit 2); the same value with a pair that frees the shoulder runs.
    argv = ["move", "--urdf", str(examples_dir / "planar3.urdf"), "--passive", "elbow", "--tip", "tool",
            "--controlled", "x", "z", "--to", "0.55", "-0.4", "--start", "0.3", "0.9", "-0.6",
            "--gravity", "0", "-9.81", "0", "--out", str(tmp_path)]
    assert main(argv + ["--torque-limit", "0.05"]) == 2
    err = capsys.readouterr().err
    assert "torque saturated (shoulder)" in err and "torque limit 0.05 N m" in err
    assert main(argv + ["--torque-limit", "0.05", "shoulder=100"]) == 0
    capsys.readouterr()
    assert main(argv + ["--torque-limit", "0.05", "0.06"]) == 2
    assert "one value for all motors" in capsys.readouterr().err


@pytest.mark.parametrize("extra, fragment", [
    (["--controlled", "x", "--to", "0.5"], "r = 2"),
    (["--controlled", "x", "z", "--to", "0.5"], "one value per controlled coordinate"),
    (["--controlled", "x", "w", "--to", "0.5", "0.1"], "unknown operational coordinate 'w'"),
])
def test_move_command_rejects_bad_requests(examples_dir, tmp_path, capsys, extra, fragment):
    argv = ["move", "--urdf", str(examples_dir / "planar3.urdf"), "--passive", "elbow", "--tip", "tool",
            "--out", str(tmp_path)] + extra
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert fragment in err and len(err.strip().splitlines()) == 1


def test_outputs_are_complete_and_readable_files(tmp_path, capsys):
    import os
    import stat

    from PIL import Image

    assert main(["step", "--controlled", "y", "--target", "0.05", "--duration", "1", "--gif", "--out", str(tmp_path)]) == 0
    mask = os.umask(0)
    os.umask(mask)
    for name in ("trajectory.csv", "step.png", "motion.gif"):
        mode = stat.S_IMODE((tmp_path / name).stat().st_mode)
        assert mode == 0o666 & ~mask, (name, oct(mode))  # not a temporary file's private 0600
    with Image.open(tmp_path / "motion.gif") as gif:
        assert gif.n_frames == 16  # 1 s at 15 frames a second, both ends included
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".") and p.name != ".passivearm-files"]


def test_bench_takes_no_section_or_known_ones(capsys):
    from passivearm.cli import build_parser

    assert build_parser().parse_args(["bench"]).sections == []  # all of them (make bench)
    assert main(["bench", "nope"]) == 2
    assert "unknown bench section 'nope'" in capsys.readouterr().err


def test_a_refused_run_leaves_no_empty_output_folder(tmp_path, capsys):
    out = tmp_path / "never"
    assert main(["step", "--controlled", "y", "--target", "0.9", "--out", str(out)]) == 2
    assert not out.exists()


def test_ctrl_c_exits_130_with_one_line(monkeypatch, tmp_path, capsys):
    import passivearm.experiments.scenarios as scenarios  # the step command imports it when it runs

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(scenarios, "step_scenario", interrupted)
    assert main(["step", "--controlled", "y", "--target", "0.05", "--out", str(tmp_path / "x")]) == 130
    err = capsys.readouterr().err
    assert err.strip() == "passivearm: interrupted; brakes engaged, motors off"
    assert not (tmp_path / "x").exists()


@pytest.mark.slow
def test_a_killed_repeatability_study_leaves_no_worker(tmp_path):
    import os
    import signal
    import subprocess
    import sys
    import time

    # --hardware: the Python loop on a process pool (ideal or realistic, the seed's arm runs in-process, compiled)
    parent = subprocess.Popen([sys.executable, "-m", "passivearm", "ptp", "--hardware", "--runs", "2000",
                               "--out", str(tmp_path)], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)

    def children():
        found = []
        for entry in os.listdir("/proc"):
            if entry.isdigit():
                try:
                    with open(f"/proc/{entry}/stat") as stat:
                        if int(stat.read().rsplit(")", 1)[1].split()[1]) == parent.pid:
                            found.append(int(entry))
                except (OSError, IndexError, ValueError):
                    pass
        return found

    workers = []
    for _ in range(200):  # wait for the pool (at most 20 s)
        workers = children()
        if len(workers) >= 2:
            break
        time.sleep(0.1)
    assert len(workers) >= 2, "the study did not start its workers"
    parent.send_signal(signal.SIGKILL)
    parent.wait()
    deadline = time.time() + 10
    alive = workers
    while alive and time.time() < deadline:
        alive = [pid for pid in workers if os.path.exists(f"/proc/{pid}") and _not_zombie(pid)]
        time.sleep(0.1)
    assert not alive, f"workers {alive} outlived their killed parent"


def _not_zombie(pid):
    try:
        with open(f"/proc/{pid}/stat") as stat:
            return stat.read().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


def test_two_runs_into_one_folder_do_not_mix_their_files(tmp_path, capsys):
    assert main(["ptp", "--out", str(tmp_path)]) == 0
    (tmp_path / "notes.txt").write_text("mine")
    assert main(["step", "--controlled", "y", "--target", "0.05", "--duration", "0.2", "--out", str(tmp_path)]) == 0
    names = {p.name for p in tmp_path.iterdir()}
    assert names == {".passivearm-files", "notes.txt", "step.png", "trajectory.csv"}  # no ptp.png, stick.png left


def test_a_pole_so_fast_its_gains_overflow_is_refused_in_one_line(tmp_path, capsys):
    # lam = 1e104 1/s: Kp = 3 lam^2 is finite, Ki = lam^3 is not (it once raised OverflowError).
    assert main(["step", "--controlled", "y", "--target", "0.05", "--lam", "1e104", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.strip() == "passivearm: error: gain Ki must be finite and non-negative, got inf"


@pytest.mark.parametrize("text, fragment", [
    ("", "empty file, no header row"),
    ("t,q_a\n0,x\n", "line 2, column 'q_a': 'x' is not a number"),
    ("t,q_a,dq_a\n0,1\n", "line 2 has 2 fields, the header 3"),
    ("a,b\n1,2\n", "not a passivearm trajectory"),
])
def test_a_malformed_csv_names_the_file_and_the_problem(tmp_path, text, fragment):
    from passivearm.sim import SimulationResult

    path = tmp_path / "run.csv"
    path.write_text(text)
    with pytest.raises(ValueError) as info:
        SimulationResult.from_csv(path)
    assert str(path) in str(info.value) and fragment in str(info.value)


def test_robustness_runs_on_the_hardware_scenario_and_refuses_a_modified_variant(tmp_path, capsys):
    import dataclasses

    from passivearm.experiments import REALISTIC, robustness_sweep

    assert main(["robustness", "--controlled", "y", "--hardware", "--payloads", "0", "0.5", "--scales", "1.0",
                 "--duration", "0.5", "--out", str(tmp_path)]) == 0
    lines = [line for line in capsys.readouterr().out.splitlines() if line.strip().startswith("1.00")]
    assert len(lines) == 2 and all(line.count("mm") == 4 for line in lines)
    with pytest.raises(pa.ConfigurationError, match="named variants"):
        robustness_sweep("y", payloads=(0.0,), scales=(1.0,), variant=dataclasses.replace(REALISTIC, passive_coulomb=0.1))


def test_options_of_ones_own_arm_without_urdf_are_refused_not_ignored(tmp_path, capsys):
    cases = [(["singularity-map", "--lock", "j1=0.1"], "--lock goes with --urdf"),
             (["sweep", "step", "--runs", "2", "--passive", "a", "--tip", "t"], "--passive, --tip go with --urdf"),
             (["ptp", "--torque-limit", "5"], "--torque-limit goes with --urdf"),
             (["ptp", "--drive", "phi"], "--drive goes with --urdf")]
    for argv, said in cases:
        assert main([*argv, "--out", str(tmp_path / "never")]) == 2, argv
        err = capsys.readouterr().err
        assert said in err and len(err.strip().splitlines()) == 1, err
    assert not (tmp_path / "never").exists()
