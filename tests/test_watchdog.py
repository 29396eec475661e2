"""The hardware loop on the computer's clock with drivers that misbehave as real buses do: a call
that hangs for a while or for good, a clock that stalls, jumps forward or goes back, a sample
that starts too late. The watchdog makes the arm safe from its own thread during a hang; the
record names what happened and counts the sample that faulted."""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest

import passivearm as pa
from passivearm.control import OperationalController, triple_pole_gains
from passivearm.experiments import seed_start
from passivearm.plan import Step
from passivearm.safety import SafetyWarning, SimulatedArm, Supervision, run_loop
from passivearm.sim import Phase, make_plant

DT = 0.002
#: The watchdog's bound here [periods]: 50 (0.1 s), not the default 5, since a test machine shared
#: with other tests stalls a process for more than 10 ms now and then; the hangs are 0.3 s.
PERIODS = 50.0
BOUND = PERIODS * DT
#: The supervisor's checks but the period check (on a shared machine an ordinary sample may start
#: half a period late), with that watchdog.
RELAXED = Supervision(period_tolerance=None, watchdog=PERIODS)
#: The default supervisor with that watchdog.
SUPERVISED = Supervision(watchdog=PERIODS)


def _step(arm, duration=0.4):
    controller = OperationalController(arm, ("y",), Step([0.05]), triple_pole_gains(10.0), tol=0.02)
    return [Phase(duration, controller, (False,), "step")]


class WallArm:
    """The seed's simulated arm behind drivers on the computer's clock (``time.monotonic``), with
    a wait that spins to the deadline, as a free bus allows; ``hang`` makes one call block."""

    def __init__(self, arm, *, hang=None, at=0.1, lasting=0.3, forever=None, emergency=True):
        self.sim = SimulatedArm(make_plant(arm), seed_start(arm), dt=DT)
        self.hang, self.at, self.lasting, self.forever = hang, at, lasting, forever
        self.hung = None  # (start, end) of the hang, on the computer's clock
        self.stops = []  # (time, thread name) of each emergency_stop call
        self.torques = []  # (time, torque) of each write
        if emergency:
            self.emergency_stop = self._emergency_stop

    def _maybe_hang(self, call: str) -> None:
        if call == self.hang and self.hung is None and self.sim.clock >= self.at:
            start = time.monotonic()
            if self.forever is not None:
                self.forever.wait(10.0)
                self.hung = (start, time.monotonic())
                raise OSError("bus reset by the test")
            time.sleep(self.lasting)
            self.hung = (start, time.monotonic())

    def read(self):
        self._maybe_hang("read")
        return self.sim.read()

    def write_torques(self, tau):
        self.torques.append((time.monotonic(), list(tau)))  # when the call was made
        self._maybe_hang("write_torques")
        self.sim.write_torques(tau)

    def set_brakes(self, engaged):
        self.sim.set_brakes(engaged)

    def now(self):
        return time.monotonic()

    def wait_until(self, t):
        self._maybe_hang("wait_until")
        while time.monotonic() < t:
            pass
        self.sim.wait_until(self.sim.clock + DT)  # the physics one period on

    def _emergency_stop(self):
        self.stops.append((time.monotonic(), threading.current_thread().name))
        self.sim.emergency_stop()


@pytest.mark.parametrize("call", ["read", "write_torques", "wait_until"])
def test_a_call_that_hangs_for_a_while_is_stopped_by_the_watchdog_during_the_hang(call):
    """A 0.3 s hang at t = 0.1 s: emergency_stop is called once, from the watchdog's thread, while
    the call still hangs (not after it), at least the bound after the call began; the record
    names the call and how long it hung; no torque but zero is written after the emergency stop,
    and a hung write that completes after it does not undo it (the stop latches)."""
    arm = pa.TwoLinkArm()
    io = WallArm(arm, hang=call)
    record = run_loop(io, arm, _step(arm), dt=DT, supervision=RELAXED)
    start, end = io.hung
    assert len(io.stops) == 1, io.stops
    when, thread = io.stops[0]
    assert thread == "passivearm-watchdog"
    assert start + BOUND <= when < end  # during the hang
    assert record.stop_kind == "watchdog"
    assert f"{call}() hung for 0.3" in record.stopped and "called emergency_stop()" in record.stopped
    assert record.stopped.endswith("brakes engaged, motors off")
    assert all(not any(tau) for t, tau in io.torques if t > when)
    assert io.sim.brakes == (True,) and io.sim.applied == [0.0]
    assert 0.09 <= record.t[-1] <= 0.11  # the samples run before the hang are the record's


def test_a_call_that_hangs_for_good_is_stopped_and_named_when_the_test_ends_it():
    """read() blocks until the test resets the bus (0.2 s after the emergency stop): the arm
    was made safe during the hang; the record names read() and the hang, not the bus error."""
    arm = pa.TwoLinkArm()
    release = threading.Event()
    io = WallArm(arm, hang="read", forever=release)

    def end_it():
        while not io.stops:
            time.sleep(0.001)
        time.sleep(0.2)
        release.set()

    ender = threading.Thread(target=end_it)
    ender.start()
    record = run_loop(io, arm, _step(arm), dt=DT, supervision=RELAXED)
    ender.join()
    assert len(io.stops) == 1 and io.hung[0] + BOUND <= io.stops[0][0] < io.hung[1]
    assert record.stop_kind == "watchdog" and "read() hung for 0.3" in record.stopped, record.stopped


def test_a_driver_without_emergency_stop_is_warned_of_and_the_record_says_nothing_could_stop_the_arm():
    arm = pa.TwoLinkArm()
    io = WallArm(arm, hang="read", lasting=0.3, emergency=False)
    with pytest.warns(SafetyWarning, match="has no emergency_stop"):
        record = run_loop(io, arm, _step(arm), dt=DT, supervision=RELAXED)
    assert record.stop_kind == "watchdog"
    assert "nothing could stop the arm meanwhile" in record.stopped and "held their last torque" in record.stopped


def test_no_watchdog_without_supervision_and_none_on_a_simulated_clock():
    """Supervision(watchdog=None) and a SimulatedArm (its clock is the simulation's): a hang is
    not watched (the loop then falls behind its clock, which stops it, naming that)."""
    arm = pa.TwoLinkArm()
    io = WallArm(arm, hang="read", lasting=0.3)
    record = run_loop(io, arm, _step(arm), dt=DT, supervision=Supervision(watchdog=None, period_tolerance=None))
    assert not io.stops and record.stop_kind == "driver" and "fell behind its clock" in record.stopped
    simulated = SimulatedArm(make_plant(arm), seed_start(arm), dt=DT)
    assert run_loop(simulated, arm, _step(arm), dt=DT).stopped is None


class Clocked(SimulatedArm):
    """The simulated arm whose clock reading is bent by ``bend(t)`` after ``at`` [s]; its wait
    sleeps on the computer's clock rather than polling its own (as a timerfd-based driver does)."""

    simulated = False

    def __init__(self, arm, bend, at=0.2, sleep=0.0):
        super().__init__(make_plant(arm), seed_start(arm), dt=DT)
        self.bend, self.at, self.sleep = bend, at, sleep

    def now(self):
        t = super().now()
        return self.bend(t) if t >= self.at else t

    def wait_until(self, t):
        if self.sleep:
            time.sleep(self.sleep)
        super().wait_until(t)

    def emergency_stop(self):
        super().emergency_stop()


@pytest.mark.parametrize("supervision", [SUPERVISED, None], ids=["supervised", "unsupervised"])
def test_a_clock_that_jumps_forward_stops_the_run_naming_the_jump_and_counts_the_sample(supervision):
    """The clock jumps 1 s forward at t = 0.2 s: without the supervisor too the run stops there
    (500 samples ran back to back with no time between them, stopped=None); timing counts the
    sample that faulted, as a sample and an overrun."""
    arm = pa.TwoLinkArm()
    record = run_loop(Clocked(arm, lambda t: t + 1.0), arm, _step(arm), dt=DT, supervision=supervision)
    assert record.stop_kind == "driver" and "the clock jumped forward by 1.0" in record.stopped, record.stopped
    assert len(record.t) == 100
    timing = record.timing
    assert timing["samples"] == 101 and timing["overruns"] == 1 and timing["max_lateness"] == pytest.approx(1.0)


def test_a_clock_that_goes_back_or_stalls_is_named_as_such():
    arm = pa.TwoLinkArm()
    back = run_loop(Clocked(arm, lambda t: t - 0.5), arm, _step(arm), dt=DT, supervision=SUPERVISED)
    assert "the clock went back by 0.498000 s: it read 0.198000 s, then -0.300000 s" in back.stopped and len(back.t) == 100
    stalled = run_loop(Clocked(arm, lambda t: 0.2, sleep=DT), arm, _step(arm), dt=DT, supervision=SUPERVISED)
    assert "the clock stalled: it read 0.200000 s twice" in stalled.stopped, stalled.stopped


def test_a_period_overrun_counts_the_sample_that_faulted():
    """A read that takes 2.5 periods once: the next sample starts 3 ms late, past the tolerance of
    half a period: the fault's sample is in the timing (it was left out: overruns 0)."""
    arm = pa.TwoLinkArm()
    io = WallArm(arm, hang="read", lasting=2.5 * DT)
    record = run_loop(io, arm, _step(arm), dt=DT, supervision=SUPERVISED)
    assert record.faults and record.faults[0].kind == "period overrun", record.stopped
    late = record.faults[0].value
    timing = record.timing
    assert timing["samples"] == len(record.t) + 1 and timing["max_lateness"] == late
    assert timing["overruns"] == 1 + int(np.sum(record.lateness >= DT))
