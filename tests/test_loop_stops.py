"""The hardware loop's stop path on every way out: termination signals, drivers that reuse their
buffers, give wrong readings, keep failing in the stop, clocks that lie, and input refused
before the first sample. Every case ends with zero torque written and then every brake engaged."""

import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import passivearm as pa
from passivearm.control import OperationalController, triple_pole_gains
from passivearm.errors import ConfigurationError
from passivearm.experiments import seed_start
from passivearm.plan import Step
from passivearm.safety import SimulatedArm, run_loop
from passivearm.sim import Phase, SimulationResult, make_plant

HERE = Path(__file__).parent
STOP_CALLS = [("tau", [0.0]), ("brakes", (True,))]


class Logging(SimulatedArm):
    """The simulated arm, logging every command; optional misbehaviour per test."""

    def __init__(self, arm, *, reuse=False, long_from=None, fail_stop=0, clock=None, **kwargs):
        super().__init__(make_plant(arm), seed_start(arm), **kwargs)
        self.calls, self.reuse, self.long_from, self.fail_stop, self.clock_of = [], reuse, long_from, fail_stop, clock
        self.buffer = (np.zeros(2), np.zeros(2))

    def read(self):
        q, qd = super().read()
        if self.long_from is not None and self.clock >= self.long_from:
            return np.append(q, 0.0), np.append(qd, 0.0)  # one value too many
        if self.reuse:  # a DMA driver: the same arrays, refilled each sample
            self.buffer[0][:], self.buffer[1][:] = q, qd
            return self.buffer
        return q, qd

    def write_torques(self, tau):
        self.calls.append(("tau", list(tau)))
        if self.fail_stop and all(v == 0.0 for v in tau) and len(self.calls) > 3:
            raise OSError("CAN bus: no answer")
        super().write_torques(tau)

    def set_brakes(self, engaged):
        self.calls.append(("brakes", tuple(engaged)))
        if self.fail_stop > 1 and all(engaged) and len(self.calls) > 3:
            raise OSError("brake relay: no answer")
        super().set_brakes(engaged)

    def now(self):
        return super().now() if self.clock_of is None else self.clock_of(super().now())


def _step(arm, duration=1.0):
    return [Phase(duration, OperationalController(arm, ("y",), Step([0.05]), triple_pole_gains(10.0), tol=0.02),
                  (False,))]


@pytest.mark.parametrize("name", ["SIGTERM", "SIGHUP"])
def test_a_termination_signal_inside_the_loop_ends_braked_with_the_record(name):
    """What systemd, a container stop, a closed SSH session or a batch scheduler sends: handled as
    Ctrl-C is (zero torque, then the brakes), the record returned, the exit status the signal's."""
    child = subprocess.Popen([sys.executable, str(HERE / "hardware_child.py")], stdout=subprocess.PIPE, text=True,
                             env={**os.environ, "PYTHONPATH": str(HERE)})
    try:
        assert child.stdout.readline().strip() == "running"
        time.sleep(0.3)
        child.send_signal(getattr(signal, name))
        out, _ = child.communicate(timeout=30)
    finally:
        child.kill()
    number = int(getattr(signal, name))
    assert child.returncode == 128 + number
    report = json.loads(out.strip().splitlines()[-1])
    assert report["calls"][-2:] == [["write_torques", [0.0]], ["set_brakes", [True]]]
    assert report["kind"] == "interrupted" and report["signal"] == number
    assert f"interrupted by {name}" in report["stopped"] and "brakes engaged, motors off" in report["stopped"]
    assert 100 < report["samples"] < 10_000  # the samples until the signal (0.3 s and more at 2 ms)


def test_a_driver_that_reuses_its_read_buffer_gets_a_true_record():
    arm = pa.TwoLinkArm()
    record = run_loop(Logging(arm, reuse=True), arm, _step(arm))
    plain = run_loop(Logging(arm), arm, _step(arm))
    assert record.stopped is None
    assert len(np.unique(record.q, axis=0)) > 400  # one row per reading, not 500 copies of the last
    np.testing.assert_array_equal(record.q, plain.q)


@pytest.mark.parametrize("long_from", [0.0, 0.2])
def test_a_reading_with_more_values_than_joints_is_a_fault(long_from):
    arm = pa.TwoLinkArm()
    io = Logging(arm, long_from=long_from)
    record = run_loop(io, arm, _step(arm))
    assert record.stop_kind == "fault" and record.faults[0].kind == "bad reading"
    assert "shape (3,)" in record.stopped and record.faults[0].t == pytest.approx(long_from)
    assert len(record.t) == round(long_from / 0.002) and record.q.shape[1] == 2
    assert io.calls[-2:] == STOP_CALLS


@pytest.mark.parametrize("reading", [("a", "b"), (np.zeros(2, dtype=complex), np.zeros(2)), None, 3.0])
def test_readings_that_are_not_two_vectors_of_numbers_are_a_fault(reading):
    arm = pa.TwoLinkArm()

    class Odd(Logging):
        def read(self):
            return reading

    io = Odd(arm)
    record = run_loop(io, arm, _step(arm))
    assert record.faults and record.faults[0].kind == "bad reading" and len(record.t) == 0
    assert io.calls[-2:] == STOP_CALLS


@pytest.mark.parametrize("failing, lost, state", [
    (1, "write_torques failed", "the motors may still hold their last torque, brakes engaged"),
    (2, "set_brakes failed", "the motors may still hold their last torque, the brakes may not be engaged")])
def test_a_driver_that_keeps_failing_in_the_stop_still_returns_the_record_with_both_reasons(failing, lost, state):
    """The record says which of the torque and the brakes is known to be safe (a dead write_torques
    with the brakes engaged said only "the brakes may not be engaged"); the driver's emergency stop
    is tried last and fails the same way."""
    arm = pa.TwoLinkArm()
    io = Logging(arm, fail_stop=failing, faults=["nan:psi@0.3"])
    record = run_loop(io, arm, _step(arm))
    assert len(record.t) == 150  # the samples until the fault
    assert "non-finite reading" in record.stopped and lost in record.stopped  # the cause and the failed stop
    assert record.stopped.endswith(state) and "brakes engaged, motors off" not in record.stopped
    assert "emergency_stop failed too" in record.stopped
    assert ("brakes", (True,)) in io.calls[-3:]  # the brakes were still commanded after a failed zero torque


@pytest.mark.parametrize("dt", [-0.002, math.inf, 0.0, math.nan, True])
def test_a_bad_period_is_refused_before_the_first_sample(dt):
    arm = pa.TwoLinkArm()
    io = Logging(arm)
    with pytest.raises(ConfigurationError, match="dt must be positive and finite"):
        run_loop(io, arm, _step(arm), dt=dt)
    assert io.calls == []


@pytest.mark.parametrize("brakes", [("n", "o"), (True, False), (0.5,), "y", None, ()])
def test_a_bad_brake_command_is_refused_before_the_first_sample(brakes):
    arm = pa.TwoLinkArm()
    io = Logging(arm)
    with pytest.raises(ConfigurationError, match="brake"):  # by the phase itself, or by the loop for this arm
        run_loop(io, arm, [Phase(1.0, _step(arm)[0].controller, brakes)])
    assert io.calls == []


@pytest.mark.parametrize("clock, what", [(lambda t: math.nan if t >= 0.2 else t, "the clock reads nan"),
                                         (lambda t: t - 1.0 if t >= 0.2 else t, "the clock went back")])
def test_a_clock_that_is_not_finite_or_goes_back_stops_at_once(clock, what):
    arm = pa.TwoLinkArm()
    io = Logging(arm, clock=clock)
    record = run_loop(io, arm, _step(arm))
    assert record.stop_kind == "driver" and what in record.stopped
    assert len(record.t) == 100  # stopped at 0.2 s, not a second later
    assert io.calls[-2:] == STOP_CALLS


def test_the_loops_record_is_the_simulation_result_type():
    arm = pa.TwoLinkArm()
    record = run_loop(Logging(arm), arm, _step(arm))
    assert isinstance(record, SimulationResult) and record.lateness.shape == (500,)
    assert record.timing == {"samples": 500, "max_lateness": 0.0, "mean_lateness": 0.0, "overruns": 0}
    assert set(record.coordinates) >= {"x", "y"} and record.reference["y"][0] == 0.05


def test_the_arms_own_methods_check_shapes_before_a_compiled_kernel_reads_memory(robots):
    """arm.tip_position(q[:1]) on a 6-joint arm read the next five values in memory: refused now."""
    arm = pa.load_urdf(robots.urdf("ur5"), passive=["wrist_2_joint"], tip="tool0")
    q = np.zeros(6)
    calls = [lambda: arm.tip_position(q[:1]), lambda: arm.mass_matrix(q[:3]), lambda: arm.bias(q, []),
             lambda: arm.forward_dynamics(q, q, []), lambda: arm.terms(q, q[:5]), lambda: arm.tip_state(np.zeros(7)),
             lambda: arm.tip_rotation(["a"] * 6), lambda: arm.mass_matrix(np.zeros(6, dtype=complex)),
             lambda: arm.tip_series(np.zeros((4, 5))), lambda: pa.TwoLinkArm().tip_position([0.1])]
    for call in calls:
        with pytest.raises(ConfigurationError, match="q|qd|u"):
            call()
    assert len(calls) == 10
