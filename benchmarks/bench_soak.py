"""A long shift of the hardware loop: memory and lateness over 10^6 samples of ``run_loop``.

The seed's supervised point-to-point move there and back (section 2.2: brakes engaged and
released at every period change), again and again for the whole shift, over a
:class:`SimulatedArm` put on the computer's clock (``now`` is ``time.monotonic``, ``wait_until`` spins to the deadline and then
steps the simulation one period, as an arm whose bus is free), its record written to a CSV file
as it goes (``record_to``). Each 10^5 samples the process's resident memory is read
(``/proc/self/statm``); every sample's lateness is the record's.

Printed, each against a stated reference measured in this process:
- resident memory after each 10^5 samples, and its growth over the shift against the growth of
  the same loop keeping its record in memory for 10^5 samples (target: flat, the ratio near 0);
- lateness p50, p99, p99.9 and max against the period, the overruns (samples a period late).

The default period is 1 ms (1 kHz, the rate of Franka's FCI and KUKA's FRI: the 10^6 samples take
about 17 minutes); the period check is off (a shared machine delays a sample now and then; the
loop's own limit of 5 periods late stays). Run on a quiet machine:
``.venv/bin/python benchmarks/bench_soak.py [--samples N] [--dt S]``
"""

from __future__ import annotations

import argparse
import math
import os
import pathlib
import tempfile
import time

import numpy as np

from passivearm import TwoLinkArm
from passivearm.experiments import seed_start
from passivearm.experiments.ptp import PTP_GOAL, PTP_TORQUE_LIMIT
from passivearm.plan import plan_ptp
from passivearm.safety import SimulatedArm, Supervision, run_loop
from passivearm.sim import cycle, make_plant

PAGE = os.sysconf("SC_PAGE_SIZE")
#: The watchdog's bound [periods] (``--late-limit``).
LIMIT = [5.0]
EVERY = 100_000


def resident() -> int:
    """This process's resident memory [bytes]."""
    with open("/proc/self/statm") as stream:
        return int(stream.read().split()[1]) * PAGE


class WallClockArm(SimulatedArm):
    """The simulated arm on the computer's clock; its memory read every :data:`EVERY` samples."""

    simulated = False

    def __init__(self, *args, samples: int, **kwargs):
        super().__init__(*args, **kwargs)
        self.memory, self.waits = [], 0
        self.late = np.zeros(samples + 1)  # each wait's lateness as the driver sees it [s], allocated up front

    def now(self):
        return time.monotonic()

    def wait_until(self, t):
        now = time.monotonic()
        while now < t:
            now = time.monotonic()
        self.late[self.waits] = now - t
        super().wait_until(self.clock + self.dt)
        self.waits += 1
        if self.waits % EVERY == 0:
            self.memory.append((self.waits, resident()))


def shift(samples: int, dt: float, record_to=None):
    """The PTP move there and back, repeated until at least ``samples`` samples (a period ends when
    its joints settle, so a move takes about 0.8 of its planned time)."""
    arm = TwoLinkArm()
    q0 = seed_start(arm)
    there = plan_ptp(arm, q0, PTP_GOAL, dt=dt, torque_limit=PTP_TORQUE_LIMIT)
    back = plan_ptp(arm, np.array(PTP_GOAL, dtype=float), q0, dt=dt, torque_limit=PTP_TORQUE_LIMIT)
    cycle_phases = there.phases() + back.phases()
    planned = sum(phase.duration for phase in cycle_phases)
    phases = cycle_phases * math.ceil(1.4 * samples * dt / planned)
    io = WallClockArm(make_plant(arm), q0, dt=dt, samples=round(sum(p.duration for p in phases) / dt) + 1)
    before = resident()
    record = run_loop(io, arm, phases, dt=dt, supervision=Supervision(period_tolerance=None, watchdog=LIMIT[0]),
                      record_to=record_to)
    return record, before, io.memory, io.late[:io.waits]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--samples", type=int, default=1_000_000)
    parser.add_argument("--dt", type=float, default=0.001)
    parser.add_argument("--late-limit", type=int, default=cycle.MAX_LATE_PERIODS,
                        help="periods late that end the run, and the watchdog's bound (default %(default)s, the "
                             "loop's own; a machine with other work on it may need more to finish the shift)")
    args = parser.parse_args()
    cycle.MAX_LATE_PERIODS = LIMIT[0] = args.late_limit
    shift(1000, args.dt)  # everything loaded and compiled once
    in_memory, start, _, _ = shift(EVERY, args.dt)
    grown_in_memory = resident() - start  # what 10^5 samples kept in memory cost
    del in_memory
    with tempfile.TemporaryDirectory() as folder:
        path = pathlib.Path(folder) / "shift.csv"
        began = time.perf_counter()
        record, start, memory, late = shift(args.samples, args.dt, path)
        took = time.perf_counter() - began
        size = path.stat().st_size
    timing = record.timing
    print(f"the loop's limit: {args.late_limit} periods late; the watchdog's bound: {args.late_limit} periods")
    print(f"{timing['samples']} samples at dt = {args.dt * 1e3:g} ms in {took:.0f} s; stopped: {record.stopped}")
    print(f"record file {size / 1e6:.0f} MB; {len(record.t)} samples held in memory at the end")
    print("resident memory [MB] after N samples: "
          + ", ".join(f"{n // 1000}k {rss / 1e6:.1f}" for n, rss in memory))
    if len(memory) < 2:
        raise SystemExit(f"the shift stopped after {timing['samples']} samples: no memory to compare")
    growth = memory[-1][1] - memory[0][1]
    print(f"growth from {memory[0][0] // 1000}k to {memory[-1][0] // 1000}k samples: {growth / 1e6:.2f} MB; "
          f"the in-memory record grew {grown_in_memory / 1e6:.1f} MB over 10^5 samples "
          f"(ratio, per sample: {growth / max(1, memory[-1][0] - memory[0][0]) / (grown_in_memory / EVERY):.3f})")
    p50, p99, p999 = (np.percentile(late, p) * 1e6 for p in (50, 99, 99.9))
    print(f"lateness of every sample (the driver's clock at the wait's end): p50 {p50:.1f} us, p99 {p99:.1f} us, "
          f"p99.9 {p999:.1f} us against the period {args.dt * 1e6:.0f} us")
    print(f"lateness over the shift (the record's timing): max {timing['max_lateness'] * 1e6:.0f} us ({timing['max_lateness'] / args.dt:.2f} "
          f"periods), mean {timing['mean_lateness'] * 1e6:.1f} us, overruns {timing['overruns']}")


if __name__ == "__main__":
    main()
