"""Sweeps (issue 12): the same rows whatever the engine, workers and chunking (a real Dask
LocalCluster on the loopback address included), failed runs as rows, resume after a kill."""

import json
import os
import signal
import subprocess
import sys
import time

import pandas as pd
import pytest
from tolerances import ROUND_OFF

from passivearm.cli import main
from passivearm.errors import ConfigurationError
from passivearm.experiments import PTP_GOAL
from passivearm.experiments.sweep import SweepSpec, parse_vary, sweep

#: Short realistic steps: sensor noise, payload and plant scale all vary from run to run.
SPEC = SweepSpec("step", {"payload": (0.0, 0.5), "mass-scale": (0.9, 1.1)}, runs=12, seed=7,
                 settings={"controlled": "y", "realistic": True, "duration": 0.3})


@pytest.fixture(scope="module")
def serial():
    return sweep(SPEC, engine="serial")


def test_each_run_is_seeded_by_the_sweep_seed_and_its_index(serial):
    assert list(serial["run"]) == list(range(12))
    assert serial["noise_seed"].nunique() == 12 and serial["payload"].between(0, 0.5).all()
    assert serial["final_error"].nunique() == 12  # every run is a different draw
    again = SweepSpec(**{**SPEC.__dict__, "runs": 20})  # more runs: the first 12 are the same runs
    assert again.parameters(5) == SPEC.parameters(5)


def test_a_process_pool_and_threads_with_other_chunks_give_exactly_the_serial_rows(serial):
    pooled = sweep(SPEC, engine="processes", workers=2, chunk_size=5)
    pd.testing.assert_frame_equal(pooled, serial, check_exact=True)
    threaded = sweep(SPEC, engine="threads", workers=3, chunk_size=2)
    pd.testing.assert_frame_equal(threaded, serial, check_exact=True)


def test_a_dask_local_cluster_gives_exactly_the_serial_rows(serial):
    from dask.distributed import LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address=None) as cluster:
        assert cluster.scheduler_address.startswith("tcp://127.0.0.1:")
        table = sweep(SPEC, engine="dask", scheduler=cluster.scheduler_address, chunk_size=4)
    pd.testing.assert_frame_equal(table, serial, check_exact=True)


def test_a_run_that_meets_a_dynamic_singular_point_is_a_row_with_its_reason():
    # y alone from x = 0.4 m towards 0.2 m meets a singular point at t = 0.90 s (README, switching)
    spec = SweepSpec("step", {"lam": [10.0]}, grid=True, settings={"controlled": "y", "target": 0.2, "duration": 1.5})
    row = sweep(spec, engine="serial").iloc[0]
    assert row["stop_kind"] == "singular" and "singular" in row["stopped"]
    assert row["min_abs_singularity"] < 0.03  # the last sample recorded before the 0.02 guard stopped it


def test_bad_specs_are_refused_with_the_reason():
    for kwargs, message in [(dict(scenario="walk", vary={}), "unknown sweep scenario"),
                            (dict(scenario="ptp", vary={"mass-scale": (0.9, 1.1)}), "cannot vary 'mass-scale'"),
                            (dict(scenario="step", vary={"payload": (0.5, 0.1)}), "LOW <= HIGH"),
                            (dict(scenario="step", vary={"payload": (-1, 0)}), "non-negative"),
                            (dict(scenario="step", vary={}, runs=0), "runs must be")]:
        with pytest.raises(ConfigurationError, match=message):
            SweepSpec(**kwargs)
    assert parse_vary("payload=0:0.5") == ("payload", (0.0, 0.5))
    assert parse_vary("lam=8:12:3", grid=True) == ("lam", (8.0, 10.0, 12.0))
    with pytest.raises(ConfigurationError, match="NAME=LOW:HIGH"):
        parse_vary("weight=1:2")


def test_a_supervised_sweep_gives_the_unsupervised_rows_on_the_compiled_engine(serial):
    """No run of SPEC meets a fault, so supervising changes no row; the seed arm's supervised runs
    take the compiled engine (threads) as the unsupervised ones do."""
    from passivearm.experiments.sweep import auto_engine

    spec = SweepSpec("step", SPEC.vary, runs=12, seed=7, settings={**SPEC.settings, "supervised": True})
    assert auto_engine(spec) == "threads"
    pd.testing.assert_frame_equal(sweep(spec, engine="threads"), serial, check_exact=False, rtol=0, atol=ROUND_OFF)


def _cli(*args):
    return [sys.executable, "-m", "passivearm", *args]


@pytest.mark.slow
def test_a_killed_sweep_resumes_without_redoing_finished_chunks_and_ends_with_the_serial_table(tmp_path, serial):
    out = tmp_path / "sweep"
    args = ["sweep", "step", "--controlled", "y", "--hardware", "--duration", "0.1", "--runs", "12", "--seed", "7",
            "--vary", "payload=0:0.5", "--vary", "mass-scale=0.9:1.1", "--serial", "--chunk-size", "2",
            "--out", str(out)]  # the hardware scenario: the Python loop, slow enough to be killed half-way
    env = {**os.environ, "MPLBACKEND": "Agg"}
    process = subprocess.Popen(_cli(*args), env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                               start_new_session=True)
    deadline = time.monotonic() + 120
    while len(list((out / "chunks").glob("chunk-*.parquet"))) < 2 and time.monotonic() < deadline:
        time.sleep(0.05)
    os.killpg(process.pid, signal.SIGKILL)  # no clean-up: as a machine that loses power
    process.wait()
    kept = sorted((out / "chunks").glob("chunk-*.parquet"))
    assert 2 <= len(kept) < 6 and not (out / "sweep.parquet").exists()
    stamps = {path.name: path.stat().st_mtime_ns for path in kept}
    refused = subprocess.run(_cli(*args), env=env, capture_output=True, text=True)
    assert refused.returncode == 2 and "--resume" in refused.stderr and len(refused.stderr.strip().split("\n")) == 1
    finished = subprocess.run(_cli(*args, "--resume"), env=env, capture_output=True, text=True)
    assert finished.returncode == 0, finished.stderr
    assert {p.name: p.stat().st_mtime_ns for p in kept} == stamps  # the finished chunks were not run again
    uninterrupted = sweep(SweepSpec("step", SPEC.vary, runs=12, seed=7, settings={**SPEC.settings, "realistic": None,
                                                                                  "variant": "hardware", "duration": 0.1}),
                          engine="serial")
    pd.testing.assert_frame_equal(pd.read_parquet(out / "sweep.parquet"), uninterrupted, check_exact=True)
    assert (out / "sweep.png").stat().st_size > 10_000


def test_the_command_line_refuses_bad_input_in_one_line(tmp_path, examples_dir, capsys):
    planar = ["sweep", "move", "--urdf", str(examples_dir / "planar3.urdf"), "--passive", "elbow", "--tip", "tool",
              "--controlled", "x", "z", "--serial", "--runs", "2", "--out", str(tmp_path / "move")]
    for args, message in [(["sweep", "step", "--vary", "weight=1:2"], "NAME=LOW:HIGH"),
                          (planar + ["--to", "0.5"], "goal needs one value per controlled coordinate"),
                          (planar + ["--to", "0.5", "0.1", "--start", "0", "9", "0"], "outside its position limits"),
                          (["sweep", "ptp", "--vary", "mass-scale=0.9:1.1"], "cannot vary"),
                          (["sweep", "step", "--hardware", "--engine", "mujoco", "--out", str(tmp_path / "mj")],
                           "needs the native engine"),
                          (["sweep", "step", "--resume", "--out", str(tmp_path / "none")], "nothing to resume")]:
        status, err = main(args), capsys.readouterr().err  # in this process: the same main a shell runs
        assert status == 2 and message in err, (args, err)
        assert len(err.strip().split("\n")) == 1


def test_a_move_sweep_of_a_stock_ur5_on_the_command_line(tmp_path, robots, capsys):
    """A user's own arm from its maker's URDF: the UR5 of example-robot-data, wrist 3 passive, the tip
    moved 10 cm with the tool axis kept, under a payload and gains drawn per run."""
    ur5 = robots.urdf("ur5")
    out = tmp_path / "ur5"
    status = main(["sweep", "move", "--urdf", str(ur5), "--passive", "wrist_3_joint", "--tip", "tool0",
                   "--start", "0", "-1.2", "1.2", "-1.5707963", "-1.5707963", "0",
                   "--controlled", "x", "y", "z", "rx", "ry", "--to", "0.6409", "0.2091", "0.4030",
                   "--runs", "3", "--vary", "payload=0:0.3", "--vary", "lam=6:10", "--serial", "--out", str(out),
                   "--torque-limit", "100"])  # one limit for every motor, reloaded by every worker
    assert status == 0, capsys.readouterr().err
    table = pd.read_parquet(out / "sweep.parquet")
    assert len(table) == 3 and (table["stopped"] == "").all()
    assert json.loads((out / "sweep.json").read_text())["spec"]["settings"]["effort"] == 100.0
    assert table["payload"].between(0, 0.3).all() and table["lam"].between(6, 10).all()
    assert (table["final_error"] < 1e-3).all()  # within a millimetre (or milliradian) of the goal
    assert (table["min_abs_singularity"] > 1e-3).all()


def test_a_move_sweep_runs_its_variant(examples_dir):
    """A move sweep under the observer variant reads encoders (each run its own noise seed): its
    rows are not the exact-sensing ones, and they differ from run to run."""
    arm = {"urdf": str(examples_dir / "planar3.urdf"), "passive": ["elbow"], "tip": "tool", "gravity": [0, -9.81, 0],
           "controlled": ["x", "z"], "to": [0.55, -0.4], "start": [0.3, 0.9, -0.6]}
    exact = sweep(SweepSpec("move", {}, runs=2, seed=1, settings=arm), engine="serial")
    observed = sweep(SweepSpec("move", {}, runs=2, seed=1, settings={**arm, "variant": "observer"}), engine="serial")
    assert (exact["stopped"] == "").all() and (observed["stopped"] == "").all()
    assert exact["final_error"].iloc[0] == exact["final_error"].iloc[1] < 1e-5  # exact: no noise, same run
    assert observed["final_error"].iloc[0] != observed["final_error"].iloc[1]
    assert (observed["final_error"] > 10 * exact["final_error"]).all()


@pytest.mark.slow
def test_a_killed_worker_stops_the_sweep_with_its_reason_and_resume_finishes_it(tmp_path):
    out = tmp_path / "sweep"
    # The hardware scenario (the Python loop): runs slow enough that the pool is at work when killed.
    spec = SweepSpec("step", SPEC.vary, runs=30, seed=7, settings={"controlled": "y", "variant": "hardware",
                                                                   "duration": 0.1})
    args = ["sweep", "step", "--controlled", "y", "--hardware", "--duration", "0.1", "--runs", "30", "--seed", "7",
            "--vary", "payload=0:0.5", "--vary", "mass-scale=0.9:1.1", "--processes",
            "--chunk-size", "1", "--out", str(out)]
    env = {**os.environ, "MPLBACKEND": "Agg"}
    process = subprocess.Popen(_cli(*args), env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while not list((out / "chunks").glob("chunk-*.parquet")) and time.monotonic() < deadline:
        time.sleep(0.02)
    # The pool's workers are the command's children started by multiprocessing's spawn.
    children = [pid for pid in _processes() if _parent_of(pid) == process.pid]
    workers = [pid for pid in children if "spawn_main" in _command(pid)]
    assert workers, f"no pool worker to kill (children {[_command(pid) for pid in children]})"
    os.kill(workers[0], signal.SIGKILL)
    stderr = process.communicate(timeout=120)[1]
    done = len(list((out / "chunks").glob("chunk-*.parquet")))
    assert process.returncode == 3 and "worker process died" in stderr and "--resume" in stderr, \
        (process.returncode, done, stderr)
    ours = [line for line in stderr.strip().split("\n") if line.startswith("passivearm:")]
    others = [line for line in stderr.strip().split("\n") if line and not line.startswith("passivearm:")]
    # One line of ours; a worker killed mid-run may leave multiprocessing's resource tracker a warning.
    assert len(ours) == 1 and all("resource_tracker" in line or "warnings.warn" in line for line in others), stderr
    kept = len(list((out / "chunks").glob("chunk-*.parquet")))
    assert 1 <= kept < 30
    finished = subprocess.run(_cli(*args, "--resume"), env=env, capture_output=True, text=True)
    assert finished.returncode == 0, finished.stderr
    pd.testing.assert_frame_equal(pd.read_parquet(out / "sweep.parquet"), sweep(spec, engine="serial"), check_exact=True)


def _processes():
    return [int(entry) for entry in os.listdir("/proc") if entry.isdigit()]


def _parent_of(pid: int) -> int:
    try:
        with open(f"/proc/{pid}/stat") as stat:
            return int(stat.read().rsplit(")", 1)[1].split()[1])
    except (OSError, IndexError, ValueError):
        return -1




def test_every_varied_parameter_reaches_the_run():
    """A parameter in --vary changes the run (no silently ignored option): ptp gains, step target."""
    ptp = sweep(SweepSpec("ptp", {"lam": [8.0, 16.0]}, grid=True, settings={"realistic": True}), engine="serial")
    assert ptp["passive_error"].nunique() == 2 and (ptp["stopped"] == "").all()
    step = sweep(SweepSpec("step", {"target": [0.04, 0.05]}, grid=True, settings={"duration": 0.5}), engine="serial")
    assert step["final_error"].nunique() == 2


def _command(pid: int) -> str:
    try:
        with open(f"/proc/{pid}/cmdline", "rb") as cmdline:
            return cmdline.read().replace(b"\0", b" ").decode(errors="replace")
    except OSError:
        return ""


def test_a_ptp_sweep_reports_what_the_passive_encoder_saw():
    """The encoder reads whole counts (8192 a turn), so the measured passive error puts the reading
    on a count: goal +- error is a multiple of 2 pi / 8192, and it is within the planner's tolerance."""
    import math

    table = sweep(SweepSpec("ptp", {"payload": (0.0, 0.3)}, runs=6, seed=3, settings={"realistic": True}),
                  engine="serial")
    quantum, goal = 2 * math.pi / 8192, PTP_GOAL[1]  # the goal of psi [rad]
    for error in table["measured_passive_error"]:
        counts = [(goal + sign * error) / quantum for sign in (1.0, -1.0)]
        assert min(abs(c - round(c)) for c in counts) < 1e-6
        assert error <= quantum + 1e-12


def test_threads_give_a_urdf_arms_serial_rows(robots):
    """A PinocchioArm's Data is one thread's scratch: threads of a move sweep each load their own arm
    (shared, the runs' results differed by 3e-6 from serial)."""
    settings = {"urdf": str(robots.urdf("ur5")), "passive": ["wrist_3_joint"], "tip": "tool0",
                "controlled": ["x", "y", "z", "rx", "ry"], "to": [0.6409, 0.2091, 0.4030],
                "start": [0, -1.2, 1.2, -1.5707963, -1.5707963, 0], "duration": 0.6, "hold": 0.2}
    spec = SweepSpec("move", {"payload": (0.0, 0.3)}, runs=4, seed=1, settings=settings)
    pd.testing.assert_frame_equal(sweep(spec, engine="threads", workers=2, chunk_size=1), sweep(spec, engine="serial"), check_exact=True)


def test_auto_picks_threads_for_compiled_runs_and_processes_for_the_python_loop():
    """Threads only pay over the compiled kernels (they release the GIL; supervised runs of the seed's
    arm and URDF moves are compiled too); the Python loop (the hardware scenario's stick-slip) goes
    to processes or serially."""
    from passivearm.experiments.sweep import auto_engine, compiled_runs

    realistic = SweepSpec("step", {"payload": (0.0, 0.5)}, runs=100, settings={"realistic": True})
    hardware = SweepSpec("step", {"payload": (0.0, 0.5)}, runs=100, settings={"variant": "hardware"})
    supervised = SweepSpec("ptp", {}, runs=4, settings={"supervised": True})
    few = SweepSpec("step", {}, runs=4, settings={"variant": "hardware"})
    move = SweepSpec("move", {"payload": (0.0, 0.3)}, runs=100,
                     settings={"urdf": "ur5.urdf", "passive": ["wrist_3_joint"], "tip": "tool0",
                               "controlled": ["x", "y", "z", "rx", "ry"], "to": [0.6, 0.2, 0.4]})
    mujoco = SweepSpec("move", {"payload": (0.0, 0.3)}, runs=100, settings={**move.settings, "engine": "mujoco"})
    assert compiled_runs(realistic) and compiled_runs(supervised) and not compiled_runs(hardware)
    assert compiled_runs(move) and not compiled_runs(mujoco)
    assert auto_engine(realistic) == auto_engine(supervised) == auto_engine(move) == "threads"
    assert auto_engine(hardware) == ("processes" if (os.cpu_count() or 1) > 1 else "serial")
    assert auto_engine(few) == "serial"  # four runs: a pool's start-up would cost more
    with pytest.raises(ConfigurationError, match="unknown variant"):
        SweepSpec("step", {}, runs=2, settings={"variant": "hardwear"})


def test_the_summary_gives_the_median_and_the_10_90_percentiles_of_the_finished_runs():
    """Ten step runs with final errors 1..10 mm (one of them stopped, one NaN): the percentiles are
    numpy's over the eight finished ones, in mm; the stopped run is counted by its kind."""
    import numpy as np

    from passivearm.experiments.sweep import summary

    errors = np.arange(1.0, 11.0) * 1e-3
    errors[4] = np.nan
    stopped = [""] * 10
    stopped[7] = "singular point at t = 0.3 s"
    table = pd.DataFrame({"final_error": errors, "measured_error": errors * 2, "stopped": stopped,
                          "stop_kind": ["" if not s else "singular" for s in stopped]})
    lines = summary(table, "step", 2.0)
    finished = np.delete(errors, [4, 7]) * 1e3
    p10, median, p90 = np.percentile(finished, [10, 50, 90])
    assert lines[0] == "  10 runs in 2.0 s (200.0 ms a run), 2 stopped early"
    assert lines[1] == f"  final_error: median {median:.4g} mm, 10 % {p10:.4g}, 90 % {p90:.4g} mm"
    assert lines[2].startswith(f"  measured_error (as the encoders see it): median {2 * median:.4g} mm")
    assert lines[3] == "  stopped (singular): 1 runs"
    with pytest.raises(ConfigurationError, match="scenario must be one of"):
        summary(table, "jump", 1.0)


def test_scenario_settings_take_what_goes_with_the_scenario_and_refuse_the_rest():
    from passivearm._defaults import PTP_LAMBDA
    from passivearm.experiments.sweep.spec import scenario_settings

    assert scenario_settings("step", controlled=["x"], target=0.45) == {"controlled": "x", "variant": "ideal",
                                                                       "target": 0.45}
    assert scenario_settings("ptp", goal=(0.3, 0.9))["lam"] == PTP_LAMBDA  # the PTP planner's pole, not the step's
    move = {"urdf": "arm.urdf", "controlled": ["x", "y"], "to": [0.1, 0.2]}
    assert scenario_settings("move", move=move)["controlled"] == ["x", "y"]
    for scenario, options, message in (("step", {"goal": [0.1, 0.2]}, "--goal goes with the ptp scenario"),
                                       ("track", {"controlled": ["z"]}, "--controlled takes x or y"),
                                       ("ptp", {"move": move}, "go with the move scenario"),
                                       ("move", {}, "a move sweep needs --urdf"),
                                       ("walk", {}, "scenario must be one of")):
        with pytest.raises(ConfigurationError, match=message):
            scenario_settings(scenario, **options)


def test_chunks_that_do_not_prove_themselves_are_run_again_on_resume(tmp_path, serial):
    """A chunk edited to a valid Parquet file with one wrong value, one truncated, one of garbage
    bytes and one rewritten without its digest: each is named in a warning and run again, and the
    resumed table is the serial one (the edited value was taken as it was before)."""
    import pyarrow.parquet as pq

    out = tmp_path / "sweep"
    sweep(SPEC, engine="serial", chunk_size=3, out=out)
    chunks = sorted((out / "chunks").glob("chunk-*.parquet"))
    assert len(chunks) == 4
    edited = pd.read_parquet(chunks[0])
    edited.loc[1, "final_error"] *= 1.5  # one wrong value, a valid file with its metadata kept
    table = pq.read_table(chunks[0])
    pq.write_table(type(table).from_pandas(edited, preserve_index=False).replace_schema_metadata(table.schema.metadata),
                   chunks[0])
    chunks[1].write_bytes(chunks[1].read_bytes()[:200])
    chunks[2].write_bytes(b"not parquet at all")
    pd.read_parquet(chunks[3]).to_parquet(chunks[3], index=False)  # content right, digest gone
    with pytest.warns(UserWarning) as caught:
        resumed = sweep(SPEC, engine="serial", chunk_size=3, out=out, resume=True)
    said = [str(w.message) for w in caught]
    for path, why in zip(chunks, ("do not match its digest", "not a readable Parquet", "not a readable Parquet",
                                  "no digest")):
        assert any(path.name in line and why in line and "again" in line for line in said), (path.name, said)
    pd.testing.assert_frame_equal(resumed, serial, check_exact=True)
    pd.testing.assert_frame_equal(pd.read_parquet(out / "sweep.parquet"), serial, check_exact=True)
    again = sweep(SPEC, engine="serial", chunk_size=3, out=out, resume=True)  # every chunk proves itself now
    pd.testing.assert_frame_equal(again, serial, check_exact=True)
